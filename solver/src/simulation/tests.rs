//! A field declared once survives what moves particles around: the test-only passive scalar
//! of [`FluidSet`] through sorts, inflow releases and a checkpoint resume, in both schemes.

use super::Simulation;
use crate::particles::FluidSet;
use crate::Scene;

fn scene(file: &str, set: &[&str]) -> Scene {
    Scene::mold(file, set)
}

/// The tracer of each particle is its id at the start, 0 for particles seeded since.
fn check(f: &FluidSet, first_seeded: u32) -> usize {
    assert_eq!(f.tracer.len(), f.len(), "the tracer has the melt's length");
    for i in 0..f.len() {
        let want = if f.id[i] < first_seeded {
            f.id[i] as f64
        } else {
            0.0
        };
        assert_eq!(
            f.tracer[i] as f64, want,
            "particle {} at index {i}",
            f.id[i]
        );
    }
    f.id.iter().filter(|&&id| id >= first_seeded).count()
}

fn run(file: &str, set: &[&str], steps: usize) {
    let mut sim = Simulation::new(scene(file, set)).unwrap_or_else(|e| panic!("{e}"));
    let f = &mut sim.core.fluid;
    f.tracer = f.id.iter().map(|&id| id as _).collect();
    let first_seeded = sim.core.next_id;
    let ids = sim.core.fluid.id.clone();
    for _ in 0..steps {
        sim.step(Real::MAX).unwrap_or_else(|e| panic!("{e}"));
    }
    let seeded = check(&sim.core.fluid, first_seeded);
    assert_ne!(sim.core.fluid.id, ids, "{file}: the sort moved particles");
    assert!(seeded > 0, "{file}: the gate released particles");
    // Through a checkpoint's bytes onto a simulation built anew from the scene.
    let bytes = postcard::to_stdvec(&sim.snapshot()).expect("a snapshot serialises");
    let mut resumed = Simulation::new(scene(file, set)).unwrap_or_else(|e| panic!("{e}"));
    let snap = postcard::from_bytes(&bytes).expect("a snapshot reads back");
    resumed
        .restore(snap, false)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(resumed.core.fluid.tracer, sim.core.fluid.tracer);
    for _ in 0..steps {
        sim.step(Real::MAX).unwrap_or_else(|e| panic!("{e}"));
        resumed.step(Real::MAX).unwrap_or_else(|e| panic!("{e}"));
    }
    assert_eq!(resumed.core.fluid.tracer, sim.core.fluid.tracer, "{file}");
    let seeded = check(&resumed.core.fluid, first_seeded);
    println!(
        "{file}: {} particles, {seeded} seeded since the start",
        resumed.fluid().len()
    );
}

use crate::math::Real;

#[test]
fn a_declared_field_survives_sorts_releases_and_a_resume_in_the_explicit_step() {
    run("thin_plate.json", &[], 150);
}

#[test]
fn a_declared_field_survives_sorts_releases_and_a_resume_in_the_implicit_step() {
    run("strip.json", &[], 20);
}
