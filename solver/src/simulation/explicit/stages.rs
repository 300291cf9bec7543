//! What each pass of the explicit step does to the arrays: one function per pass, each a call
//! into the pass's own module (the equations live there) with the views it reads and the
//! slices it writes.

use super::plan::MomentumVariant;
use super::Explicit;
use crate::error::SolverError;
use crate::integrate;
use crate::math::{Mat3, Real};
use crate::neighbors::Wrap;
use crate::particles::kind;
use crate::passes::boundary;
use crate::passes::momentum::{self, ViscousForm};
use crate::passes::{self, FluidView};
use crate::simulation::core::{context, neighbours_only, Core};
use rayon::prelude::*;

/// The evaluated state as the pair loops read it, with the explicit step's stresses.
fn evaluated<'a>(c: &'a Core, (tau, art): (&'a [Mat3], &'a [Mat3])) -> FluidView<'a> {
    let f = &c.fields;
    FluidView {
        pos: &f.pos_new,
        vel: &f.vel_pred,
        rho: &f.rho_pred,
        mass: &c.fluid.mass,
        p: &f.p,
        mu: &f.mu,
        tau,
        art,
    }
}

impl Explicit {
    pub(super) fn drift(&mut self, c: &mut Core, dt: Real) {
        let f = &c.fluid;
        let fields = &mut c.fields;
        integrate::drift(
            dt,
            &f.pos,
            &f.vel,
            (&fields.acc, &self.fields.xsph, &fields.shift),
            c.grid_lo,
            c.period,
            &mut fields.pos_new,
        );
    }

    pub(super) fn predict(&mut self, c: &mut Core, dt: Real) {
        let (f, fields) = (&c.fluid, &mut c.fields);
        integrate::predict(
            dt,
            (&f.vel, &fields.acc),
            (&f.rho, &self.fields.drho),
            &mut fields.vel_pred,
            &mut fields.rho_pred,
        );
    }

    pub(super) fn equation_of_state(&mut self, c: &mut Core, constant_nu: Option<Real>) {
        let (eos, f) = (c.params.eos, &mut c.fields);
        f.p.par_iter_mut()
            .zip(f.mu.par_iter_mut())
            .zip(f.rho_pred.par_iter())
            .with_min_len(4096)
            .for_each(|((p, mu), &rho)| {
                *p = eos.pressure(rho);
                if let Some(nu) = constant_nu {
                    *mu = rho * nu;
                }
            });
    }

    pub(super) fn inflow_pressure<W: Wrap>(&mut self, c: &mut Core, wrap: W) {
        let ctx = context!(c, wrap);
        let f = &mut c.fields;
        let out = &mut self.p_out;
        out.resize(f.p.len(), 0.0);
        passes::inflow::extrapolate_pressure(
            &ctx,
            &f.pos_new,
            &c.fluid.kind,
            &f.p,
            &c.params.eos,
            out,
            &mut f.rho_pred,
        );
        std::mem::swap(&mut f.p, out);
    }

    pub(super) fn wall_stress<W: Wrap>(&mut self, c: &mut Core, wrap: W) {
        let ctx = context!(c, wrap);
        boundary::extrapolate_stress(
            &ctx,
            &c.fields.pos_new,
            &self.fields.tau,
            &c.boundary.pos,
            &c.walls.wsum,
            &mut self.wall_tau,
        );
    }

    pub(super) fn momentum<W: Wrap>(&mut self, c: &mut Core, wrap: W, v: MomentumVariant) {
        let ctx = context!(c, wrap);
        let (w, own) = (&c.walls, &mut self.fields);
        let wall = w.view(&c.boundary, &self.wall_tau);
        let fluid = evaluated(c, (&own.tau, &own.art));
        let (acc, drho) = (&mut own.acc_new, &mut own.drho_new);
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

    pub(super) fn xsph<W: Wrap>(&mut self, c: &mut Core, wrap: W, eps: Real) {
        let ctx = context!(c, wrap);
        let own = &mut self.fields;
        let fluid = evaluated(c, (&own.tau, &own.art));
        passes::xsph::compute(&ctx, &fluid, &c.fluid.kind, eps, &mut own.xsph);
    }

    /// Sets the rates of the inflow buffer particles to the gate's prescribed motion at `t`,
    /// and their density to the one extrapolated with their pressure from the melt in front.
    /// Under the continuity equation the buffer would compress against its own channel walls;
    /// pinned at rho0 it would carry the gate's compression into the cavity without pressure.
    pub(super) fn prescribe_inflow(&mut self, c: &mut Core, t: Real) {
        let Some(inf) = &c.inflow else { return };
        let (f, rho_pred, own) = (&mut c.fluid, &c.fields.rho_pred, &mut self.fields);
        own.acc_new
            .par_iter_mut()
            .zip(own.drho_new.par_iter_mut())
            .zip(own.drho.par_iter_mut())
            .zip(f.rho.par_iter_mut())
            .enumerate()
            .with_min_len(4096)
            .for_each(|(i, (((acc, drho_new), drho), rho))| {
                if kind::is_buffer(f.kind[i]) {
                    *acc = inf.normal * inf.accel(&f.pos[i], t);
                    // The density extrapolated with the pressure (from the melt in front): a
                    // buffer particle becomes melt with the density of the melt it joins.
                    *rho = rho_pred[i];
                    *drho_new = 0.0;
                    *drho = 0.0;
                }
            });
    }

    /// Final kick with the stability monitor (the old state is intact if it fails), then the
    /// commit of the new state and the clock.
    pub(super) fn kick(&mut self, c: &mut Core, dt: Real) -> Result<(), SolverError> {
        let (f, fields, own) = (&c.fluid, &mut c.fields, &mut self.fields);
        let stats = integrate::correct(
            dt,
            &fields.pos_new,
            (&f.vel, &fields.acc, &own.acc_new),
            (&f.rho, &own.drho, &own.drho_new),
            &f.mass,
            c.params.rho0,
            c.params.max_density_error,
            &c.domain,
            &mut fields.vel_pred,
            &mut fields.rho_pred,
        )
        .map_err(|(i, quantity, value)| c.unstable(i, quantity, value, dt))?;
        let (f, fields) = (&mut c.fluid, &mut c.fields);
        std::mem::swap(&mut f.pos, &mut fields.pos_new);
        std::mem::swap(&mut f.vel, &mut fields.vel_pred);
        std::mem::swap(&mut f.rho, &mut fields.rho_pred);
        std::mem::swap(&mut fields.acc, &mut own.acc_new);
        std::mem::swap(&mut own.drho, &mut own.drho_new);
        c.stats = stats;
        c.time += dt;
        c.steps += 1;
        Ok(())
    }

    /// Replaces the density by its Shepard filter (see [`passes::density_reinit`]), on the
    /// positions the cell lists were sorted for, those of the step just committed (so before
    /// the inflow adds particles).
    pub(super) fn reinit_density<W: Wrap>(&mut self, c: &mut Core, wrap: W) {
        let ctx = neighbours_only!(c, wrap);
        let f = &c.fluid;
        let out = &mut c.fields.rho_pred;
        passes::density_reinit::shepard(&ctx, &f.pos, &f.rho, &f.mass, &f.kind, out);
        std::mem::swap(&mut c.fluid.rho, &mut c.fields.rho_pred);
    }
}
