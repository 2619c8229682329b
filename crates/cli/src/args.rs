//! The command line: a near-literal record of the flags (clap). A flag that sets a library
//! option has that option's field name (`#[arg(long = "epochs")] max_epochs`), so that
//! [`crate::set::options`] lays the flags over the library's defaults by name and an error in a
//! field names the flag that set it. No experiment logic lives here.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use serde::Serialize;
use swarmcast_lstm::ModelSource;

pub use swarmcast_flags::{model_source, shard, PlantArgs, ScenarioArgs, SetArgs};

/// Communication-free multi-robot motion planning for quadrotors among moving obstacles.
#[derive(Parser, Debug)]
#[command(name = "swarmcast", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
    /// Write into an output folder that holds files no swarmcast run wrote (they are left alone).
    #[arg(long, global = true)]
    pub force: bool,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Runs the RNN-MPC planner on the shipped model on a 6-robot asymmetric swap; writes metrics, figure and replay.
    Demo(DemoArgs),
    /// Lists the built-in scenarios, planners and shipped models.
    Scenarios,
    /// Runs one episode → DIR/episode.npz, DIR/metrics.json, DIR/trajectories.png.
    Run(RunArgs),
    /// Runs many episodes → DIR/summary.json, DIR/summary.md (Table I layout).
    Evaluate(EvaluateArgs),
    /// Measures NMPC, planner and simulation speed → DIR/bench.{json,md}.
    Bench(BenchArgs),
    /// Generates demonstration data with the centralized planner (or a decentralized team) → FILE.npz.
    Generate(GenerateArgs),
    /// Joins data-set shards → FILE.npz, or evaluation shards → DIR/summary.json as the unsharded run.
    Merge(MergeArgs),
    /// Writes models/README.md, the shipped models' cards, from their folders.
    ModelCards(ModelCardsArgs),
    /// Position error along the horizon of CVM, learned models and open-loop MPC, also split by the query's speed and nearest robot → DIR/prediction.{json,md,png}.
    EvalPrediction(EvalPredictionArgs),
    /// The paper's evaluation end to end → DIR/report.md (Tables I and II, Figs. 4 and 5, timing).
    Reproduce(ReproduceArgs),
    /// Trains the interaction-aware LSTM or the query-only baseline → DIR/{model.safetensors, config.json}.
    #[cfg(feature = "learn")]
    Train(TrainArgs),
    /// Weighted average of trained models of one architecture and scaler → DIR/{model.safetensors, config.json}.
    #[cfg(feature = "learn")]
    Average(AverageArgs),
    /// Chooses among weight averages of two models by validation prediction error and closed-loop runs → DIR/{model.safetensors, config.json, selection.md}.
    #[cfg(feature = "learn")]
    SelectAverage(SelectAverageArgs),
    /// One very long episode checked for failures, stalls, leaks and non-finite values → DIR/{soak.jsonl, soak.json}.
    Soak(SoakArgs),
}

impl Command {
    /// What decides whether a rerun may reuse the folder's cached files (`Reuse::SameSettings`):
    /// for `reproduce` the settings its data sets and trained models depend on, else the command
    /// line as typed.
    pub fn settings_key(&self) -> String {
        match self {
            Command::Reproduce(a) => format!(
                "reproduce seed={} quick={} retrain={} instances={:?}",
                a.seed.unwrap_or(0),
                a.quick,
                a.retrain,
                a.instances
            ),
            _ => std::env::args().skip(1).collect::<Vec<_>>().join(" "),
        }
    }
}

/// `swarmcast demo`.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// Instance of the asymmetric swap.
    #[arg(long, default_value_t = 0)]
    pub instance: u64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Model: a shipped name or a folder (default: the shipped default).
    #[arg(long, value_parser = model_source)]
    pub model: Option<ModelSource>,
}

/// What `run`, `soak` and `evaluate` fly.
#[derive(Args, Debug)]
pub struct TeamArgs {
    /// Mixed team: FAMILY:COUNT robots of another decentralized planner (e.g. `bvc:2`).
    #[arg(long)]
    pub mix: Option<String>,
    /// Model of the rnn planner: a shipped name or a folder (default: the shipped default).
    #[arg(long, value_parser = model_source)]
    pub model: Option<ModelSource>,
    /// cvm and rnn robots plan from their state predicted through the commands still in flight.
    #[arg(long)]
    pub compensate_latency: bool,
    /// Seed of the scenario generator and of the episodes' randomness.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
}

