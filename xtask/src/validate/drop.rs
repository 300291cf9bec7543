//! docs/cases.md, case 3: the impacting drop, Newtonian and Cross, at D/dx = 20 and 40 (80 with
//! `--full`).
//!
//! Measured at every frame: the spreading diameter W (the extent of the contact patch, the
//! particles within 1.5 dx of the plate, plus dx) along x and along y, and the drop height H
//! (highest particle plus dx/2), over D, against tU/D. Bounds: the Cross drop spreads wider
//! than the Newtonian one at tU/D = 2; W along x and y within 3 %; no particle below the
//! plate. The change of W/D from one resolution to the next is reported (convergence).

#![allow(clippy::unnecessary_cast)] // Real -> f64 casts matter with the f32 feature.

use super::{Outcome, SideViews};
use crate::plot::{side_views, xy, Series};
use crate::report;
use sprue::io::Summary;
use sprue::run::{run, Progress, RunOptions};
use sprue::{Scene, Simulation};
use std::fmt::Write;
use std::path::{Path, PathBuf};

const OUT: &str = "target/validation/drop";
const D: f64 = 0.02;
const U: f64 = 1.0;

/// One frame's measures: tU/D, W_x/D, W_y/D, H/D, lowest z (m).
type Sample = (f64, f64, f64, f64, f64);

fn measure(sim: &Simulation, dx: f64) -> Sample {
    let f = sim.fluid();
    let mut lo = [f64::MAX; 2];
    let mut hi = [f64::MIN; 2];
    let (mut top, mut bottom) = (f64::MIN, f64::MAX);
    for p in &f.pos {
        let (x, y, z) = (p.x as f64, p.y as f64, p.z as f64);
        top = top.max(z);
        bottom = bottom.min(z);
        if z < 1.5 * dx {
            lo = [lo[0].min(x), lo[1].min(y)];
            hi = [hi[0].max(x), hi[1].max(y)];
        }
    }
    let w = |a: usize| {
        if hi[a] >= lo[a] {
            hi[a] - lo[a] + dx
        } else {
            0.0
        }
    };
    (
        sim.time() as f64 * U / D,
        w(0) / D,
        w(1) / D,
        (top + 0.5 * dx) / D,
        bottom,
    )
}

/// The two drops, each scene with its fluid's name.
const VARIANTS: [(&str, &str); 2] = [
    ("Newtonian", "molds/drop.json"),
    ("Cross", "molds/drop_cross.json"),
];

/// One run's curve: fluid, D/dx and every frame's measures.
type Curve = (String, u32, Vec<Sample>);

/// What the suite gathers over its runs.
#[derive(Default)]
struct Tally {
    md: String,
    checks: Vec<(String, bool)>,
    results: Vec<serde_json::Value>,
    /// The curves of the runs that finished, in run order.
    curves: Vec<Curve>,
    /// The side-view pictures, in run order.
    side_pictures: Vec<String>,
}

/// The drops at each resolution, both fluids in turn: the report, its plots and its bounds.
pub fn run_suite(full: bool, res: Option<&[u32]>) -> anyhow::Result<Outcome> {
    let mut t = Tally {
        md: String::from("# Impacting drop (docs/cases.md, case 3)\n\n"),
        ..Default::default()
    };
    let _ = writeln!(t.md, "Provenance: `{}`\n", report::provenance());
    let resolutions: &[u32] = match res {
        Some(r) => r,
        None if full => &[20, 40, 80],
        None => &[20, 40],
    };
    let _ = writeln!(
        t.md,
        "| fluid | D/dx | particles | steps | wall time (s) | ns/particle/step | W_x/D at tU/D = 2 | W_y/D | H/D | lowest z (m) |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for &res in resolutions {
        for (label, file) in VARIANTS {
            t.run_drop(label, file, res)?;
        }
        t.check_cross_wider(res);
    }
    convergence(&mut t.md, &t.curves);
    plots(&t.curves)?;
    let _ = writeln!(
        t.md,
        "\n![spreading](spreading.svg)\n\n![height](height.svg)\n\nFrames (ParaView): `{OUT}/<fluid>_<D/dx>/particles.pvd`.\n\n## Side views (tU/D = 0, 0.5, 1, 1.5, 2)\n"
    );
    for name in &t.side_pictures {
        let _ = writeln!(t.md, "![{name}]({name})\n");
    }
    Outcome::finish("drop", OUT, t.md, t.checks, t.results)
}

impl Tally {
    /// Runs the drop of `file` at D/dx = `res`, measuring every frame and drawing its side
    /// views. An unstable run is a failed bound, not the end of the suite.
    fn run_drop(&mut self, label: &str, file: &str, res: u32) -> anyhow::Result<()> {
        let dx = D / res as f64;
        let scene = Scene::load(Path::new(file), &[format!("dx={dx:e}")])?;
        let out = PathBuf::from(OUT).join(format!("{}_{res}", label.to_lowercase()));
        let mut samples = Vec::new();
        let opts = RunOptions {
            out_dir: Some(out.clone()),
            progress: Progress::Auto,
            ..Default::default()
        };
        let mut views = SideViews::at(&[0.0, 0.01, 0.02, 0.03, 0.04]);
        let result = run(scene, &opts, |sim| {
            samples.push(measure(sim, dx));
            views.offer(sim);
        });
        let name = format!("side_{}_{res}.svg", label.to_lowercase());
        side_views(
            &PathBuf::from(OUT).join(&name),
            &format!("{label} drop, D/dx = {res}: side view along y"),
            &views.frames,
            (-0.03, 0.03),
            (0.0, 0.025),
            dx,
            1.2,
        )?;
        self.side_pictures.push(name);
        match result {
            Ok(summary) => self.record(label, res, &summary, samples),
            Err(e) => {
                let _ = writeln!(self.md, "| {label} | {res} | unstable: {e} |||||||");
                println!("metric drop fluid={label} res={res} unstable");
                self.checks.push((
                    format!("{label} at D/dx = {res} runs to tU/D = 2: {e}"),
                    false,
                ));
            }
        }
        Ok(())
    }

