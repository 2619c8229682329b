//! The prediction seam of the decentralized planners: a robot's own memory of what it observed,
//! and the [`Predictor`] trait that turns it into its neighbours' future positions.
//!
//! The inputs are those of the paper's §IV-A: the query robot's past velocities, the other robots'
//! past positions and velocities (relative to the query robot, computed by the predictor), and the
//! obstacles' current positions and velocities. All of them are in an [`ObservationMemory`], which
//! holds only what a robot could observe itself: never another robot's plan.

use std::collections::VecDeque;

use crate::sim::{AgentObservation, Observation, ObstacleObservation};
use crate::world::Vec3;

/// What a robot observed at one instant.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MemoryFrame {
    /// Step index of the observation.
    pub step: usize,
    /// Every robot's position and velocity (the observer included).
    pub robots: Vec<AgentObservation>,
    /// Every obstacle.
    pub obstacles: Vec<ObstacleObservation>,
}

/// A robot's own memory of its last `capacity` observations (T_O = 20 in the paper), oldest first.
/// Frames are recycled, so recording allocates nothing once the memory is full.
#[derive(Clone, Debug)]
pub struct ObservationMemory {
    frames: VecDeque<MemoryFrame>,
    capacity: usize,
    /// Sampling time Δt (s).
    pub dt_s: f64,
}

impl ObservationMemory {
    /// An empty memory of `capacity` frames.
    pub fn new(capacity: usize) -> Self {
        assert!(capacity > 0, "memory needs at least one frame");
        Self {
            frames: VecDeque::with_capacity(capacity + 1),
            capacity,
            dt_s: 0.05,
        }
    }

    /// Records an observation, dropping the oldest frame when full.
    pub fn record(&mut self, observation: &Observation<'_>) {
        self.record_frame(
            observation.step,
            observation.dt_s,
            observation.robots,
            observation.obstacles,
        );
    }

    /// Records a frame given directly (offline evaluation on logged data).
    pub fn record_frame(
        &mut self,
        step: usize,
        dt_s: f64,
        robots: &[AgentObservation],
        obstacles: &[ObstacleObservation],
    ) {
        let mut frame = if self.frames.len() == self.capacity {
            self.frames.pop_front().expect("full memory has a frame")
        } else {
            MemoryFrame::default()
        };
        frame.step = step;
        frame.robots.clear();
        frame.robots.extend_from_slice(robots);
        frame.obstacles.clear();
        frame.obstacles.extend_from_slice(obstacles);
        self.dt_s = dt_s;
        self.frames.push_back(frame);
    }

    /// Forgets everything.
    pub fn clear(&mut self) {
        self.frames.clear();
    }

    /// Frames held, oldest first.
    pub fn frames(&self) -> impl ExactSizeIterator<Item = &MemoryFrame> + DoubleEndedIterator {
        self.frames.iter()
    }

    /// Number of frames held.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// True when nothing was recorded yet.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Capacity (T_O).
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The newest frame.
    pub fn latest(&self) -> Option<&MemoryFrame> {
        self.frames.back()
    }

    /// The frame `back` steps before the newest, repeating the oldest frame when the memory holds
    /// fewer (the padding rule until T_O samples exist).
    pub fn padded(&self, back: usize) -> Option<&MemoryFrame> {
        let n = self.frames.len();
        if n == 0 {
            return None;
        }
        Some(&self.frames[n - 1 - back.min(n - 1)])
    }
}

/// Predicts other robots' future positions from one robot's own memory.
pub trait Predictor: Send {
    /// Short name for tables.
    fn name(&self) -> String;

    /// `ego` is the observing robot (`usize::MAX` in offline evaluation on logs, where every robot
    /// is a query and nobody observes). Predicts, for each robot index in `queries` (never the ego), its positions at the next
    /// `horizon` steps (t + Δt … t + horizon·Δt), writing query `q`'s step `k` (1-based) into
    /// `out[q_index · horizon + k − 1]`. `out` has exactly `queries.len() · horizon` entries.
    /// All queries come in one call so that an implementation can batch them.
    fn predict(
        &mut self,
        memory: &ObservationMemory,
        ego: usize,
        queries: &[usize],
        horizon: usize,
        out: &mut [Vec3],
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::State;
    use crate::world::WorldBox;

    fn observe(step: usize, robots: &[AgentObservation], f: impl FnOnce(&Observation<'_>)) {
        let world = WorldBox::default();
        let state = State::zeros();
        let obs = Observation {
            ego: 0,
            step,
            dt_s: 0.05,
            robot_radius_m: 0.4,
            world: &world,
            ego_state: &state,
            ego_goal: [0.0; 3],
            robots,
            obstacles: &[],
            controls_in_flight: &std::collections::VecDeque::new(),
        };
        f(&obs);
    }

    #[test]
    fn memory_keeps_the_last_frames_and_pads_with_the_oldest() {
        let mut memory = ObservationMemory::new(3);
        for step in 0..5 {
            let robots = [AgentObservation {
                position: [step as f64, 0.0, 0.0],
                velocity: [1.0, 0.0, 0.0],
            }];
            observe(step, &robots, |o| memory.record(o));
        }
        let steps: Vec<usize> = memory.frames().map(|f| f.step).collect();
        assert_eq!(steps, vec![2, 3, 4]);
        assert_eq!(memory.padded(0).unwrap().step, 4);
        assert_eq!(memory.padded(2).unwrap().step, 2);
        assert_eq!(
            memory.padded(10).unwrap().step,
            2,
            "padding repeats the oldest frame"
        );
    }
}
