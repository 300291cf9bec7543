//! docs/cases.md, case 7: the dam break with a pillar, DualSPHysics' 01_DamBreak, at dx = 0.017 m
//! (and 0.0085 m, the peer's spacing, 129,955 water particles, with `--full`); and case 10,
//! Martin & Moyce's collapsing column against their measured surge front, at 12 and 24
//! particles across the column.
//!
//! Reported: the water front along the floor (the largest x of the water within 2 dx of the
//! floor) against time until it reaches the pillar at x = 0.9 m, and the cost: wall time to
//! t = 1.6 s, ns per particle per step, ns per neighbour interaction. No bound: this case is a
//! peer comparison (docs/performance.md, peer comparison).

#![allow(clippy::unnecessary_cast)] // Real -> f64 casts matter with the f32 feature.

use super::{Outcome, SideViews};
use crate::plot::{side_views, xy, Series};
use crate::report;
use sprue::io::Summary;
use sprue::reference::{
    martin_moyce_errors, melt_surge_front, FrontComparison, FrontError, MARTIN_MOYCE_A,
};
use sprue::run::{run, Progress, RunOptions};
use sprue::Scene;
use std::fmt::Write;
use std::path::{Path, PathBuf};

const OUT: &str = "target/validation/dambreak";

/// What a run of the suite may change: one spacing instead of the default ones, an earlier end.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// The spacing, m (default 0.017, and 0.0085 with `--full`).
    pub dx: Option<f64>,
    /// The end time, s (default the scene's 1.6 s).
    pub t_end: Option<f64>,
    /// One case only: `martin_moyce`, `kleefsman` or `pillar`.
    pub case: Option<String>,
}

/// A front at every frame: (t, x), s and m.
type Front = Vec<(f64, f64)>;

/// The suite's report, bound checks and results as the cases add to them.
#[derive(Default)]
struct Tally {
    md: String,
    checks: Vec<(String, bool)>,
    results: Vec<serde_json::Value>,
}

/// Martin & Moyce's column, MARIN's dam break and the dam break with a pillar, or with
/// `opt.case` one of them alone.
pub fn run_suite(full: bool, opt: Options) -> anyhow::Result<Outcome> {
    let mut t = Tally {
        md: String::from("# Dam breaks (docs/cases.md, cases 7 and 10)\n\n"),
        ..Default::default()
    };
    if opt.case.as_deref().is_none_or(|c| c == "martin_moyce") {
        martin_moyce(&mut t)?;
    }
    if opt.case.as_deref().is_none_or(|c| c == "kleefsman") {
        kleefsman(&mut t, full)?;
    }
    if opt.case.as_deref().is_none_or(|c| c == "pillar") {
        pillar(&mut t, full, &opt)?;
    }
    Outcome::finish("dambreak", OUT, t.md, t.checks, t.results)
}

/// The dam break with a pillar at each spacing: the front along the floor until the pillar,
/// the cost, and the side views.
fn pillar(t: &mut Tally, full: bool, opt: &Options) -> anyhow::Result<()> {
    let _ = writeln!(t.md, "\n## Dam break with a pillar (case 7)\n");
    let _ = writeln!(t.md, "Provenance: `{}`\n", report::provenance());
    let dxs: Vec<f64> = match opt.dx {
        Some(dx) => vec![dx],
        None if full => vec![0.017, 0.0085],
        None => vec![0.017],
    };
    let t_end = opt.t_end.unwrap_or(1.6);
    let _ = writeln!(t.md, "Run to t = {t_end} s.\n");
    let _ = writeln!(
        t.md,
        "| dx (m) | fluid particles | boundary particles | steps | wall time (s) | ns/particle/step | neighbours | ns per neighbour | front reaches the pillar at (s) |\n|---|---|---|---|---|---|---|---|---|"
    );
    let mut series = Vec::new();
    for (i, &dx) in dxs.iter().enumerate() {
        let (summary, front) = pillar_run(dx, t_end)?;
        series.push(t.pillar_row(i, dx, t_end, &summary, front));
    }
    xy(
        &PathBuf::from(OUT).join("front.svg"),
        "water front along the floor until the pillar (x = 0.9 m)",
        ("t (s)", "front x (m)"),
        &series,
        false,
    )?;
    let _ = writeln!(
        t.md,
        "\n![front](front.svg)\n\nns per particle per step counts the particles that took part (fluid, and boundary particles with fluid in their support), the whole step (neighbour search, every pass, integration); ns per neighbour is that over the mean neighbours. Frames (ParaView): `{OUT}/dx_*/particles.pvd`.\n\nSide views (t = 0, 0.2, 0.4, 0.6, 1.0, 1.6 s): ![dx = 0.017](side_dx_170.svg) ![dx = 0.0085](side_dx_85.svg)"
    );
    Ok(())
}

