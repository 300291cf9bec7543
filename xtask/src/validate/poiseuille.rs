//! docs/cases.md, cases 1 and 2: start-up pipe flow of a Newtonian and of a Cross fluid.
//!
//! Metric: the axial velocity of the fluid particles binned in r (bin width dx), each bin's mean
//! against the reference at the same particles; L_inf and L2 over bins relative to the steady
//! centre velocity. Newtonian reference: the Szymanski series. Cross: a fine 1D radial solve for
//! the transient frames, the exact steady profile (tau_rz = rho F r / 2) for the last one.

#![allow(clippy::unnecessary_cast)] // Real -> f64 casts matter with the f32 feature.

use super::Outcome;
use crate::plot::{self, Series};
use crate::report;
use sprue::material::ViscosityModel;
use sprue::reference::{bin_errors, interpolate, radial_bins, transient_pipe_flow, RadialBin};
use sprue::reference::{StartupPipeFlow, SteadyPipeFlow};
use sprue::run::{run as run_scene, Progress, RunOptions};
use sprue::Scene;
use std::fmt::Write;
use std::path::{Path, PathBuf};

const R: f64 = 1.0e-3;
const F: f64 = 1.0e-4;
const OUT: &str = "target/validation/poiseuille";

/// A momentum-equation variant.
#[derive(Clone, Copy)]
struct Variant {
    key: &'static str,
    label: &'static str,
    pressure: &'static str,
    viscosity: &'static str,
}

const DEFAULT: Variant = Variant {
    key: "default",
    label: "consistent pressure + Morris viscosity (sprue default)",
    pressure: "consistent",
    viscosity: "morris",
};
const SYMMETRIC: Variant = Variant {
    key: "symmetric_morris",
    label: "symmetric pressure + Morris viscosity",
    pressure: "symmetric",
    viscosity: "morris",
};
const PAPER: Variant = Variant {
    key: "paper",
    label: "symmetric pressure + stress-form viscosity (the paper's)",
    pressure: "symmetric",
    viscosity: "stress",
};

struct Frame {
    t: f64,
    linf: f64,
    l2: f64,
    bins: Vec<RadialBin>,
}

struct CaseRun {
    variant: Variant,
    res: u32,
    fluid: usize,
    boundary: usize,
    steps: u64,
    wall_s: f64,
    ns_per_particle_step: f64,
    mean_neighbours: f64,
    frames: Vec<Frame>,
}

impl CaseRun {
    fn max_linf(&self) -> f64 {
        self.frames.iter().map(|f| f.linf).fold(0.0, f64::max)
    }
}

/// Runs `file` at R/dx = `res` with `variant`, comparing each frame with `reference(r, t)`.
fn run_case(
    file: &str,
    variant: Variant,
    res: u32,
    scale: f64,
    reference: &dyn Fn(f64, f64) -> f64,
) -> anyhow::Result<CaseRun> {
    let dx = R / res as f64;
    let overrides = vec![
        format!("dx={dx:e}"),
        format!("momentum.pressure=\"{}\"", variant.pressure),
        format!("momentum.viscosity=\"{}\"", variant.viscosity),
    ];
    let scene = Scene::load(Path::new(file), &overrides)?;
    let opts = RunOptions {
        out_dir: None,
        progress: Progress::Quiet,
        ..Default::default()
    };
    let mut frames = Vec::new();
    let summary = run_scene(scene, &opts, |sim| {
        let t = sim.time() as f64;
        if t > 0.0 {
            let f = sim.fluid();
            let bins = radial_bins(&f.pos, &f.vel, dx, |r| reference(r, t));
            let (linf, l2) = bin_errors(&bins, scale);
            frames.push(Frame { t, linf, l2, bins });
        }
    })?;
    let run = CaseRun {
        variant,
        res,
        fluid: summary.particles.fluid,
        boundary: summary.particles.wall + summary.particles.dummy,
        steps: summary.steps,
        wall_s: summary.wall_time_s,
        ns_per_particle_step: summary.ns_per_particle_step,
        mean_neighbours: summary.mean_neighbours,
        frames,
    };
    for f in &run.frames {
        println!(
            "metric poiseuille file={file} variant={} r_over_dx={res} t={:.3} linf={:.5} l2={:.5}",
            variant.key, f.t, f.linf, f.l2
        );
    }
    println!(
        "metric poiseuille file={file} variant={} r_over_dx={res} wall_s={:.1} ns_per_particle_step={:.0} fluid={} boundary={}",
        variant.key, run.wall_s, run.ns_per_particle_step, run.fluid, run.boundary
    );
    Ok(run)
}

