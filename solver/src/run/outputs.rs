//! What a run writes besides the simulation's state, as observers of its loop: the frames, the
//! fill-time map and the probes. Each is one type behind [`RunOutput`], which the loop calls at
//! the start, after each step, at each frame, at each checkpoint and at the end; a new output
//! (a temperature probe, a weld-line map) is one more type in [`outputs_of`], not another
//! branch of the loop.

use super::filling::Filling;
use super::frames::Frames;
use super::sampling::Sampling;
use crate::error::SolverError;
use crate::io::Summary;
use crate::Simulation;
use std::path::Path;

/// Whether the run goes on after a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Flow {
    /// Keep stepping.
    Continue,
    /// The run is done (a run until filled has filled, or stalled).
    Done,
}

/// One output of a run (see the module's documentation). Outputs only read the simulation,
/// but for the frames', which bring the fields they write up to date first.
pub(super) trait RunOutput {
    /// Its name in a checkpoint.
    fn name(&self) -> &'static str;
    /// At t = 0 of a new run.
    fn on_start(&mut self, sim: &mut Simulation) -> Result<(), SolverError>;
    /// After each step.
    fn on_step(&mut self, _sim: &Simulation) -> Flow {
        Flow::Continue
    }
    /// At each frame time (and at t = 0 after [`Self::on_start`], for the frames).
    fn on_frame(&mut self, sim: &mut Simulation) -> Result<(), SolverError>;
    /// What a checkpoint keeps of it.
    fn carry(&self) -> Vec<u8>;
    /// Goes on from what [`Self::carry`] kept, on a resumed run; says what does not fit.
    fn resume(&mut self, sim: &Simulation, bytes: &[u8]) -> Result<(), String>;
    /// At the end of the run (after its last checkpoint), adding its figures to the summary.
    fn on_end(
        &mut self,
        sim: &mut Simulation,
        failed: bool,
        summary: &mut Summary,
    ) -> Result<(), SolverError>;
}

/// The outputs of a run of `sim` into `out_dir` (None: files are written nowhere, but the
/// fill map and the probes still run, for the summary), in the order they are called.
pub(super) fn outputs_of(
    sim: &Simulation,
    out_dir: Option<&Path>,
) -> Result<Vec<Box<dyn RunOutput>>, SolverError> {
    let mut outputs: Vec<Box<dyn RunOutput>> = Vec::new();
    if let Some(dir) = out_dir {
        outputs.push(Box::new(Frames::new(dir)));
    }
    if sim.scene().process.inflow.is_some() {
        outputs.push(Box::new(Filling::new(sim, out_dir)));
    }
    if let Some(s) = Sampling::new(sim, out_dir)? {
        outputs.push(Box::new(s));
    }
    Ok(outputs)
}

/// What a checkpoint that lacks an output, or has one the scene does not, differs in.
pub(super) fn mismatch(name: &str) -> String {
    match name {
        "frames" => "it was written by a run with no output folder, or this run has none".into(),
        "fill" => "the checkpoint and the scene differ in filling".into(),
        "probes" => "the checkpoint and the scene differ in having probes, gauges or forces".into(),
        other => format!("the checkpoint and the scene differ in the output {other}"),
    }
}
