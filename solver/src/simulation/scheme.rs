//! The interface every time integrator implements: its plan, its step, its time step, its
//! per-particle columns, what it carries into a checkpoint and what it reports.
//!
//! A scheme owns its passes and its state; the shared stages ([`super::core::Core`]) never ask
//! which scheme runs. A third scheme is a folder beside `explicit/` and `implicit/` with a type
//! that implements [`Scheme`], and one arm in [`super::setup`] that builds it.

use super::core::Core;
use super::solve_log::SolveLog;
use crate::error::SolverError;
use crate::math::Real;
use crate::timestep::Limit;
use std::time::Duration;

/// One time integrator (see the module's documentation). Dispatched once per step, never per
/// particle or pair.
pub(crate) trait Scheme: Send + Sync {
    /// `"explicit"` or `"implicit"`, as the scene names it.
    fn name(&self) -> &'static str;
    /// The names of the passes of its step, in order (`sprue check` prints them).
    fn pass_names(&self) -> Vec<&'static str>;
    /// Wall time spent in each pass so far, in the order of [`Self::pass_names`].
    fn pass_times(&self) -> &[Duration];
    /// What it prints in `sprue check` beside the pipeline: its settings and the choices it
    /// made from them, one `(label, text)` line each.
    fn describe(&self) -> Vec<(&'static str, String)>;
    /// Before the first step: the initial rates, with the state just built.
    fn start(&mut self, core: &mut Core) -> Result<(), SolverError>;
    /// One step of length `dt` from the committed state to the next. On a failed step the
    /// committed state is the one before it.
    fn step(&mut self, core: &mut Core, dt: Real) -> Result<(), SolverError>;
    /// The next time step and what limits it, from the state just committed.
    fn next_dt(&self, core: &Core) -> (Real, Limit);
    /// Its per-particle columns, which the sort, an inflow release and a resume go through.
    fn columns(&mut self) -> &mut dyn crate::columns::Columns;
    /// Sizes its columns for `n` particles after a checkpoint is read.
    fn fit(&mut self, n: usize);
    /// Whether its step keeps the shear rate and viscosity up to date (otherwise output asks
    /// the core to work them out from the committed state).
    fn keeps_shear_rate(&self) -> bool;
    /// Whether it carries the pressure in [`Core`]'s `fields.p` (the implicit step) rather than
    /// deriving it from the density through the equation of state.
    fn carries_pressure(&self) -> bool;
    /// What a checkpoint keeps of it, as bytes it reads back in [`Self::restore`].
    fn carry(&self) -> Vec<u8>;
    /// Takes back what [`Self::carry`] kept.
    fn restore(&mut self, bytes: &[u8], n: usize) -> Result<(), String>;
    /// Heap memory of its own state, bytes.
    fn bytes(&self) -> usize;
    /// The implicit solves' figures (None: the scheme solves nothing).
    fn solve_log(&self) -> Option<&SolveLog> {
        None
    }
    /// Starts a new window of per-frame figures.
    fn start_frame_window(&mut self) {}
    /// Turns off the savings of a per-scene plan, for benchmarks that measure them (see
    /// [`crate::Simulation::without_savings`]); a scheme without such savings ignores it.
    fn without_savings(&mut self, _core: &mut Core, _shear: bool, _far_boundary: bool) {}
}
