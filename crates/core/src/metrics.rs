//! Episode metrics (the paper's Table I) and their summary over many instances.
//!
//! Definitions, used for every planner:
//! - a robot has **reached** its goal at the first frame where its centre is within the scenario's
//!   `goal_tolerance_m` (default 0.1 m) of the goal;
//! - its **duration** is that frame's time (s), its **path length** the sum of the distances between
//!   consecutive frames up to that frame (m), its **average speed** length / duration (m/s);
//! - an instance is a **collision instance** when any collision event happened, a **time-out** when
//!   some robot never reached its (first) goal within the time limit;
//! - the summary's length, duration and speed are over all robots of the **successful** instances
//!   (no collision, no time-out).

use serde::{Deserialize, Serialize};

use crate::scenario::GoalMode;
use crate::sim::{CollisionKind, EpisodeLog, Frame};
use crate::world::{distance, obstacle_omega_distance, Vec3};

/// Reads a distance that JSON wrote as `null` because it was infinite.
fn null_as_infinity<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
}

/// Per-robot results of one episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotMetrics {
    /// Whether the robot reached its first goal.
    pub reached: bool,
    /// Time at which it reached its first goal (s), if it did.
    pub duration_s: Option<f64>,
    /// Path length up to reaching (or over the whole episode if it did not) (m).
    pub length_m: f64,
    /// Number of goals reached (more than one only with re-drawn goals).
    pub goals_reached: usize,
}

/// Results of one episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMetrics {
    /// Scenario name.
    pub scenario: String,
    /// Planner name.
    pub planner: String,
    /// The learned model the planner flew (rnn robots), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// Episode seed.
    pub seed: u64,
    /// Whether any collision happened.
    pub collision: bool,
    /// Robot–robot collision events (robot-pair-steps).
    pub robot_robot_collisions: usize,
    /// Robot–obstacle collision events (robot-obstacle-steps).
    pub robot_obstacle_collisions: usize,
    /// The distinct pairs of robots that collided, each ascending, in ascending order.
    #[serde(default)]
    pub colliding_pairs: Vec<[usize; 2]>,
    /// The robots that collided with an obstacle, ascending.
    #[serde(default)]
    pub obstacle_colliders: Vec<usize>,
    /// Whether some robot did not reach its goal in the time limit (fixed goals only).
    pub timeout: bool,
    /// Robot-steps where the planner's solver failed and its fallback was applied.
    pub solver_failures: usize,
    /// Smallest centre distance between two robots over the episode (m); infinite with one robot
    /// (JSON has no infinity: it is written `null` and read back as infinite).
    #[serde(deserialize_with = "null_as_infinity")]
    pub min_separation_m: f64,
    /// Smallest Ω-distance between a robot and an obstacle (1 = touching); infinite without
    /// obstacles (`null` in JSON).
    #[serde(deserialize_with = "null_as_infinity")]
    pub min_obstacle_omega: f64,
    /// Simulated time (s).
    pub sim_time_s: f64,
    /// Number of steps.
    pub steps: usize,
    /// Planning times of all robot-steps (ms), in order.
    #[serde(skip)]
    pub planning_times_ms: Vec<f64>,
    /// Planning time per robot-step (ms).
    pub step_time_ms: Percentiles,
    /// Prediction times of all robot-steps (ms), in order (zeros for planners that do not predict).
    #[serde(skip)]
    pub prediction_times_ms: Vec<f64>,
    /// Prediction time per robot-step (ms), part of `step_time_ms`.
    pub prediction_time_ms: Percentiles,
    /// Per-robot results.
    pub robots: Vec<RobotMetrics>,
}

/// p50 / p99 / max of a sample (ms).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 99th percentile (nearest rank).
    pub p99: f64,
    /// Maximum.
    pub max: f64,
}

impl Percentiles {
    /// Nearest-rank percentiles of `values` (zeros for an empty sample).
    pub fn of(values: &[f64]) -> Self {
        if values.is_empty() {
            return Self::default();
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let rank =
            |q: f64| sorted[((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1];
        Self {
            p50: rank(0.5),
            p99: rank(0.99),
            max: *sorted.last().unwrap(),
        }
    }
}

/// min / mean ± std / max of a sample.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Stats {
    /// Minimum.
    pub min: f64,
    /// Mean.
    pub mean: f64,
    /// Population standard deviation.
    pub std: f64,
    /// Maximum.
    pub max: f64,
}

impl Stats {
    /// Statistics of `values`; `None` for an empty sample.
    pub fn of(values: &[f64]) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        Some(Self {
            min: values.iter().cloned().fold(f64::INFINITY, f64::min),
            mean,
            std: var.sqrt(),
            max: values.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        })
    }
}

/// Mean ± std.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct MeanStd {
    /// Mean.
    pub mean: f64,
    /// Population standard deviation.
    pub std: f64,
}

