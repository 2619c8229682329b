//! # swarmcast-io
//!
//! Episode outputs: `.npz` logs ([`npz`]), JSON ([`json`]) and figures ([`plot`]). Every file is
//! written to a temporary name in its folder and renamed ([`atomic`]), so no half-written output
//! is ever left behind. Demonstration data sets ([`dataset`]), the predictor's training windows
//! cut from them ([`windows`]) and their sensed copies ([`sensed`]).
#![warn(missing_docs)]

pub mod atomic;
pub mod dataset;
pub mod json;
pub mod npz;
pub mod plot;
pub mod results;
pub mod run_folder;
pub mod sensed;
pub mod windows;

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
