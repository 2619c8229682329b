//! Demonstration data sets: raw logs of the centralized planner in the `random-goals` world, as
//! `.npz` (numpy opens them). Training windows are cut from these logs when training, never stored.
//!
//! Arrays (F frames over all segments, n robots, m obstacles):
//! - `position`, `velocity`, `goal` (F, n, 3) float32 (m, m/s, m);
//! - `obstacle_position`, `obstacle_velocity` (F, m, 3) float32; `obstacle_semi_axes` (m, 3) float32;
//! - `segment` (F,) int64: the independent episode each frame belongs to (windows never cross one);
//! - `dt_s`, `robot_radius_m` (scalars, float64); `seed` (scalar, uint64);
//! - `segment_ids`, `segment_solver_failures`, `segment_collision_events` (S,) int64: per segment;
//! - `command_delay_steps` (scalar, uint64) and `velocity_noise_std_mps` (scalar, float64): the
//!   plant the demonstrations were flown with (files written before they were recorded have
//!   neither and read as the ideal plant);
//! - optional, the demonstrating planner's own plans: `plan_frames` (R,) int64, the frames whose
//!   plans are logged (increasing), and `plan_positions` (R, n, N, 3) float32 (m), each robot's
//!   planned positions at the N next frames, made from the state of that frame.

use std::fs::File;
use std::path::Path;

use ndarray::{arr0, Array0, Array1, Array2, Array3, Array4, Ix0, Ix1, Ix2, Ix3, Ix4};
use ndarray_npy::{NpzReader, NpzWriter};
use swarmcast_core::scenario::PlantSpec;

use swarmcast_io::atomic::write_atomic;
use swarmcast_io::OutputError;

/// A demonstration log (one or more segments).
#[derive(Clone, Debug, PartialEq)]
pub struct DemoLog {
    /// Robot positions (F, n, 3) (m).
    pub position: Array3<f32>,
    /// Robot velocities (F, n, 3) (m/s).
    pub velocity: Array3<f32>,
    /// Robot goals (F, n, 3) (m).
    pub goal: Array3<f32>,
    /// Obstacle centres (F, m, 3) (m).
    pub obstacle_position: Array3<f32>,
    /// Obstacle velocities (F, m, 3) (m/s).
    pub obstacle_velocity: Array3<f32>,
    /// Obstacle semi-axes (m, 3) (m).
    pub obstacle_semi_axes: Array2<f32>,
    /// Segment id of every frame (F,).
    pub segment: Array1<i64>,
    /// Sampling time (s).
    pub dt_s: f64,
    /// Robot radius (m).
    pub robot_radius_m: f64,
    /// Generator seed.
    pub seed: u64,
    /// Segment ids present, in order (S,).
    pub segment_ids: Array1<i64>,
    /// Solver failures (robot-steps) per segment (S,).
    pub segment_solver_failures: Array1<i64>,
    /// Collision events per segment (S,).
    pub segment_collision_events: Array1<i64>,
    /// The demonstrating planner's plans at some frames, if they were logged.
    pub plans: Option<LoggedPlans>,
    /// The plant the demonstrations were flown with (command latency, velocity disturbances).
    pub plant: PlantSpec,
}

/// The demonstrating planner's plans at some frames of a log.
#[derive(Clone, Debug, PartialEq)]
pub struct LoggedPlans {
    /// The frames whose plans are logged, increasing (R,).
    pub frames: Array1<i64>,
    /// Planned positions (R, n, N, 3) (m): robot i's plan made at `frames[r]`, stage k being its
    /// position at frame `frames[r] + 1 + k`.
    pub positions: Array4<f32>,
}

impl LoggedPlans {
    /// The row of `frame`, if its plan is logged.
    pub fn row_of(&self, frame: usize) -> Option<usize> {
        self.frames
            .as_slice()
            .expect("contiguous")
            .binary_search(&(frame as i64))
            .ok()
    }

    /// Plan stages N.
    pub fn stages(&self) -> usize {
        self.positions.shape()[2]
    }
}

