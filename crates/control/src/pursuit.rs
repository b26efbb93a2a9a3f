//! The paper's follower: moving-target pursuit, eq. (8)-(9) (section 3.1), with the
//! obstacle avoidance of Fig. 3 (section 3.2, [`crate::avoid`]) and the mirror-target
//! filter of section 4.4 ([`crate::follower`]).
//!
//! # Signs
//! `phi_f` is the bearing of the target (CCW positive). Eq. (8) gives
//! `omega_fR - omega_fL = -2 omega_f_phi`, a counter-clockwise turn when positive, so
//! facing a target on the left (`phi_f > 0`) needs `omega_f_phi < 0`: we use
//! `omega_f_phi = -(k_p_phi phi_f + k_d_phi dphi_f/dt)`. The distance term
//! `omega_fd = k_p_d (d - D) + k_d_d d(d)/dt` drives forward when too far and
//! backward when too close.
//!
//! # Beyond the paper
//! With [`MirrorFilter::Gated`] the follower tracks the target with a Kalman filter
//! in its odometry frame and rejects detections where a mirror image of the target
//! must appear ([`crate::target_tracker`]); it then steers on the filtered estimate
//! and coasts on the prediction when only a mirror is received.

use crate::avoid::{obstacle, turn_away};
use crate::follower::{FollowerCore, FollowerParams, MirrorFilter, Sighting, select_target};
use crate::kinematics::OdomPose;
use crate::math::wrap_angle;
use crate::target_tracker::TargetTracker;
use crate::{Controller, Decision, Mode, Readings};

/// Parameters of the pursuit follower. Defaults reproduce the paper's experiment
/// (section 4.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PursuitParams {
    /// Target, spacing `D`, mirror filter, avoidance, lost target, drive.
    pub follower: FollowerParams,
    /// `k_p` of the angle term `omega_f_phi`, wheel rad/s per rad (default 5).
    pub kp_phi: f64,
    /// Derivative gain of the angle term, wheel rad/s per rad/s (default 0).
    pub kd_phi: f64,
    /// `k_p` of the distance term `omega_fd`, wheel rad/s per m (default 150).
    pub kp_d: f64,
    /// Derivative gain of the distance term, wheel rad/s per m/s (default 0).
    pub kd_d: f64,
}

impl Default for PursuitParams {
    fn default() -> Self {
        PursuitParams {
            follower: FollowerParams::default(),
            kp_phi: 5.0,
            kd_phi: 0.0,
            kp_d: 150.0,
            kd_d: 0.0,
        }
    }
}

/// A target sample eq. (8)-(9)'s derivative terms difference against.
#[derive(Debug, Clone, Copy)]
struct PursuitSample {
    /// Bearing `phi_f`, rad.
    phi_f: f64,
    /// Distance error `d - D`, m.
    e_d: f64,
}

/// The follower of eq. (8)-(9) with Fig. 3 avoidance.
#[derive(Debug, Clone)]
pub struct PursuitFollower {
    params: PursuitParams,
    core: FollowerCore,
    /// the previous target sample, for the derivatives
    last: Option<PursuitSample>,
}

impl PursuitFollower {
    /// A follower with the given parameters.
    pub fn new(params: PursuitParams) -> Self {
        PursuitFollower { params, core: FollowerCore::new(params.follower), last: None }
    }

    /// The parameters.
    pub fn params(&self) -> &PursuitParams {
        &self.params
    }

    /// The follower's own pose by dead reckoning (its odometry frame).
    pub fn odometry(&self) -> OdomPose {
        self.core.odom
    }

    /// The target tracker (its estimate is in the odometry frame; used with
    /// [`MirrorFilter::Gated`]).
    pub fn tracker(&self) -> &TargetTracker {
        &self.core.tracker
    }

    /// Eq. (8)-(9) for a target at bearing `phi_f` (rad) and range `d` (m): wheel
    /// speeds (left, right), rad/s, before the limit. `elapsed_s` is the time since
    /// the previous target sample.
    fn pursuit_wheels(&mut self, phi_f: f64, d: f64, elapsed_s: f64) -> (f64, f64) {
        let p = &self.params;
        let e_d = d - p.follower.distance_m;
        let (dphi, dd) = match self.last {
            Some(PursuitSample { phi_f: lp, e_d: ld }) if elapsed_s > 0.0 => {
                (wrap_angle(phi_f - lp) / elapsed_s, (e_d - ld) / elapsed_s)
            }
            _ => (0.0, 0.0),
        };
        self.last = Some(PursuitSample { phi_f, e_d });
        let omega_f_phi = -(p.kp_phi * phi_f + p.kd_phi * dphi);
        let omega_fd = p.kp_d * e_d + p.kd_d * dd;
        // eq. (8) with eq. (9): omega'_f_phi = -omega_f_phi
        (omega_f_phi + omega_fd, -omega_f_phi + omega_fd)
    }

