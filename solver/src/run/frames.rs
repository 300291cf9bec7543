//! The frames of a run as an output: `particles.pvd`, `frames/`, `boundary.vtu`, `series.csv`.

use super::outputs::RunOutput;
use crate::error::SolverError;
use crate::io::Summary;
use crate::output::{FrameWriter, Written};
use crate::Simulation;
use std::path::{Path, PathBuf};

/// The frame writer of a run with an output folder.
pub(super) struct Frames {
    dir: PathBuf,
    writer: Option<FrameWriter>,
}

impl Frames {
    /// The frames of a run into `dir`; the folder is made at the start or the resume.
    pub fn new(dir: &Path) -> Self {
        Self {
            dir: dir.to_path_buf(),
            writer: None,
        }
    }

    /// Brings the fields it writes up to date, then writes the frame and its series row.
    fn write(&mut self, sim: &mut Simulation) -> Result<(), SolverError> {
        if let Some(w) = self.writer.as_mut() {
            sim.refresh_output_fields();
            w.write_frame(sim)?;
        }
        Ok(())
    }
}

impl RunOutput for Frames {
    fn name(&self) -> &'static str {
        "frames"
    }

    fn on_start(&mut self, sim: &mut Simulation) -> Result<(), SolverError> {
        self.writer = Some(FrameWriter::new(&self.dir, sim)?);
        self.write(sim)
    }

    fn on_frame(&mut self, sim: &mut Simulation) -> Result<(), SolverError> {
        self.write(sim)
    }

    fn carry(&self) -> Vec<u8> {
        let written = self.writer.as_ref().map(|w| w.written());
        postcard::to_stdvec(&written).unwrap_or_default()
    }

    fn resume(&mut self, _sim: &Simulation, bytes: &[u8]) -> Result<(), String> {
        let written: Option<Written> =
            postcard::from_bytes(bytes).map_err(|e| format!("its frames: {e}"))?;
        let written = written.ok_or_else(|| super::outputs::mismatch("frames"))?;
        self.writer = Some(FrameWriter::resume(&self.dir, written).map_err(|e| e.to_string())?);
        Ok(())
    }

    /// A run that failed writes its last good state as a final frame.
    fn on_end(
        &mut self,
        sim: &mut Simulation,
        failed: bool,
        _summary: &mut Summary,
    ) -> Result<(), SolverError> {
        if failed {
            self.write(sim)?;
        }
        Ok(())
    }
}
