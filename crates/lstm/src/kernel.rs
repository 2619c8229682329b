//! The one matrix product the forward pass needs: a small batch of rows times a fixed weight
//! matrix, plus a bias, with the result handed tile by tile to an epilogue (store, tanh, or a whole
//! LSTM cell update).
//!
//! Why not only a general SGEMM: the weights never change while the row batches are tiny (5–400
//! rows), so a GEMM library re-packs a 64–256 KB weight matrix on every one of the 60 products per
//! prediction, and the gates make a round trip through memory before the cell update (measured:
//! 1.8 ms for 5 neighbours through `matrixmultiply` alone, 0.5 ms with this kernel). The weights
//! are packed once at load time into panels of [`TILE`] columns (each panel's rows contiguous),
//! and the epilogue sees a finished tile while it is still hot. On x86-64 with AVX2 + FMA a
//! register-blocked kernel runs (3 rows × 32 columns per block), and with AVX-512 one of 8 rows ×
//! 32 columns (two zmm registers per row) that gives the same bits. Other CPUs take each panel's
//! product from `matrixmultiply` (tuned for SSE2, NEON, …) and run the same epilogues.
//!
//! A matrix may also carry a bf16 form of its trailing inner rows (an LSTM's recurrent weights),
//! multiplied by [`PackedAffine::rows_in`] with [`Products::Bf16`]: inputs and weights rounded to
//! bf16, products accumulated in f32. Where the CPU has AVX-512 BF16 `vdpbf16ps` does two
//! multiply-adds per lane and instruction; elsewhere the f32 kernels multiply the same rounded
//! values in the order `vdpbf16ps` adds them, which gives its bits (for operands and sums of
//! magnitude above 2⁻¹²⁶, which it flushes to zero).

use crate::activation::{Arith, PortableArith};
pub use crate::config::Products;

/// Columns per packed panel (and per epilogue call).
pub const TILE: usize = 32;

/// What happens to each finished tile of a product (a store, an activation, an LSTM cell
/// update). A trait with `#[inline(always)]` implementations rather than a closure, so that the
/// epilogue is always inlined into the SIMD kernel and compiled for its CPU features.
pub trait Epilogue {
    /// Receives columns `panel·TILE ..` of output row `row`; `A` says how the epilogue's own
    /// multiply-adds are done (fused in the SIMD kernels).
    fn tile<A: Arith>(&mut self, row: usize, panel: usize, tile: &[f32; TILE]);

    /// Receives the tiles of panels `panel` and `panel + 1` of row `row` together (from kernels
    /// whose registers hold twice a tile's width), by default one after the other. An epilogue
    /// that overrides it must give the same result.
    #[inline(always)]
    fn tile_pair<A: Arith>(
        &mut self,
        row: usize,
        panel: usize,
        first: &[f32; TILE],
        second: &[f32; TILE],
    ) {
        self.tile::<A>(row, panel, first);
        self.tile::<A>(row, panel + 1, second);
    }
}

/// The epilogue that stores whole tiles: row r, panel p at `out[r·stride + p·TILE ..]`.
pub struct StoreTiles<'a> {
    /// Destination (at least rows × stride).
    pub out: &'a mut [f32],
    /// Floats per row.
    pub stride: usize,
}

impl Epilogue for StoreTiles<'_> {
    #[inline(always)]
    fn tile<A: Arith>(&mut self, row: usize, panel: usize, tile: &[f32; TILE]) {
        self.out[row * self.stride + panel * TILE..][..TILE].copy_from_slice(tile);
    }
}

/// A weight matrix W (k × n) and bias b (n) packed for [`PackedAffine::rows`]: panel `p` holds
/// columns `p·TILE .. (p+1)·TILE` as k rows of [`TILE`] floats.
#[derive(Clone, Debug)]
pub struct PackedAffine {
    k: usize,
    panels: usize,
    weights: Vec<f32>,
    bias: Vec<f32>,
    bf16: Option<Bf16Rows>,
}

/// The bf16 form of inner rows `from .. k` of a packed matrix, in pairs (the last one padded
/// with a zero row where `k − from` is odd).
#[derive(Clone, Debug)]
struct Bf16Rows {
    /// Inner rows before this one stay in f32.
    from: usize,
    /// Pairs of inner rows.
    pairs: usize,
    /// Per panel, `pairs` × [`TILE`] words: column j of pair m holds W[from + 2m][j] in its low
    /// half and W[from + 2m + 1][j] in its high half, as `vdpbf16ps` reads them.
    words: Vec<u32>,
    /// Per panel, (`from` + 2·`pairs`) × [`TILE`] floats: rows 0 .. from as they are, then for
    /// each pair W[from + 2m + 1] and W[from + 2m] rounded to bf16, the order in which
    /// `vdpbf16ps` adds them, so that an f32 kernel over these rows gives its bits.
    emulated: Vec<f32>,
}

/// Weight panels in f32 and their bias, as the f32 kernels read them.
#[derive(Clone, Copy, Debug)]
struct Panels<'a> {
    k: usize,
    panels: usize,
    weights: &'a [f32],
    bias: &'a [f32],
}

impl<'a> Panels<'a> {
    /// The first weight of panel `p` (k rows of [`TILE`] floats).
    #[inline(always)]
    fn panel(&self, p: usize) -> *const f32 {
        self.weights[p * self.k * TILE..].as_ptr()
    }

    /// Where the accumulators of row `r`, panel `p` start.
    #[inline(always)]
    fn init_row<'s>(&'s self, init: Init<'s>, r: usize, p: usize) -> &'s [f32] {
        match init {
            Init::Bias => &self.bias[p * TILE..(p + 1) * TILE],
            Init::Rows { values, stride } => &values[r * stride + p * TILE..][..TILE],
        }
    }
}

