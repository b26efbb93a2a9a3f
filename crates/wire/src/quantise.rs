//! What a reading or a command loses on the way over the wire: each function is
//! the round trip a value takes between a simulated world and a controller that
//! drives a real (or the fake) e-puck2, built from this crate's own encoders and
//! decoders, so a simulation that applies them (`[media] wire = "epuck2"`) and the
//! fake robot behind a link quantise exactly alike (issue #17, "Sim and link agree
//! exactly").
//!
//! | value | world side | on the wire | controller side |
//! |---|---|---|---|
//! | R&B bearing | rad | i16, 1e-4 rad, truncated toward zero, in [-pi, pi] ([`rab::bearing_to_raw`]) | rad ([`rab::bearing_from_raw`]) |
//! | R&B range | m | u16 raw intensity ([`RangeCalibration::raw_from_range_m`]) | m ([`RangeCalibration::range_m`]) |
//! | R&B sender | id | u16 data register, saturating | id |
//! | R&B messages | in delivery order | the board's queue of [`rab::QUEUE_LEN`], newcomers dropped when full | the first [`rab::QUEUE_LEN`] |
//! | IR proximity | u16 | u16 LE in the sensor packet ([`SensorPacket`]) | u16 (lossless) |
//! | wheel speed | rad/s | i16 steps/s, rounded, clamped to +-1100 ([`WheelUnits::rad_s_to_steps_s`]) | rad/s ([`WheelUnits::steps_s_to_rad_s`]) |
//! | motor steps | f64 steps | i16 wrapping counter ([`step_counter`]) | i16 |
//!
//! The raw range saturates at both ends: a range beyond `K e^A / 100` = 7.50 m (the
//! default calibration's raw 0, "nothing heard") reads as 7.50 m, and one at or
//! below 0 as raw 65535 (about 0 m). In between one raw unit is a factor
//! `e^-B` = 1.0057 of range, so the round trip moves a range by at most about
//! 0.28 %.
//!
//! None of these functions is idempotent in general (a bearing of `raw * 1e-4`
//! rad may encode back to `raw - 1` by truncation): apply each once, where the
//! value crosses the wire.

use crate::rab::{self, RabMessage, RangeCalibration};
use crate::sensors::SensorPacket;
use crate::units::WheelUnits;

/// A bearing after the board's register: rad -> i16 in 1e-4 rad (signed,
/// normalised to [-pi, pi], truncated toward zero as the firmware's `(int)(angle *
/// 10000)`) -> rad. NaN or infinite gives 0.
pub fn bearing_rad(theta_rad: f64) -> f64 {
    rab::bearing_from_raw(rab::bearing_to_raw(theta_rad))
}

/// A range after the board's register: m -> raw intensity (`cal`'s inverse,
/// rounded, saturating at 0 and 65535) -> m (`cal`). Ranges beyond the raw 0's
/// (7.50 m with the default calibration) read as that range; NaN reads as it.
pub fn range_m(range_m: f64, cal: &RangeCalibration) -> f64 {
    cal.range_m(cal.raw_from_range_m(range_m))
}

/// A sender id after the 16-bit data register: ids above 65535 saturate at 65535
/// (what the fake robot sends for them).
pub fn sender(id: u32) -> u32 {
    u32::from(u16::try_from(id).unwrap_or(u16::MAX))
}

/// One R&B reading `(sender, range m, bearing rad)` as a controller behind a link
/// reads it: encoded into the board's registers ([`RabMessage::from_detection`],
/// [`RabMessage::to_registers`]) and decoded again ([`RabMessage::from_registers`],
/// [`RangeCalibration::range_m`]). Equal to ([`sender`], [`range_m`],
/// [`bearing_rad`]) of its parts.
pub fn rab_reading(sender_id: u32, range: f64, bearing: f64, cal: &RangeCalibration) -> (u32, f64, f64) {
    let data = u16::try_from(sender_id).unwrap_or(u16::MAX);
    let regs = RabMessage::from_detection(data, range, bearing, cal).to_registers();
    // register 0 is 1 (a message) in what `to_registers` writes
    let m = RabMessage::from_registers(&regs).unwrap_or_default();
    (u32::from(m.data), cal.range_m(m.range), m.bearing_rad())
}

/// How many of a period's R&B messages a link delivers: the board queues at most
/// [`rab::QUEUE_LEN`] and drops newcomers, so the first `min(n, 10)`.
pub fn rab_delivered(n: usize) -> usize {
    n.min(rab::QUEUE_LEN)
}

/// IR proximity values after the sensor packet (u16 little-endian each,
/// [`SensorPacket::encode_sercom`] and [`SensorPacket::decode`]): lossless, the
/// world's u16 values are what the firmware sends.
pub fn ir_raw(prox: [u16; 8]) -> [u16; 8] {
    let bytes = SensorPacket { prox, ..SensorPacket::default() }.encode_sercom();
    // a full-length packet always decodes
    SensorPacket::decode(&bytes).map_or(prox, |p| p.prox)
}