    /// This period's sighting of the target.
    fn observe(&mut self, readings: &Readings<'_>) -> Option<Sighting> {
        let f = &self.params.follower;
        match f.mirror_filter {
            MirrorFilter::None | MirrorFilter::Farther => select_target(f.mirror_filter, f.target, readings)
                .map(|i| {
                    let d = readings.rab[i];
                    let position = self.core.odom.point_at(d.bearing_rad, d.range_m);
                    Sighting { bearing_rad: d.bearing_rad, range_m: d.range_m, position, used: Some(i) }
                }),
            MirrorFilter::Gated => self.core.observe_gated(readings),
        }
    }

    fn decide(&mut self, readings: &Readings<'_>, seen: Option<Sighting>, elapsed: f64) -> Decision {
        let f = self.params.follower;
        if let Some(a) = obstacle(&readings.ir_raw, f.avoid.ir_threshold) {
            self.last = None;
            self.core.last_command = None;
            return Decision {
                wheels: turn_away(a, f.avoid.forward_rad_s, f.avoid.turn_rad_s, f.max_wheel_rad_s),
                mode: Mode::Avoiding,
                steered_to: None,
            };
        }
        match seen {
            Some(s) => {
                let (l, r) = self.pursuit_wheels(s.bearing_rad, s.range_m, elapsed);
                self.core.tracking(l, r, s.used)
            }
            None => {
                if let Some(wheels) = self.core.holding() {
                    return Decision { wheels, mode: Mode::TargetLost, steered_to: None };
                }
                self.last = None;
                self.core.search()
            }
        }
    }
}

impl Controller for PursuitFollower {
    fn step(&mut self, readings: &Readings<'_>) -> Decision {
        self.core.advance_odometry(readings.dt_s);
        let seen = self.observe(readings);
        let elapsed = readings.dt_s + self.core.missing_s;
        // a restarted track needs nothing here (a path follower forgets its trail)
        self.core.tracker.take_restarted();
        self.core.note(seen.as_ref(), readings.dt_s);
        let decision = self.decide(readings, seen, elapsed);
        self.core.applied = decision.wheels;
        decision
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{RabReading, RobotId};

    fn readings<'a>(rab: &'a [RabReading], ir: [u16; 8]) -> Readings<'a> {
        Readings { dt_s: 0.032, ir_raw: ir, rab, self_id: 1 }
    }

    fn det(b: f64, r: f64, s: RobotId) -> RabReading {
        RabReading { bearing_rad: b, range_m: r, sender: s }
    }

    #[test]
    fn faces_target_on_the_left() {
        let mut t = PursuitFollower::new(PursuitParams::default());
        let rab = [det(0.5, 0.10, 0)];
        let d = t.step(&readings(&rab, [0; 8]));
        assert_eq!(d.mode, Mode::Tracking);
        assert!(d.wheels.right_rad_s > d.wheels.left_rad_s);
    }

    #[test]
    fn holds_distance() {
        let mut t = PursuitFollower::new(PursuitParams::default());
        let far = [det(0.0, 0.15, 0)];
        let w = t.step(&readings(&far, [0; 8])).wheels;
        assert!(w.left_rad_s > 0.0 && (w.left_rad_s - w.right_rad_s).abs() < 1e-12);
        let mut t = PursuitFollower::new(PursuitParams::default());
        let near = [det(0.0, 0.05, 0)];
        assert!(t.step(&readings(&near, [0; 8])).wheels.left_rad_s < 0.0);
    }

    #[test]
    fn fig3_avoidance_turns_away() {
        let mut t = PursuitFollower::new(PursuitParams::default());
        let rab = [det(0.0, 0.15, 0)];
        let mut ir = [50; 8];
        ir[1] = 400; // obstacle front-right
        let d = t.step(&readings(&rab, ir));
        assert_eq!(d.mode, Mode::Avoiding);
        assert!(d.wheels.right_rad_s > d.wheels.left_rad_s, "turns left");
        let mut ir = [50; 8];
        ir[6] = 400;
        let d = t.step(&readings(&rab, ir));
        assert!(d.wheels.right_rad_s < d.wheels.left_rad_s, "turns right");
        // exactly at the threshold is not an obstacle
        let d = t.step(&readings(&rab, [150; 8]));
        assert_eq!(d.mode, Mode::Tracking);
    }

    #[test]
    fn lost_target_turns_toward_last_bearing() {
        let mut t = PursuitFollower::new(PursuitParams::default());
        let rab = [det(-0.4, 0.12, 0)];
        let tracked = t.step(&readings(&rab, [0; 8])).wheels;
        // a lost packet: keep going
        let d = t.step(&readings(&[], [0; 8]));
        assert_eq!((d.mode, d.wheels), (Mode::TargetLost, tracked));
        for _ in 0..20 {
            t.step(&readings(&[], [0; 8]));
        }
        let d = t.step(&readings(&[], [0; 8]));
        assert_eq!(d.mode, Mode::TargetLost);
        assert!(d.wheels.left_rad_s > d.wheels.right_rad_s, "turns right, where it was");
        assert_eq!(d.wheels.left_rad_s + d.wheels.right_rad_s, 0.0);
    }
}
