//! Resolving the command line into library objects: scenarios and planners by name.

use std::path::Path;
use std::sync::Arc;

use swarmcast_lstm::LstmPredictor;

use swarmcast_core::model::Bebop;
use swarmcast_core::scenario::{Generator, PlantSpec, Scenario, ScenarioError};
use swarmcast_core::sim::{Decentralized, RobotPlanner, TeamPlanner};
use swarmcast_mpc::MpcConfig;
use swarmcast_planners::{
    BufferedVoronoi, Centralized, ConstantVelocityPredictor, GoToGoal, PredictiveMpc,
};

/// A bad command-line value: reported with exit code 2.
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// `--velocity-noise` / `--command-delay`: a plant that differs from the planners' model.
#[derive(clap::Args, Debug, Clone, Copy, Default)]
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
    pub fn plant(&self) -> Result<Option<PlantSpec>, UsageError> {
        if self.velocity_noise.is_none() && self.command_delay.is_none() {
            return Ok(None);
        }
        let plant = PlantSpec {
            velocity_noise_std_mps: self.velocity_noise.unwrap_or(0.0),
            command_delay_steps: self.command_delay.unwrap_or(0),
        };
        plant.check().map_err(|(field, reason)| {
            let flag = match field {
                "velocity_noise_std_mps" => "--velocity-noise",
                _ => "--command-delay",
            };
            UsageError(format!("{flag}: {reason}"))
        })?;
        Ok(Some(plant))
    }
}

/// Where scenarios come from: a built-in family or one file, optionally with another plant.
#[derive(Clone, Debug)]
pub struct ScenarioSource {
    origin: Origin,
    plant: Option<PlantSpec>,
}

#[derive(Clone, Debug)]
enum Origin {
    /// A generator; `instance k` of `seed` is reproducible.
    Builtin(Generator),
    /// A TOML file (the same scenario for every instance).
    File(Scenario),
}

impl ScenarioSource {
    /// Resolves `--scenario`: a path ending in `.toml` (or an existing file) is read; anything else
    /// must be a built-in name. `robots` / `obstacles` override the counts of `random-goals`.
    pub fn resolve(
        arg: &str,
        robots: Option<usize>,
        obstacles: Option<usize>,
    ) -> Result<Self, ScenarioError> {
        let origin = if arg.ends_with(".toml") || Path::new(arg).is_file() {
            Origin::File(Scenario::from_toml_file(Path::new(arg))?)
        } else {
            Origin::Builtin(match Generator::from_name(arg)? {
                Generator::RandomGoals {
                    robots: r,
                    obstacles: o,
                } => Generator::RandomGoals {
                    robots: robots.unwrap_or(r),
                    obstacles: obstacles.unwrap_or(o),
                },
                other => other,
            })
        };
        Ok(Self {
            origin,
            plant: None,
        })
    }

    /// Every instance with this plant instead of the scenario's own (`None` keeps it).
    pub fn with_plant(mut self, plant: Option<PlantSpec>) -> Self {
        self.plant = plant;
        self
    }

    /// Label for tables (a plant override is named: `symmetric-swap (noise 0.05 m/s, delay 2)`).
    pub fn label(&self) -> String {
        let base = match &self.origin {
            Origin::Builtin(g) => g.name().to_string(),
            Origin::File(s) => s.name.clone(),
        };
        match self.plant {
            Some(p) if !p.is_ideal() => format!(
                "{base} (noise {} m/s, delay {})",
                p.velocity_noise_std_mps, p.command_delay_steps
            ),
            _ => base,
        }
    }

    /// Instance `k` under `seed`.
    pub fn instance(&self, k: u64, seed: u64) -> Scenario {
        let mut scenario = match &self.origin {
            Origin::Builtin(g) => g.generate(k, seed),
            Origin::File(s) => s.clone(),
        };
        if let Some(plant) = self.plant {
            scenario.plant = plant;
        }
        scenario
    }
}

/// Planner names the CLI knows.
pub const PLANNERS: [(&str, &str); 5] = [
    (
        "rnn",
        "decentralized NMPC, neighbours predicted by the interaction-aware LSTM (the paper's Decen. RNN; --model DIR, default models/interaction)",
    ),
    (
        "centralized",
        "centralized sequential NMPC with shared plans (the paper's Cen. Comm.; communicates)",
    ),
    (
        "cvm",
        "decentralized NMPC, neighbours predicted at constant velocity (the paper's Decen. CVM)",
    ),
    (
        "bvc",
        "decentralized buffered Voronoi cells with the same NMPC (the paper's Decen. BVC)",
    ),
    (
        "go-to-goal",
        "reference baseline: saturated feedback to the goal, no collision avoidance (not a planner of the paper)",
    ),
];

