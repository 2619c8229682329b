//! The network: weights loaded from safetensors and packed once for the products of
//! [`crate::kernel`] (in f32, and in bf16 for the products [`Products::Bf16`] takes there), and
//! a batched forward pass that fuses each LSTM cell update into its matrix product. Buffers live in a [`Workspace`] that only grows, so repeated calls of one size
//! allocate nothing.
//!
//! Parameter names and layouts are those of candle-nn (PyTorch's): an LSTM `P` has
//! `P.weight_ih_l0` (4H × in), `P.weight_hh_l0` (4H × H), `P.bias_ih_l0`, `P.bias_hh_l0` (4H), gates
//! in the order input, forget, cell, output; a Dense `P` has `P.weight` (out × in) and `P.bias`.

use std::path::Path;

use safetensors::{Dtype, SafeTensors};

use crate::activation::{bound, exp_in_range, exp_in_range_coarse, tanh, Arith};
use crate::config::{ModelConfig, ModelKind, Products};
use crate::kernel::{Epilogue, Init, PackedAffine, StoreTiles, TILE};
use crate::ModelError;

/// Hidden units per packed panel: a panel holds the four gates of [`UNITS`] units, so that the
/// cell update of those units runs on one finished tile.
const UNITS: usize = TILE / 4;

/// An LSTM's weights in PyTorch's layout, as read from the file.
struct LstmTensors {
    input: usize,
    hidden: usize,
    /// (4H × in)
    w_ih: Vec<f32>,
    /// (4H × H)
    w_hh: Vec<f32>,
    /// b_ih + b_hh (4H)
    bias: Vec<f32>,
}

impl LstmTensors {
    /// The original gate row of packed column `j`: panel p = j / TILE holds units
    /// p·UNITS .. (p+1)·UNITS of the input, forget, cell and output gates, in that order.
    fn gate_row(&self, j: usize) -> usize {
        let (panel, within) = (j / TILE, j % TILE);
        (within / UNITS) * self.hidden + panel * UNITS + within % UNITS
    }
}

/// An encoder LSTM (query or other robots): input and recurrent weights stacked into one packed
/// matrix, so that one product per step takes the row [x_t | h_{t−1}].
#[derive(Clone, Debug)]
struct EncoderLstm {
    input: usize,
    hidden: usize,
    /// ((in + H) × 4H), gate-interleaved columns.
    weights: PackedAffine,
}

/// The decoder LSTM: its input (the joint code) is the same at every step, so the input product
/// is taken once per call and seeds the recurrent product's accumulators.
#[derive(Clone, Debug)]
struct DecoderLstm {
    hidden: usize,
    /// (in × 4H) with the bias, gate-interleaved columns.
    input_weights: PackedAffine,
    /// (H × 4H), no bias, same column order.
    recurrent: PackedAffine,
}

/// A dense layer (columns zero-padded to a multiple of [`TILE`]).
#[derive(Clone, Debug)]
struct Dense {
    output: usize,
    weights: PackedAffine,
}

/// The whole predictor network.
#[derive(Clone, Debug)]
pub struct Network {
    /// Its config (architecture, scaler).
    pub config: ModelConfig,
    query: EncoderLstm,
    others: Option<EncoderLstm>,
    obstacles: Option<Dense>,
    decoder: DecoderLstm,
    dense: Dense,
    output: Dense,
    /// The gate of [`ModelConfig::cvm_blend`].
    blend: Option<CvmGate>,
}

/// The constant-velocity gate: u = w · h + b from the decoder state h, and the per-axis map
/// from a scaled query velocity to the target's scale, taken once from the config.
#[derive(Clone, Debug)]
struct CvmGate {
    weight: Vec<f32>,
    bias: f32,
    query_to_target: [(f32, f32); 3],
}

