//! The model's inputs, computed the same way for training windows and for online prediction
//! (the paper's §IV-A; `rnn-model.md` §2):
//! - query: its velocities at the T_O samples t − T_O + 1 … t (oldest first);
//! - every other robot j: (p_j − p_q, v_j − v_q) at each of those samples, both taken at the same
//!   sample (world axes, translation only);
//! - every obstacle: (p_o − p_q, v_o − v_q) at the current sample t.
//!
//! All features are written min-max scaled to [−1, 1].

use swarmcast_core::predict::ObservationMemory;

use crate::config::Scaler;

/// Read access to a history of robot and obstacle states.
pub trait History {
    /// Number of robots.
    fn robots(&self) -> usize;
    /// Number of obstacles.
    fn obstacles(&self) -> usize;
    /// Position (m) and velocity (m/s) of robot `j`, `back` samples before the current one.
    fn robot(&self, back: usize, j: usize) -> ([f32; 3], [f32; 3]);
    /// Current position and velocity of obstacle `o`.
    fn obstacle(&self, o: usize) -> ([f32; 3], [f32; 3]);
}

/// Writes the scaled features of `query` into the three output slices:
/// `query_out` (T_O·3), `others_out` ((n − 1)·T_O·6, other robots in index order), `obstacles_out`
/// (m·6).
pub fn write_features<H: History + ?Sized>(
    history: &H,
    query: usize,
    t_o: usize,
    scaler: &Scaler,
    query_out: &mut [f32],
    others_out: &mut [f32],
    obstacles_out: &mut [f32],
) {
    write_query_features(history, query, t_o, scaler, query_out);
    write_neighbour_features(
        history,
        query,
        (0..history.robots()).filter(|&j| j != query),
        0..history.obstacles(),
        t_o,
        scaler,
        others_out,
        obstacles_out,
    );
}

/// The query's own part: its scaled velocities, oldest first (T_O·3 values).
pub fn write_query_features<H: History + ?Sized>(
    history: &H,
    query: usize,
    t_o: usize,
    scaler: &Scaler,
    query_out: &mut [f32],
) {
    for s in 0..t_o {
        let back = t_o - 1 - s;
        let (_, v) = history.robot(back, query);
        for d in 0..3 {
            query_out[s * 3 + d] = scaler.query.scale(d, v[d]);
        }
    }
}

/// The environment part for the robots `others` and obstacles `obstacles` around `query` (a
/// neighbourhood, or everyone): T_O·6 values per robot, 6 per obstacle, in the given order.
#[allow(clippy::too_many_arguments)]
pub fn write_neighbour_features<H: History + ?Sized>(
    history: &H,
    query: usize,
    others: impl IntoIterator<Item = usize>,
    obstacles: impl IntoIterator<Item = usize>,
    t_o: usize,
    scaler: &Scaler,
    others_out: &mut [f32],
    obstacles_out: &mut [f32],
) {
    for (slot, j) in others.into_iter().enumerate() {
        for s in 0..t_o {
            let back = t_o - 1 - s;
            let (pq, vq) = history.robot(back, query);
            let (pj, vj) = history.robot(back, j);
            let base = (slot * t_o + s) * 6;
            for d in 0..3 {
                others_out[base + d] = scaler.others.scale(d, pj[d] - pq[d]);
                others_out[base + 3 + d] = scaler.others.scale(3 + d, vj[d] - vq[d]);
            }
        }
    }
    let (pq, vq) = history.robot(0, query);
    for (slot, o) in obstacles.into_iter().enumerate() {
        let (po, vo) = history.obstacle(o);
        for d in 0..3 {
            obstacles_out[slot * 6 + d] = scaler.obstacles.scale(d, po[d] - pq[d]);
            obstacles_out[slot * 6 + 3 + d] = scaler.obstacles.scale(3 + d, vo[d] - vq[d]);
        }
    }
}

/// A robot's [`ObservationMemory`] as a [`History`]. Until a robot's track holds T_O samples,
/// its oldest sample is repeated (the robot pads each history with its first observation).
pub struct MemoryHistory<'a>(pub &'a ObservationMemory);

fn f32x3(v: &[f64; 3]) -> [f32; 3] {
    [v[0] as f32, v[1] as f32, v[2] as f32]
}

impl History for MemoryHistory<'_> {
    fn robots(&self) -> usize {
        self.0.robots()
    }
    fn obstacles(&self) -> usize {
        self.0.obstacles().len()
    }
    fn robot(&self, back: usize, j: usize) -> ([f32; 3], [f32; 3]) {
        let r = self.0.robot(back, j);
        (f32x3(&r.position), f32x3(&r.velocity))
    }
    fn obstacle(&self, o: usize) -> ([f32; 3], [f32; 3]) {
        let r = &self.0.obstacles()[o];
        (f32x3(&r.position), f32x3(&r.velocity))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::MinMax;
    use swarmcast_core::sim::AgentObservation;

    fn robots(step: usize) -> Vec<AgentObservation> {
        (0..3)
            .map(|i| AgentObservation {
                position: [i as f64 + 0.1 * step as f64, -(i as f64), 1.0],
                velocity: [1.0 + 0.01 * step as f64, 0.0, 0.1 * i as f64],
            })
            .collect()
    }

    #[test]
    fn short_memory_is_padded_with_its_first_observation() {
        let scaler = Scaler {
            query: MinMax::unit(3),
            others: MinMax::unit(6),
            obstacles: MinMax::unit(6),
            target: MinMax::unit(3),
        };
        // A robot that has observed 3 steps …
        let mut short = ObservationMemory::new(20);
        for step in 0..3 {
            short.record_frame(step, 0.05, &robots(step), &[]);
        }
        // … sees the same history as one whose first observation was repeated 17 more times.
        let mut padded = ObservationMemory::new(20);
        for _ in 0..18 {
            padded.record_frame(0, 0.05, &robots(0), &[]);
        }
        for step in 1..3 {
            padded.record_frame(step, 0.05, &robots(step), &[]);
        }
        let run = |m: &ObservationMemory| {
            let (mut q, mut o, mut ob) = (vec![0.0; 60], vec![0.0; 2 * 120], vec![]);
            write_features(&MemoryHistory(m), 1, 20, &scaler, &mut q, &mut o, &mut ob);
            (q, o)
        };
        assert_eq!(run(&short), run(&padded));
        let (q, _) = run(&short);
        // Oldest 18 samples are the first observation's velocity, then steps 1 and 2.
        assert!(q[..54].chunks(3).all(|v| (v[0] - 1.0).abs() < 1e-6));
        assert!((q[57] - 1.02).abs() < 1e-6);
    }
}
