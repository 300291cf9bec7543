//! A running simulation: particles, neighbour grid, scratch space, and the step.

use crate::error::SolverError;
use crate::integrate::{self, StepStats};
use crate::kernel::QuinticSpline;
use crate::material::{EquationOfState, ViscosityModel};
use crate::math::{vec3, Mat3, Real, Vec3};
use crate::neighbors::{for_each_neighbour, CellGrid, CellList, MinImage, NoWrap, Wrap};
use crate::particles::{kind, BoundarySet, FluidSet};
use crate::passes::boundary::{self, FluidNear, WallState};
use crate::passes::velocity_gradient::{self, ShearState};
use crate::passes::{self, momentum, FluidView, StepContext, WallView};
use crate::scene::{Field, Geometry, Inflow, InitialFill, PressureForm, Scene, ViscousForm};
use crate::timestep::{stable_dt, Limit};
use rayon::prelude::*;
use sprue_mesher::{
    boundary_layers, classify, open_gate, place_inflow_buffer, BoxCavity, Cavity, Lattice,
    MeshCavity, NodeKind, Pipe,
};
use std::time::{Duration, Instant};

/// Wall time spent in each part of the step, summed over the steps so far: where a scene's
/// time goes (the bench report prints it).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassTimes {
    /// Drift, prediction, final kick with the stability monitor.
    pub integrate: Duration,
    /// Cell sort of the fluid and reordering of its arrays.
    pub sort: Duration,
    /// Equation of state and inflow buffer pressure.
    pub eos: Duration,
    /// Wall pass: extrapolated pressure, density, ghost velocity (and stress).
    pub walls: Duration,
    /// Velocity gradient, shear rate and viscosity (and artificial stress).
    pub shear: Duration,
    /// The pair loop: momentum and continuity.
    pub momentum: Duration,
    /// XSPH, inflow release and seeding, the next time step.
    pub other: Duration,
}

impl PassTimes {
    /// The parts with their names, in step order.
    pub fn parts(&self) -> [(&'static str, Duration); 7] {
        [
            ("integrate", self.integrate),
            ("sort", self.sort),
            ("eos", self.eos),
            ("walls", self.walls),
            ("shear", self.shear),
            ("momentum", self.momentum),
            ("other", self.other),
        ]
    }
}

/// Conserved quantities of the melt ([`Simulation::totals`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Totals {
    /// Mass, kg.
    pub mass: f64,
    /// Momentum, kg m/s.
    pub momentum: [f64; 3],
    /// Potential energy in the body force, J (zero at the origin).
    pub potential_energy: f64,
}

/// Which optional work a scene's step does, decided once before the time loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Features {
    /// Shear rate and viscosity are evaluated every step (shear-dependent viscosity or stress form).
    pub shear_in_step: bool,
    /// The stress form is used: extra stress per particle, extrapolated to walls.
    pub stress: bool,
    /// Artificial stress against the tensile instability.
    pub artificial_stress: bool,
    /// The extra stress tau is computed each step (the stress form, or the full-stress
    /// artificial stress).
    pub extra_stress: bool,
    /// The scene has boundary particles.
    pub walls: bool,
    /// Particles drift with the XSPH-smoothed velocity.
    pub xsph: bool,
    /// Particles are shifted down the concentration gradient after each step.
    pub shifting: bool,
    /// Boundary particles whose cell has no fluid in its stencil skip the wall pass.
    pub skip_far_boundary: bool,
}

/// Per-step scratch and derived fields, allocated once per scene.
#[derive(Default)]
struct Workspace {
    pos_new: Vec<Vec3>,
    vel_pred: Vec<Vec3>,
    rho_pred: Vec<Real>,
    acc: Vec<Vec3>,
    drho: Vec<Real>,
    acc_new: Vec<Vec3>,
    drho_new: Vec<Real>,
    p: Vec<Real>,
    mu: Vec<Real>,
    gdot: Vec<Real>,
    tau: Vec<Mat3>,
    art: Vec<Mat3>,
    /// XSPH velocity correction for the next drift; empty unless XSPH is on.
    xsph: Vec<Vec3>,
    /// Particle shift for the next drift, m; empty unless shifting is on.
    shift: Vec<Vec3>,
    wall_p: Vec<Real>,
    wall_rho: Vec<Real>,
    wall_v: Vec<Vec3>,
    wall_wsum: Vec<Real>,
    wall_tau: Vec<Mat3>,
    tmp_v: Vec<Vec3>,
    tmp_r: Vec<Real>,
    tmp_u: Vec<u32>,
    tmp_k: Vec<u8>,
    /// Per cell: whether a cell of its stencil holds fluid (boundary particles elsewhere skip
    /// the wall pass).
    fluid_near: Vec<bool>,
}

impl InflowState {
    /// Speed of the buffer column through `x` at time `t` (developed profile), m/s.
    fn speed(&self, x: &Vec3, t: Real) -> Real {
        let q = [x.x as f64, x.y as f64, x.z as f64];
        self.gate.profile(q) as Real * self.profile_scale * self.spec.speed_at(t) / self.spec.speed
    }

    /// Its rate of change, m/s^2.
    fn accel(&self, x: &Vec3, t: Real) -> Real {
        let q = [x.x as f64, x.y as f64, x.z as f64];
        self.gate.profile(q) as Real * self.profile_scale * self.spec.accel_at(t) / self.spec.speed
    }
}

impl Workspace {
    /// Appends the per-particle slots of one new fluid particle with acceleration `acc`.
    fn grow_by_one(&mut self, acc: Vec3, feat: Features) {
        let z = Vec3::zeros();
        self.pos_new.push(z);
        self.vel_pred.push(z);
        self.rho_pred.push(0.0);
        self.acc.push(acc);
        self.drho.push(0.0);
        self.acc_new.push(acc);
        self.drho_new.push(0.0);
        self.p.push(0.0);
        self.mu.push(0.0);
        self.gdot.push(0.0);
        if feat.extra_stress {
            self.tau.push(Mat3::zeros());
        }
        if feat.xsph {
            self.xsph.push(z);
        }
        if feat.shifting {
            self.shift.push(z);
        }
        if feat.artificial_stress {
            self.art.push(Mat3::zeros());
        }
    }
}

