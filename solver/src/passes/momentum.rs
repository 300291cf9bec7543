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
//!   with `mu_b = mu_a` and the ghost velocity for a boundary neighbour;
//!   central form (Monaghan & Gingold 1983, Cleary 1998: a central pair force, so it conserves
//!   angular momentum and gives exactly nothing for a rigid rotation):
//!   `(d + 2) sum_b m_b (mu_a + mu_b) (v_ab . x_ab) / (rho_a rho_b (r^2 + 0.01 h^2)) grad_a W_ab`,
//!   `d = 3`, which tends to `nu (lap v + 2 grad div v)`. The Morris form's pair force lies along
//!   `v_ab`: at a free surface, where the kernel is cut, it drags on a rotating (bending) thread.
//! - Density diffusion (delta-SPH, Molteni & Colagrossi 2009), when on:
//!   `delta h c sum_b V_b 2 (rho_a - rho_b) (x_ab . grad_a W_ab) / (r^2 + 0.01 h^2)`, fluid pairs only.
//! - Lennard-Jones repulsion from the wall layer, when on (docs/method.md, section 14, a backstop
//!   against penetration at fast fronts and high-pressure corners):
//!   `D [ (r0/r)^12 - (r0/r)^4 ] x_ab / r^2` for wall particles closer than r0 = dx.
//! - Plus the body force.
//!
//! The forms are compile-time parameters, so a pair pays only for the terms its scene uses.

use super::{FluidView, StepContext, WallView, MIN_CHUNK};
use crate::lanes::{gather, gather_vec, with_best_simd, Lanes, Simd};
use crate::math::{Real, Vec3};
use crate::neighbors::{for_each_neighbour, for_each_neighbour_batch, Stencil, Wrap};
use crate::particles::kind;
use rayon::prelude::*;

pub use crate::forms::{PressureForm, ViscousForm};

/// The viscous forms, as the `VISC` parameter of [`rates`].
pub mod visc {
    /// Morris et al. (1997): pair force along `v_ab`.
    pub const MORRIS: u8 = 0;
    /// Monaghan-Cleary-Gingold: central pair force along `x_ab`.
    pub const CENTRAL: u8 = 1;
    /// Divergence of the extra stress (the paper's).
    pub const STRESS: u8 = 2;
}

/// Factor `d + 2` of the central viscous form in three dimensions.
const CENTRAL_FACTOR: Real = 5.0;

/// Computes `dv/dt` and `d rho/dt` of every fluid particle.
///
/// `CONSISTENT` picks the consistent pressure gradient over the symmetric one; `VISC` the viscous
/// term ([`visc`]: Morris, central or stress form); `DIFFUSION` adds delta-SPH density diffusion
/// with coefficient `ctx.density_diffusion` (delta h c); `ART` adds the artificial stress
/// `m_b (R_a + R_b) f_ab^n . grad_a W_ab` between fluid particles (see
/// [`super::artificial_stress`]); `AV` adds Monaghan's artificial viscosity
/// `-m_b Pi_ab grad_a W_ab` for approaching pairs, fluid and wall.
pub fn rates<
    W: Wrap,
    const CONSISTENT: bool,
    const VISC: u8,
    const DIFFUSION: bool,
    const ART: bool,
    const AV: bool,
>(
    ctx: &StepContext<'_, W>,
    fluid: &FluidView<'_>,
    wall: &WallView<'_>,
    acc: &mut [Vec3],
    drho: &mut [Real],
) {
    acc.par_iter_mut()
        .zip(drho.par_iter_mut())
        .enumerate()
        .with_min_len(MIN_CHUNK)
        .for_each(|(a, (acc_a, drho_a))| {
            // The whole particle is compiled twice, for AVX2 and the baseline.
            (*acc_a, *drho_a) = with_best_simd(
                #[inline(always)]
                |simd| {
                    particle_rates::<W, CONSISTENT, VISC, DIFFUSION, ART, AV>(
                        simd, ctx, fluid, wall, a,
                    )
                },
            )
        });
}

/// `dv/dt` and `d rho/dt` of fluid particle `a`, as [`rates`] describes.
#[inline(always)]
fn particle_rates<
    W: Wrap,
    const CONSISTENT: bool,
    const VISC: u8,
    const DIFFUSION: bool,
    const ART: bool,
    const AV: bool,
>(
    simd: Simd,
    ctx: &StepContext<'_, W>,
    fluid: &FluidView<'_>,
    wall: &WallView<'_>,
    a: usize,
) -> (Vec3, Real) {
    let k = ctx.kernel;
    let r2max = ctx.support2();
    let eta2 = 0.01 * k.h() * k.h();
    let (d_lj, r0) = ctx.repulsion;
    let (av_alpha_c, av_beta) = ctx.artificial_viscosity;
    // Monaghan's Pi_ab for a pair approaching at v_ab . x_ab = vr < 0 (else zero).
    // Branch-free: whether a pair approaches is a coin toss the predictor cannot learn.
    let pi_ab = |vr: Real, r2: Real, rho_mean: Real| -> Real {
        let mu = k.h() * vr.min(0.0) / (r2 + eta2);
        (-av_alpha_c * mu + av_beta * mu * mu) / rho_mean
    };
    let xa = fluid.pos[a];
    let va = fluid.vel[a];
    let (rho_a, p_a) = (fluid.rho[a], fluid.p[a]);
    let mu_a = fluid.mu[a];
    let pa_rho2 = p_a / (rho_a * rho_a);
    // Pressure factor of a pair, the same for fluid and wall neighbours.
    let pressure_term = |p_b: Real, rho_b: Real| {
        if CONSISTENT {
            (p_b - p_a) / (rho_a * rho_b)
        } else {
            pa_rho2 + p_b / (rho_b * rho_b)
        }
    };
    const { assert!(VISC <= visc::STRESS) };
    let stress = VISC == visc::STRESS;
    let st = ctx.grid.stencil_around(&xa);
    let mut dv = Vec3::zeros();
    let mut dr: Real = 0.0;
    if stress || ART {
        for_each_neighbour(
            ctx.wrap,
            &xa,
            &st,
            ctx.fluid_start,
            fluid.pos,
            r2max,
            |b, d, r2| {
                let r = r2.sqrt();
                let f = k.dw_over_r(r);
                let g = d * f;
                let (m_b, rho_b, p_b) = (fluid.mass[b], fluid.rho[b], fluid.p[b]);
                let vab = va - fluid.vel[b];
                if AV {
                    dv -= g * (m_b * pi_ab(vab.dot(&d), r2, 0.5 * (rho_a + rho_b)));
                }
                if ART {
                    let (inv_wdx, n) = ctx.artificial_stress;
                    let fab = pow_small(k.w(r) * inv_wdx, n);
                    dv += ((fluid.art[a] + fluid.art[b]) * g) * (m_b * fab);
                }
                dr += m_b * vab.dot(&g);
                if DIFFUSION {
                    let psi = 2.0 * (m_b / rho_b) * (rho_a - rho_b) * r2 * f / (r2 + eta2);
                    dr += ctx.density_diffusion * psi;
                }
                let pterm = pressure_term(p_b, rho_b);
                dv -= g * (m_b * pterm);
                if stress {
                    let t = fluid.tau[a] / (rho_a * rho_a) + fluid.tau[b] / (rho_b * rho_b);
                    dv += (t * g) * m_b;
                } else if VISC == visc::CENTRAL {
                    let mu_sum = mu_a + fluid.mu[b];
                    let visc =
                        CENTRAL_FACTOR * m_b * mu_sum * vab.dot(&d) / (rho_a * rho_b * (r2 + eta2));
                    dv += g * visc;
                } else {
                    let visc = m_b * (mu_a + fluid.mu[b]) * r2 * f / (rho_a * rho_b * (r2 + eta2));
                    dv += vab * visc;
                }
            },
        );
    }
    // The Morris-form sums in lanes, fluid and wall neighbours into the same lanes.
    let mut lanes = LaneSums::new(ctx, fluid, a);
    if !(stress || ART) {
        fluid_pairs_in_lanes::<W, CONSISTENT, VISC, DIFFUSION, AV>(
            simd, ctx, fluid, a, &st, &mut lanes,
        );
    }
    // The stress form's wall terms stay scalar (the extrapolated wall stress).
    if stress {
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
                let pterm = pressure_term(p_b, rho_b);
                dv -= g * (m_b * pterm);
                if AV {
                    let pi = pi_ab(va.dot(&d), r2, 0.5 * (rho_a + rho_b));
                    dv -= g * (m_b * pi * ctx.wall_terms.1);
                }
                if d_lj > 0.0 && r2 < r0 * r0 && wall.kind[w] == kind::WALL {
                    let q2 = r0 * r0 / r2;
                    let q4 = q2 * q2;
                    dv += d * (d_lj * (q4 * q4 * q4 - q4) / r2);
                }
                let t = fluid.tau[a] / (rho_a * rho_a) + wall.tau[w] / (rho_b * rho_b);
                dv += (t * g) * (m_b * ctx.wall_terms.0);
            },
        );
    } else {
        wall_pairs_in_lanes::<W, CONSISTENT, VISC, AV>(simd, ctx, fluid, wall, a, &st, &mut lanes);
    }
    let (lane_dv, lane_dr) = lanes.total();
    (dv + lane_dv + ctx.body_force, dr + lane_dr)
}

