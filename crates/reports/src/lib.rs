//! # swarmcast-reports
//!
//! The report generators built on the experiment library `swarmcast-eval`: each runs a study
//! and writes its results page (command, commit, date and machine at the top,
//! `swarmcast_io::results`).
//! - [`reproduce`]: the paper's evaluation end to end (Tables I and II, Figs. 4 and 5).
//! - [`mod@bench`] and [`scale`]: measured speeds, each beside a fixed [`machine_reference`].
//! - [`prediction`]: position error along the horizon (Fig. 4), split by condition.
//! - `selection` (feature `learn`): choosing a weight average of two trained models.
//! - [`soak`]: one very long episode checked for failures, stalls and leaks.
//! - [`model_cards`]: `models/README.md` from the model folders.
#![warn(missing_docs)]

pub mod bench;
pub mod machine_reference;
pub mod model_cards;
pub mod prediction;
pub mod reproduce;
pub mod scale;
#[cfg(feature = "learn")]
pub mod selection;
pub mod soak;
