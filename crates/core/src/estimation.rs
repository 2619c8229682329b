//! State estimation from time-stamped poses, as the paper's experiments did it ("velocities
//! obtained via a standard Kalman filter"): one constant-velocity Kalman filter per tracked
//! body, fed motion-capture positions, giving position and velocity estimates at any time.
//!
//! Each axis is a two-state filter [p, v] with white-acceleration process noise of spectral
//! density `accel_psd` ((m/s²)²·s) and position measurements of standard deviation
//! `position_std_m`. Samples may come late and out of order: the filter keeps its recent history
//! (`replay_window_s`) and re-runs it from the last state before a late sample; a sample older
//! than that window is dropped and counted. Between samples the estimate is predicted, so a gap
//! (a missing marker, a dropped message) is bridged at constant velocity with a growing variance.
//! A sample implausibly far from the prediction (a person who left the arena and re-entered
//! elsewhere, a marker set re-assigned) starts the track afresh instead of being read as a jump
//! at hundreds of metres per second.

use std::collections::BTreeMap;

use crate::observation::BodyId;
use crate::world::Vec3;

/// Settings of the filter.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FilterSettings {
    /// Standard deviation of a position measurement (m).
    pub position_std_m: f64,
    /// Spectral density of the white acceleration driving the constant-velocity model ((m/s²)²·s).
    pub accel_psd: f64,
    /// Initial velocity standard deviation (m/s).
    pub initial_velocity_std_mps: f64,
    /// How far back a late sample is still folded in (s).
    pub replay_window_s: f64,
    /// A new sample farther than this from the predicted position (m; at least ten position
    /// standard deviations) restarts the track at that sample.
    pub track_reset_m: f64,
}

impl Default for FilterSettings {
    /// Motion capture at about 1 cm, accelerations of about 1 m/s² over 1 s (a velocity noise of
    /// ≈ 0.2 m/s std at 120 Hz, lower at lower rates), 0.5 s of replay, a restart on a 1 m jump.
    fn default() -> Self {
        Self {
            position_std_m: 0.01,
            accel_psd: 1.0,
            initial_velocity_std_mps: 2.0,
            replay_window_s: 0.5,
            track_reset_m: 1.0,
        }
    }
}

impl FilterSettings {
    /// Checks the settings; the error names the field.
    pub fn check(&self) -> Result<(), crate::option_error::OptionError> {
        let positive = [
            ("position_std_m", self.position_std_m, "m"),
            ("accel_psd", self.accel_psd, "(m/s²)²·s"),
            (
                "initial_velocity_std_mps",
                self.initial_velocity_std_mps,
                "m/s",
            ),
            ("track_reset_m", self.track_reset_m, "m"),
        ];
        for (field, value, unit) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(crate::option_error::OptionError::new(
                    field,
                    format!("must be a positive number of {unit}, got {value}"),
                ));
            }
        }
        if !(self.replay_window_s.is_finite() && self.replay_window_s >= 0.0) {
            return Err(crate::option_error::OptionError::new(
                "replay_window_s",
                format!("must be ≥ 0 s, got {}", self.replay_window_s),
            ));
        }
        Ok(())
    }
}

/// One axis: mean [p, v] and covariance [[ppp, ppv], [ppv, pvv]].
#[derive(Clone, Copy, Debug, PartialEq)]
struct Axis {
    p: f64,
    v: f64,
    ppp: f64,
    ppv: f64,
    pvv: f64,
}

impl Axis {
    fn predict(&mut self, dt: f64, q: f64) {
        let (ppp, ppv, pvv) = (self.ppp, self.ppv, self.pvv);
        self.p += dt * self.v;
        self.ppp = ppp + 2.0 * dt * ppv + dt * dt * pvv + q * dt * dt * dt / 3.0;
        self.ppv = ppv + dt * pvv + q * dt * dt / 2.0;
        self.pvv = pvv + q * dt;
    }

    fn update(&mut self, z: f64, r: f64) {
        let s = self.ppp + r;
        let (kp, kv) = (self.ppp / s, self.ppv / s);
        let innovation = z - self.p;
        self.p += kp * innovation;
        self.v += kv * innovation;
        let (ppp, ppv, pvv) = (self.ppp, self.ppv, self.pvv);
        self.ppp = (1.0 - kp) * ppp;
        self.ppv = (1.0 - kp) * ppv;
        self.pvv = pvv - kv * ppv;
    }
}

/// A filter state at a time.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Snapshot {
    time_s: f64,
    axes: [Axis; 3],
}

