//! `cargo xtask stress`: sweeps that look for where the method breaks, at coarse resolution.
//!
//! Every run is the `sprue` binary in a child process (so a panic or a hang is seen as one,
//! not taken down with the harness), with the stability monitors tightened to a 5 % density
//! error (the thin plate keeps its own 25 %: its gate pressure alone compresses the melt 8 %),
//! a wall-clock limit, and its output in `target/stress/<run>/`. A run is:
//!
//! - **stable**: it reached its end time, and (scenes without an inflow or a periodic body
//!   force) its mechanical energy, kinetic plus potential in the body force, never rose by
//!   more than 5 % of the largest kinetic energy above its starting value (energy growing
//!   without a source);
//! - **unstable**: a monitor stopped it; the harness checks that it said where and when and
//!   that its last good frame is on disk;
//! - **energy grows**: completed, but failed the energy check;
//! - **refused**: the scene check refused the parameters (with its message);
//! - **PANIC** / **HANG**: a bug; the command fails.
//!
//! Sweeps: the CFL factor 0.1-1.0 (dam break), the inflow speed 0.5-10 m/s (thin plate, c =
//! 10 U, at least 10 m/s), the viscosity down to 1e-6 (Newtonian drop), artificial stress and
//! density diffusion on and off (drops), and runs ten times longer than the case's end time
//! for the drift of mass, momentum and energy.

use crate::report;
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

const OUT: &str = "target/stress";
const LIMIT: Duration = Duration::from_secs(1200);

struct Case {
    sweep: &'static str,
    name: String,
    file: &'static str,
    overrides: Vec<String>,
    energy_check: bool,
}

fn case(sweep: &'static str, name: String, file: &'static str, o: &[String], energy: bool) -> Case {
    Case {
        sweep,
        name,
        file,
        overrides: o.to_vec(),
        energy_check: energy,
    }
}

/// Every sweep's runs, in the report's order.
fn cases() -> Vec<Case> {
    let mut v = Vec::new();
    cfl_sweep(&mut v);
    inflow_sweep(&mut v);
    viscosity_sweep(&mut v);
    artificial_terms_sweep(&mut v);
    long_runs(&mut v);
    v
}

/// The dam break's overrides at the sweeps' spacing and density bound, then `extra`.
fn dam(extra: &[String]) -> Vec<String> {
    let mut o = vec![
        "dx=0.034".to_string(),
        "stability.max_density_error=0.05".into(),
    ];
    o.extend_from_slice(extra);
    o
}

/// The drops' overrides at the sweeps' spacing and density bound, then `extra`.
fn drop_overrides(extra: &[String]) -> Vec<String> {
    let mut o = vec![
        "dx=0.002".to_string(),
        "stability.max_density_error=0.05".into(),
    ];
    o.extend_from_slice(extra);
    o
}

/// The CFL factor, on the dam break.
fn cfl_sweep(v: &mut Vec<Case>) {
    for cfl in [0.1, 0.25, 0.5, 0.75, 1.0] {
        let o = dam(&[format!("time_step.cfl={cfl}"), "t_end=0.8".into()]);
        v.push(case(
            "CFL factor (dam break, dx = 0.034 m, to 0.8 s)",
            format!("cfl_{cfl}"),
            "molds/dam_break.json",
            &o,
            true,
        ));
    }
}

/// The inflow speed, on the thin plate, with the sound speed at 10 U and at least 10 m/s.
fn inflow_sweep(v: &mut Vec<Case>) {
    for u in [0.5f64, 1.0, 2.0, 5.0, 10.0] {
        let c = (10.0 * u).max(10.0);
        let t_end = 0.3 * 0.205 / u;
        let o = vec![
            format!("inflow.speed={u}"),
            format!("eos.c={c}"),
            format!("t_end={t_end:.6}"),
            "until=\"t_end\"".into(),
            format!("output.interval={:.6}", t_end / 10.0),
        ];
        v.push(case(
            "inflow speed (thin plate, dx = 0.5 mm, c = max(10 U, 10 m/s), to 30 % of V/Q)",
            format!("inflow_{u}"),
            "molds/thin_plate.json",
            &o,
            false,
        ));
    }
}

