//! `swarmcast generate` and `swarmcast merge`: demonstration data from the centralized planner in
//! the `random-goals` world.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Result;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use ndarray::{Array1, Array2, Array3};
use rayon::prelude::*;
use swarmcast_core::rng::{label_hash, mix64};
use swarmcast_core::scenario::Generator;
use swarmcast_core::sim::{EpisodeLog, Simulation};
use swarmcast_io::dataset::DemoLog;
use swarmcast_planners::Centralized;

use crate::select::{mpc_config, UsageError};

/// Data-set presets of the paper: the training set and the five test sets of Fig. 4.
pub const PRESETS: [(&str, usize, usize, usize); 9] = [
    ("train", 10, 10, 100_000),
    ("valid", 10, 10, 20_000),
    // Obstacle-free companions: one model serves any obstacle count only if it saw both.
    ("train-free", 10, 0, 50_000),
    ("valid-free", 10, 0, 10_000),
    ("test-4", 4, 0, 20_000),
    ("test-10", 10, 0, 20_000),
    ("test-10-10", 10, 10, 20_000),
    ("test-20", 20, 0, 20_000),
    ("test-20-10", 20, 10, 20_000),
];

#[derive(Args, Debug)]
pub struct GenerateArgs {
    /// A preset (train, valid, train-free, valid-free, test-4, test-10, test-10-10, test-20, test-20-10) sets robots, obstacles and
    /// steps; explicit flags override it.
    #[arg(long)]
    pub(crate) preset: Option<String>,
    /// Robots.
    #[arg(long)]
    pub(crate) robots: Option<usize>,
    /// Moving obstacles.
    #[arg(long)]
    pub(crate) obstacles: Option<usize>,
    /// Simulated steps in all (split into independent segments).
    #[arg(long)]
    pub(crate) steps: Option<usize>,
    /// Steps per independent segment (episode).
    #[arg(long, default_value_t = 5000)]
    pub(crate) segment_steps: usize,
    /// Seed (a preset mixes its name in, so presets differ under one seed).
    #[arg(long, default_value_t = 0)]
    pub(crate) seed: u64,
    /// Generate only shard I of N (segments k with k mod N = I), e.g. `--shard 0/4`.
    #[arg(long)]
    pub(crate) shard: Option<String>,
    /// Output .npz.
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Demonstrations flown with a non-ideal plant (default: the ideal one).
    #[command(flatten)]
    pub(crate) plant: crate::select::PlantArgs,
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// Shard files to join.
    #[arg(required = true, num_args = 1..)]
    inputs: Vec<PathBuf>,
    /// Output .npz.
    #[arg(long)]
    out: PathBuf,
}