/// The inflow gate of a filling scene.
#[derive(Clone, Debug)]
struct InflowState {
    spec: Inflow,
    gate: sprue_mesher::Gate,
    /// Speed at profile value 1 once the ramp is over, m/s: the profile times this carries
    /// the flow rate U A.
    profile_scale: Real,
    /// Unit normal of the gate, into the cavity.
    normal: Vec3,
    /// A point of the gate face, m.
    centre: Vec3,
    /// Depth of the buffer behind the face, m.
    depth: Real,
    /// Buffer particles released into the cavity so far.
    released: u64,
}

/// Periodic wrapping of the scene, resolved to a concrete type at each pass call.
#[derive(Clone, Copy, Debug)]
enum WrapKind {
    None,
    Periodic(MinImage),
}

/// A simulation of one scene.
pub struct Simulation {
    scene: Scene,
    kernel: QuinticSpline,
    features: Features,
    grid: CellGrid,
    grid_lo: Vec3,
    /// Where fluid may be: beyond it a particle has gone through the walls.
    domain: integrate::Domain,
    period: Vec3,
    wrap: WrapKind,
    fluid: FluidSet,
    boundary: BoundarySet,
    fluid_cells: CellList,
    boundary_cells: CellList,
    ws: Workspace,
    /// Every cavity node of the mesher (the fill-time map's nodes).
    cavity_nodes: Vec<Vec3>,
    inflow: Option<InflowState>,
    next_id: u32,
    time: Real,
    steps: u64,
    dt: Real,
    limit: Limit,
    stats: StepStats,
    times: PassTimes,
}

impl Simulation {
    /// Builds the particles of a scene (through the mesher) and evaluates the initial rates.
    pub fn new(scene: Scene) -> Result<Self, SolverError> {
        let dx = scene.dx as f64;
        let layers = boundary_layers(scene.h_over_dx as f64);
        let cavity: Box<dyn Cavity> = match &scene.geometry {
            Geometry::Pipe { radius, length } => {
                Box::new(Pipe::new(*radius as f64, *length as f64))
            }
            Geometry::Box { min, max, .. } => Box::new(BoxCavity::new(*min, *max)),
            Geometry::Mesh { file, surface, .. } => {
                Box::new(MeshCavity::new(&file.display().to_string(), surface)?)
            }
        };
        let (lo, hi) = cavity.bounds();
        let lattice = Lattice::covering(lo, hi, dx, layers as f64 * dx, scene.periodic)?;
        let mut nodes = classify(cavity.as_ref(), &lattice, layers)?;
        let mut buffer = Vec::new();
        let mut inflow = None;
        if let Some(gate) = scene.geometry.gate() {
            let report = open_gate(cavity.as_ref(), &mut nodes, gate)?;
            if let Some(spec) = scene.inflow {
                buffer = place_inflow_buffer(&lattice, &mut nodes, gate, &report, layers).nodes;
                // Normalise the developed profile over the buffer's columns (one layer of
                // them) so that the discrete flow rate is exactly U A.
                let columns: f64 =
                    buffer.iter().map(|&q| gate.profile(q)).sum::<f64>() / layers as f64;
                let scale = spec.speed as f64 * spec.area as f64 / (columns * dx * dx);
                inflow = Some(InflowState {
                    spec,
                    gate: gate.clone(),
                    profile_scale: scale as Real,
                    normal: vec3(report.inward_normal),
                    centre: vec3(report.centre),
                    depth: (layers as f64 * dx) as Real,
                    released: 0,
                });
            }
        }

        let rho0 = scene.rho0;
        let volume = (dx * dx * dx) as Real;
        let cavity_nodes: Vec<Vec3> = nodes.cavity.iter().map(|&p| vec3(p)).collect();
        let mut pos: Vec<Vec3> = nodes
            .cavity
            .iter()
            .filter(|&&p| scene.initial.holds(p))
            .map(|&p| vec3(p))
            .collect();
        let n_fluid = pos.len();
        if n_fluid == 0 && !matches!(scene.initial, InitialFill::Empty) {
            return Err(SolverError::EmptyInitialFill(format!(
                "{:?}",
                scene.initial
            )));
        }
        pos.extend(buffer.iter().map(|&p| vec3(p)));
        let n = pos.len();
        let vel = (0..n)
            .map(|i| match &inflow {
                Some(inf) if i >= n_fluid => inf.normal * inf.speed(&pos[i], 0.0),
                _ => {
                    let p = &pos[i];
                    let v = scene
                        .initial_velocity
                        .at([p.x as f64, p.y as f64, p.z as f64]);
                    Vec3::new(v[0] as Real, v[1] as Real, v[2] as Real)
                }
            })
            .collect();
        let mut fluid = FluidSet {
            vel,
            pos,
            rho: vec![rho0; n],
            mass: vec![rho0 * volume; n],
            id: (0..n as u32).collect(),
            kind: (0..n)
                .map(|i| {
                    if i < n_fluid {
                        kind::FLUID
                    } else {
                        kind::INFLOW
                    }
                })
                .collect(),
        };
        // Room for a full cavity, so that releasing inflow particles never reallocates.
        let capacity = cavity_nodes.len() + buffer.len();
        fluid.pos.reserve(capacity);
        fluid.vel.reserve(capacity);
        fluid.rho.reserve(capacity);
        fluid.mass.reserve(capacity);
        fluid.id.reserve(capacity);
        fluid.kind.reserve(capacity);
        let mut boundary = BoundarySet {
            pos: nodes.boundary.iter().map(|b| vec3(b.position)).collect(),
            normal: nodes.boundary.iter().map(|b| vec3(b.normal)).collect(),
            distance: nodes.boundary.iter().map(|b| b.distance as Real).collect(),
            kind: nodes
                .boundary
                .iter()
                .map(|b| match b.kind {
                    NodeKind::Wall => kind::WALL,
                    _ => kind::DUMMY,
                })
                .collect(),
            id: (n as u32..(n + nodes.boundary.len()) as u32).collect(),
            volume,
        };
        let next_id = (n + nodes.boundary.len()) as u32;

        let kernel = QuinticSpline::new(scene.h());
        let period = vec3(lattice.period());
        let grid_lo = vec3(lattice.origin);
        let grid_hi = grid_lo + vec3(lattice.dims.map(|d| d as f64 * dx));
        let grid = CellGrid::new(grid_lo, grid_hi, kernel.support(), scene.periodic);
        let domain = integrate::Domain {
            lo: grid_lo,
            hi: grid_hi,
            periodic: scene.periodic,
        };
        let mut boundary_cells = CellList::default();
        if let Some(perm) = boundary_cells.sort(&grid, &boundary.pos) {
            let perm = perm.to_vec();
            boundary.permute(&perm);
        }
        let wrap = if scene.periodic.iter().any(|&p| p) {
            WrapKind::Periodic(MinImage::new(period))
        } else {
            WrapKind::None
        };
        let stress = scene.viscous_form == ViscousForm::Stress;
        let art = scene.artificial_stress.is_some();
        // The full-stress artificial stress needs the extra stress every step.
        let art_tau = scene.artificial_stress.is_some_and(|a| !a.from_pressure);
        let features = Features {
            shear_in_step: stress || art_tau || scene.viscosity.is_shear_dependent(),
            stress,
            artificial_stress: art,
            extra_stress: stress || art_tau,
            walls: !boundary.is_empty(),
            xsph: scene.xsph > 0.0,
            shifting: scene.shifting > 0.0,
            skip_far_boundary: true,
        };
        let nb = boundary.len();
        let ws = Workspace {
            pos_new: fluid.pos.clone(),
            vel_pred: fluid.vel.clone(),
            rho_pred: fluid.rho.clone(),
            acc: vec![Vec3::zeros(); n],
            drho: vec![0.0; n],
            acc_new: vec![Vec3::zeros(); n],
            drho_new: vec![0.0; n],
            p: vec![0.0; n],
            mu: vec![0.0; n],
            gdot: vec![0.0; n],
            tau: if stress || art_tau {
                vec![Mat3::zeros(); n]
            } else {
                Vec::new()
            },
            art: if art {
                vec![Mat3::zeros(); n]
            } else {
                Vec::new()
            },
            xsph: if features.xsph {
                vec![Vec3::zeros(); n]
            } else {
                Vec::new()
            },
            shift: if features.shifting {
                vec![Vec3::zeros(); n]
            } else {
                Vec::new()
            },
            wall_p: vec![0.0; nb],
            wall_rho: vec![rho0; nb],
            wall_v: vec![Vec3::zeros(); nb],
            wall_wsum: vec![0.0; nb],
            wall_tau: if stress {
                vec![Mat3::zeros(); nb]
            } else {
                Vec::new()
            },
            ..Default::default()
        };
        let mut sim = Self {
            scene,
            kernel,
            features,
            grid,
            grid_lo,
            domain,
            period,
            wrap,
            fluid,
            boundary,
            fluid_cells: CellList::default(),
            boundary_cells,
            ws,
            cavity_nodes,
            inflow,
            next_id,
            time: 0.0,
            steps: 0,
            dt: 0.0,
            limit: Limit::Acoustic,
            stats: StepStats::default(),
            times: PassTimes::default(),
        };
        sim.sort_fluid();
        sim.ws.vel_pred.copy_from_slice(&sim.fluid.vel);
        sim.ws.rho_pred.copy_from_slice(&sim.fluid.rho);
        sim.evaluate();
        sim.prescribe_inflow(0.0);
        std::mem::swap(&mut sim.ws.acc, &mut sim.ws.acc_new);
        std::mem::swap(&mut sim.ws.drho, &mut sim.ws.drho_new);
        // The initial state's figures: the first time step sees the initial speeds, and the
        // first row of series.csv the initial kinetic energy.
        let (f, rho0) = (&sim.fluid, sim.scene.rho0);
        sim.stats = StepStats {
            v_max: f.vel.iter().map(|v| v.norm()).fold(0.0, Real::max),
            a_max: sim.ws.acc.iter().map(|a| a.norm()).fold(0.0, Real::max),
            density_error: f
                .rho
                .iter()
                .map(|r| (r / rho0 - 1.0).abs())
                .fold(0.0, Real::max),
            kinetic_energy: (0..f.len())
                .map(|i| 0.5 * f.mass[i] * f.vel[i].norm_squared())
                .sum(),
        };
        sim.update_dt();
        Ok(sim)
    }

