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

pub use crate::forms::NoSlip;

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
                    NoSlip::Ghost | NoSlip::Mirror => -svw / sw,
                    NoSlip::Zero => Vec3::zeros(),
                    NoSlip::Free => svw / sw,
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

    /// The Shepard sums in lanes, on the baseline and (where the CPU has it) the AVX2 copy,
    /// against the sums written out pair by pair, for boundary points in and around a
    /// disordered fluid cloud; and what [`extrapolate`] makes of the selected copy's sums (the
    /// body force term, the pressure clamp, the ghost velocity, the rest state where no fluid
    /// is near).
    #[test]
    fn lanes_on_both_copies_match_the_pair_sums() {
        use crate::lanes::{copies_to_test, with_simd};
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
        let mut ctx = cloud.context(1.0);
        ctx.body_force = Vec3::new(0.5, -1.0, -9.81);
        let k = ctx.kernel;
        // Around the cloud, and three points out of reach of any fluid.
        let mut walls: Vec<Vec3> = (0..400)
            .map(|_| rnd_vec(&mut seed) * 10.0 - Vec3::repeat(1.0))
            .collect();
        walls.extend([
            Vec3::repeat(-2.5),
            Vec3::new(11.5, 4.0, 4.0),
            Vec3::new(4.0, 4.0, -3.5),
        ]);
        type Sums = (Real, Real, Vec3, Vec3);
        // The sums, and the sums of the magnitudes of their terms (the scales of rounding).
        let pair_sums = |xw: &Vec3| -> (Sums, Sums) {
            let (mut s, mut m) = (
                (0.0, 0.0, Vec3::zeros(), Vec3::zeros()),
                (0.0, 0.0, Vec3::zeros(), Vec3::zeros()),
            );
            for f in 0..n {
                let d = xw - cloud.pos[f];
                let r2 = d.norm_squared();
                if r2 > 0.0 && r2 < 9.0 {
                    let wf = k.w(r2.sqrt());
                    s.0 += wf;
                    s.1 += p[f] * wf;
                    s.2 += d * (rho[f] * wf);
                    s.3 += vel[f] * wf;
                    m.1 += p[f].abs() * wf;
                    m.2 += d.abs() * (rho[f] * wf);
                    m.3 += vel[f].abs() * wf;
                }
            }
            m.0 = s.0;
            (s, m)
        };
        let want: Vec<_> = walls.iter().map(pair_sums).collect();
        let pairs = walls
            .iter()
            .map(|xw| {
                let r2 = |x: &Vec3| (xw - x).norm_squared();
                cloud
                    .pos
                    .iter()
                    .filter(|x| r2(x) > 0.0 && r2(x) < 9.0)
                    .count()
            })
            .sum::<usize>();
        let copies = copies_to_test();
        let mut results: Vec<Vec<Sums>> = Vec::new();
        for &simd in &copies {
            let got: Vec<Sums> = walls
                .iter()
                .map(|xw| {
                    with_simd(
                        simd,
                        #[inline(always)]
                        |s| shepard_sums(s, &ctx, &fluid, xw),
                    )
                })
                .collect();
            let mut worst: Real = 0.0;
            for (g, (s, m)) in got.iter().zip(&want) {
                if s.0 == 0.0 {
                    assert_eq!(
                        *g,
                        (0.0, 0.0, Vec3::zeros(), Vec3::zeros()),
                        "no fluid near"
                    );
                    continue;
                }
                let rel = |x: Vec3, y: Vec3, m: Vec3| {
                    (0..3)
                        .map(|c| (x[c] - y[c]).abs() / m[c])
                        .fold(0.0, Real::max)
                };
                worst = worst
                    .max((g.0 - s.0).abs() / m.0)
                    .max((g.1 - s.1).abs() / m.1)
                    .max(rel(g.2, s.2, m.2))
                    .max(rel(g.3, s.3, m.3));
            }
            println!(
                "wall Shepard sums, {} lanes against the pair sums ({pairs} pairs): {worst:.1e}",
                simd.name()
            );
            // Measured 1.9e-15.
            assert!(pairs > 20_000 && worst < 1e-13, "{pairs} {worst}");
            results.push(got);
        }
        let same = results[0] == *results.last().unwrap();
        println!("wall Shepard sums: the copies bitwise equal: {same}");
        // The driver: the selected copy's sums through eq. 27, clamped at p_min.
        let selected = copies.iter().position(|&s| s == Simd::selected()).unwrap();
        let eos = EquationOfState::Linear {
            rho0: 1000.0,
            c: 10.0,
        };
        let nw = walls.len();
        let (mut wp, mut wr, mut wv, mut ws) = (
            vec![0.0; nw],
            vec![0.0; nw],
            vec![Vec3::zeros(); nw],
            vec![0.0; nw],
        );
        let p_min = 10.0;
        let out = WallState {
            p: &mut wp,
            rho: &mut wr,
            v_ghost: &mut wv,
            wsum: &mut ws,
        };
        extrapolate(&ctx, &fluid, &[], &walls, &eos, NoSlip::Ghost, p_min, out);
        let (mut clamped, mut lone) = (0, 0);
        for (w, &(sw, spw, srx, svw)) in results[selected].iter().enumerate() {
            assert_eq!(ws[w], sw, "{w}");
            let (p_want, v_want) = if sw > 0.0 {
                let p = (spw + ctx.body_force.dot(&srx)) / sw;
                clamped += (p < p_min) as usize;
                (p.max(p_min), -svw / sw)
            } else {
                lone += 1;
                (eos.pressure(1000.0), Vec3::zeros())
            };
            assert_eq!((wp[w], wv[w]), (p_want, v_want), "{w}");
            assert_eq!(wr[w], eos.density(p_want), "{w}");
        }
        println!("extrapolate: {clamped} clamped to p_min, {lone} with no fluid near, of {nw}");
        assert!(
            clamped > 0 && lone == 3 && clamped + lone < nw,
            "{clamped} {lone}"
        );
    }
}
