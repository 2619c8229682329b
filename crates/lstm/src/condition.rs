//! The world a prediction is made in, as the predicting robot knows it: an input of conditioned
//! models.
//!
//! A network trained on the true states reads the Kalman filter's velocity noise as motion; one
//! trained on noisy estimates smooths away what the true states show. A conditioned model is told
//! which world it is in — whether its inputs are filter estimates, the position noise the filter
//! is configured with, the command latency of the team's plant — as three numbers appended to the
//! decoder's input, and was trained over all of them (`docs/notes/training-log.md`). These are settings a
//! robot is configured with (motion capture's noise, its latency), never quantities measured
//! from the states it predicts.

use serde::{Deserialize, Serialize};
use swarmcast_core::scenario::{PlantSpec, SensingSpec};

/// Number of condition inputs of a conditioned model.
pub const CONDITION_INPUTS: usize = 3;

/// Largest scaled value of a condition input: a world far beyond the training range is read as
/// the farthest trained one, not as an input the network never saw.
const MAX_SCALED: f64 = 4.0;

/// The world of a prediction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Condition {
    /// The inputs are Kalman estimates of sampled positions (false: the true states).
    pub estimated: bool,
    /// Standard deviation of each position sample the filter is configured with (m); 0 for the
    /// true states.
    pub position_std_m: f64,
    /// Time from a planner's command to the robot applying it (s).
    pub command_delay_s: f64,
}

impl Condition {
    /// The true states and the ideal plant (the demonstrations' world).
    pub const TRUE_STATES: Condition = Condition {
        estimated: false,
        position_std_m: 0.0,
        command_delay_s: 0.0,
    };

    /// The condition of a robot that senses as `sensing` says and flies `plant` at `dt_s` per
    /// step: estimated whenever the sensing is not perfect, with the filter's own measurement
    /// noise (at least 0.1 mm, [`SensingSpec::filter_settings`]).
    pub fn of_world(sensing: &SensingSpec, plant: &PlantSpec, dt_s: f64) -> Self {
        let estimated = !sensing.is_perfect();
        Self {
            estimated,
            position_std_m: if estimated {
                sensing.filter_settings().position_std_m
            } else {
                0.0
            },
            command_delay_s: plant.command_delay_steps as f64 * dt_s,
        }
    }

    /// Checks the values; on error the field and why.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if !(self.position_std_m.is_finite() && (0.0..=0.5).contains(&self.position_std_m)) {
            return Err((
                "position_std_m",
                format!("must be in [0, 0.5] m, got {}", self.position_std_m),
            ));
        }
        if !(self.command_delay_s.is_finite() && (0.0..=10.0).contains(&self.command_delay_s)) {
            return Err((
                "command_delay_s",
                format!("must be in [0, 10] s, got {}", self.command_delay_s),
            ));
        }
        Ok(())
    }

    /// The network's inputs under `scale`: [estimated (0 or 1), σ / scale, delay / scale], each
    /// clamped to [0, 4].
    ///
    /// Estimates of positions sampled with at most [`ConditionScale::exact_below_m`] of noise
    /// are read as the true states (flag and noise 0).
    pub fn inputs(&self, scale: &ConditionScale) -> [f32; CONDITION_INPUTS] {
        let scaled = |v: f64, s: f64| (v / s).clamp(0.0, MAX_SCALED) as f32;
        let estimated = self.estimated && self.position_std_m > scale.exact_below_m;
        [
            if estimated { 1.0 } else { 0.0 },
            if estimated {
                scaled(self.position_std_m, scale.position_std_m)
            } else {
                0.0
            },
            scaled(self.command_delay_s, scale.command_delay_s),
        ]
    }
}

/// How a conditioned model scales its condition inputs (the `conditioning` field of its
/// `config.json`): each value is divided by its scale.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConditionScale {
    /// Position noise that reads as 1 (m).
    pub position_std_m: f64,
    /// Command latency that reads as 1 (s).
    pub command_delay_s: f64,
    /// The query and other-robot encoders also read the condition at every step (otherwise
    /// only the decoder does).
    #[serde(default)]
    pub encoders: bool,
    /// Filter estimates of positions sampled with at most this noise (m) are read as the true
    /// states, in training and in prediction alike (0: never). Below about half a millimetre the
    /// filter's velocities are as good as exact, and a model told "true states" predicts them
    /// better (`docs/notes/one-model.md`, "Filtered exact positions").
    #[serde(default)]
    pub exact_below_m: f64,
}

impl Default for ConditionScale {
    /// 2 cm and 200 ms: the middle of the trained noise range and the trained latency.
    fn default() -> Self {
        Self {
            position_std_m: 0.02,
            command_delay_s: 0.2,
            encoders: true,
            exact_below_m: 0.0,
        }
    }
}

impl ConditionScale {
    /// Checks that both scales are positive and finite and the exact-state threshold in
    /// [0, 0.01] m; on error the field and why.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if !(self.exact_below_m.is_finite() && (0.0..=0.01).contains(&self.exact_below_m)) {
            return Err((
                "conditioning.exact_below_m",
                format!("must be in [0, 0.01] m, got {}", self.exact_below_m),
            ));
        }
        for (field, v) in [
            ("conditioning.position_std_m", self.position_std_m),
            ("conditioning.command_delay_s", self.command_delay_s),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 1e3) {
                return Err((field, format!("must be in (0, 1000], got {v}")));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_world_becomes_scaled_clamped_inputs() {
        let scale = ConditionScale::default();
        assert_eq!(Condition::TRUE_STATES.inputs(&scale), [0.0, 0.0, 0.0]);
        let filtered = SensingSpec {
            filter_velocities: true,
            ..SensingSpec::default()
        };
        let c = Condition::of_world(&filtered, &PlantSpec::default(), 0.05);
        assert!(c.estimated && c.position_std_m == 1e-4 && c.command_delay_s == 0.0);
        let noisy = SensingSpec {
            position_std_m: 0.04,
            ..SensingSpec::default()
        };
        let plant = PlantSpec {
            command_delay_steps: 4,
            velocity_noise_std_mps: 0.05,
        };
        let inputs = Condition::of_world(&noisy, &plant, 0.05).inputs(&scale);
        assert_eq!(inputs[0], 1.0);
        assert!((inputs[1] - 2.0).abs() < 1e-6 && (inputs[2] - 1.0).abs() < 1e-6);
        let absurd = Condition {
            estimated: true,
            position_std_m: 0.5,
            command_delay_s: 5.0,
        };
        assert_eq!(absurd.inputs(&scale)[1..], [4.0, 4.0]);
    }

    #[test]
    fn estimates_below_the_exact_threshold_read_as_true_states() {
        let scale = ConditionScale {
            exact_below_m: 5e-4,
            ..ConditionScale::default()
        };
        let delayed = |std_m: f64| Condition {
            estimated: true,
            position_std_m: std_m,
            command_delay_s: 0.2,
        };
        assert_eq!(delayed(1e-4).inputs(&scale), [0.0, 0.0, 1.0]);
        assert_eq!(delayed(5e-4).inputs(&scale), [0.0, 0.0, 1.0]);
        let above = delayed(1e-3).inputs(&scale);
        assert_eq!(above[0], 1.0);
        assert!((above[1] - 0.05).abs() < 1e-6);
        // Without a threshold every estimate reads as one.
        assert_eq!(delayed(1e-4).inputs(&ConditionScale::default())[0], 1.0);
        assert!(ConditionScale {
            exact_below_m: -1.0,
            ..scale
        }
        .check()
        .is_err());
    }
}
