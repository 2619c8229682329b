//! The network in plain f32: weights loaded from safetensors, and a batched forward pass whose
//! matrix products go through `matrixmultiply`'s SGEMM. Buffers live in a [`Workspace`] that only
//! grows, so repeated calls of one size allocate nothing.
//!
//! Parameter names and layouts are those of candle-nn (PyTorch's): an LSTM `P` has
//! `P.weight_ih_l0` (4H × in), `P.weight_hh_l0` (4H × H), `P.bias_ih_l0`, `P.bias_hh_l0` (4H), gates
//! in the order input, forget, cell, output; a Dense `P` has `P.weight` (out × in) and `P.bias`.

use std::path::Path;

use safetensors::{Dtype, SafeTensors};

use crate::config::{ModelConfig, ModelKind};
use crate::ModelError;

/// An LSTM layer, weights transposed for row-major products.
#[derive(Clone, Debug)]
pub struct Lstm {
    input: usize,
    hidden: usize,
    /// (in × 4H)
    w_ih_t: Vec<f32>,
    /// (H × 4H)
    w_hh_t: Vec<f32>,
    /// b_ih + b_hh (4H)
    bias: Vec<f32>,
}

/// A dense layer, weight transposed (in × out).
#[derive(Clone, Debug)]
pub struct Dense {
    input: usize,
    output: usize,
    w_t: Vec<f32>,
    bias: Vec<f32>,
}

/// The whole predictor network.
#[derive(Clone, Debug)]
pub struct Network {
    /// Its config (architecture, scaler).
    pub config: ModelConfig,
    query: Lstm,
    others: Option<Lstm>,
    obstacles: Option<Dense>,
    decoder: Lstm,
    dense: Dense,
    output: Dense,
}

/// Reusable buffers of the forward pass.
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    h: Vec<f32>,
    c: Vec<f32>,
    gates: Vec<f32>,
    others_code: Vec<f32>,
    obstacle_code: Vec<f32>,
    joint: Vec<f32>,
    projection: Vec<f32>,
    dense: Vec<f32>,
    /// Output: scaled velocities (Q × T_H × 3).
    pub output: Vec<f32>,
}

fn grow(buffer: &mut Vec<f32>, len: usize) {
    if buffer.len() < len {
        buffer.resize(len, 0.0);
    }
}

/// C (m × n) = beta·C + A (m × k, row stride `rsa`) · B (k × n), all row-major.
#[inline]
fn gemm(m: usize, k: usize, n: usize, a: &[f32], rsa: usize, b: &[f32], beta: f32, c: &mut [f32]) {
    debug_assert!(a.len() >= (m - 1) * rsa + k && b.len() >= k * n && c.len() >= m * n);
    // SAFETY: the slices hold at least the elements addressed by these dimensions and strides
    // (checked above in debug builds; the callers size every buffer before calling).
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            rsa as isize,
            1,
            b.as_ptr(),
            n as isize,
            1,
            beta,
            c.as_mut_ptr(),
            n as isize,
            1,
        );
    }
}

/// e^x for f32 without branches, so that loops over it vectorise: x = n·ln 2 + r with
/// |r| ≤ ln 2 / 2, e^r by a degree-6 polynomial (relative error < 2e-7 on that interval), 2^n by
/// building the exponent bits. Inputs are clamped to [−87, 88] (the normal f32 range).
#[inline(always)]
fn fast_exp(x: f32) -> f32 {
    let x = x.clamp(-87.0, 88.0);
    let n = (x * std::f32::consts::LOG2_E).round();
    // ln 2 split in two for an exact reduction.
    let r = x - n * 0.693_145_75 - n * 1.428_606_8e-6;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (0.166_666_67 + r * (0.041_666_52 + r * (0.008_333_7 + r * 0.001_389_6)))));
    let bits = ((n as i32 + 127) as u32) << 23;
    p * f32::from_bits(bits)
}

/// Logistic function through [`fast_exp`].
#[inline(always)]
fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + fast_exp(-x))
}

/// tanh(x) = 2σ(2x) − 1, through [`fast_exp`] (absolute error < 1e-6).
#[inline(always)]
fn tanh(x: f32) -> f32 {
    2.0 / (1.0 + fast_exp(-2.0 * x)) - 1.0
}

impl Lstm {
    /// Gate update for `batch` rows: gates (B × 4H) hold the pre-activations on entry and are
    /// overwritten. On x86-64 CPUs with AVX2 and FMA a copy compiled for them runs (8 lanes instead
    /// of SSE2's 4); the arithmetic is the same.
    fn cell(&self, batch: usize, gates: &mut [f32], h: &mut [f32], c: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the CPU supports the features the function is compiled for.
                unsafe { cell_avx2(self.hidden, batch, gates, h, c) };
                return;
            }
        }
        cell_portable(self.hidden, batch, gates, h, c);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn cell_avx2(hd: usize, batch: usize, gates: &mut [f32], h: &mut [f32], c: &mut [f32]) {
    cell_portable(hd, batch, gates, h, c)
}