/// Adds particle `a`'s fluid-neighbour terms (momentum without the body force, continuity) for
/// the Morris or central viscous term to `sum`, four neighbours at a time in SIMD lanes: the same terms as the
/// scalar pair function of [`rates`], lane by lane (the sums differ only by rounding, in their
/// order of addition).
#[inline(always)]
fn fluid_pairs_in_lanes<
    W: Wrap,
    const CONSISTENT: bool,
    const VISC: u8,
    const DIFFUSION: bool,
    const AV: bool,
>(
    simd: Simd,
    ctx: &StepContext<'_, W>,
    fluid: &FluidView<'_>,
    a: usize,
    st: &Stencil,
    sum: &mut LaneSums,
) {
    let (xa, start, pos, r2max) = (&fluid.pos[a], ctx.fluid_start, fluid.pos, ctx.support2());
    for_each_neighbour_batch(
        simd,
        ctx.wrap,
        xa,
        st,
        start,
        pos,
        r2max,
        a as u32,
        #[inline(always)]
        |batch| {
            for (ib, d) in batch.lanes() {
                let vb = gather_vec(&ib, fluid.vel);
                let vab = [0, 1, 2].map(|c| sum.va[c] - vb[c]);
                let mu_sum = sum.mu_a + gather(&ib, |b| fluid.mu[b]);
                let m_b = gather(&ib, |b| fluid.mass[b]);
                let rho_b = gather(&ib, |b| fluid.rho[b]);
                let p_b = gather(&ib, |b| fluid.p[b]);
                let av = Lanes::splat(1.0);
                sum.add::<CONSISTENT, VISC, DIFFUSION, AV>(
                    d, vab, vab, m_b, rho_b, p_b, mu_sum, av,
                );
            }
        },
    );
}

/// Adds particle `a`'s wall-neighbour terms (no stress form) to `sum`, four at a time: as the scalar
/// wall pair function of [`rates`] with the Morris or central term, lane by lane.
#[inline(always)]
fn wall_pairs_in_lanes<W: Wrap, const CONSISTENT: bool, const VISC: u8, const AV: bool>(
    simd: Simd,
    ctx: &StepContext<'_, W>,
    fluid: &FluidView<'_>,
    wall: &WallView<'_>,
    a: usize,
    st: &Stencil,
    sum: &mut LaneSums,
) {
    let (d_lj, r0) = ctx.repulsion;
    let (xa, start, pos, r2max) = (&fluid.pos[a], ctx.boundary_start, wall.pos, ctx.support2());
    for_each_neighbour_batch(
        simd,
        ctx.wrap,
        xa,
        st,
        start,
        pos,
        r2max,
        0,
        #[inline(always)]
        |batch| {
            for (ib, d) in batch.lanes() {
                let va = sum.va;
                let vb = gather_vec(&ib, wall.v_ghost);
                let v_visc = [0, 1, 2].map(|c| va[c] - vb[c]);
                let rho_b = gather(&ib, |b| wall.rho[b]);
                let m_b = rho_b * Lanes::splat(wall.volume);
                let p_b = gather(&ib, |b| wall.p[b]);
                // Free-slip walls: no viscous or artificial-viscosity force (factors 0).
                let mu_sum = Lanes::splat(2.0 * ctx.wall_terms.0) * sum.mu_a;
                let av = Lanes::splat(ctx.wall_terms.1);
                let r2 = sum
                    .add::<CONSISTENT, VISC, false, AV>(d, va, v_visc, m_b, rho_b, p_b, mu_sum, av);
                if d_lj > 0.0 {
                    // Lennard-Jones repulsion from wall-layer particles closer than r0.
                    let near = gather(&ib, |b| (wall.kind[b] == kind::WALL) as u8 as Real);
                    let inside = r2.cmp_lt(Lanes::splat(r0 * r0));
                    let q2 = Lanes::splat(r0 * r0) / r2;
                    let q4 = q2 * q2;
                    let push = inside.blend(
                        near * Lanes::splat(d_lj) * (q4 * q4 * q4 - q4) / r2,
                        Lanes::splat(0.0),
                    );
                    for (dv, d) in sum.dv.iter_mut().zip(d) {
                        *dv += d * push;
                    }
                }
            }
        },
    );
}

/// Particle `a`'s state splat across the lanes, and its lane sums of `dv/dt` and `d rho/dt`.
struct LaneSums {
    va: [Lanes; 3],
    rho_a: Lanes,
    p_a: Lanes,
    pa_rho2: Lanes,
    mu_a: Lanes,
    h: Lanes,
    eta2: Lanes,
    av: (Lanes, Lanes),
    diffusion: Lanes,
    kernel: crate::kernel::QuinticSpline,
    dv: [Lanes; 3],
    dr: Lanes,
}

