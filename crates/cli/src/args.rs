//! The command line: a near-literal record of the flags (clap), and their translation into the
//! library's option types. No experiment logic lives here.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use swarmcast_core::config::PlannerSettings;
use swarmcast_core::scenario::{PlantSpec, SensingSpec};
use swarmcast_eval::error::Result;
use swarmcast_eval::{Overrides, Size};
use swarmcast_io::run_folder::Reuse;
use swarmcast_lstm::ModelSource;

pub use crate::set::{assignments, SetArgs};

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
    /// Lists the built-in scenarios and planners.
    Scenarios,
    /// Runs one episode → DIR/episode.npz, DIR/metrics.json, DIR/trajectories.png.
    Run(RunArgs),
    /// Runs many episodes → DIR/summary.json, DIR/summary.md (Table I layout).
    Evaluate(EvaluateArgs),
    /// Measures NMPC, planner and simulation speed → DIR/bench.json.
    Bench(BenchArgs),
    /// Generates demonstration data with the centralized planner (or a decentralized team) → FILE.npz.
    Generate(GenerateArgs),
    /// Joins data-set shards → FILE.npz, or evaluation shards → DIR/summary.json as the unsharded run.
    Merge(MergeArgs),
    /// Writes models/README.md, the shipped models' cards, from their folders.
    ModelCards(ModelCardsArgs),
    /// Position error along the horizon of CVM, learned models and open-loop MPC, also split by the query's speed and nearest robot → DIR/prediction.{json,png}, DIR/prediction-conditions.png.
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
    /// The flying space as a process: plant, obstacles, motion capture over zenoh → DIR/{metrics.json, episode.npz, runtime.json}.
    #[cfg(feature = "runtime")]
    Arena(crate::runtime::ArenaArgs),
    /// One very long episode checked for failures, stalls, leaks and non-finite values → DIR/{soak.jsonl, soak.json}.
    Soak(SoakArgs),
    /// One robot's planner as a process: motion capture in, Bebop commands out (zenoh, ROS 2 messages).
    #[cfg(feature = "runtime")]
    Robot(crate::runtime::RobotArgs),
    /// The arena and one process per robot on loopback → DIR/{metrics.json, episode.npz, runtime.json}.
    #[cfg(feature = "runtime")]
    Launch(crate::runtime::LaunchArgs),
    /// An episode.npz as a rosbag2 bag (MCAP, ROS 2 Jazzy) → DIR/{metadata.yaml, DIR_0.mcap}.
    #[cfg(feature = "runtime")]
    Export(crate::runtime::ExportArgs),
    /// One process of a `launch` (the arena or a robot), its options from the file it wrote.
    #[cfg(feature = "runtime")]
    #[command(hide = true)]
    Child(crate::runtime::ChildArgs),
}

impl Command {
    /// What decides whether a rerun may reuse the folder's cached files ([`Reuse::SameSettings`]):
    /// for `reproduce` the settings its data sets and trained models depend on, else the command
    /// line as typed.
    pub fn settings_key(&self) -> String {
        match self {
            Command::Reproduce(a) => format!(
                "reproduce seed={} quick={} retrain={} instances={:?}",
                a.seed, a.quick, a.retrain, a.instances
            ),
            _ => std::env::args().skip(1).collect::<Vec<_>>().join(" "),
        }
    }

