//! The training loop: min-max scaling fitted on the training set, MSE on scaled velocities (or
//! their running sums, `position_loss`; optionally each world balanced, `balance_worlds`; + optional
//! L2 on the weight matrices), Adam, early stopping on the validation loss, a checkpoint every
//! epoch and `resume`, the best model written as safetensors + JSON config.

use std::path::{Path, PathBuf};
use std::time::Instant;

use candle_core::{DType, Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW, VarBuilder, VarMap};
use indicatif::{ProgressBar, ProgressStyle};
use rand::seq::SliceRandom;
use rand::Rng;
use serde::{Deserialize, Serialize};
use swarmcast_core::{rng, OptionError};
use swarmcast_data::dataset::DemoLog;
use swarmcast_lstm::{Architecture, ConditionScale, ModelConfig, ModelKind, Scaler};

use crate::balance::{weighted_mse, WindowSource, WorldWeights};
pub use crate::batch::{make_batch, window_condition};
use crate::distill::{with_teacher_targets, Teacher};
use crate::model::{compared, l2_weights, mse, PredictorNet};
use crate::weights::{check_finite_vars, sorted_vars};
use crate::LearnError;
use swarmcast_data::windows::{fit_scaler, windows, Window};

use swarmcast_data::sensed::{sensed_copy, InputNoise, SensedLog};

/// How much faster than the other weights the constant-velocity gate learns
/// (`TrainOptions::cvm_blend`).
pub const GATE_LEARNING_RATE_FACTOR: f64 = 30.0;

/// Training settings.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainOptions {
    /// Training logs.
    pub data: Vec<PathBuf>,
    /// Validation logs.
    pub valid: Vec<PathBuf>,
    /// Network kind.
    pub kind: ModelKind,
    /// Output folder (model.safetensors, config.json, checkpoint.*).
    pub out: PathBuf,
    /// Epoch cap.
    pub max_epochs: usize,
    /// Early-stopping patience (epochs without a better validation loss).
    pub patience: usize,
    /// Batch size.
    pub batch: usize,
    /// Adam learning rate.
    pub learning_rate: f64,
    /// L2 factor λ on the weight matrices (0 = none, as the original code in effect).
    pub l2: f64,
    /// Windows drawn at random per epoch (consecutive windows are nearly identical).
    pub windows_per_epoch: usize,
    /// Validation windows (a fixed random subset).
    pub valid_windows: usize,
    /// Seed of initialisation, sampling and shuffling.
    pub seed: u64,
    /// Continue from `out/checkpoint.*` if present.
    pub resume: bool,
    /// Start from these weights (a `model.safetensors` or `checkpoint.safetensors` of the same
    /// architecture) instead of a random initialisation: fine-tuning on other data.
    pub init_from: Option<PathBuf>,
    /// Start an interaction model from this query-only model folder (`model.safetensors` +
    /// `config.json`): its layers copied, the decoder's weights from the environment code zero,
    /// its query and target scalers kept (`crate::query_start`). Excludes `init_from`.
    pub init_query_from: Option<PathBuf>,
    /// With `init_from`: keep the starting model's input and target scalers (read from the
    /// `config.json` beside its weights) instead of refitting them on `data`. The weights then
    /// mean on the new data what they meant before, and the result can be averaged with its
    /// parent (`crate::average` needs one scaler).
    pub keep_scaler: bool,
    /// Train (and select) on sensed inputs: Kalman estimates of noisy positions in a fraction
    /// of the segments, the true future velocities as targets (`swarmcast_data::sensed`).
    pub input_noise: Option<InputNoise>,
    /// Train a conditioned model: the decoder also reads the world of each window (whether its
    /// inputs are estimates, their noise level, the plant's command latency recorded in its
    /// data set; `swarmcast_lstm::condition`). With `init_from` or `init_query_from`, an
    /// unconditioned parent starts with zero weights from the condition inputs, so the start
    /// predicts exactly as the parent.
    pub conditioned: bool,
    /// Weigh each window's error by the inverse of the starting model's mean error in its world
    /// (noise level and latency; `crate::balance`), so that true-state windows are not outweighed
    /// by sensed ones. Needs trained starting weights (`init_from` or `init_query_from`).
    #[serde(default)]
    pub balance_worlds: bool,
    /// Blend each predicted velocity with constant velocity through a learned gate
    /// (`swarmcast_lstm::ModelConfig::cvm_blend`). The gate starts at zero weights, so that
    /// a start from a model without it (`init_from`) predicts exactly as that model, and learns
    /// at [`GATE_LEARNING_RATE_FACTOR`] × `learning_rate`.
    #[serde(default)]
    pub cvm_blend: bool,
    /// Compare predicted and true positions instead of velocities (`crate::model::compared`):
    /// an error at an early step then counts at every later one.
    #[serde(default)]
    pub position_loss: bool,
    /// A conditioned model reads filter estimates of positions sampled with at most this noise
    /// (m) as the true states, in training and in prediction
    /// (`swarmcast_lstm::ConditionScale::exact_below_m`; 0: never).
    #[serde(default)]
    pub exact_below_m: f64,
    /// After training, fit the per-step blend with constant velocity on training windows
    /// (`crate::calibrate`) and write it into the model's `config.json`
    /// (`swarmcast_lstm::ModelConfig::step_calibration`). The validation loss that chooses the
    /// epoch is the network's own.
    #[serde(default)]
    pub calibrate_steps: bool,
    /// Layer sizes of the network trained (default: the paper's; each a multiple of 8).
    #[serde(default)]
    pub architecture: Architecture,
    /// Distil this trained model folder: the network learns to predict what it predicts,
    /// reading its inputs as it does (with its scaler; `conditioned` and `exact_below_m` must
    /// match its condition inputs; `crate::distill`), usually
    /// with smaller `architecture` sizes. The validation loss that chooses the epoch stays
    /// against the recorded futures.
    #[serde(default)]
    pub distill_from: Option<PathBuf>,
    /// With `distill_from`: start from the teacher's weights cut to `architecture`'s sizes,
    /// each layer keeping the teacher's units whose outgoing weights are largest
    /// (`crate::prune`), instead of a random start.
    #[serde(default)]
    pub prune_init: bool,
    /// Show a progress bar.
    pub progress: bool,
    /// Threads of the rayon pool that training runs in (default 1: this network's matrix
    /// products are too small to gain from more). candle also splits each product into
    /// `RAYON_NUM_THREADS` parts (default: one per core), which `swarmcast train` sets to 1; on
    /// a 2-core machine the two together train about 3× faster than two threads
    /// (`docs/notes/build-and-ci.md`).
    pub threads: usize,
}

