//! The simulation loop, generic over planners, with the information boundary in the types.
//!
//! # Step order
//! Every step of [`Simulation::step`] runs, in this order:
//! 1. **observe** — a [`TeamView`] of the true state at time t is built: every robot's state and
//!    goal, every obstacle's position, velocity and size, and the plans the robots published at the
//!    previous step;
//! 2. **plan** — the [`TeamPlanner`] fills one [`RobotCommand`] per robot;
//! 3. **apply controls** — each command is clamped to the input box; a non-finite command is
//!    replaced by zero input (level attitude, zero climb: the robot brakes through drag) and counted
//!    as a solver failure;
//! 4. **integrate** — robots advance by one model step Δt under the controls that reach them now
//!    (with a [`PlantSpec`](crate::scenario::PlantSpec) latency, those of an earlier step) and take
//!    its velocity disturbance, if any; obstacles advance by Δt (with their velocity noise and
//!    respawn);
//! 5. **check collisions** — robot–robot (‖p_i − p_j‖ < 2r) and robot–obstacle (‖p − p_o‖_Ω < 1)
//!    at time t + Δt;
//! 6. **record** — the new frame and this step's commands go into the [`EpisodeLog`]; goals reached
//!    are noted (and re-drawn in [`GoalMode::RedrawOnReach`]).
//!
//! # Information boundary
//! A [`TeamPlanner`] sees the whole [`TeamView`], including other robots' plans: only planners that
//! are allowed to communicate (the centralized sequential planner) implement it directly. A
//! decentralized robot is fed one
//! [`RobotObservation`](crate::observation::RobotObservation) per step — the other robots' and
//! obstacles' positions and velocities by id, its own state and goal — which has no field for
//! another robot's plan (the one-robot API and its team adapter live in `swarmcast-planners`).
//! A communicating planner reads the plans from its [`TeamView`]:
//! ```
//! use swarmcast_core::sim::{RobotCommand, TeamPlanner, TeamView};
//! struct Broadcast;
//! impl TeamPlanner for Broadcast {
//!     fn name(&self) -> String { "broadcast".into() }
//!     fn communicates(&self) -> bool { true }
//!     fn plan_team(&mut self, view: &TeamView<'_>, out: &mut [RobotCommand]) {
//!         for (i, command) in out.iter_mut().enumerate() {
//!             command.plan = view.published.get(i).map(|c| c.plan.clone()).unwrap_or_default();
//!         }
//!     }
//! }
//! ```

use std::collections::VecDeque;

use rand::Rng;
use rand_distr::{Distribution, Normal};

use crate::estimation::Tracker;
use crate::model::{Control, State, Vehicle, VehicleModel};
use crate::rng::{self, ChaCha8Rng};
use crate::scenario::{local_region, random_region, try_random_points, GoalMode, Scenario};
use crate::world::{
    distance, obstacle_omega_distance, ObstacleMotion, ObstacleState, RespawnClearance, Vec3,
    WorldBox,
};

pub use crate::observation::{AgentObservation, ObstacleObservation};

/// What a planner outputs for one robot at one step.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct RobotCommand {
    /// Control to apply: `[roll_cmd (rad), pitch_cmd (rad), vz_cmd (m/s)]`.
    pub control: Control,
    /// Planned positions for stages 1…N (m); empty for planners without a horizon.
    pub plan: Vec<Vec3>,
    /// True when the planner's solver failed and its fallback was used.
    pub solver_failed: bool,
    /// Wall-clock time spent planning for this robot at this step (s), prediction included.
    pub planning_time_s: f64,
    /// Part of `planning_time_s` spent predicting the neighbours (s); 0 for planners that do not
    /// predict.
    pub prediction_time_s: f64,
}

/// The full team state at one instant: what a communicating planner may use.
#[derive(Clone, Copy, Debug)]
pub struct TeamView<'a> {
    /// Step index.
    pub step: usize,
    /// Sampling time Δt (s).
    pub dt_s: f64,
    /// Robot radius (m).
    pub robot_radius_m: f64,
    /// World box.
    pub world: &'a WorldBox,
    /// True states of all robots.
    pub states: &'a [State],
    /// Current goals of all robots (m).
    pub goals: &'a [Vec3],
    /// Positions and velocities of all robots.
    pub robots: &'a [AgentObservation],
    /// All obstacles.
    pub obstacles: &'a [ObstacleObservation],
    /// The commands (and plans) every robot published at the previous step; empty at step 0.
    pub published: &'a [RobotCommand],
    /// With sensing on, this step's motion-capture samples — the measured positions the
    /// filters behind `robots` and `obstacles` were fed (`None`: a dropout); empty otherwise.
    /// What a motion-capture system would publish (the robot runtime's arena sends them).
    pub samples: Samples<'a>,
}