/// The NMPC settings for a scenario: its Δt, robot radius and world, the paper's defaults otherwise.
pub fn mpc_config(scenario: &Scenario) -> MpcConfig {
    MpcConfig {
        model: Bebop::with_dt(scenario.dt_s),
        robot_radius_m: scenario.robot_radius_m,
        world: scenario.world,
        ..MpcConfig::default()
    }
}

/// One planner family.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlannerKind {
    /// [`Centralized`] (communicates; cannot be mixed).
    Centralized,
    /// [`PredictiveMpc`] with [`ConstantVelocityPredictor`].
    Cvm,
    /// [`BufferedVoronoi`].
    Bvc,
    /// [`GoToGoal`].
    GoToGoal,
    /// [`PredictiveMpc`] with the learned [`LstmPredictor`].
    Rnn,
}

impl PlannerKind {
    fn parse(name: &str) -> Result<Self, UsageError> {
        Ok(match name {
            "centralized" => Self::Centralized,
            "cvm" => Self::Cvm,
            "bvc" => Self::Bvc,
            "go-to-goal" => Self::GoToGoal,
            "rnn" => Self::Rnn,
            other => {
                return Err(UsageError(format!(
                    "--planner: unknown planner `{other}` (known: {})",
                    PLANNERS
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", ")
                )))
            }
        })
    }

    fn name(&self) -> &'static str {
        match self {
            Self::Centralized => "centralized",
            Self::Cvm => "cvm",
            Self::Bvc => "bvc",
            Self::GoToGoal => "go-to-goal",
            Self::Rnn => "rnn",
        }
    }

    fn robot(
        &self,
        scenario: &Scenario,
        model: Option<&LstmPredictor>,
        compensate_latency: bool,
    ) -> Box<dyn RobotPlanner> {
        let (n, m) = (scenario.robots.len(), scenario.obstacles.len());
        match self {
            Self::Cvm => Box::new(
                PredictiveMpc::new(ConstantVelocityPredictor, mpc_config(scenario), n, m)
                    .with_latency_compensation(compensate_latency),
            ),
            Self::Bvc => Box::new(BufferedVoronoi::new(mpc_config(scenario), n, m)),
            Self::GoToGoal => Box::new(GoToGoal::default()),
            Self::Rnn => Box::new(
                PredictiveMpc::new(
                    model
                        .expect("model loaded when the choice was parsed")
                        .clone(),
                    mpc_config(scenario),
                    n,
                    m,
                )
                .with_latency_compensation(compensate_latency),
            ),
            Self::Centralized => unreachable!("the centralized planner is not a per-robot planner"),
        }
    }
}

/// A planner choice: a family for every robot, optionally with `K` robots of another family (the
/// mixed teams of the paper's Table II). Written `cvm`, or `cvm+bvc:2` (also `--mix bvc:2`).
#[derive(Clone, Debug)]
pub struct PlannerChoice {
    /// Family of most robots.
    pub kind: PlannerKind,
    /// Family and count of the mixed-in robots.
    pub mix: Option<(PlannerKind, usize)>,
    /// The learned predictor, loaded once when `rnn` is part of the choice.
    pub model: Option<Arc<LstmPredictor>>,
    /// The predictive NMPC robots (cvm, rnn) plan from their state predicted through their own
    /// commands in flight ([`PredictiveMpc::with_latency_compensation`]).
    pub compensate_latency: bool,
}

/// Where `--planner rnn` looks for its model when `--model` is not given.
pub const DEFAULT_MODEL_DIR: &str = "models/interaction";

/// The four planning scenarios of the paper's Table I.
pub const TABLE_ONE_SCENARIOS: [&str; 4] = [
    "symmetric-swap",
    "asymmetric-swap",
    "pairwise-swap",
    "random-moving",
];

impl PlannerChoice {
    /// The centralized planner.
    pub const CENTRALIZED: Self = Self {
        kind: PlannerKind::Centralized,
        mix: None,
        model: None,
        compensate_latency: false,
    };

    /// Parses `name` and `mix` as [`PlannerChoice::parse_with_mix`] and loads the model from
    /// `model_dir` (default [`DEFAULT_MODEL_DIR`]) if an `rnn` robot is part of the team.
    pub fn parse_with_model(
        name: &str,
        mix: Option<&str>,
        model_dir: Option<&Path>,
    ) -> anyhow::Result<Self> {
        let mut choice = Self::parse_with_mix(name, mix)?;
        let needs =
            choice.kind == PlannerKind::Rnn || matches!(choice.mix, Some((PlannerKind::Rnn, _)));
        if needs {
            let dir = model_dir.unwrap_or(Path::new(DEFAULT_MODEL_DIR));
            choice.model = Some(Arc::new(LstmPredictor::load_dir(dir)?));
        }
        Ok(choice)
    }

