//! Seeded randomness. Every random draw in swarmcast comes from a [`ChaCha8Rng`] derived here from a
//! user seed, so the same seed gives the same result on every machine.

use rand::SeedableRng;
pub use rand_chacha::ChaCha8Rng;

/// SplitMix64 finaliser: spreads nearby integers over the whole 64-bit range.
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// FNV-1a hash of a label (stable across Rust versions, unlike `DefaultHasher`).
pub fn label_hash(label: &str) -> u64 {
    label.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01B3)
    })
}

/// A generator for the stream `label` of item `index` under the user seed `seed`.
pub fn stream(seed: u64, label: &str, index: u64) -> ChaCha8Rng {
    let key = mix64(mix64(seed) ^ label_hash(label)) ^ mix64(index.wrapping_add(0x5EED));
    ChaCha8Rng::seed_from_u64(mix64(key))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: u64 = stream(7, "x", 0).gen();
        let b: u64 = stream(7, "x", 0).gen();
        let c: u64 = stream(7, "x", 1).gen();
        let d: u64 = stream(7, "y", 0).gen();
        let e: u64 = stream(8, "x", 0).gen();
        assert_eq!(a, b);
        assert!(a != c && a != d && a != e);
    }
}
