//! The probes, gauges and wall forces of a run as an output: `probes.csv`, `forces.csv`.

use super::outputs::RunOutput;
use crate::error::SolverError;
use crate::io::Summary;
use crate::probes::{Probes, Rows};
use crate::Simulation;
use std::path::{Path, PathBuf};

/// The scene's probes, sampled between steps, and where their files go.
pub(super) struct Sampling {
    probes: Probes,
    dir: Option<PathBuf>,
}

impl Sampling {
    /// The probes of `sim`'s scene, None if it has none.
    pub fn new(sim: &Simulation, dir: Option<&Path>) -> Result<Option<Self>, SolverError> {
        Ok(Probes::new(sim)?.map(|probes| Self {
            probes,
            dir: dir.map(Path::to_path_buf),
        }))
    }

    fn write(&self) -> Result<(), SolverError> {
        if let Some(dir) = &self.dir {
            self.probes.write(dir)?;
        }
        Ok(())
    }
}

impl RunOutput for Sampling {
    fn name(&self) -> &'static str {
        "probes"
    }

    fn on_start(&mut self, sim: &mut Simulation) -> Result<(), SolverError> {
        self.probes.sample(sim, true);
        Ok(())
    }

    fn on_step(&mut self, sim: &Simulation) -> super::outputs::Flow {
        self.probes.sample(sim, false);
        super::outputs::Flow::Continue
    }

    fn on_frame(&mut self, _sim: &mut Simulation) -> Result<(), SolverError> {
        self.write()
    }

    fn carry(&self) -> Vec<u8> {
        postcard::to_stdvec(self.probes.rows()).unwrap_or_default()
    }

    fn resume(&mut self, _sim: &Simulation, bytes: &[u8]) -> Result<(), String> {
        let rows: Rows = postcard::from_bytes(bytes).map_err(|e| format!("its probes: {e}"))?;
        self.probes.resume(rows);
        Ok(())
    }

    fn on_end(
        &mut self,
        sim: &mut Simulation,
        _failed: bool,
        _summary: &mut Summary,
    ) -> Result<(), SolverError> {
        self.probes.sample(sim, true);
        self.write()
    }
}