/// Runs the dam break with a pillar at `dx` to `t_end`, drawing its side views; returns the
/// summary and the front along the floor at every frame, (t, x).
fn pillar_run(dx: f64, t_end: f64) -> anyhow::Result<(Summary, Front)> {
    let scene = Scene::load(
        Path::new("molds/dam_break.json"),
        &[
            format!("dx={dx:e}"),
            format!("t_end={t_end}"),
            "output.interval=0.02".into(),
        ],
    )?;
    let out = PathBuf::from(OUT).join(format!("dx_{}", (dx * 1e4).round() as u32));
    let mut front: Front = Vec::new();
    let opts = RunOptions {
        out_dir: Some(out),
        progress: Progress::Auto,
        ..Default::default()
    };
    let times: Vec<f64> = [0.0, 0.2, 0.4, 0.6, 1.0, 1.6]
        .into_iter()
        .filter(|&t| t <= t_end + 1e-9)
        .collect();
    let mut views = SideViews::at(&times);
    let summary = run(scene, &opts, |sim| {
        views.offer(sim);
        let x = sim
            .fluid()
            .pos
            .iter()
            .filter(|p| (p.z as f64) < 2.0 * dx)
            .map(|p| p.x as f64)
            .fold(0.0, f64::max);
        front.push((sim.time() as f64, x));
    })?;
    let name = format!("side_dx_{}.svg", (dx * 1e4).round() as u32);
    side_views(
        &PathBuf::from(OUT).join(name),
        &format!("dam break, dx = {dx} m: side view along y"),
        &views.frames,
        (0.0, 1.61),
        (0.0, 0.45),
        dx,
        4.0,
    )?;
    Ok((summary, front))
}

impl Tally {
    /// A pillar run's table row, metric line, check and results; returns its front until the
    /// pillar, for the plot.
    fn pillar_row(
        &mut self,
        i: usize,
        dx: f64,
        t_end: f64,
        summary: &Summary,
        front: Front,
    ) -> Series {
        let reach = front.iter().find(|f| f.1 >= 0.9 - 0.5 * dx).map(|f| f.0);
        let per_pair = summary.ns_per_particle_step / summary.mean_neighbours.max(1.0);
        let _ = writeln!(
            self.md,
            "| {dx} | {} | {} | {} | {:.0} | {:.0} | {:.1} | {per_pair:.1} | {} |",
            summary.particles.fluid,
            summary.particles.wall + summary.particles.dummy,
            summary.steps,
            summary.wall_time_s,
            summary.ns_per_particle_step,
            summary.mean_neighbours,
            reach.map_or("never".into(), |t| format!("{t:.2}"))
        );
        println!(
            "metric dambreak dx={dx} wall_s={:.1} ns_per_particle_step={:.0} reach={reach:?}",
            summary.wall_time_s, summary.ns_per_particle_step
        );
        self.checks.push((
            format!("dx = {dx}: the run reaches t = {t_end} s and the front reaches the pillar"),
            summary.t_reached >= t_end - 1e-9 && reach.is_some(),
        ));
        let series = Series {
            label: format!("dx = {dx} m"),
            points: front
                .iter()
                .copied()
                .take_while(|f| f.1 < 0.9 + dx)
                .collect(),
            markers: true,
            colour: i,
        };
        self.results.push(serde_json::json!({"dx": dx, "front": front, "wall_time_s": summary.wall_time_s, "steps": summary.steps, "ns_per_particle_step": summary.ns_per_particle_step, "mean_neighbours": summary.mean_neighbours, "fluid": summary.particles.fluid}));
        series
    }
}

/// A Martin & Moyce run's figures for the cost table: across, fluid particles, steps, wall
/// time (s), clock shift (T) and the mean and largest error, shifted and unshifted.
type MartinMoyceCost = (u32, usize, u64, f64, f64, [f64; 4]);