    /// Parses `name` (`cvm`, `cvm+bvc:2`) and an optional separate `--mix` value (`bvc:2`).
    pub fn parse_with_mix(name: &str, mix: Option<&str>) -> Result<Self, UsageError> {
        let (base, inline) = match name.split_once('+') {
            Some((b, m)) => (b, Some(m)),
            None => (name, None),
        };
        let kind = PlannerKind::parse(base)?;
        let mix_text = match (inline, mix) {
            (Some(_), Some(_)) => {
                return Err(UsageError(format!(
                    "--planner `{name}` already has a mix; drop --mix"
                )))
            }
            (a, b) => a.or(b),
        };
        let mix = match mix_text {
            None => None,
            Some(text) => {
                let (family, count) = text.split_once(':').ok_or_else(|| {
                    UsageError(format!(
                        "--mix: expected FAMILY:COUNT such as bvc:2, got `{text}`"
                    ))
                })?;
                let family = PlannerKind::parse(family)?;
                let count: usize = count
                    .parse()
                    .map_err(|_| UsageError(format!("--mix: `{count}` is not a robot count")))?;
                if kind == PlannerKind::Centralized || family == PlannerKind::Centralized {
                    return Err(UsageError(
                        "--mix: the centralized planner communicates and cannot be mixed".into(),
                    ));
                }
                Some((family, count))
            }
        };
        Ok(Self {
            kind,
            mix,
            model: None,
            compensate_latency: false,
        })
    }

    /// Parses a planner name without `--mix`.
    pub fn parse(name: &str) -> Result<Self, UsageError> {
        Self::parse_with_mix(name, None)
    }

    /// Sets [`PlannerChoice::compensate_latency`].
    pub fn with_latency_compensation(mut self, on: bool) -> Self {
        self.compensate_latency = on;
        self
    }

    /// Name for tables (`cvm`, `cvm+bvc:2`; `… (latency-compensated)` with compensation).
    pub fn name(&self) -> String {
        let base = match self.mix {
            None => self.kind.name().to_string(),
            Some((family, k)) => format!("{}+{}:{k}", self.kind.name(), family.name()),
        };
        let predictive = |k: PlannerKind| matches!(k, PlannerKind::Cvm | PlannerKind::Rnn);
        let compensated = self.compensate_latency
            && (predictive(self.kind) || self.mix.is_some_and(|(f, _)| predictive(f)));
        if compensated {
            swarmcast_planners::latency_compensated_name(&base)
        } else {
            base
        }
    }

    /// Which robots run the mixed-in family: `k` indices spread evenly over the team
    /// (⌊j·n/k⌋ for j = 0…k−1).
    pub fn mixed_robots(n: usize, k: usize) -> Vec<usize> {
        (0..k.min(n)).map(|j| j * n / k.max(1)).collect()
    }

    /// Builds the team planner for `scenario`. `parallel` lets decentralized robots plan on several
    /// threads within a step (off when episodes already run in parallel, and for timing).
    pub fn build(
        &self,
        scenario: &Scenario,
        parallel: bool,
    ) -> Result<Box<dyn TeamPlanner>, UsageError> {
        if self.kind == PlannerKind::Centralized {
            return Ok(Box::new(Centralized::new(
                mpc_config(scenario),
                scenario.robots.len(),
                scenario.obstacles.len(),
            )));
        }
        let n = scenario.robots.len();
        let mixed = match self.mix {
            Some((_, k)) if k > n => {
                return Err(UsageError(format!(
                    "--mix: {k} robots requested but the scenario has {n}"
                )))
            }
            Some((_, k)) => Self::mixed_robots(n, k),
            None => Vec::new(),
        };
        let robots: Vec<Box<dyn RobotPlanner>> = (0..n)
            .map(|i| match self.mix {
                Some((family, _)) if mixed.contains(&i) => {
                    family.robot(scenario, self.model.as_deref(), self.compensate_latency)
                }
                _ => self
                    .kind
                    .robot(scenario, self.model.as_deref(), self.compensate_latency),
            })
            .collect();
        let team = Decentralized::new(robots);
        Ok(Box::new(if parallel { team } else { team.sequential() }))
    }
}

impl std::error::Error for UsageError {}