/// The estimate of one body at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Time of the estimate (s).
    pub time_s: f64,
    /// Position (m).
    pub position_m: Vec3,
    /// Velocity (m/s).
    pub velocity_mps: Vec3,
    /// Standard deviation of each position component (m).
    pub position_std_m: Vec3,
    /// Standard deviation of each velocity component (m/s).
    pub velocity_std_mps: Vec3,
}

/// A constant-velocity Kalman filter for one body.
#[derive(Clone, Debug)]
pub struct BodyFilter {
    settings: FilterSettings,
    /// The state after each sample of the replay window, oldest first, with the sample.
    history: Vec<(Snapshot, Vec3)>,
    dropped: usize,
    resets: usize,
}

impl BodyFilter {
    /// A filter that has seen nothing yet.
    pub fn new(settings: FilterSettings) -> Self {
        Self {
            settings,
            history: Vec::new(),
            dropped: 0,
            resets: 0,
        }
    }

    /// Times the track was restarted by a sample beyond [`FilterSettings::track_reset_m`].
    pub fn resets(&self) -> usize {
        self.resets
    }

    /// Samples dropped because they came later than the replay window (or were not finite).
    pub fn dropped(&self) -> usize {
        self.dropped
    }

    /// Folds in a position sample taken at `time_s`, in any order.
    pub fn update(&mut self, time_s: f64, position_m: Vec3) {
        if !time_s.is_finite() || !position_m.iter().all(|v| v.is_finite()) {
            self.dropped += 1;
            return;
        }
        let newest = self.history.last().map(|(s, _)| s.time_s);
        match newest {
            None => {
                let axes = position_m.map(|p| self.initial_axis(p));
                self.history.push((Snapshot { time_s, axes }, position_m));
            }
            Some(t) if time_s >= t && self.is_jump(time_s, &position_m) => {
                self.resets += 1;
                self.history.clear();
                let axes = position_m.map(|p| self.initial_axis(p));
                self.history.push((Snapshot { time_s, axes }, position_m));
            }
            Some(t) if time_s >= t => {
                let next = self.step(
                    &self.history.last().expect("non-empty").0,
                    time_s,
                    &position_m,
                );
                self.history.push((next, position_m));
            }
            Some(t) => {
                if t - time_s > self.settings.replay_window_s {
                    self.dropped += 1;
                    return;
                }
                // A late sample: re-run the filter from the last state before it.
                let at = self.history.partition_point(|(s, _)| s.time_s <= time_s);
                let mut later: Vec<Vec3> = Vec::new();
                let mut times: Vec<f64> = Vec::new();
                for (s, z) in self.history.drain(at..) {
                    times.push(s.time_s);
                    later.push(z);
                }
                let mut replay = vec![(time_s, position_m)];
                replay.extend(times.into_iter().zip(later));
                for (t, z) in replay {
                    match self.history.last() {
                        None => {
                            let axes = z.map(|p| self.initial_axis(p));
                            self.history.push((Snapshot { time_s: t, axes }, z));
                        }
                        Some((last, _)) => {
                            let next = self.step(last, t, &z);
                            self.history.push((next, z));
                        }
                    }
                }
            }
        }
        // Keep the replay window (and at least the newest state).
        let newest = self.history.last().expect("non-empty").0.time_s;
        let keep_from = self
            .history
            .partition_point(|(s, _)| s.time_s < newest - self.settings.replay_window_s);
        if keep_from > 0 && keep_from < self.history.len() {
            self.history.drain(..keep_from);
        }
    }

    /// True when `z` at `time_s` lies beyond the reset distance from the predicted position.
    fn is_jump(&self, time_s: f64, z: &Vec3) -> bool {
        let gate = self
            .settings
            .track_reset_m
            .max(10.0 * self.settings.position_std_m);
        self.estimate(time_s).is_some_and(|e| {
            let d2: f64 = (0..3).map(|i| (z[i] - e.position_m[i]).powi(2)).sum();
            d2 > gate * gate
        })
    }

    fn initial_axis(&self, p: f64) -> Axis {
        let r = self.settings.position_std_m.powi(2);
        Axis {
            p,
            v: 0.0,
            ppp: r,
            ppv: 0.0,
            pvv: self.settings.initial_velocity_std_mps.powi(2),
        }
    }

