//! `summary.json`: the run's outcome, in a stable schema for scripts (see docs/outputs.md).

use super::{write_atomic, OutputError};
use serde::Serialize;
use std::path::Path;

/// Particle counts by kind.
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct ParticleCounts {
    /// Fluid particles.
    pub fluid: usize,
    /// Wall particles (first boundary layer).
    pub wall: usize,
    /// Dummy particles (deeper boundary layers).
    pub dummy: usize,
}

/// Schema `sprue.summary/1`.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Always `"sprue.summary/1"`.
    pub schema: &'static str,
    /// Scene name.
    pub scene: String,
    /// `"completed"` or `"unstable"`.
    pub status: &'static str,
    /// The error message of an unstable run.
    pub error: Option<String>,
    /// Steps taken.
    pub steps: u64,
    /// End time asked for, s.
    pub t_end: f64,
    /// Simulated time reached, s.
    pub t_reached: f64,
    /// Wall-clock time of the whole run (set-up and output included), s.
    pub wall_time_s: f64,
    /// Wall-clock time of the step loop alone, s.
    pub step_time_s: f64,
    /// Particle counts by kind.
    pub particles: ParticleCounts,
    /// Step-loop time per step per particle that took part (fluid plus boundary particles with
    /// fluid in their support), ns.
    pub ns_per_particle_step: f64,
    /// Mean neighbours per fluid particle within the kernel support (fluid and boundary).
    pub mean_neighbours: f64,
    /// Step-loop time per step per neighbour pair of the fluid, ns.
    pub ns_per_neighbour: f64,
    /// Threads of the step loop.
    pub threads: usize,
    /// Floating-point type of the solver (`f64` or `f32`).
    pub real: &'static str,
    /// SIMD copy of the pair loops that ran (`avx2` or `baseline`; `SPRUE_SIMD=baseline` forces
    /// the baseline).
    pub simd: &'static str,
    /// sprue's version.
    pub version: &'static str,
    /// Filling figures (filling scenes only).
    pub fill: Option<FillSummary>,
    /// The implicit step's solves (implicit scenes only; absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub implicit: Option<ImplicitSummary>,
}

/// The implicit part of the summary: the solves over the whole run.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ImplicitSummary {
    /// `"cg"` (zero wall velocity) or `"bicgstab"` (ghost wall velocity).
    pub viscous_solver: &'static str,
    /// Viscous solve: iterations over the run, mean and most per step.
    pub viscous_iterations_total: u64,
    /// Mean iterations of a viscous solve.
    pub viscous_iterations_mean: f64,
    /// The most iterations of one viscous solve.
    pub viscous_iterations_max: u32,
    /// The largest final relative residual of a viscous solve.
    pub viscous_residual_max: f64,
    /// Pressure solve: iterations over the run.
    pub pressure_iterations_total: u64,
    /// Mean iterations of a pressure solve.
    pub pressure_iterations_mean: f64,
    /// The most iterations of one pressure solve.
    pub pressure_iterations_max: u32,
    /// The largest final relative residual of a pressure solve.
    pub pressure_residual_max: f64,
    /// Fluid-fluid and fluid-wall pairs of the last step's neighbour list.
    pub neighbour_pairs: usize,
    /// Iterations of the solves that keep the density correction out of the pressure (free
    /// surface), over the run.
    pub density_iterations_total: u64,
    /// Iterations of the coarse solves of the pressure solves' two-level preconditioner, over
    /// the run (0 with Jacobi alone).
    pub coarse_iterations_total: u64,
    /// Aggregates of the two-level preconditioner's coarse level in the last step.
    pub aggregates: usize,
    /// Steps whose pressure kept the density correction (that solve did not converge).
    pub density_fallbacks: u64,
    /// Particles put back on a wall's surface after an advection, over the run.
    pub wall_contacts: u64,
}

/// The filling part of the summary.
#[derive(Clone, Debug, Serialize)]
pub struct FillSummary {
    /// Time at which the fill fraction reached the scene's full fraction (99.5 % by default), s;
    /// null for a short shot.
    pub fill_time_s: Option<f64>,
    /// Cavity volume over flow rate (lattice volume / (U A)), s.
    pub expected_fill_time_s: f64,
    /// Whether the cavity did not fill.
    pub short_shot: bool,
    /// Fraction of the cavity nodes filled at the end.
    pub fill_fraction: f64,
    /// 1 - fill_fraction.
    pub unfilled_fraction: f64,
    /// Centre of the largest connected unfilled region, m (null when all filled).
    pub largest_unfilled_centre: Option<[f64; 3]>,
    /// That region's share of the cavity nodes.
    pub largest_unfilled_fraction: f64,
    /// Mass released into the cavity through the gate, kg.
    pub injected_mass_kg: f64,
    /// Cavity volume on the lattice, m^3.
    pub cavity_volume_m3: f64,
}

impl Summary {
    /// Writes the summary as pretty JSON, atomically.
    pub fn write(&self, path: &Path) -> Result<(), OutputError> {
        let text = serde_json::to_string_pretty(self).expect("a summary always serialises");
        write_atomic(path, format!("{text}\n").as_bytes())
    }
}
