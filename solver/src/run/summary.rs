//! The summary of a finished run: `summary.json`'s figures of the simulation.

use crate::error::SolverError;
use crate::io::{ImplicitSummary, ParticleCounts, Summary};
use crate::math::{Real, REAL_NAME};
use crate::particles::kind;
use crate::Simulation;
use std::time::Duration;

/// The status a run ends with, as the summary and the checkpoint name it.
pub(super) fn status(failure: Option<&SolverError>) -> &'static str {
    match failure {
        None => "completed",
        Some(SolverError::NotConverged { .. }) => "not_converged",
        Some(SolverError::Interrupted { .. }) => "interrupted",
        Some(_) => "unstable",
    }
}

pub(super) fn summarise(
    sim: &Simulation,
    wall: Duration,
    step_time: Duration,
    t_end: Real,
    failure: Option<&SolverError>,
) -> Summary {
    let b = sim.boundary();
    let counts = ParticleCounts {
        fluid: sim.fluid().len(),
        wall: b.kind.iter().filter(|&&k| k == kind::WALL).count(),
        dummy: b.kind.iter().filter(|&&k| k == kind::DUMMY).count(),
    };
    let taking_part = (counts.fluid + sim.active_boundary()) as f64;
    let steps = sim.steps().max(1) as f64;
    let ns_step = step_time.as_secs_f64() * 1e9 / steps;
    let mean_neighbours = sim.mean_neighbours() as f64;
    Summary {
        schema: "sprue.summary/1",
        scene: sim.scene().name.clone(),
        status: status(failure),
        error: failure.map(|e| e.to_string()),
        steps: sim.steps(),
        t_end: t_end as f64,
        t_reached: sim.time() as f64,
        wall_time_s: wall.as_secs_f64(),
        step_time_s: step_time.as_secs_f64(),
        particles: counts,
        ns_per_particle_step: ns_step / taking_part.max(1.0),
        mean_neighbours,
        ns_per_neighbour: ns_step / (counts.fluid as f64 * mean_neighbours).max(1.0),
        threads: rayon::current_num_threads(),
        real: REAL_NAME,
        simd: crate::lanes::Simd::selected().name(),
        version: env!("CARGO_PKG_VERSION"),
        fill: None,
        implicit: sim.solve_log().map(|log| {
            let t = &log.total;
            ImplicitSummary {
                viscous_solver: log.viscous_solver.map_or("", |s| s.name()),
                viscous_iterations_total: t.viscous_iterations,
                viscous_iterations_mean: t.viscous_mean(),
                viscous_iterations_max: t.viscous_max,
                viscous_residual_max: t.viscous_residual_max,
                pressure_iterations_total: t.pressure_iterations,
                pressure_iterations_mean: t.pressure_mean(),
                pressure_iterations_max: t.pressure_max,
                pressure_residual_max: t.pressure_residual_max,
                neighbour_pairs: log.fluid_pairs + log.wall_pairs,
                density_iterations_total: t.density_iterations,
                coarse_iterations_total: t.coarse_iterations,
                aggregates: log.aggregates,
                density_fallbacks: log.density_fallbacks,
                wall_contacts: log.wall_contacts,
            }
        }),
    }
}
