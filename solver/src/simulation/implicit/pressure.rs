//! The pressure increment that makes `v*` divergence-free (docs/method.md, section 20): zero at
//! the free surface, or (confined) with a zero mean; with a free surface the density part that
//! undoes the melt's compression, and in a runny melt the part of the start's pressure the
//! solve takes on whole.
//!
//! The step, in order: the system ([`Implicit::pressure_system`]), the whole part
//! ([`Implicit::whole_part`]), the source ([`source`]), the increment's solve, the density
//! part's solve ([`Implicit::density_part`]), the pressure's change ([`pressure_change`]), then
//! the displacement of a runny melt and the buffer's boundary.

use super::{Implicit, Solves};
use crate::error::SolverError;
use crate::krylov::{self, Stop};
use crate::math::{Real, Vec3};
use crate::passes::neighbour_list::PairList;
use crate::passes::pressure_poisson::{self as ppe, role};
use crate::scene::Preconditioner;
use crate::simulation::core::Core;
use crate::two_level;
use rayon::prelude::*;

/// Whether particle `a` has an equation in the pressure solve: an interior particle (every
/// particle without a free surface) with coefficients (one whose neighbours are all in the
/// buffer has none).
#[inline]
fn interior(roles: bool, role: &[u8], dinv: &[Real], a: usize) -> bool {
    (!roles || role[a] == role::INTERIOR) && dinv[a] > 0.0
}

/// One solve of `-L x = b` with the step's compressibility `shift`, preconditioned by the
/// two-level preconditioner where it is built (Jacobi otherwise); a confined scene's solution
/// has a zero mean.
#[allow(clippy::too_many_arguments)]
fn solve(
    s: &mut Solves,
    fl: &PairList,
    shift: Real,
    (mass, confined): (&[Real], bool),
    b: &[Real],
    x: &mut [Real],
    stop: Stop,
) -> krylov::Report {
    let mut partial = std::mem::take(&mut s.partial);
    let mut remove_mean = |x: &mut [Real], partial: &mut Vec<Real>| {
        if confined {
            krylov::remove_mean(x, mass, partial);
        }
    };
    let (two, dinv, cp) = (&mut s.two_level, &s.dinv_p, &s.cp);
    let precondition = |r: &[Real], z: &mut [Real]| two.precondition(dinv, mass, r, z);
    let report = krylov::cg_with(
        &mut s.space_p,
        |x, y| ppe::apply(fl, cp, shift, x, y),
        b,
        x,
        precondition,
        mass,
        stop,
        &mut remove_mean,
    );
    remove_mean(x, &mut partial);
    s.partial = partial;
    report
}

/// The source of the increment's equation and each particle's compression `q` (the density
/// part): `-div / dt + q / dt^2` on the interior, zero elsewhere. With a free surface `q` is
/// `rate e`, `e = sum_b V_b W_ab - 1` the compression (Shao & Lo 2003's density-invariant
/// source), taken one-sided (`max(e, 0)`) unless `two_sided` and no neighbour is at the
/// surface, where a low sum is the kernel's truncation, not expansion.
#[allow(clippy::too_many_arguments)]
pub(super) fn source(
    fl: &PairList,
    (role, dinv, sums): (&[u8], &[Real], &[Real]),
    (roles, two_sided): (bool, bool),
    rate: Real,
    div: &[Real],
    dt: Real,
    (source, q): (&mut [Real], &mut [Real]),
) {
    let inside = |a: usize| interior(roles, role, dinv, a);
    let deep = |a: usize| {
        two_sided
            && fl
                .row(a)
                .all(|k| role[fl.index[k] as usize] != role::SURFACE)
    };
    let compression = |a: usize| {
        if roles && inside(a) {
            let e = sums[a] - 1.0;
            rate * if deep(a) { e } else { e.max(0.0) }
        } else {
            0.0
        }
    };
    source
        .par_iter_mut()
        .zip(q.par_iter_mut())
        .zip(div.par_iter())
        .enumerate()
        .with_min_len(4096)
        .for_each(|(a, ((s, q), d))| {
            *q = compression(a);
            *s = if inside(a) {
                -d / dt + *q / (dt * dt)
            } else {
                0.0
            };
        });
}

