//! The one-robot API: a [`RobotController`] built from a config, fed one time-stamped,
//! id-keyed [`RobotObservation`] per control period, returning the command, the plan and
//! diagnostics. It knows nothing of a simulator: a robot process, a ROS 2 node, a Python binding
//! or a foreign simulator call it the same way, and swarmcast's own simulator drives its
//! decentralized robots through it (see [`crate::Decentralized`]).
//!
//! ```
//! use swarmcast_core::observation::{EgoState, RobotObservation, TrackedRobot};
//! use swarmcast_planners::{PlannerKind, RobotController};
//!
//! // A CVM robot (id 0) at the origin, heading for x = 3 m, with robot 7 crossing ahead.
//! let mut robot = RobotController::builder(0, PlannerKind::Cvm).build().unwrap();
//! let observation = RobotObservation::new(0.0, EgoState::new([0.0, 0.0, 1.0], [0.0; 3]), [3.0, 0.0, 1.0])
//!     .with_robots([TrackedRobot::new(7, [1.5, -1.0, 1.0], [0.0, 0.8, 0.0])]);
//! let out = robot.step(observation).unwrap();
//! // [roll_cmd (rad), pitch_cmd (rad), vz_cmd (m/s)]: pitch forward, within ±12°.
//! assert!(out.command.control[1] > 0.0 && out.command.control[1] <= 12f64.to_radians());
//! assert_eq!(out.command.plan.len(), 20); // planned positions at t + kΔt, k = 1…20 (m)
//! assert_eq!(out.prediction(7).unwrap().len(), 20); // how it expects robot 7 to move
//! assert!(!out.command.solver_failed);
//! ```
//!
//! A decentralized planner has no way to read another robot's plan: the observation has no such
//! field, so a planner that tries does not build.
//! ```compile_fail
//! use swarmcast_core::observation::RobotObservation;
//! fn eavesdrop(o: &RobotObservation) -> usize { o.published.len() } // no such field
//! ```

use swarmcast_core::config::{BvcSettings, GuideSettings, MpcSettings};
use swarmcast_core::model::{Control, Vehicle, VehicleModel, VehicleSpec};
use swarmcast_core::neighbourhood::Neighbourhood;
use swarmcast_core::observation::{
    AgentObservation, BodyId, ObservationError, ObstacleObservation, RobotObservation,
};
use swarmcast_core::predict::{ObservationMemory, Predictor};
use swarmcast_core::world::WorldBox;
use swarmcast_lstm::config::MAX_STEPS as MAX_MODEL_STEPS;
use swarmcast_lstm::{Condition, LstmPredictor, ModelError, ModelSource};
use swarmcast_mpc::MpcConfig;

use crate::robot_config::not_per_robot;
pub use crate::robot_config::{
    BvcRobotSettings, GoToGoalSettings, PredictiveSettings, RnnSettings, RobotConfig,
    RobotPlannerConfig,
};
use crate::robot_planner::{PlanInput, RobotPlanner, StepOutput, MEMORY_LENGTH};
use crate::{BufferedVoronoi, ConstantVelocityPredictor, GoToGoal, PlannerKind, PredictiveMpc};

/// Why a controller could not be built.
#[derive(Debug, Clone, thiserror::Error)]
pub enum BuildError {
    /// A setting is out of range or inconsistent; `field` names it.
    #[error("robot config: `{field}`: {reason}")]
    Invalid {
        /// The field, e.g. `mpc.horizon` or `model.dt_s`.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The model could not be loaded.
    #[error(transparent)]
    Model(#[from] ModelError),
}

fn invalid(field: impl Into<String>, reason: impl Into<String>) -> BuildError {
    BuildError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}

/// Builds a [`RobotController`], checking the settings against each other.
#[must_use]
pub struct RobotBuilder {
    id: BodyId,
    config: RobotConfig,
    lstm: Option<LstmPredictor>,
    custom_predictor: Option<(Box<dyn Predictor>, usize)>,
    custom_planner: Option<(Box<dyn RobotPlanner>, usize)>,
    team_hint: (usize, usize),
    /// A setting given that the planner does not have (or a communicating planner), refused
    /// by `build`.
    refused: Option<BuildError>,
}

impl std::fmt::Debug for RobotBuilder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RobotBuilder")
            .field("id", &self.id)
            .field("config", &self.config)
            .field("lstm", &self.lstm.is_some())
            .field(
                "custom_predictor",
                &self.custom_predictor.as_ref().map(|(p, _)| p.name()),
            )
            .field(
                "custom_planner",
                &self.custom_planner.as_ref().map(|(p, _)| p.name()),
            )
            .finish()
    }
}

