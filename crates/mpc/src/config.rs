//! NMPC settings: horizon, weights, collision potential and solver limits. The types live in
//! `swarmcast_core::config` (so that scenario files can carry them) and are re-exported here.

pub use swarmcast_core::config::{ConstraintMode, MpcConfig, Sigmoid, Weights};
