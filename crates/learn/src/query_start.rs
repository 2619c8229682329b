//! Starting an interaction model from a trained query-only model.
//!
//! The two networks share the query encoder, the decoder LSTM's hidden size, the Dense layer and
//! the output layer; they differ only in the decoder's input, `[z_q]` (query-only) against
//! `[z_q, z_e]` (interaction). Copying the query-only weights and giving the decoder zero input
//! weights for z_e makes the interaction network compute exactly the query-only prediction: its
//! training then starts at the query-only model's error and can only add what the neighbours
//! explain, instead of learning the query's own dynamics and the interactions at once. The
//! other-robot LSTM and the obstacle layer keep their (seeded) random initialisation.

use std::path::Path;

use candle_core::{DType, Device, Tensor};
use candle_nn::VarMap;
use swarmcast_lstm::{ModelConfig, ModelKind};

use crate::weights::{check_finite, sorted_vars};
use crate::LearnError;

/// The decoder's input weights: the only tensor whose shape differs between the two kinds.
const DECODER_INPUT_WEIGHTS: &str = "decoder.weight_ih_l0";

/// Layers only the interaction network has; they keep their initialisation.
fn interaction_only(name: &str) -> bool {
    name.starts_with("others.") || name.starts_with("obstacles.")
}

/// `tensor` as the variable `name` of shape `wanted` takes it: the input weights of an LSTM
/// (the decoder's, or a conditioned encoder's) of a parent with fewer inputs get zero columns for
/// the new inputs (they are appended after the parent's), every other tensor is returned as it
/// is.
fn widen_decoder_input(name: &str, tensor: Tensor, wanted: &[usize]) -> Result<Tensor, LearnError> {
    if (name == DECODER_INPUT_WEIGHTS || name.ends_with(".weight_ih_l0"))
        && tensor.rank() == 2
        && tensor.dims()[0] == wanted[0]
        && tensor.dims()[1] < wanted[1]
    {
        let zeros = Tensor::zeros(
            (wanted[0], wanted[1] - tensor.dims()[1]),
            DType::F32,
            &Device::Cpu,
        )?;
        Ok(Tensor::cat(&[&tensor, &zeros], 1)?)
    } else {
        Ok(tensor)
    }
}

/// Loads every variable of `varmap` from the safetensors file `path` (a model or checkpoint of
/// the same network). A parent without condition inputs may start a conditioned network: its
/// decoder gets zero weights from them, so that the start predicts as the parent; so may a
/// parent without the constant-velocity gate (`blend.*`, which then stays zero). Errors name
/// the file and the tensor.
pub fn load_widening(varmap: &VarMap, path: &Path) -> Result<(), LearnError> {
    load_vars(varmap, path, |_| false)
}

/// Sets every variable of `varmap` whose name `keep` does not claim from the safetensors file
/// `path`, each checked finite and widened to its variable's shape ([`widen_decoder_input`]);
/// the error names the file and the tensor.
fn load_vars(varmap: &VarMap, path: &Path, keep: impl Fn(&str) -> bool) -> Result<(), LearnError> {
    let tensors = candle_core::safetensors::load(path, &Device::Cpu).map_err(|source| {
        LearnError::Weights {
            path: path.to_path_buf(),
            source,
        }
    })?;
    for (name, var) in sorted_vars(varmap) {
        if keep(&name) {
            continue;
        }
        let wanted = var.as_tensor().dims().to_vec();
        let Some(tensor) = tensors.get(name.as_str()) else {
            if name.starts_with("blend.") {
                // A parent without the constant-velocity gate: the gate keeps its zero start.
                continue;
            }
            return Err(LearnError::Data(format!(
                "{}: no tensor `{name}`",
                path.display()
            )));
        };
        let tensor = tensor.to_dtype(DType::F32)?;
        check_finite(path, &name, &tensor)?;
        let value = widen_decoder_input(&name, tensor, &wanted)?;
        if value.dims() != wanted.as_slice() {
            return Err(LearnError::Data(format!(
                "{}: `{name}` has shape {:?}, expected {:?}",
                path.display(),
                value.dims(),
                wanted
            )));
        }
        var.set(&value)?;
    }
    Ok(())
}

/// Loads the query-only model in `dir` (`model.safetensors` + `config.json`) into the variables
/// of an interaction network described by `cfg`, and takes over its query and target scalers
/// (the copied layers only mean what they meant under those scalers). Errors name the file and
/// the field or tensor.
pub fn load_query_only(
    varmap: &VarMap,
    cfg: &mut ModelConfig,
    dir: &Path,
) -> Result<(), LearnError> {
    let config_path = dir.join("config.json");
    let weights_path = dir.join("model.safetensors");
    let source = ModelConfig::read(&config_path).map_err(|source| LearnError::Model {
        context: String::new(),
        source,
    })?;
    let field = |name: &str, reason: String| {
        Err(LearnError::Data(format!(
            "{}: `{name}`: {reason}",
            config_path.display()
        )))
    };
    if cfg.kind != ModelKind::Interaction {
        return Err(swarmcast_core::OptionError::new(
            "init_query_from",
            "only an interaction model starts from a query-only model",
        )
        .into());
    }
    if source.kind != ModelKind::QueryOnly {
        return field("kind", format!("{:?}, expected QueryOnly", source.kind));
    }
    if source.architecture != cfg.architecture {
        return field(
            "architecture",
            format!(
                "{:?} differs from the model being trained ({:?})",
                source.architecture, cfg.architecture
            ),
        );
    }
    if (source.history, source.horizon) != (cfg.history, cfg.horizon) {
        return field(
            "history/horizon",
            format!(
                "{}/{} differ from the model being trained ({}/{})",
                source.history, source.horizon, cfg.history, cfg.horizon
            ),
        );
    }
    // The decoder gets zero weights from the environment code (and any condition inputs), so
    // it sees z_q exactly as before; the interaction-only layers keep their initialisation.
    load_vars(varmap, &weights_path, interaction_only)?;
    cfg.scaler.query = source.scaler.query;
    cfg.scaler.target = source.scaler.target;
    Ok(())
}
