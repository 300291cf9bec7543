//! Running a whole scene: the time loop over the output schedule, progress, output, summary and
//! checkpoints.
//!
//! The loop reports progress to a [`progress::Observer`](crate::progress::Observer); [`run`]
//! picks one from [`RunOptions::progress`], [`run_observed`] takes the caller's. With an output
//! folder it writes a checkpoint ([`crate::checkpoint`]) every `checkpoint.every_s` of wall
//! time, at the end, when a signal stops it and when a step fails; [`RunOptions::resume`]
//! continues from one, with the same steps and the same files as if the run had never stopped.

mod checkpoints;
mod filling;
mod frames;
mod outputs;
mod sampling;
mod summary;

use crate::checkpoint::{self, CheckpointError, Loaded, ResumeRecord};
use crate::error::SolverError;
use crate::io::Summary;
use crate::math::Real;
use crate::progress::{Observer, Silent};
use crate::scene::Until;
use crate::{Scene, Simulation};
use checkpoints::{new_header, resumed_header, Checkpoints, RunState};
use outputs::{outputs_of, Flow, RunOutput};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use summary::summarise;

/// How a run reports progress on stderr.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Progress {
    /// With the `cli` feature a progress bar on a terminal, plain periodic lines otherwise
    /// ([`Lines`](crate::progress::Lines)); without it, always the lines.
    Auto,
    /// Nothing but errors.
    #[default]
    Quiet,
}

/// Options of a run that are not part of the scene.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Output folder; `None` writes nothing (the caller observes frames through the callback).
    pub out_dir: Option<PathBuf>,
    /// Progress reporting.
    pub progress: Progress,
    /// The command line's overrides of the scene (`--set`), recorded in checkpoints so that a
    /// resume rebuilds the scene from its file as it was run.
    pub overrides: Vec<String>,
    /// Raised to a signal's number (by the binary's signal handler): the run stops after the
    /// step it is in, writes a checkpoint and the current frame, and returns
    /// [`SolverError::Interrupted`].
    pub stop: Option<Arc<AtomicUsize>>,
    /// Continue from a checkpoint instead of from t = 0.
    pub resume: Option<Resume>,
}

/// A run to continue from its checkpoint.
#[derive(Clone, Debug)]
pub struct Resume {
    /// The checkpoint, checked.
    pub checkpoint: Loaded,
    /// What this resume changes, for the checkpoint's record.
    pub record: ResumeRecord,
    /// Whether the time-step factors changed: the next step is then worked out anew.
    pub retime: bool,
}

/// Runs `scene` to its end time, reporting progress as `opts.progress` asks. `on_frame` sees
/// the simulation at t = 0 and at every output time (after the frame is written). An unstable
/// run writes its last good state as a final frame, a checkpoint of it and a summary with
/// status `"unstable"`, then returns the error.
pub fn run(
    scene: Scene,
    opts: &RunOptions,
    on_frame: impl FnMut(&Simulation),
) -> Result<Summary, SolverError> {
    match opts.progress {
        Progress::Quiet => run_with(scene, opts, &mut Silent, on_frame),
        #[cfg(feature = "cli")]
        Progress::Auto => run_with(
            scene,
            opts,
            &mut crate::progress_bar::Terminal::new(),
            on_frame,
        ),
        #[cfg(not(feature = "cli"))]
        Progress::Auto => run_with(scene, opts, &mut crate::progress::Lines::new(), on_frame),
    }
}

/// [`run`] with the caller's progress observer: writes into `out_dir` (`None`: nothing, the
/// caller observes frames through `on_frame`) and hands every step to `progress`.
pub fn run_observed(
    scene: Scene,
    out_dir: Option<&Path>,
    progress: &mut dyn Observer,
    on_frame: impl FnMut(&Simulation),
) -> Result<Summary, SolverError> {
    let opts = RunOptions {
        out_dir: out_dir.map(Path::to_path_buf),
        ..Default::default()
    };
    run_with(scene, &opts, progress, on_frame)
}

/// Where the loop over the output times is.
struct Schedule {
    /// The output times.
    times: Vec<Real>,
    /// The index of the one being stepped to.
    next_frame: usize,
    /// Whether the cavity filled (or stalled) in a run until filled: no more steps.
    done: bool,
}

