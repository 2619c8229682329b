//! # swarmcast-learn
//!
//! Training of the interaction-aware LSTM (and the query-only baseline) with candle: training
//! windows cut from demonstration logs (`swarmcast_data::windows`) and their batches
//! ([`batch`]), the network ([`model`]), the training loop ([`train`]) and its world-balanced
//! loss ([`balance`]), the per-step blend with constant velocity fitted after it
//! ([`calibrate`]), the start of an interaction model from a query-only one
//! ([`query_start`]), distillation of a trained model into other layer sizes ([`distill`]) from a pruned
//! start ([`prune`]) and
//! weight averaging of trained models ([`average`]). The trained
//! weights are served by the DL-free `swarmcast-lstm` crate.
#![warn(missing_docs)]

pub mod average;
pub mod balance;
pub mod batch;
pub mod calibrate;
pub mod distill;
pub mod model;
pub mod prune;
pub mod query_start;
pub mod train;
mod weights;

/// Why training failed.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    /// A data set could not be read.
    #[error(transparent)]
    Dataset(#[from] swarmcast_data::dataset::DatasetError),
    /// An option is out of range or inconsistent (its field is named, e.g. `max_epochs`).
    #[error(transparent)]
    Option(#[from] swarmcast_core::OptionError),
    /// The data cannot be trained on, or a model file does not fit (the message names the file
    /// and the field or tensor).
    #[error("{0}")]
    Data(String),
    /// A model folder's `config.json` is unusable; `context` says which option named it.
    #[error("{context}{source}")]
    Model {
        /// The option that named the model (`keep_scaler: `), or empty.
        context: String,
        /// Why the model folder is unusable.
        #[source]
        source: swarmcast_lstm::ModelError,
    },
    /// A weights file (`model.safetensors`, a checkpoint) cannot be read.
    #[error("{path}: {source}")]
    Weights {
        /// The file.
        path: std::path::PathBuf,
        /// candle's reason.
        #[source]
        source: candle_core::Error,
    },
    /// File-system error reading or creating `path`.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: std::path::PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// An output file could not be written.
    #[error(transparent)]
    Output(#[from] swarmcast_io::OutputError),
    /// No epoch gave a finite validation loss (e.g. a learning rate far too large).
    #[error("training diverged: {0}")]
    Diverged(String),
    /// candle error.
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
}

impl LearnError {
    /// True when the input (an option, a data set) is at fault, not the machine or the run.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            LearnError::Option(_)
                | LearnError::Dataset(_)
                | LearnError::Data(_)
                | LearnError::Model { .. }
                | LearnError::Weights { .. }
        )
    }
}
