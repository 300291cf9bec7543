//! A free sphere of fluid in a box (geometry `box`, `initial: {"sphere": ...}`), no gravity,
//! given a uniform initial velocity (`initial_velocity.value`): away from the walls nothing
//! acts on it, so its centre of mass moves at that velocity, its momentum and mass are
//! conserved and it keeps its shape. The first of the free-surface cases' building blocks.

// Casts from `Real` are no-ops in the f64 build, needed with sprue's f32 feature.
#![allow(clippy::unnecessary_cast)]

use sprue::{Scene, Simulation};

const SCENE: &str = r#"{
  "name": "free_drop",
  "dx": 1.0e-3,
  "t_end": 0.02,
  "geometry": { "kind": "box", "min": [-0.02, -0.02, -0.02], "max": [0.03, 0.02, 0.02] },
  "initial": { "sphere": { "centre": [0.0, 0.0, 0.0], "radius": 0.005 } },
  "initial_velocity": { "value": [0.2, 0.0, 0.0] },
  "fluid": { "rho0": 1000.0, "viscosity": { "model": "newtonian", "nu": 1.0e-4 } },
  "eos": { "kind": "linear", "c": 5.0 },
  "output": { "times": [0.02] }
}"#;

#[test]
fn free_sphere_translates_at_its_initial_velocity() {
    let scene = Scene::from_json(SCENE, "free_drop (test)", &[]).unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Simulation::new(scene).unwrap_or_else(|e| panic!("{e}"));
    let n = sim.fluid().len();
    // Lattice nodes within 5 mm of the centre at dx = 1 mm: about 4/3 pi 5^3 = 524.
    assert!((450..600).contains(&n), "{n} particles in the sphere");
    let centre = |sim: &Simulation| {
        let f = sim.fluid();
        f.pos.iter().fold(sprue::math::Vec3::zeros(), |s, p| s + p) / f.len() as sprue::math::Real
    };
    let c0 = centre(&sim);
    while sim.time() < 0.02 {
        sim.step(sprue::math::Real::MAX)
            .unwrap_or_else(|e| panic!("{e}"));
    }
    let f = sim.fluid();
    let t = sim.time() as f64;
    let c1 = centre(&sim);
    let momentum: f64 = f
        .vel
        .iter()
        .zip(&f.mass)
        .map(|(v, &m)| (v.x * m) as f64)
        .sum();
    let mass: f64 = f.mass.iter().map(|&m| m as f64).sum();
    let drift = ((c1.x - c0.x) as f64 - 0.2 * t) / (0.2 * t);
    let radius = f
        .pos
        .iter()
        .map(|p| (p - c1).norm() as f64)
        .fold(0.0, f64::max);
    println!(
        "{n} particles, t = {t:.4} s: centre moved {:.4e} m (0.2 t = {:.4e}, {:+.2e} relative), mean u {:.5} m/s, outermost particle at {:.3} mm from the centre",
        (c1.x - c0.x) as f64,
        0.2 * t,
        drift,
        momentum / mass,
        radius * 1e3
    );
    assert_eq!(f.len(), n, "particle count");
    assert!(drift.abs() < 1e-6, "centre of mass drift {drift:e}");
    assert!((momentum / mass - 0.2).abs() < 1e-9, "momentum");
    // A surface particle's distance was at most 5 mm; the drop relaxes but stays a drop.
    assert!(radius < 5.5e-3, "the sphere spread to {radius} m");
}
