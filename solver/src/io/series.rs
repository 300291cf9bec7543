//! `series.csv`: one row of global figures per output frame.

use super::{write_atomic, OutputError};
use crate::integrate::StepStats;
use crate::math::Real;
use crate::simulation::Totals;
use std::fmt::Write;
use std::path::PathBuf;

/// Accumulates the rows and rewrites the file (atomically) after each one.
pub struct SeriesWriter {
    path: PathBuf,
    text: String,
}

/// Column names of `series.csv`.
pub const COLUMNS: &str = "t_s,dt_s,steps,kinetic_energy_j,max_speed_m_s,max_density_error,\
potential_energy_j,mass_kg,momentum_x_kg_m_s,momentum_y_kg_m_s,momentum_z_kg_m_s";

impl SeriesWriter {
    /// A writer for `path`, with the header row.
    pub fn new(path: PathBuf) -> Self {
        Self {
            path,
            text: format!("{COLUMNS}\n"),
        }
    }

    /// Appends a row and rewrites the file.
    pub fn push(
        &mut self,
        t: Real,
        dt: Real,
        steps: u64,
        s: &StepStats,
        totals: &Totals,
    ) -> Result<(), OutputError> {
        let [px, py, pz] = totals.momentum;
        let _ = writeln!(
            self.text,
            "{t:.9e},{dt:.6e},{steps},{:.6e},{:.6e},{:.6e},{:.9e},{:.9e},{px:.6e},{py:.6e},{pz:.6e}",
            s.kinetic_energy, s.v_max, s.density_error, totals.potential_energy, totals.mass
        );
        write_atomic(&self.path, self.text.as_bytes())
    }
}
