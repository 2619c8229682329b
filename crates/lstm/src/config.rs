//! The model's JSON config: architecture, history and horizon lengths, and the min-max scaler
//! fitted on the training set. It travels next to the safetensors weights.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::calibration::StepCalibration;
use crate::condition::{ConditionScale, CONDITION_INPUTS};
use crate::ModelError;

/// Longest accepted history or horizon (steps).
pub const MAX_STEPS: usize = 1000;
/// Largest accepted layer width.
pub const MAX_LAYER: usize = 4096;
/// The narrowest range a scaler feature may have (m or m/s): a feature that was constant in the
/// fitting data has no scale, and any other value would reach the network thousands of times
/// outside [−1, 1].
pub const MIN_SCALER_SPAN: f32 = 1e-3;

/// Which network.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    /// The paper's interaction- and obstacle-aware model (query encoder + environment encoder).
    Interaction,
    /// The paper's "simple RNN": query encoder and decoder only.
    QueryOnly,
}

/// How the forward pass multiplies the weights that take bounded hidden states: the LSTMs'
/// recurrent weights, the decoder's input product and the dense layers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Products {
    /// In f32, as trained.
    #[default]
    F32,
    /// Weights and hidden states rounded to bf16 (8 significant bits), sums in f32, and the cell
    /// updates after them with a coarser exponential: twice the multiply-adds per instruction
    /// where the CPU has AVX-512 BF16, the same bits on every x86-64 CPU with AVX2
    /// (`crate::kernel`). Each encoder step's own inputs and the walkers' encoder stay in f32.
    Bf16,
}

impl Products {
    /// Whether these are the f32 products (a config file's default).
    pub fn is_f32(&self) -> bool {
        *self == Products::F32
    }
}

impl std::fmt::Display for Products {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Products::F32 => "f32",
            Products::Bf16 => "bf16",
        })
    }
}

/// Layer sizes (the paper: 64, 64, 64, 128, 64).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Architecture {
    /// Query LSTM hidden size.
    pub query_hidden: usize,
    /// Other-robots LSTM hidden size (= obstacle Dense size: they are max-pooled together).
    pub others_hidden: usize,
    /// Decoder LSTM hidden size.
    pub decoder_hidden: usize,
    /// Decoder Dense size.
    pub dense: usize,
}

impl ModelConfig {
    /// The first of kind, window lengths and time step in which `self` and `other` differ, by
    /// its `config.json` field: two models read and predict the same windows only where none
    /// does.
    pub fn differing_windows(&self, other: &ModelConfig) -> Option<&'static str> {
        if self.kind != other.kind {
            Some("kind")
        } else if self.history != other.history || self.horizon != other.horizon {
            Some("history/horizon")
        } else if self.dt_s != other.dt_s {
            Some("dt_s")
        } else {
            None
        }
    }
}

impl Architecture {
    /// Each layer size with its field's path in a model's `config.json`
    /// (`architecture.query_hidden`, …), for checks that name the field.
    pub fn named_sizes(&self) -> [(&'static str, usize); 4] {
        [
            ("architecture.query_hidden", self.query_hidden),
            ("architecture.others_hidden", self.others_hidden),
            ("architecture.decoder_hidden", self.decoder_hidden),
            ("architecture.dense", self.dense),
        ]
    }
}

impl Default for Architecture {
    fn default() -> Self {
        Self {
            query_hidden: 64,
            others_hidden: 64,
            decoder_hidden: 128,
            dense: 64,
        }
    }
}

/// Min-max scaling of one feature group to [−1, 1]: x_s = 2 (x − min) / (max − min) − 1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MinMax {
    /// Per-feature minimum.
    pub min: Vec<f32>,
    /// Per-feature maximum.
    pub max: Vec<f32>,
}

impl MinMax {
    /// Identity-like scaler of `n` features on [−1, 1].
    pub fn unit(n: usize) -> Self {
        Self {
            min: vec![-1.0; n],
            max: vec![1.0; n],
        }
    }

