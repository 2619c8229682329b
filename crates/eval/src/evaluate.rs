//! Many episodes: every (scenario, team) pair over `instances` instances, in parallel, into the
//! paper's Table I summaries.
//!
//! Deterministic: with the default planner settings (iteration caps only, no wall-clock cap)
//! the summaries of one seed are identical whatever the machine load and the number of threads
//! (`RAYON_NUM_THREADS`); only the measured planning times differ.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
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

/// One (scenario, team) pair of an evaluation, as its summary names it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PairSpec {
    /// The scenario's label.
    pub scenario: String,
    /// The team's name.
    pub team: String,
    /// The learned model the team flies, if any.
    pub model: Option<String>,
    /// The robots of a mixed team that fly the other planner (their own collisions are told
    /// apart), if the team is mixed.
    pub mixed_robots: Option<Vec<usize>>,
}

/// One episode of a shard, with its place among all the evaluation's episodes.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ShardEpisode {
    /// Index among the evaluation's episodes (scenario-major, then team, then instance).
    pub job: usize,
    /// Its metrics.
    pub metrics: EpisodeMetrics,
    /// Its planning times (ms), which the summary pools.
    pub planning_times_ms: Vec<f64>,
    /// Its prediction times (ms).
    pub prediction_times_ms: Vec<f64>,
}

/// The part of an evaluation that one machine runs (`shard` of `shards`): every episode whose
/// index is `shard` modulo `shards`. [`merge_shards`] joins all of them into the evaluation the
/// unsharded run gives: each episode's seed depends on the seed and its instance only.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EvaluationShard {
    /// This shard's index, in `0..shards`.
    pub shard: usize,
    /// How many shards the evaluation is split into.
    pub shards: usize,
    /// Instances per pair.
    pub instances: u64,
    /// The evaluation's seed.
    pub seed: u64,
    /// Every pair of the whole evaluation, in order.
    pub pairs: Vec<PairSpec>,
    /// This shard's episodes, by job index.
    pub episodes: Vec<ShardEpisode>,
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
    let all = evaluate_shard(sources, teams, instances, seed, (0, 1), progress)?;
    merge_shards(&[all])
}

/// Runs shard `shard.0` of `shard.1` of the evaluation [`evaluate`] runs whole.
pub fn evaluate_shard(
    sources: &[ScenarioSource],
    teams: &[TeamSpec],
    instances: u64,
    seed: u64,
    shard: (usize, usize),
    progress: &dyn Progress,
) -> Result<EvaluationShard> {
    if instances == 0 || instances > MAX_INSTANCES {
        return Err(bad_option(
            "instances",
            format!("must be in 1..={MAX_INSTANCES}, got {instances}"),
        ));
    }
    let (index, shards) = shard;
    if shards == 0 || index >= shards {
        return Err(bad_option(
            "shard",
            format!("need 0 ≤ I < N, got {index}/{shards}"),
        ));
    }
    // Every team must fit every scenario (e.g. a mix larger than the team) before anything runs.
    let mut pairs = Vec::new();
    for source in sources {
        source.check()?;
        let scenario = source.instance(0, seed);
        for team in teams {
            team.build(&scenario, false)?;
            pairs.push(PairSpec {
                scenario: source.label(),
                team: team.name(),
                model: team.model_for().map(|(_, model)| model.label()),
                mixed_robots: team
                    .mix
                    .map(|(_, k)| TeamSpec::mixed_robots(scenario.robots.len(), k)),
            });
        }
    }
    let total = pairs.len() as u64 * instances;
    if index as u64 >= total {
        return Err(bad_option(
            "shard",
            format!("{index}/{shards} holds no episode of the {total} there are"),
        ));
    }
    let jobs: Vec<(usize, usize, usize, u64)> = (0..sources.len())
        .flat_map(|s| (0..teams.len()).flat_map(move |p| (0..instances).map(move |k| (s, p, k))))
        .enumerate()
        .filter(|(j, _)| j % shards == index)
        .map(|(j, (s, p, k))| (j, s, p, k))
        .collect();
    let task = progress.task("evaluate", jobs.len() as u64);
    let episodes: Vec<ShardEpisode> = jobs
        .par_iter()
        .map(|&(job, s, p, k)| {
            let scenario = sources[s].instance(k, seed);
            // Episodes already run in parallel: robots plan sequentially inside each.
            let mut planner = teams[p]
                .build(&scenario, false)
                .expect("checked before the run");
            let log = Simulation::new(&scenario, episode_seed(seed, k)).run(planner.as_mut());
            task.inc(1);
            let mut metrics = EpisodeMetrics::from_log(&log);
            ShardEpisode {
                job,
                planning_times_ms: std::mem::take(&mut metrics.planning_times_ms),
                prediction_times_ms: std::mem::take(&mut metrics.prediction_times_ms),
                metrics,
            }
        })
        .collect();
    drop(task);
    Ok(EvaluationShard {
        shard: index,
        shards,
        instances,
        seed,
        pairs,
        episodes,
    })
}