impl RobotBuilder {
    /// Replaces the whole config (the planner included).
    pub fn config(mut self, config: RobotConfig) -> Self {
        self.config = config;
        self.refused = None;
        self
    }

    /// Refuses, at `build`, a setting the planner does not have.
    fn refuse(mut self, field: &str) -> Self {
        let kind = self.config.planner.kind();
        self.refused
            .get_or_insert_with(|| invalid(field, format!("a {kind} robot has no such setting")));
        self
    }

    /// The learned model (rnn).
    pub fn model(mut self, model: ModelSource) -> Self {
        match &mut self.config.planner {
            RobotPlannerConfig::Rnn(rnn) => rnn.model = model,
            _ => return self.refuse("model"),
        }
        self
    }

    /// An already loaded learned predictor (rnn), instead of loading `model`: a team shares
    /// one load.
    pub fn lstm(mut self, predictor: LstmPredictor) -> Self {
        if self.config.planner.kind() != PlannerKind::Rnn {
            return self.refuse("model");
        }
        self.lstm = Some(predictor);
        self
    }

    /// Your own predictor of the neighbours, in place of the planner's (cvm or rnn robots): the
    /// robot plans with the same NMPC, neighbourhood, memory and latency compensation, and asks
    /// `predictor` for the neighbours it plans against. `history_steps` is how many past
    /// observations the predictor reads from the memory (at least 1).
    pub fn predictor(mut self, predictor: impl Predictor + 'static, history_steps: usize) -> Self {
        self.custom_predictor = Some((Box::new(predictor), history_steps));
        self
    }

    /// Your own planner, in place of `kind`'s: the controller keeps the memory of observations
    /// (`history_steps` of them), checks each observation, stamps the step's timing and
    /// compensates the latency as configured, and asks `planner` for the command.
    pub fn planner(mut self, planner: impl RobotPlanner + 'static, history_steps: usize) -> Self {
        self.custom_planner = Some((Box::new(planner), history_steps));
        self
    }

    /// NMPC settings (rnn, cvm, bvc).
    pub fn mpc(mut self, mpc: MpcSettings) -> Self {
        match self.config.planner.mpc_parts_mut() {
            Some((m, _, _)) => *m = mpc,
            None => return self.refuse("mpc"),
        }
        self
    }

    /// Where the MPC-based planners aim (round static obstacles, the right-hand rule).
    pub fn guide(mut self, guide: GuideSettings) -> Self {
        match self.config.planner.mpc_parts_mut() {
            Some((_, g, _)) => *g = guide,
            None => return self.refuse("guide"),
        }
        self
    }

    /// BVC settings (bvc).
    pub fn bvc(mut self, bvc: BvcSettings) -> Self {
        match &mut self.config.planner {
            RobotPlannerConfig::Bvc(s) => s.bvc = bvc,
            _ => return self.refuse("bvc"),
        }
        self
    }

    /// Neighbourhood settings (rnn, cvm, bvc).
    pub fn neighbourhood(mut self, neighbourhood: Neighbourhood) -> Self {
        match self.config.planner.mpc_parts_mut() {
            Some((_, _, n)) => *n = neighbourhood,
            None => return self.refuse("neighbourhood"),
        }
        self
    }

    /// Vehicle model.
    pub fn vehicle(mut self, vehicle: VehicleSpec) -> Self {
        self.config.vehicle = vehicle;
        self
    }

    /// Control period Δt (s).
    pub fn dt_s(mut self, dt_s: f64) -> Self {
        self.config.dt_s = dt_s;
        self
    }

    /// Robot radius (m).
    pub fn robot_radius_m(mut self, r: f64) -> Self {
        self.config.robot_radius_m = r;
        self
    }

