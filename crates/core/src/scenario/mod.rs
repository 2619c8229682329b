//! Scenarios: a typed TOML format and the built-in generators of the paper's evaluations.
//!
//! # File format
//! Every length is in metres, every speed in m/s, every time in seconds. Unknown fields are rejected.
//! ```toml
//! name = "two-robot-swap"
//! dt_s = 0.05              # optional, default 0.05
//! time_limit_s = 20.0      # optional, default 30
//! robot_radius_m = 0.4     # optional, default 0.4
//! goal_tolerance_m = 0.1   # optional, default 0.1: "reached" means within this distance
//! goal_mode = "fixed"      # or "redraw-on-reach" (a robot gets a new random goal when it reaches one)
//! goal_dwell_s = 0.0       # with redraw-on-reach: hover this long at a reached goal first
//! # goal_height_m = 1.5     # with redraw-on-reach: new goals at this height (a level world)
//! obstacle_respawn_lookahead_s = 0.0   # a respawning walker keeps clear of the robots this long
//!
//! [world]                  # optional, default x, y ∈ [−5, 5], z ∈ [0, 3]
//! min_m = [-5.0, -5.0, 0.0]
//! max_m = [5.0, 5.0, 3.0]
//!
//! [[robots]]
//! start_m = [-2.0, 0.0, 1.2]
//! goal_m = [2.0, 0.0, 1.2]
//!
//! [plant]                  # optional: how the simulated robots differ from the planners' model
//! velocity_noise_std_mps = 0.0   # random velocity change per axis and step (wind, tracking error)
//! command_delay_steps = 0        # steps between a command and its effect (latency)
//!
//! [[obstacles]]
//! position_m = [0.0, 3.0, 0.9]
//! velocity_mps = [0.0, -1.0, 0.0]
//! semi_axes_m = [0.4, 0.4, 0.9]          # optional, default (0.4, 0.4, 0.9)
//! motion = { type = "constant-velocity", noise_std_mps = 0.05 }   # or { type = "static" }
//!
//! [sensing]                # optional: motion-capture-like noise; velocities by Kalman filters
//! position_std_m = 0.0
//! dropout_probability = 0.0
//!
//! [vehicle]                # optional, default the Bebop 2 (see `model::VehicleSpec`)
//! type = "bebop2"          # or "point-mass"
//!
//! [planner.mpc]            # optional: NMPC settings (see `config`), the paper's by default
//! horizon = 20
//! [planner.bvc]            # optional: buffered-Voronoi-cell settings
//! extra_buffer_m = 0.02
//! ```

mod generators;
mod placement;
#[cfg(test)]
mod tests;
mod validate;

pub use crate::toml_input::ScenarioError;
pub use generators::*;
pub use placement::*;
pub use validate::*;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::PlannerSettings;
use crate::model::{VehicleModel, VehicleSpec};
use crate::toml_input::parse_toml;
use crate::world::{
    ObstacleMotion, Vec3, WorldBox, DEFAULT_OBSTACLE_SEMI_AXES_M, DEFAULT_ROBOT_RADIUS_M,
};

/// How the simulated robots differ from the model the planners use. The default is no difference
/// at all: the plant is the NMPC's own Bebop 2 model, commands act at once and nothing disturbs
/// the robots. A real team (and the paper's Gazebo simulation) has both latency and disturbances.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSpec {
    /// Standard deviation (m/s) of a random velocity change added to every robot, on every axis,
    /// at every step (wind gusts, tracking error). 0 = none.
    #[serde(default)]
    pub velocity_noise_std_mps: f64,
    /// Steps between a planner's command and the robot applying it (communication and actuation
    /// latency); the robot keeps hovering commands (zero attitude) until the first one arrives.
    #[serde(default)]
    pub command_delay_steps: usize,
}

impl PlantSpec {
    /// Longest supported latency (steps).
    pub const MAX_COMMAND_DELAY_STEPS: usize = 100;
    /// Largest supported velocity disturbance (std per axis and step, m/s): already far beyond
    /// any wind a quadrotor flies in.
    pub const MAX_VELOCITY_NOISE_STD_MPS: f64 = 1.0;

    /// True when the plant is exactly the planners' model.
    pub fn is_ideal(&self) -> bool {
        self.velocity_noise_std_mps == 0.0 && self.command_delay_steps == 0
    }

