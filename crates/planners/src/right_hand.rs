//! The decentralized robots' right-hand rule: a robot whose straight flight to its goal would
//! meet a neighbour's predicted position aims, for this step, at its goal turned a fixed angle to
//! its right about itself.
//!
//! Why: robots converging on one point (the swaps' centre) each see the others predicted to
//! converge too, and with no shared convention each brakes and swerves on its own side. The
//! centralized planner breaks that symmetry with its planning order (each robot gives way to the
//! one planned before it, the same way round for all), which is worth about 7 % of the symmetric
//! swap's duration (`docs/notes/reproduction-log.md`). Turning right when blocked gives the decentralized
//! robots the same convention without a message: they flow round the point like a roundabout.
//!
//! The rule is stateless, evaluated every step like the static-obstacle guide
//! (`crate::guide`): as soon as the straight flight is clear the real goal returns. The turned
//! goal keeps its horizontal distance, so the detour shrinks to nothing as the robot nears it.
//! Walkers keep no convention, so the turn is not taken where the turned flight would meet an
//! obstacle predicted at constant velocity (without that test, 96 `random-goals` episodes among
//! walkers had a robot–walker contact in 7 instances, against 2 without the rule).

use swarmcast_core::observation::ObstacleObservation;
use swarmcast_core::world::{distance, obstacle_omega_distance, Vec3};

use crate::prediction::constant_velocity;

/// Clearance (m) beyond the two robots' radii within which a predicted neighbour blocks the
/// straight flight.
pub const BLOCKING_CLEARANCE_M: f64 = 0.1;
/// The robot's own straight flight is drawn at its speed, but at least this fast (m/s), so that
/// a robot starting from hover looks ahead too.
const LOOK_AHEAD_SPEED_MPS: f64 = 1.0;
/// Within this horizontal distance (m) of its goal a robot aims at the goal itself.
const NEAR_GOAL_M: f64 = 0.5;
/// The turn is not taken where the turned flight comes within this Ω-distance (1: contact) of
/// an obstacle predicted at constant velocity: walkers keep no convention, and a turn towards
/// one trades a robot conflict for a walker's.
const TURN_CLEAR_OMEGA: f64 = 1.5;

/// The goal a robot at `position_m` with velocity `velocity_mps` should aim at this step, given
/// its `goal_m`, each neighbour's predicted positions at stages 1, 2, … of `dt_s` seconds
/// (`predictions`), the obstacles observed `ahead` stages before stage 0 (predicted at constant
/// velocity), its radius and the turn `turn_rad` (0: the goal itself).
#[allow(clippy::too_many_arguments)]
pub fn right_hand_goal<'a>(
    position_m: Vec3,
    velocity_mps: Vec3,
    goal_m: Vec3,
    predictions: impl IntoIterator<Item = &'a [Vec3]>,
    obstacles: &[ObstacleObservation],
    ahead: usize,
    dt_s: f64,
    robot_radius_m: f64,
    turn_rad: f64,
) -> Vec3 {
    let to_goal = [
        goal_m[0] - position_m[0],
        goal_m[1] - position_m[1],
        goal_m[2] - position_m[2],
    ];
    let horizontal = (to_goal[0] * to_goal[0] + to_goal[1] * to_goal[1]).sqrt();
    if turn_rad <= 0.0 || horizontal < NEAR_GOAL_M {
        return goal_m;
    }
    let length = distance(&goal_m, &position_m);
    let along = to_goal.map(|c| c / length);
    let speed = distance(&velocity_mps, &[0.0; 3]).max(LOOK_AHEAD_SPEED_MPS);
    let blocking = 2.0 * robot_radius_m + BLOCKING_CLEARANCE_M;
    let mut stages = 0;
    let blocked = predictions.into_iter().any(|prediction| {
        stages = stages.max(prediction.len());
        prediction.iter().enumerate().any(|(k, q)| {
            let p = flight(&position_m, &along, speed * (k + 1) as f64 * dt_s, length);
            distance(&p, q) < blocking
        })
    });
    if !blocked {
        return goal_m;
    }
    // Turned clockwise seen from above (to the right of the direction of flight).
    let (sin, cos) = turn_rad.sin_cos();
    let turned = [
        position_m[0] + cos * to_goal[0] + sin * to_goal[1],
        position_m[1] - sin * to_goal[0] + cos * to_goal[1],
        goal_m[2],
    ];
    let turned_along = {
        let d = [0, 1, 2].map(|i| turned[i] - position_m[i]);
        d.map(|c| c / length)
    };
    let meets_an_obstacle = obstacles.iter().any(|o| {
        (1..=stages).any(|k| {
            let centre = constant_velocity(&o.position, &o.velocity, ahead + k, dt_s);
            let p = flight(&position_m, &turned_along, speed * k as f64 * dt_s, length);
            obstacle_omega_distance(&p, &centre, &o.semi_axes, robot_radius_m) < TURN_CLEAR_OMEGA
        })
    });
    if meets_an_obstacle {
        goal_m
    } else {
        turned
    }
}

