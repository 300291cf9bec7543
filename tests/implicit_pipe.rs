//! The implicit step (`"solver": "implicit"`) on very viscous pipe flow: molds/poiseuille_viscous.json
//! (nu = 1 m^2/s, F = 4000 m/s^2, u_max = 1 mm/s) at R/dx = 8 against the steady
//! Hagen-Poiseuille profile, where the explicit step would need 1.95e-9 s steps; what it
//! writes; and a solve that does not converge. `cargo xtask validate implicit` runs R/dx = 8,
//! 12, 16 and the start-up pipe beside the explicit step.

// Casts from `Real` are no-ops in the f64 build, needed with sprue's f32 feature.
#![allow(clippy::unnecessary_cast)]

use sprue::material::ViscosityModel;
use sprue::reference::{bin_errors, radial_bins, SteadyPipeFlow};
use sprue::run::{run, Progress, RunOptions};
use sprue::{Scene, Simulation, SolverError};
use sprue_tests::scene;

const R: f64 = 1e-3;
const F: f64 = 4000.0;

fn quiet() -> RunOptions {
    RunOptions {
        out_dir: None,
        progress: Progress::Quiet,
        ..Default::default()
    }
}

/// Runs the very viscous pipe at R/dx = 8 with `no_slip`: each frame's L_inf (of u_max), and the
/// steps.
fn pipe(no_slip: &str, sim_out: &mut Option<String>) -> (Vec<f64>, u64) {
    let newtonian = ViscosityModel::Newtonian { nu: 1.0 };
    pipe_of("poiseuille_viscous.json", &newtonian, no_slip, sim_out)
}

/// Runs `file`, a pipe of `model` at R/dx = 8 with `no_slip`, against its steady profile.
fn pipe_of(
    file: &str,
    model: &ViscosityModel,
    no_slip: &str,
    sim_out: &mut Option<String>,
) -> (Vec<f64>, u64) {
    let steady = SteadyPipeFlow::new(R, model, F);
    let sc = scene(
        file,
        &["dx=1.25e-4", &format!("walls.no_slip=\"{no_slip}\"")],
    );
    let dx = sc.geometry.dx as f64;
    let mut errs = Vec::new();
    let t0 = std::time::Instant::now();
    let summary = run(sc, &quiet(), |sim: &Simulation| {
        let t = sim.time() as f64;
        if t == 0.0 {
            let (dt, limit) = sim.next_dt();
            println!("{no_slip} walls: first dt {dt:.3e} s ({limit}); pipeline {}", sim.pipeline());
            return;
        }
        let f = sim.fluid();
        let (linf, l2) = bin_errors(&radial_bins(&f.pos, &f.vel, dx, |r| steady.velocity(r)), steady.centre());
        let frame = &sim.solve_log().expect("an implicit scene").frame;
        println!(
            "{no_slip} walls: t = {t:.1e} s, step {}: L_inf {:.3} %, L2 {:.3} % of u_max; viscous iterations mean {:.1}, max {}; pressure mean {:.1}, max {}",
            sim.steps(),
            100.0 * linf,
            100.0 * l2,
            frame.viscous_mean(),
            frame.viscous_max,
            frame.pressure_mean(),
            frame.pressure_max
        );
        errs.push(linf);
        *sim_out = Some(
            sim.pass_times()
                .parts()
                .iter()
                .map(|(name, d)| format!("{name} {:.0} ms", d.as_secs_f64() * 1e3))
                .collect::<Vec<_>>()
                .join(", "),
        );
    })
    .unwrap_or_else(|e| panic!("{e}"));
    println!(
        "{no_slip} walls: {} steps in {:.2} s",
        summary.steps,
        t0.elapsed().as_secs_f64()
    );
    (errs, summary.steps)
}

#[test]
fn very_viscous_pipe_reaches_the_poiseuille_profile_at_r_over_dx_8() {
    let mut times = None;
    let (mirror, steps) = pipe("mirror", &mut times);
    println!("pass times (mirrored walls): {}", times.unwrap_or_default());
    let (ghost, _) = pipe("ghost", &mut None);
    let (zero, _) = pipe("zero", &mut None);
    assert_eq!(mirror.len(), 5);
    // 2 ms at the body-force limit 0.25 sqrt(h / |F|) = 4.4e-5 s: 48 steps (the explicit step's
    // viscous limit 0.125 h^2 / nu = 1.95e-9 s would take a million).
    assert_eq!(steps, 48);
    // Measured: L_inf 2.02 % at every frame with the mirrored wall velocity (the default),
    // 4.18 % with Adami's ghost velocity (the explicit step's start-up flow reaches 4.17 % at
    // t = 1 s on the same lattice), whose zero lies about 0.2 dx behind the surface, and
    // 16.55 % with zero wall velocity, which puts the no-slip wall further out still.
    for ((m, g), z) in mirror.iter().zip(&ghost).zip(&zero) {
        assert!(*m < 0.025, "mirrored walls: L_inf {m}");
        assert!(*g < 0.045, "ghost walls: L_inf {g}");
        assert!(*m < 0.6 * g, "mirrored walls {m} against ghost walls {g}");
        assert!(*z > 3.0 * g, "zero walls {z} against ghost walls {g}");
    }
    // Steady from the first frame on, while the particles move along the pipe.
    let spread = mirror
        .iter()
        .fold(0.0f64, |m, e| m.max((e - mirror[0]).abs()));
    println!(
        "mirrored walls: L_inf changes by at most {:.1e} of u_max over the frames",
        spread
    );
    assert!(spread < 1e-4, "{spread}");
}