    /// World box.
    pub fn world(mut self, world: WorldBox) -> Self {
        self.config.world = world;
        self
    }

    /// Steps of command latency to compensate (cvm, rnn and your own planner; the others
    /// refuse a non-zero count at `build`).
    pub fn latency_compensation_steps(mut self, steps: usize) -> Self {
        self.config.latency_compensation_steps = steps;
        self
    }

    /// The world the robot predicts in ([`RnnSettings::condition`]; rnn).
    pub fn condition(mut self, condition: Condition) -> Self {
        match &mut self.config.planner {
            RobotPlannerConfig::Rnn(rnn) => rnn.condition = condition,
            _ => return self.refuse("condition"),
        }
        self
    }

    /// Everything a scenario fixes for its robots: Δt, radius, world, vehicle, the `[planner]`
    /// settings the robot's planner has, the world an rnn robot's predictor is told it is in
    /// (`[sensing]`, `[plant]`), and room for its team and obstacles.
    pub fn scenario(mut self, scenario: &swarmcast_core::scenario::Scenario) -> Self {
        let c = &mut self.config;
        c.dt_s = scenario.dt_s;
        c.robot_radius_m = scenario.robot_radius_m;
        c.world = scenario.world;
        c.vehicle = scenario.vehicle;
        let settings = &scenario.planner;
        if let Some((mpc, guide, near)) = c.planner.mpc_parts_mut() {
            (*mpc, *guide, *near) = (settings.mpc.clone(), settings.guide, settings.neighbourhood);
        }
        match &mut c.planner {
            RobotPlannerConfig::Bvc(s) => s.bvc = settings.bvc,
            RobotPlannerConfig::Rnn(s) => {
                s.condition = Condition::of_world(&scenario.sensing, &scenario.plant, scenario.dt_s)
            }
            _ => {}
        }
        self.team_hint = (
            scenario.robots.len().saturating_sub(1),
            scenario.obstacles.len(),
        );
        self
    }

    /// How many other robots and obstacles to reserve room for (more are accepted).
    pub fn team_size_hint(mut self, robots: usize, obstacles: usize) -> Self {
        self.team_hint = (robots, obstacles);
        self
    }

