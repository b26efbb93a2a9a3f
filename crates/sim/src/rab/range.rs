//! The range models: how a receiver turns the intensity of a message into a noisy
//! range estimate.
//!
//! Intensity is inversely proportional to the (equivalent) path length, so a
//! receiver reads a distance `d_eq`; the models below add the noise of a real board
//! to it.

use crate::math::exp;
use crate::spec::RangeNoise;
use rand::Rng;

/// One point of ARGoS's e-puck R&B received-power model, measured on real boards
/// (epuck.md).
#[derive(Debug, Clone, Copy)]
struct PowerAt {
    /// Distance, cm.
    cm: f64,
    /// Mean of ln(received power).
    mu: f64,
    /// Standard deviation of ln(received power).
    sigma: f64,
}

/// The measured model, by increasing distance.
const MEASURED: [PowerAt; 9] = [
    PowerAt { cm: 0.0, mu: 7.6469, sigma: 0.357 },
    PowerAt { cm: 2.0, mu: 7.5965, sigma: 0.319 },
    PowerAt { cm: 5.0, mu: 7.2496, sigma: 0.193 },
    PowerAt { cm: 10.0, mu: 7.0846, sigma: 0.153 },
    PowerAt { cm: 15.0, mu: 6.9845, sigma: 0.109 },
    PowerAt { cm: 30.0, mu: 6.9174, sigma: 0.122 },
    PowerAt { cm: 45.0, mu: 6.8232, sigma: 0.153 },
    PowerAt { cm: 60.0, mu: 6.8286, sigma: 0.142 },
    PowerAt { cm: 80.0, mu: 6.8286, sigma: 0.142 },
];

/// Range estimate (m) of a message from another robot whose equivalent distance is
/// `d_eq` (m), with the noise `noise`. Draws one standard normal from `rng`.
pub(super) fn noisy_range<R: Rng + ?Sized>(noise: RangeNoise, d_eq: f64, rng: &mut R) -> f64 {
    let z = crate::normal::standard_normal(rng);
    match noise {
        RangeNoise::Inverse { sigma } => d_eq * exp(sigma * z),
        RangeNoise::Measured => {
            let cm = d_eq * 100.0;
            let t = &MEASURED;
            let (mu, sd) = if cm >= t[t.len() - 1].cm {
                (t[t.len() - 1].mu, t[t.len() - 1].sigma)
            } else {
                let k = t.partition_point(|e| e.cm <= cm).max(1);
                let (a, b) = (t[k - 1], t[k]);
                let u = (cm - a.cm) / (b.cm - a.cm);
                (a.mu + u * (b.mu - a.mu), a.sigma + u * (b.sigma - a.sigma))
            };
            let power = exp(mu + sd * z);
            exp(9.06422 - 0.00565075 * power) / 100.0
        }
    }
}

/// Range estimate (m) of a robot's own returned signal that reads `d` (m) without
/// noise: log-normal with standard deviation `sigma` of ln(range). Draws one
/// standard normal from `rng`.
#[inline]
pub(super) fn own_range<R: Rng + ?Sized>(d: f64, sigma: f64, rng: &mut R) -> f64 {
    let z = crate::normal::standard_normal(rng);
    d * exp(sigma * z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn measured_model_median_is_about_right() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut v: Vec<f64> = (0..2001).map(|_| noisy_range(RangeNoise::Measured, 0.10, &mut rng)).collect();
        v.sort_by(f64::total_cmp);
        let med = v[1000];
        assert!((0.08..0.13).contains(&med), "median {med}");
        assert!(v[1700] > 0.2, "heavy tail: {}", v[1700]);
    }

    #[test]
    fn noiseless_models_read_the_distance() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        assert_eq!(noisy_range(RangeNoise::Inverse { sigma: 0.0 }, 0.37, &mut rng), 0.37);
        assert_eq!(own_range(0.085, 0.0, &mut rng), 0.085);
    }
}