/// One step's motion-capture samples (m), by robot and obstacle index.
#[derive(Clone, Copy, Debug, Default)]
pub struct Samples<'a> {
    /// Robots' measured positions.
    pub robots: &'a [Option<Vec3>],
    /// Obstacles' measured centres.
    pub obstacles: &'a [Option<Vec3>],
}

/// A planner for the whole team. Implement it directly only for planners that communicate.
pub trait TeamPlanner: Send {
    /// Short name for tables and logs.
    fn name(&self) -> String;
    /// Whether this planner reads other robots' plans (`TeamView::published` or its own shared state).
    fn communicates(&self) -> bool;
    /// Fills `out[i]` for every robot i. `out` holds this planner's previous commands on entry.
    fn plan_team(&mut self, view: &TeamView<'_>, out: &mut [RobotCommand]);
}

/// Kind of a collision event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CollisionKind {
    /// Two robots closer than 2r.
    RobotRobot,
    /// A robot inside an enlarged obstacle ellipsoid.
    RobotObstacle,
}

/// One collision at one step (recorded at every step it persists).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CollisionEvent {
    /// Step index of the frame where it was detected (time = step·Δt).
    pub step: usize,
    /// Kind.
    pub kind: CollisionKind,
    /// Robot index.
    pub robot: usize,
    /// Other robot or obstacle index.
    pub other: usize,
}

/// The state of the world at one instant.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Time (s).
    pub time_s: f64,
    /// Robot states.
    pub states: Vec<State>,
    /// Robot goals (m).
    pub goals: Vec<Vec3>,
    /// Obstacles.
    pub obstacles: Vec<ObstacleObservation>,
}

/// Everything an episode produced.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeLog {
    /// Scenario name.
    pub scenario: String,
    /// Planner name.
    pub planner: String,
    /// Seed of the episode's random stream.
    pub seed: u64,
    /// Δt (s).
    pub dt_s: f64,
    /// Robot radius (m).
    pub robot_radius_m: f64,
    /// Goal tolerance (m).
    pub goal_tolerance_m: f64,
    /// Goal mode.
    pub goal_mode: GoalMode,
    /// Time limit (s).
    pub time_limit_s: f64,
    /// Frames at t = 0, Δt, …, T·Δt (T + 1 of them).
    pub frames: Vec<Frame>,
    /// Commands applied at steps 0…T−1 (the control after clamping).
    pub commands: Vec<Vec<RobotCommand>>,
    /// Collision events.
    pub collisions: Vec<CollisionEvent>,
    /// For each robot, the step indices (frame indices) at which it reached a goal.
    pub goal_reached_steps: Vec<Vec<usize>>,
}

/// A running episode.
pub struct Simulation {
    model: VehicleModel,
    scenario: Scenario,
    states: Vec<State>,
    goals: Vec<Vec3>,
    obstacles: Vec<ObstacleState>,
    commands: Vec<RobotCommand>,
    rng: ChaCha8Rng,
    /// Plant disturbances draw from their own stream, so that an ideal plant leaves every other
    /// random draw of the episode as it was.
    plant_rng: ChaCha8Rng,
    /// Sensing draws their own stream too; `None` with perfect sensing.
    sensing: Option<Sensing>,
    /// Controls on their way to the robots (`plant.command_delay_steps` steps of latency).
    in_flight: VecDeque<Vec<Control>>,
    step: usize,
    log: EpisodeLog,
    reached_current_goal: Vec<bool>,
    /// The step at which a robot hovering at its reached goal gets its next one (re-drawn goals
    /// with a dwell time).
    redraw_at_step: Vec<Option<usize>>,
}