fn position(state: &crate::model::State) -> Vec3 {
    [state[0], state[1], state[2]]
}

/// Over `frames`: the smallest centre distance between two robots (m) and the smallest
/// Ω-distance between a robot of radius `robot_radius_m` and an obstacle (both infinite when there
/// is no such pair).
pub fn closest_approaches(frames: &[Frame], robot_radius_m: f64) -> (f64, f64) {
    let mut min_separation_m = f64::INFINITY;
    let mut min_obstacle_omega = f64::INFINITY;
    for frame in frames {
        let n = frame.states.len();
        for i in 0..n {
            let p = position(&frame.states[i]);
            for j in (i + 1)..n {
                min_separation_m = min_separation_m.min(distance(&p, &position(&frame.states[j])));
            }
            for o in &frame.obstacles {
                min_obstacle_omega = min_obstacle_omega.min(obstacle_omega_distance(
                    &p,
                    &o.position,
                    &o.semi_axes,
                    robot_radius_m,
                ));
            }
        }
    }
    (min_separation_m, min_obstacle_omega)
}

impl EpisodeMetrics {
    /// Computes the metrics of a finished episode.
    pub fn from_log(log: &EpisodeLog) -> Self {
        let n = log.frames.first().map_or(0, |f| f.states.len());
        let robots = (0..n)
            .map(|i| {
                let reached_at = log.goal_reached_steps[i].first().copied();
                let end = reached_at.unwrap_or(log.frames.len() - 1);
                let length_m = log.frames[..=end]
                    .windows(2)
                    .map(|w| distance(&position(&w[0].states[i]), &position(&w[1].states[i])))
                    .sum();
                RobotMetrics {
                    reached: reached_at.is_some(),
                    duration_s: reached_at.map(|s| s as f64 * log.dt_s),
                    length_m,
                    goals_reached: log.goal_reached_steps[i].len(),
                }
            })
            .collect::<Vec<_>>();
        let (min_separation_m, min_obstacle_omega) =
            closest_approaches(&log.frames, log.robot_radius_m);
        let planning_times_ms: Vec<f64> = log
            .commands
            .iter()
            .flat_map(|step| step.iter().map(|c| c.planning_time_s * 1e3))
            .collect();
        let prediction_times_ms: Vec<f64> = log
            .commands
            .iter()
            .flat_map(|step| step.iter().map(|c| c.prediction_time_s * 1e3))
            .collect();
        let count = |kind| log.collisions.iter().filter(|c| c.kind == kind).count();
        let robot_robot_collisions = count(CollisionKind::RobotRobot);
        let robot_obstacle_collisions = count(CollisionKind::RobotObstacle);
        let mut colliding_pairs: Vec<[usize; 2]> = log
            .collisions
            .iter()
            .filter(|c| c.kind == CollisionKind::RobotRobot)
            .map(|c| [c.robot.min(c.other), c.robot.max(c.other)])
            .collect();
        colliding_pairs.sort_unstable();
        colliding_pairs.dedup();
        let mut obstacle_colliders: Vec<usize> = log
            .collisions
            .iter()
            .filter(|c| c.kind == CollisionKind::RobotObstacle)
            .map(|c| c.robot)
            .collect();
        obstacle_colliders.sort_unstable();
        obstacle_colliders.dedup();
        Self {
            scenario: log.scenario.clone(),
            planner: log.planner.clone(),
            model: None,
            seed: log.seed,
            collision: !log.collisions.is_empty(),
            robot_robot_collisions,
            robot_obstacle_collisions,
            colliding_pairs,
            obstacle_colliders,
            timeout: log.goal_mode == GoalMode::Fixed && robots.iter().any(|r| !r.reached),
            solver_failures: log
                .commands
                .iter()
                .flat_map(|step| step.iter())
                .filter(|c| c.solver_failed)
                .count(),
            min_separation_m,
            min_obstacle_omega,
            sim_time_s: log.commands.len() as f64 * log.dt_s,
            steps: log.commands.len(),
            step_time_ms: Percentiles::of(&planning_times_ms),
            planning_times_ms,
            prediction_time_ms: Percentiles::of(&prediction_times_ms),
            prediction_times_ms,
            robots,
        }
    }

    /// Neither a collision nor a time-out.
    pub fn successful(&self) -> bool {
        !self.collision && !self.timeout
    }
}

