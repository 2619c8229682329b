//! The Parrot Bebop 2 command convention of the ROS driver (`bebop_autonomy`), with no
//! middleware attached: a ROS 2 or DDS node, a Python loop or the zenoh runtime all turn the
//! NMPC's control into the driver's `cmd_vel` with [`DriverSettings::cmd_vel`].
//!
//! `cmd_vel` is a `geometry_msgs/Twist` whose fields are fractions in [−1, 1] of the drone's
//! settings: `linear.x` forward tilt (pitch, nose down > 0, accelerates along +x), `linear.y`
//! leftward tilt (roll left > 0, accelerates along +y), `linear.z` vertical speed (up > 0),
//! `angular.z` yaw rate (counter-clockwise > 0; swarmcast holds yaw, so 0). With swarmcast's
//! convention (roll > 0 accelerates along −y, pitch > 0 along +x, in a world frame with yaw 0):
//!
//! `linear.x = pitch_cmd / max_tilt`, `linear.y = −roll_cmd / max_tilt`,
//! `linear.z = vz_cmd / max_vertical_speed`, `angular.z = 0`.

use serde::{Deserialize, Serialize};

use crate::model::Control;
use crate::option_error::OptionError;
use crate::world::Vec3;

/// The drone's own limits (its driver settings) that `cmd_vel` fractions refer to.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DriverSettings {
    /// Maximum tilt (rad), the driver's `PilotingSettingsMaxTiltCurrent` (degrees there).
    pub max_tilt_rad: f64,
    /// Maximum vertical speed (m/s), `SpeedSettingsMaxVerticalSpeedCurrent`.
    pub max_vertical_speed_mps: f64,
}

/// The fields of a `geometry_msgs/Twist` `cmd_vel`, as plain numbers (fractions in [−1, 1]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CmdVel {
    /// `linear.{x, y, z}`: forward tilt, leftward tilt, vertical speed.
    pub linear: Vec3,
    /// `angular.{x, y, z}`: `z` is the yaw rate; swarmcast sends 0.
    pub angular: Vec3,
}

/// The largest tilt setting accepted (rad): 34°, beyond any Bebop 2 setting.
pub const MAX_TILT_RAD: f64 = 0.6;
/// The largest vertical speed setting accepted (m/s).
pub const MAX_VERTICAL_SPEED_MPS: f64 = 6.0;

impl Default for DriverSettings {
    /// Equal to the NMPC's input bounds (12°, 1 m/s), so that its commands span [−1, 1].
    fn default() -> Self {
        Self {
            max_tilt_rad: 12.0_f64.to_radians(),
            max_vertical_speed_mps: 1.0,
        }
    }
}

/// A fraction in [−1, 1]; a non-finite value reads as 0 (hover).
fn unit(f: f64) -> f64 {
    if f.is_finite() {
        f.clamp(-1.0, 1.0)
    } else {
        0.0
    }
}

impl DriverSettings {
    /// Checks the settings; the error names the field (`max_tilt_rad`, `max_vertical_speed_mps`).
    pub fn check(&self) -> Result<(), OptionError> {
        if !(self.max_tilt_rad.is_finite()
            && self.max_tilt_rad > 0.0
            && self.max_tilt_rad <= MAX_TILT_RAD)
        {
            return Err(OptionError::new(
                "max_tilt_rad",
                format!(
                    "must be in (0, {:.0}] degrees, got {}",
                    MAX_TILT_RAD.to_degrees(),
                    self.max_tilt_rad.to_degrees()
                ),
            ));
        }
        if !(self.max_vertical_speed_mps.is_finite()
            && self.max_vertical_speed_mps > 0.0
            && self.max_vertical_speed_mps <= MAX_VERTICAL_SPEED_MPS)
        {
            return Err(OptionError::new(
                "max_vertical_speed_mps",
                format!(
                    "must be in (0, {MAX_VERTICAL_SPEED_MPS}] m/s, got {}",
                    self.max_vertical_speed_mps
                ),
            ));
        }
        Ok(())
    }

    /// The `cmd_vel` of `control` = `[roll_cmd rad, pitch_cmd rad, vz_cmd m/s]`, each field
    /// clamped to [−1, 1] (non-finite values become 0: hover).
    pub fn cmd_vel(&self, control: &Control) -> CmdVel {
        CmdVel {
            linear: [
                unit(control[1] / self.max_tilt_rad),
                unit(-control[0] / self.max_tilt_rad),
                unit(control[2] / self.max_vertical_speed_mps),
            ],
            angular: [0.0; 3],
        }
    }

    /// The control a drone with these settings flies for `cmd_vel` (fields clamped to [−1, 1];
    /// non-finite fields read as 0; the yaw rate is ignored).
    pub fn control(&self, cmd_vel: &CmdVel) -> Control {
        Control::from([
            -unit(cmd_vel.linear[1]) * self.max_tilt_rad,
            unit(cmd_vel.linear[0]) * self.max_tilt_rad,
            unit(cmd_vel.linear[2]) * self.max_vertical_speed_mps,
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signs_follow_the_driver_and_the_bounds_map_to_one() {
        let s = DriverSettings::default();
        let max = 12.0_f64.to_radians();
        // Pitch forward (accelerate +x) → +linear.x; roll right (accelerate −y) → −linear.y.
        let t = s.cmd_vel(&Control::from([max, max, 1.0]));
        assert!((t.linear[0] - 1.0).abs() < 1e-12 && (t.linear[1] + 1.0).abs() < 1e-12);
        assert!((t.linear[2] - 1.0).abs() < 1e-12 && t.angular[2] == 0.0);
        let back = s.control(&s.cmd_vel(&Control::from([0.1, -0.05, 0.3])));
        assert!((back - Control::from([0.1, -0.05, 0.3])).amax() < 1e-15);
        // Beyond the settings: clamped; garbage: hover.
        assert_eq!(
            s.cmd_vel(&Control::from([1.0, -1.0, 5.0])).linear,
            [-1.0, -1.0, 1.0]
        );
        assert_eq!(
            s.cmd_vel(&Control::from([f64::NAN, 0.0, 0.0])).linear[1],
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
            assert_eq!(s.control(&s.cmd_vel(&c)), c);
        }
    }

    #[test]
    fn settings_out_of_range_name_their_field() {
        let tilt = DriverSettings {
            max_tilt_rad: 1.0,
            ..DriverSettings::default()
        };
        assert_eq!(tilt.check().unwrap_err().option, "max_tilt_rad");
        let climb = DriverSettings {
            max_vertical_speed_mps: f64::NAN,
            ..DriverSettings::default()
        };
        assert_eq!(climb.check().unwrap_err().option, "max_vertical_speed_mps");
        assert!(DriverSettings::default().check().is_ok());
    }
}
