//! Wall and dummy particle state from the fluid nearby: Adami, Hu & Adams (JCP 2012), eq. 27.
//!
//! `p_w = [ sum_f p_f W_wf + (F - a_w) . sum_f rho_f x_wf W_wf ] / sum_f W_wf`, `rho_w` from the
//! equation of state, and the no-slip ghost velocity `v_w = 2 v_wall - sum_f v_f W_wf / sum_f W_wf`
//! used in the viscous terms. Walls are fixed (`v_wall = a_w = 0`). A boundary particle with no
//! fluid within its support takes the rest state; it then interacts with no fluid particle.

use super::{StepContext, MIN_CHUNK};
use crate::lanes::{gather, gather_vec, with_best_simd, Lanes, Simd};
use crate::material::EquationOfState;
use crate::math::{Mat3, Real, Vec3};
use crate::neighbors::{for_each_neighbour, for_each_neighbour_batch, Wrap};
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
            let (sw, spw, srx, svw) = with_best_simd(
                #[inline(always)]
                |simd| shepard_sums(simd, ctx, fluid, &xw),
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

/// The sums of [`extrapolate`] over the fluid neighbours of a boundary particle at `xw`, four
/// neighbours at a time: `sum W`, `sum p W`, `sum rho x_wf W` and `sum v W`.
#[inline(always)]
fn shepard_sums<W: Wrap>(
    simd: Simd,
    ctx: &StepContext<'_, W>,
    fluid: &FluidNear<'_>,
    xw: &Vec3,
) -> (Real, Real, Vec3, Vec3) {
    let k = ctx.kernel;
    let z = Lanes::splat(0.0);
    let (mut sw, mut spw, mut srx, mut svw) = (z, z, [z; 3], [z; 3]);
    let st = ctx.grid.stencil_around(xw);
    let (start, pos, r2max) = (ctx.fluid_start, fluid.pos, ctx.support2());
    for_each_neighbour_batch(
        simd,
        ctx.wrap,
        xw,
        &st,
        start,
        pos,
        r2max,
        0,
        #[inline(always)]
        |batch| {
            for (ib, d) in batch.lanes() {
                let wf = k.w_lanes((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt());
                sw += wf;
                spw += gather(&ib, |f| fluid.p[f]) * wf;
                let rho_w = gather(&ib, |f| fluid.rho[f]) * wf;
                let v = gather_vec(&ib, fluid.vel);
                for c in 0..3 {
                    srx[c] += d[c] * rho_w;
                    svw[c] += v[c] * wf;
                }
            }
        },
    );
    let sum3 = |s: [Lanes; 3]| Vec3::new(s[0].reduce_add(), s[1].reduce_add(), s[2].reduce_add());
    (sw.reduce_add(), spw.reduce_add(), sum3(srx), sum3(svw))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::passes::testing::{rnd, rnd_vec, Cloud};

    /// The Shepard sums in lanes (baseline and best SIMD copies) against the sums written out
    /// pair by pair, for boundary points in and around a disordered fluid cloud.
    #[test]
    fn lanes_match_the_pair_sums() {
        let mut seed = 11;
        let pos: Vec<Vec3> = (0..1500).map(|_| rnd_vec(&mut seed) * 8.0).collect();
        let cloud = Cloud::new(pos, 3.0);
        let n = cloud.pos.len();
        let vel: Vec<Vec3> = (0..n).map(|_| rnd_vec(&mut seed)).collect();
        let rho: Vec<Real> = (0..n).map(|_| 1000.0 + 20.0 * rnd(&mut seed)).collect();
        let p: Vec<Real> = (0..n).map(|_| 100.0 * rnd(&mut seed) - 20.0).collect();
        let fluid = FluidNear {
            pos: &cloud.pos,
            vel: &vel,
            rho: &rho,
            p: &p,
        };
        let ctx = cloud.context(1.0);
        let k = ctx.kernel;
        let (mut worst, mut pairs) = (0.0 as Real, 0);
        for _ in 0..400 {
            let xw = rnd_vec(&mut seed) * 10.0 - Vec3::repeat(1.0);
            let (mut sw, mut spw, mut srx, mut svw) = (0.0, 0.0, Vec3::zeros(), Vec3::zeros());
            // Scales: the sums of the magnitudes.
            let (mut sp_abs, mut srx_abs, mut svw_abs) = (0.0, 0.0, 0.0);
            for f in 0..n {
                let d = xw - cloud.pos[f];
                let r2 = d.norm_squared();
                if r2 > 0.0 && r2 < 9.0 {
                    pairs += 1;
                    let wf = k.w(r2.sqrt());
                    sw += wf;
                    spw += p[f] * wf;
                    srx += d * (rho[f] * wf);
                    svw += vel[f] * wf;
                    sp_abs += p[f].abs() * wf;
                    srx_abs += d.norm() * rho[f] * wf;
                    svw_abs += vel[f].norm() * wf;
                }
            }
            let base = shepard_sums(Simd::BASELINE, &ctx, &fluid, &xw);
            let best = with_best_simd(|simd| shepard_sums(simd, &ctx, &fluid, &xw));
            for got in [base, best] {
                if sw == 0.0 {
                    assert_eq!(
                        got,
                        (0.0, 0.0, Vec3::zeros(), Vec3::zeros()),
                        "no fluid near"
                    );
                    continue;
                }
                worst = worst
                    .max((got.0 - sw).abs() / sw)
                    .max((got.1 - spw).abs() / sp_abs)
                    .max((got.2 - srx).norm() / srx_abs)
                    .max((got.3 - svw).norm() / svw_abs);
            }
        }
        println!("wall Shepard sums, lanes against the pair sums ({pairs} pairs): {worst:.1e}");
        assert!(pairs > 20_000 && worst < 1e-12, "{pairs} {worst}");
    }
}