/// `x` rounded to the nearest bf16 (ties to even), with magnitudes below 2⁻¹²⁶ flushed to a
/// signed zero as `vdpbf16ps` reads them.
#[inline(always)]
fn to_bf16(x: f32) -> u16 {
    (rounded_bits(x) >> 16) as u16
}

/// The bits of `x` rounded to bf16 as [`to_bf16`] rounds, in the high half (the low half zero):
/// branch-free, so that a loop of them vectorises.
#[inline(always)]
fn rounded_bits(x: f32) -> u32 {
    let bits = x.to_bits();
    // Wraps only for NaNs (above 0xff80_0000), which take the quiet value instead.
    let nearest = bits.wrapping_add(0x7fff + ((bits >> 16) & 1)) & 0xffff_0000;
    let tiny = bits & 0x7f80_0000 == 0;
    let nan = bits & 0x7fff_ffff > 0x7f80_0000;
    let quiet = (bits | 0x0040_0000) & 0xffff_0000;
    let sign = bits & 0x8000_0000;
    if nan {
        quiet
    } else if tiny {
        sign
    } else {
        nearest
    }
}

/// `x` rounded to bf16, as the f32 it stands for.
#[inline(always)]
fn round_to_bf16(x: f32) -> f32 {
    f32::from_bits(rounded_bits(x))
}

/// Where the accumulators of each row start.
#[derive(Clone, Copy, Debug)]
pub enum Init<'a> {
    /// From the packed bias.
    Bias,
    /// From row `r` of `values` (stride `stride`, columns in packed order), e.g. a precomputed
    /// input projection.
    Rows {
        /// Initial values (at least rows × stride).
        values: &'a [f32],
        /// Floats per row.
        stride: usize,
    },
}

impl PackedAffine {
    /// Packs W (k × `columns`, `columns` a multiple of [`TILE`]) given element-wise by
    /// `weight(row, column)` and `bias(column)`, columns in the packed order.
    pub fn from_fn(
        k: usize,
        columns: usize,
        weight: impl Fn(usize, usize) -> f32,
        bias: impl Fn(usize) -> f32,
    ) -> Self {
        assert!(
            columns.is_multiple_of(TILE),
            "packed columns must be a multiple of {TILE}"
        );
        let panels = columns / TILE;
        let mut weights = Vec::with_capacity(panels * k * TILE);
        for p in 0..panels {
            for row in 0..k {
                weights.extend((0..TILE).map(|j| weight(row, p * TILE + j)));
            }
        }
        Self {
            k,
            panels,
            weights,
            bias: (0..columns).map(bias).collect(),
            bf16: None,
        }
    }

    /// Adds the bf16 form of inner rows `from .. k` (an LSTM's recurrent rows, whose inputs are
    /// bounded hidden states), for [`Self::rows_in`] with [`Products::Bf16`].
    pub fn with_bf16_from(mut self, from: usize) -> Self {
        assert!(from < self.k, "bf16 rows start inside the inner dimension");
        let (k, pairs) = (self.k, (self.k - from).div_ceil(2));
        let at = |p: usize, row: usize, j: usize| {
            if row < k {
                self.weights[(p * k + row) * TILE + j]
            } else {
                0.0
            }
        };
        let mut words = Vec::with_capacity(self.panels * pairs * TILE);
        let mut emulated = Vec::with_capacity(self.panels * (from + 2 * pairs) * TILE);
        for p in 0..self.panels {
            for m in 0..pairs {
                let (lo, hi) = (from + 2 * m, from + 2 * m + 1);
                words.extend((0..TILE).map(|j| {
                    u32::from(to_bf16(at(p, lo, j))) | u32::from(to_bf16(at(p, hi, j))) << 16
                }));
            }
            emulated.extend_from_slice(&self.weights[p * k * TILE..(p * k + from) * TILE]);
            for m in 0..pairs {
                for row in [from + 2 * m + 1, from + 2 * m] {
                    emulated.extend((0..TILE).map(|j| round_to_bf16(at(p, row, j))));
                }
            }
        }
        self.bf16 = Some(Bf16Rows {
            from,
            pairs,
            words,
            emulated,
        });
        self
    }

