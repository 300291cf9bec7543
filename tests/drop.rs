//! The impacting drop of docs/cases.md, case 3, at a coarse resolution (D/dx = 10, to tU/D = 1): no
//! particle crosses the plate, the contact patch spreads past the drop's diameter, and it is
//! as wide along x as along y (the 3D result is axisymmetric), and the shear-thinning (Cross)
//! drop spreads wider than the Newtonian one; particle shifting keeps the particles from pairing.

// Casts from `Real` are no-ops in the f64 build, needed with sprue's f32 feature.
#![allow(clippy::unnecessary_cast)]

use sprue::Simulation;
use sprue_tests::scene;

/// Width of the contact patch along `axis`: the extent of the particles within 1.5 dx of the
/// plate, plus one spacing.
fn patch_width(sim: &Simulation, axis: usize, dx: f64) -> f64 {
    let f = sim.fluid();
    let near: Vec<f64> = f
        .pos
        .iter()
        .filter(|p| (p.z as f64) < 1.5 * dx)
        .map(|p| p[axis] as f64)
        .collect();
    if near.is_empty() {
        return 0.0;
    }
    near.iter().cloned().fold(f64::MIN, f64::max) - near.iter().cloned().fold(f64::MAX, f64::min)
        + dx
}

#[test]
fn drop_spreads_evenly_and_stays_above_the_plate() {
    let mut widths = Vec::new();
    for name in ["drop.json", "drop_cross.json"] {
        let sc = scene(name, &["dx=2e-3", "t_end=0.02"]);
        let dx = sc.geometry.dx as f64;
        let mut sim = Simulation::new(sc).unwrap_or_else(|e| panic!("{e}"));
        let n = sim.fluid().len();
        let mut lowest = f64::MAX;
        while sim.time() < 0.02 {
            sim.step(sprue::math::Real::MAX)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            let z = sim
                .fluid()
                .pos
                .iter()
                .map(|p| p.z as f64)
                .fold(f64::MAX, f64::min);
            lowest = lowest.min(z);
        }
        let (wx, wy) = (patch_width(&sim, 0, dx), patch_width(&sim, 1, dx));
        println!(
            "{name}: {n} particles, {} steps to t = {:.4} s: W_x/D = {:.3}, W_y/D = {:.3}, lowest particle z = {:.3e} m",
            sim.steps(),
            sim.time(),
            wx / 0.02,
            wy / 0.02,
            lowest
        );
        assert!(
            lowest > 0.0,
            "{name}: a particle crossed the plate (z = {lowest})"
        );
        assert!(
            wx > 0.02,
            "{name}: the patch {wx} m is not wider than the drop"
        );
        assert!(
            (wx - wy).abs() <= dx,
            "{name}: W_x = {wx} and W_y = {wy} differ by more than dx"
        );
        widths.push(wx);
    }
    // Measured 2.124 D (Cross) against 1.530 D (Newtonian) at tU/D = 1.
    assert!(
        widths[1] > widths[0] + 0.02 / 10.0,
        "the shear-thinning drop must spread wider: {widths:?}"
    );
}

/// The low-viscosity drop (nu = 4e-4, Re = 50) at D/dx = 10 within the stress sweep's 5 %
/// density bound: before particle shifting and the density re-initialisation, with walls that
/// may pull on the fluid its film spreading over the plate stopped the run (measured at
/// 11.2 ms); with the wall pressure clamped at zero (`walls.tension = false`) it ran to
/// tU/D = 2 (1,665 steps). With both in the scene it runs through either way (1,646 and 1,647
/// steps); the clamped run is asserted.
#[test]
fn clamping_wall_tension_keeps_the_re_50_drop_stable() {
    let run = |tension: bool| {
        let sc = scene(
            "drop.json",
            &[
                "dx=2e-3",
                "fluid.viscosity.nu=4e-4",
                "stability.max_density_error=0.05",
                &format!("walls.tension={tension}"),
            ],
        );
        let mut sim = Simulation::new(sc).unwrap_or_else(|e| panic!("{e}"));
        while sim.time() < 0.04 {
            if let Err(e) = sim.step(sprue::math::Real::MAX) {
                println!("walls.tension = {tension}: {e}");
                return Err(sim.time());
            }
        }
        println!(
            "walls.tension = {tension}: {} steps to t = {:.4} s",
            sim.steps(),
            sim.time()
        );
        Ok(sim.steps())
    };
    // For the record (not asserted: a better wall treatment may well make it run through).
    let pulling = run(true);
    println!("unclamped: {pulling:?}");
    let clamped = run(false);
    assert!(
        clamped.is_ok(),
        "the clamped run stopped at t = {clamped:?}"
    );
}

/// Particle shifting against pairing, in the Cross drop at D/dx = 20 after 10 ms (tU/D = 0.5).
/// With the quintic kernel at h = dx the pressure force of a pair peaks at 0.8 dx and fades at
/// contact, and in the drop most particles paired up: without shifting the Cross drop blew up
/// at 16 ms, its particles a few tenths of dx apart. Measured (this test, the scene's density
/// re-initialisation on): 928 particles of 4,224 with a neighbour within 0.6 dx without
/// shifting, 236 with A = 2.
#[test]
fn shifting_keeps_the_cross_drop_from_pairing_up() {
    let paired = |shifting: &str| {
        let sc = scene("drop_cross.json", &[shifting, "t_end=0.01"]);
        let dx = sc.geometry.dx as f64;
        let mut sim = Simulation::new(sc).unwrap_or_else(|e| panic!("{e}"));
        while sim.time() < 0.01 {
            sim.step(sprue::math::Real::MAX)
                .unwrap_or_else(|e| panic!("{shifting}: {e}"));
        }
        let pos = sprue_tests::fluid_positions(&sim);
        let close = (0..pos.len())
            .filter(|&a| {
                pos.iter().enumerate().any(|(b, q)| {
                    let d2: f64 = (0..3).map(|k| (pos[a][k] - q[k]).powi(2)).sum();
                    b != a && d2 < (0.6 * dx).powi(2)
                })
            })
            .count();
        println!(
            "{shifting}: {close} of {} particles with a neighbour within 0.6 dx at t = {:.4} s ({} steps)",
            pos.len(),
            sim.time(),
            sim.steps()
        );
        close
    };
    let (off, on) = (paired("shifting=0"), paired("shifting=2"));
    assert!(
        2 * on < off,
        "shifting must at least halve the paired particles: {on} against {off}"
    );
}