    /// Advances by one time step of at most `max_dt` (to land on output times).
    ///
    /// On an unstable step the state is left as it was before the step.
    pub fn step(&mut self, max_dt: Real) -> Result<(), SolverError> {
        let dt = self.dt.min(max_dt);
        let clock = Instant::now();
        let ws = &mut self.ws;
        let f = &self.fluid;
        // 1. Drift: the end-of-step positions, wrapped into the periodic box.
        integrate::drift(
            dt,
            &f.pos,
            &f.vel,
            (&ws.acc, &ws.xsph, &ws.shift),
            self.grid_lo,
            self.period,
            &mut ws.pos_new,
        );
        let t_drift = clock.elapsed();
        // 2. Neighbour grid: counting sort of all particle arrays by the cell of the new position.
        self.sort_fluid();
        let t_sort = clock.elapsed();
        // 3. Predict velocity and density at the end of the step, for the rates.
        let (f, ws) = (&self.fluid, &mut self.ws);
        integrate::predict(
            dt,
            (&f.vel, &ws.acc),
            (&f.rho, &ws.drho),
            &mut ws.vel_pred,
            &mut ws.rho_pred,
        );
        // 4. Rates: equation of state, walls, shear rate, momentum and continuity; the inflow
        //    buffer's motion is prescribed.
        let t_predict = clock.elapsed();
        self.evaluate();
        self.prescribe_inflow(self.time + dt);
        let t_rates = clock.elapsed();
        // 5. Final kick with the stability monitor; the old state is intact if it fails.
        let (f, ws) = (&self.fluid, &mut self.ws);
        let stats = integrate::correct(
            dt,
            &ws.pos_new,
            (&f.vel, &ws.acc, &ws.acc_new),
            (&f.rho, &ws.drho, &ws.drho_new),
            &f.mass,
            self.scene.rho0,
            self.scene.max_density_error,
            &self.domain,
            &mut ws.vel_pred,
            &mut ws.rho_pred,
        )
        .map_err(|(i, quantity, value)| self.unstable(i, quantity, value, dt))?;
        // 6. Commit the new state and advance time.
        let (f, ws) = (&mut self.fluid, &mut self.ws);
        std::mem::swap(&mut f.pos, &mut ws.pos_new);
        std::mem::swap(&mut f.vel, &mut ws.vel_pred);
        std::mem::swap(&mut f.rho, &mut ws.rho_pred);
        std::mem::swap(&mut ws.acc, &mut ws.acc_new);
        std::mem::swap(&mut ws.drho, &mut ws.drho_new);
        self.stats = stats;
        self.time += dt;
        self.steps += 1;
        let t_kick = clock.elapsed();
        // 7. Every `density_reinit` steps, the density's Shepard filter (on the cell lists
        //    sorted for the positions just committed, so before the inflow adds particles).
        let reinit = self.scene.density_reinit as u64;
        if reinit > 0 && self.steps % reinit == 0 {
            self.reinit_density();
        }
        // 8. Particle shifting, for the next drift (on the same cell lists).
        if self.features.shifting {
            self.shift(dt);
        }
        // 9. Inflow: buffer particles past the gate face become fluid; new ones are seeded behind.
        self.release_inflow();
        self.update_dt();
        let t = &mut self.times;
        t.integrate += t_drift + (t_predict - t_sort) + (t_kick - t_rates);
        t.sort += t_sort - t_drift;
        t.other += clock.elapsed() - t_kick;
        Ok(())
    }

