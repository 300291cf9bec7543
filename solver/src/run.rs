//! Running a whole scene: the time loop over the output schedule, progress, output and summary.
//!
//! The loop reports progress to a [`progress::Observer`](crate::progress::Observer); [`run`]
//! picks one from [`RunOptions::progress`], [`run_observed`] takes the caller's.

use crate::error::SolverError;
use crate::fill::FillMap;
use crate::io::{FillSummary, ImplicitSummary, ParticleCounts, Summary};
use crate::math::{Real, REAL_NAME};
use crate::output::FrameWriter;
use crate::particles::kind;
use crate::progress::{Observer, Silent};
use crate::scene::Until;
use crate::{Scene, Simulation};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How a run reports progress on stderr.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// With the `cli` feature a progress bar on a terminal, plain periodic lines otherwise
    /// ([`Lines`](crate::progress::Lines)); without it, always the lines.
    Auto,
    /// Nothing but errors.
    Quiet,
}

/// Options of a run that are not part of the scene.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output folder; `None` writes nothing (the caller observes frames through the callback).
    pub out_dir: Option<PathBuf>,
    /// Progress reporting.
    pub progress: Progress,
}

/// Runs `scene` to its end time, reporting progress as `opts.progress` asks. `on_frame` sees
/// the simulation at t = 0 and at every output time (after the frame is written). An unstable
/// run writes its last good state as a final frame and a summary with status `"unstable"`,
/// then returns the error.
pub fn run(
    scene: Scene,
    opts: &RunOptions,
    on_frame: impl FnMut(&Simulation),
) -> Result<Summary, SolverError> {
    let out_dir = opts.out_dir.as_deref();
    match opts.progress {
        Progress::Quiet => run_observed(scene, out_dir, &mut Silent, on_frame),
        #[cfg(feature = "cli")]
        Progress::Auto => run_observed(
            scene,
            out_dir,
            &mut crate::progress_bar::Terminal::new(),
            on_frame,
        ),
        #[cfg(not(feature = "cli"))]
        Progress::Auto => {
            run_observed(scene, out_dir, &mut crate::progress::Lines::new(), on_frame)
        }
    }
}

/// [`run`] with the caller's progress observer: writes into `out_dir` (`None`: nothing, the
/// caller observes frames through `on_frame`) and hands every step to `progress`.
pub fn run_observed(
    scene: Scene,
    out_dir: Option<&Path>,
    progress: &mut dyn Observer,
    mut on_frame: impl FnMut(&Simulation),
) -> Result<Summary, SolverError> {
    let start = Instant::now();
    let times = scene.output.times.clone();
    let t_end = scene.time.t_end;
    let mut sim = Simulation::new(scene)?;
    let mut writer = match out_dir {
        Some(dir) => Some(FrameWriter::new(dir, &sim)?),
        None => None,
    };
    if let Some(w) = writer.as_mut() {
        sim.refresh_output_fields();
        w.write_frame(&sim)?;
    }
    on_frame(&sim);
    let filling = sim.scene().process.inflow.is_some();
    let (until_filled, full_fraction) = (
        sim.scene().time.until == Until::Filled,
        sim.scene().time.full_fraction,
    );
    let mut fill = filling.then(|| FillMap::new(&sim, sim.scene().time.fill_interval));
    if let Some(f) = fill.as_mut() {
        f.update(&sim, full_fraction, true);
    }
    // A run that stops when full reports progress against the expected fill time V/Q.
    let horizon = expected_fill_time(&sim).map_or(t_end, |t| t.min(t_end));
    progress.start(horizon);
    let mut step_time = Duration::ZERO;
    let mut failure = None;
    let mut done = false;
    'frames: for &t_out in &times {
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
                if f.update(&sim, full_fraction, false) && until_filled {
                    done = f.filled_at().is_some() || f.stalled();
                }
            }
            progress.step(&sim);
        }
        if let Some(w) = writer.as_mut() {
            sim.refresh_output_fields();
            w.write_frame(&sim)?;
            if let Some(f) = &fill {
                w.write_fill(f, sim.time())?;
            }
        }
        on_frame(&sim);
        sim.start_frame_window();
        if done {
            break;
        }
    }
    progress.finish(&sim);
    if failure.is_some() {
        if let Some(w) = writer.as_mut() {
            sim.refresh_output_fields();
            w.write_frame(&sim)?;
        }
    }
    if let Some(f) = fill.as_mut() {
        f.update(&sim, full_fraction, true);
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
                density_fallbacks: log.density_fallbacks,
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
