//! What each [`Pass`] does to the simulation's arrays: one method per pass, each a call into
//! the pass's own module (the equations live there) with the views it reads and the slices it
//! writes.

use super::pipeline::{MomentumVariant, Pass};
use super::Simulation;
use crate::error::SolverError;
use crate::integrate;
use crate::math::Real;
use crate::neighbors::Wrap;
use crate::passes::boundary::{self, FluidNear, WallState};
use crate::passes::momentum::{self, ViscousForm};
use crate::passes::velocity_gradient::{self, ShearState};
use crate::passes::{self, FluidView, StepContext, WallView};
use crate::timestep::{implicit_dt, stable_dt};
use rayon::prelude::*;

/// The context of a pass over the current cell lists, borrowing only the fields it reads (so
/// that the workspace can be borrowed mutably beside it).
macro_rules! context {
    ($sim:ident, $wrap:expr) => {
        $sim.pipeline.params.context(
            $sim.kernel,
            &$sim.grid,
            (&$sim.fluid_cells.start, &$sim.boundary_cells.start),
            $wrap,
        )
    };
}

/// A context with only the kernel and the neighbours (every optional term off).
macro_rules! neighbours_only {
    ($sim:ident, $wrap:expr) => {
        StepContext::neighbours_only(
            $sim.kernel,
            &$sim.grid,
            &$sim.fluid_cells.start,
            &$sim.boundary_cells.start,
            $wrap,
        )
    };
}

impl Simulation {
    /// Runs one pass of the step of length `dt`.
    pub(super) fn run_pass<W: Wrap>(
        &mut self,
        pass: Pass,
        wrap: W,
        dt: Real,
    ) -> Result<(), SolverError> {
        match pass {
            Pass::Drift => self.drift(dt),
            Pass::Sort => self.sort_fluid(),
            Pass::Predict => self.predict(dt),
            Pass::Eos { constant_nu } => self.equation_of_state(constant_nu),
            Pass::InflowPressure => self.inflow_pressure(wrap),
            Pass::WallPressure => self.wall_state(wrap),
            Pass::VelocityGradient => self.velocity_gradient(wrap),
            Pass::ArtificialStress(a) => {
                let ws = &mut self.ws;
                passes::artificial_stress::compute(&a, &ws.p, &ws.tau, &ws.rho_pred, &mut ws.art);
            }
            Pass::WallStress => self.wall_stress(wrap),
            Pass::Momentum(variant) => self.momentum(wrap, variant),
            Pass::Xsph(eps) => self.xsph(wrap, eps),
            Pass::InflowMotion => self.prescribe_inflow(self.time + dt),
            Pass::Kick => self.kick(dt)?,
            Pass::DensityReinit { every } => {
                if self.steps.is_multiple_of(every) {
                    self.reinit_density(wrap);
                }
            }
            Pass::Shifting(a) => self.shift(wrap, a, dt),
            Pass::InflowRelease => self.release_inflow(),
            Pass::TimeStep => self.update_dt(),
            Pass::ImplicitState { nu } => self.implicit_state(nu),
            Pass::NeighbourList => self.neighbour_list(wrap),
            Pass::MirroredShear => self.mirrored_shear(),
            Pass::FreeSurface => self.solve_roles(wrap),
            Pass::ViscousPredictor => self.viscous_predictor(dt)?,
            Pass::PressureIncrement => self.pressure_increment(dt)?,
            Pass::Projection => self.projection(dt),
            Pass::Advect => self.advect(wrap, dt)?,
        }
        Ok(())
    }

    fn drift(&mut self, dt: Real) {
        let (f, ws) = (&self.fluid, &mut self.ws);
        integrate::drift(
            dt,
            &f.pos,
            &f.vel,
            (&ws.acc, &ws.xsph, &ws.shift),
            self.grid_lo,
            self.period,
            &mut ws.pos_new,
        );
    }

