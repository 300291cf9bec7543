//! The steps the implicit suite's cases share.
//!
//! Running a pipe case against its reference or a fill, reading fill rows, and writing the
//! pipe runs' table and JSON.

use super::R;
use sprue::io::Summary;
use sprue::reference::{bin_errors, radial_bins, RadialBin};
use sprue::run::{run as run_scene, Progress, RunOptions};
use sprue::{Scene, Simulation, SolverError};
use std::fmt::Write;
use std::path::Path;

/// Bound checks: (description, passed).
pub(super) type Checks = Vec<(String, bool)>;

/// One frame's error against the reference, and its bins for the profile plot.
pub(super) struct Frame {
    pub(super) t: f64,
    pub(super) linf: f64,
    pub(super) l2: f64,
    pub(super) bins: Vec<RadialBin>,
}

/// One pipe run: its size, time steps, solves and the error at every frame.
pub(super) struct CaseRun {
    pub(super) label: String,
    pub(super) res: u32,
    pub(super) fluid: usize,
    pub(super) steps: u64,
    /// The first time step and its limit.
    pub(super) dt: (f64, String),
    pub(super) wall_s: f64,
    pub(super) frames: Vec<Frame>,
    /// Mean and most iterations of the viscous and pressure solves per step (implicit runs).
    pub(super) solves: Option<(f64, u32, f64, u32)>,
}

impl CaseRun {
    pub(super) fn max_linf(&self) -> f64 {
        self.frames.iter().map(|f| f.linf).fold(0.0, f64::max)
    }
}

/// Runs `file` at R/dx = `res` with the `overrides`, comparing every frame with `reference`.
pub(super) fn run_case(
    file: &str,
    label: &str,
    res: u32,
    overrides: &[String],
    scale: f64,
    reference: &dyn Fn(f64, f64) -> f64,
) -> anyhow::Result<CaseRun> {
    let dx = R / res as f64;
    let mut ov = vec![format!("dx={dx:e}")];
    ov.extend_from_slice(overrides);
    let scene = Scene::load(Path::new(file), &ov)?;
    let opts = RunOptions {
        out_dir: None,
        progress: Progress::Quiet,
        ..Default::default()
    };
    let mut frames = Vec::new();
    let mut dt = None;
    let summary = run_scene(scene, &opts, |sim| {
        let t = sim.time() as f64;
        if t == 0.0 {
            let (d, limit) = sim.next_dt();
            dt = Some((d as f64, limit.to_string()));
            return;
        }
        let f = sim.fluid();
        let bins = radial_bins(&f.pos, &f.vel, dx, |r| reference(r, t));
        let (linf, l2) = bin_errors(&bins, scale);
        frames.push(Frame { t, linf, l2, bins });
    })?;
    let run = CaseRun {
        label: label.to_string(),
        res,
        fluid: summary.particles.fluid,
        steps: summary.steps,
        dt: dt.unwrap_or((f64::NAN, String::new())),
        wall_s: summary.wall_time_s,
        frames,
        solves: summary.implicit.as_ref().map(|i| {
            (
                i.viscous_iterations_mean,
                i.viscous_iterations_max,
                i.pressure_iterations_mean,
                i.pressure_iterations_max,
            )
        }),
    };
    print_run(file, &run);
    Ok(run)
}

/// The metric lines of a pipe run: every frame's error, then its steps, time and solves.
fn print_run(file: &str, run: &CaseRun) {
    let (label, res) = (&run.label, run.res);
    for f in &run.frames {
        println!(
            "metric implicit file={file} case={label:?} r_over_dx={res} t={:.3e} linf={:.5} l2={:.5}",
            f.t, f.linf, f.l2
        );
    }
    println!(
        "metric implicit file={file} case={label:?} r_over_dx={res} steps={} wall_s={:.2} solves={:?}",
        run.steps, run.wall_s, run.solves
    );
}

/// The implicit step's scene overrides with the given wall velocity.
pub(super) fn implicit(no_slip: &str) -> Vec<String> {
    vec![
        "solver=\"implicit\"".into(),
        format!("walls.no_slip=\"{no_slip}\""),
    ]
}