impl Simulation {
    /// With a respawn look-ahead, a walker that starts on a walk into a robot (the robots at
    /// rest at their starts) is moved to the wall as a respawning one would be.
    fn clear_walker_starts(&mut self) {
        let lookahead_s = self.scenario.obstacle_respawn_lookahead_s;
        if lookahead_s <= 0.0 {
            return;
        }
        let positions: Vec<Vec3> = self.states.iter().map(|s| [s[0], s[1], s[2]]).collect();
        let clearance = RespawnClearance {
            robot_positions: &positions,
            robot_velocities: &vec![[0.0; 3]; positions.len()],
            robot_radius_m: self.scenario.robot_radius_m,
            lookahead_s,
        };
        for obstacle in &mut self.obstacles {
            obstacle.clear_start(&self.scenario.world, &clearance, &mut self.rng);
        }
    }

    /// Sets up an episode of a validated scenario; `seed` drives obstacle noise, respawns and
    /// goal re-draws.
    pub fn new(scenario: &Scenario, seed: u64) -> Self {
        let model = scenario.vehicle_model();
        let states: Vec<State> = scenario
            .robots
            .iter()
            .map(|r| model.rest_state(r.start_m))
            .collect();
        let goals: Vec<Vec3> = scenario.robots.iter().map(|r| r.goal_m).collect();
        let obstacles: Vec<ObstacleState> = scenario
            .obstacles
            .iter()
            .map(|o| ObstacleState::new(o.position_m, o.velocity_mps, o.semi_axes_m, o.motion))
            .collect();
        let n = states.len();
        let mut sim = Self {
            model,
            scenario: scenario.clone(),
            states,
            goals,
            obstacles,
            commands: vec![RobotCommand::default(); n],
            rng: rng::stream(seed, "episode", 0),
            plant_rng: rng::stream(seed, "plant", 0),
            sensing: (!scenario.sensing.is_perfect())
                .then(|| Sensing::new(&scenario.sensing, seed)),
            in_flight: (0..scenario.plant.command_delay_steps)
                .map(|_| vec![Control::zeros(); n])
                .collect(),
            step: 0,
            log: EpisodeLog {
                scenario: scenario.name.clone(),
                planner: String::new(),
                seed,
                dt_s: scenario.dt_s,
                robot_radius_m: scenario.robot_radius_m,
                goal_tolerance_m: scenario.goal_tolerance_m,
                goal_mode: scenario.goal_mode,
                time_limit_s: scenario.time_limit_s,
                frames: Vec::new(),
                commands: Vec::new(),
                collisions: Vec::new(),
                goal_reached_steps: vec![Vec::new(); n],
            },
            reached_current_goal: vec![false; n],
            redraw_at_step: vec![None; n],
        };
        sim.clear_walker_starts();
        sim.check_collisions();
        sim.record_frame();
        sim.note_goals();
        sim
    }

    /// Current robot states.
    pub fn states(&self) -> &[State] {
        &self.states
    }

    /// Current step index.
    pub fn step_index(&self) -> usize {
        self.step
    }

    /// True when the episode is over: time limit, or (fixed goals) every robot has reached its goal.
    pub fn finished(&self) -> bool {
        self.step >= self.scenario.max_steps()
            || (self.scenario.goal_mode == GoalMode::Fixed
                && self.reached_current_goal.iter().all(|r| *r))
    }

    /// What the robots observe: the truth, or with sensing noise each body's Kalman estimate
    /// from this step's noisy (possibly missing) position sample.
    fn observations(&mut self) -> (Vec<AgentObservation>, Vec<ObstacleObservation>) {
        let mut robots: Vec<AgentObservation> = self
            .states
            .iter()
            .map(|s| AgentObservation {
                position: [s[0], s[1], s[2]],
                velocity: [s[3], s[4], s[5]],
            })
            .collect();
        let mut obstacles: Vec<ObstacleObservation> =
            self.obstacles.iter().map(observe_obstacle).collect();
        if let Some(sensing) = &mut self.sensing {
            let t = self.step as f64 * self.scenario.dt_s;
            let first = self.step == 0;
            let dropout = self.scenario.sensing.dropout_probability;
            let Sensing {
                rng,
                noise,
                robots: robot_filters,
                obstacles: obstacle_filters,
                robot_samples,
                obstacle_samples,
            } = sensing;
            for (i, r) in robots.iter_mut().enumerate() {
                (r.position, r.velocity) = sense(
                    robot_filters,
                    robot_samples,
                    rng,
                    noise,
                    (first, dropout),
                    i,
                    t,
                    r.position,
                );
            }
            for (o, ob) in obstacles.iter_mut().enumerate() {
                (ob.position, ob.velocity) = sense(
                    obstacle_filters,
                    obstacle_samples,
                    rng,
                    noise,
                    (first, dropout),
                    o,
                    t,
                    ob.position,
                );
            }
        }
        (robots, obstacles)
    }

