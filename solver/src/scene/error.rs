//! Errors in a scene: each names the file, the field and the rule it breaks.

use std::path::PathBuf;

/// Why a scene could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("cannot read scene file {file}: {source}")]
    Read {
        /// The scene file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not valid JSON, or a field has the wrong name or type.
    #[error("{file}: {location}: {message}")]
    Parse {
        /// The scene file (or `<embedded>`).
        file: String,
        /// The JSON path of the field, or a line and column when the JSON itself is broken.
        location: String,
        /// What serde found wrong.
        message: String,
    },
    /// A field breaks a physical or numerical rule.
    #[error("{file}: field `{field}` = {value}: {rule}")]
    Invalid {
        /// The scene file (or `<embedded>`).
        file: String,
        /// Dotted JSON path of the field.
        field: String,
        /// The value found.
        value: String,
        /// The rule it breaks, and what to do.
        rule: String,
    },
    /// A `--set KEY=VALUE` override could not be applied.
    #[error("--set {key}: {message}")]
    Override {
        /// The dotted key.
        key: String,
        /// What is wrong.
        message: String,
    },
}
