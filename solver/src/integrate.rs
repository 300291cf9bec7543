//! Kick-drift-kick leapfrog (velocity Verlet), second order, one rate evaluation per step.
//!
//! With the rates `a_n`, `D_n` of the state the step starts from:
//!
//! ```text
//! x_{n+1} = x_n + dt v_n + dt^2/2 a_n                    (drift with the half-kicked velocity)
//! v*, rho* = v_n + dt a_n, rho_n + dt D_n                (predicted, for the rate evaluation)
//! a_{n+1}, D_{n+1} = rates(x_{n+1}, v*, rho*)
//! v_{n+1} = v_n + dt/2 (a_n + a_{n+1}),  rho_{n+1} = rho_n + dt/2 (D_n + D_{n+1})
//! ```
//!
//! The velocity-dependent terms (viscosity, continuity) see a predicted velocity that is second
//! order accurate, so the scheme stays second order for them too. The old state is left intact
//! until [`correct`] has checked the new one, so an unstable step keeps the last good state.

use crate::error::Quantity;
use crate::math::{Real, Vec3};
use crate::passes::MIN_CHUNK;
use rayon::prelude::*;

/// Positions at the end of the step, wrapped into the periodic box (`lo`, `period`; a zero
/// period leaves that axis alone).
pub fn drift(
    dt: Real,
    pos: &[Vec3],
    vel: &[Vec3],
    acc: &[Vec3],
    lo: Vec3,
    period: Vec3,
    out: &mut [Vec3],
) {
    let half_dt2 = 0.5 * dt * dt;
    out.par_iter_mut()
        .enumerate()
        .with_min_len(4 * MIN_CHUNK)
        .for_each(|(i, x)| {
            let mut p = pos[i] + vel[i] * dt + acc[i] * half_dt2;
            for a in 0..3 {
                if period[a] > 0.0 {
                    if p[a] < lo[a] {
                        p[a] += period[a];
                    } else if p[a] >= lo[a] + period[a] {
                        p[a] -= period[a];
                    }
                }
            }
            *x = p;
        });
}

/// Velocity and density predicted at the end of the step, for the rate evaluation.
pub fn predict(
    dt: Real,
    (vel, acc): (&[Vec3], &[Vec3]),
    (rho, drho): (&[Real], &[Real]),
    vel_out: &mut [Vec3],
    rho_out: &mut [Real],
) {
    vel_out
        .par_iter_mut()
        .zip(rho_out.par_iter_mut())
        .enumerate()
        .with_min_len(4 * MIN_CHUNK)
        .for_each(|(i, (v, r))| {
            *v = vel[i] + acc[i] * dt;
            *r = rho[i] + drho[i] * dt;
        });
}

/// Figures of the state a step ended in.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepStats {
    /// Largest speed, m/s.
    pub v_max: Real,
    /// Largest acceleration magnitude, m/s^2.
    pub a_max: Real,
    /// Largest `|rho/rho0 - 1|`.
    pub density_error: Real,
    /// Kinetic energy, J.
    pub kinetic_energy: Real,
}

/// The first particle (lowest index) whose new state is bad, with the quantity and its value.
pub type Violation = (usize, Quantity, Real);

/// Final kick of velocity and density into `vel_out`, `rho_out`, with the stability monitor: a
/// non-finite position, velocity or density, or a density error beyond `max_density_error`.
#[allow(clippy::too_many_arguments)]
pub fn correct(
    dt: Real,
    pos_new: &[Vec3],
    (vel, acc, acc_new): (&[Vec3], &[Vec3], &[Vec3]),
    (rho, drho, drho_new): (&[Real], &[Real], &[Real]),
    mass: &[Real],
    rho0: Real,
    max_density_error: Real,
    vel_out: &mut [Vec3],
    rho_out: &mut [Real],
) -> Result<StepStats, Violation> {
    let half = 0.5 * dt;
    let (stats, bad) = vel_out
        .par_iter_mut()
        .zip(rho_out.par_iter_mut())
        .enumerate()
        .with_min_len(4 * MIN_CHUNK)
        .fold(
            || (StepStats::default(), None::<Violation>),
            |(mut s, mut bad), (i, (v, r))| {
                *v = vel[i] + (acc[i] + acc_new[i]) * half;
                *r = rho[i] + (drho[i] + drho_new[i]) * half;
                let speed2 = v.norm_squared();
                let derr = (*r / rho0 - 1.0).abs();
                let violation = if !pos_new[i].iter().all(|c| c.is_finite()) {
                    Some((i, Quantity::Position, pos_new[i].norm()))
                } else if !speed2.is_finite() {
                    Some((i, Quantity::Velocity, speed2.sqrt()))
                } else if derr.is_nan() || derr > max_density_error {
                    Some((i, Quantity::Density, *r))
                } else {
                    None
                };
                if bad.is_none() {
                    bad = violation;
                }
                s.v_max = s.v_max.max(speed2.sqrt());
                s.a_max = s.a_max.max(acc_new[i].norm());
                s.density_error = s.density_error.max(derr);
                s.kinetic_energy += 0.5 * mass[i] * speed2;
                (s, bad)
            },
        )
        .reduce(
            || (StepStats::default(), None),
            |(a, ba), (b, bb)| {
                let s = StepStats {
                    v_max: a.v_max.max(b.v_max),
                    a_max: a.a_max.max(b.a_max),
                    density_error: a.density_error.max(b.density_error),
                    kinetic_energy: a.kinetic_energy + b.kinetic_energy,
                };
                let bad = match (ba, bb) {
                    (Some(x), Some(y)) => Some(if x.0 <= y.0 { x } else { y }),
                    (x, y) => x.or(y),
                };
                (s, bad)
            },
        );
    match bad {
        Some(v) => Err(v),
        None => Ok(stats),
    }
}
