//! Checks and views of a model's variables shared by training, the query-only start and
//! averaging.

use std::path::Path;

use candle_core::{DType, Tensor};
use candle_nn::VarMap;

use crate::LearnError;

/// An error naming `file` and the tensor when a weight is NaN or infinite: such weights would
/// poison every prediction and every later training step.
pub(crate) fn check_finite(file: &Path, name: &str, tensor: &Tensor) -> Result<(), LearnError> {
    let values = tensor
        .flatten_all()?
        .to_dtype(DType::F32)?
        .to_vec1::<f32>()?;
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(LearnError::Data(format!(
            "{}: `{name}`: entry {i} is {} (weights must be finite)",
            file.display(),
            values[i]
        ))),
        None => Ok(()),
    }
}

pub(crate) fn check_finite_vars(varmap: &VarMap, file: &Path) -> Result<(), LearnError> {
    for (name, var) in sorted_vars(varmap) {
        check_finite(file, &name, var.as_tensor())?;
    }
    Ok(())
}

/// The variables by name, in name order (handles: they share storage with the map).
pub(crate) fn sorted_vars(varmap: &VarMap) -> Vec<(String, candle_core::Var)> {
    let mut vars: Vec<(String, candle_core::Var)> = varmap
        .data()
        .lock()
        .expect("the var map is not shared across a panic")
        .iter()
        .map(|(name, var)| (name.clone(), var.clone()))
        .collect();
    vars.sort_by(|a, b| a.0.cmp(&b.0));
    vars
}