/// The LSTM cell update, written as straight loops over contiguous slices so that they vectorise.
#[inline(always)]
fn cell_portable(hd: usize, batch: usize, gates: &mut [f32], h: &mut [f32], c: &mut [f32]) {
    {
        for b in 0..batch {
            let g = &mut gates[b * 4 * hd..(b + 1) * 4 * hd];
            let (ifg, o) = g.split_at_mut(3 * hd);
            let (if_, cell) = ifg.split_at_mut(2 * hd);
            if_.iter_mut().for_each(|v| *v = sigmoid(*v));
            cell.iter_mut().for_each(|v| *v = tanh(*v));
            o.iter_mut().for_each(|v| *v = sigmoid(*v));
            let (i, f) = if_.split_at(hd);
            let cb = &mut c[b * hd..(b + 1) * hd];
            let hb = &mut h[b * hd..(b + 1) * hd];
            for u in 0..hd {
                cb[u] = f[u] * cb[u] + i[u] * cell[u];
            }
            for u in 0..hd {
                hb[u] = o[u] * tanh(cb[u]);
            }
        }
    }
}

impl Lstm {
    /// Runs `batch` sequences of `steps` inputs (row b, step t at `x[(b·steps + t)·in ..]`) from a
    /// zero state and leaves the last hidden states in `h` (B × H).
    fn run_last(
        &self,
        batch: usize,
        steps: usize,
        x: &[f32],
        ws_gates: &mut Vec<f32>,
        h: &mut Vec<f32>,
        c: &mut Vec<f32>,
    ) {
        let hd = self.hidden;
        grow(ws_gates, batch * 4 * hd);
        grow(h, batch * hd);
        grow(c, batch * hd);
        h[..batch * hd].iter_mut().for_each(|v| *v = 0.0);
        c[..batch * hd].iter_mut().for_each(|v| *v = 0.0);
        if batch == 0 {
            return;
        }
        for t in 0..steps {
            let gates = &mut ws_gates[..batch * 4 * hd];
            for b in 0..batch {
                gates[b * 4 * hd..(b + 1) * 4 * hd].copy_from_slice(&self.bias);
            }
            gemm(
                batch,
                self.input,
                4 * hd,
                &x[t * self.input..],
                steps * self.input,
                &self.w_ih_t,
                1.0,
                gates,
            );
            gemm(
                batch,
                hd,
                4 * hd,
                &h[..batch * hd],
                hd,
                &self.w_hh_t,
                1.0,
                gates,
            );
            self.cell(batch, gates, &mut h[..batch * hd], &mut c[..batch * hd]);
        }
    }
}

impl Dense {
    /// out (B × out) = act(x (B × in) · Wᵀ + b).
    fn apply(&self, batch: usize, x: &[f32], out: &mut [f32], tanh: bool) {
        for b in 0..batch {
            out[b * self.output..(b + 1) * self.output].copy_from_slice(&self.bias);
        }
        if batch > 0 {
            gemm(
                batch,
                self.input,
                self.output,
                x,
                self.input,
                &self.w_t,
                1.0,
                out,
            );
        }
        if tanh {
            out[..batch * self.output]
                .iter_mut()
                .for_each(|v| *v = v.tanh());
        }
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
    Ok(view
        .data()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect())
}

fn transpose(w: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut t = vec![0.0; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            t[c * rows + r] = w[r * cols + c];
        }
    }
    t
}

