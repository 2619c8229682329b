//! # swarmcast-planners
//!
//! Planners that plug into the simulation loop of `swarmcast-core`.
//! - [`Centralized`]: the centralized sequential NMPC with shared plans (the paper's "Cen. Comm.").
//! - [`GoToGoal`]: saturated feedback, no avoidance — a reference baseline, not a planner of the paper.
#![warn(missing_docs)]

mod centralized;
mod go_to_goal;
pub mod prediction;

pub use centralized::Centralized;
pub use go_to_goal::GoToGoal;
