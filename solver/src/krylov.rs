//! Matrix-free Krylov solvers for the implicit step: Jacobi-preconditioned conjugate gradients
//! (symmetric systems) and BiCGStab (non-symmetric ones), over per-particle unknowns (a scalar
//! or a 3-vector per particle).
//!
//! The operator is a closure `y = A x` (a pair loop over the step's neighbour list); the
//! preconditioner the inverse of A's diagonal. Inner products are weighted by the particle
//! masses, so that `M A` is the matrix CG sees: symmetric for the mass-weighted forms of the
//! viscous and pressure operators. Every reduction sums fixed chunks in parallel and then the
//! chunk sums in order, so results do not depend on the thread count.
//!
//! Stopping test: `|r|_M <= tol * (x_weight |x|_M + floor)`, the reference chosen by the caller
//! (docs/method.md, section 20): the viscous solve measures its residual against the velocity
//! it solves for, the pressure solve against a divergence scale.

use crate::math::{Real, Vec3};
use rayon::prelude::*;
use std::ops::{Add, Mul, Sub};

/// Elements of a reduction chunk (fixed, for sums independent of the thread count).
const CHUNK: usize = 1024;

/// The unknown of one particle: a scalar or a 3-vector.
pub trait Unknown:
    Copy + Send + Sync + Add<Output = Self> + Sub<Output = Self> + Mul<Real, Output = Self>
{
    /// Zero.
    fn zero() -> Self;
    /// Euclidean inner product.
    fn dot(self, o: Self) -> Real;
}

impl Unknown for Real {
    #[inline(always)]
    fn zero() -> Self {
        0.0
    }
    #[inline(always)]
    fn dot(self, o: Self) -> Real {
        self * o
    }
}

impl Unknown for Vec3 {
    #[inline(always)]
    fn zero() -> Self {
        Vec3::zeros()
    }
    #[inline(always)]
    fn dot(self, o: Self) -> Real {
        Vec3::dot(&self, &o)
    }
}

/// The scratch vectors of a solve, allocated once and reused (sized on first use).
#[derive(Default)]
pub struct Space<T> {
    r: Vec<T>,
    z: Vec<T>,
    p: Vec<T>,
    q: Vec<T>,
    r_hat: Vec<T>,
    s: Vec<T>,
    s_hat: Vec<T>,
    t: Vec<T>,
    partial: Vec<Real>,
}

impl<T: Unknown> Space<T> {
    fn size(&mut self, n: usize, bicgstab: bool) {
        let fit = |v: &mut Vec<T>| {
            if v.len() != n {
                v.resize(n, T::zero());
            }
        };
        fit(&mut self.r);
        fit(&mut self.z);
        fit(&mut self.p);
        fit(&mut self.q);
        if bicgstab {
            fit(&mut self.r_hat);
            fit(&mut self.s);
            fit(&mut self.s_hat);
            fit(&mut self.t);
        }
    }

    /// Heap memory held, bytes.
    pub fn bytes(&self) -> usize {
        let t = std::mem::size_of::<T>();
        [
            &self.r,
            &self.z,
            &self.p,
            &self.q,
            &self.r_hat,
            &self.s,
            &self.s_hat,
            &self.t,
        ]
        .iter()
        .map(|v| v.capacity() * t)
        .sum::<usize>()
            + self.partial.capacity() * std::mem::size_of::<Real>()
    }
}

/// When a solve stops: `|r|_M <= tol * (x_weight |x|_M + floor)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stop {
    /// Relative tolerance.
    pub tol: Real,
    /// Weight of the solution's own norm in the reference.
    pub x_weight: Real,
    /// Fixed part of the reference (same units as `|r|`).
    pub floor: Real,
    /// Most iterations.
    pub max_iterations: u32,
}

/// How a solve ended.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Report {
    /// Iterations taken (matrix-vector products for CG; BiCGStab takes two per iteration).
    pub iterations: u32,
    /// Final `|r|_M` over the reference of [`Stop`] (0 when both vanish).
    pub residual: Real,
    /// Whether the residual reached the tolerance.
    pub converged: bool,
}