    /// Sets the rates of the inflow buffer particles to the gate's prescribed motion at `t`, and
    /// their density to the one extrapolated with their pressure from the melt in front. Under
    /// the continuity equation the buffer would compress against its own channel walls; pinned
    /// at rho0 it carried the gate's compression into the cavity without pressure (the thin
    /// plate then packed 1.2-2.2x denser than its density said).
    fn prescribe_inflow(&mut self, t: Real) {
        let Some(inf) = &self.inflow else { return };
        let (f, ws) = (&mut self.fluid, &mut self.ws);
        ws.acc_new
            .par_iter_mut()
            .zip(ws.drho_new.par_iter_mut())
            .zip(ws.drho.par_iter_mut())
            .zip(f.rho.par_iter_mut())
            .enumerate()
            .with_min_len(4096)
            .for_each(|(i, (((acc, drho_new), drho), rho))| {
                if kind::is_buffer(f.kind[i]) {
                    *acc = inf.normal * inf.accel(&f.pos[i], t);
                    // The density extrapolated with the pressure (from the melt in front): a
                    // buffer particle becomes melt with the density of the melt it joins.
                    *rho = ws.rho_pred[i];
                    *drho_new = 0.0;
                    *drho = 0.0;
                }
            });
    }

    /// Releases the buffer particles that crossed the gate face into the cavity and seeds a new
    /// buffer particle one buffer depth behind each, with the gate velocity and rho0.
    fn release_inflow(&mut self) {
        let Some(mut inf) = self.inflow.take() else {
            return;
        };
        let n = self.fluid.len();
        for i in 0..n {
            let s_face = (self.fluid.pos[i] - inf.centre).dot(&inf.normal);
            let k = self.fluid.kind[i];
            if k == kind::FLUID {
                // Melt behind the face, inside the gate: back into the buffer's motion.
                let u = inf.speed(&self.fluid.pos[i], self.time);
                if s_face < 0.0 && inf.speed(&self.fluid.pos[i], Real::MAX) > 0.0 {
                    self.fluid.kind[i] = kind::RETURNED;
                    self.fluid.vel[i] = inf.normal * u;
                    // Its last acceleration was the melt's: the next kick must not apply it.
                    self.ws.acc[i] = inf.normal * inf.accel(&self.fluid.pos[i], self.time);
                    inf.released -= 1;
                }
                continue;
            }
            if s_face < 0.0 {
                continue;
            }
            if k == kind::RETURNED {
                self.fluid.kind[i] = kind::FLUID;
                inf.released += 1;
                continue;
            }
            self.fluid.kind[i] = kind::FLUID;
            inf.released += 1;
            let f = &mut self.fluid;
            let seed = f.pos[i] - inf.normal * inf.depth;
            let a = inf.normal * inf.accel(&seed, self.time);
            f.pos.push(seed);
            f.vel.push(inf.normal * inf.speed(&seed, self.time));
            f.rho.push(self.scene.rho0);
            f.mass.push(f.mass[i]);
            f.id.push(self.next_id);
            f.kind.push(kind::INFLOW);
            self.next_id += 1;
            self.ws.grow_by_one(a, self.features);
        }
        self.inflow = Some(inf);
    }

    /// Summation density `sum_b m_b W_ab` of fluid particle `a` over the fluid (itself and the
    /// buffer included) and the boundary (at rho0): a diagnostic. Unlike the continuity
    /// density, it sees how closely the particles are packed (low at a free surface). Buffer
    /// particles seeded in the last step are not counted.
    pub fn summation_density(&self, a: usize) -> Real {
        let k = self.kernel;
        let s2 = k.support() * k.support();
        let x = self.fluid.pos[a];
        let st = self.grid.stencil_around(&x);
        let f = &self.fluid;
        let b = &self.boundary;
        let m_wall = self.scene.rho0 * b.volume;
        let mut sum = f.mass[a] * k.w(0.0);
        let (fs, bs) = (&self.fluid_cells.start, &self.boundary_cells.start);
        let mut fluid = |j: usize, _, r2: Real| sum += f.mass[j] * k.w(r2.sqrt());
        match self.wrap {
            WrapKind::None => for_each_neighbour(NoWrap, &x, &st, fs, &f.pos, s2, &mut fluid),
            WrapKind::Periodic(w) => for_each_neighbour(w, &x, &st, fs, &f.pos, s2, &mut fluid),
        }
        let mut wall = |_, _, r2: Real| sum += m_wall * k.w(r2.sqrt());
        match self.wrap {
            WrapKind::None => for_each_neighbour(NoWrap, &x, &st, bs, &b.pos, s2, &mut wall),
            WrapKind::Periodic(w) => for_each_neighbour(w, &x, &st, bs, &b.pos, s2, &mut wall),
        }
        sum
    }