    /// Runs one step (see the module docs for the order).
    pub fn step<P: TeamPlanner + ?Sized>(&mut self, planner: &mut P) {
        // 1. observe
        let (robots, obstacles) = self.observations();
        let published = if self.step == 0 {
            Vec::new()
        } else {
            self.commands.clone()
        };
        let view = TeamView {
            step: self.step,
            dt_s: self.scenario.dt_s,
            robot_radius_m: self.scenario.robot_radius_m,
            world: &self.scenario.world,
            states: &self.states,
            goals: &self.goals,
            robots: &robots,
            obstacles: &obstacles,
            published: &published,
            samples: self
                .sensing
                .as_ref()
                .map_or_else(Samples::default, |s| Samples {
                    robots: &s.robot_samples,
                    obstacles: &s.obstacle_samples,
                }),
        };
        // 2. plan
        planner.plan_team(&view, &mut self.commands);
        // 3. apply controls
        for command in &mut self.commands {
            if command.control.iter().all(|v| v.is_finite()) {
                command.control = self.model.clamp_control(&command.control);
            } else {
                command.control = Control::zeros();
                command.solver_failed = true;
            }
        }
        // 4. integrate (the controls that reach the robots now, disturbed as the plant says)
        match self.in_flight.pop_front() {
            // Latency: the oldest controls act now; their buffer carries this step's onwards.
            Some(mut applied) => {
                for (state, control) in self.states.iter_mut().zip(&applied) {
                    *state = self.model.step(state, control);
                }
                for (slot, command) in applied.iter_mut().zip(&self.commands) {
                    *slot = command.control;
                }
                self.in_flight.push_back(applied);
            }
            None => {
                for (state, command) in self.states.iter_mut().zip(&self.commands) {
                    *state = self.model.step(state, &command.control);
                }
            }
        }
        let noise = self.scenario.plant.velocity_noise_std_mps;
        if noise > 0.0 {
            let normal = Normal::new(0.0, noise).expect("validated finite std");
            for state in &mut self.states {
                for axis in 3..6 {
                    state[axis] += normal.sample(&mut self.plant_rng);
                }
            }
        }
        let positions: Vec<Vec3> = self.states.iter().map(|s| [s[0], s[1], s[2]]).collect();
        // Velocities only matter to a respawn look-ahead.
        let lookahead_s = self.scenario.obstacle_respawn_lookahead_s;
        let velocities: Vec<Vec3> = if lookahead_s > 0.0 {
            self.states.iter().map(|s| [s[3], s[4], s[5]]).collect()
        } else {
            Vec::new()
        };
        let clearance = RespawnClearance {
            robot_positions: &positions,
            robot_velocities: &velocities,
            robot_radius_m: self.scenario.robot_radius_m,
            lookahead_s,
        };
        for obstacle in &mut self.obstacles {
            obstacle.advance(
                self.scenario.dt_s,
                &self.scenario.world,
                &clearance,
                &mut self.rng,
            );
        }
        self.step += 1;
        // 5. check collisions
        self.check_collisions();
        // 6. record
        self.log.commands.push(self.commands.clone());
        self.record_frame();
        self.note_goals();
    }

    /// Runs until [`Simulation::finished`] and returns the log.
    pub fn run<P: TeamPlanner + ?Sized>(mut self, planner: &mut P) -> EpisodeLog {
        self.log.planner = planner.name();
        while !self.finished() {
            self.step(planner);
        }
        self.log
    }

