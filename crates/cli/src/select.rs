//! Resolving the command line into library objects: scenarios and planners by name.

use std::path::Path;

use swarmcast_core::model::Bebop;
use swarmcast_core::scenario::{Generator, Scenario, ScenarioError};
use swarmcast_core::sim::{Decentralized, RobotPlanner, TeamPlanner};
use swarmcast_mpc::MpcConfig;
use swarmcast_planners::{Centralized, GoToGoal};

/// A bad command-line value: reported with exit code 2.
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// Where scenarios come from: a built-in family or one file.
#[derive(Clone, Debug)]
pub enum ScenarioSource {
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
        if arg.ends_with(".toml") || Path::new(arg).is_file() {
            return Ok(Self::File(Scenario::from_toml_file(Path::new(arg))?));
        }
        let generator = match Generator::from_name(arg)? {
            Generator::RandomGoals {
                robots: r,
                obstacles: o,
            } => Generator::RandomGoals {
                robots: robots.unwrap_or(r),
                obstacles: obstacles.unwrap_or(o),
            },
            other => other,
        };
        Ok(Self::Builtin(generator))
    }

    /// Label for tables.
    pub fn label(&self) -> String {
        match self {
            Self::Builtin(g) => g.name().to_string(),
            Self::File(s) => s.name.clone(),
        }
    }

    /// Instance `k` under `seed`.
    pub fn instance(&self, k: u64, seed: u64) -> Scenario {
        match self {
            Self::Builtin(g) => g.generate(k, seed),
            Self::File(s) => s.clone(),
        }
    }
}

/// Planner names the CLI knows.
pub const PLANNERS: [(&str, &str); 2] = [
    (
        "centralized",
        "centralized sequential NMPC with shared plans (the paper's Cen. Comm.; communicates)",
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

/// A planner choice from `--planner`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PlannerChoice {
    /// [`Centralized`].
    Centralized,
    /// [`GoToGoal`] on every robot.
    GoToGoal,
}

impl PlannerChoice {
    /// Parses a planner name.
    pub fn parse(name: &str) -> Result<Self, UsageError> {
        match name {
            "go-to-goal" => Ok(Self::GoToGoal),
            "centralized" => Ok(Self::Centralized),
            other => Err(UsageError(format!(
                "--planner: unknown planner `{other}` (known: {})",
                PLANNERS
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", ")
            ))),
        }
    }

    /// Name for tables.
    pub fn name(&self) -> &'static str {
        match self {
            Self::GoToGoal => "go-to-goal",
            Self::Centralized => "centralized",
        }
    }

    /// Builds the team planner for `scenario`. `parallel` lets decentralized robots plan on several
    /// threads within a step (off when episodes already run in parallel, and for timing).
    pub fn build(&self, scenario: &Scenario, parallel: bool) -> Box<dyn TeamPlanner> {
        match self {
            Self::Centralized => Box::new(Centralized::new(
                mpc_config(scenario),
                scenario.robots.len(),
                scenario.obstacles.len(),
            )),
            Self::GoToGoal => {
                let robots: Vec<Box<dyn RobotPlanner>> = scenario
                    .robots
                    .iter()
                    .map(|_| Box::new(GoToGoal::default()) as Box<dyn RobotPlanner>)
                    .collect();
                let team = Decentralized::new(robots);
                Box::new(if parallel { team } else { team.sequential() })
            }
        }
    }
}

impl std::error::Error for UsageError {}