    /// Sorts the fluid by the cell of `pos_new` and reorders every per-particle array with it.
    fn sort_fluid(&mut self) {
        let sorted = self
            .fluid_cells
            .sort(&self.grid, &self.ws.pos_new)
            .is_some();
        if self.features.walls && self.features.skip_far_boundary {
            // Which cells have fluid in their stencil.
            let near = &mut self.ws.fluid_near;
            near.clear();
            near.resize(self.grid.n_cells(), false);
            let start = &self.fluid_cells.start;
            let [nx, ny, _] = self.grid.dims();
            for c in 0..self.grid.n_cells() {
                if start[c + 1] > start[c] {
                    let coords = [c % nx, (c / nx) % ny, c / (nx * ny)];
                    for &(first, end) in self.grid.stencil(coords).rows() {
                        near[first as usize..end as usize].fill(true);
                    }
                }
            }
        }
        if !sorted {
            return;
        }
        let perm = self.fluid_cells.permutation();
        use crate::neighbors::permute;
        let (f, ws) = (&mut self.fluid, &mut self.ws);
        for v in [&mut f.pos, &mut f.vel, &mut ws.pos_new, &mut ws.acc] {
            permute(v, perm, &mut ws.tmp_v);
        }
        for v in [&mut f.rho, &mut f.mass, &mut ws.drho] {
            permute(v, perm, &mut ws.tmp_r);
        }
        permute(&mut f.id, perm, &mut ws.tmp_u);
        let mut tmp_k = std::mem::take(&mut ws.tmp_k);
        permute(&mut f.kind, perm, &mut tmp_k);
        ws.tmp_k = tmp_k;
    }

    /// Replaces the density by its Shepard filter (see [`passes::density_reinit`]), on the
    /// positions the cell lists were sorted for, those of the step just committed.
    fn reinit_density(&mut self) {
        match self.wrap {
            WrapKind::None => self.reinit_density_with(NoWrap),
            WrapKind::Periodic(w) => self.reinit_density_with(w),
        }
    }

    fn reinit_density_with<W: Wrap>(&mut self, wrap: W) {
        let ctx = StepContext::neighbours_only(
            self.kernel,
            &self.grid,
            &self.fluid_cells.start,
            &self.boundary_cells.start,
            wrap,
        );
        let (f, ws) = (&mut self.fluid, &mut self.ws);
        passes::density_reinit::shepard(&ctx, &f.pos, &f.rho, &f.mass, &f.kind, &mut ws.rho_pred);
        std::mem::swap(&mut f.rho, &mut ws.rho_pred);
    }

    /// The particle shift of the state just committed over a step `dt` (see
    /// [`passes::shifting`]), applied by the next drift.
    fn shift(&mut self, dt: Real) {
        match self.wrap {
            WrapKind::None => self.shift_with(NoWrap, dt),
            WrapKind::Periodic(w) => self.shift_with(w, dt),
        }
    }

    fn shift_with<W: Wrap>(&mut self, wrap: W, dt: Real) {
        let ctx = StepContext::neighbours_only(
            self.kernel,
            &self.grid,
            &self.fluid_cells.start,
            &self.boundary_cells.start,
            wrap,
        );
        let (f, ws) = (&self.fluid, &mut self.ws);
        let view = FluidView {
            pos: &f.pos,
            vel: &f.vel,
            rho: &f.rho,
            mass: &f.mass,
            p: &[],
            mu: &[],
            tau: &[],
            art: &[],
        };
        let wall = (&self.boundary.pos[..], self.boundary.volume);
        let (a, dx) = (self.scene.shifting, self.scene.dx);
        passes::shifting::compute(&ctx, &view, &f.kind, wall, a, dx, dt, &mut ws.shift);
    }

    /// Evaluates the rates `acc_new`, `drho_new` at (`pos_new`, `vel_pred`, `rho_pred`).
    fn evaluate(&mut self) {
        match self.wrap {
            WrapKind::None => self.evaluate_with(NoWrap),
            WrapKind::Periodic(w) => self.evaluate_with(w),
        }
    }

