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

use std::path::Path;

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::config::{MpcConfig, PlannerSettings};
use crate::model::{VehicleModel, VehicleSpec};
use crate::rng;
use crate::world::{
    distance, obstacle_omega_distance, ObstacleMotion, Vec3, WorldBox,
    DEFAULT_OBSTACLE_SEMI_AXES_M, DEFAULT_ROBOT_RADIUS_M,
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
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    // The reason is part of the message, not a `source`: error chains would print it twice.
    #[error("{file}: cannot read: {reason}")]
    Io {
        /// File path.
        file: String,
        /// Underlying error.
        reason: std::io::Error,
    },
    /// The TOML is malformed or does not match the schema.
    #[error("{file}: {message}")]
    Parse {
        /// File path.
        file: String,
        /// One-line reason, with the line and the offending field.
        message: String,
    },
    /// A field holds a value that cannot be used.
    #[error("{file}: field `{field}`: {reason}")]
    Invalid {
        /// File path (or generator name).
        file: String,
        /// Dotted path of the field, e.g. `robots[2].start_m`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Unknown built-in scenario name.
    #[error(
        "unknown scenario `{0}` (run `swarmcast scenarios` for the list, or pass a .toml file)"
    )]
    UnknownName(String),
}

/// Parses TOML text into `T`, with an error that names `file`, the line and the offending field.
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    file: &str,
) -> Result<T, ScenarioError> {
    toml::from_str(text).map_err(|e| {
        // The line number and the line itself, so that the field is named even when the
        // message is about a value.
        let line = e
            .span()
            .map(|s| {
                let start = s.start.min(text.len());
                let number = text[..start].matches('\n').count() + 1;
                let source = text.lines().nth(number - 1).unwrap_or("").trim();
                if source.is_empty() || source.len() > 120 {
                    format!("line {number}: ")
                } else {
                    format!("line {number} (`{source}`): ")
                }
            })
            .unwrap_or_default();
        ScenarioError::Parse {
            file: file.to_string(),
            message: format!("{line}{}", e.message().trim().replace('\n', " ")),
        }
    })
}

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

    /// The NMPC settings of this scenario's robots: the `[planner.mpc]` table with the scenario's
    /// vehicle, Δt, robot radius and world.
    pub fn mpc_config(&self) -> MpcConfig {
        MpcConfig {
            model: self.vehicle_model(),
            robot_radius_m: self.robot_radius_m,
            world: self.world,
            ..self.planner.mpc.clone()
        }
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

    /// Checks every field: positive times and sizes, starts and goals inside the world with the robot
    /// sphere, no two starts (or goals) closer than 2r, no start inside an obstacle.
    pub fn validate(&self, file: &str) -> Result<(), ScenarioError> {
        let bad = |field: String, reason: String| ScenarioError::Invalid {
            file: file.to_string(),
            field,
            reason,
        };
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(
                    name.to_string(),
                    format!("must be a positive number, got {v}"),
                ))
            }
        };
        positive("dt_s", self.dt_s)?;
        positive("time_limit_s", self.time_limit_s)?;
        positive("robot_radius_m", self.robot_radius_m)?;
        positive("goal_tolerance_m", self.goal_tolerance_m)?;
        if let Some(side) = self.goal_redraw_side_m {
            if !(side.is_finite() && (2.0..=1000.0).contains(&side)) {
                return Err(bad(
                    "goal_redraw_side_m".into(),
                    format!("must be in [2, 1000] m, got {side}"),
                ));
            }
        }
        if let Some(h) = self.goal_height_m {
            check_goal_height(&self.world, self.robot_radius_m, h)
                .map_err(|reason| bad("goal_height_m".into(), reason))?;
        }
        check_respawn_lookahead(self.obstacle_respawn_lookahead_s)
            .map_err(|reason| bad("obstacle_respawn_lookahead_s".into(), reason))?;
        if !(self.goal_dwell_s.is_finite() && (0.0..=3600.0).contains(&self.goal_dwell_s)) {
            return Err(bad(
                "goal_dwell_s".into(),
                format!("must be in [0, 3600] s, got {}", self.goal_dwell_s),
            ));
        }
        if !(MIN_DT_S..=MAX_DT_S).contains(&self.dt_s) {
            return Err(bad(
                "dt_s".into(),
                format!("must be in [{MIN_DT_S}, {MAX_DT_S}] s (the models are stepped explicitly), got {}", self.dt_s),
            ));
        }
        if self.time_limit_s < self.dt_s {
            return Err(bad(
                "time_limit_s".into(),
                "shorter than one step dt_s".into(),
            ));
        }
        if self.time_limit_s / self.dt_s > MAX_EPISODE_STEPS as f64 {
            return Err(bad(
                "time_limit_s".into(),
                format!(
                    "{} s of {} s steps is more than the {MAX_EPISODE_STEPS} steps an episode may have",
                    self.time_limit_s, self.dt_s
                ),
            ));
        }
        if self.robots.len() > MAX_ROBOTS {
            return Err(bad(
                "robots".into(),
                format!("at most {MAX_ROBOTS} robots, got {}", self.robots.len()),
            ));
        }
        if self.obstacles.len() > MAX_OBSTACLES {
            return Err(bad(
                "obstacles".into(),
                format!(
                    "at most {MAX_OBSTACLES} obstacles, got {}",
                    self.obstacles.len()
                ),
            ));
        }
        self.world
            .check(self.robot_radius_m)
            .map_err(|(field, reason)| bad(field, reason))?;
        if self.robots.is_empty() {
            return Err(bad("robots".into(), "at least one robot is needed".into()));
        }
        self.plant
            .check()
            .map_err(|(field, reason)| bad(format!("plant.{field}"), reason))?;
        self.sensing
            .check()
            .map_err(|(field, reason)| bad(format!("sensing.{field}"), reason))?;
        self.vehicle
            .check()
            .map_err(|(field, reason)| bad(format!("vehicle.{field}"), reason))?;
        self.planner
            .check()
            .map_err(|(field, reason)| bad(format!("planner.{field}"), reason))?;
        let r = self.robot_radius_m;
        for (kind, pick) in [("start_m", 0usize), ("goal_m", 1)] {
            let pos = |s: &RobotSpec| if pick == 0 { s.start_m } else { s.goal_m };
            for (i, spec) in self.robots.iter().enumerate() {
                let p = pos(spec);
                let field = format!("robots[{i}].{kind}");
                if !p.iter().all(|v| v.is_finite()) {
                    return Err(bad(field, "not a finite position".into()));
                }
                if !self.world.contains_sphere(&p, r) {
                    return Err(bad(
                        field,
                        format!(
                            "{p:?} puts the robot sphere (r = {r} m) outside the world {:?}–{:?}",
                            self.world.min_m, self.world.max_m
                        ),
                    ));
                }
                for (j, other) in self.robots.iter().enumerate().take(i) {
                    let d = distance(&p, &pos(other));
                    if d < 2.0 * r {
                        return Err(bad(
                            field,
                            format!(
                                "{d:.3} m from robots[{j}].{kind}, closer than 2r = {} m",
                                2.0 * r
                            ),
                        ));
                    }
                }
            }
        }
        for (o, obs) in self.obstacles.iter().enumerate() {
            if !obs.semi_axes_m.iter().all(|a| a.is_finite() && *a > 0.0) {
                return Err(bad(
                    format!("obstacles[{o}].semi_axes_m"),
                    "semi-axes must be positive".into(),
                ));
            }
            if !self.world.contains(&obs.position_m) {
                return Err(bad(
                    format!("obstacles[{o}].position_m"),
                    format!("{:?} is outside the world", obs.position_m),
                ));
            }
            if !obs
                .velocity_mps
                .iter()
                .all(|v| v.is_finite() && v.abs() <= MAX_OBSTACLE_SPEED_MPS)
            {
                return Err(bad(
                    format!("obstacles[{o}].velocity_mps"),
                    format!("each component must be a number in [−{MAX_OBSTACLE_SPEED_MPS}, {MAX_OBSTACLE_SPEED_MPS}] m/s"),
                ));
            }
            if let ObstacleMotion::ConstantVelocity {
                noise_std_mps,
                min_speed_mps,
                max_speed_mps,
            } = obs.motion
            {
                let finite = noise_std_mps.is_finite() && max_speed_mps.is_finite();
                if !(finite
                    && (0.0..=MAX_OBSTACLE_NOISE_STD_MPS).contains(&noise_std_mps)
                    && min_speed_mps >= 0.0
                    && max_speed_mps >= min_speed_mps
                    && max_speed_mps <= MAX_OBSTACLE_SPEED_MPS)
                {
                    return Err(bad(
                        format!("obstacles[{o}].motion"),
                        format!("need 0 ≤ noise_std_mps ≤ {MAX_OBSTACLE_NOISE_STD_MPS} m/s and 0 ≤ min_speed_mps ≤ max_speed_mps ≤ {MAX_OBSTACLE_SPEED_MPS} m/s"),
                    ));
                }
            }
            for (i, spec) in self.robots.iter().enumerate() {
                if obstacle_omega_distance(&spec.start_m, &obs.position_m, &obs.semi_axes_m, r)
                    < 1.0
                {
                    return Err(bad(
                        format!("robots[{i}].start_m"),
                        format!("starts inside obstacles[{o}] (enlarged by the robot radius)"),
                    ));
                }
                // A static obstacle never leaves: a goal inside it cannot be reached.
                if obs.motion == ObstacleMotion::Static
                    && obstacle_omega_distance(&spec.goal_m, &obs.position_m, &obs.semi_axes_m, r)
                        < 1.0
                {
                    return Err(bad(
                        format!("robots[{i}].goal_m"),
                        format!(
                            "{:?} is inside the static obstacles[{o}] (enlarged by the robot radius): unreachable",
                            spec.goal_m
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The built-in scenario families.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Generator {
    /// 6 robots on a regular horizontal hexagon swap to the opposite vertex.
    SymmetricSwap,
    /// 6 robots on an irregular horizontal hexagon swap to the opposite vertex.
    AsymmetricSwap,
    /// 6 robots at random starts, in 3 pairs that swap positions.
    PairwiseSwap,
    /// 6 robots from random starts to random goals.
    RandomMoving,
    /// `robots` robots and `obstacles` moving obstacles in a `world_m` × `world_m` × 3 m world;
    /// goals re-drawn on reach.
    RandomGoals {
        /// Number of robots.
        robots: usize,
        /// Number of moving obstacles.
        obstacles: usize,
        /// Side of the square world (m); 10 is the paper's.
        world_m: u32,
    },
    /// `robots` robots on a horizontal circle, 1.5 m apart along it, fly to the antipodal point.
    Circle {
        /// Number of robots.
        robots: usize,
    },
    /// Two crossing flows on a grid of streets: half the robots fly east along the east–west
    /// streets, half north along the north–south ones, queued 2 m apart, through every crossing.
    CityBlock {
        /// Number of robots.
        robots: usize,
    },
}

/// Shortest accepted sampling time (s).
pub const MIN_DT_S: f64 = 0.001;
/// Longest accepted sampling time (s): the models are stepped by an explicit rule, stable well
/// beyond it for the Bebop's 0.23 s attitude time constants.
pub const MAX_DT_S: f64 = 0.2;
/// Most steps an episode may have (time_limit_s / dt_s); the episode log grows with it.
pub const MAX_EPISODE_STEPS: usize = 1_000_000;
/// Checks a walker respawn look-ahead `s` (s, `Scenario::obstacle_respawn_lookahead_s`).
pub fn check_respawn_lookahead(s: f64) -> Result<(), String> {
    if s.is_finite() && (0.0..=MAX_RESPAWN_LOOKAHEAD_S).contains(&s) {
        Ok(())
    } else {
        Err(format!(
            "must be in [0, {MAX_RESPAWN_LOOKAHEAD_S}] s, got {s}"
        ))
    }
}

/// Checks a level world's goal height `h` (m, `Scenario::goal_height_m`): it must lie within the
/// heights of `world`'s random region for robots of radius `r`.
pub fn check_goal_height(world: &WorldBox, r: f64, h: f64) -> Result<(), String> {
    let region = random_region(world, r);
    if h.is_finite() && (region.min_m[2]..=region.max_m[2]).contains(&h) {
        Ok(())
    } else {
        Err(format!(
            "must lie in the random region's heights [{}, {}] m, got {h}",
            region.min_m[2], region.max_m[2]
        ))
    }
}

/// Most robots in a scenario.
pub const MAX_ROBOTS: usize = 1000;
/// Most obstacles in a scenario.
pub const MAX_OBSTACLES: usize = 1000;
/// Fastest accepted obstacle (m/s).
pub const MAX_OBSTACLE_SPEED_MPS: f64 = 20.0;
/// Largest accepted obstacle velocity noise (std per step, m/s).
pub const MAX_OBSTACLE_NOISE_STD_MPS: f64 = 2.0;
/// Longest accepted respawn look-ahead (s): longer walks cannot be kept clear in a small world.
pub const MAX_RESPAWN_LOOKAHEAD_S: f64 = 10.0;

/// Margins between the world's walls and the region where random starts and goals are drawn
/// (x, y, z; m): in the default world x, y ∈ [−4, 4] m, z ∈ [0.8, 2.2] m.
const RANDOM_MARGIN_M: Vec3 = [1.0, 1.0, 0.8];
/// Minimum distance between random starts (and between random goals) (m): 2r plus a margin.
const RANDOM_MIN_SEPARATION_M: f64 = 1.2;
/// Candidates drawn before `random_points` gives up.
const RANDOM_MAX_TRIES: usize = 200_000;

/// The region of `world` where random starts and goals are drawn for robots of radius `r` (m):
/// the world less margins of 1.0, 1.0 and 0.8 m on x, y and z (exactly those in the default world
/// and any larger one), scaled down with a smaller world but never under r + 0.05 m nor over half
/// the world (minus 1 cm).
pub fn random_region(world: &WorldBox, r: f64) -> WorldBox {
    let default = WorldBox::default().size();
    let mut region = *world;
    for i in 0..3 {
        let extent = world.max_m[i] - world.min_m[i];
        let scaled = RANDOM_MARGIN_M[i] * (extent / default[i]).min(1.0);
        let margin = scaled.max(r + 0.05).min(0.5 * extent - 0.01).max(0.0);
        region.min_m[i] = world.min_m[i] + margin;
        region.max_m[i] = world.max_m[i] - margin;
    }
    region
}

/// Most robots `random-goals` places in the default world's 8 × 8 × 1.4 m region (at ≥ 0.85 m
/// spacing); a larger world holds as many per square metre of its region, up to
/// [`MAX_RANDOM_ROBOTS_ANY_WORLD`].
pub const MAX_RANDOM_ROBOTS: usize = 50;
/// Most robots `random-goals` places in any world.
pub const MAX_RANDOM_ROBOTS_ANY_WORLD: usize = 400;
/// Most obstacles `random-goals` places in the default world (30 per 100 m² in a larger one).
pub const MAX_RANDOM_OBSTACLES: usize = 30;
/// Sides of the square `random-goals` worlds (m).
pub const RANDOM_WORLD_RANGE_M: std::ops::RangeInclusive<u32> = 6..=100;
/// Most robots of `circle` and `city-block`.
pub const MAX_FORMATION_ROBOTS: usize = 400;

/// The square world of side `side_m` (m), 3 m high, centred on the origin.
pub fn square_world(side_m: f64) -> WorldBox {
    WorldBox {
        min_m: [-0.5 * side_m, -0.5 * side_m, 0.0],
        max_m: [0.5 * side_m, 0.5 * side_m, 3.0],
    }
}

impl Generator {
    /// Most robots and obstacles `random-goals` places in a world of side `world_m` (m).
    pub fn random_goals_capacity(world_m: u32) -> (usize, usize) {
        let region = random_region(&square_world(world_m as f64), DEFAULT_ROBOT_RADIUS_M);
        let area = (region.max_m[0] - region.min_m[0]) * (region.max_m[1] - region.min_m[1]);
        let robots = (MAX_RANDOM_ROBOTS as f64 * area / 64.0).floor() as usize;
        let obstacles = (MAX_RANDOM_OBSTACLES as f64 * (world_m as f64).powi(2) / 100.0) as usize;
        (
            robots.min(MAX_RANDOM_ROBOTS_ANY_WORLD),
            obstacles.min(MAX_OBSTACLES),
        )
    }

    /// Checks the counts of a `random-goals` world; on error names the field (`robots`,
    /// `obstacles`, `world_m`) and why.
    pub fn check_random_goals(
        robots: usize,
        obstacles: usize,
        world_m: u32,
    ) -> Result<(), crate::OptionError> {
        if !RANDOM_WORLD_RANGE_M.contains(&world_m) {
            return Err(crate::OptionError::new(
                "world_m",
                format!(
                    "random-goals worlds are {}..={} m wide, got {world_m}",
                    RANDOM_WORLD_RANGE_M.start(),
                    RANDOM_WORLD_RANGE_M.end()
                ),
            ));
        }
        let (max_robots, max_obstacles) = Self::random_goals_capacity(world_m);
        if robots == 0 || robots > max_robots {
            return Err(crate::OptionError::new(
                "robots",
                format!("random-goals places 1..={max_robots} robots in a {world_m} m world, got {robots}"),
            ));
        }
        if obstacles > max_obstacles {
            return Err(crate::OptionError::new(
                "obstacles",
                format!(
                    "random-goals places 0..={max_obstacles} obstacles in a {world_m} m world, got {obstacles}"
                ),
            ));
        }
        Ok(())
    }

    /// Checks the robot count of `circle` and `city-block`.
    pub fn check_formation(robots: usize) -> Result<(), crate::OptionError> {
        if !(2..=MAX_FORMATION_ROBOTS).contains(&robots) {
            return Err(crate::OptionError::new(
                "robots",
                format!(
                    "circle and city-block fly 2..={MAX_FORMATION_ROBOTS} robots, got {robots}"
                ),
            ));
        }
        Ok(())
    }

    /// Every built-in family (`random-goals` with its default 10 robots and 10 obstacles in the
    /// 10 m world, `circle` with 24 robots, `city-block` with 32).
    pub const ALL: [Generator; 7] = [
        Self::SymmetricSwap,
        Self::AsymmetricSwap,
        Self::PairwiseSwap,
        Self::RandomMoving,
        Self::RandomGoals {
            robots: 10,
            obstacles: 10,
            world_m: 10,
        },
        Self::Circle { robots: 24 },
        Self::CityBlock { robots: 32 },
    ];

    /// Looks up a built-in name (see [`Generator::ALL`]).
    pub fn from_name(name: &str) -> Result<Self, ScenarioError> {
        Self::ALL
            .into_iter()
            .find(|g| g.name() == name)
            .ok_or_else(|| ScenarioError::UnknownName(name.to_string()))
    }

    /// One line on what the family is.
    pub fn about(&self) -> &'static str {
        match self {
            Self::SymmetricSwap => "6 robots on a regular hexagon (radius 2.75–4.25 m, any rotation, height 1.0–2.0 m) swap to the opposite vertex",
            Self::AsymmetricSwap => "as symmetric-swap on an irregular hexagon (vertex angle ±15°, radius ×0.8–1.2) — harder",
            Self::PairwiseSwap => "6 robots at random starts (≥ 1.2 m apart) in 3 pairs that swap positions",
            Self::RandomMoving => "6 robots from random starts to random goals",
            Self::RandomGoals { .. } => "n robots (default 10) and m moving obstacles (default 10) in a square world (default 10 m wide); each goal is re-drawn when reached",
            Self::Circle { .. } => "n robots (default 24) on a horizontal circle 1.5 m apart fly to the antipodal point",
            Self::CityBlock { .. } => "two crossing flows on a street grid (8 m blocks): n robots (default 32), half eastbound, half northbound, queued 2 m apart",
        }
    }

    /// The built-in name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::SymmetricSwap => "symmetric-swap",
            Self::AsymmetricSwap => "asymmetric-swap",
            Self::PairwiseSwap => "pairwise-swap",
            Self::RandomMoving => "random-moving",
            Self::RandomGoals { .. } => "random-goals",
            Self::Circle { .. } => "circle",
            Self::CityBlock { .. } => "city-block",
        }
    }

    /// Instance `instance` of this family under `seed`: always the same scenario for the same pair.
    pub fn generate(&self, instance: u64, seed: u64) -> Scenario {
        let mut rng = rng::stream(seed, self.name(), instance);
        let base = Scenario {
            name: format!("{}#{instance}", self.name()),
            dt_s: default_dt(),
            time_limit_s: default_time_limit(),
            robot_radius_m: default_radius(),
            goal_tolerance_m: default_tolerance(),
            goal_mode: GoalMode::Fixed,
            goal_redraw_side_m: None,
            goal_dwell_s: 0.0,
            goal_height_m: None,
            obstacle_respawn_lookahead_s: 0.0,
            world: WorldBox::default(),
            robots: Vec::new(),
            obstacles: Vec::new(),
            plant: PlantSpec::default(),
            sensing: SensingSpec::default(),
            vehicle: VehicleSpec::default(),
            planner: PlannerSettings::default(),
        };
        let scenario = match *self {
            Self::SymmetricSwap => Scenario {
                robots: hexagon_swap(&mut rng, false),
                ..base
            },
            Self::AsymmetricSwap => Scenario {
                robots: hexagon_swap(&mut rng, true),
                ..base
            },
            Self::PairwiseSwap => {
                let starts = random_points(&mut rng, 6, &[]);
                let robots = (0..6)
                    .map(|i| RobotSpec {
                        start_m: starts[i],
                        goal_m: starts[i ^ 1],
                    })
                    .collect();
                Scenario { robots, ..base }
            }
            Self::RandomMoving => {
                let starts = random_points(&mut rng, 6, &[]);
                let goals = random_points(&mut rng, 6, &[]);
                let robots = starts
                    .into_iter()
                    .zip(goals)
                    .map(|(start_m, goal_m)| RobotSpec { start_m, goal_m })
                    .collect();
                Scenario { robots, ..base }
            }
            Self::RandomGoals {
                robots,
                obstacles,
                world_m,
            } => {
                let world = square_world(world_m as f64);
                let obstacle_specs: Vec<ObstacleSpec> = (0..obstacles)
                    .map(|_| random_walker(&mut rng, &world))
                    .collect();
                let keep_out: Vec<(Vec3, Vec3)> = obstacle_specs
                    .iter()
                    .map(|o| (o.position_m, o.semi_axes_m))
                    .collect();
                let starts = random_points_in(&mut rng, &world, robots, &keep_out);
                let goals = random_points_in(&mut rng, &world, robots, &keep_out);
                let robots = starts
                    .into_iter()
                    .zip(goals)
                    .map(|(start_m, goal_m)| RobotSpec { start_m, goal_m })
                    .collect();
                Scenario {
                    goal_mode: GoalMode::RedrawOnReach,
                    time_limit_s: 60.0,
                    world,
                    robots,
                    obstacles: obstacle_specs,
                    ..base
                }
            }
            Self::Circle { robots: n } | Self::CityBlock { robots: n } => {
                let (robots, world, longest_m) = if matches!(self, Self::Circle { .. }) {
                    circle_swap(&mut rng, n)
                } else {
                    city_block(&mut rng, n)
                };
                Scenario {
                    // Time to fly the longest leg at 1.5 s/m, and 30 s to spare.
                    time_limit_s: 30.0 + 1.5 * longest_m,
                    world,
                    robots,
                    ..base
                }
            }
        };
        debug_assert!(scenario.validate(self.name()).is_ok());
        scenario
    }
}

/// Six robots on a horizontal hexagon; robot k's goal is vertex k + 3.
///
/// Radius R ~ U[2.75, 4.25] m (straight-line lengths 2R ∈ [5.5, 8.5] m, the paper's Table I range),
/// rotation ~ U[0, 60°), height ~ U[1.0, 2.0] m. Irregular: each vertex's angle moves by U[−15°, 15°]
/// and its radius is scaled by U[0.8, 1.2], capped at 4.4 m so the robot stays in the world.
fn hexagon_swap<R: Rng>(rng: &mut R, irregular: bool) -> Vec<RobotSpec> {
    let radius: f64 = rng.gen_range(2.75..4.25);
    let rotation: f64 = rng.gen_range(0.0..std::f64::consts::FRAC_PI_3);
    let height: f64 = rng.gen_range(1.0..2.0);
    let vertices: Vec<Vec3> = (0..6)
        .map(|k| {
            let (mut angle, mut r) = (rotation + k as f64 * std::f64::consts::FRAC_PI_3, radius);
            if irregular {
                angle += rng.gen_range(-15f64..15.0).to_radians();
                r = (r * rng.gen_range(0.8..1.2)).min(4.4);
            }
            [r * angle.cos(), r * angle.sin(), height]
        })
        .collect();
    (0..6)
        .map(|k| RobotSpec {
            start_m: vertices[k],
            goal_m: vertices[(k + 3) % 6],
        })
        .collect()
}

/// `robots` robots evenly spaced (1.5 m of arc, radius at least 3 m) on a horizontal circle at a
/// random rotation and height (1.2–1.8 m), each flying to the antipodal point; the world is the
/// circle's square plus 2 m on each side. Returns the robots, the world and the longest flight
/// (m).
fn circle_swap<R: Rng>(rng: &mut R, robots: usize) -> (Vec<RobotSpec>, WorldBox, f64) {
    let n = robots.max(2);
    let radius = (1.5 * n as f64 / std::f64::consts::TAU).max(3.0);
    let rotation: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
    let height: f64 = rng.gen_range(1.2..1.8);
    let at = |k: usize| {
        let angle = rotation + std::f64::consts::TAU * k as f64 / n as f64;
        [radius * angle.cos(), radius * angle.sin(), height]
    };
    let specs = (0..n)
        .map(|k| RobotSpec {
            start_m: at(k),
            // The antipodal point (for odd n, the vertex nearest to it).
            goal_m: at((k + n / 2) % n),
        })
        .collect();
    (specs, square_world(2.0 * radius + 4.0), 2.0 * radius)
}

/// Block length of `city-block` (m) and the spacing of its queues (m).
const CITY_BLOCK_M: f64 = 8.0;
const CITY_QUEUE_SPACING_M: f64 = 2.0;

/// The crossing flows of `city-block`: `s` = max(1, round(√(n/8))) streets each way, 8 m apart;
/// robots queue 2 m apart outside the grid on their street (eastbound from the west,
/// northbound from the south) at 1.5 ± 0.1 m height, and fly to the mirrored place beyond the
/// grid on the far side. Returns the robots, the world and the longest flight (m).
fn city_block<R: Rng>(rng: &mut R, robots: usize) -> (Vec<RobotSpec>, WorldBox, f64) {
    let n = robots.max(2);
    let streets = ((n as f64 / 8.0).sqrt().round() as usize).max(1);
    let per_street = n.div_ceil(2 * streets);
    let grid_half = 0.5 * (streets - 1) as f64 * CITY_BLOCK_M;
    // The queues start 3 m outside the grid, the first robot nearest to it.
    let side = 2.0 * (grid_half + 3.0 + CITY_QUEUE_SPACING_M * (per_street - 1) as f64 + 1.5);
    let street = |k: usize| -grid_half + k as f64 * CITY_BLOCK_M;
    let mut specs = Vec::with_capacity(n);
    'fill: for i in 0..per_street {
        for k in 0..streets {
            for east in [true, false] {
                if specs.len() == n {
                    break 'fill;
                }
                let out = grid_half + 3.0 + CITY_QUEUE_SPACING_M * i as f64;
                let z = 1.5 + rng.gen_range(-0.1..0.1);
                let lane = street(k);
                let (start_m, goal_m) = if east {
                    // The queue's first robot arrives first: its goal is the farthest.
                    (
                        [-out, lane, z],
                        [
                            grid_half + 3.0 + CITY_QUEUE_SPACING_M * (per_street - 1 - i) as f64,
                            lane,
                            z,
                        ],
                    )
                } else {
                    (
                        [lane, -out, z],
                        [
                            lane,
                            grid_half + 3.0 + CITY_QUEUE_SPACING_M * (per_street - 1 - i) as f64,
                            z,
                        ],
                    )
                };
                specs.push(RobotSpec { start_m, goal_m });
            }
        }
    }
    let longest = 2.0 * (grid_half + 3.0 + CITY_QUEUE_SPACING_M * (per_street - 1) as f64);
    (specs, square_world(side), longest)
}

/// The part of `region` within the horizontal square of side `side_m` (m) centred on `centre`
/// (the whole height of the region). Never empty for a centre inside the region.
pub fn local_region(region: &WorldBox, centre: &Vec3, side_m: f64) -> WorldBox {
    let mut local = *region;
    for i in 0..2 {
        local.min_m[i] = region.min_m[i].max(centre[i] - 0.5 * side_m);
        local.max_m[i] = region.max_m[i].min(centre[i] + 0.5 * side_m);
        if local.min_m[i] > local.max_m[i] {
            // A centre outside the region: the nearest edge.
            let edge = centre[i].clamp(region.min_m[i], region.max_m[i]);
            (local.min_m[i], local.max_m[i]) = (edge, edge);
        }
    }
    local
}

/// How long (s) a start must stay clear of every walker's constant-velocity path in
/// [`Scenario::with_local_goals`]: the time a robot at rest needs to get out of the way.
const START_CLEAR_OF_WALKERS_S: f64 = 2.0;

impl Scenario {
    /// For worlds larger than the paper's: draws every robot's goal again within the horizontal
    /// square of side `side_m` (m) around its start (within the random region, ≥ 1.2 m from the
    /// other goals and clear of the obstacles; a goal that finds no place keeps the old one), and
    /// sets `goal_redraw_side_m` so later goals are drawn alike — goals as far apart in a large
    /// world as in the default one. A start that a walker would walk into within its first 2 s
    /// (Ω-distance < 1.2 from the walker's constant-velocity path) moves to a clear place
    /// nearby first: a robot at rest cannot get away in time. Seeded by `seed`.
    pub fn with_local_goals(mut self, side_m: f64, seed: u64) -> Self {
        let mut rng = rng::stream(seed, "local-goals", self.robots.len() as u64);
        let r = self.robot_radius_m;
        let region = random_region(&self.world, r);
        let keep_out: Vec<(Vec3, Vec3)> = self
            .obstacles
            .iter()
            .map(|o| (o.position_m, o.semi_axes_m))
            .collect();
        let in_a_walkers_way = |p: &Vec3, obstacles: &[ObstacleSpec]| {
            obstacles.iter().any(|o| {
                (0..=20).any(|k| {
                    let t = START_CLEAR_OF_WALKERS_S * k as f64 / 20.0;
                    let at = [
                        o.position_m[0] + t * o.velocity_mps[0],
                        o.position_m[1] + t * o.velocity_mps[1],
                        o.position_m[2] + t * o.velocity_mps[2],
                    ];
                    obstacle_omega_distance(p, &at, &o.semi_axes_m, r) < 1.2
                })
            })
        };
        let n = self.robots.len();
        // A random point of the square around `centre`, clear of the obstacles, ≥ 1.2 m from
        // the points `others` gives (except robot i's own) and accepted by `fits`.
        let mut near = |centre: Vec3,
                        i: usize,
                        others: &dyn Fn(usize) -> Vec3,
                        fits: &dyn Fn(&Vec3) -> bool| {
            let local = local_region(&region, &centre, side_m);
            for _ in 0..1000 {
                let p = try_random_points(&mut rng, 1, &keep_out, &local, r, 1.2)?[0];
                let clear =
                    (0..n).all(|j| j == i || distance(&others(j), &p) >= RANDOM_MIN_SEPARATION_M);
                if clear && fits(&p) {
                    return Some(p);
                }
            }
            None
        };
        for i in 0..n {
            let start = self.robots[i].start_m;
            if in_a_walkers_way(&start, &self.obstacles) {
                let starts: Vec<Vec3> = self.robots.iter().map(|s| s.start_m).collect();
                if let Some(p) = near(start, i, &|j| starts[j], &|p| {
                    !in_a_walkers_way(p, &self.obstacles)
                }) {
                    self.robots[i].start_m = p;
                }
            }
            let start = self.robots[i].start_m;
            let goals: Vec<Vec3> = self.robots.iter().map(|s| s.goal_m).collect();
            if let Some(p) = near(start, i, &|j| goals[j], &|p| distance(p, &start) > 1.0) {
                self.robots[i].goal_m = p;
            }
        }
        self.goal_redraw_side_m = Some(side_m);
        self
    }
}

/// `n` random points in `region`, pairwise ≥ `separation` m apart (relaxed by 0.05 m every 5,000
/// failed draws, never below 2r + 0.05 m) and outside every `(centre, semi_axes)` obstacle
/// enlarged by the robot radius `r` (Ω-distance ≥ 1.2). `None` when they do not fit in
/// 200,000 draws.
pub fn try_random_points<R: Rng>(
    rng: &mut R,
    n: usize,
    obstacles: &[(Vec3, Vec3)],
    region: &WorldBox,
    r: f64,
    separation: f64,
) -> Option<Vec<Vec3>> {
    let mut points: Vec<Vec3> = Vec::with_capacity(n);
    let floor = 2.0 * r + 0.05;
    let mut separation = separation.max(floor);
    let mut tries = 0usize;
    // Enough candidates for large teams; each costs one distance check per placed point.
    let max_tries = RANDOM_MAX_TRIES.max(4000 * n);
    let draw = |rng: &mut R, i: usize| {
        let (lo, hi) = (region.min_m[i], region.max_m[i]);
        if hi > lo {
            rng.gen_range(lo..hi)
        } else {
            lo
        }
    };
    while points.len() < n {
        if tries >= max_tries {
            return None;
        }
        let p = [draw(rng, 0), draw(rng, 1), draw(rng, 2)];
        let clear_of_points = points.iter().all(|q| distance(&p, q) >= separation);
        let clear_of_obstacles = obstacles
            .iter()
            .all(|(c, axes)| obstacle_omega_distance(&p, c, axes, r) >= 1.2);
        if clear_of_points && clear_of_obstacles {
            points.push(p);
        }
        tries += 1;
        // Crowded teams (e.g. 20 robots): relax the margin, never below 2r + 0.05 m.
        if tries.is_multiple_of(5000) {
            separation = (separation - 0.05).max(floor);
        }
    }
    Some(points)
}

/// `n` random points of the default world's random region for robots of the default radius
/// (x, y ∈ [−4, 4] m, z ∈ [0.8, 2.2] m, ≥ 1.2 m apart, clear of the obstacles): the built-in
/// generators' placement. Panics only if they cannot fit, which the generators' checked counts
/// rule out.
pub fn random_points<R: Rng>(rng: &mut R, n: usize, obstacles: &[(Vec3, Vec3)]) -> Vec<Vec3> {
    random_points_in(rng, &WorldBox::default(), n, obstacles)
}

/// `n` random points of `world`'s random region (see [`random_points`]), for the checked counts
/// of `random-goals`.
fn random_points_in<R: Rng>(
    rng: &mut R,
    world: &WorldBox,
    n: usize,
    obstacles: &[(Vec3, Vec3)],
) -> Vec<Vec3> {
    let region = random_region(world, DEFAULT_ROBOT_RADIUS_M);
    try_random_points(
        rng,
        n,
        obstacles,
        &region,
        DEFAULT_ROBOT_RADIUS_M,
        RANDOM_MIN_SEPARATION_M,
    )
    .unwrap_or_else(|| panic!("{n} random points do not fit in the checked region"))
}

/// A walking obstacle at a random place, heading in a random horizontal direction.
fn random_walker<R: Rng>(rng: &mut R, world: &WorldBox) -> ObstacleSpec {
    let speed: f64 = rng.gen_range(0.5..=1.2);
    let heading: f64 = rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI);
    let margin = 0.5;
    ObstacleSpec {
        position_m: [
            rng.gen_range(world.min_m[0] + margin..world.max_m[0] - margin),
            rng.gen_range(world.min_m[1] + margin..world.max_m[1] - margin),
            DEFAULT_OBSTACLE_SEMI_AXES_M[2],
        ],
        velocity_mps: [speed * heading.cos(), speed * heading.sin(), 0.0],
        semi_axes_m: DEFAULT_OBSTACLE_SEMI_AXES_M,
        motion: ObstacleMotion::walking(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
name = "two"
time_limit_s = 10.0
[[robots]]
start_m = [-2.0, 0.0, 1.2]
goal_m = [2.0, 0.0, 1.2]
[[robots]]
start_m = [2.0, 1.0, 1.2]
goal_m = [-2.0, 1.0, 1.2]
[[obstacles]]
position_m = [0.0, 3.0, 0.9]
velocity_mps = [0.0, -1.0, 0.0]
motion = { type = "static" }
"#;

    #[test]
    fn out_of_range_values_are_refused_with_their_field() {
        for (from, to, field) in [
            (
                "time_limit_s = 10.0",
                "time_limit_s = 10.0\ndt_s = 5.0",
                "dt_s",
            ),
            (
                "time_limit_s = 10.0",
                "time_limit_s = 10.0\ndt_s = 1e-300",
                "dt_s",
            ),
            ("time_limit_s = 10.0", "time_limit_s = 1e12", "time_limit_s"),
            (
                "goal_m = [2.0, 0.0, 1.2]",
                "goal_m = [2.0, 0.0, 1.2, 7.0]",
                "goal_m",
            ),
            ("goal_m = [2.0, 0.0, 1.2]", "goal_m = [2.0, 0.0]", "goal_m"),
            (
                "motion = { type = \"static\" }",
                "motion = { type = \"constant-velocity\", noise_std_mps = inf }",
                "obstacles[0].motion",
            ),
            (
                "motion = { type = \"static\" }",
                "motion = { type = \"constant-velocity\", max_speed_mps = inf }",
                "obstacles[0].motion",
            ),
            (
                "velocity_mps = [0.0, -1.0, 0.0]",
                "velocity_mps = [0.0, -1e300, 0.0]",
                "velocity_mps",
            ),
            (
                "time_limit_s = 10.0",
                "time_limit_s = 10.0\n[plant]\nvelocity_noise_std_mps = 1e200",
                "plant.velocity_noise_std_mps",
            ),
        ] {
            let text = GOOD.replace(from, to);
            assert_ne!(text, GOOD, "{from}");
            let err = Scenario::from_toml_str(&text, "bad.toml")
                .unwrap_err()
                .to_string();
            assert!(
                err.contains("bad.toml") && err.contains(field),
                "{to}: {err}"
            );
        }
    }

    #[test]
    fn the_largest_random_goals_world_is_always_placed() {
        assert_eq!(
            Generator::random_goals_capacity(10),
            (MAX_RANDOM_ROBOTS, MAX_RANDOM_OBSTACLES)
        );
        for (world_m, instances) in [(10, 20), (20, 3), (40, 2)] {
            let (robots, obstacles) = Generator::random_goals_capacity(world_m);
            for k in 0..instances {
                let g = Generator::RandomGoals {
                    robots,
                    obstacles,
                    world_m,
                };
                let s = g.generate(k, 3);
                assert_eq!(s.robots.len(), robots);
                s.validate("largest").unwrap();
            }
        }
        assert!(Generator::check_random_goals(51, 0, 10).is_err());
        assert!(Generator::check_random_goals(200, 40, 20).is_ok());
        assert_eq!(
            Generator::check_random_goals(10, 0, 5).unwrap_err().option,
            "world_m"
        );
    }

    #[test]
    fn local_goals_stay_near_and_starts_leave_the_walkers_way() {
        let s = Generator::RandomGoals {
            robots: 150,
            obstacles: 150,
            world_m: 40,
        }
        .generate(0, 2)
        .with_local_goals(8.0, 2);
        s.validate("local").unwrap();
        assert_eq!(s.goal_redraw_side_m, Some(8.0));
        for robot in &s.robots {
            for i in 0..2 {
                assert!((robot.goal_m[i] - robot.start_m[i]).abs() <= 4.0 + 1e-9);
            }
            for o in &s.obstacles {
                for k in 0..=20 {
                    let t = 0.1 * k as f64;
                    let at = [
                        o.position_m[0] + t * o.velocity_mps[0],
                        o.position_m[1] + t * o.velocity_mps[1],
                        o.position_m[2],
                    ];
                    assert!(
                        obstacle_omega_distance(&robot.start_m, &at, &o.semi_axes_m, 0.4) >= 1.2
                    );
                }
            }
        }
    }

    #[test]
    fn formations_fit_their_worlds() {
        for robots in [2, 7, 24, 100, MAX_FORMATION_ROBOTS] {
            for g in [
                Generator::Circle { robots },
                Generator::CityBlock { robots },
            ] {
                let s = g.generate(0, 1);
                assert_eq!(s.robots.len(), robots, "{}", g.name());
                s.validate(g.name())
                    .unwrap_or_else(|e| panic!("{robots}: {e}"));
                let min_gap = (0..robots)
                    .flat_map(|i| (0..i).map(move |j| (i, j)))
                    .map(|(i, j)| distance(&s.robots[i].start_m, &s.robots[j].start_m))
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    min_gap >= 1.4,
                    "{} {robots}: starts {min_gap} m apart",
                    g.name()
                );
            }
        }
    }

    #[test]
    fn random_placement_terminates_and_respects_the_region() {
        let mut rng = rng::stream(0, "t", 0);
        let small = WorldBox {
            min_m: [0.0, 0.0, 0.0],
            max_m: [3.0, 3.0, 2.0],
        };
        let region = random_region(&small, 0.4);
        let points = try_random_points(&mut rng, 4, &[], &region, 0.4, 1.2).unwrap();
        assert!(points.iter().all(|p| small.contains_sphere(p, 0.4)));
        // Far too many for the box: a clear None, not a hang.
        assert!(try_random_points(&mut rng, 500, &[], &region, 0.4, 1.2).is_none());
        // The default world keeps the generators' region.
        let default = random_region(&WorldBox::default(), 0.4);
        assert_eq!(
            (default.min_m, default.max_m),
            ([-4.0, -4.0, 0.8], [4.0, 4.0, 2.2])
        );
    }

    #[test]
    fn parses_a_good_file_with_defaults() {
        let s = Scenario::from_toml_str(GOOD, "good.toml").unwrap();
        assert_eq!(s.robots.len(), 2);
        assert_eq!(s.dt_s, 0.05);
        assert_eq!(s.robot_radius_m, 0.4);
        assert_eq!(s.obstacles[0].semi_axes_m, [0.4, 0.4, 0.9]);
        assert_eq!(s.obstacles[0].motion, ObstacleMotion::Static);
        assert_eq!(s.max_steps(), 200);
        // Round trip.
        let again = Scenario::from_toml_str(&s.to_toml_string(), "again.toml").unwrap();
        assert_eq!(again, s);
    }

    #[test]
    fn unknown_field_is_named() {
        let text = GOOD.replace(
            "goal_m = [2.0, 0.0, 1.2]",
            "goal_m = [2.0, 0.0, 1.2]\nspeed = 3",
        );
        let err = Scenario::from_toml_str(&text, "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("bad.toml: "), "{err}");
        assert!(err.contains("speed"), "{err}");
        assert!(!err.contains('\n'), "one line: {err}");
    }

    #[test]
    fn missing_field_is_named() {
        let text = GOOD.replace("goal_m = [2.0, 0.0, 1.2]\n", "");
        let err = Scenario::from_toml_str(&text, "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("goal_m"), "{err}");
    }

    #[test]
    fn start_outside_world_is_named() {
        let text = GOOD.replace("start_m = [2.0, 1.0, 1.2]", "start_m = [4.8, 1.0, 1.2]");
        let err = Scenario::from_toml_str(&text, "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("robots[1].start_m"), "{err}");
        assert!(err.contains("outside the world"), "{err}");
    }

    #[test]
    fn colliding_goals_are_named() {
        let text = GOOD.replace("goal_m = [-2.0, 1.0, 1.2]", "goal_m = [2.0, 0.5, 1.2]");
        let err = Scenario::from_toml_str(&text, "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("robots[1].goal_m"), "{err}");
    }

    #[test]
    fn start_inside_obstacle_is_named() {
        let text = GOOD.replace(
            "position_m = [0.0, 3.0, 0.9]",
            "position_m = [2.0, 1.3, 0.9]",
        );
        let err = Scenario::from_toml_str(&text, "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("robots[1].start_m") && err.contains("obstacles[0]"),
            "{err}"
        );
    }

    #[test]
    fn wrong_type_is_named() {
        let text = GOOD.replace("time_limit_s = 10.0", "time_limit_s = \"ten\"");
        let err = Scenario::from_toml_str(&text, "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 3"), "{err}");
        let text = GOOD.replace("time_limit_s = 10.0", "time_limit_s = -1.0");
        let err = Scenario::from_toml_str(&text, "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("time_limit_s"), "{err}");
    }

    fn all_generators() -> Vec<Generator> {
        vec![
            Generator::SymmetricSwap,
            Generator::AsymmetricSwap,
            Generator::PairwiseSwap,
            Generator::RandomMoving,
            Generator::RandomGoals {
                robots: 10,
                obstacles: 10,
                world_m: 10,
            },
            Generator::RandomGoals {
                robots: 20,
                obstacles: 10,
                world_m: 10,
            },
            Generator::RandomGoals {
                robots: 60,
                obstacles: 20,
                world_m: 24,
            },
            Generator::Circle { robots: 12 },
            Generator::CityBlock { robots: 20 },
        ]
    }

    #[test]
    fn generators_are_reproducible_and_valid() {
        for g in all_generators() {
            for k in 0..25 {
                let a = g.generate(k, 42);
                let b = g.generate(k, 42);
                assert_eq!(a, b, "{} #{k} not reproducible", g.name());
                a.validate(g.name()).unwrap_or_else(|e| panic!("{e}"));
            }
            assert_ne!(g.generate(0, 42), g.generate(1, 42));
            assert_ne!(g.generate(0, 42), g.generate(0, 43));
        }
    }

    #[test]
    fn swap_shapes() {
        for k in 0..20 {
            let s = Generator::SymmetricSwap.generate(k, 1);
            let z = s.robots[0].start_m[2];
            let r0 = (s.robots[0].start_m[0].powi(2) + s.robots[0].start_m[1].powi(2)).sqrt();
            for (i, robot) in s.robots.iter().enumerate() {
                // Opposite vertex = antipode on a regular hexagon; same height everywhere.
                assert!((robot.goal_m[0] + robot.start_m[0]).abs() < 1e-12);
                assert!((robot.goal_m[1] + robot.start_m[1]).abs() < 1e-12);
                assert_eq!(robot.start_m[2], z);
                let r = (robot.start_m[0].powi(2) + robot.start_m[1].powi(2)).sqrt();
                assert!((r - r0).abs() < 1e-9, "robot {i}");
                let len = distance(&robot.start_m, &robot.goal_m);
                assert!((5.5..=8.5).contains(&len), "length {len}");
            }
            let a = Generator::AsymmetricSwap.generate(k, 1);
            let lengths: Vec<f64> = a
                .robots
                .iter()
                .map(|r| distance(&r.start_m, &r.goal_m))
                .collect();
            let spread = lengths.iter().cloned().fold(0.0, f64::max)
                - lengths.iter().cloned().fold(f64::MAX, f64::min);
            assert!(
                spread > 1e-3,
                "irregular hexagon should have unequal lengths"
            );
            let p = Generator::PairwiseSwap.generate(k, 1);
            assert_eq!(p.robots[0].goal_m, p.robots[1].start_m);
            assert_eq!(p.robots[5].goal_m, p.robots[4].start_m);
        }
    }
}
