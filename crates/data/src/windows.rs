//! Training windows cut from demonstration logs (never stored twice): for every segment, time t
//! and query robot q with T_O samples before and T_H after inside the segment, and the query's goal
//! unchanged over those T_O + T_H samples (windows across a goal change are dropped, as the
//! original does).

use crate::dataset::DemoLog;
use swarmcast_lstm::features::History;
use swarmcast_lstm::{MinMax, Scaler};

/// One window: log frame index of the current sample t, and the query robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    /// Frame index of the current sample t.
    pub t: usize,
    /// Query robot.
    pub query: usize,
}

/// Every valid window of `log`, in (t, query) order.
pub fn windows(log: &DemoLog, t_o: usize, t_h: usize) -> Vec<Window> {
    let f = log.frames();
    let n = log.robots();
    // run_start[k·n + q]: first frame of the run of frames (same segment, same goal of q) that
    // contains frame k. A window at t is valid when frame t + T_H's run began by t − T_O + 1.
    let mut run_start = vec![0usize; f * n];
    for k in 0..f {
        for q in 0..n {
            let continues = k > 0
                && log.segment[k] == log.segment[k - 1]
                && (0..3).all(|d| log.goal[[k, q, d]] == log.goal[[k - 1, q, d]]);
            run_start[k * n + q] = if continues {
                run_start[(k - 1) * n + q]
            } else {
                k
            };
        }
    }
    let mut out = Vec::new();
    for t in t_o.saturating_sub(1)..f.saturating_sub(t_h) {
        for q in 0..n {
            if run_start[(t + t_h) * n + q] + t_o <= t + 1 {
                out.push(Window { t, query: q });
            }
        }
    }
    out
}

/// A log seen from frame `t` (the current sample) for [`swarmcast_lstm::features`].
pub struct LogHistory<'a> {
    /// The log.
    pub log: &'a DemoLog,
    /// Frame index of the current sample.
    pub t: usize,
}

impl History for LogHistory<'_> {
    fn robots(&self) -> usize {
        self.log.robots()
    }
    fn obstacles(&self) -> usize {
        self.log.obstacles()
    }
    fn robot(&self, back: usize, j: usize) -> ([f32; 3], [f32; 3]) {
        let k = self.t - back;
        let p = &self.log.position;
        let v = &self.log.velocity;
        (
            [p[[k, j, 0]], p[[k, j, 1]], p[[k, j, 2]]],
            [v[[k, j, 0]], v[[k, j, 1]], v[[k, j, 2]]],
        )
    }
    fn obstacle(&self, o: usize) -> ([f32; 3], [f32; 3]) {
        let p = &self.log.obstacle_position;
        let v = &self.log.obstacle_velocity;
        let t = self.t;
        (
            [p[[t, o, 0]], p[[t, o, 1]], p[[t, o, 2]]],
            [v[[t, o, 0]], v[[t, o, 1]], v[[t, o, 2]]],
        )
    }
}

fn extend(mm: &mut MinMax, i: usize, x: f32) {
    mm.min[i] = mm.min[i].min(x);
    mm.max[i] = mm.max[i].max(x);
}

/// Fits the min-max scaler on every frame of `log`: velocities (query and target), relative robot
/// states over all pairs, relative obstacle states over all robot–obstacle pairs.
pub fn fit_scaler(log: &DemoLog) -> Scaler {
    let empty = |n: usize| MinMax {
        min: vec![f32::INFINITY; n],
        max: vec![f32::NEG_INFINITY; n],
    };
    let (mut vel, mut others, mut obstacles) = (empty(3), empty(6), empty(6));
    let (f, n, m) = (log.frames(), log.robots(), log.obstacles());
    for k in 0..f {
        for q in 0..n {
            for d in 0..3 {
                extend(&mut vel, d, log.velocity[[k, q, d]]);
            }
            for j in (0..n).filter(|&j| j != q) {
                for d in 0..3 {
                    extend(
                        &mut others,
                        d,
                        log.position[[k, j, d]] - log.position[[k, q, d]],
                    );
                    extend(
                        &mut others,
                        3 + d,
                        log.velocity[[k, j, d]] - log.velocity[[k, q, d]],
                    );
                }
            }
            for o in 0..m {
                for d in 0..3 {
                    extend(
                        &mut obstacles,
                        d,
                        log.obstacle_position[[k, o, d]] - log.position[[k, q, d]],
                    );
                    extend(
                        &mut obstacles,
                        3 + d,
                        log.obstacle_velocity[[k, o, d]] - log.velocity[[k, q, d]],
                    );
                }
            }
        }
    }
    // Groups never seen (no other robot / no obstacle) keep a unit range; a feature constant in
    // the data gets one around its value.
    let finish = |mm: MinMax| {
        if mm.min.iter().all(|v| v.is_finite()) {
            mm.widen_constant_features()
        } else {
            MinMax::unit(mm.min.len())
        }
    };
    let vel = finish(vel);
    Scaler {
        query: vel.clone(),
        others: finish(others),
        obstacles: finish(obstacles),
        target: vel,
    }
}
