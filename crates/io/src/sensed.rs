//! Predictor inputs as a robot with motion capture would see them.
//!
//! Deployed with sensing (`[sensing]`, the robot runtime), a robot's predictor is fed Kalman
//! estimates of noisy position samples, not the simulator's true states; the demonstrations hold
//! only the truth. [`sensed_copy`] replays a log through the same estimator the simulator and the
//! runtime use (`swarmcast_core::estimation`, one filter per body, reset at every segment): each
//! body's position at every frame plus Gaussian noise, folded into its filter at the frame's
//! time, the filter's position and velocity written in place of the truth. Training on these
//! inputs with the true future velocities as targets teaches the network to predict from
//! estimates (`swarmcast train --input-noise`); evaluating on them measures how a predictor
//! copes with them (`swarmcast eval-prediction --input-noise`). A seeded fraction of the segments keeps the truth, so that the model still sees
//! perfect inputs as in the noise-free simulation.

use rand::Rng;
use rand_distr::{Distribution, Normal};
use swarmcast_core::estimation::{BodyFilter, FilterSettings};
use swarmcast_core::rng;

use crate::dataset::DemoLog;

/// How training inputs are sensed.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InputNoise {
    /// Standard deviation of each position sample component (m).
    pub position_std_m: f64,
    /// Fraction of the segments whose inputs are sensed; the others keep the true states.
    pub fraction: f64,
    /// The filters' white-acceleration spectral density ((m/s²)²·s), as `[sensing]
    /// filter_accel_psd`.
    pub accel_psd: f64,
}

impl InputNoise {
    /// Checks the ranges; on error gives the command-line flag and why.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if !(self.position_std_m.is_finite()
            && self.position_std_m > 0.0
            && self.position_std_m <= 0.5)
        {
            return Err((
                "--input-noise",
                format!("must be in (0, 0.5] m, got {}", self.position_std_m),
            ));
        }
        if !(self.fraction.is_finite() && self.fraction > 0.0 && self.fraction <= 1.0) {
            return Err((
                "--input-noise-fraction",
                format!("must be in (0, 1], got {}", self.fraction),
            ));
        }
        if !(self.accel_psd.is_finite() && self.accel_psd > 0.0 && self.accel_psd <= 1e3) {
            return Err((
                "--input-noise-psd",
                format!("must be in (0, 1000] (m/s²)²·s, got {}", self.accel_psd),
            ));
        }
        Ok(())
    }

    fn filter_settings(&self) -> FilterSettings {
        FilterSettings {
            position_std_m: self.position_std_m,
            accel_psd: self.accel_psd,
            ..FilterSettings::default()
        }
    }
}

