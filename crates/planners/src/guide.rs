//! A coarse global guide around static obstacles: the NMPC's one-second horizon cannot see
//! around a pillar, and a robot that flies straight at one — exactly on the line through its
//! centre, where the cost has no sideways gradient — stalls in front of it and climbs over it
//! slowly (13.7 s for a 6 m flight that takes 4.1 s in free space, `docs/notes/reliability-log.md`).
//!
//! The rule is stateless, evaluated every step: when the straight segment from the robot to its
//! goal passes through a near-static obstacle enlarged by the robot radius, the NMPC aims instead
//! at a point beside and past the cluster of static obstacles that touch it (a wall of pillars is
//! passed as one), on the side with the shorter way round; on a tie, away from the cluster's side
//! of the line, and to the robot's right when it is exactly on it (two robots meeting head-on
//! then pass on different sides, as with BVC's right-hand rule). As soon as the segment is clear
//! the real goal returns. Moving obstacles (walkers) are left to the NMPC's
//! predictions, as in the paper.

use swarmcast_core::config::GuideSettings;
use swarmcast_core::model::State;
use swarmcast_core::observation::ObstacleObservation;
use swarmcast_core::world::Vec3;

/// Obstacles slower than this (m/s) are treated as static by the guide.
pub const STATIC_BELOW_MPS: f64 = 0.2;
/// The segment counts as blocked where its Ω-distance to the enlarged obstacle is below this.
const BLOCKED_OMEGA: f64 = 1.1;
/// Clearance (m) added to the obstacle's enlarged horizontal semi-axis for the detour point.
const DETOUR_MARGIN_M: f64 = 0.4;
/// Detours whose lengths differ by less than this (m) count as equally short.
const TIE_M: f64 = 0.2;
/// Most obstacles passed as one cluster.
const MAX_CLUSTER: usize = 64;

/// One obstacle as the guide sees it.
#[derive(Clone, Copy, Debug)]
pub struct GuideObstacle {
    /// Centre (m).
    pub position_m: Vec3,
    /// Velocity (m/s).
    pub velocity_mps: Vec3,
    /// Semi-axes (m).
    pub semi_axes_m: Vec3,
}

/// The goal a robot of radius `robot_radius_m` (m) should aim at from `state` (position first)
/// among `obstacles`: [`guided_goal`] when `guide.static_obstacles` is on, else `goal_m`.
pub fn goal_for(
    guide: &GuideSettings,
    robot_radius_m: f64,
    state: &State,
    goal_m: Vec3,
    obstacles: &[ObstacleObservation],
) -> Vec3 {
    if !guide.static_obstacles || obstacles.is_empty() {
        return goal_m;
    }
    guided_goal(
        [state[0], state[1], state[2]],
        goal_m,
        robot_radius_m,
        obstacles.iter().map(|o| GuideObstacle {
            position_m: o.position,
            velocity_mps: o.velocity,
            semi_axes_m: o.semi_axes,
        }),
    )
}

