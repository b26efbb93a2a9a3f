//! A target tracker that rejects mirror images: a constant-velocity Kalman filter on
//! the target's position in the follower's own odometry frame, with innovation
//! gating, and a prediction of where mirror images of the target must appear
//! given the follower's own wall returns (image-source geometry, modeling.md).
//!
//! This goes beyond the paper's farther-target filter (section 4.4), which can only
//! reduce the mirror's effect: a detection that lies where the mirror of the tracked
//! target across a sensed wall would be, and not where the target is predicted, is
//! dropped; when the direct path is blocked (round a convex corner only the mirror
//! may arrive) the tracker coasts on its prediction instead of chasing the mirror.
//!
//! Association and update work in the board's own terms: bearing is accurate (a
//! few degrees), range from intensity is poor (tens of percent, lognormal), so a
//! detection is measured as `(bearing, ln range)` with Gaussian errors
//! `(sigma_b, sigma_lnr)` (an extended Kalman update), and the gate is the squared
//! Mahalanobis distance in those terms with the innovation covariance
//! `S = H P H' + R`: it widens while the track is uncertain.
//!
//! Which copy to follow, among those the gate admits and the walls do not explain,
//! is the nearest: a reflection travels farther (the paper's section 4.4 rule,
//! applied only where it is safe). A copy reading nearer than the track is never
//! taken for the track's mirror.
//!
//! At a corner the target turns away from the constant-velocity prediction and
//! the bearing innovations stay on one side: the tracker then raises its
//! acceleration noise (a simple manoeuvre detector) so it keeps up rather than
//! losing the target out of its gate.
//!
//! The module's parts: `kalman.rs` the constant-velocity filter (prediction, update in
//! bearing and log-range, the measurement model), `association.rs` which detection
//! updates the track (the gate, mirror rejection, the manoeuvre detector), and
//! `smoother.rs` the fixed-lag Rauch-Tung-Striebel smoother a path follower
//! remembers the target's path with. The follower's own pose comes from
//! [`crate::kinematics`] (odometry).

mod association;
mod kalman;
mod smoother;

pub use smoother::HISTORY;

use crate::kinematics::OdomPose;
use crate::{RabReading, RobotId};
use kalman::{PLANE, Prediction};
use smoother::Epoch;

/// Parameters of the tracker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetTrackerParams {
    /// Bearing noise the gate assumes, rad (default 0.05, about 3 degrees).
    pub bearing_sigma_rad: f64,
    /// Noise of ln(range) the gate assumes (default 0.35).
    pub log_range_sigma: f64,
    /// Gate on the squared normalised innovation (default 9.2: 99% for 2 degrees of freedom).
    pub gate: f64,
    /// White-acceleration noise of the constant-velocity model, m/s^2 (default 0.15).
    pub accel_sigma: f64,
    /// After this long without an accepted detection, the track restarts from the
    /// nearest detection of the target, s (default 1.5).
    pub coast_limit_s: f64,
    /// An own return along the target's bearing nearer than the target's estimated
    /// range plus this is taken for the target's body, not a wall, m (default 0.04:
    /// a wall behind the target is at least a body diameter farther).
    pub body_return_margin_m: f64,
    /// How far behind a sensed wall's line a copy must appear to count as a mirror
    /// image, m (default 0.03: the range estimate is noisy).
    pub behind_wall_margin_m: f64,
    /// Whether a reading of the target is one board frame's blend of the direct copy
    /// and its mirrors across the sensed walls (the e-RandB board's bearing over its
    /// 12 receivers, docs/model.md "The board reception model"), rather than a
    /// separate copy per path. If so, before it is gated each reading is corrected
    /// by the blend the track predicts: its bearing by the predicted blended bearing
    /// less the direct one, its range by the direct range over the blended one. The
    /// gate is then on the blended reading's innovation. Default false (separate
    /// copies), also on the board model, where `wallfollow report compare`
    /// measures it against the uncorrected tracker (docs/compare.md): a mixed
    /// result, since collisions, which skew the follower's own wall returns that
    /// the prediction relies on, dominate the errors there.
    pub blended: bool,
    /// Intensity a wall's mirror image brings relative to a direct copy at the same
    /// path length, for [`Self::blended`] (default 0.7: the simulator's
    /// `wall_reflectivity`, an assumption, not a measurement).
    pub mirror_reflectivity: f64,
}

impl Default for TargetTrackerParams {
    fn default() -> Self {
        TargetTrackerParams {
            bearing_sigma_rad: 0.05,
            log_range_sigma: 0.35,
            gate: 9.2,
            accel_sigma: 0.15,
            coast_limit_s: 1.5,
            body_return_margin_m: 0.04,
            behind_wall_margin_m: 0.03,
            blended: false,
            mirror_reflectivity: 0.7,
        }
    }
}

/// What the tracker did with this period's detections.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackUpdate {
    /// Index of the detection the track was updated with (`None`: coasting).
    pub used: Option<usize>,
    /// Number of detections rejected as mirror images.
    pub rejected_mirrors: u8,
}

