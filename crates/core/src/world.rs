//! The 3D world: its box, robot spheres, upright ellipsoid obstacles, and the paper's collision tests.
//!
//! Positions are in metres, velocities in m/s. The default world is 10 × 10 × 3 m
//! (x, y ∈ [−5, 5], z ∈ [0, 3]); robots are spheres of radius 0.4 m; obstacles (walking people)
//! are upright, non-rotating ellipsoids with default semi-axes (0.4, 0.4, 0.9) m.

use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// A 3-vector of f64 (m or m/s, as the field says).
pub type Vec3 = [f64; 3];

/// Default robot radius (m), as in the paper's §V-A.
pub const DEFAULT_ROBOT_RADIUS_M: f64 = 0.4;
/// Default obstacle semi-axes (m).
pub const DEFAULT_OBSTACLE_SEMI_AXES_M: Vec3 = [0.4, 0.4, 0.9];

/// Euclidean norm of `a − b` (m).
pub fn distance(a: &Vec3, b: &Vec3) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Deserialises a [`Vec3`] from exactly three numbers (a longer or shorter list is an error
/// naming the count, not silently cut or padded).
pub fn exact_vec3<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec3, D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    <[f64; 3]>::try_from(v.as_slice()).map_err(|_| {
        serde::de::Error::custom(format!("expected 3 numbers (x, y, z), got {}", v.len()))
    })
}

/// An axis-aligned box: the world's extent.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldBox {
    /// Lower corner (m).
    #[serde(deserialize_with = "exact_vec3")]
    pub min_m: Vec3,
    /// Upper corner (m).
    #[serde(deserialize_with = "exact_vec3")]
    pub max_m: Vec3,
}

impl Default for WorldBox {
    fn default() -> Self {
        Self {
            min_m: [-5.0, -5.0, 0.0],
            max_m: [5.0, 5.0, 3.0],
        }
    }
}

impl WorldBox {
    /// True when `p` lies inside the box (boundary included).
    pub fn contains(&self, p: &Vec3) -> bool {
        (0..3).all(|i| p[i] >= self.min_m[i] && p[i] <= self.max_m[i])
    }

    /// True when a sphere of radius `r` (m) centred at `p` lies inside the box.
    pub fn contains_sphere(&self, p: &Vec3, r: f64) -> bool {
        (0..3).all(|i| p[i] - r >= self.min_m[i] && p[i] + r <= self.max_m[i])
    }

    /// Checks that the box is finite and wider than a robot of radius `r` (m) on every axis; on
    /// error gives the field (`world.max_m[i]`) and why.
    pub fn check(&self, r: f64) -> Result<(), (String, String)> {
        for i in 0..3 {
            let (lo, hi) = (self.min_m[i], self.max_m[i]);
            if !(lo.is_finite() && hi.is_finite() && hi - lo > 2.0 * r && hi - lo <= 1e6) {
                return Err((
                    format!("world.max_m[{i}]"),
                    format!("world extent [{lo}, {hi}] must be finite, at most 10⁶ m and wider than a robot"),
                ));
            }
        }
        Ok(())
    }

    /// Extent along each axis (m).
    pub fn size(&self) -> Vec3 {
        [
            self.max_m[0] - self.min_m[0],
            self.max_m[1] - self.min_m[1],
            self.max_m[2] - self.min_m[2],
        ]
    }
}

/// Robot–robot collision test of the paper (§III-B): robots collide when ‖p_i − p_j‖ < 2r.
pub fn robots_collide(p_i: &Vec3, p_j: &Vec3, robot_radius_m: f64) -> bool {
    distance(p_i, p_j) < 2.0 * robot_radius_m
}