    fn step(&self, from: &Snapshot, time_s: f64, z: &Vec3) -> Snapshot {
        let dt = time_s - from.time_s;
        let (q, r) = (
            self.settings.accel_psd,
            self.settings.position_std_m.powi(2),
        );
        let mut axes = from.axes;
        for (axis, &zi) in axes.iter_mut().zip(z) {
            if dt > 0.0 {
                axis.predict(dt, q);
            }
            axis.update(zi, r);
        }
        Snapshot { time_s, axes }
    }

    /// The estimate at `time_s` (predicted forward from the newest sample, or the newest state if
    /// `time_s` is earlier); `None` before the first sample.
    pub fn estimate(&self, time_s: f64) -> Option<Estimate> {
        let (last, _) = self.history.last()?;
        let mut axes = last.axes;
        let dt = time_s - last.time_s;
        if dt > 0.0 {
            axes.iter_mut()
                .for_each(|a| a.predict(dt, self.settings.accel_psd));
        }
        Some(Estimate {
            time_s: last.time_s.max(time_s),
            position_m: axes.map(|a| a.p),
            velocity_mps: axes.map(|a| a.v),
            position_std_m: axes.map(|a| a.ppp.sqrt()),
            velocity_std_mps: axes.map(|a| a.pvv.sqrt()),
        })
    }

    /// Time of the newest sample folded in.
    pub fn last_sample_s(&self) -> Option<f64> {
        self.history.last().map(|(s, _)| s.time_s)
    }
}

/// One filter per tracked body, by id.
#[derive(Clone, Debug, Default)]
pub struct Tracker {
    settings: FilterSettings,
    bodies: BTreeMap<BodyId, BodyFilter>,
}

impl Tracker {
    /// No body tracked yet.
    pub fn new(settings: FilterSettings) -> Self {
        Self {
            settings,
            bodies: BTreeMap::new(),
        }
    }

    /// Folds in a sample of body `id`.
    pub fn update(&mut self, id: BodyId, time_s: f64, position_m: Vec3) {
        let settings = self.settings;
        self.bodies
            .entry(id)
            .or_insert_with(|| BodyFilter::new(settings))
            .update(time_s, position_m);
    }

    /// Every body's estimate at `time_s` whose newest sample is at most `max_age_s` old, by id.
    pub fn estimates(&self, time_s: f64, max_age_s: f64) -> Vec<(BodyId, Estimate)> {
        self.bodies
            .iter()
            .filter(|(_, f)| f.last_sample_s().is_some_and(|t| time_s - t <= max_age_s))
            .filter_map(|(id, f)| f.estimate(time_s).map(|e| (*id, e)))
            .collect()
    }

    /// Forgets bodies whose newest sample is older than `max_age_s` at `time_s`.
    pub fn prune(&mut self, time_s: f64, max_age_s: f64) {
        self.bodies
            .retain(|_, f| f.last_sample_s().is_some_and(|t| time_s - t <= max_age_s));
    }