/// A shear-thinning (Cross) melt, n = 0.3: the viscosity of each step is that of the velocity
/// the step starts from (its shear rate with the mirrored wall velocity), so the steps iterate
/// the viscosity to the steady profile, 4.4 times faster at the centre than the Newtonian one at
/// nu0.
#[test]
fn very_viscous_cross_pipe_reaches_its_steady_profile_at_r_over_dx_8() {
    let sc = scene("poiseuille_viscous_cross.json", &[]);
    let model = sc.material.viscosity;
    let newtonian = SteadyPipeFlow::new(R, &ViscosityModel::Newtonian { nu: model.nu(0.0) }, F);
    let cross = SteadyPipeFlow::new(R, &model, F);
    println!(
        "centre speed {:.4e} m/s, {:.2} times the Newtonian one at nu0",
        cross.centre(),
        cross.centre() / newtonian.centre()
    );
    let (errs, steps) = pipe_of("poiseuille_viscous_cross.json", &model, "mirror", &mut None);
    assert_eq!((errs.len(), steps), (5, 48));
    // Measured with the mirrored wall velocity, also in the shear rate (the particle taken at
    // least half a spacing from the wall there): L_inf 31.1 % of u_max after 3 steps, 7.73 %
    // after 6, 3.19 % after 13 and 3.14 % from then on (R/dx = 12 and 16: 1.80 % and 1.07 %).
    // With the shear rate from Adami's ghost velocity at the walls it was 4.81 % (0.74 % and
    // 1.36 %: not monotonic in the resolution; docs/method.md, section 20).
    let last = *errs.last().unwrap();
    assert!(last < 0.04, "L_inf {last}");
    assert!((errs[4] - errs[3]).abs() < 1e-3, "not steady: {errs:?}");
}

/// A solve that cannot reach its tolerance in `solver.max_iterations` stops the run with the
/// step, the iterations and the residual; the state before the step is kept and written, and
/// summary.json says "not_converged". The implicit scene's series.csv carries the solve
/// columns after the usual ones.
#[test]
fn a_solve_that_does_not_converge_stops_the_run_with_the_last_good_state() {
    let dir = std::env::temp_dir().join(format!("sprue-implicit-nc-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let sc = scene(
        "poiseuille_viscous.json",
        &[
            "dx=1.25e-4",
            "solver={\"kind\": \"implicit\", \"max_iterations\": 2}",
        ],
    );
    let opts = RunOptions {
        out_dir: Some(dir.clone()),
        progress: Progress::Quiet,
        ..Default::default()
    };
    let mut last_steps = u64::MAX;
    let err = run(sc, &opts, |sim: &Simulation| last_steps = sim.steps()).unwrap_err();
    println!("{err}");
    match err {
        SolverError::NotConverged {
            step,
            solve,
            iterations,
            residual,
            last_good_step,
            ..
        } => {
            assert_eq!(
                (step, solve, iterations, last_good_step),
                (1, "viscous", 2, 0)
            );
            assert!(residual > 1e-6, "{residual}");
        }
        other => panic!("expected NotConverged, got {other}"),
    }
    assert_eq!(last_steps, 0, "the frames saw only the initial state");
    let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&summary).unwrap();
    assert_eq!(json["status"], "not_converged");
    assert_eq!(json["steps"], 0);
    assert_eq!(json["implicit"]["viscous_solver"], "cg");
    // The initial frame and the last good state.
    assert!(dir.join("frames/frame_0001.vtu").exists());
    let series = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    let header = series.lines().next().unwrap();
    println!("{header}");
    assert!(header.starts_with(sprue::io::SERIES_COLUMNS));
    assert!(header.ends_with(
        "viscous_iterations_mean,viscous_iterations_max,viscous_residual_mean,\
         viscous_residual_max,pressure_iterations_mean,pressure_iterations_max,\
         pressure_residual_mean,pressure_residual_max"
    ));
    for line in series.lines() {
        assert_eq!(line.split(',').count(), 19, "{line}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// An explicit scene writes series.csv and summary.json as before: the eleven columns, no
/// implicit block.
#[test]
fn an_explicit_scene_writes_no_solve_columns() {
    let dir = std::env::temp_dir().join(format!("sprue-explicit-cols-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let sc: Scene = scene("poiseuille.json", &["t_end=0.01", "output.times=[0.01]"]);
    let opts = RunOptions {
        out_dir: Some(dir.clone()),
        progress: Progress::Quiet,
        ..Default::default()
    };
    run(sc, &opts, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let series = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    assert_eq!(series.lines().next().unwrap(), sprue::io::SERIES_COLUMNS);
    assert!(series.lines().all(|l| l.split(',').count() == 11));
    let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    assert!(!summary.contains("implicit"), "{summary}");
    let _ = std::fs::remove_dir_all(&dir);
}