/// Both cases at R/dx = 8, 12, 16 (and 24, 32 with `full`): the report with its bound checks
/// and plots, and the results.
pub fn run(full: bool) -> anyhow::Result<Outcome> {
    let mut res: Vec<u32> = vec![8, 12, 16];
    if full {
        res.extend([24, 32]);
    }
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Hagen-Poiseuille validation (docs/cases.md, cases 1 and 2)\n"
    );
    let _ = writeln!(md, "Provenance: `{}`\n", report::provenance());
    let _ = writeln!(
        md,
        "Error: axial velocity binned in r (bin width dx), bin means against the reference at the \
         same particles; L_inf (L2) over bins, in % of the steady centre velocity. Quintic kernel, \
         h = dx, Adami walls with ghost velocity, quadratic EOS, kick-drift-kick leapfrog, f64.\n"
    );
    let mut checks = Vec::new();
    let newton = newtonian(&res, &mut md, &mut checks)?;
    let crossr = cross(&res, &mut md, &mut checks)?;
    let _ = writeln!(md, "\n## Bound checks\n");
    for (w, ok) in &checks {
        let _ = writeln!(md, "- **{}** {w}", if *ok { "pass" } else { "FAIL" });
    }
    let _ = writeln!(
        md,
        "\n## Plots\n\n![Newtonian profiles](newtonian_profiles.svg)\n![Newtonian convergence](newtonian_convergence.svg)\n\
         ![Cross profiles](cross_profiles.svg)\n![Cross convergence](cross_convergence.svg)"
    );
    report::write(&PathBuf::from(OUT).join("report.md"), &md)?;
    println!("{md}");
    let results = serde_json::json!({
        "newtonian": json_runs(&newton),
        "cross": json_runs(&crossr),
    });
    Ok(Outcome {
        suite: "poiseuille",
        checks,
        results,
    })
}

/// Case 1, the Newtonian start-up flow against the Szymanski series: every variant up to
/// R/dx = 16 and the default one at every resolution; its table, bounds and plots.
fn newtonian(
    res: &[u32],
    md: &mut String,
    checks: &mut Vec<(String, bool)>,
) -> anyhow::Result<Vec<CaseRun>> {
    let exact = StartupPipeFlow::new(R, 1e-6, F);
    let umax = exact.u_max();
    let newton_ref = |r: f64, t: f64| exact.velocity(r, t);
    let mut newton = Vec::new();
    for v in [DEFAULT, SYMMETRIC, PAPER] {
        for &n in res {
            if v.key != "default" && n > 16 {
                continue;
            }
            newton.push(run_case("molds/poiseuille.json", v, n, umax, &newton_ref)?);
        }
    }
    let _ = writeln!(
        md,
        "## Case 1: Newtonian start-up flow, against the Szymanski series\n"
    );
    table(md, &newton);
    let at16 = newton
        .iter()
        .find(|r| r.variant.key == "default" && r.res == 16);
    if let Some(r) = at16 {
        checks.push((
            format!("Newtonian, default variant, R/dx = 16: L_inf <= 2 % of u_max at all five times (max {:.3} %)", 100.0 * r.max_linf()),
            r.max_linf() <= 0.02 && r.frames.len() == 5,
        ));
    }
    checks.push(falls_with_resolution("Newtonian", &newton));
    profiles_plot(&newton, "newtonian", umax, &|r, t| exact.velocity(r, t))?;
    convergence_plot(&newton, "newtonian")?;
    Ok(newton)
}

