//! The implicit step in a closed cube mold (an OBJ written here, 10 mm, in mm) full of a very
//! viscous fluid (nu = 1 m^2/s) under gravity: the pressure equation with Neumann walls builds
//! the hydrostatic pressure, rho g (H - dx) between the bottom and top particle layers, and the
//! fluid comes to rest. The rotational pressure correction is what builds it at this viscosity.

// Casts from `Real` are no-ops in the f64 build, needed with sprue's f32 feature.
#![allow(clippy::unnecessary_cast)]

use sprue::run::{run, Progress, RunOptions};
use sprue::Scene;

const CUBE_OBJ: &str = "\
v 0 0 0\nv 10 0 0\nv 10 10 0\nv 0 10 0\nv 0 0 10\nv 10 0 10\nv 10 10 10\nv 0 10 10
f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 3 4 8\nf 3 8 7\nf 2 3 7\nf 2 7 6\nf 1 5 8\nf 1 8 4
";

const SCENE: &str = r#"{
  "name": "hydrostatic_box_implicit",
  "dx": 1.0e-3,
  "t_end": 0.1,
  "geometry": { "kind": "mesh", "file": "cube.obj", "scale": 1.0e-3 },
  "fluid": { "rho0": 1000.0, "viscosity": { "model": "newtonian", "nu": 1.0 } },
  "eos": { "kind": "linear", "c": 1.0 },
  "body_force": [0.0, 0.0, -9.81],
  "momentum": { "pressure": "consistent" },
  "solver": "implicit",
  "output": { "times": [0.01, 0.05, 0.1] }
}"#;

/// Runs the cube with the overrides: (bottom-top pressure difference, Pa; largest speed, m/s;
/// steps; particles outside the cube) at the end.
fn cube(overrides: &[&str]) -> (f64, f64, u64, usize) {
    let dir = std::env::temp_dir().join(format!(
        "sprue-hydro-implicit-{}-{}",
        std::process::id(),
        overrides.len()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("cube.obj"), CUBE_OBJ).unwrap();
    std::fs::write(dir.join("scene.json"), SCENE).unwrap();
    let ov: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let scene = Scene::load(&dir.join("scene.json"), &ov).unwrap_or_else(|e| panic!("{e}"));
    let mut last = (0.0, 0.0, 0, 0);
    let opts = RunOptions {
        out_dir: None,
        progress: Progress::Quiet,
        ..Default::default()
    };
    run(scene, &opts, |sim| {
        let f = sim.fluid();
        let p = sim.carried_pressure().expect("an implicit scene");
        let layer = |z: f64| -> f64 {
            let v: Vec<f64> = f
                .pos
                .iter()
                .zip(p)
                .filter(|(x, _)| (x.z as f64 - z).abs() < 1e-4)
                .map(|(_, &p)| p as f64)
                .collect();
            v.iter().sum::<f64>() / v.len() as f64
        };
        let outside = f
            .pos
            .iter()
            .filter(|p| p.iter().any(|&c| !(-1e-4..=0.0101).contains(&(c as f64))))
            .count();
        let log = sim.solve_log().expect("an implicit scene");
        last = (layer(0.5e-3) - layer(9.5e-3), sim.stats().v_max as f64, sim.steps(), outside);
        println!(
            "{overrides:?} t = {:.3} s, step {}: bottom-top {:.3} Pa, v_max {:.3e} m/s; viscous iterations {:.1} (max {}), pressure {:.1} (max {})",
            sim.time(),
            sim.steps(),
            last.0,
            last.1,
            log.frame.viscous_mean(),
            log.frame.viscous_max,
            log.frame.pressure_mean(),
            log.frame.pressure_max
        );
    })
    .unwrap_or_else(|e| panic!("{e}"));
    let _ = std::fs::remove_dir_all(&dir);
    last
}

#[test]
fn closed_cube_builds_the_hydrostatic_pressure() {
    let want = 1000.0 * 9.81 * 9e-3;
    let (dp, vmax, steps, outside) = cube(&[]);
    println!("rotational, ghost walls: {dp:.2} Pa against rho g (H - dx) = {want:.2} Pa, v_max {vmax:.2e} m/s after {steps} steps");
    assert_eq!(steps, 40, "0.25 sqrt(h / g) = 2.5e-3 s");
    assert_eq!(outside, 0);
    // Measured: 85.93 Pa (2.7 % low, still rising by about 4 % of the gap a step), v_max
    // 4.7e-7 m/s.
    assert!((dp / want - 1.0).abs() < 0.04, "{dp}");
    assert!(vmax < 1e-6, "{vmax}");
    // Without the rotational correction the increment equation alone builds the pressure at
    // about 1 / (nu dt k^2) of the gap a step: 2.80 Pa after 40 steps, the fluid still sinking
    // at 2.4e-5 m/s.
    let (dp_inc, vmax_inc, _, _) =
        cube(&["solver={\"kind\": \"implicit\", \"rotational\": false}"]);
    println!("incremental only: {dp_inc:.2} Pa, v_max {vmax_inc:.2e} m/s");
    assert!(
        dp_inc < 0.1 * want && vmax_inc > 10.0 * vmax,
        "{dp_inc} {vmax_inc}"
    );
}
