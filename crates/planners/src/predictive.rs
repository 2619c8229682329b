//! A decentralized robot: a [`Predictor`] for its neighbours and its own NMPC. No plan ever
//! reaches it: its only input is its own [`PlanInput`].

use swarmcast_core::model::Vehicle;
use swarmcast_core::predict::Predictor;
use swarmcast_core::world::Vec3;
use swarmcast_mpc::{MpcConfig, Nmpc};

use crate::prediction::{add_cvm_obstacles_ahead, fill_command};
use crate::robot::{PlanInput, RobotPlanner, StepOutput};

/// The table and log name of a planner `base` with latency compensation on.
pub fn latency_compensated_name(base: &str) -> String {
    format!("{base} (latency-compensated)")
}

/// Decentralized predictive NMPC: predict every other robot with `P`, then plan against the
/// predictions (and constant-velocity obstacle predictions).
///
/// **Latency compensation.** With the robot's own commands still in flight
/// ([`PlanInput::commands_in_flight`], non-empty only when the controller compensates), it plans
/// from its state predicted through them, with neighbours and obstacles predicted as many steps
/// further; the new command is the one that will act when they have.
pub struct PredictiveMpc<P: Predictor> {
    predictor: P,
    mpc: Nmpc,
    queries: Vec<usize>,
    predictions: Vec<Vec3>,
}

impl<P: Predictor> PredictiveMpc<P> {
    /// A robot among up to `robots` robots (itself included) and `obstacles` obstacles (room is
    /// reserved for them; more are accepted).
    pub fn new(predictor: P, cfg: MpcConfig, robots: usize, obstacles: usize) -> Self {
        let horizon = cfg.horizon;
        Self {
            predictor,
            mpc: Nmpc::new(cfg, robots.saturating_sub(1), obstacles),
            queries: Vec::with_capacity(robots),
            predictions: Vec::with_capacity(robots * horizon),
        }
    }
}

impl<P: Predictor> RobotPlanner for PredictiveMpc<P> {
    fn name(&self) -> String {
        self.predictor.name()
    }

    fn plan(&mut self, input: &PlanInput<'_>, out: &mut StepOutput) {
        let memory = input.memory;
        let horizon = self.mpc.config().horizon;
        let ahead = input.commands_in_flight.len();
        let span = ahead + horizon;
        self.queries.clear();
        self.queries
            .extend((0..memory.robots()).filter(|&j| j != input.ego_index));
        self.predictions.clear();
        self.predictions.resize(self.queries.len() * span, [0.0; 3]);
        let start = std::time::Instant::now();
        self.predictor.predict(
            memory,
            input.ego_index,
            &self.queries,
            span,
            &mut self.predictions,
        );
        out.command.prediction_time_s = start.elapsed().as_secs_f64();
        let mut start_state = input.state;
        if ahead > 0 {
            let model = &self.mpc.config().model;
            for control in input.commands_in_flight {
                start_state = model.step(&start_state, control);
            }
        }
        self.mpc
            .set_state_and_goal(&start_state, input.observation.goal_m);
        self.mpc.clear_neighbours();
        out.prediction_horizon = horizon;
        for (q, &j) in self.queries.iter().enumerate() {
            let first = q * span + ahead;
            let stages = &self.predictions[first..first + horizon];
            self.mpc.add_robot(stages.iter().copied());
            out.prediction_ids.push(memory.robot_id(j));
            out.predictions_m.extend_from_slice(stages);
        }
        add_cvm_obstacles_ahead(&mut self.mpc, memory.obstacles(), input.dt_s, ahead);
        let report = self.mpc.solve();
        fill_command(&self.mpc, &report, &mut out.command);
        out.solve = Some(report);
    }
}
