//! The built-in scenario families of the paper's evaluations, and larger ones.

use rand::Rng;

use super::placement::{
    random_points, random_points_in, random_region, random_walker, square_world,
};
use super::validate::MAX_OBSTACLES;
use super::{
    default_dt, default_radius, default_time_limit, default_tolerance, GoalMode, ObstacleSpec,
    PlantSpec, RobotSpec, Scenario, ScenarioError, SensingSpec,
};
use crate::config::PlannerSettings;
use crate::model::VehicleSpec;
use crate::rng;
use crate::world::{Vec3, WorldBox, DEFAULT_ROBOT_RADIUS_M};

/// The built-in scenario families.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Generator {
    /// 6 robots on a regular horizontal hexagon swap to the opposite vertex.
    SymmetricSwap,
    /// 6 robots on an irregular horizontal hexagon swap to the opposite vertex.
    AsymmetricSwap,
    /// 6 robots at random starts, in 3 pairs that swap positions.
    PairwiseSwap,
    /// 6 robots from random starts to random goals.
    RandomMoving,
    /// `robots` robots and `obstacles` moving obstacles in a `world_m` × `world_m` × 3 m world;
    /// goals re-drawn on reach.
    RandomGoals(RandomGoalsSize),
    /// `robots` robots on a horizontal circle, 1.5 m apart along it, fly to the antipodal point.
    Circle(FormationSize),
    /// Two crossing flows on a grid of streets: half the robots fly east along the east–west
    /// streets, half north along the north–south ones, queued 2 m apart, through every crossing.
    CityBlock(FormationSize),
}

/// The counts of a `random-goals` world, checked when made ([`RandomGoalsSize::new`]), so that
/// every size a [`Generator`] holds can be placed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RandomGoalsSize {
    robots: usize,
    obstacles: usize,
    world_m: u32,
}

impl RandomGoalsSize {
    /// The paper's: 10 robots and 10 walkers in the 10 m world.
    pub const PAPER: Self = Self {
        robots: 10,
        obstacles: 10,
        world_m: 10,
    };

    /// `robots` robots and `obstacles` walkers in a square world of side `world_m` (m); the
    /// error names the field (`robots`, `obstacles`, `world_m`) that does not fit.
    pub fn new(robots: usize, obstacles: usize, world_m: u32) -> Result<Self, crate::OptionError> {
        Generator::check_random_goals(robots, obstacles, world_m)?;
        Ok(Self {
            robots,
            obstacles,
            world_m,
        })
    }

    /// Robots.
    pub fn robots(&self) -> usize {
        self.robots
    }

    /// Moving obstacles.
    pub fn obstacles(&self) -> usize {
        self.obstacles
    }

    /// Side of the square world (m).
    pub fn world_m(&self) -> u32 {
        self.world_m
    }
}

/// The robot count of `circle` and `city-block`, checked when made ([`FormationSize::new`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FormationSize {
    robots: usize,
}

impl FormationSize {
    /// `robots` robots (2 to [`MAX_FORMATION_ROBOTS`]); the error names `robots`.
    pub fn new(robots: usize) -> Result<Self, crate::OptionError> {
        Generator::check_formation(robots)?;
        Ok(Self { robots })
    }

    /// Robots.
    pub fn robots(&self) -> usize {
        self.robots
    }
}

/// Most robots `random-goals` places in the default world's 8 × 8 × 1.4 m region (at ≥ 0.85 m
/// spacing); a larger world holds as many per square metre of its region, up to
/// [`MAX_RANDOM_ROBOTS_ANY_WORLD`].
pub const MAX_RANDOM_ROBOTS: usize = 50;
/// Most robots `random-goals` places in any world.
pub const MAX_RANDOM_ROBOTS_ANY_WORLD: usize = 400;
/// Most obstacles `random-goals` places in the default world (30 per 100 m² in a larger one).
pub const MAX_RANDOM_OBSTACLES: usize = 30;
/// Sides of the square `random-goals` worlds (m).
pub const RANDOM_WORLD_RANGE_M: std::ops::RangeInclusive<u32> = 6..=100;
/// Most robots of `circle` and `city-block`.
pub const MAX_FORMATION_ROBOTS: usize = 400;

impl Generator {
    /// Most robots and obstacles `random-goals` places in a world of side `world_m` (m).
    pub fn random_goals_capacity(world_m: u32) -> (usize, usize) {
        let region = random_region(&square_world(world_m as f64), DEFAULT_ROBOT_RADIUS_M);
        let area = (region.max_m[0] - region.min_m[0]) * (region.max_m[1] - region.min_m[1]);
        let robots = (MAX_RANDOM_ROBOTS as f64 * area / 64.0).floor() as usize;
        let obstacles = (MAX_RANDOM_OBSTACLES as f64 * (world_m as f64).powi(2) / 100.0) as usize;
        (
            robots.min(MAX_RANDOM_ROBOTS_ANY_WORLD),
            obstacles.min(MAX_OBSTACLES),
        )
    }

