//! Differential-drive kinematics, paper eq. (1)-(3), integrated exactly over a step,
//! and the dead reckoning (odometry) a follower does with it. The simulator moves its
//! robots with the same functions (`wallfollow_sim::kinematics`), so a follower that
//! dead-reckons its own commands on a robot with ideal motors knows its pose exactly.
//!
//! All math goes through [`libm`] (module [`crate::math`]): the same inputs give the
//! same bits on every machine.

use crate::math::{atan2, cos, sin, sqrt, wrap_angle};

/// A pose in the plane: position m, heading rad (CCW from the frame's x axis).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad.
    pub theta: f64,
}

/// A follower's pose in its own odometry frame: where it started is the origin, its
/// start heading the x axis; kept by dead reckoning ([`Pose::advance`]).
pub type OdomPose = Pose;

/// Body speeds of a differential-drive robot.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodySpeeds {
    /// Forward speed `v`, m/s.
    pub v_m_s: f64,
    /// Turn rate `omega`, rad/s, CCW positive.
    pub omega_rad_s: f64,
}

/// Eq. (2)-(3): body speeds from wheel angular speeds `left_rad_s`, `right_rad_s` on
/// wheels of radius `wheel_radius_m` (`R_w`) and an axle of `axle_m` (`l`):
/// `v = R_w (omega_R + omega_L) / 2`, `omega = R_w (omega_R - omega_L) / l`.
#[inline]
pub fn body_speeds(wheel_radius_m: f64, axle_m: f64, left_rad_s: f64, right_rad_s: f64) -> BodySpeeds {
    BodySpeeds {
        v_m_s: 0.5 * wheel_radius_m * (left_rad_s + right_rad_s),
        omega_rad_s: wheel_radius_m * (right_rad_s - left_rad_s) / axle_m,
    }
}

/// Eq. (1) integrated exactly for constant body speeds over `dt` s: the robot runs an
/// arc of radius `v / omega` (a straight line when `omega = 0`), so the result does not
/// depend on how a duration is split into steps.
#[inline]
pub fn integrate(pose: Pose, speeds: BodySpeeds, dt: f64) -> Pose {
    integrate_from(pose, (sin(pose.theta), cos(pose.theta)), speeds, dt)
}

/// [`integrate`] given `(sin, cos)` of the start heading (a simulator computes them
/// once per step and shares them with its sensors).
#[inline]
pub fn integrate_from(pose: Pose, sin_cos: (f64, f64), speeds: BodySpeeds, dt: f64) -> Pose {
    integrate_from_keeping(pose, sin_cos, speeds, dt).0
}

/// [`integrate_from`], also returning `(sin, cos)` of the end heading when it
/// computed them on the way and they are those of the heading it returns (the
/// heading needed no wrapping): exactly `(sin(theta), cos(theta))` of the end
/// pose, so a simulator can reuse them in the next step instead of computing them
/// again. `None` otherwise.
#[inline]
pub fn integrate_from_keeping(
    pose: Pose,
    (sin0, cos0): (f64, f64),
    speeds: BodySpeeds,
    dt: f64,
) -> (Pose, Option<(f64, f64)>) {
    let BodySpeeds { v_m_s: v, omega_rad_s: w } = speeds;
    let th1 = pose.theta + w * dt;
    let theta = wrap_angle(th1);
    if (w * dt).abs() < 1e-9 {
        // second-order expansion, exact to rounding for tiny turns
        let mid = pose.theta + 0.5 * w * dt;
        return (Pose { x: pose.x + v * dt * cos(mid), y: pose.y + v * dt * sin(mid), theta }, None);
    }
    let k = v / w;
    let (s1, c1) = (sin(th1), cos(th1));
    let end = Pose { x: pose.x + k * (s1 - sin0), y: pose.y - k * (c1 - cos0), theta };
    (end, (theta.to_bits() == th1.to_bits()).then_some((s1, c1)))
}

impl Pose {
    /// Dead-reckons one period of wheel speeds `left`, `right` (rad/s) for `dt` s on
    /// wheels of radius `wheel_radius_m` and axle `axle_m` ([`body_speeds`], then
    /// [`integrate`]).
    pub fn advance(&mut self, left: f64, right: f64, dt: f64, wheel_radius_m: f64, axle_m: f64) {
        *self = integrate(*self, body_speeds(wheel_radius_m, axle_m, left, right), dt);
    }

