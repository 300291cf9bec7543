//! The implicit step's stages (docs/method.md, section 20): what each of its passes does to the
//! arrays, and the scratch they keep between steps. The equations are in
//! [`crate::passes::implicit_viscosity`] and [`crate::passes::pressure_poisson`], the solvers in
//! [`crate::krylov`].

use super::Simulation;
use crate::error::SolverError;
use crate::integrate;
use crate::krylov::{self, Space, Stop};
use crate::math::{Real, Vec3};
use crate::neighbors::Wrap;
use crate::particles::kind;
use crate::passes::boundary::NoSlip;
use crate::passes::implicit_viscosity::{self as visc, Fluid, Operator, Walls};
use crate::passes::neighbour_list::{Factors, PairList};
use crate::passes::pressure_poisson::{self as ppe, role};
use crate::passes::{velocity_gradient, wall_contact, StepContext};
use crate::scene::{ImplicitSettings, Preconditioner};
use crate::two_level::{self, TwoLevel};
use rayon::prelude::*;

/// The nearest a fluid particle is taken to be to the mold surface, in particle spacings, in
/// the shear rate of a shear-thinning melt: half a spacing, where a lattice's first layer
/// sits. The viscous solve takes particles as near as [`visc::MIRROR_NEAREST`]; in the shear
/// rate, a particle at the front rolled that close to a wall saw a wall shear four times the
/// first layer's, the melt thinned there to nothing, and the PP thin plate blew up at 6 %
/// full (docs/method.md, section 20).
pub const SHEAR_NEAREST: Real = 0.5;

/// Which Krylov method solves the viscous predictor: set by the walls' no-slip treatment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ViscousSolver {
    /// Conjugate gradients: zero wall velocity, a symmetric system.
    Cg,
    /// BiCGStab: the ghost velocity inside the product, a non-symmetric system.
    BiCgStab,
}

impl ViscousSolver {
    /// `"cg"` or `"bicgstab"`.
    pub fn name(self) -> &'static str {
        match self {
            ViscousSolver::Cg => "cg",
            ViscousSolver::BiCgStab => "bicgstab",
        }
    }
}

/// Iteration counts and final residuals of the implicit solves over a run of steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolveFigures {
    /// Steps counted.
    pub steps: u64,
    /// Viscous solve: iterations summed over the steps, the most in one step, the residuals
    /// summed, the largest.
    pub viscous_iterations: u64,
    /// The most iterations of one viscous solve.
    pub viscous_max: u32,
    /// Sum of the viscous solves' final relative residuals.
    pub viscous_residual_sum: f64,
    /// The largest final relative residual of a viscous solve.
    pub viscous_residual_max: f64,
    /// Pressure solve: iterations summed over the steps.
    pub pressure_iterations: u64,
    /// The most iterations of one pressure solve.
    pub pressure_max: u32,
    /// Sum of the pressure solves' final relative residuals.
    pub pressure_residual_sum: f64,
    /// The largest final relative residual of a pressure solve.
    pub pressure_residual_max: f64,
    /// Iterations of the solves that take the density part out of the pressure (free-surface
    /// scenes), summed over the steps.
    pub density_iterations: u64,
    /// Iterations of the coarse solves inside the pressure solves' two-level preconditioner
    /// ([`crate::two_level`]), summed over the steps.
    #[serde(default)]
    pub coarse_iterations: u64,
}

impl SolveFigures {
    fn add(
        &mut self,
        viscous: &krylov::Report,
        pressure: &krylov::Report,
        density: &krylov::Report,
        coarse: u64,
    ) {
        self.steps += 1;
        self.coarse_iterations += coarse;
        self.density_iterations += density.iterations as u64;
        self.viscous_iterations += viscous.iterations as u64;
        self.viscous_max = self.viscous_max.max(viscous.iterations);
        self.viscous_residual_sum += viscous.residual as f64;
        self.viscous_residual_max = self.viscous_residual_max.max(viscous.residual as f64);
        self.pressure_iterations += pressure.iterations as u64;
        self.pressure_max = self.pressure_max.max(pressure.iterations);
        self.pressure_residual_sum += pressure.residual as f64;
        self.pressure_residual_max = self.pressure_residual_max.max(pressure.residual as f64);
    }

    /// Mean iterations of a viscous solve.
    pub fn viscous_mean(&self) -> f64 {
        self.viscous_iterations as f64 / self.steps.max(1) as f64
    }
    /// Mean final relative residual of a viscous solve.
    pub fn viscous_residual_mean(&self) -> f64 {
        self.viscous_residual_sum / self.steps.max(1) as f64
    }
    /// Mean iterations of a pressure solve.
    pub fn pressure_mean(&self) -> f64 {
        self.pressure_iterations as f64 / self.steps.max(1) as f64
    }
    /// Mean final relative residual of a pressure solve.
    pub fn pressure_residual_mean(&self) -> f64 {
        self.pressure_residual_sum / self.steps.max(1) as f64
    }
}

/// The implicit step's figures: since the last frame, and over the run.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolveLog {
    /// The steps since [`Simulation::start_frame_window`].
    pub frame: SolveFigures,
    /// Every step of the run.
    pub total: SolveFigures,
    /// The viscous solver.
    pub viscous_solver: Option<ViscousSolver>,
    /// Fluid-fluid pairs of the last neighbour list.
    pub fluid_pairs: usize,
    /// Aggregates of the last step's two-level preconditioner (0: Jacobi alone).
    #[serde(default)]
    pub aggregates: usize,
    /// Fluid-wall pairs of the last neighbour list.
    pub wall_pairs: usize,
    /// Steps whose pressure kept the density part of its increment (its solve did not
    /// converge).
    pub density_fallbacks: u64,
    /// Particles put back on a wall's surface after an advection, summed over the steps
    /// ([`crate::passes::wall_contact`]).
    pub wall_contacts: u64,
}

