//! Standard normal draws for every noise source (IR values, R&B bearing and range),
//! computed only with exact IEEE operations and [`crate::math`]'s libm functions, so
//! a seed gives the same noise on every machine (docs/model.md, "Across machines").
//!
//! The method is the ziggurat of Marsaglia and Tsang ("The Ziggurat Method for
//! Generating Random Variables", Journal of Statistical Software 5(8), 2000) with
//! 256 layers, in the floating-point form of Doornik ("An Improved Ziggurat Method
//! to Generate Normal Random Samples", 2005): one 64-bit draw gives the layer (its
//! low 8 bits) and a signed uniform (its high 53 bits), and about 99 % of the draws
//! are accepted at once with one multiplication and one comparison. The rare wedge
//! test calls `exp` and the tail beyond `R` (2.6e-4 of the draws) calls `ln`, both
//! libm's. The layer table is computed once, with the same libm functions.
//!
//! `rand_distr`'s `StandardNormal` uses the same method, but its `exp` and `ln` come
//! from the platform's C library whenever any crate of the build enables
//! `num-traits/std`: that is why the simulator has its own.

use crate::math::{exp, ln};
use rand::Rng;
use std::sync::OnceLock;

/// Number of layers.
const LAYERS: usize = 256;

/// Where the tail starts (the base layer's right edge) for 256 layers: Marsaglia and
/// Tsang (2000), section 2, r = 3.6541528853610088 (the nearest f64).
const R: f64 = 3.654_152_885_361_009;

/// The layers' x edges `x[0..=LAYERS]` (decreasing, `x[1] = R`, `x[LAYERS] = 0`;
/// `x[0]` is the width of a rectangle with the base layer's area) and `f(x)` at each.
struct Ziggurat {
    x: [f64; LAYERS + 1],
    f: [f64; LAYERS + 1],
}

/// The unnormalised density `exp(-x^2 / 2)`.
#[inline]
fn density(x: f64) -> f64 {
    exp(-0.5 * x * x)
}

impl Ziggurat {
    fn new() -> Self {
        // every layer has the base layer's area: the rectangle under f(R) plus the
        // tail, v = R f(R) + sqrt(pi/2) erfc(R / sqrt 2)
        let v =
            R * density(R) + (core::f64::consts::PI / 2.0).sqrt() * libm::erfc(R / core::f64::consts::SQRT_2);
        let mut x = [0.0; LAYERS + 1];
        x[0] = v / density(R);
        x[1] = R;
        for i in 1..LAYERS - 1 {
            // layer i spans f(x[i])..f(x[i+1]) over width x[i] with area v
            x[i + 1] = (-2.0 * ln(v / x[i] + density(x[i]))).sqrt();
        }
        x[LAYERS] = 0.0;
        let mut f = [0.0; LAYERS + 1];
        for (fi, xi) in f.iter_mut().zip(&x) {
            *fi = density(*xi);
        }
        f[0] = 0.0;
        Ziggurat { x, f }
    }
}

fn table() -> &'static Ziggurat {
    static TABLE: OnceLock<Ziggurat> = OnceLock::new();
    TABLE.get_or_init(Ziggurat::new)
}

