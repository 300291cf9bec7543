//! `cargo xtask validate implicit`: the implicit step (docs/method.md, section 20) on pipe flow,
//! the film-gated strip, and the thin plate beside the explicit step (`--case=thin_plate`
//! alone).
//!
//! - The very viscous pipe (molds/poiseuille_viscous.json: nu = 1 m^2/s, F = 4000 m/s^2,
//!   u_max = 1 mm/s) at R/dx = 8, 12, 16, with the mirrored wall velocity (CG, the default),
//!   Adami's ghost wall velocity (BiCGStab) and the zero wall velocity (CG), against the steady
//!   Hagen-Poiseuille profile.
//! - The start-up pipe flow of molds/poiseuille.json (nu = 1e-6) at R/dx = 8 and 16: the
//!   implicit step at its own time step and at a tenth of it, beside the explicit step, against
//!   the Szymanski series.
//! - The film-gated strip (molds/strip.json, Newtonian; molds/strip_cross.json, the PP Cross
//!   melt) filled at 4 and 8 particles across, the gate pressure against the duct flow's
//!   `G x_front`, `G` solved for each melt on the strip's cross-section
//!   ([`duct_pressure_gradient`]); for the Newtonian melt also against the front's fountain
//!   flow ([`fountain_front`]), and its first 16 mm at 4, 8 and 16 across (`--case=strip_front`).
//!
//! Error measure as `validate poiseuille`: the axial velocity binned in r (bin width dx), bin
//! means against the reference at the same particles; L_inf and L2 over the bins relative to
//! u_max.

#![allow(clippy::unnecessary_cast)] // Real -> f64 casts matter with the f32 feature.

use super::Outcome;
use crate::plot::{self, Series};
use crate::report;
use sprue::material::ViscosityModel;
use sprue::reference::{
    bin_errors, duct_pressure_gradient, fountain_front, radial_bins, slit_pressure_gradient,
    RadialBin, StartupPipeFlow, SteadyPipeFlow,
};
use sprue::run::{run as run_scene, Progress, RunOptions};
use sprue::Scene;
use std::fmt::Write;
use std::path::{Path, PathBuf};

const R: f64 = 1.0e-3;
const OUT: &str = "target/validation/implicit";

/// One frame's error and the solves since the frame before.
struct Frame {
    t: f64,
    linf: f64,
    l2: f64,
    bins: Vec<RadialBin>,
}

/// One run.
struct CaseRun {
    label: String,
    res: u32,
    fluid: usize,
    steps: u64,
    /// The first time step and its limit.
    dt: (f64, String),
    wall_s: f64,
    frames: Vec<Frame>,
    /// Mean and most iterations of the viscous and pressure solves per step (implicit runs).
    solves: Option<(f64, u32, f64, u32)>,
}

impl CaseRun {
    fn max_linf(&self) -> f64 {
        self.frames.iter().map(|f| f.linf).fold(0.0, f64::max)
    }
}

/// Runs `file` at R/dx = `res` with the `overrides`, comparing every frame with `reference`.
fn run_case(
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
    Ok(run)
}

/// The implicit step's scene overrides with the given wall velocity.
fn implicit(no_slip: &str) -> Vec<String> {
    vec![
        "solver=\"implicit\"".into(),
        format!("walls.no_slip=\"{no_slip}\""),
    ]
}