/// What the implicit step keeps: its settings, the step's neighbour lists and coefficients,
/// the solvers' scratch, the warm start and the pressure increment. Allocated once; the arrays
/// grow to their size in the first step and are reused.
pub(super) struct Implicit {
    settings: ImplicitSettings,
    solver: ViscousSolver,
    fluid: PairList,
    wall: PairList,
    /// Whether the walls' no-slip is the mirrored velocity ([`NoSlip::Mirror`]).
    mirror: bool,
    /// With mirrored walls, each wall pair's `1 + d_w / d_a` ([`visc::mirror_factors`]).
    mirror_factor: Vec<Real>,
    /// Rows: boundary particles; their fluid neighbours with the ghost weights.
    ghost: PairList,
    ghost_sum: Vec<Real>,
    ghost_v: Vec<Vec3>,
    cf: Vec<Real>,
    cw: Vec<Real>,
    cp: Vec<Real>,
    dinv_v: Vec<Real>,
    dinv_p: Vec<Real>,
    rhs: Vec<Vec3>,
    source: Vec<Real>,
    /// The divergence of `v*`, 1/s.
    div: Vec<Real>,
    /// The part of the start's pressure the solve takes on whole (`theta p`, [`ppe::whole_share`]), Pa.
    whole: Vec<Real>,
    /// `V = v* + dt G whole / rho`, the velocity the pressure form projects, m/s.
    vel_whole: Vec<Vec3>,
    /// The divergence of `V`, 1/s.
    div_whole: Vec<Real>,
    /// The projection's increment, Pa: the pressure equation's solution, less the whole part.
    pub dp: Vec<Real>,
    /// The pressure's increment over the step, Pa: `dp`, less `mu div v*` in the rotational
    /// form.
    p_increment: Vec<Real>,
    /// The viscous velocity change `v* - v^n` of the last committed step (the warm start).
    pub dv_prev: Vec<Vec3>,
    /// The pressure increment of the last committed step (the pressure solve's warm start).
    pub dp_prev: Vec<Real>,
    /// Whether the scene has a free surface or an inflow: the particles then have roles.
    free_surface: bool,
    /// Whether the density part of the increment stays in the pressure
    /// ([`density_in_pressure`]).
    density_in_pressure: bool,
    /// The role of each fluid particle ([`ppe::role`]; empty without a free surface).
    role: Vec<u8>,
    /// Surface particles this step.
    surface: usize,
    /// Scratch of the search for interior particles cut off from the surface.
    queue: Vec<u32>,
    /// Kernel sum `sum_b V_b W_ab` of each particle this step (1 in an unstrained bulk).
    kernel_sum: Vec<Real>,
    /// The compression each particle's increment undoes this step (the source's density
    /// part), dimensionless.
    q: Vec<Real>,
    /// The displacement the density part of the increment makes this step in a runny melt
    /// (the pressure form), m: applied to the positions, not carried in the velocity.
    shove: Vec<Vec3>,
    /// Whether `shove` holds this step's displacement.
    shoved: bool,

    /// The solve of the density part of the increment.
    density: krylov::Report,
    /// Scratch for the extrapolations, one per particle.
    scratch: Vec<Real>,
    dv_new: Vec<Vec3>,
    space_v: Space<Vec3>,
    space_p: Space<Real>,
    /// The pressure solves' coarse level (with a free surface).
    two_level: TwoLevel,
    partial: Vec<Real>,
    viscous: krylov::Report,
    pressure: krylov::Report,
    /// Figures of the solves.
    pub log: SolveLog,
}

impl Implicit {
    /// The state of a scene with `n` fluid particles.
    pub fn new(
        settings: ImplicitSettings,
        no_slip: NoSlip,
        (free_surface, density_in_pressure): (bool, bool),
        n: usize,
    ) -> Self {
        let solver = if no_slip == NoSlip::Ghost {
            ViscousSolver::BiCgStab
        } else {
            ViscousSolver::Cg
        };
        Self {
            settings,
            solver,
            fluid: PairList::default(),
            wall: PairList::default(),
            mirror: no_slip == NoSlip::Mirror,
            mirror_factor: Vec::new(),
            ghost: PairList::default(),
            ghost_sum: Vec::new(),
            ghost_v: Vec::new(),
            cf: Vec::new(),
            cw: Vec::new(),
            cp: Vec::new(),
            dinv_v: Vec::new(),
            dinv_p: Vec::new(),
            rhs: vec![Vec3::zeros(); n],
            source: vec![0.0; n],
            div: vec![0.0; n],
            whole: vec![0.0; n],
            vel_whole: vec![Vec3::zeros(); n],
            div_whole: vec![0.0; n],
            dp: vec![0.0; n],
            p_increment: vec![0.0; n],
            dv_prev: vec![Vec3::zeros(); n],
            dp_prev: vec![0.0; n],

            free_surface,
            density_in_pressure,
            role: Vec::new(),
            surface: 0,
            kernel_sum: Vec::new(),
            queue: Vec::new(),
            q: vec![0.0; n],
            shove: vec![Vec3::zeros(); n],
            shoved: false,

            density: krylov::Report::default(),
            scratch: vec![0.0; n],
            dv_new: vec![Vec3::zeros(); n],
            space_v: Space::default(),
            space_p: Space::default(),
            two_level: TwoLevel::default(),
            partial: Vec::new(),
            viscous: krylov::Report::default(),
            pressure: krylov::Report::default(),
            log: SolveLog {
                viscous_solver: Some(solver),
                ..Default::default()
            },
        }
    }