    /// Checks the counts of a `random-goals` world; on error names the field (`robots`,
    /// `obstacles`, `world_m`) and why.
    pub fn check_random_goals(
        robots: usize,
        obstacles: usize,
        world_m: u32,
    ) -> Result<(), crate::OptionError> {
        if !RANDOM_WORLD_RANGE_M.contains(&world_m) {
            return Err(crate::OptionError::new(
                "world_m",
                format!(
                    "random-goals worlds are {}..={} m wide, got {world_m}",
                    RANDOM_WORLD_RANGE_M.start(),
                    RANDOM_WORLD_RANGE_M.end()
                ),
            ));
        }
        let (max_robots, max_obstacles) = Self::random_goals_capacity(world_m);
        if robots == 0 || robots > max_robots {
            return Err(crate::OptionError::new(
                "robots",
                format!("random-goals places 1..={max_robots} robots in a {world_m} m world, got {robots}"),
            ));
        }
        if obstacles > max_obstacles {
            return Err(crate::OptionError::new(
                "obstacles",
                format!(
                    "random-goals places 0..={max_obstacles} obstacles in a {world_m} m world, got {obstacles}"
                ),
            ));
        }
        Ok(())
    }

    /// Checks the robot count of `circle` and `city-block`.
    pub fn check_formation(robots: usize) -> Result<(), crate::OptionError> {
        if !(2..=MAX_FORMATION_ROBOTS).contains(&robots) {
            return Err(crate::OptionError::new(
                "robots",
                format!(
                    "circle and city-block fly 2..={MAX_FORMATION_ROBOTS} robots, got {robots}"
                ),
            ));
        }
        Ok(())
    }

    /// Every built-in family (`random-goals` with its default 10 robots and 10 obstacles in the
    /// 10 m world, `circle` with 24 robots, `city-block` with 32).
    pub const ALL: [Generator; 7] = [
        Self::SymmetricSwap,
        Self::AsymmetricSwap,
        Self::PairwiseSwap,
        Self::RandomMoving,
        Self::RandomGoals(RandomGoalsSize::PAPER),
        Self::Circle(FormationSize { robots: 24 }),
        Self::CityBlock(FormationSize { robots: 32 }),
    ];

    /// Looks up a built-in name (see [`Generator::ALL`]).
    pub fn from_name(name: &str) -> Result<Self, ScenarioError> {
        Self::ALL
            .into_iter()
            .find(|g| g.name() == name)
            .ok_or_else(|| ScenarioError::UnknownName(name.to_string()))
    }