/// The suite, or (`case = Some("thin_plate")`) its thin-plate comparison alone, or
/// (`Some("pipes")`) its very viscous Newtonian and Cross pipes alone, or (`Some("strip")`,
/// `Some("strip_cross")`) the strip with the Newtonian or the Cross melt alone, or
/// (`Some("strip_front")`) the Newtonian strip's first 16 mm at up to 16 across.
pub fn run_suite(case: Option<&str>) -> anyhow::Result<Outcome> {
    let pipes_only = case == Some("pipes");
    match case {
        None | Some("pipes") => {}
        Some("thin_plate") => {
            let mut md = String::from("# The implicit step beside the explicit step\n\n");
            let _ = writeln!(md, "Provenance: `{}`\n", report::provenance());
            let mut checks = Vec::new();
            let rows = thin_plate_side_by_side(&mut md, &mut checks)?;
            let results = vec![serde_json::json!({"case": "thin_plate", "rows": rows})];
            return Outcome::finish("implicit", OUT, md, checks, results);
        }
        Some(strip @ ("strip" | "strip_cross")) => {
            let mut md = String::from("# The implicit step on the film-gated strip\n\n");
            let _ = writeln!(md, "Provenance: `{}`\n", report::provenance());
            let mut checks = Vec::new();
            let file = format!("molds/{strip}.json");
            let mut rows = Vec::new();
            for dx in [5e-4, 2.5e-4] {
                rows.push(strip_fill(&file, dx, None, &mut md, &mut checks)?);
            }
            let results = vec![serde_json::json!({"case": strip, "rows": rows})];
            return Outcome::finish("implicit", OUT, md, checks, results);
        }
        Some("strip_front") => {
            let mut md = String::from("# The front's region of the film-gated strip\n\n");
            let _ = writeln!(md, "Provenance: `{}`\n", report::provenance());
            let mut checks = Vec::new();
            let rows = strip_front(&mut md, &mut checks)?;
            let results = vec![serde_json::json!({"case": "strip_front", "rows": rows})];
            return Outcome::finish("implicit", OUT, md, checks, results);
        }
        Some(other) => {
            anyhow::bail!("unknown case `{other}` of the implicit suite; give --case=thin_plate, pipes, strip, strip_cross or strip_front, or no --case for all")
        }
    }
    let mut md = String::from("# The implicit step on pipe flow\n\n");
    let _ = writeln!(md, "Provenance: `{}`\n", report::provenance());
    let _ = writeln!(
        md,
        "Error: axial velocity binned in r (bin width dx), bin means against the reference at the \
         same particles; L_inf (L2) over bins, in % of u_max. Quintic kernel, h = dx, f64, 2 \
         threads. The implicit step: backward-Euler Morris viscosity with the pressure gradient \
         and body force on the right, pressure Poisson equation for the increment (rotational \
         form), consistent gradient (docs/method.md, section 20).\n"
    );
    let mut checks = Vec::new();

    // Part 1: the very viscous pipe.
    let nu = 1.0;
    let force = 4000.0;
    let steady = SteadyPipeFlow::new(R, &ViscosityModel::Newtonian { nu }, force);
    let umax = steady.centre();
    let steady_ref = |r: f64, _t: f64| steady.velocity(r);
    let file = "molds/poiseuille_viscous.json";
    let mut viscous = Vec::new();
    for (no_slip, label) in [
        ("mirror", "mirrored wall velocity, CG"),
        ("ghost", "ghost wall velocity, BiCGStab"),
        ("zero", "zero wall velocity, CG"),
    ] {
        for res in [8, 12, 16] {
            viscous.push(run_case(
                file,
                label,
                res,
                &implicit(no_slip),
                umax,
                &steady_ref,
            )?);
        }
    }
    let _ = writeln!(
        md,
        "## Very viscous pipe: nu = {nu} m^2/s, F = {force} m/s^2, u_max = F R^2 / (4 nu) = \
         {umax:.4e} m/s, against the steady profile\n"
    );
    let _ = writeln!(
        md,
        "The flow is steady after its first step (the viscous time R^2/nu is 1e-6 s); the frames \
         show that it stays so while the particles move. The explicit step would need \
         dt = 0.125 h^2 / nu.\n"
    );
    table(&mut md, &viscous, nu);
    let mirror16 = viscous
        .iter()
        .find(|r| r.label.starts_with("mirror") && r.res == 16);
    if let Some(r) = mirror16 {
        checks.push((
            format!(
                "very viscous pipe, mirrored walls, R/dx = 16: steady profile L_inf <= 2 % of u_max at every frame (max {:.3} %)",
                100.0 * r.max_linf()
            ),
            r.max_linf() <= 0.02 && r.frames.len() == 5,
        ));
        let first = r.frames.first().map_or(f64::NAN, |f| f.linf);
        let drift = r
            .frames
            .iter()
            .map(|f| (f.linf - first).abs())
            .fold(0.0, f64::max);
        checks.push((
            format!(
                "very viscous pipe, mirrored walls, R/dx = 16: the profile stays steady, L_inf within 0.1 % of u_max of the first frame's over the run (largest change {:.4} %)",
                100.0 * drift
            ),
            drift <= 1e-3,
        ));
    }
    let mirror: Vec<&CaseRun> = viscous
        .iter()
        .filter(|r| r.label.starts_with("mirror"))
        .collect();
    if let (Some(c), Some(f)) = (mirror.first(), mirror.last()) {
        checks.push((
            format!(
                "very viscous pipe, mirrored walls: L_inf falls with resolution (R/dx = {}: {:.3} %, R/dx = {}: {:.3} %)",
                c.res,
                100.0 * c.max_linf(),
                f.res,
                100.0 * f.max_linf()
            ),
            f.max_linf() < c.max_linf(),
        ));
    }
    profiles_plot(&viscous, umax, &steady_ref)?;

    // Part 1b: the same pipe with a shear-thinning (Cross) melt.
    let file = "molds/poiseuille_viscous_cross.json";
    let model = Scene::load(Path::new(file), &[])?.material.viscosity;
    let thinning = SteadyPipeFlow::new(R, &model, force);
    let umax_cross = thinning.centre();
    let cross_ref = |r: f64, _t: f64| thinning.velocity(r);
    let mut cross = Vec::new();
    for res in [8, 12, 16] {
        cross.push(run_case(
            file,
            "Cross, mirrored wall velocity",
            res,
            &implicit("mirror"),
            umax_cross,
            &cross_ref,
        )?);
    }
    let _ = writeln!(
        md,
        "\n## Very viscous shear-thinning pipe ({file}): {model:?}, F = {force} m/s^2, steady \
         u_max = {umax_cross:.4e} m/s ({:.2} times the Newtonian one at nu0)\n",
        umax_cross / umax
    );
    let _ = writeln!(
        md,
        "The viscosity of a step is that of the velocity it starts from, so the steps iterate \
         it to the steady profile; the reference integrates the shear rate that carries \
         tau = rho F r / 2.\n"
    );
    table(&mut md, &cross, model.nu(0.0) as f64);
    if let Some(r) = cross.iter().find(|r| r.res == 16) {
        let last = r.frames.last().map_or(f64::NAN, |f| f.linf);
        checks.push((
            format!(
                "very viscous Cross pipe, R/dx = 16: steady profile L_inf <= 2 % of u_max at the last frame ({:.3} %)",
                100.0 * last
            ),
            last <= 0.02 && r.frames.len() == 5,
        ));
    }
    if pipes_only {
        let results = vec![
            serde_json::json!({"case": "viscous_pipe", "runs": json_runs(&viscous)}),
            serde_json::json!({"case": "viscous_cross_pipe", "runs": json_runs(&cross)}),
        ];
        return Outcome::finish("implicit", OUT, md, checks, results);
    }

    // Part 2: start-up pipe flow, implicit beside explicit.
    let (nu, force) = (1e-6, 1e-4);
    let exact = StartupPipeFlow::new(R, nu, force);
    let umax = exact.u_max();
    let startup_ref = |r: f64, t: f64| exact.velocity(r, t);
    let file = "molds/poiseuille.json";
    let mut startup = Vec::new();
    for res in [8, 16] {
        startup.push(run_case(
            file,
            "explicit (leapfrog)",
            res,
            &[],
            umax,
            &startup_ref,
        )?);
        startup.push(run_case(
            file,
            "implicit, its own dt",
            res,
            &implicit("ghost"),
            umax,
            &startup_ref,
        )?);
        let mut tenth = implicit("ghost");
        tenth.push("time_step.force=0.025".into());
        startup.push(run_case(
            file,
            "implicit, dt / 10 (time_step.force = 0.025)",
            res,
            &tenth,
            umax,
            &startup_ref,
        )?);
    }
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
    table(&mut md, &startup, nu);
    for res in [8, 16] {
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
    // Part 3: the film-gated strip filled, at 4 and 8 particles across.
    let mut strip = Vec::new();
    let mut strip_cross = Vec::new();
    for dx in [5e-4, 2.5e-4] {
        strip.push(strip_fill(
            "molds/strip.json",
            dx,
            None,
            &mut md,
            &mut checks,
        )?);
        strip_cross.push(strip_fill(
            "molds/strip_cross.json",
            dx,
            None,
            &mut md,
            &mut checks,
        )?);
    }
    // The Newtonian strip's front region at up to 16 across, against the fountain flow.
    let front = strip_front(&mut md, &mut checks)?;
    // Part 4: the thin plate with the paper's melt, implicit beside explicit.
    let plate = thin_plate_side_by_side(&mut md, &mut checks)?;
    let _ = writeln!(
        md,
        "\n## Plots\n\n![very viscous pipe profiles](viscous_profiles.svg)"
    );
    let results = vec![
        serde_json::json!({"case": "thin_plate", "rows": plate}),
        serde_json::json!({"case": "viscous_pipe", "runs": json_runs(&viscous)}),
        serde_json::json!({"case": "viscous_cross_pipe", "runs": json_runs(&cross)}),
        serde_json::json!({"case": "startup_pipe", "runs": json_runs(&startup)}),
        serde_json::json!({"case": "strip", "rows": strip}),
        serde_json::json!({"case": "strip_cross", "rows": strip_cross}),
        serde_json::json!({"case": "strip_front", "rows": front}),
    ];
    Outcome::finish("implicit", OUT, md, checks, results)
}

/// The film-gated strip (docs/cases.md, case 9) of the scene `file` at `dx`, filled: the gate
/// pressure of `fill.csv` against `G x_front` every 5 mm of front, and the fill time against the
/// volume's; returns the rows `[t, x_front, p_gate, ratio, x_melt, physical_on_melt,
/// physical_on_front]`, `x_melt` the injected melt's volume over the section and the last two
/// the gate pressure's ratio to the front's fountain flow on either front (NaN for a Cross
/// melt, which has no such reference).
///
/// `G` is the duct flow's, for the scene's melt: [`duct_pressure_gradient`] on the strip's
/// 10 x 2 mm section (for a Newtonian melt, `12 mu Q / (W H^3 k)` to 1e-6).
///
/// With `to = Some(t)` the strip is filled to `t` only (the front's region, for resolutions
/// too costly for a whole fill): no fill-time or growth checks then.
fn strip_fill(
    file: &str,
    dx: f64,
    to: Option<f64>,
    md: &mut String,
    checks: &mut Vec<(String, bool)>,
) -> anyhow::Result<Vec<[f64; 7]>> {
    let (w, h) = (0.01, 0.002);
    let mut overrides = vec![format!("dx={dx:e}")];
    if let Some(t) = to {
        overrides.extend([r#"until="t_end""#.to_string(), format!("t_end={t}")]);
    }
    let scene = Scene::load(Path::new(file), &overrides)?;
    let model = scene.material.viscosity;
    let rho = scene.material.rho0 as f64;
    let u = scene
        .process
        .inflow
        .map(|i| i.speed as f64)
        .ok_or_else(|| anyhow::anyhow!("{file}: the strip needs an inflow"))?;
    let g = rho * duct_pressure_gradient(&model, w, h, u);
    let slit = rho * slit_pressure_gradient(&model, h, u);
    let melt = match model {
        ViscosityModel::Newtonian { nu } => format!("Newtonian, mu = {} Pa s", rho * nu as f64),
        ViscosityModel::Cross { nu0, k, m, .. } => format!(
            "Cross, eta0 = {:.0} Pa s, k = {k} s, m = {m}",
            rho * nu0 as f64
        ),
    };
    let name = scene.name.clone();
    let across = (h / dx).round();
    let dir = PathBuf::from(OUT).join(match to {
        None => format!("{name}_{across}"),
        Some(t) => format!("{name}_{across}_to_{t}"),
    });
    let opts = RunOptions {
        out_dir: Some(dir.clone()),
        progress: Progress::Quiet,
        ..Default::default()
    };
    let mut outside = 0;
    let summary = run_scene(scene, &opts, |sim| {
        let f = sim.fluid();
        outside = f
            .pos
            .iter()
            .zip(&f.kind)
            .filter(|(x, &kd)| {
                kd == sprue::particles::kind::FLUID
                    && (!(-1e-4..=2.1e-3).contains(&(x.z as f64))
                        || (x.y as f64).abs() > 5.1e-3
                        || x.x as f64 > 60.1e-3)
            })
            .count();
    })?;
    // The physical reference of the sampled gate pressure, for a Newtonian melt: the front's
    // fountain flow costs less than duct flow (`p_gate = G (x + delta H)`, delta from the
    // Stokes solution of the front between plates, [`fountain_front`], for the front of the
    // melt's volume), and the gate pressure is the mean of the melt within 2 dx of the gate
    // face, centred 1 dx into the cavity.
    let fountain = match model {
        ViscosityModel::Newtonian { .. } => Some(fountain_front(96)),
        ViscosityModel::Cross { .. } => None,
    };
    let reference = |x: f64| fountain.as_ref().map(|f| g * (x + f.delta * h - dx));
    // `x_melt`: the injected melt's volume over the section, the front the fountain reference
    // is written for; the fill map's `x_front` runs ahead of it where the melt is drawn apart
    // and behind where it is packed. The gate pressure's ratio to the physical reference is
    // given on both (NaN without one).
    let all: Vec<[f64; 7]> = fill_rows(&dir)?
        .into_iter()
        .map(|r| {
            let x = r.fraction * 0.06;
            let x_melt = r.injected_kg / (rho * w * h);
            let ratio = if x > 0.0 { r.p_gate / (g * x) } else { 0.0 };
            let physical = |x: f64| reference(x).map_or(f64::NAN, |p| r.p_gate / p);
            [
                r.t,
                x,
                r.p_gate,
                ratio,
                x_melt,
                physical(x_melt),
                physical(x),
            ]
        })
        .collect();
    let mut rows = Vec::new();
    for mm in (5..=60).step_by(5) {
        if let Some(r) = all.iter().find(|r| r[1] >= mm as f64 * 1e-3) {
            rows.push(*r);
        }
    }
    // The fill time against the volume's, 60 mm at U.
    let fill_time = summary.fill.as_ref().and_then(|f| f.fill_time_s);
    let fill_error = fill_time.map_or(f64::NAN, |t| t / (0.06 / u) - 1.0);
    let _ = writeln!(
        md,
        "\n## Film-gated strip ({file}), dx = {} mm ({across} across), {}\n\n\
         {melt}, U = {u} m/s over the whole 10 x 2 mm end face; duct flow behind the \
         front: p_gate = G x_front, G = {g:.4e} Pa/m from the duct's cross-section solved for \
         this melt (finite volumes on 40 and 80 cells across, extrapolated; between plates, \
         without the side walls, {slit:.4e}); x_front = fill fraction x 60 mm. Status {}{}. {} steps in {:.0} s; {:.1} viscous and {:.1} pressure \
         iterations a step on average; {outside} melt particles past the walls at the end.\n",
        dx * 1e3,
        to.map_or("until filled".into(), |t| format!("to t = {t} s")),
        summary.status,
        match (to, fill_time) {
            (Some(_), _) => String::new(),
            (None, Some(t)) => format!(
                ", filled at {t:.4} s ({:+.2} % against the volume's 0.6 s)",
                100.0 * fill_error
            ),
            (None, None) => ", not filled".into(),
        },
        summary.steps,
        summary.wall_time_s,
        summary
            .implicit
            .as_ref()
            .map_or(0.0, |i| i.viscous_iterations_mean),
        summary
            .implicit
            .as_ref()
            .map_or(0.0, |i| i.pressure_iterations_mean),
    );
    if let Some(f) = &fountain {
        let _ = writeln!(
            md,
            "The front's fountain flow (Stokes, between plates; `sprue::reference::fountain`): \
             delta = {:.4}, so p = G (x_melt {:+.3} mm) at the gate face and G (x_melt {:+.3} \
             mm) where the gate pressure is sampled (the melt within 2 dx of the gate face), \
             x_melt the injected melt's volume over the section; \
             the tip {:.3} H ahead of the contact point, {:.3} H ahead of the mean front; tip \
             pressure {:.3} mu U / H. The ratio to G x_front cannot reach 1 at a short melt: \
             the exact solution has {:.3} at 5 mm and {:.3} at 10 mm.\n",
            f.delta,
            f.delta * h * 1e3,
            (f.delta * h - dx) * 1e3,
            f.tip_ahead_of_contact,
            f.tip_ahead_of_mean,
            f.tip_pressure,
            1.0 + f.delta * h / 5e-3,
            1.0 + f.delta * h / 10e-3,
        );
    }
    let _ = writeln!(
        md,
        "| t (s) | x_front (mm) | x_melt (mm) | p_gate (Pa) | G x_front (Pa) | ratio | with the front's fountain flow, at x_melt (Pa) | ratio to it | on x_front |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let physical = reference(r[4]);
        let _ = writeln!(
            md,
            "| {:.4} | {:.2} | {:.2} | {:.4e} | {:.4e} | {:.3} | {} | {} | {} |",
            r[0],
            r[1] * 1e3,
            r[4] * 1e3,
            r[2],
            g * r[1],
            r[3],
            physical.map_or("-".into(), |p| format!("{p:.4e}")),
            physical.map_or("-".into(), |_| format!("{:.3}", r[5])),
            physical.map_or("-".into(), |_| format!("{:.3}", r[6])),
        );
        println!(
            "metric implicit case={name} across={across} t={:.4} x_front_mm={:.2} x_melt_mm={:.2} p_gate={:.4e} ratio={:.4}{}",
            r[0],
            r[1] * 1e3,
            r[4] * 1e3,
            r[2],
            r[3],
            physical.map_or(String::new(), |_| format!(
                " physical_ratio={:.4} physical_ratio_on_x_front={:.4}",
                r[5], r[6]
            )),
        );
    }
    let worst = rows.iter().map(|r| (r[3] - 1.0).abs()).fold(0.0, f64::max);
    let worst_physical = rows
        .iter()
        .filter(|r| r[5].is_finite())
        .map(|r| (r[5] - 1.0).abs())
        .fold(0.0, f64::max);
    // How fast the gate pressure grows with the front, by least squares over 10-55 mm: duct
    // flow behind the front gives G whatever the front's own region costs, which shifts
    // `p_gate` by a constant and the ratio by the more, the shorter the melt.
    let grown: Vec<&[f64; 7]> = all
        .iter()
        .filter(|r| (0.01..=0.055).contains(&r[1]))
        .collect();
    let slope = {
        let n = grown.len() as f64;
        let (mx, mp) = grown
            .iter()
            .fold((0.0, 0.0), |(a, b), r| (a + r[1] / n, b + r[2] / n));
        let (sxp, sxx) = grown.iter().fold((0.0, 0.0), |(a, b), r| {
            (a + (r[1] - mx) * (r[2] - mp), b + (r[1] - mx).powi(2))
        });
        if sxx > 0.0 {
            sxp / sxx
        } else {
            f64::NAN
        }
    };
    if to.is_some() {
        checks.push((
            format!("{name}, {across} across: no melt through the walls ({outside} particles)"),
            outside == 0,
        ));
        return Ok(rows);
    }
    let _ = writeln!(
        md,
        "\nThe gate pressure grows with the front at {slope:.4e} Pa/m over 10-55 mm, {:.3} G (least squares over {} fill updates).",
        slope / g,
        grown.len()
    );
    println!(
        "metric implicit case={name} across={across} growth_over_g={:.4}",
        slope / g
    );
    println!(
        "metric implicit case={name} across={across} status={} fill_time={fill_time:?} steps={} wall_s={:.1}",
        summary.status, summary.steps, summary.wall_time_s
    );
    // The 5 % bounds at the resolution the case is specified at (8 across); at 4 across they
    // are reported. Against G x_front itself the exact solution misses by 10 % at 5 mm (the
    // fountain flow, above), so the pointwise bound is on the reference with the front's
    // fountain flow, where there is one (the Newtonian melt); the growth bound holds for both.
    if across >= 8.0 {
        if fountain.is_some() {
            checks.push((
                format!(
                    "{name}, {across} across: the gate pressure within 5 % of G (x_melt + delta H - dx) once the front is past 5 mm (largest deviation {:.1} %; against G x_front {:.1} %)",
                    100.0 * worst_physical,
                    100.0 * worst
                ),
                !rows.is_empty() && worst_physical <= 0.05,
            ));
        }
        checks.push((
            format!(
                "{name}, {across} across: the gate pressure grows with the front within 5 % of G over 10-55 mm ({:.3} G; largest deviation from G x_front past 5 mm {:.1} %)",
                slope / g,
                100.0 * worst
            ),
            (slope / g - 1.0).abs() <= 0.05,
        ));
    }
    checks.push((
        format!(
            "{name}, {across} across: filled, within 2 % of the volume's fill time ({:+.2} %)",
            100.0 * fill_error
        ),
        fill_error.abs() <= 0.02,
    ));
    checks.push((
        format!("{name}, {across} across: no melt through the walls ({outside} particles)"),
        outside == 0,
    ));
    Ok(rows)
}

/// The Newtonian strip's first 16 mm at 4, 8 and 16 particles across (dx = 0.5, 0.25, 0.125
/// mm): whether the gate pressure of the short melt converges to the physical reference, the
/// front's fountain flow, `G (x_melt + delta H - dx)`. 16 across is 168,000 melt particles at
/// the end, about 15 minutes on 2 cores; a whole fill there would take hours.
fn strip_front(
    md: &mut String,
    checks: &mut Vec<(String, bool)>,
) -> anyhow::Result<Vec<Vec<[f64; 7]>>> {
    let mut all = Vec::new();
    // The largest deviation from the physical reference past 5 mm and past 10 mm.
    let mut worst = Vec::new();
    for dx in [5e-4, 2.5e-4, 1.25e-4] {
        let rows = strip_fill("molds/strip.json", dx, Some(0.16), md, checks)?;
        // On either front: the melt's volume (`x_melt`, the front delta is written for) or the
        // fill map's (`x_front`), whichever is further; they differ where the melt behind the
        // front draws apart.
        let deviation = |from: f64| {
            rows.iter()
                .filter(|r| r[1] >= from)
                .map(|r| (r[5] - 1.0).abs().max((r[6] - 1.0).abs()))
                .fold(0.0, f64::max)
        };
        worst.push(((0.002 / dx).round(), deviation(5e-3), deviation(10e-3)));
        all.push(rows);
    }
    let _ = writeln!(
        md,
        "\n| across H | largest deviation from the physical reference past 5 mm, on x_melt or x_front | past 10 mm |\n|---|---|---|"
    );
    for (across, past5, past10) in &worst {
        let _ = writeln!(
            md,
            "| {across} | {:.1} % | {:.1} % |",
            100.0 * past5,
            100.0 * past10
        );
        println!(
            "metric implicit case=strip_front across={across} past5={past5:.4} past10={past10:.4}"
        );
    }
    let (w8, w16) = (worst[1], worst[2]);
    checks.push((
        format!(
            "strip_front: the deviation from the physical reference past 10 mm falls from 8 to 16 across ({:.1} % to {:.1} %)",
            100.0 * w8.2,
            100.0 * w16.2
        ),
        w16.2 < w8.2,
    ));
    checks.push((
        format!(
            "strip_front, 16 across: the gate pressure within 5 % of G (x + delta H - dx), x = x_melt or x_front, once the front is past 10 mm ({:.1} %; past 5 mm {:.1} %)",
            100.0 * w16.2,
            100.0 * w16.1
        ),
        w16.2 <= 0.05,
    ));
    Ok(all)
}

/// One row of a run's `fill.csv`.
struct FillRow {
    t: f64,
    /// The fill-time map's fraction of the cavity filled.
    fraction: f64,
    /// The melt injected so far, kg.
    injected_kg: f64,
    p_gate: f64,
}

/// Every row of the `fill.csv` in `dir`.
fn fill_rows(dir: &Path) -> anyhow::Result<Vec<FillRow>> {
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

/// The thin plate with the paper's melt (docs/cases.md, case 5) filled by the explicit step
/// (`molds/thin_plate.json`) and by the implicit step (`molds/thin_plate_implicit.json`), one
/// after the other: the time each takes to fill each fraction of the cavity, the gate
/// pressure there, and the fill times; returns the rows `[fraction, t_explicit, t_implicit,
/// p_explicit, p_implicit]` (NaN where a run did not get there).
fn thin_plate_side_by_side(
    md: &mut String,
    checks: &mut Vec<(String, bool)>,
) -> anyhow::Result<Vec<[f64; 5]>> {
    struct Fill {
        rows: Vec<FillRow>,
        fill_time: Option<f64>,
        status: String,
        steps: u64,
        wall_s: f64,
    }
    let mut fills = Vec::new();
    for (label, file) in [
        ("explicit", "molds/thin_plate.json"),
        ("implicit", "molds/thin_plate_implicit.json"),
    ] {
        let dir = PathBuf::from(OUT).join(format!("thin_plate_{label}"));
        let scene = Scene::load(Path::new(file), &[])?;
        let opts = RunOptions {
            out_dir: Some(dir.clone()),
            progress: Progress::Quiet,
            ..Default::default()
        };
        let started = std::time::Instant::now();
        // A run that stops still leaves its fill.csv up to its last frame.
        let (fill_time, status, steps, wall_s) = match run_scene(scene, &opts, |_| {}) {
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
        fills.push(Fill {
            rows,
            fill_time,
            status,
            steps,
            wall_s,
        });
    }
    let reach = |f: &Fill, frac: f64| {
        f.rows
            .iter()
            .find(|r| r.fraction >= frac)
            .map_or((f64::NAN, f64::NAN), |r| (r.t, r.p_gate))
    };
    let _ = writeln!(
        md,
        "\n## Thin plate with the paper's melt, implicit beside explicit\n\n\
         molds/thin_plate.json (explicit) and molds/thin_plate_implicit.json (implicit), dx = \
         0.5 mm, until filled, one after the other. Explicit: {}, {} steps in {:.0} s. \
         Implicit: {}, {} steps in {:.0} s.\n",
        fills[0].status,
        fills[0].steps,
        fills[0].wall_s,
        fills[1].status,
        fills[1].steps,
        fills[1].wall_s
    );
    let _ = writeln!(
        md,
        "| full | explicit t (s) | implicit t (s) | implicit against explicit | gate pressure explicit / implicit (Pa) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    let mut rows = Vec::new();
    for frac in [0.25, 0.5, 0.75, 0.9, 0.95, 0.99] {
        let (te, pe) = reach(&fills[0], frac);
        let (ti, pi) = reach(&fills[1], frac);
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
    let show = |t: Option<f64>| t.map_or("not filled".to_string(), |t| format!("{t:.4} s"));
    let _ = writeln!(
        md,
        "\nFill time: explicit {}, implicit {}.",
        show(fills[0].fill_time),
        show(fills[1].fill_time)
    );
    let error = match (fills[0].fill_time, fills[1].fill_time) {
        (Some(e), Some(i)) => i / e - 1.0,
        _ => f64::NAN,
    };
    checks.push((
        format!(
            "thin plate, paper's melt: the implicit step's fill time within 2 % of the explicit step's (explicit {}, implicit {}, {:+.2} %)",
            show(fills[0].fill_time),
            show(fills[1].fill_time),
            100.0 * error
        ),
        error.abs() <= 0.02,
    ));
    Ok(rows)
}

fn table(md: &mut String, runs: &[CaseRun], nu: f64) {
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
    let _ = writeln!(
        md,
        "\nCells: L_inf (L2) in % of u_max. Explicit dt: the explicit step's viscous limit \
         0.125 h^2 / nu at that resolution."
    );
}

/// The last frame of each R/dx = 16 run of the very viscous pipe against the steady profile.
fn profiles_plot(
    runs: &[CaseRun],
    scale: f64,
    reference: &dyn Fn(f64, f64) -> f64,
) -> anyhow::Result<()> {
    let mut series = Vec::new();
    for (i, r) in runs.iter().filter(|r| r.res == 16).enumerate() {
        if let Some(f) = r.frames.last() {
            series.push(Series {
                label: format!("{}, t = {:.1e} s", r.label, f.t),
                points: f.bins.iter().map(|b| (b.r / R, b.u_sph / scale)).collect(),
                markers: true,
                colour: i,
            });
        }
    }
    series.push(Series {
        label: "Hagen-Poiseuille".into(),
        points: (0..=100)
            .map(|k| {
                (
                    k as f64 / 100.0,
                    reference(k as f64 / 100.0 * R, 0.0) / scale,
                )
            })
            .collect(),
        markers: false,
        colour: 7,
    });
    plot::xy(
        &PathBuf::from(OUT).join("viscous_profiles.svg"),
        "very viscous pipe (nu = 1 m^2/s), R/dx = 16, implicit step: bin means and the steady profile",
        ("r / R", "u / u_max"),
        &series,
        false,
    )
}

fn json_runs(runs: &[CaseRun]) -> serde_json::Value {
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