    /// Heap memory held, bytes.
    pub fn bytes(&self) -> usize {
        fn b<T>(v: &Vec<T>) -> usize {
            v.capacity() * std::mem::size_of::<T>()
        }
        self.fluid.bytes()
            + self.wall.bytes()
            + self.ghost.bytes()
            + b(&self.mirror_factor)
            + b(&self.ghost_sum)
            + b(&self.ghost_v)
            + b(&self.cf)
            + b(&self.cw)
            + b(&self.cp)
            + b(&self.dinv_v)
            + b(&self.dinv_p)
            + b(&self.rhs)
            + b(&self.source)
            + b(&self.div)
            + b(&self.whole)
            + b(&self.vel_whole)
            + b(&self.div_whole)
            + b(&self.shove)
            + b(&self.dp)
            + b(&self.p_increment)
            + b(&self.dv_prev)
            + b(&self.dp_prev)
            + b(&self.role)
            + b(&self.kernel_sum)
            + b(&self.q)
            + b(&self.scratch)
            + b(&self.dv_new)
            + self.space_v.bytes()
            + self.space_p.bytes()
            + self.two_level.bytes()
    }
}

/// What the implicit step carries from one step to the next, for a checkpoint: the warm
/// starts, the pressure increment, the roles and the figures (the pair lists and the solvers'
/// spaces are rebuilt every step).
#[derive(serde::Serialize, serde::Deserialize)]
pub(super) struct ImplicitCarry {
    rhs: Vec<Vec3>,
    source: Vec<Real>,
    div: Vec<Real>,
    dp: Vec<Real>,
    p_increment: Vec<Real>,
    dv_prev: Vec<Vec3>,
    dp_prev: Vec<Real>,
    role: Vec<u8>,
    surface: usize,
    kernel_sum: Vec<Real>,
    q: Vec<Real>,
    scratch: Vec<Real>,
    dv_new: Vec<Vec3>,
    reports: [krylov::Report; 3],
    log: SolveLog,
}

impl Implicit {
    /// What a checkpoint keeps of the implicit step.
    pub fn carry(&self) -> ImplicitCarry {
        ImplicitCarry {
            rhs: self.rhs.clone(),
            source: self.source.clone(),
            div: self.div.clone(),
            dp: self.dp.clone(),
            p_increment: self.p_increment.clone(),
            dv_prev: self.dv_prev.clone(),
            dp_prev: self.dp_prev.clone(),
            role: self.role.clone(),
            surface: self.surface,
            kernel_sum: self.kernel_sum.clone(),
            q: self.q.clone(),
            scratch: self.scratch.clone(),
            dv_new: self.dv_new.clone(),
            reports: [self.viscous, self.pressure, self.density],
            log: self.log,
        }
    }

    /// Takes back what [`Self::carry`] kept, for `n` fluid particles.
    pub fn restore(&mut self, c: ImplicitCarry, n: usize) {
        self.rhs = c.rhs;
        self.source = c.source;
        self.div = c.div;
        self.dp = c.dp;
        self.p_increment = c.p_increment;
        self.dv_prev = c.dv_prev;
        self.dp_prev = c.dp_prev;
        self.role = c.role;
        self.surface = c.surface;
        self.kernel_sum = c.kernel_sum;
        self.q = c.q;
        self.scratch = c.scratch;
        self.dv_new = c.dv_new;
        [self.viscous, self.pressure, self.density] = c.reports;
        self.log = c.log;
        self.fit(n);
    }
}

impl Implicit {
    /// Sizes the per-particle arrays for `n` fluid particles (an inflow adds particles at the
    /// end; the new ones start with no warm start).
    pub fn fit(&mut self, n: usize) {
        self.rhs.resize(n, Vec3::zeros());
        self.source.resize(n, 0.0);
        self.div.resize(n, 0.0);
        self.whole.resize(n, 0.0);
        self.vel_whole.resize(n, Vec3::zeros());
        self.div_whole.resize(n, 0.0);
        self.dp.resize(n, 0.0);
        self.p_increment.resize(n, 0.0);
        self.dv_prev.resize(n, Vec3::zeros());
        self.dv_new.resize(n, Vec3::zeros());
        self.dp_prev.resize(n, 0.0);

        self.scratch.resize(n, 0.0);
        self.q.resize(n, 0.0);
        self.shove.resize(n, Vec3::zeros());
    }
}

/// The fraction of a particle's compression the pressure solve undoes in one step.
const DENSITY_RATE: Real = 0.1;
/// The least `nu0 / (U h)` (`U` the gate's speed: the inverse of a particle's Reynolds number)
/// at which the density part of the pressure increment stays in the pressure. That part's local
/// pressure, about `rho h^2 e / dt^2`, is `h^2 / (nu dt)` of the viscous stress `mu e / dt` of
/// the motion it makes, about `U h / (CFL nu)` at the step the gate's speed allows: under a
/// thousandth here, it is no noise the pressure has to carry. The strip (20,000 at 4 across,
/// 40,000 at 8) fills with it in; the PP thin plate (about 1,400, less where the melt thins at
/// the walls) blew up with it in at 46 % full, a particle through the wall under a local
/// 146 MPa (docs/method.md, section 20). Decided from the step's own length instead, the strip's
/// end of fill flipped between the two as its front sped up at the end wall.
const DENSITY_IN_PRESSURE_VISCOUS_NUMBER: Real = 4000.0;

/// The scene's viscous number `nu0 / (U h)`, `U` the gate's speed: the inverse of a particle's
/// Reynolds number, one figure for the scene (smoothing length `h`) so that what it decides
/// does not change with the step. `None` without a gate (a body-force flow has no speed given).
pub(super) fn viscous_number(scene: &crate::scene::Scene, h: Real) -> Option<Real> {
    let nu0 = scene.material.viscosity.nu_max();
    let inflow = scene.process.inflow.as_ref()?;
    Some(nu0 / (inflow.speed * h))
}

/// Whether the density part of the pressure increment stays in the pressure
/// ([`DENSITY_IN_PRESSURE_VISCOUS_NUMBER`]).
pub(super) fn density_in_pressure(scene: &crate::scene::Scene, h: Real) -> bool {
    viscous_number(scene, h).is_some_and(|v| v >= DENSITY_IN_PRESSURE_VISCOUS_NUMBER)
}

