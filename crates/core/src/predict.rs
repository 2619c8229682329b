//! The prediction seam of the decentralized planners: a robot's own memory of what it observed,
//! kept per body id, and the [`Predictor`] trait that turns it into its neighbours' future
//! positions.
//!
//! The inputs are those of the paper's §IV-A: the query robot's past velocities, the other robots'
//! past positions and velocities (relative to the query robot, computed by the predictor), and the
//! obstacles' current positions and velocities. All of them are in an [`ObservationMemory`], which
//! holds only what a robot could observe itself: never another robot's plan.
//!
//! # Histories follow ids
//! Robots may appear, disappear and reorder between observations. The memory keeps one track per
//! robot id: a robot that appears gets a history padded with its first sample (the rule the
//! planners use until T_O samples exist), a robot that drops out for a few steps keeps its
//! history (the gap filled by holding its last sample), and a robot unseen for longer than the
//! memory forgets it. The robots of the newest observation are indexed `0..robots()` in
//! ascending id order, whatever order they came in.

use std::collections::VecDeque;

use crate::observation::{AgentObservation, BodyId, ObstacleObservation};
use crate::world::Vec3;

/// One robot's samples, newest last, one per step (gaps filled by holding).
#[derive(Clone, Debug)]
struct Track {
    id: BodyId,
    samples: VecDeque<AgentObservation>,
    last_step: u64,
}

/// A robot's own memory of its last `capacity` observations (T_O = 20 in the paper), per body
/// id. Recording allocates nothing once every track exists.
#[derive(Clone, Debug)]
pub struct ObservationMemory {
    capacity: usize,
    /// Sampling time Δt (s).
    pub dt_s: f64,
    /// Every remembered track, ascending id.
    tracks: Vec<Track>,
    /// Indices into `tracks` of the robots in the newest observation, ascending id.
    present: Vec<usize>,
    obstacles: Vec<ObstacleObservation>,
    obstacle_ids: Vec<BodyId>,
    latest_step: Option<u64>,
}

impl ObservationMemory {
    /// An empty memory of `capacity` samples per robot.
    pub fn new(capacity: usize) -> Self {
        assert!(capacity > 0, "memory needs at least one sample");
        Self {
            capacity,
            dt_s: 0.05,
            tracks: Vec::new(),
            present: Vec::new(),
            obstacles: Vec::new(),
            obstacle_ids: Vec::new(),
            latest_step: None,
        }
    }

    /// Records the observation of step `step` (t = step·Δt): the robots (the observer included)
    /// and obstacles by id, in any order. Steps must increase; a step skipped since the last
    /// record is filled by holding each robot's last sample.
    pub fn record(
        &mut self,
        step: u64,
        robots: impl IntoIterator<Item = (BodyId, AgentObservation)>,
        obstacles: impl IntoIterator<Item = (BodyId, ObstacleObservation)>,
    ) {
        debug_assert!(
            self.latest_step.is_none_or(|s| step > s),
            "steps must increase"
        );
        for (id, sample) in robots {
            match self.tracks.binary_search_by_key(&id, |t| t.id) {
                Ok(i) => {
                    let track = &mut self.tracks[i];
                    if track.last_step == step {
                        // A repeated id in one frame: the last sample wins.
                        *track.samples.back_mut().expect("tracks are never empty") = sample;
                        continue;
                    }
                    let missing = (step - track.last_step - 1).min(self.capacity as u64);
                    let held = *track.samples.back().expect("tracks are never empty");
                    for _ in 0..missing {
                        push_bounded(&mut track.samples, held, self.capacity);
                    }
                    push_bounded(&mut track.samples, sample, self.capacity);
                    track.last_step = step;
                }
                Err(i) => {
                    let mut samples = VecDeque::with_capacity(self.capacity + 1);
                    samples.push_back(sample);
                    self.tracks.insert(
                        i,
                        Track {
                            id,
                            samples,
                            last_step: step,
                        },
                    );
                }
            }
        }
        // Forget robots unseen for longer than the history.
        let horizon = self.capacity as u64;
        self.tracks.retain(|t| t.last_step + horizon >= step);
        self.present.clear();
        self.present.extend(
            self.tracks
                .iter()
                .enumerate()
                .filter(|(_, t)| t.last_step == step)
                .map(|(i, _)| i),
        );
        self.obstacles.clear();
        self.obstacle_ids.clear();
        for (id, o) in obstacles {
            let at = self.obstacle_ids.partition_point(|&x| x < id);
            self.obstacle_ids.insert(at, id);
            self.obstacles.insert(at, o);
        }
        self.latest_step = Some(step);
    }