/// The point `s` metres along the straight flight from `start` in direction `along` (unit),
/// stopping at `length`.
fn flight(start: &Vec3, along: &Vec3, s: f64, length: f64) -> Vec3 {
    let s = s.min(length);
    [0, 1, 2].map(|i| start[i] + s * along[i])
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.05;
    const R: f64 = 0.4;

    /// A neighbour flying at constant velocity from `start`, 20 stages.
    fn constant_flight(start: Vec3, velocity: Vec3) -> Vec<Vec3> {
        (1..=20)
            .map(|k| {
                let t = k as f64 * DT;
                [0, 1, 2].map(|i| start[i] + t * velocity[i])
            })
            .collect()
    }

    fn goal_with(neighbours: &[Vec<Vec3>], turn_rad: f64) -> Vec3 {
        right_hand_goal(
            [-3.0, 0.0, 1.5],
            [1.0, 0.0, 0.0],
            [3.0, 0.0, 1.5],
            neighbours.iter().map(|n| n.as_slice()),
            &[],
            0,
            DT,
            R,
            turn_rad,
        )
    }

    #[test]
    fn a_head_on_neighbour_turns_the_goal_to_the_right_by_the_angle() {
        let head_on = constant_flight([-1.0, 0.0, 1.5], [-1.0, 0.0, 0.0]);
        let g = goal_with(&[head_on], 0.3);
        // Heading +x, the right is −y; the horizontal distance (6 m) and the height are kept.
        assert!(g[1] < 0.0, "{g:?}");
        let (dx, dy) = (g[0] + 3.0, g[1]);
        assert!(((dx * dx + dy * dy).sqrt() - 6.0).abs() < 1e-12);
        assert!((dy.atan2(dx) + 0.3).abs() < 1e-12);
        assert_eq!(g[2], 1.5);
        // The neighbour's own view, heading −x: its right is +y, so the two pass each other.
        let g = right_hand_goal(
            [-1.0, 0.0, 1.5],
            [-1.0, 0.0, 0.0],
            [-7.0, 0.0, 1.5],
            [constant_flight([-3.0, 0.0, 1.5], [1.0, 0.0, 0.0]).as_slice()],
            &[],
            0,
            DT,
            R,
            0.3,
        );
        assert!(g[1] > 0.0, "{g:?}");
    }

    #[test]
    fn a_clear_flight_keeps_the_goal() {
        let goal = [3.0, 0.0, 1.5];
        // Beside the line, above it, or behind the robot: never within 2r + 0.1 m of the flight.
        let beside = constant_flight([-1.0, 1.0, 1.5], [-1.0, 0.0, 0.0]);
        let above = constant_flight([-1.0, 0.0, 2.5], [-1.0, 0.0, 0.0]);
        let behind = constant_flight([-4.5, 0.0, 1.5], [-1.0, 0.0, 0.0]);
        assert_eq!(goal_with(&[beside, above, behind], 0.3), goal);
        // Blocked, but the rule is off.
        assert_eq!(
            goal_with(&[constant_flight([-1.0, 0.0, 1.5], [0.0; 3])], 0.0),
            goal
        );
    }

    #[test]
    fn a_walker_on_the_turned_flight_keeps_the_goal() {
        let head_on = constant_flight([-1.0, 0.0, 1.5], [-1.0, 0.0, 0.0]);
        let turned = goal_with(std::slice::from_ref(&head_on), 0.3);
        assert_ne!(turned, [3.0, 0.0, 1.5]);
        // A person standing 1 m along the turned line (0.3 rad right of +x, from [-3, 0]).
        let walker = |y: f64| ObstacleObservation {
            position: [-3.0 + 0.3f64.cos(), y, 0.9],
            velocity: [0.0; 3],
            semi_axes: [0.3, 0.3, 0.9],
        };
        let with = |o: ObstacleObservation| {
            right_hand_goal(
                [-3.0, 0.0, 1.5],
                [1.0, 0.0, 0.0],
                [3.0, 0.0, 1.5],
                [head_on.as_slice()],
                &[o],
                0,
                DT,
                R,
                0.3,
            )
        };
        assert_eq!(with(walker(-0.3f64.sin())), [3.0, 0.0, 1.5]);
        // The same person far to the left leaves the turn alone.
        assert_eq!(with(walker(3.0)), turned);
    }

    #[test]
    fn near_its_goal_a_robot_aims_at_the_goal_itself() {
        let hovering_at_goal = constant_flight([0.2, 0.0, 1.5], [0.0; 3]);
        let goal = [0.0, 0.0, 1.5];
        let g = right_hand_goal(
            [-0.4, 0.0, 1.5],
            [0.5, 0.0, 0.0],
            goal,
            [hovering_at_goal.as_slice()],
            &[],
            0,
            DT,
            R,
            0.3,
        );
        assert_eq!(g, goal);
    }
}
