//! The Bebop 2 command convention on the bus: `swarmcast_core::bebop` converts between the
//! NMPC's control and the driver's `cmd_vel` fields; this module puts those fields in the ROS 2
//! `geometry_msgs/Twist` message.

pub use swarmcast_core::bebop::{CmdVel, DriverSettings};
use swarmcast_core::model::Control;

use crate::ros::msg::{Twist, Vector3};
use crate::transport::{Result, RuntimeError};

fn vector(v: [f64; 3]) -> Vector3 {
    Vector3 {
        x: v[0],
        y: v[1],
        z: v[2],
    }
}

/// The `Twist` of a `cmd_vel`.
pub fn twist(cmd_vel: &CmdVel) -> Twist {
    Twist {
        linear: vector(cmd_vel.linear),
        angular: vector(cmd_vel.angular),
    }
}

/// The `cmd_vel` fields of a `Twist`.
pub fn cmd_vel_of(twist: &Twist) -> CmdVel {
    CmdVel {
        linear: [twist.linear.x, twist.linear.y, twist.linear.z],
        angular: [twist.angular.x, twist.angular.y, twist.angular.z],
    }
}

/// The Bebop `Twist` of `control` under `driver` ([`DriverSettings::cmd_vel`]).
pub fn to_twist(driver: &DriverSettings, control: &Control) -> Twist {
    twist(&driver.cmd_vel(control))
}

/// The control a drone with `driver` flies for `twist` ([`DriverSettings::control`]).
pub fn to_control(driver: &DriverSettings, twist: &Twist) -> Control {
    driver.control(&cmd_vel_of(twist))
}

/// Checks that the arena and a robot process can fly `scenario` with `driver`: Bebop 2 drones
/// (the commands are the Bebop driver's) and driver settings in range, the field named on error.
pub(crate) fn check_bebop_flight(
    scenario: &swarmcast_core::scenario::Scenario,
    driver: &DriverSettings,
) -> Result<()> {
    if !matches!(
        scenario.vehicle,
        swarmcast_core::model::VehicleSpec::Bebop2(_)
    ) {
        return Err(RuntimeError::Invalid {
            field: "scenario.vehicle".into(),
            reason: "the robot runtime flies Bebop 2 drones (`[vehicle] type = \"bebop2\"`): its commands are the Bebop driver's".into(),
        });
    }
    driver.check().map_err(|e| RuntimeError::Invalid {
        field: format!("driver.{}", e.option),
        reason: e.reason,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn twists_carry_the_cmd_vel_fields_both_ways() {
        let s = DriverSettings::default();
        let c = Control::from([0.1, -0.05, 0.3]);
        let t = to_twist(&s, &c);
        assert_eq!([t.linear.x, t.linear.y, t.linear.z], s.cmd_vel(&c).linear);
        assert_eq!(to_control(&s, &t), s.control(&s.cmd_vel(&c)));
    }
}