fn load_lstm(
    st: &SafeTensors<'_>,
    file: &str,
    prefix: &str,
    input: usize,
    hidden: usize,
) -> Result<Lstm, ModelError> {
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
    Ok(Lstm {
        input,
        hidden,
        w_ih_t: transpose(&w_ih, 4 * hidden, input),
        w_hh_t: transpose(&w_hh, 4 * hidden, hidden),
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
    Ok(Dense {
        input,
        output,
        w_t: transpose(&w, output, input),
        bias,
    })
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
            reason: e.to_string(),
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
        let query = load_lstm(&st, file, "query", 3, a.query_hidden)?;
        let (others, obstacles, joint) = match config.kind {
            ModelKind::Interaction => (
                Some(load_lstm(&st, file, "others", 6, a.others_hidden)?),
                Some(load_dense(&st, file, "obstacles", 6, a.others_hidden)?),
                a.query_hidden + a.others_hidden,
            ),
            ModelKind::QueryOnly => (None, None, a.query_hidden),
        };
        let decoder = load_lstm(&st, file, "decoder", joint, a.decoder_hidden)?;
        let dense = load_dense(&st, file, "dense", a.decoder_hidden, a.dense)?;
        let output = load_dense(&st, file, "output", a.dense, 3)?;
        Ok(Self {
            config,
            query,
            others,
            obstacles,
            decoder,
            dense,
            output,
        })
    }

    /// Forward pass for `queries` samples, each with `n_others` other robots and `n_obstacles`
    /// obstacles (scaled features, layouts of [`crate::features::write_features`], samples
    /// concatenated). Returns the scaled future velocities (Q × T_H × 3) in `ws.output`.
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
    ) -> &'w [f32] {
        let t_o = self.config.history;
        let t_h = self.config.horizon;
        let a = self.config.architecture;
        let (hq, he) = (a.query_hidden, a.others_hidden);
        let joint_size = self.decoder.input;
        grow(&mut ws.joint, queries * joint_size);
        // Query encoder.
        self.query
            .run_last(queries, t_o, query_seq, &mut ws.gates, &mut ws.h, &mut ws.c);
        for q in 0..queries {
            ws.joint[q * joint_size..q * joint_size + hq]
                .copy_from_slice(&ws.h[q * hq..(q + 1) * hq]);
        }
        // Environment encoder: shared LSTM over each other robot, shared Dense over each obstacle,
        // max-pooled together (zero when there is nothing to pool).
        if let (Some(others), Some(obstacle_layer)) = (&self.others, &self.obstacles) {
            let rows = queries * n_others;
            others.run_last(rows, t_o, others_seq, &mut ws.gates, &mut ws.h, &mut ws.c);
            grow(&mut ws.others_code, rows * he);
            ws.others_code[..rows * he].copy_from_slice(&ws.h[..rows * he]);
            let orows = queries * n_obstacles;
            grow(&mut ws.obstacle_code, orows * he);
            obstacle_layer.apply(orows, obstacles, &mut ws.obstacle_code, true);
            for q in 0..queries {
                let pooled = &mut ws.joint[q * joint_size + hq..(q + 1) * joint_size];
                if n_others + n_obstacles == 0 {
                    pooled.iter_mut().for_each(|v| *v = 0.0);
                    continue;
                }
                pooled.iter_mut().for_each(|v| *v = f32::NEG_INFINITY);
                let robot_codes =
                    ws.others_code[q * n_others * he..(q + 1) * n_others * he].chunks_exact(he);
                let obstacle_codes = ws.obstacle_code
                    [q * n_obstacles * he..(q + 1) * n_obstacles * he]
                    .chunks_exact(he);
                for code in robot_codes.chain(obstacle_codes) {
                    for (p, v) in pooled.iter_mut().zip(code) {
                        *p = p.max(*v);
                    }
                }
            }
        }
        // Decoder: the same joint vector at every step, so its input projection is computed once.
        let hd = self.decoder.hidden;
        grow(&mut ws.projection, queries * 4 * hd);
        for q in 0..queries {
            ws.projection[q * 4 * hd..(q + 1) * 4 * hd].copy_from_slice(&self.decoder.bias);
        }
        gemm(
            queries,
            joint_size,
            4 * hd,
            &ws.joint,
            joint_size,
            &self.decoder.w_ih_t,
            1.0,
            &mut ws.projection,
        );
        grow(&mut ws.h, queries * hd);
        grow(&mut ws.c, queries * hd);
        grow(&mut ws.gates, queries * 4 * hd);
        grow(&mut ws.dense, queries * a.dense);
        grow(&mut ws.output, queries * t_h * 3);
        ws.h[..queries * hd].iter_mut().for_each(|v| *v = 0.0);
        ws.c[..queries * hd].iter_mut().for_each(|v| *v = 0.0);
        let mut step_out = [0.0f32; 3];
        for t in 0..t_h {
            let gates = &mut ws.gates[..queries * 4 * hd];
            gates.copy_from_slice(&ws.projection[..queries * 4 * hd]);
            gemm(
                queries,
                hd,
                4 * hd,
                &ws.h[..queries * hd],
                hd,
                &self.decoder.w_hh_t,
                1.0,
                gates,
            );
            self.decoder.cell(
                queries,
                gates,
                &mut ws.h[..queries * hd],
                &mut ws.c[..queries * hd],
            );
            self.dense
                .apply(queries, &ws.h[..queries * hd], &mut ws.dense, true);
            for q in 0..queries {
                self.output.apply(
                    1,
                    &ws.dense[q * a.dense..(q + 1) * a.dense],
                    &mut step_out,
                    false,
                );
                ws.output[(q * t_h + t) * 3..(q * t_h + t) * 3 + 3].copy_from_slice(&step_out);
            }
        }
        &ws.output[..queries * t_h * 3]
    }
}

#[cfg(test)]
mod tests {
    use super::{fast_exp, sigmoid, tanh};

    #[test]
    fn fast_math_is_accurate() {
        let mut worst = (0.0f32, 0.0f32, 0.0f32);
        let mut x = -30.0f32;
        while x < 30.0 {
            worst.0 = worst.0.max(((fast_exp(x) - x.exp()) / x.exp()).abs());
            worst.1 = worst.1.max((sigmoid(x) - 1.0 / (1.0 + (-x).exp())).abs());
            worst.2 = worst.2.max((tanh(x) - x.tanh()).abs());
            x += 0.001;
        }
        assert!(worst.0 < 1e-6, "exp relative error {}", worst.0);
        assert!(
            worst.1 < 1e-6 && worst.2 < 2e-6,
            "sigmoid {}, tanh {}",
            worst.1,
            worst.2
        );
    }
}