/// The pressure's change over the step: the projection's increment `dp`, less the whole part
/// `kept` and the density part `moved / dt^2` where they are not pressure, less `mu (div v* -
/// q / dt)` in the rotational form (`q / dt` is the divergence the density correction asks of
/// `v^{n+1}`, which the projection leaves on purpose); at the surface what brings `p` to zero.
#[allow(clippy::too_many_arguments)]
pub(super) fn pressure_change(
    (roles, rotational): (bool, bool),
    role: &[u8],
    (dp, kept, moved): (&[Real], Option<&[Real]>, &[Real]),
    (mu, div, q): (&[Real], &[Real], &[Real]),
    p: &[Real],
    dt: Real,
    out: &mut [Real],
) {
    let inv_dt2 = 1.0 / (dt * dt);
    let kept = |a: usize| kept.map_or(0.0, |k| k[a]);
    let rotation = |a: usize| {
        if rotational {
            mu[a] * (div[a] - q[a] / dt)
        } else {
            0.0
        }
    };
    out.par_iter_mut()
        .enumerate()
        .with_min_len(4096)
        .for_each(|(a, x)| {
            *x = if !roles {
                dp[a] - rotation(a)
            } else if role[a] == role::INTERIOR {
                dp[a] - kept(a) - moved[a] * inv_dt2 - rotation(a)
            } else {
                -p[a]
            };
        });
}

impl Implicit {
    /// The pressure increment of the step (see the module's documentation).
    pub(super) fn pressure_increment(&mut self, c: &mut Core, dt: Real) -> Result<(), SolverError> {
        let roles = self.choices.free_surface;
        let shift = self.pressure_system(c, dt);
        let theta = if roles {
            ppe::whole_share(self.nu0, dt, c.kernel.h())
        } else {
            0.0
        };
        let whole = theta > 0.0;
        if whole {
            self.whole_part(c, dt, theta);
        }
        let two_sided = whole || !self.choices.density_in_pressure;
        let f = &mut self.fields;
        let div_source = if whole { &f.div_whole } else { &f.div };
        let r = &self.roles;
        source(
            &self.lists.fluid,
            (&r.role, &self.solves.dinv_p, &r.kernel_sum),
            (roles, two_sided),
            self.settings.density_rate,
            div_source,
            dt,
            (&mut f.source, &mut f.q),
        );
        if !roles {
            let partial = &mut self.solves.partial;
            krylov::remove_mean(&mut f.source, &c.fluid.mass, partial);
        }
        let report = self.increment(c, dt, whole, shift);
        self.solves.density = self.density_part(c, whole, shift);
        self.commit_increment(c, dt, whole);
        self.solves.pressure = report;
        if !report.converged {
            return Err(self.not_converged(c, "pressure", report, dt));
        }
        Ok(())
    }

    /// The system: the coefficients (restricted to the interior with a free surface), the
    /// inverse diagonal and the divergence of `v*`. Returns the compressibility `1 / (K dt^2)`
    /// with a free surface, which keeps the equation regular when the last surface particles
    /// meet the walls (0 when confined).
    fn pressure_system(&mut self, c: &Core, dt: Real) -> Real {
        let (f, l, s) = (&c.fluid, &self.lists, &mut self.solves);
        ppe::coefficients(&l.fluid, &f.mass, &f.rho, &mut s.cp);
        let roles = self.choices.free_surface;
        if roles {
            ppe::restrict(&l.fluid, &self.roles.role, &mut s.cp);
        }
        let shift = if roles {
            1.0 / (self.settings.bulk_modulus * dt * dt)
        } else {
            0.0
        };
        ppe::inverse_diagonal(&l.fluid, &s.cp, shift, &mut s.dinv_p);
        ppe::divergence(
            (&l.fluid, &l.wall),
            &c.fields.vel_pred,
            (&f.rho, &f.mass),
            (&c.walls.rho, c.boundary.volume),
            &mut self.fields.div,
        );
        shift
    }

