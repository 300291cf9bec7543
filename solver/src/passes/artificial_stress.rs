//! Artificial stress against the tensile instability (Monaghan 2000; Gray, Monaghan & Swift
//! 2001; docs/method.md, section 9).
//!
//! Where a fluid is in tension (a stretching filament, a splash), SPH particles under a
//! negative principal stress attract each other and clump in pairs. The cure adds, per pair,
//! `m_b (R_a + R_b) f_ab^n . grad_a W_ab` to the momentum equation, `f_ab = W(r_ab) / W(dx)`:
//! `R_a` is a small repulsive stress built from the tensile principal values of the particle's
//! full stress `sigma_a = -p_a I + tau_a`. Diagonalise `sigma_a`; for each principal value
//! `s_i > 0` take `R_i = -eps s_i / rho_a^2`, else 0; rotate back. `f^n` (n = 4) makes it act
//! only at close range, where the pairing starts. Boundary particles carry no artificial stress.
//!
//! `from_pressure` builds `R_a` from the pressure alone (Monaghan 2000's fluid form: tension
//! only where p < 0, `R_a = eps p_a / rho_a^2 I`), and needs no velocity gradient. With the
//! full stress a viscous fluid in shear always has a tensile principal direction, so `R` acts
//! in every sheared flow.
//!
//! Caution, measured: `R` acts only in tension and pushes particles apart along the direction
//! they separate in, so it can feed energy into the flow where little viscosity damps it. A
//! nearly inviscid stretching sphere (nu = 1e-6, eps = 0.3) blew up by t = 0.21 s. Between
//! particles closer than about 0.6 dx, where `f^n` is large, it is strongest: the Cross drop
//! (docs/cases.md, case 3), whose particles paired up, stopped at 16 ms at D/dx = 20 with either form
//! until particle shifting ([`super::shifting`]) kept the pairs from forming.

use crate::math::{Mat3, Real};
use rayon::prelude::*;

pub use crate::forms::ArtificialStress;

/// The artificial stress `R_a` of one particle from its pressure, extra stress and density.
#[inline]
pub fn of_particle(eps: Real, p: Real, tau: &Mat3, rho: Real) -> Mat3 {
    let sigma = tau - Mat3::identity() * p;
    let eig = sigma.symmetric_eigen();
    if eig.eigenvalues.iter().all(|&s| s <= 0.0) {
        return Mat3::zeros();
    }
    let scale = -eps / (rho * rho);
    let diag = eig
        .eigenvalues
        .map(|s| if s > 0.0 { scale * s } else { 0.0 });
    eig.eigenvectors * Mat3::from_diagonal(&diag) * eig.eigenvectors.transpose()
}

/// Writes `R_a` of every fluid particle into `out` (`tau` is unused, and may be empty, with
/// `from_pressure`).
pub fn compute(a: &ArtificialStress, p: &[Real], tau: &[Mat3], rho: &[Real], out: &mut [Mat3]) {
    out.par_iter_mut()
        .enumerate()
        .with_min_len(1024)
        .for_each(|(i, r)| {
            *r = if a.from_pressure {
                Mat3::identity() * (a.eps * p[i].min(0.0) / (rho[i] * rho[i]))
            } else {
                of_particle(a.eps, p[i], &tau[i], rho[i])
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compression_gives_none_tension_gives_a_repulsive_part() {
        let rho = 1000.0;
        // Pure pressure: all principal values -p < 0.
        assert_eq!(of_particle(0.3, 100.0, &Mat3::zeros(), rho), Mat3::zeros());
        // Negative pressure -50 Pa plus a shear stress: principal values 50 +- 20 and 50.
        let mut tau = Mat3::zeros();
        tau[(0, 1)] = 20.0;
        tau[(1, 0)] = 20.0;
        let r = of_particle(0.3, -50.0, &tau, rho);
        let e = r.symmetric_eigen().eigenvalues;
        let mut e: Vec<Real> = e.iter().copied().collect();
        e.sort_by(|a, b| a.total_cmp(b));
        let k = -0.3 / (rho * rho);
        for (got, want) in e.iter().zip([70.0 * k, 50.0 * k, 30.0 * k]) {
            assert!((got - want).abs() < 1e-12, "{e:?}");
        }
        // A tension along x only: R has only an xx part.
        let mut tau = Mat3::zeros();
        tau[(0, 0)] = 10.0;
        let r = of_particle(0.2, 0.0, &tau, rho);
        assert!((r[(0, 0)] + 0.2 * 10.0 / (rho * rho)).abs() < 1e-15);
        assert!(r[(1, 1)].abs() < 1e-15 && r[(2, 2)].abs() < 1e-15);
    }

    #[test]
    fn pressure_form_acts_only_in_tension() {
        let a = ArtificialStress {
            eps: 0.3,
            n: 4,
            from_pressure: true,
        };
        let (p, rho) = (vec![-50.0, 50.0], vec![1000.0, 1000.0]);
        let mut out = vec![Mat3::zeros(); 2];
        compute(&a, &p, &[], &rho, &mut out);
        assert_eq!(out[0], Mat3::identity() * (0.3 * -50.0 / 1e6));
        assert_eq!(out[1], Mat3::zeros());
    }
}
