//! Branch-free f32 exp, logistic and tanh that vectorise, generic over how a multiply-add is
//! done: fused (one rounding, one instruction) where the CPU has FMA, separate otherwise — Rust
//! never fuses `a * b + c` by itself, and `f32::mul_add` without FMA hardware is a slow library
//! call.

/// How `a·b + c` is computed.
pub trait Arith {
    /// a·b + c.
    fn madd(a: f32, b: f32, c: f32) -> f32;
}

/// `a * b + c` with two roundings (any CPU).
pub struct Separate;

/// `a.mul_add(b, c)`: only for code compiled with FMA available.
pub struct Fused;

impl Arith for Separate {
    #[inline(always)]
    fn madd(a: f32, b: f32, c: f32) -> f32 {
        a * b + c
    }
}

impl Arith for Fused {
    #[inline(always)]
    fn madd(a: f32, b: f32, c: f32) -> f32 {
        a.mul_add(b, c)
    }
}

/// The arithmetic of the portable kernel path: fused where the target always has FMA.
#[cfg(any(target_arch = "aarch64", target_feature = "fma"))]
pub type PortableArith = Fused;
/// The arithmetic of the portable kernel path: fused where the target always has FMA.
#[cfg(not(any(target_arch = "aarch64", target_feature = "fma")))]
pub type PortableArith = Separate;

/// e^x for |x| ≤ 87 (no clamping): x = n·ln 2 + r with |r| ≤ ln 2 / 2, e^r by a degree-5
/// polynomial (relative error < 3e-7 in f32), 2^n by building the exponent bits.
#[inline(always)]
pub fn exp_in_range<A: Arith>(x: f32) -> f32 {
    // Degree-5 near-minimax polynomial (Chebyshev fit on |r| ≤ ln 2 / 2, relative error ≈ 1e-7),
    // by Horner's rule: 5 multiply-adds.
    exp_reduced::<A>(x, |r| {
        let p = A::madd(r, 0.008_375_13, 0.041_917_53);
        let p = A::madd(r, p, 0.166_664_15);
        let p = A::madd(r, p, 0.499_988_69);
        let p = A::madd(r, p, 1.0);
        A::madd(r, p, 1.000_000_1)
    })
}

/// [`exp_in_range`] with a degree-3 polynomial: relative error ≤ 1.1e-4 (e^0 = 1 exactly) in
/// two multiply-adds fewer, for the epilogues of bf16 products, whose sums carry bf16's
/// rounding of 2⁻⁹ in each term.
#[inline(always)]
pub fn exp_in_range_coarse<A: Arith>(x: f32) -> f32 {
    // Minimax for the relative error on |r| ≤ ln 2 / 2 with p(0) = 1 (Lawson's algorithm).
    exp_reduced::<A>(x, |r| {
        let p = A::madd(r, 0.165_179_76, 0.504_130_4);
        let p = A::madd(r, p, 1.000_195_8);
        A::madd(r, p, 1.0)
    })
}

/// e^x for |x| ≤ 87 from `poly(r)` ≈ e^r on |r| ≤ ln 2 / 2.
#[inline(always)]
fn exp_reduced<A: Arith>(x: f32, poly: impl Fn(f32) -> f32) -> f32 {
    // Round to nearest by adding 1.5·2²³: n then sits in the low mantissa bits of `shifted`, so
    // neither `roundf` nor a float-to-int conversion is needed.
    const SHIFT: f32 = 12_582_912.0;
    let shifted = A::madd(x, std::f32::consts::LOG2_E, SHIFT);
    let n = shifted - SHIFT;
    // ln 2 split in two for an exact reduction.
    let r = A::madd(n, -1.428_606_8e-6, A::madd(n, -0.693_145_75, x));
    let p = poly(r);
    // 2^n: the biased exponent n + 127 (1 ..= 254 for |x| ≤ 87) in the exponent field.
    let bits = shifted
        .to_bits()
        .wrapping_sub(SHIFT.to_bits())
        .wrapping_add(127)
        << 23;
    p * f32::from_bits(bits)
}

/// x limited to [lo, hi] by two selects: unlike `clamp` (which panics on a bad range) or
/// `max`/`min` (whose NaN rules cost extra instructions), this maps to plain SIMD compares.
#[inline(always)]
pub fn bound(x: f32, lo: f32, hi: f32) -> f32 {
    let x = if x < lo { lo } else { x };
    if x > hi {
        hi
    } else {
        x
    }
}

/// e^x, inputs limited to [−87, 88] (the normal f32 range).
#[inline(always)]
pub fn exp<A: Arith>(x: f32) -> f32 {
    exp_in_range::<A>(bound(x, -87.0, 88.0))
}

/// The logistic function 1 / (1 + e^−x).
#[inline(always)]
pub fn sigmoid<A: Arith>(x: f32) -> f32 {
    1.0 / (1.0 + exp::<A>(-x))
}

/// tanh(x) = 2 / (1 + e^−2x) − 1 (absolute error < 2e-6).
#[inline(always)]
pub fn tanh<A: Arith>(x: f32) -> f32 {
    2.0 / (1.0 + exp::<A>(-2.0 * x)) - 1.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn worst_errors<A: Arith>() -> (f32, f32, f32) {
        let mut worst = (0.0f32, 0.0f32, 0.0f32);
        let mut x = -30.0f32;
        while x < 30.0 {
            worst.0 = worst.0.max(((exp::<A>(x) - x.exp()) / x.exp()).abs());
            worst.1 = worst
                .1
                .max((sigmoid::<A>(x) - 1.0 / (1.0 + (-x).exp())).abs());
            worst.2 = worst.2.max((tanh::<A>(x) - x.tanh()).abs());
            x += 0.001;
        }
        worst
    }

    #[test]
    fn the_coarse_exp_is_within_its_bound() {
        let mut x = -20.0f32;
        while x < 20.0 {
            for worst in [
                exp_in_range_coarse::<Separate>(x),
                exp_in_range_coarse::<Fused>(x),
            ] {
                let exact = f64::from(x).exp();
                let error = ((f64::from(worst) - exact) / exact).abs();
                assert!(error < 1.1e-4, "e^{x}: relative error {error}");
            }
            x += 0.001;
        }
        assert_eq!(exp_in_range_coarse::<Fused>(0.0), 1.0);
    }

    #[test]
    fn fast_math_is_accurate() {
        for worst in [worst_errors::<Separate>(), worst_errors::<Fused>()] {
            assert!(worst.0 < 1e-6, "exp relative error {}", worst.0);
            assert!(
                worst.1 < 1e-6 && worst.2 < 2e-6,
                "sigmoid {}, tanh {}",
                worst.1,
                worst.2
            );
        }
    }
}
