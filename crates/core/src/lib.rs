//! # swarmcast-core
//!
//! The fast core of swarmcast, free of any deep-learning dependency: the Parrot Bebop 2 model
//! ([`model`]), the 3D world with moving ellipsoid obstacles ([`world`]), scenarios and their
//! generators ([`scenario`]), the simulation loop with its information boundary ([`sim`]) and the
//! episode metrics of the paper's Table I ([`metrics`]).
//!
//! ```
//! use swarmcast_core::scenario::Generator;
//! use swarmcast_core::sim::{Decentralized, Simulation};
//! # use swarmcast_core::sim::{Observation, RobotCommand, RobotPlanner};
//! # struct Hover;
//! # impl RobotPlanner for Hover {
//! #     fn name(&self) -> String { "hover".into() }
//! #     fn plan(&mut self, _: &Observation<'_>, out: &mut RobotCommand) { out.control = Default::default(); }
//! # }
//! let scenario = Generator::SymmetricSwap.generate(0, 7);
//! let mut team = Decentralized::new((0..6).map(|_| Box::new(Hover) as _).collect());
//! let mut sim = Simulation::new(&scenario, 7);
//! sim.step(&mut team);
//! assert_eq!(sim.step_index(), 1);
//! ```
#![warn(missing_docs)]

pub mod metrics;
pub mod model;
pub mod predict;
pub mod rng;
pub mod scenario;
pub mod sim;
pub mod world;