/// The Kalman-filter target tracker (module docs).
#[derive(Debug, Clone)]
pub struct TargetTracker {
    params: TargetTrackerParams,
    target: RobotId,
    /// State x, y, vx, vy in the odometry frame.
    x: [f64; 4],
    p: [[f64; 4]; 4],
    initialised: bool,
    since_update_s: f64,
    restarted: bool,
    /// Smoothed signed bearing innovation of the nearest copy, in standard
    /// deviations: a target turning away from the constant-velocity prediction
    /// keeps it on one side.
    manoeuvre: f64,
    /// This period's prediction (the smoother's `xp`, `pp`) and its `dt`.
    pred: Prediction,
    /// The last periods, oldest first, in a ring.
    hist: [Epoch; HISTORY],
    hist_start: usize,
    hist_len: usize,
}

impl TargetTracker {
    /// A tracker of robot `target`.
    pub fn new(target: RobotId, params: TargetTrackerParams) -> Self {
        TargetTracker {
            params,
            target,
            x: [0.0; 4],
            p: [[0.0; 4]; 4],
            initialised: false,
            since_update_s: 0.0,
            restarted: false,
            manoeuvre: 0.0,
            pred: Prediction::default(),
            hist: [Epoch::default(); HISTORY],
            hist_start: 0,
            hist_len: 0,
        }
    }

    /// Whether the track holds an estimate.
    pub fn is_initialised(&self) -> bool {
        self.initialised
    }

    /// Estimated target position in the odometry frame, m.
    pub fn position(&self) -> (f64, f64) {
        (self.x[0], self.x[1])
    }

    /// Estimated target velocity in the odometry frame, m/s.
    pub fn velocity(&self) -> (f64, f64) {
        (self.x[2], self.x[3])
    }

    /// Time since the last accepted detection, s.
    pub fn since_update_s(&self) -> f64 {
        self.since_update_s
    }

    /// Whether the track was (re)started since the last call.
    pub fn take_restarted(&mut self) -> bool {
        core::mem::take(&mut self.restarted)
    }