    /// Widens every feature whose range is narrower than [`MIN_SCALER_SPAN`] (constant in the
    /// data) to ±1 around its value, so that a different value at run time stays in range.
    pub fn widen_constant_features(mut self) -> Self {
        for (lo, hi) in self.min.iter_mut().zip(self.max.iter_mut()) {
            if *hi - *lo < MIN_SCALER_SPAN {
                let centre = 0.5 * (*lo + *hi);
                (*lo, *hi) = (centre - 1.0, centre + 1.0);
            }
        }
        self
    }

    /// Scales feature `i` of value `x`.
    #[inline]
    pub fn scale(&self, i: usize, x: f32) -> f32 {
        let span = (self.max[i] - self.min[i]).max(1e-6);
        2.0 * (x - self.min[i]) / span - 1.0
    }

    /// Inverse of [`MinMax::scale`].
    #[inline]
    pub fn unscale(&self, i: usize, s: f32) -> f32 {
        let span = (self.max[i] - self.min[i]).max(1e-6);
        (s + 1.0) * 0.5 * span + self.min[i]
    }
}

/// The scalers of the four feature groups.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scaler {
    /// Query velocities (3).
    pub query: MinMax,
    /// Other robots' relative position and velocity (6).
    pub others: MinMax,
    /// Obstacles' relative position and velocity (6).
    pub obstacles: MinMax,
    /// Target (future) velocities (3).
    pub target: MinMax,
}

/// Everything needed to rebuild the network around its weights.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Network kind.
    pub kind: ModelKind,
    /// Layer sizes.
    pub architecture: Architecture,
    /// History length T_O (samples, the current one included).
    pub history: usize,
    /// Prediction horizon T_H (steps).
    pub horizon: usize,
    /// Sampling time (s).
    pub dt_s: f64,
    /// Feature scaling.
    pub scaler: Scaler,
    /// A conditioned model's condition scales: the decoder then takes
    /// [`crate::condition::CONDITION_INPUTS`] more inputs, the world it predicts in
    /// ([`crate::condition`]). None for a model that is told nothing about its world.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub conditioning: Option<ConditionScale>,
    /// Blend each predicted velocity with constant velocity: v̂ₛ = c + gₛ (oₛ − c), where c is
    /// the query's current velocity (its last history step), oₛ the output layer's velocity and
    /// gₛ = 2 σ(−uₛ), uₛ = w · hₛ + b, a gate computed from the decoder's hidden state hₛ (tensors
    /// `blend.weight`, 1 × decoder hidden, and `blend.bias`). With w = 0 and b = 0 the gate is 1
    /// and the network predicts exactly as it would without it (v̂ₛ = oₛ − tanh(uₛ/2) (oₛ − c));
    /// the gate learns where constant velocity is the better guess (the first steps, hovering
    /// robots).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub cvm_blend: bool,
    /// A per-step blend of the predicted velocities with constant velocity, fitted after
    /// training ([`crate::calibration`]); none: the network's velocities as they are.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_calibration: Option<StepCalibration>,
    /// How the forward pass multiplies ([`Products`]; `f32` where the file does not say); a
    /// predictor may override it ([`crate::LstmPredictor::with_products`]).
    #[serde(default, skip_serializing_if = "Products::is_f32")]
    pub products: Products,
    /// Free-form training record (data set hash, command, metrics, wall time).
    #[serde(default)]
    pub training: serde_json::Value,
}

