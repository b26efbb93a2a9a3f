//! Wheel speeds: the controllers' rad/s (or m/s at the rim) <-> the firmware's
//! motor steps per second.
//!
//! One wheel revolution is [`STEPS_PER_REV`] = 1000 steps (a 20-step motor behind a
//! 50:1 gear, e-puck.org), so 1 rad/s is 1000 / (2 pi) = 159.15 steps/s. The e-puck2
//! firmware clamps every speed it is given to +-[`FIRMWARE_SPEED_LIMIT_STEPS_S`] =
//! 1100 steps/s: e-puck2_main-processor `src/motors.h` (`MOTOR_SPEED_LIMIT 1100 //
//! [step/s]`) and `src/motors.c` (`motor_set_speed`: `if (speed > MOTOR_SPEED_LIMIT)
//! speed = MOTOR_SPEED_LIMIT; else if (speed < -MOTOR_SPEED_LIMIT) ...`). Webots'
//! e-puck remote-control plugin clamps at 1000 (the e-puck1's limit, which is also
//! the simulated robot's, `wallfollow_control::epuck::MAX_WHEEL_RAD_S`); the limit
//! is a field of [`WheelUnits`] for who wants that one.

use wallfollow_control::epuck;

/// Steps per wheel revolution (e-puck.org; `wallfollow_control::epuck`).
pub const STEPS_PER_REV: f64 = epuck::STEPS_PER_REV;

/// The e-puck2 firmware's speed clamp, steps/s (`src/motors.h` `MOTOR_SPEED_LIMIT`).
pub const FIRMWARE_SPEED_LIMIT_STEPS_S: i16 = 1100;

/// Conversion between wheel speeds and steps/s for one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelUnits {
    /// Wheel radius, m (eq. (3)'s `R_w`).
    pub wheel_radius_m: f64,
    /// Steps per wheel revolution.
    pub steps_per_rev: f64,
    /// The clamp applied to every speed sent, steps/s (positive).
    pub limit_steps_s: i16,
}

impl Default for WheelUnits {
    /// The e-puck's 0.0205 m wheels, 1000 steps per revolution, the e-puck2
    /// firmware's 1100 steps/s clamp.
    fn default() -> Self {
        Self {
            wheel_radius_m: epuck::WHEEL_RADIUS_M,
            steps_per_rev: STEPS_PER_REV,
            limit_steps_s: FIRMWARE_SPEED_LIMIT_STEPS_S,
        }
    }
}

impl WheelUnits {
    /// Steps/s per rad/s.
    fn steps_per_rad(&self) -> f64 {
        self.steps_per_rev / (2.0 * core::f64::consts::PI)
    }

    /// A wheel angular speed, rad/s, as the steps/s to send: rounded to the nearest
    /// integer and clamped to +-`limit_steps_s`. NaN sends 0 (stop).
    pub fn rad_s_to_steps_s(&self, omega_rad_s: f64) -> i16 {
        self.clamp_steps(omega_rad_s * self.steps_per_rad())
    }

    /// Steps/s back to rad/s (no clamp).
    pub fn steps_s_to_rad_s(&self, steps_s: i16) -> f64 {
        f64::from(steps_s) / self.steps_per_rad()
    }

    /// A wheel rim speed, m/s, as steps/s (rounded, clamped; NaN -> 0).
    pub fn m_s_to_steps_s(&self, v_m_s: f64) -> i16 {
        self.rad_s_to_steps_s(v_m_s / self.wheel_radius_m)
    }

    /// Steps/s back to the rim speed, m/s.
    pub fn steps_s_to_m_s(&self, steps_s: i16) -> f64 {
        self.steps_s_to_rad_s(steps_s) * self.wheel_radius_m
    }

    /// Distance a wheel rolls for `steps` motor steps, m (odometry).
    pub fn steps_to_m(&self, steps: i64) -> f64 {
        steps as f64 * 2.0 * core::f64::consts::PI * self.wheel_radius_m / self.steps_per_rev
    }

    /// Rounds and clamps a speed already in steps/s.
    pub fn clamp_steps(&self, steps_s: f64) -> i16 {
        if steps_s.is_nan() {
            return 0;
        }
        let lim = f64::from(self.limit_steps_s.unsigned_abs().min(i16::MAX as u16));
        // In range after the clamp, so the cast is exact.
        libm::round(steps_s.clamp(-lim, lim)) as i16
    }
}

/// The difference between two readings of a wrapping 16-bit step counter, steps.
/// The firmware's counters are `int32` internally but go out as 16 bits
/// (`Asercom2.c`, `run_asercom2`, case `0x8` "Read encoders": `n & 0xff`, `n >> 8`),
/// so they wrap every 65536 steps (about 65 wheel revolutions, 8.4 m): take the
/// shortest way round.
pub fn step_delta(previous: i16, current: i16) -> i16 {
    current.wrapping_sub(previous)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_revolution_a_second_is_1000_steps() {
        let u = WheelUnits::default();
        assert_eq!(u.rad_s_to_steps_s(2.0 * core::f64::consts::PI), 1000);
        assert_eq!(u.rad_s_to_steps_s(-2.0 * core::f64::consts::PI), -1000);
        assert!((u.steps_s_to_rad_s(1000) - 2.0 * core::f64::consts::PI).abs() < 1e-12);
    }

    #[test]
    fn clamped_to_the_firmware_limit_and_nan_stops() {
        let u = WheelUnits::default();
        assert_eq!(u.rad_s_to_steps_s(100.0), 1100);
        assert_eq!(u.rad_s_to_steps_s(-100.0), -1100);
        assert_eq!(u.rad_s_to_steps_s(f64::INFINITY), 1100);
        assert_eq!(u.rad_s_to_steps_s(f64::NAN), 0);
        let webots = WheelUnits { limit_steps_s: 1000, ..u };
        assert_eq!(webots.rad_s_to_steps_s(7.0), 1000);
    }

    #[test]
    fn rim_speed_and_odometry() {
        let u = WheelUnits::default();
        // 0.1 m/s on 0.0205 m wheels: 4.878 rad/s, 776.4 steps/s.
        assert_eq!(u.m_s_to_steps_s(0.1), 776);
        let one_rev = u.steps_to_m(1000);
        assert!((one_rev - 2.0 * core::f64::consts::PI * 0.0205).abs() < 1e-12);
        assert!((u.steps_s_to_m_s(1000) - one_rev).abs() < 1e-12);
    }

    #[test]
    fn step_counter_wraps() {
        assert_eq!(step_delta(32_000, -32_000), 1536);
        assert_eq!(step_delta(-32_000, 32_000), -1536);
        assert_eq!(step_delta(5, 3), -2);
    }
}
