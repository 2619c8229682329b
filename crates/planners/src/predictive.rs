//! A decentralized robot: its own memory, a [`Predictor`] for its neighbours, its own NMPC.
//! No plan ever reaches it: its only input is its [`Observation`].

use swarmcast_core::predict::{ObservationMemory, Predictor};
use swarmcast_core::sim::{Observation, RobotCommand, RobotPlanner};
use swarmcast_core::world::Vec3;
use swarmcast_mpc::{MpcConfig, Nmpc, SolveReport};

use crate::prediction::{add_cvm_obstacles_ahead, fill_command};

/// Observation history length T_O (samples, the current one included).
pub const MEMORY_LENGTH: usize = 20;

/// The table and log name of a planner `base` with latency compensation on.
pub fn latency_compensated_name(base: &str) -> String {
    format!("{base} (latency-compensated)")
}

/// Decentralized predictive NMPC: predict every other robot with `P`, then plan against the
/// predictions (and constant-velocity obstacle predictions).
pub struct PredictiveMpc<P: Predictor> {
    predictor: P,
    memory: ObservationMemory,
    mpc: Nmpc,
    queries: Vec<usize>,
    predictions: Vec<Vec3>,
    compensate_latency: bool,
    /// Time spent in the predictor at the last step (s).
    pub last_prediction_s: f64,
    /// Report of the last solve.
    pub last_report: Option<SolveReport>,
}

impl<P: Predictor> PredictiveMpc<P> {
    /// A robot of a team of `robots` among `obstacles` obstacles.
    pub fn new(predictor: P, cfg: MpcConfig, robots: usize, obstacles: usize) -> Self {
        let horizon = cfg.horizon;
        Self {
            predictor,
            memory: ObservationMemory::new(MEMORY_LENGTH),
            mpc: Nmpc::new(cfg, robots.saturating_sub(1), obstacles),
            queries: Vec::with_capacity(robots),
            predictions: Vec::with_capacity(robots * horizon),
            compensate_latency: false,
            last_prediction_s: 0.0,
            last_report: None,
        }
    }

    /// Latency compensation: with commands still in flight (a plant with command latency), plan
    /// from the own state predicted through them, with neighbours and obstacles predicted as many
    /// steps further; the new command is the one that will act when they have. Off by default
    /// (the paper's planner plans from the measured state).
    pub fn with_latency_compensation(mut self, on: bool) -> Self {
        self.compensate_latency = on;
        self
    }
}

impl<P: Predictor> RobotPlanner for PredictiveMpc<P> {
    fn name(&self) -> String {
        if self.compensate_latency {
            latency_compensated_name(&self.predictor.name())
        } else {
            self.predictor.name()
        }
    }

    fn plan(&mut self, obs: &Observation<'_>, out: &mut RobotCommand) {
        self.memory.record(obs);
        let horizon = self.mpc.config().horizon;
        let ahead = if self.compensate_latency {
            obs.controls_in_flight.len()
        } else {
            0
        };
        let span = ahead + horizon;
        self.queries.clear();
        self.queries
            .extend((0..obs.robots.len()).filter(|&j| j != obs.ego));
        self.predictions.clear();
        self.predictions.resize(self.queries.len() * span, [0.0; 3]);
        let start = std::time::Instant::now();
        self.predictor.predict(
            &self.memory,
            obs.ego,
            &self.queries,
            span,
            &mut self.predictions,
        );
        self.last_prediction_s = start.elapsed().as_secs_f64();
        let mut start_state = *obs.ego_state;
        if ahead > 0 {
            let model = &self.mpc.config().model;
            for control in obs.own_controls_in_flight() {
                start_state = model.step(&start_state, control);
            }
        }
        self.mpc.set_state_and_goal(&start_state, obs.ego_goal);
        self.mpc.clear_neighbours();
        for q in 0..self.queries.len() {
            let first = q * span + ahead;
            self.mpc
                .add_robot(self.predictions[first..first + horizon].iter().copied());
        }
        add_cvm_obstacles_ahead(&mut self.mpc, obs.obstacles, obs.dt_s, ahead);
        let report = self.mpc.solve();
        fill_command(&self.mpc, &report, out);
        out.prediction_time_s = self.last_prediction_s;
        self.last_report = Some(report);
    }
}