/// Reusable buffers of the forward pass.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    /// Encoder rows [x_t | h] for the current and the next step.
    rows: [Vec<f32>; 2],
    c: Vec<f32>,
    h: [Vec<f32>; 2],
    others_code: Vec<f32>,
    obstacle_code: Vec<f32>,
    joint: Vec<f32>,
    projection: Vec<f32>,
    dense: Vec<f32>,
    /// Row offsets of each sample's other robots and obstacles ([`Network::forward`]).
    others_at: Vec<usize>,
    obstacles_at: Vec<usize>,
    /// Output: scaled velocities (Q × T_H × 3).
    pub output: Vec<f32>,
    /// The products of this workspace's forward passes, where they are not the network's own
    /// ([`ModelConfig::products`]).
    pub products: Option<Products>,
}

fn grow(buffer: &mut Vec<f32>, len: usize) {
    if buffer.len() < len {
        buffer.resize(len, 0.0);
    }
}

/// Bound on the exponent arguments of [`cell_update`]: σ(±20) and tanh(±10) are ±1 (or 0) to
/// f32 precision, and products of three e^20 stay far below f32's range.
const CELL_ARG: f32 = 20.0;

/// The cell update of [`UNITS`] units from their finished gate tile: c ← σ(f)·c + σ(i)·tanh(g),
/// h ← σ(o)·tanh(c). With e_x = e^{−x} and e_g = e^{−2g} the products of logistic and tanh terms
/// share denominators, so two divisions per unit do the work of five:
/// c' = (c·(1+e_i)(1+e_g) + (1−e_g)(1+e_f)) / ((1+e_f)(1+e_i)(1+e_g)),
/// h = (1−e_c) / ((1+e_o)(1+e_c)) with e_c = e^{−2c'}.
/// `COARSE` takes the exponentials from [`exp_in_range_coarse`] (after bf16 products).
#[inline(always)]
fn cell_update<A: Arith, const COARSE: bool>(tile: &[f32; TILE], c: &mut [f32], h: &mut [f32]) {
    let gate = |g: usize| -> [f32; UNITS] { std::array::from_fn(|u| tile[g * UNITS + u]) };
    cell_update_lanes::<A, UNITS, COARSE>([gate(0), gate(1), gate(2), gate(3)], c, h);
}

/// [`cell_update`] of 2·[`UNITS`] units from the tiles of two consecutive panels (whose units
/// are consecutive in `c` and `h`): the same arithmetic per unit, in registers twice as wide.
#[inline(always)]
fn cell_update_pair<A: Arith, const COARSE: bool>(
    first: &[f32; TILE],
    second: &[f32; TILE],
    c: &mut [f32],
    h: &mut [f32],
) {
    let gate = |g: usize| -> [f32; 2 * UNITS] {
        std::array::from_fn(|u| match u < UNITS {
            true => first[g * UNITS + u],
            false => second[g * UNITS + u - UNITS],
        })
    };
    cell_update_lanes::<A, { 2 * UNITS }, COARSE>([gate(0), gate(1), gate(2), gate(3)], c, h);
}

/// The cell update of `U` units from their gate pre-activations `[i, f, g, o]`.
#[inline(always)]
fn cell_update_lanes<A: Arith, const U: usize, const COARSE: bool>(
    gates: [[f32; U]; 4],
    c: &mut [f32],
    h: &mut [f32],
) {
    let (c, h) = (&mut c[..U], &mut h[..U]);
    let bounded = |x: f32| match COARSE {
        true => exp_in_range_coarse::<A>(bound(x, -CELL_ARG, CELL_ARG)),
        false => exp_in_range::<A>(bound(x, -CELL_ARG, CELL_ARG)),
    };
    let [gi, gf, gg, go] = gates;
    for u in 0..U {
        let ei = bounded(-gi[u]);
        let ef = bounded(-gf[u]);
        let eg = bounded(-2.0 * gg[u]);
        let eo = bounded(-go[u]);
        let a = 1.0 + ef;
        let b = (1.0 + ei) * (1.0 + eg);
        let cn = A::madd(c[u], b, (1.0 - eg) * a) / (a * b);
        let ec = bounded(-2.0 * cn);
        c[u] = cn;
        h[u] = (1.0 - ec) / ((1.0 + eo) * (1.0 + ec));
    }
}

/// Where an LSTM step's cell update writes: row r's units' c (stride H) in place, h to
/// `h[r·h_stride + h_offset ..]`.
struct CellTarget<'a> {
    c: &'a mut [f32],
    hidden: usize,
    h: &'a mut [f32],
    h_stride: usize,
    h_offset: usize,
}

