//! # swarmcast-data
//!
//! The predictor's learning data: demonstration data sets ([`dataset`], `.npz` files Python can
//! open), the training windows cut from them ([`windows`]) and their sensed copies, what a robot
//! with motion capture sees ([`sensed`]). Written atomically through `swarmcast-io`.
#![warn(missing_docs)]

pub mod dataset;
pub mod sensed;
pub mod windows;