impl ModelConfig {
    /// Reads and parses a config JSON.
    pub fn read(path: &Path) -> Result<Self, ModelError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io {
            file: file.clone(),
            source: std::sync::Arc::new(e),
        })?;
        Self::from_json_str(&text, &file)
    }

    /// Parses and checks a config JSON's text; `file` names the source in errors.
    pub fn from_json_str(text: &str, file: &str) -> Result<Self, ModelError> {
        let file = file.to_string();
        let cfg: ModelConfig = serde_json::from_str(text).map_err(|e| ModelError::Invalid {
            file: file.clone(),
            field: format!("line {}", e.line()),
            reason: e.to_string(),
        })?;
        let groups = [
            ("scaler.query", &cfg.scaler.query, 3),
            ("scaler.others", &cfg.scaler.others, 6),
            ("scaler.obstacles", &cfg.scaler.obstacles, 6),
            ("scaler.target", &cfg.scaler.target, 3),
        ];
        for (field, s, n) in groups {
            if s.min.len() != n || s.max.len() != n {
                return Err(ModelError::Invalid {
                    file: file.clone(),
                    field: field.into(),
                    reason: format!("needs {n} min and {n} max values"),
                });
            }
        }
        let bad = |field: &str, reason: String| ModelError::Invalid {
            file: file.clone(),
            field: field.into(),
            reason,
        };
        for (field, v) in [("history", cfg.history), ("horizon", cfg.horizon)] {
            if v == 0 || v > MAX_STEPS {
                return Err(bad(field, format!("must be in 1..={MAX_STEPS}, got {v}")));
            }
        }
        if !(cfg.dt_s.is_finite() && cfg.dt_s > 0.0 && cfg.dt_s <= 1.0) {
            return Err(bad(
                "dt_s",
                format!("must be in (0, 1] s, got {}", cfg.dt_s),
            ));
        }
        for (field, v) in cfg.architecture.named_sizes() {
            if v == 0 || v > MAX_LAYER {
                return Err(bad(field, format!("must be in 1..={MAX_LAYER}, got {v}")));
            }
        }
        for (field, s, n) in groups {
            for i in 0..n {
                let (lo, hi) = (s.min[i], s.max[i]);
                if !(lo.is_finite() && hi.is_finite() && hi >= lo) {
                    return Err(bad(
                        field,
                        format!("entry {i}: need finite min ≤ max, got [{lo}, {hi}]"),
                    ));
                }
                if hi - lo < MIN_SCALER_SPAN {
                    return Err(bad(
                        field,
                        format!(
                            "entry {i}: range [{lo}, {hi}] is narrower than {MIN_SCALER_SPAN} \
                             (a feature constant in the data it was fitted on)"
                        ),
                    ));
                }
            }
        }
        if let Some(scale) = &cfg.conditioning {
            scale
                .check()
                .map_err(|(field, reason)| bad(field, reason))?;
        }
        if let Some(calibration) = &cfg.step_calibration {
            calibration
                .check(cfg.horizon)
                .map_err(|(field, reason)| bad(field, reason))?;
        }
        Ok(cfg)
    }

    /// The affine map, per axis, from a scaled query velocity to the same velocity in the
    /// target's scale: `(a, b)` with target = a · query + b ([`ModelConfig::cvm_blend`]).
    pub fn query_to_target(&self) -> [(f32, f32); 3] {
        std::array::from_fn(|d| {
            let b = self
                .scaler
                .target
                .scale(d, self.scaler.query.unscale(d, 0.0));
            let a = self
                .scaler
                .target
                .scale(d, self.scaler.query.unscale(d, 1.0))
                - b;
            (a, b)
        })
    }

    /// Number of condition inputs the decoder takes (0 for an unconditioned model).
    pub fn condition_inputs(&self) -> usize {
        if self.conditioning.is_some() {
            CONDITION_INPUTS
        } else {
            0
        }
    }

    /// Number of condition inputs each encoder step takes (0 unless the condition reaches the
    /// encoders, [`ConditionScale::encoders`]).
    pub fn encoder_condition_inputs(&self) -> usize {
        match &self.conditioning {
            Some(s) if s.encoders => CONDITION_INPUTS,
            _ => 0,
        }
    }

    /// Width of the decoder's input: the query code, the environment code (interaction models)
    /// and the condition inputs.
    pub fn decoder_inputs(&self) -> usize {
        let a = self.architecture;
        let environment = match self.kind {
            ModelKind::Interaction => a.others_hidden,
            ModelKind::QueryOnly => 0,
        };
        a.query_hidden + environment + self.condition_inputs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_feature_is_widened_and_the_others_are_kept() {
        let fitted = MinMax {
            min: vec![-2.0, 0.0, 0.5],
            max: vec![2.0, 0.0, 0.5 + MIN_SCALER_SPAN / 2.0],
        }
        .widen_constant_features();
        assert_eq!(fitted.min[0], -2.0);
        assert_eq!(fitted.max[0], 2.0);
        assert_eq!((fitted.min[1], fitted.max[1]), (-1.0, 1.0));
        assert!((fitted.max[2] - fitted.min[2] - 2.0).abs() < 1e-6);
        // A value the data never held now scales into range instead of ~10⁶.
        assert!(fitted.scale(1, 0.5).abs() <= 1.0);
    }
}
