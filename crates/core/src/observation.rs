//! What one robot observes: its own state and goal, and the other robots and obstacles keyed by
//! **id**, time-stamped. This is the input of the one-robot API (`swarmcast_planners::robot`).
//!
//! # Frames and units
//! Everything is in one world frame, as a motion-capture system gives it: x, y horizontal, z up,
//! positions in metres, velocities in m/s, times in seconds. The Bebop model holds yaw at 0, so
//! the robot's body x axis is the world's x axis.
//!
//! # Ids
//! Other robots and obstacles may appear, disappear and come in any order between steps: the
//! receiving side keeps each body's history by its [`BodyId`] (see
//! [`ObservationMemory`](crate::predict::ObservationMemory)), never by its position in the list.

use serde::{Deserialize, Serialize};

use crate::model::State;
use crate::world::Vec3;

/// Stable identifier of a tracked body (a robot or an obstacle). Robot and obstacle ids are
/// separate name spaces.
pub type BodyId = u64;

/// Position and velocity of one agent as an observer measures them.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct AgentObservation {
    /// Position (m).
    pub position: Vec3,
    /// Velocity (m/s).
    pub velocity: Vec3,
}

/// What an observer measures of one obstacle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObstacleObservation {
    /// Centre (m).
    pub position: Vec3,
    /// Velocity (m/s).
    pub velocity: Vec3,
    /// Semi-axes of the upright ellipsoid (m).
    pub semi_axes: Vec3,
}

/// Another robot, as observed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct TrackedRobot {
    /// Its id.
    pub id: BodyId,
    /// Position (m).
    pub position_m: Vec3,
    /// Velocity (m/s).
    pub velocity_mps: Vec3,
    /// When this track was measured (s), if not at the observation's time: a track up to
    /// [`MAX_TRACK_AGE_S`] old is carried to the observation's time at its velocity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_time_s: Option<f64>,
    /// Its radius (m), where it differs from the observer's own (a team of different drones):
    /// the planners keep the two radii (and the safety margin) between the centres. `None`: the
    /// observer's own radius.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius_m: Option<f64>,
}

/// The largest radius a tracked robot may have (m).
pub const MAX_TRACKED_RADIUS_M: f64 = 10.0;

impl TrackedRobot {
    /// A robot `id` at `position_m` moving at `velocity_mps`, measured at the observation's time,
    /// of the observer's own radius.
    pub fn new(id: BodyId, position_m: Vec3, velocity_mps: Vec3) -> Self {
        Self {
            id,
            position_m,
            velocity_mps,
            sample_time_s: None,
            radius_m: None,
        }
    }

    /// Measured at `time_s` (s) instead of the observation's time.
    pub fn measured_at(mut self, time_s: f64) -> Self {
        self.sample_time_s = Some(time_s);
        self
    }

    /// Of radius `radius_m` (m) instead of the observer's own.
    pub fn with_radius(mut self, radius_m: f64) -> Self {
        self.radius_m = Some(radius_m);
        self
    }
}

/// The oldest track an observation takes (s before the observation's time).
pub const MAX_TRACK_AGE_S: f64 = 1.0;

/// An obstacle (an upright ellipsoid, e.g. a walking person), as observed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct TrackedObstacle {
    /// Its id.
    pub id: BodyId,
    /// Centre (m).
    pub position_m: Vec3,
    /// Velocity (m/s).
    pub velocity_mps: Vec3,
    /// Semi-axes (a, b, c) (m).
    pub semi_axes_m: Vec3,
    /// When this track was measured (s), if not at the observation's time (see
    /// [`TrackedRobot::sample_time_s`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_time_s: Option<f64>,
}

impl TrackedObstacle {
    /// An obstacle `id` centred at `position_m`, moving at `velocity_mps`, of semi-axes `semi_axes_m`.
    pub fn new(id: BodyId, position_m: Vec3, velocity_mps: Vec3, semi_axes_m: Vec3) -> Self {
        Self {
            id,
            position_m,
            velocity_mps,
            semi_axes_m,
            sample_time_s: None,
        }
    }

    /// Measured at `time_s` (s) instead of the observation's time.
    pub fn measured_at(mut self, time_s: f64) -> Self {
        self.sample_time_s = Some(time_s);
        self
    }
}

