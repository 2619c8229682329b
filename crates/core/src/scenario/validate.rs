//! Checking a scenario field by field, and the limits it is checked against.

use super::placement::random_region;
use super::{RobotSpec, Scenario, ScenarioError};
use crate::world::{distance, obstacle_omega_distance};
use crate::world::{ObstacleMotion, WorldBox};

impl Scenario {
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
