//! # swarmcast-io
//!
//! Outputs: episode `.npz` logs ([`npz`]), JSON ([`json`]), figures ([`plot`]), results pages
//! ([`results`]) and run folders ([`run_folder`]). Every file is written to a temporary name in
//! its folder and renamed ([`atomic`]), so no half-written output is ever left behind. The
//! learning data (data sets, training windows, their sensed copies) is `swarmcast-data`'s.
#![warn(missing_docs)]

pub mod atomic;
pub mod episode;
pub mod json;
pub mod npz;
pub mod plot;
pub mod results;
pub mod run_folder;

use std::path::Path;

/// Why an output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// File-system error.
    #[error("{file}: {source}")]
    Io {
        /// File path.
        file: String,
        /// Underlying error.
        source: std::io::Error,
    },
    /// Encoding or drawing error.
    #[error("{file}: {reason}")]
    Format {
        /// File path.
        file: String,
        /// Reason.
        reason: String,
    },
}

impl OutputError {
    /// An I/O error on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            file: path.display().to_string(),
            source,
        }
    }
}
