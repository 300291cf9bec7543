//! The viscous predictor: backward Euler on the viscous term, with the body force and the
//! start's pressure gradient on the right, `v*` into `vel_pred`.

use super::Implicit;
use crate::error::SolverError;
use crate::krylov::{self, Stop};
use crate::math::{Real, Vec3};
use crate::passes::implicit_viscosity::{self as visc, Fluid, Operator, Walls};
use crate::passes::neighbour_list::PairList;
use crate::passes::pressure_poisson::role;
use crate::simulation::core::Core;
use crate::simulation::solve_log::ViscousSolver;
use rayon::prelude::*;

/// The viscous operator over the step's lists, with the ghost walls' list where they are on.
fn operator<'a>(
    (fluid, wall): (&'a PairList, &'a PairList),
    ghost: Option<&'a PairList>,
    (cf, cw): (&'a [Real], &'a [Real]),
) -> Operator<'a> {
    Operator {
        fluid,
        wall,
        ghost,
        cf,
        cw,
    }
}

impl Implicit {
    /// `v*` from the committed state: the coefficients, the warm start and the solve.
    pub(super) fn viscous_predictor(&mut self, c: &mut Core, dt: Real) -> Result<(), SolverError> {
        self.viscous_system(c, dt);
        self.viscous_start(c, dt);
        let report = self.viscous_solve(c);
        self.solves.viscous = report;
        if !report.converged {
            return Err(self.not_converged(c, "viscous", report, dt));
        }
        self.fields
            .dv_new
            .par_iter_mut()
            .zip(c.fields.vel_pred.par_iter().zip(c.fluid.vel.par_iter()))
            .with_min_len(4096)
            .for_each(|(d, (vs, v))| *d = vs - v);
        Ok(())
    }

    /// The system's coefficients (mirrored walls scale the wall pairs'), its right-hand side
    /// and its inverse diagonal.
    fn viscous_system(&mut self, c: &Core, dt: Real) {
        let (f, fields) = (&c.fluid, &c.fields);
        let fluid = Fluid {
            vel: &f.vel,
            rho: &f.rho,
            mass: &f.mass,
            p: &fields.p,
            mu: &fields.mu,
        };
        let walls = Walls {
            p: &c.walls.p,
            rho: &c.walls.rho,
            volume: c.boundary.volume,
        };
        let (l, s) = (&self.lists, &mut self.solves);
        let lists = (&l.fluid, &l.wall);
        let roles = &self.roles.role;
        let prescribed = |a: usize| roles.get(a) == Some(&role::PRESCRIBED);
        visc::coefficients(dt, &fluid, &walls, lists, prescribed, &mut s.cf, &mut s.cw);
        if self.choices.mirror {
            s.cw.par_iter_mut()
                .zip(l.mirror_factor.par_iter())
                .with_min_len(4096)
                .for_each(|(c, f)| *c *= f);
        }
        let body_force = c.params.pairs.body_force;
        visc::rhs(dt, body_force, &fluid, &walls, lists, &mut self.fields.rhs);
        let ghost = self.choices.solver == ViscousSolver::BiCgStab;
        let op = operator(
            (&l.fluid, &l.wall),
            ghost.then_some(&l.ghost),
            (&s.cf, &s.cw),
        );
        op.inverse_diagonal(&l.ghost_sum, &mut s.dinv_v);
    }

    /// Warm start: the last step's viscous change on top of the current velocity. The buffer's
    /// rows are the identity: start from, and solve for, the gate's motion at the step's end.
    fn viscous_start(&mut self, c: &mut Core, dt: Real) {
        let (f, x) = (&c.fluid, &mut c.fields.vel_pred);
        x.par_iter_mut()
            .zip(f.vel.par_iter().zip(self.fields.dv_prev.par_iter()))
            .with_min_len(4096)
            .for_each(|(x, (v, dv))| *x = v + dv);
        let Some(inf) = &c.inflow else { return };
        let t = c.time + dt;
        let roles = &self.roles.role;
        let prescribed = |a: usize| roles.get(a) == Some(&role::PRESCRIBED);
        x.par_iter_mut()
            .zip(self.fields.rhs.par_iter_mut())
            .enumerate()
            .with_min_len(4096)
            .filter(|(a, _)| prescribed(*a))
            .for_each(|(a, (x, b))| {
                *x = inf.normal * inf.speed(&f.pos[a], t);
                *b = *x;
            });
    }

    /// The Krylov solve: CG for a symmetric system, BiCGStab with ghost walls.
    fn viscous_solve(&mut self, c: &mut Core) -> krylov::Report {
        let stop = Stop {
            tol: self.settings.tolerance,
            x_weight: 1.0,
            floor: 0.0,
            max_iterations: self.settings.max_iterations,
        };
        let (l, s) = (&mut self.lists, &mut self.solves);
        let ghost = self.choices.solver == ViscousSolver::BiCgStab;
        let op = operator(
            (&l.fluid, &l.wall),
            ghost.then_some(&l.ghost),
            (&s.cf, &s.cw),
        );
        let ghost_v = &mut l.ghost_v;
        let apply = |x: &[Vec3], y: &mut [Vec3]| op.apply(x, ghost_v, y);
        let (rhs, x, mass) = (&self.fields.rhs, &mut c.fields.vel_pred, &c.fluid.mass);
        match self.choices.solver {
            ViscousSolver::Cg => krylov::cg(
                &mut s.space_v,
                apply,
                rhs,
                x,
                &s.dinv_v,
                mass,
                stop,
                |_, _| {},
            ),
            ViscousSolver::BiCgStab => {
                krylov::bicgstab(&mut s.space_v, apply, rhs, x, &s.dinv_v, mass, stop)
            }
        }
    }
}