/// The Ω-norm ‖p − p_o‖_Ω with Ω = diag(1/(a+r)², 1/(b+r)², 1/(c+r)²): below 1 means the robot's
/// centre is inside the obstacle ellipsoid enlarged by the robot radius.
pub fn obstacle_omega_distance(
    p: &Vec3,
    p_o: &Vec3,
    semi_axes_m: &Vec3,
    robot_radius_m: f64,
) -> f64 {
    (0..3)
        .map(|i| ((p[i] - p_o[i]) / (semi_axes_m[i] + robot_radius_m)).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Robot–obstacle collision test of the paper (§III-B): ‖p_i − p_o‖_Ω < 1.
pub fn inside_obstacle(p: &Vec3, p_o: &Vec3, semi_axes_m: &Vec3, robot_radius_m: f64) -> bool {
    obstacle_omega_distance(p, p_o, semi_axes_m, robot_radius_m) < 1.0
}

/// How an obstacle moves.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ObstacleMotion {
    /// Does not move.
    Static,
    /// Constant nominal velocity; each step the applied velocity is the nominal one plus zero-mean
    /// Gaussian noise of standard deviation `noise_std_mps` (m/s) on x and y. When the obstacle
    /// leaves the world it respawns on the boundary with a new velocity (speed drawn in
    /// `[min_speed_mps, max_speed_mps]`, heading into the world).
    ConstantVelocity {
        /// Standard deviation of the per-step velocity noise on x and y (m/s).
        #[serde(default = "default_noise_std")]
        noise_std_mps: f64,
        /// Lower bound of the speed drawn on respawn (m/s).
        #[serde(default = "default_min_speed")]
        min_speed_mps: f64,
        /// Upper bound of the speed drawn on respawn (m/s).
        #[serde(default = "default_max_speed")]
        max_speed_mps: f64,
    },
}

fn default_noise_std() -> f64 {
    0.05
}
fn default_min_speed() -> f64 {
    0.5
}
fn default_max_speed() -> f64 {
    1.2
}

impl ObstacleMotion {
    /// The paper's moving obstacle: speed in [0.5, 1.2] m/s, velocity noise σ = 0.05 m/s.
    pub fn walking() -> Self {
        ObstacleMotion::ConstantVelocity {
            noise_std_mps: default_noise_std(),
            min_speed_mps: default_min_speed(),
            max_speed_mps: default_max_speed(),
        }
    }
}

/// How far a respawning obstacle keeps from the robots: its respawn point at least Ω = 1.5 from
/// every robot (the contact is Ω = 1, [`obstacle_omega_distance`]), and, with a look-ahead, also
/// its straight walk over the next `lookahead_s` seconds against each robot flying on at its
/// current velocity — so that a walker does not appear at the wall heading into a robot that has
/// no time to avoid it.
#[derive(Clone, Copy, Debug)]
pub struct RespawnClearance<'a> {
    /// Robot positions (m).
    pub robot_positions: &'a [Vec3],
    /// Robot velocities (m/s), as many as positions (ignored, and may be empty, without a
    /// look-ahead).
    pub robot_velocities: &'a [Vec3],
    /// Robot sphere radius (m).
    pub robot_radius_m: f64,
    /// How far ahead the walk is checked (s; 0: the respawn point only).
    pub lookahead_s: f64,
}

/// The Ω-distance a respawn keeps from every robot.
const RESPAWN_CLEARANCE_OMEGA: f64 = 1.5;
/// Time step of the look-ahead check (s).
const RESPAWN_CHECK_STEP_S: f64 = 0.1;

impl RespawnClearance<'_> {
    /// No robots to keep clear of.
    pub const NONE: RespawnClearance<'static> = RespawnClearance {
        robot_positions: &[],
        robot_velocities: &[],
        robot_radius_m: 0.0,
        lookahead_s: 0.0,
    };

    fn point_is_clear(&self, centre: &Vec3, semi_axes: &Vec3) -> bool {
        self.robot_positions.iter().all(|p| {
            obstacle_omega_distance(p, centre, semi_axes, self.robot_radius_m)
                > RESPAWN_CLEARANCE_OMEGA
        })
    }

    fn path_is_clear(&self, centre: &Vec3, velocity: &Vec3, semi_axes: &Vec3) -> bool {
        let checks = (self.lookahead_s / RESPAWN_CHECK_STEP_S).ceil() as usize;
        (1..=checks).all(|k| {
            let t = (k as f64 * RESPAWN_CHECK_STEP_S).min(self.lookahead_s);
            let walker = [
                centre[0] + t * velocity[0],
                centre[1] + t * velocity[1],
                centre[2] + t * velocity[2],
            ];
            self.robot_positions
                .iter()
                .zip(self.robot_velocities)
                .all(|(p, v)| {
                    let robot = [p[0] + t * v[0], p[1] + t * v[1], p[2] + t * v[2]];
                    obstacle_omega_distance(&robot, &walker, semi_axes, self.robot_radius_m)
                        > RESPAWN_CLEARANCE_OMEGA
                })
        })
    }
}