    /// Checks the settings, loads the model if needed and builds the controller.
    pub fn build(self) -> Result<RobotController, BuildError> {
        if let Some(refused) = self.refused {
            return Err(refused);
        }
        let c = &self.config;
        let kind = c.planner.kind();
        if !(c.dt_s.is_finite() && c.dt_s > 0.0 && c.dt_s <= 1.0) {
            return Err(invalid(
                "dt_s",
                format!("must be in (0, 1] s, got {}", c.dt_s),
            ));
        }
        if !(c.robot_radius_m.is_finite() && c.robot_radius_m > 0.0) {
            return Err(invalid(
                "robot_radius_m",
                format!("must be a positive number, got {}", c.robot_radius_m),
            ));
        }
        c.world
            .check(c.robot_radius_m)
            .map_err(|(field, reason)| invalid(field, reason))?;
        c.vehicle
            .check()
            .map_err(|(f, r)| invalid(format!("vehicle.{f}"), r))?;
        check_planner(&c.planner)?;
        let own_planner = self.custom_planner.is_some();
        if c.latency_compensation_steps > 100 {
            return Err(invalid(
                "latency_compensation_steps",
                format!("must be at most 100, got {}", c.latency_compensation_steps),
            ));
        }
        if c.latency_compensation_steps > 0 && !(kind.predicts() || own_planner) {
            return Err(invalid(
                "latency_compensation_steps",
                format!(
                    "a {kind} robot does not compensate latency (cvm, rnn and your own planner do)"
                ),
            ));
        }
        let vehicle = VehicleModel::from_spec(&c.vehicle, c.dt_s);
        let history_range = |field: &str, steps: usize| {
            if (1..=MAX_MODEL_STEPS).contains(&steps) {
                Ok(steps)
            } else {
                Err(invalid(
                    field,
                    format!("history_steps must be in 1..={MAX_MODEL_STEPS}, got {steps}"),
                ))
            }
        };
        if self.custom_predictor.is_some() && !kind.predicts() {
            return Err(invalid(
                "predictor",
                format!("a {kind} robot does not predict its neighbours; give cvm or rnn"),
            ));
        }
        if self.custom_predictor.is_some() && own_planner {
            return Err(invalid(
                "planner",
                "give either your own planner or your own predictor, not both",
            ));
        }
        let mut memory_length = MEMORY_LENGTH;
        let planner: Box<dyn RobotPlanner> = if let Some((planner, steps)) = self.custom_planner {
            memory_length = history_range("planner", steps)?;
            planner
        } else if let RobotPlannerConfig::GoToGoal(_) = c.planner {
            Box::new(GoToGoal::new(vehicle))
        } else {
            let (settings, guide, near) = c.planner.mpc_parts().expect("an MPC-based planner");
            let mpc = MpcConfig::new(settings.clone(), vehicle, c.robot_radius_m, c.world)
                .for_robot(self.id);
            // Room for the neighbourhood (and a few reachable beyond it), not the whole team.
            let (robots, obstacles) = (
                self.team_hint.0.min(2 * near.max_robots) + 1,
                self.team_hint.1.min(2 * near.max_obstacles),
            );
            let (guide, near) = (*guide, *near);
            match (&c.planner, self.custom_predictor) {
                (_, Some((predictor, steps))) => {
                    memory_length = history_range("predictor", steps)?;
                    Box::new(
                        PredictiveMpc::new(predictor, mpc, robots, obstacles)
                            .with_neighbourhood(near)
                            .with_guide(guide),
                    )
                }
                (RobotPlannerConfig::Rnn(rnn), None) => {
                    let predictor = match self.lstm {
                        Some(p) => p,
                        None => rnn.model.predictor()?,
                    };
                    let model = &predictor.network().config;
                    check_model(model, c.dt_s, mpc.horizon())?;
                    memory_length = model.history;
                    let mut predictor = predictor
                        .with_neighbourhood(near)
                        .with_condition(rnn.condition);
                    if let Some(products) = rnn.products {
                        predictor = predictor.with_products(products);
                    }
                    Box::new(
                        PredictiveMpc::new(predictor, mpc, robots, obstacles)
                            .with_neighbourhood(near)
                            .with_guide(guide),
                    )
                }
                (RobotPlannerConfig::Bvc(bvc), None) => Box::new(
                    BufferedVoronoi::new(mpc, bvc.bvc, robots, obstacles)
                        .with_neighbourhood(near)
                        .with_guide(guide),
                ),
                _ => Box::new(
                    PredictiveMpc::new(ConstantVelocityPredictor, mpc, robots, obstacles)
                        .with_neighbourhood(near)
                        .with_guide(guide),
                ),
            }
        };
        let latency = c.latency_compensation_steps;
        let mut memory = ObservationMemory::new(memory_length);
        memory.dt_s = c.dt_s;
        Ok(RobotController {
            id: self.id,
            kind,
            planner,
            memory,
            vehicle,
            dt_s: c.dt_s,
            robot_radius_m: c.robot_radius_m,
            in_flight: vec![Control::zeros(); latency],
            last_time_s: None,
            step: 0,
            current: RobotObservation::new(0.0, Default::default(), [0.0; 3]),
        })
    }
}

/// Checks the planner's own settings; the field is named with its table (`planner.mpc.horizon`).
fn check_planner(planner: &RobotPlannerConfig) -> Result<(), BuildError> {
    let within = |table: &str, check: Result<(), (String, String)>| {
        check.map_err(|(f, r)| invalid(format!("planner.{table}.{f}"), r))
    };
    if let Some((mpc, guide, near)) = planner.mpc_parts() {
        within("mpc", mpc.check())?;
        within("guide", guide.check())?;
        within("neighbourhood", near.check())?;
    }
    match planner {
        RobotPlannerConfig::Bvc(s) => within("bvc", s.bvc.check()),
        RobotPlannerConfig::Rnn(s) => within(
            "condition",
            s.condition.check().map_err(|(f, r)| (f.to_string(), r)),
        ),
        _ => Ok(()),
    }
}