    /// The command's name, the output folder it writes (commands that write one file, or none,
    /// have none) and what a run may reuse of an earlier run's files there.
    pub fn output_folder(&self) -> Option<(&'static str, &std::path::Path, Reuse)> {
        Some(match self {
            Command::Demo(a) => ("demo", &a.out, Reuse::Fresh),
            Command::Run(a) => ("run", &a.out, Reuse::Fresh),
            Command::Evaluate(a) => ("evaluate", &a.out, Reuse::Fresh),
            Command::Bench(a) => ("bench", &a.out, Reuse::Fresh),
            Command::EvalPrediction(a) => ("eval-prediction", &a.out, Reuse::Fresh),
            // Its data sets and training stages are cached in the folder for a rerun.
            Command::Reproduce(a) => ("reproduce", &a.out, Reuse::SameSettings),
            #[cfg(feature = "learn")]
            Command::Train(a) if a.resume => ("train", &a.out, Reuse::Always),
            #[cfg(feature = "learn")]
            Command::Train(a) => ("train", &a.out, Reuse::Fresh),
            #[cfg(feature = "learn")]
            Command::Average(a) => ("average", &a.out, Reuse::Fresh),
            #[cfg(feature = "learn")]
            Command::SelectAverage(a) => ("select-average", &a.out, Reuse::Fresh),
            #[cfg(feature = "runtime")]
            Command::Arena(a) => ("arena", &a.out, Reuse::Fresh),
            #[cfg(feature = "runtime")]
            Command::Child(crate::runtime::ChildArgs { out: Some(out), .. }) => {
                ("arena", out, Reuse::Fresh)
            }
            Command::Soak(a) => ("soak", &a.out, Reuse::Fresh),
            // `launch` leaves its folder to the arena process it starts.
            Command::Scenarios
            | Command::Generate(_)
            | Command::Merge(_)
            | Command::ModelCards(_) => return None,
            #[cfg(feature = "runtime")]
            Command::Robot(_) | Command::Launch(_) | Command::Export(_) | Command::Child(_) => {
                return None
            }
        })
    }
}

/// The planner settings of a `--planner-config` file, if one is given.
pub fn planner_settings(file: Option<&std::path::Path>) -> Result<Option<PlannerSettings>> {
    Ok(match file {
        Some(path) => Some(PlannerSettings::from_toml_file(path)?),
        None => None,
    })
}

/// `--model`: a shipped model name or an existing folder.
fn model_source(text: &str) -> std::result::Result<ModelSource, String> {
    ModelSource::parse(text).map_err(|e| e.to_string())
}

/// Flags shared by `run`, `soak` and `evaluate`: counts, plant, sensing, planner settings.
#[derive(Args, Debug, Clone)]
pub struct ScenarioArgs {
    /// Robots for `random-goals` (default 10), `circle` (24) and `city-block` (32).
    #[arg(long)]
    pub robots: Option<usize>,
    /// Obstacles for `random-goals` (default 10).
    #[arg(long)]
    pub obstacles: Option<usize>,
    /// Side of the square `random-goals` world (m, default 10).
    #[arg(long, value_name = "M")]
    pub world_size: Option<u32>,
    #[command(flatten)]
    pub plant: PlantArgs,
    /// Motion-capture noise: std (m) of each measured position, velocities from a Kalman filter
    /// per body (replaces the scenario's `[sensing]`).
    #[arg(long, value_name = "M")]
    pub position_noise: Option<f64>,
    /// Planner settings (TOML with `[mpc]`, `[bvc]` and `[neighbourhood]` tables) replacing the
    /// scenario's `[planner]` table.
    #[arg(long, value_name = "FILE")]
    pub planner_config: Option<PathBuf>,
    /// The cvm and rnn robots plan from their own state predicted through their commands still in
    /// flight (with --command-delay), neighbours and obstacles predicted as far ahead.
    #[arg(long)]
    pub compensate_latency: bool,
    /// Make this fraction of NMPC solves fail on purpose (seeded), so that the fallbacks act.
    #[arg(long, value_name = "P")]
    pub inject_solver_faults: Option<f64>,
    #[command(flatten)]
    pub set: SetArgs,
}

impl ScenarioArgs {
    /// The size of a built-in family these flags ask for.
    pub fn size(&self) -> Size {
        Size {
            robots: self.robots,
            obstacles: self.obstacles,
            world_m: self.world_size,
        }
    }

    /// The overrides these flags ask for (checked by the library).
    pub fn overrides(&self) -> Result<Overrides> {
        Ok(Overrides {
            plant: self.plant.plant(),
            sensing: self.position_noise.map(|std| SensingSpec {
                position_std_m: std,
                ..SensingSpec::default()
            }),
            planner: planner_settings(self.planner_config.as_deref())?,
            solver_fault_probability: self.inject_solver_faults,
            settings: self.set.assignments()?,
            ..Overrides::default()
        })
    }
}