impl TrainOptions {
    /// Checks the settings' ranges; the error names the field.
    pub fn check(&self) -> Result<(), LearnError> {
        let bad = |field: &str, reason: String| Err(OptionError::new(field, reason).into());
        let in_range = |v: usize, lo: usize, hi: usize| (lo..=hi).contains(&v);
        if !in_range(self.max_epochs, 1, 10_000) {
            return bad(
                "max_epochs",
                format!("must be in 1..=10000, got {}", self.max_epochs),
            );
        }
        if !in_range(self.patience, 1, 10_000) {
            return bad(
                "patience",
                format!("must be in 1..=10000, got {}", self.patience),
            );
        }
        if !in_range(self.batch, 1, 65_536) {
            return bad("batch", format!("must be in 1..=65536, got {}", self.batch));
        }
        if !in_range(self.windows_per_epoch, 1, 100_000_000) {
            return bad(
                "windows_per_epoch",
                format!("must be in 1..=100000000, got {}", self.windows_per_epoch),
            );
        }
        if !in_range(self.valid_windows, 1, 100_000_000) {
            return bad(
                "valid_windows",
                format!("must be in 1..=100000000, got {}", self.valid_windows),
            );
        }
        if !(self.learning_rate.is_finite()
            && self.learning_rate > 0.0
            && self.learning_rate <= 1.0)
        {
            return bad(
                "learning_rate",
                format!("must be in (0, 1], got {}", self.learning_rate),
            );
        }
        if !in_range(self.threads, 1, 1024) {
            return bad(
                "threads",
                format!("must be in 1..=1024, got {}", self.threads),
            );
        }
        if !(self.l2.is_finite() && (0.0..=1e3).contains(&self.l2)) {
            return bad("l2", format!("must be in [0, 1000], got {}", self.l2));
        }
        if self.init_from.is_some() && self.init_query_from.is_some() {
            return bad(
                "init_query_from",
                "give either `init_from` or `init_query_from`, not both".into(),
            );
        }
        if self.keep_scaler && self.init_from.is_none() {
            return bad(
                "keep_scaler",
                "keeps the scaler of the `init_from` model; give `init_from`".into(),
            );
        }
        if self.init_query_from.is_some() && self.kind != ModelKind::Interaction {
            return bad(
                "init_query_from",
                "only an interaction model starts from a query-only model".into(),
            );
        }
        if self.balance_worlds && self.init_from.is_none() && self.init_query_from.is_none() {
            return bad(
                "balance_worlds",
                "weighs the worlds by the starting model's error; give `init_from` or \
                 `init_query_from`"
                    .into(),
            );
        }
        if !(self.exact_below_m.is_finite() && (0.0..=0.01).contains(&self.exact_below_m)) {
            return bad(
                "exact_below_m",
                format!("must be in [0, 0.01] m, got {}", self.exact_below_m),
            );
        }
        if self.exact_below_m > 0.0 && !self.conditioned {
            return bad(
                "exact_below_m",
                "applies to a conditioned model's inputs; set `conditioned`".into(),
            );
        }
        for (field, size) in self.architecture.named_sizes() {
            if size == 0 || size > 1024 || !size.is_multiple_of(8) {
                return bad(
                    field,
                    format!("must be a multiple of 8 in 8..=1024, got {size}"),
                );
            }
        }
        if self.distill_from.is_some() && self.keep_scaler {
            return bad(
                "keep_scaler",
                "a distilled network reads its inputs with the `distill_from` model's scaler; \
                 leave `keep_scaler` out"
                    .into(),
            );
        }
        if self.prune_init && self.distill_from.is_none() {
            return bad(
                "prune_init",
                "starts from the `distill_from` model's weights; give `distill_from`".into(),
            );
        }
        if self.prune_init && (self.init_from.is_some() || self.init_query_from.is_some()) {
            return bad(
                "prune_init",
                "a pruned start replaces `init_from` and `init_query_from`; give only one".into(),
            );
        }
        if let Some(noise) = &self.input_noise {
            noise
                .check()
                .map_err(|(field, reason)| OptionError::new(field, reason))?;
        }
        if self.data.is_empty() || self.valid.is_empty() {
            return bad(
                "data",
                "give at least one training and one validation data set (valid)".into(),
            );
        }
        Ok(())
    }