impl CellTarget<'_> {
    /// Row `row`'s cell and hidden states from the first unit of panel `panel` on.
    #[inline(always)]
    fn units_from(&mut self, row: usize, panel: usize) -> (&mut [f32], &mut [f32]) {
        let unit = panel * UNITS;
        (
            &mut self.c[row * self.hidden + unit..],
            &mut self.h[row * self.h_stride + self.h_offset + unit..],
        )
    }
}

/// The epilogue of an LSTM step: the cell update into its [`CellTarget`], with the coarse
/// exponentials ([`exp_in_range_coarse`]) where `COARSE` (after bf16 products).
struct CellOut<'a, const COARSE: bool>(CellTarget<'a>);

impl<const COARSE: bool> Epilogue for CellOut<'_, COARSE> {
    #[inline(always)]
    fn tile<A: Arith>(&mut self, row: usize, panel: usize, tile: &[f32; TILE]) {
        let (c, h) = self.0.units_from(row, panel);
        cell_update::<A, COARSE>(tile, c, h);
    }

    #[inline(always)]
    fn tile_pair<A: Arith>(
        &mut self,
        row: usize,
        panel: usize,
        first: &[f32; TILE],
        second: &[f32; TILE],
    ) {
        let (c, h) = self.0.units_from(row, panel);
        cell_update_pair::<A, COARSE>(first, second, c, h);
    }
}

/// One LSTM step: the product of `weights` with `rows` rows of `a` (their first `used`
/// inputs) from `init`, through the cell update into `cell`; the coarse exponentials after
/// bf16 products.
#[allow(clippy::too_many_arguments)]
fn lstm_step(
    weights: &PackedAffine,
    products: Products,
    used: usize,
    rows: usize,
    a: &[f32],
    lda: usize,
    init: Init<'_>,
    cell: CellTarget<'_>,
) {
    match products {
        Products::Bf16 => weights.rows_in(
            products,
            used,
            rows,
            a,
            lda,
            init,
            &mut CellOut::<true>(cell),
        ),
        Products::F32 => weights.rows_in(
            products,
            used,
            rows,
            a,
            lda,
            init,
            &mut CellOut::<false>(cell),
        ),
    }
}

/// The epilogue of a dense layer: the first `width` columns, optionally through tanh, to
/// `out[r·stride ..]`.
struct DenseOut<'a> {
    out: &'a mut [f32],
    stride: usize,
    width: usize,
    tanh: bool,
}

impl Epilogue for DenseOut<'_> {
    #[inline(always)]
    fn tile<A: Arith>(&mut self, row: usize, panel: usize, tile: &[f32; TILE]) {
        let first = panel * TILE;
        let width = TILE.min(self.width - first);
        let dst = &mut self.out[row * self.stride + first..][..width];
        if self.tanh {
            dst.iter_mut()
                .zip(tile)
                .for_each(|(d, v)| *d = tanh::<A>(*v));
        } else {
            dst.copy_from_slice(&tile[..width]);
        }
    }
}

impl EncoderLstm {
    fn new(t: &LstmTensors) -> Self {
        let (input, hidden) = (t.input, t.hidden);
        let weights = PackedAffine::from_fn(
            input + hidden,
            4 * hidden,
            |k, j| {
                let row = t.gate_row(j);
                if k < input {
                    t.w_ih[row * input + k]
                } else {
                    t.w_hh[row * hidden + k - input]
                }
            },
            |j| t.bias[t.gate_row(j)],
        )
        .with_bf16_from(input);
        Self {
            input,
            hidden,
            weights,
        }
    }

