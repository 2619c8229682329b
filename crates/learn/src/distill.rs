//! Distillation: a network of other (usually smaller) layer sizes trained to predict what a
//! trained teacher predicts, window by window, instead of the recorded futures. The student
//! reads its inputs exactly as the teacher does (the teacher's scaler, window lengths and
//! condition inputs), so one batch serves both and the teacher's outputs are the targets.

use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use swarmcast_lstm::ModelConfig;

use crate::model::{Batch, PredictorNet};
use crate::LearnError;

/// A trained model whose predictions are the training targets.
pub struct Teacher {
    net: PredictorNet,
    /// The teacher's weights, which its network's layers share (read once; a pruned start
    /// copies from them).
    weights: VarMap,
    /// Its weights file, for messages.
    pub weights_file: PathBuf,
    /// The teacher's config (scaler, conditioning, window lengths).
    pub config: ModelConfig,
}

impl Teacher {
    /// Loads the model folder `dir` (`config.json` + `model.safetensors`); the error names the
    /// folder's file and says that `distill_from` named it.
    pub fn load(dir: &Path) -> Result<Self, LearnError> {
        let config =
            ModelConfig::read(&dir.join("config.json")).map_err(|source| LearnError::Model {
                context: "distill_from: ".into(),
                source,
            })?;
        let weights = VarMap::new();
        let vb = VarBuilder::from_varmap(&weights, DType::F32, &Device::Cpu);
        let net = PredictorNet::new(&config, vb)?;
        let weights_file = dir.join("model.safetensors");
        crate::query_start::load_widening(&weights, &weights_file)?;
        Ok(Self {
            net,
            weights,
            weights_file,
            config,
        })
    }

    /// The teacher's tensor `name` (as its weights file names it), if it has one.
    pub fn tensor(&self, name: &str) -> Option<Tensor> {
        let vars = self.weights.data().lock().expect("teacher weights lock");
        vars.get(name).map(|v| v.as_tensor().clone())
    }

    /// Makes `student` read its inputs as the teacher does: with the teacher's scaler. The
    /// student keeps its own layer sizes and output gate. Refuses a student of another kind,
    /// window lengths, time step or condition inputs, naming the teacher's `config.json`.
    pub fn adopt_inputs(&self, student: &mut ModelConfig, dir: &Path) -> Result<(), LearnError> {
        let t = &self.config;
        if let Some(field) = t.differing_windows(student) {
            return Err(LearnError::Data(format!(
                "{}: `{field}` differs from the model being trained (distill_from needs a \
                 teacher of the same kind, windows and time step)",
                dir.join("config.json").display()
            )));
        }
        if t.conditioning != student.conditioning {
            return Err(LearnError::Data(format!(
                "{}: `conditioning` {:?} differs from the model being trained ({:?}): give \
                 `conditioned` and `exact_below_m` as the teacher has them",
                dir.join("config.json").display(),
                t.conditioning,
                student.conditioning
            )));
        }
        student.scaler = t.scaler.clone();
        Ok(())
    }

    /// The teacher's predictions for `batch`, in the targets' scale (B, T_H, 3), outside the
    /// gradient graph.
    pub fn targets(&self, batch: &Batch) -> Result<Tensor, LearnError> {
        Ok(self.net.forward(batch)?.detach())
    }
}

/// `batch` with its targets replaced by `teacher`'s predictions, or as it is without a teacher.
pub fn with_teacher_targets(
    mut batch: Batch,
    teacher: Option<&Teacher>,
) -> Result<Batch, LearnError> {
    if let Some(teacher) = teacher {
        batch.target = teacher.targets(&batch)?;
    }
    Ok(batch)
}
