//! A per-step blend of the network's velocities with constant velocity, fitted after training.
//!
//! Over the first steps of the horizon the query's current velocity c is nearly exact, while the
//! network's own output carries an error floor of a few centimetres per second: at the first
//! step a trained model is about 2× constant velocity's error, although it is 2× better at 1 s.
//! The loss hardly sees those millimetres, so the network does not learn them away. The
//! calibration does it in closed form: each step s gets its blend v̂ₛ ← c + αₛ (v̂ₛ − c), with
//! αₛ = θₛ · φ linear in the features φ ([`features`]: a constant, the condition inputs and three
//! terms of the query's speed), fitted by least squares on training windows against each step's
//! true displacement (`swarmcast_learn::calibrate`).

use serde::{Deserialize, Serialize};

use crate::condition::CONDITION_INPUTS;

/// Number of features of a step's blend: a constant, the condition inputs, a hover term and a
/// speed term of the query's speed, and the speed term of an estimated query (its product with
/// the first condition input).
pub const FEATURES: usize = 4 + CONDITION_INPUTS;

/// Speed at which the speed feature saturates (m/s): it tells a slow query from a moving one,
/// and a linear blend in the speed itself would run away at the fastest.
pub const SPEED_SCALE_MPS: f64 = 0.5;

/// Speed at which the hover feature saturates (m/s): a robot holding its position, for which
/// constant velocity is nearly exact over the first steps.
pub const HOVER_SCALE_MPS: f64 = 0.1;

/// The blend keeps between constant velocity (0) and half again the network's step (1.5).
const ALPHA_RANGE: (f64, f64) = (0.0, 1.5);

/// The per-step blend coefficients (the `step_calibration` field of a model's `config.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepCalibration {
    /// Per horizon step, θₛ over [1, estimated, noise, latency, hover, speed, estimated ×
    /// speed] (the condition inputs as the model reads them, 0 for an unconditioned model; hover
    /// and speed as min(|c| / [`HOVER_SCALE_MPS`], 1) and min(|c| / [`SPEED_SCALE_MPS`], 1)).
    pub coefficients: Vec<[f64; FEATURES]>,
    /// Training windows the fit used.
    #[serde(default)]
    pub windows: usize,
}

/// The features of one query: its condition inputs (empty for an unconditioned model) and its
/// current velocity (m/s).
pub fn features(condition_inputs: &[f32], current_mps: [f32; 3]) -> [f64; FEATURES] {
    let mut phi = [0.0; FEATURES];
    phi[0] = 1.0;
    for (slot, v) in phi[1..1 + CONDITION_INPUTS]
        .iter_mut()
        .zip(condition_inputs)
    {
        *slot = f64::from(*v);
    }
    let speed = current_mps
        .iter()
        .map(|v| f64::from(*v).powi(2))
        .sum::<f64>()
        .sqrt();
    // A filter's estimate of a hovering body moves with its noise: the speed says something
    // else there, so estimated queries get a speed term of their own.
    let (slow, moving) = (
        (speed / HOVER_SCALE_MPS).min(1.0),
        (speed / SPEED_SCALE_MPS).min(1.0),
    );
    phi[FEATURES - 3] = slow;
    phi[FEATURES - 2] = moving;
    phi[FEATURES - 1] = moving * phi[1];
    phi
}

impl StepCalibration {
    /// The identity: every step keeps the network's velocity.
    pub fn identity(horizon: usize) -> Self {
        let mut one = [0.0; FEATURES];
        one[0] = 1.0;
        Self {
            coefficients: vec![one; horizon],
            windows: 0,
        }
    }

    /// The blend αₛ of step `step` for features `phi`, kept in [0, 1.5].
    pub fn alpha(&self, step: usize, phi: &[f64; FEATURES]) -> f64 {
        let theta = &self.coefficients[step];
        let a: f64 = theta.iter().zip(phi).map(|(t, f)| t * f).sum();
        a.clamp(ALPHA_RANGE.0, ALPHA_RANGE.1)
    }

    /// Blends one query's predicted velocities (T_H × 3, m/s) with its current velocity.
    pub fn apply(&self, phi: &[f64; FEATURES], current_mps: [f32; 3], velocities: &mut [f32]) {
        for (s, v) in velocities.chunks_exact_mut(3).enumerate() {
            let alpha = self.alpha(s, phi) as f32;
            for d in 0..3 {
                v[d] = current_mps[d] + alpha * (v[d] - current_mps[d]);
            }
        }
    }

    /// Checks one row per horizon step and finite coefficients of a sane size; on error the
    /// field and why.
    pub fn check(&self, horizon: usize) -> Result<(), (&'static str, String)> {
        if self.coefficients.len() != horizon {
            return Err((
                "step_calibration.coefficients",
                format!(
                    "needs one row per horizon step ({horizon}), got {}",
                    self.coefficients.len()
                ),
            ));
        }
        for (s, row) in self.coefficients.iter().enumerate() {
            if row.iter().any(|c| !(c.is_finite() && c.abs() <= 1e3)) {
                return Err((
                    "step_calibration.coefficients",
                    format!("row {s}: needs finite values within ±1000, got {row:?}"),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_identity_keeps_the_network_and_zero_gives_constant_velocity() {
        let current = [0.4, -0.2, 0.1];
        let phi = features(&[0.0, 0.0, 0.0], current);
        assert!((phi[FEATURES - 2] - (0.21f64).sqrt() / SPEED_SCALE_MPS).abs() < 1e-6);
        assert_eq!(phi[FEATURES - 3], 1.0);
        assert_eq!(phi[FEATURES - 1], 0.0);
        assert_eq!(
            features(&[1.0, 0.5, 0.0], [2.0, 0.0, 0.0])[FEATURES - 1],
            1.0
        );
        let network = vec![1.0, 2.0, 3.0, -1.0, 0.5, 0.25];
        let mut v = network.clone();
        StepCalibration::identity(2).apply(&phi, current, &mut v);
        assert_eq!(v, network);
        let mut cvm_first = StepCalibration::identity(2);
        cvm_first.coefficients[0] = [0.0; FEATURES];
        cvm_first.apply(&phi, current, &mut v);
        assert_eq!(&v[..3], &current);
        assert_eq!(&v[3..], &network[3..]);
    }

    #[test]
    fn the_blend_is_clamped_and_a_bad_row_is_named() {
        let mut c = StepCalibration::identity(1);
        c.coefficients[0] = [5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(c.alpha(0, &features(&[], [0.0; 3])), 1.5);
        c.coefficients[0][5] = -100.0;
        assert_eq!(c.alpha(0, &features(&[], [1.0, 0.0, 0.0])), 0.0);
        assert!(c.check(2).is_err());
        c.coefficients[0][1] = f64::NAN;
        assert!(c.check(1).unwrap_err().1.contains("row 0"));
    }
}
