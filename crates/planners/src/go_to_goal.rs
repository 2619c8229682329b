//! The `go-to-goal` reference planner: saturated feedback towards the goal, **no collision
//! avoidance**. It is a baseline to exercise the simulation loop, not a planner of the paper.

use swarmcast_core::model::{Control, Vehicle, VehicleModel};

use crate::robot_planner::{PlanInput, RobotPlanner, StepOutput};

/// Cascade of a saturated position loop and a velocity loop that inverts the vehicle model.
#[derive(Clone, Copy, Debug)]
pub struct GoToGoal {
    /// The vehicle (its parameters invert the velocity loop).
    pub vehicle: VehicleModel,
    /// Position gain (1/s): desired velocity = gain · (goal − position), saturated.
    pub position_gain: f64,
    /// Velocity gain (1/s): desired acceleration = gain · (desired − current velocity).
    pub velocity_gain: f64,
    /// Horizontal speed limit of the desired velocity (m/s).
    pub max_speed_mps: f64,
}

impl Default for GoToGoal {
    fn default() -> Self {
        Self::new(VehicleModel::default())
    }
}

impl GoToGoal {
    /// The baseline for `vehicle` with the default gains.
    pub fn new(vehicle: VehicleModel) -> Self {
        Self {
            vehicle,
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

    fn plan(&mut self, input: &PlanInput<'_>, out: &mut StepOutput) {
        let x = &input.state;
        let goal = input.observation.goal_m;
        let error = [goal[0] - x[0], goal[1] - x[1], goal[2] - x[2]];
        let mut desired = error.map(|e| self.position_gain * e);
        let horizontal = (desired[0].powi(2) + desired[1].powi(2)).sqrt();
        if horizontal > self.max_speed_mps {
            desired[0] *= self.max_speed_mps / horizontal;
            desired[1] *= self.max_speed_mps / horizontal;
        }
        let vz_max = self.vehicle.max_velocity_mps()[2];
        desired[2] = desired[2].clamp(-vz_max, vz_max);
        out.command.control = match &self.vehicle {
            VehicleModel::Bebop2(bebop) => {
                let p = &bebop.params;
                // Acceleration that tracks the desired velocity, with the drag compensated.
                let ax = self.velocity_gain * (desired[0] - x[3]) + p.drag_x * x[3];
                let ay = self.velocity_gain * (desired[1] - x[4]) + p.drag_y * x[4];
                // v̇_x = g·tan(pitch), v̇_y = −g·tan(roll); attitude settles at gain·command.
                let pitch_cmd = (ax / p.gravity).atan() / p.gain_pitch;
                let roll_cmd = (-ay / p.gravity).atan() / p.gain_roll;
                Control::new(roll_cmd, pitch_cmd, desired[2] / p.gain_vz)
            }
            VehicleModel::PointMass(m) => {
                let k = m.params.drag_per_s;
                let a = |i: usize| self.velocity_gain * (desired[i] - x[3 + i]) + k * x[3 + i];
                self.vehicle.clamp_control(&Control::new(a(0), a(1), a(2)))
            }
        };
        out.command.plan.clear();
        out.command.solver_failed = false;
    }
}
