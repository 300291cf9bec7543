//! The implicit step filling the film-gated strip (`molds/strip.json`: 60 x 10 x 2 mm, gated
//! over its x = 0 end face, a Newtonian melt of 1,000 Pa s at 0.1 m/s) at a coarse dx = 0.5 mm
//! (4 particles across the thickness) to t = 0.15 s, a quarter of the fill: the inflow buffer,
//! the free front at p = 0, the density correction and the fill map together; and the end of
//! the fill, from 90 % full; and the quarter fill with the shear-thinning PP melt of
//! `molds/strip_cross.json`.
//!
//! Behind the front the flow is duct flow, so the gate pressure grows as G x_front with
//! G = 12 mu Q / (W H^3 k) = 3.43e8 Pa/m (k = 0.874 for W/H = 5). At this resolution the
//! pressure is low: measured 0.79 G x_front at t = 0.15 s, where the discrete viscous operator
//! alone, on a lattice 4 particles across, would give 0.873 (docs/validation.md). The bounds
//! are set from those measurements.

// Casts from `Real` are no-ops in the f64 build, needed with sprue's f32 feature.
#![allow(clippy::unnecessary_cast)]

use sprue::material::ViscosityModel;
use sprue::particles::kind;
use sprue::reference::duct_pressure_gradient;
use sprue::run::{run, Progress, RunOptions};
use sprue_tests::scene;

/// Gate pressure over front position in duct flow, Pa/m.
const G: f64 = 12.0 * 1000.0 * (0.1 * 0.01 * 0.002) / (0.01 * 0.002 * 0.002 * 0.002 * 0.874);

/// What a quarter fill at dx = 0.5 mm leaves: the fill updates, the melt particles past a
/// wall, and the melt particles in x = 1..4 mm and in all, at the end.
struct QuarterFill {
    /// `(t, x_front = fill fraction x 60 mm, gate pressure)` of every fill update.
    rows: Vec<(f64, f64, f64)>,
    outside: usize,
    section: usize,
    fluid: usize,
    summary: sprue::io::Summary,
}

/// The strip of `file` at dx = 0.5 mm from empty to t = 0.15 s.
fn quarter_fill(file: &str) -> QuarterFill {
    let scene = scene(file, &["dx=5e-4", "t_end=0.15", "output.interval=0.05"]);
    let dir = std::env::temp_dir().join(format!(
        "sprue-{}-{}",
        file.trim_end_matches(".json"),
        std::process::id()
    ));
    let opts = RunOptions {
        out_dir: Some(dir.clone()),
        progress: Progress::Quiet,
        ..Default::default()
    };
    let (mut outside, mut section, mut fluid) = (0, 0, 0);
    let summary = run(scene, &opts, |sim| {
        let f = sim.fluid();
        (outside, section, fluid) = (0, 0, 0);
        for (x, &k) in f.pos.iter().zip(&f.kind) {
            if k != kind::FLUID {
                continue;
            }
            let (x, y, z) = (x.x as f64, x.y as f64, x.z as f64);
            fluid += 1;
            // Past the cavity's walls by more than a fifth of a spacing.
            if !(-1e-4..=2.1e-3).contains(&z) || y.abs() > 5.1e-3 || x > 60.1e-3 {
                outside += 1;
            }
            if (1e-3..4e-3).contains(&x) {
                section += 1;
            }
        }
    })
    .unwrap_or_else(|e| panic!("{e}"));
    let csv = std::fs::read_to_string(dir.join("fill.csv")).expect("fill.csv");
    let _ = std::fs::remove_dir_all(&dir);
    let rows = csv
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
            (c[0], c[1] * 0.06, c[4])
        })
        .collect();
    QuarterFill {
        rows,
        outside,
        section,
        fluid,
        summary,
    }
}

impl QuarterFill {
    /// The gate pressure over `g x_front` at the end, and its range past 5 mm.
    fn ratios(&self, g: f64) -> (f64, f64, f64) {
        let (lo, hi) = self
            .rows
            .iter()
            .filter(|r| r.1 > 5e-3)
            .map(|&(_, x, p)| p / (g * x))
            .fold((f64::MAX, f64::MIN), |(a, b), r| (a.min(r), b.max(r)));
        let (_, x_end, p_end) = *self.rows.last().unwrap();
        (p_end / (g * x_end), lo, hi)
    }

