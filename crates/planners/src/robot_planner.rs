//! The seam between a robot's controller and its planner: what a [`RobotPlanner`] sees at one
//! step ([`PlanInput`]) and what the step returns ([`StepOutput`]).

use serde::{Deserialize, Serialize};
use swarmcast_core::model::{Control, State};
use swarmcast_core::observation::{BodyId, RobotObservation};
use swarmcast_core::predict::ObservationMemory;
use swarmcast_core::sim::RobotCommand;
use swarmcast_core::world::Vec3;
use swarmcast_mpc::SolveReport;

/// Observation history length T_O of the CVM robots and the memory's default (samples).
pub const MEMORY_LENGTH: usize = 20;

/// What a [`RobotPlanner`] sees at one step: the checked observation (robots and obstacles in
/// ascending id order) and the robot's memory, which already holds it.
#[derive(Clone, Copy, Debug)]
pub struct PlanInput<'a> {
    /// This step's observation, sorted by id.
    pub observation: &'a RobotObservation,
    /// The robot's own full state.
    pub state: State,
    /// The robot's id-keyed history, this observation included.
    pub memory: &'a ObservationMemory,
    /// The robot's own index in `memory`.
    pub ego_index: usize,
    /// The robot's own commands issued but not yet acting (latency compensation), oldest first;
    /// empty without compensation.
    pub commands_in_flight: &'a [Control],
    /// Control period Δt (s).
    pub dt_s: f64,
    /// Robot radius (m).
    pub robot_radius_m: f64,
}

/// A planner for one robot that sees only its own observations (decentralized, no
/// communication). It may keep its own memory.
pub trait RobotPlanner: Send {
    /// Short name for tables and logs.
    fn name(&self) -> String;
    /// Plans one step: must set `out.command.control`; may fill the plan, the predictions and the
    /// solve report.
    fn plan(&mut self, input: &PlanInput<'_>, out: &mut StepOutput);
}

/// What one step returns.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct StepOutput {
    /// The command (`control`: `[roll_cmd (rad), pitch_cmd (rad), vz_cmd (m/s)]` for the Bebop,
    /// `[a_x, a_y, a_z]` (m/s²) for the point mass), the plan (positions at t + kΔt, k = 1…N, m),
    /// the solver-failure flag (the planner's fallback acted) and the time spent (s).
    pub command: RobotCommand,
    /// Ids of the neighbours predicted this step.
    pub prediction_ids: Vec<BodyId>,
    /// Their predicted positions (m), `prediction_horizon` per id, in the order of the ids.
    pub predictions_m: Vec<Vec3>,
    /// Stages per prediction.
    pub prediction_horizon: usize,
    /// The NMPC's report (`None` for planners without one).
    pub solve: Option<SolveReport>,
    /// Control periods Δt that passed since the previous observation without one (0 when the
    /// robot is stepped once per period). The time since then is rounded to whole periods; the
    /// memory holds every body's last sample through them.
    #[serde(default)]
    pub skipped_periods: u64,
}

impl StepOutput {
    /// The predicted positions of neighbour `id` (m), if it was predicted.
    pub fn prediction(&self, id: BodyId) -> Option<&[Vec3]> {
        let i = self.prediction_ids.iter().position(|&x| x == id)?;
        let h = self.prediction_horizon;
        Some(&self.predictions_m[i * h..(i + 1) * h])
    }

    /// Every prediction as (id, positions).
    pub fn predictions(&self) -> impl Iterator<Item = (BodyId, &[Vec3])> + '_ {
        let h = self.prediction_horizon.max(1);
        self.prediction_ids
            .iter()
            .copied()
            .zip(self.predictions_m.chunks(h))
    }

    /// Empties every field for the next step, keeping the buffers.
    pub(crate) fn clear(&mut self) {
        self.command.plan.clear();
        self.command.solver_failed = false;
        self.command.planning_time_s = 0.0;
        self.command.prediction_time_s = 0.0;
        self.prediction_ids.clear();
        self.predictions_m.clear();
        self.prediction_horizon = 0;
        self.solve = None;
        self.skipped_periods = 0;
    }
}