    fn evaluate_with<W: Wrap>(&mut self, wrap: W) {
        let clock = Instant::now();
        let (scene, ws, feat) = (&self.scene, &mut self.ws, self.features);
        let eos = scene.eos;
        // Equation of state, and the viscosity where it does not depend on shear.
        let constant_nu = (!feat.shear_in_step).then(|| scene.viscosity.nu(0.0));
        ws.p.par_iter_mut()
            .zip(ws.mu.par_iter_mut())
            .zip(ws.rho_pred.par_iter())
            .with_min_len(4096)
            .for_each(|((p, mu), &rho)| {
                *p = eos.pressure(rho);
                if let Some(nu) = constant_nu {
                    *mu = rho * nu;
                }
            });
        let ctx = StepContext {
            kernel: self.kernel,
            grid: &self.grid,
            fluid_start: &self.fluid_cells.start,
            boundary_start: &self.boundary_cells.start,
            wrap,
            body_force: scene.body_force,
            density_diffusion: scene.density_diffusion * self.kernel.h() * scene.eos.sound_speed(),
            repulsion: if scene.wall_repulsion {
                (4.0 * scene.u_ref * scene.u_ref, scene.dx)
            } else {
                (0.0, 0.0)
            },
            artificial_stress: match scene.artificial_stress {
                Some(a) => (1.0 / self.kernel.w(scene.dx), a.n),
                None => (0.0, 0),
            },
            artificial_viscosity: match scene.artificial_viscosity {
                Some((alpha, beta)) => (alpha * scene.eos.sound_speed(), beta),
                None => (0.0, 0.0),
            },
        };
        if self.inflow.is_some() {
            // The buffer's pressure (and density) from the fluid in front of it.
            ws.tmp_r.resize(ws.p.len(), 0.0);
            let kinds = &self.fluid.kind;
            passes::inflow::extrapolate_pressure(
                &ctx,
                &ws.pos_new,
                kinds,
                &ws.p,
                &eos,
                &mut ws.tmp_r,
                &mut ws.rho_pred,
            );
            std::mem::swap(&mut ws.p, &mut ws.tmp_r);
        }
        let t_eos = clock.elapsed();
        if feat.walls {
            let near = FluidNear {
                pos: &ws.pos_new,
                vel: &ws.vel_pred,
                rho: &ws.rho_pred,
                p: &ws.p,
            };
            let out = WallState {
                p: &mut ws.wall_p,
                rho: &mut ws.wall_rho,
                v_ghost: &mut ws.wall_v,
                wsum: &mut ws.wall_wsum,
            };
            let fluid_near = &ws.fluid_near;
            let pos = &self.boundary.pos;
            let p_min = if scene.wall_tension { Real::MIN } else { 0.0 };
            boundary::extrapolate(
                &ctx,
                &near,
                fluid_near,
                pos,
                &eos,
                scene.no_slip,
                p_min,
                out,
            );
        }
        let wall = WallView {
            pos: &self.boundary.pos,
            p: &ws.wall_p,
            rho: &ws.wall_rho,
            v_ghost: &ws.wall_v,
            tau: &[],
            volume: self.boundary.volume,
            kind: &self.boundary.kind,
        };
        let t_walls = clock.elapsed();
        if feat.shear_in_step {
            let fluid = FluidView {
                pos: &ws.pos_new,
                vel: &ws.vel_pred,
                rho: &ws.rho_pred,
                mass: &self.fluid.mass,
                p: &ws.p,
                mu: &[],
                tau: &[],
                art: &[],
            };
            let out = ShearState {
                gdot: &mut ws.gdot,
                mu: &mut ws.mu,
                tau: &mut ws.tau,
            };
            velocity_gradient::compute(&ctx, &fluid, &wall, &scene.viscosity, out);
        }
        if let Some(a) = scene.artificial_stress {
            passes::artificial_stress::compute(&a, &ws.p, &ws.tau, &ws.rho_pred, &mut ws.art);
        }
        if feat.stress && feat.walls {
            boundary::extrapolate_stress(
                &ctx,
                &ws.pos_new,
                &ws.tau,
                &self.boundary.pos,
                &ws.wall_wsum,
                &mut ws.wall_tau,
            );
        }
        let wall = WallView {
            pos: &self.boundary.pos,
            p: &ws.wall_p,
            rho: &ws.wall_rho,
            v_ghost: &ws.wall_v,
            tau: &ws.wall_tau,
            volume: self.boundary.volume,
            kind: &self.boundary.kind,
        };
        let fluid = FluidView {
            pos: &ws.pos_new,
            vel: &ws.vel_pred,
            rho: &ws.rho_pred,
            mass: &self.fluid.mass,
            p: &ws.p,
            mu: &ws.mu,
            tau: &ws.tau,
            art: &ws.art,
        };
        let t_shear = clock.elapsed();
        let (acc, drho) = (&mut ws.acc_new, &mut ws.drho_new);
        let consistent = scene.pressure_form == PressureForm::Consistent;
        let diffusion = scene.density_diffusion > 0.0;
        // One monomorphised pair loop per combination of terms: a pair pays only for its own.
        // The consistent pressure form is for confined flow, without the free-surface terms.
        let av = scene.artificial_viscosity.is_some();
        macro_rules! call {
            ($c:literal, $s:ident, $d:literal, $a:literal, $v:literal) => {
                momentum::rates::<W, $c, $s, $d, $a, $v>(&ctx, &fluid, &wall, acc, drho)
            };
        }
        macro_rules! confined {
            ($c:literal, $s:ident, $d:literal) => {
                call!($c, $s, $d, false, false)
            };
        }
        // Turns run-time flags into compile-time parameters, one branch per flag.
        macro_rules! pick {
            ($f:ident [$($done:tt),*]) => { $f!($($done),*) };
            ($f:ident [$($done:tt),*] $b:expr $(, $rest:expr)*) => {
                if $b { pick!($f [$($done,)* true] $($rest),*) }
                else { pick!($f [$($done,)* false] $($rest),*) }
            };
        }
        // The viscous form as the next compile-time parameter, then the flags.
        use momentum::visc::{CENTRAL, MORRIS, STRESS};
        macro_rules! form {
            ($f:ident [$($done:tt),*] $($rest:expr),*) => {
                match scene.viscous_form {
                    ViscousForm::Morris => pick!($f [$($done,)* MORRIS] $($rest),*),
                    ViscousForm::Central => pick!($f [$($done,)* CENTRAL] $($rest),*),
                    ViscousForm::Stress => pick!($f [$($done,)* STRESS] $($rest),*),
                }
            };
        }
        if consistent {
            form!(confined [true] diffusion)
        } else {
            form!(call [false] diffusion, feat.artificial_stress, av)
        }
        let t_momentum = clock.elapsed();
        if feat.xsph {
            passes::xsph::compute(&ctx, &fluid, &self.fluid.kind, scene.xsph, &mut ws.xsph);
        }
        let t = &mut self.times;
        t.eos += t_eos;
        t.walls += t_walls - t_eos;
        t.shear += t_shear - t_walls;
        t.momentum += t_momentum - t_shear;
        t.other += clock.elapsed() - t_momentum;
    }

    fn update_dt(&mut self) {
        let (dt, limit) = stable_dt(
            &self.scene.time_step,
            self.kernel.h(),
            self.scene.eos.sound_speed(),
            self.stats.v_max,
            self.scene.viscosity.nu_max() * self.scene.viscous_form.fastest_decay(),
            self.stats.a_max,
        );
        self.dt = dt;
        self.limit = limit;
    }

    fn unstable(
        &self,
        i: usize,
        quantity: crate::error::Quantity,
        value: Real,
        dt: Real,
    ) -> SolverError {
        let rule = match quantity {
            crate::error::Quantity::Density => format!(
                "|rho/rho0 - 1| must stay below stability.max_density_error = {}",
                self.scene.max_density_error
            ),
            crate::error::Quantity::Escaped => format!(
                "fluid must stay within the domain {:?} .. {:?} m, the geometry's bounding box \
                 with its wall layers: it went through a wall",
                self.domain.lo.as_slice(),
                self.domain.hi.as_slice()
            ),
            _ => "not a finite number".into(),
        };
        SolverError::Unstable {
            step: self.steps + 1,
            time: self.time + dt,
            id: self.fluid.id[i],
            position: self.fluid.pos[i],
            quantity,
            value,
            rule,
            last_good_step: self.steps,
        }
    }