/// 53 random bits as a float in `[0, 1)`.
#[inline]
fn unit(bits: u64) -> f64 {
    (bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// One standard normal draw (mean 0, standard deviation 1) from `rng`.
///
/// The common case (a draw inside its layer's rectangle) is inlined where it is
/// called; the rest of the method (the wedges and the tail) is a call of its own.
#[inline]
pub fn standard_normal<G: Rng + ?Sized>(rng: &mut G) -> f64 {
    draw(table(), rng)
}

/// `N` standard normal draws from `rng`, in order: the same as `N` calls of
/// [`standard_normal`], with the layer table looked up once.
#[inline]
pub fn standard_normals<const N: usize, G: Rng + ?Sized>(rng: &mut G) -> [f64; N] {
    let t = table();
    std::array::from_fn(|_| draw(t, rng))
}

/// [`standard_normal`] with its layer table.
#[inline]
fn draw<G: Rng + ?Sized>(t: &Ziggurat, rng: &mut G) -> f64 {
    let bits = rng.next_u64();
    let i = (bits & 0xff) as usize;
    let u = 2.0 * unit(bits) - 1.0;
    let x = u * t.x[i];
    if x.abs() < t.x[i + 1] {
        return x;
    }
    wedge_or_tail(t, rng, i, u, x)
}

/// The rest of [`standard_normal`] for a first draw (layer `i`, signed uniform `u`,
/// `x = u x[i]`) outside its layer's rectangle: the base layer's tail, or the wedge
/// test; a rejected draw starts again, as a loop of whole draws.
#[cold]
#[inline(never)]
fn wedge_or_tail<G: Rng + ?Sized>(t: &Ziggurat, rng: &mut G, i: usize, u: f64, x: f64) -> f64 {
    let (mut i, mut u, mut x) = (i, u, x);
    loop {
        if i == 0 {
            return tail(rng, u < 0.0);
        }
        let y = t.f[i] + unit(rng.next_u64()) * (t.f[i + 1] - t.f[i]);
        if y < density(x) {
            return x;
        }
        // a new draw, as the first
        let bits = rng.next_u64();
        i = (bits & 0xff) as usize;
        u = 2.0 * unit(bits) - 1.0;
        x = u * t.x[i];
        if x.abs() < t.x[i + 1] {
            return x;
        }
    }
}

/// A draw from the normal's tail beyond `R` (Marsaglia 1964, as in Marsaglia and
/// Tsang 2000): `R + a` with `a` exponential of rate `R`, accepted with the ratio of
/// the tail's density to that exponential's.
fn tail<G: Rng + ?Sized>(rng: &mut G, negative: bool) -> f64 {
    loop {
        // (0, 1]: ln never sees 0
        let u1 = 1.0 - unit(rng.next_u64());
        let u2 = 1.0 - unit(rng.next_u64());
        let a = -ln(u1) / R;
        let b = -ln(u2);
        if 2.0 * b >= a * a {
            return if negative { -(R + a) } else { R + a };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_layers_close_at_the_top() {
        let t = table();
        // the last computed layer, up to x = 0, has the same area as the others
        let v = t.x[0] * density(R);
        let top = t.x[LAYERS - 1] * (1.0 - t.f[LAYERS - 1]);
        assert!((top - v).abs() < 1e-9 * v, "top layer area {top} vs {v}");
        assert!(t.x.windows(2).skip(1).all(|w| w[0] > w[1]), "edges decrease");
    }

    #[test]
    fn draws_follow_the_standard_normal() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let n = 400_000;
        let (mut sum, mut sum2, mut tail) = (0.0, 0.0, 0usize);
        // 12 bins between -3 and 3, against the normal's CDF
        let edges: Vec<f64> = (0..=12).map(|k| -3.0 + 0.5 * k as f64).collect();
        let mut bins = [0usize; 12];
        for _ in 0..n {
            let z = standard_normal(&mut rng);
            assert!(z.is_finite());
            sum += z;
            sum2 += z * z;
            if z.abs() > R {
                tail += 1;
            }
            if let Some(k) = edges.windows(2).position(|w| z >= w[0] && z < w[1]) {
                bins[k] += 1;
            }
        }
        let mean = sum / n as f64;
        let var = sum2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.005, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "variance {var}");
        // P(|z| > R) = erfc(R / sqrt 2) = 2.58e-4: about 103 of 400k, sd about 10
        let expect = libm::erfc(R / core::f64::consts::SQRT_2) * n as f64;
        assert!((tail as f64 - expect).abs() < 5.0 * expect.sqrt(), "{tail} vs {expect}");
        let cdf = |x: f64| 0.5 * libm::erfc(-x / core::f64::consts::SQRT_2);
        let mut chi2 = 0.0;
        for (k, &b) in bins.iter().enumerate() {
            let e = (cdf(edges[k + 1]) - cdf(edges[k])) * n as f64;
            chi2 += (b as f64 - e).powi(2) / e;
        }
        // 12 bins: chi-square with about 12 degrees of freedom; 40 is far out (p < 1e-4)
        assert!(chi2 < 40.0, "chi-square {chi2} over {bins:?}");
    }

    /// The method as one loop of whole draws, with no part split off.
    fn one_loop<G: Rng + ?Sized>(rng: &mut G) -> f64 {
        let t = table();
        loop {
            let bits = rng.next_u64();
            let i = (bits & 0xff) as usize;
            let u = 2.0 * unit(bits) - 1.0;
            let x = u * t.x[i];
            if x.abs() < t.x[i + 1] {
                return x;
            }
            if i == 0 {
                return tail(rng, u < 0.0);
            }
            let y = t.f[i] + unit(rng.next_u64()) * (t.f[i + 1] - t.f[i]);
            if y < density(x) {
                return x;
            }
        }
    }

    /// Split into its inlined common case and its cold rest, the sampler draws what
    /// the one loop draws, bit for bit, from the same stream, one at a time or
    /// eight at a time, wedges and tails included (a million draws hold about 260
    /// from the tail and about 2,700 beyond 3 sigma).
    #[test]
    fn the_split_sampler_is_the_one_loop() {
        let (mut a, mut b) = (ChaCha8Rng::seed_from_u64(5), ChaCha8Rng::seed_from_u64(5));
        let mut slow = 0;
        for _ in 0..1_000_000 {
            let (x, y) = (standard_normal(&mut a), one_loop(&mut b));
            assert_eq!(x.to_bits(), y.to_bits());
            slow += usize::from(x.abs() >= 3.0);
        }
        assert_eq!(a.next_u64(), b.next_u64(), "the streams end in the same place");
        // and eight at a time
        for _ in 0..100_000 {
            let x: [f64; 8] = standard_normals(&mut a);
            let y: [f64; 8] = std::array::from_fn(|_| one_loop(&mut b));
            assert_eq!(x.map(f64::to_bits), y.map(f64::to_bits));
        }
        assert_eq!(a.next_u64(), b.next_u64());
        assert!(slow > 1000, "{slow} draws beyond 3 sigma");
    }

    #[test]
    fn a_seed_gives_the_same_draws() {
        let a: Vec<f64> =
            (0..1000).scan(ChaCha8Rng::seed_from_u64(3), |r, _| Some(standard_normal(r))).collect();
        let b: Vec<f64> =
            (0..1000).scan(ChaCha8Rng::seed_from_u64(3), |r, _| Some(standard_normal(r))).collect();
        assert_eq!(a, b);
    }
}
