//! # swarmcast-planners
//!
//! The planners, and the **one-robot API** ([`robot`]) through which a decentralized robot is
//! embedded anywhere: [`RobotController`] built by [`RobotController::builder`] (or from a
//! [`RobotConfig`]), one id-keyed, time-stamped observation in, a [`StepOutput`] out.
//! - [`Centralized`]: the centralized sequential NMPC with shared plans (the paper's "Cen. Comm.").
//! - [`PredictiveMpc`]: a decentralized robot with a [`Predictor`] for its neighbours and its own
//!   NMPC; with [`ConstantVelocityPredictor`] it is the paper's "Decen. (CVM)", with the learned
//!   `LstmPredictor` its "Decen. (RNN)".
//! - [`BufferedVoronoi`]: buffered Voronoi cells with the same NMPC (the paper's "Decen. (BVC)").
//! - [`OpenLoopMpcPredictor`]: the privileged open-loop MPC prediction baseline (true goals).
//! - [`GoToGoal`]: saturated feedback, no avoidance — a reference baseline, not a planner of the paper.
//! - [`Decentralized`]: the simulator's team of [`RobotController`]s.
//!
//! Every planner family is named once, in [`PlannerKind`].
//!
//! [`Predictor`]: swarmcast_core::predict::Predictor
#![warn(missing_docs)]

mod bvc;
mod centralized;
mod cvm;
mod go_to_goal;
pub mod guide;
mod kind;
mod neighbours;
mod open_loop;
pub mod prediction;
mod predictive;
pub mod right_hand;
pub mod robot;
mod robot_config;
mod robot_planner;
mod team;

pub use bvc::BufferedVoronoi;
pub use centralized::Centralized;
pub use cvm::ConstantVelocityPredictor;
pub use go_to_goal::GoToGoal;
pub use kind::{PlannerKind, UnknownPlanner};
pub use open_loop::OpenLoopMpcPredictor;
pub use predictive::{latency_compensated_name, PredictiveMpc};
pub use robot::{
    BuildError, BvcRobotSettings, GoToGoalSettings, PredictiveSettings, RnnSettings, RobotBuilder,
    RobotConfig, RobotController, RobotPlannerConfig,
};
pub use robot_config::not_per_robot;
pub use robot_planner::{PlanInput, RobotPlanner, StepOutput, MEMORY_LENGTH};
pub use team::Decentralized;
