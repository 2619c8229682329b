//! # swarmcast-planners
//!
//! Planners that plug into the simulation loop of `swarmcast-core`.
//! - [`GoToGoal`]: saturated feedback, no avoidance — a reference baseline, not a planner of the paper.
#![warn(missing_docs)]

mod go_to_goal;

pub use go_to_goal::GoToGoal;
