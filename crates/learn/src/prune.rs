//! A smaller network's start from a trained one (structured pruning): each layer keeps the
//! teacher's units whose outgoing weights are largest, with every weight between kept units
//! copied. A distilled network (`crate::distill`) started so begins near its teacher instead of
//! at random.

use std::collections::HashMap;

use candle_core::Tensor;
use candle_nn::VarMap;
use swarmcast_core::OptionError;
use swarmcast_lstm::{Architecture, ModelConfig, ModelKind};

use crate::distill::Teacher;
use crate::weights::sorted_vars;
use crate::LearnError;

/// The units each layer keeps, as indices into the teacher's layer (ascending).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KeptUnits {
    /// Of the query LSTM.
    pub query: Vec<u32>,
    /// Of the other-robots LSTM and the obstacle layer (pooled together, so kept together).
    pub others: Vec<u32>,
    /// Of the decoder LSTM.
    pub decoder: Vec<u32>,
    /// Of the decoder's dense layer.
    pub dense: Vec<u32>,
}

/// Sets every variable of `student` (of `student_cfg`'s sizes) from `teacher`'s weights, pruned
/// to the student's sizes, and says which units were kept. The student must be of the teacher's
/// kind with sizes no larger than its.
pub fn start_pruned(
    student: &VarMap,
    student_cfg: &ModelConfig,
    teacher: &Teacher,
) -> Result<KeptUnits, LearnError> {
    let teacher_cfg = &teacher.config;
    check_sizes(&student_cfg.architecture, &teacher_cfg.architecture)?;
    if student_cfg.kind != teacher_cfg.kind || student_cfg.kind != ModelKind::Interaction {
        return Err(OptionError::new(
            "prune_init",
            "prunes an interaction teacher into an interaction network",
        )
        .into());
    }
    let weights = teacher.weights_file.as_path();
    let get = |name: &str| -> Result<Tensor, LearnError> {
        teacher
            .tensor(name)
            .ok_or_else(|| LearnError::Data(format!("{}: no tensor `{name}`", weights.display())))
    };
    let (s, t) = (student_cfg.architecture, teacher_cfg.architecture);
    let decoder_in = get("decoder.weight_ih_l0")?;
    // Importance of a unit: the norm of the weights that read it downstream.
    let code_importance = column_norms(&decoder_in)?;
    let query = largest(&code_importance[..t.query_hidden], s.query_hidden);
    let others = largest(
        &code_importance[t.query_hidden..t.query_hidden + t.others_hidden],
        s.others_hidden,
    );
    let dense_w = get("dense.weight")?;
    let recurrent = column_norms(&get("decoder.weight_hh_l0")?)?;
    let decoder_importance: Vec<f32> = (column_norms(&dense_w)?.iter().zip(&recurrent))
        .map(|(a, b)| a + b)
        .collect();
    let decoder = largest(&decoder_importance, s.decoder_hidden);
    let dense = largest(&column_norms(&get("output.weight")?)?, s.dense);
    let kept = KeptUnits {
        query,
        others,
        decoder,
        dense,
    };
    // The decoder reads [z_q, z_e, condition]: the kept units of each code, every condition input.
    let width = decoder_in.dim(1)?;
    let decoder_inputs: Vec<u32> = (kept.query.iter().copied())
        .chain(kept.others.iter().map(|u| u + t.query_hidden as u32))
        .chain((t.query_hidden + t.others_hidden) as u32..width as u32)
        .collect();
    let mut values: HashMap<String, Tensor> = HashMap::new();
    let mut lstm = |prefix: &str, units: &[u32], hidden: usize, inputs: Option<&[u32]>| {
        let rows = gate_rows(units, hidden);
        let w_ih = pick(&get(&format!("{prefix}.weight_ih_l0"))?, 0, &rows)?;
        let w_ih = match inputs {
            Some(columns) => pick(&w_ih, 1, columns)?,
            None => w_ih,
        };
        let w_hh = pick(
            &pick(&get(&format!("{prefix}.weight_hh_l0"))?, 0, &rows)?,
            1,
            units,
        )?;
        values.insert(format!("{prefix}.weight_ih_l0"), w_ih);
        values.insert(format!("{prefix}.weight_hh_l0"), w_hh);
        for bias in ["bias_ih_l0", "bias_hh_l0"] {
            let b = pick(&get(&format!("{prefix}.{bias}"))?, 0, &rows)?;
            values.insert(format!("{prefix}.{bias}"), b);
        }
        Ok::<(), LearnError>(())
    };
    lstm("query", &kept.query, t.query_hidden, None)?;
    lstm("others", &kept.others, t.others_hidden, None)?;
    lstm(
        "decoder",
        &kept.decoder,
        t.decoder_hidden,
        Some(&decoder_inputs),
    )?;
    let mut dense_layer = |name: &str, rows: Option<&[u32]>, columns: &[u32]| {
        let w = get(&format!("{name}.weight"))?;
        let b = get(&format!("{name}.bias"))?;
        let (w, b) = match rows {
            Some(rows) => (pick(&w, 0, rows)?, pick(&b, 0, rows)?),
            None => (w, b),
        };
        values.insert(format!("{name}.weight"), pick(&w, 1, columns)?);
        values.insert(format!("{name}.bias"), b);
        Ok::<(), LearnError>(())
    };
    dense_layer("obstacles", Some(&kept.others), &[0, 1, 2, 3, 4, 5])?;
    dense_layer("dense", Some(&kept.dense), &kept.decoder)?;
    dense_layer("output", None, &kept.dense)?;
    if teacher.tensor("blend.weight").is_some() {
        dense_layer("blend", None, &kept.decoder)?;
    }
    for (name, var) in sorted_vars(student) {
        let Some(value) = values.get(&name) else {
            // A gate the teacher lacks keeps its zero start.
            continue;
        };
        if value.dims() != var.as_tensor().dims() {
            return Err(LearnError::Data(format!(
                "{}: `{name}` pruned to {:?}, the network has {:?}",
                weights.display(),
                value.dims(),
                var.as_tensor().dims()
            )));
        }
        var.set(value)?;
    }
    Ok(kept)
}