    /// One line on what the family is.
    pub fn about(&self) -> &'static str {
        match self {
            Self::SymmetricSwap => "6 robots on a regular hexagon (radius 2.75–4.25 m, any rotation, height 1.0–2.0 m) swap to the opposite vertex",
            Self::AsymmetricSwap => "as symmetric-swap on an irregular hexagon (vertex angle ±15°, radius ×0.8–1.2) — harder",
            Self::PairwiseSwap => "6 robots at random starts (≥ 1.2 m apart) in 3 pairs that swap positions",
            Self::RandomMoving => "6 robots from random starts to random goals",
            Self::RandomGoals(_) => "n robots (default 10) and m moving obstacles (default 10) in a square world (default 10 m wide); each goal is re-drawn when reached",
            Self::Circle(_) => "n robots (default 24) on a horizontal circle 1.5 m apart fly to the antipodal point",
            Self::CityBlock(_) => "two crossing flows on a street grid (8 m blocks): n robots (default 32), half eastbound, half northbound, queued 2 m apart",
        }
    }

    /// The built-in name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::SymmetricSwap => "symmetric-swap",
            Self::AsymmetricSwap => "asymmetric-swap",
            Self::PairwiseSwap => "pairwise-swap",
            Self::RandomMoving => "random-moving",
            Self::RandomGoals(_) => "random-goals",
            Self::Circle(_) => "circle",
            Self::CityBlock(_) => "city-block",
        }
    }

    /// `random-goals` with `robots` robots and `obstacles` walkers in a `world_m` (m) world,
    /// checked ([`RandomGoalsSize::new`]).
    pub fn random_goals(
        robots: usize,
        obstacles: usize,
        world_m: u32,
    ) -> Result<Self, crate::OptionError> {
        Ok(Self::RandomGoals(RandomGoalsSize::new(
            robots, obstacles, world_m,
        )?))
    }

    /// `circle` with `robots` robots, checked ([`FormationSize::new`]).
    pub fn circle(robots: usize) -> Result<Self, crate::OptionError> {
        Ok(Self::Circle(FormationSize::new(robots)?))
    }

    /// `city-block` with `robots` robots, checked ([`FormationSize::new`]).
    pub fn city_block(robots: usize) -> Result<Self, crate::OptionError> {
        Ok(Self::CityBlock(FormationSize::new(robots)?))
    }

    /// Instance `instance` of this family under `seed`: always the same scenario for the same
    /// pair. It cannot fail: every size a generator holds was checked when it was made.
    pub fn generate(&self, instance: u64, seed: u64) -> Scenario {
        let mut rng = rng::stream(seed, self.name(), instance);
        let base = Scenario {
            name: format!("{}#{instance}", self.name()),
            dt_s: default_dt(),
            time_limit_s: default_time_limit(),
            robot_radius_m: default_radius(),
            goal_tolerance_m: default_tolerance(),
            goal_mode: GoalMode::Fixed,
            goal_redraw_side_m: None,
            goal_dwell_s: 0.0,
            goal_height_m: None,
            obstacle_respawn_lookahead_s: 0.0,
            world: WorldBox::default(),
            robots: Vec::new(),
            obstacles: Vec::new(),
            plant: PlantSpec::default(),
            sensing: SensingSpec::default(),
            vehicle: VehicleSpec::default(),
            planner: PlannerSettings::default(),
        };
        let scenario = match *self {
            Self::SymmetricSwap => Scenario {
                robots: hexagon_swap(&mut rng, false),
                ..base
            },
            Self::AsymmetricSwap => Scenario {
                robots: hexagon_swap(&mut rng, true),
                ..base
            },
            Self::PairwiseSwap => {
                let starts = random_points(&mut rng, 6, &[]);
                let robots = (0..6)
                    .map(|i| RobotSpec {
                        start_m: starts[i],
                        goal_m: starts[i ^ 1],
                    })
                    .collect();
                Scenario { robots, ..base }
            }
            Self::RandomMoving => {
                let starts = random_points(&mut rng, 6, &[]);
                let goals = random_points(&mut rng, 6, &[]);
                let robots = starts
                    .into_iter()
                    .zip(goals)
                    .map(|(start_m, goal_m)| RobotSpec { start_m, goal_m })
                    .collect();
                Scenario { robots, ..base }
            }
            Self::RandomGoals(RandomGoalsSize {
                robots,
                obstacles,
                world_m,
            }) => {
                let world = square_world(world_m as f64);
                let obstacle_specs: Vec<ObstacleSpec> = (0..obstacles)
                    .map(|_| random_walker(&mut rng, &world))
                    .collect();
                let keep_out: Vec<(Vec3, Vec3)> = obstacle_specs
                    .iter()
                    .map(|o| (o.position_m, o.semi_axes_m))
                    .collect();
                let starts = random_points_in(&mut rng, &world, robots, &keep_out);
                let goals = random_points_in(&mut rng, &world, robots, &keep_out);
                let robots = starts
                    .into_iter()
                    .zip(goals)
                    .map(|(start_m, goal_m)| RobotSpec { start_m, goal_m })
                    .collect();
                Scenario {
                    goal_mode: GoalMode::RedrawOnReach,
                    time_limit_s: 60.0,
                    world,
                    robots,
                    obstacles: obstacle_specs,
                    ..base
                }
            }
            Self::Circle(FormationSize { robots: n })
            | Self::CityBlock(FormationSize { robots: n }) => {
                let (robots, world, longest_m) = if matches!(self, Self::Circle(_)) {
                    circle_swap(&mut rng, n)
                } else {
                    city_block(&mut rng, n)
                };
                Scenario {
                    // Time to fly the longest leg at 1.5 s/m, and 30 s to spare.
                    time_limit_s: 30.0 + 1.5 * longest_m,
                    world,
                    robots,
                    ..base
                }
            }
        };
        debug_assert!(scenario.validate(self.name()).is_ok());
        scenario
    }
}

