//! Random placement of starts, goals and walkers: the regions they are drawn in and the draws.

use rand::Rng;

use super::{ObstacleSpec, Scenario};
use crate::rng;
use crate::world::{distance, obstacle_omega_distance};
use crate::world::{
    ObstacleMotion, Vec3, WorldBox, DEFAULT_OBSTACLE_SEMI_AXES_M, DEFAULT_ROBOT_RADIUS_M,
};

/// Margins between the world's walls and the region where random starts and goals are drawn
/// (x, y, z; m): in the default world x, y ∈ [−4, 4] m, z ∈ [0.8, 2.2] m.
pub(super) const RANDOM_MARGIN_M: Vec3 = [1.0, 1.0, 0.8];
/// Minimum distance between random starts (and between random goals) (m): 2r plus a margin.
pub(super) const RANDOM_MIN_SEPARATION_M: f64 = 1.2;
/// Candidates drawn before `random_points` gives up.
pub(super) const RANDOM_MAX_TRIES: usize = 200_000;

/// The region of `world` where random starts and goals are drawn for robots of radius `r` (m):
/// the world less margins of 1.0, 1.0 and 0.8 m on x, y and z (exactly those in the default world
/// and any larger one), scaled down with a smaller world but never under r + 0.05 m nor over half
/// the world (minus 1 cm).
pub fn random_region(world: &WorldBox, r: f64) -> WorldBox {
    let default = WorldBox::default().size();
    let mut region = *world;
    for i in 0..3 {
        let extent = world.max_m[i] - world.min_m[i];
        let scaled = RANDOM_MARGIN_M[i] * (extent / default[i]).min(1.0);
        let margin = scaled.max(r + 0.05).min(0.5 * extent - 0.01).max(0.0);
        region.min_m[i] = world.min_m[i] + margin;
        region.max_m[i] = world.max_m[i] - margin;
    }
    region
}

/// The square world of side `side_m` (m), 3 m high, centred on the origin.
pub fn square_world(side_m: f64) -> WorldBox {
    WorldBox {
        min_m: [-0.5 * side_m, -0.5 * side_m, 0.0],
        max_m: [0.5 * side_m, 0.5 * side_m, 3.0],
    }
}

/// The part of `region` within the horizontal square of side `side_m` (m) centred on `centre`
/// (the whole height of the region). Never empty for a centre inside the region.
pub fn local_region(region: &WorldBox, centre: &Vec3, side_m: f64) -> WorldBox {
    let mut local = *region;
    for i in 0..2 {
        local.min_m[i] = region.min_m[i].max(centre[i] - 0.5 * side_m);
        local.max_m[i] = region.max_m[i].min(centre[i] + 0.5 * side_m);
        if local.min_m[i] > local.max_m[i] {
            // A centre outside the region: the nearest edge.
            let edge = centre[i].clamp(region.min_m[i], region.max_m[i]);
            (local.min_m[i], local.max_m[i]) = (edge, edge);
        }
    }
    local
}

/// How long (s) a start must stay clear of every walker's constant-velocity path in
/// [`Scenario::with_local_goals`]: the time a robot at rest needs to get out of the way.
const START_CLEAR_OF_WALKERS_S: f64 = 2.0;

impl Scenario {
    /// For worlds larger than the paper's: draws every robot's goal again within the horizontal
    /// square of side `side_m` (m) around its start (within the random region, ≥ 1.2 m from the
    /// other goals and clear of the obstacles; a goal that finds no place keeps the old one), and
    /// sets `goal_redraw_side_m` so later goals are drawn alike — goals as far apart in a large
    /// world as in the default one. A start that a walker would walk into within its first 2 s
    /// (Ω-distance < 1.2 from the walker's constant-velocity path) moves to a clear place
    /// nearby first: a robot at rest cannot get away in time. Seeded by `seed`.
    pub fn with_local_goals(mut self, side_m: f64, seed: u64) -> Self {
        let mut rng = rng::stream(seed, "local-goals", self.robots.len() as u64);
        let r = self.robot_radius_m;
        let region = random_region(&self.world, r);
        let keep_out: Vec<(Vec3, Vec3)> = self
            .obstacles
            .iter()
            .map(|o| (o.position_m, o.semi_axes_m))
            .collect();
        let in_a_walkers_way = |p: &Vec3, obstacles: &[ObstacleSpec]| {
            obstacles.iter().any(|o| {
                (0..=20).any(|k| {
                    let t = START_CLEAR_OF_WALKERS_S * k as f64 / 20.0;
                    let at = [
                        o.position_m[0] + t * o.velocity_mps[0],
                        o.position_m[1] + t * o.velocity_mps[1],
                        o.position_m[2] + t * o.velocity_mps[2],
                    ];
                    obstacle_omega_distance(p, &at, &o.semi_axes_m, r) < 1.2
                })
            })
        };
        let n = self.robots.len();
        // A random point of the square around `centre`, clear of the obstacles, ≥ 1.2 m from
        // the points `others` gives (except robot i's own) and accepted by `fits`.
        let mut near = |centre: Vec3,
                        i: usize,
                        others: &dyn Fn(usize) -> Vec3,
                        fits: &dyn Fn(&Vec3) -> bool| {
            let local = local_region(&region, &centre, side_m);
            for _ in 0..1000 {
                let p = try_random_points(&mut rng, 1, &keep_out, &local, r, 1.2)?[0];
                let clear =
                    (0..n).all(|j| j == i || distance(&others(j), &p) >= RANDOM_MIN_SEPARATION_M);
                if clear && fits(&p) {
                    return Some(p);
                }
            }
            None
        };
        for i in 0..n {
            let start = self.robots[i].start_m;
            if in_a_walkers_way(&start, &self.obstacles) {
                let starts: Vec<Vec3> = self.robots.iter().map(|s| s.start_m).collect();
                if let Some(p) = near(start, i, &|j| starts[j], &|p| {
                    !in_a_walkers_way(p, &self.obstacles)
                }) {
                    self.robots[i].start_m = p;
                }
            }
            let start = self.robots[i].start_m;
            let goals: Vec<Vec3> = self.robots.iter().map(|s| s.goal_m).collect();
            if let Some(p) = near(start, i, &|j| goals[j], &|p| distance(p, &start) > 1.0) {
                self.robots[i].goal_m = p;
            }
        }
        self.goal_redraw_side_m = Some(side_m);
        self
    }
}

