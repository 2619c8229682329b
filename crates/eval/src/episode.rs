//! One episode: run, measure, write.

use swarmcast_core::metrics::EpisodeMetrics;
use swarmcast_core::scenario::Scenario;
use swarmcast_core::sim::Simulation;

use crate::error::Result;
use crate::scenarios::ScenarioSource;
use crate::team::TeamSpec;

pub use swarmcast_core::episode::{episode_seed, Episode};
pub use swarmcast_io::episode::write_episode_outputs;

/// Runs instance `instance` of `source` under `seed` with `team` (robots planning in parallel
/// within each step when `parallel`).
pub fn run_episode(
    source: &ScenarioSource,
    team: &TeamSpec,
    instance: u64,
    seed: u64,
    parallel: bool,
) -> Result<Episode> {
    let scenario = source.instance(instance, seed);
    run_scenario(&scenario, team, episode_seed(seed, instance), parallel)
}

/// Runs one concrete scenario with `team`, the episode's random stream seeded with
/// `episode_seed` (what [`run_episode`] uses for instance k under seed s: [`episode_seed`]`(s, k)`).
pub fn run_scenario(
    scenario: &Scenario,
    team: &TeamSpec,
    episode_seed: u64,
    parallel: bool,
) -> Result<Episode> {
    let mut planner = team.build(scenario, parallel)?;
    let log = Simulation::new(scenario, episode_seed).run(planner.as_mut());
    let mut metrics = EpisodeMetrics::from_log(&log);
    metrics.model = team.model_for().map(|(_, m)| m.label());
    Ok(Episode {
        log,
        metrics,
        world: scenario.world,
    })
}
