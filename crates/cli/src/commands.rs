//! Subcommands: argument structs (the literal flags) and what each one does.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use swarmcast_core::metrics::{EpisodeMetrics, Summary};
use swarmcast_core::scenario::{ScenarioError, BUILTIN_SCENARIOS};
use swarmcast_core::sim::{EpisodeLog, Simulation};
use swarmcast_io::{json::write_json, npz::write_episode_npz, plot};

use crate::report::{episode_table, summary_markdown};
use crate::select::{PlannerChoice, PlantArgs, ScenarioSource, UsageError, PLANNERS};

/// Communication-free multi-robot motion planning for quadrotors among moving obstacles.
#[derive(Parser, Debug)]
#[command(name = "swarmcast", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Runs the RNN-MPC planner on the shipped model on a 6-robot asymmetric swap; writes metrics, figure and replay.
    Demo(DemoArgs),
    /// Lists the built-in scenarios and planners.
    Scenarios,
    /// Runs one episode → DIR/episode.npz, DIR/metrics.json, DIR/trajectories.png.
    Run(RunArgs),
    /// Runs many episodes → DIR/summary.json, DIR/summary.md (Table I layout).
    Evaluate(EvaluateArgs),
    /// Measures NMPC, planner and simulation speed → DIR/bench.json.
    Bench(BenchArgs),
    /// Generates demonstration data with the centralized planner → FILE.npz.
    Generate(crate::generate::GenerateArgs),
    /// Joins data-set shards → FILE.npz.
    Merge(crate::generate::MergeArgs),
    /// Position error along the horizon of CVM, learned models and open-loop MPC → DIR/prediction.{json,png}.
    EvalPrediction(crate::predict_eval::EvalPredictionArgs),
    /// The paper's evaluation end to end → DIR/report.md (Tables I and II, Figs. 4 and 5, timing).
    Reproduce(crate::reproduce::ReproduceArgs),
    /// Trains the interaction-aware LSTM or the query-only baseline → DIR/{model.safetensors, config.json}.
    #[cfg(feature = "learn")]
    Train(TrainArgs),
    /// Weighted average of trained models of one architecture and scaler → DIR/{model.safetensors, config.json}.
    #[cfg(feature = "learn")]
    Average(AverageArgs),
    /// Chooses among weight averages of two models by validation prediction error and closed-loop runs → DIR/{model.safetensors, config.json, selection.md}.
    #[cfg(feature = "learn")]
    SelectAverage(crate::model_selection::SelectAverageArgs),
}

#[derive(Args, Debug, Clone)]
struct ScenarioArgs {
    /// Robots for `random-goals` (default 10).
    #[arg(long)]
    robots: Option<usize>,
    /// Obstacles for `random-goals` (default 10).
    #[arg(long)]
    obstacles: Option<usize>,
    #[command(flatten)]
    plant: PlantArgs,
    /// The cvm and rnn robots plan from their own state predicted through their commands still in
    /// flight (with --command-delay), neighbours and obstacles predicted as far ahead.
    #[arg(long)]
    compensate_latency: bool,
}