impl LaneSums {
    #[inline(always)]
    fn new<W: Wrap>(ctx: &StepContext<'_, W>, fluid: &FluidView<'_>, a: usize) -> Self {
        let (rho_a, p_a, va) = (fluid.rho[a], fluid.p[a], fluid.vel[a]);
        let h = ctx.kernel.h();
        let z = Lanes::splat(0.0);
        Self {
            va: [Lanes::splat(va.x), Lanes::splat(va.y), Lanes::splat(va.z)],
            rho_a: Lanes::splat(rho_a),
            p_a: Lanes::splat(p_a),
            pa_rho2: Lanes::splat(p_a / (rho_a * rho_a)),
            mu_a: Lanes::splat(fluid.mu[a]),
            h: Lanes::splat(h),
            eta2: Lanes::splat(0.01 * h * h),
            av: (
                Lanes::splat(ctx.artificial_viscosity.0),
                Lanes::splat(ctx.artificial_viscosity.1),
            ),
            diffusion: Lanes::splat(ctx.density_diffusion),
            kernel: ctx.kernel,
            dv: [z; 3],
            dr: z,
        }
    }

    /// Pressure factor of a pair, as the scalar `pressure_term` of [`rates`].
    #[inline(always)]
    fn pressure<const CONSISTENT: bool>(&self, p_b: Lanes, rho_b: Lanes) -> Lanes {
        if CONSISTENT {
            (p_b - self.p_a) / (self.rho_a * rho_b)
        } else {
            self.pa_rho2 + p_b / (rho_b * rho_b)
        }
    }

    /// Monaghan's `Pi_ab` for pairs approaching at `v_ab . x_ab = vr < 0` (else zero).
    #[inline(always)]
    fn pi_ab(&self, vr: Lanes, r2_eta: Lanes, rho_b: Lanes) -> Lanes {
        let mu = self.h * vr.fast_min(Lanes::splat(0.0)) / r2_eta;
        (self.av.1 * mu * mu - self.av.0 * mu) / (Lanes::splat(0.5) * (self.rho_a + rho_b))
    }

    /// The pair terms of [`rates`] (Morris or central viscosity) for one lane of neighbours: `v_rel` is
    /// the velocity difference seen by the continuity equation and the artificial viscosity
    /// (`v_ab` for fluid, `v_a` against a wall at rest), `v_visc` the one the viscous term
    /// acts on (`v_ab`, or `v_a` minus the wall's ghost velocity), `mu_sum` is `mu_a + mu_b`
    /// (`2 mu_a` for a wall), `av` scales the artificial viscosity (1; 0 for walls that do
    /// not take it). Returns the squared distances, for the wall repulsion.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn add<const CONSISTENT: bool, const VISC: u8, const DIFFUSION: bool, const AV: bool>(
        &mut self,
        d: [Lanes; 3],
        v_rel: [Lanes; 3],
        v_visc: [Lanes; 3],
        m_b: Lanes,
        rho_b: Lanes,
        p_b: Lanes,
        mu_sum: Lanes,
        av: Lanes,
    ) -> Lanes {
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let f = self.kernel.dw_over_r_lanes(r2.sqrt());
        let g = d.map(|c| c * f);
        let mut s = self.pressure::<CONSISTENT>(p_b, rho_b);
        let r2_eta = r2 + self.eta2;
        if AV {
            let vr = v_rel[0] * d[0] + v_rel[1] * d[1] + v_rel[2] * d[2];
            s += self.pi_ab(vr, r2_eta, rho_b) * av;
        }
        self.dr += m_b * (v_rel[0] * g[0] + v_rel[1] * g[1] + v_rel[2] * g[2]);
        if DIFFUSION {
            let psi = Lanes::splat(2.0) * (m_b / rho_b) * (self.rho_a - rho_b) * r2 * f / r2_eta;
            self.dr += self.diffusion * psi;
        }
        if VISC == visc::CENTRAL {
            // Central: the viscous factor joins the pressure's, along x_ab.
            let vr = v_visc[0] * d[0] + v_visc[1] * d[1] + v_visc[2] * d[2];
            s -= Lanes::splat(CENTRAL_FACTOR) * mu_sum * vr / (self.rho_a * rho_b * r2_eta);
            for (dv, g) in self.dv.iter_mut().zip(g) {
                *dv -= g * (m_b * s);
            }
        } else {
            let visc = m_b * mu_sum * r2 * f / (self.rho_a * rho_b * r2_eta);
            for c in 0..3 {
                self.dv[c] += v_visc[c] * visc - g[c] * (m_b * s);
            }
        }
        r2
    }

    /// The sums over the lanes.
    #[inline(always)]
    fn total(&self) -> (Vec3, Real) {
        (
            Vec3::new(
                self.dv[0].reduce_add(),
                self.dv[1].reduce_add(),
                self.dv[2].reduce_add(),
            ),
            self.dr.reduce_add(),
        )
    }
}

