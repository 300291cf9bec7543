//! The implicit step filling the thin plate mold (docs/cases.md, case 5) with the paper's
//! runny Cross melt (`molds/thin_plate_implicit.json`: nu0 = 1e-3 m^2/s, `nu0 dt / h^2`
//! about 0.25) for its first 30 ms, at dx = 0.5 mm: through the gate channel, where every
//! particle is within two spacings of a wall or the front, and into the plate.
//!
//! The increment form of the pressure solve blew up here at t = 2.5 ms (a pressure mode of the
//! approximate projection, growing with nothing viscous to damp it); the pressure form with the
//! density correction stopped at t = 21 ms without particle shifting and at 87 ms with it; all
//! measured (docs/method.md, section 20). With the pressure form, shifting and the density
//! correction as a displacement, the fastest melt stays under the inflow profile's peak,
//! 2.0 m/s, and the fill fraction follows the injected volume: 0.47 % under it at 30 ms (1.1 %
//! with the density correction one-sided in the steps whose pressure share is zero), against
//! 2.4 % with it left out, the melt drawing apart (4 % over it by 0.1 s); the
//! whole fill is within 0.9 % of the explicit step's fill times (`cargo xtask validate implicit
//! --case=thin_plate`).

// Casts from `Real` are no-ops in the f64 build, needed with sprue's f32 feature.
#![allow(clippy::unnecessary_cast)]

use sprue::particles::kind;
use sprue::run::{run, Progress, RunOptions};
use sprue::Simulation;
use sprue_tests::{inside_thin_plate, scene};

#[test]
fn runny_melt_fills_the_gate_channel_and_enters_the_plate() {
    let sc = scene(
        "thin_plate_implicit.json",
        &["t_end=0.03", "output.interval=0.005"],
    );
    let dx = sc.geometry.dx as f64;
    let opts = RunOptions {
        out_dir: None,
        progress: Progress::Quiet,
        ..Default::default()
    };
    let (mut fastest, mut leaked, mut front) = (0.0f64, 0usize, 0.0f64);
    let summary = run(sc, &opts, |sim| {
        let f = sim.fluid();
        for ((x, v), &k) in f.pos.iter().zip(&f.vel).zip(&f.kind) {
            if k != kind::FLUID {
                continue;
            }
            fastest = fastest.max(v.norm() as f64);
            front = front.max(x.x as f64);
            if !inside_thin_plate([x.x as f64, x.y as f64, x.z as f64], 0.5 * dx * 1e3) {
                leaked += 1;
            }
        }
    })
    .unwrap_or_else(|e| panic!("{e}"));
    let report = summary
        .fill
        .as_ref()
        .expect("a mold scene reports its fill");
    let fill = report.fill_fraction;
    // The injected melt's volume at rho0 = 1000 kg/m^3, as a fraction of the cavity's.
    let volume = report.injected_mass_kg / 1000.0 / report.cavity_volume_m3;
    println!(
        "t = {} s, {} steps: fastest melt {fastest:.4} m/s, front at x = {:.2} mm, fill fraction {fill:.4} against the injected volume {volume:.4} ({:+.2} %), {leaked} particles past the walls",
        summary.t_reached,
        summary.steps,
        front * 1e3,
        100.0 * (fill / volume - 1.0)
    );
    assert_eq!(summary.status, "completed");
    assert!(fastest <= 2.2, "melt faster than 1.1 x the inflow's peak");
    assert_eq!(leaked, 0, "melt outside the cavity by more than dx/2");
    // 1 m/s through the 8 mm^2 gate for 30 ms is 0.146 of the cavity; the front is well into
    // the plate (x = 0..40 mm).
    assert!(front > 5e-3, "the front did not reach 5 mm into the plate");
    assert!((0.10..0.2).contains(&fill), "fill fraction");
    assert!(
        (fill / volume - 1.0).abs() < 0.018,
        "the fill fraction departs from the injected volume by over 1.8 %: the melt draws apart or crowds"
    );
}

/// Which wall velocity a shear-thinning melt's shear rate takes is the scene's, decided once by
/// its viscous number `nu0 / (U h)`: the PP melt (1,440 here) takes the viscous solve's mirrored
/// one, summed over the step's lists after they are built; the paper's runny melt (2) the
/// velocity-gradient pass with Adami's ghost velocity, before them, as do ghost walls; a
/// Newtonian melt needs neither (docs/method.md, section 20).
#[test]
fn a_viscous_melt_takes_the_mirrored_shear_rate_and_a_runny_one_the_ghost() {
    let pipeline = |file: &str, set: &[&str]| {
        Simulation::new(scene(file, set))
            .unwrap_or_else(|e| panic!("{file}: {e}"))
            .pipeline()
            .to_string()
    };
    let pp = pipeline("thin_plate_pp.json", &[]);
    println!("PP melt: {pp}");
    assert!(pp.contains("neighbour list > shear rate >"), "{pp}");
    assert!(!pp.contains("velocity gradient"), "{pp}");
    let runny = pipeline("thin_plate_implicit.json", &[]);
    println!("paper's melt: {runny}");
    assert!(
        runny.contains("velocity gradient > neighbour list"),
        "{runny}"
    );
    assert!(!runny.contains("shear rate"), "{runny}");
    let ghost = pipeline("thin_plate_pp.json", &["walls.no_slip=\"ghost\""]);
    assert!(
        ghost.contains("velocity gradient > neighbour list"),
        "{ghost}"
    );
    assert!(!ghost.contains("shear rate"), "{ghost}");
    let newtonian = pipeline("strip.json", &["dx=5e-4"]);
    assert!(!newtonian.contains("shear rate") && !newtonian.contains("velocity gradient"));
}