/// `swarmcast run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Built-in scenario name or a scenario .toml file.
    #[arg(long)]
    pub scenario: String,
    /// Planner name (see `swarmcast scenarios`); `cvm+bvc:2` mixes in 2 BVC robots.
    #[arg(long)]
    pub planner: String,
    /// Instance index of a built-in scenario.
    #[arg(long, default_value_t = 0)]
    pub instance: u64,
    /// Also write an animated replay (replay.gif).
    #[arg(long)]
    pub gif: bool,
    /// Also write the episode as a rosbag2 bag (MCAP) in this new folder, as `export` does
    /// (with `swarmcast-ros`).
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
    #[command(flatten)]
    pub team: TeamArgs,
}

/// `swarmcast soak`.
#[derive(Args, Debug)]
pub struct SoakArgs {
    /// Built-in scenario name or a scenario .toml file (goals re-drawn on reach keep it going).
    #[arg(long, default_value = "random-goals")]
    pub scenario: String,
    /// Planner name.
    #[arg(long, default_value = "rnn")]
    pub planner: String,
    /// Steps to run (Δt each; 100,000 = 83 simulated minutes at 20 Hz).
    #[arg(long, default_value_t = 100_000)]
    pub steps: usize,
    /// Steps per summarised window (one line of soak.jsonl each).
    #[arg(long, default_value_t = 1000)]
    pub window: usize,
    #[command(flatten)]
    pub team: TeamArgs,
}

/// `swarmcast evaluate`.
#[derive(Args, Debug)]
pub struct EvaluateArgs {
    /// Scenario names or files (repeat the flag or give several).
    #[arg(long, num_args = 1.., required = true)]
    pub scenario: Vec<String>,
    /// Planner names (repeat the flag or give several); `cvm+bvc:2` mixes in 2 BVC robots.
    #[arg(long, num_args = 1.., required = true)]
    pub planner: Vec<String>,
    /// Instances per scenario.
    #[arg(long, default_value_t = 50)]
    pub instances: u64,
    /// Run only shard I of N (0-based) → DIR/shard.json; `swarmcast merge` joins the shards.
    #[arg(long, value_name = "I/N", value_parser = shard)]
    pub shard: Option<(usize, usize)>,
    #[command(flatten)]
    pub team: TeamArgs,
}

/// `swarmcast bench`.
#[derive(Args, Debug, Serialize)]
pub struct BenchArgs {
    /// Output folder.
    #[arg(long)]
    #[serde(skip)]
    pub out: PathBuf,
    /// Simulated steps for the simulation-speed measurement.
    #[arg(long, default_value_t = 20000)]
    #[serde(skip)]
    pub steps: usize,
    /// Model whose prediction is timed: a shipped name or a folder (default: the shipped default).
    #[arg(long, value_parser = model_source)]
    pub model: Option<ModelSource>,
    /// Only time the learned prediction.
    #[arg(long)]
    #[serde(skip)]
    pub predict_only: bool,
    /// The scale benchmark instead: one random-goals episode per team size and planner at equal
    /// density → DIR/scale.{json,md,png}; `--set` sets any other field of its options
    /// (`duration_s`, `density_per_m2`, `obstacles_per_robot`, `seed`, `keep_episodes`).
    #[arg(long)]
    #[serde(skip)]
    pub scale: bool,
    /// Team sizes of --scale (default 10,20,50,100,200).
    #[arg(long, value_delimiter = ',')]
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub robots: Vec<usize>,
    /// Planners of --scale (default cvm,rnn).
    #[arg(long, value_delimiter = ',')]
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub planners: Vec<String>,
    /// Planner settings (TOML with `[mpc]`, `[bvc]`, `[neighbourhood]`) for every planner timed.
    #[arg(long, value_name = "FILE")]
    #[serde(skip)]
    pub planner_config: Option<PathBuf>,
    #[command(flatten)]
    pub set: SetArgs,
}

