//! Density re-initialisation by a Shepard filter (Colagrossi & Landrini 2003), every few steps:
//! `rho_a = sum_b m_b W_ab / sum_b (m_b / rho_b) W_ab`, over fluid neighbours and the particle
//! itself.
//!
//! Why: the continuity equation sees a free-surface particle's neighbourhood cut off on one
//! side. In a sheet that spreads and thins (a drop's lamella, a splash) the in-plane stretching
//! is seen whole and the thinning only in part, so the summed divergence is positive and the
//! density of the sheet drifts down, step after step; the linear EOS turns that into tension,
//! and the sheet clumps and breaks (the low-viscosity drop stopped with its rim at 0.89 rho0).
//! The Shepard sum is a kernel-weighted average of the neighbours' densities, normalised by the
//! neighbours actually there, so a truncated neighbourhood does not bias it: the drift is reset.
//! Mass is untouched (each particle keeps its own). Inflow buffer particles keep their
//! prescribed density.

use super::{StepContext, MIN_CHUNK};
use crate::math::{Real, Vec3};
use crate::neighbors::{for_each_neighbour, Wrap};
use crate::particles::kind;
use rayon::prelude::*;

/// Writes the Shepard-filtered density of every fluid particle into `out`, kg/m^3.
pub fn shepard<W: Wrap>(
    ctx: &StepContext<'_, W>,
    pos: &[Vec3],
    rho: &[Real],
    mass: &[Real],
    kinds: &[u8],
    out: &mut [Real],
) {
    let k = ctx.kernel;
    let r2max = ctx.support2();
    let w0 = k.w(0.0);
    out.par_iter_mut()
        .enumerate()
        .with_min_len(MIN_CHUNK)
        .for_each(|(a, out)| {
            if kind::is_buffer(kinds[a]) {
                *out = rho[a];
                return;
            }
            let xa = pos[a];
            let st = ctx.grid.stencil_around(&xa);
            let (mut sum_m, mut sum_v) = (mass[a] * w0, mass[a] / rho[a] * w0);
            for_each_neighbour(
                ctx.wrap,
                &xa,
                &st,
                ctx.fluid_start,
                pos,
                r2max,
                |b, _, r2| {
                    let w = k.w(r2.sqrt()) * mass[b];
                    sum_m += w;
                    sum_v += w / rho[b];
                },
            );
            *out = sum_m / sum_v;
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::passes::testing::{rnd, Cloud};

    /// A uniform density stays as it is, inside and at the edge of a cloud; a disordered one
    /// is smoothed (its spread shrinks) without leaving its range; a buffer particle is kept.
    #[test]
    fn averages_without_bias_at_a_truncated_edge() {
        let mut seed = 3;
        let pos: Vec<Vec3> = (0..2000)
            .map(|_| Vec3::new(rnd(&mut seed), rnd(&mut seed), rnd(&mut seed)) * 8.0)
            .collect();
        let cloud = Cloud::new(pos, 3.0);
        let ctx = cloud.context(1.0);
        let n = cloud.pos.len();
        let mass = vec![1.0; n];
        let mut kinds = vec![kind::FLUID; n];
        let mut out = vec![0.0; n];
        let uniform = vec![1000.0; n];
        shepard(&ctx, &cloud.pos, &uniform, &mass, &kinds, &mut out);
        let worst = out.iter().map(|r| (r - 1000.0).abs()).fold(0.0, Real::max);
        assert!(worst < 1e-9, "uniform density changed by {worst}");

        let noisy: Vec<Real> = (0..n).map(|_| 1000.0 + 40.0 * rnd(&mut seed)).collect();
        kinds[0] = kind::INFLOW;
        shepard(&ctx, &cloud.pos, &noisy, &mass, &kinds, &mut out);
        let spread = |v: &[Real]| {
            let mean = v.iter().sum::<Real>() / v.len() as Real;
            (v.iter().map(|x| (x - mean).powi(2)).sum::<Real>() / v.len() as Real).sqrt()
        };
        let (before, after) = (spread(&noisy), spread(&out));
        println!("Shepard filter: spread {before:.2} -> {after:.2} kg/m^3");
        assert!(after < 0.5 * before, "{before} -> {after}");
        let (lo, hi) = noisy
            .iter()
            .fold((Real::MAX, Real::MIN), |(l, h), &x| (l.min(x), h.max(x)));
        assert!(out.iter().all(|&r| r >= lo && r <= hi));
        assert_eq!(out[0], noisy[0], "the buffer keeps its density");
    }
}