/// A horizontal velocity from `from` (on the world's boundary) towards a random point of the
/// inner half of the world, so that the obstacle crosses the arena; speed drawn in the range.
fn inward_velocity<R: Rng>(
    world: &WorldBox,
    from: &Vec3,
    [min_speed, max_speed]: [f64; 2],
    rng: &mut R,
) -> Vec3 {
    let centre = [
        0.5 * (world.min_m[0] + world.max_m[0]),
        0.5 * (world.min_m[1] + world.max_m[1]),
    ];
    let half = [0.25 * world.size()[0], 0.25 * world.size()[1]];
    let target = [
        centre[0] + rng.gen_range(-half[0]..=half[0]),
        centre[1] + rng.gen_range(-half[1]..=half[1]),
    ];
    let dir = [target[0] - from[0], target[1] - from[1]];
    let norm = (dir[0] * dir[0] + dir[1] * dir[1]).sqrt().max(1e-9);
    let speed = if max_speed > min_speed {
        rng.gen_range(min_speed..=max_speed)
    } else {
        min_speed
    };
    [speed * dir[0] / norm, speed * dir[1] / norm, 0.0]
}

/// The state of one obstacle at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleState {
    /// Centre (m).
    pub position: Vec3,
    /// Velocity applied over the last step (m/s); what an observer measures.
    pub velocity: Vec3,
    /// Nominal (noise-free) velocity (m/s).
    pub nominal_velocity: Vec3,
    /// Semi-axes (a, b, c) of the upright ellipsoid (m).
    pub semi_axes: Vec3,
    /// Motion model.
    pub motion: ObstacleMotion,
}

impl ObstacleState {
    /// A new obstacle whose current and nominal velocities are `velocity` (m/s).
    pub fn new(position: Vec3, velocity: Vec3, semi_axes: Vec3, motion: ObstacleMotion) -> Self {
        Self {
            position,
            velocity,
            nominal_velocity: velocity,
            semi_axes,
            motion,
        }
    }

    /// Advances the obstacle by `dt` (s). Returns true when it left the world and was respawned.
    ///
    /// A respawn keeps clear of the robots as `clearance` says (never on top of a robot, and
    /// optionally not walking into one over the next seconds).
    pub fn advance<R: Rng>(
        &mut self,
        dt: f64,
        world: &WorldBox,
        clearance: &RespawnClearance,
        rng: &mut R,
    ) -> bool {
        match self.motion {
            ObstacleMotion::Static => {
                self.velocity = [0.0; 3];
                false
            }
            ObstacleMotion::ConstantVelocity {
                noise_std_mps,
                min_speed_mps,
                max_speed_mps,
            } => {
                let noise = Normal::new(0.0, noise_std_mps.max(0.0)).expect("finite std");
                let v = [
                    self.nominal_velocity[0] + noise.sample(rng),
                    self.nominal_velocity[1] + noise.sample(rng),
                    self.nominal_velocity[2],
                ];
                for i in 0..3 {
                    self.position[i] += v[i] * dt;
                }
                self.velocity = v;
                let inside_xy = (0..2).all(|i| {
                    self.position[i] >= world.min_m[i] && self.position[i] <= world.max_m[i]
                });
                if inside_xy {
                    return false;
                }
                self.respawn(world, clearance, [min_speed_mps, max_speed_mps], rng);
                true
            }
        }
    }

    /// At an episode's start: a walker whose straight walk over the look-ahead meets a robot is
    /// moved to the boundary as if it had just left the world (so that a robot at rest is not
    /// walked into before it can move). Returns true when it was moved; never without a
    /// look-ahead or for a static obstacle.
    pub fn clear_start<R: Rng>(
        &mut self,
        world: &WorldBox,
        clearance: &RespawnClearance,
        rng: &mut R,
    ) -> bool {
        let ObstacleMotion::ConstantVelocity {
            min_speed_mps,
            max_speed_mps,
            ..
        } = self.motion
        else {
            return false;
        };
        if clearance.lookahead_s <= 0.0
            || clearance.path_is_clear(&self.position, &self.nominal_velocity, &self.semi_axes)
        {
            return false;
        }
        self.respawn(world, clearance, [min_speed_mps, max_speed_mps], rng);
        true
    }

