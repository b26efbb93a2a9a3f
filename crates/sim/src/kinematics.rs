//! Differential-drive kinematics, paper eq. (1)-(3), integrated exactly over a step.

use crate::geometry::Pose;
use crate::spec::BodyParams;

/// Eq. (2)-(3): body speeds from wheel angular speeds.
/// Returns `(v, omega)`: forward speed m/s and turn rate rad/s (CCW positive), with
/// `v_R = R_w omega_R`, `v_L = R_w omega_L`, `v = (v_R + v_L) / 2`, `omega = (v_R - v_L) / l`.
#[inline]
pub fn body_speeds(body: &BodyParams, left_rad_s: f64, right_rad_s: f64) -> (f64, f64) {
    let vr = body.wheel_radius_m * right_rad_s;
    let vl = body.wheel_radius_m * left_rad_s;
    (0.5 * (vr + vl), (vr - vl) / body.axle_m)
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
/// does not depend on how a duration is split into steps.
#[inline]
pub fn integrate(pose: Pose, v: f64, omega: f64, dt: f64) -> Pose {
    integrate_from(pose, pose.theta.sin_cos(), v, omega, dt)
}

/// [`integrate`] given `(sin, cos)` of the start heading (computed once per step
/// and shared with the sensors).
#[inline]
pub fn integrate_from(pose: Pose, (sin0, cos0): (f64, f64), v: f64, omega: f64, dt: f64) -> Pose {
    let th1 = pose.theta + omega * dt;
    let (x, y) = if (omega * dt).abs() < 1e-9 {
        // second-order expansion, exact to rounding for tiny turns
        let th_mid = pose.theta + 0.5 * omega * dt;
        (pose.x + v * dt * th_mid.cos(), pose.y + v * dt * th_mid.sin())
    } else {
        let k = v / omega;
        let (sin1, cos1) = th1.sin_cos();
        (pose.x + k * (sin1 - sin0), pose.y - k * (cos1 - cos0))
    };
    Pose { x, y, theta: wrap(th1) }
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