/// Case 2, the Cross fluid: the default variant at every resolution and the paper's at
/// R/dx = 8, the transient frames against a 1D radial solve and the last against the steady
/// profile; its table, bounds and plots.
fn cross(
    res: &[u32],
    md: &mut String,
    checks: &mut Vec<(String, bool)>,
) -> anyhow::Result<Vec<CaseRun>> {
    let cross = ViscosityModel::Cross {
        nu0: 1e-6,
        nu_inf: 1e-7,
        k: 50.0,
        m: 1.0,
    };
    let steady = SteadyPipeFlow::new(R, &cross, F);
    let uc = steady.centre();
    let times = [1.0, 2.0, 3.0, 6.0, 10.0];
    let fd = transient_pipe_flow(R, &cross, F, &times, 400);
    let cross_ref = |r: f64, t: f64| -> f64 {
        match times.iter().position(|&x| (x - t).abs() < 1e-9) {
            Some(4) => steady.velocity(r),
            Some(i) => interpolate(&fd[i], R, r),
            None => f64::NAN,
        }
    };
    let mut crossr = Vec::new();
    for &n in res {
        crossr.push(run_case(
            "molds/poiseuille_cross.json",
            DEFAULT,
            n,
            uc,
            &cross_ref,
        )?);
    }
    crossr.push(run_case(
        "molds/poiseuille_cross.json",
        PAPER,
        8,
        uc,
        &cross_ref,
    )?);
    let _ = writeln!(
        md,
        "\n## Case 2: Cross fluid (nu0 = 1e-6, nu_inf = 1e-7, K = 50 s, m = 1)\n\n\
         Transient frames (t = 1, 2, 3, 6 s) against a 400-cell 1D radial solve; the last frame \
         (t = 10 s) against the exact steady profile (centre {uc:.4e} m/s). Centre velocity of the \
         1D solve over the steady one: {}.\n",
        fd.iter()
            .map(|u| format!("{:.4}", u[0] / uc))
            .collect::<Vec<_>>()
            .join(", ")
    );
    table(md, &crossr);
    if let Some(r) = crossr
        .iter()
        .find(|r| r.variant.key == "default" && r.res == 16)
    {
        let last = r.frames.last().map(|f| f.linf).unwrap_or(f64::NAN);
        checks.push((
            format!("Cross, default variant, R/dx = 16: steady profile L_inf <= 3 % of the centre velocity ({:.3} %)", 100.0 * last),
            last <= 0.03,
        ));
    }
    checks.push(falls_with_resolution("Cross", &crossr));
    profiles_plot(&crossr, "cross", uc, &|r, t| cross_ref(r, t))?;
    convergence_plot(&crossr, "cross")?;
    Ok(crossr)
}

/// Error table: one row per run, one column per frame time, then order and cost.
fn table(md: &mut String, runs: &[CaseRun]) {
    let Some(first) = runs.first() else { return };
    let times: Vec<String> = first
        .frames
        .iter()
        .map(|f| format!("t = {} s", f.t))
        .collect();
    let _ = writeln!(
        md,
        "| variant | R/dx | fluid + boundary | {} | max L_inf | order | steps | ns/particle/step | neighbours | wall s |",
        times.join(" | ")
    );
    let _ = writeln!(md, "|{}", "---|".repeat(9 + times.len()));
    for (i, r) in runs.iter().enumerate() {
        let order = i
            .checked_sub(1)
            .map(|j| &runs[j])
            .filter(|p| p.variant.key == r.variant.key)
            .map(|p| {
                format!(
                    "{:.2}",
                    (p.max_linf() / r.max_linf()).ln() / (r.res as f64 / p.res as f64).ln()
                )
            })
            .unwrap_or_else(|| "-".into());
        let cells: Vec<String> = r
            .frames
            .iter()
            .map(|f| format!("{:.2} ({:.2})", 100.0 * f.linf, 100.0 * f.l2))
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} + {} | {} | {:.2} % | {order} | {} | {:.0} | {:.1} | {:.1} |",
            r.variant.label,
            r.res,
            r.fluid,
            r.boundary,
            cells.join(" | "),
            100.0 * r.max_linf(),
            r.steps,
            r.ns_per_particle_step,
            r.mean_neighbours,
            r.wall_s
        );
    }
    let _ = writeln!(md, "\nCells: L_inf (L2) in %. Order: observed order of the max L_inf between successive resolutions.");
}