    /// Recomputes shear rate and viscosity for the current state, for output, when the step
    /// does not compute them itself (a Newtonian scene with the Morris viscous form).
    pub fn refresh_shear_rate(&mut self) {
        if self.features.shear_in_step {
            return;
        }
        match self.wrap {
            WrapKind::None => self.refresh_with(NoWrap),
            WrapKind::Periodic(w) => self.refresh_with(w),
        }
    }

    fn refresh_with<W: Wrap>(&mut self, wrap: W) {
        let ws = &mut self.ws;
        let ctx = StepContext {
            body_force: self.scene.body_force,
            ..StepContext::neighbours_only(
                self.kernel,
                &self.grid,
                &self.fluid_cells.start,
                &self.boundary_cells.start,
                wrap,
            )
        };
        let wall = WallView {
            pos: &self.boundary.pos,
            p: &ws.wall_p,
            rho: &ws.wall_rho,
            v_ghost: &ws.wall_v,
            tau: &[],
            volume: self.boundary.volume,
            kind: &self.boundary.kind,
        };
        let fluid = FluidView {
            pos: &self.fluid.pos,
            vel: &self.fluid.vel,
            rho: &self.fluid.rho,
            mass: &self.fluid.mass,
            p: &ws.p,
            mu: &[],
            tau: &[],
            art: &[],
        };
        let out = ShearState {
            gdot: &mut ws.gdot,
            mu: &mut ws.mu,
            tau: &mut [],
        };
        velocity_gradient::compute(&ctx, &fluid, &wall, &self.scene.viscosity, out);
    }

    /// Mean number of neighbours (fluid and boundary, within the kernel support) per fluid particle.
    pub fn mean_neighbours(&self) -> Real {
        match self.wrap {
            WrapKind::None => self.mean_neighbours_with(NoWrap),
            WrapKind::Periodic(w) => self.mean_neighbours_with(w),
        }
    }

    fn mean_neighbours_with<W: Wrap>(&self, wrap: W) -> Real {
        if self.fluid.is_empty() {
            return 0.0;
        }
        let s2 = self.kernel.support() * self.kernel.support();
        let total: usize = (0..self.fluid.len())
            .into_par_iter()
            .map(|a| {
                let xa = self.fluid.pos[a];
                let st = self.grid.stencil_around(&xa);
                let mut n = 0;
                for_each_neighbour(
                    wrap,
                    &xa,
                    &st,
                    &self.fluid_cells.start,
                    &self.fluid.pos,
                    s2,
                    |_, _, _| n += 1,
                );
                for_each_neighbour(
                    wrap,
                    &xa,
                    &st,
                    &self.boundary_cells.start,
                    &self.boundary.pos,
                    s2,
                    |_, _, _| n += 1,
                );
                n
            })
            .sum();
        total as Real / self.fluid.len() as Real
    }

    /// Every cavity node of the mesher, m (the nodes of the fill-time map).
    pub fn cavity_nodes(&self) -> &[Vec3] {
        &self.cavity_nodes
    }

    /// Mass of the melt in the cavity (fluid particles, without the inflow buffer), kg.
    pub fn melt_mass(&self) -> f64 {
        let f = &self.fluid;
        f.mass
            .iter()
            .zip(&f.kind)
            .filter(|(_, &k)| k == kind::FLUID)
            .map(|(&m, _)| m as f64)
            .sum()
    }

    /// Mass (kg), momentum (kg m/s) and potential energy in the body force (J, zero at the
    /// origin) of the melt (fluid particles, not an inflow buffer): the conserved quantities
    /// whose drift a long run measures.
    pub fn totals(&self) -> Totals {
        let f = &self.fluid;
        let g = self.scene.body_force;
        let mut t = Totals::default();
        for i in (0..f.len()).filter(|&i| f.kind[i] == kind::FLUID) {
            let m = f.mass[i] as f64;
            t.mass += m;
            for a in 0..3 {
                t.momentum[a] += m * f.vel[i][a] as f64;
                t.potential_energy -= m * (g[a] * f.pos[i][a]) as f64;
            }
        }
        t
    }

    /// Inflow buffer particles released into the cavity so far.
    pub fn released(&self) -> u64 {
        self.inflow.as_ref().map_or(0, |i| i.released)
    }

    /// The gate's centre and inward unit normal, for a filling scene.
    pub fn gate(&self) -> Option<(Vec3, Vec3)> {
        self.inflow.as_ref().map(|i| (i.centre, i.normal))
    }

    /// Shepard sum `sum_b (m_b/rho_b) W(x - x_b)` of the fluid particles (not the inflow
    /// buffer) at a point: 1 inside the fluid, 0 away from it.
    pub fn fluid_shepard(&self, x: &Vec3) -> Real {
        let k = self.kernel;
        let s2 = k.support() * k.support();
        let st = self.grid.stencil_around(x);
        let f = &self.fluid;
        let mut sum = 0.0;
        let mut add = |b: usize, r2: Real| {
            if f.kind[b] == kind::FLUID {
                sum += f.mass[b] / f.rho[b] * k.w(r2.sqrt());
            }
        };
        let start = &self.fluid_cells.start;
        match self.wrap {
            WrapKind::None => {
                for_each_neighbour(NoWrap, x, &st, start, &f.pos, s2, |b, _, r2| add(b, r2))
            }
            WrapKind::Periodic(w) => {
                for_each_neighbour(w, x, &st, start, &f.pos, s2, |b, _, r2| add(b, r2))
            }
        }
        sum
    }

    /// The free-surface flag of each fluid particle: its kernel sum over fluid and boundary
    /// neighbours, `sum_b V_b W_ab` (itself included), is below 0.85 (1 inside the fluid, about
    /// 0.5 at a flat surface, for h = dx).
    pub fn free_surface(&self) -> Vec<u8> {
        match self.wrap {
            WrapKind::None => self.free_surface_with(NoWrap),
            WrapKind::Periodic(w) => self.free_surface_with(w),
        }
    }