/// `--velocity-noise` / `--command-delay`: a plant that differs from the planners' model.
#[derive(Args, Debug, Clone, Copy, Default)]
pub struct PlantArgs {
    /// Plant disturbance: std (m/s) of a random velocity change per axis and step, replacing the
    /// scenario's `plant.velocity_noise_std_mps` (default: the scenario's, 0 for built-ins).
    #[arg(long, allow_negative_numbers = true)]
    pub velocity_noise: Option<f64>,
    /// Plant latency: steps between a command and its effect, replacing the scenario's
    /// `plant.command_delay_steps`.
    #[arg(long)]
    pub command_delay: Option<usize>,
}

impl PlantArgs {
    /// The plant override (`None` when neither flag is given).
    pub fn plant(&self) -> Option<PlantSpec> {
        (self.velocity_noise.is_some() || self.command_delay.is_some()).then(|| PlantSpec {
            velocity_noise_std_mps: self.velocity_noise.unwrap_or(0.0),
            command_delay_steps: self.command_delay.unwrap_or(0),
        })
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
    /// Model: a shipped name or a folder (default: the shipped interaction-conditioned).
    #[arg(long, value_parser = model_source)]
    pub model: Option<ModelSource>,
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
    /// Mixed team: FAMILY:COUNT robots of another decentralized planner (e.g. `bvc:2`).
    #[arg(long)]
    pub mix: Option<String>,
    /// Model of the rnn planner: a shipped name or a folder (default: the shipped
    /// interaction-conditioned, told each scenario's sensing and plant).
    #[arg(long, value_parser = model_source)]
    pub model: Option<ModelSource>,
    /// Instance index of a built-in scenario.
    #[arg(long, default_value_t = 0)]
    pub instance: u64,
    /// Seed of the scenario generator and of the episode's randomness.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write an animated replay (replay.gif).
    #[arg(long)]
    pub gif: bool,
    /// Also write the episode as a rosbag2 bag (MCAP) in this new folder, as `export` does.
    #[cfg(feature = "runtime")]
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
    #[command(flatten)]
    pub counts: ScenarioArgs,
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
    /// Model of the rnn planner: a shipped name or a folder.
    #[arg(long, value_parser = model_source)]
    pub model: Option<ModelSource>,
    /// Steps to run (Δt each; 100,000 = 83 simulated minutes at 20 Hz).
    #[arg(long, default_value_t = 100_000)]
    pub steps: usize,
    /// Steps per summarised window (one line of soak.jsonl each; the log is dropped after it).
    #[arg(long, default_value_t = 1000)]
    pub window: usize,
    /// Seed of the scenario generator and of the episode.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub counts: ScenarioArgs,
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
    /// Mixed teams for every planner: FAMILY:COUNT robots of another decentralized planner.
    #[arg(long)]
    pub mix: Option<String>,
    /// Model of the rnn planner: a shipped name or a folder (default: the shipped
    /// interaction-conditioned, told each scenario's sensing and plant).
    #[arg(long, value_parser = model_source)]
    pub model: Option<ModelSource>,
    /// Instances per scenario.
    #[arg(long, default_value_t = 50)]
    pub instances: u64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Run only shard I of N (I/N, 0-based): every N-th episode, written to DIR/shard.json;
    /// `swarmcast merge DIR_0 … DIR_N-1 --out DIR` joins the shards into the unsharded outputs.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub counts: ScenarioArgs,
}

/// `swarmcast bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Simulated steps for the simulation-speed measurement.
    #[arg(long, default_value_t = 20000)]
    pub steps: usize,
    /// Model whose prediction is timed: a shipped name or a folder (default: the shipped
    /// default, interaction-conditioned, as every planner flies it).
    #[arg(long, value_parser = model_source)]
    pub model: Option<ModelSource>,
    /// Only time the learned prediction.
    #[arg(long)]
    pub predict_only: bool,
    /// The scale benchmark instead: one random-goals episode per team size and planner at equal
    /// density, the team planned on every core → DIR/scale.{json,md,png}.
    #[arg(long)]
    pub scale: bool,
    /// Team sizes of --scale.
    #[arg(long, value_delimiter = ',', default_value = "10,20,50,100,200")]
    pub robots: Vec<usize>,
    /// Planners of --scale.
    #[arg(long, value_delimiter = ',', default_value = "cvm,rnn")]
    pub planners: Vec<String>,
    /// Simulated seconds per --scale episode.
    #[arg(long, default_value_t = 10.0)]
    pub duration: f64,
    /// Robots (and, times --obstacles-per-robot, moving obstacles) per square metre in --scale.
    #[arg(long, default_value_t = 0.1)]
    pub density: f64,
    /// Moving obstacles per robot in --scale.
    #[arg(long, default_value_t = 1.0)]
    pub obstacles_per_robot: f64,
    /// Scenario seed of --scale.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Planner settings (TOML with `[mpc]`, `[bvc]`, `[neighbourhood]`) for every planner that
    /// `bench` times, e.g. another NMPC setting, or another neighbourhood with --scale.
    #[arg(long, value_name = "FILE")]
    pub planner_config: Option<PathBuf>,
    /// --scale also writes each episode (scenario.toml, episode.npz, metrics.json,
    /// trajectories.png) to DIR/ROBOTS-PLANNER/.
    #[arg(long)]
    pub episodes: bool,
}

