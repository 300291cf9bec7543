//! The checkpoints of a run: where, how often, the header they carry, and what a checkpoint
//! holds of the run besides its header.

use super::{Resume, RunOptions};
use crate::checkpoint::{self, CheckpointError, Header};
use crate::error::SolverError;
use crate::math::Real;
use crate::{Simulation, Snapshot};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// What a checkpoint carries of a run besides its header: the simulation, what each output
/// keeps (by its name), and where the loop over the output times is.
#[derive(serde::Serialize, serde::Deserialize)]
pub(super) struct RunState {
    pub sim: Snapshot,
    pub outputs: Vec<(String, Vec<u8>)>,
    /// The output times and the index of the one being stepped to.
    pub times: Vec<Real>,
    pub next_frame: usize,
    /// Whether the cavity filled (or stalled) in a run until filled: no more steps.
    pub done: bool,
}

/// The checkpoints of a run: where, how often, and the header they carry.
pub(super) struct Checkpoints {
    pub path: PathBuf,
    pub every: Duration,
    pub last: Instant,
    pub header: Header,
}

impl Checkpoints {
    pub fn write(
        &mut self,
        sim: &Simulation,
        state: RunState,
        status: &str,
    ) -> Result<(), SolverError> {
        self.header.time = sim.time() as f64;
        self.header.steps = sim.steps();
        self.header.status = status.into();
        checkpoint::write(&self.path, &self.header, &state)?;
        self.last = Instant::now();
        Ok(())
    }
}

/// The hash of the particles the scene's geometry gave.
fn geometry_hash(sim: &Simulation) -> String {
    let b = sim.boundary();
    let mut bytes = Vec::with_capacity(25 * (b.len() + sim.cavity_nodes().len()));
    for p in b.pos.iter().chain(sim.cavity_nodes()) {
        for x in p.iter() {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
    }
    bytes.extend_from_slice(&b.kind);
    checkpoint::bytes_hash([&bytes[..]])
}

/// The checkpoint header of a new run of `sim`'s scene.
pub(super) fn new_header(sim: &Simulation, opts: &RunOptions) -> Result<Header, SolverError> {
    let scene = sim.scene();
    let file = Path::new(&scene.source);
    let scene_file = file
        .is_file()
        .then(|| std::path::absolute(file).unwrap_or_else(|_| file.to_path_buf()));
    Ok(Header::new(
        scene.input.clone(),
        scene_file,
        opts.overrides.clone(),
        geometry_hash(sim),
    ))
}

/// The header of a resumed run: the old one's history, this resume appended; refuses a
/// geometry that builds other particles unless the resume is forced.
pub(super) fn resumed_header(
    sim: &Simulation,
    old: &Header,
    resume: &Resume,
    opts: &RunOptions,
) -> Result<Header, SolverError> {
    let mut h = new_header(sim, opts)?;
    if h.geometry_hash != old.geometry_hash && !resume.record.forced {
        return Err(CheckpointError::Refused {
            path: resume.checkpoint.path.clone(),
            message: "the scene's geometry now builds other particles than the checkpoint's (the \
                      mold file changed?): resume with --force to put the state on them anyway, \
                      or start the run again"
                .into(),
        }
        .into());
    }
    h.resumes = old.resumes.clone();
    h.resumes.push(resume.record.clone());
    Ok(h)
}