    /// One period without gating: predict by `dt` and update with detection `used`
    /// (chosen by another filter), if any. Smooths the positions a path follower
    /// remembers when the mirror filter is `none` or `farther`.
    ///
    /// The update is in the plane, with a covariance scaled by the measured range.
    /// That weighs short readings more and pulls the estimate short (see
    /// [`TargetTracker::step`]), but the copies such a filter lets through include
    /// mirror images, which read long: an unbiased update would follow them (measured
    /// with `wallfollow report compare`: path + farther loses its target about a
    /// third of the time with it).
    pub fn step_with(&mut self, pose: &OdomPose, rab: &[RabReading], used: Option<usize>, dt: f64) {
        self.since_update_s += dt;
        if self.initialised {
            self.predict(dt);
        }
        if let Some(d) = used.and_then(|i| rab.get(i)) {
            let z = pose.point_at(d.bearing_rad, d.range_m);
            let r = self.meas_cov(pose, d.bearing_rad, d.range_m);
            if self.initialised && self.since_update_s <= self.params.coast_limit_s {
                self.update_with(PLANE, (z.0 - self.x[0], z.1 - self.x[1]), r);
            } else {
                self.init(z, r);
            }
            self.since_update_s = 0.0;
        }
        self.record();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(b: f64, r: f64, s: RobotId) -> RabReading {
        RabReading { bearing_rad: b, range_m: r, sender: s }
    }

    #[test]
    fn converges_on_a_steady_target_and_rejects_its_mirror() {
        let mut t = TargetTracker::new(0, TargetTrackerParams::default());
        let pose = OdomPose::default();
        // target 10 cm ahead; a wall 8.5 cm to the right (own return at -90 deg)
        for _ in 0..50 {
            t.step(&pose, &[det(0.0, 0.10, 0), det(-core::f64::consts::FRAC_PI_2, 0.085, 1)], 1, 0.032);
        }
        let (x, y) = t.position();
        assert!((x - 0.10).abs() < 0.01 && y.abs() < 0.01, "{x} {y}");
        // now only the mirror arrives: image of (0.10, 0) across y = -0.085 is
        // (0.10, -0.17): bearing -59.5 deg, path 0.197 m (reads ~0.28 m at rho 0.7)
        let mirror = det(libm::atan2(-0.17, 0.10), 0.28, 0);
        let u = t.step(&pose, &[mirror, det(-core::f64::consts::FRAC_PI_2, 0.085, 1)], 1, 0.032);
        assert_eq!(u.used, None, "coasts instead of chasing the mirror");
        assert_eq!(u.rejected_mirrors, 1);
    }

    #[test]
    fn the_blend_correction_undoes_the_mirrors_pull() {
        // the board's one reading of a target 10 cm ahead with a wall 8.5 cm to the
        // right: the direct copy (intensity 1 / 0.10) and its mirror at (0.10, -0.17)
        // (0.7 / 0.197) blend into one bearing pulled toward the wall, read nearer
        let (mx, my) = (0.10, -0.17);
        let lm = libm::hypot(mx, my);
        let (id, im) = (1.0 / 0.10, 0.7 / lm);
        let b = libm::atan2(im * my / lm, id + im * mx / lm);
        let r = 1.0 / (id + im);
        let wall = det(-core::f64::consts::FRAC_PI_2, 0.085, 1);
        let settle = |blended: bool| {
            let mut t = TargetTracker::new(0, TargetTrackerParams { blended, ..Default::default() });
            for _ in 0..200 {
                let u = t.step(&OdomPose::default(), &[det(b, r, 0), wall], 1, 0.032);
                assert_eq!(u.rejected_mirrors, 0);
            }
            t.position()
        };
        let (x, y) = settle(true);
        assert!((x - 0.10).abs() < 0.003 && y.abs() < 0.003, "corrected: {x} {y}");
        // without the correction the track sits where the blend reads: 2 cm toward
        // the wall and 3 cm short
        let (x, y) = settle(false);
        assert!(y < -0.015 && x < 0.075, "uncorrected: {x} {y}");
    }

    #[test]
    fn restarts_from_the_nearest_copy() {
        let mut t = TargetTracker::new(0, TargetTrackerParams::default());
        let u = t.step(&OdomPose::default(), &[det(0.8, 0.3, 0), det(0.1, 0.12, 0)], 1, 0.032);
        assert_eq!(u.used, Some(1));
        assert!(t.is_initialised());
    }

    /// Standard normal draws from a fixed linear congruential generator (Box-Muller).
    fn normals(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed;
        let mut uniform = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        move || libm::sqrt(-2.0 * libm::log(uniform())) * libm::cos(2.0 * core::f64::consts::PI * uniform())
    }

    #[test]
    fn range_estimate_is_not_pulled_short_by_lognormal_noise() {
        // a target at rest 12 cm ahead, ranges with a lognormal error of 0.3: the
        // estimate stays within 4% (a plane update weighted by the measured range
        // settles about 13% short)
        let mut t = TargetTracker::new(0, TargetTrackerParams::default());
        let pose = OdomPose::default();
        let mut n = normals(7);
        let mut sum = 0.0;
        for k in 0..2000 {
            let r = 0.12 * libm::exp(0.3 * n());
            t.step(&pose, &[det(0.02 * n(), r, 0)], 1, 0.032);
            if k >= 1000 {
                sum += libm::hypot(t.position().0, t.position().1);
            }
        }
        let mean = sum / 1000.0;
        assert!((mean / 0.12 - 1.0).abs() < 0.04, "mean range estimate {mean}");
    }

    #[test]
    fn a_nearer_copy_on_the_same_bearing_is_taken_for_the_target() {
        // a target ahead with a wall behind it (hidden from the follower's own
        // returns by the target's body): its mirror arrives on the same bearing,
        // farther; the gate admits both and the nearer is the target, even when its
        // range reads short and the mirror's reads close to the prediction
        let mut t = TargetTracker::new(0, TargetTrackerParams::default());
        let pose = OdomPose::default();
        for _ in 0..30 {
            t.step(&pose, &[det(0.0, 0.10, 0)], 1, 0.032);
        }
        let u = t.step(&pose, &[det(0.02, 0.12, 0), det(-0.03, 0.07, 0)], 1, 0.032);
        assert_eq!(u.used, Some(1));
    }

    #[test]
    fn keeps_a_target_that_turns_on_the_spot_at_close_range() {
        // a target 9 cm ahead at 8 cm/s stops and turns 90 degrees left within
        // 0.4 s, then drives on across the follower's view: with noisy bearings
        // the track must follow without losing its gate for long
        let mut t = TargetTracker::new(0, TargetTrackerParams::default());
        let pose = OdomPose::default();
        let mut n = normals(3);
        let dt = 0.032;
        let (mut x, mut y, mut worst_gap, mut gap) = (0.05, 0.0, 0, 0);
        for k in 0..120 {
            let time = k as f64 * dt;
            let (vx, vy) = if time < 0.5 {
                (0.08, 0.0)
            } else if time < 0.9 {
                (0.0, 0.0)
            } else {
                (0.0, 0.08)
            };
            x += vx * dt;
            y += vy * dt;
            let b = libm::atan2(y, x) + 0.035 * n();
            let r = libm::hypot(x, y) * libm::exp(0.3 * n());
            let u = t.step(&pose, &[det(b, r, 0)], 1, dt);
            gap = if u.used.is_some() { 0 } else { gap + 1 };
            worst_gap = worst_gap.max(gap);
        }
        let (ex, ey) = (t.position().0 - x, t.position().1 - y);
        assert!(worst_gap <= 3, "went {worst_gap} periods without an accepted detection");
        assert!(libm::hypot(ex, ey) < 0.02, "final error {ex} {ey}");
    }
}