/// `swarmcast generate` (the fields of `swarmcast_eval::generate::GenerateOptions`).
#[derive(Args, Debug, Serialize)]
pub struct GenerateArgs {
    /// A preset (train, valid, train-free, valid-free, test-4, test-10, test-10-10, test-20,
    /// test-20-10, test-hover): robots, obstacles, steps and goal dwell; flags override it.
    #[arg(long)]
    pub preset: Option<String>,
    /// Robots.
    #[arg(long)]
    pub robots: Option<usize>,
    /// Moving obstacles.
    #[arg(long)]
    pub obstacles: Option<usize>,
    /// Simulated steps in all (split into independent segments).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Steps per independent segment (default 5000).
    #[arg(long)]
    pub segment_steps: Option<usize>,
    /// Seed (a preset mixes its name in, so presets differ under one seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Generate only shard I of N (segments k with k mod N = I), e.g. `--shard 0/4`.
    #[arg(long, value_name = "I/N", value_parser = shard)]
    pub shard: Option<(usize, usize)>,
    /// Output .npz.
    #[arg(long)]
    #[serde(skip)]
    pub out: PathBuf,
    /// Demonstrations flown with a non-ideal plant (default: the ideal one).
    #[command(flatten)]
    pub plant: PlantArgs,
    /// Log the demonstrator's plans at every S-th frame, the privileged reference of
    /// `eval-prediction` (default: every 10th for the test presets, else none; 0: none).
    #[arg(long = "log-plans", value_name = "S")]
    pub plan_stride: Option<usize>,
    /// The team that flies the demonstrations (default: centralized); a decentralized one such
    /// as `rnn` records how its robots move, data for training with the planner in the loop.
    #[arg(long)]
    pub planner: Option<String>,
    /// The model an `rnn` demonstrator flies (shipped name or folder).
    #[arg(long)]
    pub model: Option<String>,
    /// Any other option by its name, e.g. `--set goal_dwell_s=2`, `goal_height_m=1.5`,
    /// `respawn_lookahead_s=2`, `vertical_starts=true`, `gradient_test=true` (repeatable).
    #[command(flatten)]
    pub set: SetArgs,
}

/// `swarmcast model-cards`.
#[derive(Args, Debug)]
pub struct ModelCardsArgs {
    /// The models folder (its README.md is written).
    #[arg(long, default_value = "models")]
    pub dir: PathBuf,
}

/// `swarmcast merge`.
#[derive(Args, Debug)]
pub struct MergeArgs {
    /// Shards to join: data-set shards (`generate --shard`, .npz) or evaluation shards
    /// (`evaluate --shard`, their folders).
    #[arg(required = true, num_args = 1..)]
    pub inputs: Vec<PathBuf>,
    /// The joined data set (.npz), or the folder of the joined evaluation.
    #[arg(long)]
    pub out: PathBuf,
}

/// `swarmcast eval-prediction` (the fields of `swarmcast_reports::prediction::PredictionOptions`).
#[derive(Args, Debug, Serialize)]
pub struct EvalPredictionArgs {
    /// Test data sets (.npz from `swarmcast generate`).
    #[arg(long, num_args = 1.., required = true)]
    pub data: Vec<PathBuf>,
    /// Models: shipped names or folders (default: every shipped model).
    #[arg(long = "model", num_args = 1.., value_parser = model_source)]
    pub models: Vec<ModelSource>,
    /// Use every S-th time step of a data set (every robot is a query at each used step).
    #[arg(long)]
    pub stride: Option<usize>,
    /// Skip the open-loop MPC baseline (the slowest).
    #[arg(long)]
    pub no_mpc: bool,
    /// Also evaluate each model encoding only the K nearest robots of each query (within
    /// `radius_m`, default 12 m, and its 10 nearest obstacles).
    #[arg(long, value_delimiter = ',')]
    pub neighbours: Vec<usize>,
    /// Feed the predictors Kalman estimates of positions measured with this noise (std per
    /// axis, m), as a robot with `[sensing]` sees them (also `--set input_noise_psd`,
    /// `input_noise_seed`); errors against the true positions.
    #[arg(long = "input-noise", value_name = "METRES")]
    pub input_noise_m: Option<f64>,
    /// Output folder.
    #[arg(long)]
    #[serde(skip)]
    pub out: PathBuf,
    #[command(flatten)]
    pub set: SetArgs,
}

/// `swarmcast reproduce` (the fields of `swarmcast_reports::reproduce::ReproduceOptions`).
#[derive(Args, Debug, Serialize)]
pub struct ReproduceArgs {
    /// Output folder (report.md, figures, JSON).
    #[arg(long)]
    #[serde(skip)]
    pub out: PathBuf,
    /// A reduced run (4 instances per table cell, short test sets) that takes minutes;
    /// with --retrain a smoke test of the training pipeline (tiny data, 2 epochs per stage).
    #[arg(long)]
    pub quick: bool,
    /// Also generate the training data and train the three models (hours; minutes with --quick).
    #[arg(long)]
    pub retrain: bool,
    /// Interaction model of the paper's recipe (default: the shipped `interaction`); `--set`
    /// names the others: `query_model`, `default_model`, `plant_model`.
    #[arg(long, value_parser = model_source)]
    pub model: Option<ModelSource>,
    /// Instances per table cell (default 50, or 4 with --quick).
    #[arg(long)]
    pub instances: Option<u64>,
    /// Seed (default 0).
    #[arg(long)]
    pub seed: Option<u64>,
    #[command(flatten)]
    pub set: SetArgs,
}