    /// Records a frame whose robots and obstacles are identified by their index (offline
    /// evaluation on logged data, the simulator's own numbering).
    pub fn record_frame(
        &mut self,
        step: usize,
        dt_s: f64,
        robots: &[AgentObservation],
        obstacles: &[ObstacleObservation],
    ) {
        self.dt_s = dt_s;
        self.record(
            step as u64,
            robots.iter().enumerate().map(|(i, r)| (i as BodyId, *r)),
            obstacles.iter().enumerate().map(|(i, o)| (i as BodyId, *o)),
        );
    }

    /// Forgets everything.
    pub fn clear(&mut self) {
        self.tracks.clear();
        self.present.clear();
        self.obstacles.clear();
        self.obstacle_ids.clear();
        self.latest_step = None;
    }

    /// Number of robots in the newest observation (the observer included).
    pub fn robots(&self) -> usize {
        self.present.len()
    }

    /// True when nothing was recorded yet.
    pub fn is_empty(&self) -> bool {
        self.latest_step.is_none()
    }

    /// Samples kept per robot (T_O).
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Step of the newest observation.
    pub fn latest_step(&self) -> Option<u64> {
        self.latest_step
    }

    /// Id of robot `j` (index in the newest observation, ascending id).
    pub fn robot_id(&self, j: usize) -> BodyId {
        self.tracks[self.present[j]].id
    }

    /// Index of robot `id` in the newest observation, if it is in it.
    pub fn index_of(&self, id: BodyId) -> Option<usize> {
        self.present
            .binary_search_by_key(&id, |&i| self.tracks[i].id)
            .ok()
    }

    /// Robot `j`'s sample `back` steps before the newest, repeating its oldest sample when it has
    /// fewer (the padding rule until T_O samples exist).
    pub fn robot(&self, back: usize, j: usize) -> &AgentObservation {
        let samples = &self.tracks[self.present[j]].samples;
        let n = samples.len();
        &samples[n - 1 - back.min(n - 1)]
    }

    /// Number of real (observed or held) samples robot `j` has, at most the capacity.
    pub fn history_len(&self, j: usize) -> usize {
        self.tracks[self.present[j]].samples.len()
    }

    /// The newest obstacles, ascending id.
    pub fn obstacles(&self) -> &[ObstacleObservation] {
        &self.obstacles
    }

    /// Their ids (same order).
    pub fn obstacle_ids(&self) -> &[BodyId] {
        &self.obstacle_ids
    }
}

fn push_bounded(samples: &mut VecDeque<AgentObservation>, sample: AgentObservation, cap: usize) {
    if samples.len() == cap {
        samples.pop_front();
    }
    samples.push_back(sample);
}

/// Predicts other robots' future positions from one robot's own memory.
pub trait Predictor: Send {
    /// Short name for tables.
    fn name(&self) -> String;

    /// `ego` is the observing robot's index in the memory (`usize::MAX` in offline evaluation on
    /// logs, where every robot is a query and nobody observes). Predicts, for each robot index in
    /// `queries` (never the ego), its positions at the next `horizon` steps (t + Δt … t +
    /// horizon·Δt), writing query `q`'s step `k` (1-based) into `out[q_index · horizon + k − 1]`.
    /// `out` has exactly `queries.len() · horizon` entries. All queries come in one call so that
    /// an implementation can batch them.
    fn predict(
        &mut self,
        memory: &ObservationMemory,
        ego: usize,
        queries: &[usize],
        horizon: usize,
        out: &mut [Vec3],
    );
}

