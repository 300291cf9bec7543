//! The start-up pipe flow against the Szymanski series, implicit step beside explicit step.
//!
//! molds/poiseuille.json (nu = 1e-6) at R/dx = 8 and 16: the explicit step, the implicit step
//! at its own time step and the implicit step at a tenth of it.

use super::steps::{implicit, run_case, table, CaseRun, Checks};
use super::R;
use sprue::reference::StartupPipeFlow;
use std::fmt::Write;

/// Runs, reports and checks the start-up pipe flow; returns its runs.
pub(super) fn run(md: &mut String, checks: &mut Checks) -> anyhow::Result<Vec<CaseRun>> {
    let (nu, force) = (1e-6, 1e-4);
    let exact = StartupPipeFlow::new(R, nu, force);
    let umax = exact.u_max();
    let startup_ref = |r: f64, t: f64| exact.velocity(r, t);
    let startup = runs(umax, &startup_ref)?;
    let _ = writeln!(
        md,
        "\n## Start-up pipe flow (molds/poiseuille.json): nu = {nu} m^2/s, F = {force} m/s^2, \
         u_max = {umax:.4e} m/s, against the Szymanski series\n"
    );
    let _ = writeln!(
        md,
        "The implicit step's own time step here is the body-force limit 0.25 sqrt(h / |F|), \
         shortened to land on the frames; backward Euler is first order in time, so its error at \
         the early frames is temporal. The row at a tenth of the step shows it shrink.\n"
    );
    table(md, &startup, nu);
    for res in [8, 16] {
        check_tenth(&startup, res, checks);
    }
    Ok(startup)
}

/// The three runs at each resolution, against `reference` scaled by `umax`.
fn runs(umax: f64, reference: &dyn Fn(f64, f64) -> f64) -> anyhow::Result<Vec<CaseRun>> {
    let file = "molds/poiseuille.json";
    let mut startup = Vec::new();
    for res in [8, 16] {
        startup.push(run_case(
            file,
            "explicit (leapfrog)",
            res,
            &[],
            umax,
            reference,
        )?);
        startup.push(run_case(
            file,
            "implicit, its own dt",
            res,
            &implicit("ghost"),
            umax,
            reference,
        )?);
        let mut tenth = implicit("ghost");
        tenth.push("time_step.force=0.025".into());
        startup.push(run_case(
            file,
            "implicit, dt / 10 (time_step.force = 0.025)",
            res,
            &tenth,
            umax,
            reference,
        )?);
    }
    Ok(startup)
}

/// At R/dx = `res`: the implicit step at a tenth of its time step tracks the explicit step.
fn check_tenth(startup: &[CaseRun], res: u32, checks: &mut Checks) {
    let find = |prefix: &str| {
        startup
            .iter()
            .find(|r| r.res == res && r.label.starts_with(prefix))
    };
    if let (Some(e), Some(i), Some(t)) = (
        find("explicit"),
        find("implicit, its"),
        find("implicit, dt"),
    ) {
        checks.push((
            format!(
                "start-up pipe, R/dx = {res}: the implicit step at dt / 10 is within 1 % of u_max of the explicit step at every frame (explicit max {:.3} %, implicit {:.3} %, implicit dt / 10 {:.3} %)",
                100.0 * e.max_linf(),
                100.0 * i.max_linf(),
                100.0 * t.max_linf()
            ),
            t.frames.len() == e.frames.len()
                && t
                    .frames
                    .iter()
                    .zip(&e.frames)
                    .all(|(a, b)| (a.linf - b.linf).abs() <= 0.01),
        ));
    }
}