#[derive(Args, Debug)]
struct DemoArgs {
    /// Output folder.
    #[arg(long, default_value = "out/demo")]
    out: PathBuf,
    /// Instance of the asymmetric swap.
    #[arg(long, default_value_t = 0)]
    instance: u64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Model folder (default models/interaction).
    #[arg(long)]
    model: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct RunArgs {
    /// Built-in scenario name or a scenario .toml file.
    #[arg(long)]
    scenario: String,
    /// Planner name (see `swarmcast scenarios`); `cvm+bvc:2` mixes in 2 BVC robots.
    #[arg(long)]
    planner: String,
    /// Mixed team: FAMILY:COUNT robots of another decentralized planner (e.g. `bvc:2`).
    #[arg(long)]
    mix: Option<String>,
    /// Model folder of the rnn planner (default models/interaction).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Instance index of a built-in scenario.
    #[arg(long, default_value_t = 0)]
    instance: u64,
    /// Seed of the scenario generator and of the episode's randomness.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Also write an animated replay (replay.gif).
    #[arg(long)]
    gif: bool,
    #[command(flatten)]
    counts: ScenarioArgs,
}

#[derive(Args, Debug)]
struct EvaluateArgs {
    /// Scenario names or files (repeat the flag or give several).
    #[arg(long, num_args = 1.., required = true)]
    scenario: Vec<String>,
    /// Planner names (repeat the flag or give several); `cvm+bvc:2` mixes in 2 BVC robots.
    #[arg(long, num_args = 1.., required = true)]
    planner: Vec<String>,
    /// Mixed teams for every planner: FAMILY:COUNT robots of another decentralized planner.
    #[arg(long)]
    mix: Option<String>,
    /// Model folder of the rnn planner (default models/interaction).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Instances per scenario.
    #[arg(long, default_value_t = 50)]
    instances: u64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    counts: ScenarioArgs,
}

#[derive(Args, Debug)]
struct BenchArgs {
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Simulated steps for the simulation-speed measurement.
    #[arg(long, default_value_t = 20000)]
    steps: usize,
    /// Model folder whose prediction is timed.
    #[arg(long, default_value = crate::select::DEFAULT_MODEL_DIR)]
    model: PathBuf,
    /// Only time the learned prediction.
    #[arg(long)]
    predict_only: bool,
}

#[cfg(feature = "learn")]
#[derive(Args, Debug)]
pub(crate) struct TrainArgs {
    /// Training data sets (.npz from `swarmcast generate`).
    #[arg(long, num_args = 1.., required = true)]
    pub(crate) data: Vec<PathBuf>,
    /// Validation data sets.
    #[arg(long, num_args = 1.., required = true)]
    pub(crate) valid: Vec<PathBuf>,
    /// `interaction` (the paper's model) or `query-only` (the paper's simple RNN).
    #[arg(long, default_value = "interaction")]
    pub(crate) model: String,
    /// Output folder, e.g. models/interaction.
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// L2 factor λ on the weight matrices (the paper states 0.01; the original code applied none).
    #[arg(long, default_value_t = 0.0)]
    pub(crate) l2: f64,
    /// Adam learning rate (e.g. 1e-4 for a second, fine-tuning stage with `--init-from`).
    #[arg(long, default_value_t = 1e-3)]
    pub(crate) lr: f64,
    /// Epoch cap.
    #[arg(long, default_value_t = 50)]
    pub(crate) epochs: usize,
    /// Early-stopping patience.
    #[arg(long, default_value_t = 4)]
    pub(crate) patience: usize,
    /// Batch size.
    #[arg(long, default_value_t = 512)]
    pub(crate) batch: usize,
    /// Random windows per epoch.
    #[arg(long, default_value_t = 20_480)]
    pub(crate) windows_per_epoch: usize,
    /// Validation windows.
    #[arg(long, default_value_t = 4_096)]
    pub(crate) valid_windows: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub(crate) seed: u64,
    /// Continue from DIR/checkpoint.* after an interruption.
    #[arg(long)]
    pub(crate) resume: bool,
    /// Start from the weights of another model file (fine-tuning) instead of a random initialisation.
    #[arg(long)]
    pub(crate) init_from: Option<PathBuf>,
}

#[cfg(feature = "learn")]
#[derive(Args, Debug)]
pub(crate) struct AverageArgs {
    /// Model folders (model.safetensors + config.json), at least two, e.g. two stages of one run.
    #[arg(long, num_args = 2.., required = true)]
    pub(crate) model: Vec<PathBuf>,
    /// One weight per model, ≥ 0, summing to 1 (default: equal weights).
    #[arg(long, num_args = 1..)]
    pub(crate) weight: Vec<f64>,
    /// Output folder.
    #[arg(long)]
    pub(crate) out: PathBuf,
}

#[cfg(feature = "learn")]
pub(crate) fn average(a: AverageArgs) -> Result<()> {
    let weights = if a.weight.is_empty() {
        vec![1.0 / a.model.len() as f64; a.model.len()]
    } else {
        a.weight
    };
    swarmcast_learn::average::average_models(&a.model, &weights, None, &a.out)?;
    let parts: Vec<String> = a
        .model
        .iter()
        .zip(&weights)
        .map(|(m, w)| format!("{w} × {}", m.display()))
        .collect();
    println!(
        "wrote {}/model.safetensors and {}/config.json = {}",
        a.out.display(),
        a.out.display(),
        parts.join(" + ")
    );
    Ok(())
}

#[cfg(feature = "learn")]
pub(crate) fn train(a: TrainArgs) -> Result<()> {
    use swarmcast_learn::train::{train, TrainOptions};
    let kind = match a.model.as_str() {
        "interaction" => swarmcast_lstm::ModelKind::Interaction,
        "query-only" => swarmcast_lstm::ModelKind::QueryOnly,
        other => {
            return Err(UsageError(format!(
                "--model: `{other}` is not interaction or query-only"
            ))
            .into())
        }
    };
    // candle's CPU kernels are faster on one thread for this small network.
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        std::env::set_var("RAYON_NUM_THREADS", "1");
    }
    let opts = TrainOptions {
        max_epochs: a.epochs,
        patience: a.patience,
        batch: a.batch,
        l2: a.l2,
        learning_rate: a.lr,
        windows_per_epoch: a.windows_per_epoch,
        valid_windows: a.valid_windows,
        seed: a.seed,
        resume: a.resume,
        init_from: a.init_from,
        ..TrainOptions::paper(a.data, a.valid, kind, a.out.clone())
    };
    let report = train(&opts)?;
    println!(
        "trained {} epochs (best {} with validation MSE {:.5} on scaled velocities) in {:.0} s; {} training windows available; wrote {}/model.safetensors and {}/config.json",
        report.state.epoch,
        report.state.best_epoch,
        report.state.best_valid,
        report.state.wall_s,
        report.train_windows,
        a.out.display(),
        a.out.display()
    );
    Ok(())
}