/// Runs `scene` quietly with its output in `dir`, where its `fill.csv` is then read.
pub(super) fn run_fill(
    scene: Scene,
    dir: &Path,
    on_frame: impl FnMut(&Simulation),
) -> Result<Summary, SolverError> {
    let opts = RunOptions {
        out_dir: Some(dir.to_path_buf()),
        progress: Progress::Quiet,
        ..Default::default()
    };
    run_scene(scene, &opts, on_frame)
}

/// One row of a run's `fill.csv`.
pub(super) struct FillRow {
    pub(super) t: f64,
    /// The fill-time map's fraction of the cavity filled.
    pub(super) fraction: f64,
    /// The melt injected so far, kg.
    pub(super) injected_kg: f64,
    pub(super) p_gate: f64,
}

/// Every row of the `fill.csv` in `dir`.
pub(super) fn fill_rows(dir: &Path) -> anyhow::Result<Vec<FillRow>> {
    let csv = std::fs::read_to_string(dir.join("fill.csv"))?;
    Ok(csv
        .lines()
        .skip(1)
        .filter_map(|l| {
            let c: Vec<f64> = l.split(',').filter_map(|v| v.parse().ok()).collect();
            Some(FillRow {
                t: *c.first()?,
                fraction: *c.get(1)?,
                injected_kg: *c.get(2)?,
                p_gate: *c.get(4)?,
            })
        })
        .collect())
}

/// The pipe runs' table: each frame's error, the first time step beside the explicit step's
/// viscous limit at `nu`, and the solves.
pub(super) fn table(md: &mut String, runs: &[CaseRun], nu: f64) {
    let Some(first) = runs.first() else { return };
    let times: Vec<String> = first
        .frames
        .iter()
        .map(|f| format!("t = {:.1e} s", f.t))
        .collect();
    let _ = writeln!(
        md,
        "| run | R/dx | fluid | {} | max L_inf | first dt (limit) | explicit dt | steps | viscous it. mean / max | pressure it. mean / max | wall s |",
        times.join(" | ")
    );
    let _ = writeln!(md, "|{}", "---|".repeat(11 + times.len()));
    for r in runs {
        table_row(md, r, nu);
    }
    let _ = writeln!(
        md,
        "\nCells: L_inf (L2) in % of u_max. Explicit dt: the explicit step's viscous limit \
         0.125 h^2 / nu at that resolution."
    );
}

/// One run's row of [`table`].
fn table_row(md: &mut String, r: &CaseRun, nu: f64) {
    let h = R / r.res as f64;
    let cells: Vec<String> = r
        .frames
        .iter()
        .map(|f| format!("{:.2} ({:.2})", 100.0 * f.linf, 100.0 * f.l2))
        .collect();
    let solves = match r.solves {
        Some((vm, vx, pm, px)) => (format!("{vm:.1} / {vx}"), format!("{pm:.1} / {px}")),
        None => ("-".into(), "-".into()),
    };
    let _ = writeln!(
        md,
        "| {} | {} | {} | {} | {:.2} % | {:.3e} s ({}) | {:.2e} s | {} | {} | {} | {:.1} |",
        r.label,
        r.res,
        r.fluid,
        cells.join(" | "),
        100.0 * r.max_linf(),
        r.dt.0,
        r.dt.1,
        0.125 * h * h / nu,
        r.steps,
        solves.0,
        solves.1,
        r.wall_s
    );
}

/// The pipe runs for the results JSON.
pub(super) fn json_runs(runs: &[CaseRun]) -> serde_json::Value {
    runs.iter()
        .map(|r| {
            serde_json::json!({
                "run": r.label,
                "r_over_dx": r.res,
                "fluid": r.fluid,
                "steps": r.steps,
                "first_dt_s": r.dt.0,
                "first_dt_limit": r.dt.1,
                "wall_time_s": r.wall_s,
                "solves": r.solves.map(|(vm, vx, pm, px)| serde_json::json!({
                    "viscous_iterations_mean": vm, "viscous_iterations_max": vx,
                    "pressure_iterations_mean": pm, "pressure_iterations_max": px})),
                "frames": r.frames.iter().map(|f| serde_json::json!({"t": f.t, "linf": f.linf, "l2": f.l2})).collect::<Vec<_>>(),
            })
        })
        .collect()
}
