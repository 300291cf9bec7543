//! `series.csv`: one row of global figures per output frame.

use super::{write_atomic, OutputError};
use crate::integrate::StepStats;
use crate::math::Real;
use std::fmt::Write;
use std::path::PathBuf;

/// Accumulates the rows and rewrites the file (atomically) after each one.
pub struct SeriesWriter {
    path: PathBuf,
    text: String,
}

/// Column names of `series.csv`.
pub const COLUMNS: &str = "t_s,dt_s,steps,kinetic_energy_j,max_speed_m_s,max_density_error";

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
    ) -> Result<(), OutputError> {
        let _ = writeln!(
            self.text,
            "{t:.9e},{dt:.6e},{steps},{:.6e},{:.6e},{:.6e}",
            s.kinetic_energy, s.v_max, s.density_error
        );
        write_atomic(&self.path, self.text.as_bytes())
    }
}