/// Runs `instances` episodes of every (scenario, planner) pair in parallel with a progress bar;
/// returns one summary per pair (scenario-major) and every episode's metrics.
pub fn run_evaluation(
    sources: &[ScenarioSource],
    planners: &[PlannerChoice],
    instances: u64,
    seed: u64,
) -> Result<(Vec<Summary>, Vec<EpisodeMetrics>)> {
    // Every planner must fit every scenario (e.g. a mix larger than the team) before anything runs.
    for source in sources {
        let scenario = source.instance(0, seed);
        for planner in planners {
            planner.build(&scenario, false)?;
        }
    }
    if instances == 0 {
        return Err(UsageError("--instances: must be at least 1".into()).into());
    }
    let jobs: Vec<(usize, usize, u64)> = (0..sources.len())
        .flat_map(|s| (0..planners.len()).flat_map(move |p| (0..instances).map(move |k| (s, p, k))))
        .collect();
    let bar = ProgressBar::new(jobs.len() as u64).with_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:40}] {pos}/{len} episodes  {elapsed} elapsed, ETA {eta}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix("evaluate");
    let metrics: Vec<(usize, usize, EpisodeMetrics)> = jobs
        .par_iter()
        .map(|&(s, p, k)| {
            let scenario = sources[s].instance(k, seed);
            // Episodes already run in parallel: robots plan sequentially inside each.
            let mut team = planners[p]
                .build(&scenario, false)
                .expect("checked before the run");
            let log = Simulation::new(&scenario, episode_seed(seed, k)).run(team.as_mut());
            bar.inc(1);
            (s, p, EpisodeMetrics::from_log(&log))
        })
        .collect();
    bar.finish_and_clear();
    let mut summaries = Vec::new();
    for (s, source) in sources.iter().enumerate() {
        for (p, planner) in planners.iter().enumerate() {
            let episodes: Vec<EpisodeMetrics> = metrics
                .iter()
                .filter(|(ms, mp, _)| *ms == s && *mp == p)
                .map(|(_, _, m)| m.clone())
                .collect();
            summaries.push(Summary::of(&source.label(), &planner.name(), &episodes));
        }
    }
    Ok((summaries, metrics.into_iter().map(|(_, _, m)| m).collect()))
}

/// Runs a parsed command line.
pub fn dispatch(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Demo(a) => demo(a),
        Command::Scenarios => {
            println!("Built-in scenarios:");
            for (name, about) in BUILTIN_SCENARIOS {
                println!("  {name:<16} {about}");
            }
            println!("\nPlanners:");
            for (name, about) in PLANNERS {
                println!("  {name:<16} {about}");
            }
            Ok(())
        }
        Command::Run(a) => run(a),
        Command::Evaluate(a) => evaluate(a),
        Command::Bench(a) => crate::bench::bench(&a.out, a.steps, &a.model, a.predict_only),
        Command::Generate(a) => crate::generate::generate(a),
        Command::Merge(a) => crate::generate::merge(a),
        Command::EvalPrediction(a) => crate::predict_eval::eval_prediction(a),
        Command::Reproduce(a) => crate::reproduce::reproduce(a),
        #[cfg(feature = "learn")]
        Command::Train(a) => train(a),
        #[cfg(feature = "learn")]
        Command::Average(a) => average(a),
        #[cfg(feature = "learn")]
        Command::SelectAverage(a) => {
            let selection = crate::model_selection::select_average(&a)?;
            println!("{}", crate::model_selection::selection_table(&selection));
            println!(
                "chose weight {} of {}; wrote {}/model.safetensors, config.json, selection.md and selection.json",
                selection.chosen_weight,
                a.model[1].display(),
                a.out.display()
            );
            Ok(())
        }
    }
}

/// Exit code of an error: 2 for bad input (scenario or usage), 1 otherwise.
pub fn exit_code(err: &anyhow::Error) -> u8 {
    let bad_input = err.chain().any(|e| {
        e.downcast_ref::<ScenarioError>().is_some()
            || e.downcast_ref::<UsageError>().is_some()
            || e.downcast_ref::<swarmcast_io::dataset::DatasetError>()
                .is_some()
            || e.downcast_ref::<swarmcast_lstm::ModelError>().is_some()
            || learn_bad_input(e)
    });
    if bad_input {
        2
    } else {
        1
    }
}