/// `x^n` for a small whole `n >= 0` (the artificial stress's exponent, 1-8), by squaring,
/// inline: `powi` with an exponent known only at run time calls `__powidf2`, a function call
/// per pair (3 % of the Cross drop's step in a profile).
#[inline(always)]
fn pow_small(x: Real, n: i32) -> Real {
    let (mut out, mut base, mut e) = (1.0, x, n);
    while e > 0 {
        if e & 1 == 1 {
            out *= base;
        }
        base *= base;
        e >>= 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Mat3;
    use crate::neighbors::NoWrap;
    use crate::passes::testing::{lattice, rnd, rnd_vec, Cloud};

    /// A disordered cloud of 1500 particles with random velocity, density, mass, pressure,
    /// viscosity and extra stress.
    struct State {
        cloud: Cloud,
        vel: Vec<Vec3>,
        rho: Vec<Real>,
        mass: Vec<Real>,
        p: Vec<Real>,
        mu: Vec<Real>,
        tau: Vec<Mat3>,
        art: Vec<Mat3>,
    }

    impl State {
        fn new() -> Self {
            let mut seed = 7;
            let pos: Vec<Vec3> = (0..1500).map(|_| rnd_vec(&mut seed) * 8.0).collect();
            let cloud = Cloud::new(pos, 3.0);
            let n = cloud.pos.len();
            let vel = (0..n).map(|_| rnd_vec(&mut seed)).collect();
            let rho = (0..n).map(|_| 1000.0 + 20.0 * rnd(&mut seed)).collect();
            let mass = (0..n).map(|_| 1.0 + 0.1 * rnd(&mut seed)).collect();
            let p = (0..n).map(|_| 50.0 * rnd(&mut seed)).collect();
            let mu = (0..n).map(|_| 0.1 + rnd(&mut seed)).collect();
            let tau = (0..n)
                .map(|_| {
                    let m = Mat3::from_fn(|_, _| rnd(&mut seed) - 0.5);
                    m + m.transpose()
                })
                .collect();
            Self {
                cloud,
                vel,
                rho,
                mass,
                p,
                mu,
                tau,
                art: vec![Mat3::zeros(); n],
            }
        }

        /// The particles as the passes see them.
        fn view(&self) -> FluidView<'_> {
            FluidView {
                pos: &self.cloud.pos,
                vel: &self.vel,
                rho: &self.rho,
                mass: &self.mass,
                p: &self.p,
                mu: &self.mu,
                tau: &self.tau,
                art: &self.art,
            }
        }

        /// The rates with the given terms, and artificial viscosity and density diffusion at
        /// the given strengths (used where `AV` and `DIFFUSION` are on).
        fn rates<
            const CONSISTENT: bool,
            const VISC: u8,
            const DIFFUSION: bool,
            const ART: bool,
            const AV: bool,
        >(
            &self,
        ) -> (Vec<Vec3>, Vec<Real>) {
            let mut ctx = self.cloud.context(1.0);
            ctx.artificial_viscosity = (2.0, 1.0);
            ctx.density_diffusion = 0.3;
            ctx.artificial_stress = (1.0, 4);
            let fluid = self.view();
            let n = self.cloud.pos.len();
            let mut acc = vec![Vec3::zeros(); n];
            let mut drho = vec![0.0; n];
            rates::<NoWrap, CONSISTENT, VISC, DIFFUSION, ART, AV>(
                &ctx,
                &fluid,
                &WallView::none(),
                &mut acc,
                &mut drho,
            );
            (acc, drho)
        }
    }

    /// Total momentum change sum_a m_a dv_a/dt of a disordered cloud, over sum_a m_a |dv_a/dt|.
    fn momentum_imbalance<const CONSISTENT: bool, const VISC: u8>() -> Real {
        let state = State::new();
        let (acc, _) = state.rates::<CONSISTENT, VISC, false, false, false>();
        let total: Vec3 = acc.iter().zip(&state.mass).map(|(a, m)| a * *m).sum();
        let scale: Real = acc.iter().zip(&state.mass).map(|(a, m)| a.norm() * m).sum();
        total.norm() / scale
    }

    /// The four-lane pair loop (Morris viscosity without artificial stress) against the scalar
    /// one (which runs when artificial stress is on; with a zero artificial stress the two
    /// evaluate the same terms): equal to rounding, with every optional term on and off.
    #[test]
    fn lanes_match_the_scalar_pair_loop() {
        let state = State::new();
        fn worst(a: &(Vec<Vec3>, Vec<Real>), b: &(Vec<Vec3>, Vec<Real>)) -> (Real, Real) {
            let scale_v = a.0.iter().map(|v| v.norm()).fold(0.0, Real::max);
            let scale_r = a.1.iter().map(|r| r.abs()).fold(0.0, Real::max);
            let dv =
                a.0.iter()
                    .zip(&b.0)
                    .map(|(x, y)| (x - y).norm())
                    .fold(0.0, Real::max);
            let dr =
                a.1.iter()
                    .zip(&b.1)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, Real::max);
            (dv / scale_v, dr / scale_r)
        }
        let cases = [
            (
                "plain",
                worst(
                    &state.rates::<false, { visc::MORRIS }, false, false, false>(),
                    &state.rates::<false, { visc::MORRIS }, false, true, false>(),
                ),
            ),
            (
                "AV + diffusion",
                worst(
                    &state.rates::<false, { visc::MORRIS }, true, false, true>(),
                    &state.rates::<false, { visc::MORRIS }, true, true, true>(),
                ),
            ),
            (
                "consistent pressure",
                worst(
                    &state.rates::<true, { visc::MORRIS }, false, false, false>(),
                    &state.rates::<true, { visc::MORRIS }, false, true, false>(),
                ),
            ),
            (
                "central viscosity, AV + diffusion",
                worst(
                    &state.rates::<false, { visc::CENTRAL }, true, false, true>(),
                    &state.rates::<false, { visc::CENTRAL }, true, true, true>(),
                ),
            ),
        ];
        for (label, (dv, dr)) in cases {
            println!("lanes against scalar, {label}: dv {dv:.1e}, drho {dr:.1e} (relative)");
            assert!(dv < 1e-12 && dr < 1e-12, "{label}: {dv} {dr}");
        }
    }

    /// The four-lane wall sum against the wall terms written out pair by pair, over a
    /// disordered cloud with every third point a wall or dummy particle: equal to rounding,
    /// with the artificial viscosity and the wall repulsion on.
    #[test]
    fn wall_lanes_match_the_pair_terms() {
        use crate::kernel::QuinticSpline;
        let state = State::new();
        let mut seed = 11;
        let wall_pos: Vec<Vec3> = (0..700).map(|_| rnd_vec(&mut seed) * 8.0).collect();
        let walls = Cloud::new(wall_pos, 3.0);
        let nw = walls.pos.len();
        let wp: Vec<Real> = (0..nw).map(|_| 50.0 * rnd(&mut seed)).collect();
        let wr: Vec<Real> = (0..nw).map(|_| 1000.0 + 20.0 * rnd(&mut seed)).collect();
        let wv: Vec<Vec3> = (0..nw).map(|_| rnd_vec(&mut seed)).collect();
        let wk: Vec<u8> = (0..nw)
            .map(|i| if i % 3 == 0 { kind::DUMMY } else { kind::WALL })
            .collect();
        let wall = WallView {
            pos: &walls.pos,
            p: &wp,
            rho: &wr,
            v_ghost: &wv,
            tau: &[],
            volume: 0.9,
            kind: &wk,
        };
        // Both clouds on one grid: the fluid's, with the walls sorted into it.
        let mut bare = state.cloud.context(1.0);
        bare.artificial_viscosity = (2.0, 1.0);
        bare.repulsion = (0.5, 0.8);
        let mut ctx = bare;
        let mut cells = crate::neighbors::CellList::default();
        let wall_pos = match cells.sort(&state.cloud.grid, &walls.pos) {
            Some(perm) => perm.iter().map(|&i| walls.pos[i as usize]).collect(),
            None => walls.pos.clone(),
        };
        let wall = WallView {
            pos: &wall_pos,
            ..wall
        };
        ctx.boundary_start = &cells.start;
        let fluid = state.view();
        let n = state.cloud.pos.len();
        let run = |ctx: &StepContext<'_, NoWrap>, wall: &WallView<'_>| {
            let mut acc = vec![Vec3::zeros(); n];
            let mut drho = vec![0.0; n];
            rates::<NoWrap, false, { visc::MORRIS }, false, false, true>(
                ctx, &fluid, wall, &mut acc, &mut drho,
            );
            (acc, drho)
        };
        let (with, without) = (run(&ctx, &wall), run(&bare, &WallView::none()));
        let k = QuinticSpline::new(1.0);
        let eta2 = 0.01;
        let (mut worst_v, mut worst_r, mut scale_v, mut scale_r) =
            (0.0 as Real, 0.0 as Real, 0.0 as Real, 0.0 as Real);
        let mut pairs = 0;
        for a in 0..n {
            let (xa, va, rho_a, p_a, mu_a) = (
                fluid.pos[a],
                fluid.vel[a],
                fluid.rho[a],
                fluid.p[a],
                fluid.mu[a],
            );
            let (mut dv, mut dr) = (Vec3::zeros(), 0.0);
            for w in 0..nw {
                let d = xa - wall.pos[w];
                let r2 = d.norm_squared();
                if r2 >= 9.0 || r2 == 0.0 {
                    continue;
                }
                pairs += 1;
                let f = k.dw_over_r(r2.sqrt());
                let g = d * f;
                let (rho_b, p_b) = (wall.rho[w], wall.p[w]);
                let m_b = rho_b * wall.volume;
                dr += m_b * va.dot(&g);
                dv -= g * (m_b * (p_a / (rho_a * rho_a) + p_b / (rho_b * rho_b)));
                let mu = va.dot(&d).min(0.0) / (r2 + eta2);
                dv -= g * (m_b * (-2.0 * mu + mu * mu) / (0.5 * (rho_a + rho_b)));
                if r2 < 0.64 && wall.kind[w] == kind::WALL {
                    let q4 = (0.64 / r2) * (0.64 / r2);
                    dv += d * (0.5 * (q4 * q4 * q4 - q4) / r2);
                }
                dv += (va - wall.v_ghost[w])
                    * (m_b * 2.0 * mu_a * r2 * f / (rho_a * rho_b * (r2 + eta2)));
            }
            let got_v = with.0[a] - without.0[a];
            let got_r = with.1[a] - without.1[a];
            worst_v = worst_v.max((got_v - dv).norm());
            worst_r = worst_r.max((got_r - dr).abs());
            scale_v = scale_v.max(dv.norm());
            scale_r = scale_r.max(dr.abs());
        }
        let (ev, er) = (worst_v / scale_v, worst_r / scale_r);
        println!("wall lanes against the pair terms ({pairs} pairs): dv {ev:.1e}, drho {er:.1e} (relative)");
        assert!(pairs > 10_000, "{pairs}");
        assert!(ev < 1e-10 && er < 1e-10, "{ev} {er}");
    }

    #[test]
    fn small_powers_match_powi() {
        for n in 0..=8 {
            for x in [0.0, 0.37, 1.0, 2.54] {
                let (got, want) = (pow_small(x, n), (x as Real).powi(n));
                assert!((got - want).abs() <= 1e-12 * want.abs().max(1.0), "{x}^{n}");
            }
        }
    }

    #[test]
    fn symmetric_forms_conserve_momentum() {
        let morris = momentum_imbalance::<false, { visc::MORRIS }>();
        let stress = momentum_imbalance::<false, { visc::STRESS }>();
        let central = momentum_imbalance::<false, { visc::CENTRAL }>();
        let consistent = momentum_imbalance::<true, { visc::MORRIS }>();
        println!("momentum imbalance: symmetric+Morris {morris:.2e}, symmetric+stress {stress:.2e}, symmetric+central {central:.2e}, consistent {consistent:.2e}");
        assert!(morris < 1e-12, "{morris}");
        assert!(stress < 1e-12, "{stress}");
        assert!(central < 1e-12, "{central}");
        // The consistent pressure gradient trades conservation for blindness to a uniform pressure.
        assert!(consistent > 1e-6, "{consistent}");
    }

    /// Viscous rates (no pressure: p = 0) of a cube of `n^3` particles on a unit lattice
    /// (dx = 1, rho = m = 1, mu = 1, smoothing length `h` spacings) moving with `vel`: positions
    /// and accelerations.
    fn lattice_rates<const VISC: u8>(
        n: usize,
        h: Real,
        vel: impl Fn(&Vec3) -> Vec3,
    ) -> (Vec<Vec3>, Vec<Vec3>) {
        let cloud = Cloud::new(lattice([n; 3]), 3.0 * h);
        let m = cloud.pos.len();
        let v: Vec<Vec3> = cloud.pos.iter().map(&vel).collect();
        let (ones, zeros) = (vec![1.0; m], vec![0.0; m]);
        let mats = vec![Mat3::zeros(); m];
        let fluid = FluidView {
            pos: &cloud.pos,
            vel: &v,
            rho: &ones,
            mass: &ones,
            p: &zeros,
            mu: &ones,
            tau: &mats,
            art: &mats,
        };
        let mut acc = vec![Vec3::zeros(); m];
        let mut drho = vec![0.0; m];
        rates::<NoWrap, false, VISC, false, false, false>(
            &cloud.context(h),
            &fluid,
            &WallView::none(),
            &mut acc,
            &mut drho,
        );
        (cloud.pos, acc)
    }

    /// The acceleration of the particle nearest the middle of an `n^3` lattice cube.
    fn at_centre(n: usize, (pos, acc): (Vec<Vec3>, Vec<Vec3>)) -> Vec3 {
        let c = Vec3::repeat((n / 2) as Real);
        let i = (0..pos.len())
            .min_by(|&i, &j| (pos[i] - c).norm().total_cmp(&(pos[j] - c).norm()))
            .unwrap();
        acc[i]
    }

    /// Inside the fluid the central form tends to `nu (lap v + 2 grad div v)` and the Morris
    /// form to `nu lap v`: for `v = (y^2, 0, 0)` both give `(2 nu, 0, 0)`; for `v = (x^2, 0, 0)`
    /// (div v = 2x) the central form gives `6 nu`, Morris `2 nu`. The central form's pair sum
    /// weighs the fourth moments of the neighbour offsets, which a cubic lattice makes
    /// anisotropic at h = dx (shear 12 % low, stretch 7 % high, measured); they converge as h/dx
    /// grows (3.8 % and 1.5 % at h/dx = 1.3, 2.1 % and 0.4 % at 1.5). Morris weighs only the
    /// second moments: 0.5 % at h = dx.
    #[test]
    fn viscous_forms_approximate_their_operators() {
        let n = 16;
        let shear = |x: &Vec3| Vec3::new(x.y * x.y, 0.0, 0.0);
        let stretch = |x: &Vec3| Vec3::new(x.x * x.x, 0.0, 0.0);
        let error = |a: Vec3, want: Real| (a - Vec3::new(want, 0.0, 0.0)).norm() / want;
        // (form, h/dx, bound on the relative error, from the measurement above)
        let cases = [
            ("Morris", 1.0, 0.01),
            ("central", 1.0, 0.13),
            ("central", 1.3, 0.05),
            ("central", 1.5, 0.025),
        ];
        for (form, h, bound) in cases {
            let rates = |vel: &dyn Fn(&Vec3) -> Vec3| {
                if form == "Morris" {
                    at_centre(n, lattice_rates::<{ visc::MORRIS }>(n, h, vel))
                } else {
                    at_centre(n, lattice_rates::<{ visc::CENTRAL }>(n, h, vel))
                }
            };
            let (a_shear, a_stretch) = (rates(&shear), rates(&stretch));
            let want_stretch = if form == "Morris" { 2.0 } else { 6.0 };
            let (e_shear, e_stretch) = (error(a_shear, 2.0), error(a_stretch, want_stretch));
            println!(
                "{form} at h/dx = {h}: shear {:.4} against 2 ({e_shear:.2e}), stretch {:.4} \
                 against {want_stretch} ({e_stretch:.2e})",
                a_shear.x, a_stretch.x
            );
            assert!(e_shear < bound && e_stretch < bound, "{form} h/dx {h}");
        }
    }

    /// A rigid rotation has no strain: the central form gives it no force at all, even at the
    /// free surface where the kernel is cut; the Morris form drags on the surface particles (its
    /// pair force lies along v_ab, which a rotation makes tangential), the spurious torque that
    /// stiffens a thin free jet against bending.
    #[test]
    fn central_form_leaves_a_rigid_rotation_alone() {
        let n = 10;
        let c = Vec3::repeat(0.5 * (n - 1) as Real);
        let omega = Vec3::new(0.3, -0.2, 1.0);
        let spin = |x: &Vec3| omega.cross(&(x - c));
        let worst =
            |(_, acc): (Vec<Vec3>, Vec<Vec3>)| acc.iter().map(|a| a.norm()).fold(0.0, Real::max);
        let central = worst(lattice_rates::<{ visc::CENTRAL }>(n, 1.0, spin));
        let morris = worst(lattice_rates::<{ visc::MORRIS }>(n, 1.0, spin));
        println!("rigid rotation |omega| = {:.2}: largest acceleration, central {central:.2e}, Morris {morris:.2e}", omega.norm());
        assert!(central < 1e-12, "{central}");
        assert!(morris > 0.1 * omega.norm(), "{morris}");
    }
}

