//! The Parrot Bebop 2 command convention of the ROS driver (`bebop_autonomy`): `cmd_vel` is a
//! `geometry_msgs/Twist` whose fields are fractions in [−1, 1] of the drone's settings —
//! `linear.x` forward tilt (pitch, nose down > 0, accelerates along +x), `linear.y` leftward tilt
//! (roll left > 0, accelerates along +y), `linear.z` vertical speed (up > 0), `angular.z` yaw
//! rate (counter-clockwise > 0; swarmcast holds yaw, so 0). With swarmcast's convention
//! (roll > 0 accelerates along −y, pitch > 0 along +x, in a world frame with yaw 0):
//!
//! `linear.x = pitch_cmd / max_tilt`, `linear.y = −roll_cmd / max_tilt`,
//! `linear.z = vz_cmd / max_vertical_speed`, `angular.z = 0`.

use serde::{Deserialize, Serialize};
use swarmcast_core::model::Control;

use crate::ros::msg::{Twist, Vector3};
use crate::transport::{Result, RuntimeError};

/// The drone's own limits (its driver settings) that `cmd_vel` fractions refer to.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DriverSettings {
    /// Maximum tilt (rad), the driver's `PilotingSettingsMaxTiltCurrent` (degrees there).
    pub max_tilt_rad: f64,
    /// Maximum vertical speed (m/s), `SpeedSettingsMaxVerticalSpeedCurrent`.
    pub max_vertical_speed_mps: f64,
}

impl Default for DriverSettings {
    /// Equal to the NMPC's input bounds (12°, 1 m/s), so that its commands span [−1, 1].
    fn default() -> Self {
        Self {
            max_tilt_rad: 12.0_f64.to_radians(),
            max_vertical_speed_mps: 1.0,
        }
    }
}

impl DriverSettings {
    /// Checks the settings (the field is named on error).
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if !(self.max_tilt_rad.is_finite() && self.max_tilt_rad > 0.0 && self.max_tilt_rad <= 0.6) {
            return Err((
                "driver.max_tilt_rad",
                format!(
                    "must be in (0, 34] degrees, got {}",
                    self.max_tilt_rad.to_degrees()
                ),
            ));
        }
        if !(self.max_vertical_speed_mps.is_finite()
            && self.max_vertical_speed_mps > 0.0
            && self.max_vertical_speed_mps <= 6.0)
        {
            return Err((
                "driver.max_vertical_speed_mps",
                format!("must be in (0, 6] m/s, got {}", self.max_vertical_speed_mps),
            ));
        }
        Ok(())
    }

    /// The `cmd_vel` of `control` = `[roll_cmd rad, pitch_cmd rad, vz_cmd m/s]`, each field
    /// clamped to [−1, 1] (non-finite values become 0: hover).
    pub fn to_twist(&self, control: &Control) -> Twist {
        let fraction = |v: f64, max: f64| {
            let f = v / max;
            if f.is_finite() {
                f.clamp(-1.0, 1.0)
            } else {
                0.0
            }
        };
        Twist {
            linear: Vector3 {
                x: fraction(control[1], self.max_tilt_rad),
                y: fraction(-control[0], self.max_tilt_rad),
                z: fraction(control[2], self.max_vertical_speed_mps),
            },
            angular: Vector3::default(),
        }
    }

    /// The control a drone with these settings flies for `twist` (fields clamped to [−1, 1];
    /// non-finite fields read as 0).
    pub fn to_control(&self, twist: &Twist) -> Control {
        let unit = |f: f64| {
            if f.is_finite() {
                f.clamp(-1.0, 1.0)
            } else {
                0.0
            }
        };
        Control::from([
            -unit(twist.linear.y) * self.max_tilt_rad,
            unit(twist.linear.x) * self.max_tilt_rad,
            unit(twist.linear.z) * self.max_vertical_speed_mps,
        ])
    }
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
    driver
        .check()
        .map_err(|(field, reason)| RuntimeError::Invalid {
            field: field.into(),
            reason,
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signs_follow_the_driver_and_the_bounds_map_to_one() {
        let s = DriverSettings::default();
        let max = 12.0_f64.to_radians();
        // Pitch forward (accelerate +x) → +linear.x; roll right (accelerate −y) → −linear.y.
        let t = s.to_twist(&Control::from([max, max, 1.0]));
        assert!((t.linear.x - 1.0).abs() < 1e-12 && (t.linear.y + 1.0).abs() < 1e-12);
        assert!((t.linear.z - 1.0).abs() < 1e-12 && t.angular.z == 0.0);
        let back = s.to_control(&s.to_twist(&Control::from([0.1, -0.05, 0.3])));
        assert!((back - Control::from([0.1, -0.05, 0.3])).amax() < 1e-15);
        // Beyond the settings: clamped; garbage: hover.
        let big = s.to_twist(&Control::from([1.0, -1.0, 5.0]));
        assert_eq!(
            (big.linear.x, big.linear.y, big.linear.z),
            (-1.0, -1.0, 1.0)
        );
        assert_eq!(
            s.to_twist(&Control::from([f64::NAN, 0.0, 0.0])).linear.y,
            0.0
        );
    }

    #[test]
    fn a_power_of_two_tilt_setting_round_trips_exactly() {
        let s = DriverSettings {
            max_tilt_rad: 0.25,
            ..DriverSettings::default()
        };
        for u in [[0.123456789, -0.2, 0.77], [1e-9, 0.2094, -0.999]] {
            let c = Control::from(u);
            assert_eq!(s.to_control(&s.to_twist(&c)), c);
        }
    }
}