    /// The part `theta p` of the start's pressure the solve takes on whole in a runny melt: it
    /// then finds `P = whole + dp` from `V = v* + dt G whole / rho`, the velocity whose
    /// divergence is the source ([`ppe::whole_share`]).
    fn whole_part(&mut self, c: &Core, dt: Real, theta: Real) {
        let (f, own, l) = (&c.fluid, &mut self.fields, &self.lists);
        own.whole
            .par_iter_mut()
            .zip(c.fields.p.par_iter())
            .with_min_len(4096)
            .for_each(|(w, p)| *w = theta * p);
        own.vel_whole.copy_from_slice(&c.fields.vel_pred);
        let (rho_mass, role) = ((&f.rho[..], &f.mass[..]), &self.roles.role);
        ppe::project(
            &l.fluid,
            -dt,
            &own.whole,
            rho_mass,
            role,
            &mut own.vel_whole,
        );
        ppe::divergence(
            (&l.fluid, &l.wall),
            &own.vel_whole,
            rho_mass,
            (&c.walls.rho, c.boundary.volume),
            &mut own.div_whole,
        );
    }

    /// The increment's solve, from the last step's increment (on the whole part) on the
    /// interior, to the relative residual against `|v*| / (h dt)`: the divergence over dt of
    /// a velocity that changes by itself over a smoothing length.
    fn increment(&mut self, c: &Core, dt: Real, whole: bool, shift: Real) -> krylov::Report {
        let (f, own) = (&c.fluid, &mut self.fields);
        let roles = self.choices.free_surface;
        let (role, dinv) = (&self.roles.role, &self.solves.dinv_p);
        let v_norm = c
            .fields
            .vel_pred
            .iter()
            .zip(&f.mass)
            .map(|(v, m)| m * v.norm_squared())
            .sum::<Real>()
            .sqrt();
        let stop = Stop {
            tol: self.settings.tolerance,
            x_weight: 0.0,
            floor: v_norm / (c.kernel.h() * dt),
            max_iterations: self.settings.max_iterations,
        };
        let (dp_prev, part) = (&own.dp_prev, &own.whole);
        own.dp
            .par_iter_mut()
            .enumerate()
            .with_min_len(4096)
            .for_each(|(a, x)| {
                *x = if !interior(roles, role, dinv, a) {
                    0.0
                } else if whole {
                    dp_prev[a] + part[a]
                } else {
                    dp_prev[a]
                }
            });
        // The coarse level, with a free surface: a confined scene's `-L_p` is singular on the
        // constants, and so would its coarse matrix be.
        let s = &mut self.solves;
        if roles && self.settings.preconditioner == Preconditioner::TwoLevel {
            let fl = &self.lists.fluid;
            s.two_level.build(
                fl,
                (&f.pos, &f.mass),
                |a| interior(roles, role, &s.dinv_p, a),
                (&s.cp, shift),
                two_level::EDGE_OVER_SUPPORT * c.kernel.support(),
            );
        }
        let mass = (&f.mass[..], !roles);
        solve(
            s,
            &self.lists.fluid,
            shift,
            mass,
            &own.source,
            &mut own.dp,
            stop,
        )
    }

    /// The compression's part of the increment, `q / dt^2` with `-L q' = q` (by linearity),
    /// solved beside it into `scratch` where it is not pressure (a runny melt, or a viscous one
    /// with [`crate::scene::DensityPart`] displacement): it moves the particles but is not a
    /// pressure. Where it is pressure, or without a free surface, nothing is solved. A solve
    /// that does not converge within `solver.density_max_iterations` leaves the density part
    /// in this step's pressure.
    fn density_part(&mut self, c: &Core, whole: bool, shift: Real) -> krylov::Report {
        let roles = self.choices.free_surface;
        let own = &mut self.fields;
        if roles {
            own.scratch.fill(0.0);
        }
        if !(roles && (whole || !self.choices.density_in_pressure)) {
            return krylov::Report::default();
        }
        let mass = &c.fluid.mass;
        let q_norm = own
            .q
            .iter()
            .zip(mass)
            .map(|(q, m)| m * q * q)
            .sum::<Real>()
            .sqrt();
        if q_norm <= 0.0 {
            return krylov::Report::default();
        }
        let s = &self.settings;
        let stop = Stop {
            tol: s.tolerance.max(s.density_tolerance),
            x_weight: 0.0,
            floor: q_norm,
            max_iterations: s.density_max_iterations.min(s.max_iterations),
        };
        let fl = &self.lists.fluid;
        let report = solve(
            &mut self.solves,
            fl,
            shift,
            (mass, false),
            &own.q,
            &mut own.scratch,
            stop,
        );
        if !report.converged {
            own.scratch.fill(0.0);
            self.log.density_fallbacks += 1;
        }
        report
    }
}