/// Why a data set could not be read.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// The file could not be opened or is not a valid .npz.
    #[error("{file}: cannot read as .npz: {reason}")]
    Unreadable {
        /// File path.
        file: String,
        /// Reason.
        reason: String,
    },
    /// An array is missing, of the wrong type, or of the wrong shape.
    #[error("{file}: array `{array}`: {reason}")]
    BadArray {
        /// File path.
        file: String,
        /// Array name.
        array: String,
        /// Reason.
        reason: String,
    },
}

impl DemoLog {
    /// Number of frames F.
    pub fn frames(&self) -> usize {
        self.position.shape()[0]
    }
    /// Number of robots n.
    pub fn robots(&self) -> usize {
        self.position.shape()[1]
    }
    /// Number of obstacles m.
    pub fn obstacles(&self) -> usize {
        self.obstacle_position.shape()[1]
    }

    /// Writes the log to `path` (compressed .npz), atomically.
    pub fn write(&self, path: &Path) -> Result<(), OutputError> {
        write_atomic(path, |w| {
            let err = |e: ndarray_npy::WriteNpzError| OutputError::Format {
                file: path.display().to_string(),
                reason: e.to_string(),
            };
            let mut npz = NpzWriter::new_compressed(w);
            npz.add_array("position", &self.position).map_err(err)?;
            npz.add_array("velocity", &self.velocity).map_err(err)?;
            npz.add_array("goal", &self.goal).map_err(err)?;
            npz.add_array("obstacle_position", &self.obstacle_position)
                .map_err(err)?;
            npz.add_array("obstacle_velocity", &self.obstacle_velocity)
                .map_err(err)?;
            npz.add_array("obstacle_semi_axes", &self.obstacle_semi_axes)
                .map_err(err)?;
            npz.add_array("segment", &self.segment).map_err(err)?;
            npz.add_array("dt_s", &arr0(self.dt_s)).map_err(err)?;
            npz.add_array("robot_radius_m", &arr0(self.robot_radius_m))
                .map_err(err)?;
            npz.add_array("seed", &arr0(self.seed)).map_err(err)?;
            npz.add_array(
                "command_delay_steps",
                &arr0(self.plant.command_delay_steps as u64),
            )
            .map_err(err)?;
            npz.add_array(
                "velocity_noise_std_mps",
                &arr0(self.plant.velocity_noise_std_mps),
            )
            .map_err(err)?;
            npz.add_array("segment_ids", &self.segment_ids)
                .map_err(err)?;
            npz.add_array("segment_solver_failures", &self.segment_solver_failures)
                .map_err(err)?;
            npz.add_array("segment_collision_events", &self.segment_collision_events)
                .map_err(err)?;
            if let Some(plans) = &self.plans {
                npz.add_array("plan_frames", &plans.frames).map_err(err)?;
                npz.add_array("plan_positions", &plans.positions)
                    .map_err(err)?;
            }
            npz.finish().map_err(err)?;
            Ok(())
        })
    }