/// Martin & Moyce's column (`molds/martin_moyce.json`) at 12 particles across the column in
/// its 0.2 m channel, and at 24 in a 0.1 m channel (the width does not change the front of a
/// flow that is uniform across it, and halves the cost): the front against theirs, bounded at
/// every measured time at 12 across and on average at 24.
fn martin_moyce(t: &mut Tally) -> anyhow::Result<()> {
    let _ = writeln!(
        t.md,
        "## Martin & Moyce's collapsing column (case 10)\n\nThe surge front (the largest x of the \
         water with at least five particles within one spacing behind it) against the measured \
         one (Martin & Moyce 1952, n^2 = 2, a = 57.15 mm), Z = x / a at T = t sqrt(2 g / a).\n"
    );
    let mut series = vec![Series {
        label: "Martin & Moyce 1952".into(),
        points: sprue::reference::MARTIN_MOYCE_FRONT.to_vec(),
        markers: true,
        colour: 7,
    }];
    let mut table: Vec<Vec<FrontError>> = Vec::new();
    let mut costs = Vec::new();
    for (i, across) in [12u32, 24].into_iter().enumerate() {
        let (summary, fronts, g) = martin_moyce_run(across)?;
        let c = martin_moyce_errors(&fronts, MARTIN_MOYCE_A, g);
        let scale = (2.0 * g / MARTIN_MOYCE_A).sqrt();
        series.push(Series {
            label: format!("sprue, {across} across"),
            points: fronts
                .iter()
                .map(|&(t, x)| (t * scale, x / MARTIN_MOYCE_A))
                .collect(),
            markers: false,
            colour: i,
        });
        costs.push(t.martin_moyce_record(across, &summary, fronts, &c));
        table.push(c.errors);
    }
    martin_moyce_tables(&mut t.md, &table, costs);
    xy(
        &PathBuf::from(OUT).join("martin_moyce.svg"),
        "Martin & Moyce, n^2 = 2: surge front",
        ("T = t sqrt(2g/a)", "Z = x/a"),
        &series,
        false,
    )?;
    let _ = writeln!(t.md, "\n![front](martin_moyce.svg)\n");
    Ok(())
}

/// Runs Martin & Moyce's column at `across` particles across it; returns the summary, the
/// surge front at every frame, (t, x), and gravity.
fn martin_moyce_run(across: u32) -> anyhow::Result<(Summary, Front, f64)> {
    let dx = MARTIN_MOYCE_A / across as f64;
    let mut overrides = vec![format!("dx={dx:e}"), "output.interval=0.01".into()];
    if across > 12 {
        overrides.extend(["geometry.max.1=0.1".into(), "initial.box.max.1=0.1".into()]);
    }
    let scene = Scene::load(Path::new("molds/martin_moyce.json"), &overrides)?;
    let g = -scene.process.body_force.z as f64;
    let out = PathBuf::from(OUT).join(format!("martin_moyce_{across}"));
    let opts = RunOptions {
        out_dir: Some(out),
        progress: Progress::Auto,
        ..Default::default()
    };
    let mut fronts = Vec::new();
    let summary = run(scene, &opts, |sim| {
        fronts.push((sim.time() as f64, melt_surge_front(sim, dx)))
    })?;
    Ok((summary, fronts, g))
}

impl Tally {
    /// A Martin & Moyce run's metric line, bound and results; returns its cost row.
    fn martin_moyce_record(
        &mut self,
        across: u32,
        summary: &Summary,
        fronts: Front,
        c: &FrontComparison,
    ) -> MartinMoyceCost {
        let shift = c.shift.unwrap_or(f64::NAN);
        let (mean, worst) = c.mean_and_largest(true);
        let (mean_raw, worst_raw) = c.mean_and_largest(false);
        println!(
            "metric martin_moyce across={across} shift={shift:.3} mean={mean:.4} max={worst:.4} \
             mean_unshifted={mean_raw:.4} max_unshifted={worst_raw:.4}"
        );
        if across == 12 {
            self.checks.push((
                format!("Martin & Moyce, 12 across: the front within 10 % of the measured one at every one of its 15 times, on the table's clock (largest {:.1} %)", 100.0 * worst),
                c.errors.len() == 15 && worst <= 0.10,
            ));
        } else {
            self.checks.push((
                format!("Martin & Moyce, 24 across: the front within 5 % of the measured one on average, on the table's clock (mean {:.1} %, largest {:.1} %)", 100.0 * mean, 100.0 * worst),
                c.errors.len() == 15 && mean <= 0.05,
            ));
        }
        self.results.push(serde_json::json!({"case": "martin_moyce", "across": across, "fluid": summary.particles.fluid, "steps": summary.steps, "wall_time_s": summary.wall_time_s, "clock_shift": shift, "mean_error": mean, "max_error": worst, "mean_error_unshifted": mean_raw, "max_error_unshifted": worst_raw, "fronts": fronts}));
        (
            across,
            summary.particles.fluid,
            summary.steps,
            summary.wall_time_s,
            shift,
            [mean, worst, mean_raw, worst_raw],
        )
    }
}