impl Implicit {
    /// The pressure's change and the projection's increment from the solves: the whole part
    /// taken back out of the increment, the density part's displacement in a runny melt, and
    /// the buffer's boundary (or, confined, a zero-mean change).
    fn commit_increment(&mut self, c: &Core, dt: Real, whole: bool) {
        let roles = self.choices.free_surface;
        let (own, role) = (&mut self.fields, &self.roles.role);
        let fields = &c.fields;
        pressure_change(
            (roles, self.settings.rotational),
            role,
            (&own.dp, whole.then_some(&own.whole[..]), &own.scratch),
            (&fields.mu, &own.div, &own.q),
            &fields.p,
            dt,
            &mut own.p_increment,
        );
        if whole {
            // The projection's increment `P - whole` (at the surface, where `P = 0`, minus the
            // whole part).
            own.dp
                .par_iter_mut()
                .zip(own.whole.par_iter())
                .enumerate()
                .with_min_len(4096)
                .filter(|(a, _)| role[*a] != role::PRESCRIBED)
                .for_each(|(_, (x, w))| *x -= w);
        }
        self.solves.shoved = roles && whole;
        if self.solves.shoved {
            self.shove(c, dt);
        }
        let f = &c.fluid;
        let own = &mut self.fields;
        if !roles {
            krylov::remove_mean(&mut own.p_increment, &f.mass, &mut self.solves.partial);
        } else if c.inflow.is_some() {
            self.buffer_boundary(c);
        }
    }

    /// In a runny melt the density part moves the particles by `-G q' / rho` (at the buffer, as
    /// the pressure, a Neumann boundary) but is kept out of `v^{n+1}`: carried in the velocity,
    /// with no viscous solve to take it out, it would come back next step as a divergence the
    /// pressure undoes, and the pressure would swing from step to step.
    fn shove(&mut self, c: &Core, dt: Real) {
        let inv_dt2 = 1.0 / (dt * dt);
        let (f, own, role) = (&c.fluid, &mut self.fields, &self.roles.role);
        let fl = &self.lists.fluid;
        let moved = &own.scratch;
        own.dp
            .par_iter_mut()
            .enumerate()
            .with_min_len(4096)
            .filter(|(a, _)| role[*a] == role::INTERIOR)
            .for_each(|(a, x)| *x -= moved[a] * inv_dt2);
        ppe::extrapolate_to_buffer(fl, role, (&f.mass, &f.rho), moved, &mut own.source);
        own.shove.fill(Vec3::zeros());
        ppe::project(
            fl,
            1.0,
            &own.source,
            (&f.rho, &f.mass),
            role,
            &mut own.shove,
        );
    }