/// The default variant's worst error at the finest resolution is below that at the coarsest.
fn falls_with_resolution(case: &str, runs: &[CaseRun]) -> (String, bool) {
    let d: Vec<&CaseRun> = runs.iter().filter(|r| r.variant.key == "default").collect();
    let (c, f) = (d.first().expect("runs"), d.last().expect("runs"));
    (
        format!(
            "{case}, default variant: max L_inf falls with resolution (R/dx = {}: {:.3} %, R/dx = {}: {:.3} %)",
            c.res,
            100.0 * c.max_linf(),
            f.res,
            100.0 * f.max_linf()
        ),
        f.max_linf() < c.max_linf(),
    )
}

fn profiles_plot(
    runs: &[CaseRun],
    case: &str,
    scale: f64,
    reference: &dyn Fn(f64, f64) -> f64,
) -> anyhow::Result<()> {
    let r = runs
        .iter()
        .rfind(|r| r.variant.key == "default")
        .expect("runs");
    let mut series = Vec::new();
    for (i, f) in r.frames.iter().enumerate() {
        series.push(Series {
            label: format!("SPH t = {} s", f.t),
            points: f.bins.iter().map(|b| (b.r / R, b.u_sph / scale)).collect(),
            markers: true,
            colour: i,
        });
        series.push(Series {
            label: format!("reference t = {} s", f.t),
            points: (0..=100)
                .map(|k| {
                    (
                        k as f64 / 100.0,
                        reference(k as f64 / 100.0 * R, f.t) / scale,
                    )
                })
                .collect(),
            markers: false,
            colour: i,
        });
    }
    plot::xy(
        &PathBuf::from(OUT).join(format!("{case}_profiles.svg")),
        &format!(
            "{case} pipe flow, R/dx = {}: SPH bin means and reference",
            r.res
        ),
        ("r / R", "u / u_centre (steady)"),
        &series,
        false,
    )
}

fn convergence_plot(runs: &[CaseRun], case: &str) -> anyhow::Result<()> {
    let mut keys: Vec<Variant> = Vec::new();
    for r in runs {
        if !keys.iter().any(|k| k.key == r.variant.key) {
            keys.push(r.variant);
        }
    }
    let series: Vec<Series> = keys
        .iter()
        .enumerate()
        .map(|(i, v)| Series {
            label: v.label.to_string(),
            points: runs
                .iter()
                .filter(|r| r.variant.key == v.key)
                .map(|r| (R / r.res as f64, r.max_linf().max(1e-6)))
                .collect(),
            markers: false,
            colour: i,
        })
        .collect();
    plot::xy(
        &PathBuf::from(OUT).join(format!("{case}_convergence.svg")),
        &format!("{case} pipe flow: max L_inf over frames against dx"),
        ("dx (m)", "max L_inf / u_centre"),
        &series,
        true,
    )
}

fn json_runs(runs: &[CaseRun]) -> serde_json::Value {
    runs.iter()
        .map(|r| {
            serde_json::json!({
                "variant": r.variant.key,
                "r_over_dx": r.res,
                "fluid": r.fluid,
                "boundary": r.boundary,
                "steps": r.steps,
                "wall_time_s": r.wall_s,
                "ns_per_particle_step": r.ns_per_particle_step,
                "mean_neighbours": r.mean_neighbours,
                "frames": r.frames.iter().map(|f| serde_json::json!({"t": f.t, "linf": f.linf, "l2": f.l2})).collect::<Vec<_>>(),
            })
        })
        .collect()
}