    /// The paper's settings for `kind` (Adam 1e-3, batch 512, ≤ 50 epochs, patience 4).
    pub fn paper(data: Vec<PathBuf>, valid: Vec<PathBuf>, kind: ModelKind, out: PathBuf) -> Self {
        Self {
            data,
            valid,
            kind,
            out,
            max_epochs: 50,
            patience: 4,
            batch: 512,
            learning_rate: 1e-3,
            l2: 0.0,
            windows_per_epoch: 20_480,
            valid_windows: 4_096,
            seed: 0,
            resume: false,
            init_from: None,
            init_query_from: None,
            keep_scaler: false,
            input_noise: None,
            conditioned: false,
            balance_worlds: false,
            cvm_blend: false,
            position_loss: false,
            exact_below_m: 0.0,
            calibrate_steps: false,
            architecture: Architecture::default(),
            distill_from: None,
            prune_init: false,
            progress: true,
            threads: 1,
        }
    }
}

/// The scaler of the model whose weights are `weights` (a `model.safetensors` or
/// `checkpoint.safetensors`), from the `config.json` beside it; that model must be of the kind,
/// architecture and window lengths of `cfg`. Errors name the file and the field.
fn parent_scaler(weights: &Path, cfg: &ModelConfig) -> Result<Scaler, LearnError> {
    let path = weights.with_file_name("config.json");
    let parent = ModelConfig::read(&path).map_err(|source| LearnError::Model {
        context: "keep_scaler: ".into(),
        source,
    })?;
    let differs = |field: &str| {
        Err(LearnError::Data(format!(
            "{}: `{field}` differs from the model being trained (keep_scaler needs the same network)",
            path.display()
        )))
    };
    if parent.architecture != cfg.architecture {
        return differs("architecture");
    }
    if let Some(field) = parent.differing_windows(cfg) {
        return differs(field);
    }
    Ok(parent.scaler)
}

/// Progress saved after every epoch.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct TrainState {
    /// Epochs done.
    pub epoch: usize,
    /// Best validation loss so far.
    pub best_valid: f64,
    /// Epoch of the best validation loss.
    pub best_epoch: usize,
    /// Epochs since the best.
    pub bad_epochs: usize,
    /// (train loss, validation loss) per epoch.
    pub history: Vec<(f64, f64)>,
    /// Wall time so far (s).
    pub wall_s: f64,
    /// Validation loss of the starting weights when they came from a trained model
    /// (`init_from`, `init_query_from`); none for a random start.
    #[serde(default)]
    pub initial_valid: Option<f64>,
    /// The loss weights of `balance_worlds`, measured once on the starting weights.
    #[serde(default)]
    pub world_weights: Option<WorldWeights>,
}