    /// Reads and validates a log: every array present with consistent shapes and finite values.
    pub fn read(path: &Path) -> Result<Self, DatasetError> {
        let file = path.display().to_string();
        let unreadable = |reason: String| DatasetError::Unreadable {
            file: file.clone(),
            reason,
        };
        let handle = File::open(path).map_err(|e| unreadable(e.to_string()))?;
        let mut npz = NpzReader::new(handle).map_err(|e| unreadable(e.to_string()))?;
        let bad = |array: &str, reason: String| DatasetError::BadArray {
            file: file.clone(),
            array: array.to_string(),
            reason,
        };
        let names = npz.names().map_err(|e| unreadable(e.to_string()))?;
        let has = |name: &str| {
            names
                .iter()
                .any(|n| n == name || *n == format!("{name}.npy"))
        };
        macro_rules! get {
            ($name:expr, $ty:ty, $dim:ty) => {{
                let key = if names.iter().any(|n| n == $name) {
                    $name.to_string()
                } else {
                    format!("{}.npy", $name)
                };
                npz.by_name::<ndarray::OwnedRepr<$ty>, $dim>(&key)
                    .map_err(|e| bad($name, e.to_string()))?
            }};
        }
        let position: Array3<f32> = get!("position", f32, Ix3);
        let velocity: Array3<f32> = get!("velocity", f32, Ix3);
        let goal: Array3<f32> = get!("goal", f32, Ix3);
        let obstacle_position: Array3<f32> = get!("obstacle_position", f32, Ix3);
        let obstacle_velocity: Array3<f32> = get!("obstacle_velocity", f32, Ix3);
        let obstacle_semi_axes: Array2<f32> = get!("obstacle_semi_axes", f32, Ix2);
        let segment: Array1<i64> = get!("segment", i64, Ix1);
        let dt: Array0<f64> = get!("dt_s", f64, Ix0);
        let radius: Array0<f64> = get!("robot_radius_m", f64, Ix0);
        let seed: Array0<u64> = get!("seed", u64, Ix0);
        let segment_ids: Array1<i64> = get!("segment_ids", i64, Ix1);
        let segment_solver_failures: Array1<i64> = get!("segment_solver_failures", i64, Ix1);
        let segment_collision_events: Array1<i64> = get!("segment_collision_events", i64, Ix1);
        let plant = PlantSpec {
            command_delay_steps: if has("command_delay_steps") {
                let steps: Array0<u64> = get!("command_delay_steps", u64, Ix0);
                let steps = *steps.first().expect("0-d array");
                if steps > PlantSpec::MAX_COMMAND_DELAY_STEPS as u64 {
                    return Err(bad(
                        "command_delay_steps",
                        format!(
                            "must be at most {}, got {steps}",
                            PlantSpec::MAX_COMMAND_DELAY_STEPS
                        ),
                    ));
                }
                steps as usize
            } else {
                0
            },
            velocity_noise_std_mps: if has("velocity_noise_std_mps") {
                let std: Array0<f64> = get!("velocity_noise_std_mps", f64, Ix0);
                let std = *std.first().expect("0-d array");
                if !(std.is_finite()
                    && (0.0..=PlantSpec::MAX_VELOCITY_NOISE_STD_MPS).contains(&std))
                {
                    return Err(bad(
                        "velocity_noise_std_mps",
                        format!(
                            "must be in [0, {}] m/s, got {std}",
                            PlantSpec::MAX_VELOCITY_NOISE_STD_MPS
                        ),
                    ));
                }
                std
            } else {
                0.0
            },
        };
        let plans = if has("plan_frames") || has("plan_positions") {
            Some(LoggedPlans {
                frames: get!("plan_frames", i64, Ix1),
                positions: get!("plan_positions", f32, Ix4),
            })
        } else {
            None
        };

        let f = position.shape()[0];
        let n = position.shape()[1];
        let m = obstacle_position.shape()[1];
        let expect = |name: &str, shape: &[usize], want: &[usize]| {
            if shape == want {
                Ok(())
            } else {
                Err(bad(name, format!("shape {shape:?}, expected {want:?}")))
            }
        };
        expect("position", position.shape(), &[f, n, 3])?;
        expect("velocity", velocity.shape(), &[f, n, 3])?;
        expect("goal", goal.shape(), &[f, n, 3])?;
        expect("obstacle_position", obstacle_position.shape(), &[f, m, 3])?;
        expect("obstacle_velocity", obstacle_velocity.shape(), &[f, m, 3])?;
        expect("obstacle_semi_axes", obstacle_semi_axes.shape(), &[m, 3])?;
        expect("segment", segment.shape(), &[f])?;
        let s = segment_ids.len();
        expect(
            "segment_solver_failures",
            segment_solver_failures.shape(),
            &[s],
        )?;
        expect(
            "segment_collision_events",
            segment_collision_events.shape(),
            &[s],
        )?;
        if n == 0 || f == 0 {
            return Err(bad("position", "no robots or no frames".into()));
        }
        for (name, a) in [
            ("position", &position),
            ("velocity", &velocity),
            ("goal", &goal),
            ("obstacle_position", &obstacle_position),
            ("obstacle_velocity", &obstacle_velocity),
        ] {
            if let Some(i) = a.iter().position(|v| !v.is_finite()) {
                return Err(bad(name, format!("non-finite value at flat index {i}")));
            }
        }
        if let Some(plans) = &plans {
            let r = plans.frames.len();
            let stages = plans.positions.shape()[2];
            if plans.positions.shape() != [r, n, stages, 3] || stages == 0 {
                return Err(bad(
                    "plan_positions",
                    format!(
                        "shape {:?}, expected [{r}, {n}, N ≥ 1, 3]",
                        plans.positions.shape()
                    ),
                ));
            }
            let in_range = plans.frames.iter().all(|&k| (0..f as i64).contains(&k));
            let increasing = plans.frames.windows(2).into_iter().all(|w| w[0] < w[1]);
            if !(in_range && increasing) {
                return Err(bad(
                    "plan_frames",
                    format!("must be increasing frame indices in 0..{f}"),
                ));
            }
            if let Some(i) = plans.positions.iter().position(|v| !v.is_finite()) {
                return Err(bad(
                    "plan_positions",
                    format!("non-finite value at flat index {i}"),
                ));
            }
        }
        if !obstacle_semi_axes.iter().all(|v| v.is_finite() && *v > 0.0) {
            return Err(bad("obstacle_semi_axes", "must be positive numbers".into()));
        }
        let dt_s = *dt.first().expect("0-d array");
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(bad("dt_s", format!("must be positive, got {dt_s}")));
        }
        let radius_m = *radius.first().expect("0-d array");
        if !(radius_m.is_finite() && radius_m > 0.0) {
            return Err(bad(
                "robot_radius_m",
                format!("must be positive, got {radius_m}"),
            ));
        }
        Ok(Self {
            position,
            velocity,
            goal,
            obstacle_position,
            obstacle_velocity,
            obstacle_semi_axes,
            segment,
            dt_s,
            robot_radius_m: *radius.first().expect("0-d array"),
            seed: *seed.first().expect("0-d array"),
            segment_ids,
            segment_solver_failures,
            segment_collision_events,
            plans,
            plant,
        })
    }

    /// Joins logs of one configuration (same robots, obstacles, Δt), ordered by segment id.
    pub fn merge(parts: Vec<DemoLog>, names: &[String]) -> Result<DemoLog, DatasetError> {
        let first = parts.first().ok_or_else(|| DatasetError::Unreadable {
            file: "(none)".into(),
            reason: "nothing to merge".into(),
        })?;
        let (n, m, dt) = (first.robots(), first.obstacles(), first.dt_s);
        for (part, name) in parts.iter().zip(names) {
            if part.robots() != n || part.obstacles() != m || part.dt_s != dt {
                return Err(DatasetError::BadArray {
                    file: name.clone(),
                    array: "position".into(),
                    reason: format!(
                        "{} robots, {} obstacles, dt {} s; the first file has {n}, {m}, {dt}",
                        part.robots(),
                        part.obstacles(),
                        part.dt_s
                    ),
                });
            }
            if part.plant != first.plant {
                return Err(DatasetError::BadArray {
                    file: name.clone(),
                    array: "command_delay_steps".into(),
                    reason: format!(
                        "flown with {:?}; the first file with {:?}",
                        part.plant, first.plant
                    ),
                });
            }
        }
        // Every segment of every part, ordered by segment id: (id, part, first frame, end frame, index in part).
        let mut pieces: Vec<(i64, usize, usize, usize, usize)> = Vec::new();
        for (pi, part) in parts.iter().enumerate() {
            for (si, &id) in part.segment_ids.iter().enumerate() {
                let frames: Vec<usize> = (0..part.frames())
                    .filter(|&k| part.segment[k] == id)
                    .collect();
                let (first, last) = (
                    frames.first().copied().unwrap_or(0),
                    frames.last().copied().unwrap_or(0),
                );
                if frames.len() != last + 1 - first {
                    return Err(DatasetError::BadArray {
                        file: names.get(pi).cloned().unwrap_or_default(),
                        array: "segment".into(),
                        reason: format!("frames of segment {id} are not contiguous"),
                    });
                }
                pieces.push((id, pi, first, last + 1, si));
            }
        }
        pieces.sort_by_key(|p| p.0);
        if pieces.windows(2).any(|w| w[0].0 == w[1].0) {
            return Err(DatasetError::BadArray {
                file: names.join(", "),
                array: "segment_ids".into(),
                reason: "the same segment appears twice".into(),
            });
        }
        let cat3 = |pick: fn(&DemoLog) -> &Array3<f32>| {
            let views: Vec<_> = pieces
                .iter()
                .map(|&(_, pi, a, b, _)| pick(&parts[pi]).slice(ndarray::s![a..b, .., ..]))
                .collect();
            ndarray::concatenate(ndarray::Axis(0), &views).expect("same trailing shapes")
        };
        let segment = ndarray::concatenate(
            ndarray::Axis(0),
            &pieces
                .iter()
                .map(|&(_, pi, a, b, _)| parts[pi].segment.slice(ndarray::s![a..b]))
                .collect::<Vec<_>>(),
        )
        .expect("1-d arrays");
        let plans = merge_plans(&parts, names, &pieces)?;
        let per_segment = |pick: fn(&DemoLog) -> &Array1<i64>| -> Array1<i64> {
            pieces
                .iter()
                .map(|&(_, pi, _, _, si)| pick(&parts[pi])[si])
                .collect()
        };
        Ok(DemoLog {
            position: cat3(|p| &p.position),
            velocity: cat3(|p| &p.velocity),
            goal: cat3(|p| &p.goal),
            obstacle_position: cat3(|p| &p.obstacle_position),
            obstacle_velocity: cat3(|p| &p.obstacle_velocity),
            obstacle_semi_axes: parts[0].obstacle_semi_axes.clone(),
            segment,
            dt_s: dt,
            robot_radius_m: parts[0].robot_radius_m,
            seed: parts[0].seed,
            segment_ids: per_segment(|p| &p.segment_ids),
            segment_solver_failures: per_segment(|p| &p.segment_solver_failures),
            segment_collision_events: per_segment(|p| &p.segment_collision_events),
            plans,
            plant: parts[0].plant,
        })
    }
}