    /// The buffer takes the new pressure of the melt in front, and (for the projection of the
    /// melt next to it) its increment: a Neumann boundary, as the walls are.
    fn buffer_boundary(&mut self, c: &Core) {
        let (f, p) = (&c.fluid, &c.fields.p);
        let (own, role, fl) = (&mut self.fields, &self.roles.role, &self.lists.fluid);
        let inc = &own.p_increment;
        own.scratch
            .par_iter_mut()
            .enumerate()
            .with_min_len(4096)
            .for_each(|(a, s)| *s = p[a] + inc[a]);
        let mass_rho = (&f.mass[..], &f.rho[..]);
        ppe::extrapolate_to_buffer(fl, role, mass_rho, &own.scratch, &mut own.source);
        for (a, q) in own.p_increment.iter_mut().enumerate() {
            if role[a] == role::PRESCRIBED {
                *q = own.source[a] - p[a];
            }
        }
        ppe::extrapolate_to_buffer(fl, role, mass_rho, &own.dp, &mut own.scratch);
        std::mem::swap(&mut own.dp, &mut own.scratch);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three particles in a row, 0-1-2, each the other's neighbour along the row.
    fn row_of_three() -> PairList {
        PairList::of_rows(&[&[1], &[0, 2], &[1]])
    }

    #[test]
    fn the_source_undoes_compression_and_only_away_from_the_surface_expansion() {
        let fl = row_of_three();
        let (rate, dt) = (0.1, 1e-3);
        let div = [2.0, -1.0, 0.5];
        // Particle 0 compressed by 10 %, 1 drawn apart by 10 %, 2 at rest.
        let sums = [1.1, 0.9, 1.0];
        let run = |role: &[u8], dinv: &[Real], two_sided: bool| {
            let (mut source_out, mut q) = ([0.0; 3], [0.0; 3]);
            let out = (&mut source_out[..], &mut q[..]);
            source(
                &fl,
                (role, dinv, &sums),
                (true, two_sided),
                rate,
                &div,
                dt,
                out,
            );
            (source_out, q)
        };
        // Particle 2 is at the surface.
        let role = [role::INTERIOR, role::INTERIOR, role::SURFACE];
        for two_sided in [false, true] {
            let (source, q) = run(&role, &[1.0; 3], two_sided);
            println!("two-sided {two_sided}: q {q:?}, source {source:?}");
            assert!((q[0] - rate * 0.1).abs() < 1e-12);
            // Particle 1 has a surface neighbour (2): its low sum is the kernel's truncation,
            // not expansion, both ways.
            assert_eq!(q[1], 0.0);
            assert_eq!((q[2], source[2]), (0.0, 0.0), "no equation at the surface");
            let expected = -div[0] / dt + q[0] / (dt * dt);
            assert!((source[0] - expected).abs() < 1e-6 * source[0].abs());
            assert_eq!(source[1], -div[1] / dt);
        }
        // Away from the surface, two-sided: particle 1's expansion is undone too.
        let role = [role::INTERIOR; 3];
        let (_, q) = run(&role, &[1.0; 3], true);
        assert!((q[1] + rate * 0.1).abs() < 1e-12, "{q:?}");
        let (_, q) = run(&role, &[1.0; 3], false);
        assert_eq!(q[1], 0.0, "one-sided: {q:?}");
        // A particle without coefficients has no equation.
        let (source, q) = run(&role, &[1.0, 0.0, 1.0], true);
        assert_eq!((q[1], source[1]), (0.0, 0.0));
    }

    #[test]
    fn the_pressure_change_is_the_increment_less_what_is_not_pressure() {
        let dt = 1e-3;
        let role = [role::INTERIOR, role::SURFACE, role::PRESCRIBED];
        let dp = [10.0, 20.0, 30.0];
        let kept = [1.0, 2.0, 3.0];
        let moved = [1e-6, 0.0, 0.0];
        let (mu, div, q) = ([100.0; 3], [0.5; 3], [1e-4; 3]);
        let p = [7.0, 8.0, 9.0];
        let mut out = [0.0; 3];
        let fields = (&mu[..], &div[..], &q[..]);
        pressure_change(
            (true, true),
            &role,
            (&dp, Some(&kept), &moved),
            fields,
            &p,
            dt,
            &mut out,
        );
        // Interior: dp - kept - moved / dt^2 - mu (div - q / dt) = 10 - 1 - 1 - 100 (0.5 - 0.1).
        assert!((out[0] - (10.0 - 1.0 - 1.0 - 40.0)).abs() < 1e-9, "{out:?}");
        // Surface and buffer: what brings p back to zero (the buffer's is set afterwards).
        assert_eq!(&out[1..], &[-8.0, -9.0]);
        // Confined (no roles), without the rotational term: the increment itself.
        pressure_change(
            (false, false),
            &role,
            (&dp, None, &moved),
            fields,
            &p,
            dt,
            &mut out,
        );
        assert_eq!(out, dp);
    }
}
