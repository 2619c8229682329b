//! # swarmcast-runtime
//!
//! The decentralized planner as a distributed system: every robot a separate process that only
//! observes (motion capture in, a Bebop 2 command out), talking over zenoh in the layout of ROS 2's
//! `rmw_zenoh`, so that ROS 2 tools and nodes see the same topics. See `docs/guide/robots.md`.
//! - [`ros`]: the ROS 2 messages, type hashes, key expressions and liveliness tokens;
//! - [`transport`]: zenoh sessions (peer mode, multicast scouting off, explicit endpoints) and
//!   typed publishers / subscribers;
//! - [`bebop`]: the Bebop driver's `cmd_vel` convention;
//! - [`topics`]: the topic names;
//! - [`scene`]: markers and transforms for RViz and Foxglove;
//! - [`bag`], [`record`]: rosbag2 bags, of the live bus or of an episode;
//! - [`arena`]: the flying space as a process (plant, obstacles, motion capture, logging);
//! - [`robot`]: one robot's planner as a process (Kalman filters, the one-robot API);
//! - [`mod@launch`]: the arena and one process per robot on loopback, for one command.
#![warn(missing_docs)]

pub mod arena;
pub mod bag;
pub mod bebop;
pub mod export;
pub mod launch;
pub mod record;
pub mod robot;
pub mod ros;
pub mod scene;
pub mod topics;
pub mod transport;

pub use arena::{run_arena, ArenaOptions, ArenaRun, RuntimeReport};
pub use launch::{launch, ChildOptions, LaunchOptions, Process};
pub use robot::{check_robot, run_robot, RobotOptions, RobotReport};
pub use transport::{Endpoints, RuntimeError};

/// The option field that `error` names and why it was refused (a [`RuntimeError::Invalid`]).
pub fn option_field(error: &(dyn std::error::Error + 'static)) -> Option<(String, String)> {
    match error.downcast_ref::<RuntimeError>() {
        Some(RuntimeError::Invalid { field, reason }) => Some((field.clone(), reason.clone())),
        _ => None,
    }
}

/// True when `error`, an error of this crate, says the input is at fault (an option out of
/// range, an unusable episode file or bag folder), not the machine or the network.
pub fn is_bad_input(error: &(dyn std::error::Error + 'static)) -> bool {
    use export::ExportError;
    matches!(
        error.downcast_ref::<RuntimeError>(),
        Some(RuntimeError::Invalid { .. })
    ) || matches!(
        error.downcast_ref::<ExportError>(),
        Some(ExportError::Episode { .. } | ExportError::Bag(bag::BagError::Io { .. }))
    ) || matches!(
        error.downcast_ref::<bag::BagError>(),
        Some(bag::BagError::Io { .. })
    )
}
