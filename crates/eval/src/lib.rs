//! # swarmcast-eval
//!
//! swarmcast's experiments as library functions with typed options and results: what the
//! `swarmcast` command line calls, and what a study of one's own calls from Rust.
//! - [`scenarios`]: where scenarios come from ([`ScenarioSource`]: a built-in family or a file,
//!   with plant, planner-settings and wall-clock-cap overrides) and the Table I list.
//! - [`team`]: team specifications ([`TeamSpec`]: `cvm`, `rnn`, `cvm+bvc:2`, …) and their
//!   construction for a scenario.
//! - [`episode`] and [`mod@evaluate`]: one episode, and many in parallel into Table I summaries —
//!   deterministic for a seed whatever the load and thread count.
//! - [`generate`]: demonstration data sets; [`tables`]: Markdown tables.
//!
//! The report generators built on it (the paper's reproduction, benchmarks, prediction curves,
//! model selection, soak runs, model cards) are the `swarmcast-reports` crate.
//!
//! Long calls report through a [`Progress`] ([`NoProgress`] stays silent).
//!
//! ```
//! use swarmcast_core::scenario::Generator;
//! use swarmcast_eval::{evaluate, NoProgress, ScenarioSource, TeamSpec};
//! use swarmcast_planners::PlannerKind;
//!
//! let swaps = [ScenarioSource::builtin(Generator::SymmetricSwap)];
//! let teams = [TeamSpec::uniform(PlannerKind::Cvm)];
//! let result = evaluate(&swaps, &teams, 2, 0, &NoProgress).unwrap();
//! let row = &result.summaries[0];
//! assert_eq!((row.instances, row.collision_instances), (2, 0));
//! assert!(row.duration_s.unwrap().mean > 4.0);
//! ```
#![warn(missing_docs)]

pub mod episode;
pub mod error;
pub mod evaluate;
pub mod generate;
pub mod progress;
pub mod scenarios;
pub mod tables;
pub mod team;

pub use episode::{episode_seed, run_episode, run_scenario, write_episode_outputs, Episode};
pub use error::{EvalError, Result};
pub use evaluate::{evaluate, Evaluation};
pub use progress::{NoProgress, Progress, Task};
pub use scenarios::{Overrides, ScenarioSource, Size, TABLE_ONE};
pub use team::TeamSpec;
