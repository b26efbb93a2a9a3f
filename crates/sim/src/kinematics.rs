//! Differential-drive kinematics, paper eq. (1)-(3), integrated exactly over a step.
//!
//! The arithmetic is the controllers' own ([`wallfollow_control::kinematics`], over
//! libm): a follower's odometry and the simulated motion are one function, and the
//! motion does not depend on the platform's libm.

use crate::geometry::Pose;
use crate::spec::BodyParams;
use wallfollow_control::kinematics::{self as ck, BodySpeeds};

/// Eq. (2)-(3): body speeds from wheel angular speeds.
/// Returns `(v, omega)`: forward speed m/s and turn rate rad/s (CCW positive), with
/// `v = R_w (omega_R + omega_L) / 2`, `omega = R_w (omega_R - omega_L) / l`
/// ([`ck::body_speeds`]).
#[inline]
pub fn body_speeds(body: &BodyParams, left_rad_s: f64, right_rad_s: f64) -> (f64, f64) {
    let s = ck::body_speeds(body.wheel_radius_m, body.axle_m, left_rad_s, right_rad_s);
    (s.v_m_s, s.omega_rad_s)
}

/// Applies the robot's wheel limit, then its motor efficiency (paper section 3: real
/// motors differ), to a commanded wheel pair. Returns the wheel speeds that happen, rad/s.
#[inline]
pub fn actual_wheels(body: &BodyParams, gain: [f64; 2], left_rad_s: f64, right_rad_s: f64) -> (f64, f64) {
    let lim = body.max_wheel_rad_s;
    let l = if left_rad_s.is_finite() { left_rad_s.clamp(-lim, lim) } else { 0.0 };
    let r = if right_rad_s.is_finite() { right_rad_s.clamp(-lim, lim) } else { 0.0 };
    (l * gain[0], r * gain[1])
}

/// Eq. (1) integrated exactly for constant `v`, `omega` over `dt` (s): the robot runs
/// an arc of radius `v / omega` (a straight line when `omega = 0`), so the result
/// does not depend on how a duration is split into steps ([`ck::integrate`]).
#[inline]
pub fn integrate(pose: Pose, v: f64, omega: f64, dt: f64) -> Pose {
    from_ck(ck::integrate(to_ck(pose), BodySpeeds { v_m_s: v, omega_rad_s: omega }, dt))
}

/// [`integrate`] given `(sin, cos)` of the start heading (computed once per step
/// and shared with the sensors).
#[inline]
pub fn integrate_from(pose: Pose, sin_cos: (f64, f64), v: f64, omega: f64, dt: f64) -> Pose {
    from_ck(ck::integrate_from(to_ck(pose), sin_cos, BodySpeeds { v_m_s: v, omega_rad_s: omega }, dt))
}

/// [`integrate_from`], also returning `(sin, cos)` of the end heading when the
/// integration computed them (exactly those of the returned heading; see
/// [`ck::integrate_from_keeping`]): the next step's sensors start from them.
#[inline]
pub fn integrate_from_keeping(
    pose: Pose,
    sin_cos: (f64, f64),
    v: f64,
    omega: f64,
    dt: f64,
) -> (Pose, Option<(f64, f64)>) {
    let (end, kept) =
        ck::integrate_from_keeping(to_ck(pose), sin_cos, BodySpeeds { v_m_s: v, omega_rad_s: omega }, dt);
    (from_ck(end), kept)
}

#[inline]
fn to_ck(p: Pose) -> ck::Pose {
    ck::Pose { x: p.x, y: p.y, theta: p.theta }
}

#[inline]
fn from_ck(p: ck::Pose) -> Pose {
    Pose { x: p.x, y: p.y, theta: p.theta }
}

/// Wraps an angle to (-pi, pi].
#[inline]
pub fn wrap(a: f64) -> f64 {
    wallfollow_control::math::wrap_angle(a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    #[test]
    fn eq2_eq3() {
        let b = BodyParams::default();
        let (v, w) = body_speeds(&b, 2.0, 4.0);
        assert!((v - 0.0205 * 3.0).abs() < 1e-15);
        assert!((w - 0.0205 * 2.0 / 0.053).abs() < 1e-15);
    }

    #[test]
    fn quarter_circle_matches_closed_form() {
        // v = 0.1 m/s, omega = pi/2 rad/s for 1 s: quarter circle of radius 0.2/pi
        let p = integrate(Pose::new(0.0, 0.0, 0.0), 0.1, PI / 2.0, 1.0);
        let rad = 0.1 / (PI / 2.0);
        assert!((p.x - rad).abs() < 1e-12 && (p.y - rad).abs() < 1e-12 && (p.theta - PI / 2.0).abs() < 1e-12);
    }

    #[test]
    fn limit_then_gain() {
        let b = BodyParams::default();
        let (l, r) = actual_wheels(&b, [1.0, 0.9], 100.0, 1.0);
        assert_eq!(l, b.max_wheel_rad_s);
        assert!((r - 0.9).abs() < 1e-15);
        assert_eq!(actual_wheels(&b, [1.0, 1.0], f64::NAN, 1.0).0, 0.0);
    }

    proptest! {
        #[test]
        fn splitting_a_step_does_not_change_the_arc(v in -0.2..0.2f64, w in -8.0..8.0f64, n in 1usize..50) {
            let start = Pose::new(0.1, -0.2, 0.3);
            let one = integrate(start, v, w, 1.0);
            let mut p = start;
            for _ in 0..n { p = integrate(p, v, w, 1.0 / n as f64); }
            prop_assert!((p.x - one.x).abs() < 1e-9 && (p.y - one.y).abs() < 1e-9);
            prop_assert!(wrap(p.theta - one.theta).abs() < 1e-9);
        }
    }
}