/// A boxed predictor predicts as the one it holds: a planner can take a predictor chosen at
/// run time (`Box<dyn Predictor>`).
impl<P: Predictor + ?Sized> Predictor for Box<P> {
    fn name(&self) -> String {
        (**self).name()
    }

    fn predict(
        &mut self,
        memory: &ObservationMemory,
        ego: usize,
        queries: &[usize],
        horizon: usize,
        out: &mut [Vec3],
    ) {
        (**self).predict(memory, ego, queries, horizon, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64) -> AgentObservation {
        AgentObservation {
            position: [x, 0.0, 0.0],
            velocity: [1.0, 0.0, 0.0],
        }
    }

    #[test]
    fn memory_keeps_the_last_samples_and_pads_with_the_oldest() {
        let mut memory = ObservationMemory::new(3);
        for step in 0..5u64 {
            memory.record(step, [(9, at(step as f64))], []);
        }
        let xs: Vec<f64> = (0..3)
            .rev()
            .map(|b| memory.robot(b, 0).position[0])
            .collect();
        assert_eq!(xs, vec![2.0, 3.0, 4.0]);
        assert_eq!(
            memory.robot(10, 0).position[0],
            2.0,
            "padding repeats the oldest sample"
        );
    }

    fn history(memory: &ObservationMemory, j: usize) -> Vec<f64> {
        (0..4)
            .rev()
            .map(|b| memory.robot(b, j).position[0])
            .collect()
    }

    #[test]
    fn histories_follow_ids_through_appearance_reordering_and_gaps() {
        let mut memory = ObservationMemory::new(4);
        // Robot 5 from step 0; robot 2 appears at step 2; the order changes every step.
        memory.record(0, [(5, at(50.0))], []);
        memory.record(1, [(5, at(51.0))], []);
        memory.record(2, [(2, at(22.0)), (5, at(52.0))], []);
        memory.record(3, [(5, at(53.0)), (2, at(23.0))], []);
        assert_eq!((memory.robot_id(0), memory.robot_id(1)), (2, 5));
        assert_eq!(memory.index_of(5), Some(1));
        // The newcomer is padded with its first sample; the other keeps its own history.
        assert_eq!(history(&memory, 0), vec![22.0, 22.0, 22.0, 23.0]);
        assert_eq!(history(&memory, 1), vec![50.0, 51.0, 52.0, 53.0]);
        // Robot 5 drops out for two steps: robot 2's history is untouched and 5 is not present …
        memory.record(4, [(2, at(24.0))], []);
        memory.record(5, [(2, at(25.0))], []);
        assert_eq!(memory.robots(), 1);
        assert_eq!(memory.robot_id(0), 2);
        assert_eq!(history(&memory, 0), vec![22.0, 23.0, 24.0, 25.0]);
        // … and comes back with its gap held at its last sample.
        memory.record(6, [(5, at(56.0)), (2, at(26.0))], []);
        assert_eq!(history(&memory, 1), vec![53.0, 53.0, 53.0, 56.0]);
        // Unseen for longer than the memory: forgotten, a return starts a fresh history.
        for step in 7..12 {
            memory.record(step, [(2, at(20.0 + step as f64))], []);
        }
        memory.record(12, [(5, at(62.0)), (2, at(32.0))], []);
        assert_eq!(history(&memory, 1), vec![62.0; 4]);
    }

    #[test]
    fn obstacles_are_kept_in_id_order() {
        let mut memory = ObservationMemory::new(2);
        let ob = |x: f64| ObstacleObservation {
            position: [x, 0.0, 0.0],
            velocity: [0.0; 3],
            semi_axes: [0.4, 0.4, 0.9],
        };
        memory.record(0, [(0, at(0.0))], [(7, ob(7.0)), (3, ob(3.0))]);
        assert_eq!(memory.obstacle_ids(), &[3, 7]);
        assert_eq!(memory.obstacles()[1].position[0], 7.0);
    }
}