/// `sum_i w_i a_i . b_i`, in fixed chunks.
fn wdot<T: Unknown>(w: &[Real], a: &[T], b: &[T], partial: &mut Vec<Real>) -> Real {
    let n = a.len();
    partial.resize(n.div_ceil(CHUNK), 0.0);
    partial.par_iter_mut().enumerate().for_each(|(c, s)| {
        let lo = c * CHUNK;
        let hi = (lo + CHUNK).min(n);
        let mut sum = 0.0;
        for i in lo..hi {
            sum += w[i] * a[i].dot(b[i]);
        }
        *s = sum;
    });
    partial.iter().sum()
}

/// The relative residual of `|r|` against `reference` (0 when both vanish).
fn relative(r_norm: Real, reference: Real) -> Real {
    if r_norm == 0.0 {
        0.0
    } else if reference > 0.0 {
        r_norm / reference
    } else {
        Real::INFINITY
    }
}

/// `z = dinv r`, elementwise.
fn precondition<T: Unknown>(dinv: &[Real], r: &[T], z: &mut [T]) {
    z.par_iter_mut()
        .zip(r.par_iter())
        .zip(dinv.par_iter())
        .with_min_len(4 * CHUNK)
        .for_each(|((z, &r), &d)| *z = r * d);
}

/// Solves `A x = b` for a matrix `A` symmetric positive (semi-)definite in the mass-weighted
/// inner product, by conjugate gradients preconditioned with `dinv` (the inverse diagonal),
/// from the guess in `x`. `apply(x, y)` sets `y = A x`. A consistent semi-definite system (the
/// pressure equation with a zero-mean source) converges to a solution; `project` (if any) is
/// applied to every search direction to keep the iterates out of the null space.
#[allow(clippy::too_many_arguments)]
pub fn cg<T: Unknown>(
    space: &mut Space<T>,
    apply: impl FnMut(&[T], &mut [T]),
    b: &[T],
    x: &mut [T],
    dinv: &[Real],
    mass: &[Real],
    stop: Stop,
    project: impl FnMut(&mut [T], &mut Vec<Real>),
) -> Report {
    cg_with(
        space,
        apply,
        b,
        x,
        |r, z| precondition(dinv, r, z),
        mass,
        stop,
        project,
    )
}

/// [`cg`] with the preconditioner `precondition(r, z)` (`z = B r`), for a `B` symmetric and
/// positive in the mass-weighted inner product (`M B` symmetric): the two-level preconditioner
/// of [`crate::two_level`].
#[allow(clippy::too_many_arguments)]
pub fn cg_with<T: Unknown>(
    space: &mut Space<T>,
    mut apply: impl FnMut(&[T], &mut [T]),
    b: &[T],
    x: &mut [T],
    mut precondition: impl FnMut(&[T], &mut [T]),
    mass: &[Real],
    stop: Stop,
    mut project: impl FnMut(&mut [T], &mut Vec<Real>),
) -> Report {
    let n = b.len();
    space.size(n, false);
    let Space {
        r,
        z,
        p,
        q,
        partial,
        ..
    } = space;
    apply(x, q);
    difference(b, q, r);
    let reference = |x: &[T], partial: &mut Vec<Real>| {
        let xn = if stop.x_weight > 0.0 {
            wdot(mass, x, x, partial).sqrt()
        } else {
            0.0
        };
        stop.x_weight * xn + stop.floor
    };
    let mut res = relative(wdot(mass, r, r, partial).sqrt(), reference(x, partial));
    if res <= stop.tol {
        return Report {
            iterations: 0,
            residual: res,
            converged: true,
        };
    }
    precondition(r, z);
    project(z, partial);
    p.copy_from_slice(z);
    let mut rz = wdot(mass, r, z, partial);
    for it in 1..=stop.max_iterations {
        apply(p, q);
        let pq = wdot(mass, p, q, partial);
        if pq <= 0.0 || !pq.is_finite() {
            // The operator is not positive on this direction: nothing more CG can do.
            return Report {
                iterations: it,
                residual: res,
                converged: false,
            };
        }
        let alpha = rz / pq;
        step_along(alpha, (p, q), x, r);
        res = relative(wdot(mass, r, r, partial).sqrt(), reference(x, partial));
        if res <= stop.tol {
            return Report {
                iterations: it,
                residual: res,
                converged: true,
            };
        }
        precondition(r, z);
        project(z, partial);
        let rz_new = wdot(mass, r, z, partial);
        let beta = rz_new / rz;
        rz = rz_new;
        next_direction(beta, z, p);
    }
    Report {
        iterations: stop.max_iterations,
        residual: res,
        converged: false,
    }
}