    /// Places the obstacle on a random point of the world's vertical boundary with a new horizontal
    /// velocity pointing into the world, clear of the robots where a few tries allow.
    fn respawn<R: Rng>(
        &mut self,
        world: &WorldBox,
        clearance: &RespawnClearance,
        speed_range_mps: [f64; 2],
        rng: &mut R,
    ) {
        let z = self.position[2];
        let mut candidate = self.position;
        let mut velocity = None;
        // A few tries to keep clear of robots; the last candidate is used if all fail. Without a
        // look-ahead the velocity is drawn after the point, so those episodes are drawn exactly
        // as before the look-ahead existed.
        for _ in 0..32 {
            velocity = None;
            let side = rng.gen_range(0..4);
            let t: f64 = rng.gen_range(0.0..1.0);
            let x = world.min_m[0] + t * (world.max_m[0] - world.min_m[0]);
            let y = world.min_m[1] + t * (world.max_m[1] - world.min_m[1]);
            candidate = match side {
                0 => [world.min_m[0], y, z],
                1 => [world.max_m[0], y, z],
                2 => [x, world.min_m[1], z],
                _ => [x, world.max_m[1], z],
            };
            if !clearance.point_is_clear(&candidate, &self.semi_axes) {
                continue;
            }
            if clearance.lookahead_s <= 0.0 {
                break;
            }
            let v = inward_velocity(world, &candidate, speed_range_mps, rng);
            velocity = Some(v);
            if clearance.path_is_clear(&candidate, &v, &self.semi_axes) {
                break;
            }
        }
        let velocity =
            velocity.unwrap_or_else(|| inward_velocity(world, &candidate, speed_range_mps, rng));
        self.position = candidate;
        self.nominal_velocity = velocity;
        self.velocity = velocity;
    }

