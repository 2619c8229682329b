//! The flags over a scenario that `run`, `evaluate`, `soak` and the robot runtime share: its
//! size and the `swarmcast_eval::Overrides` they stand for.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;
use serde::Serialize;
use swarmcast_eval::{Overrides, ScenarioSource, Size};
use swarmcast_lstm::ModelSource;

use crate::set::{options, SetArgs};

/// `--model`: a shipped model name or an existing folder.
pub fn model_source(text: &str) -> Result<ModelSource, String> {
    ModelSource::parse(text).map_err(|e| e.to_string())
}

/// `--shard I/N`.
pub fn shard(text: &str) -> Result<(usize, usize), String> {
    swarmcast_eval::generate::parse_shard(text).map_err(|e| e.to_string())
}

/// Flags of `run`, `soak` and `evaluate` over the scenario: its size and `swarmcast_eval::Overrides`.
#[derive(Args, Debug, Clone, Serialize)]
pub struct ScenarioArgs {
    /// Robots for `random-goals` (default 10), `circle` (24) and `city-block` (32).
    #[arg(long)]
    #[serde(skip)]
    pub robots: Option<usize>,
    /// Obstacles for `random-goals` (default 10).
    #[arg(long)]
    #[serde(skip)]
    pub obstacles: Option<usize>,
    /// Side of the square `random-goals` world (m, default 10).
    #[arg(long = "world-size", value_name = "M")]
    #[serde(skip)]
    pub world_m: Option<u32>,
    /// The plant's disturbance and latency.
    #[command(flatten)]
    pub plant: PlantArgs,
    /// Motion-capture noise: std (m) of each position, velocities from a Kalman filter per body.
    #[arg(
        long = "position-noise",
        value_name = "M",
        allow_negative_numbers = true
    )]
    pub sensing: Option<PositionNoise>,
    /// Planner settings (TOML with `[mpc]`, `[bvc]`, `[neighbourhood]`) replacing the scenario's `[planner]`.
    #[arg(long, value_name = "FILE")]
    #[serde(skip)]
    pub planner_config: Option<PathBuf>,
    /// Make this fraction of NMPC solves fail on purpose (seeded), so that the fallbacks act.
    #[arg(long = "inject-solver-faults", value_name = "P")]
    pub solver_fault_probability: Option<f64>,
    /// Any field of the scenario by its path.
    #[command(flatten)]
    pub set: SetArgs,
}

/// `--position-noise M`: the sensing table it stands for.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct PositionNoise {
    /// Std of each measured position (m).
    pub position_std_m: f64,
}

impl std::str::FromStr for PositionNoise {
    type Err = std::num::ParseFloatError;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        Ok(Self {
            position_std_m: text.parse()?,
        })
    }
}

/// A plant that differs from the planners' model (`PlantSpec`'s fields).
#[derive(Args, Debug, Clone, Copy, Default, Serialize)]
pub struct PlantArgs {
    /// Plant disturbance: std (m/s) of a random velocity change per axis and step.
    #[arg(long = "velocity-noise", allow_negative_numbers = true)]
    pub velocity_noise_std_mps: Option<f64>,
    /// Plant latency: steps between a command and its effect.
    #[arg(long = "command-delay")]
    pub command_delay_steps: Option<usize>,
}

/// The scenarios `names` (built-in or files) with the flags' size and overrides (read once for
/// all of them), each checked.
pub fn scenario_sources(names: &[String], s: &ScenarioArgs) -> Result<Vec<ScenarioSource>> {
    let mut overrides = options(&Overrides::default(), s, &SetArgs::default())?;
    overrides.planner = planner_settings(s.planner_config.as_deref())?;
    overrides.settings = s.set.assignments()?;
    let size = Size {
        robots: s.robots,
        obstacles: s.obstacles,
        world_m: s.world_m,
    };
    let resolve = |name: &String| {
        let source = ScenarioSource::resolve(name, size)?.with_overrides(&overrides);
        source.check()?;
        Ok(source)
    };
    names.iter().map(resolve).collect()
}

/// The planner settings of a `--planner-config` file, if one is given.
pub fn planner_settings(
    file: Option<&Path>,
) -> Result<Option<swarmcast_core::config::PlannerSettings>> {
    use swarmcast_core::config::PlannerSettings;
    Ok(file.map(PlannerSettings::from_toml_file).transpose()?)
}