#[cfg(test)]
mod term_tests {
    use super::*;
    use crate::kernel::QuinticSpline;
    use crate::neighbors::{CellGrid, CellList, NoWrap};
    use crate::particles::kind;

    /// Two fluid particles (one denser) at rest, and optionally one wall particle: the rates.
    fn pair_rates<const DIFFUSION: bool>(
        wall_at: Option<Vec3>,
        repulsion: (Real, Real),
    ) -> (Vec<Vec3>, Vec<Real>) {
        let h = 1.0;
        let pos = vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.8, 0.0, 0.0)];
        let grid = CellGrid::new(Vec3::repeat(-4.0), Vec3::repeat(4.0), 3.0 * h, [false; 3]);
        let mut cells = CellList::default();
        assert!(cells.sort(&grid, &pos).is_none());
        let wall_pos: Vec<Vec3> = wall_at.into_iter().collect();
        let mut wcells = CellList::default();
        let _ = wcells.sort(&grid, &wall_pos);
        let ctx = StepContext {
            kernel: QuinticSpline::new(h),
            grid: &grid,
            fluid_start: &cells.start,
            boundary_start: &wcells.start,
            wrap: NoWrap,
            body_force: Vec3::zeros(),
            density_diffusion: 0.5,
            repulsion,
            artificial_stress: (0.0, 0),
            artificial_viscosity: (0.0, 0.0),
            wall_terms: (1.0, 1.0),
        };
        let (vel, rho, mass) = (
            vec![Vec3::zeros(); 2],
            vec![1000.0, 1010.0],
            vec![1000.0; 2],
        );
        let (p, mu) = (vec![0.0; 2], vec![0.0; 2]);
        let fluid = FluidView {
            pos: &pos,
            vel: &vel,
            rho: &rho,
            mass: &mass,
            p: &p,
            mu: &mu,
            tau: &[],
            art: &[],
        };
        let nw = wall_pos.len();
        let (wp, wr, wv, wk) = (
            vec![0.0; nw],
            vec![1000.0; nw],
            vec![Vec3::zeros(); nw],
            vec![kind::WALL; nw],
        );
        let wall = WallView {
            pos: &wall_pos,
            p: &wp,
            rho: &wr,
            v_ghost: &wv,
            tau: &[],
            volume: 1.0,
            kind: &wk,
        };
        let (mut acc, mut drho) = (vec![Vec3::zeros(); 2], vec![0.0; 2]);
        rates::<NoWrap, false, { visc::MORRIS }, DIFFUSION, false, false>(
            &ctx, &fluid, &wall, &mut acc, &mut drho,
        );
        (acc, drho)
    }

    #[test]
    fn density_diffusion_moves_density_toward_the_neighbours() {
        let (_, off) = pair_rates::<false>(None, (0.0, 0.0));
        assert_eq!(
            off,
            vec![0.0, 0.0],
            "at rest, continuity alone changes nothing"
        );
        let (_, on) = pair_rates::<true>(None, (0.0, 0.0));
        assert!(
            on[0] > 0.0 && on[1] < 0.0,
            "the lighter particle gains, the denser loses: {on:?}"
        );
        // The term is antisymmetric in V_a V_b: sum_a V_a d rho_a/dt vanishes.
        let weighted = on[0] / 1000.0 + on[1] / 1010.0;
        assert!(
            weighted.abs() < 1e-12 * on[0].abs(),
            "volume-weighted sum {weighted}: {on:?}"
        );
    }

    #[test]
    fn wall_repulsion_pushes_fluid_away_from_the_wall_layer() {
        let wall = Some(Vec3::new(-0.5, 0.0, 0.0));
        let (off, _) = pair_rates::<false>(wall, (0.0, 0.0));
        let (on, _) = pair_rates::<false>(wall, (4.0, 1.0));
        // Particle 0 is 0.5 from the wall particle, inside r0 = 1: pushed in +x.
        assert!(
            on[0].x - off[0].x > 1.0,
            "repulsion {} vs {}",
            on[0].x,
            off[0].x
        );
        // Particle 1 is 1.3 away, beyond r0: untouched.
        assert_eq!(on[1], off[1]);
    }
}

