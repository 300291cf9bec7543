//! The dam break of docs/cases.md, case 7, at the CI size (dx = 0.017 m, 16,848 water particles), for
//! its first 0.15 s: the tank mesh with its pillar tunnel loads, the water stays in the tank,
//! and the surge runs along the floor at about the shallow-water speed 2 sqrt(g h0) that a dam
//! break's front approaches (h0 = 0.3 m: 3.43 m/s; Ritter's ideal front, friction lowers it).

// Casts from `Real` are no-ops in the f64 build, needed with sprue's f32 feature.
#![allow(clippy::unnecessary_cast)]

use sprue::Simulation;
use sprue_tests::scene;

#[test]
fn dam_break_surge_runs_along_the_floor_inside_the_tank() {
    let sc = scene("dam_break.json", &["t_end=0.15"]);
    let dx = sc.geometry.dx as f64;
    let mut sim = Simulation::new(sc).unwrap_or_else(|e| panic!("{e}"));
    let n = sim.fluid().len();
    let front = |sim: &Simulation| {
        sim.fluid()
            .pos
            .iter()
            .filter(|p| (p.z as f64) < 2.0 * dx)
            .map(|p| p.x as f64)
            .fold(0.0, f64::max)
    };
    let x0 = front(&sim);
    let mut samples = vec![(0.0, x0)];
    while sim.time() < 0.15 {
        sim.step(sprue::math::Real::MAX)
            .unwrap_or_else(|e| panic!("{e}"));
        if sim.steps().is_multiple_of(200) {
            samples.push((sim.time() as f64, front(&sim)));
        }
    }
    let (t, x1) = (sim.time() as f64, front(&sim));
    let speed = (x1 - x0) / t;
    println!(
        "{n} particles, {} steps: front {x0:.3} m -> {x1:.3} m in {t:.3} s, mean speed {speed:.2} m/s (2 sqrt(g h0) = 3.43); samples {samples:?}",
        sim.steps()
    );
    let f = sim.fluid();
    assert_eq!(f.len(), n);
    assert!(f.pos.iter().all(|p| {
        let (x, y, z) = (p.x as f64, p.y as f64, p.z as f64);
        (0.0..=1.6).contains(&x) && (0.0..=0.67).contains(&y) && (0.0..=0.45).contains(&z)
    }));
    assert!(
        (1.0..=3.6).contains(&speed),
        "the surge front moved at {speed} m/s"
    );
}