    /// Runs `batch` sequences of `steps` inputs (row b, step t at `x[(b·steps + t)·w ..]`, w =
    /// in − `extra.len()`, each step's inputs followed by the same `extra` values: a conditioned
    /// encoder's condition) from a zero state and writes the last hidden state of row b to
    /// `out[b·ldo ..][..H]`.
    #[allow(clippy::too_many_arguments)]
    fn run_last(
        &self,
        products: Products,
        ws: &mut Workspace,
        batch: usize,
        steps: usize,
        x: &[f32],
        extra: &[f32],
        out: &mut [f32],
        ldo: usize,
    ) {
        let (input, hd) = (self.input, self.hidden);
        let own = input - extra.len();
        if batch == 0 {
            return;
        }
        if steps == 0 {
            (0..batch).for_each(|b| out[b * ldo..b * ldo + hd].fill(0.0));
            return;
        }
        let width = input + hd;
        let [cur, next] = &mut ws.rows;
        grow(cur, batch * width);
        grow(next, batch * width);
        grow(&mut ws.c, batch * hd);
        // The cell state starts at zero; the zero hidden state is never read (the first step's
        // product takes the input columns only).
        ws.c[..batch * hd].fill(0.0);
        let c = &mut ws.c;
        for t in 0..steps {
            for b in 0..batch {
                let src = (b * steps + t) * own;
                cur[b * width..b * width + own].copy_from_slice(&x[src..src + own]);
                cur[b * width + own..b * width + input].copy_from_slice(extra);
            }
            let cell = if t + 1 == steps {
                CellTarget {
                    c,
                    hidden: hd,
                    h: out,
                    h_stride: ldo,
                    h_offset: 0,
                }
            } else {
                CellTarget {
                    c,
                    hidden: hd,
                    h: next,
                    h_stride: width,
                    h_offset: input,
                }
            };
            // At t = 0 the previous hidden state is zero: only the input rows of W count.
            let used = if t == 0 { input } else { width };
            lstm_step(
                &self.weights,
                products,
                used,
                batch,
                cur,
                width,
                Init::Bias,
                cell,
            );
            std::mem::swap(cur, next);
        }
    }
}

impl DecoderLstm {
    fn new(t: &LstmTensors) -> Self {
        let (input, hidden) = (t.input, t.hidden);
        Self {
            hidden,
            input_weights: PackedAffine::from_fn(
                input,
                4 * hidden,
                |k, j| t.w_ih[t.gate_row(j) * input + k],
                |j| t.bias[t.gate_row(j)],
            )
            .with_bf16_from(0),
            recurrent: PackedAffine::from_fn(
                hidden,
                4 * hidden,
                |k, j| t.w_hh[t.gate_row(j) * hidden + k],
                |_| 0.0,
            )
            .with_bf16_from(0),
        }
    }
}

impl Dense {
    fn new(w: &[f32], bias: &[f32], input: usize, output: usize) -> Self {
        let columns = output.div_ceil(TILE) * TILE;
        let weights = PackedAffine::from_fn(
            input,
            columns,
            |k, j| if j < output { w[j * input + k] } else { 0.0 },
            |j| if j < output { bias[j] } else { 0.0 },
        );
        Self { output, weights }
    }

    /// This layer with the bf16 form of all its weights (a layer whose inputs are bounded
    /// hidden states).
    fn with_bf16(mut self) -> Self {
        self.weights = self.weights.with_bf16_from(0);
        self
    }

    /// out (B × out, row stride `ldo`) = act(x (B × in) · Wᵀ + b), with `products` where the
    /// layer has a bf16 form ([`Dense::with_bf16`]) and in f32 where it has none.
    fn apply(
        &self,
        products: Products,
        batch: usize,
        x: &[f32],
        out: &mut [f32],
        ldo: usize,
        tanh_act: bool,
    ) {
        let mut epilogue = DenseOut {
            out,
            stride: ldo,
            width: self.output,
            tanh: tanh_act,
        };
        let k = self.weights.inputs();
        self.weights
            .rows_in(products, k, batch, x, k, Init::Bias, &mut epilogue);
    }
}