/// One row of Table I: a planner on a scenario over many instances.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario family.
    pub scenario: String,
    /// Planner.
    pub planner: String,
    /// Number of instances.
    pub instances: usize,
    /// Instances with at least one collision.
    pub collision_instances: usize,
    /// Instances where some robot did not reach its goal in time.
    pub timeouts: usize,
    /// Robot-steps with a solver failure (fallback applied), over all instances.
    pub solver_failures: usize,
    /// Per-robot path length over successful instances (m); `None` without any.
    pub length_m: Option<Stats>,
    /// Per-robot duration over successful instances (s).
    pub duration_s: Option<Stats>,
    /// Per-robot average speed over successful instances (m/s).
    pub speed_mps: Option<MeanStd>,
    /// Smallest robot–robot centre distance over all instances (m).
    pub min_separation_m: f64,
    /// Planning time per robot-step over all instances (ms).
    pub step_time_ms: Percentiles,
    /// Prediction time per robot-step over all instances (ms), part of `step_time_ms`.
    pub prediction_time_ms: Percentiles,
    /// NMPC (and everything else but prediction) per robot-step (ms).
    pub solve_time_ms: Percentiles,
    /// Mixed teams: instances in which a robot of the team's own planner collided with another
    /// robot or an obstacle (collisions among the mixed-in robots alone do not count); `None`
    /// for uniform teams.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub own_robot_collision_instances: Option<usize>,
    /// The learned model the team's `rnn` robots flew (a shipped name or a folder: the one
    /// given, or the default for the scenario's world); `None` for teams without one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
}

impl Summary {
    /// The same summary with the measured times zeroed: what a seed determines (for comparing
    /// runs on machines under different load).
    pub fn without_timings(&self) -> Self {
        Self {
            step_time_ms: Percentiles::default(),
            prediction_time_ms: Percentiles::default(),
            solve_time_ms: Percentiles::default(),
            ..self.clone()
        }
    }

    /// Aggregates episodes of one scenario family and one planner.
    pub fn of(scenario: &str, planner: &str, episodes: &[EpisodeMetrics]) -> Self {
        let good: Vec<&EpisodeMetrics> = episodes.iter().filter(|e| e.successful()).collect();
        let mut lengths = Vec::new();
        let mut durations = Vec::new();
        let mut speeds = Vec::new();
        for e in &good {
            for r in &e.robots {
                if let Some(d) = r.duration_s {
                    lengths.push(r.length_m);
                    durations.push(d);
                    if d > 0.0 {
                        speeds.push(r.length_m / d);
                    }
                }
            }
        }
        let times: Vec<f64> = episodes
            .iter()
            .flat_map(|e| e.planning_times_ms.iter().copied())
            .collect();
        let predictions: Vec<f64> = episodes
            .iter()
            .flat_map(|e| e.prediction_times_ms.iter().copied())
            .collect();
        let solves: Vec<f64> = times.iter().zip(&predictions).map(|(t, p)| t - p).collect();
        Self {
            scenario: scenario.to_string(),
            planner: planner.to_string(),
            instances: episodes.len(),
            collision_instances: episodes.iter().filter(|e| e.collision).count(),
            timeouts: episodes.iter().filter(|e| e.timeout).count(),
            solver_failures: episodes.iter().map(|e| e.solver_failures).sum(),
            length_m: Stats::of(&lengths),
            duration_s: Stats::of(&durations),
            speed_mps: Stats::of(&speeds).map(|s| MeanStd {
                mean: s.mean,
                std: s.std,
            }),
            min_separation_m: episodes
                .iter()
                .map(|e| e.min_separation_m)
                .fold(f64::INFINITY, f64::min),
            step_time_ms: Percentiles::of(&times),
            prediction_time_ms: Percentiles::of(&predictions),
            solve_time_ms: Percentiles::of(&solves),
            own_robot_collision_instances: None,
            model: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_nearest_rank() {
        let v: Vec<f64> = (1..=200).map(|i| i as f64).collect();
        let p = Percentiles::of(&v);
        assert_eq!((p.p50, p.p99, p.max), (100.0, 198.0, 200.0));
        assert_eq!(Percentiles::of(&[3.0]).p99, 3.0);
    }

    #[test]
    fn stats_population() {
        let s = Stats::of(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!((s.min, s.mean, s.max), (1.0, 2.5, 4.0));
        assert!((s.std - 1.25f64.sqrt()).abs() < 1e-12);
        assert!(Stats::of(&[]).is_none());
    }
}