    /// The f32 panels.
    fn f32_panels(&self) -> Panels<'_> {
        Panels {
            k: self.k,
            panels: self.panels,
            weights: &self.weights,
            bias: &self.bias,
        }
    }

    /// Rows of the input (the inner dimension k).
    pub fn inputs(&self) -> usize {
        self.k
    }

    /// Packed output columns (a multiple of [`TILE`]).
    pub fn columns(&self) -> usize {
        self.panels * TILE
    }

    /// For every row r < `rows` of `a` (row r at `a[r·lda ..][..k]`) and every panel p, computes
    /// the tile `init_r[p·TILE ..] + a_r · W[:, p·TILE ..]` and calls `epilogue(r, p, &tile)`.
    /// Panels are the outer loop, so one panel of weights stays in L1 while all rows pass it.
    pub fn rows<E: Epilogue>(
        &self,
        rows: usize,
        a: &[f32],
        lda: usize,
        init: Init<'_>,
        epilogue: &mut E,
    ) {
        self.rows_leading(self.k, rows, a, lda, init, epilogue);
    }

    /// [`Self::rows`] for inputs whose entries after the first `used` are all zero (an LSTM's
    /// first step, whose previous hidden state is zero): only the first `used` rows of W are
    /// multiplied. `used = 0` gives `init` through the epilogue.
    pub fn rows_leading<E: Epilogue>(
        &self,
        used: usize,
        rows: usize,
        a: &[f32],
        lda: usize,
        init: Init<'_>,
        epilogue: &mut E,
    ) {
        if rows == 0 {
            return;
        }
        self.check_bounds(used, rows, a, lda, init);
        // SAFETY: `check_bounds` bounds every access.
        unsafe {
            rows_f32(
                simd(),
                self.f32_panels(),
                used,
                rows,
                a,
                lda,
                init,
                epilogue,
            )
        }
    }

    /// [`Self::rows`] with the products `products` says: with [`Products::Bf16`] and a bf16
    /// form ([`Self::with_bf16_from`]), the rows from its start are multiplied in bf16 (`used`
    /// must then be k, or at most that start, which multiplies in f32 as [`Self::rows_leading`]
    /// does).
    #[allow(clippy::too_many_arguments)]
    pub fn rows_in<E: Epilogue>(
        &self,
        products: Products,
        used: usize,
        rows: usize,
        a: &[f32],
        lda: usize,
        init: Init<'_>,
        epilogue: &mut E,
    ) {
        let bf16 = match (&self.bf16, products) {
            (Some(b), Products::Bf16) if used > b.from && rows > 0 => b,
            _ => return self.rows_leading(used, rows, a, lda, init, epilogue),
        };
        assert!(
            used == self.k,
            "bf16 products take all inner rows or only the f32 ones"
        );
        self.check_bounds(used, rows, a, lda, init);
        // SAFETY: `simd()` is this CPU's kernel; `check_bounds` bounds every access.
        unsafe { self.rows_bf16(simd(), bf16, rows, a, lda, init, epilogue) };
    }

    /// The bf16 product by `kernel`.
    ///
    /// # Safety
    /// The CPU has `kernel`'s features; the bounds of [`Self::rows_in`] hold.
    #[allow(clippy::too_many_arguments)]
    unsafe fn rows_bf16<E: Epilogue>(
        &self,
        kernel: Simd,
        bf16: &Bf16Rows,
        rows: usize,
        a: &[f32],
        lda: usize,
        init: Init<'_>,
        epilogue: &mut E,
    ) {
        let emulated = Panels {
            k: bf16.from + 2 * bf16.pairs,
            panels: self.panels,
            weights: &bf16.emulated,
            bias: &self.bias,
        };
        thread_local! {
            static INPUTS: std::cell::RefCell<(Vec<u32>, Vec<f32>)> =
                const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
        }
        INPUTS.with_borrow_mut(|(words, floats)| {
            let rows_of = |r: usize| &a[r * lda..r * lda + self.k];
            // Only the x86-64 kernel reads input words.
            #[cfg(not(target_arch = "x86_64"))]
            let _ = words;
            #[cfg(target_arch = "x86_64")]
            if kernel == Simd::Avx512Bf16 {
                words.clear();
                words.resize(rows * bf16.pairs, 0);
                for (r, out) in words.chunks_exact_mut(bf16.pairs).enumerate() {
                    // SAFETY: the CPU has AVX-512 BF16 (`kernel`).
                    unsafe { avx512::bf16_words(&rows_of(r)[bf16.from..], out) };
                }
                // SAFETY: the caller's bounds hold for `a` and `init`; `words` holds rows ×
                // pairs and the packed words panels × pairs × TILE.
                unsafe {
                    avx512::rows_bf16(
                        emulated,
                        bf16.from,
                        bf16.pairs,
                        &bf16.words,
                        words,
                        rows,
                        a,
                        lda,
                        init,
                        epilogue,
                    )
                };
                return;
            }
            // The same rounded values through the f32 kernels, each pair in `vdpbf16ps`'s
            // order (its high half first).
            let width = emulated.k;
            floats.clear();
            floats.resize(rows * width, 0.0);
            for (r, out) in floats.chunks_exact_mut(width).enumerate() {
                let x = rows_of(r);
                let (f32_part, pairs) = out.split_at_mut(bf16.from);
                f32_part.copy_from_slice(&x[..bf16.from]);
                let tail = &x[bf16.from..];
                for (out, x) in pairs.chunks_exact_mut(2).zip(tail.chunks_exact(2)) {
                    out[0] = round_to_bf16(x[1]);
                    out[1] = round_to_bf16(x[0]);
                }
                if tail.len() % 2 == 1 {
                    // The padded pair (last, 0): its zero high half first.
                    let n = pairs.len();
                    pairs[n - 2] = 0.0;
                    pairs[n - 1] = round_to_bf16(tail[tail.len() - 1]);
                }
            }
            // SAFETY: `floats` holds rows × the emulated k; the caller bounds `init`.
            unsafe { rows_f32(kernel, emulated, width, rows, floats, width, init, epilogue) }
        });
    }

    /// The bounds of `rows` (≥ 1) rows of `a` whose first `used` inputs are read and of
    /// `init`'s rows, which the kernels read unchecked.
    fn check_bounds(&self, used: usize, rows: usize, a: &[f32], lda: usize, init: Init<'_>) {
        assert!(used <= self.k && lda >= used && a.len() >= (rows - 1) * lda + used);
        if let Init::Rows { values, stride } = init {
            assert!(
                stride >= self.columns() && values.len() >= (rows - 1) * stride + self.columns()
            );
        }
    }

    /// The portable path of [`Self::rows_leading`] (to test the SIMD ones against).
    #[cfg(test)]
    pub(crate) fn rows_portable<E: Epilogue>(
        &self,
        used: usize,
        rows: usize,
        a: &[f32],
        lda: usize,
        init: Init<'_>,
        epilogue: &mut E,
    ) {
        rows_portable(self.f32_panels(), used, rows, a, lda, init, epilogue);
    }
}

/// The f32 product of rows × `pa`'s first `used` inner rows by `kernel`.
///
/// # Safety
/// The CPU has `kernel`'s features; `a` holds rows × `lda` (the last row `used`) and `init`'s
/// rows hold the panels' columns.
#[allow(clippy::too_many_arguments)]
unsafe fn rows_f32<E: Epilogue>(
    kernel: Simd,
    pa: Panels<'_>,
    used: usize,
    rows: usize,
    a: &[f32],
    lda: usize,
    init: Init<'_>,
    epilogue: &mut E,
) {
    match kernel {
        // SAFETY (all arms): the CPU has the features; the caller bounds every access.
        #[cfg(target_arch = "x86_64")]
        Simd::Avx512 | Simd::Avx512Bf16 => unsafe {
            avx512::rows(pa, used, rows, a, lda, init, epilogue)
        },
        #[cfg(target_arch = "x86_64")]
        Simd::Avx2 => unsafe { avx2::rows(pa, used, rows, a, lda, init, epilogue) },
        _ => rows_portable(pa, used, rows, a, lda, init, epilogue),
    }
}

