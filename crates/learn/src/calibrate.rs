//! The per-step blend with constant velocity (`swarmcast_lstm::calibration`), fitted in closed
//! form after training.
//!
//! For each horizon step s, αₛ = θₛ · φ minimises Σ |c + αₛ (v̂ₛ − c) − vₛ|² over training
//! windows and axes, where v̂ₛ is the trained network's velocity (through the same f32 path the
//! robots fly), c the query's current velocity as the network reads it and vₛ the true
//! displacement of step s over Δt, which makes the integrated positions exact. The
//! residual is linear in θₛ, so the fit is one small least-squares problem per step: the normal
//! equations Σ r² φ φᵀ θ = Σ r y φ with r = v̂ₛ − c and y = vₛ − c, with a tiny ridge for
//! features that never vary (an unconditioned model's condition, a data set without noise).

use nalgebra::{SMatrix, SVector};
use swarmcast_data::windows::{LogHistory, Window};
use swarmcast_lstm::calibration::{features, StepCalibration, FEATURES};
use swarmcast_lstm::features::History;
use swarmcast_lstm::LstmPredictor;

use crate::batch::{window_condition, WindowSource};

/// Windows a fit uses by default: each gives T_H × 3 residuals per step's five unknowns.
pub const CALIBRATION_WINDOWS: usize = 8192;

/// A fitted calibration and the root-mean-square error per step of the velocity against each
/// step's displacement over Δt, before and after it (m/s, on the fitting windows).
#[derive(Clone, Debug)]
pub struct CalibrationFit {
    /// The blend coefficients.
    pub calibration: StepCalibration,
    /// Per step, the network's RMS velocity error.
    pub rms_before_mps: Vec<f64>,
    /// Per step, the calibrated RMS velocity error.
    pub rms_after_mps: Vec<f64>,
    /// Per step, constant velocity's RMS velocity error.
    pub rms_cvm_mps: Vec<f64>,
}

type Normal = (SMatrix<f64, FEATURES, FEATURES>, SVector<f64, FEATURES>);

/// One window's query: its features, current velocity, and the network's and the true future
/// velocities (T_H × 3, m/s).
struct Sample {
    phi: [f64; FEATURES],
    current: [f32; 3],
    predicted: Vec<f32>,
    truth: Vec<f32>,
}

/// Fits the calibration of `predictor` (whose network has none yet) on `items` of `source`.
pub fn fit(
    mut predictor: LstmPredictor,
    source: WindowSource,
    items: &[(usize, Window)],
) -> CalibrationFit {
    let t_h = predictor.network().config.horizon;
    debug_assert!(predictor.network().config.step_calibration.is_none());
    let mut samples = Vec::with_capacity(items.len());
    let mut predicted = Vec::new();
    for &(l, w) in items {
        let std = source.frame_std_m.and_then(|f| f[l][w.t]);
        let condition = window_condition(&source.truths[l], std);
        predictor.set_condition(condition);
        let history = LogHistory {
            log: &source.inputs[l],
            t: w.t,
        };
        predictor.predict_velocities(&history, &[w.query], &mut predicted);
        let (_, current) = history.robot(0, w.query);
        // The predictor integrates p̂ₖ = p̂ₖ₋₁ + Δt v̂ₖ, so the velocity that makes each step's
        // position exact is the true displacement over Δt, not the velocity at the step's end
        // (the network's training target): over the first step they differ by half the step's
        // change of velocity, as much as constant velocity's own error there.
        let truth_log = &source.truths[l];
        let (position, dt) = (&truth_log.position, truth_log.dt_s as f32);
        let truth = (0..t_h)
            .flat_map(|s| (0..3).map(move |d| (s, d)))
            .map(|(s, d)| {
                (position[[w.t + 1 + s, w.query, d]] - position[[w.t + s, w.query, d]]) / dt
            })
            .collect();
        samples.push(Sample {
            phi: features(predictor.condition_inputs(), current),
            current,
            predicted: predicted.clone(),
            truth,
        });
    }
    let mut normal: Vec<Normal> = vec![(SMatrix::zeros(), SVector::zeros()); t_h];
    for sample in &samples {
        let phi = SVector::<f64, FEATURES>::from(sample.phi);
        let outer = phi * phi.transpose();
        for (s, (a, b)) in normal.iter_mut().enumerate() {
            for d in 0..3 {
                let c = f64::from(sample.current[d]);
                let r = f64::from(sample.predicted[s * 3 + d]) - c;
                let y = f64::from(sample.truth[s * 3 + d]) - c;
                *a += outer * (r * r);
                *b += phi * (r * y);
            }
        }
    }
    let coefficients = normal
        .iter()
        .map(|(a, b)| {
            let ridge = 1e-9 * (a.trace() / FEATURES as f64).max(1e-12);
            let regular = a + SMatrix::<f64, FEATURES, FEATURES>::identity() * ridge;
            let theta = regular
                .lu()
                .solve(b)
                .unwrap_or_else(|| SVector::from(StepCalibration::identity(1).coefficients[0]));
            let mut row = [0.0; FEATURES];
            row.copy_from_slice(theta.as_slice());
            row
        })
        .collect();
    let calibration = StepCalibration {
        coefficients,
        windows: samples.len(),
    };
    let rms = |velocities: &dyn Fn(&Sample) -> Vec<f32>| -> Vec<f64> {
        let mut sum = vec![0.0; t_h];
        for sample in &samples {
            let v = velocities(sample);
            for (s, total) in sum.iter_mut().enumerate() {
                for d in 0..3 {
                    *total += f64::from(v[s * 3 + d] - sample.truth[s * 3 + d]).powi(2);
                }
            }
        }
        let n = (samples.len() * 3).max(1) as f64;
        sum.into_iter().map(|e| (e / n).sqrt()).collect()
    };
    let rms_before_mps = rms(&|s| s.predicted.clone());
    let rms_after_mps = rms(&|s| {
        let mut v = s.predicted.clone();
        calibration.apply(&s.phi, s.current, &mut v);
        v
    });
    let rms_cvm_mps = rms(&|s| s.current.repeat(t_h));
    CalibrationFit {
        calibration,
        rms_before_mps,
        rms_after_mps,
        rms_cvm_mps,
    }
}
