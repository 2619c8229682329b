//! # swarmcast-planners
//!
//! Planners that plug into the simulation loop of `swarmcast-core`.
//! - [`Centralized`]: the centralized sequential NMPC with shared plans (the paper's "Cen. Comm.").
//! - [`PredictiveMpc`]: a decentralized robot with its own memory, a [`Predictor`] for its
//!   neighbours and its own NMPC; with [`ConstantVelocityPredictor`] it is the paper's "Decen. (CVM)".
//! - [`BufferedVoronoi`]: buffered Voronoi cells with the same NMPC (the paper's "Decen. (BVC)").
//! - [`OpenLoopMpcPredictor`]: the privileged open-loop MPC prediction baseline (true goals).
//! - [`GoToGoal`]: saturated feedback, no avoidance — a reference baseline, not a planner of the paper.
//!
//! [`Predictor`]: swarmcast_core::predict::Predictor
#![warn(missing_docs)]

mod bvc;
mod centralized;
mod cvm;
mod go_to_goal;
mod open_loop;
pub mod prediction;
mod predictive;

pub use bvc::BufferedVoronoi;
pub use centralized::Centralized;
pub use cvm::ConstantVelocityPredictor;
pub use go_to_goal::GoToGoal;
pub use open_loop::OpenLoopMpcPredictor;
pub use predictive::{latency_compensated_name, PredictiveMpc, MEMORY_LENGTH};