    /// Sorts the fluid by the cell of `pos_new` and reorders every per-particle array with it.
    pub(super) fn sort_fluid(&mut self) {
        if let Some(imp) = self.implicit.as_deref_mut() {
            // The implicit step sorts the committed positions, the inflow's new ones included.
            imp.fit(self.fluid.len());
            self.ws.pos_new.copy_from_slice(&self.fluid.pos);
        }
        let sorted = self
            .fluid_cells
            .sort(&self.grid, &self.ws.pos_new)
            .is_some();
        let feat = self.pipeline.features;
        if feat.walls && feat.skip_far_boundary {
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
        if let Some(imp) = self.implicit.as_deref_mut() {
            // The implicit step's own state: the pressure and the warm start.
            permute(&mut ws.p, perm, &mut ws.tmp_r);
            permute(&mut imp.dp_prev, perm, &mut ws.tmp_r);
            permute(&mut imp.dv_prev, perm, &mut ws.tmp_v);
        }
    }

    fn predict(&mut self, dt: Real) {
        let (f, ws) = (&self.fluid, &mut self.ws);
        integrate::predict(
            dt,
            (&f.vel, &ws.acc),
            (&f.rho, &ws.drho),
            &mut ws.vel_pred,
            &mut ws.rho_pred,
        );
    }

    fn equation_of_state(&mut self, constant_nu: Option<Real>) {
        let (eos, ws) = (self.scene.material.eos, &mut self.ws);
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
    }

    fn inflow_pressure<W: Wrap>(&mut self, wrap: W) {
        let ctx = context!(self, wrap);
        let ws = &mut self.ws;
        ws.tmp_r.resize(ws.p.len(), 0.0);
        passes::inflow::extrapolate_pressure(
            &ctx,
            &ws.pos_new,
            &self.fluid.kind,
            &ws.p,
            &self.scene.material.eos,
            &mut ws.tmp_r,
            &mut ws.rho_pred,
        );
        std::mem::swap(&mut ws.p, &mut ws.tmp_r);
    }

    pub(super) fn wall_state<W: Wrap>(&mut self, wrap: W) {
        let ctx = context!(self, wrap);
        let ws = &mut self.ws;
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
        let scene = &self.scene;
        let p_min = if scene.method.wall_tension {
            Real::MIN
        } else {
            0.0
        };
        boundary::extrapolate(
            &ctx,
            &near,
            &ws.fluid_near,
            &self.boundary.pos,
            &scene.material.eos,
            scene.method.no_slip,
            p_min,
            out,
        );
        if self.pipeline.features.implicit {
            // Incompressible: the walls keep the reference density whatever their pressure.
            self.ws.wall_rho.fill(scene.material.rho0);
        }
    }

    fn velocity_gradient<W: Wrap>(&mut self, wrap: W) {
        let ctx = context!(self, wrap);
        let ws = &mut self.ws;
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
        velocity_gradient::compute(&ctx, &fluid, &wall, &self.scene.material.viscosity, out);
    }

    fn wall_stress<W: Wrap>(&mut self, wrap: W) {
        let ctx = context!(self, wrap);
        let ws = &mut self.ws;
        boundary::extrapolate_stress(
            &ctx,
            &ws.pos_new,
            &ws.tau,
            &self.boundary.pos,
            &ws.wall_wsum,
            &mut ws.wall_tau,
        );
    }

    fn momentum<W: Wrap>(&mut self, wrap: W, v: MomentumVariant) {
        let ctx = context!(self, wrap);
        let ws = &mut self.ws;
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
        let (acc, drho) = (&mut ws.acc_new, &mut ws.drho_new);
        // One monomorphised pair loop per combination of terms: a pair pays only for its own.
        // The consistent pressure form is for confined flow, without the free-surface terms.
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
                match v.viscous {
                    ViscousForm::Morris => pick!($f [$($done,)* MORRIS] $($rest),*),
                    ViscousForm::Central => pick!($f [$($done,)* CENTRAL] $($rest),*),
                    ViscousForm::Stress => pick!($f [$($done,)* STRESS] $($rest),*),
                }
            };
        }
        if v.consistent {
            form!(confined [true] v.diffusion)
        } else {
            form!(call [false] v.diffusion, v.artificial_stress, v.artificial_viscosity)
        }
    }

    fn xsph<W: Wrap>(&mut self, wrap: W, eps: Real) {
        let ctx = context!(self, wrap);
        let ws = &mut self.ws;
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
        passes::xsph::compute(&ctx, &fluid, &self.fluid.kind, eps, &mut ws.xsph);
    }

    /// Final kick with the stability monitor (the old state is intact if it fails), then the
    /// commit of the new state and the clock.
    fn kick(&mut self, dt: Real) -> Result<(), SolverError> {
        let (f, ws) = (&self.fluid, &mut self.ws);
        let stats = integrate::correct(
            dt,
            &ws.pos_new,
            (&f.vel, &ws.acc, &ws.acc_new),
            (&f.rho, &ws.drho, &ws.drho_new),
            &f.mass,
            self.scene.material.rho0,
            self.scene.method.max_density_error,
            &self.domain,
            &mut ws.vel_pred,
            &mut ws.rho_pred,
        )
        .map_err(|(i, quantity, value)| self.unstable(i, quantity, value, dt))?;
        let (f, ws) = (&mut self.fluid, &mut self.ws);
        std::mem::swap(&mut f.pos, &mut ws.pos_new);
        std::mem::swap(&mut f.vel, &mut ws.vel_pred);
        std::mem::swap(&mut f.rho, &mut ws.rho_pred);
        std::mem::swap(&mut ws.acc, &mut ws.acc_new);
        std::mem::swap(&mut ws.drho, &mut ws.drho_new);
        self.stats = stats;
        self.time += dt;
        self.steps += 1;
        Ok(())
    }

    /// Replaces the density by its Shepard filter (see [`passes::density_reinit`]), on the
    /// positions the cell lists were sorted for, those of the step just committed (so before
    /// the inflow adds particles).
    fn reinit_density<W: Wrap>(&mut self, wrap: W) {
        let ctx = neighbours_only!(self, wrap);
        let (f, ws) = (&mut self.fluid, &mut self.ws);
        passes::density_reinit::shepard(&ctx, &f.pos, &f.rho, &f.mass, &f.kind, &mut ws.rho_pred);
        std::mem::swap(&mut f.rho, &mut ws.rho_pred);
    }

    /// The particle shift of the state just committed over a step `dt` (see
    /// [`passes::shifting`]), applied by the next drift; on the same cell lists.
    fn shift<W: Wrap>(&mut self, wrap: W, a: Real, dt: Real) {
        let ctx = neighbours_only!(self, wrap);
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
        passes::shifting::compute(
            &ctx,
            &view,
            &f.kind,
            wall,
            a,
            self.scene.geometry.dx,
            dt,
            &mut ws.shift,
        );
    }

    pub(super) fn update_dt(&mut self) {
        if self.pipeline.features.implicit {
            (self.dt, self.limit) = implicit_dt(
                &self.scene.method.time_step,
                self.scene.geometry.dx,
                self.kernel.h(),
                self.stats.v_max,
                self.pipeline.params.body_force.norm(),
                self.scene.time.t_end,
            );
            return;
        }
        let (method, material) = (&self.scene.method, &self.scene.material);
        let (dt, limit) = stable_dt(
            &method.time_step,
            self.kernel.h(),
            material.eos.sound_speed(),
            self.stats.v_max,
            material.viscosity.nu_max() * method.viscous_form.fastest_decay(),
            self.stats.a_max,
        );
        self.dt = dt;
        self.limit = limit;
    }

    pub(super) fn unstable(
        &self,
        i: usize,
        quantity: crate::error::Quantity,
        value: Real,
        dt: Real,
    ) -> SolverError {
        let rule = match quantity {
            crate::error::Quantity::Density => format!(
                "|rho/rho0 - 1| must stay below stability.max_density_error = {}",
                self.scene.method.max_density_error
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
}
