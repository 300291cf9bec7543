//! XSPH (Monaghan 1989): particles drift with a velocity smoothed over their neighbours,
//! `dx_a/dt = v_a + eps sum_b (m_b / rho_ab) (v_b - v_a) W_ab`, `rho_ab = (rho_a + rho_b)/2`.
//!
//! It keeps neighbouring particles from interpenetrating in fast, nearly inviscid flow (the dam
//! break's splash) without changing the momentum equation: only the drift sees it. The sum runs
//! over fluid neighbours (walls do not move); buffer particles of an inflow keep their
//! prescribed motion, so their correction is zero.

use super::{FluidView, StepContext, MIN_CHUNK};
use crate::math::{Real, Vec3};
use crate::neighbors::{for_each_neighbour, Wrap};
use crate::particles::kind;
use rayon::prelude::*;

/// Writes the XSPH velocity correction of every fluid particle into `out`, m/s (zero for the
/// inflow buffer, by `kinds`).
pub fn compute<W: Wrap>(
    ctx: &StepContext<'_, W>,
    f: &FluidView<'_>,
    kinds: &[u8],
    eps: Real,
    out: &mut [Vec3],
) {
    let k = ctx.kernel;
    let r2max = ctx.support2();
    out.par_iter_mut()
        .enumerate()
        .with_min_len(MIN_CHUNK)
        .for_each(|(a, dv)| {
            if kind::is_buffer(kinds[a]) {
                *dv = Vec3::zeros();
                return;
            }
            let (xa, va, rho_a) = (f.pos[a], f.vel[a], f.rho[a]);
            let st = ctx.grid.stencil_around(&xa);
            let mut sum = Vec3::zeros();
            for_each_neighbour(
                ctx.wrap,
                &xa,
                &st,
                ctx.fluid_start,
                f.pos,
                r2max,
                |b, _, r2| {
                    let w = k.w(r2.sqrt()) * f.mass[b] * 2.0 / (rho_a + f.rho[b]);
                    sum += (f.vel[b] - va) * w;
                },
            );
            *dv = sum * eps;
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::passes::testing::{rnd, Cloud};

    /// A uniform velocity has no correction; a random one is pulled toward the local mean
    /// (the correction opposes the particle's deviation from its neighbours), and the mass-
    /// weighted sum of corrections vanishes (XSPH conserves linear momentum).
    #[test]
    fn xsph_smooths_and_conserves_momentum() {
        let dx = 1.0;
        let mut pos = Vec::new();
        for k in 0..8 {
            for j in 0..8 {
                for i in 0..8 {
                    pos.push(Vec3::new(i as Real, j as Real, k as Real) * dx);
                }
            }
        }
        let cloud = Cloud::new(pos, 3.0 * dx);
        let n = cloud.pos.len();
        let ctx = cloud.context(dx);
        let (rho, mass, kinds) = (vec![1000.0; n], vec![1000.0; n], vec![0u8; n]);
        let uniform = vec![Vec3::new(1.0, -2.0, 0.5); n];
        let mut out = vec![Vec3::zeros(); n];
        let input = |vel| FluidView {
            pos: &cloud.pos,
            vel,
            rho: &rho,
            mass: &mass,
            p: &[],
            mu: &[],
            tau: &[],
            art: &[],
        };
        compute(&ctx, &input(&uniform), &kinds, 0.5, &mut out);
        assert!(out.iter().all(|v| v.norm() < 1e-12));
        let mut seed = 7;
        let noisy: Vec<Vec3> = (0..n)
            .map(|_| Vec3::new(rnd(&mut seed), rnd(&mut seed), rnd(&mut seed)) - Vec3::repeat(0.5))
            .collect();
        compute(&ctx, &input(&noisy), &kinds, 0.5, &mut out);
        let total: Vec3 = out.iter().sum();
        let opposing = noisy.iter().zip(&out).map(|(v, c)| v.dot(c)).sum::<Real>();
        println!(
            "XSPH: momentum of the corrections {:.2e}, <v, dv> {opposing:.3}",
            total.norm()
        );
        assert!(total.norm() < 1e-9, "{total}");
        assert!(opposing < 0.0);
    }
}
