//! # swarmcast-core
//!
//! The fast core of swarmcast, free of any deep-learning dependency: the Parrot Bebop 2 model
//! ([`model`]), the 3D world with moving ellipsoid obstacles ([`world`]), scenarios and their
//! generators ([`scenario`]), the simulation loop with its information boundary ([`sim`]) and the
//! episode metrics of the paper's Table I ([`metrics`]).
//!
//! Planner settings are in [`config`]; per-body Kalman filters that turn time-stamped poses into
//! position and velocity estimates in [`estimation`]; what one robot observes, keyed by body id, in
//! [`observation`]; its id-keyed history and the prediction seam in [`predict`].
//!
//! ```
//! use swarmcast_core::scenario::Generator;
//! use swarmcast_core::sim::{RobotCommand, Simulation, TeamPlanner, TeamView};
//! /// Every robot hovers in place.
//! struct Hover;
//! impl TeamPlanner for Hover {
//!     fn name(&self) -> String { "hover".into() }
//!     fn communicates(&self) -> bool { false }
//!     fn plan_team(&mut self, _: &TeamView<'_>, out: &mut [RobotCommand]) {
//!         out.iter_mut().for_each(|c| c.control = Default::default());
//!     }
//! }
//! let scenario = Generator::SymmetricSwap.generate(0, 7);
//! let mut sim = Simulation::new(&scenario, 7);
//! sim.step(&mut Hover);
//! assert_eq!(sim.step_index(), 1);
//! ```
#![warn(missing_docs)]

pub mod bebop;
pub mod config;
pub mod episode;
pub mod estimation;
pub mod metrics;
pub mod model;
pub mod neighbourhood;
pub mod observation;
pub mod option_error;
pub mod predict;
pub mod rng;
pub mod scenario;
pub mod settings;
pub mod sim;
mod toml_input;
pub mod world;

pub use option_error::OptionError;
