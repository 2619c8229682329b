//! Episode logs as `.npz` (numpy opens them with `np.load`).
//!
//! Arrays (T steps, n robots, m obstacles, H plan stages; float64 unless noted):
//! - `t_s` (T+1): frame times;
//! - `robot_position_m`, `robot_velocity_mps` (T+1, n, 3); `robot_attitude_rad` (T+1, n, 2) = roll, pitch;
//! - `goal_m` (T+1, n, 3): each robot's current goal;
//! - `control` (T, n, 3): applied `[roll_cmd rad, pitch_cmd rad, vz_cmd m/s]` at step k (from frame k to k+1);
//! - `plan_m` (T, n, H, 3): planned positions of stages 1…H at step k (NaN where a planner has no plan);
//! - `solver_failed` (T, n) uint8; `planning_time_s` (T, n);
//! - `obstacle_position_m`, `obstacle_velocity_mps`, `obstacle_semi_axes_m` (T+1, m, 3);
//! - `collisions` (K, 4) int64: frame index, kind (0 robot–robot, 1 robot–obstacle), robot, other;
//! - `goal_reached` (G, 2) int64: robot, frame index;
//! - `dt_s`, `robot_radius_m`, `goal_tolerance_m` (scalars, shape ()).

use std::path::Path;

use ndarray::{arr0, Array, Array2, Array3, Array4};
use ndarray_npy::NpzWriter;
use swarmcast_core::sim::{CollisionKind, EpisodeLog};

use crate::atomic::write_atomic;
use crate::OutputError;

/// Writes `log` to `path` as a compressed `.npz`, atomically.
pub fn write_episode_npz(path: &Path, log: &EpisodeLog) -> Result<(), OutputError> {
    let frames = log.frames.len();
    let steps = log.commands.len();
    let n = log.frames.first().map_or(0, |f| f.states.len());
    let m = log.frames.first().map_or(0, |f| f.obstacles.len());
    let horizon = log
        .commands
        .iter()
        .flat_map(|s| s.iter().map(|c| c.plan.len()))
        .max()
        .unwrap_or(0);

    let t = Array::from_iter(log.frames.iter().map(|f| f.time_s));
    let mut pos = Array3::<f64>::zeros((frames, n, 3));
    let mut vel = Array3::<f64>::zeros((frames, n, 3));
    let mut att = Array3::<f64>::zeros((frames, n, 2));
    let mut goal = Array3::<f64>::zeros((frames, n, 3));
    let mut obs_pos = Array3::<f64>::zeros((frames, m, 3));
    let mut obs_vel = Array3::<f64>::zeros((frames, m, 3));
    let mut obs_axes = Array3::<f64>::zeros((frames, m, 3));
    for (k, frame) in log.frames.iter().enumerate() {
        for (i, s) in frame.states.iter().enumerate() {
            for d in 0..3 {
                pos[[k, i, d]] = s[d];
                vel[[k, i, d]] = s[3 + d];
                goal[[k, i, d]] = frame.goals[i][d];
            }
            att[[k, i, 0]] = s[6];
            att[[k, i, 1]] = s[7];
        }
        // Obstacle counts are fixed per episode; guard anyway against ragged frames.
        for (o, obstacle) in frame.obstacles.iter().enumerate().take(m) {
            for d in 0..3 {
                obs_pos[[k, o, d]] = obstacle.position[d];
                obs_vel[[k, o, d]] = obstacle.velocity[d];
                obs_axes[[k, o, d]] = obstacle.semi_axes[d];
            }
        }
    }
    let mut control = Array3::<f64>::zeros((steps, n, 3));
    let mut plan = Array4::<f64>::from_elem((steps, n, horizon, 3), f64::NAN);
    let mut failed = Array2::<u8>::zeros((steps, n));
    let mut ptime = Array2::<f64>::zeros((steps, n));
    for (k, step) in log.commands.iter().enumerate() {
        for (i, c) in step.iter().enumerate() {
            for d in 0..3 {
                control[[k, i, d]] = c.control[d];
            }
            for (h, p) in c.plan.iter().enumerate() {
                for d in 0..3 {
                    plan[[k, i, h, d]] = p[d];
                }
            }
            failed[[k, i]] = c.solver_failed as u8;
            ptime[[k, i]] = c.planning_time_s;
        }
    }
    let mut collisions = Array2::<i64>::zeros((log.collisions.len(), 4));
    for (r, c) in log.collisions.iter().enumerate() {
        collisions[[r, 0]] = c.step as i64;
        collisions[[r, 1]] = match c.kind {
            CollisionKind::RobotRobot => 0,
            CollisionKind::RobotObstacle => 1,
        };
        collisions[[r, 2]] = c.robot as i64;
        collisions[[r, 3]] = c.other as i64;
    }
    let reached: Vec<[i64; 2]> = log
        .goal_reached_steps
        .iter()
        .enumerate()
        .flat_map(|(i, steps)| steps.iter().map(move |s| [i as i64, *s as i64]))
        .collect();
    let mut goal_reached = Array2::<i64>::zeros((reached.len(), 2));
    for (r, [i, s]) in reached.iter().enumerate() {
        goal_reached[[r, 0]] = *i;
        goal_reached[[r, 1]] = *s;
    }

    write_atomic(path, |w| {
        let err = |e: ndarray_npy::WriteNpzError| OutputError::Format {
            file: path.display().to_string(),
            reason: e.to_string(),
        };
        let mut npz = NpzWriter::new_compressed(w);
        npz.add_array("t_s", &t).map_err(err)?;
        npz.add_array("robot_position_m", &pos).map_err(err)?;
        npz.add_array("robot_velocity_mps", &vel).map_err(err)?;
        npz.add_array("robot_attitude_rad", &att).map_err(err)?;
        npz.add_array("goal_m", &goal).map_err(err)?;
        npz.add_array("control", &control).map_err(err)?;
        npz.add_array("plan_m", &plan).map_err(err)?;
        npz.add_array("solver_failed", &failed).map_err(err)?;
        npz.add_array("planning_time_s", &ptime).map_err(err)?;
        npz.add_array("obstacle_position_m", &obs_pos)
            .map_err(err)?;
        npz.add_array("obstacle_velocity_mps", &obs_vel)
            .map_err(err)?;
        npz.add_array("obstacle_semi_axes_m", &obs_axes)
            .map_err(err)?;
        npz.add_array("collisions", &collisions).map_err(err)?;
        npz.add_array("goal_reached", &goal_reached).map_err(err)?;
        npz.add_array("dt_s", &arr0(log.dt_s)).map_err(err)?;
        npz.add_array("robot_radius_m", &arr0(log.robot_radius_m))
            .map_err(err)?;
        npz.add_array("goal_tolerance_m", &arr0(log.goal_tolerance_m))
            .map_err(err)?;
        npz.finish().map_err(err)?;
        Ok(())
    })
}
