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

use std::io::{Seek, Write};

use ndarray::{arr0, Array, Array1, Array2, Array3, Array4, ArrayViewD};
use ndarray_npy::NpzWriter;
use swarmcast_core::sim::{CollisionKind, EpisodeLog};

use crate::atomic::write_atomic;
use crate::OutputError;

/// An episode log as named arrays, the contents of `episode.npz` (see the module docs for
/// names, shapes and units). [`EpisodeArrays::visit`] hands them out in file order, so that the
/// `.npz` writer and the Python bindings share one list of names.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeArrays {
    t_s: Array1<f64>,
    robot_position_m: Array3<f64>,
    robot_velocity_mps: Array3<f64>,
    robot_attitude_rad: Array3<f64>,
    goal_m: Array3<f64>,
    control: Array3<f64>,
    plan_m: Array4<f64>,
    solver_failed: Array2<u8>,
    planning_time_s: Array2<f64>,
    obstacle_position_m: Array3<f64>,
    obstacle_velocity_mps: Array3<f64>,
    obstacle_semi_axes_m: Array3<f64>,
    collisions: Array2<i64>,
    goal_reached: Array2<i64>,
    dt_s: f64,
    robot_radius_m: f64,
    goal_tolerance_m: f64,
}

/// Receives the arrays of an [`EpisodeArrays`] one by one, by element type.
pub trait ArrayVisitor {
    /// Error that stops the visit.
    type Error;
    /// A float64 array.
    fn f64(&mut self, name: &'static str, array: ArrayViewD<'_, f64>) -> Result<(), Self::Error>;
    /// A uint8 array.
    fn u8(&mut self, name: &'static str, array: ArrayViewD<'_, u8>) -> Result<(), Self::Error>;
    /// An int64 array.
    fn i64(&mut self, name: &'static str, array: ArrayViewD<'_, i64>) -> Result<(), Self::Error>;
}

impl EpisodeArrays {
    /// The arrays of `log`.
    pub fn from_log(log: &EpisodeLog) -> Self {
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

        let t_s = Array::from_iter(log.frames.iter().map(|f| f.time_s));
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
        Self {
            t_s,
            robot_position_m: pos,
            robot_velocity_mps: vel,
            robot_attitude_rad: att,
            goal_m: goal,
            control,
            plan_m: plan,
            solver_failed: failed,
            planning_time_s: ptime,
            obstacle_position_m: obs_pos,
            obstacle_velocity_mps: obs_vel,
            obstacle_semi_axes_m: obs_axes,
            collisions,
            goal_reached,
            dt_s: log.dt_s,
            robot_radius_m: log.robot_radius_m,
            goal_tolerance_m: log.goal_tolerance_m,
        }
    }

    /// Hands every array to `visitor`, in file order.
    pub fn visit<V: ArrayVisitor>(&self, visitor: &mut V) -> Result<(), V::Error> {
        visitor.f64("t_s", self.t_s.view().into_dyn())?;
        visitor.f64("robot_position_m", self.robot_position_m.view().into_dyn())?;
        visitor.f64(
            "robot_velocity_mps",
            self.robot_velocity_mps.view().into_dyn(),
        )?;
        visitor.f64(
            "robot_attitude_rad",
            self.robot_attitude_rad.view().into_dyn(),
        )?;
        visitor.f64("goal_m", self.goal_m.view().into_dyn())?;
        visitor.f64("control", self.control.view().into_dyn())?;
        visitor.f64("plan_m", self.plan_m.view().into_dyn())?;
        visitor.u8("solver_failed", self.solver_failed.view().into_dyn())?;
        visitor.f64("planning_time_s", self.planning_time_s.view().into_dyn())?;
        visitor.f64(
            "obstacle_position_m",
            self.obstacle_position_m.view().into_dyn(),
        )?;
        visitor.f64(
            "obstacle_velocity_mps",
            self.obstacle_velocity_mps.view().into_dyn(),
        )?;
        visitor.f64(
            "obstacle_semi_axes_m",
            self.obstacle_semi_axes_m.view().into_dyn(),
        )?;
        visitor.i64("collisions", self.collisions.view().into_dyn())?;
        visitor.i64("goal_reached", self.goal_reached.view().into_dyn())?;
        for (name, value) in [
            ("dt_s", self.dt_s),
            ("robot_radius_m", self.robot_radius_m),
            ("goal_tolerance_m", self.goal_tolerance_m),
        ] {
            visitor.f64(name, arr0(value).view().into_dyn())?;
        }
        Ok(())
    }
}

/// Adds each visited array to an `.npz` archive.
struct NpzVisitor<'a, W: Write + Seek> {
    npz: NpzWriter<W>,
    path: &'a Path,
}

fn npz_error(path: &Path, e: ndarray_npy::WriteNpzError) -> OutputError {
    OutputError::Format {
        file: path.display().to_string(),
        reason: e.to_string(),
    }
}

impl<W: Write + Seek> ArrayVisitor for NpzVisitor<'_, W> {
    type Error = OutputError;
    fn f64(&mut self, name: &'static str, array: ArrayViewD<'_, f64>) -> Result<(), OutputError> {
        self.npz
            .add_array(name, &array)
            .map_err(|e| npz_error(self.path, e))
    }
    fn u8(&mut self, name: &'static str, array: ArrayViewD<'_, u8>) -> Result<(), OutputError> {
        self.npz
            .add_array(name, &array)
            .map_err(|e| npz_error(self.path, e))
    }
    fn i64(&mut self, name: &'static str, array: ArrayViewD<'_, i64>) -> Result<(), OutputError> {
        self.npz
            .add_array(name, &array)
            .map_err(|e| npz_error(self.path, e))
    }
}

/// Writes `log` to `path` as a compressed `.npz`, atomically.
pub fn write_episode_npz(path: &Path, log: &EpisodeLog) -> Result<(), OutputError> {
    let arrays = EpisodeArrays::from_log(log);
    write_atomic(path, |w| {
        let mut visitor = NpzVisitor {
            npz: NpzWriter::new_compressed(w),
            path,
        };
        arrays.visit(&mut visitor)?;
        visitor.npz.finish().map_err(|e| npz_error(path, e))?;
        Ok(())
    })
}
