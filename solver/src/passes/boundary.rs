//! Wall and dummy particle state from the fluid nearby: Adami, Hu & Adams (JCP 2012), eq. 27.
//!
//! `p_w = [ sum_f p_f W_wf + (F - a_w) . sum_f rho_f x_wf W_wf ] / sum_f W_wf`, `rho_w` from the
//! equation of state, and the no-slip ghost velocity `v_w = 2 v_wall - sum_f v_f W_wf / sum_f W_wf`
//! used in the viscous terms. Walls are fixed (`v_wall = a_w = 0`). A boundary particle with no
//! fluid within its support takes the rest state; it then interacts with no fluid particle.

use super::{StepContext, MIN_CHUNK};
use crate::material::EquationOfState;
use crate::math::{Mat3, Real, Vec3};
use crate::neighbors::{for_each_neighbour, Wrap};
use rayon::prelude::*;

/// How the boundary enforces no-slip in the viscous terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoSlip {
    /// Adami's ghost velocity, mirrored from the fluid's Shepard average.
    Ghost,
    /// Boundary particles keep zero velocity (Morris et al. 1997).
    Zero,
}

/// Outputs of [`extrapolate`], one slot per boundary particle.
pub struct WallState<'a> {
    /// Pressure, Pa.
    pub p: &'a mut [Real],
    /// Density, kg/m^3.
    pub rho: &'a mut [Real],
    /// Ghost velocity, m/s.
    pub v_ghost: &'a mut [Vec3],
    /// Shepard sum `sum_f W_wf`, 1/m^3 (zero: no fluid nearby).
    pub wsum: &'a mut [Real],
}

/// Fluid fields the boundary extrapolates from.
pub struct FluidNear<'a> {
    /// Positions, m.
    pub pos: &'a [Vec3],
    /// Velocities, m/s.
    pub vel: &'a [Vec3],
    /// Densities, kg/m^3.
    pub rho: &'a [Real],
    /// Pressures, Pa.
    pub p: &'a [Real],
}

/// Extrapolates pressure, density and ghost velocity to every boundary particle; the pressure
/// is kept at or above `p_min` (`Real::MIN`: unclamped; 0: walls never pull on the fluid).
///
/// Why a clamp: where a thin film spreads over a wall (a drop's lamella at Re >= 50) its
/// pressure goes negative, and so does the wall's extrapolated from it; the wall then sucks the
/// film's lowest layer onto it, against the wall repulsion. Clamped, the Newtonian drop at
/// nu = 4e-4 (D/dx = 10) ran to its end within 5 % density; unclamped it stopped at 11 ms.
#[allow(clippy::too_many_arguments)]
pub fn extrapolate<W: Wrap>(
    ctx: &StepContext<'_, W>,
    fluid: &FluidNear<'_>,
    fluid_near: &[bool],
    wall_pos: &[Vec3],
    eos: &EquationOfState,
    no_slip: NoSlip,
    p_min: Real,
    out: WallState<'_>,
) {
    let k = ctx.kernel;
    let r2max = ctx.support2();
    let rest_p = eos.pressure(match *eos {
        EquationOfState::Linear { rho0, .. } | EquationOfState::Quadratic { rho0, .. } => rho0,
    });
    out.p
        .par_iter_mut()
        .zip(out.rho.par_iter_mut())
        .zip(out.v_ghost.par_iter_mut())
        .zip(out.wsum.par_iter_mut())
        .enumerate()
        .with_min_len(MIN_CHUNK)
        .for_each(|(w, (((p, rho), vg), ws))| {
            let xw = wall_pos[w];
            let c = ctx.grid.coords(&xw);
            if !fluid_near.is_empty() && !fluid_near[ctx.grid.index(c)] {
                // No fluid in any neighbouring cell: nothing to extrapolate (most of a mold
                // that is filling, most of a tank's walls).
                *ws = 0.0;
                *p = rest_p;
                *rho = eos.density(rest_p);
                *vg = Vec3::zeros();
                return;
            }
            let st = ctx.grid.stencil_around(&xw);
            let (mut sw, mut spw) = (0.0, 0.0);
            let (mut srx, mut svw) = (Vec3::zeros(), Vec3::zeros());
            for_each_neighbour(
                ctx.wrap,
                &xw,
                &st,
                ctx.fluid_start,
                fluid.pos,
                r2max,
                |f, d, r2| {
                    let wf = k.w(r2.sqrt());
                    sw += wf;
                    spw += fluid.p[f] * wf;
                    srx += d * (fluid.rho[f] * wf);
                    svw += fluid.vel[f] * wf;
                },
            );
            *ws = sw;
            if sw > 0.0 {
                *p = ((spw + ctx.body_force.dot(&srx)) / sw).max(p_min);
                *rho = eos.density(*p);
                *vg = match no_slip {
                    NoSlip::Ghost => -svw / sw,
                    NoSlip::Zero => Vec3::zeros(),
                };
            } else {
                *p = rest_p;
                *rho = eos.density(rest_p);
                *vg = Vec3::zeros();
            }
        });
}

/// Extrapolates the fluid's extra stress to the boundary (Shepard average), for the stress form
/// of the momentum equation. Uses the Shepard sums left by [`extrapolate`].
pub fn extrapolate_stress<W: Wrap>(
    ctx: &StepContext<'_, W>,
    fluid_pos: &[Vec3],
    fluid_tau: &[Mat3],
    wall_pos: &[Vec3],
    wsum: &[Real],
    out: &mut [Mat3],
) {
    let k = ctx.kernel;
    let r2max = ctx.support2();
    out.par_iter_mut()
        .enumerate()
        .with_min_len(MIN_CHUNK)
        .for_each(|(w, tau)| {
            *tau = Mat3::zeros();
            if wsum[w] == 0.0 {
                return;
            }
            let xw = wall_pos[w];
            let st = ctx.grid.stencil_around(&xw);
            let mut s = Mat3::zeros();
            for_each_neighbour(
                ctx.wrap,
                &xw,
                &st,
                ctx.fluid_start,
                fluid_pos,
                r2max,
                |f, _, r2| s += fluid_tau[f] * k.w(r2.sqrt()),
            );
            *tau = s / wsum[w];
        });
}
