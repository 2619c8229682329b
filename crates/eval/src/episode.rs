//! One episode: run, measure, write.

use std::path::Path;

use swarmcast_core::metrics::EpisodeMetrics;
use swarmcast_core::scenario::Scenario;
use swarmcast_core::sim::Simulation;
use swarmcast_io::{json::write_json, npz::write_episode_npz, plot};

use crate::error::Result;
use crate::scenarios::ScenarioSource;
use crate::team::TeamSpec;

pub use swarmcast_core::episode::{episode_seed, Episode};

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

/// Writes `DIR/episode.npz`, `DIR/metrics.json`, `DIR/trajectories.png` (and `DIR/replay.gif`
/// with `gif`), each to a temporary name first.
pub fn write_episode_outputs(out: &Path, episode: &Episode, gif: bool) -> Result<()> {
    write_episode_npz(&out.join("episode.npz"), &episode.log)?;
    write_json(&out.join("metrics.json"), &episode.metrics)?;
    plot::write_trajectory_png(&out.join("trajectories.png"), &episode.log, &episode.world)?;
    if gif {
        plot::write_replay_gif(&out.join("replay.gif"), &episode.log, &episode.world, 4)?;
    }
    Ok(())
}
