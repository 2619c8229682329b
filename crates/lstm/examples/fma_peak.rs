//! The core's f32 multiply-add peak, for the forward pass's fraction of it:
//! `cargo run --release -p swarmcast-lstm --example fma_peak` times independent chains of
//! fused multiply-adds on registers (12 in ymm, 24 in zmm; no memory traffic), 8 lanes wide
//! (AVX2) and 16 wide (AVX-512F), and of `vdpbf16ps` (AVX-512 BF16: two bf16 multiply-adds per
//! f32 lane), and prints multiply-adds per second.

#[cfg(target_arch = "x86_64")]
mod probe {
    use std::arch::x86_64::*;
    use std::time::Instant;

    /// Independent accumulators, at least latency × issue width so that the chains never wait,
    /// and with the two operands within the register file (16 ymm, 32 zmm).
    const AVX2_CHAINS: usize = 12;
    const AVX512_CHAINS: usize = 24;
    const ROUNDS: usize = 20_000_000;

    #[target_feature(enable = "avx2,fma")]
    unsafe fn avx2_chains(rounds: usize) -> f32 {
        let mut acc = [_mm256_set1_ps(1.0); AVX2_CHAINS];
        let (a, b) = std::hint::black_box((_mm256_set1_ps(0.999_999), _mm256_set1_ps(1e-7)));
        for _ in 0..rounds {
            for v in acc.iter_mut() {
                *v = _mm256_fmadd_ps(*v, a, b);
            }
        }
        let mut sum = [0.0f32; 8];
        _mm256_storeu_ps(
            sum.as_mut_ptr(),
            acc.iter()
                .fold(_mm256_setzero_ps(), |s, v| _mm256_add_ps(s, *v)),
        );
        sum.iter().sum()
    }

    #[target_feature(enable = "avx512f,avx2,fma")]
    unsafe fn avx512_chains(rounds: usize) -> f32 {
        let mut acc = [_mm512_set1_ps(1.0); AVX512_CHAINS];
        let (a, b) = std::hint::black_box((_mm512_set1_ps(0.999_999), _mm512_set1_ps(1e-7)));
        for _ in 0..rounds {
            for v in acc.iter_mut() {
                *v = _mm512_fmadd_ps(*v, a, b);
            }
        }
        _mm512_reduce_add_ps(
            acc.iter()
                .fold(_mm512_setzero_ps(), |s, v| _mm512_add_ps(s, *v)),
        )
    }

    #[target_feature(enable = "avx512f,avx512bf16")]
    unsafe fn bf16_chains(rounds: usize) -> f32 {
        let mut acc = [_mm512_set1_ps(1.0); AVX512_CHAINS];
        // Pairs of bf16 ones and of 1e-7 (0x33d6).
        let (a, b) = std::hint::black_box((
            _mm512_set1_epi32(0x3f80_3f80),
            _mm512_set1_epi32(0x33d6_33d6),
        ));
        let a = std::mem::transmute::<__m512i, __m512bh>(a);
        let b = std::mem::transmute::<__m512i, __m512bh>(b);
        for _ in 0..rounds {
            for v in acc.iter_mut() {
                *v = _mm512_dpbf16_ps(*v, a, b);
            }
        }
        _mm512_reduce_add_ps(
            acc.iter()
                .fold(_mm512_setzero_ps(), |s, v| _mm512_add_ps(s, *v)),
        )
    }

    fn report(name: &str, lanes: usize, chains: usize, run: impl Fn(usize) -> f32) {
        let _ = run(ROUNDS / 20); // warm-up (clock ramp)
        let best = (0..5)
            .map(|_| {
                let start = Instant::now();
                std::hint::black_box(run(std::hint::black_box(ROUNDS)));
                start.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min);
        let per_s = (ROUNDS * chains * lanes) as f64 / best;
        println!("{name}: {:.1} G multiply-adds/s (best of 5)", per_s / 1e9);
    }

    pub fn main() {
        if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
            // SAFETY: the features were just checked.
            report("AVX2 + FMA, 8 lanes", 8, AVX2_CHAINS, |r| unsafe {
                avx2_chains(r)
            });
        }
        if is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("fma") {
            // SAFETY: the features were just checked.
            report("AVX-512F, 16 lanes", 16, AVX512_CHAINS, |r| unsafe {
                avx512_chains(r)
            });
        }
        if is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512bf16") {
            // SAFETY: the features were just checked.
            report(
                "AVX-512 BF16 (vdpbf16ps), 16 lanes × 2",
                32,
                AVX512_CHAINS,
                |r| unsafe { bf16_chains(r) },
            );
        }
    }
}

fn main() {
    #[cfg(target_arch = "x86_64")]
    probe::main();
    #[cfg(not(target_arch = "x86_64"))]
    println!("this probe is for x86-64");
}