fn load_logs(paths: &[PathBuf]) -> Result<Vec<DemoLog>, LearnError> {
    paths
        .iter()
        .map(|p| DemoLog::read(p).map_err(LearnError::from))
        .collect()
}

/// FNV-1a hash of the files' bytes, as hex: ties a model to the exact data it was trained on.
pub fn data_hash(paths: &[PathBuf]) -> Result<String, LearnError> {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in paths {
        let bytes = std::fs::read(p).map_err(|source| LearnError::Io {
            path: p.clone(),
            source,
        })?;
        for b in bytes {
            h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01B3);
        }
    }
    Ok(format!("{h:016x}"))
}

/// Re-initialises every variable from the seeded stream: U(−1/√fan, 1/√fan) for weights
/// (fan = the layer's hidden size for LSTMs, its input size for Dense layers, as PyTorch), zero
/// biases. candle's own initialiser draws from an unseeded generator.
pub fn seeded_init(varmap: &VarMap, seed: u64) -> candle_core::Result<()> {
    let data = varmap.data().lock().expect("var map lock");
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    for (i, name) in names.iter().enumerate() {
        let var = &data[*name];
        let shape = var.as_tensor().dims().to_vec();
        let count: usize = shape.iter().product();
        // The constant-velocity gate starts closed on the network's own output (gate 1).
        let values: Vec<f32> = if name.contains("bias") || name.starts_with("blend.") {
            vec![0.0; count]
        } else {
            let fan = if name.contains("weight_hh") || name.contains("weight_ih") {
                shape[0] / 4
            } else {
                shape[1]
            };
            let bound = 1.0 / (fan as f32).sqrt();
            let mut r = rng::stream(seed, name, i as u64);
            (0..count).map(|_| r.gen_range(-bound..bound)).collect()
        };
        var.set(&Tensor::from_vec(values, shape, var.as_tensor().device())?)?;
    }
    Ok(())
}

/// A fresh model config of `kind` with the paper's sizes.
pub fn paper_config(kind: ModelKind, scaler: Scaler, dt_s: f64) -> ModelConfig {
    ModelConfig {
        kind,
        architecture: Architecture::default(),
        history: 20,
        horizon: 20,
        dt_s,
        scaler,
        conditioning: None,
        cvm_blend: false,
        step_calibration: None,
        products: swarmcast_lstm::Products::F32,
        training: serde_json::Value::Null,
    }
}

/// Mean validation MSE (scaled units) over `items`, in batches; with `weights`, each window's
/// error weighed by its world's weight (`crate::balance`).
pub fn validation_loss(
    net: &PredictorNet,
    source: WindowSource<'_>,
    items: &[(usize, Window)],
    cfg: &ModelConfig,
    batch: usize,
    weights: Option<&WorldWeights>,
    position_loss: bool,
) -> Result<f64, LearnError> {
    let mut total = 0.0;
    let mut count = 0usize;
    for chunk in items.chunks(batch.max(1)) {
        let b = source.batch(chunk, cfg)?;
        let prediction = compared(&net.forward(&b)?, position_loss)?;
        let target = compared(&b.target, position_loss)?;
        let loss = match weights {
            Some(w) => weighted_mse(&prediction, &target, &w.tensor(source, chunk)?)?,
            None => mse(&prediction, &target)?,
        };
        let loss = loss.to_scalar::<f32>()? as f64;
        total += loss * chunk.len() as f64;
        count += chunk.len();
    }
    Ok(total / count.max(1) as f64)
}

fn save_atomic(varmap: &VarMap, path: &Path) -> Result<(), LearnError> {
    write_via_temp(path, |temp| varmap.save(temp).map_err(LearnError::from))
}

/// Writes `path` through `write`, which fills a temporary file beside it; the temporary file is
/// renamed over `path` only when `write` succeeded (never a half-written model file).
pub(crate) fn write_via_temp(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), LearnError>,
) -> Result<(), LearnError> {
    let temp = swarmcast_io::atomic::temp_path_for(path)?;
    write(&temp)?;
    // Renamed with the usual permissions (temporary files are created owner-only).
    Ok(swarmcast_io::atomic::persist_temp_path(temp, path)?)
}