/// The observing robot's own state. Roll and pitch are the Bebop's attitude (rad); vehicles
/// without attitude states (the point mass) leave them at 0.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[non_exhaustive]
pub struct EgoState {
    /// Position (m).
    pub position_m: Vec3,
    /// Velocity (m/s).
    pub velocity_mps: Vec3,
    /// Roll (rad), positive right wing down (accelerates towards −y).
    pub roll_rad: f64,
    /// Pitch (rad), positive nose down (accelerates towards +x).
    pub pitch_rad: f64,
}

impl EgoState {
    /// Level flight at `position_m` with `velocity_mps`.
    pub fn new(position_m: Vec3, velocity_mps: Vec3) -> Self {
        Self {
            position_m,
            velocity_mps,
            roll_rad: 0.0,
            pitch_rad: 0.0,
        }
    }

    /// With roll and pitch (rad).
    pub fn with_attitude(mut self, roll_rad: f64, pitch_rad: f64) -> Self {
        self.roll_rad = roll_rad;
        self.pitch_rad = pitch_rad;
        self
    }

    /// From a model state `[p, v, roll, pitch]`.
    pub fn from_state(x: &State) -> Self {
        Self {
            position_m: [x[0], x[1], x[2]],
            velocity_mps: [x[3], x[4], x[5]],
            roll_rad: x[6],
            pitch_rad: x[7],
        }
    }

    /// The model state `[p, v, roll, pitch]`.
    pub fn to_state(&self) -> State {
        let (p, v) = (self.position_m, self.velocity_mps);
        State::from([
            p[0],
            p[1],
            p[2],
            v[0],
            v[1],
            v[2],
            self.roll_rad,
            self.pitch_rad,
        ])
    }
}

/// Everything one robot observes at one instant: no other robot's plan, by construction.
#[derive(Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct RobotObservation {
    /// Time of the observation (s); must increase from step to step. The planners expect one
    /// observation per control period Δt; a longer gap holds the last sample of every body.
    pub time_s: f64,
    /// The robot's own state.
    pub own: EgoState,
    /// The robot's current goal (m).
    pub goal_m: Vec3,
    /// The other robots it sees (not itself), any order, ids unique.
    pub robots: Vec<TrackedRobot>,
    /// The obstacles it sees, any order, ids unique.
    pub obstacles: Vec<TrackedObstacle>,
}

// By hand so that `clone_from` reuses the track lists' memory: the controller copies every
// observation into its own buffer, and a warm step must not allocate.
impl Clone for RobotObservation {
    fn clone(&self) -> Self {
        Self {
            time_s: self.time_s,
            own: self.own,
            goal_m: self.goal_m,
            robots: self.robots.clone(),
            obstacles: self.obstacles.clone(),
        }
    }

    fn clone_from(&mut self, source: &Self) {
        self.time_s = source.time_s;
        self.own = source.own;
        self.goal_m = source.goal_m;
        self.robots.clone_from(&source.robots);
        self.obstacles.clone_from(&source.obstacles);
    }
}

impl RobotObservation {
    /// An observation at `time_s` of a robot in state `own` heading for `goal_m`, with nobody
    /// else in sight.
    pub fn new(time_s: f64, own: EgoState, goal_m: Vec3) -> Self {
        Self {
            time_s,
            own,
            goal_m,
            robots: Vec::new(),
            obstacles: Vec::new(),
        }
    }

    /// Adds other robots.
    pub fn with_robots(mut self, robots: impl IntoIterator<Item = TrackedRobot>) -> Self {
        self.robots.extend(robots);
        self
    }

    /// Adds obstacles.
    pub fn with_obstacles(mut self, obstacles: impl IntoIterator<Item = TrackedObstacle>) -> Self {
        self.obstacles.extend(obstacles);
        self
    }

