//! sprue: weakly-compressible SPH for a shear-thinning melt filling an injection mold.
//!
//! The method is that of Xu, Ouyang, Yang & Liu (CMAME 256, 2013): continuity density, a
//! quadratic or linear equation of state, the quintic spline kernel, the Cross viscosity model
//! and fixed wall and dummy particle layers generated once from the mold geometry.
//!
//! Data flows one way: [`scene`] (what to run) -> the mesher (particles) -> [`Simulation`]
//! (steps) -> [`io`] (frames, series, summary). [`run::run`] drives a whole scene.
//!
//! Features: `cli` (default) the `sprue` binary's command line and progress bar, `svg`
//! (default, implied by `cli`) the pictures a filling run writes, `f32` single precision. With
//! `default-features = false` the crate is the solver alone: no clap, anyhow, indicatif or
//! plotters; a run then writes every data file and no picture.
#![warn(missing_docs)]
// Casts between `Real` and f64 are no-ops in the default f64 build but needed with `--features f32`.
#![allow(clippy::unnecessary_cast)]

pub mod checkpoint;
#[cfg(feature = "cli")]
pub mod cli;
mod columns;
pub mod error;
pub mod fill;
pub mod forms;
pub mod integrate;
pub mod io;
pub mod kernel;
pub mod krylov;
pub mod lanes;
pub mod material;
pub mod math;
#[cfg(feature = "cli")]
mod mesh_command;
pub mod neighbors;
mod output;
mod parallel;
pub mod particles;
pub mod passes;
pub mod probes;
pub mod progress;
#[cfg(feature = "cli")]
mod progress_bar;
pub mod reference;
#[cfg(feature = "svg")]
pub mod render;
pub mod run;
pub mod scene;
mod simulation;
pub mod timestep;
pub mod two_level;

pub use error::SolverError;
pub use scene::Scene;
pub use simulation::{
    PairParams, PassTimes, Pipeline, Simulation, Snapshot, SolveFigures, SolveLog, Totals,
    ViscousSolver,
};