/// `swarmcast generate`.
#[derive(Args, Debug)]
pub struct GenerateArgs {
    /// A preset (train, valid, train-free, valid-free, test-4, test-10, test-10-10, test-20, test-20-10, test-hover) sets robots,
    /// obstacles, steps and the goal dwell time; explicit flags override it.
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
    /// Steps per independent segment (episode).
    #[arg(long, default_value_t = 5000)]
    pub segment_steps: usize,
    /// Seed (a preset mixes its name in, so presets differ under one seed).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Generate only shard I of N (segments k with k mod N = I), e.g. `--shard 0/4`.
    #[arg(long)]
    pub shard: Option<String>,
    /// Output .npz.
    #[arg(long)]
    pub out: PathBuf,
    /// Demonstrations flown with a non-ideal plant (default: the ideal one).
    #[command(flatten)]
    pub plant: PlantArgs,
    /// Log the demonstrating planner's plans at every S-th frame of the data set, the privileged
    /// reference of `eval-prediction` (default: every 10th for the test presets, else none; 0:
    /// none).
    #[arg(long, value_name = "S")]
    pub log_plans: Option<usize>,
    /// The team that flies the demonstrations (default: centralized; `shared-plans` the same
    /// team without its order); a decentralized one such as `rnn` records how its robots move,
    /// data for training with the planner in the loop.
    #[arg(long)]
    pub planner: Option<String>,
    /// The model an `rnn` demonstrator flies (shipped name or folder; default: the planner's).
    #[arg(long)]
    pub model: Option<String>,
    /// Any other option by its name, e.g. `--set goal_dwell_s=2`, `goal_height_m=1.5`,
    /// `respawn_lookahead_s=2`, `vertical_starts=true`, `gradient_test=true` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub settings: Vec<String>,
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
    /// Shards to join: data-set shards (`generate --shard`, .npz files) or evaluation shards
    /// (`evaluate --shard`, their output folders).
    #[arg(required = true, num_args = 1..)]
    pub inputs: Vec<PathBuf>,
    /// The joined data set (.npz), or the folder of the joined evaluation.
    #[arg(long)]
    pub out: PathBuf,
}

