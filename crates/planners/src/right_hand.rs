//! The decentralized robots' right-hand rule: a robot whose straight flight to its goal would
//! meet a neighbour's predicted position aims, for this step, at its goal turned a fixed angle to
//! its right about itself.
//!
//! Why: robots converging on one point (the swaps' centre) each see the others predicted to
//! converge too, and with no shared convention each brakes and swerves on its own side. The
//! centralized planner breaks that symmetry with its planning order (each robot gives way to the
//! one planned before it, the same way round for all), which is worth about 7 % of the symmetric
//! swap's duration (`docs/reproduction.md`). Turning right when blocked gives the decentralized
//! robots the same convention without a message: they flow round the point like a roundabout.
//!
//! The rule is stateless, evaluated every step like the static-obstacle guide
//! (`crate::guide`): as soon as the straight flight is clear the real goal returns. The turned
//! goal keeps its horizontal distance, so the detour shrinks to nothing as the robot nears it.

use swarmcast_core::world::Vec3;

/// Clearance (m) beyond the two robots' radii within which a predicted neighbour blocks the
/// straight flight.
pub const BLOCKING_CLEARANCE_M: f64 = 0.1;
/// The robot's own straight flight is drawn at its speed, but at least this fast (m/s), so that
/// a robot starting from hover looks ahead too.
const LOOK_AHEAD_SPEED_MPS: f64 = 1.0;
/// Within this horizontal distance (m) of its goal a robot aims at the goal itself.
const NEAR_GOAL_M: f64 = 0.5;

/// The goal a robot at `position_m` with velocity `velocity_mps` should aim at this step, given
/// its `goal_m`, each neighbour's predicted positions at stages 1, 2, … of `dt_s` seconds
/// (`predictions`), its radius and the turn `turn_rad` (0: the goal itself).
pub fn right_hand_goal<'a>(
    position_m: Vec3,
    velocity_mps: Vec3,
    goal_m: Vec3,
    predictions: impl IntoIterator<Item = &'a [Vec3]>,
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
    let length = norm(&to_goal);
    let along = to_goal.map(|c| c / length);
    let speed = norm(&velocity_mps).max(LOOK_AHEAD_SPEED_MPS);
    let blocking = 2.0 * robot_radius_m + BLOCKING_CLEARANCE_M;
    let blocked = predictions.into_iter().any(|stages| {
        stages.iter().enumerate().any(|(k, q)| {
            let s = (speed * (k + 1) as f64 * dt_s).min(length);
            let p = [0, 1, 2].map(|i| position_m[i] + s * along[i] - q[i]);
            norm(&p) < blocking
        })
    });
    if !blocked {
        return goal_m;
    }
    // Turned clockwise seen from above (to the right of the direction of flight).
    let (sin, cos) = turn_rad.sin_cos();
    [
        position_m[0] + cos * to_goal[0] + sin * to_goal[1],
        position_m[1] - sin * to_goal[0] + cos * to_goal[1],
        goal_m[2],
    ]
}

fn norm(v: &Vec3) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.05;
    const R: f64 = 0.4;

    /// A neighbour flying at constant velocity from `start`, 20 stages.
    fn flight(start: Vec3, velocity: Vec3) -> Vec<Vec3> {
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
            DT,
            R,
            turn_rad,
        )
    }

    #[test]
    fn a_head_on_neighbour_turns_the_goal_to_the_right_by_the_angle() {
        let head_on = flight([-1.0, 0.0, 1.5], [-1.0, 0.0, 0.0]);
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
            [flight([-3.0, 0.0, 1.5], [1.0, 0.0, 0.0]).as_slice()],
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
        let beside = flight([-1.0, 1.0, 1.5], [-1.0, 0.0, 0.0]);
        let above = flight([-1.0, 0.0, 2.5], [-1.0, 0.0, 0.0]);
        let behind = flight([-4.5, 0.0, 1.5], [-1.0, 0.0, 0.0]);
        assert_eq!(goal_with(&[beside, above, behind], 0.3), goal);
        // Blocked, but the rule is off.
        assert_eq!(goal_with(&[flight([-1.0, 0.0, 1.5], [0.0; 3])], 0.0), goal);
    }

    #[test]
    fn near_its_goal_a_robot_aims_at_the_goal_itself() {
        let hovering_at_goal = flight([0.2, 0.0, 1.5], [0.0; 3]);
        let goal = [0.0, 0.0, 1.5];
        let g = right_hand_goal(
            [-0.4, 0.0, 1.5],
            [0.5, 0.0, 0.0],
            goal,
            [hovering_at_goal.as_slice()],
            DT,
            R,
            0.3,
        );
        assert_eq!(g, goal);
    }
}