/// Every variant the dispatch can pick, on both SIMD copies, against the rates written out
/// pair by pair over every particle (no grid, no lanes).
#[cfg(test)]
mod copy_tests {
    use super::*;
    use crate::kernel::QuinticSpline;
    use crate::lanes::{copies_to_test, with_simd};
    use crate::math::Mat3;
    use crate::neighbors::{CellList, NoWrap};
    use crate::passes::testing::{rnd, rnd_vec, Cloud};

    /// A random symmetric matrix with entries in (-1, 1).
    fn sym(seed: &mut u64) -> Mat3 {
        let m = Mat3::from_fn(|_, _| rnd(seed) - 0.5);
        m + m.transpose()
    }

    /// A disordered cloud of 1500 fluid particles and 700 wall and dummy particles mixed into
    /// it (every third a dummy), h = 1, with every field of order one (density 1-1.2, pressure
    /// of both signs, viscosity, stresses, velocities), so that each term of the rates weighs
    /// about as much as the others and its rounding shows in the comparison.
    struct Scene {
        fluid: Cloud,
        vel: Vec<Vec3>,
        rho: Vec<Real>,
        mass: Vec<Real>,
        p: Vec<Real>,
        mu: Vec<Real>,
        tau: Vec<Mat3>,
        art: Vec<Mat3>,
        wall_pos: Vec<Vec3>,
        wall_cells: CellList,
        wall_p: Vec<Real>,
        wall_rho: Vec<Real>,
        wall_v: Vec<Vec3>,
        wall_tau: Vec<Mat3>,
        wall_kind: Vec<u8>,
    }

