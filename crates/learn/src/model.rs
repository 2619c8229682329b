//! The paper's network in candle, with the parameter names the DL-free inference loads
//! (`swarmcast_lstm::network`):
//! query LSTM(64) over past velocities → z_q; shared LSTM(64) over each other robot's past
//! relative position and velocity and shared Dense(64, tanh) over each obstacle's current relative
//! state, stacked and max-pooled (masked, so batches may mix team sizes) → z_e; [z_q, z_e] (128)
//! repeated T_H times into LSTM(128) → Dense(64, tanh) → Dense(3): T_H future velocities (scaled).
//! A conditioned model appends its condition inputs to [z_q, z_e] (`swarmcast_lstm::condition`).

use candle_core::{DType, Device, Result, Tensor, D};
use candle_nn::{rnn::LSTMConfig, Linear, Module, VarBuilder, LSTM, RNN};
use swarmcast_lstm::{ModelConfig, ModelKind};

/// A padded batch. Masks hold 1 for a real robot/obstacle and 0 for padding.
#[derive(Debug)]
pub struct Batch {
    /// Query velocities (B, T_O, 3).
    pub query: Tensor,
    /// Other robots (B, K, T_O, 6).
    pub others: Tensor,
    /// (B, K)
    pub others_mask: Tensor,
    /// Obstacles (B, M, 6).
    pub obstacles: Tensor,
    /// (B, M)
    pub obstacles_mask: Tensor,
    /// Condition inputs (B, C); C = 0 for an unconditioned model (`swarmcast_lstm::condition`).
    pub condition: Tensor,
    /// Target velocities (B, T_H, 3).
    pub target: Tensor,
}

/// The network.
pub struct PredictorNet {
    kind: ModelKind,
    conditioned: bool,
    /// The encoders read the condition at every step too.
    conditioned_encoders: bool,
    horizon: usize,
    /// Width of the pooled code z_e (the other-robots LSTM's and the obstacle layer's).
    others_hidden: usize,
    query: LSTM,
    others: Option<LSTM>,
    obstacles: Option<Linear>,
    decoder: LSTM,
    dense: Linear,
    output: Linear,
    /// The constant-velocity gate (`ModelConfig::cvm_blend`) and the per-axis map (a, b) from a
    /// scaled query velocity to the target's scale, each (1, 1, 3).
    blend: Option<(Linear, Tensor, Tensor)>,
}

fn last_hidden(lstm: &LSTM, x: &Tensor) -> Result<Tensor> {
    let states = lstm.seq(x)?;
    Ok(states.last().expect("non-empty sequence").h().clone())
}

impl PredictorNet {
    /// Creates the layers under `vb` (names: query, others, obstacles, decoder, dense, output).
    pub fn new(cfg: &ModelConfig, vb: VarBuilder) -> Result<Self> {
        let a = cfg.architecture;
        let lstm_cfg = LSTMConfig::default();
        let extra = cfg.encoder_condition_inputs();
        let query = candle_nn::lstm(3 + extra, a.query_hidden, lstm_cfg, vb.pp("query"))?;
        let (others, obstacles) = match cfg.kind {
            ModelKind::Interaction => (
                Some(candle_nn::lstm(
                    6 + extra,
                    a.others_hidden,
                    lstm_cfg,
                    vb.pp("others"),
                )?),
                Some(candle_nn::linear(6, a.others_hidden, vb.pp("obstacles"))?),
            ),
            ModelKind::QueryOnly => (None, None),
        };
        let joint = cfg.decoder_inputs();
        let decoder = candle_nn::lstm(joint, a.decoder_hidden, lstm_cfg, vb.pp("decoder"))?;
        let dense = candle_nn::linear(a.decoder_hidden, a.dense, vb.pp("dense"))?;
        let output = candle_nn::linear(a.dense, 3, vb.pp("output"))?;
        let blend = if cfg.cvm_blend {
            let layer = candle_nn::linear(a.decoder_hidden, 1, vb.pp("blend"))?;
            let map = cfg.query_to_target();
            let device = vb.device();
            let scale = Tensor::new(map.map(|m| m.0).as_slice(), device)?.reshape((1, 1, 3))?;
            let offset = Tensor::new(map.map(|m| m.1).as_slice(), device)?.reshape((1, 1, 3))?;
            Some((layer, scale, offset))
        } else {
            None
        };
        Ok(Self {
            kind: cfg.kind,
            conditioned: cfg.conditioning.is_some(),
            conditioned_encoders: extra > 0,
            horizon: cfg.horizon,
            others_hidden: a.others_hidden,
            query,
            others,
            obstacles,
            decoder,
            dense,
            output,
            blend,
        })
    }

