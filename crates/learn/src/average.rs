//! Weight averaging: a convex combination of trained models of one architecture and one scaler
//! (models from one training run, e.g. the best weights of two stages; "model soups").
//!
//! Why: a model is chosen for two things at once, its prediction error and how the planner flies
//! with it. Models along one training run lie in one basin of the loss, so their weighted average
//! is a model too, and sweeping the weight trades the two criteria smoothly; the weight is then
//! chosen on validation data and validation instances (see `docs/notes/training-log.md`).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Tensor};
use serde_json::json;
use swarmcast_core::OptionError;
use swarmcast_lstm::ModelConfig;

use crate::train::{write_json_atomic, write_via_temp};
use crate::weights::check_finite;
use crate::LearnError;

/// Largest accepted |Σ weights − 1|.
const WEIGHT_SUM_TOLERANCE: f64 = 1e-6;

/// Writes `out/model.safetensors` + `out/config.json`: Σ_k `weights[k]` · `models[k]` (each a
/// folder with `model.safetensors` and `config.json`). The weights must be ≥ 0 and sum to 1; the
/// models must agree on kind, architecture, history, horizon, Δt, scaler, tensor names and shapes.
/// The config's `training` record lists the inputs, their weights and their own records, and
/// `selection` (how the weights were chosen) when given.
pub fn average_models(
    models: &[PathBuf],
    weights: &[f64],
    selection: Option<&serde_json::Value>,
    out: &Path,
) -> Result<(), LearnError> {
    if models.len() < 2 {
        return Err(OptionError::new("models", "give at least two models to average").into());
    }
    if weights.len() != models.len() {
        return Err(OptionError::new(
            "weights",
            format!("{} weights for {} models", weights.len(), models.len()),
        )
        .into());
    }
    if let Some(w) = weights.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
        return Err(OptionError::new("weights", format!("{w} is not a finite weight ≥ 0")).into());
    }
    let sum: f64 = weights.iter().sum();
    if (sum - 1.0).abs() > WEIGHT_SUM_TOLERANCE {
        return Err(OptionError::new("weights", format!("the weights sum to {sum}, not 1")).into());
    }

    let configs = models
        .iter()
        .map(|m| ModelConfig::read(&m.join("config.json")))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|source| LearnError::Model {
            context: String::new(),
            source,
        })?;
    let first = &configs[0];
    for (model, cfg) in models.iter().zip(&configs).skip(1) {
        let file = model.join("config.json");
        let mismatch = |field: &str| {
            LearnError::Data(format!(
                "{}: {field} differs from {}",
                file.display(),
                models[0].join("config.json").display()
            ))
        };
        if cfg.kind != first.kind {
            return Err(mismatch("kind"));
        }
        if cfg.architecture != first.architecture {
            return Err(mismatch("architecture"));
        }
        if (cfg.history, cfg.horizon, cfg.dt_s) != (first.history, first.horizon, first.dt_s) {
            return Err(mismatch("history/horizon/dt_s"));
        }
        // Weights fitted to different scalings compute different functions: never mix them.
        if cfg.scaler != first.scaler {
            return Err(mismatch("scaler"));
        }
    }

    let device = Device::Cpu;
    let mut sum_tensors: HashMap<String, Tensor> = HashMap::new();
    for (k, (model, &w)) in models.iter().zip(weights).enumerate() {
        let file = model.join("model.safetensors");
        let tensors = candle_core::safetensors::load(&file, &device).map_err(|source| {
            LearnError::Weights {
                path: file.clone(),
                source,
            }
        })?;
        if k > 0 && tensors.len() != sum_tensors.len() {
            return Err(LearnError::Data(format!(
                "{}: {} tensors, {} has {}",
                file.display(),
                tensors.len(),
                models[0].join("model.safetensors").display(),
                sum_tensors.len()
            )));
        }
        for (name, tensor) in tensors {
            if tensor.dtype() != DType::F32 {
                return Err(LearnError::Data(format!(
                    "{}: tensor `{name}` is {:?}, not f32",
                    file.display(),
                    tensor.dtype()
                )));
            }
            check_finite(&file, &name, &tensor)?;
            let scaled = tensor.affine(w, 0.0)?;
            if k == 0 {
                sum_tensors.insert(name, scaled);
                continue;
            }
            let Some(acc) = sum_tensors.get_mut(&name) else {
                return Err(LearnError::Data(format!(
                    "{}: tensor `{name}` is not in {}",
                    file.display(),
                    models[0].join("model.safetensors").display()
                )));
            };
            if acc.dims() != scaled.dims() {
                return Err(LearnError::Data(format!(
                    "{}: tensor `{name}` has shape {:?}, {:?} in {}",
                    file.display(),
                    scaled.dims(),
                    acc.dims(),
                    models[0].join("model.safetensors").display()
                )));
            }
            *acc = (&*acc + scaled)?;
        }
    }

    std::fs::create_dir_all(out).map_err(|source| LearnError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    write_via_temp(&out.join("model.safetensors"), |temp| {
        candle_core::safetensors::save(&sum_tensors, temp).map_err(LearnError::from)
    })?;
    let mut cfg = first.clone();
    cfg.training = json!({
        "averaged": models
            .iter()
            .zip(weights)
            .zip(&configs)
            .map(|((m, w), c)| json!({
                "model": m.display().to_string(),
                "weight": w,
                "training": c.training,
            }))
            .collect::<Vec<_>>(),
    });
    if let Some(selection) = selection {
        cfg.training["selection"] = selection.clone();
    }
    write_json_atomic(&cfg, &out.join("config.json"))
}
