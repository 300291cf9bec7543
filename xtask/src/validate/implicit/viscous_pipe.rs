//! The very viscous Newtonian pipe against the steady Hagen-Poiseuille profile.
//!
//! molds/poiseuille_viscous.json (nu = 1 m^2/s, F = 4000 m/s^2, u_max = 1 mm/s) at R/dx = 8,
//! 12, 16, with the mirrored wall velocity (CG, the default), Adami's ghost wall velocity
//! (BiCGStab) and the zero wall velocity (CG).

use super::steps::{implicit, run_case, table, CaseRun, Checks};
use super::{OUT, R};
use crate::plot::{self, Series};
use sprue::material::ViscosityModel;
use sprue::reference::SteadyPipeFlow;
use std::fmt::Write;
use std::path::PathBuf;

/// The body force of the very viscous pipes, m/s^2.
pub(super) const FORCE: f64 = 4000.0;

/// Runs the pipe with each wall velocity at each resolution, reports and checks it, and
/// plots the R/dx = 16 profiles; returns the runs and the steady profile's u_max.
pub(super) fn run(md: &mut String, checks: &mut Checks) -> anyhow::Result<(Vec<CaseRun>, f64)> {
    let nu = 1.0;
    let force = FORCE;
    let steady = SteadyPipeFlow::new(R, &ViscosityModel::Newtonian { nu }, force);
    let umax = steady.centre();
    let steady_ref = |r: f64, _t: f64| steady.velocity(r);
    let file = "molds/poiseuille_viscous.json";
    let mut viscous = Vec::new();
    for (no_slip, label) in [
        ("mirror", "mirrored wall velocity, CG"),
        ("ghost", "ghost wall velocity, BiCGStab"),
        ("zero", "zero wall velocity, CG"),
    ] {
        for res in [8, 12, 16] {
            viscous.push(run_case(
                file,
                label,
                res,
                &implicit(no_slip),
                umax,
                &steady_ref,
            )?);
        }
    }
    let _ = writeln!(
        md,
        "## Very viscous pipe: nu = {nu} m^2/s, F = {force} m/s^2, u_max = F R^2 / (4 nu) = \
         {umax:.4e} m/s, against the steady profile\n"
    );
    let _ = writeln!(
        md,
        "The flow is steady after its first step (the viscous time R^2/nu is 1e-6 s); the frames \
         show that it stays so while the particles move. The explicit step would need \
         dt = 0.125 h^2 / nu.\n"
    );
    table(md, &viscous, nu);
    check_steady(&viscous, checks);
    check_convergence(&viscous, checks);
    profiles_plot(&viscous, umax, &steady_ref)?;
    Ok((viscous, umax))
}

/// The mirrored walls at R/dx = 16: the profile within its bound at every frame, and steady.
fn check_steady(viscous: &[CaseRun], checks: &mut Checks) {
    let mirror16 = viscous
        .iter()
        .find(|r| r.label.starts_with("mirror") && r.res == 16);
    let Some(r) = mirror16 else { return };
    checks.push((
        format!(
            "very viscous pipe, mirrored walls, R/dx = 16: steady profile L_inf <= 2 % of u_max at every frame (max {:.3} %)",
            100.0 * r.max_linf()
        ),
        r.max_linf() <= 0.02 && r.frames.len() == 5,
    ));
    let first = r.frames.first().map_or(f64::NAN, |f| f.linf);
    let drift = r
        .frames
        .iter()
        .map(|f| (f.linf - first).abs())
        .fold(0.0, f64::max);
    checks.push((
        format!(
            "very viscous pipe, mirrored walls, R/dx = 16: the profile stays steady, L_inf within 0.1 % of u_max of the first frame's over the run (largest change {:.4} %)",
            100.0 * drift
        ),
        drift <= 1e-3,
    ));
}

/// The mirrored walls: the error falls from the coarsest resolution to the finest.
fn check_convergence(viscous: &[CaseRun], checks: &mut Checks) {
    let mirror: Vec<&CaseRun> = viscous
        .iter()
        .filter(|r| r.label.starts_with("mirror"))
        .collect();
    if let (Some(c), Some(f)) = (mirror.first(), mirror.last()) {
        checks.push((
            format!(
                "very viscous pipe, mirrored walls: L_inf falls with resolution (R/dx = {}: {:.3} %, R/dx = {}: {:.3} %)",
                c.res,
                100.0 * c.max_linf(),
                f.res,
                100.0 * f.max_linf()
            ),
            f.max_linf() < c.max_linf(),
        ));
    }
}

/// The last frame of each R/dx = 16 run of the very viscous pipe against the steady profile.
fn profiles_plot(
    runs: &[CaseRun],
    scale: f64,
    reference: &dyn Fn(f64, f64) -> f64,
) -> anyhow::Result<()> {
    let mut series = Vec::new();
    for (i, r) in runs.iter().filter(|r| r.res == 16).enumerate() {
        if let Some(f) = r.frames.last() {
            series.push(Series {
                label: format!("{}, t = {:.1e} s", r.label, f.t),
                points: f.bins.iter().map(|b| (b.r / R, b.u_sph / scale)).collect(),
                markers: true,
                colour: i,
            });
        }
    }
    series.push(Series {
        label: "Hagen-Poiseuille".into(),
        points: (0..=100)
            .map(|k| {
                (
                    k as f64 / 100.0,
                    reference(k as f64 / 100.0 * R, 0.0) / scale,
                )
            })
            .collect(),
        markers: false,
        colour: 7,
    });
    plot::xy(
        &PathBuf::from(OUT).join("viscous_profiles.svg"),
        "very viscous pipe (nu = 1 m^2/s), R/dx = 16, implicit step: bin means and the steady profile",
        ("r / R", "u / u_max"),
        &series,
        false,
    )
}
