//! # swarmcast-lstm
//!
//! The interaction-aware LSTM predictor of the paper without a deep-learning framework, so that
//! the control loop pays no framework overhead: feature extraction shared with training
//! ([`features`]), the model config and scaler ([`config`]), safetensors loading and a forward
//! pass with f32 or bf16 products ([`network`]) over weights packed once for its fused
//! products ([`kernel`]), a per-step blend with constant velocity fitted after training
//! ([`calibration`]), the core's `Predictor` ([`LstmPredictor`]) and the trained models
//! compiled in ([`ShippedModel`]).
#![warn(missing_docs)]

pub mod activation;
pub mod calibration;
pub mod condition;
pub mod config;
pub mod features;
pub mod kernel;
pub mod network;
mod predictor;
pub mod shipped;

pub use calibration::StepCalibration;
pub use condition::{Condition, ConditionScale};
pub use config::{Architecture, MinMax, ModelConfig, ModelKind, Products, Scaler};
pub use network::{Network, Workspace};
pub use predictor::LstmPredictor;
pub use shipped::{ModelSource, ShippedModel};

/// Why a model could not be loaded.
#[derive(Clone, Debug, thiserror::Error)]
pub enum ModelError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// File path.
        file: String,
        /// The operating system's reason (shared, so that the error stays `Clone`).
        #[source]
        source: std::sync::Arc<std::io::Error>,
    },
    /// A model name that is neither a shipped model nor an existing folder.
    #[error("model `{name}`: not a shipped model ({shipped}) nor an existing folder")]
    Unknown {
        /// The name given.
        name: String,
        /// The shipped names.
        shipped: String,
    },
    /// A field or tensor is missing or has the wrong type or shape.
    #[error("{file}: `{field}`: {reason}")]
    Invalid {
        /// File path.
        file: String,
        /// Field or tensor name.
        field: String,
        /// What is wrong.
        reason: String,
    },
}