    /// Checks the values; on error gives the offending field's name and why.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let noise = self.velocity_noise_std_mps;
        if !(noise.is_finite() && (0.0..=Self::MAX_VELOCITY_NOISE_STD_MPS).contains(&noise)) {
            return Err((
                "velocity_noise_std_mps",
                format!(
                    "must be in [0, {}] m/s per step, got {noise}",
                    Self::MAX_VELOCITY_NOISE_STD_MPS
                ),
            ));
        }
        if self.command_delay_steps > Self::MAX_COMMAND_DELAY_STEPS {
            return Err((
                "command_delay_steps",
                format!(
                    "{} steps is more than the {} this simulator supports",
                    self.command_delay_steps,
                    Self::MAX_COMMAND_DELAY_STEPS
                ),
            ));
        }
        Ok(())
    }
}

/// How the robots sense each other and the obstacles. The default is perfect sensing (the true
/// positions and velocities). With noise, every body's position is measured as by a motion-capture
/// system (Gaussian noise per axis, optional dropouts) and the velocities come from a
/// constant-velocity Kalman filter per body ([`crate::estimation`]); the planners and predictors
/// see only these estimates, the metrics use the truth.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensingSpec {
    /// Standard deviation of each measured position component (m); 0 = perfect sensing.
    pub position_std_m: f64,
    /// Probability that a body's sample is missing at a step (the filter predicts through it).
    pub dropout_probability: f64,
    /// Velocities from the Kalman filter even when the positions are exact: what the robot
    /// runtime's processes do, since motion capture gives poses only (`swarmcast arena` sets it).
    pub filter_velocities: bool,
    /// The filters' white-acceleration spectral density ((m/s²)²·s): smaller smooths the
    /// velocities more and lags more (default 1, [`crate::estimation::FilterSettings`]).
    pub filter_accel_psd: f64,
}

impl Default for SensingSpec {
    fn default() -> Self {
        Self {
            position_std_m: 0.0,
            dropout_probability: 0.0,
            filter_velocities: false,
            filter_accel_psd: crate::estimation::FilterSettings::default().accel_psd,
        }
    }
}

impl SensingSpec {
    /// True for perfect sensing (the true states, no filter).
    pub fn is_perfect(&self) -> bool {
        self.position_std_m == 0.0 && self.dropout_probability == 0.0 && !self.filter_velocities
    }

    /// The Kalman filter every body's samples go through: the default filter with this
    /// measurement noise (at least 0.1 mm, so that exact positions still give a proper filter).
    pub fn filter_settings(&self) -> crate::estimation::FilterSettings {
        crate::estimation::FilterSettings {
            position_std_m: self.position_std_m.max(1e-4),
            accel_psd: self.filter_accel_psd,
            ..crate::estimation::FilterSettings::default()
        }
    }

    /// Checks the values; on error gives the offending field's name and why.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if !(self.position_std_m.is_finite() && (0.0..=0.5).contains(&self.position_std_m)) {
            return Err((
                "position_std_m",
                format!("must be in [0, 0.5] m, got {}", self.position_std_m),
            ));
        }
        if !(0.0..0.9).contains(&self.dropout_probability) {
            return Err((
                "dropout_probability",
                format!("must be in [0, 0.9), got {}", self.dropout_probability),
            ));
        }
        if !(self.filter_accel_psd.is_finite() && (1e-4..=1e4).contains(&self.filter_accel_psd)) {
            return Err((
                "filter_accel_psd",
                format!(
                    "must be in [1e-4, 1e4] (m/s²)²·s, got {}",
                    self.filter_accel_psd
                ),
            ));
        }
        Ok(())
    }
}

/// What happens when a robot reaches its goal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GoalMode {
    /// The goal stays; the episode ends when every robot has reached its goal (or at the time limit).
    #[default]
    Fixed,
    /// A robot that reaches its goal gets a new random goal, collision-free with the other robots'
    /// goals and with the obstacles; the episode runs to the time limit (the demonstration world).
    RedrawOnReach,
}

/// One robot: where it starts and where it must go.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Start position (m); the robot starts hovering (zero velocity and attitude).
    #[serde(deserialize_with = "crate::world::exact_vec3")]
    pub start_m: Vec3,
    /// Goal position (m).
    #[serde(deserialize_with = "crate::world::exact_vec3")]
    pub goal_m: Vec3,
}