/// The viscosity, on the Newtonian drop, with and without tension at the walls.
fn viscosity_sweep(v: &mut Vec<Case>) {
    for nu in [4e-3, 4e-4, 4e-5, 4e-6, 1e-6] {
        for (tension, sweep, suffix) in [
            (true, "viscosity (Newtonian drop, D/dx = 10, to tU/D = 2)", ""),
            (
                false,
                "viscosity, wall pressure clamped at zero (Newtonian drop, D/dx = 10, walls.tension = false)",
                "_no_wall_tension",
            ),
        ] {
            let o = drop_overrides(&[
                format!("fluid.viscosity.nu={nu:e}"),
                format!("walls.tension={tension}"),
            ]);
            v.push(case(
                sweep,
                format!("drop_nu_{nu:e}{suffix}"),
                "molds/drop.json",
                &o,
                true,
            ));
        }
    }
}

/// Artificial stress and density diffusion each on and off, on both drops.
fn artificial_terms_sweep(v: &mut Vec<Case>) {
    for (file, fluid) in [
        ("molds/drop.json", "newtonian"),
        ("molds/drop_cross.json", "cross"),
    ] {
        for art in [true, false] {
            for diff in [true, false] {
                let mut extra = Vec::new();
                if !art {
                    extra.push("artificial_stress=null".to_string());
                }
                if !diff {
                    extra.push("density_diffusion=0".to_string());
                }
                let name = format!(
                    "drop_{fluid}_art_{}_diff_{}",
                    if art { "on" } else { "off" },
                    if diff { "on" } else { "off" }
                );
                v.push(case(
                    "artificial stress and density diffusion (drops, D/dx = 10)",
                    name,
                    file,
                    &drop_overrides(&extra),
                    true,
                ));
            }
        }
    }
}

/// The drop, the dam break and the pipe run ten times longer than their cases' end times.
fn long_runs(v: &mut Vec<Case>) {
    v.push(case(
        "10 x the end time",
        "long_drop".into(),
        "molds/drop.json",
        &drop_overrides(&["t_end=0.4".into(), "output.interval=0.01".into()]),
        true,
    ));
    v.push(case(
        "10 x the end time",
        "long_dam_break".into(),
        "molds/dam_break.json",
        &dam(&["t_end=16".into(), "output.interval=0.2".into()]),
        true,
    ));
    v.push(case(
        "10 x the end time",
        "long_poiseuille".into(),
        "molds/poiseuille.json",
        &[
            "t_end=10".into(),
            format!(
                "output.times=[{}]",
                (1..=20)
                    .map(|i| format!("{}", 0.5 * i as f64))
                    .collect::<Vec<_>>()
                    .join(",")
            ),
            "stability.max_density_error=0.05".into(),
        ],
        false,
    ));
}

/// One row of `series.csv` as numbers.
fn series(dir: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(dir.join("series.csv"))
        .unwrap_or_default()
        .lines()
        .skip(1)
        .map(|l| l.split(',').filter_map(|x| x.parse().ok()).collect())
        .filter(|r: &Vec<f64>| r.len() >= 11)
        .collect()
}

