//! The floor of the range & bearing medium's cost with its outputs unchanged: the
//! work every received message needs whatever the geometry, timed alone.
//!
//! A delivered copy of the ideal model (`wallfollow_sim::rab`, `reception.rs` and
//! `range.rs`) needs, to the last bit of its detection: a standard normal and an
//! exponential for its range (`d exp(sigma z)`), an arctangent for its true
//! bearing and a second standard normal for the bearing noise, then at delivery
//! one uniform draw for its loss and one for its place in the random order. The
//! loop below makes exactly those calls, with the medium's functions and random
//! generator, for receptions of a given size; a faster medium with the same
//! outputs must still do all of it, so its cost per message times the messages a
//! robot receives is a lower bound on what the medium adds to a step.

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Instant;
use wallfollow_sim::math::{atan2, exp, wrap_angle};
use wallfollow_sim::normal::standard_normal;
use wallfollow_sim::{RabParams, RangeNoise};

/// One received message as the loop keeps it: range estimate, m; bearing, rad;
/// true bearing, rad.
#[derive(Debug, Clone, Copy, Default)]
struct Message {
    range_m: f64,
    bearing_rad: f64,
    true_bearing_rad: f64,
}

/// The medium's default noise: sigma of ln(range), bearing sigma (rad), loss
/// probability (`RabParams::default()`, the swarm benchmark's).
fn default_noise() -> (f64, f64, f64) {
    let p = RabParams::default();
    let sigma = match p.range_noise {
        RangeNoise::Inverse { sigma } => sigma,
        // the measured model draws the same one normal (and two exponentials)
        RangeNoise::Measured => 0.3,
    };
    (sigma, p.bearing_noise_rad, p.loss_probability)
}

/// The per-message work of one reception of `at.len()` messages from the points
/// `at` (receiver frame, m): noise, bearing, loss and delivery order, with the
/// medium's default noise ([`default_noise`]).
fn reception<R: Rng>(at: &[(f64, f64)], rng: &mut R, out: &mut Vec<Message>) {
    let (range_sigma, bearing_sigma, loss) = default_noise();
    out.clear();
    for &(x, y) in at {
        let d = (x * x + y * y).sqrt();
        let range_m = d * exp(range_sigma * standard_normal(rng));
        let true_bearing_rad = atan2(y, x);
        let bearing_rad = wrap_angle(true_bearing_rad + standard_normal(rng) * bearing_sigma);
        out.push(Message { range_m, bearing_rad, true_bearing_rad });
    }
    out.retain(|_| rng.random::<f64>() >= loss);
    for i in (1..out.len()).rev() {
        let j = rng.random_range(0..=i);
        out.swap(i, j);
    }
}

/// The messages a robot is sent, before losses, when it receives `received`.
pub fn sent_of_received(received: f64) -> f64 {
    received / (1.0 - default_noise().2).max(1e-9)
}

/// Median wall time, ns, of the per-message work of `per_reception` messages per
/// reception (rounded up to at least 1), over `runs` timed loops of about
/// 2 million messages each (messages as received, before losses).
pub fn per_message_ns(per_reception: f64, runs: usize) -> f64 {
    per_message_ns_over(per_reception, runs, 2_000_000)
}

/// [`per_message_ns`] over loops of about `total` messages.
fn per_message_ns_over(per_reception: f64, runs: usize, total: usize) -> f64 {
    let k = (per_reception.round() as usize).max(1);
    // senders spread over every direction and the medium's range (0.8 m)
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let points: Vec<(f64, f64)> = (0..4096)
        .map(|_| {
            let a = rng.random::<f64>() * std::f64::consts::TAU;
            let r = 0.05 + 0.75 * rng.random::<f64>();
            (r * a.cos(), r * a.sin())
        })
        .collect();
    let receptions = (total / k).max(1);
    let mut out = Vec::with_capacity(k);
    let mut times = Vec::with_capacity(runs.max(1));
    for run in 0..runs.max(1) {
        let mut rng = ChaCha8Rng::seed_from_u64(run as u64);
        let mut sum = 0.0;
        let start = Instant::now();
        for i in 0..receptions {
            let from = (i * k) % (points.len() - k);
            reception(black_box(&points[from..from + k]), &mut rng, &mut out);
            sum += out.iter().map(|m| m.range_m + m.bearing_rad + m.true_bearing_rad).sum::<f64>();
        }
        let s = start.elapsed().as_secs_f64();
        black_box(sum);
        times.push(s * 1e9 / (receptions * k) as f64);
    }
    crate::stats::median(&times)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reception_keeps_about_all_but_the_lost_and_every_value_is_finite() {
        let at: Vec<(f64, f64)> = (0..2000).map(|i| (0.1 + i as f64 * 1e-4, 0.3 - i as f64 * 3e-4)).collect();
        let mut out = Vec::new();
        reception(&at, &mut ChaCha8Rng::seed_from_u64(1), &mut out);
        // 5 % lost: about 100 of 2000, sd about 10
        assert!((1850..1950).contains(&out.len()), "{}", out.len());
        assert!(out.iter().all(|m| m.range_m > 0.0 && m.bearing_rad.abs() <= std::f64::consts::PI));
        // shuffled: the true bearings are no longer in order
        assert!(out.windows(2).any(|w| w[0].true_bearing_rad < w[1].true_bearing_rad));
        assert!(out.windows(2).any(|w| w[0].true_bearing_rad > w[1].true_bearing_rad));
    }

    #[test]
    fn the_floor_is_a_positive_time() {
        let ns = per_message_ns_over(18.0, 1, 20_000);
        assert!(ns.is_finite() && ns > 0.0, "{ns}");
    }
}
