//! The learned predictor behind the core's [`Predictor`] seam: features from the robot's own
//! memory, one batched forward pass for all neighbours, velocities integrated from the current
//! positions (forward Euler, as the original: p̂_{t+k} = p̂_{t+k−1} + Δt·v̂_{t+k}).

use std::path::Path;

use swarmcast_core::predict::{ObservationMemory, Predictor};
use swarmcast_core::world::Vec3;

use crate::config::ModelKind;
use crate::features::{write_features, History, MemoryHistory};
use crate::network::{Network, Workspace};
use crate::ModelError;

/// An LSTM predictor (interaction-aware or query-only) with its buffers.
#[derive(Clone, Debug)]
pub struct LstmPredictor {
    network: Network,
    workspace: Workspace,
    query_buf: Vec<f32>,
    others_buf: Vec<f32>,
    obstacles_buf: Vec<f32>,
    label: String,
}

impl LstmPredictor {
    /// Wraps a loaded network.
    pub fn new(network: Network) -> Self {
        let label = match network.config.kind {
            ModelKind::Interaction => "rnn",
            ModelKind::QueryOnly => "query-only-rnn",
        }
        .to_string();
        Self {
            network,
            workspace: Workspace::default(),
            query_buf: Vec::new(),
            others_buf: Vec::new(),
            obstacles_buf: Vec::new(),
            label,
        }
    }

    /// Loads `DIR/model.safetensors` and `DIR/config.json`.
    pub fn load_dir(dir: &Path) -> Result<Self, ModelError> {
        Ok(Self::new(Network::load_dir(dir)?))
    }

    /// The network.
    pub fn network(&self) -> &Network {
        &self.network
    }

    /// Predicts the scaled-back velocities of `queries` from any [`History`] into `out`
    /// (Q × T_H × 3, m/s).
    pub fn predict_velocities<H: History + ?Sized>(
        &mut self,
        history: &H,
        queries: &[usize],
        out: &mut Vec<f32>,
    ) {
        let cfg = &self.network.config;
        let (t_o, t_h) = (cfg.history, cfg.horizon);
        let n = history.robots();
        let m = if cfg.kind == ModelKind::Interaction {
            history.obstacles()
        } else {
            0
        };
        let k = if cfg.kind == ModelKind::Interaction {
            n.saturating_sub(1)
        } else {
            0
        };
        let q_count = queries.len();
        self.query_buf.resize(q_count * t_o * 3, 0.0);
        self.others_buf.resize(q_count * k * t_o * 6, 0.0);
        self.obstacles_buf.resize(q_count * m * 6, 0.0);
        for (qi, &q) in queries.iter().enumerate() {
            if cfg.kind == ModelKind::Interaction {
                write_features(
                    history,
                    q,
                    t_o,
                    &cfg.scaler,
                    &mut self.query_buf[qi * t_o * 3..(qi + 1) * t_o * 3],
                    &mut self.others_buf[qi * k * t_o * 6..(qi + 1) * k * t_o * 6],
                    &mut self.obstacles_buf[qi * m * 6..(qi + 1) * m * 6],
                );
            } else {
                for s in 0..t_o {
                    let (_, v) = history.robot(t_o - 1 - s, q);
                    for d in 0..3 {
                        self.query_buf[(qi * t_o + s) * 3 + d] = cfg.scaler.query.scale(d, v[d]);
                    }
                }
            }
        }
        let scaled = self.network.forward(
            &mut self.workspace,
            q_count,
            &self.query_buf,
            k,
            &self.others_buf,
            m,
            &self.obstacles_buf,
        );
        out.clear();
        out.extend(
            scaled
                .iter()
                .enumerate()
                .map(|(i, s)| self.network.config.scaler.target.unscale(i % 3, *s)),
        );
        debug_assert_eq!(out.len(), q_count * t_h * 3);
    }
}

impl Predictor for LstmPredictor {
    fn name(&self) -> String {
        self.label.clone()
    }

    fn predict(
        &mut self,
        memory: &ObservationMemory,
        _ego: usize,
        queries: &[usize],
        horizon: usize,
        out: &mut [Vec3],
    ) {
        let history = MemoryHistory(memory);
        let mut velocities = std::mem::take(&mut self.workspace.output);
        self.predict_velocities(&history, queries, &mut velocities);
        let t_h = self.network.config.horizon;
        let dt = memory.dt_s;
        for (qi, &q) in queries.iter().enumerate() {
            let (p, _) = history.robot(0, q);
            let mut pos = [p[0] as f64, p[1] as f64, p[2] as f64];
            for k in 0..horizon {
                // Beyond the model's horizon the last predicted velocity is held.
                let s = k.min(t_h - 1);
                let v = &velocities[(qi * t_h + s) * 3..(qi * t_h + s) * 3 + 3];
                for d in 0..3 {
                    pos[d] += dt * v[d] as f64;
                }
                out[qi * horizon + k] = pos;
            }
        }
        self.workspace.output = velocities;
    }
}
