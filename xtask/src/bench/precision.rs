//! `cargo xtask bench precision`: work against precision on the pipe flows of docs/cases.md, cases 1
//! and 2, for each variant worth comparing: h/dx = 1.0, 1.2, 1.5; f64 against f32; the Morris
//! viscous operator (with the consistent pressure gradient, the default) against the stress
//! form (with the symmetric one, the paper's). One integrator exists (kick-drift-kick
//! leapfrog), so it is not a variant.
//!
//! Error: the largest L_inf over the frames of the binned axial velocity (validate
//! poiseuille's measure), in % of the reference's centre velocity; Newtonian start-up
//! against the Szymanski series at t = 0.05-1 s, Cross against the exact steady profile at
//! t = 10 s. Work: wall time of the whole run on one thread. The f32 runs are a child process
//! of this xtask built with `--features f32`.

#![allow(clippy::unnecessary_cast)] // Real -> f64 casts matter with the f32 feature.

use super::save_json;
use crate::plot::{xy, Series};
use crate::report;
use sprue::material::ViscosityModel;
use sprue::reference::{bin_errors, radial_bins, StartupPipeFlow, SteadyPipeFlow};
use sprue::run::{run as run_scene, Progress, RunOptions};
use sprue::Scene;
use std::fmt::Write;
use std::path::Path;
use std::process::Command;

const R: f64 = 1.0e-3;
const F: f64 = 1.0e-4;
const OUT: &str = "target/bench";

/// A variant: scene overrides, and whether it runs in f32.
struct Variant {
    key: &'static str,
    label: &'static str,
    overrides: &'static [&'static str],
    f32: bool,
}

const VARIANTS: &[Variant] = &[
    Variant {
        key: "h1.0",
        label: "h = 1.0 dx, consistent + Morris, f64 (default)",
        overrides: &[],
        f32: false,
    },
    Variant {
        key: "h1.2",
        label: "h = 1.2 dx",
        overrides: &["h_over_dx=1.2"],
        f32: false,
    },
    // A periodic pipe must be two supports long: 1.5 mm at h = 1.5 dx (its wall time is
    // divided by 1.5, the cost of a pipe being proportional to its length).
    Variant {
        key: "h1.5",
        label: "h = 1.5 dx",
        overrides: &["h_over_dx=1.5", "geometry.length=1.5e-3"],
        f32: false,
    },
    Variant {
        key: "f32",
        label: "h = 1.0 dx, f32",
        overrides: &[],
        f32: true,
    },
    Variant {
        key: "stress",
        label: "stress form + symmetric pressure (the paper's)",
        overrides: &[
            "momentum.pressure=\"symmetric\"",
            "momentum.viscosity=\"stress\"",
        ],
        f32: false,
    },
];

/// The two cases: scene file and label.
const CASES: [(&str, &str); 2] = [
    ("newtonian", "molds/poiseuille.json"),
    ("cross", "molds/poiseuille_cross.json"),
];

/// One measured run: (error in %, wall time in s, fluid particles, steps).
type Point = (f64, f64, usize, u64);

/// Runs one case at R/dx = `res` with `overrides`, in this process.
fn measure(case: &str, res: u32, overrides: &[&str]) -> anyhow::Result<Point> {
    let file = CASES.iter().find(|c| c.0 == case).expect("known case").1;
    let dx = R / res as f64;
    let mut o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    o.push(format!("dx={dx:e}"));
    if case == "cross" {
        o.push("output.times=[10.0]".into());
    }
    let scene = Scene::load(Path::new(file), &o)?;
    let newton = StartupPipeFlow::new(R, 1e-6, F);
    let cross = SteadyPipeFlow::new(
        R,
        &ViscosityModel::Cross {
            nu0: 1e-6,
            nu_inf: 1e-7,
            k: 50.0,
            m: 1.0,
        },
        F,
    );
    let opts = RunOptions {
        out_dir: None,
        progress: Progress::Quiet,
        ..Default::default()
    };
    let length = match scene.geometry.shape {
        sprue::scene::Shape::Pipe { length, .. } => length as f64,
        _ => 1e-3,
    };
    let mut worst: f64 = 0.0;
    let summary = run_scene(scene, &opts, |sim| {
        let t = sim.time() as f64;
        if t > 0.0 {
            let f = sim.fluid();
            let (bins, scale) = if case == "cross" {
                (
                    radial_bins(&f.pos, &f.vel, dx, |r| cross.velocity(r)),
                    cross.centre(),
                )
            } else {
                (
                    radial_bins(&f.pos, &f.vel, dx, |r| newton.velocity(r, t)),
                    newton.u_max(),
                )
            };
            worst = worst.max(bin_errors(&bins, scale).0);
        }
    })?;
    // Wall time per millimetre of pipe.
    let per_mm = summary.wall_time_s * 1e-3 / length;
    Ok((
        100.0 * worst,
        per_mm,
        summary.particles.fluid,
        summary.steps,
    ))
}