/// `r = b - q`.
fn difference<T: Unknown>(b: &[T], q: &[T], r: &mut [T]) {
    r.par_iter_mut()
        .zip(b.par_iter().zip(q.par_iter()))
        .with_min_len(4 * CHUNK)
        .for_each(|(r, (&b, &q))| *r = b - q);
}

/// One CG step along `p`: `x += alpha p`, `r -= alpha q` (`q = A p`).
fn step_along<T: Unknown>(alpha: Real, (p, q): (&[T], &[T]), x: &mut [T], r: &mut [T]) {
    x.par_iter_mut()
        .zip(r.par_iter_mut())
        .zip(p.par_iter().zip(q.par_iter()))
        .with_min_len(4 * CHUNK)
        .for_each(|((x, r), (&p, &q))| {
            *x = *x + p * alpha;
            *r = *r - q * alpha;
        });
}

/// The next CG direction, `p = z + beta p`.
fn next_direction<T: Unknown>(beta: Real, z: &[T], p: &mut [T]) {
    p.par_iter_mut()
        .zip(z.par_iter())
        .with_min_len(4 * CHUNK)
        .for_each(|(p, &z)| *p = z + *p * beta);
}

/// Solves `A x = b` for a general (non-symmetric) `A` by BiCGStab (van der Vorst 1992), right
/// preconditioned with `dinv`, from the guess in `x`; mass-weighted inner products. An iteration
/// takes two products with `A`. On a breakdown (a vanishing inner product) the shadow residual
/// restarts from the current residual.
pub fn bicgstab<T: Unknown>(
    space: &mut Space<T>,
    mut apply: impl FnMut(&[T], &mut [T]),
    b: &[T],
    x: &mut [T],
    dinv: &[Real],
    mass: &[Real],
    stop: Stop,
) -> Report {
    let n = b.len();
    space.size(n, true);
    let Space {
        r,
        z: p_hat,
        p,
        q: v,
        r_hat,
        s,
        s_hat,
        t,
        partial,
    } = space;
    apply(x, v);
    r.par_iter_mut()
        .zip(b.par_iter().zip(v.par_iter()))
        .with_min_len(4 * CHUNK)
        .for_each(|(r, (&b, &v))| *r = b - v);
    let reference = |x: &[T], partial: &mut Vec<Real>| {
        let xn = if stop.x_weight > 0.0 {
            wdot(mass, x, x, partial).sqrt()
        } else {
            0.0
        };
        stop.x_weight * xn + stop.floor
    };
    let mut res = relative(wdot(mass, r, r, partial).sqrt(), reference(x, partial));
    if res <= stop.tol {
        return Report {
            iterations: 0,
            residual: res,
            converged: true,
        };
    }
    r_hat.copy_from_slice(r);
    p.fill(T::zero());
    v.fill(T::zero());
    let (mut rho, mut alpha, mut omega) = (1.0 as Real, 1.0 as Real, 1.0 as Real);
    let mut restart = false;
    for it in 1..=stop.max_iterations {
        let mut rho_new = wdot(mass, r_hat, r, partial);
        if restart || rho_new.abs() < Real::EPSILON * Real::EPSILON * wdot(mass, r, r, partial) {
            // Breakdown: restart the shadow residual.
            r_hat.copy_from_slice(r);
            p.fill(T::zero());
            v.fill(T::zero());
            (rho, alpha, omega) = (1.0, 1.0, 1.0);
            rho_new = wdot(mass, r_hat, r, partial);
        }
        let beta = (rho_new / rho) * (alpha / omega);
        rho = rho_new;
        p.par_iter_mut()
            .zip(r.par_iter().zip(v.par_iter()))
            .with_min_len(4 * CHUNK)
            .for_each(|(p, (&r, &v))| *p = r + (*p - v * omega) * beta);
        precondition(dinv, p, p_hat);
        apply(p_hat, v);
        let rv = wdot(mass, r_hat, v, partial);
        if rv == 0.0 || !rv.is_finite() {
            return Report {
                iterations: it,
                residual: res,
                converged: false,
            };
        }
        alpha = rho / rv;
        s.par_iter_mut()
            .zip(r.par_iter().zip(v.par_iter()))
            .with_min_len(4 * CHUNK)
            .for_each(|(s, (&r, &v))| *s = r - v * alpha);
        let s_res = relative(wdot(mass, s, s, partial).sqrt(), {
            // The reference at x + alpha p_hat, the iterate this half step would return.
            let xn = if stop.x_weight > 0.0 {
                let (xx, xp, pp) = (
                    wdot(mass, x, x, partial),
                    wdot(mass, x, p_hat, partial),
                    wdot(mass, p_hat, p_hat, partial),
                );
                (xx + 2.0 * alpha * xp + alpha * alpha * pp).max(0.0).sqrt()
            } else {
                0.0
            };
            stop.x_weight * xn + stop.floor
        });
        if s_res <= stop.tol {
            x.par_iter_mut()
                .zip(p_hat.par_iter())
                .with_min_len(4 * CHUNK)
                .for_each(|(x, &p)| *x = *x + p * alpha);
            return Report {
                iterations: it,
                residual: s_res,
                converged: true,
            };
        }
        precondition(dinv, s, s_hat);
        apply(s_hat, t);
        let tt = wdot(mass, t, t, partial);
        omega = if tt > 0.0 {
            wdot(mass, t, s, partial) / tt
        } else {
            0.0
        };
        x.par_iter_mut()
            .zip(p_hat.par_iter().zip(s_hat.par_iter()))
            .with_min_len(4 * CHUNK)
            .for_each(|(x, (&p, &s))| *x = *x + p * alpha + s * omega);
        r.par_iter_mut()
            .zip(s.par_iter().zip(t.par_iter()))
            .with_min_len(4 * CHUNK)
            .for_each(|(r, (&s, &t))| *r = s - t * omega);
        res = relative(wdot(mass, r, r, partial).sqrt(), reference(x, partial));
        if res <= stop.tol {
            return Report {
                iterations: it,
                residual: res,
                converged: true,
            };
        }
        // Stagnation: restart from the current residual at the next iteration.
        restart = omega == 0.0;
    }
    Report {
        iterations: stop.max_iterations,
        residual: res,
        converged: false,
    }
}

