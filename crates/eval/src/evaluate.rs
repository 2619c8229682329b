//! Many episodes: every (scenario, team) pair over `instances` instances, in parallel, into the
//! paper's Table I summaries.
//!
//! Deterministic: with the default planner settings (iteration caps only, no wall-clock cap)
//! the summaries of one seed are identical whatever the machine load and the number of threads
//! (`RAYON_NUM_THREADS`); only the measured planning times differ.

use rayon::prelude::*;
use serde::Serialize;
use swarmcast_core::metrics::{EpisodeMetrics, Summary};
use swarmcast_core::sim::Simulation;

use crate::episode::episode_seed;
use crate::error::{bad_option, Result};
use crate::progress::Progress;
use crate::scenarios::ScenarioSource;
use crate::team::TeamSpec;

/// Largest number of instances per (scenario, team) pair.
pub const MAX_INSTANCES: u64 = 1_000_000;

/// The outcome of [`evaluate`].
#[derive(Clone, Debug, Serialize)]
pub struct Evaluation {
    /// One summary per (scenario, team) pair, scenario-major.
    pub summaries: Vec<Summary>,
    /// Every episode's metrics, in the same order (instances in order within a pair).
    pub episodes: Vec<EpisodeMetrics>,
}

/// Runs `instances` episodes of every (scenario, team) pair under `seed`; episodes run in
/// parallel (rayon), robots sequentially within each.
pub fn evaluate(
    sources: &[ScenarioSource],
    teams: &[TeamSpec],
    instances: u64,
    seed: u64,
    progress: &dyn Progress,
) -> Result<Evaluation> {
    if instances == 0 || instances > MAX_INSTANCES {
        return Err(bad_option(
            "instances",
            format!("must be in 1..={MAX_INSTANCES}, got {instances}"),
        ));
    }
    // Every team must fit every scenario (e.g. a mix larger than the team) before anything runs.
    for source in sources {
        source.check()?;
        let scenario = source.instance(0, seed);
        for team in teams {
            team.build(&scenario, false)?;
        }
    }
    let jobs: Vec<(usize, usize, u64)> = (0..sources.len())
        .flat_map(|s| (0..teams.len()).flat_map(move |p| (0..instances).map(move |k| (s, p, k))))
        .collect();
    let task = progress.task("evaluate", jobs.len() as u64);
    let metrics: Vec<EpisodeMetrics> = jobs
        .par_iter()
        .map(|&(s, p, k)| {
            let scenario = sources[s].instance(k, seed);
            // Episodes already run in parallel: robots plan sequentially inside each.
            let mut planner = teams[p]
                .build(&scenario, false)
                .expect("checked before the run");
            let log = Simulation::new(&scenario, episode_seed(seed, k)).run(planner.as_mut());
            task.inc(1);
            EpisodeMetrics::from_log(&log)
        })
        .collect();
    drop(task);
    let per_pair = instances as usize;
    let mut summaries = Vec::new();
    for (s, source) in sources.iter().enumerate() {
        for (p, team) in teams.iter().enumerate() {
            let first = (s * teams.len() + p) * per_pair;
            let episodes = &metrics[first..first + per_pair];
            // Every instance of a source shares its sensing, plant and team size.
            let first_instance = source.instance(0, seed);
            let mut summary = Summary::of(&source.label(), &team.name(), episodes);
            summary.model = team.model_for().map(|(_, model)| model.label());
            if let Some((_, k)) = team.mix {
                let n = first_instance.robots.len();
                let mixed = TeamSpec::mixed_robots(n, k);
                let own = |i: &usize| !mixed.contains(i);
                summary.own_robot_collision_instances = Some(
                    episodes
                        .iter()
                        .filter(|e| {
                            e.colliding_pairs.iter().any(|pair| pair.iter().any(own))
                                || e.obstacle_colliders.iter().any(own)
                        })
                        .count(),
                );
            }
            summaries.push(summary);
        }
    }
    Ok(Evaluation {
        summaries,
        episodes: metrics,
    })
}