/// The logged plans of merged `pieces` (id, part, first frame, end frame, index in part), their
/// frames renumbered: all parts must log plans, or none.
fn merge_plans(
    parts: &[DemoLog],
    names: &[String],
    pieces: &[(i64, usize, usize, usize, usize)],
) -> Result<Option<LoggedPlans>, DatasetError> {
    let logged = parts.iter().filter(|p| p.plans.is_some()).count();
    if logged == 0 {
        return Ok(None);
    }
    let stages = parts
        .iter()
        .find_map(|p| p.plans.as_ref().map(LoggedPlans::stages))
        .expect("some part logs plans");
    for (part, name) in parts.iter().zip(names) {
        let reason = match &part.plans {
            None => "has no logged plans while other files have",
            Some(p) if p.stages() != stages => "logs plans of another length than the first file",
            Some(_) => continue,
        };
        return Err(DatasetError::BadArray {
            file: name.clone(),
            array: "plan_positions".into(),
            reason: reason.into(),
        });
    }
    let (mut frames, mut views) = (Vec::new(), Vec::new());
    let mut offset = 0usize;
    for &(_, pi, a, b, _) in pieces {
        let plans = parts[pi].plans.as_ref().expect("checked above");
        for (row, &k) in plans.frames.iter().enumerate() {
            let k = k as usize;
            if (a..b).contains(&k) {
                frames.push((offset + k - a) as i64);
                views.push(plans.positions.slice(ndarray::s![row..row + 1, .., .., ..]));
            }
        }
        offset += b - a;
    }
    let n = parts[0].robots();
    let positions = if views.is_empty() {
        Array4::zeros((0, n, stages, 3))
    } else {
        ndarray::concatenate(ndarray::Axis(0), &views).expect("same trailing shapes")
    };
    Ok(Some(LoggedPlans {
        frames: Array1::from(frames),
        positions,
    }))
}