/// Drift figures of a run's series: (energy rise over the largest kinetic energy, relative
/// mass change, largest |momentum| change over the largest |momentum|).
fn drift(rows: &[Vec<f64>]) -> (f64, f64, f64) {
    let Some(first) = rows.first() else {
        return (0.0, 0.0, 0.0);
    };
    let e0 = first[3] + first[6];
    let ke_max = rows.iter().map(|r| r[3]).fold(1e-300, f64::max);
    let rise = rows.iter().map(|r| r[3] + r[6] - e0).fold(0.0, f64::max) / ke_max;
    // An inflow starts empty: its mass grows by design, and is not a drift.
    let m0 = first[7];
    let mass = if m0 > 0.0 {
        rows.iter()
            .map(|r| (r[7] / m0 - 1.0).abs())
            .fold(0.0, f64::max)
    } else {
        f64::NAN
    };
    let p = |r: &Vec<f64>| (r[8] * r[8] + r[9] * r[9] + r[10] * r[10]).sqrt();
    let p_max = rows.iter().map(p).fold(1e-300, f64::max);
    let last = rows.last().map(p).unwrap_or(0.0);
    // Late momentum drift: the change over the last half of the run.
    let half = &rows[rows.len() / 2..];
    let late = half.iter().map(|r| (p(r) - last).abs()).fold(0.0, f64::max) / p_max;
    (rise, mass, late)
}

struct Outcome {
    class: &'static str,
    detail: String,
    secs: f64,
    drift: (f64, f64, f64),
}

/// Runs `c` with the binary `bin` and classifies how it ended.
fn run_case(bin: &Path, c: &Case) -> anyhow::Result<Outcome> {
    let dir = PathBuf::from(OUT).join(&c.name);
    let _ = std::fs::remove_dir_all(&dir);
    let (status, secs, stderr) = run_child(bin, c, &dir)?;
    let message = stderr
        .lines()
        .find(|l| l.starts_with("error:"))
        .unwrap_or("")
        .to_string();
    let rows = series(&dir);
    let d = drift(&rows);
    let summary: Option<serde_json::Value> = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok());
    let (class, detail) = match (status, &summary) {
        (None, _) => ("HANG", format!("killed after {} s", LIMIT.as_secs())),
        (Some(s), _) if s.code() == Some(101) || s.code().is_none() => {
            ("PANIC", stderr.lines().last().unwrap_or("").to_string())
        }
        (Some(s), Some(sum)) if s.success() => completed(c, d, sum),
        (Some(_), Some(sum)) if sum["status"] == "unstable" => unstable(&dir, &message),
        (Some(_), _) => (
            "refused",
            message
                .trim_start_matches("error: ")
                .chars()
                .take(220)
                .collect(),
        ),
    };
    Ok(Outcome {
        class,
        detail,
        secs,
        drift: d,
    })
}

/// Runs `c` in a child process writing into `dir`, killed past the wall-clock limit: its exit
/// status (None when killed), its wall time in s and its standard error.
fn run_child(
    bin: &Path,
    c: &Case,
    dir: &Path,
) -> anyhow::Result<(Option<ExitStatus>, f64, String)> {
    let mut cmd = Command::new(bin);
    cmd.arg("run")
        .arg(c.file)
        .arg("--out")
        .arg(dir)
        .arg("--quiet");
    for o in &c.overrides {
        cmd.arg("--set").arg(o);
    }
    let t0 = Instant::now();
    let mut child = cmd.stdout(Stdio::null()).stderr(Stdio::piped()).spawn()?;
    let status = loop {
        if let Some(s) = child.try_wait()? {
            break Some(s);
        }
        if t0.elapsed() > LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let secs = t0.elapsed().as_secs_f64();
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut stderr);
    }
    Ok((status, secs, stderr))
}

/// A run that reached its end time: stable, or its energy grew past the bound (drift `d`,
/// summary `sum`).
fn completed(c: &Case, d: (f64, f64, f64), sum: &serde_json::Value) -> (&'static str, String) {
    if c.energy_check && d.0 > 0.05 {
        (
            "energy grows",
            format!(
                "mechanical energy rose by {:.1} % of the largest kinetic energy",
                100.0 * d.0
            ),
        )
    } else {
        (
            "stable",
            format!(
                "{} steps to t = {:.4} s",
                sum["steps"],
                sum["t_reached"].as_f64().unwrap_or(0.0)
            ),
        )
    }
}