/// The least viscous number ([`viscous_number`]) at which a shear-thinning melt's shear rate
/// takes the mirrored wall velocity of the viscous solve ([`Simulation::mirrored_shear`]) when
/// the scene's walls are mirrored. Below it the shear rate takes Adami's ghost velocity: the
/// thin plate with the paper's runny Cross melt (2) tracked the injected volume to 2.8 % with
/// the mirrored one at 30 ms, 0.5 % with the ghost one. The PP melt (1,440 on the thin plate, 14,000 and
/// 29,000 on the strip at 4 and 8 across) and the pipes (no gate) fill and converge better
/// with the mirrored one (docs/method.md, section 20).
const MIRRORED_SHEAR_VISCOUS_NUMBER: Real = 100.0;

/// Whether a shear-thinning melt's shear rate takes the mirrored wall velocity
/// ([`MIRRORED_SHEAR_VISCOUS_NUMBER`]); a body-force flow without a gate does.
pub(super) fn mirrored_shear(scene: &crate::scene::Scene, h: Real) -> bool {
    scene.method.no_slip == NoSlip::Mirror
        && viscous_number(scene, h).is_none_or(|v| v >= MIRRORED_SHEAR_VISCOUS_NUMBER)
}
/// Relative residual at which the solve of the density part stops (or the scene's tolerance,
/// if looser): a correction of a tenth of the compression a step, it needs no more, and at
/// 1e-6 it took more iterations than the pressure solve.
const DENSITY_TOLERANCE: Real = 1e-3;
/// Most iterations of the solve that takes the density part out of the pressure increment.
const DENSITY_MAX_ITERATIONS: u32 = 500;

impl Simulation {
    /// The state the step evaluates at is the committed one: copied into the arrays the shared
    /// passes (the wall pass) read, and, for a Newtonian melt (`nu`), the viscosity
    /// `mu = rho nu` (a shear-thinning one gets it from the velocity-gradient pass).
    pub(super) fn implicit_state(&mut self, nu: Option<Real>) {
        let (f, ws) = (&self.fluid, &mut self.ws);
        ws.pos_new.copy_from_slice(&f.pos);
        ws.vel_pred.copy_from_slice(&f.vel);
        ws.rho_pred.copy_from_slice(&f.rho);
        if let Some(nu) = nu {
            ws.mu
                .par_iter_mut()
                .zip(f.rho.par_iter())
                .with_min_len(4096)
                .for_each(|(mu, &rho)| *mu = rho * nu);
        }
    }