    /// Checks the observation of robot `own_id`: finite numbers, positive semi-axes, unique ids,
    /// and no other robot with the observer's own id.
    pub fn validate(&self, own_id: BodyId) -> Result<(), ObservationError> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let non_finite = |field: String| Err(ObservationError::NonFinite { field });
        if !self.time_s.is_finite() {
            return non_finite("time_s".into());
        }
        let o = &self.own;
        if !finite(&o.position_m) || !finite(&o.velocity_mps) || !finite(&[o.roll_rad, o.pitch_rad])
        {
            return non_finite("own".into());
        }
        if !finite(&self.goal_m) {
            return non_finite("goal_m".into());
        }
        for r in &self.robots {
            if r.id == own_id {
                return Err(ObservationError::OwnId(own_id));
            }
            if !finite(&r.position_m) || !finite(&r.velocity_mps) {
                return non_finite(format!("robots[id {}]", r.id));
            }
            check_age(self.time_s, r.sample_time_s, || {
                format!("robots[id {}]", r.id)
            })?;
            if let Some(radius_m) = r.radius_m {
                if !(radius_m.is_finite() && radius_m > 0.0 && radius_m <= MAX_TRACKED_RADIUS_M) {
                    let field = format!("robots[id {}].radius_m", r.id);
                    return Err(ObservationError::Radius { field, radius_m });
                }
            }
        }
        duplicates(self.robots.iter().map(|r| r.id), "robot")?;
        for ob in &self.obstacles {
            if !finite(&ob.position_m) || !finite(&ob.velocity_mps) {
                return non_finite(format!("obstacles[id {}]", ob.id));
            }
            if !ob.semi_axes_m.iter().all(|a| a.is_finite() && *a > 0.0) {
                return Err(ObservationError::SemiAxes(ob.id));
            }
            check_age(self.time_s, ob.sample_time_s, || {
                format!("obstacles[id {}]", ob.id)
            })?;
        }
        duplicates(self.obstacles.iter().map(|o| o.id), "obstacle")
    }

    /// The radius of the tracked robot `id` (m): its own, if the observation gives one.
    pub fn robot_radius_m(&self, id: BodyId) -> Option<f64> {
        self.robots.iter().find(|r| r.id == id)?.radius_m
    }

    /// Carries every track measured before the observation's time to that time at its velocity
    /// (constant velocity over at most [`MAX_TRACK_AGE_S`]), so that the planners see one
    /// instant; call after [`RobotObservation::validate`].
    pub fn bring_tracks_to_time(&mut self) {
        let now = self.time_s;
        let advance = |p: &mut Vec3, v: &Vec3, t: &mut Option<f64>| {
            if let Some(sampled) = t.take() {
                let dt = now - sampled;
                for i in 0..3 {
                    p[i] += v[i] * dt;
                }
            }
        };
        for r in &mut self.robots {
            advance(&mut r.position_m, &r.velocity_mps, &mut r.sample_time_s);
        }
        for o in &mut self.obstacles {
            advance(&mut o.position_m, &o.velocity_mps, &mut o.sample_time_s);
        }
    }

    /// Sorts robots and obstacles by id: the planners' canonical order, which makes their result
    /// independent of the order the observation came in.
    pub fn sort_by_id(&mut self) {
        self.robots.sort_unstable_by_key(|r| r.id);
        self.obstacles.sort_unstable_by_key(|o| o.id);
    }
}

/// A track's sample time must be finite, not after the observation and at most
/// [`MAX_TRACK_AGE_S`] before it.
fn check_age(
    now_s: f64,
    sample_time_s: Option<f64>,
    field: impl Fn() -> String,
) -> Result<(), ObservationError> {
    let Some(t) = sample_time_s else {
        return Ok(());
    };
    // A nanosecond of slack for times that went through other clocks' arithmetic.
    if t.is_finite() && t <= now_s + 1e-9 && now_s - t <= MAX_TRACK_AGE_S {
        return Ok(());
    }
    Err(ObservationError::TrackTime {
        field: field(),
        sample_time_s: t,
        now_s,
    })
}

/// The first id that occurs twice. Sorted lists (the planners sort before checking) are checked
/// in place; others are sorted in a copy.
fn duplicates(
    ids: impl Iterator<Item = BodyId> + Clone,
    kind: &'static str,
) -> Result<(), ObservationError> {
    let found = |a: BodyId, b: BodyId| (a == b).then_some(a);
    let mut pairs = ids.clone().zip(ids.clone().skip(1));
    let repeated = if pairs.all(|(a, b)| a < b) {
        None
    } else {
        let mut sorted: Vec<BodyId> = ids.collect();
        sorted.sort_unstable();
        sorted.windows(2).find_map(|w| found(w[0], w[1]))
    };
    match repeated {
        Some(id) => Err(ObservationError::DuplicateId { kind, id }),
        None => Ok(()),
    }
}

