//! A finished episode and the seed of each episode of a sweep: shared by the simulator's
//! evaluations and the robot runtime's arena, so that both name episodes the same way.

use crate::metrics::EpisodeMetrics;
use crate::rng::mix64;
use crate::sim::EpisodeLog;
use crate::world::WorldBox;

/// Episode seed of instance `k` under the user seed: distinct per instance, reproducible, a
/// function of the two numbers only (never of how the work is split).
pub fn episode_seed(seed: u64, k: u64) -> u64 {
    mix64(seed ^ mix64(k))
}

/// An episode's log and metrics.
#[derive(Clone, Debug)]
pub struct Episode {
    /// Everything it produced.
    pub log: EpisodeLog,
    /// Its Table I metrics.
    pub metrics: EpisodeMetrics,
    /// The world it was flown in.
    pub world: WorldBox,
}