fn run_with(
    scene: Scene,
    opts: &RunOptions,
    progress: &mut dyn Observer,
    mut on_frame: impl FnMut(&Simulation),
) -> Result<Summary, SolverError> {
    let start = Instant::now();
    let out_dir = opts.out_dir.as_deref();
    if let Some(dir) = out_dir {
        crate::io::check_writable(dir)?;
    }
    let times = scene.output.times.clone();
    let (t_end, every) = (scene.time.t_end, scene.output.checkpoint_every_s);
    let mut sim = Simulation::new(scene)?;
    let mut checkpoints = match (out_dir, every) {
        (Some(dir), Some(every)) => Some(Checkpoints {
            path: dir.join(checkpoint::FILE_NAME),
            every: Duration::from_secs_f64(every),
            last: Instant::now(),
            header: new_header(&sim, opts)?,
        }),
        _ => None,
    };
    let mut outputs = outputs_of(&sim, out_dir)?;
    let mut at = match &opts.resume {
        None => {
            for o in outputs.iter_mut() {
                o.on_start(&mut sim)?;
            }
            on_frame(&sim);
            Schedule {
                times,
                next_frame: 0,
                done: false,
            }
        }
        Some(resume) => resume_run(&mut sim, &mut outputs, resume, times)?,
    };
    if let (Some(c), Some(resume)) = (checkpoints.as_mut(), &opts.resume) {
        c.header = resumed_header(&sim, &resume.checkpoint.header, resume, opts)?;
    }
    // A run that stops when full reports progress against the expected fill time V/Q.
    let horizon = expected_fill_time(&sim).map_or(t_end, |t| t.min(t_end));
    progress.start(horizon);
    let mut step_time = Duration::ZERO;
    let mut run = Loop {
        sim: &mut sim,
        outputs: &mut outputs,
        checkpoints: checkpoints.as_mut(),
        opts,
        step_time: &mut step_time,
    };
    let failure = run.frames(&mut at, progress, &mut on_frame)?;
    progress.finish(&sim);
    // The checkpoint first: it is of the state the loop left, before a last frame is written.
    if let Some(c) = checkpoints.as_mut() {
        let state = run_state(&sim, &outputs, &at);
        c.write(&sim, state, summary::status(failure.as_ref()))?;
    }
    let mut summary = summarise(&sim, start.elapsed(), step_time, t_end, failure.as_ref());
    for o in outputs.iter_mut() {
        o.on_end(&mut sim, failure.is_some(), &mut summary)?;
    }
    if let Some(dir) = out_dir {
        summary.write(&dir.join("summary.json"))?;
    }
    match failure {
        Some(e) => Err(e),
        None => Ok(summary),
    }
}

/// The run's state for a checkpoint.
fn run_state(sim: &Simulation, outputs: &[Box<dyn RunOutput>], at: &Schedule) -> RunState {
    RunState {
        sim: sim.snapshot(),
        outputs: outputs
            .iter()
            .map(|o| (o.name().to_string(), o.carry()))
            .collect(),
        times: at.times.clone(),
        next_frame: at.next_frame,
        done: at.done,
    }
}

/// Puts a checkpoint's state back on a simulation and outputs built anew from the scene.
fn resume_run(
    sim: &mut Simulation,
    outputs: &mut [Box<dyn RunOutput>],
    resume: &Resume,
    times: Vec<Real>,
) -> Result<Schedule, SolverError> {
    let refuse = |message: String| CheckpointError::Refused {
        path: resume.checkpoint.path.clone(),
        message,
    };
    let state: RunState = resume.checkpoint.payload()?;
    sim.restore(state.sim, resume.retime).map_err(refuse)?;
    let mut carried = state.outputs;
    for o in outputs.iter_mut() {
        let Some(i) = carried.iter().position(|(name, _)| name == o.name()) else {
            return Err(refuse(outputs::mismatch(o.name())).into());
        };
        let (_, bytes) = carried.remove(i);
        o.resume(sim, &bytes).map_err(refuse)?;
    }
    // Frames written by a run with a folder may be resumed without one; nothing else may be
    // left over.
    if let Some((name, _)) = carried.iter().find(|(name, _)| name != "frames") {
        return Err(refuse(outputs::mismatch(name)).into());
    }
    let next_frame = if state.times == times {
        state.next_frame
    } else {
        // Another output schedule: the first frame time still ahead.
        let t = sim.time();
        times
            .iter()
            .position(|&to| to - t > 1e-9 * sim.next_dt().0)
            .unwrap_or(times.len())
    };
    let done = state.done;
    Ok(Schedule {
        next_frame: if done { times.len() } else { next_frame },
        times,
        done,
    })
}

/// The time loop of a run, with what it writes to.
struct Loop<'a> {
    sim: &'a mut Simulation,
    outputs: &'a mut Vec<Box<dyn RunOutput>>,
    checkpoints: Option<&'a mut Checkpoints>,
    opts: &'a RunOptions,
    step_time: &'a mut Duration,
}