/// The portable path of [`rows_f32`]: each panel's product through `matrixmultiply`'s SGEMM
/// (tuned for SSE2, NEON, …) into a per-thread buffer that only grows, then the epilogue per
/// tile.
fn rows_portable<E: Epilogue>(
    pa: Panels<'_>,
    used: usize,
    rows: usize,
    a: &[f32],
    lda: usize,
    init: Init<'_>,
    epilogue: &mut E,
) {
    thread_local! {
        static PRODUCT: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
    }
    PRODUCT.with_borrow_mut(|product| {
        if product.len() < rows * TILE {
            product.resize(rows * TILE, 0.0);
        }
        for p in 0..pa.panels {
            for r in 0..rows {
                product[r * TILE..(r + 1) * TILE].copy_from_slice(pa.init_row(init, r, p));
            }
            let panel = &pa.weights[p * pa.k * TILE..(p + 1) * pa.k * TILE];
            // SAFETY: `rows` checked that `a` holds rows × lda (last row k); the panel holds
            // k × TILE and the product rows × TILE.
            unsafe {
                matrixmultiply::sgemm(
                    rows,
                    used,
                    TILE,
                    1.0,
                    a.as_ptr(),
                    lda as isize,
                    1,
                    panel.as_ptr(),
                    TILE as isize,
                    1,
                    1.0,
                    product.as_mut_ptr(),
                    TILE as isize,
                    1,
                );
            }
            for (r, tile) in product[..rows * TILE].chunks_exact(TILE).enumerate() {
                let tile: &[f32; TILE] = tile.try_into().expect("TILE-sized chunk");
                epilogue.tile::<PortableArith>(r, p, tile);
            }
        }
    });
}

/// Which kernel this CPU runs, detected once.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Simd {
    /// AVX-512F with BF16: the f32 products as [`Simd::Avx512`], bf16 ones by `vdpbf16ps`.
    Avx512Bf16,
    Avx512,
    Avx2,
    Portable,
}

fn simd() -> Simd {
    static DETECTED: std::sync::OnceLock<Simd> = std::sync::OnceLock::new();
    *DETECTED.get_or_init(|| {
        // `SWARMCAST_SIMD=portable` forces the portable path, `avx2` the AVX2 kernel and
        // `avx512` the AVX-512F one without BF16 (to compare kernels on one machine).
        let cap = std::env::var("SWARMCAST_SIMD").unwrap_or_default();
        if cap == "portable" {
            return Simd::Portable;
        }
        #[cfg(target_arch = "x86_64")]
        {
            if cap != "avx2"
                && std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("fma")
            {
                if cap != "avx512" && std::arch::is_x86_feature_detected!("avx512bf16") {
                    return Simd::Avx512Bf16;
                }
                return Simd::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Simd::Avx2;
            }
        }
        Simd::Portable
    })
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use super::{Epilogue, Init, Panels, TILE};
    use crate::activation::Fused;

    /// Rows per block: 3 rows × 4 ymm accumulators + 3 broadcasts + 1 weight vector = 16
    /// registers.
    const ROW_BLOCK: usize = 3;

    /// [`super::rows_f32`] with AVX2 + FMA. The epilogue is inlined here, so its arithmetic is
    /// compiled for the same features.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn rows<E: Epilogue>(
        pa: Panels<'_>,
        used: usize,
        rows: usize,
        a: &[f32],
        lda: usize,
        init: Init<'_>,
        epilogue: &mut E,
    ) {
        // Panels outer: one panel of weights stays in L1 while all rows pass it.
        for p in 0..pa.panels {
            let panel = pa.panel(p);
            let mut r0 = 0;
            while r0 + ROW_BLOCK <= rows {
                let tiles = block::<ROW_BLOCK>(&pa, used, a, lda, init, panel, r0, p);
                emit(epilogue, r0, p, &tiles);
                r0 += ROW_BLOCK;
            }
            match rows - r0 {
                2 => emit(
                    epilogue,
                    r0,
                    p,
                    &block::<2>(&pa, used, a, lda, init, panel, r0, p),
                ),
                1 => emit(
                    epilogue,
                    r0,
                    p,
                    &block::<1>(&pa, used, a, lda, init, panel, r0, p),
                ),
                _ => {}
            }
        }
    }

    #[inline(always)]
    fn emit<E: Epilogue, const MR: usize>(
        epilogue: &mut E,
        r0: usize,
        p: usize,
        tiles: &[[f32; TILE]; MR],
    ) {
        for (i, tile) in tiles.iter().enumerate() {
            epilogue.tile::<Fused>(r0 + i, p, tile);
        }
    }

    /// MR rows × one panel: 4·MR ymm accumulators; per inner index MR broadcasts, four weight
    /// loads and 4·MR fused multiply-adds.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    #[allow(clippy::needless_range_loop)] // i and j name the register tile's rows and columns
    #[allow(clippy::too_many_arguments)]
    unsafe fn block<const MR: usize>(
        pa: &Panels<'_>,
        used: usize,
        a: &[f32],
        lda: usize,
        init: Init<'_>,
        panel: *const f32,
        r0: usize,
        p: usize,
    ) -> [[f32; TILE]; MR] {
        let mut acc = [[_mm256_setzero_ps(); 4]; MR];
        for (i, acc) in acc.iter_mut().enumerate() {
            let start = pa.init_row(init, r0 + i, p).as_ptr();
            for (j, v) in acc.iter_mut().enumerate() {
                *v = _mm256_loadu_ps(start.add(8 * j));
            }
        }
        let rows: [*const f32; MR] = std::array::from_fn(|i| a.as_ptr().add((r0 + i) * lda));
        // Broadcasts first, then one weight vector at a time: 12 accumulators + 3 broadcasts + 1
        // weight vector fill the 16 ymm registers exactly (preloading all four weight vectors
        // would spill).
        for kk in 0..used {
            let w = panel.add(kk * TILE);
            let x: [__m256; MR] = std::array::from_fn(|i| _mm256_broadcast_ss(&*rows[i].add(kk)));
            for j in 0..4 {
                let wj = _mm256_loadu_ps(w.add(8 * j));
                for i in 0..MR {
                    acc[i][j] = _mm256_fmadd_ps(x[i], wj, acc[i][j]);
                }
            }
        }
        let mut out = [[0.0f32; TILE]; MR];
        for (o, acc) in out.iter_mut().zip(&acc) {
            for (j, v) in acc.iter().enumerate() {
                _mm256_storeu_ps(o.as_mut_ptr().add(8 * j), *v);
            }
        }
        out
    }
}

