//! The thin plate with the paper's melt filled by the explicit and by the implicit step.
//!
//! docs/cases.md, case 5; the two fills run one after the other.

use super::steps::{fill_rows, run_fill, Checks, FillRow};
use super::OUT;
use sprue::Scene;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// A row of the comparison: `[fraction, t_explicit, t_implicit, p_explicit, p_implicit]`
/// (NaN where a run did not get there).
type PlateRow = [f64; 5];

/// One fill of the plate and how its run ended.
struct Fill {
    rows: Vec<FillRow>,
    fill_time: Option<f64>,
    status: String,
    steps: u64,
    wall_s: f64,
}

impl Fill {
    /// The time and the gate pressure when the plate is first `frac` full (NaN if never).
    fn reach(&self, frac: f64) -> (f64, f64) {
        self.rows
            .iter()
            .find(|r| r.fraction >= frac)
            .map_or((f64::NAN, f64::NAN), |r| (r.t, r.p_gate))
    }
}

/// Fills `molds/thin_plate.json` (explicit) and `molds/thin_plate_implicit.json` (implicit)
/// one after the other: the time each takes to fill each fraction of the cavity, the gate
/// pressure there, and the fill times; returns the rows.
pub(super) fn side_by_side(md: &mut String, checks: &mut Checks) -> anyhow::Result<Vec<PlateRow>> {
    let explicit = fill("explicit", "molds/thin_plate.json")?;
    let implicit = fill("implicit", "molds/thin_plate_implicit.json")?;
    let rows = write_fractions(md, &explicit, &implicit);
    check_fill_times(md, checks, &explicit, &implicit);
    Ok(rows)
}

/// Fills the plate of `file` into its own folder under the suite's. A run that stops still
/// leaves its fill.csv up to its last frame, so the comparison goes on with what it reached.
fn fill(label: &str, file: &str) -> anyhow::Result<Fill> {
    let dir = PathBuf::from(OUT).join(format!("thin_plate_{label}"));
    let scene = Scene::load(Path::new(file), &[])?;
    let started = std::time::Instant::now();
    let (fill_time, status, steps, wall_s) = match run_fill(scene, &dir, |_| {}) {
        Ok(s) => (
            s.fill.as_ref().and_then(|f| f.fill_time_s),
            s.status.to_string(),
            s.steps,
            s.wall_time_s,
        ),
        Err(e) => (
            None,
            format!("stopped: {e}"),
            0,
            started.elapsed().as_secs_f64(),
        ),
    };
    let rows = fill_rows(&dir)?;
    println!(
        "metric implicit case=thin_plate run={label} status={status:?} fill_time={fill_time:?} steps={steps} wall_s={wall_s:.1}"
    );
    Ok(Fill {
        rows,
        fill_time,
        status,
        steps,
        wall_s,
    })
}

/// The report's section on the two runs and the time each took to each fraction full, with
/// a metric line per fraction; returns the rows.
fn write_fractions(md: &mut String, explicit: &Fill, implicit: &Fill) -> Vec<PlateRow> {
    let _ = writeln!(
        md,
        "\n## Thin plate with the paper's melt, implicit beside explicit\n\n\
         molds/thin_plate.json (explicit) and molds/thin_plate_implicit.json (implicit), dx = \
         0.5 mm, until filled, one after the other. Explicit: {}, {} steps in {:.0} s. \
         Implicit: {}, {} steps in {:.0} s.\n",
        explicit.status,
        explicit.steps,
        explicit.wall_s,
        implicit.status,
        implicit.steps,
        implicit.wall_s
    );
    let _ = writeln!(
        md,
        "| full | explicit t (s) | implicit t (s) | implicit against explicit | gate pressure explicit / implicit (Pa) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    let mut rows = Vec::new();
    for frac in [0.25, 0.5, 0.75, 0.9, 0.95, 0.99] {
        let (te, pe) = explicit.reach(frac);
        let (ti, pi) = implicit.reach(frac);
        let _ = writeln!(
            md,
            "| {:.0} % | {te:.4} | {ti:.4} | {:+.1} % | {pe:.3e} / {pi:.3e} |",
            100.0 * frac,
            100.0 * (ti / te - 1.0)
        );
        println!(
            "metric implicit case=thin_plate full={frac} t_explicit={te:.4} t_implicit={ti:.4} p_explicit={pe:.4e} p_implicit={pi:.4e}"
        );
        rows.push([frac, te, ti, pe, pi]);
    }
    rows
}

/// The fill times in the report, and the implicit step's within 2 % of the explicit step's.
fn check_fill_times(md: &mut String, checks: &mut Checks, explicit: &Fill, implicit: &Fill) {
    let show = |t: Option<f64>| t.map_or("not filled".to_string(), |t| format!("{t:.4} s"));
    let _ = writeln!(
        md,
        "\nFill time: explicit {}, implicit {}.",
        show(explicit.fill_time),
        show(implicit.fill_time)
    );
    let error = match (explicit.fill_time, implicit.fill_time) {
        (Some(e), Some(i)) => i / e - 1.0,
        _ => f64::NAN,
    };
    checks.push((
        format!(
            "thin plate, paper's melt: the implicit step's fill time within 2 % of the explicit step's (explicit {}, implicit {}, {:+.2} %)",
            show(explicit.fill_time),
            show(implicit.fill_time),
            100.0 * error
        ),
        error.abs() <= 0.02,
    ));
}