/// `bench precision-child CASE RES [OVERRIDE...]`: one run, printed as a JSON line (for the
/// f32 variant, run by a build with `--features f32`).
pub fn child(args: &[String]) -> anyhow::Result<()> {
    let (case, res) = match args {
        [c, r, ..] => (c.as_str(), r.parse::<u32>()?),
        _ => anyhow::bail!("usage: bench precision-child CASE RES [OVERRIDE...]"),
    };
    let o: Vec<&str> = args[2..].iter().map(String::as_str).collect();
    let p = measure(case, res, &o)?;
    println!(
        "{}",
        serde_json::json!({"error": p.0, "wall_s": p.1, "fluid": p.2, "steps": p.3, "real": sprue::math::REAL_NAME})
    );
    Ok(())
}

fn measure_f32(case: &str, res: u32, overrides: &[&str]) -> anyhow::Result<Point> {
    let out = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .args([
            "run",
            "--release",
            "-q",
            "-p",
            "xtask",
            "--features",
            "f32",
            "--",
        ])
        .args(["bench", "precision-child", case, &res.to_string()])
        .args(overrides)
        .env("RAYON_NUM_THREADS", "1")
        .output()?;
    if !out.status.success() {
        anyhow::bail!(
            "the f32 child run failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let text = String::from_utf8(out.stdout)?;
    let line = text.lines().last().unwrap_or_default();
    let v: serde_json::Value = serde_json::from_str(line)?;
    anyhow::ensure!(
        v["real"] == "f32",
        "the child run was not built with f32: {line}"
    );
    Ok((
        v["error"].as_f64().unwrap_or(f64::NAN),
        v["wall_s"].as_f64().unwrap_or(f64::NAN),
        v["fluid"].as_u64().unwrap_or(0) as usize,
        v["steps"].as_u64().unwrap_or(0),
    ))
}

/// Whether `p` is on the Pareto front of `all`: no other point is at least as fast and as
/// accurate and better in one.
fn pareto(p: &Point, all: &[Point]) -> bool {
    !all.iter()
        .any(|q| q.0 <= p.0 && q.1 <= p.1 && (q.0 < p.0 || q.1 < p.1))
}

/// A measured run of a case: its variant, R/dx and figures.
type Row = (&'static Variant, u32, Point);

/// Both cases, every variant at each resolution: the report, its plots and the JSON.
pub fn run(full: bool) -> anyhow::Result<()> {
    // R/dx = 16 and finer cost minutes per run and sit on the error floor of the lattice's
    // circle (about 1 %, see docs/validation.md); the Cross case runs 10 s of simulated time.
    let res: &[u32] = if full { &[8, 12, 16, 24, 32] } else { &[8, 12] };
    let mut md = String::from("# Work against precision (pipe flow)\n\n");
    let _ = writeln!(md, "Provenance: `{}`\n", report::provenance());
    let _ = writeln!(
        md,
        "Error: largest L_inf of the binned axial velocity over the frames, % of the centre \
         velocity (Newtonian start-up: 5 frames to t = 1 s against the Szymanski series; Cross: \
         the steady profile at t = 10 s; R/dx = 8 and 12, the Cross case at 8, unless `--full`). Work: wall time of the run on one thread (so that a run beside other work still measures its own cost), per millimetre of pipe. Bold: on the \
         Pareto front of its case (no variant both faster and more accurate).\n"
    );
    let mut json = Vec::new();
    for (case, _) in CASES {
        let rows = measure_case(case, res, full)?;
        write_case(&mut md, &mut json, case, &rows);
        let name = plot_case(case, res, &rows)?;
        let _ = writeln!(md, "![{case}]({name})\n");
    }
    report::write(&Path::new(OUT).join("precision.md"), &md)?;
    save_json("precision", serde_json::json!(json))?;
    println!("{md}");
    Ok(())
}

/// Every variant of `case` at each resolution (the Cross case at R/dx = 8 only, up to 16
/// with `full`); a run that fails is reported and left out.
fn measure_case(case: &str, res: &[u32], full: bool) -> anyhow::Result<Vec<Row>> {
    let mut rows: Vec<Row> = Vec::new();
    for v in VARIANTS {
        let cross_max = if full { 16 } else { 8 };
        for &n in res
            .iter()
            .filter(|&&n| case == "newtonian" || n <= cross_max)
        {
            let p = if v.f32 {
                measure_f32(case, n, v.overrides)
            } else {
                super::with_threads(1, || measure(case, n, v.overrides))?
            };
            let p = match p {
                Ok(p) => p,
                Err(e) => {
                    println!(
                        "bench precision: {case} {} at R/dx = {n} failed: {e}",
                        v.key
                    );
                    continue;
                }
            };
            println!(
                "metric bench precision case={case} variant={} r_over_dx={n} error_pct={:.3} wall_s={:.2}",
                v.key, p.0, p.1
            );
            rows.push((v, n, p));
        }
    }
    Ok(rows)
}

/// The case's table, its runs on the Pareto front in bold and listed, and their JSON.
fn write_case(md: &mut String, json: &mut Vec<serde_json::Value>, case: &str, rows: &[Row]) {
    let points: Vec<Point> = rows.iter().map(|r| r.2).collect();
    let _ = writeln!(
        md,
        "## {case}\n\n| variant | R/dx | fluid | steps | error (%) | wall time per mm of pipe (s) |\n|---|---|---|---|---|---|"
    );
    let mut front = Vec::new();
    for (v, n, p) in rows {
        let on = pareto(p, &points);
        if on {
            front.push(format!("{} at R/dx = {n}", v.key));
        }
        let b = if on { "**" } else { "" };
        let _ = writeln!(
            md,
            "| {b}{}{b} | {n} | {} | {} | {b}{:.3}{b} | {b}{:.2}{b} |",
            v.label, p.2, p.3, p.0, p.1
        );
        json.push(serde_json::json!({"case": case, "variant": v.key, "r_over_dx": n, "error_pct": p.0, "wall_s": p.1, "fluid": p.2, "steps": p.3, "pareto": on}));
    }
    let _ = writeln!(md, "\nPareto front: {}.\n", front.join(", "));
}

/// The case's error against wall time, a line per variant and the Pareto front; returns the
/// plot's file name.
fn plot_case(case: &str, res: &[u32], rows: &[Row]) -> anyhow::Result<String> {
    let points: Vec<Point> = rows.iter().map(|r| r.2).collect();
    let mut series: Vec<Series> = VARIANTS
        .iter()
        .enumerate()
        .map(|(i, v)| Series {
            label: v.label.to_string(),
            points: rows
                .iter()
                .filter(|r| r.0.key == v.key)
                .map(|r| (r.2 .1, r.2 .0))
                .collect(),
            markers: false,
            colour: i,
        })
        .collect();
    let mut on_front: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| pareto(&r.2, &points))
        .map(|r| (r.2 .1, r.2 .0))
        .collect();
    on_front.sort_by(|a, b| a.0.total_cmp(&b.0));
    series.push(Series {
        label: "Pareto front".into(),
        points: on_front,
        markers: true,
        colour: 7,
    });
    let name = format!("precision_{case}.svg");
    xy(
        &Path::new(OUT).join(&name),
        &format!("{case} pipe flow: error against wall time (R/dx = {res:?})"),
        (
            "wall time per mm of pipe (s)",
            "largest L_inf (% of centre velocity)",
        ),
        &series,
        true,
    )?;
    Ok(name)
}