/// The AVX-512 kernels: a panel's 32 columns are two zmm registers, so a block takes 8 rows
/// (16 accumulators + 8 broadcasts + 2 weight vectors of the 32 registers). In f32, each output
/// is accumulated over the inner index in the same order with the same fused multiply-adds as in
/// the AVX2 kernel, and the epilogues are the same code, so both give the same bits. The bf16
/// kernel runs a matrix's f32 rows the same way and then its bf16 pairs by `vdpbf16ps`.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use std::arch::x86_64::*;

    use super::{Epilogue, Init, Panels, TILE};
    use crate::activation::Fused;

    /// Rows per block.
    const ROW_BLOCK: usize = 8;

    /// What a block of rows multiplies: a panel's tiles for rows r0 .. r0 + MR.
    trait Blocks {
        /// Panels of the matrix.
        fn panels(&self) -> usize;
        /// The tiles of rows `r0 .. r0 + MR`, panel `p`.
        ///
        /// # Safety
        /// Called only from a function with the features its intrinsics need, on rows and a
        /// panel in range.
        unsafe fn block<const MR: usize>(&self, r0: usize, p: usize) -> [[f32; TILE]; MR];

        /// The tiles of rows `r0 .. r0 + MR` for panels `p` and `p + 1`; by default one panel
        /// after the other.
        ///
        /// # Safety
        /// As [`Blocks::block`], for both panels.
        #[inline(always)]
        unsafe fn block_pair<const MR: usize>(
            &self,
            r0: usize,
            p: usize,
        ) -> ([[f32; TILE]; MR], [[f32; TILE]; MR]) {
            (self.block::<MR>(r0, p), self.block::<MR>(r0, p + 1))
        }
    }

    /// The f32 product over the first `used` inner rows.
    struct F32<'a> {
        pa: Panels<'a>,
        used: usize,
        a: &'a [f32],
        lda: usize,
        init: Init<'a>,
    }

    /// The f32 product over the first `from` inner rows, then `pairs` pairs of bf16 rows.
    struct Bf16<'a> {
        f32_rows: F32<'a>,
        pairs: usize,
        /// Per panel, pairs × TILE packed weight words.
        weights: &'a [u32],
        /// Per row, `pairs` words of its inputs.
        inputs: &'a [u32],
    }

    /// [`super::rows_f32`] with AVX-512F + FMA; the epilogue is inlined and compiled for the
    /// same features.
    #[target_feature(enable = "avx512f,avx2,fma")]
    pub(super) unsafe fn rows<E: Epilogue>(
        pa: Panels<'_>,
        used: usize,
        rows: usize,
        a: &[f32],
        lda: usize,
        init: Init<'_>,
        epilogue: &mut E,
    ) {
        let blocks = F32 {
            pa,
            used,
            a,
            lda,
            init,
        };
        drive(&blocks, rows, epilogue);
    }

    /// The bf16 product of [`super::PackedAffine::rows_in`]: `pa` holds the emulated panels,
    /// whose first `from` rows are the f32 ones.
    #[target_feature(enable = "avx512f,avx512bf16,avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn rows_bf16<E: Epilogue>(
        pa: Panels<'_>,
        from: usize,
        pairs: usize,
        weights: &[u32],
        inputs: &[u32],
        rows: usize,
        a: &[f32],
        lda: usize,
        init: Init<'_>,
        epilogue: &mut E,
    ) {
        let blocks = Bf16 {
            f32_rows: F32 {
                pa,
                used: from,
                a,
                lda,
                init,
            },
            pairs,
            weights,
            inputs,
        };
        drive(&blocks, rows, epilogue);
    }

    /// Every block of rows and panels through the epilogue. Row blocks are of nearly equal size
    /// (25 rows: 7, 6, 6, 6 rather than 8, 8, 8, 1): a block of fewer than 4 rows has too few
    /// independent accumulators to hide the latency of its multiply-adds. Panels go in pairs,
    /// so that an epilogue sees 16 units of an LSTM's gates at once and its activations fill
    /// the zmm registers too.
    #[inline(always)]
    unsafe fn drive<E: Epilogue, B: Blocks>(blocks: &B, rows: usize, epilogue: &mut E) {
        let count = rows.div_ceil(ROW_BLOCK);
        let (size, larger) = (rows / count, rows % count);
        let panels = blocks.panels();
        let mut p = 0;
        while p < panels {
            let paired = p + 1 < panels;
            let mut r0 = 0;
            for b in 0..count {
                let mr = size + usize::from(b < larger);
                macro_rules! block_of {
                    ($($n:literal),*) => {
                        match mr {
                            $($n => rows_block::<E, B, $n>(blocks, epilogue, r0, p, paired),)*
                            _ => unreachable!("blocks hold 1 to {ROW_BLOCK} rows"),
                        }
                    };
                }
                block_of!(1, 2, 3, 4, 5, 6, 7, 8);
                r0 += mr;
            }
            p += if paired { 2 } else { 1 };
        }
    }

    /// Rows `r0 .. r0 + MR` of panel `p` (and of panel `p + 1` if `paired`) through the
    /// epilogue.
    #[inline(always)]
    unsafe fn rows_block<E: Epilogue, B: Blocks, const MR: usize>(
        blocks: &B,
        epilogue: &mut E,
        r0: usize,
        p: usize,
        paired: bool,
    ) {
        if paired {
            let (first, second) = blocks.block_pair::<MR>(r0, p);
            for (i, (first, second)) in first.iter().zip(&second).enumerate() {
                epilogue.tile_pair::<Fused>(r0 + i, p, first, second);
            }
        } else {
            for (i, tile) in blocks.block::<MR>(r0, p).iter().enumerate() {
                epilogue.tile::<Fused>(r0 + i, p, tile);
            }
        }
    }

    impl F32<'_> {
        /// The accumulators of rows r0 .. r0 + MR after the f32 rows.
        #[inline(always)]
        unsafe fn accumulate<const MR: usize>(&self, r0: usize, p: usize) -> [[__m512; 2]; MR] {
            let pa = &self.pa;
            let mut acc = [[_mm512_setzero_ps(); 2]; MR];
            for (i, acc) in acc.iter_mut().enumerate() {
                let start = pa.init_row(self.init, r0 + i, p).as_ptr();
                acc[0] = _mm512_loadu_ps(start);
                acc[1] = _mm512_loadu_ps(start.add(16));
            }
            let panel = pa.panel(p);
            let rows: [*const f32; MR] =
                std::array::from_fn(|i| self.a.as_ptr().add((r0 + i) * self.lda));
            for kk in 0..self.used {
                let w = panel.add(kk * TILE);
                let w0 = _mm512_loadu_ps(w);
                let w1 = _mm512_loadu_ps(w.add(16));
                for (acc, row) in acc.iter_mut().zip(&rows) {
                    let x = _mm512_set1_ps(*row.add(kk));
                    acc[0] = _mm512_fmadd_ps(x, w0, acc[0]);
                    acc[1] = _mm512_fmadd_ps(x, w1, acc[1]);
                }
            }
            acc
        }
    }

    /// `x` in bf16, two entries per word (`x[2m]` in the low half of `out[m]`), rounded as
    /// [`super::to_bf16`] rounds (`vcvtne2ps2bf16`: to nearest even, tiny values flushed);
    /// `out` holds ⌈len/2⌉ words, and an odd length's last word has a zero high half.
    #[target_feature(enable = "avx512f,avx512bf16")]
    pub(super) unsafe fn bf16_words(x: &[f32], out: &mut [u32]) {
        debug_assert_eq!(out.len(), x.len().div_ceil(2));
        for (i, words) in out.chunks_mut(16).enumerate() {
            let at = 32 * i;
            let left = x.len() - at;
            // Masked loads read zeros past the end.
            let lo_mask: __mmask16 = if left >= 16 { !0 } else { (1u16 << left) - 1 };
            let hi_left = left.saturating_sub(16);
            let hi_mask: __mmask16 = if hi_left >= 16 {
                !0
            } else {
                (1u16 << hi_left) - 1
            };
            let lo = _mm512_maskz_loadu_ps(lo_mask, x.as_ptr().add(at));
            let hi = _mm512_maskz_loadu_ps(hi_mask, x.as_ptr().add(at + 16.min(left)));
            let packed: __m512i = std::mem::transmute(_mm512_cvtne2ps_pbh(hi, lo));
            let word_mask: __mmask16 = if words.len() >= 16 {
                !0
            } else {
                (1u16 << words.len()) - 1
            };
            _mm512_mask_storeu_epi32(words.as_mut_ptr().cast(), word_mask, packed);
        }
    }

    /// The registers' tiles.
    #[inline(always)]
    unsafe fn tiles<const MR: usize>(acc: &[[__m512; 2]; MR]) -> [[f32; TILE]; MR] {
        let mut out = [[0.0f32; TILE]; MR];
        for (o, acc) in out.iter_mut().zip(acc) {
            _mm512_storeu_ps(o.as_mut_ptr(), acc[0]);
            _mm512_storeu_ps(o.as_mut_ptr().add(16), acc[1]);
        }
        out
    }

    impl Blocks for F32<'_> {
        fn panels(&self) -> usize {
            self.pa.panels
        }

        /// 2·MR zmm accumulators; per inner index MR broadcasts, two weight loads and 2·MR
        /// fused multiply-adds.
        #[inline(always)]
        unsafe fn block<const MR: usize>(&self, r0: usize, p: usize) -> [[f32; TILE]; MR] {
            tiles(&self.accumulate::<MR>(r0, p))
        }
    }

    impl Blocks for Bf16<'_> {
        fn panels(&self) -> usize {
            self.f32_rows.pa.panels
        }

        /// The f32 rows, then per pair of inner rows MR broadcasts of an input word, two
        /// weight loads and 2·MR `vdpbf16ps` (two multiply-adds per lane each).
        #[inline(always)]
        unsafe fn block<const MR: usize>(&self, r0: usize, p: usize) -> [[f32; TILE]; MR] {
            let mut acc = self.f32_rows.accumulate::<MR>(r0, p);
            let panel = self.weights.as_ptr().add(p * self.pairs * TILE);
            let rows: [*const u32; MR] =
                std::array::from_fn(|i| self.inputs.as_ptr().add((r0 + i) * self.pairs));
            for m in 0..self.pairs {
                let w = panel.add(m * TILE);
                let w0: __m512bh = std::mem::transmute(_mm512_loadu_si512(w.cast()));
                let w1: __m512bh = std::mem::transmute(_mm512_loadu_si512(w.add(16).cast()));
                for (acc, row) in acc.iter_mut().zip(&rows) {
                    let x: __m512bh = std::mem::transmute(_mm512_set1_epi32(*row.add(m) as i32));
                    acc[0] = _mm512_dpbf16_ps(acc[0], x, w0);
                    acc[1] = _mm512_dpbf16_ps(acc[1], x, w1);
                }
            }
            tiles(&acc)
        }

        /// For up to 5 rows, both panels' pairs in one loop: 4·MR accumulator chains instead
        /// of 2·MR, enough to hide `vdpbf16ps`'s latency (about twice a multiply-add's), in
        /// 4·MR + MR broadcasts + 4 weight vectors ≤ 29 registers. Each output's sums are in
        /// the same order as in [`Blocks::block`].
        #[inline(always)]
        unsafe fn block_pair<const MR: usize>(
            &self,
            r0: usize,
            p: usize,
        ) -> ([[f32; TILE]; MR], [[f32; TILE]; MR]) {
            if MR > 5 {
                return (self.block::<MR>(r0, p), self.block::<MR>(r0, p + 1));
            }
            let mut first = self.f32_rows.accumulate::<MR>(r0, p);
            let mut second = self.f32_rows.accumulate::<MR>(r0, p + 1);
            let panel = self.weights.as_ptr().add(p * self.pairs * TILE);
            let next = panel.add(self.pairs * TILE);
            let rows: [*const u32; MR] =
                std::array::from_fn(|i| self.inputs.as_ptr().add((r0 + i) * self.pairs));
            let load =
                |w: *const u32| -> __m512bh { std::mem::transmute(_mm512_loadu_si512(w.cast())) };
            for m in 0..self.pairs {
                let (w, v) = (panel.add(m * TILE), next.add(m * TILE));
                let (w0, w1, v0, v1) = (load(w), load(w.add(16)), load(v), load(v.add(16)));
                for ((a, b), row) in first.iter_mut().zip(second.iter_mut()).zip(&rows) {
                    let x: __m512bh = std::mem::transmute(_mm512_set1_epi32(*row.add(m) as i32));
                    a[0] = _mm512_dpbf16_ps(a[0], x, w0);
                    a[1] = _mm512_dpbf16_ps(a[1], x, w1);
                    b[0] = _mm512_dpbf16_ps(b[0], x, v0);
                    b[1] = _mm512_dpbf16_ps(b[1], x, v1);
                }
            }
            (tiles(&first), tiles(&second))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(state: &mut u64) -> f32 {
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((*state >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }

    /// Both paths against a naive product, for every remainder of the row blocking and both
    /// kinds of initial values.
    #[test]
    fn packed_products_match_a_naive_product() {
        let mut s = 7u64;
        let (k, n) = (37, 64);
        let w: Vec<f32> = (0..k * n).map(|_| lcg(&mut s)).collect();
        let b: Vec<f32> = (0..n).map(|_| lcg(&mut s)).collect();
        let pa = PackedAffine::from_fn(k, n, |r, c| w[r * n + c], |c| b[c]);
        for rows in 1..20 {
            let lda = k + 3;
            let a: Vec<f32> = (0..rows * lda).map(|_| lcg(&mut s)).collect();
            let start: Vec<f32> = (0..rows * n).map(|_| lcg(&mut s)).collect();
            for use_rows in [false, true] {
                let init = if use_rows {
                    Init::Rows {
                        values: &start,
                        stride: n,
                    }
                } else {
                    Init::Bias
                };
                let expected: Vec<f32> = (0..rows * n)
                    .map(|i| {
                        let (r, c) = (i / n, i % n);
                        let base = if use_rows { start[i] } else { b[c] };
                        base + (0..k)
                            .map(|kk| a[r * lda + kk] * w[kk * n + c])
                            .sum::<f32>()
                    })
                    .collect();
                let mut fast = vec![f32::NAN; rows * n];
                let mut store = StoreTiles {
                    out: &mut fast,
                    stride: n,
                };
                pa.rows(rows, &a, lda, init, &mut store);
                let mut plain = vec![f32::NAN; rows * n];
                let mut store = StoreTiles {
                    out: &mut plain,
                    stride: n,
                };
                pa.rows_portable(k, rows, &a, lda, init, &mut store);
                for i in 0..rows * n {
                    assert!((fast[i] - expected[i]).abs() < 1e-4, "rows {rows}, {i}");
                    assert!((plain[i] - expected[i]).abs() < 1e-4, "rows {rows}, {i}");
                }
                // Only the leading inputs: the same as a product over those alone.
                for used in [0, 5] {
                    let mut lead = vec![f32::NAN; rows * n];
                    let mut store = StoreTiles {
                        out: &mut lead,
                        stride: n,
                    };
                    pa.rows_leading(used, rows, &a, lda, init, &mut store);
                    for i in 0..rows * n {
                        let (r, c) = (i / n, i % n);
                        let base = if use_rows { start[i] } else { b[c] };
                        let want = base
                            + (0..used)
                                .map(|kk| a[r * lda + kk] * w[kk * n + c])
                                .sum::<f32>();
                        assert!((lead[i] - want).abs() < 1e-4, "used {used}, rows {rows}");
                    }
                }
            }
        }
    }

    /// The AVX-512 kernel gives the AVX2 kernel's bits, including each LSTM-style epilogue's
    /// fused arithmetic (where the CPU has both).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx512_and_avx2_kernels_agree_bit_for_bit() {
        if !(std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma"))
        {
            eprintln!("skipped: this CPU lacks AVX-512F, AVX2 or FMA");
            return;
        }
        let mut s = 11u64;
        let (k, n) = (70, 256);
        let w: Vec<f32> = (0..k * n).map(|_| lcg(&mut s)).collect();
        let b: Vec<f32> = (0..n).map(|_| lcg(&mut s)).collect();
        let pa = PackedAffine::from_fn(k, n, |r, c| w[r * n + c], |c| b[c]);
        for rows in [1, 5, 8, 13, 25, 31] {
            let a: Vec<f32> = (0..rows * k).map(|_| lcg(&mut s)).collect();
            let mut wide = vec![f32::NAN; rows * n];
            let mut narrow = vec![f32::NAN; rows * n];
            for (out, avx512) in [(&mut wide, true), (&mut narrow, false)] {
                let mut store = StoreTiles { out, stride: n };
                // SAFETY: the features were checked above; `rows_leading`'s bounds hold (a
                // holds rows × k, the store rows × n).
                unsafe {
                    if avx512 {
                        avx512::rows(pa.f32_panels(), k, rows, &a, k, Init::Bias, &mut store);
                    } else {
                        avx2::rows(pa.f32_panels(), k, rows, &a, k, Init::Bias, &mut store);
                    }
                }
            }
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&wide), bits(&narrow), "rows {rows}");
        }
    }

    /// A bf16 as the f32 it stands for.
    fn widen(b: u16) -> f32 {
        f32::from_bits(u32::from(b) << 16)
    }

    #[test]
    fn bf16_rounding_is_to_nearest_even_and_flushes_tiny_values() {
        assert_eq!(to_bf16(1.0), 0x3f80);
        // 1 + 2⁻⁸ is halfway between 1 and 1 + 2⁻⁷: to the even one, 1.
        assert_eq!(to_bf16(1.0 + 1.0 / 256.0), 0x3f80);
        // 1 + 3·2⁻⁸ is halfway between 1 + 2⁻⁷ and 1 + 2⁻⁶: to the even one, 1 + 2⁻⁶.
        assert_eq!(to_bf16(1.0 + 3.0 / 256.0), 0x3f82);
        assert_eq!(to_bf16(-2.5), 0xc020);
        assert_eq!(to_bf16(1e-39), 0x0000);
        assert_eq!(to_bf16(-1e-39), 0x8000);
        assert_eq!(to_bf16(f32::MAX), 0x7f80, "rounds up to infinity");
        assert!(widen(to_bf16(f32::NAN)).is_nan());
        assert_eq!(to_bf16(f32::INFINITY), 0x7f80);
        assert_eq!(to_bf16(-f32::MAX), 0xff80, "rounds down to minus infinity");
        assert_eq!(widen(to_bf16(0.333_333_34)), 0.333_984_38);
    }

    /// Every kernel this CPU has gives the bf16 product the same bits (the emulation through
    /// the f32 kernels those of `vdpbf16ps`), close to the product of the rounded values; the
    /// portable path the same values to f32 rounding. Products that use only the f32 rows
    /// equal [`PackedAffine::rows_leading`]'s.
    #[test]
    fn bf16_products_agree_bit_for_bit_across_kernels() {
        let mut s = 13u64;
        // An odd number of bf16 rows, so that the last pair is padded.
        let (k, n, from) = (71, 256, 6);
        let w: Vec<f32> = (0..k * n).map(|_| lcg(&mut s)).collect();
        let b: Vec<f32> = (0..n).map(|_| lcg(&mut s)).collect();
        let pa = PackedAffine::from_fn(k, n, |r, c| w[r * n + c], |c| b[c]).with_bf16_from(from);
        let bf16 = pa.bf16.as_ref().expect("bf16 form");
        let mut kernels = vec![Simd::Portable];
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            if has!("avx2") && has!("fma") {
                kernels.push(Simd::Avx2);
            }
            if has!("avx512f") && has!("fma") {
                kernels.push(Simd::Avx512);
                if has!("avx512bf16") {
                    kernels.push(Simd::Avx512Bf16);
                }
            }
        }
        eprintln!("kernels: {kernels:?}");
        let round = |x: f32| widen(to_bf16(x));
        for rows in [1, 3, 5, 8, 13, 25] {
            let lda = k + 2;
            let a: Vec<f32> = (0..rows * lda).map(|_| lcg(&mut s)).collect();
            let expected: Vec<f64> = (0..rows * n)
                .map(|i| {
                    let (r, c) = (i / n, i % n);
                    let x = &a[r * lda..];
                    f64::from(b[c])
                        + (0..k)
                            .map(|kk| {
                                let (x, w) = (x[kk], w[kk * n + c]);
                                if kk < from {
                                    f64::from(x) * f64::from(w)
                                } else {
                                    f64::from(round(x)) * f64::from(round(w))
                                }
                            })
                            .sum::<f64>()
                })
                .collect();
            let mut simd_bits: Option<Vec<u32>> = None;
            for &kernel in &kernels {
                let mut out = vec![f32::NAN; rows * n];
                let mut store = StoreTiles {
                    out: &mut out,
                    stride: n,
                };
                // SAFETY: only kernels this CPU has; `a` holds rows × lda.
                unsafe { pa.rows_bf16(kernel, bf16, rows, &a, lda, Init::Bias, &mut store) };
                for (i, (got, want)) in out.iter().zip(&expected).enumerate() {
                    assert!(
                        (f64::from(*got) - want).abs() < 1e-4,
                        "{kernel:?}, rows {rows}, {i}: {got} against {want}"
                    );
                }
                if kernel != Simd::Portable {
                    let bits: Vec<u32> = out.iter().map(|x| x.to_bits()).collect();
                    match &simd_bits {
                        Some(first) => assert_eq!(first, &bits, "{kernel:?}, rows {rows}"),
                        None => simd_bits = Some(bits),
                    }
                }
            }
            // Only the f32 rows (an LSTM's first step): the f32 product.
            let mut lead = vec![f32::NAN; rows * n];
            let mut f32_lead = vec![f32::NAN; rows * n];
            for (out, products) in [(&mut lead, Products::Bf16), (&mut f32_lead, Products::F32)] {
                let mut store = StoreTiles { out, stride: n };
                pa.rows_in(products, from, rows, &a, lda, Init::Bias, &mut store);
            }
            assert_eq!(lead, f32_lead);
        }
    }
}
