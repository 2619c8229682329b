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

use crate::activation::{Arith, PortableArith};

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
        // These bounds make every raw read of the kernels below in range.
        assert!(used <= self.k && lda >= used && a.len() >= (rows - 1) * lda + used);
        if let Init::Rows { values, stride } = init {
            assert!(
                stride >= self.columns() && values.len() >= (rows - 1) * stride + self.columns()
            );
        }
        match simd() {
            // SAFETY: the CPU has the features; the asserts above bound every access.
            #[cfg(target_arch = "x86_64")]
            Simd::Avx512 => unsafe { avx512::rows(self, used, rows, a, lda, init, epilogue) },
            #[cfg(target_arch = "x86_64")]
            Simd::Avx2 => unsafe { avx2::rows(self, used, rows, a, lda, init, epilogue) },
            _ => self.rows_portable(used, rows, a, lda, init, epilogue),
        }
    }

    /// The portable path of [`Self::rows`] (also used to test the SIMD ones): each panel's
    /// product through `matrixmultiply`'s SGEMM (tuned for SSE2, NEON, …) into a per-thread
    /// buffer that only grows, then the epilogue per tile.
    pub(crate) fn rows_portable<E: Epilogue>(
        &self,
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
            for p in 0..self.panels {
                for r in 0..rows {
                    product[r * TILE..(r + 1) * TILE].copy_from_slice(self.init_row(init, r, p));
                }
                let panel = &self.weights[p * self.k * TILE..(p + 1) * self.k * TILE];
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

    #[inline(always)]
    fn init_row<'s>(&'s self, init: Init<'s>, r: usize, p: usize) -> &'s [f32] {
        match init {
            Init::Bias => &self.bias[p * TILE..(p + 1) * TILE],
            Init::Rows { values, stride } => &values[r * stride + p * TILE..][..TILE],
        }
    }
}

/// Which kernel this CPU runs, detected once.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Simd {
    Avx512,
    Avx2,
    Portable,
}

