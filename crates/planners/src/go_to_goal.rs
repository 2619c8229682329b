//! The `go-to-goal` reference planner: saturated feedback towards the goal, **no collision
//! avoidance**. It is a baseline to exercise the simulation loop, not a planner of the paper.

use swarmcast_core::model::{BebopParams, Control};
use swarmcast_core::sim::{Observation, RobotCommand, RobotPlanner};

/// Cascade of a saturated position loop and a velocity loop that inverts the Bebop model.
#[derive(Clone, Copy, Debug)]
pub struct GoToGoal {
    /// Model parameters (gains, drag, bounds).
    pub params: BebopParams,
    /// Position gain (1/s): desired velocity = gain · (goal − position), saturated.
    pub position_gain: f64,
    /// Velocity gain (1/s): desired acceleration = gain · (desired − current velocity).
    pub velocity_gain: f64,
    /// Horizontal speed limit of the desired velocity (m/s).
    pub max_speed_mps: f64,
}

impl Default for GoToGoal {
    fn default() -> Self {
        Self {
            params: BebopParams::default(),
            position_gain: 1.2,
            velocity_gain: 2.5,
            max_speed_mps: 1.5,
        }
    }
}

impl RobotPlanner for GoToGoal {
    fn name(&self) -> String {
        "go-to-goal".into()
    }

    fn plan(&mut self, obs: &Observation<'_>, out: &mut RobotCommand) {
        let p = &self.params;
        let x = obs.ego_state;
        let error = [
            obs.ego_goal[0] - x[0],
            obs.ego_goal[1] - x[1],
            obs.ego_goal[2] - x[2],
        ];
        let mut desired = error.map(|e| self.position_gain * e);
        let horizontal = (desired[0].powi(2) + desired[1].powi(2)).sqrt();
        if horizontal > self.max_speed_mps {
            desired[0] *= self.max_speed_mps / horizontal;
            desired[1] *= self.max_speed_mps / horizontal;
        }
        desired[2] = desired[2].clamp(-p.max_vz_mps, p.max_vz_mps);
        // Acceleration that tracks the desired velocity, with the drag compensated.
        let ax = self.velocity_gain * (desired[0] - x[3]) + p.drag_x * x[3];
        let ay = self.velocity_gain * (desired[1] - x[4]) + p.drag_y * x[4];
        // v̇_x = g·tan(pitch), v̇_y = −g·tan(roll); attitude settles at gain·command.
        let pitch_cmd = (ax / p.gravity).atan() / p.gain_pitch;
        let roll_cmd = (-ay / p.gravity).atan() / p.gain_roll;
        let vz_cmd = desired[2] / p.gain_vz;
        out.control = Control::new(roll_cmd, pitch_cmd, vz_cmd);
        out.plan.clear();
        out.solver_failed = false;
    }
}
