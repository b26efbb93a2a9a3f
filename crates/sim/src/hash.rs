//! Counter-based randomness: a uniform number from a hash of the world seed, a
//! robot and a counter, so a schedule (the board's emission times, the IR sampling
//! phase) needs no shared state and does not depend on the thread count.

/// SplitMix64's finaliser: a well-mixed 64-bit hash.
#[inline]
pub(crate) fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform in [0, 1) from the hash of (seed, robot, k, salt).
#[inline]
pub(crate) fn unit(seed: u64, robot: usize, k: i64, salt: u64) -> f64 {
    let h = mix(mix(mix(seed ^ salt) ^ robot as u64) ^ k as u64);
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_are_in_range_and_differ_by_salt() {
        let a: Vec<f64> = (0..100).map(|k| unit(7, 3, k, 1)).collect();
        assert!(a.iter().all(|u| (0.0..1.0).contains(u)));
        let mean = a.iter().sum::<f64>() / a.len() as f64;
        assert!((mean - 0.5).abs() < 0.1, "{mean}");
        assert_ne!(unit(7, 3, 0, 1), unit(7, 3, 0, 2));
        assert_eq!(unit(7, 3, 0, 1), unit(7, 3, 0, 1));
    }
}