fn parse_shard(text: &str) -> Result<(usize, usize), UsageError> {
    let bad = || {
        UsageError(format!(
            "--shard: expected I/N with 0 ≤ I < N, got `{text}`"
        ))
    };
    let (i, n) = text.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (i.parse().map_err(|_| bad())?, n.parse().map_err(|_| bad())?);
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

/// Turns one segment's episode log into a [`DemoLog`] (float32 arrays).
fn to_demo(log: &EpisodeLog, segment: i64, semi_axes: &[[f64; 3]], seed: u64) -> DemoLog {
    let f = log.frames.len();
    let n = log.frames[0].states.len();
    let m = semi_axes.len();
    let mut position = Array3::<f32>::zeros((f, n, 3));
    let mut velocity = Array3::<f32>::zeros((f, n, 3));
    let mut goal = Array3::<f32>::zeros((f, n, 3));
    let mut obstacle_position = Array3::<f32>::zeros((f, m, 3));
    let mut obstacle_velocity = Array3::<f32>::zeros((f, m, 3));
    for (k, frame) in log.frames.iter().enumerate() {
        for (i, s) in frame.states.iter().enumerate() {
            for d in 0..3 {
                position[[k, i, d]] = s[d] as f32;
                velocity[[k, i, d]] = s[3 + d] as f32;
                goal[[k, i, d]] = frame.goals[i][d] as f32;
            }
        }
        for (o, obstacle) in frame.obstacles.iter().enumerate() {
            for d in 0..3 {
                obstacle_position[[k, o, d]] = obstacle.position[d] as f32;
                obstacle_velocity[[k, o, d]] = obstacle.velocity[d] as f32;
            }
        }
    }
    let mut axes = Array2::<f32>::zeros((m, 3));
    for (o, a) in semi_axes.iter().enumerate() {
        for d in 0..3 {
            axes[[o, d]] = a[d] as f32;
        }
    }
    let failures = log
        .commands
        .iter()
        .flatten()
        .filter(|c| c.solver_failed)
        .count() as i64;
    DemoLog {
        position,
        velocity,
        goal,
        obstacle_position,
        obstacle_velocity,
        obstacle_semi_axes: axes,
        segment: Array1::from_elem(f, segment),
        dt_s: log.dt_s,
        robot_radius_m: log.robot_radius_m,
        seed,
        segment_ids: Array1::from_elem(1, segment),
        segment_solver_failures: Array1::from_elem(1, failures),
        segment_collision_events: Array1::from_elem(1, log.collisions.len() as i64),
    }
}

/// Generates the data set described by the arguments.
pub fn generate(a: GenerateArgs) -> Result<()> {
    let preset = match &a.preset {
        None => None,
        Some(name) => Some(*PRESETS.iter().find(|p| p.0 == name).ok_or_else(|| {
            UsageError(format!(
                "--preset: unknown preset `{name}` (known: {})",
                PRESETS.iter().map(|p| p.0).collect::<Vec<_>>().join(", ")
            ))
        })?),
    };
    let robots = a.robots.or(preset.map(|p| p.1)).unwrap_or(10);
    let obstacles = a.obstacles.or(preset.map(|p| p.2)).unwrap_or(10);
    let steps = a.steps.or(preset.map(|p| p.3)).unwrap_or(100_000);
    if robots == 0 || steps == 0 || a.segment_steps == 0 {
        return Err(
            UsageError("--robots, --steps and --segment-steps must be positive".into()).into(),
        );
    }
    let seed = match preset {
        Some(p) => mix64(a.seed ^ label_hash(p.0)),
        None => a.seed,
    };
    let (shard, shards) = match &a.shard {
        Some(text) => parse_shard(text)?,
        None => (0, 1),
    };
    let segments = steps.div_ceil(a.segment_steps);
    let mine: Vec<usize> = (0..segments).filter(|k| k % shards == shard).collect();
    let my_steps: usize = mine
        .iter()
        .map(|&k| a.segment_steps.min(steps - k * a.segment_steps))
        .sum();
    println!(
        "generate: {robots} robots, {obstacles} obstacles, {steps} steps in {segments} segments of ≤ {} (shard {shard}/{shards}: {} segments, {my_steps} steps), seed {seed}",
        a.segment_steps,
        mine.len()
    );
    let bar = ProgressBar::new(my_steps as u64).with_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:40}] {pos}/{len} steps  {per_sec}  {elapsed} elapsed, ETA {eta}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix("generate");
    let plant = a.plant.plant()?;
    let parts: Vec<DemoLog> = mine
        .par_iter()
        .map(|&k| {
            let mut scenario =
                Generator::RandomGoals { robots, obstacles }.generate(k as u64, seed);
            let seg_steps = a.segment_steps.min(steps - k * a.segment_steps);
            scenario.time_limit_s = seg_steps as f64 * scenario.dt_s;
            if let Some(plant) = plant {
                scenario.plant = plant;
            }
            // Iteration caps only, no wall-clock cap: the data must not depend on machine load.
            let cfg = swarmcast_mpc::MpcConfig {
                max_duration: Duration::from_secs(1),
                ..mpc_config(&scenario)
            };
            let mut planner = Centralized::new(cfg, robots, obstacles);
            let mut sim = Simulation::new(&scenario, mix64(seed ^ mix64(k as u64 + 1)));
            while !sim.finished() {
                sim.step(&mut planner);
                bar.inc(1);
            }
            let semi_axes: Vec<[f64; 3]> =
                scenario.obstacles.iter().map(|o| o.semi_axes_m).collect();
            to_demo(&sim.into_log(), k as i64, &semi_axes, seed)
        })
        .collect();
    bar.finish();
    let names: Vec<String> = mine.iter().map(|k| format!("segment {k}")).collect();
    let merged = DemoLog::merge(parts, &names)?;
    merged.write(&a.out)?;
    report(&merged, &a.out);
    Ok(())
}

fn report(log: &DemoLog, out: &Path) {
    println!(
        "wrote {}: {} frames, {} robots, {} obstacles, {} segments; solver failures {} robot-steps, collision events {}",
        out.display(),
        log.frames(),
        log.robots(),
        log.obstacles(),
        log.segment_ids.len(),
        log.segment_solver_failures.sum(),
        log.segment_collision_events.sum()
    );
}

/// Joins shard files into one data set.
pub fn merge(a: MergeArgs) -> Result<()> {
    let names: Vec<String> = a.inputs.iter().map(|p| p.display().to_string()).collect();
    let parts = a
        .inputs
        .iter()
        .map(|p| DemoLog::read(p))
        .collect::<Result<Vec<_>, _>>()?;
    let merged = DemoLog::merge(parts, &names)?;
    merged.write(&a.out)?;
    report(&merged, &a.out);
    Ok(())
}