pub(crate) fn write_json_atomic<T: Serialize>(value: &T, path: &Path) -> Result<(), LearnError> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| LearnError::Data(format!("{}: {e}", path.display())))?;
    Ok(swarmcast_io::atomic::write_bytes_atomic(
        path,
        text.as_bytes(),
    )?)
}

/// Result of a training run.
#[derive(Clone, Debug, Serialize)]
pub struct TrainReport {
    /// Final state (epochs, losses).
    pub state: TrainState,
    /// Training windows available.
    pub train_windows: usize,
    /// Validation windows available.
    pub valid_windows: usize,
}

/// Trains and writes `out/model.safetensors` + `out/config.json` (the best epoch).
pub fn train(opts: &TrainOptions) -> Result<TrainReport, LearnError> {
    opts.check()?;
    // candle splits each matrix product over the threads of the rayon pool it runs in; this
    // network's products are small enough that one thread is fastest.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .map_err(|e| LearnError::Option(OptionError::new("threads", e.to_string())))?;
    pool.install(|| train_in_this_pool(opts))
}

/// [`train`] on the current rayon pool.
fn train_in_this_pool(opts: &TrainOptions) -> Result<TrainReport, LearnError> {
    let start = Instant::now();
    let train_logs = load_logs(&opts.data)?;
    let valid_logs = load_logs(&opts.valid)?;
    // What the network sees: the logs themselves, or their sensed copies (the scaler stays
    // fitted on the true states, so that clean and sensed models share their input ranges).
    // Without input noise the logs are their own inputs (no copy of the data).
    let sensed = |logs: &[DemoLog], first_stream: u64| -> Option<Vec<SensedLog>> {
        opts.input_noise.as_ref().map(|noise| {
            logs.iter()
                .enumerate()
                .map(|(i, log)| sensed_copy(log, noise, opts.seed, first_stream + i as u64))
                .collect()
        })
    };
    let split = |sensed: Option<Vec<SensedLog>>| match sensed {
        None => (None, None),
        Some(v) => {
            let (logs, std): (Vec<DemoLog>, Vec<Vec<Option<f32>>>) =
                v.into_iter().map(|s| (s.log, s.frame_std_m)).unzip();
            (Some(logs), Some(std))
        }
    };
    let (sensed_train, train_std) = split(sensed(&train_logs, 0));
    let (sensed_valid, valid_std) = split(sensed(&valid_logs, 1 << 32));
    let train_inputs = sensed_train.as_deref().unwrap_or(&train_logs);
    let valid_inputs = sensed_valid.as_deref().unwrap_or(&valid_logs);
    let dt_s = train_logs[0].dt_s;
    let scaler = {
        let mut s = fit_scaler(&train_logs[0]);
        for log in &train_logs[1..] {
            let other = fit_scaler(log);
            for (a, b) in [
                (&mut s.query, &other.query),
                (&mut s.others, &other.others),
                (&mut s.obstacles, &other.obstacles),
                (&mut s.target, &other.target),
            ] {
                for i in 0..a.min.len() {
                    a.min[i] = a.min[i].min(b.min[i]);
                    a.max[i] = a.max[i].max(b.max[i]);
                }
            }
        }
        s
    };
    let mut cfg = paper_config(opts.kind, scaler, dt_s);
    if opts.conditioned {
        cfg.conditioning = Some(ConditionScale {
            exact_below_m: opts.exact_below_m,
            ..ConditionScale::default()
        });
    }
    cfg.cvm_blend = opts.cvm_blend;
    cfg.architecture = opts.architecture;
    let teacher = match &opts.distill_from {
        Some(dir) => {
            let teacher = Teacher::load(dir)?;
            teacher.adopt_inputs(&mut cfg, dir)?;
            Some(teacher)
        }
        None => None,
    };
    if opts.keep_scaler {
        if let Some(init) = &opts.init_from {
            cfg.scaler = parent_scaler(init, &cfg)?;
        }
    }
    let collect = |logs: &[DemoLog]| -> Vec<(usize, Window)> {
        logs.iter()
            .enumerate()
            .flat_map(|(l, log)| {
                windows(log, cfg.history, cfg.horizon)
                    .into_iter()
                    .map(move |w| (l, w))
            })
            .collect()
    };
    // Every data set must hold at least one window: a file whose segments are all shorter than a
    // window (or whose goals change too often) adds nothing and is named.
    for (logs, paths) in [(&train_logs, &opts.data), (&valid_logs, &opts.valid)] {
        for (log, path) in logs.iter().zip(paths) {
            if windows(log, cfg.history, cfg.horizon).is_empty() {
                return Err(LearnError::Data(format!(
                    "{}: `segment`: no segment holds {} consecutive frames with one goal per robot \
                     (a window: {} of history and {} of horizon)",
                    path.display(),
                    cfg.history + cfg.horizon,
                    cfg.history,
                    cfg.horizon
                )));
            }
        }
    }
    let train_windows = collect(&train_logs);
    let mut valid_all = collect(&valid_logs);
    valid_all.shuffle(&mut rng::stream(opts.seed, "valid-subset", 0));
    let valid_items: Vec<(usize, Window)> =
        valid_all.iter().take(opts.valid_windows).copied().collect();

    let device = Device::Cpu;
    let varmap = VarMap::new();
    let vb = VarBuilder::from_varmap(&varmap, DType::F32, &device);
    let net = PredictorNet::new(&cfg, vb)?;
    seeded_init(&varmap, opts.seed)?;
    if let (true, Some(teacher)) = (opts.prune_init, &teacher) {
        let kept = crate::prune::start_pruned(&varmap, &cfg, teacher)?;
        eprintln!(
            "pruned start: kept {} / {} / {} / {} units of the teacher's layers",
            kept.query.len(),
            kept.others.len(),
            kept.decoder.len(),
            kept.dense.len()
        );
    }
    if let Some(init) = &opts.init_from {
        crate::query_start::load_widening(&varmap, init)?;
    }
    if let Some(dir) = &opts.init_query_from {
        crate::query_start::load_query_only(&varmap, &mut cfg, dir)?;
    }
    let starts_trained =
        opts.init_from.is_some() || opts.init_query_from.is_some() || opts.prune_init;
    // Created only once every input has been read and checked: a refused run leaves no folder.
    std::fs::create_dir_all(&opts.out).map_err(|source| LearnError::Io {
        path: opts.out.clone(),
        source,
    })?;
    let checkpoint = opts.out.join("checkpoint.safetensors");
    let state_path = opts.out.join("checkpoint.json");
    let mut state = TrainState {
        best_valid: f64::INFINITY,
        ..Default::default()
    };
    if opts.resume && checkpoint.exists() && state_path.exists() {
        let mut vm = varmap.clone();
        vm.load(&checkpoint)?;
        check_finite_vars(&varmap, &checkpoint)?;
        let text = std::fs::read_to_string(&state_path).map_err(|source| LearnError::Io {
            path: state_path.clone(),
            source,
        })?;
        state = serde_json::from_str(&text)
            .map_err(|e| LearnError::Data(format!("{}: {e}", state_path.display())))?;
        eprintln!(
            "resuming after epoch {} (best validation loss {:.5} at epoch {})",
            state.epoch, state.best_valid, state.best_epoch
        );
    }
    let train_source = WindowSource {
        inputs: train_inputs,
        truths: &train_logs,
        frame_std_m: train_std.as_deref(),
    };
    let valid_source = WindowSource {
        inputs: valid_inputs,
        truths: &valid_logs,
        frame_std_m: valid_std.as_deref(),
    };
    if opts.balance_worlds && state.world_weights.is_none() {
        // Measured on the starting weights (a resumed run keeps those of its first epoch).
        let weights = WorldWeights::measure(
            &net,
            train_source,
            &train_windows,
            &cfg,
            opts.batch,
            opts.seed,
            opts.position_loss,
        )?;
        for w in &weights.worlds {
            eprintln!(
                "world: noise {:>7} m, latency {} steps: {:>5} windows, reference MSE {:.5}, weight {:.3}",
                w.position_std_m.map_or("none".into(), |s| format!("{s}")),
                w.command_delay_steps,
                w.windows,
                w.reference_mse,
                w.weight
            );
        }
        state.world_weights = Some(weights);
    }
    let named = sorted_vars(&varmap);
    // The constant-velocity gate starts at zero and has to travel several units, a fine-tuning
    // rate would take it thousands of steps: it learns at its own, faster rate.
    let is_gate = |name: &str| name.starts_with("blend.");
    let adam = |lr: f64, gate: bool| {
        AdamW::new(
            named
                .iter()
                .filter(|(n, _)| is_gate(n) == gate)
                .map(|(_, v)| v.clone())
                .collect(),
            ParamsAdamW {
                lr,
                weight_decay: 0.0,
                ..Default::default()
            },
        )
    };
    let mut optimizer = adam(opts.learning_rate, false)?;
    let mut gate_optimizer = adam(opts.learning_rate * GATE_LEARNING_RATE_FACTOR, true)?;
    let batches = opts.windows_per_epoch.div_ceil(opts.batch).max(1);
    let hash = data_hash(&opts.data)?;
    // The best model so far and its config (which travels with every best model, so an
    // interrupted run still leaves a usable model behind).
    let write_best =
        |cfg: &mut swarmcast_lstm::ModelConfig, state: &TrainState| -> Result<(), LearnError> {
            save_atomic(&varmap, &opts.out.join("model.safetensors"))?;
            cfg.training = training_record(
                opts,
                state,
                &named,
                valid_items.len(),
                train_windows.len(),
                &hash,
            )?;
            write_json_atomic(cfg, &opts.out.join("config.json"))
        };
    let world_weights = state.world_weights.clone();
    let validate = |cfg: &swarmcast_lstm::ModelConfig| {
        validation_loss(
            &net,
            valid_source,
            &valid_items,
            cfg,
            opts.batch,
            world_weights.as_ref(),
            opts.position_loss,
        )
    };
    if starts_trained && state.epoch == 0 {
        // Fine-tuning starts from the initial weights' own validation loss (epoch 0), so that
        // the written model is never worse than the one it started from.
        state.best_valid = validate(&cfg)?;
        state.initial_valid = Some(state.best_valid);
        eprintln!("initial weights: validation loss {:.5}", state.best_valid);
        write_best(&mut cfg, &state)?;
    }
    while state.epoch < opts.max_epochs && state.bad_epochs < opts.patience {
        let epoch = state.epoch;
        let mut r = rng::stream(opts.seed, "epoch", epoch as u64);
        let bar = if opts.progress {
            ProgressBar::new(batches as u64).with_style(
                ProgressStyle::with_template("epoch {prefix} [{bar:30}] {pos}/{len} batches  loss {msg}  {elapsed}, ETA {eta}")
                    .expect("valid template")
                    .progress_chars("=> "),
            )
        } else {
            ProgressBar::hidden()
        };
        bar.set_prefix(format!("{}", epoch + 1));
        let mut running = 0.0;
        for i in 0..batches {
            let items: Vec<(usize, Window)> = (0..opts.batch)
                .map(|_| train_windows[r.gen_range(0..train_windows.len())])
                .collect();
            let b = with_teacher_targets(train_source.batch(&items, &cfg)?, teacher.as_ref())?;
            let prediction = compared(&net.forward(&b)?, opts.position_loss)?;
            let target = compared(&b.target, opts.position_loss)?;
            let data_loss = match &world_weights {
                Some(w) => weighted_mse(&prediction, &target, &w.tensor(train_source, &items)?)?,
                None => mse(&prediction, &target)?,
            };
            let loss = if opts.l2 > 0.0 {
                (&data_loss + (l2_weights(&named)? * opts.l2)?)?
            } else {
                data_loss.clone()
            };
            let grads = loss.backward()?;
            optimizer.step(&grads)?;
            gate_optimizer.step(&grads)?;
            let value = data_loss.to_scalar::<f32>()? as f64;
            running += value;
            bar.set_message(format!("{:.5}", running / (i + 1) as f64));
            bar.inc(1);
        }
        bar.finish_and_clear();
        let train_loss = running / batches as f64;
        let valid_loss = validate(&cfg)?;
        state.epoch += 1;
        state.history.push((train_loss, valid_loss));
        let improved = valid_loss < state.best_valid;
        if improved {
            state.best_valid = valid_loss;
            state.best_epoch = state.epoch;
            state.bad_epochs = 0;
        } else {
            state.bad_epochs += 1;
        }
        // The state as of now, wall time of earlier runs included.
        let mut snapshot = state.clone();
        snapshot.wall_s += start.elapsed().as_secs_f64();
        if improved {
            write_best(&mut cfg, &snapshot)?;
        }
        save_atomic(&varmap, &checkpoint)?;
        write_json_atomic(&snapshot, &state_path)?;
        eprintln!(
            "epoch {:>2}: train {:.5}  valid {:.5}{}",
            state.epoch,
            train_loss,
            valid_loss,
            if state.bad_epochs == 0 {
                "  (best)"
            } else {
                ""
            }
        );
    }
    if !state.best_valid.is_finite() {
        return Err(LearnError::Diverged(format!(
            "no epoch of {} gave a finite validation loss; nothing written to {}",
            state.epoch,
            opts.out.join("model.safetensors").display()
        )));
    }
    state.wall_s += start.elapsed().as_secs_f64();
    cfg.training = training_record(
        opts,
        &state,
        &named,
        valid_items.len(),
        train_windows.len(),
        &hash,
    )?;
    write_json_atomic(&cfg, &opts.out.join("config.json"))?;
    if opts.calibrate_steps {
        calibrate_written(&mut cfg, opts, train_source, &train_windows)?;
    }
    Ok(TrainReport {
        state,
        train_windows: train_windows.len(),
        valid_windows: valid_items.len(),
    })
}

