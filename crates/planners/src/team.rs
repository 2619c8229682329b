//! The simulator's bridge to the one-robot API: [`Decentralized`] runs one [`RobotController`]
//! per robot, each fed the [`RobotObservation`] the robot itself would make (ids = robot and
//! obstacle indices), in parallel or one after another.

use rayon::prelude::*;
use swarmcast_core::model::Control;
use swarmcast_core::observation::{
    BodyId, EgoState, RobotObservation, TrackedObstacle, TrackedRobot,
};
use swarmcast_core::sim::{RobotCommand, TeamPlanner, TeamView};

use crate::robot::RobotController;
use crate::robot_planner::StepOutput;

/// One [`RobotController`] per robot, no communication.
pub struct Decentralized {
    robots: Vec<RobotController>,
    observations: Vec<RobotObservation>,
    outputs: Vec<StepOutput>,
    parallel: bool,
    rejected: usize,
}

impl Decentralized {
    /// One controller per robot, in robot order (controller i is robot i, id i).
    pub fn new(robots: Vec<RobotController>) -> Self {
        let n = robots.len();
        Self {
            robots,
            observations: vec![RobotObservation::new(0.0, EgoState::default(), [0.0; 3]); n],
            outputs: vec![StepOutput::default(); n],
            parallel: true,
            rejected: 0,
        }
    }

    /// Plans the robots one after another on the calling thread (for single-threaded timing, or
    /// when episodes already run in parallel).
    pub fn sequential(mut self) -> Self {
        self.parallel = false;
        self
    }

    /// The controllers.
    pub fn robots(&self) -> &[RobotController] {
        &self.robots
    }

    /// Each robot's full output of the last step (predictions and solve reports included).
    pub fn outputs(&self) -> &[StepOutput] {
        &self.outputs
    }

    /// Robot-steps whose observation a controller refused (then the robot got zero input and the
    /// step counts as a solver failure).
    pub fn rejected_observations(&self) -> usize {
        self.rejected
    }
}

/// Fills `obs` with what robot `ego` observes in `view`.
fn observe(view: &TeamView<'_>, ego: usize, obs: &mut RobotObservation) {
    obs.time_s = view.step as f64 * view.dt_s;
    // The own position and velocity as sensed (the truth with perfect sensing); the attitude
    // from the robot's own IMU, i.e. its true state.
    let sensed = &view.robots[ego];
    let x = &view.states[ego];
    obs.own = EgoState::new(sensed.position, sensed.velocity).with_attitude(x[6], x[7]);
    obs.goal_m = view.goals[ego];
    obs.robots.clear();
    obs.robots.extend(
        view.robots
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != ego)
            .map(|(j, r)| TrackedRobot::new(j as BodyId, r.position, r.velocity)),
    );
    obs.obstacles.clear();
    obs.obstacles.extend(
        view.obstacles.iter().enumerate().map(|(o, ob)| {
            TrackedObstacle::new(o as BodyId, ob.position, ob.velocity, ob.semi_axes)
        }),
    );
}

/// One robot's share of a team step: its index, controller, observation buffer, step output
/// and the command it writes.
type TeamSlot<'a> = (
    usize,
    (
        (
            (&'a mut RobotController, &'a mut RobotObservation),
            &'a mut StepOutput,
        ),
        &'a mut RobotCommand,
    ),
);

impl TeamPlanner for Decentralized {
    fn name(&self) -> String {
        let mut names: Vec<String> = self.robots.iter().map(|r| r.name()).collect();
        names.dedup();
        names.join("+")
    }

    fn communicates(&self) -> bool {
        false
    }

    fn plan_team(&mut self, view: &TeamView<'_>, out: &mut [RobotCommand]) {
        assert_eq!(self.robots.len(), out.len(), "one controller per robot");
        let run = |(ego, (((robot, obs), output), command)): TeamSlot<'_>| {
            observe(view, ego, obs);
            let ok = robot.step_into(obs, output).is_ok();
            if ok {
                command.clone_from(&output.command);
            } else {
                command.control = Control::zeros();
                command.plan.clear();
                command.solver_failed = true;
            }
            ok
        };
        let refused = if self.parallel {
            self.robots
                .par_iter_mut()
                .zip(self.observations.par_iter_mut())
                .zip(self.outputs.par_iter_mut())
                .zip(out.par_iter_mut())
                .enumerate()
                .map(run)
                .filter(|ok| !ok)
                .count()
        } else {
            self.robots
                .iter_mut()
                .zip(self.observations.iter_mut())
                .zip(self.outputs.iter_mut())
                .zip(out.iter_mut())
                .enumerate()
                .map(run)
                .filter(|ok| !ok)
                .count()
        };
        self.rejected += refused;
    }
}