/// `swarmcast eval-prediction`.
#[derive(Args, Debug)]
pub struct EvalPredictionArgs {
    /// Test data sets (.npz from `swarmcast generate`).
    #[arg(long, num_args = 1.., required = true)]
    pub data: Vec<PathBuf>,
    /// Models: shipped names or folders (default: the shipped interaction-conditioned and
    /// interaction models).
    #[arg(long, num_args = 1.., value_parser = model_source)]
    pub model: Vec<ModelSource>,
    /// Use every S-th time step of a data set (every robot is a query at each used step).
    #[arg(long, default_value_t = 10)]
    pub stride: usize,
    /// Skip the open-loop MPC baseline (the slowest).
    #[arg(long)]
    pub no_mpc: bool,
    /// Also evaluate each model encoding only the K nearest robots of each query (within
    /// --radius, and its 10 nearest obstacles; the robots' default is 6).
    #[arg(long, value_delimiter = ',')]
    pub neighbours: Vec<usize>,
    /// Radius of the --neighbours neighbourhoods (m).
    #[arg(long, default_value_t = 12.0)]
    pub radius: f64,
    /// Feed the predictors Kalman estimates of positions measured with this noise (std per
    /// axis, metres), as a robot with `[sensing]` sees them; errors against the true positions.
    #[arg(long, value_name = "METRES")]
    pub input_noise: Option<f64>,
    /// The sensing filters' white-acceleration density ((m/s²)²·s), as `[sensing]
    /// filter_accel_psd`.
    #[arg(long, default_value_t = 1.0, requires = "input_noise")]
    pub input_noise_psd: f64,
    /// Seed of the --input-noise draws.
    #[arg(long, default_value_t = 0, requires = "input_noise")]
    pub input_noise_seed: u64,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// `swarmcast reproduce`.
#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// Output folder (report.md, figures, JSON).
    #[arg(long)]
    pub out: PathBuf,
    /// A reduced run (4 instances per table cell, short test sets) that finishes in a few minutes;
    /// with --retrain a smoke test of the training pipeline (tiny data, 2 epochs per stage).
    #[arg(long)]
    pub quick: bool,
    /// Also generate the training data and train the three models (hours; minutes with --quick), instead of using the shipped ones.
    #[arg(long)]
    pub retrain: bool,
    /// Interaction model of the paper's recipe: a shipped name or a folder (default: the shipped
    /// interaction).
    #[arg(long, value_parser = model_source)]
    pub model: Option<ModelSource>,
    /// The paper's query-only baseline for Fig. 4, a folder (none is shipped; see
    /// models/README.md). Without it, Fig. 4 has no query-only curve unless --retrain.
    #[arg(long, value_parser = model_source)]
    pub query_model: Option<ModelSource>,
    /// The default model beside the others in Fig. 4 (default: the shipped
    /// interaction-conditioned).
    #[arg(long, value_parser = model_source)]
    pub default_model: Option<ModelSource>,
    /// The model flown with the non-ideal plant (default: the shipped default, told its plant).
    #[arg(long, value_parser = model_source)]
    pub plant_model: Option<ModelSource>,
    /// Instances per table cell (default 50, or 4 with --quick).
    #[arg(long)]
    pub instances: Option<u64>,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// `swarmcast train`.
#[cfg(feature = "learn")]
#[derive(Args, Debug)]
pub struct TrainArgs {
    /// Training data sets (.npz from `swarmcast generate`).
    #[arg(long, num_args = 1.., required = true)]
    pub data: Vec<PathBuf>,
    /// Validation data sets.
    #[arg(long, num_args = 1.., required = true)]
    pub valid: Vec<PathBuf>,
    /// `interaction` (the paper's model) or `query-only` (the paper's simple RNN).
    #[arg(long, default_value = "interaction")]
    pub model: String,
    /// Output folder, e.g. models/interaction.
    #[arg(long)]
    pub out: PathBuf,
    /// L2 factor λ on the weight matrices (the paper states 0.01; the original code applied none).
    #[arg(long, default_value_t = 0.0)]
    pub l2: f64,
    /// Adam learning rate (e.g. 1e-4 for a second, fine-tuning stage with `--init-from`).
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Epoch cap.
    #[arg(long, default_value_t = 50)]
    pub epochs: usize,
    /// Early-stopping patience.
    #[arg(long, default_value_t = 4)]
    pub patience: usize,
    /// Batch size.
    #[arg(long, default_value_t = 512)]
    pub batch: usize,
    /// Random windows per epoch.
    #[arg(long, default_value_t = 20_480)]
    pub windows_per_epoch: usize,
    /// Validation windows.
    #[arg(long, default_value_t = 4_096)]
    pub valid_windows: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Continue from DIR/checkpoint.* after an interruption.
    #[arg(long)]
    pub resume: bool,
    /// Start from the weights of another model file (fine-tuning) instead of a random initialisation.
    #[arg(long)]
    pub init_from: Option<PathBuf>,
    /// Start an interaction model from a trained query-only model folder: its layers copied and
    /// the decoder's weights from the neighbour code zero, so training starts at the query-only
    /// model's error (the neighbour layers start at random).
    #[arg(long, conflicts_with = "init_from")]
    pub init_query_from: Option<PathBuf>,
    /// With --init-from: keep that model's scalers (from the config.json beside its weights)
    /// instead of refitting them on --data, so the result can be averaged with it.
    #[arg(long, requires = "init_from")]
    pub keep_scaler: bool,
    /// Train and select on sensed inputs: in a fraction of the segments the network sees Kalman
    /// estimates of positions measured with this noise (std per axis, metres), as a robot with
    /// `[sensing]` does; the targets stay the true future velocities. Several values: each
    /// sensed segment draws one of them (0.0001 is exact positions seen through the filter).
    /// Off by default.
    #[arg(long, value_name = "METRES", num_args = 1..)]
    pub input_noise: Vec<f64>,
    /// Train a conditioned model: it is told each window's world (estimated or true states,
    /// the noise level, the data set's command latency) as an input, and robots tell it theirs.
    #[arg(long)]
    pub conditioned: bool,
    /// Fraction of the segments (seeded) whose inputs are sensed with `--input-noise`.
    #[arg(long, default_value_t = 0.5, requires = "input_noise")]
    pub input_noise_fraction: f64,
    /// The sensing filters' white-acceleration density ((m/s²)²·s), as `[sensing]
    /// filter_accel_psd`.
    #[arg(long, default_value_t = 1.0, requires = "input_noise")]
    pub input_noise_psd: f64,
}

/// `swarmcast average`.
#[cfg(feature = "learn")]
#[derive(Args, Debug)]
pub struct AverageArgs {
    /// Model folders (model.safetensors + config.json), at least two, e.g. two stages of one run.
    #[arg(long, num_args = 2.., required = true)]
    pub model: Vec<PathBuf>,
    /// One weight per model, ≥ 0, summing to 1 (default: equal weights).
    #[arg(long, num_args = 1..)]
    pub weight: Vec<f64>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// `swarmcast select-average`.
#[cfg(feature = "learn")]
#[derive(Args, Debug)]
pub struct SelectAverageArgs {
    /// The two models A and B (weight 0 and weight 1), e.g. two stages of one training run.
    #[arg(long, num_args = 2, required = true)]
    pub model: Vec<PathBuf>,
    /// Weights of B to try.
    #[arg(long, num_args = 1.., default_values_t = swarmcast_reports::selection::DEFAULT_WEIGHTS)]
    pub weights: Vec<f64>,
    /// Validation data sets (.npz) for the prediction error.
    #[arg(long, num_args = 1.., required = true)]
    pub valid: Vec<PathBuf>,
    /// Scenarios of the closed-loop runs (default: the four of Table I, flown by the paper's
    /// planners: no right-hand rule).
    #[arg(long, num_args = 1..)]
    pub scenario: Vec<String>,
    /// Instances per scenario.
    #[arg(long, default_value_t = 50)]
    pub instances: u64,
    /// Seed of the validation instances (keep it apart from the seeds of reported results).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Largest accepted slowdown of the RNN-MPC team against the centralized planner (fraction of
    /// its mean duration): the 5 % target less a margin for instance-to-instance variation.
    #[arg(long, default_value_t = swarmcast_reports::selection::DEFAULT_MAX_SLOWDOWN)]
    pub max_slowdown: f64,
    /// Use every S-th step of the validation data.
    #[arg(long, default_value_t = swarmcast_reports::selection::DEFAULT_STRIDE)]
    pub stride: usize,
    /// Output folder: the chosen model (model.safetensors, config.json), selection.{md,json}.
    #[arg(long)]
    pub out: PathBuf,
}
