//! The momentum and continuity equations: rates of velocity and density of each fluid particle.
//!
//! Both sums share one pair loop, so each pair's kernel gradient is evaluated once.
//!
//! - Continuity: `d rho_a/dt = sum_b m_b v_ab . grad_a W_ab`, with the wall's own velocity
//!   (zero) for boundary neighbours.
//! - Pressure, symmetric form (the paper's, momentum-conserving):
//!   `-sum_b m_b (p_a/rho_a^2 + p_b/rho_b^2) grad_a W_ab`;
//!   consistent form (blind to a uniform background pressure, for confined flow):
//!   `-sum_b m_b (p_b - p_a)/(rho_a rho_b) grad_a W_ab`.
//! - Viscosity, stress form (the paper's): `sum_b m_b (tau_a/rho_a^2 + tau_b/rho_b^2) . grad_a W_ab`;
//!   Morris et al. (1997) form:
//!   `sum_b m_b (mu_a + mu_b) (x_ab . grad_a W_ab) / (rho_a rho_b (r^2 + 0.01 h^2)) v_ab`,
//!   with `mu_b = mu_a` and the ghost velocity for a boundary neighbour.
//! - Plus the body force.
//!
//! The forms are compile-time parameters, so a pair pays only for the terms its scene uses.

use super::{FluidView, StepContext, WallView, MIN_CHUNK};
use crate::math::{Real, Vec3};
use crate::neighbors::{for_each_neighbour, Wrap};
use rayon::prelude::*;

/// Computes `dv/dt` and `d rho/dt` of every fluid particle.
///
/// `CONSISTENT` picks the consistent pressure gradient over the symmetric one; `STRESS` picks
/// the stress-form viscous term over the Morris one.
pub fn rates<W: Wrap, const CONSISTENT: bool, const STRESS: bool>(
    ctx: &StepContext<'_, W>,
    fluid: &FluidView<'_>,
    wall: &WallView<'_>,
    acc: &mut [Vec3],
    drho: &mut [Real],
) {
    let k = ctx.kernel;
    let r2max = ctx.support2();
    let eta2 = 0.01 * k.h() * k.h();
    acc.par_iter_mut()
        .zip(drho.par_iter_mut())
        .enumerate()
        .with_min_len(MIN_CHUNK)
        .for_each(|(a, (acc_a, drho_a))| {
            let xa = fluid.pos[a];
            let va = fluid.vel[a];
            let (rho_a, p_a) = (fluid.rho[a], fluid.p[a]);
            let mu_a = fluid.mu[a];
            let pa_rho2 = p_a / (rho_a * rho_a);
            let st = ctx.grid.stencil(ctx.grid.coords(&xa));
            let mut dv = Vec3::zeros();
            let mut dr: Real = 0.0;
            for_each_neighbour(
                ctx.wrap,
                &xa,
                &st,
                ctx.fluid_start,
                fluid.pos,
                r2max,
                |b, d, r2| {
                    let f = k.dw_over_r(r2.sqrt());
                    let g = d * f;
                    let (m_b, rho_b, p_b) = (fluid.mass[b], fluid.rho[b], fluid.p[b]);
                    let vab = va - fluid.vel[b];
                    dr += m_b * vab.dot(&g);
                    let pterm = if CONSISTENT {
                        (p_b - p_a) / (rho_a * rho_b)
                    } else {
                        pa_rho2 + p_b / (rho_b * rho_b)
                    };
                    dv -= g * (m_b * pterm);
                    if STRESS {
                        let t = fluid.tau[a] / (rho_a * rho_a) + fluid.tau[b] / (rho_b * rho_b);
                        dv += (t * g) * m_b;
                    } else {
                        let visc =
                            m_b * (mu_a + fluid.mu[b]) * r2 * f / (rho_a * rho_b * (r2 + eta2));
                        dv += vab * visc;
                    }
                },
            );
            for_each_neighbour(
                ctx.wrap,
                &xa,
                &st,
                ctx.boundary_start,
                wall.pos,
                r2max,
                |w, d, r2| {
                    let f = k.dw_over_r(r2.sqrt());
                    let g = d * f;
                    let (rho_b, p_b) = (wall.rho[w], wall.p[w]);
                    let m_b = rho_b * wall.volume;
                    dr += m_b * va.dot(&g);
                    let pterm = if CONSISTENT {
                        (p_b - p_a) / (rho_a * rho_b)
                    } else {
                        pa_rho2 + p_b / (rho_b * rho_b)
                    };
                    dv -= g * (m_b * pterm);
                    if STRESS {
                        let t = fluid.tau[a] / (rho_a * rho_a) + wall.tau[w] / (rho_b * rho_b);
                        dv += (t * g) * m_b;
                    } else {
                        let visc = m_b * 2.0 * mu_a * r2 * f / (rho_a * rho_b * (r2 + eta2));
                        dv += (va - wall.v_ghost[w]) * visc;
                    }
                },
            );
            *acc_a = dv + ctx.body_force;
            *drho_a = dr;
        });
}