/// The front at each measured time at 12 and 24 across (`table`), then the cost and error
/// of each run.
fn martin_moyce_tables(md: &mut String, table: &[Vec<FrontError>], costs: Vec<MartinMoyceCost>) {
    let _ = writeln!(
        md,
        "Their table sets T = 1.19 where the front passes Z = 1.44 in every run (\"T normalized at \
         this value of Z\": the instant of release was not measured); the model's clock is shifted \
         the same way (the shift is what an instant release leads by). Errors on that clock, the \
         unshifted ones in brackets.\n\n| T | measured Z | 12 across | error | 24 across | error |\n|---|---|---|---|---|---|"
    );
    for (k, e) in table[0].iter().enumerate() {
        let cell = |f: Option<&FrontError>| {
            f.map_or(("-".into(), "-".into()), |f| {
                (
                    format!("{:.3}", f.aligned),
                    format!(
                        "{:+.1} % ({:+.1} %)",
                        100.0 * f.aligned_error,
                        100.0 * f.error
                    ),
                )
            })
        };
        let (a, ae) = cell(Some(e));
        let (b, be) = cell(table[1].get(k));
        let _ = writeln!(
            md,
            "| {:.3} | {:.3} | {a} | {ae} | {b} | {be} |",
            e.t, e.measured
        );
    }
    let _ = writeln!(md, "\n| across | fluid particles | steps | wall time (s) | clock shift (T) | mean error | largest error | unshifted mean | unshifted largest |\n|---|---|---|---|---|---|---|---|---|");
    for (across, n, steps, wall, shift, [m, w, mr, wr]) in costs {
        let p = |x: f64| format!("{:.1} %", 100.0 * x);
        let _ = writeln!(
            md,
            "| {across} | {n} | {steps} | {wall:.0} | {shift:.3} | {} | {} | {} | {} |",
            p(m),
            p(w),
            p(mr),
            p(wr)
        );
    }
}

/// The bound on each gauge's RMS height difference over 0-2.5 s, m: 1.25 times the measured
/// 0.073, 0.036, 0.043 and 0.009 m at dx = 0.04 m (H1, behind the box, wets at 0.59 s where
/// the experiment's wets at 0.94 s: at 4 particles the box is no barrier to the splash).
const KLEEFSMAN_RMS: [f64; 4] = [0.092, 0.045, 0.054, 0.012];

/// MARIN's measured water heights (Kleefsman et al. 2005, SPHERIC test 2): `(t, [H1, H2, H3,
/// H4])`, s and m, from `xtask/data/kleefsman_2005_heights.csv` (its header gives the source).
fn kleefsman_data() -> anyhow::Result<Vec<(f64, [f64; 4])>> {
    let text = std::fs::read_to_string("xtask/data/kleefsman_2005_heights.csv")?;
    let mut rows = Vec::new();
    for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let v: Vec<f64> = line.split(',').map(str::parse).collect::<Result<_, _>>()?;
        // The file's columns are t, H3, H2, H1, H4.
        rows.push((v[0], [v[3], v[2], v[1], v[4]]));
    }
    Ok(rows)
}