fn simd() -> Simd {
    static DETECTED: std::sync::OnceLock<Simd> = std::sync::OnceLock::new();
    *DETECTED.get_or_init(|| {
        // `SWARMCAST_SIMD=portable` forces the portable path and `avx2` the AVX2 kernel (to
        // compare kernels on one machine).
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

    use super::{Epilogue, Init, PackedAffine, TILE};
    use crate::activation::Fused;

    /// Rows per block: 3 rows × 4 ymm accumulators + 3 broadcasts + 1 weight vector = 16
    /// registers.
    const ROW_BLOCK: usize = 3;

    /// [`PackedAffine::rows`] with AVX2 + FMA. The epilogue is inlined here, so its arithmetic is
    /// compiled for the same features.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn rows<E: Epilogue>(
        pa: &PackedAffine,
        used: usize,
        rows: usize,
        a: &[f32],
        lda: usize,
        init: Init<'_>,
        epilogue: &mut E,
    ) {
        // Panels outer: one panel of weights stays in L1 while all rows pass it.
        for p in 0..pa.panels {
            let panel = pa.weights.as_ptr().add(p * pa.k * TILE);
            let mut r0 = 0;
            while r0 + ROW_BLOCK <= rows {
                let tiles = block::<ROW_BLOCK>(pa, used, a, lda, init, panel, r0, p);
                emit(epilogue, r0, p, &tiles);
                r0 += ROW_BLOCK;
            }
            match rows - r0 {
                2 => emit(
                    epilogue,
                    r0,
                    p,
                    &block::<2>(pa, used, a, lda, init, panel, r0, p),
                ),
                1 => emit(
                    epilogue,
                    r0,
                    p,
                    &block::<1>(pa, used, a, lda, init, panel, r0, p),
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
        pa: &PackedAffine,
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

/// The AVX-512 kernel: a panel's 32 columns are two zmm registers, so a block takes 8 rows
/// (16 accumulators + 8 broadcasts + 2 weight vectors of the 32 registers). Each output is
/// accumulated over the inner index in the same order with the same fused multiply-adds as in
/// the AVX2 kernel, and the epilogues are the same code, so both give the same bits.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use std::arch::x86_64::*;

    use super::{Epilogue, Init, PackedAffine, TILE};
    use crate::activation::Fused;

    /// Rows per block.
    const ROW_BLOCK: usize = 8;

    /// [`PackedAffine::rows`] with AVX-512F + FMA; the epilogue is inlined and compiled for the
    /// same features.
    #[target_feature(enable = "avx512f,avx2,fma")]
    pub(super) unsafe fn rows<E: Epilogue>(
        pa: &PackedAffine,
        used: usize,
        rows: usize,
        a: &[f32],
        lda: usize,
        init: Init<'_>,
        epilogue: &mut E,
    ) {
        // Blocks of nearly equal size (25 rows: 7, 6, 6, 6 rather than 8, 8, 8, 1): a block of
        // fewer than 4 rows has too few independent accumulators to hide the latency of its
        // multiply-adds.
        let blocks = rows.div_ceil(ROW_BLOCK);
        let (size, larger) = (rows / blocks, rows % blocks);
        // Panels in pairs, so that an epilogue sees 16 units of an LSTM's gates at once and
        // its activations fill the zmm registers too.
        let mut p = 0;
        while p < pa.panels {
            let paired = p + 1 < pa.panels;
            let mut r0 = 0;
            for b in 0..blocks {
                let mr = size + usize::from(b < larger);
                macro_rules! block_of {
                    ($($n:literal),*) => {
                        match mr {
                            $($n => rows_block::<E, $n>(pa, used, a, lda, init, epilogue, r0, p, paired),)*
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
    #[target_feature(enable = "avx512f,avx2,fma")]
    #[inline]
    #[allow(clippy::too_many_arguments)]
    unsafe fn rows_block<E: Epilogue, const MR: usize>(
        pa: &PackedAffine,
        used: usize,
        a: &[f32],
        lda: usize,
        init: Init<'_>,
        epilogue: &mut E,
        r0: usize,
        p: usize,
        paired: bool,
    ) {
        let panel = |p: usize| pa.weights.as_ptr().add(p * pa.k * TILE);
        let first = block::<MR>(pa, used, a, lda, init, panel(p), r0, p);
        if paired {
            let second = block::<MR>(pa, used, a, lda, init, panel(p + 1), r0, p + 1);
            for (i, (first, second)) in first.iter().zip(&second).enumerate() {
                epilogue.tile_pair::<Fused>(r0 + i, p, first, second);
            }
        } else {
            for (i, tile) in first.iter().enumerate() {
                epilogue.tile::<Fused>(r0 + i, p, tile);
            }
        }
    }

    /// MR rows × one panel: 2·MR zmm accumulators; per inner index MR broadcasts, two weight
    /// loads and 2·MR fused multiply-adds.
    #[target_feature(enable = "avx512f,avx2,fma")]
    #[inline]
    #[allow(clippy::too_many_arguments)]
    unsafe fn block<const MR: usize>(
        pa: &PackedAffine,
        used: usize,
        a: &[f32],
        lda: usize,
        init: Init<'_>,
        panel: *const f32,
        r0: usize,
        p: usize,
    ) -> [[f32; TILE]; MR] {
        let mut acc = [[_mm512_setzero_ps(); 2]; MR];
        for (i, acc) in acc.iter_mut().enumerate() {
            let start = pa.init_row(init, r0 + i, p).as_ptr();
            acc[0] = _mm512_loadu_ps(start);
            acc[1] = _mm512_loadu_ps(start.add(16));
        }
        let rows: [*const f32; MR] = std::array::from_fn(|i| a.as_ptr().add((r0 + i) * lda));
        for kk in 0..used {
            let w = panel.add(kk * TILE);
            let w0 = _mm512_loadu_ps(w);
            let w1 = _mm512_loadu_ps(w.add(16));
            for (acc, row) in acc.iter_mut().zip(&rows) {
                let x = _mm512_set1_ps(*row.add(kk));
                acc[0] = _mm512_fmadd_ps(x, w0, acc[0]);
                acc[1] = _mm512_fmadd_ps(x, w1, acc[1]);
            }
        }
        let mut out = [[0.0f32; TILE]; MR];
        for (o, acc) in out.iter_mut().zip(&acc) {
            _mm512_storeu_ps(o.as_mut_ptr(), acc[0]);
            _mm512_storeu_ps(o.as_mut_ptr().add(16), acc[1]);
        }
        out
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
                        avx512::rows(&pa, k, rows, &a, k, Init::Bias, &mut store);
                    } else {
                        avx2::rows(&pa, k, rows, &a, k, Init::Bias, &mut store);
                    }
                }
            }
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&wide), bits(&narrow), "rows {rows}");
        }
    }
}
