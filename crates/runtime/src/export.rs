//! An episode (`episode.npz`, as `swarmcast run` and `arena` write it) as a rosbag2 bag with the
//! topics the live runtime has: `/clock`, motion capture, attitudes, goals, `cmd_vel` (in the
//! Bebop driver's convention), plans, the scene markers and `/tf`. Message times are the
//! episode's simulated times; a bag's log and publish times are `start_time_ns` plus them.

use std::fs::File;
use std::path::{Path, PathBuf};

use ndarray::{Array3, Array4, ArrayD, Ix3, Ix4};
use ndarray_npy::NpzReader;
use swarmcast_core::model::Control;
use swarmcast_core::world::Vec3;

use crate::bag::{BagSummary, BagWriter};
use crate::bebop::DriverSettings;
use crate::ros::msg::{
    Clock, Header, Path as RosPath, PoseStamped, Quaternion, Time, Vector3, Vector3Stamped,
};
use crate::scene::{self, Body};
use crate::topics;

/// Why an episode could not be exported.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The episode file or one of its arrays.
    #[error("{path}: {reason}")]
    Episode {
        /// The episode file (and array).
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// Writing the bag.
    #[error(transparent)]
    Bag(#[from] crate::bag::BagError),
}

/// The arrays of an episode a bag is made of.
struct Episode {
    t_s: Vec<f64>,
    position: Array3<f64>,
    attitude: Array3<f64>,
    goal: Array3<f64>,
    control: Array3<f64>,
    plan: Array4<f64>,
    obstacle_position: Array3<f64>,
    obstacle_axes: Array3<f64>,
    robot_radius_m: f64,
}

fn read(path: &Path) -> Result<Episode, ExportError> {
    let file = path.display().to_string();
    let bad = |array: &str, reason: String| ExportError::Episode {
        path: if array.is_empty() {
            file.clone()
        } else {
            format!("{file}: {array}")
        },
        reason,
    };
    let f = File::open(path).map_err(|e| bad("", e.to_string()))?;
    let mut npz = NpzReader::new(f).map_err(|e| bad("", format!("not an .npz file: {e}")))?;
    let mut array = |name: &str| -> Result<ArrayD<f64>, ExportError> {
        npz.by_name::<ndarray::OwnedRepr<f64>, ndarray::IxDyn>(&format!("{name}.npy"))
            .or_else(|_| npz.by_name(name))
            .map_err(|e| bad(name, format!("missing or not float64: {e}")))
    };
    let t_s = array("t_s")?.into_raw_vec_and_offset().0;
    let three = |a: ArrayD<f64>, name: &str| -> Result<Array3<f64>, ExportError> {
        a.into_dimensionality::<Ix3>()
            .map_err(|e| bad(name, format!("expected 3 dimensions: {e}")))
    };
    let position = three(array("robot_position_m")?, "robot_position_m")?;
    let attitude = three(array("robot_attitude_rad")?, "robot_attitude_rad")?;
    let goal = three(array("goal_m")?, "goal_m")?;
    let control = three(array("control")?, "control")?;
    let plan = array("plan_m")?
        .into_dimensionality::<Ix4>()
        .map_err(|e| bad("plan_m", format!("expected 4 dimensions: {e}")))?;
    let obstacle_position = three(array("obstacle_position_m")?, "obstacle_position_m")?;
    let obstacle_axes = three(array("obstacle_semi_axes_m")?, "obstacle_semi_axes_m")?;
    let radius = array("robot_radius_m")?;
    let robot_radius_m = radius
        .iter()
        .next()
        .copied()
        .ok_or_else(|| bad("robot_radius_m", "empty".into()))?;
    let frames = t_s.len();
    let n = position.dim().1;
    let m = obstacle_position.dim().1;
    let steps = control.dim().0;
    for (name, dim, want) in [
        ("robot_position_m", position.dim(), (frames, n, 3)),
        ("robot_attitude_rad", attitude.dim(), (frames, n, 2)),
        ("goal_m", goal.dim(), (frames, n, 3)),
        ("control", control.dim(), (frames.saturating_sub(1), n, 3)),
        (
            "obstacle_position_m",
            obstacle_position.dim(),
            (frames, m, 3),
        ),
        ("obstacle_semi_axes_m", obstacle_axes.dim(), (frames, m, 3)),
    ] {
        if dim != want {
            return Err(bad(name, format!("shape {dim:?}, expected {want:?}")));
        }
    }
    let p = plan.dim();
    if (p.0, p.1, p.3) != (steps, n, 3) {
        return Err(bad(
            "plan_m",
            format!("shape {p:?}, expected ({steps}, {n}, H, 3)"),
        ));
    }
    Ok(Episode {
        t_s,
        position,
        attitude,
        goal,
        control,
        plan,
        obstacle_position,
        obstacle_axes,
        robot_radius_m,
    })
}

/// Writes the episode in `episode` as a bag in `dir` (a new or empty folder, not the episode's
/// own), its first frame at `start_time_ns` (ns since the Unix epoch; `None`: the file's
/// modification time less the episode's length, i.e. about when it was flown), `cmd_vel` as
/// fractions of `driver`'s settings.
pub fn export_episode(
    episode: &Path,
    dir: &Path,
    start_time_ns: Option<u64>,
    driver: &DriverSettings,
) -> Result<BagSummary, ExportError> {
    check_separate(episode, dir)?;
    crate::bag::check_new_folder(dir)?;
    let e = read(episode)?;
    let start_time_ns = match start_time_ns {
        Some(ns) => ns,
        None => flown_at_ns(episode, &e)?,
    };
    let mut bag = BagWriter::create(dir)?;
    let n = e.position.dim().1;
    let m = e.obstacle_position.dim().1;
    let at = |t: f64| start_time_ns + (t.max(0.0) * 1e9).round() as u64;
    for (k, &t) in e.t_s.iter().enumerate() {
        let ns = at(t);
        let robots: Vec<Body> = (0..n)
            .map(|i| Body {
                name: topics::robot_name(i),
                position_m: [
                    e.position[[k, i, 0]],
                    e.position[[k, i, 1]],
                    e.position[[k, i, 2]],
                ],
                orientation: Quaternion::from_roll_pitch(
                    e.attitude[[k, i, 0]],
                    e.attitude[[k, i, 1]],
                ),
                semi_axes_m: [e.robot_radius_m; 3],
            })
            .collect();
        let people: Vec<Body> = (0..m)
            .map(|o| Body {
                name: topics::person_name(o),
                position_m: [
                    e.obstacle_position[[k, o, 0]],
                    e.obstacle_position[[k, o, 1]],
                    e.obstacle_position[[k, o, 2]],
                ],
                orientation: Quaternion::default(),
                semi_axes_m: [
                    e.obstacle_axes[[k, o, 0]],
                    e.obstacle_axes[[k, o, 1]],
                    e.obstacle_axes[[k, o, 2]],
                ],
            })
            .collect();
        let goals: Vec<Vec3> = (0..n)
            .map(|i| [e.goal[[k, i, 0]], e.goal[[k, i, 1]], e.goal[[k, i, 2]]])
            .collect();
        for body in robots.iter().chain(&people) {
            bag.write(
                &topics::mocap(&body.name),
                &PoseStamped::world(t, body.position_m, body.orientation),
                ns,
                ns,
            )?;
        }
        for (i, body) in robots.iter().enumerate() {
            bag.write(
                &topics::attitude(&body.name),
                &Vector3Stamped {
                    header: Header::world(t),
                    vector: Vector3 {
                        x: e.attitude[[k, i, 0]],
                        y: e.attitude[[k, i, 1]],
                        z: 0.0,
                    },
                },
                ns,
                ns,
            )?;
            bag.write(
                &topics::goal(&body.name),
                &PoseStamped::world(t, goals[i], Quaternion::default()),
                ns,
                ns,
            )?;
        }
        bag.write(
            topics::CLOCK,
            &Clock {
                clock: Time::from_seconds(t),
            },
            ns,
            ns,
        )?;
        bag.write(
            topics::SCENE_MARKERS,
            &scene::arena_markers(t, &robots, &people, &goals),
            ns,
            ns,
        )?;
        let mut bodies = robots;
        bodies.extend(people);
        bag.write(topics::TF, &scene::transforms(t, &bodies), ns, ns)?;
        if k + 1 == e.t_s.len() {
            break;
        }
        for (i, body) in bodies.iter().take(n).enumerate() {
            let control = Control::from([
                e.control[[k, i, 0]],
                e.control[[k, i, 1]],
                e.control[[k, i, 2]],
            ]);
            bag.write(
                &topics::cmd_vel(&body.name),
                &crate::bebop::to_twist(driver, &control),
                ns,
                ns,
            )?;
            let stages: Vec<Vec3> = (0..e.plan.dim().2)
                .map(|h| {
                    [
                        e.plan[[k, i, h, 0]],
                        e.plan[[k, i, h, 1]],
                        e.plan[[k, i, h, 2]],
                    ]
                })
                .filter(|p| p.iter().all(|x| x.is_finite()))
                .collect();
            if !stages.is_empty() {
                let path = RosPath {
                    header: Header::world(t),
                    poses: stages
                        .iter()
                        .map(|p| PoseStamped::world(t, *p, Quaternion::default()))
                        .collect(),
                };
                bag.write(&topics::plan(&body.name), &path, ns, ns)?;
            }
        }
    }
    Ok(bag.finish()?)
}

/// The modification time of the file `episode` (read as `e`) less the episode's length.
fn flown_at_ns(episode: &Path, e: &Episode) -> Result<u64, ExportError> {
    let modified = std::fs::metadata(episode)
        .and_then(|m| m.modified())
        .map_err(|err| ExportError::Episode {
            path: episode.display().to_string(),
            reason: err.to_string(),
        })?;
    let since = modified
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    let length_ns = (e.t_s.last().copied().unwrap_or(0.0).max(0.0) * 1e9) as u64;
    Ok(since.saturating_sub(length_ns))
}

/// The folder a bag is written to must not hold the episode it is made of.
fn check_separate(episode: &Path, dir: &Path) -> Result<(), ExportError> {
    let inside = |p: &Path| -> PathBuf { std::fs::canonicalize(p).unwrap_or(p.to_path_buf()) };
    if let Some(parent) = inside(episode).parent() {
        if parent == inside(dir) {
            return Err(ExportError::Episode {
                path: dir.display().to_string(),
                reason: "the bag folder holds the episode itself; give a folder of its own".into(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bad_episode_is_named_with_its_array_and_no_bag_is_left() {
        let dir = tempfile::tempdir().unwrap();
        let garbage = dir.path().join("episode.npz");
        std::fs::write(&garbage, b"not a zip").unwrap();
        let bag = dir.path().join("bag");
        let e = export_episode(&garbage, &bag, Some(0), &DriverSettings::default()).unwrap_err();
        assert!(e.to_string().contains("episode.npz"), "{e}");
        assert!(
            !bag.exists(),
            "nothing written for a file that cannot be read"
        );

        // A real .npz without the arrays an episode has: the missing array is named.
        let partial = dir.path().join("partial.npz");
        let mut npz = ndarray_npy::NpzWriter::new(File::create(&partial).unwrap());
        npz.add_array("t_s", &ndarray::arr1(&[0.0, 0.05])).unwrap();
        npz.finish().unwrap();
        let e = export_episode(&partial, &bag, Some(0), &DriverSettings::default()).unwrap_err();
        assert!(e.to_string().contains("robot_position_m"), "{e}");
        assert!(!bag.exists());
    }
}