/// MARIN's dam break with a box (`molds/kleefsman.json`, dx = 0.04 m, to 2.5 s; 6 s with
/// `--full`): the water heights at the four gauges against the measured ones, their RMS
/// difference bounded.
fn kleefsman(t: &mut Tally, full: bool) -> anyhow::Result<()> {
    let t_end = if full { 6.0 } else { 2.5 };
    let data = kleefsman_data()?;
    let scene = Scene::load(
        Path::new("molds/kleefsman.json"),
        &[format!("t_end={t_end}")],
    )?;
    let z0: Vec<f64> = scene.output.gauges.iter().map(|g| g.position[2]).collect();
    let out = PathBuf::from(OUT).join("kleefsman");
    let opts = RunOptions {
        out_dir: Some(out.clone()),
        progress: Progress::Auto,
        ..Default::default()
    };
    let summary = run(scene, &opts, |_| {})?;
    let (cols, rows) = gauge_heights(&out.join("probes.csv"))?;
    let _ = writeln!(
        t.md,
        "\n## MARIN's dam break with a box (case 11)\n\nWater heights at the gauges H1-H4 against \
         the measured ones (Kleefsman et al. 2005; SPHERIC test 2, as distributed with Lethe's \
         examples: `xtask/data/kleefsman_2005_heights.csv`), dx = 0.04 m, to t = {t_end} s; \
         {} water particles, {} steps, {:.0} s.\n\n| gauge | x (m) | RMS difference (m) | of the largest measured height | largest measured (m) | largest modelled (m) |\n|---|---|---|---|---|---|",
        summary.particles.fluid, summary.steps, summary.wall_time_s
    );
    let mut series = Vec::new();
    for (g, &c) in cols.iter().enumerate() {
        // A gauge reads the height above its point, which sits z0 above the floor; dry is 0.
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .map(|r| (r[0], if r[c] > 0.0 { r[c] + z0[g] } else { 0.0 }))
            .collect();
        series.extend(t.kleefsman_gauge(g, pts, &data, t_end));
    }
    xy(
        &PathBuf::from(OUT).join("kleefsman_heights.svg"),
        "MARIN dam break: water heights at H1-H4",
        ("t (s)", "h (m)"),
        &series,
        false,
    )?;
    let _ = writeln!(t.md, "\n![heights](kleefsman_heights.svg)\n");
    Ok(())
}

/// The rows of a run's `probes.csv` and the columns of the gauges H1-H4's heights in them.
fn gauge_heights(probes: &Path) -> anyhow::Result<(Vec<usize>, Vec<Vec<f64>>)> {
    let csv = std::fs::read_to_string(probes)?;
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let cols: Vec<usize> = ["H1", "H2", "H3", "H4"]
        .iter()
        .map(|g| {
            col(&format!("{g}_height_m")).ok_or_else(|| anyhow::anyhow!("no {g} in probes.csv"))
        })
        .collect::<Result<_, _>>()?;
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    Ok((cols, rows))
}

/// The measured height at gauge `g` at time `t`, m, interpolated linearly in `data`.
fn measured_at(data: &[(f64, [f64; 4])], t: f64, g: usize) -> f64 {
    let k = data.partition_point(|r| r.0 < t).clamp(1, data.len() - 1);
    let (a, b) = (data[k - 1], data[k]);
    a.1[g] + (t - a.0) / (b.0 - a.0) * (b.1[g] - a.1[g])
}

impl Tally {
    /// Gauge `g`'s modelled heights `pts` against the measured `data` to `t_end`: its table
    /// row, metric line, bound and results; returns its modelled and measured curves.
    fn kleefsman_gauge(
        &mut self,
        g: usize,
        pts: Vec<(f64, f64)>,
        data: &[(f64, [f64; 4])],
        t_end: f64,
    ) -> [Series; 2] {
        let xs = [0.496, 0.992, 1.488, 2.638];
        let diffs: Vec<f64> = pts
            .iter()
            .map(|&(t, h)| h - measured_at(data, t, g))
            .collect();
        let rms = (diffs.iter().map(|d| d * d).sum::<f64>() / diffs.len().max(1) as f64).sqrt();
        let peak_m = data
            .iter()
            .filter(|r| r.0 <= t_end)
            .map(|r| r.1[g])
            .fold(0.0, f64::max);
        let peak_s = pts.iter().map(|p| p.1).fold(0.0, f64::max);
        let name = ["H1", "H2", "H3", "H4"][g];
        let _ = writeln!(
            self.md,
            "| {name} | {} | {rms:.4} | {:.1} % | {peak_m:.3} | {peak_s:.3} |",
            xs[g],
            100.0 * rms / peak_m
        );
        println!("metric kleefsman gauge={name} rms_m={rms:.4} peak_measured={peak_m:.3} peak_model={peak_s:.3}");
        self.checks.push((
            format!(
                "MARIN dam break, {name}: RMS height difference {rms:.3} m within {} m",
                KLEEFSMAN_RMS[g]
            ),
            rms <= KLEEFSMAN_RMS[g],
        ));
        self.results.push(serde_json::json!({"case": "kleefsman", "gauge": name, "rms_m": rms, "peak_measured_m": peak_m, "peak_model_m": peak_s}));
        [
            Series {
                label: format!("{name} sprue"),
                points: pts,
                markers: false,
                colour: g,
            },
            Series {
                label: format!("{name} measured"),
                points: data
                    .iter()
                    .filter(|r| r.0 <= t_end)
                    .step_by(4)
                    .map(|r| (r.0, r.1[g]))
                    .collect(),
                markers: true,
                colour: g,
            },
        ]
    }
}