    impl Scene {
        fn new() -> Self {
            let mut seed = 23;
            let pos: Vec<Vec3> = (0..1500).map(|_| rnd_vec(&mut seed) * 8.0).collect();
            let fluid = Cloud::new(pos, 3.0);
            let n = fluid.pos.len();
            let s = &mut seed;
            let vel = (0..n).map(|_| rnd_vec(s) - Vec3::repeat(0.5)).collect();
            let rho = (0..n).map(|_| 1.0 + 0.2 * rnd(s)).collect();
            let mass = (0..n).map(|_| 1.0 + 0.1 * rnd(s)).collect();
            let p = (0..n).map(|_| rnd(s) - 0.3).collect();
            let mu = (0..n).map(|_| 0.1 + rnd(s)).collect();
            let tau = (0..n).map(|_| sym(s)).collect();
            let art = (0..n).map(|_| sym(s)).collect();
            // The walls sorted into the fluid's grid, as the simulation sorts its boundary.
            let walls: Vec<Vec3> = (0..700).map(|_| rnd_vec(s) * 8.0).collect();
            let mut wall_cells = CellList::default();
            let wall_pos = match wall_cells.sort(&fluid.grid, &walls) {
                Some(perm) => perm.iter().map(|&i| walls[i as usize]).collect(),
                None => walls,
            };
            let nw = wall_pos.len();
            Self {
                wall_p: (0..nw).map(|_| rnd(s) - 0.3).collect(),
                wall_rho: (0..nw).map(|_| 1.0 + 0.2 * rnd(s)).collect(),
                wall_v: (0..nw).map(|_| rnd_vec(s) - Vec3::repeat(0.5)).collect(),
                wall_tau: (0..nw).map(|_| sym(s)).collect(),
                wall_kind: (0..nw)
                    .map(|i| if i % 3 == 0 { kind::DUMMY } else { kind::WALL })
                    .collect(),
                wall_pos,
                wall_cells,
                fluid,
                vel,
                rho,
                mass,
                p,
                mu,
                tau,
                art,
            }
        }

        /// The context with every optional term on at order-one strength.
        fn context(&self) -> StepContext<'_, NoWrap> {
            let mut ctx = self.fluid.context(1.0);
            ctx.boundary_start = &self.wall_cells.start;
            ctx.body_force = Vec3::new(0.1, -0.2, 0.3);
            ctx.density_diffusion = 0.3;
            ctx.repulsion = (0.5, 0.8);
            ctx.artificial_stress = (1.0 / ctx.kernel.w(1.0), 4);
            ctx.artificial_viscosity = (0.2, 0.1);
            ctx
        }