/// A copy of `log` whose robot and obstacle positions and velocities are, in a seeded fraction
/// of its segments, the Kalman estimates of noisy samples of the true positions (goals, segment
/// ids and everything else unchanged). `stream` separates the draws of different logs.
pub fn sensed_copy(log: &DemoLog, noise: &InputNoise, seed: u64, stream: u64) -> DemoLog {
    let mut out = log.clone();
    let (f, n, m) = (log.frames(), log.robots(), log.obstacles());
    let normal = Normal::new(0.0, noise.position_std_m).expect("checked finite std");
    let settings = noise.filter_settings();
    let mut choose = rng::stream(seed, "input-noise-segments", stream);
    let mut draws = rng::stream(seed, "input-noise", stream);
    let mut start = 0;
    while start < f {
        let mut end = start + 1;
        while end < f && log.segment[end] == log.segment[start] {
            end += 1;
        }
        if choose.gen_bool(noise.fraction) {
            let mut replay =
                |pos: &mut ndarray::Array3<f32>, vel: &mut ndarray::Array3<f32>, bodies: usize| {
                    for b in 0..bodies {
                        let mut filter = BodyFilter::new(settings);
                        for k in start..end {
                            let t = (k - start) as f64 * log.dt_s;
                            let sample = [0, 1, 2]
                                .map(|d| pos[[k, b, d]] as f64 + normal.sample(&mut draws));
                            filter.update(t, sample);
                            let e = filter.estimate(t).expect("a sample was just folded in");
                            for d in 0..3 {
                                pos[[k, b, d]] = e.position_m[d] as f32;
                                vel[[k, b, d]] = e.velocity_mps[d] as f32;
                            }
                        }
                    }
                };
            replay(&mut out.position, &mut out.velocity, n);
            replay(&mut out.obstacle_position, &mut out.obstacle_velocity, m);
        }
        start = end;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array1, Array2, Array3};

    /// One robot flying at 1 m/s along x for two segments of 200 frames at 20 Hz.
    fn straight_flight() -> DemoLog {
        let f = 400;
        let mut position = Array3::<f32>::zeros((f, 1, 3));
        let mut velocity = Array3::<f32>::zeros((f, 1, 3));
        let mut segment = Array1::<i64>::zeros(f);
        for k in 0..f {
            position[[k, 0, 0]] = (k % 200) as f32 * 0.05;
            velocity[[k, 0, 0]] = 1.0;
            segment[k] = (k / 200) as i64;
        }
        DemoLog {
            position,
            velocity,
            goal: Array3::zeros((f, 1, 3)),
            obstacle_position: Array3::zeros((f, 0, 3)),
            obstacle_velocity: Array3::zeros((f, 0, 3)),
            obstacle_semi_axes: Array2::zeros((0, 3)),
            segment,
            dt_s: 0.05,
            robot_radius_m: 0.4,
            seed: 0,
            segment_ids: Array1::from(vec![0, 1]),
            segment_solver_failures: Array1::zeros(2),
            segment_collision_events: Array1::zeros(2),
            plans: None,
        }
    }

    #[test]
    fn sensed_inputs_are_noisy_estimates_of_the_truth_and_reproducible() {
        let log = straight_flight();
        let noise = InputNoise {
            position_std_m: 0.02,
            fraction: 1.0,
            accel_psd: 1.0,
        };
        let a = sensed_copy(&log, &noise, 3, 0);
        assert_eq!(a, sensed_copy(&log, &noise, 3, 0));
        assert_ne!(a, sensed_copy(&log, &noise, 4, 0));
        // After the filter has converged (1 s into each segment) the velocity estimate is
        // unbiased with a spread of tenths of a m/s, and the position error is about the noise.
        let (mut sum_v, mut sum_v2, mut sum_p2, mut count) = (0.0, 0.0, 0.0, 0.0);
        for k in (20..200).chain(220..400) {
            let v = a.velocity[[k, 0, 0]] as f64;
            sum_v += v;
            sum_v2 += (v - 1.0) * (v - 1.0);
            sum_p2 += ((a.position[[k, 0, 0]] - log.position[[k, 0, 0]]) as f64).powi(2);
            count += 1.0;
        }
        let (mean_v, std_v, rms_p) = (
            sum_v / count,
            (sum_v2 / count).sqrt(),
            (sum_p2 / count).sqrt(),
        );
        assert!((mean_v - 1.0).abs() < 0.05, "mean velocity {mean_v}");
        assert!((0.05..0.6).contains(&std_v), "velocity spread {std_v}");
        assert!(rms_p > 0.002 && rms_p < 0.03, "position error {rms_p}");
        // The filter restarts at each segment: the first estimate is the first sample, at rest.
        assert_eq!(a.velocity[[200, 0, 0]], 0.0);
        assert!(a.position[[200, 0, 0]].abs() < 0.1);
        // Goals and segments are untouched.
        assert_eq!(a.goal, log.goal);
        assert_eq!(a.segment, log.segment);
    }

    #[test]
    fn a_fraction_of_the_segments_keeps_the_truth() {
        let log = straight_flight();
        let noise = InputNoise {
            position_std_m: 0.02,
            fraction: 0.5,
            accel_psd: 1.0,
        };
        let kept = (0..40)
            .map(|s| {
                let a = sensed_copy(&log, &noise, s, 0);
                (a.velocity.slice(ndarray::s![0..200, .., ..])
                    == log.velocity.slice(ndarray::s![0..200, .., ..])) as usize
                    + (a.velocity.slice(ndarray::s![200.., .., ..])
                        == log.velocity.slice(ndarray::s![200.., .., ..]))
                        as usize
            })
            .sum::<usize>();
        // 80 segments, each kept with probability 1/2.
        assert!((25..=55).contains(&kept), "{kept} of 80 segments kept");
    }
}