/// Fits the step calibration of the model just written to `opts.out` on
/// [`crate::calibrate::CALIBRATION_WINDOWS`] training windows (seeded) and writes it into its
/// `config.json`.
fn calibrate_written(
    cfg: &mut ModelConfig,
    opts: &TrainOptions,
    source: WindowSource,
    train_windows: &[(usize, Window)],
) -> Result<(), LearnError> {
    let network =
        swarmcast_lstm::Network::load_dir(&opts.out).map_err(|source| LearnError::Model {
            context: String::new(),
            source,
        })?;
    let mut r = rng::stream(opts.seed, "step-calibration", 0);
    let items: Vec<(usize, Window)> = (0..crate::calibrate::CALIBRATION_WINDOWS)
        .map(|_| train_windows[r.gen_range(0..train_windows.len())])
        .collect();
    let fit = crate::calibrate::fit(swarmcast_lstm::LstmPredictor::new(network), source, &items);
    let first = |v: &[f64]| {
        v.iter()
            .take(3)
            .map(|e| format!("{e:.4}"))
            .collect::<Vec<_>>()
    };
    eprintln!(
        "step calibration on {} windows: RMS velocity error of the first steps {:?} → {:?} m/s \
         (constant velocity {:?}); at the last step {:.4} → {:.4} m/s",
        items.len(),
        first(&fit.rms_before_mps),
        first(&fit.rms_after_mps),
        first(&fit.rms_cvm_mps),
        fit.rms_before_mps.last().copied().unwrap_or(0.0),
        fit.rms_after_mps.last().copied().unwrap_or(0.0),
    );
    cfg.step_calibration = Some(fit.calibration);
    cfg.training["step_calibration_rms_mps"] = serde_json::json!({
        "network": fit.rms_before_mps,
        "calibrated": fit.rms_after_mps,
        "cvm": fit.rms_cvm_mps,
    });
    write_json_atomic(&*cfg, &opts.out.join("config.json"))
}