        fn fluid(&self) -> FluidView<'_> {
            FluidView {
                pos: &self.fluid.pos,
                vel: &self.vel,
                rho: &self.rho,
                mass: &self.mass,
                p: &self.p,
                mu: &self.mu,
                tau: &self.tau,
                art: &self.art,
            }
        }

        fn wall(&self) -> WallView<'_> {
            WallView {
                pos: &self.wall_pos,
                p: &self.wall_p,
                rho: &self.wall_rho,
                v_ghost: &self.wall_v,
                tau: &self.wall_tau,
                volume: 0.9,
                kind: &self.wall_kind,
            }
        }
    }

    /// A sum of terms with the sum of their magnitudes, the scale of its rounding error.
    #[derive(Default)]
    struct Sum {
        dv: Vec3,
        dv_mag: Real,
        dr: Real,
        dr_mag: Real,
    }

    impl Sum {
        fn v(&mut self, t: Vec3) {
            self.dv += t;
            self.dv_mag += t.norm();
        }

        fn r(&mut self, t: Real) {
            self.dr += t;
            self.dr_mag += t.abs();
        }
    }

    /// `dv_a/dt` and `d rho_a/dt` of [`rates`] written out term by term, over every particle
    /// within the support (no grid, no lanes, no shared factors).
    fn reference<
        const CONSISTENT: bool,
        const VISC: u8,
        const DIFFUSION: bool,
        const ART: bool,
        const AV: bool,
    >(
        ctx: &StepContext<'_, NoWrap>,
        fluid: &FluidView<'_>,
        wall: &WallView<'_>,
        a: usize,
    ) -> Sum {
        let k: QuinticSpline = ctx.kernel;
        let (h, support) = (k.h(), k.support());
        let eta2 = 0.01 * h * h;
        let (xa, va, rho_a, p_a, mu_a) = (
            fluid.pos[a],
            fluid.vel[a],
            fluid.rho[a],
            fluid.p[a],
            fluid.mu[a],
        );
        let (alpha_c, beta) = ctx.artificial_viscosity;
        let (d_lj, r0) = ctx.repulsion;
        let (inv_wdx, n_art) = ctx.artificial_stress;
        // The terms every neighbour has, fluid or wall: `v` is the velocity difference the
        // continuity equation and the artificial viscosity see, `v_visc` the viscous term's.
        #[allow(clippy::too_many_arguments)]
        let common = |sum: &mut Sum,
                      d: Vec3,
                      v: Vec3,
                      v_visc: Vec3,
                      m_b: Real,
                      rho_b: Real,
                      p_b: Real,
                      mu_b: Real,
                      tau_b: Option<Mat3>| {
            let r2 = d.norm_squared();
            let grad = d * k.dw_over_r(r2.sqrt());
            sum.r(m_b * v.dot(&grad));
            sum.v(if CONSISTENT {
                -grad * (m_b * (p_b - p_a) / (rho_a * rho_b))
            } else {
                -grad * (m_b * (p_a / (rho_a * rho_a) + p_b / (rho_b * rho_b)))
            });
            let vr = v.dot(&d);
            if AV && vr < 0.0 {
                let m = h * vr / (r2 + eta2);
                let pi = (-alpha_c * m + beta * m * m) / (0.5 * (rho_a + rho_b));
                sum.v(-grad * (m_b * pi));
            }
            sum.v(match VISC {
                visc::MORRIS => {
                    v_visc * (m_b * (mu_a + mu_b) * d.dot(&grad) / (rho_a * rho_b * (r2 + eta2)))
                }
                visc::CENTRAL => {
                    grad * (5.0 * m_b * (mu_a + mu_b) * v_visc.dot(&d)
                        / (rho_a * rho_b * (r2 + eta2)))
                }
                _ => {
                    let t = fluid.tau[a] / (rho_a * rho_a) + tau_b.unwrap() / (rho_b * rho_b);
                    t * grad * m_b
                }
            });
            (r2, grad)
        };
        let mut sum = Sum::default();
        sum.v(ctx.body_force);
        for b in 0..fluid.pos.len() {
            let d = xa - fluid.pos[b];
            let r2 = d.norm_squared();
            if r2 == 0.0 || r2 >= support * support {
                continue;
            }
            let (m_b, rho_b) = (fluid.mass[b], fluid.rho[b]);
            let vab = va - fluid.vel[b];
            let tau_b = (VISC == visc::STRESS).then(|| fluid.tau[b]);
            let (p_b, mu_b) = (fluid.p[b], fluid.mu[b]);
            let (r2, grad) = common(&mut sum, d, vab, vab, m_b, rho_b, p_b, mu_b, tau_b);
            if DIFFUSION {
                let psi = 2.0 * (m_b / rho_b) * (rho_a - rho_b) * d.dot(&grad) / (r2 + eta2);
                sum.r(ctx.density_diffusion * psi);
            }
            if ART {
                let f = (k.w(r2.sqrt()) * inv_wdx).powi(n_art);
                sum.v((fluid.art[a] + fluid.art[b]) * grad * (m_b * f));
            }
        }
        for w in 0..wall.pos.len() {
            let d = xa - wall.pos[w];
            let r2 = d.norm_squared();
            if r2 == 0.0 || r2 >= support * support {
                continue;
            }
            let rho_w = wall.rho[w];
            let tau_w = (VISC == visc::STRESS).then(|| wall.tau[w]);
            // The wall is at rest; its ghost velocity enters the viscous term only, and its
            // viscosity is the fluid particle's.
            let v_visc = va - wall.v_ghost[w];
            let m_w = rho_w * wall.volume;
            common(&mut sum, d, va, v_visc, m_w, rho_w, wall.p[w], mu_a, tau_w);
            if wall.kind[w] == kind::WALL && r2 < r0 * r0 {
                let q = r0 * r0 / r2;
                sum.v(d * (d_lj * (q.powi(6) - q.powi(2)) / r2));
            }
        }
        sum
    }

    /// Largest differences of `got` from `want` over the particles, each relative to the sum
    /// of the magnitudes of the particle's terms (the scale of the rounding error of its sum,
    /// whatever the cancellation): (dv, drho).
    fn worst(got: &[(Vec3, Real)], want: &[Sum]) -> (Real, Real) {
        let exact: Vec<_> = want.iter().map(|w| (w.dv, w.dr)).collect();
        relative_difference(got, &exact, want)
    }

    /// Largest differences of `x` from `y` over the particles, each relative to the sum of the
    /// magnitudes of the particle's terms in `scale`: (dv, drho).
    fn relative_difference(x: &[(Vec3, Real)], y: &[(Vec3, Real)], scale: &[Sum]) -> (Real, Real) {
        let (mut dv, mut dr): (Real, Real) = (0.0, 0.0);
        for ((x, y), s) in x.iter().zip(y).zip(scale) {
            dv = dv.max((x.0 - y.0).norm() / s.dv_mag);
            if s.dr_mag > 0.0 {
                dr = dr.max((x.1 - y.1).abs() / s.dr_mag);
            }
        }
        (dv, dr)
    }

    /// One variant: its largest relative differences from the reference on each copy tested
    /// (baseline first), and between the copies.
    struct Measured {
        label: String,
        per_copy: Vec<(&'static str, Real, Real)>,
        between_copies: (Real, Real),
    }

    fn check<
        const CONSISTENT: bool,
        const VISC: u8,
        const DIFFUSION: bool,
        const ART: bool,
        const AV: bool,
    >(
        scene: &Scene,
    ) -> Measured {
        let (ctx, fluid, wall) = (scene.context(), scene.fluid(), scene.wall());
        let n = fluid.pos.len();
        let want: Vec<_> = (0..n)
            .map(|a| reference::<CONSISTENT, VISC, DIFFUSION, ART, AV>(&ctx, &fluid, &wall, a))
            .collect();
        let copies = copies_to_test();
        let results: Vec<Vec<(Vec3, Real)>> = copies
            .iter()
            .map(|&simd| {
                (0..n)
                    .map(|a| {
                        with_simd(
                            simd,
                            #[inline(always)]
                            |s| {
                                particle_rates::<NoWrap, CONSISTENT, VISC, DIFFUSION, ART, AV>(
                                    s, &ctx, &fluid, &wall, a,
                                )
                            },
                        )
                    })
                    .collect()
            })
            .collect();
        // The parallel driver runs the selected copy's particle function, exactly.
        let (mut acc, mut drho) = (vec![Vec3::zeros(); n], vec![0.0; n]);
        rates::<NoWrap, CONSISTENT, VISC, DIFFUSION, ART, AV>(
            &ctx, &fluid, &wall, &mut acc, &mut drho,
        );
        let selected = copies
            .iter()
            .position(|&s| s == crate::lanes::Simd::selected())
            .expect("the selected copy is tested");
        let driver: Vec<_> = acc.into_iter().zip(drho).collect();
        assert!(
            driver == results[selected],
            "rates differs from its particle function"
        );
        let form = ["Morris", "central", "stress"][VISC as usize];
        let on = |b: bool, s: &str| if b { format!(", {s}") } else { String::new() };
        Measured {
            label: format!(
                "{} pressure, {form} viscosity{}{}{}",
                if CONSISTENT {
                    "consistent"
                } else {
                    "symmetric"
                },
                on(DIFFUSION, "diffusion"),
                on(ART, "artificial stress"),
                on(AV, "artificial viscosity"),
            ),
            per_copy: copies
                .iter()
                .zip(&results)
                .map(|(s, got)| {
                    let (dv, dr) = worst(got, &want);
                    (s.name(), dv, dr)
                })
                .collect(),
            between_copies: relative_difference(&results[0], results.last().unwrap(), &want),
        }
    }

    /// Each of the 30 pair loops the dispatch can pick (simulation.rs: the consistent pressure
    /// form without artificial stress and viscosity), on the baseline and the AVX2 copy: equal to
    /// the written-out rates to rounding, relative to the sum of the magnitudes of each
    /// particle's terms (a wall particle a hair's breadth away makes a repulsion that would
    /// swamp any scale common to all particles). Fluid and walls are mixed, so every variant
    /// runs its fluid and its wall loop; the driver [`rates`] is checked to run the selected
    /// copy.
    #[test]
    fn every_variant_on_both_copies_matches_the_written_out_rates() {
        let scene = Scene::new();
        macro_rules! variants {
            ($(($c:literal, $v:ident, $d:literal, $a:literal, $av:literal)),* $(,)?) => {
                vec![$(check::<$c, { visc::$v }, $d, $a, $av>(&scene)),*]
            };
        }
        let measured = variants![
            (true, MORRIS, false, false, false),
            (true, MORRIS, true, false, false),
            (true, CENTRAL, false, false, false),
            (true, CENTRAL, true, false, false),
            (true, STRESS, false, false, false),
            (true, STRESS, true, false, false),
            (false, MORRIS, false, false, false),
            (false, MORRIS, false, false, true),
            (false, MORRIS, false, true, false),
            (false, MORRIS, false, true, true),
            (false, MORRIS, true, false, false),
            (false, MORRIS, true, false, true),
            (false, MORRIS, true, true, false),
            (false, MORRIS, true, true, true),
            (false, CENTRAL, false, false, false),
            (false, CENTRAL, false, false, true),
            (false, CENTRAL, false, true, false),
            (false, CENTRAL, false, true, true),
            (false, CENTRAL, true, false, false),
            (false, CENTRAL, true, false, true),
            (false, CENTRAL, true, true, false),
            (false, CENTRAL, true, true, true),
            (false, STRESS, false, false, false),
            (false, STRESS, false, false, true),
            (false, STRESS, false, true, false),
            (false, STRESS, false, true, true),
            (false, STRESS, true, false, false),
            (false, STRESS, true, false, true),
            (false, STRESS, true, true, false),
            (false, STRESS, true, true, true),
        ];
        let (mut largest, mut between): (Real, Real) = (0.0, 0.0);
        for m in &measured {
            for &(copy, dv, dr) in &m.per_copy {
                println!("{:<75} {copy:<8} dv {dv:.1e}, drho {dr:.1e}", m.label);
                largest = largest.max(dv).max(dr);
            }
            between = between.max(m.between_copies.0).max(m.between_copies.1);
        }
        println!(
            "{} variants: largest relative difference from the reference {largest:.1e}; \
             between the copies {between:.1e}",
            measured.len()
        );
        // Measured 2.0e-15 from the reference (rounding, in the order of the sums), and the
        // copies bitwise equal.
        assert!(largest < 1e-13, "{largest}");
        assert!(between < 1e-13, "{between}");
    }
}