    /// Moves out what the log gathered since the last call — frames, commands, collision events,
    /// goal-reached steps (step indices stay absolute) — so that a long run (a soak) keeps bounded
    /// memory; the other fields are the episode's.
    pub fn drain_log(&mut self) -> EpisodeLog {
        let log = &mut self.log;
        EpisodeLog {
            scenario: log.scenario.clone(),
            planner: log.planner.clone(),
            seed: log.seed,
            dt_s: log.dt_s,
            robot_radius_m: log.robot_radius_m,
            goal_tolerance_m: log.goal_tolerance_m,
            goal_mode: log.goal_mode,
            time_limit_s: log.time_limit_s,
            frames: std::mem::take(&mut log.frames),
            commands: std::mem::take(&mut log.commands),
            collisions: std::mem::take(&mut log.collisions),
            goal_reached_steps: log
                .goal_reached_steps
                .iter_mut()
                .map(std::mem::take)
                .collect(),
        }
    }

    /// Finishes early and returns the log so far.
    pub fn into_log(self) -> EpisodeLog {
        self.log
    }

    fn record_frame(&mut self) {
        let frame = Frame {
            time_s: self.step as f64 * self.scenario.dt_s,
            states: self.states.clone(),
            goals: self.goals.clone(),
            obstacles: self.obstacles.iter().map(observe_obstacle).collect(),
        };
        self.log.frames.push(frame);
    }

    fn check_collisions(&mut self) {
        let r = self.scenario.robot_radius_m;
        let n = self.states.len();
        let pos = |s: &State| [s[0], s[1], s[2]];
        for i in 0..n {
            for j in (i + 1)..n {
                if distance(&pos(&self.states[i]), &pos(&self.states[j])) < 2.0 * r {
                    self.log.collisions.push(CollisionEvent {
                        step: self.step,
                        kind: CollisionKind::RobotRobot,
                        robot: i,
                        other: j,
                    });
                }
            }
            for (o, obstacle) in self.obstacles.iter().enumerate() {
                if obstacle_omega_distance(
                    &pos(&self.states[i]),
                    &obstacle.position,
                    &obstacle.semi_axes,
                    r,
                ) < 1.0
                {
                    self.log.collisions.push(CollisionEvent {
                        step: self.step,
                        kind: CollisionKind::RobotObstacle,
                        robot: i,
                        other: o,
                    });
                }
            }
        }
    }

    fn note_goals(&mut self) {
        let tolerance = self.scenario.goal_tolerance_m;
        let dwell_steps = (self.scenario.goal_dwell_s / self.scenario.dt_s).round() as usize;
        for i in 0..self.states.len() {
            if self.redraw_at_step[i].is_some_and(|at| self.step >= at) {
                self.redraw_at_step[i] = None;
                self.goals[i] = self.draw_goal(i);
                self.reached_current_goal[i] = false;
            }
            if self.reached_current_goal[i] {
                continue;
            }
            let p = [self.states[i][0], self.states[i][1], self.states[i][2]];
            if distance(&p, &self.goals[i]) <= tolerance {
                self.log.goal_reached_steps[i].push(self.step);
                self.reached_current_goal[i] = true;
                if self.scenario.goal_mode == GoalMode::RedrawOnReach {
                    if dwell_steps == 0 {
                        self.goals[i] = self.draw_goal(i);
                        self.reached_current_goal[i] = false;
                    } else {
                        self.redraw_at_step[i] = Some(self.step + dwell_steps);
                    }
                }
            }
        }
    }

    /// A new random goal for robot `i` in the scenario's random region (see
    /// [`random_region`]; near its last goal with `goal_redraw_side_m`), clear of the other goals (≥ max(1.2 m, 2r + 0.4 m)) and of every
    /// obstacle's current position. When none is found in 1,000 candidates the goal stays.
    fn draw_goal(&mut self, i: usize) -> Vec3 {
        let keep_out: Vec<(Vec3, Vec3)> = self
            .obstacles
            .iter()
            .map(|o| (o.position, o.semi_axes))
            .collect();
        let r = self.scenario.robot_radius_m;
        let mut region = random_region(&self.scenario.world, r);
        if let Some(side) = self.scenario.goal_redraw_side_m {
            region = local_region(&region, &self.goals[i], side);
        }
        if let Some(h) = self.scenario.goal_height_m {
            (region.min_m[2], region.max_m[2]) = (h, h);
        }
        let separation = (2.0 * r + 0.4).max(1.2);
        for _ in 0..1000 {
            let Some(points) =
                try_random_points(&mut self.rng, 1, &keep_out, &region, r, separation)
            else {
                break;
            };
            let candidate = points[0];
            let clear = self
                .goals
                .iter()
                .enumerate()
                .all(|(j, g)| j == i || distance(g, &candidate) >= separation);
            let moves = distance(&candidate, &self.goals[i]) > 1.0 || self.rng.gen_bool(0.01);
            if clear && moves {
                return candidate;
            }
        }
        self.goals[i]
    }
}

