//! A fixed workload timed beside every benchmark, so that timings from machines (or from one
//! virtual machine's fast and slow phases) compare as ratios: no change to swarmcast touches it.
//!
//! Two kernels, each the median of several repetitions: a 128 × 128 × 128 f32 matrix product in
//! plain loops that the compiler vectorises (the shape of the predictor's work) and a chain of
//! dependent f64 multiply-adds (the latency-bound shape of the solver's scalar code).

use std::hint::black_box;
use std::time::Instant;

use serde::{Deserialize, Serialize};

/// The reference timings of one run (ms).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MachineReference {
    /// One 128³ f32 matrix product (ms), median of the repetitions.
    pub gemm_ms: f64,
    /// 2²¹ dependent f64 multiply-adds (ms), median of the repetitions.
    pub scalar_ms: f64,
}

/// Size of the reference matrix product.
const N: usize = 128;
/// Length of the dependent multiply-add chain.
const CHAIN: usize = 1 << 21;
/// Repetitions of each kernel; the median is kept.
const REPEATS: usize = 9;

impl MachineReference {
    /// Times both kernels now.
    pub fn measure() -> Self {
        MachineReference {
            gemm_ms: median_ms(gemm_once),
            scalar_ms: median_ms(chain_once),
        }
    }

    /// The mean of two measurements (taken at the start and the end of a run).
    pub fn mean(a: Self, b: Self) -> Self {
        MachineReference {
            gemm_ms: 0.5 * (a.gemm_ms + b.gemm_ms),
            scalar_ms: 0.5 * (a.scalar_ms + b.scalar_ms),
        }
    }

    /// The machine unit (ms): the geometric mean of the two kernels. Every benchmark timing is
    /// also reported as a multiple of it.
    pub fn unit_ms(&self) -> f64 {
        (self.gemm_ms * self.scalar_ms).sqrt()
    }

    /// `ms` as a multiple of the machine unit.
    pub fn ratio(&self, ms: f64) -> f64 {
        ms / self.unit_ms()
    }
}

fn median_ms(kernel: fn() -> f64) -> f64 {
    kernel(); // warm the caches and the clock
    let mut times: Vec<f64> = (0..REPEATS)
        .map(|_| {
            let t = Instant::now();
            black_box(kernel());
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[REPEATS / 2]
}

fn gemm_once() -> f64 {
    let a: Vec<f32> = (0..N * N).map(|i| (i % 7) as f32 * 0.25 - 0.75).collect();
    let b: Vec<f32> = (0..N * N).map(|i| (i % 5) as f32 * 0.5 - 1.0).collect();
    let a = black_box(a);
    let b = black_box(b);
    let mut c = vec![0f32; N * N];
    for i in 0..N {
        for k in 0..N {
            let aik = a[i * N + k];
            let row = &b[k * N..(k + 1) * N];
            for (cij, bkj) in c[i * N..(i + 1) * N].iter_mut().zip(row) {
                *cij += aik * bkj;
            }
        }
    }
    c.iter().map(|&x| f64::from(x)).sum()
}

fn chain_once() -> f64 {
    let (a, b) = black_box((0.999_999_7_f64, 1e-7_f64));
    let mut x = black_box(1.0_f64);
    for _ in 0..CHAIN {
        x = x * a + b;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kernels_compute_what_they_should_and_take_time() {
        // 128 rows of a and columns of b with the same small period: a fixed, exact sum.
        let sum = gemm_once();
        assert!(sum.is_finite());
        assert_eq!(sum, gemm_once());
        let x = chain_once();
        assert!(x > 0.0 && x.is_finite());
        let r = MachineReference::measure();
        assert!(r.gemm_ms > 0.0 && r.scalar_ms > 0.0);
        assert!((r.ratio(r.unit_ms()) - 1.0).abs() < 1e-12);
    }
}