    /// A point at `bearing` (rad, from the heading) and `range` (m) from this pose.
    pub fn point_at(&self, bearing: f64, range: f64) -> (f64, f64) {
        let a = self.theta + bearing;
        (self.x + range * cos(a), self.y + range * sin(a))
    }

    /// Bearing (rad, from the heading) and range (m) of a point from this pose.
    pub fn polar_of(&self, p: (f64, f64)) -> (f64, f64) {
        let (dx, dy) = (p.0 - self.x, p.1 - self.y);
        (wrap_angle(atan2(dy, dx) - self.theta), sqrt(dx * dx + dy * dy))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{FRAC_PI_2, PI};

    /// What `integrate_from_keeping` keeps is exactly the end heading's sine and
    /// cosine, and its pose is `integrate_from`'s, bit for bit.
    #[test]
    fn the_kept_sin_cos_are_the_end_headings() {
        let mut kept = 0;
        for k in 0..400 {
            let theta = -3.2 + k as f64 * 0.016;
            let pose = Pose { x: 0.1, y: -0.2, theta };
            for w in [-3.7, -0.4, 0.0, 1e-12, 0.9, 3.7] {
                let s = BodySpeeds { v_m_s: 0.07, omega_rad_s: w };
                let sc = (sin(wrap_angle(theta)), cos(wrap_angle(theta)));
                let (end, got) = integrate_from_keeping(pose, sc, s, 0.1);
                let plain = integrate_from(pose, sc, s, 0.1);
                assert_eq!((end.x.to_bits(), end.y.to_bits()), (plain.x.to_bits(), plain.y.to_bits()));
                assert_eq!(end.theta.to_bits(), plain.theta.to_bits());
                if let Some((sn, cs)) = got {
                    assert_eq!(
                        (sn.to_bits(), cs.to_bits()),
                        (sin(end.theta).to_bits(), cos(end.theta).to_bits())
                    );
                    kept += 1;
                }
            }
        }
        assert!(kept > 1000, "{kept}");
    }

    #[test]
    fn eq2_eq3() {
        let s = body_speeds(0.0205, 0.053, 2.0, 4.0);
        assert!((s.v_m_s - 0.0205 * 3.0).abs() < 1e-15);
        assert!((s.omega_rad_s - 0.0205 * 2.0 / 0.053).abs() < 1e-15);
    }

    #[test]
    fn odometry_quarter_circle() {
        let mut p = OdomPose::default();
        // wheels giving v = 0.1, w = pi/2 for 1 s on R_w = 0.02, l = 0.05
        let (v, w) = (0.1, FRAC_PI_2);
        let (l, r) = ((v - w * 0.025) / 0.02, (v + w * 0.025) / 0.02);
        p.advance(l, r, 1.0, 0.02, 0.05);
        let rad = v / w;
        assert!((p.x - rad).abs() < 1e-12 && (p.y - rad).abs() < 1e-12);
        assert!((p.theta - FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn splitting_a_step_does_not_change_the_arc() {
        let start = Pose { x: 0.1, y: -0.2, theta: 0.3 };
        for &(v, w) in &[(0.1, 2.0), (-0.15, -7.0), (0.08, 0.0), (0.0, 3.0), (0.2, 1e-12)] {
            let s = BodySpeeds { v_m_s: v, omega_rad_s: w };
            let one = integrate(start, s, 1.0);
            for n in [2usize, 7, 40] {
                let mut p = start;
                for _ in 0..n {
                    p = integrate(p, s, 1.0 / n as f64);
                }
                assert!((p.x - one.x).abs() < 1e-9 && (p.y - one.y).abs() < 1e-9, "{v} {w} {n}");
                assert!(wrap_angle(p.theta - one.theta).abs() < 1e-9);
            }
        }
        // the heading stays wrapped
        let p = integrate(start, BodySpeeds { v_m_s: 0.0, omega_rad_s: PI }, 3.0);
        assert!(p.theta > -PI && p.theta <= PI);
    }

    #[test]
    fn polar_of_inverts_point_at() {
        let me = Pose { x: 0.3, y: -0.1, theta: 2.5 };
        let q = me.point_at(-0.7, 0.12);
        let (b, r) = me.polar_of(q);
        assert!((b + 0.7).abs() < 1e-12 && (r - 0.12).abs() < 1e-12);
    }
}