    /// Prints what a reader needs to set the bounds, and returns the front's error against
    /// the volume injected (`Q t / A = U t`) and the particles per mm of strip between x = 1
    /// and 4 mm against the lattice's 20 x 4 x 2.
    fn report(&self, label: &str, g: f64) -> (f64, f64) {
        let (t_end, x_end, p_end) = *self.rows.last().unwrap();
        let (ratio_end, lo, hi) = self.ratios(g);
        let front_err = x_end / (0.1 * t_end) - 1.0;
        let packing = self.section as f64 / 3.0 / 160.0;
        let implicit = self.summary.implicit.as_ref().unwrap();
        println!(
            "{label} at dx = 0.5 mm, t = {t_end:.4} s: x_front {:.2} mm ({:+.1} % against U t), \
             gate pressure {p_end:.4e} Pa = {ratio_end:.3} G x_front (G = {g:.4e} Pa/m; from \
             {lo:.3} to {hi:.3} past 5 mm); {} melt particles, {} through a wall, {packing:.3} \
             of the lattice's number per mm; {} steps, {:.0} pressure and {:.0} viscous \
             iterations a step",
            x_end * 1e3,
            100.0 * front_err,
            self.fluid,
            self.outside,
            self.summary.steps,
            implicit.pressure_iterations_mean,
            implicit.viscous_iterations_mean,
        );
        (front_err, packing)
    }
}

#[test]
fn strip_fills_with_a_gate_pressure_growing_with_the_front() {
    let fill = quarter_fill("strip.json");
    let (front_err, packing) = fill.report("Newtonian strip", G);
    let (ratio_end, lo, hi) = fill.ratios(G);
    assert_eq!(fill.outside, 0, "melt went through a wall");
    // Measured 1.042; the density correction keeps the packing.
    assert!((packing - 1.0).abs() < 0.06, "packing {packing}");
    // Measured -2.2 %.
    assert!(front_err.abs() < 0.05, "front {front_err}");
    // Measured 0.791 at the end, and within 0.711-0.793 past 5 mm: the pressure grows with
    // the front, low at this resolution (docs/validation.md says why); 0.61-0.66 when the
    // rotational update still counted the density correction's divergence as an error.
    assert!(
        (0.72..0.9).contains(&ratio_end),
        "gate pressure {ratio_end}"
    );
    assert!(hi - lo < 0.15, "ratio {lo}..{hi}");
}

/// The same with the shear-thinning PP melt of `molds/strip_cross.json` (Cross, eta0 = 541 Pa
/// s), against the duct flow solved for that melt on the strip's section: shear thinning
/// lowers the gate pressure to about a third of the zero-shear Newtonian melt's, and the
/// Cross viscosity of the implicit step (Picard within the viscous solve, the shear rate of
/// each particle) has to get that third right.
#[test]
fn strip_with_a_cross_melt_follows_the_cross_duct_flow() {
    let model = ViscosityModel::Cross {
        nu0: 0.7213,
        nu_inf: 1e-4,
        k: 0.01438,
        m: 0.7105,
    };
    let g = 750.0 * duct_pressure_gradient(&model, 0.01, 0.002, 0.1);
    let fill = quarter_fill("strip_cross.json");
    let (front_err, packing) = fill.report("Cross strip", g);
    let (ratio_end, lo, hi) = fill.ratios(g);
    assert_eq!(fill.outside, 0, "melt went through a wall");
    assert!((packing - 1.0).abs() < 0.06, "packing {packing}");
    assert!(front_err.abs() < 0.05, "front {front_err}");
    // Measured 0.959 at the end (14.4 mm), 0.880-0.959 past 5 mm; the Newtonian melt gets
    // 0.79 of its own G at this resolution (docs/validation.md compares the two).
    assert!(
        (0.92..1.02).contains(&ratio_end),
        "gate pressure {ratio_end}"
    );
    assert!(hi - lo < 0.15, "ratio {lo}..{hi}");
}