    /// Constant-velocity prediction of the centre `k·dt` seconds ahead (m).
    pub fn predict(&self, k: usize, dt: f64) -> Vec3 {
        let t = k as f64 * dt;
        [
            self.position[0] + t * self.velocity[0],
            self.position[1] + t * self.velocity[1],
            self.position[2] + t * self.velocity[2],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn robot_collision_threshold_is_two_radii() {
        let r = 0.4;
        assert!(robots_collide(&[0.0; 3], &[0.79, 0.0, 0.0], r));
        assert!(!robots_collide(&[0.0; 3], &[0.8, 0.0, 0.0], r));
        assert!(robots_collide(&[1.0, 1.0, 1.0], &[1.3, 1.3, 1.3], r)); // 0.52 m apart
        assert!(!robots_collide(&[1.0, 1.0, 1.0], &[1.5, 1.5, 1.5], r)); // 0.87 m apart
    }

    #[test]
    fn obstacle_test_uses_enlarged_semi_axes() {
        let axes = DEFAULT_OBSTACLE_SEMI_AXES_M;
        let r = 0.4;
        let o = [0.0, 0.0, 0.9];
        // Along x the enlarged semi-axis is 0.8 m, along z 1.3 m.
        assert!(inside_obstacle(&[0.79, 0.0, 0.9], &o, &axes, r));
        assert!(!inside_obstacle(&[0.81, 0.0, 0.9], &o, &axes, r));
        assert!(inside_obstacle(&[0.0, 0.0, 0.9 + 1.29], &o, &axes, r));
        assert!(!inside_obstacle(&[0.0, 0.0, 0.9 + 1.31], &o, &axes, r));
        // Diagonal: (0.6/0.8)² + (0.6/0.8)² = 1.125 > 1 → outside.
        assert!(!inside_obstacle(&[0.6, 0.6, 0.9], &o, &axes, r));
        let d = obstacle_omega_distance(&[0.4, 0.0, 0.9 + 0.65], &o, &axes, r);
        assert!((d - (0.25f64 + 0.25).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn world_box_membership() {
        let w = WorldBox::default();
        assert!(w.contains(&[5.0, -5.0, 0.0]));
        assert!(!w.contains(&[5.01, 0.0, 1.0]));
        assert!(w.contains_sphere(&[4.6, 0.0, 0.4], 0.4));
        assert!(!w.contains_sphere(&[4.7, 0.0, 1.0], 0.4));
    }

    #[test]
    fn obstacle_respawns_inside_with_speed_in_range() {
        let w = WorldBox::default();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut o = ObstacleState::new(
            [4.95, 0.0, 0.9],
            [1.0, 0.0, 0.0],
            DEFAULT_OBSTACLE_SEMI_AXES_M,
            ObstacleMotion::walking(),
        );
        let respawned = o.advance(0.1, &w, &RespawnClearance::NONE, &mut rng);
        assert!(respawned);
        assert!(w.contains(&o.position));
        let speed = (o.nominal_velocity[0].powi(2) + o.nominal_velocity[1].powi(2)).sqrt();
        assert!((0.5..=1.2).contains(&speed), "speed {speed}");
        // Heading into the world: one step later it is still inside.
        o.advance(0.05, &w, &RespawnClearance::NONE, &mut rng);
        assert!(w.contains(&o.position));
    }

    /// Respawns beside a robot hovering by the wall: with a look-ahead no walker is sent on a
    /// walk that meets it within the look-ahead; with only the point checked some are.
    #[test]
    fn respawn_look_ahead_keeps_walks_clear_of_robots() {
        let w = WorldBox::default();
        let robots = [[4.0, 0.0, 0.9], [0.0, 4.2, 0.9], [-3.5, -3.5, 0.9]];
        let still = [[0.0; 3]; 3];
        let meets_a_robot = |o: &ObstacleState, lookahead_s: f64| {
            (0..=(lookahead_s / 0.05) as usize).any(|k| {
                let t = k as f64 * 0.05;
                let c = [
                    o.position[0] + t * o.nominal_velocity[0],
                    o.position[1] + t * o.nominal_velocity[1],
                    o.position[2],
                ];
                robots
                    .iter()
                    .any(|p| obstacle_omega_distance(p, &c, &o.semi_axes, 0.4) <= 1.4)
            })
        };
        let walks_into_robots = |lookahead_s: f64| {
            let clearance = RespawnClearance {
                robot_positions: &robots,
                robot_velocities: &still,
                robot_radius_m: 0.4,
                lookahead_s,
            };
            let mut rng = ChaCha8Rng::seed_from_u64(11);
            (0..300)
                .filter(|_| {
                    let mut o = ObstacleState::new(
                        [4.99, 0.0, 0.9],
                        [1.0, 0.0, 0.0],
                        DEFAULT_OBSTACLE_SEMI_AXES_M,
                        ObstacleMotion::walking(),
                    );
                    assert!(o.advance(0.05, &w, &clearance, &mut rng));
                    assert!(w.contains(&o.position));
                    meets_a_robot(&o, 3.0)
                })
                .count()
        };
        assert_eq!(walks_into_robots(3.0), 0);
        assert!(walks_into_robots(0.0) > 10, "{}", walks_into_robots(0.0));
    }

    /// A walker that starts heading into a robot at rest is moved to the wall with a look-ahead
    /// (its new walk clear), and left alone without one, or when its walk misses the robot.
    #[test]
    fn a_walker_starting_on_a_walk_into_a_robot_is_moved_with_a_look_ahead() {
        let w = WorldBox::default();
        let robots = [[0.0, 0.0, 0.9]];
        let still = [[0.0; 3]];
        let clearance = |lookahead_s| RespawnClearance {
            robot_positions: &robots,
            robot_velocities: &still,
            robot_radius_m: 0.4,
            lookahead_s,
        };
        let walker = |velocity| {
            ObstacleState::new(
                [-1.5, 0.0, 0.9],
                velocity,
                DEFAULT_OBSTACLE_SEMI_AXES_M,
                ObstacleMotion::walking(),
            )
        };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut heading_in = walker([1.0, 0.0, 0.0]);
        assert!(!heading_in.clear_start(&w, &clearance(0.0), &mut rng));
        assert_eq!(heading_in.position, [-1.5, 0.0, 0.9]);
        assert!(heading_in.clear_start(&w, &clearance(3.0), &mut rng));
        let on_the_wall = (0..2).any(|i| {
            (heading_in.position[i] - w.min_m[i]).abs() < 1e-9
                || (heading_in.position[i] - w.max_m[i]).abs() < 1e-9
        });
        assert!(on_the_wall, "{:?}", heading_in.position);
        assert!(clearance(3.0).path_is_clear(
            &heading_in.position,
            &heading_in.nominal_velocity,
            &heading_in.semi_axes
        ));
        let mut walking_away = walker([-1.0, 0.0, 0.0]);
        assert!(!walking_away.clear_start(&w, &clearance(3.0), &mut rng));
        let mut standing = walker([1.0, 0.0, 0.0]);
        standing.motion = ObstacleMotion::Static;
        assert!(!standing.clear_start(&w, &clearance(3.0), &mut rng));
    }

    #[test]
    fn noisy_obstacle_keeps_its_mean_velocity() {
        let w = WorldBox {
            min_m: [-100.0, -100.0, 0.0],
            max_m: [100.0, 100.0, 3.0],
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut o = ObstacleState::new(
            [0.0, 0.0, 0.9],
            [1.0, 0.0, 0.0],
            [0.4, 0.4, 0.9],
            ObstacleMotion::walking(),
        );
        for _ in 0..400 {
            o.advance(0.05, &w, &RespawnClearance::NONE, &mut rng);
        }
        // 20 s at 1 m/s: x ≈ 20 m; noise σ = 0.05 m/s per step gives a spread of ≈ 0.05 m.
        assert!((o.position[0] - 20.0).abs() < 0.3, "x = {}", o.position[0]);
        assert!(o.position[1].abs() < 0.3, "y = {}", o.position[1]);
    }
}
