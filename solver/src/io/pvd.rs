//! ParaView collection files (`.pvd`): the list of frames with their times.

use super::{write_atomic, OutputError};
use crate::math::Real;
use std::fmt::Write;
use std::path::Path;

/// Writes a `.pvd` collection of `(time, relative file)` frames, atomically.
pub fn write_pvd(path: &Path, frames: &[(Real, String)]) -> Result<(), OutputError> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" \
         byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, file) in frames {
        let _ = writeln!(
            s,
            "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{file}\"/>"
        );
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes())
}
