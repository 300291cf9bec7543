//! Running a whole scene: the time loop over the output schedule, progress, output, summary and
//! checkpoints.
//!
//! The loop reports progress to a [`progress::Observer`](crate::progress::Observer); [`run`]
//! picks one from [`RunOptions::progress`], [`run_observed`] takes the caller's. With an output
//! folder it writes a checkpoint ([`crate::checkpoint`]) every `checkpoint.every_s` of wall
//! time, at the end, when a signal stops it and when a step fails; [`RunOptions::resume`]
//! continues from one, with the same steps and the same files as if the run had never stopped.

use crate::checkpoint::{self, CheckpointError, Header, Loaded, ResumeRecord};
use crate::error::SolverError;
use crate::fill::FillMap;
use crate::io::{FillSummary, ImplicitSummary, ParticleCounts, Summary};
use crate::math::{Real, REAL_NAME};
use crate::output::{FrameWriter, Written};
use crate::particles::kind;
use crate::probes::{self, Probes};
use crate::progress::{Observer, Silent};
use crate::scene::Until;
use crate::{Scene, Simulation, Snapshot};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How far below the full fraction a run until filled starts to update the fill map every
/// step (a fill fraction, of the cavity's nodes).
const NEAR_FULL: Real = 0.01;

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

/// What a checkpoint carries of a run besides its header: the simulation, the fill-time map,
/// what has been written, and where the loop over the output times is.
#[derive(serde::Serialize, serde::Deserialize)]
struct RunState<F, W> {
    sim: Snapshot,
    fill: Option<F>,
    written: Option<W>,
    probes: Option<probes::Rows>,
    /// The output times and the index of the one being stepped to.
    times: Vec<Real>,
    next_frame: usize,
    /// Whether the cavity filled (or stalled) in a run until filled: no more steps.
    done: bool,
}

fn run_state<'a>(
    sim: &Simulation,
    (fill, probes): (&'a Option<FillMap>, &Option<Probes>),
    writer: &Option<FrameWriter>,
    times: &[Real],
    next_frame: usize,
    done: bool,
) -> RunState<&'a FillMap, Written> {
    RunState {
        sim: sim.snapshot(),
        fill: fill.as_ref(),
        written: writer.as_ref().map(|w| w.written()),
        probes: probes.as_ref().map(|p| p.rows().clone()),
        times: times.to_vec(),
        next_frame,
        done,
    }
}

/// The checkpoints of a run: where, how often, and the header they carry.
struct Checkpoints {
    path: PathBuf,
    every: Duration,
    last: Instant,
    header: Header,
}