/// The `training` record of the config: data, settings, losses, wall time.
fn training_record(
    opts: &TrainOptions,
    state: &TrainState,
    named: &[(String, candle_core::Var)],
    valid_windows: usize,
    train_windows: usize,
    hash: &str,
) -> Result<serde_json::Value, LearnError> {
    Ok(serde_json::json!({
        "data": opts.data.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        "valid": opts.valid.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        "data_hash_fnv1a": hash,
        "seed": opts.seed,
        "init_from": opts.init_from.as_ref().map(|p| p.display().to_string()),
        "init_query_from": opts.init_query_from.as_ref().map(|p| p.display().to_string()),
        "keep_scaler": opts.keep_scaler,
        "input_noise": opts.input_noise,
        "conditioned": opts.conditioned,
        "balance_worlds": state.world_weights,
        "cvm_blend": opts.cvm_blend,
        "position_loss": opts.position_loss,
        "exact_below_m": opts.exact_below_m,
        "calibrate_steps": opts.calibrate_steps,
        "distill_from": opts.distill_from.as_ref().map(|p| p.display().to_string()),
        "prune_init": opts.prune_init,
        "optimizer": "Adam",
        "learning_rate": opts.learning_rate,
        "batch": opts.batch,
        "l2": opts.l2,
        "windows_per_epoch": opts.windows_per_epoch,
        "valid_windows": valid_windows,
        "train_windows_available": train_windows,
        "epochs": state.epoch,
        "best_epoch": state.best_epoch,
        "best_valid_mse_scaled": state.best_valid,
        "initial_valid_mse_scaled": state.initial_valid,
        "history": state.history,
        "wall_s": state.wall_s,
        "parameters": named.iter().map(|(_, v)| v.as_tensor().elem_count()).sum::<usize>(),
    }))
}