/// The motion-capture stand-in of a simulation with sensing noise.
struct Sensing {
    rng: ChaCha8Rng,
    /// Position noise per axis.
    noise: Normal<f64>,
    robots: Tracker,
    obstacles: Tracker,
    /// This step's samples (what the filters were fed), by robot and obstacle.
    robot_samples: Vec<Option<Vec3>>,
    obstacle_samples: Vec<Option<Vec3>>,
}

impl Sensing {
    fn new(spec: &crate::scenario::SensingSpec, seed: u64) -> Self {
        let filter = spec.filter_settings();
        Self {
            rng: rng::stream(seed, "sensing", 0),
            noise: Normal::new(0.0, spec.position_std_m).expect("validated finite std"),
            robots: Tracker::new(filter),
            obstacles: Tracker::new(filter),
            robot_samples: Vec::new(),
            obstacle_samples: Vec::new(),
        }
    }
}

/// Measures body `index` at `position` (noise, a dropout with probability `dropout` except at the
/// `first` step, so that every body has an estimate), folds the sample into its filter (and
/// `samples[index]`) and returns the filter's (position, velocity) at `t`.
#[allow(clippy::too_many_arguments)]
fn sense(
    filters: &mut Tracker,
    samples: &mut Vec<Option<Vec3>>,
    rng: &mut ChaCha8Rng,
    noise: &Normal<f64>,
    (first, dropout): (bool, f64),
    index: usize,
    t: f64,
    position: Vec3,
) -> (Vec3, Vec3) {
    let id = index as u64;
    if samples.len() <= index {
        samples.resize(index + 1, None);
    }
    samples[index] = None;
    if first || !rng.gen_bool(dropout) {
        let sample = position.map(|x| x + noise.sample(rng));
        filters.update(id, t, sample);
        samples[index] = Some(sample);
    }
    let e = filters
        .body(id)
        .and_then(|f| f.estimate(t))
        .expect("the first sample always arrives");
    (e.position_m, e.velocity_mps)
}