    /// Scaled future velocities (B, T_H, 3).
    pub fn forward(&self, batch: &Batch) -> Result<Tensor> {
        let b = batch.query.dim(0)?;
        // Conditioned encoders read the condition beside every step's inputs.
        let with_condition = |x: &Tensor| -> Result<Tensor> {
            if !self.conditioned_encoders {
                return Ok(x.clone());
            }
            let (n, t, _) = x.dims3()?;
            let c = batch.condition.dim(1)?;
            let per_row = batch
                .condition
                .repeat((1, n / b))?
                .reshape((n, 1, c))?
                .broadcast_as((n, t, c))?
                .contiguous()?;
            Tensor::cat(&[x, &per_row], 2)
        };
        let z_q = last_hidden(&self.query, &with_condition(&batch.query)?)?;
        let joint = match (self.kind, &self.others, &self.obstacles) {
            (ModelKind::Interaction, Some(others), Some(obstacles)) => {
                let (_, k, t, _) = batch.others.dims4()?;
                let m = batch.obstacles.dim(1)?;
                let hidden = self.others_hidden;
                let mut codes = Vec::new();
                let mut masks = Vec::new();
                if k > 0 {
                    let flat = batch.others.reshape((b * k, t, 6))?;
                    codes.push(
                        last_hidden(others, &with_condition(&flat)?)?.reshape((b, k, hidden))?,
                    );
                    masks.push(batch.others_mask.clone());
                }
                if m > 0 {
                    codes.push(obstacles.forward(&batch.obstacles)?.tanh()?);
                    masks.push(batch.obstacles_mask.clone());
                }
                let z_e = if codes.is_empty() {
                    Tensor::zeros((b, hidden), DType::F32, batch.query.device())?
                } else {
                    let codes = Tensor::cat(&codes, 1)?;
                    let mask = Tensor::cat(&masks, 1)?;
                    // Padding slots get −1e9 before the max; samples with nothing to pool get 0.
                    let penalty = ((&mask - 1.0)? * 1e9)?.unsqueeze(2)?;
                    let pooled = codes.broadcast_add(&penalty)?.max(1)?;
                    let any = mask.max_keepdim(1)?;
                    pooled.broadcast_mul(&any)?
                };
                Tensor::cat(&[&z_q, &z_e], 1)?
            }
            _ => z_q,
        };
        // A conditioned model's decoder also reads the world it predicts in.
        let joint = if self.conditioned {
            Tensor::cat(&[&joint, &batch.condition], 1)?
        } else {
            joint
        };
        let width = joint.dim(1)?;
        let repeated = joint
            .unsqueeze(1)?
            .broadcast_as((b, self.horizon, width))?
            .contiguous()?;
        let states = self.decoder.seq(&repeated)?;
        let h = self.decoder.states_to_tensor(&states)?;
        let d = self.dense.forward(&h)?.tanh()?;
        let out = self.output.forward(&d)?;
        let Some((gate, scale, offset)) = &self.blend else {
            return Ok(out);
        };
        // v̂ = c + g (o − c) with c the query's current velocity in the target's scale and
        // g = 2 σ(−u), u = w · h + b; written o − tanh(u/2) (o − c), which is exactly o at a
        // zero start.
        let t_o = batch.query.dim(1)?;
        let current = batch
            .query
            .narrow(1, t_o - 1, 1)?
            .broadcast_mul(scale)?
            .broadcast_add(offset)?;
        let closing = (gate.forward(&h)? * 0.5)?.tanh()?;
        out.broadcast_sub(&out.broadcast_sub(&current)?.broadcast_mul(&closing)?)
    }
}

/// Squared L2 norm of the weight matrices (biases excluded) of every variable whose name contains
/// "weight".
pub fn l2_weights(vars: &[(String, candle_core::Var)]) -> Result<Tensor> {
    let mut total: Option<Tensor> = None;
    for (name, var) in vars {
        if name.contains("weight") {
            let s = var.as_tensor().sqr()?.sum_all()?;
            total = Some(match total {
                None => s,
                Some(t) => t.add(&s)?,
            });
        }
    }
    total.map_or_else(|| Tensor::new(0f32, &Device::Cpu), Ok)
}

/// The mean over the batch of the per-sample MSE, (B,) → scalar.
pub fn mse(prediction: &Tensor, target: &Tensor) -> Result<Tensor> {
    (prediction - target)?.sqr()?.mean_all()
}

/// What the loss compares: the scaled velocities themselves, or (`positions`) their running
/// sums along the horizon, which differ between prediction and target by the position error
/// over the time step in each axis's scale, so that an early step's error counts at every later
/// step as it does in the predicted positions.
pub fn compared(velocities: &Tensor, positions: bool) -> Result<Tensor> {
    if positions {
        velocities.cumsum(1)
    } else {
        Ok(velocities.clone())
    }
}

/// Per-sample MSE (B,).
pub fn per_sample_mse(prediction: &Tensor, target: &Tensor) -> Result<Tensor> {
    (prediction - target)?
        .sqr()?
        .flatten_from(1)?
        .mean(D::Minus1)
}