/// One obstacle at time 0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// Centre at time 0 (m).
    #[serde(deserialize_with = "crate::world::exact_vec3")]
    pub position_m: Vec3,
    /// Nominal velocity (m/s).
    #[serde(default, deserialize_with = "crate::world::exact_vec3")]
    pub velocity_mps: Vec3,
    /// Semi-axes (a, b, c) of the upright ellipsoid (m).
    #[serde(
        default = "default_semi_axes",
        deserialize_with = "crate::world::exact_vec3"
    )]
    pub semi_axes_m: Vec3,
    /// Motion model.
    #[serde(default = "ObstacleMotion::walking")]
    pub motion: ObstacleMotion,
}

fn default_semi_axes() -> Vec3 {
    DEFAULT_OBSTACLE_SEMI_AXES_M
}
fn default_dt() -> f64 {
    0.05
}
fn default_time_limit() -> f64 {
    30.0
}
fn default_radius() -> f64 {
    DEFAULT_ROBOT_RADIUS_M
}
fn default_tolerance() -> f64 {
    0.1
}

/// A complete scenario: world, robots, obstacles and timing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Human-readable name.
    pub name: String,
    /// Sampling time (s).
    #[serde(default = "default_dt")]
    pub dt_s: f64,
    /// Episode time limit (s).
    #[serde(default = "default_time_limit")]
    pub time_limit_s: f64,
    /// Robot sphere radius (m).
    #[serde(default = "default_radius")]
    pub robot_radius_m: f64,
    /// A robot has reached its goal when its centre is within this distance of it (m).
    #[serde(default = "default_tolerance")]
    pub goal_tolerance_m: f64,
    /// Fixed goals or re-drawn goals.
    #[serde(default)]
    pub goal_mode: GoalMode,
    /// Re-drawn goals lie in the horizontal square of this side (m) centred on the goal just
    /// reached (within the random region), so that goals are as far apart in a large world as in
    /// the default one; absent: anywhere in the random region.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_redraw_side_m: Option<f64>,
    /// With re-drawn goals: how long a robot hovers at a goal it reached before its next goal is
    /// drawn (s; 0 = at once).
    #[serde(default)]
    pub goal_dwell_s: f64,
    /// Re-drawn goals lie at this height (m, within the random region's heights): a level world,
    /// where robots meet at one height as in the swaps; absent: any height of the random region.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_height_m: Option<f64>,
    /// A walker that respawns at the world's wall is placed so that its straight walk over the
    /// next this many seconds keeps clear of every robot flying on at its current velocity (s;
    /// 0: only the respawn point keeps clear, as the data sets and tables were flown). With a
    /// look-ahead, a walker that starts the episode walking into a robot at rest is moved to
    /// the wall in the same way.
    #[serde(default)]
    pub obstacle_respawn_lookahead_s: f64,
    /// World box.
    #[serde(default)]
    pub world: WorldBox,
    /// Robots, in id order.
    pub robots: Vec<RobotSpec>,
    /// Obstacles.
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// Differences between the simulated robots and the planners' model (none by default).
    #[serde(default)]
    pub plant: PlantSpec,
    /// How the robots sense each other (perfectly by default).
    #[serde(default)]
    pub sensing: SensingSpec,
    /// The robots' vehicle model (the Bebop 2 by default).
    #[serde(default)]
    pub vehicle: VehicleSpec,
    /// Planner settings (the paper's by default).
    #[serde(default)]
    pub planner: PlannerSettings,
}

/// Why a scenario could not be used.
impl Scenario {
    /// Parses and validates a scenario from TOML text; `file` names the source in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, ScenarioError> {
        let scenario: Scenario = parse_toml(text, file)?;
        scenario.validate(file)?;
        Ok(scenario)
    }

    /// The robots' vehicle with the scenario's sampling time.
    pub fn vehicle_model(&self) -> VehicleModel {
        VehicleModel::from_spec(&self.vehicle, self.dt_s)
    }

    /// Reads, parses and validates a scenario file.
    pub fn from_toml_file(path: &Path) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|reason| ScenarioError::Io {
            file: file.clone(),
            reason,
        })?;
        Self::from_toml_str(&text, &file)
    }

    /// Serialises to TOML (the inverse of [`Scenario::from_toml_str`]).
    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self).expect("scenario serialises")
    }

    /// Number of simulation steps in the time limit.
    pub fn max_steps(&self) -> usize {
        (self.time_limit_s / self.dt_s).round() as usize
    }
}