    fn free_surface_with<W: Wrap>(&self, wrap: W) -> Vec<u8> {
        let k = self.kernel;
        let s2 = k.support() * k.support();
        let f = &self.fluid;
        let b = &self.boundary;
        let indexed = self.fluid_cells.start.last().copied().unwrap_or(0) as usize;
        (0..f.len())
            .into_par_iter()
            .map(|a| {
                if a >= indexed {
                    return 0; // released this step, not in the cell list yet: at the gate
                }
                let xa = f.pos[a];
                let st = self.grid.stencil_around(&xa);
                let mut sum = f.mass[a] / f.rho[a] * k.w(0.0);
                for_each_neighbour(
                    wrap,
                    &xa,
                    &st,
                    &self.fluid_cells.start,
                    &f.pos,
                    s2,
                    |j, _, r2| sum += f.mass[j] / f.rho[j] * k.w(r2.sqrt()),
                );
                for_each_neighbour(
                    wrap,
                    &xa,
                    &st,
                    &self.boundary_cells.start,
                    &b.pos,
                    s2,
                    |_, _, r2| sum += b.volume * k.w(r2.sqrt()),
                );
                u8::from(sum < 0.85)
            })
            .collect()
    }

    /// The scene being run.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }
    /// The fluid particles (cell-sorted; use `id` for identity).
    pub fn fluid(&self) -> &FluidSet {
        &self.fluid
    }
    /// The boundary particles.
    pub fn boundary(&self) -> &BoundarySet {
        &self.boundary
    }
    /// Simulated time, s.
    pub fn time(&self) -> Real {
        self.time
    }
    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// The next time step, s, and the limit that sets it.
    pub fn next_dt(&self) -> (Real, Limit) {
        (self.dt, self.limit)
    }
    /// Figures of the current state.
    pub fn stats(&self) -> StepStats {
        self.stats
    }
    /// Heap memory held by the particle arrays, the step's workspace and the cell lists, bytes
    /// (the cavity nodes of the fill-time map included).
    pub fn memory_bytes(&self) -> usize {
        fn b<T>(v: &Vec<T>) -> usize {
            v.capacity() * std::mem::size_of::<T>()
        }
        let (f, w, ws) = (&self.fluid, &self.boundary, &self.ws);
        let fluid = b(&f.pos) + b(&f.vel) + b(&f.rho) + b(&f.mass) + b(&f.id) + b(&f.kind);
        let boundary = b(&w.pos) + b(&w.normal) + b(&w.distance) + b(&w.kind) + b(&w.id);
        let vectors = [
            &ws.pos_new,
            &ws.vel_pred,
            &ws.acc,
            &ws.acc_new,
            &ws.xsph,
            &ws.shift,
            &ws.wall_v,
            &ws.tmp_v,
        ];
        let scalars = [
            &ws.rho_pred,
            &ws.drho,
            &ws.drho_new,
            &ws.p,
            &ws.mu,
            &ws.gdot,
            &ws.wall_p,
            &ws.wall_rho,
            &ws.wall_wsum,
            &ws.tmp_r,
        ];
        let work = vectors.iter().map(|v| b(v)).sum::<usize>()
            + scalars.iter().map(|v| b(v)).sum::<usize>()
            + b(&ws.tau)
            + b(&ws.art)
            + b(&ws.wall_tau)
            + b(&ws.tmp_u)
            + b(&ws.tmp_k)
            + b(&ws.fluid_near);
        fluid
            + boundary
            + work
            + self.fluid_cells.bytes()
            + self.boundary_cells.bytes()
            + b(&self.cavity_nodes)
    }
    /// Wall time spent in each part of the step so far.
    pub fn pass_times(&self) -> PassTimes {
        self.times
    }
    /// Which optional passes the step runs.
    pub fn features(&self) -> Features {
        self.features
    }
    /// Turns off what the per-scene pipeline saves, for benchmarks that measure the saving:
    /// `shear`, the shear rate (velocity-gradient pass) every step even where the viscosity
    /// does not depend on it; `far_boundary`, the wall pass for every boundary particle, near
    /// fluid or not. The results are the same; only the cost changes.
    pub fn without_savings(&mut self, shear: bool, far_boundary: bool) {
        if shear && !self.features.shear_in_step {
            self.features.shear_in_step = true;
            self.ws.gdot.resize(self.fluid.len(), 0.0);
        }
        if far_boundary {
            self.features.skip_far_boundary = false;
            self.ws.fluid_near.clear();
        }
    }
    /// The smoothing kernel.
    pub fn kernel(&self) -> &QuinticSpline {
        &self.kernel
    }
    /// Shear rate of each fluid particle at the last evaluation (see [`Self::refresh_shear_rate`]), 1/s.
    pub fn shear_rate(&self) -> &[Real] {
        &self.ws.gdot
    }
    /// Dynamic viscosity of each fluid particle at the last evaluation, Pa s.
    pub fn dynamic_viscosity(&self) -> &[Real] {
        &self.ws.mu
    }
    /// Extrapolated pressure of each boundary particle at the last evaluation, Pa.
    pub fn wall_pressure(&self) -> &[Real] {
        &self.ws.wall_p
    }
    /// Density of each boundary particle at the last evaluation, kg/m^3.
    pub fn wall_density(&self) -> &[Real] {
        &self.ws.wall_rho
    }
    /// Number of boundary particles with fluid within their support at the last evaluation.
    pub fn active_boundary(&self) -> usize {
        self.ws.wall_wsum.iter().filter(|&&w| w > 0.0).count()
    }
    /// The equation of state.
    pub fn eos(&self) -> EquationOfState {
        self.scene.eos
    }
    /// The viscosity law.
    pub fn viscosity(&self) -> ViscosityModel {
        self.scene.viscosity
    }
    /// Whether `field` needs the shear rate pass at output time.
    pub fn needs_shear_refresh(&self, fields: &[Field]) -> bool {
        !self.features.shear_in_step
            && (fields.contains(&Field::ShearRate) || fields.contains(&Field::Viscosity))
    }
}