/// Reads one f32 tensor of the expected shape.
fn tensor(
    st: &SafeTensors<'_>,
    file: &str,
    name: &str,
    shape: &[usize],
) -> Result<Vec<f32>, ModelError> {
    let bad = |reason: String| ModelError::Invalid {
        file: file.to_string(),
        field: name.to_string(),
        reason,
    };
    let view = st.tensor(name).map_err(|_| bad("missing tensor".into()))?;
    if view.dtype() != Dtype::F32 {
        return Err(bad(format!("dtype {:?}, expected F32", view.dtype())));
    }
    if view.shape() != shape {
        return Err(bad(format!("shape {:?}, expected {shape:?}", view.shape())));
    }
    let values: Vec<f32> = view
        .data()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    // A NaN or infinite weight would silently poison every prediction.
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(bad(format!(
            "entry {i} is {} (weights must be finite)",
            values[i]
        )));
    }
    Ok(values)
}

fn load_lstm(
    st: &SafeTensors<'_>,
    file: &str,
    prefix: &str,
    input: usize,
    hidden: usize,
) -> Result<LstmTensors, ModelError> {
    if hidden == 0 || !hidden.is_multiple_of(UNITS) {
        return Err(ModelError::Invalid {
            file: file.to_string(),
            field: format!("{prefix} hidden size"),
            reason: format!("{hidden} is not a positive multiple of {UNITS}"),
        });
    }
    let w_ih = tensor(
        st,
        file,
        &format!("{prefix}.weight_ih_l0"),
        &[4 * hidden, input],
    )?;
    let w_hh = tensor(
        st,
        file,
        &format!("{prefix}.weight_hh_l0"),
        &[4 * hidden, hidden],
    )?;
    let b_ih = tensor(st, file, &format!("{prefix}.bias_ih_l0"), &[4 * hidden])?;
    let b_hh = tensor(st, file, &format!("{prefix}.bias_hh_l0"), &[4 * hidden])?;
    Ok(LstmTensors {
        input,
        hidden,
        w_ih,
        w_hh,
        bias: b_ih.iter().zip(&b_hh).map(|(a, b)| a + b).collect(),
    })
}

fn load_dense(
    st: &SafeTensors<'_>,
    file: &str,
    prefix: &str,
    input: usize,
    output: usize,
) -> Result<Dense, ModelError> {
    let w = tensor(st, file, &format!("{prefix}.weight"), &[output, input])?;
    let bias = tensor(st, file, &format!("{prefix}.bias"), &[output])?;
    Ok(Dense::new(&w, &bias, input, output))
}

impl Network {
    /// Loads `DIR/model.safetensors` + `DIR/config.json` (or the two given files).
    pub fn load_dir(dir: &Path) -> Result<Self, ModelError> {
        Self::load(&dir.join("model.safetensors"), &dir.join("config.json"))
    }

    /// Loads the weights and their config, checking every tensor's name, dtype and shape.
    pub fn load(weights: &Path, config: &Path) -> Result<Self, ModelError> {
        let config = ModelConfig::read(config)?;
        let file = weights.display().to_string();
        let bytes = std::fs::read(weights).map_err(|e| ModelError::Io {
            file: file.clone(),
            source: std::sync::Arc::new(e),
        })?;
        Self::from_bytes(&bytes, &file, config)
    }

    /// Builds the network from safetensors bytes (`file` names them in errors).
    pub fn from_bytes(bytes: &[u8], file: &str, config: ModelConfig) -> Result<Self, ModelError> {
        let st = SafeTensors::deserialize(bytes).map_err(|e| ModelError::Invalid {
            file: file.to_string(),
            field: "(header)".into(),
            reason: format!("not a safetensors file: {e}"),
        })?;
        let a = config.architecture;
        let extra = config.encoder_condition_inputs();
        let query = EncoderLstm::new(&load_lstm(&st, file, "query", 3 + extra, a.query_hidden)?);
        let (others, obstacles) = match config.kind {
            ModelKind::Interaction => (
                Some(EncoderLstm::new(&load_lstm(
                    &st,
                    file,
                    "others",
                    6 + extra,
                    a.others_hidden,
                )?)),
                Some(load_dense(&st, file, "obstacles", 6, a.others_hidden)?),
            ),
            ModelKind::QueryOnly => (None, None),
        };
        let joint = config.decoder_inputs();
        let decoder = DecoderLstm::new(&load_lstm(&st, file, "decoder", joint, a.decoder_hidden)?);
        let dense = load_dense(&st, file, "dense", a.decoder_hidden, a.dense)?.with_bf16();
        let output = load_dense(&st, file, "output", a.dense, 3)?.with_bf16();
        let blend = if config.cvm_blend {
            Some(CvmGate {
                weight: tensor(&st, file, "blend.weight", &[1, a.decoder_hidden])?,
                bias: tensor(&st, file, "blend.bias", &[1])?[0],
                query_to_target: config.query_to_target(),
            })
        } else {
            None
        };
        Ok(Self {
            config,
            query,
            others,
            obstacles,
            decoder,
            dense,
            output,
            blend,
        })
    }