    /// The filter of body `id`.
    pub fn body(&self, id: BodyId) -> Option<&BodyFilter> {
        self.bodies.get(&id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_distr::{Distribution, Normal};

    /// A body moving at (0.8, −0.5, 0.1) m/s from (1, 2, 1) m.
    fn truth(t: f64) -> Vec3 {
        [1.0 + 0.8 * t, 2.0 - 0.5 * t, 1.0 + 0.1 * t]
    }

    fn noisy_samples(n: usize, seed: u64) -> Vec<(f64, Vec3)> {
        samples(n, seed, 0.01)
    }

    fn samples(n: usize, seed: u64, std_m: f64) -> Vec<(f64, Vec3)> {
        let mut rng = crate::rng::stream(seed, "kf-test", 0);
        let noise = Normal::new(0.0, std_m).unwrap();
        (0..n)
            .map(|k| {
                let t = k as f64 / 120.0; // a 120 Hz motion-capture stream
                let p = truth(t).map(|x| x + noise.sample(&mut rng));
                (t, p)
            })
            .collect()
    }

    #[test]
    fn velocity_converges_on_a_constant_velocity_track() {
        // Without noise the estimate converges to the truth.
        let mut exact = BodyFilter::new(FilterSettings::default());
        samples(240, 1, 0.0)
            .iter()
            .for_each(|(t, p)| exact.update(*t, *p));
        let e = exact.estimate(2.0).unwrap();
        for i in 0..3 {
            assert!(
                (e.velocity_mps[i] - [0.8, -0.5, 0.1][i]).abs() < 1e-3,
                "{:?}",
                e.velocity_mps
            );
            assert!((e.position_m[i] - truth(2.0)[i]).abs() < 1e-4);
        }
        // With 1 cm noise the errors stay within three of the filter's own standard deviations,
        // over many independent tracks.
        let mut outside = 0;
        for seed in 0..20 {
            let mut f = BodyFilter::new(FilterSettings::default());
            noisy_samples(240, seed)
                .iter()
                .for_each(|(t, p)| f.update(*t, *p));
            let e = f.estimate(2.0).unwrap();
            for i in 0..3 {
                assert!(e.velocity_std_mps[i] < 0.25 && e.position_std_m[i] < 0.01);
                let v_err = (e.velocity_mps[i] - [0.8, -0.5, 0.1][i]).abs();
                outside += usize::from(v_err > 3.0 * e.velocity_std_mps[i]);
            }
        }
        assert!(
            outside <= 1,
            "{outside} of 60 velocity components beyond 3σ"
        );
    }

    #[test]
    fn late_samples_give_the_in_order_estimate() {
        let samples = noisy_samples(120, 2);
        let mut in_order = BodyFilter::new(FilterSettings::default());
        samples.iter().for_each(|(t, p)| in_order.update(*t, *p));
        // The same samples with every 5th one arriving 3 samples late.
        let mut shuffled = samples.clone();
        for k in (0..shuffled.len() - 3).step_by(5) {
            shuffled.swap(k, k + 3);
        }
        let mut late = BodyFilter::new(FilterSettings::default());
        shuffled.iter().for_each(|(t, p)| late.update(*t, *p));
        let (a, b) = (in_order.estimate(1.0).unwrap(), late.estimate(1.0).unwrap());
        for i in 0..3 {
            assert!((a.position_m[i] - b.position_m[i]).abs() < 1e-9);
            assert!((a.velocity_mps[i] - b.velocity_mps[i]).abs() < 1e-9);
        }
        assert_eq!(late.dropped(), 0);
        // Far too late (beyond the replay window) is dropped and counted.
        late.update(0.0, [9.0; 3]);
        assert_eq!(late.dropped(), 1);
        assert_eq!(late.estimate(1.0).unwrap(), b);
    }

    #[test]
    fn a_gap_is_bridged_at_constant_velocity() {
        let mut f = BodyFilter::new(FilterSettings::default());
        for (t, p) in samples(120, 3, 0.0) {
            f.update(t, p); // one second of samples, then nothing
        }
        let e = f.estimate(1.5).unwrap();
        let err = (0..3)
            .map(|i| (e.position_m[i] - truth(1.5)[i]).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-3, "{:?} vs {:?}", e.position_m, truth(1.5));
        assert!(e.position_std_m[0] > f.estimate(1.0).unwrap().position_std_m[0]);
    }

    #[test]
    fn a_jump_restarts_the_track_instead_of_a_velocity_spike() {
        let mut f = BodyFilter::new(FilterSettings::default());
        for (t, p) in samples(120, 4, 0.0) {
            f.update(t, p);
        }
        // The body reappears 6 m away (a person re-entering at the arena's edge), then walks on.
        let t0 = 1.0;
        let far = |t: f64| [-5.0 + 0.8 * (t - t0), 2.0, 1.0];
        f.update(t0, far(t0));
        assert_eq!(f.resets(), 1);
        let e = f.estimate(t0).unwrap();
        assert_eq!(e.position_m, far(t0));
        assert_eq!(e.velocity_mps, [0.0; 3], "a fresh track starts at rest");
        for k in 1..60 {
            let t = t0 + k as f64 / 120.0;
            f.update(t, far(t));
        }
        let e = f.estimate(t0 + 0.5).unwrap();
        assert!(
            (e.velocity_mps[0] - 0.8).abs() < 0.05,
            "{:?}",
            e.velocity_mps
        );
        assert_eq!(f.resets(), 1);
    }

    #[test]
    fn the_tracker_keeps_one_filter_per_id_and_forgets_stale_ones() {
        let mut tracker = Tracker::new(FilterSettings::default());
        for k in 0..10 {
            let t = k as f64 * 0.05;
            tracker.update(3, t, [t, 0.0, 1.0]);
            if k < 4 {
                tracker.update(8, t, [0.0, -t, 1.0]);
            }
        }
        let ids: Vec<BodyId> = tracker
            .estimates(0.45, 0.1)
            .iter()
            .map(|(id, _)| *id)
            .collect();
        assert_eq!(ids, vec![3], "body 8 is stale");
        tracker.prune(0.45, 0.1);
        assert!(tracker.body(8).is_none() && tracker.body(3).is_some());
    }
}
