//! Training batches: windows of demonstration logs as the network's padded input tensors and
//! their targets, with each window's world as a conditioned model's condition inputs.

use candle_core::{Device, Tensor};
use swarmcast_data::dataset::DemoLog;
use swarmcast_data::windows::{LogHistory, Window};
use swarmcast_lstm::features::write_features;
use swarmcast_lstm::{Condition, ModelConfig};

use crate::model::Batch;

/// Builds a padded batch from windows of several logs: the network's inputs from `logs`, the
/// targets (the query's future velocities) from `truths`, the same logs or their true states
/// when `logs` are sensed copies (`swarmcast_data::sensed`). `frame_std_m[l]`, when given, holds
/// the noise level of log l's sensed frames; a conditioned model's condition inputs come from it
/// and from the plant recorded in the log.
pub fn make_batch(
    logs: &[DemoLog],
    truths: &[DemoLog],
    frame_std_m: Option<&[Vec<Option<f32>>]>,
    items: &[(usize, Window)],
    cfg: &ModelConfig,
    device: &Device,
) -> candle_core::Result<Batch> {
    let (t_o, t_h) = (cfg.history, cfg.horizon);
    let b = items.len();
    let k_max = items
        .iter()
        .map(|(l, _)| logs[*l].robots() - 1)
        .max()
        .unwrap_or(0);
    let m_max = items
        .iter()
        .map(|(l, _)| logs[*l].obstacles())
        .max()
        .unwrap_or(0);
    let mut query = vec![0f32; b * t_o * 3];
    let mut others = vec![0f32; b * k_max * t_o * 6];
    let mut others_mask = vec![0f32; b * k_max];
    let mut obstacles = vec![0f32; b * m_max * 6];
    let mut obstacles_mask = vec![0f32; b * m_max];
    let mut target = vec![0f32; b * t_h * 3];
    let c_len = cfg.condition_inputs();
    let mut condition = vec![0f32; b * c_len];
    for (i, (l, w)) in items.iter().enumerate() {
        if let Some(scale) = &cfg.conditioning {
            let std = frame_std_m.and_then(|f| f[*l][w.t]);
            let c = window_condition(&truths[*l], std);
            condition[i * c_len..(i + 1) * c_len].copy_from_slice(&c.inputs(scale));
        }
        let log = &logs[*l];
        let (k, m) = (log.robots() - 1, log.obstacles());
        let history = LogHistory { log, t: w.t };
        write_features(
            &history,
            w.query,
            t_o,
            &cfg.scaler,
            &mut query[i * t_o * 3..(i + 1) * t_o * 3],
            &mut others[i * k_max * t_o * 6..(i * k_max + k) * t_o * 6],
            &mut obstacles[i * m_max * 6..(i * m_max + m) * 6],
        );
        others_mask[i * k_max..i * k_max + k]
            .iter_mut()
            .for_each(|v| *v = 1.0);
        obstacles_mask[i * m_max..i * m_max + m]
            .iter_mut()
            .for_each(|v| *v = 1.0);
        for s in 0..t_h {
            for d in 0..3 {
                target[(i * t_h + s) * 3 + d] = cfg
                    .scaler
                    .target
                    .scale(d, truths[*l].velocity[[w.t + 1 + s, w.query, d]]);
            }
        }
    }
    Ok(Batch {
        query: Tensor::from_vec(query, (b, t_o, 3), device)?,
        others: Tensor::from_vec(others, (b, k_max, t_o, 6), device)?,
        others_mask: Tensor::from_vec(others_mask, (b, k_max), device)?,
        obstacles: Tensor::from_vec(obstacles, (b, m_max, 6), device)?,
        obstacles_mask: Tensor::from_vec(obstacles_mask, (b, m_max), device)?,
        condition: Tensor::from_vec(condition, (b, c_len), device)?,
        target: Tensor::from_vec(target, (b, t_h, 3), device)?,
    })
}

/// The world a training window was flown and sensed in: the plant recorded in its data set and,
/// where its inputs were sensed, their noise level.
pub fn window_condition(log: &DemoLog, sensed_std_m: Option<f32>) -> Condition {
    Condition {
        estimated: sensed_std_m.is_some(),
        position_std_m: sensed_std_m.map_or(0.0, f64::from),
        command_delay_s: log.plant.command_delay_steps as f64 * log.dt_s,
    }
}

/// Where the windows' inputs come from: the logs the network reads, their true states, and the
/// noise level of each sensed frame (none: every frame is a true state).
#[derive(Clone, Copy)]
pub struct WindowSource<'a> {
    /// What the network reads (the logs or their sensed copies).
    pub inputs: &'a [DemoLog],
    /// The true states (the targets).
    pub truths: &'a [DemoLog],
    /// Per log and frame, the noise level of its sensed inputs.
    pub frame_std_m: Option<&'a [Vec<Option<f32>>]>,
}

impl WindowSource<'_> {
    /// The batch of `items` ([`make_batch`]).
    pub fn batch(
        &self,
        items: &[(usize, Window)],
        cfg: &ModelConfig,
    ) -> candle_core::Result<Batch> {
        make_batch(
            self.inputs,
            self.truths,
            self.frame_std_m,
            items,
            cfg,
            &Device::Cpu,
        )
    }

    /// The world of `item`: its inputs' noise level (none: true states) and its plant's latency
    /// (steps).
    pub(crate) fn world(&self, item: &(usize, Window)) -> (Option<f32>, usize) {
        let (l, w) = item;
        let std = self.frame_std_m.and_then(|f| f[*l][w.t]);
        (std, self.truths[*l].plant.command_delay_steps)
    }
}
