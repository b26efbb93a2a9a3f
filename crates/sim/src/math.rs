//! The simulator's transcendental functions, all from one deterministic library:
//! [`libm`] (a pure-Rust port of musl's math), the library the controllers use
//! through [`wallfollow_control::math`]. Std's `sin`, `cos`, `atan2`, `exp` call
//! the platform's C library, whose last bits differ between libcs (glibc, musl,
//! macOS); these do not.
//!
//! The noise (standard normal draws) is the simulator's own ziggurat over these
//! same libm functions ([`crate::normal`]), not `rand_distr`'s, whose `exp` and
//! `ln` come from the platform's C library as soon as any crate of the build
//! enables `num-traits/std`.
//!
//! `f64::sqrt`, `abs`, `floor`, `ceil`, `min`, `max` and the four operations are
//! not here: IEEE 754 defines them exactly (correctly rounded), on every platform.

pub use wallfollow_control::math::{atan2, cos, exp, ln, sin, sin_cos, wrap_angle};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn these_are_libm_values() {
        for k in -40..40 {
            let x = k as f64 * 0.173;
            assert_eq!(sin_cos(x), (libm::sin(x), libm::cos(x)));
            assert_eq!(exp(x).to_bits(), libm::exp(x).to_bits());
            assert_eq!(atan2(x, 0.3).to_bits(), libm::atan2(x, 0.3).to_bits());
        }
        // a few values every correct exp gives to the last bit
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
    }
}