/// Six robots on a horizontal hexagon; robot k's goal is vertex k + 3.
///
/// Radius R ~ U[2.75, 4.25] m (straight-line lengths 2R ∈ [5.5, 8.5] m, the paper's Table I range),
/// rotation ~ U[0, 60°), height ~ U[1.0, 2.0] m. Irregular: each vertex's angle moves by U[−15°, 15°]
/// and its radius is scaled by U[0.8, 1.2], capped at 4.4 m so the robot stays in the world.
fn hexagon_swap<R: Rng>(rng: &mut R, irregular: bool) -> Vec<RobotSpec> {
    let radius: f64 = rng.gen_range(2.75..4.25);
    let rotation: f64 = rng.gen_range(0.0..std::f64::consts::FRAC_PI_3);
    let height: f64 = rng.gen_range(1.0..2.0);
    let vertices: Vec<Vec3> = (0..6)
        .map(|k| {
            let (mut angle, mut r) = (rotation + k as f64 * std::f64::consts::FRAC_PI_3, radius);
            if irregular {
                angle += rng.gen_range(-15f64..15.0).to_radians();
                r = (r * rng.gen_range(0.8..1.2)).min(4.4);
            }
            [r * angle.cos(), r * angle.sin(), height]
        })
        .collect();
    (0..6)
        .map(|k| RobotSpec {
            start_m: vertices[k],
            goal_m: vertices[(k + 3) % 6],
        })
        .collect()
}

/// `robots` robots evenly spaced (1.5 m of arc, radius at least 3 m) on a horizontal circle at a
/// random rotation and height (1.2–1.8 m), each flying to the antipodal point; the world is the
/// circle's square plus 2 m on each side. Returns the robots, the world and the longest flight
/// (m).
fn circle_swap<R: Rng>(rng: &mut R, robots: usize) -> (Vec<RobotSpec>, WorldBox, f64) {
    let n = robots.max(2);
    let radius = (1.5 * n as f64 / std::f64::consts::TAU).max(3.0);
    let rotation: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
    let height: f64 = rng.gen_range(1.2..1.8);
    let at = |k: usize| {
        let angle = rotation + std::f64::consts::TAU * k as f64 / n as f64;
        [radius * angle.cos(), radius * angle.sin(), height]
    };
    let specs = (0..n)
        .map(|k| RobotSpec {
            start_m: at(k),
            // The antipodal point (for odd n, the vertex nearest to it).
            goal_m: at((k + n / 2) % n),
        })
        .collect();
    (specs, square_world(2.0 * radius + 4.0), 2.0 * radius)
}

/// Block length of `city-block` (m) and the spacing of its queues (m).
const CITY_BLOCK_M: f64 = 8.0;
const CITY_QUEUE_SPACING_M: f64 = 2.0;

/// The crossing flows of `city-block`: `s` = max(1, round(√(n/8))) streets each way, 8 m apart;
/// robots queue 2 m apart outside the grid on their street (eastbound from the west,
/// northbound from the south) at 1.5 ± 0.1 m height, and fly to the mirrored place beyond the
/// grid on the far side. Returns the robots, the world and the longest flight (m).
fn city_block<R: Rng>(rng: &mut R, robots: usize) -> (Vec<RobotSpec>, WorldBox, f64) {
    let n = robots.max(2);
    let streets = ((n as f64 / 8.0).sqrt().round() as usize).max(1);
    let per_street = n.div_ceil(2 * streets);
    let grid_half = 0.5 * (streets - 1) as f64 * CITY_BLOCK_M;
    // The queues start 3 m outside the grid, the first robot nearest to it.
    let side = 2.0 * (grid_half + 3.0 + CITY_QUEUE_SPACING_M * (per_street - 1) as f64 + 1.5);
    let street = |k: usize| -grid_half + k as f64 * CITY_BLOCK_M;
    let mut specs = Vec::with_capacity(n);
    'fill: for i in 0..per_street {
        for k in 0..streets {
            for east in [true, false] {
                if specs.len() == n {
                    break 'fill;
                }
                let out = grid_half + 3.0 + CITY_QUEUE_SPACING_M * i as f64;
                let z = 1.5 + rng.gen_range(-0.1..0.1);
                let lane = street(k);
                let (start_m, goal_m) = if east {
                    // The queue's first robot arrives first: its goal is the farthest.
                    (
                        [-out, lane, z],
                        [
                            grid_half + 3.0 + CITY_QUEUE_SPACING_M * (per_street - 1 - i) as f64,
                            lane,
                            z,
                        ],
                    )
                } else {
                    (
                        [lane, -out, z],
                        [
                            lane,
                            grid_half + 3.0 + CITY_QUEUE_SPACING_M * (per_street - 1 - i) as f64,
                            z,
                        ],
                    )
                };
                specs.push(RobotSpec { start_m, goal_m });
            }
        }
    }
    let longest = 2.0 * (grid_half + 3.0 + CITY_QUEUE_SPACING_M * (per_street - 1) as f64);
    (specs, square_world(side), longest)
}