    /// Forward pass for `queries` samples, each with `n_others` other robots and `n_obstacles`
    /// obstacles (scaled features, layouts of [`crate::features::write_features`], samples
    /// concatenated) and `condition` as in [`Network::forward_ragged`]. Returns the scaled future
    /// velocities (Q × T_H × 3) in `ws.output`.
    #[allow(clippy::too_many_arguments)]
    pub fn forward<'w>(
        &self,
        ws: &'w mut Workspace,
        queries: usize,
        query_seq: &[f32],
        n_others: usize,
        others_seq: &[f32],
        n_obstacles: usize,
        obstacles: &[f32],
        condition: &[f32],
    ) -> &'w [f32] {
        let mut others_at = std::mem::take(&mut ws.others_at);
        let mut obstacles_at = std::mem::take(&mut ws.obstacles_at);
        others_at.clear();
        others_at.extend((0..=queries).map(|q| q * n_others));
        obstacles_at.clear();
        obstacles_at.extend((0..=queries).map(|q| q * n_obstacles));
        self.forward_ragged(
            ws,
            queries,
            query_seq,
            &others_at,
            others_seq,
            &obstacles_at,
            obstacles,
            condition,
        );
        ws.others_at = others_at;
        ws.obstacles_at = obstacles_at;
        &ws.output[..queries * self.config.horizon * 3]
    }

    /// [`Network::forward`] with a neighbourhood of its own per sample: sample q's other robots
    /// are rows `others_at[q]..others_at[q + 1]` of `others_seq` (T_O·6 values each) and its
    /// obstacles rows `obstacles_at[q]..obstacles_at[q + 1]` of `obstacles` (6 each); both offset
    /// lists have `queries + 1` entries, starting at 0. `condition` holds the condition inputs
    /// of a conditioned model ([`crate::condition::Condition::inputs`], the same for every
    /// sample) and is empty for any other.
    #[allow(clippy::too_many_arguments)]
    pub fn forward_ragged<'w>(
        &self,
        ws: &'w mut Workspace,
        queries: usize,
        query_seq: &[f32],
        others_at: &[usize],
        others_seq: &[f32],
        obstacles_at: &[usize],
        obstacles: &[f32],
        condition: &[f32],
    ) -> &'w [f32] {
        assert_eq!(
            condition.len(),
            self.config.condition_inputs(),
            "condition inputs of this model"
        );
        let t_o = self.config.history;
        let t_h = self.config.horizon;
        if queries == 0 {
            // Nobody to predict (a robot alone): nothing to compute.
            ws.output.clear();
            return &ws.output;
        }
        debug_assert_eq!(others_at.len(), queries + 1);
        debug_assert_eq!(obstacles_at.len(), queries + 1);
        let a = self.config.architecture;
        let (hq, he) = (a.query_hidden, a.others_hidden);
        let joint_size = self.decoder.input_weights.inputs();
        let encoder_extra = if self.config.encoder_condition_inputs() > 0 {
            condition
        } else {
            &[]
        };
        // Query encoder, straight into the first part of the joint code.
        let mut joint = std::mem::take(&mut ws.joint);
        grow(&mut joint, queries * joint_size);
        let products = ws.products.unwrap_or(self.config.products);
        self.query.run_last(
            products,
            ws,
            queries,
            t_o,
            query_seq,
            encoder_extra,
            &mut joint,
            joint_size,
        );
        // Environment encoder: shared LSTM over each other robot, shared Dense over each obstacle,
        // max-pooled together (zero when there is nothing to pool).
        if let (Some(others), Some(obstacle_layer)) = (&self.others, &self.obstacles) {
            let rows = others_at[queries];
            let mut codes = std::mem::take(&mut ws.others_code);
            grow(&mut codes, rows * he);
            if rows > 0 {
                others.run_last(
                    products,
                    ws,
                    rows,
                    t_o,
                    others_seq,
                    encoder_extra,
                    &mut codes,
                    he,
                );
            }
            ws.others_code = codes;
            let orows = obstacles_at[queries];
            grow(&mut ws.obstacle_code, orows * he);
            if orows > 0 {
                // No bf16 form (its inputs are positions, not hidden states): f32 products.
                obstacle_layer.apply(products, orows, obstacles, &mut ws.obstacle_code, he, true);
            }
            for q in 0..queries {
                let pooled = &mut joint[q * joint_size + hq..q * joint_size + hq + he];
                let (r0, r1) = (others_at[q], others_at[q + 1]);
                let (o0, o1) = (obstacles_at[q], obstacles_at[q + 1]);
                if r1 == r0 && o1 == o0 {
                    pooled.fill(0.0);
                    continue;
                }
                pooled.fill(f32::NEG_INFINITY);
                let robot_codes = ws.others_code[r0 * he..r1 * he].chunks_exact(he);
                let obstacle_codes = ws.obstacle_code[o0 * he..o1 * he].chunks_exact(he);
                for code in robot_codes.chain(obstacle_codes) {
                    for (p, v) in pooled.iter_mut().zip(code) {
                        *p = p.max(*v);
                    }
                }
            }
        }
        // The condition inputs close every sample's joint code.
        if !condition.is_empty() {
            for q in 0..queries {
                joint[(q + 1) * joint_size - condition.len()..(q + 1) * joint_size]
                    .copy_from_slice(condition);
            }
        }
        // Decoder: the same joint code at every step, so its input product is taken once and
        // seeds the accumulators of every step's recurrent product.
        let hd = self.decoder.hidden;
        let gates = 4 * hd;
        grow(&mut ws.projection, queries * gates);
        self.decoder.input_weights.rows_in(
            products,
            joint_size,
            queries,
            &joint,
            joint_size,
            Init::Bias,
            &mut StoreTiles {
                out: &mut ws.projection,
                stride: gates,
            },
        );
        ws.joint = joint;
        grow(&mut ws.c, queries * hd);
        grow(&mut ws.dense, queries * a.dense);
        grow(&mut ws.output, queries * t_h * 3);
        let [h, h_next] = &mut ws.h;
        grow(h, queries * hd);
        grow(h_next, queries * hd);
        // As in the encoders, only the cell state needs its zero start: the first step's product
        // does not read `h`.
        let c = &mut ws.c;
        c[..queries * hd].fill(0.0);
        let init = Init::Rows {
            values: &ws.projection,
            stride: gates,
        };
        for t in 0..t_h {
            let cell = CellTarget {
                c,
                hidden: hd,
                h: h_next,
                h_stride: hd,
                h_offset: 0,
            };
            // The first step's hidden state is zero: the gates are the input product alone.
            let used = if t == 0 { 0 } else { hd };
            lstm_step(
                &self.decoder.recurrent,
                products,
                used,
                queries,
                h,
                hd,
                init,
                cell,
            );
            std::mem::swap(h, h_next);
            self.dense
                .apply(products, queries, h, &mut ws.dense, a.dense, true);
            // Row q's step t lands at (q·T_H + t)·3.
            self.output.apply(
                products,
                queries,
                &ws.dense,
                &mut ws.output[t * 3..],
                t_h * 3,
                false,
            );
            if let Some(gate) = &self.blend {
                let map = &gate.query_to_target;
                for q in 0..queries {
                    let hidden = &h[q * hd..(q + 1) * hd];
                    let u = gate.bias
                        + hidden
                            .iter()
                            .zip(&gate.weight)
                            .map(|(x, y)| x * y)
                            .sum::<f32>();
                    // g − 1 = 2σ(−u) − 1 = −tanh(u/2): exactly 0 at a zero gate.
                    let closing = (0.5 * u).tanh();
                    let current = &query_seq[(q * t_o + t_o - 1) * 3..(q * t_o + t_o) * 3];
                    let out = &mut ws.output[(q * t_h + t) * 3..(q * t_h + t + 1) * 3];
                    for d in 0..3 {
                        let c = map[d].0 * current[d] + map[d].1;
                        out[d] -= closing * (out[d] - c);
                    }
                }
            }
        }
        &ws.output[..queries * t_h * 3]
    }
}