    /// The step's neighbour lists: fluid-fluid and fluid-wall pairs, and (ghost walls) each
    /// boundary particle's fluid neighbours with their ghost weights.
    pub(super) fn neighbour_list<W: Wrap>(&mut self, wrap: W) {
        let ctx: StepContext<'_, W> = StepContext::neighbours_only(
            self.kernel,
            &self.grid,
            &self.fluid_cells.start,
            &self.boundary_cells.start,
            wrap,
        );
        let imp = self.implicit.as_deref_mut().expect("an implicit scene");
        let (pos, n) = (&self.fluid.pos, self.fluid.len());
        let bpos = &self.boundary.pos;
        let ghost = imp.solver == ViscousSolver::BiCgStab;
        // With a free surface, the kernel values give the kernel sums that find it and the
        // Shepard weights of the buffer's pressure.
        let fluid = Factors {
            lap_grad: true,
            w: imp.free_surface,
        };
        imp.fluid
            .build(&ctx, n, |a| pos[a], |_| true, ctx.fluid_start, pos, fluid);
        // With ghost walls, the wall pairs' kernel values give each particle's own weight in
        // the ghost average (the Jacobi diagonal).
        let wall = Factors {
            lap_grad: true,
            w: ghost || imp.free_surface,
        };
        imp.wall.build(
            &ctx,
            n,
            |a| pos[a],
            |_| true,
            ctx.boundary_start,
            bpos,
            wall,
        );
        if imp.mirror {
            let (normal, distance) = (&self.boundary.normal, &self.boundary.distance);
            visc::mirror_factors(
                &imp.wall,
                self.scene.geometry.dx,
                |a, w| wrap.apply(bpos[w] - pos[a]),
                (normal, distance),
                &mut imp.mirror_factor,
            );
        }
        if ghost {
            let wsum = &self.ws.wall_wsum;
            let w_only = Factors {
                lap_grad: false,
                w: true,
            };
            imp.ghost.build(
                &ctx,
                bpos.len(),
                |w| bpos[w],
                |w| wsum[w] > 0.0,
                ctx.fluid_start,
                pos,
                w_only,
            );
            visc::normalise_ghost(&mut imp.ghost, &mut imp.ghost_sum);
            imp.ghost_v.resize(bpos.len(), Vec3::zeros());
        }
        imp.log.fluid_pairs = imp.fluid.len();
        imp.log.wall_pairs = imp.wall.len();
    }

    /// Shear rate and viscosity of a shear-thinning melt from the step's lists, with the
    /// mirrored wall velocity `-(d_w / d_a) v_a` of each wall pair: the no-slip the viscous
    /// solve holds, where Adami's ghost velocity puts the zero about 0.2 dx behind the surface.
    /// Here the particle is taken at least [`SHEAR_NEAREST`] spacings from the surface.
    pub(super) fn mirrored_shear(&mut self) {
        let (f, ws) = (&self.fluid, &mut self.ws);
        let imp = self.implicit.as_deref().expect("an implicit scene");
        let (vel, factor, wall) = (&f.vel, &imp.mirror_factor, &imp.wall);
        let distance = &self.boundary.distance;
        let inv_nearest = 1.0 / (SHEAR_NEAREST * self.scene.geometry.dx);
        velocity_gradient::from_pairs(
            (&imp.fluid, &imp.wall),
            vel,
            (&f.mass, &f.rho),
            self.boundary.volume,
            |k, a| {
                // `factor - 1 = d_w / d_a`, at most `d_w / (SHEAR_NEAREST dx)`.
                let d_w = distance[wall.index[k] as usize];
                -vel[a] * (factor[k] - 1.0).min(d_w * inv_nearest)
            },
            &self.scene.material.viscosity,
            (&mut ws.gdot, &mut ws.mu),
        );
    }

    /// The role of each particle in the solves: an inflow buffer particle has its velocity
    /// prescribed; a particle whose kernel sum over the melt, the buffer and the walls is low,
    /// with open space on its outward side ([`ppe::roles`]), is at the free surface, where
    /// `p = 0`.
    pub(super) fn solve_roles<W: Wrap>(&mut self, wrap: W) {
        let f = &self.fluid;
        let imp = self.implicit.as_deref_mut().expect("an implicit scene");
        let kinds = &f.kind;
        let pos = &f.pos;
        let scan = ppe::Scan {
            dx: self.scene.geometry.dx,
            to_fluid: |a: usize, b: usize| wrap.apply(pos[b] - pos[a]),
        };
        imp.surface = ppe::roles(
            (&imp.fluid, &imp.wall),
            (&f.mass, &f.rho),
            (self.kernel.w(0.0), self.boundary.volume),
            |a| kind::is_buffer(kinds[a]),
            &scan,
            (&mut imp.role, &mut imp.kernel_sum),
        );
        imp.surface += ppe::close_islands(&imp.fluid, &mut imp.role, &mut imp.queue);
    }

    /// Backward Euler on the viscous term, with the body force and the start's pressure
    /// gradient on the right: `v*` into `vel_pred`.
    pub(super) fn viscous_predictor(&mut self, dt: Real) -> Result<(), SolverError> {
        let body_force = self.pipeline.params.body_force;
        let (f, ws) = (&self.fluid, &mut self.ws);
        let imp = self.implicit.as_deref_mut().expect("an implicit scene");
        let fluid = Fluid {
            vel: &f.vel,
            rho: &f.rho,
            mass: &f.mass,
            p: &ws.p,
            mu: &ws.mu,
        };
        let walls = Walls {
            p: &ws.wall_p,
            rho: &ws.wall_rho,
            volume: self.boundary.volume,
        };
        let lists = (&imp.fluid, &imp.wall);
        let role = &imp.role;
        let prescribed = |a: usize| role.get(a) == Some(&role::PRESCRIBED);
        visc::coefficients(
            dt,
            &fluid,
            &walls,
            lists,
            prescribed,
            &mut imp.cf,
            &mut imp.cw,
        );
        if imp.mirror {
            imp.cw
                .par_iter_mut()
                .zip(imp.mirror_factor.par_iter())
                .with_min_len(4096)
                .for_each(|(c, f)| *c *= f);
        }
        visc::rhs(dt, body_force, &fluid, &walls, lists, &mut imp.rhs);
        let ghost = imp.solver == ViscousSolver::BiCgStab;
        let op = Operator {
            fluid: &imp.fluid,
            wall: &imp.wall,
            ghost: ghost.then_some(&imp.ghost),
            cf: &imp.cf,
            cw: &imp.cw,
        };
        op.inverse_diagonal(&imp.ghost_sum, &mut imp.dinv_v);
        // Warm start: the last step's viscous change on top of the current velocity.
        let x = &mut ws.vel_pred;
        x.par_iter_mut()
            .zip(f.vel.par_iter().zip(imp.dv_prev.par_iter()))
            .with_min_len(4096)
            .for_each(|(x, (v, dv))| *x = v + dv);
        // The buffer's rows are the identity: start from, and solve for, the gate's motion at
        // the step's end.
        if let Some(inf) = &self.inflow {
            let t = self.time + dt;
            x.par_iter_mut()
                .zip(imp.rhs.par_iter_mut())
                .enumerate()
                .with_min_len(4096)
                .filter(|(a, _)| prescribed(*a))
                .for_each(|(a, (x, b))| {
                    *x = inf.normal * inf.speed(&f.pos[a], t);
                    *b = *x;
                });
        }
        let stop = Stop {
            tol: imp.settings.tolerance,
            x_weight: 1.0,
            floor: 0.0,
            max_iterations: imp.settings.max_iterations,
        };
        let ghost_v = &mut imp.ghost_v;
        let apply = |x: &[Vec3], y: &mut [Vec3]| op.apply(x, ghost_v, y);
        let report = match imp.solver {
            ViscousSolver::Cg => krylov::cg(
                &mut imp.space_v,
                apply,
                &imp.rhs,
                x,
                &imp.dinv_v,
                &f.mass,
                stop,
                |_, _| {},
            ),
            ViscousSolver::BiCgStab => krylov::bicgstab(
                &mut imp.space_v,
                apply,
                &imp.rhs,
                x,
                &imp.dinv_v,
                &f.mass,
                stop,
            ),
        };
        imp.viscous = report;
        if !report.converged {
            return Err(self.not_converged("viscous", report, dt));
        }
        let imp = self.implicit.as_deref_mut().expect("an implicit scene");
        imp.dv_new
            .par_iter_mut()
            .zip(self.ws.vel_pred.par_iter().zip(self.fluid.vel.par_iter()))
            .with_min_len(4096)
            .for_each(|(d, (vs, v))| *d = vs - v);
        Ok(())
    }

    /// The pressure increment that makes `v*` divergence-free: zero at the free surface, or
    /// (confined) with a zero mean.
    pub(super) fn pressure_increment(&mut self, dt: Real) -> Result<(), SolverError> {
        let (f, ws) = (&self.fluid, &self.ws);
        let imp = self.implicit.as_deref_mut().expect("an implicit scene");
        ppe::coefficients(&imp.fluid, &f.mass, &f.rho, &mut imp.cp);
        let roles = imp.free_surface;
        if roles {
            ppe::restrict(&imp.fluid, &imp.role, &mut imp.cp);
        }
        // With a free surface, the melt's compressibility (docs/method.md, section 20): it keeps
        // the equation regular when the last surface particles meet the walls.
        let shift = if roles {
            1.0 / (imp.settings.bulk_modulus * dt * dt)
        } else {
            0.0
        };
        ppe::inverse_diagonal(&imp.fluid, &imp.cp, shift, &mut imp.dinv_p);
        ppe::divergence(
            (&imp.fluid, &imp.wall),
            &ws.vel_pred,
            (&f.rho, &f.mass),
            (&ws.wall_rho, self.boundary.volume),
            &mut imp.div,
        );
        // With a free surface, the part of the start's pressure the solve takes on whole: it
        // then finds `P = whole + dp` from `V = v* + dt G whole / rho`, which keeps a runny
        // melt stable (docs/method.md, section 20). None in a viscous melt, which pays nothing.
        let h = self.kernel.h();
        let nu0 = self.scene.material.viscosity.nu_max();
        let theta = if roles {
            ppe::whole_share(nu0, dt, h)
        } else {
            0.0
        };
        let whole = theta > 0.0;
        let density_in_pressure = imp.density_in_pressure;
        if whole {
            imp.whole
                .par_iter_mut()
                .zip(ws.p.par_iter())
                .with_min_len(4096)
                .for_each(|(w, p)| *w = theta * p);
            imp.vel_whole.copy_from_slice(&ws.vel_pred);
            ppe::project(
                &imp.fluid,
                -dt,
                &imp.whole,
                (&f.rho, &f.mass),
                &imp.role,
                &mut imp.vel_whole,
            );
            ppe::divergence(
                (&imp.fluid, &imp.wall),
                &imp.vel_whole,
                (&f.rho, &f.mass),
                (&ws.wall_rho, self.boundary.volume),
                &mut imp.div_whole,
            );
        }
        let div_source = if whole { &imp.div_whole } else { &imp.div };
        // -L dp = -div v* / dt on the interior; zero on the rows the solve does not move.
        // A row left without coefficients (an interior particle whose neighbours are all in
        // the buffer) has no equation: no source either.
        let (role, dinv) = (&imp.role, &imp.dinv_p);
        let interior = |a: usize| (!roles || role[a] == role::INTERIOR) && dinv[a] > 0.0;
        // With a free surface the source also holds the particles' compression
        // `e = max(sum_b V_b W_ab - 1, 0)`, undone at the rate DENSITY_RATE per step (the
        // density-invariant source of Shao & Lo 2003): the projection keeps the velocity
        // divergence-free only as far as the discrete divergence and gradient agree, and
        // without it the particles crowd (25 % over a strip's fill at H = 4 dx) and slip
        // through the walls. In a very viscous melt its part of the increment is pressure like
        // the rest; otherwise it moves the particles but is kept out of the pressure, and in a
        // runny melt out of the velocity too (below). Where it is not pressure it also undoes
        // expansion, `e = sum - 1`, where no neighbour is at the surface (nearer the surface a
        // low sum is the kernel's truncation): there the melt otherwise drew apart by 3-6 %
        // over a fill (docs/method.md, section 20).
        let sums = &imp.kernel_sum;
        let fl = &imp.fluid;
        // Two-sided wherever the density part is kept out of the pressure: in a runny melt,
        // and in a viscous one below the threshold (the PP thin plate drew apart by 6 % one-
        // sided and filled 5.7 % early; two-sided 2.1 %). Where it is pressure (the strip), the
        // end of the fill at H = 4 dx put more melt past the end wall's corners.
        let two_sided = whole || !density_in_pressure;
        let deep = |a: usize| {
            two_sided
                && fl
                    .row(a)
                    .all(|k| role[fl.index[k] as usize] != role::SURFACE)
        };
        let compression = |a: usize| {
            if roles && interior(a) {
                let e = sums[a] - 1.0;
                DENSITY_RATE * if deep(a) { e } else { e.max(0.0) }
            } else {
                0.0
            }
        };
        imp.source
            .par_iter_mut()
            .zip(imp.q.par_iter_mut())
            .zip(div_source.par_iter())
            .enumerate()
            .with_min_len(4096)
            .for_each(|(a, ((s, q), d))| {
                *q = compression(a);
                *s = if interior(a) {
                    -d / dt + *q / (dt * dt)
                } else {
                    0.0
                };
            });
        // Without a Dirichlet row or the compressibility -L is singular: a compatible
        // (zero-mean) source, and an increment with a zero mean.
        let confined = !roles;
        let mut partial = std::mem::take(&mut imp.partial);
        let mass = &f.mass;
        let mut remove_mean = |x: &mut [Real], partial: &mut Vec<Real>| {
            if confined {
                krylov::remove_mean(x, mass, partial);
            }
        };
        remove_mean(&mut imp.source, &mut partial);
        // The reference: |v*| / (h dt), the divergence over dt of a velocity that changes by
        // itself over a smoothing length (docs/method.md, section 20).
        let v_norm = ws
            .vel_pred
            .iter()
            .zip(&f.mass)
            .map(|(v, m)| m * v.norm_squared())
            .sum::<Real>()
            .sqrt();
        let stop = Stop {
            tol: imp.settings.tolerance,
            x_weight: 0.0,
            floor: v_norm / (h * dt),
            max_iterations: imp.settings.max_iterations,
        };
        // Warm start: the last step's increment (on the whole part), on the interior.
        let (dp_prev, part) = (&imp.dp_prev, &imp.whole);
        imp.dp
            .par_iter_mut()
            .enumerate()
            .with_min_len(4096)
            .for_each(|(a, x)| {
                *x = if !interior(a) {
                    0.0
                } else if whole {
                    dp_prev[a] + part[a]
                } else {
                    dp_prev[a]
                }
            });
        let (fl, cp) = (&imp.fluid, &imp.cp);
        // The coarse level of the preconditioner, with a free surface (docs/method.md, section
        // 20): a confined scene's `-L_p` is singular on the constants, and so would `A_c` be.
        // Off (Jacobi alone) unless built, and the choice is the scene's: it holds every step.
        if roles && imp.settings.preconditioner == Preconditioner::TwoLevel {
            imp.two_level.build(
                fl,
                (&f.pos, mass),
                interior,
                (cp, shift),
                two_level::EDGE_OVER_SUPPORT * self.kernel.support(),
            );
        }
        let (two, dinv_p) = (&mut imp.two_level, &imp.dinv_p);
        let mut precondition = |r: &[Real], z: &mut [Real]| two.precondition(dinv_p, mass, r, z);
        let report = krylov::cg_with(
            &mut imp.space_p,
            |x, y| ppe::apply(fl, cp, shift, x, y),
            &imp.source,
            &mut imp.dp,
            &mut precondition,
            mass,
            stop,
            &mut remove_mean,
        );
        remove_mean(&mut imp.dp, &mut partial);
        // The compression's part of the increment, `q / dt^2` with `-L q = e` (by linearity),
        // solved beside it and taken out of the pressure: it moves the particles but is not a
        // pressure. In a very viscous melt ([`DENSITY_IN_PRESSURE_VISCOUS_NUMBER`]) it stays in
        // the pressure instead: that part of the solve is long-range (a compression all along a
        // strip is let out at the front, and moves the whole melt towards it), and taken out it
        // carried part of the flow at no pressure, so that the gate pressure fell short of
        // `G x_front` the more, the longer the melt behind the front (the strip at H = 4 dx:
        // 0.746 G x_front at 55 mm, against 0.844 with it in; docs/method.md, section 20).
        let mut density = krylov::Report::default();
        if roles {
            imp.scratch.fill(0.0);
        }
        if roles && (whole || !density_in_pressure) {
            let q_norm = imp
                .q
                .iter()
                .zip(mass)
                .map(|(q, m)| m * q * q)
                .sum::<Real>()
                .sqrt();
            if q_norm > 0.0 {
                let stop = Stop {
                    tol: imp.settings.tolerance.max(DENSITY_TOLERANCE),
                    x_weight: 0.0,
                    floor: q_norm,
                    max_iterations: DENSITY_MAX_ITERATIONS.min(imp.settings.max_iterations),
                };
                density = krylov::cg_with(
                    &mut imp.space_p,
                    |x, y| ppe::apply(fl, cp, shift, x, y),
                    &imp.q,
                    &mut imp.scratch,
                    &mut precondition,
                    mass,
                    stop,
                    &mut remove_mean,
                );
                remove_mean(&mut imp.scratch, &mut partial);
                if !density.converged {
                    // Not converged within its iteration cap: this step the pressure keeps the
                    // density part of its increment.
                    imp.scratch.fill(0.0);
                    imp.log.density_fallbacks += 1;
                }
            }
        }
        // The pressure's increment: in the rotational form less mu (div v* - q / dt)
        // (docs/method.md, section 20); at the surface what brings p back to zero. `q / dt` is
        // the divergence the density correction asks of `v^{n+1}`: the projection leaves it
        // there on purpose, and counting it as the predictor's error took mu q / dt off the
        // pressure every step (the strip's gate pressure 0.61-0.66 G x_front at H = 4 dx,
        // against 0.72-0.80 without).
        let rotational = imp.settings.rotational;
        let (mu, p) = (&ws.mu, &ws.p);
        let dp = &imp.dp;
        let div = &imp.div;
        let moved = &imp.scratch;
        let wanted = &imp.q;
        let part = &imp.whole;
        let kept = |a: usize| if whole { part[a] } else { 0.0 };
        let inv_dt2 = 1.0 / (dt * dt);
        // `q` is zero without a free surface: there the term is `mu div v*`.
        let rotation = |a: usize| {
            if rotational {
                mu[a] * (div[a] - wanted[a] / dt)
            } else {
                0.0
            }
        };
        imp.p_increment
            .par_iter_mut()
            .enumerate()
            .with_min_len(4096)
            .for_each(|(a, q)| {
                *q = if !roles {
                    dp[a] - rotation(a)
                } else if role[a] == role::INTERIOR {
                    dp[a] - kept(a) - moved[a] * inv_dt2 - rotation(a)
                } else {
                    -p[a]
                };
            });
        if whole {
            // The projection's increment `P - whole` (at the surface, where `P = 0`, minus the
            // whole part).
            imp.dp
                .par_iter_mut()
                .zip(imp.whole.par_iter())
                .enumerate()
                .with_min_len(4096)
                .filter(|(a, _)| role[*a] != role::PRESCRIBED)
                .for_each(|(_, (x, w))| *x -= w);
        }
        // In a runny melt the density part moves the particles by `-G q / rho` (at the buffer,
        // as the pressure, a Neumann boundary) but is kept out of `v^{n+1}`: carried in the
        // velocity, with no viscous solve to take it out, it came back next step as a
        // divergence the pressure undid, and the pressure swung from step to step (the thin
        // plate blew up half full; docs/method.md, section 20).
        imp.shoved = roles && whole;
        if imp.shoved {
            let moved = &imp.scratch;
            imp.dp
                .par_iter_mut()
                .enumerate()
                .with_min_len(4096)
                .filter(|(a, _)| role[*a] == role::INTERIOR)
                .for_each(|(a, x)| *x -= moved[a] * inv_dt2);
            ppe::extrapolate_to_buffer(fl, role, (mass, &f.rho), moved, &mut imp.source);
            imp.shove.fill(Vec3::zeros());
            ppe::project(fl, 1.0, &imp.source, (&f.rho, mass), role, &mut imp.shove);
        }
        if !roles {
            krylov::remove_mean(&mut imp.p_increment, mass, &mut partial);
        } else if self.inflow.is_some() {
            // The buffer takes the new pressure of the melt in front, and (for the projection
            // of the melt next to it) its increment: a Neumann boundary, as the walls are.
            let rho = &f.rho;
            imp.scratch
                .par_iter_mut()
                .enumerate()
                .with_min_len(4096)
                .for_each(|(a, s)| *s = p[a] + imp.p_increment[a]);
            ppe::extrapolate_to_buffer(fl, role, (mass, rho), &imp.scratch, &mut imp.source);
            for (a, q) in imp.p_increment.iter_mut().enumerate() {
                if role[a] == role::PRESCRIBED {
                    *q = imp.source[a] - p[a];
                }
            }
            ppe::extrapolate_to_buffer(fl, role, (mass, rho), &imp.dp, &mut imp.scratch);
            std::mem::swap(&mut imp.dp, &mut imp.scratch);
        }
        imp.partial = partial;
        imp.pressure = report;
        imp.density = density;
        if !report.converged {
            return Err(self.not_converged("pressure", report, dt));
        }
        Ok(())
    }

    /// `v^{n+1} = v* - dt (G dp) / rho` in `vel_pred`.
    pub(super) fn projection(&mut self, dt: Real) {
        let imp = self.implicit.as_deref().expect("an implicit scene");
        let f = &self.fluid;
        ppe::project(
            &imp.fluid,
            dt,
            &imp.dp,
            (&f.rho, &f.mass),
            &imp.role,
            &mut self.ws.vel_pred,
        );
    }

    /// `x^{n+1} = x^n + dt v^{n+1}`, the wall contact, the stability monitor (non-finite values,
    /// fluid through a wall), then the commit: positions, velocities, the pressure increment,
    /// the warm start, the clock.
    pub(super) fn advect<W: Wrap>(&mut self, wrap: W, dt: Real) -> Result<(), SolverError> {
        let (f, ws) = (&self.fluid, &mut self.ws);
        integrate::drift(
            dt,
            &f.pos,
            &ws.vel_pred,
            (&ws.acc, &[], &ws.shift),
            self.grid_lo,
            self.period,
            &mut ws.pos_new,
        );
        if let Some(imp) = self.implicit.as_deref().filter(|imp| imp.shoved) {
            let (lo, period) = (self.grid_lo, self.period);
            ws.pos_new
                .par_iter_mut()
                .zip(imp.shove.par_iter())
                .with_min_len(4096)
                .for_each(|(x, s)| *x = integrate::wrap(*x + s, lo, period));
        }
        // Melt the advection carried past a wall's surface goes back on it.
        if self.pipeline.features.walls {
            let imp = self.implicit.as_deref_mut().expect("an implicit scene");
            let (bpos, kinds) = (&self.boundary.pos, &f.kind);
            let moved = wall_contact::hold(
                &imp.wall,
                self.scene.geometry.dx,
                |x, w| wrap.apply(bpos[w] - x),
                |a| kind::is_buffer(kinds[a]),
                &mut ws.pos_new,
                &mut ws.vel_pred,
            );
            imp.log.wall_contacts += moved as u64;
        }
        let domain = self.domain;
        let (pos_new, vel) = (&ws.pos_new, &ws.vel_pred);
        let bad = (0..f.len())
            .into_par_iter()
            .with_min_len(4096)
            .find_first(|&i| {
                !pos_new[i].iter().all(|c| c.is_finite())
                    || !vel[i].norm_squared().is_finite()
                    || domain.outside(&pos_new[i]) > 0.0
            });
        if let Some(i) = bad {
            use crate::error::Quantity;
            let (q, value) = if !pos_new[i].iter().all(|c| c.is_finite()) {
                (Quantity::Position, pos_new[i].norm())
            } else if !vel[i].norm_squared().is_finite() {
                (Quantity::Velocity, vel[i].norm())
            } else {
                (Quantity::Escaped, domain.outside(&pos_new[i]))
            };
            return Err(self.unstable(i, q, value, dt));
        }
        let (f, ws) = (&mut self.fluid, &mut self.ws);
        let imp = self.implicit.as_deref_mut().expect("an implicit scene");
        std::mem::swap(&mut f.pos, &mut ws.pos_new);
        std::mem::swap(&mut f.vel, &mut ws.vel_pred);
        std::mem::swap(&mut imp.dv_prev, &mut imp.dv_new);
        imp.dp_prev.copy_from_slice(&imp.dp);
        ws.p.par_iter_mut()
            .zip(imp.p_increment.par_iter())
            .with_min_len(4096)
            .for_each(|(p, dp)| *p += dp);
        let (viscous, pressure, density) = (imp.viscous, imp.pressure, imp.density);
        let coarse = imp.two_level.take_iterations();
        imp.log.aggregates = imp.two_level.aggregates();
        imp.log.frame.add(&viscous, &pressure, &density, coarse);
        imp.log.total.add(&viscous, &pressure, &density, coarse);
        let (v_max, ke) = f
            .vel
            .par_iter()
            .zip(f.mass.par_iter())
            .with_min_len(4096)
            .map(|(v, m)| (v.norm(), 0.5 * m * v.norm_squared()))
            .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1 + b.1));
        self.stats = integrate::StepStats {
            v_max,
            a_max: self.pipeline.params.body_force.norm(),
            density_error: 0.0,
            kinetic_energy: ke,
        };
        self.time += dt;
        self.steps += 1;
        Ok(())
    }

    fn not_converged(&self, solve: &'static str, report: krylov::Report, dt: Real) -> SolverError {
        let settings = self
            .implicit
            .as_deref()
            .expect("an implicit scene")
            .settings;
        SolverError::NotConverged {
            step: self.steps + 1,
            time: self.time + dt,
            solve,
            iterations: report.iterations,
            residual: report.residual,
            tolerance: settings.tolerance,
            max_iterations: settings.max_iterations,
            last_good_step: self.steps,
        }
    }
}