fn check_sizes(student: &Architecture, teacher: &Architecture) -> Result<(), LearnError> {
    for ((field, s), (_, t)) in student.named_sizes().into_iter().zip(teacher.named_sizes()) {
        if s > t {
            return Err(OptionError::new(
                field,
                format!("a pruned start keeps at most the teacher's {t} units, got {s}"),
            )
            .into());
        }
    }
    Ok(())
}

/// The L2 norm of each column of a matrix.
fn column_norms(w: &Tensor) -> Result<Vec<f32>, LearnError> {
    Ok(w.sqr()?.sum(0)?.sqrt()?.to_vec1::<f32>()?)
}

/// The indices of the `k` largest values, ascending (ties to the lower index).
fn largest(values: &[f32], k: usize) -> Vec<u32> {
    let mut order: Vec<u32> = (0..values.len() as u32).collect();
    order.sort_by(|&a, &b| {
        values[b as usize]
            .total_cmp(&values[a as usize])
            .then(a.cmp(&b))
    });
    let mut kept = order[..k.min(order.len())].to_vec();
    kept.sort_unstable();
    kept
}

/// The rows of an LSTM's four gate blocks (each `hidden` rows) that belong to `units`.
fn gate_rows(units: &[u32], hidden: usize) -> Vec<u32> {
    (0..4u32)
        .flat_map(|gate| units.iter().map(move |u| gate * hidden as u32 + u))
        .collect()
}

fn pick(t: &Tensor, dim: usize, indices: &[u32]) -> Result<Tensor, LearnError> {
    let idx = Tensor::new(indices, t.device())?;
    Ok(t.index_select(&idx, dim)?.contiguous()?)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_largest_units_are_kept_in_order() {
        assert_eq!(
            super::largest(&[0.1, 3.0, 2.0, 3.0, -1.0], 3),
            vec![1, 2, 3]
        );
        assert_eq!(
            super::gate_rows(&[0, 2], 4),
            vec![0, 2, 4, 6, 8, 10, 12, 14]
        );
    }
}