/// `n` random points in `region`, pairwise ≥ `separation` m apart (relaxed by 0.05 m every 5,000
/// failed draws, never below 2r + 0.05 m) and outside every `(centre, semi_axes)` obstacle
/// enlarged by the robot radius `r` (Ω-distance ≥ 1.2). `None` when they do not fit in
/// 200,000 draws.
pub fn try_random_points<R: Rng>(
    rng: &mut R,
    n: usize,
    obstacles: &[(Vec3, Vec3)],
    region: &WorldBox,
    r: f64,
    separation: f64,
) -> Option<Vec<Vec3>> {
    let mut points: Vec<Vec3> = Vec::with_capacity(n);
    let floor = 2.0 * r + 0.05;
    let mut separation = separation.max(floor);
    let mut tries = 0usize;
    // Enough candidates for large teams; each costs one distance check per placed point.
    let max_tries = RANDOM_MAX_TRIES.max(4000 * n);
    let draw = |rng: &mut R, i: usize| {
        let (lo, hi) = (region.min_m[i], region.max_m[i]);
        if hi > lo {
            rng.gen_range(lo..hi)
        } else {
            lo
        }
    };
    while points.len() < n {
        if tries >= max_tries {
            return None;
        }
        let p = [draw(rng, 0), draw(rng, 1), draw(rng, 2)];
        let clear_of_points = points.iter().all(|q| distance(&p, q) >= separation);
        let clear_of_obstacles = obstacles
            .iter()
            .all(|(c, axes)| obstacle_omega_distance(&p, c, axes, r) >= 1.2);
        if clear_of_points && clear_of_obstacles {
            points.push(p);
        }
        tries += 1;
        // Crowded teams (e.g. 20 robots): relax the margin, never below 2r + 0.05 m.
        if tries.is_multiple_of(5000) {
            separation = (separation - 0.05).max(floor);
        }
    }
    Some(points)
}

/// `n` random points of the default world's random region for robots of the default radius
/// (x, y ∈ [−4, 4] m, z ∈ [0.8, 2.2] m, ≥ 1.2 m apart, clear of the obstacles): the built-in
/// generators' placement. Panics only if they cannot fit, which the generators' checked counts
/// rule out.
pub fn random_points<R: Rng>(rng: &mut R, n: usize, obstacles: &[(Vec3, Vec3)]) -> Vec<Vec3> {
    random_points_in(rng, &WorldBox::default(), n, obstacles)
}

/// `n` random points of `world`'s random region (see [`random_points`]), for the checked counts
/// of `random-goals`.
pub(super) fn random_points_in<R: Rng>(
    rng: &mut R,
    world: &WorldBox,
    n: usize,
    obstacles: &[(Vec3, Vec3)],
) -> Vec<Vec3> {
    let region = random_region(world, DEFAULT_ROBOT_RADIUS_M);
    try_random_points(
        rng,
        n,
        obstacles,
        &region,
        DEFAULT_ROBOT_RADIUS_M,
        RANDOM_MIN_SEPARATION_M,
    )
    .unwrap_or_else(|| panic!("{n} random points do not fit in the checked region"))
}

/// A walking obstacle at a random place, heading in a random horizontal direction.
pub(super) fn random_walker<R: Rng>(rng: &mut R, world: &WorldBox) -> ObstacleSpec {
    let speed: f64 = rng.gen_range(0.5..=1.2);
    let heading: f64 = rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI);
    let margin = 0.5;
    ObstacleSpec {
        position_m: [
            rng.gen_range(world.min_m[0] + margin..world.max_m[0] - margin),
            rng.gen_range(world.min_m[1] + margin..world.max_m[1] - margin),
            DEFAULT_OBSTACLE_SEMI_AXES_M[2],
        ],
        velocity_mps: [speed * heading.cos(), speed * heading.sin(), 0.0],
        semi_axes_m: DEFAULT_OBSTACLE_SEMI_AXES_M,
        motion: ObstacleMotion::walking(),
    }
}