/// `swarmcast train` (the fields of `swarmcast_learn::train::TrainOptions`).
#[cfg(feature = "learn")]
#[derive(Args, Debug, Serialize)]
pub struct TrainArgs {
    /// Training data sets (.npz from `swarmcast generate`).
    #[arg(long, num_args = 1.., required = true)]
    pub data: Vec<PathBuf>,
    /// Validation data sets.
    #[arg(long, num_args = 1.., required = true)]
    pub valid: Vec<PathBuf>,
    /// `interaction` (the paper's model) or `query-only` (the paper's simple RNN).
    #[arg(long = "model", default_value = "interaction")]
    pub kind: String,
    /// Output folder, e.g. models/interaction.
    #[arg(long)]
    pub out: PathBuf,
    /// Adam learning rate (default 1e-3; e.g. 1e-4 to fine-tune with --init-from).
    #[arg(long = "lr")]
    pub learning_rate: Option<f64>,
    /// Epoch cap (default 50).
    #[arg(long = "epochs")]
    pub max_epochs: Option<usize>,
    /// Early-stopping patience in epochs (default 4; also `--set batch`, `l2`,
    /// `windows_per_epoch`, `balance_worlds=true`).
    #[arg(long)]
    pub patience: Option<usize>,
    /// Seed (default 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Continue from DIR/checkpoint.* after an interruption.
    #[arg(long)]
    pub resume: bool,
    /// Start from the weights of another model file (fine-tuning).
    #[arg(long)]
    pub init_from: Option<PathBuf>,
    /// Start an interaction model from a trained query-only model folder, at its error.
    #[arg(long, conflicts_with = "init_from")]
    pub init_query_from: Option<PathBuf>,
    /// With --init-from: keep that model's scalers instead of refitting them, so that the
    /// result can be averaged with it.
    #[arg(long, requires = "init_from")]
    pub keep_scaler: bool,
    /// Train on sensed inputs: in a fraction of the segments the network sees Kalman estimates
    /// of positions measured with one of these noises (std per axis, m); off by default.
    #[arg(long = "input-noise", value_name = "METRES", num_args = 1..)]
    #[serde(skip)]
    pub input_noise_levels_m: Vec<f64>,
    /// Fraction of the segments (seeded) whose inputs are sensed with --input-noise (default 0.5).
    #[arg(long, requires = "input_noise_levels_m")]
    #[serde(skip)]
    pub input_noise_fraction: Option<f64>,
    /// Train a model told each window's world (estimated or true states, noise, latency).
    #[arg(long)]
    pub conditioned: bool,
    #[command(flatten)]
    pub set: SetArgs,
}

/// `swarmcast average`.
#[cfg(feature = "learn")]
#[derive(Args, Debug)]
pub struct AverageArgs {
    /// Model folders (model.safetensors + config.json), at least two.
    #[arg(long, num_args = 2.., required = true)]
    pub model: Vec<PathBuf>,
    /// One weight per model, ≥ 0, summing to 1 (default: equal weights).
    #[arg(long, num_args = 1..)]
    pub weight: Vec<f64>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// `swarmcast select-average` (the fields of `swarmcast_reports::selection::SelectOptions`).
#[cfg(feature = "learn")]
#[derive(Args, Debug, Serialize)]
pub struct SelectAverageArgs {
    /// The two models A and B (weight 0 and weight 1), e.g. two stages of one training run.
    #[arg(long = "model", num_args = 2, required = true)]
    #[serde(skip)]
    pub models: Vec<PathBuf>,
    /// Validation data sets (.npz) for the prediction error.
    #[arg(long, num_args = 1.., required = true)]
    #[serde(skip)]
    pub valid: Vec<PathBuf>,
    /// Instances per scenario (default 50; also `--set weights`, `scenarios`, `max_slowdown`, `stride`).
    #[arg(long)]
    pub instances: Option<u64>,
    /// Seed of the validation instances (default 1: apart from reported results).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output folder: the chosen model (model.safetensors, config.json), selection.{md,json}.
    #[arg(long)]
    #[serde(skip)]
    pub out: PathBuf,
    #[command(flatten)]
    pub set: SetArgs,
}