/// Removes the mass-weighted mean of `x` (the null space of a pure-Neumann pressure equation).
pub fn remove_mean(x: &mut [Real], mass: &[Real], partial: &mut Vec<Real>) {
    let ones_dot = {
        let n = x.len();
        partial.resize(n.div_ceil(CHUNK), 0.0);
        partial.par_iter_mut().enumerate().for_each(|(c, s)| {
            let lo = c * CHUNK;
            let hi = (lo + CHUNK).min(n);
            *s = (lo..hi).map(|i| mass[i] * x[i]).sum();
        });
        partial.iter().sum::<Real>()
    };
    let total: Real = {
        let n = x.len();
        partial.resize(n.div_ceil(CHUNK), 0.0);
        partial.par_iter_mut().enumerate().for_each(|(c, s)| {
            let lo = c * CHUNK;
            let hi = (lo + CHUNK).min(n);
            *s = mass[lo..hi].iter().sum();
        });
        partial.iter().sum()
    };
    if total > 0.0 {
        let mean = ones_dot / total;
        x.par_iter_mut()
            .with_min_len(4 * CHUNK)
            .for_each(|v| *v -= mean);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1D Dirichlet Laplacian `2 x_i - x_{i-1} - x_{i+1}` plus `shift x_i` (SPD), and a
    /// non-symmetric variant with an upwind term.
    fn laplacian(x: &[Vec3], y: &mut [Vec3], shift: Real, upwind: Real) {
        let n = x.len();
        for i in 0..n {
            let left = if i > 0 { x[i - 1] } else { Vec3::zeros() };
            let right = if i + 1 < n { x[i + 1] } else { Vec3::zeros() };
            y[i] = x[i] * (2.0 + shift) - left - right + (x[i] - left) * upwind;
        }
    }

    fn residual(x: &[Vec3], b: &[Vec3], shift: Real, upwind: Real) -> Real {
        let mut y = vec![Vec3::zeros(); x.len()];
        laplacian(x, &mut y, shift, upwind);
        let r: Real = y.iter().zip(b).map(|(y, b)| (y - b).norm_squared()).sum();
        let bn: Real = b.iter().map(|b| b.norm_squared()).sum();
        (r / bn).sqrt()
    }

    /// CG and BiCGStab reach the tolerance on a 1D Laplacian of 400 unknowns (condition number
    /// about 6.5e4 without the shift); the true residual confirms it; BiCGStab also solves the
    /// non-symmetric variant that CG cannot.
    #[test]
    fn cg_and_bicgstab_solve_a_laplacian() {
        let n = 400;
        let b: Vec<Vec3> = (0..n)
            .map(|i| Vec3::new(1.0, (i as Real * 0.1).sin(), 0.0))
            .collect();
        let mass = vec![1.0; n];
        let stop = Stop {
            tol: 1e-10,
            x_weight: 0.0,
            floor: b.iter().map(|b| b.norm_squared()).sum::<Real>().sqrt(),
            max_iterations: 5000,
        };
        for (shift, upwind) in [(0.0, 0.0), (0.01, 0.0), (0.01, 0.5)] {
            let dinv = vec![1.0 / (2.0 + shift + upwind); n];
            let mut space = Space::default();
            let symmetric = upwind == 0.0;
            if symmetric {
                let mut x = vec![Vec3::zeros(); n];
                let rep = cg(
                    &mut space,
                    |x, y| laplacian(x, y, shift, upwind),
                    &b,
                    &mut x,
                    &dinv,
                    &mass,
                    stop,
                    |_, _| {},
                );
                let true_res = residual(&x, &b, shift, upwind);
                println!("CG shift {shift}: {rep:?}, true relative residual {true_res:.2e}");
                assert!(rep.converged && true_res < 1e-9, "{rep:?} {true_res}");
            }
            let mut x = vec![Vec3::zeros(); n];
            let rep = bicgstab(
                &mut space,
                |x, y| laplacian(x, y, shift, upwind),
                &b,
                &mut x,
                &dinv,
                &mass,
                stop,
            );
            let true_res = residual(&x, &b, shift, upwind);
            println!("BiCGStab shift {shift} upwind {upwind}: {rep:?}, true relative residual {true_res:.2e}");
            assert!(rep.converged && true_res < 1e-9, "{rep:?} {true_res}");
        }
    }

    /// A pure-Neumann 1D Laplacian (singular, constants in its null space) with a zero-mean
    /// source: CG with the mean removed from each direction converges, and the mean of the
    /// solution stays zero.
    #[test]
    fn cg_solves_a_consistent_singular_system() {
        let n = 200;
        let apply = |x: &[Real], y: &mut [Real]| {
            for i in 0..n {
                let mut s = 0.0;
                if i > 0 {
                    s += x[i] - x[i - 1];
                }
                if i + 1 < n {
                    s += x[i] - x[i + 1];
                }
                y[i] = s;
            }
        };
        let mut b: Vec<Real> = (0..n).map(|i| ((i as Real) * 0.05).cos()).collect();
        let mass = vec![1.0; n];
        let mut partial = Vec::new();
        remove_mean(&mut b, &mass, &mut partial);
        let dinv: Vec<Real> = (0..n)
            .map(|i| if i == 0 || i + 1 == n { 1.0 } else { 0.5 })
            .collect();
        let bn = b.iter().map(|v| v * v).sum::<Real>().sqrt();
        let mut x = vec![0.0; n];
        let rep = cg(
            &mut Space::default(),
            apply,
            &b,
            &mut x,
            &dinv,
            &mass,
            Stop {
                tol: 1e-10,
                x_weight: 0.0,
                floor: bn,
                max_iterations: 2000,
            },
            |z, partial| remove_mean(z, &mass, partial),
        );
        let mean = x.iter().sum::<Real>() / n as Real;
        let mut y = vec![0.0; n];
        apply(&x, &mut y);
        let true_res = y
            .iter()
            .zip(&b)
            .map(|(y, b)| (y - b).powi(2))
            .sum::<Real>()
            .sqrt()
            / bn;
        println!("singular CG: {rep:?}, true residual {true_res:.2e}, mean {mean:.2e}");
        assert!(rep.converged && true_res < 1e-9 && mean.abs() < 1e-9);
    }
}