/// The end of the fill: the strip at dx = 0.5 mm, 90 % full of melt at rest at the start (to
/// x = 54 mm), filled through the gate until the front has met the end wall. As the last
/// surface particles reach the walls the pressure equation keeps its compressibility term
/// `dp / (K dt^2)`, so it stays regular: the run ends "filled", at the time the last 6 mm of
/// volume take at the gate's flow rate, and the wall contact keeps the melt where the front
/// rolls onto the walls.
#[test]
fn strip_fills_to_its_end_wall() {
    let scene = scene(
        "strip.json",
        &[
            "dx=5e-4",
            r#"initial={"box":{"min":[-0.001,-0.006,-0.001],"max":[0.054,0.006,0.003]}}"#,
            "output.interval=0.02",
        ],
    );
    let dir = std::env::temp_dir().join(format!("sprue-strip-end-{}", std::process::id()));
    let opts = RunOptions {
        out_dir: Some(dir.clone()),
        progress: Progress::Quiet,
        ..Default::default()
    };
    // The deepest a melt particle has been past a wall's surface over the frames, m.
    let mut deepest = 0.0f64;
    let summary = run(scene, &opts, |sim| {
        let f = sim.fluid();
        for (x, &k) in f.pos.iter().zip(&f.kind) {
            if k == kind::FLUID {
                let (x, y, z) = (x.x as f64, x.y as f64, x.z as f64);
                let past = (-z).max(z - 2e-3).max(y.abs() - 5e-3).max(x - 60e-3);
                deepest = deepest.max(past);
            }
        }
    })
    .unwrap_or_else(|e| panic!("{e}"));
    let csv = std::fs::read_to_string(dir.join("fill.csv")).expect("fill.csv");
    let _ = std::fs::remove_dir_all(&dir);
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let fill = summary.fill.as_ref().expect("a fill summary");
    let t_fill = fill.fill_time_s.expect("filled");
    // The last 6 mm of the strip at U = 0.1 m/s.
    let expected = 0.006 / 0.1;
    let p_end = last[4];
    println!(
        "strip end of fill at dx = 0.5 mm: {}, fill fraction {:.4} at t = {t_fill:.4} s (the \
         volume's {expected:.3} s, {:+.1} %); gate pressure {p_end:.4e} Pa = {:.3} G x 60 mm, \
         the largest {:.4e} Pa; melt at most {:.3} mm past a wall's surface; {} steps, {:.0} \
         pressure iterations a step, the most {}",
        summary.status,
        fill.fill_fraction,
        100.0 * (t_fill / expected - 1.0),
        p_end / (G * 0.06),
        last[5],
        deepest * 1e3,
        summary.steps,
        summary.implicit.as_ref().unwrap().pressure_iterations_mean,
        summary.implicit.as_ref().unwrap().pressure_iterations_max,
    );
    assert_eq!(summary.status, "completed");
    assert!(!fill.short_shot);
    // Measured -0.5 % (+1.5 % when the run still sampled the fill only every interval and
    // stopped up to one later; -4.8 % with Adami's ghost wall velocity).
    assert!(
        (t_fill / expected - 1.0).abs() < 0.03,
        "fill time {t_fill} s"
    );
    // Measured 0.658 G x 60 mm at the step that fills the cavity, the same with Jacobi and
    // with the two-level preconditioner, the largest pressure 1.02 times the gate's. The melt
    // starts at rest and builds the flow's pressure up over the test (0.09 at 25 ms, 0.28 at
    // 51 ms); the last 5 ms, as the front closes on the end wall, take it from 0.28 to 0.66.
    // Seven steps later, where the run stopped when it sampled the fill only every interval,
    // it was 0.844: the melt packing against the last air. 0.482 at the later stop when the
    // density part of the pressure increment was kept out of the pressure.
    let ratio = p_end / (G * 0.06);
    assert!((0.58..0.75).contains(&ratio), "gate pressure {ratio}");
    assert!(last[5] < 1.5 * p_end, "largest pressure {}", last[5]);
    // Measured 0.112 mm (0.088 mm at the later stop; 0.193 mm when the rotational update still counted the density
    // correction's divergence, 0.239 mm with Adami's ghost wall velocity, 0.576 mm without the
    // wall contact): the wall contact keeps each particle half a spacing from every wall
    // particle, which still leaves room in the gaps between the wall particles
    // (docs/method.md, section 20).
    assert!(deepest < 0.15e-3, "melt {deepest} m past a wall");
}
