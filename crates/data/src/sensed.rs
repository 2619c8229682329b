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
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InputNoise {
    /// Standard deviations of each position sample component (m): every sensed segment draws
    /// one of them (uniformly), so that one data set holds several noise levels.
    pub levels_m: Vec<f64>,
    /// Fraction of the segments whose inputs are sensed; the others keep the true states.
    pub fraction: f64,
    /// The filters' white-acceleration spectral density ((m/s²)²·s), as `[sensing]
    /// filter_accel_psd`.
    pub accel_psd: f64,
}

/// Smallest position noise a level may have (m): the filter of the simulator and the robot
/// runtime never assumes less (`SensingSpec::filter_settings`), so exact positions seen through
/// the filter are this level.
pub const MIN_LEVEL_M: f64 = 1e-4;

impl InputNoise {
    /// One noise level in `fraction` of the segments.
    pub fn single(position_std_m: f64, fraction: f64, accel_psd: f64) -> Self {
        Self {
            levels_m: vec![position_std_m],
            fraction,
            accel_psd,
        }
    }

    /// Checks the ranges; on error gives the field and why.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if self.levels_m.is_empty() || self.levels_m.len() > 64 {
            return Err((
                "input_noise.levels_m",
                format!("give 1 to 64 levels, got {}", self.levels_m.len()),
            ));
        }
        for &level in &self.levels_m {
            if !(level.is_finite() && (MIN_LEVEL_M..=0.5).contains(&level)) {
                return Err((
                    "input_noise.levels_m",
                    format!("each level must be in [{MIN_LEVEL_M}, 0.5] m, got {level}"),
                ));
            }
        }
        if !(self.fraction.is_finite() && self.fraction > 0.0 && self.fraction <= 1.0) {
            return Err((
                "input_noise.fraction",
                format!("must be in (0, 1], got {}", self.fraction),
            ));
        }
        if !(self.accel_psd.is_finite() && self.accel_psd > 0.0 && self.accel_psd <= 1e3) {
            return Err((
                "input_noise.accel_psd",
                format!("must be in (0, 1000] (m/s²)²·s, got {}", self.accel_psd),
            ));
        }
        Ok(())
    }

    fn filter_settings(&self, position_std_m: f64) -> FilterSettings {
        FilterSettings {
            position_std_m,
            accel_psd: self.accel_psd,
            ..FilterSettings::default()
        }
    }
}

/// A log with sensed inputs: the copy and, per frame, the noise level its inputs were sensed
/// with (none where the segment kept the true states).
#[derive(Clone, Debug, PartialEq)]
pub struct SensedLog {
    /// The log with the estimates in place of the true states.
    pub log: DemoLog,
    /// Position noise of each frame's samples (m), none for the true states.
    pub frame_std_m: Vec<Option<f32>>,
}

/// A copy of `log` whose robot and obstacle positions and velocities are, in a seeded fraction
/// of its segments, the Kalman estimates of noisy samples of the true positions (goals, segment
/// ids and everything else unchanged); each sensed segment draws its noise level from
/// `noise.levels_m`. `stream` separates the draws of different logs.
pub fn sensed_copy(log: &DemoLog, noise: &InputNoise, seed: u64, stream: u64) -> SensedLog {
    let mut out = log.clone();
    let (f, n, m) = (log.frames(), log.robots(), log.obstacles());
    let mut frame_std_m = vec![None; f];
    let mut choose = rng::stream(seed, "input-noise-segments", stream);
    let mut pick_level = rng::stream(seed, "input-noise-levels", stream);
    let mut draws = rng::stream(seed, "input-noise", stream);
    let mut start = 0;
    while start < f {
        let mut end = start + 1;
        while end < f && log.segment[end] == log.segment[start] {
            end += 1;
        }
        if choose.gen_bool(noise.fraction) {
            // A single level draws nothing, so one-level copies are those of earlier versions.
            let level = if noise.levels_m.len() == 1 {
                noise.levels_m[0]
            } else {
                noise.levels_m[pick_level.gen_range(0..noise.levels_m.len())]
            };
            let normal = Normal::new(0.0, level).expect("checked finite std");
            let settings = noise.filter_settings(level);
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
            frame_std_m[start..end].fill(Some(level as f32));
        }
        start = end;
    }
    SensedLog {
        log: out,
        frame_std_m,
    }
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
            plant: Default::default(),
        }
    }

    #[test]
    fn sensed_inputs_are_noisy_estimates_of_the_truth_and_reproducible() {
        let log = straight_flight();
        let noise = InputNoise::single(0.02, 1.0, 1.0);
        let sensed = sensed_copy(&log, &noise, 3, 0);
        assert_eq!(sensed, sensed_copy(&log, &noise, 3, 0));
        assert_ne!(sensed, sensed_copy(&log, &noise, 4, 0));
        assert!(sensed.frame_std_m.iter().all(|s| *s == Some(0.02)));
        let a = sensed.log;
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
        let noise = InputNoise::single(0.02, 0.5, 1.0);
        let kept = (0..40)
            .map(|s| {
                let sensed = sensed_copy(&log, &noise, s, 0);
                // The frames say which segments were sensed.
                assert_eq!(
                    sensed.frame_std_m[0].is_none(),
                    sensed.log.velocity[[10, 0, 0]] == 1.0
                );
                let a = sensed.log;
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

    #[test]
    fn several_levels_are_drawn_per_segment() {
        let mut log = straight_flight();
        // 40 segments of 10 frames.
        for k in 0..log.frames() {
            log.segment[k] = (k / 10) as i64;
        }
        let noise = InputNoise {
            levels_m: vec![1e-4, 0.04],
            fraction: 1.0,
            accel_psd: 1.0,
        };
        let sensed = sensed_copy(&log, &noise, 1, 0);
        let fine = sensed
            .frame_std_m
            .iter()
            .filter(|s| **s == Some(1e-4))
            .count();
        assert!(
            (100..=300).contains(&fine),
            "{fine} of 400 frames at 0.1 mm"
        );
        // Each segment has one level.
        assert!(sensed
            .frame_std_m
            .chunks(10)
            .all(|c| c.iter().all(|s| *s == c[0])));
        assert!(noise.check().is_ok());
        let bad = InputNoise {
            levels_m: vec![0.0],
            ..noise
        };
        assert!(bad.check().unwrap_err().0.contains("levels_m"));
    }
}