/// The model must sample at the control period and predict at least the NMPC's horizon.
fn check_model(
    model: &swarmcast_lstm::ModelConfig,
    dt_s: f64,
    mpc_horizon: usize,
) -> Result<(), BuildError> {
    if (model.dt_s - dt_s).abs() > 1e-9 {
        return Err(invalid(
            "model.dt_s",
            format!(
                "the model samples every {} s but the robot plans every {dt_s} s",
                model.dt_s
            ),
        ));
    }
    if model.history == 0 || model.history > MAX_MODEL_STEPS {
        return Err(invalid(
            "model.history",
            format!("must be in 1..={MAX_MODEL_STEPS}, got {}", model.history),
        ));
    }
    if model.horizon < mpc_horizon || model.horizon > MAX_MODEL_STEPS {
        return Err(invalid(
            "model.horizon",
            format!(
                "the model predicts {} steps but the NMPC plans {mpc_horizon} (need {mpc_horizon}..={MAX_MODEL_STEPS})",
                model.horizon
            ),
        ));
    }
    Ok(())
}

/// One robot's planner with its memory: id-keyed, time-stamped observations in, commands out.
pub struct RobotController {
    id: BodyId,
    kind: PlannerKind,
    planner: Box<dyn RobotPlanner>,
    memory: ObservationMemory,
    vehicle: VehicleModel,
    dt_s: f64,
    robot_radius_m: f64,
    /// Own commands not yet acting (latency compensation), oldest first.
    in_flight: Vec<Control>,
    last_time_s: Option<f64>,
    step: u64,
    /// The current observation, sorted (a buffer reused from step to step).
    current: RobotObservation,
}

impl RobotController {
    /// A builder for robot `id` with planner `kind` and every other setting at its default.
    pub fn builder(id: BodyId, kind: PlannerKind) -> RobotBuilder {
        let planner = RobotPlannerConfig::of_kind(kind);
        let refused = planner
            .is_none()
            .then(|| invalid("planner", not_per_robot(kind)));
        RobotBuilder {
            id,
            config: RobotConfig::with_planner(planner.unwrap_or_default()),
            lstm: None,
            custom_predictor: None,
            custom_planner: None,
            team_hint: (0, 0),
            refused,
        }
    }

    /// Builds robot `id` from a whole config.
    pub fn from_config(id: BodyId, config: &RobotConfig) -> Result<Self, BuildError> {
        Self::builder(id, config.planner.kind())
            .config(config.clone())
            .build()
    }

    /// The robot's id.
    pub fn id(&self) -> BodyId {
        self.id
    }

    /// Its planner family.
    pub fn kind(&self) -> PlannerKind {
        self.kind
    }

    /// Name for tables and logs (`cvm`, `rnn (latency-compensated)`, …).
    pub fn name(&self) -> String {
        let base = self.planner.name();
        if self.in_flight.is_empty() {
            base
        } else {
            crate::latency_compensated_name(&base)
        }
    }

    /// Control period Δt (s).
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Its memory of what it observed.
    pub fn memory(&self) -> &ObservationMemory {
        &self.memory
    }

    /// Plans one step from `observation` (moved in: no copy).
    pub fn step(&mut self, observation: RobotObservation) -> Result<StepOutput, ObservationError> {
        let mut out = StepOutput::default();
        self.current = observation;
        self.step_current(&mut out)?;
        Ok(out)
    }

    /// Plans one step from `observation` into `out`, reusing their buffers (allocation-free once
    /// warm): the form for control loops.
    pub fn step_into(
        &mut self,
        observation: &RobotObservation,
        out: &mut StepOutput,
    ) -> Result<(), ObservationError> {
        self.current.clone_from(observation);
        self.step_current(out)
    }