/// A run a monitor stopped. The promise: a clear message and the last good frame on disk;
/// without them it counts as a panic.
fn unstable(dir: &Path, message: &str) -> (&'static str, String) {
    let pvd = std::fs::read_to_string(dir.join("particles.pvd")).unwrap_or_default();
    let frames = std::fs::read_dir(dir.join("frames")).map_or(0, |d| d.count());
    let named = message.contains("particle") && message.contains(" s");
    if !named || frames == 0 || !pvd.contains("DataSet") {
        (
            "PANIC",
            format!("unstable without a clear message or a last frame: {message}"),
        )
    } else {
        let what = message.trim_start_matches("error: ");
        let what = what.split("; the last good state").next().unwrap_or(what);
        ("unstable", format!("{what} (last good frame kept)"))
    }
}

pub fn main(args: &[String]) -> anyhow::Result<()> {
    let only: Vec<&str> = args.iter().map(String::as_str).collect();
    let st = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .args(["build", "--release", "-q", "-p", "sprue", "--bin", "sprue"])
        .status()?;
    anyhow::ensure!(st.success(), "building the sprue binary failed");
    // A private copy: a rebuild of target/release during the sweeps must not change the runs.
    std::fs::create_dir_all(OUT)?;
    let bin = PathBuf::from(OUT).join("sprue");
    std::fs::copy("target/release/sprue", &bin)?;
    let mut md = String::from("# Stress tests: where the method breaks\n\n");
    let _ = writeln!(md, "Provenance: `{}`\n", report::provenance());
    let _ = writeln!(
        md,
        "Each run: `sprue run` in a child process, density bound 5 % (thin plate: its own 25 %), \
         wall-clock limit {} s. Energy rise: the largest rise of kinetic + potential energy \
         above its start, over the largest kinetic energy (scenes without inflow or periodic \
         driving). Mass: largest relative change. Late momentum: largest change of |momentum| \
         over the last half of the run, over the largest |momentum|.\n",
        LIMIT.as_secs()
    );
    let mut sweep = "";
    let mut bad = 0;
    let mut json = Vec::new();
    for c in cases() {
        if !only.is_empty() && !only.iter().any(|o| c.name.starts_with(o)) {
            continue;
        }
        if c.sweep != sweep {
            sweep = c.sweep;
            let _ = writeln!(
                md,
                "\n## {sweep}\n\n| run | class | wall time (s) | energy rise | mass | late momentum | detail |\n|---|---|---|---|---|---|---|"
            );
        }
        let o = run_case(&bin, &c)?;
        bad += usize::from(o.class == "PANIC" || o.class == "HANG");
        let energy = if c.energy_check {
            format!("{:.2e}", o.drift.0)
        } else {
            "-".into()
        };
        let mass = if o.drift.1.is_nan() {
            "- (inflow)".into()
        } else {
            format!("{:.1e}", o.drift.1)
        };
        let _ = writeln!(
            md,
            "| {} | {} | {:.1} | {energy} | {mass} | {:.2e} | {} |",
            c.name,
            o.class,
            o.secs,
            o.drift.2,
            o.detail.replace('|', "/")
        );
        println!(
            "metric stress run={} class={:?} secs={:.1} energy_rise={:.3e} mass={:.1e} late_momentum={:.2e}",
            c.name, o.class, o.secs, o.drift.0, o.drift.1, o.drift.2
        );
        json.push(serde_json::json!({"run": c.name, "sweep": c.sweep, "overrides": c.overrides, "class": o.class, "detail": o.detail, "secs": o.secs, "energy_rise": o.drift.0, "mass_drift": o.drift.1, "late_momentum_drift": o.drift.2}));
    }
    report::write(&Path::new(OUT).join("report.md"), &md)?;
    report::write(
        Path::new("target/xtask/stress.json"),
        &serde_json::to_string_pretty(
            &serde_json::json!({"provenance": report::provenance(), "runs": json}),
        )?,
    )?;
    println!("{md}");
    anyhow::ensure!(bad == 0, "{bad} run(s) panicked or hung");
    Ok(())
}
