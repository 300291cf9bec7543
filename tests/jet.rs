//! The round jet of CASES.md case 4 at a coarse resolution (D/dx = 4, the Re = 2 jet, to
//! t = 0.2 s): the nozzle injects exactly the mass it releases, the jet reaches the plate in
//! about the free-fall time, and it does not buckle (the largest centroid offset of a
//! D/2-thick slice from the nozzle axis stays below CASES.md's threshold of 0.5 D).

// Casts from `Real` are no-ops in the f64 build, needed with sprue's f32 feature.
#![allow(clippy::unnecessary_cast)]

use sprue::particles::kind;
use sprue::Simulation;
use sprue_tests::scene;

const D: f64 = 0.01;

/// Largest horizontal offset over D of a slice's centroid from the nozzle axis, between
/// 1.5 D above the plate and 1 D below the nozzle (CASES.md's buckling measure).
fn buckling_measure(sim: &Simulation) -> f64 {
    let (axis, _) = sim.gate().expect("a nozzle");
    let mut slices = vec![(0.0f64, 0.0f64, 0usize); 11];
    let f = sim.fluid();
    for (p, &k) in f.pos.iter().zip(&f.kind) {
        let z = p.z as f64;
        if k == kind::FLUID && (1.5 * D..7.0 * D).contains(&z) {
            let s = &mut slices[((z - 1.5 * D) / (0.5 * D)) as usize];
            s.0 += p.x as f64 - axis.x as f64;
            s.1 += p.y as f64 - axis.y as f64;
            s.2 += 1;
        }
    }
    slices
        .iter()
        .filter(|s| s.2 > 0)
        .map(|s| (s.0 / s.2 as f64).hypot(s.1 / s.2 as f64) / D)
        .fold(0.0, f64::max)
}

#[test]
fn jet_reaches_the_plate_straight_with_the_mass_it_released() {
    let sc = scene("jet_buckling_re2.json", &["dx=2.5e-3", "t_end=0.2"]);
    let mut sim = Simulation::new(sc).unwrap_or_else(|e| panic!("{e}"));
    let (mut lowest, mut reached_at, mut worst) = (f64::MAX, None, 0.0f64);
    while sim.time() < 0.2 {
        sim.step(sprue::math::Real::MAX)
            .unwrap_or_else(|e| panic!("{e}"));
        if sim.steps().is_multiple_of(50) {
            let f = sim.fluid();
            let z = (0..f.len())
                .filter(|&i| f.kind[i] == kind::FLUID)
                .map(|i| f.pos[i].z as f64)
                .fold(f64::MAX, f64::min);
            lowest = lowest.min(z);
            if reached_at.is_none() && lowest < 2.5e-3 {
                reached_at = Some(sim.time() as f64);
            }
            worst = worst.max(buckling_measure(&sim));
        }
    }
    let m = sim.fluid().mass.first().map_or(0.0, |&m| m as f64);
    let released = sim.released() as f64 * m;
    let melt = sim.melt_mass();
    println!(
        "jet Re 2, D/dx = 4: {} steps to t = {:.3} s, {} released, melt {melt:.6e} kg against released {released:.6e} kg, reached the plate at {reached_at:?} s, largest centroid offset {worst:.3} D",
        sim.steps(),
        sim.time(),
        sim.released()
    );
    assert!(released > 0.0);
    assert!(
        (melt - released).abs() <= 1e-9 * released,
        "melt {melt} against released {released}"
    );
    // Free fall from 0.5 m/s over 8 D takes 0.107 s; viscous drag only slows it.
    let t = reached_at.expect("the jet reached the plate");
    assert!((0.09..0.2).contains(&t), "reached the plate at {t} s");
    // Measured 0.314 D here (a coarse jet's slices hold few particles); 0.5 D is buckling.
    assert!(worst < 0.5, "the Re = 2 jet buckled: {worst:.3} D");
}