#[cfg(test)]
mod tests {
    use super::{cell_update, cell_update_pair, TILE, UNITS};
    use crate::activation::{Fused, Separate};

    /// The shared-denominator cell update against the textbook one, including saturated gates
    /// (the coarse exponentials' within their bound).
    #[test]
    fn cell_update_matches_the_plain_formula() {
        cell_update_matches_within::<false>(2e-6);
        cell_update_matches_within::<true>(2e-4);
    }

    fn cell_update_matches_within<const COARSE: bool>(tolerance: f32) {
        let mut s = 3u32;
        let mut rnd = |scale: f32| {
            s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            ((s >> 8) as f32 / (1 << 24) as f32 * 2.0 - 1.0) * scale
        };
        let exact = |x: f32| 1.0 / (1.0 + (-x).exp());
        for scale in [0.5f32, 4.0, 60.0] {
            for _ in 0..200 {
                let tile: [f32; TILE] = std::array::from_fn(|_| rnd(scale));
                let c0: Vec<f32> = (0..UNITS).map(|_| rnd(3.0)).collect();
                let (mut c, mut h) = (c0.clone(), vec![0.0; UNITS]);
                cell_update::<Separate, COARSE>(&tile, &mut c, &mut h);
                let (mut c_fused, mut h_fused) = (c0.clone(), vec![0.0; UNITS]);
                cell_update::<Fused, COARSE>(&tile, &mut c_fused, &mut h_fused);
                for u in 0..UNITS {
                    assert!((c[u] - c_fused[u]).abs() < 1e-6 * (1.0 + c[u].abs()));
                    assert!((h[u] - h_fused[u]).abs() < 1e-6);
                    let cn = exact(tile[UNITS + u]) * c0[u]
                        + exact(tile[u]) * tile[2 * UNITS + u].tanh();
                    let hn = exact(tile[3 * UNITS + u]) * cn.tanh();
                    assert!(
                        (c[u] - cn).abs() < tolerance * (1.0 + cn.abs()),
                        "c {} vs {cn}",
                        c[u]
                    );
                    assert!((h[u] - hn).abs() < tolerance, "h {} vs {hn}", h[u]);
                }
            }
        }
    }