    /// A finished run: its table row, bound checks, metric line, results and curve.
    fn record(&mut self, label: &str, res: u32, summary: &Summary, samples: Vec<Sample>) {
        let last = *samples.last().expect("frames");
        let lowest = samples.iter().map(|s| s.4).fold(f64::MAX, f64::min);
        let _ = writeln!(
            self.md,
            "| {label} | {res} | {} | {} | {:.0} | {:.0} | {:.3} | {:.3} | {:.3} | {:.2e} |",
            summary.particles.fluid,
            summary.steps,
            summary.wall_time_s,
            summary.ns_per_particle_step,
            last.1,
            last.2,
            last.3,
            lowest
        );
        self.checks.push((
            format!(
                "{label} at D/dx = {res}: W along x and y within 3 % at tU/D = 2 ({:.3} and {:.3})",
                last.1, last.2
            ),
            (last.1 - last.2).abs() <= 0.03 * last.1.max(last.2),
        ));
        self.checks.push((
            format!(
                "{label} at D/dx = {res}: no particle below the plate (lowest z {lowest:.2e} m)"
            ),
            lowest > 0.0,
        ));
        println!("metric drop fluid={label} res={res} W_x={:.4} W_y={:.4} H={:.4} lowest={lowest:.3e} wall_s={:.1}", last.1, last.2, last.3, summary.wall_time_s);
        self.results.push(serde_json::json!({
            "fluid": label, "d_over_dx": res, "particles": summary.particles.fluid,
            "steps": summary.steps, "wall_time_s": summary.wall_time_s,
            "ns_per_particle_step": summary.ns_per_particle_step,
            "samples": samples.iter().map(|s| [s.0, s.1, s.2, s.3]).collect::<Vec<_>>(),
        }));
        self.curves.push((label.to_string(), res, samples));
    }

    /// At D/dx = `res`: the Cross drop spreads wider than the Newtonian one.
    fn check_cross_wider(&mut self, res: u32) {
        let w = |l: &str| {
            self.curves
                .iter()
                .find(|c| c.0 == l && c.1 == res)
                .and_then(|c| c.2.last())
                .map_or(0.0, |s| s.1)
        };
        self.checks.push((
            format!(
                "D/dx = {res}: the Cross drop spreads wider than the Newtonian one at tU/D = 2 (W_x/D {:.3} against {:.3})",
                w("Cross"),
                w("Newtonian")
            ),
            w("Cross") > w("Newtonian"),
        ));
    }
}

/// Convergence: the largest change of W_x/D and H/D over the common frames between one
/// resolution and the next, for each fluid.
fn convergence(md: &mut String, curves: &[Curve]) {
    let _ = writeln!(md, "\n## Convergence\n");
    for (label, _) in VARIANTS {
        let mine: Vec<&Curve> = curves.iter().filter(|c| c.0 == label).collect();
        for pair in mine.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            let dw =
                a.2.iter()
                    .zip(&b.2)
                    .map(|(p, q)| (p.1 - q.1).abs())
                    .fold(0.0, f64::max);
            let dh =
                a.2.iter()
                    .zip(&b.2)
                    .map(|(p, q)| (p.3 - q.3).abs())
                    .fold(0.0, f64::max);
            let _ = writeln!(
                md,
                "- {label}: D/dx {} -> {}: largest change of W_x/D {dw:.3}, of H/D {dh:.3} (over {} frames)",
                a.1,
                b.1,
                a.2.len().min(b.2.len())
            );
        }
    }
}

/// The spreading diameter and the height of every run against tU/D.
fn plots(curves: &[Curve]) -> anyhow::Result<()> {
    let mut w_series = Vec::new();
    let mut h_series = Vec::new();
    for (i, (label, res, s)) in curves.iter().enumerate() {
        w_series.push(Series {
            label: format!("{label} D/dx = {res}, W_x"),
            points: s.iter().map(|p| (p.0, p.1)).collect(),
            markers: false,
            colour: i,
        });
        w_series.push(Series {
            label: format!("{label} D/dx = {res}, W_y"),
            points: s.iter().map(|p| (p.0, p.2)).collect(),
            markers: true,
            colour: i,
        });
        h_series.push(Series {
            label: format!("{label} D/dx = {res}"),
            points: s.iter().map(|p| (p.0, p.3)).collect(),
            markers: false,
            colour: i,
        });
    }
    xy(
        &PathBuf::from(OUT).join("spreading.svg"),
        "spreading diameter W/D (lines: along x, markers: along y)",
        ("t U / D", "W / D"),
        &w_series,
        false,
    )?;
    xy(
        &PathBuf::from(OUT).join("height.svg"),
        "drop height H/D",
        ("t U / D", "H / D"),
        &h_series,
        false,
    )
}