fn observe_obstacle(o: &ObstacleState) -> ObstacleObservation {
    ObstacleObservation {
        position: o.position,
        velocity: match o.motion {
            ObstacleMotion::Static => [0.0; 3],
            ObstacleMotion::ConstantVelocity { .. } => o.velocity,
        },
        semi_axes: o.semi_axes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{PlantSpec, RobotSpec};

    /// Gives every robot the same command at every step.
    struct Constant(Control);

    impl TeamPlanner for Constant {
        fn name(&self) -> String {
            "constant".into()
        }
        fn communicates(&self) -> bool {
            false
        }
        fn plan_team(&mut self, _view: &TeamView<'_>, out: &mut [RobotCommand]) {
            for command in out {
                command.control = self.0;
            }
        }
    }

    /// Pitches forward (+x).
    fn forward() -> Constant {
        Constant(Control::new(0.0, 0.2, 0.0))
    }

    fn run(plant: PlantSpec, seed: u64) -> Vec<Vec3> {
        let scenario = Scenario {
            name: "plant".into(),
            dt_s: 0.05,
            time_limit_s: 1.0,
            robot_radius_m: 0.4,
            goal_tolerance_m: 0.1,
            goal_mode: GoalMode::Fixed,
            goal_redraw_side_m: None,
            goal_dwell_s: 0.0,
            goal_height_m: None,
            obstacle_respawn_lookahead_s: 0.0,
            world: crate::world::WorldBox::default(),
            robots: vec![RobotSpec {
                start_m: [-3.0, 0.0, 1.5],
                goal_m: [3.0, 0.0, 1.5],
            }],
            obstacles: Vec::new(),
            plant,
            sensing: Default::default(),
            vehicle: Default::default(),
            planner: Default::default(),
        };
        scenario.validate("test").unwrap();
        let log = Simulation::new(&scenario, seed).run(&mut forward());
        log.frames
            .iter()
            .map(|f| [f.states[0][0], f.states[0][1], f.states[0][2]])
            .collect()
    }

    /// The step at which robot 0's goal first changes, for a robot that starts on its goal.
    fn first_goal_change(dwell_s: f64) -> Option<usize> {
        let log = Simulation::new(&on_its_goal(dwell_s, None), 1)
            .run(&mut Constant(Control::new(0.0, 0.0, 0.0)));
        let first = log.frames[0].goals[0];
        log.frames.iter().position(|f| f.goals[0] != first)
    }

    /// One hovering robot that starts on its goal, goals re-drawn on reach.
    fn on_its_goal(dwell_s: f64, goal_height_m: Option<f64>) -> Scenario {
        let scenario = Scenario {
            name: "dwell".into(),
            dt_s: 0.05,
            time_limit_s: 3.0,
            robot_radius_m: 0.4,
            goal_tolerance_m: 0.1,
            goal_mode: GoalMode::RedrawOnReach,
            goal_redraw_side_m: None,
            goal_dwell_s: dwell_s,
            goal_height_m,
            obstacle_respawn_lookahead_s: 0.0,
            world: crate::world::WorldBox::default(),
            robots: vec![RobotSpec {
                start_m: [0.0, 0.0, 1.5],
                goal_m: [0.0, 0.0, 1.5],
            }],
            obstacles: Vec::new(),
            plant: PlantSpec::default(),
            sensing: Default::default(),
            vehicle: Default::default(),
            planner: Default::default(),
        };
        scenario.validate("test").unwrap();
        scenario
    }

    #[test]
    fn goals_drawn_in_a_level_world_lie_at_its_height() {
        // The robot starts on its goal, so a new one is drawn at once; the hovering robot never
        // reaches it. Twenty seeds, twenty draws.
        let heights: Vec<f64> = (0..20)
            .map(|seed| {
                let log = Simulation::new(&on_its_goal(0.0, Some(1.3)), seed)
                    .run(&mut Constant(Control::new(0.0, 0.0, 0.0)));
                log.frames.last().unwrap().goals[0][2]
            })
            .collect();
        assert!(heights.iter().all(|&h| h == 1.3), "{heights:?}");
        let mut bad = on_its_goal(0.0, None);
        bad.goal_height_m = Some(2.9);
        let err = bad.validate("level.toml").unwrap_err().to_string();
        assert!(err.contains("goal_height_m"), "{err}");
    }

    #[test]
    fn a_reached_goal_is_held_for_the_dwell_time_before_the_next_is_drawn() {
        let at_once = first_goal_change(0.0).expect("re-drawn");
        let dwelling = first_goal_change(1.0).expect("re-drawn after the dwell");
        assert!(at_once <= 2, "{at_once}");
        assert_eq!(dwelling - at_once, 20, "1 s of 0.05 s steps later");
    }

    #[test]
    fn command_delay_shifts_the_motion_by_whole_steps() {
        let ideal = run(PlantSpec::default(), 0);
        let delayed = run(
            PlantSpec {
                command_delay_steps: 3,
                ..PlantSpec::default()
            },
            0,
        );
        // Hovering until the first command arrives, then the ideal motion three steps late.
        assert!(delayed[..4].iter().all(|p| *p == ideal[0]));
        for k in 4..ideal.len() {
            assert_eq!(delayed[k], ideal[k - 3]);
        }
        assert!(ideal[4][0] > ideal[0][0]);
    }

    #[test]
    fn velocity_noise_disturbs_reproducibly() {
        let ideal = run(PlantSpec::default(), 0);
        let windy = PlantSpec {
            velocity_noise_std_mps: 0.05,
            ..PlantSpec::default()
        };
        let (a, b, c) = (run(windy, 0), run(windy, 0), run(windy, 1));
        assert_eq!(a, b, "same seed, same disturbance");
        assert_ne!(a, c, "another seed, another disturbance");
        let drift = distance(a.last().unwrap(), ideal.last().unwrap());
        assert!(drift > 1e-3 && drift < 0.5, "drift {drift} m");
    }
}
