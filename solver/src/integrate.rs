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
use crate::parallel::MIN_CHUNK;
use rayon::prelude::*;

/// Positions at the end of the step, wrapped into the periodic box (`lo`, `period`; a zero
/// period leaves that axis alone). `xsph` (empty: off) is the XSPH velocity correction, which
/// moves the particle but is not part of its velocity; `shift` (empty: off) a displacement
/// added once (particle shifting).
pub fn drift(
    dt: Real,
    pos: &[Vec3],
    vel: &[Vec3],
    (acc, xsph, shift): (&[Vec3], &[Vec3], &[Vec3]),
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
            if let Some(dv) = xsph.get(i) {
                p += dv * dt;
            }
            if let Some(s) = shift.get(i) {
                p += s;
            }
            *x = wrap(p, lo, period);
        });
}

/// `p` brought back into a periodic domain from `lo`, `period` long along each axis where it
/// is positive.
pub fn wrap(mut p: Vec3, lo: Vec3, period: Vec3) -> Vec3 {
    for a in 0..3 {
        if period[a] > 0.0 {
            if p[a] < lo[a] {
                p[a] += period[a];
            } else if p[a] >= lo[a] + period[a] {
                p[a] -= period[a];
            }
        }
    }
    p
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
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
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

/// The box a fluid particle must stay in: the cavity's bounding box with its boundary layers,
/// unbounded along periodic axes. A particle outside it has gone through the walls.
#[derive(Clone, Copy, Debug)]
pub struct Domain {
    /// Lower corner, m.
    pub lo: Vec3,
    /// Upper corner, m.
    pub hi: Vec3,
    /// Periodic axes (never left).
    pub periodic: [bool; 3],
}

impl Domain {
    /// How far `p` is outside the box, m (0 inside).
    #[inline(always)]
    pub fn outside(&self, p: &Vec3) -> Real {
        let mut d: Real = 0.0;
        for a in 0..3 {
            if !self.periodic[a] {
                d = d.max(self.lo[a] - p[a]).max(p[a] - self.hi[a]);
            }
        }
        d
    }
}

/// Final kick of velocity and density into `vel_out`, `rho_out`, with the stability monitor: a
/// non-finite position, velocity or density, a density error beyond `max_density_error`, or a
/// particle outside `domain`.
#[allow(clippy::too_many_arguments)]
pub fn correct(
    dt: Real,
    pos_new: &[Vec3],
    (vel, acc, acc_new): (&[Vec3], &[Vec3], &[Vec3]),
    (rho, drho, drho_new): (&[Real], &[Real], &[Real]),
    mass: &[Real],
    rho0: Real,
    max_density_error: Real,
    domain: &Domain,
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
                    let out = domain.outside(&pos_new[i]);
                    (out > 0.0).then_some((i, Quantity::Escaped, out))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The monitor names the first bad particle: here one that went through the floor.
    #[test]
    fn a_particle_outside_the_domain_stops_the_step() {
        let domain = Domain {
            lo: Vec3::zeros(),
            hi: Vec3::repeat(1.0),
            periodic: [false, false, false],
        };
        let pos = vec![Vec3::repeat(0.5), Vec3::new(0.5, 0.5, -0.25)];
        let v = vec![Vec3::zeros(); 2];
        let r = vec![1000.0; 2];
        let z = vec![0.0; 2];
        let (mut vo, mut ro) = (v.clone(), r.clone());
        let run = |domain: &Domain, vo: &mut [Vec3], ro: &mut [Real]| {
            correct(
                1e-3,
                &pos,
                (&v, &v, &v),
                (&r, &z, &z),
                &r,
                1000.0,
                0.1,
                domain,
                vo,
                ro,
            )
        };
        let (i, q, out) = run(&domain, &mut vo, &mut ro).unwrap_err();
        assert_eq!((i, q), (1, Quantity::Escaped));
        assert!((out - 0.25).abs() < 1e-12);
        // Along a periodic axis there is no outside.
        let periodic = Domain {
            periodic: [false, false, true],
            ..domain
        };
        assert!(run(&periodic, &mut vo, &mut ro).is_ok());
    }
}
