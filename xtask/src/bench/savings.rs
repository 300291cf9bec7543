//! `cargo xtask bench savings`: what assembling the step per scene saves, each as a measured
//! ratio of step times on the same scene and state (2 threads):
//!
//! - a mold that is 10 % full against the same mold full (boundary particles with no fluid
//!   in their stencil skip the wall pass), and that partial mold with the wall pass run for
//!   every boundary particle;
//! - a Newtonian scene (the dam break) with the velocity-gradient pass forced every step;
//! - the dam break with each optional term added or removed: artificial stress (from the
//!   pressure, from the full stress), density diffusion, XSPH, and without its artificial
//!   viscosity: a scene without a term runs a pair loop compiled without it.

use super::{save_json, time_steps, with_threads, Timing};
use crate::report;
use sprue::{Scene, Simulation};
use std::fmt::Write;
use std::path::Path;

const STEPS: u64 = 200;

/// The scene of `file` with `overrides`.
fn scene(file: &str, overrides: &[&str]) -> anyhow::Result<Scene> {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Ok(Scene::load(Path::new(file), &o)?)
}

/// Times `STEPS` steps of a fresh simulation of `scene` after `warm` warm-up steps.
fn fresh(scene: Scene, warm: u64) -> anyhow::Result<Timing> {
    let mut sim = Simulation::new(scene)?;
    time_steps(&mut sim, warm)?;
    time_steps(&mut sim, STEPS)
}

/// Every comparison on 2 threads: the report and the JSON.
pub fn run() -> anyhow::Result<()> {
    let mut md = String::from("# What the per-scene pipeline saves\n\n");
    let _ = writeln!(md, "Provenance: `{}`\n", report::provenance());
    let _ = writeln!(
        md,
        "Each row: step time of a scene as it runs against the same scene with a saving turned \
         off or a term added, {STEPS} steps each, 2 threads, same state where the row says so.\n"
    );
    let _ = writeln!(
        md,
        "| scene | compared | ms per step | against | ratio |\n|---|---|---|---|---|"
    );
    let mut rows = Rows {
        md,
        json: Vec::new(),
    };
    with_threads(2, || -> anyhow::Result<()> {
        partial_mold(&mut rows)?;
        forced_passes(&mut rows)?;
        pair_loop_terms(&mut rows)
    })??;
    report::write(Path::new("target/bench/savings.md"), &rows.md)?;
    save_json("savings", serde_json::json!(rows.json))?;
    println!("{}", rows.md);
    Ok(())
}

/// The report's table and the JSON, a row per comparison.
struct Rows {
    md: String,
    json: Vec<serde_json::Value>,
}

impl Rows {
    /// The comparison `what`: timing `a` against timing `b`.
    fn row(&mut self, what: &str, a: &Timing, b: &Timing) {
        let ratio = a.ns_per_step() / b.ns_per_step();
        let _ = writeln!(
            self.md,
            "| {what} | {:.2} ms ({} fluid, {} of {} boundary near fluid) | {:.2} ms ({} fluid) | {ratio:.3} |",
            a.ns_per_step() * 1e-6,
            a.fluid,
            a.active_boundary,
            a.boundary,
            b.ns_per_step() * 1e-6,
            b.fluid
        );
        println!("metric bench savings what={what:?} ratio={ratio:.3}");
        self.json.push(serde_json::json!({"what": what, "ms_per_step": a.ns_per_step() * 1e-6, "against_ms_per_step": b.ns_per_step() * 1e-6, "ratio": ratio}));
    }
}

/// A mold 10 % full, the thin plate at 10 % of V/Q: against the same mold full, and with the
/// wall pass run for every boundary particle.
fn partial_mold(rows: &mut Rows) -> anyhow::Result<()> {
    let plate = "molds/thin_plate.json";
    let mut sim = Simulation::new(scene(plate, &["until=\"t_end\""])?)?;
    while sim.time() < 0.1 * 0.205 {
        sim.step(sprue::math::Real::MAX)?;
    }
    let partial = time_steps(&mut sim, STEPS)?;
    sim.without_savings(false, true);
    let partial_all_walls = time_steps(&mut sim, STEPS)?;
    let full = fresh(scene(plate, &["initial=\"full\""])?, 5)?;
    rows.row(
        "thin plate 10 % full against full (dx = 0.5 mm)",
        &partial,
        &full,
    );
    rows.row(
        "thin plate 10 % full, wall pass everywhere against skipping far walls (same state)",
        &partial_all_walls,
        &partial,
    );
    Ok(())
}

/// The Newtonian dam break with the velocity-gradient pass forced, then also the wall pass
/// everywhere, against its own pipeline on the same state.
fn forced_passes(rows: &mut Rows) -> anyhow::Result<()> {
    let dam = "molds/dam_break.json";
    let mut sim = Simulation::new(scene(dam, &[])?)?;
    time_steps(&mut sim, 5)?;
    let base = time_steps(&mut sim, STEPS)?;
    sim.without_savings(true, false);
    let shear = time_steps(&mut sim, STEPS)?;
    sim.without_savings(false, true);
    let everything = time_steps(&mut sim, STEPS)?;
    rows.row(
        "dam break (dx = 0.017 m), shear-rate pass forced against skipped (Newtonian)",
        &shear,
        &base,
    );
    rows.row(
        "dam break, shear-rate pass and wall pass everywhere against the scene's pipeline",
        &everything,
        &base,
    );
    Ok(())
}

/// Terms of the pair loop added or removed, each on a fresh dam break.
fn pair_loop_terms(rows: &mut Rows) -> anyhow::Result<()> {
    let dam = "molds/dam_break.json";
    let base = fresh(scene(dam, &[])?, 5)?;
    for (what, o) in [
        (
            "dam break + artificial stress from the pressure",
            &["artificial_stress={\"eps\": 0.3, \"n\": 4, \"from\": \"pressure\"}"][..],
        ),
        (
            "dam break + artificial stress from the full stress",
            &["artificial_stress={\"eps\": 0.3, \"n\": 4}"][..],
        ),
        (
            "dam break + density diffusion (delta = 0.1)",
            &["density_diffusion=0.1"][..],
        ),
        ("dam break + XSPH (0.5)", &["xsph=0.5"][..]),
        (
            "dam break without its artificial viscosity",
            &["artificial_viscosity=null"][..],
        ),
    ] {
        let t = fresh(scene(dam, o)?, 5)?;
        rows.row(what, &t, &base);
    }
    Ok(())
}
