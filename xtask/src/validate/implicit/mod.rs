//! `cargo xtask validate implicit`: the implicit step on pipe flow, the strip and the thin plate.
//!
//! The implicit step is docs/method.md, section 20. The cases, one module each:
//!
//! - [`viscous_pipe`]: the very viscous pipe (molds/poiseuille_viscous.json) with three wall
//!   velocities against the steady Hagen-Poiseuille profile; [`cross_pipe`]: the same pipe
//!   with the PP Cross melt.
//! - [`startup_pipe`]: the start-up pipe flow of molds/poiseuille.json, the implicit step
//!   beside the explicit step, against the Szymanski series.
//! - [`strip`]: the film-gated strip (molds/strip.json, Newtonian; molds/strip_cross.json, the
//!   PP Cross melt) filled at 4 and 8 particles across, the gate pressure against the duct
//!   flow and the front's fountain flow; [`strip_front`]: its first 16 mm at 4, 8 and 16
//!   across.
//! - [`thin_plate`]: the thin plate filled by the implicit step beside the explicit step.
//!
//! `--case=` runs one part alone: `pipes` (both very viscous pipes), `strip`, `strip_cross`,
//! `strip_front` or `thin_plate`. [`steps`] holds what the cases share.
//!
//! Error measure as `validate poiseuille`: the axial velocity binned in r (bin width dx), bin
//! means against the reference at the same particles; L_inf and L2 over the bins relative to
//! u_max.

#![allow(clippy::unnecessary_cast)] // Real -> f64 casts matter with the f32 feature.

mod cross_pipe;
mod startup_pipe;
mod steps;
mod strip;
mod strip_front;
mod thin_plate;
mod viscous_pipe;

use super::Outcome;
use crate::report;
use serde_json::json;
use std::fmt::Write;
use steps::{json_runs, CaseRun, Checks};

/// The pipes' radius, m.
const R: f64 = 1.0e-3;
/// Where the suite writes its report, plots and fill runs.
const OUT: &str = "target/validation/implicit";

/// The whole suite, or with `case` one part of it alone.
pub fn run_suite(case: Option<&str>) -> anyhow::Result<Outcome> {
    match case {
        None => whole_suite(),
        Some("pipes") => pipes_alone(),
        Some("thin_plate") => thin_plate_alone(),
        Some(melt @ ("strip" | "strip_cross")) => strip_alone(melt),
        Some("strip_front") => strip_front_alone(),
        Some(other) => {
            anyhow::bail!("unknown case `{other}` of the implicit suite; give --case=thin_plate, pipes, strip, strip_cross or strip_front, or no --case for all")
        }
    }
}

/// Every case, in the pipe-flow report.
fn whole_suite() -> anyhow::Result<Outcome> {
    let mut md = pipe_report();
    let mut checks = Vec::new();
    let (viscous, cross) = very_viscous_pipes(&mut md, &mut checks)?;
    let startup = startup_pipe::run(&mut md, &mut checks)?;
    let (strip, strip_cross) = strip::both_melts(&mut md, &mut checks)?;
    let front = strip_front::run(&mut md, &mut checks)?;
    let plate = thin_plate::side_by_side(&mut md, &mut checks)?;
    let _ = writeln!(
        md,
        "\n## Plots\n\n![very viscous pipe profiles](viscous_profiles.svg)"
    );
    let results = vec![
        json!({"case": "thin_plate", "rows": plate}),
        json!({"case": "viscous_pipe", "runs": json_runs(&viscous)}),
        json!({"case": "viscous_cross_pipe", "runs": json_runs(&cross)}),
        json!({"case": "startup_pipe", "runs": json_runs(&startup)}),
        json!({"case": "strip", "rows": strip}),
        json!({"case": "strip_cross", "rows": strip_cross}),
        json!({"case": "strip_front", "rows": front}),
    ];
    Outcome::finish("implicit", OUT, md, checks, results)
}

/// The very viscous pipes, Newtonian and Cross.
fn pipes_alone() -> anyhow::Result<Outcome> {
    let mut md = pipe_report();
    let mut checks = Vec::new();
    let (viscous, cross) = very_viscous_pipes(&mut md, &mut checks)?;
    let results = vec![
        json!({"case": "viscous_pipe", "runs": json_runs(&viscous)}),
        json!({"case": "viscous_cross_pipe", "runs": json_runs(&cross)}),
    ];
    Outcome::finish("implicit", OUT, md, checks, results)
}

/// The thin plate, implicit beside explicit.
fn thin_plate_alone() -> anyhow::Result<Outcome> {
    let mut md = report_head("The implicit step beside the explicit step");
    let mut checks = Vec::new();
    let rows = thin_plate::side_by_side(&mut md, &mut checks)?;
    let results = vec![json!({"case": "thin_plate", "rows": rows})];
    Outcome::finish("implicit", OUT, md, checks, results)
}

/// The strip with one melt (`melt` names its scene in molds/) at 4 and 8 across.
fn strip_alone(melt: &str) -> anyhow::Result<Outcome> {
    let mut md = report_head("The implicit step on the film-gated strip");
    let mut checks = Vec::new();
    let rows = strip::at_4_and_8(&format!("molds/{melt}.json"), &mut md, &mut checks)?;
    let results = vec![json!({"case": melt, "rows": rows})];
    Outcome::finish("implicit", OUT, md, checks, results)
}

/// The Newtonian strip's front region at up to 16 across.
fn strip_front_alone() -> anyhow::Result<Outcome> {
    let mut md = report_head("The front's region of the film-gated strip");
    let mut checks = Vec::new();
    let rows = strip_front::run(&mut md, &mut checks)?;
    let results = vec![json!({"case": "strip_front", "rows": rows})];
    Outcome::finish("implicit", OUT, md, checks, results)
}

/// The very viscous Newtonian pipe, then the Cross one beside it.
fn very_viscous_pipes(
    md: &mut String,
    checks: &mut Checks,
) -> anyhow::Result<(Vec<CaseRun>, Vec<CaseRun>)> {
    let (viscous, umax) = viscous_pipe::run(md, checks)?;
    let cross = cross_pipe::run(umax, md, checks)?;
    Ok((viscous, cross))
}

/// A report's title and this run's provenance.
fn report_head(title: &str) -> String {
    let mut md = format!("# {title}\n\n");
    let _ = writeln!(md, "Provenance: `{}`\n", report::provenance());
    md
}

/// The head of the pipe-flow report, which the whole suite writes: how the error is measured
/// and what the implicit step is.
fn pipe_report() -> String {
    let mut md = report_head("The implicit step on pipe flow");
    let _ = writeln!(
        md,
        "Error: axial velocity binned in r (bin width dx), bin means against the reference at the \
         same particles; L_inf (L2) over bins, in % of u_max. Quintic kernel, h = dx, f64, 2 \
         threads. The implicit step: backward-Euler Morris viscosity with the pressure gradient \
         and body force on the right, pressure Poisson equation for the increment (rotational \
         form), consistent gradient (docs/method.md, section 20).\n"
    );
    md
}