impl EvaluationShard {
    /// The file a shard's folder holds it in.
    pub const FILE: &'static str = "shard.json";

    /// Writes the shard into its folder `dir` (`DIR/shard.json`), where
    /// [`merge_shard_folders`] reads it; returns the file written.
    pub fn write_into(&self, dir: &std::path::Path) -> Result<std::path::PathBuf> {
        let path = dir.join(Self::FILE);
        swarmcast_io::json::write_json(&path, self)?;
        Ok(path)
    }

    /// Reads a shard that [`EvaluationShard::write_into`] wrote; errors name the file.
    pub fn read(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            crate::EvalError::Input(format!("{}: cannot read: {e}", path.display()))
        })?;
        serde_json::from_str(&text).map_err(|e| {
            crate::EvalError::Input(format!("{}: not an evaluation shard: {e}", path.display()))
        })
    }
}

/// [`merge_shards`] of the shards in these folders (each `DIR/shard.json`, as `evaluate --shard`
/// writes them).
pub fn merge_shard_folders(dirs: &[std::path::PathBuf]) -> Result<Evaluation> {
    let shards = (dirs.iter())
        .map(|dir| EvaluationShard::read(&dir.join(EvaluationShard::FILE)))
        .collect::<Result<Vec<_>>>()?;
    merge_shards(&shards)
}

/// Joins the shards of one evaluation into its summaries and episodes, equal to those of the
/// unsharded run. The shards must be of the same evaluation and hold every episode once.
pub fn merge_shards(shards: &[EvaluationShard]) -> Result<Evaluation> {
    let Some(first) = shards.first() else {
        return Err(bad_option("shards", "give at least one shard"));
    };
    for (i, s) in shards.iter().enumerate() {
        let same = s.shards == first.shards
            && s.instances == first.instances
            && s.seed == first.seed
            && s.pairs == first.pairs;
        if !same {
            return Err(bad_option(
                format!("shards[{i}]").as_str(),
                "is a shard of another evaluation (its scenarios, planners, instances, seed or \
                 number of shards differ from the first's)",
            ));
        }
    }
    let mut indices: Vec<usize> = shards.iter().map(|s| s.shard).collect();
    indices.sort_unstable();
    if indices != (0..first.shards).collect::<Vec<_>>() {
        return Err(bad_option(
            "shards",
            format!(
                "need each of the {} shards once, got shards {indices:?}",
                first.shards
            ),
        ));
    }
    let per_pair = first.instances as usize;
    let total = first.pairs.len() * per_pair;
    let mut slots: Vec<Option<EpisodeMetrics>> = vec![None; total];
    for s in shards {
        for e in &s.episodes {
            let slot = slots.get_mut(e.job).filter(|_| e.job % s.shards == s.shard);
            match slot {
                Some(slot @ None) => {
                    let mut m = e.metrics.clone();
                    m.planning_times_ms = e.planning_times_ms.clone();
                    m.prediction_times_ms = e.prediction_times_ms.clone();
                    *slot = Some(m);
                }
                _ => {
                    return Err(bad_option(
                        format!("shards[{}]", s.shard).as_str(),
                        format!(
                            "episode {} is not one of this shard's, or comes twice",
                            e.job
                        ),
                    ))
                }
            }
        }
    }
    let mut episodes = Vec::with_capacity(total);
    for (job, slot) in slots.into_iter().enumerate() {
        match slot {
            Some(m) => episodes.push(m),
            None => {
                return Err(bad_option(
                    "shards",
                    format!("episode {job} of {total} is missing"),
                ))
            }
        }
    }
    let summaries = first
        .pairs
        .iter()
        .enumerate()
        .map(|(i, pair)| summarise(pair, &episodes[i * per_pair..(i + 1) * per_pair]))
        .collect();
    Ok(Evaluation {
        summaries,
        episodes,
    })
}

/// One pair's Table I row from its episodes, in instance order.
fn summarise(pair: &PairSpec, episodes: &[EpisodeMetrics]) -> Summary {
    let mut summary = Summary::of(&pair.scenario, &pair.team, episodes);
    summary.model = pair.model.clone();
    if let Some(mixed) = &pair.mixed_robots {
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
    summary
}

/// Writes an evaluation's outputs into `out`: `summary.json`, `summary.md` (the Table I layout,
/// also returned) and `episodes.json` (every episode's metrics). Each file is written atomically.
pub fn write_evaluation(out: &std::path::Path, evaluation: &Evaluation) -> Result<String> {
    use swarmcast_io::json::write_json;
    write_json(&out.join("episodes.json"), &evaluation.episodes)?;
    write_json(&out.join("summary.json"), &evaluation.summaries)?;
    let table = crate::tables::summary_markdown(&evaluation.summaries);
    swarmcast_io::atomic::write_bytes_atomic(&out.join("summary.md"), table.as_bytes())?;
    Ok(table)
}