/// Why an observation cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ObservationError {
    /// A number is NaN or infinite.
    #[error("observation field `{field}`: not a finite number")]
    NonFinite {
        /// The field (`own`, `goal_m`, `robots[id 3]`, …).
        field: String,
    },
    /// Two bodies of one kind share an id.
    #[error("observation: two {kind}s with id {id}")]
    DuplicateId {
        /// `robot` or `obstacle`.
        kind: &'static str,
        /// The id.
        id: BodyId,
    },
    /// Another robot carries the observer's own id.
    #[error("observation: another robot has this robot's own id {0}")]
    OwnId(BodyId),
    /// An obstacle's semi-axes are not positive.
    #[error("observation: obstacle {0} needs positive semi-axes")]
    SemiAxes(BodyId),
    /// A track's sample time is not finite, after the observation's, or too old.
    #[error(
        "observation field `{field}`: sample time {sample_time_s} s must lie within {MAX_TRACK_AGE_S} s before the observation's {now_s} s"
    )]
    TrackTime {
        /// The track (`robots[id 3]`, `obstacles[id 1]`).
        field: String,
        /// Its sample time (s).
        sample_time_s: f64,
        /// The observation's time (s).
        now_s: f64,
    },
    /// A track's radius is not a positive number up to [`MAX_TRACKED_RADIUS_M`].
    #[error(
        "observation field `{field}`: must be in (0, {MAX_TRACKED_RADIUS_M}] m, got {radius_m}"
    )]
    Radius {
        /// The track's radius field (`robots[id 3].radius_m`).
        field: String,
        /// The radius given (m).
        radius_m: f64,
    },
    /// The time did not increase.
    #[error("observation time {now_s} s is not after the previous one ({previous_s} s)")]
    TimeNotIncreasing {
        /// The previous observation's time (s).
        previous_s: f64,
        /// This one's (s).
        now_s: f64,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn older_tracks_are_carried_to_the_observation_time_and_stale_ones_refused() {
        let base = RobotObservation::new(2.0, EgoState::new([0.0; 3], [0.0; 3]), [1.0, 0.0, 1.0]);
        let mut o = base
            .clone()
            .with_robots([TrackedRobot::new(3, [1.0, 0.0, 1.0], [1.0, 0.0, 0.0]).measured_at(1.8)])
            .with_obstacles([
                TrackedObstacle::new(4, [0.0; 3], [0.0, -0.5, 0.0], [0.4; 3]).measured_at(1.5),
            ]);
        assert!(o.validate(0).is_ok());
        o.bring_tracks_to_time();
        assert!((o.robots[0].position_m[0] - 1.2).abs() < 1e-12);
        assert!((o.obstacles[0].position_m[1] + 0.25).abs() < 1e-12);
        assert_eq!(o.robots[0].sample_time_s, None);
        for t in [2.5, 0.5, f64::NAN] {
            let stale = base
                .clone()
                .with_robots([TrackedRobot::new(3, [1.0; 3], [0.0; 3]).measured_at(t)]);
            assert!(
                matches!(stale.validate(0), Err(ObservationError::TrackTime { .. })),
                "{t}"
            );
        }
    }

    #[test]
    fn validation_names_what_is_wrong() {
        let base = RobotObservation::new(0.0, EgoState::new([0.0; 3], [0.0; 3]), [1.0, 0.0, 1.0]);
        assert!(base.validate(0).is_ok());
        let dup = base.clone().with_robots([
            TrackedRobot::new(2, [1.0; 3], [0.0; 3]),
            TrackedRobot::new(2, [2.0; 3], [0.0; 3]),
        ]);
        assert_eq!(
            dup.validate(0),
            Err(ObservationError::DuplicateId {
                kind: "robot",
                id: 2
            })
        );
        let own = base
            .clone()
            .with_robots([TrackedRobot::new(7, [1.0; 3], [0.0; 3])]);
        assert_eq!(own.validate(7), Err(ObservationError::OwnId(7)));
        let nan = base.clone().with_obstacles([TrackedObstacle::new(
            1,
            [f64::NAN; 3],
            [0.0; 3],
            [0.4; 3],
        )]);
        assert!(nan
            .validate(0)
            .unwrap_err()
            .to_string()
            .contains("obstacles[id 1]"));
        let flat =
            base.with_obstacles([TrackedObstacle::new(1, [0.0; 3], [0.0; 3], [0.4, 0.0, 0.9])]);
        assert_eq!(flat.validate(0), Err(ObservationError::SemiAxes(1)));
    }

    #[test]
    fn ego_state_round_trips_the_model_state() {
        let x = State::from([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.07, -0.08]);
        assert_eq!(EgoState::from_state(&x).to_state(), x);
    }
}
