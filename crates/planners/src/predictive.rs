//! A decentralized robot: a [`Predictor`] for its neighbours and its own NMPC. No plan ever
//! reaches it: its only input is its own [`PlanInput`].

use swarmcast_core::config::GuideSettings;
use swarmcast_core::model::Vehicle;
use swarmcast_core::neighbourhood::Neighbourhood;
use swarmcast_core::predict::{ObservationMemory, Predictor};
use swarmcast_core::world::Vec3;
use swarmcast_mpc::{MpcConfig, Nmpc};

use crate::neighbours::Neighbours;
use crate::prediction::{add_cvm_obstacles_ahead, constant_velocity, fill_command};
use crate::robot_planner::{PlanInput, RobotPlanner, StepOutput};

/// The table and log name of a planner `base` with latency compensation on.
pub fn latency_compensated_name(base: &str) -> String {
    format!("{base} (latency-compensated)")
}

/// Decentralized predictive NMPC: predict the other robots of its [`Neighbourhood`] with `P`
/// (the nearest `learned_robots`; any others at constant velocity), then plan against the
/// predictions (and constant-velocity predictions of the obstacles of its neighbourhood).
///
/// **Latency compensation.** With the robot's own commands still in flight
/// ([`PlanInput::commands_in_flight`], non-empty only when the controller compensates), it plans
/// from its state predicted through them, with neighbours and obstacles predicted as many steps
/// further; the new command is the one that will act when they have.
pub struct PredictiveMpc<P: Predictor> {
    predictor: P,
    mpc: Nmpc,
    near: Neighbours,
    predictions: Vec<Vec3>,
    /// The queries by distance, and those among them the predictor `P` predicts.
    ranked: Vec<(f64, usize)>,
    learned: Vec<usize>,
    learned_predictions: Vec<Vec3>,
    guide: GuideSettings,
}

impl<P: Predictor> PredictiveMpc<P> {
    /// A robot among up to `robots` robots (itself included) and `obstacles` obstacles (room is
    /// reserved for them; more are accepted).
    pub fn new(predictor: P, cfg: MpcConfig, robots: usize, obstacles: usize) -> Self {
        let horizon = cfg.horizon();
        Self {
            guide: GuideSettings::default(),
            predictor,
            mpc: Nmpc::new(cfg, robots.saturating_sub(1), obstacles),
            near: Neighbours::new(robots, obstacles),
            predictions: Vec::with_capacity(robots * horizon),
            ranked: Vec::with_capacity(robots),
            learned: Vec::with_capacity(robots),
            learned_predictions: Vec::with_capacity(robots * horizon),
        }
    }

    /// The same robot, aiming where `guide` says: round static obstacles and by the right-hand
    /// rule (both on by default).
    pub fn with_guide(mut self, guide: GuideSettings) -> Self {
        self.guide = guide;
        self
    }

    /// The same robot, predicting and planning against only its `neighbourhood` (everyone by
    /// default).
    pub fn with_neighbourhood(mut self, neighbourhood: Neighbourhood) -> Self {
        self.near.settings = neighbourhood;
        self
    }
}

impl<P: Predictor> PredictiveMpc<P> {
    /// Fills `predictions` (`span` stages per query): the `learned_robots` nearest queries by
    /// `P`, any others at constant velocity.
    fn predict(&mut self, memory: &ObservationMemory, ego: usize, span: usize) {
        let most = self.near.settings.learned_robots;
        let queries = &self.near.robots;
        if queries.len() <= most {
            self.predictor
                .predict(memory, ego, queries, span, &mut self.predictions);
            return;
        }
        let own = memory.robot(0, ego).position;
        self.ranked.clear();
        self.ranked.extend(queries.iter().map(|&j| {
            let p = memory.robot(0, j).position;
            let d = (p[0] - own[0]).powi(2) + (p[1] - own[1]).powi(2) + (p[2] - own[2]).powi(2);
            (d, j)
        }));
        self.ranked
            .sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        self.learned.clear();
        self.learned
            .extend(self.ranked[..most].iter().map(|&(_, j)| j));
        self.learned.sort_unstable();
        self.learned_predictions.clear();
        self.learned_predictions
            .resize(self.learned.len() * span, [0.0; 3]);
        self.predictor.predict(
            memory,
            ego,
            &self.learned,
            span,
            &mut self.learned_predictions,
        );
        for (q, &j) in queries.iter().enumerate() {
            let stages = &mut self.predictions[q * span..(q + 1) * span];
            match self.learned.binary_search(&j) {
                Ok(l) => {
                    stages.copy_from_slice(&self.learned_predictions[l * span..(l + 1) * span])
                }
                Err(_) => {
                    let r = memory.robot(0, j);
                    for (k, stage) in stages.iter_mut().enumerate() {
                        *stage = constant_velocity(&r.position, &r.velocity, k + 1, memory.dt_s);
                    }
                }
            }
        }
    }
}

impl<P: Predictor> RobotPlanner for PredictiveMpc<P> {
    fn name(&self) -> String {
        self.predictor.name()
    }

    fn plan(&mut self, input: &PlanInput<'_>, out: &mut StepOutput) {
        let memory = input.memory;
        let horizon = self.mpc.config().horizon();
        let ahead = input.commands_in_flight.len();
        let span = ahead + horizon;
        let horizon_s = (ahead + horizon) as f64 * input.dt_s;
        self.near.select(memory, input.ego_index, horizon_s);
        self.predictions.clear();
        self.predictions
            .resize(self.near.robots.len() * span, [0.0; 3]);
        let start = std::time::Instant::now();
        self.predict(memory, input.ego_index, span);
        out.command.prediction_time_s = start.elapsed().as_secs_f64();
        let mut start_state = input.state;
        if ahead > 0 {
            let model = &self.mpc.config().model;
            for control in input.commands_in_flight {
                start_state = model.step(&start_state, control);
            }
        }
        let radius_m = self.mpc.config().robot_radius_m;
        let goal = crate::guide::goal_for(
            &self.guide,
            radius_m,
            &start_state,
            input.observation.goal_m,
            memory.obstacles(),
        );
        // The right-hand rule where the guide left the goal alone (a detour round a pillar keeps
        // the side the guide chose).
        let goal = if goal == input.observation.goal_m {
            crate::right_hand::right_hand_goal(
                [start_state[0], start_state[1], start_state[2]],
                [start_state[3], start_state[4], start_state[5]],
                goal,
                (0..self.near.robots.len())
                    .map(|q| &self.predictions[q * span + ahead..q * span + ahead + horizon]),
                &self.near.obstacles,
                ahead,
                input.dt_s,
                radius_m,
                self.guide.right_hand_turn_rad,
            )
        } else {
            goal
        };
        self.mpc.set_state_and_goal(&start_state, goal);
        self.mpc.clear_neighbours();
        out.prediction_horizon = horizon;
        for (q, &j) in self.near.robots.iter().enumerate() {
            let first = q * span + ahead;
            let stages = &self.predictions[first..first + horizon];
            let id = memory.robot_id(j);
            let radius_m = input.observation.robot_radius_m(id);
            let radius_m = radius_m.unwrap_or(input.robot_radius_m);
            self.mpc
                .add_robot_of_radius(stages.iter().copied(), radius_m);
            out.prediction_ids.push(id);
            out.predictions_m.extend_from_slice(stages);
        }
        add_cvm_obstacles_ahead(&mut self.mpc, &self.near.obstacles, input.dt_s, ahead);
        let report = self.mpc.solve();
        fill_command(&self.mpc, &report, &mut out.command);
        out.solve = Some(report);
    }
}