impl Checkpoints {
    fn write(
        &mut self,
        sim: &Simulation,
        state: RunState<&FillMap, Written>,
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
    let t_end = scene.time.t_end;
    let every = scene.output.checkpoint_every_s;
    let mut sim = Simulation::new(scene)?;
    let filling = sim.scene().process.inflow.is_some();
    let (until_filled, full_fraction) = (
        sim.scene().time.until == Until::Filled,
        sim.scene().time.full_fraction,
    );
    let mut checkpoints = match (out_dir, every) {
        (Some(dir), Some(every)) => Some(Checkpoints {
            path: dir.join(checkpoint::FILE_NAME),
            every: Duration::from_secs_f64(every),
            last: Instant::now(),
            header: new_header(&sim, opts)?,
        }),
        _ => None,
    };
    let mut probes = Probes::new(&sim)?;
    let (mut writer, mut fill, mut next_frame, mut done);
    match &opts.resume {
        None => {
            writer = match out_dir {
                Some(dir) => Some(FrameWriter::new(dir, &sim)?),
                None => None,
            };
            if let Some(w) = writer.as_mut() {
                sim.refresh_output_fields();
                w.write_frame(&sim)?;
            }
            on_frame(&sim);
            fill = filling.then(|| FillMap::new(&sim, sim.scene().time.fill_interval));
            if let Some(f) = fill.as_mut() {
                f.update(&sim, full_fraction, true);
            }
            if let Some(p) = probes.as_mut() {
                p.sample(&sim, true);
            }
            (next_frame, done) = (0, false);
        }
        Some(resume) => {
            let refuse = |message: String| CheckpointError::Refused {
                path: resume.checkpoint.path.clone(),
                message,
            };
            let state: RunState<FillMap, Written> = resume.checkpoint.payload()?;
            sim.restore(state.sim, resume.retime).map_err(refuse)?;
            fill = match state.fill {
                Some(f) => Some(f.on_nodes_of(&sim).ok_or_else(|| {
                    refuse("its fill-time map has another number of nodes than the cavity".into())
                })?),
                None => None,
            };
            if fill.is_some() != filling {
                return Err(refuse("the checkpoint and the scene differ in filling".into()).into());
            }
            writer = match (out_dir, state.written) {
                (Some(dir), Some(w)) => Some(FrameWriter::resume(dir, w)?),
                (Some(_), None) => {
                    return Err(
                        refuse("it was written by a run with no output folder".into()).into(),
                    )
                }
                (None, _) => None,
            };
            match (probes.as_mut(), state.probes) {
                (Some(p), Some(rows)) => p.resume(rows),
                (None, None) => {}
                _ => {
                    return Err(refuse(
                        "the checkpoint and the scene differ in having probes, gauges or forces"
                            .into(),
                    )
                    .into())
                }
            }
            done = state.done;
            next_frame = if state.times == times {
                state.next_frame
            } else {
                // Another output schedule: the first frame time still ahead.
                let t = sim.time();
                times
                    .iter()
                    .position(|&to| to - t > 1e-9 * sim.next_dt().0)
                    .unwrap_or(times.len())
            };
            if let Some(c) = checkpoints.as_mut() {
                c.header = resumed_header(&sim, &resume.checkpoint.header, resume, opts)?;
            }
        }
    }
    // A run that stops when full reports progress against the expected fill time V/Q.
    let horizon = expected_fill_time(&sim).map_or(t_end, |t| t.min(t_end));
    progress.start(horizon);
    let mut step_time = Duration::ZERO;
    let mut failure = None;
    if done {
        next_frame = times.len();
    }
    'frames: while next_frame < times.len() {
        let t_out = times[next_frame];
        while !done && t_out - sim.time() > 1e-9 * sim.next_dt().0 {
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
            step_time += t0.elapsed();
            if let Err(e) = res {
                failure = Some(e);
                break 'frames;
            }
            if let Some(f) = fill.as_mut() {
                // Near full, a run until filled looks every step, so that it stops at the step
                // that fills the cavity rather than up to an interval later: the steps past it
                // pack the melt against the last air (the strip at 4 across blew up the step
                // after it filled, under the two-level pressure solve; docs/method.md, section 16).
                let near_full = until_filled && f.fraction() >= full_fraction - NEAR_FULL;
                if f.update(&sim, full_fraction, near_full) && until_filled {
                    done = f.filled_at().is_some() || f.stalled();
                }
            }
            if let Some(p) = probes.as_mut() {
                p.sample(&sim, false);
            }
            progress.step(&sim);
            let signal = opts.stop.as_ref().map_or(0, |s| s.load(Ordering::SeqCst));
            if signal != 0 {
                failure = Some(SolverError::Interrupted {
                    signal: signal as i32,
                    step: sim.steps(),
                    time: sim.time(),
                    checkpoint: checkpoints.as_ref().map(|c| c.path.clone()),
                });
                break 'frames;
            }
            if let Some(c) = checkpoints.as_mut().filter(|c| c.last.elapsed() >= c.every) {
                c.write(
                    &sim,
                    run_state(&sim, (&fill, &probes), &writer, &times, next_frame, done),
                    "running",
                )?;
            }
        }
        if let Some(w) = writer.as_mut() {
            sim.refresh_output_fields();
            w.write_frame(&sim)?;
            if let Some(f) = &fill {
                w.write_fill(f, sim.time())?;
            }
            if let Some(p) = &probes {
                p.write(w.dir())?;
            }
        }
        on_frame(&sim);
        sim.start_frame_window();
        next_frame += 1;
        if done {
            break;
        }
    }
    progress.finish(&sim);
    // The checkpoint first: it is of the state the loop left, before a last frame is written.
    if let Some(c) = checkpoints.as_mut() {
        let status = match &failure {
            None => "completed",
            Some(SolverError::Interrupted { .. }) => "interrupted",
            Some(SolverError::NotConverged { .. }) => "not_converged",
            Some(_) => "unstable",
        };
        c.write(
            &sim,
            run_state(&sim, (&fill, &probes), &writer, &times, next_frame, done),
            status,
        )?;
    }
    if failure.is_some() {
        if let Some(w) = writer.as_mut() {
            sim.refresh_output_fields();
            w.write_frame(&sim)?;
        }
    }
    if let Some(f) = fill.as_mut() {
        f.update(&sim, full_fraction, true);
    }
    if let Some(p) = probes.as_mut() {
        p.sample(&sim, true);
        if let Some(w) = writer.as_ref() {
            p.write(w.dir())?;
        }
    }
    let mut summary = summarise(&sim, start.elapsed(), step_time, t_end, failure.as_ref());
    summary.fill = fill.as_ref().map(|f| fill_summary(&sim, f));
    if let Some(w) = writer.as_mut() {
        if let Some(f) = &fill {
            w.write_fill(f, sim.time())?;
            w.finish_fill(f)?;
            #[cfg(feature = "svg")]
            crate::render::write_fill_pictures(w.dir(), f, sim.scene().geometry.dx)?;
        }
        summary.write(&w.dir().join("summary.json"))?;
    }
    match failure {
        Some(e) => Err(e),
        None => Ok(summary),
    }
}

/// The checkpoint header of a new run of `sim`'s scene.
fn new_header(sim: &Simulation, opts: &RunOptions) -> Result<Header, SolverError> {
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
fn resumed_header(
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

/// The filling figures of a finished run.
fn fill_summary(sim: &Simulation, f: &FillMap) -> FillSummary {
    let scene = sim.scene();
    let inflow = scene.process.inflow.expect("filling scenes have an inflow");
    let volume = sim.cavity_nodes().len() as f64 * (scene.geometry.dx as f64).powi(3);
    let expected = volume / (inflow.speed as f64 * inflow.area as f64);
    let unfilled = f.largest_unfilled(scene.geometry.dx);
    FillSummary {
        fill_time_s: f.filled_at().map(|t| t as f64),
        expected_fill_time_s: expected,
        // A short shot is a run meant to fill that stopped short; a run to t_end just ends.
        short_shot: f.filled_at().is_none() && scene.time.until == Until::Filled,
        fill_fraction: f.fraction() as f64,
        unfilled_fraction: 1.0 - f.fraction() as f64,
        largest_unfilled_centre: unfilled.map(|(c, _)| [c.x as f64, c.y as f64, c.z as f64]),
        largest_unfilled_fraction: unfilled.map_or(0.0, |(_, s)| s as f64),
        injected_mass_kg: sim.released() as f64
            * sim.fluid().mass.first().map_or(0.0, |&m| m as f64),
        cavity_volume_m3: volume,
    }
}

fn summarise(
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
        status: match failure {
            None => "completed",
            Some(SolverError::NotConverged { .. }) => "not_converged",
            Some(SolverError::Interrupted { .. }) => "interrupted",
            Some(_) => "unstable",
        },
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