impl Loop<'_> {
    /// Steps to each output time in turn and writes its frame; returns the step's error that
    /// stopped it (a blow-up, a solve that did not converge, a signal), if one did.
    fn frames(
        &mut self,
        at: &mut Schedule,
        progress: &mut dyn Observer,
        on_frame: &mut impl FnMut(&Simulation),
    ) -> Result<Option<SolverError>, SolverError> {
        while at.next_frame < at.times.len() {
            let t_out = at.times[at.next_frame];
            while !at.done && t_out - self.sim.time() > 1e-9 * self.sim.next_dt().0 {
                if let Some(e) = self.step(t_out, at, progress)? {
                    return Ok(Some(e));
                }
            }
            for o in self.outputs.iter_mut() {
                o.on_frame(self.sim)?;
            }
            on_frame(self.sim);
            self.sim.start_frame_window();
            at.next_frame += 1;
            if at.done {
                break;
            }
        }
        Ok(None)
    }

    /// One step towards `t_out`, then the outputs, the progress, a signal, a checkpoint.
    fn step(
        &mut self,
        t_out: Real,
        at: &mut Schedule,
        progress: &mut dyn Observer,
    ) -> Result<Option<SolverError>, SolverError> {
        let sim = &mut *self.sim;
        let remaining = t_out - sim.time();
        let dt = sim.next_dt().0;
        // Land on the frame time without a sliver of a last step.
        let max_dt = if remaining < 2.0 * dt && remaining > dt {
            0.5 * remaining
        } else {
            remaining
        };
        let t0 = Instant::now();
        let res = sim.step(max_dt);
        *self.step_time += t0.elapsed();
        if let Err(e) = res {
            return Ok(Some(e));
        }
        for o in self.outputs.iter_mut() {
            if o.on_step(sim) == Flow::Done {
                at.done = true;
            }
        }
        progress.step(sim);
        let signal = self
            .opts
            .stop
            .as_ref()
            .map_or(0, |s| s.load(Ordering::SeqCst));
        if signal != 0 {
            return Ok(Some(SolverError::Interrupted {
                signal: signal as i32,
                step: sim.steps(),
                time: sim.time(),
                checkpoint: self.checkpoints.as_ref().map(|c| c.path.clone()),
            }));
        }
        if let Some(c) = self
            .checkpoints
            .as_mut()
            .filter(|c| c.last.elapsed() >= c.every)
        {
            c.write(sim, run_state(sim, self.outputs, at), "running")?;
        }
        Ok(None)
    }
}

/// The time a scene that runs until filled is expected to take to fill: the cavity's volume
/// over the gate's flow rate, plus half the ramp. None for scenes that do not fill.
pub fn expected_fill_time(sim: &Simulation) -> Option<Real> {
    let scene = sim.scene();
    match scene.process.inflow {
        Some(inf) if scene.time.until == Until::Filled => {
            let volume = sim.cavity_nodes().len() as Real * scene.geometry.dx.powi(3);
            Some(volume / (inf.speed * inf.area) + 0.5 * inf.ramp)
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A few steps of the thin plate filling into a folder: every data file, the pictures with
    /// the `svg` feature and none without it; and the observer saw every step.
    #[test]
    fn a_filling_run_writes_its_files_and_reports_every_step() {
        let mold = Path::new(env!("CARGO_MANIFEST_DIR")).join("../molds/thin_plate.json");
        let overrides = ["t_end=0.0005", "output.interval=0.00025"].map(String::from);
        let scene = Scene::load(&mold, &overrides).unwrap_or_else(|e| panic!("{e}"));
        let out = std::env::temp_dir().join(format!("sprue-run-files-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let (mut steps, mut horizon) = (0u64, 0.0);
        struct Count<'a>(&'a mut u64, &'a mut Real);
        impl Observer for Count<'_> {
            fn start(&mut self, horizon: Real) {
                *self.1 = horizon;
            }
            fn step(&mut self, _sim: &Simulation) {
                *self.0 += 1;
            }
        }
        let summary = run_observed(
            scene,
            Some(&out),
            &mut Count(&mut steps, &mut horizon),
            |_| {},
        )
        .unwrap_or_else(|e| panic!("{e}"));
        println!(
            "{} steps, {steps} observed, horizon {horizon:.4e} s",
            summary.steps
        );
        assert_eq!(steps, summary.steps);
        assert!(steps > 10 && horizon > 0.0, "{steps} {horizon}");
        for f in [
            "particles.pvd",
            "frames/frame_0002.vtu",
            "boundary.vtu",
            "series.csv",
            "summary.json",
            "fill.pvd",
            "fill.csv",
            "fill_time.vtu",
        ] {
            assert!(out.join(f).is_file(), "missing {f}");
        }
        for f in ["fill_time.svg", "fill_history.svg"] {
            assert_eq!(out.join(f).is_file(), cfg!(feature = "svg"), "{f}");
        }
        let _ = std::fs::remove_dir_all(&out);
    }
}