/// The point the NMPC should aim at: `goal_m`, or a detour point around the first near-static
/// obstacle that blocks the straight segment from `position_m` (robot radius `robot_radius_m`).
pub fn guided_goal(
    position_m: Vec3,
    goal_m: Vec3,
    robot_radius_m: f64,
    obstacles: impl IntoIterator<Item = GuideObstacle>,
) -> Vec3 {
    let travel = [goal_m[0] - position_m[0], goal_m[1] - position_m[1]];
    let length = (travel[0] * travel[0] + travel[1] * travel[1]).sqrt();
    if length < 1e-6 {
        return goal_m;
    }
    let along = [travel[0] / length, travel[1] / length];
    let statics: Vec<GuideObstacle> = obstacles
        .into_iter()
        .filter(|o| {
            let v = o.velocity_mps;
            (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() < STATIC_BELOW_MPS
        })
        .collect();
    // The first blocking obstacle along the way: (distance along the segment, obstacle).
    let mut first: Option<(f64, GuideObstacle)> = None;
    for &o in &statics {
        if let Some(s) = blocking_distance(&position_m, &goal_m, robot_radius_m, &o) {
            if first.is_none_or(|(best, _)| s < best) {
                first = Some((s, o));
            }
        }
    }
    let Some((_, o)) = first else {
        return goal_m;
    };
    // The cluster: the first blocking obstacle and every static one touching it, transitively
    // (a wall of pillars is passed as one), in the robot's frame (along, left).
    let left = [-along[1], along[0]];
    let half_width = |o: &GuideObstacle| {
        o.semi_axes_m[0].max(o.semi_axes_m[1]) + robot_radius_m + DETOUR_MARGIN_M
    };
    let mut cluster = vec![o];
    let mut k = 0;
    while k < cluster.len() && cluster.len() < MAX_CLUSTER {
        let c = cluster[k];
        for other in statics.iter() {
            let d = horizontal_distance(&c.position_m, &other.position_m);
            let touching = d < half_width(&c) + half_width(other) - DETOUR_MARGIN_M;
            let known = cluster
                .iter()
                .any(|x| horizontal_distance(&x.position_m, &other.position_m) < 1e-9);
            if touching && !known {
                cluster.push(*other);
            }
        }
        k += 1;
    }
    let frame = |q: &Vec3| {
        let d = [q[0] - position_m[0], q[1] - position_m[1]];
        (
            d[0] * along[0] + d[1] * along[1],
            d[0] * left[0] + d[1] * left[1],
        )
    };
    let (mut left_extent, mut right_extent, mut far, mut mean_lateral) =
        (f64::MIN, f64::MIN, f64::MIN, 0.0);
    for c in &cluster {
        let (a, l) = frame(&c.position_m);
        let w = half_width(c);
        left_extent = left_extent.max(l + w);
        right_extent = right_extent.max(w - l);
        far = far.max(a + w);
        mean_lateral += l / cluster.len() as f64;
    }
    // The shorter way round; on a tie, away from the cluster's side of the line, and to the
    // right when the robot is exactly on it.
    let go_left = if left_extent < right_extent - TIE_M {
        true
    } else if right_extent < left_extent - TIE_M {
        false
    } else {
        mean_lateral < -0.01
    };
    let lateral = if go_left { left_extent } else { -right_extent };
    [
        position_m[0] + far * along[0] + lateral * left[0],
        position_m[1] + far * along[1] + lateral * left[1],
        goal_m[2],
    ]
}

fn horizontal_distance(a: &Vec3, b: &Vec3) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Where along the segment a → b (m from a, horizontally) it comes within Ω < 1.1 of obstacle
/// `o` enlarged by `r`, if it does; sampled every 5 cm.
fn blocking_distance(a: &Vec3, b: &Vec3, r: f64, o: &GuideObstacle) -> Option<f64> {
    let horizontal = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    let samples = ((horizontal / 0.05).ceil() as usize).clamp(1, 2000);
    (0..=samples).find_map(|k| {
        let t = k as f64 / samples as f64;
        let p = [
            a[0] + t * (b[0] - a[0]),
            a[1] + t * (b[1] - a[1]),
            a[2] + t * (b[2] - a[2]),
        ];
        let omega =
            swarmcast_core::world::obstacle_omega_distance(&p, &o.position_m, &o.semi_axes_m, r);
        (omega < BLOCKED_OMEGA).then_some(t * horizontal)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pillar(x: f64, y: f64) -> GuideObstacle {
        GuideObstacle {
            position_m: [x, y, 0.9],
            velocity_mps: [0.0; 3],
            semi_axes_m: [0.4, 0.4, 0.9],
        }
    }

    #[test]
    fn a_clear_line_keeps_the_goal() {
        let goal = [3.0, 0.0, 1.2];
        assert_eq!(
            guided_goal([-3.0, 0.0, 1.2], goal, 0.4, [pillar(0.0, 3.0)]),
            goal
        );
        // A walker in the way is the NMPC's business.
        let walker = GuideObstacle {
            velocity_mps: [1.0, 0.0, 0.0],
            ..pillar(0.0, 0.0)
        };
        assert_eq!(guided_goal([-3.0, 0.0, 1.2], goal, 0.4, [walker]), goal);
    }

    #[test]
    fn a_wall_of_pillars_is_passed_as_one_on_its_shorter_side() {
        let goal = [3.0, 0.0, 1.2];
        let wall = [
            pillar(0.0, -0.8),
            pillar(0.0, 0.0),
            pillar(0.0, 0.8),
            pillar(0.0, 1.6),
        ];
        // Longer to the left (+y): round its right end, beyond y = −0.8 − 1.2.
        let w = guided_goal([-3.0, 0.0, 1.2], goal, 0.4, wall);
        assert!(w[1] < -1.9 && w[0] > 0.0, "{w:?}");
        // On its way there the side does not change …
        let w = guided_goal([-1.5, -0.6, 1.2], goal, 0.4, wall);
        assert!(w[1] < -1.5, "{w:?}");
        // … but from near the wall's other end that end is the shorter way.
        let w = guided_goal([-1.5, 1.2, 1.2], goal, 0.4, wall);
        assert!(w[1] > 1.9, "{w:?}");
    }

    #[test]
    fn a_pillar_in_the_way_is_passed_on_the_robots_side_or_its_right() {
        let goal = [3.0, 0.0, 1.2];
        // Exactly on the line, heading +x: its right is −y.
        let w = guided_goal([-3.0, 0.0, 1.2], goal, 0.4, [pillar(0.0, 0.0)]);
        assert!(w[1] < -1.0 && w[0] > 0.0 && w[2] == 1.2, "{w:?}");
        // Heading −x, the right is +y: head-on robots pass on different sides.
        let w = guided_goal([3.0, 0.0, 1.2], [-3.0, 0.0, 1.2], 0.4, [pillar(0.0, 0.0)]);
        assert!(w[1] > 1.0, "{w:?}");
        // Already a little to the left: stays left.
        let w = guided_goal([-3.0, 0.2, 1.2], goal, 0.4, [pillar(0.0, 0.0)]);
        assert!(w[1] > 1.0, "{w:?}");
        // The first of two pillars.
        let w = guided_goal(
            [-3.0, 0.0, 1.2],
            [5.0, 0.0, 1.2],
            0.4,
            [pillar(3.0, 0.0), pillar(0.0, 0.0)],
        );
        assert!(w[0] < 2.0, "{w:?}");
    }
}