    fn step_current(&mut self, out: &mut StepOutput) -> Result<(), ObservationError> {
        let start = std::time::Instant::now();
        out.clear();
        let obs = &mut self.current;
        // Sorting first makes the id checks allocation-free.
        obs.sort_by_id();
        obs.validate(self.id)?;
        obs.bring_tracks_to_time();
        let step = match self.last_time_s {
            None => 0,
            Some(previous) => {
                if !(obs.time_s > previous) {
                    return Err(ObservationError::TimeNotIncreasing {
                        previous_s: previous,
                        now_s: obs.time_s,
                    });
                }
                // Whole control periods since the last observation (at least one).
                let periods = ((obs.time_s - previous) / self.dt_s)
                    .round()
                    .clamp(1.0, 1e12) as u64;
                out.skipped_periods = periods - 1;
                self.step + periods
            }
        };
        let own = AgentObservation {
            position: obs.own.position_m,
            velocity: obs.own.velocity_mps,
        };
        let id = self.id;
        self.memory.record(
            step,
            std::iter::once((id, own)).chain(obs.robots.iter().map(|r| {
                (
                    r.id,
                    AgentObservation {
                        position: r.position_m,
                        velocity: r.velocity_mps,
                    },
                )
            })),
            obs.obstacles.iter().map(|o| {
                (
                    o.id,
                    ObstacleObservation {
                        position: o.position_m,
                        velocity: o.velocity_mps,
                        semi_axes: o.semi_axes_m,
                    },
                )
            }),
        );
        self.last_time_s = Some(obs.time_s);
        self.step = step;
        let ego_index = self
            .memory
            .index_of(id)
            .expect("the robot itself was recorded");
        let input = PlanInput {
            observation: obs,
            state: obs.own.to_state(),
            memory: &self.memory,
            ego_index,
            commands_in_flight: &self.in_flight,
            dt_s: self.dt_s,
            robot_radius_m: self.robot_radius_m,
        };
        self.planner.plan(&input, out);
        if !self.in_flight.is_empty() {
            // What the robot will apply: clamped, a non-finite command replaced by zero input.
            let u = out.command.control;
            let applied = if u.iter().all(|v| v.is_finite()) {
                self.vehicle.clamp_control(&u)
            } else {
                Control::zeros()
            };
            self.in_flight.remove(0);
            self.in_flight.push(applied);
        }
        out.command.planning_time_s = start.elapsed().as_secs_f64();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_builder_checks_settings_and_the_model_against_the_mpc() {
        let err = |b: RobotBuilder| b.build().err().expect("must fail").to_string();
        assert!(err(RobotController::builder(0, PlannerKind::Centralized)).contains("planner"));
        assert!(err(RobotController::builder(0, PlannerKind::Rnn).dt_s(0.1)).contains("model.dt_s"));
        let long = MpcSettings::default().with_horizon(30);
        assert!(
            err(RobotController::builder(0, PlannerKind::Rnn).mpc(long)).contains("model.horizon")
        );
        let bad = MpcSettings {
            tolerance: f64::NAN,
            ..MpcSettings::default()
        };
        assert!(
            err(RobotController::builder(0, PlannerKind::Cvm).mpc(bad)).contains("mpc.tolerance")
        );
        assert!(RobotController::builder(0, PlannerKind::Rnn)
            .build()
            .is_ok());
        let text = "[planner]\nkind = \"bvc\"\n[planner.mpc]\nhorizon = 15\n";
        let config: RobotConfig = toml::from_str(text).unwrap();
        let robot = RobotController::from_config(3, &config).unwrap();
        assert_eq!(
            (robot.id(), robot.kind(), robot.name()),
            (3, PlannerKind::Bvc, "bvc".into())
        );
        assert!(toml::from_str::<RobotConfig>("planer = \"bvc\"").is_err());
    }

    #[test]
    fn observations_must_move_forward_in_time() {
        let mut robot = RobotController::builder(0, PlannerKind::GoToGoal)
            .build()
            .unwrap();
        let at = |t: f64| {
            RobotObservation::new(
                t,
                swarmcast_core::observation::EgoState::new([0.0, 0.0, 1.0], [0.0; 3]),
                [1.0, 0.0, 1.0],
            )
        };
        robot.step(at(1.0)).unwrap();
        assert!(matches!(
            robot.step(at(1.0)),
            Err(ObservationError::TimeNotIncreasing { .. })
        ));
        robot.step(at(1.05)).unwrap();
        let mut nan = at(1.1);
        nan.goal_m[0] = f64::NAN;
        assert!(robot.step(nan).is_err());
    }
}
