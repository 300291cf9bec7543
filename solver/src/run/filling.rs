//! The fill-time map of a filling run as an output: `fill.csv`, `fill/`, `fill.pvd`,
//! `fill_time.vtu`, the pictures, and the filling figures of the summary. In a run until
//! filled it is what ends the run.

use super::outputs::{Flow, RunOutput};
use crate::error::SolverError;
use crate::fill::FillMap;
use crate::io::{
    write_atomic, write_points, write_pvd, FillSummary, OutputError, PointArray, Summary,
};
use crate::math::Real;
use crate::scene::Until;
use crate::Simulation;
use std::path::{Path, PathBuf};

/// How far below the full fraction a run until filled starts to update the fill map every
/// step (a fill fraction, of the cavity's nodes), so that it stops at the step that fills the
/// cavity rather than up to an interval later.
const NEAR_FULL: Real = 0.01;

/// The fill-time map, the frames of it written so far, and where they go.
pub(super) struct Filling {
    map: FillMap,
    /// `(t, file)` of each fill frame, listed in `fill.pvd`.
    frames: Vec<(Real, String)>,
    dir: Option<PathBuf>,
    until_filled: bool,
    full_fraction: Real,
}

impl Filling {
    /// The fill map of `sim`'s cavity, its files into `dir`.
    pub fn new(sim: &Simulation, dir: Option<&Path>) -> Self {
        let time = &sim.scene().time;
        Self {
            map: FillMap::new(sim, time.fill_interval),
            frames: Vec::new(),
            dir: dir.map(Path::to_path_buf),
            until_filled: time.until == Until::Filled,
            full_fraction: time.full_fraction,
        }
    }

    /// The map as it is at `t`: `fill/fill_NNNN.vtu`, listed in `fill.pvd`, and `fill.csv`.
    fn write(&mut self, t: Real) -> Result<(), OutputError> {
        let Some(dir) = &self.dir else { return Ok(()) };
        if self.frames.last().is_some_and(|(tt, _)| *tt == t) {
            return Ok(());
        }
        let name = format!("fill/fill_{:04}.vtu", self.frames.len());
        let fill_time = vec![PointArray::Scalar(
            "fill_time",
            self.map.fill_time().to_vec(),
        )];
        write_points(&dir.join(&name), self.map.nodes(), fill_time)?;
        self.frames.push((t, name));
        write_pvd(&dir.join("fill.pvd"), &self.frames)?;
        write_atomic(&dir.join("fill.csv"), self.map.csv().as_bytes())
    }

    /// The final `fill_time.vtu` and the pictures (feature `svg`).
    fn finish(&mut self, sim: &Simulation) -> Result<(), OutputError> {
        let Some(dir) = &self.dir else { return Ok(()) };
        let fill_time = vec![PointArray::Scalar(
            "fill_time",
            self.map.fill_time().to_vec(),
        )];
        write_points(&dir.join("fill_time.vtu"), self.map.nodes(), fill_time)?;
        #[cfg(feature = "svg")]
        crate::render::write_fill_pictures(dir, &self.map, sim.scene().geometry.dx)?;
        #[cfg(not(feature = "svg"))]
        let _ = sim;
        Ok(())
    }
}

impl RunOutput for Filling {
    fn name(&self) -> &'static str {
        "fill"
    }

    fn on_start(&mut self, sim: &mut Simulation) -> Result<(), SolverError> {
        self.map.update(sim, self.full_fraction, true);
        Ok(())
    }

    fn on_step(&mut self, sim: &Simulation) -> Flow {
        let near_full = self.until_filled && self.map.fraction() >= self.full_fraction - NEAR_FULL;
        let updated = self.map.update(sim, self.full_fraction, near_full);
        if updated && self.until_filled && (self.map.filled_at().is_some() || self.map.stalled()) {
            Flow::Done
        } else {
            Flow::Continue
        }
    }

    fn on_frame(&mut self, sim: &mut Simulation) -> Result<(), SolverError> {
        Ok(self.write(sim.time())?)
    }

    fn carry(&self) -> Vec<u8> {
        postcard::to_stdvec(&(&self.map, &self.frames)).unwrap_or_default()
    }

    fn resume(&mut self, sim: &Simulation, bytes: &[u8]) -> Result<(), String> {
        let (map, frames): (FillMap, Vec<(Real, String)>) =
            postcard::from_bytes(bytes).map_err(|e| format!("its fill-time map: {e}"))?;
        self.map = map.on_nodes_of(sim).ok_or_else(|| {
            "its fill-time map has another number of nodes than the cavity".to_string()
        })?;
        self.frames = frames;
        if let (Some(dir), false) = (&self.dir, self.frames.is_empty()) {
            write_pvd(&dir.join("fill.pvd"), &self.frames).map_err(|e| e.to_string())?;
        }
        Ok(())
    }

    fn on_end(
        &mut self,
        sim: &mut Simulation,
        _failed: bool,
        summary: &mut Summary,
    ) -> Result<(), SolverError> {
        self.map.update(sim, self.full_fraction, true);
        summary.fill = Some(fill_summary(sim, &self.map));
        self.write(sim.time())?;
        self.finish(sim)?;
        Ok(())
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