    /// Two panels' cell updates at once give the bits of one panel after the other.
    #[test]
    fn the_paired_cell_update_gives_the_single_ones_bits() {
        paired_cell_update_gives_the_single_ones_bits::<false>();
        paired_cell_update_gives_the_single_ones_bits::<true>();
    }

    fn paired_cell_update_gives_the_single_ones_bits<const COARSE: bool>() {
        let mut s = 9u32;
        let mut rnd = |scale: f32| {
            s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            ((s >> 8) as f32 / (1 << 24) as f32 * 2.0 - 1.0) * scale
        };
        for scale in [0.5f32, 4.0, 60.0] {
            let first: [f32; TILE] = std::array::from_fn(|_| rnd(scale));
            let second: [f32; TILE] = std::array::from_fn(|_| rnd(scale));
            let c0: Vec<f32> = (0..2 * UNITS).map(|_| rnd(3.0)).collect();
            let (mut c_pair, mut h_pair) = (c0.clone(), vec![0.0; 2 * UNITS]);
            cell_update_pair::<Fused, COARSE>(&first, &second, &mut c_pair, &mut h_pair);
            let (mut c, mut h) = (c0.clone(), vec![0.0; 2 * UNITS]);
            cell_update::<Fused, COARSE>(&first, &mut c, &mut h);
            cell_update::<Fused, COARSE>(&second, &mut c[UNITS..], &mut h[UNITS..]);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!((bits(&c_pair), bits(&h_pair)), (bits(&c), bits(&h)));
        }
    }
}