#[cfg(feature = "learn")]
fn learn_bad_input(e: &(dyn std::error::Error + 'static)) -> bool {
    matches!(
        e.downcast_ref::<swarmcast_learn::LearnError>(),
        Some(swarmcast_learn::LearnError::Dataset(_) | swarmcast_learn::LearnError::Data(_))
    )
}

#[cfg(not(feature = "learn"))]
fn learn_bad_input(_: &(dyn std::error::Error + 'static)) -> bool {
    false
}

/// Episode seed of instance `k` under the user seed: distinct per instance, reproducible.
pub(crate) fn episode_seed(seed: u64, k: u64) -> u64 {
    swarmcast_core::rng::mix64(seed ^ swarmcast_core::rng::mix64(k))
}

/// Writes the three outputs of one episode into `out`.
pub(crate) fn write_episode_outputs(
    out: &Path,
    log: &EpisodeLog,
    metrics: &EpisodeMetrics,
    world: &swarmcast_core::world::WorldBox,
    gif: bool,
) -> Result<()> {
    write_episode_npz(&out.join("episode.npz"), log)?;
    write_json(&out.join("metrics.json"), metrics)?;
    plot::write_trajectory_png(&out.join("trajectories.png"), log, world)?;
    if gif {
        plot::write_replay_gif(&out.join("replay.gif"), log, world, 4)?;
    }
    Ok(())
}

fn run(a: RunArgs) -> Result<()> {
    let source = ScenarioSource::resolve(&a.scenario, a.counts.robots, a.counts.obstacles)?
        .with_plant(a.counts.plant.plant()?);
    let planner =
        PlannerChoice::parse_with_model(&a.planner, a.mix.as_deref(), a.model.as_deref())?
            .with_latency_compensation(a.counts.compensate_latency);
    let scenario = source.instance(a.instance, a.seed);
    let mut team = planner.build(&scenario, true)?;
    let log = Simulation::new(&scenario, episode_seed(a.seed, a.instance)).run(team.as_mut());
    let metrics = EpisodeMetrics::from_log(&log);
    write_episode_outputs(&a.out, &log, &metrics, &scenario.world, a.gif)?;
    print!("{}", episode_table(&metrics));
    println!(
        "wrote {}/{{episode.npz, metrics.json, trajectories.png{}}}",
        a.out.display(),
        if a.gif { ", replay.gif" } else { "" }
    );
    Ok(())
}

fn demo(a: DemoArgs) -> Result<()> {
    let source = ScenarioSource::resolve("asymmetric-swap", None, None)?;
    // The paper's planner: decentralized RNN-MPC on the shipped model.
    let planner = PlannerChoice::parse_with_model("rnn", None, a.model.as_deref())?;
    let scenario = source.instance(a.instance, a.seed);
    println!(
        "demo: 6-robot asymmetric swap (instance {}, seed {}) with the `{}` planner (model {})",
        a.instance,
        a.seed,
        planner.name(),
        a.model
            .as_deref()
            .unwrap_or(Path::new(crate::select::DEFAULT_MODEL_DIR))
            .display()
    );
    let mut team = planner.build(&scenario, true)?;
    let log = Simulation::new(&scenario, episode_seed(a.seed, a.instance)).run(team.as_mut());
    let metrics = EpisodeMetrics::from_log(&log);
    write_episode_outputs(&a.out, &log, &metrics, &scenario.world, true)?;
    print!("{}", episode_table(&metrics));
    println!(
        "wrote {0}/episode.npz, {0}/metrics.json, {0}/trajectories.png and {0}/replay.gif",
        a.out.display()
    );
    Ok(())
}

fn evaluate(a: EvaluateArgs) -> Result<()> {
    let plant = a.counts.plant.plant()?;
    let sources = a
        .scenario
        .iter()
        .map(|s| {
            ScenarioSource::resolve(s, a.counts.robots, a.counts.obstacles)
                .map(|source| source.with_plant(plant))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let planners = a
        .planner
        .iter()
        .map(|p| {
            PlannerChoice::parse_with_model(p, a.mix.as_deref(), a.model.as_deref())
                .map(|c| c.with_latency_compensation(a.counts.compensate_latency))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let (summaries, metrics) = run_evaluation(&sources, &planners, a.instances, a.seed)?;
    write_json(&a.out.join("episodes.json"), &metrics)?;
    write_json(&a.out.join("summary.json"), &summaries)?;
    let table = summary_markdown(&summaries);
    swarmcast_io::atomic::write_bytes_atomic(&a.out.join("summary.md"), table.as_bytes())
        .with_context(|| "writing summary.md")?;
    print!("{table}");
    println!(
        "wrote {0}/summary.json, {0}/summary.md, {0}/episodes.json",
        a.out.display()
    );
    Ok(())
}