/// A wheel speed after the speed command: rad/s -> i16 steps/s (rounded, clamped
/// to +-`units.limit_steps_s`, NaN -> 0) -> rad/s. The firmware's own clamp
/// (`motor_set_speed`) is the same limit, so nothing more is lost.
pub fn wheel_rad_s(omega_rad_s: f64, units: &WheelUnits) -> f64 {
    units.steps_s_to_rad_s(units.rad_s_to_steps_s(omega_rad_s))
}

/// A motor step count as the sensor packet carries it: rounded to the nearest
/// integer (half away from zero) and wrapped to 16 bits (`Asercom2.c` sends the
/// low 16 bits of the firmware's counter). Non-finite gives 0.
pub fn step_counter(steps: f64) -> i16 {
    if !steps.is_finite() {
        return 0;
    }
    // saturating float -> int, then the two's-complement wrap the firmware's does
    (libm::round(steps) as i64) as i16
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    #[test]
    fn bearings_are_multiples_of_1e4_rad_and_signed() {
        for &(theta, raw) in &[(0.12349, 1234), (-0.12349, -1234), (-1.25, -12500), (-PI, -31415)] {
            let q = bearing_rad(theta);
            assert_eq!(q, f64::from(raw as i16) * 1e-4, "{theta}");
        }
        // negative bearings stay negative (the unsigned misreading would add 6.55 rad)
        assert!(bearing_rad(-0.5) < 0.0 && bearing_rad(-0.5) > -0.5 - 1e-4);
        // truncation toward zero: never farther from 0 than the input
        for k in -300..300 {
            let t = f64::from(k) * 0.01037;
            let q = bearing_rad(t);
            assert!(q.abs() <= t.abs() + 1e-12 && (t - q).abs() < 1e-4 + 1e-12, "{t} -> {q}");
        }
        // wrapped into [-pi, pi]
        assert!((bearing_rad(2.0 * PI - 0.5) + 0.5).abs() < 1e-4);
        assert_eq!(bearing_rad(f64::NAN), 0.0);
    }

    #[test]
    fn ranges_round_trip_through_the_raw_value_and_saturate() {
        let cal = RangeCalibration::default();
        for k in 1..200 {
            let r = f64::from(k) * 0.005;
            let q = range_m(r, &cal);
            assert!((q - r).abs() <= r * 0.003, "{r} -> {q}");
            // the result is exactly a calibrated raw value
            assert_eq!(q, cal.range_m(cal.raw_from_range_m(r)));
        }
        let far = cal.range_m(0);
        assert!((far - 7.495).abs() < 0.01, "{far}");
        assert_eq!(range_m(50.0, &cal), far);
        assert_eq!(range_m(f64::NAN, &cal), far);
        assert!(range_m(0.0, &cal) < 1e-100);
    }

    #[test]
    fn a_reading_through_the_registers_equals_its_parts() {
        let cal = RangeCalibration::default();
        for &(s, r, b) in &[(0u32, 0.3, -2.0), (1, 0.05, 1.0), (70_000, 0.8, -0.0001), (2, 0.1, 3.5)] {
            assert_eq!(rab_reading(s, r, b, &cal), (sender(s), range_m(r, &cal), bearing_rad(b)));
        }
        assert_eq!(sender(70_000), 65_535);
        assert_eq!(sender(3), 3);
        assert_eq!((rab_delivered(4), rab_delivered(10), rab_delivered(25)), (4, 10, 10));
    }

    #[test]
    fn ir_is_lossless() {
        let p = [0, 1, 150, 255, 256, 4095, 40_000, u16::MAX];
        assert_eq!(ir_raw(p), p);
    }

    #[test]
    fn wheel_speeds_are_whole_steps_and_clamped() {
        let u = WheelUnits::default();
        let per = 1000.0 / (2.0 * PI);
        // 0.1 m/s on 0.0205 m wheels: 776.4 steps/s -> 776
        let q = wheel_rad_s(0.1 / 0.0205, &u);
        assert!((q * per - 776.0).abs() < 1e-9, "{}", q * per);
        let q = wheel_rad_s(-0.1 / 0.0205, &u);
        assert!((q * per + 776.0).abs() < 1e-9);
        // clamped to the firmware's 1100 steps/s (6.91 rad/s)
        assert!((wheel_rad_s(50.0, &u) * per - 1100.0).abs() < 1e-9);
        assert!((wheel_rad_s(-50.0, &u) * per + 1100.0).abs() < 1e-9);
        assert_eq!(wheel_rad_s(f64::NAN, &u), 0.0);
        // a whole number of steps passes unchanged
        assert_eq!(u.rad_s_to_steps_s(wheel_rad_s(3.3, &u)), u.rad_s_to_steps_s(3.3));
    }

    #[test]
    fn step_counters_round_and_wrap() {
        assert_eq!(step_counter(10.5), 11);
        assert_eq!(step_counter(-10.5), -11);
        assert_eq!(step_counter(32_768.0), -32_768);
        assert_eq!(step_counter(65_537.2), 1);
        assert_eq!(step_counter(f64::NAN), 0);
    }
}
