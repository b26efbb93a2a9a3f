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

use crate::kinematics::OdomPose;
use crate::math::{atan2, cos, sin, sqrt, wrap_angle};
use crate::{RabReading, RobotId};

/// Parameters of the tracker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerParams {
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
}

impl Default for TrackerParams {
    fn default() -> Self {
        TrackerParams {
            bearing_sigma_rad: 0.05,
            log_range_sigma: 0.35,
            gate: 9.2,
            accel_sigma: 0.15,
            coast_limit_s: 1.5,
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

/// Most periods the smoother remembers ([`Tracker::smoothed`]).
pub const HISTORY: usize = 64;

/// One period of the filter, as the fixed-lag smoother needs it.
#[derive(Debug, Clone, Copy, Default)]
struct Epoch {
    /// Prediction for this period (before its update) and its covariance.
    xp: [f64; 4],
    pp: [[f64; 4]; 4],
    /// Filtered state after this period's update and its covariance.
    xf: [f64; 4],
    pf: [[f64; 4]; 4],
    /// Time from the previous period, s.
    dt: f64,
}

/// The Kalman-filter target tracker (module docs).
#[derive(Debug, Clone)]
pub struct Tracker {
    params: TrackerParams,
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
    pred: ([f64; 4], [[f64; 4]; 4], f64),
    /// The last periods, oldest first, in a ring.
    hist: [Epoch; HISTORY],
    hist_start: usize,
    hist_len: usize,
}

/// A manoeuvre is declared when the smoothed bearing innovation of the nearest copy
/// exceeds this many standard deviations ...
const MANOEUVRE_THRESHOLD: f64 = 1.5;
/// ... and the constant-velocity model's acceleration noise is then this many times
/// larger, so the track keeps up with a target turning at a corner.
const MANOEUVRE_ACCEL_SCALE: f64 = 4.0;
/// Weight of the newest bearing innovation in the smoothed one (about 3 periods).
const MANOEUVRE_GAIN: f64 = 0.3;

/// An own return along the target's bearing nearer than the target's estimated
/// range plus this is taken for the target's body, m (a wall behind the target is
/// at least a body diameter farther).
const BODY_RETURN_MARGIN_M: f64 = 0.04;

/// The measurement matrix of a position measured in the plane.
const PLANE: [[f64; 4]; 2] = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]];

/// Most wall returns considered for mirror prediction.
const MAX_WALLS: usize = 8;

/// How far behind a sensed wall's line a copy must appear to count as a mirror, m
/// (the range estimate is noisy).
const BEHIND_WALL_MARGIN_M: f64 = 0.03;

impl Tracker {
    /// A tracker of robot `target`.
    pub fn new(target: RobotId, params: TrackerParams) -> Self {
        Tracker {
            params,
            target,
            x: [0.0; 4],
            p: [[0.0; 4]; 4],
            initialised: false,
            since_update_s: 0.0,
            restarted: false,
            manoeuvre: 0.0,
            pred: ([0.0; 4], [[0.0; 4]; 4], 0.0),
            hist: [Epoch::default(); HISTORY],
            hist_start: 0,
            hist_len: 0,
        }
    }

    /// Number of periods the smoother holds (at most [`HISTORY`]).
    pub fn history_len(&self) -> usize {
        self.hist_len
    }

    /// Records this period's prediction and filtered state for the smoother.
    fn record(&mut self) {
        if !self.initialised {
            return;
        }
        let (xp, pp, dt) = self.pred;
        let e = Epoch { xp, pp, xf: self.x, pf: self.p, dt };
        if self.hist_len == HISTORY {
            self.hist_start = (self.hist_start + 1) % HISTORY;
            self.hist_len -= 1;
        }
        self.hist[(self.hist_start + self.hist_len) % HISTORY] = e;
        self.hist_len += 1;
    }

    /// Fixed-lag smoothing (Rauch-Tung-Striebel): the estimated target position
    /// `lag` periods ago given every detection since, or `None` if the track is
    /// younger than that. The path behind the target is in the past, so a path
    /// follower can afford to wait for the detections that come after a point.
    pub fn smoothed(&self, lag: usize) -> Option<(f64, f64)> {
        if lag >= self.hist_len {
            return None;
        }
        let mut at_lag = None;
        self.smooth_back(lag, |k, x| {
            if k == lag {
                at_lag = Some(x);
            }
        });
        at_lag
    }

    /// Smoothing of the last periods: calls `f(lag, position)` for the periods up to
    /// `lag` back (fewer while the track is younger), newest (`lag` 0) first, each
    /// estimate given every detection since it; returns how many it reported. A
    /// path follower re-estimates the path ahead of it this way each period, so a
    /// point keeps improving until it is remembered.
    pub fn smoothed_recent(&self, lag: usize, f: impl FnMut(usize, (f64, f64))) -> usize {
        if self.hist_len == 0 {
            return 0;
        }
        let lag = lag.min(self.hist_len - 1);
        self.smooth_back(lag, f);
        lag + 1
    }

    /// The Rauch-Tung-Striebel backward pass from the newest period to `lag` periods
    /// back, reporting each smoothed position to `f(lag, position)`.
    fn smooth_back(&self, lag: usize, mut f: impl FnMut(usize, (f64, f64))) {
        let at = |k: usize| &self.hist[(self.hist_start + k) % HISTORY];
        let newest = self.hist_len - 1;
        let mut xs = at(newest).xf;
        f(0, (xs[0], xs[1]));
        for k in (newest - lag..newest).rev() {
            let (e, next) = (at(k), at(k + 1));
            let Some(inv) = inverse4(&next.pp) else {
                // singular: fall back on the filtered estimates
                for j in (newest - lag..=k).rev() {
                    f(newest - j, (at(j).xf[0], at(j).xf[1]));
                }
                return;
            };
            // C = Pf F' Pp^-1
            let dt = next.dt;
            let mut pft = [[0.0; 4]; 4];
            for (i, row) in pft.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    // (Pf F')_{ij} = Pf_{ij} + dt Pf_{i,j+2} for j < 2
                    *v = if j < 2 { e.pf[i][j] + dt * e.pf[i][j + 2] } else { e.pf[i][j] };
                }
            }
            let d: [f64; 4] = core::array::from_fn(|i| xs[i] - next.xp[i]);
            let mut y = [0.0; 4];
            for (i, yi) in y.iter_mut().enumerate() {
                *yi = (0..4).map(|j| inv[i][j] * d[j]).sum();
            }
            xs = core::array::from_fn(|i| e.xf[i] + (0..4).map(|j| pft[i][j] * y[j]).sum::<f64>());
            f(newest - k, (xs[0], xs[1]));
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

    fn predict(&mut self, dt: f64) {
        let x = &mut self.x;
        x[0] += dt * x[2];
        x[1] += dt * x[3];
        // P = F P F' + Q, F = [I dt I; 0 I]
        let p = self.p;
        let mut n = [[0.0; 4]; 4];
        let fp = |r: usize, c: usize| if r < 2 { p[r][c] + dt * p[r + 2][c] } else { p[r][c] };
        for (i, row) in n.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                // (F P) F'
                *v = if j < 2 { fp(i, j) + dt * fp(i, j + 2) } else { fp(i, j) };
            }
        }
        let boost = if self.manoeuvre.abs() > MANOEUVRE_THRESHOLD { MANOEUVRE_ACCEL_SCALE } else { 1.0 };
        let q = self.params.accel_sigma * self.params.accel_sigma * boost * boost;
        let (dt2, dt3, dt4) = (dt * dt, dt * dt * dt, dt * dt * dt * dt);
        for k in 0..2 {
            n[k][k] += q * dt4 / 4.0;
            n[k][k + 2] += q * dt3 / 2.0;
            n[k + 2][k] += q * dt3 / 2.0;
            n[k + 2][k + 2] += q * dt2;
        }
        self.p = n;
        self.pred = (self.x, self.p, dt);
    }

    /// Measurement covariance of a detection at `bearing`, `range` seen from `pose`,
    /// in the odometry frame.
    fn meas_cov(&self, pose: &OdomPose, bearing: f64, range: f64) -> [[f64; 2]; 2] {
        let a = pose.theta + bearing;
        let (c, s) = (cos(a), sin(a));
        let sr = range * self.params.log_range_sigma;
        let sb = range * self.params.bearing_sigma_rad;
        let (vr, vb) = (sr * sr, sb * sb);
        [[c * c * vr + s * s * vb, c * s * (vr - vb)], [c * s * (vr - vb), s * s * vr + c * c * vb]]
    }

    /// Kalman update with a linearised measurement `H` (2x4), innovation `nu` and
    /// measurement covariance `r`.
    fn update_with(&mut self, h: [[f64; 4]; 2], nu: (f64, f64), r: [[f64; 2]; 2]) {
        let p = self.p;
        // P H' (4x2)
        let mut ph = [[0.0; 2]; 4];
        for (i, row) in ph.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = (0..4).map(|k| p[i][k] * h[j][k]).sum();
            }
        }
        // S = H P H' + R
        let mut sm = r;
        for (i, row) in sm.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v += (0..4).map(|k| h[i][k] * ph[k][j]).sum::<f64>();
            }
        }
        let det = sm[0][0] * sm[1][1] - sm[0][1] * sm[1][0];
        if det.abs() < 1e-18 {
            return;
        }
        let si = [[sm[1][1] / det, -sm[0][1] / det], [-sm[1][0] / det, sm[0][0] / det]];
        // K = P H' S^-1
        let mut k = [[0.0; 2]; 4];
        for (i, row) in k.iter_mut().enumerate() {
            for (j, kij) in row.iter_mut().enumerate() {
                *kij = ph[i][0] * si[0][j] + ph[i][1] * si[1][j];
            }
        }
        for (i, row) in k.iter().enumerate() {
            self.x[i] += row[0] * nu.0 + row[1] * nu.1;
        }
        // P = P - K (H P) = P - K S K', kept exactly symmetric (rounding would
        // otherwise make it drift apart from its transpose, and the filter with it)
        let mut n = p;
        for i in 0..4 {
            for j in i..4 {
                let ksk =
                    (0..2).map(|a| (0..2).map(|b| k[i][a] * sm[a][b] * k[j][b]).sum::<f64>()).sum::<f64>();
                let v = 0.5 * (p[i][j] + p[j][i]) - ksk;
                n[i][j] = v;
                n[j][i] = v;
            }
        }
        self.p = n;
    }

    /// Updates the track with a detection, in the board's own terms: bearing and
    /// log-range, whose errors are Gaussian (module docs). An update in the plane
    /// with a covariance scaled by the measured range would weigh short readings more
    /// and pull the estimate short: by `exp(-1.5 sigma^2)`, about 13% at a log-range
    /// noise of 0.3 (the weighted mean of a lognormal), so the follower held about
    /// 3 cm more than `D`.
    fn update_polar(&mut self, pose: &OdomPose, d: &RabReading) {
        let Some((h, nu)) = polar_innovation(pose, d, self.position()) else {
            // on top of the follower: bearing is undefined, update in the plane
            let z = pose.point_at(d.bearing_rad, d.range_m);
            let r = self.meas_cov(pose, d.bearing_rad, d.range_m);
            self.update_with(PLANE, (z.0 - self.x[0], z.1 - self.x[1]), r);
            return;
        };
        let h = [[h[0][0], h[0][1], 0.0, 0.0], [h[1][0], h[1][1], 0.0, 0.0]];
        self.update_with(h, nu, self.polar_noise());
    }

    /// The measurement covariance in bearing and log-range, `diag(sigma_b^2, sigma_lnr^2)`.
    fn polar_noise(&self) -> [[f64; 2]; 2] {
        let (sb, sr) = (self.params.bearing_sigma_rad, self.params.log_range_sigma);
        [[sb * sb, 0.0], [0.0, sr * sr]]
    }

    fn init(&mut self, z: (f64, f64), r: [[f64; 2]; 2]) {
        self.x = [z.0, z.1, 0.0, 0.0];
        self.p = [
            [r[0][0], r[0][1], 0.0, 0.0],
            [r[1][0], r[1][1], 0.0, 0.0],
            [0.0, 0.0, 0.04, 0.0],
            [0.0, 0.0, 0.0, 0.04],
        ];
        self.initialised = true;
        self.since_update_s = 0.0;
        self.restarted = true;
        self.pred = (self.x, self.p, 0.0);
        self.hist_len = 0;
        self.hist_start = 0;
    }

    /// Whether the track was (re)started since the last call.
    pub fn take_restarted(&mut self) -> bool {
        core::mem::take(&mut self.restarted)
    }

    /// A wall return tells the wall's line only near the return's bearing: a copy
    /// seen within 60 degrees of it is tested against that line (a finite wall seen
    /// at a shallow angle may end before the copy).
    fn behind_is_reliable(&self, pose: &OdomPose, w: (f64, f64), bearing: f64) -> bool {
        let (bw, _) = pose.polar_of(w);
        wrap_angle(bearing - bw).abs() < 1.05
    }

    /// Squared normalised distance, in bearing and log-range, between a detection and
    /// an odometry-frame point seen from `pose`.
    fn polar_d2(&self, pose: &OdomPose, d: &RabReading, p: (f64, f64)) -> f64 {
        let (b, r) = pose.polar_of(p);
        let db = wrap_angle(d.bearing_rad - b) / self.params.bearing_sigma_rad;
        let dr = if r > 1e-6 && d.range_m > 1e-6 {
            libm::log(d.range_m / r) / self.params.log_range_sigma
        } else {
            0.0
        };
        db * db + dr * dr
    }

    /// Bearing innovation of a detection against the track, in standard deviations
    /// of its predicted spread (`H P H' + R`, bearing part).
    fn bearing_innovation_sd(&self, pose: &OdomPose, d: &RabReading) -> f64 {
        let Some((h, nu)) = polar_innovation(pose, d, self.position()) else {
            return 0.0;
        };
        let h = h[0];
        let sb = self.params.bearing_sigma_rad;
        let var =
            sb * sb + (0..2).map(|a| (0..2).map(|b| h[a] * self.p[a][b] * h[b]).sum::<f64>()).sum::<f64>();
        nu.0 / sqrt(var)
    }

    /// Squared Mahalanobis distance of a detection from the track, in bearing and
    /// log-range, with the innovation covariance `H P H' + R` (the gate).
    fn gate_d2(&self, pose: &OdomPose, d: &RabReading) -> f64 {
        let pp = [[self.p[0][0], self.p[0][1]], [self.p[1][0], self.p[1][1]]];
        self.mahalanobis(pose, d, self.position(), pp)
    }

    /// Squared Mahalanobis distance, in bearing and log-range, between a detection
    /// and a point `q` of position covariance `pq` seen from `pose`.
    fn mahalanobis(&self, pose: &OdomPose, d: &RabReading, q: (f64, f64), pq: [[f64; 2]; 2]) -> f64 {
        let Some((h, nu)) = polar_innovation(pose, d, q) else {
            return self.polar_d2(pose, d, q);
        };
        let mut sm = self.polar_noise();
        for (i, row) in sm.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v += (0..2).map(|a| (0..2).map(|b| h[i][a] * pq[a][b] * h[j][b]).sum::<f64>()).sum::<f64>();
            }
        }
        let det = sm[0][0] * sm[1][1] - sm[0][1] * sm[1][0];
        if det <= 1e-18 {
            return f64::INFINITY;
        }
        (sm[1][1] * nu.0 * nu.0 - 2.0 * sm[0][1] * nu.0 * nu.1 + sm[0][0] * nu.1 * nu.1) / det
    }

    /// One period without gating: predict by `dt` and update with detection `used`
    /// (chosen by another filter), if any. Smooths the positions a path follower
    /// remembers when the mirror filter is `none` or `farther`.
    ///
    /// The update is in the plane, with a covariance scaled by the measured range.
    /// That weighs short readings more and pulls the estimate short (see
    /// [`Tracker::step`]), but the copies such a filter lets through include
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

    /// One period: predict by `dt`, then associate this period's detections with the
    /// track, rejecting mirror images across the walls the follower senses itself
    /// (its own returns: detections with sender `self_id`).
    pub fn step(&mut self, pose: &OdomPose, rab: &[RabReading], self_id: RobotId, dt: f64) -> TrackUpdate {
        self.since_update_s += dt;
        if self.initialised {
            self.predict(dt);
        }
        // the walls the follower senses: a point and the outward normal (robot -> wall)
        let mut walls = [((0.0, 0.0), (0.0, 0.0)); MAX_WALLS];
        let mut nw = 0;
        // the follower's own signal also returns from the target's body, along the
        // target's bearing and at about its range less its radius: such a return is
        // not a wall (a wall behind the target, on that bearing, reads farther)
        let sb3 = 3.0 * self.params.bearing_sigma_rad;
        let track = self.initialised.then(|| pose.polar_of(self.position()));
        let near_target = |b: f64, r: f64| {
            track.is_some_and(|(tb, tr)| wrap_angle(b - tb).abs() < sb3 && r < tr + BODY_RETURN_MARGIN_M)
        };
        for d in rab.iter().filter(|d| d.sender == self_id) {
            if nw < MAX_WALLS && d.range_m > 1e-6 && !near_target(d.bearing_rad, d.range_m) {
                let w = pose.point_at(d.bearing_rad, d.range_m);
                let a = pose.theta + d.bearing_rad;
                walls[nw] = (w, (cos(a), sin(a)));
                nw += 1;
            }
        }
        // a copy that appears behind a wall the follower senses cannot have come
        // straight: it is a mirror image
        let behind_wall = |d: &RabReading| {
            let here = pose.point_at(d.bearing_rad, d.range_m);
            walls[..nw].iter().any(|&(w, n)| {
                (here.0 - w.0) * n.0 + (here.1 - w.1) * n.1 > BEHIND_WALL_MARGIN_M
                    && self.behind_is_reliable(pose, w, d.bearing_rad)
            })
        };
        let restart = !self.initialised || self.since_update_s > self.params.coast_limit_s;
        let mut rejected = 0u8;
        let mut best: Option<(usize, f64)> = None;
        let t = self.position();
        for (i, d) in rab.iter().enumerate().filter(|(_, d)| d.sender == self.target) {
            // is it where a mirror of the (last) target estimate across a sensed wall
            // would be?
            // (`cov`: the source's position covariance; a mirror image has it
            // reflected)
            let mirror_of = |src: (f64, f64), cov: [[f64; 2]; 2], d2_src: f64| {
                // a copy reading nearer than the source is not that source's mirror:
                // a reflection's path is longer
                if d.range_m < pose.polar_of(src).1 {
                    return false;
                }
                walls[..nw].iter().any(|&(w, n)| {
                    let side = (src.0 - w.0) * n.0 + (src.1 - w.1) * n.1;
                    if side >= 0.0 {
                        return false; // the source is not on the follower's side of it
                    }
                    let m = (src.0 - 2.0 * side * n.0, src.1 - 2.0 * side * n.1);
                    let refl = [
                        [1.0 - 2.0 * n.0 * n.0, -2.0 * n.0 * n.1],
                        [-2.0 * n.0 * n.1, 1.0 - 2.0 * n.1 * n.1],
                    ];
                    let mut cm = [[0.0; 2]; 2];
                    for (i, row) in cm.iter_mut().enumerate() {
                        for (j, v) in row.iter_mut().enumerate() {
                            *v = (0..2)
                                .map(|a| (0..2).map(|b| refl[i][a] * cov[a][b] * refl[j][b]).sum::<f64>())
                                .sum();
                        }
                    }
                    let dm = self.mahalanobis(pose, d, m, cm);
                    dm < self.params.gate && dm < d2_src
                })
            };
            let mirror = if behind_wall(d) {
                true
            } else if self.initialised && !restart {
                let pt = [[self.p[0][0], self.p[0][1]], [self.p[1][0], self.p[1][1]]];
                mirror_of(t, pt, self.gate_d2(pose, d))
            } else {
                // no usable track: is this copy the mirror of another copy received now?
                rab.iter().enumerate().any(|(j, o)| {
                    j != i && o.sender == self.target && o.range_m < d.range_m && {
                        let src = pose.point_at(o.bearing_rad, o.range_m);
                        mirror_of(src, [[0.0; 2]; 2], self.polar_d2(pose, d, src))
                    }
                })
            };
            if mirror {
                rejected = rejected.saturating_add(1);
                continue;
            }
            if restart {
                // no track, or lost for too long: the nearest copy not explained as a
                // mirror (the farther-target rule) seeds it
                if best.is_none_or(|(_, r)| d.range_m < r) {
                    best = Some((i, d.range_m));
                }
                continue;
            }
            // the gate widens with the track's own uncertainty (coasting, a manoeuvre)
            let g2 = self.gate_d2(pose, d);
            // among the copies the gate admits, the nearest (a reflected copy has
            // travelled farther: section 4.4's rule, applied where it is safe)
            if g2 < self.params.gate && best.is_none_or(|(_, r)| d.range_m < r) {
                best = Some((i, d.range_m));
            }
        }
        // manoeuvre detection on the nearest copy the walls do not explain
        if self.initialised && !restart {
            let nearest = rab
                .iter()
                .filter(|d| d.sender == self.target && d.range_m > 1e-6 && !behind_wall(d))
                .min_by(|a, b| a.range_m.total_cmp(&b.range_m));
            if let Some(d) = nearest {
                let z = self.bearing_innovation_sd(pose, d);
                self.manoeuvre += MANOEUVRE_GAIN * (z.clamp(-4.0, 4.0) - self.manoeuvre);
            }
        } else {
            self.manoeuvre = 0.0;
        }
        match best {
            Some((i, _)) => {
                let d = rab[i];
                let z = pose.point_at(d.bearing_rad, d.range_m);
                let r = self.meas_cov(pose, d.bearing_rad, d.range_m);
                if restart {
                    self.init(z, r);
                } else {
                    self.update_polar(pose, &d);
                }
                self.since_update_s = 0.0;
                self.record();
                TrackUpdate { used: Some(i), rejected_mirrors: rejected }
            }
            None => {
                self.record();
                TrackUpdate { used: None, rejected_mirrors: rejected }
            }
        }
    }
}

/// The Jacobian of `(bearing, ln range)` with respect to a point's position.
type Jacobian2 = [[f64; 2]; 2];

/// A detection against an odometry point `q` seen from `pose`, in bearing and
/// log-range: the Jacobian of `(bearing, ln range)` with respect to `q`'s position
/// and the innovation `(wrap(b - b_q), ln r - ln r_q)`; `None` within 1 mm of the
/// follower (no bearing) or for a zero range.
fn polar_innovation(pose: &OdomPose, d: &RabReading, q: (f64, f64)) -> Option<(Jacobian2, (f64, f64))> {
    let (dx, dy) = (q.0 - pose.x, q.1 - pose.y);
    let rho2 = dx * dx + dy * dy;
    if rho2 < 1e-6 || d.range_m < 1e-6 {
        return None;
    }
    let h = [[-dy / rho2, dx / rho2], [dx / rho2, dy / rho2]];
    let nu = (
        wrap_angle(d.bearing_rad - (atan2(dy, dx) - pose.theta)),
        libm::log(d.range_m) - 0.5 * libm::log(rho2),
    );
    Some((h, nu))
}

/// Inverse of a 4x4 matrix by Gauss-Jordan elimination with partial pivoting, or
/// `None` if it is singular.
fn inverse4(m: &[[f64; 4]; 4]) -> Option<[[f64; 4]; 4]> {
    let mut a = *m;
    let mut inv = [[0.0; 4]; 4];
    for (i, row) in inv.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for c in 0..4 {
        let piv = (c..4).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[piv][c].abs() < 1e-300 {
            return None;
        }
        a.swap(c, piv);
        inv.swap(c, piv);
        let d = a[c][c];
        for j in 0..4 {
            a[c][j] /= d;
            inv[c][j] /= d;
        }
        for r in 0..4 {
            if r != c {
                let f = a[r][c];
                if f != 0.0 {
                    for j in 0..4 {
                        a[r][j] -= f * a[c][j];
                        inv[r][j] -= f * inv[c][j];
                    }
                }
            }
        }
    }
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(b: f64, r: f64, s: RobotId) -> RabReading {
        RabReading { bearing_rad: b, range_m: r, sender: s }
    }

    #[test]
    fn converges_on_a_steady_target_and_rejects_its_mirror() {
        let mut t = Tracker::new(0, TrackerParams::default());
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
    fn inverse_of_a_4x4() {
        let m = [[4.0, 1.0, 0.0, 0.5], [1.0, 3.0, 0.2, 0.0], [0.0, 0.2, 2.0, 0.1], [0.5, 0.0, 0.1, 1.0]];
        let inv = inverse4(&m).unwrap();
        for (i, row) in m.iter().enumerate() {
            for j in 0..4 {
                let v: f64 = row.iter().zip(&inv).map(|(a, r)| a * r[j]).sum();
                assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        assert!(inverse4(&[[1.0, 2.0, 0.0, 0.0], [2.0, 4.0, 0.0, 0.0], [0.0; 4], [0.0; 4]]).is_none());
    }

    #[test]
    fn smoothing_beats_filtering_on_a_noisy_straight_line() {
        // a target 10 cm ahead driving straight along y = 0 at 8 cm/s, seen with
        // noisy bearing (deterministic pseudo-noise): the lateral error of the
        // estimate 20 periods back, given the periods since, is smaller than that of
        // the filtered estimate when it was the newest
        let mut t = Tracker::new(0, TrackerParams::default());
        let pose = OdomPose::default();
        let mut seed = 12345u64;
        let mut noise = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.12
        };
        let (mut filt, mut smooth) = ([0.0; 400], [0.0; 400]);
        for (k, f) in filt.iter_mut().enumerate() {
            let x = 0.1 + 0.08 * 0.032 * k as f64;
            let b = noise();
            t.step_with(&pose, &[det(b, x, 0)], Some(0), 0.032);
            *f = t.position().1;
            if let Some(p) = t.smoothed(20) {
                smooth[k - 20] = p.1;
            }
        }
        let rms = |v: &[f64]| libm::sqrt(v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64);
        let (f, s) = (rms(&filt[50..370]), rms(&smooth[50..370]));
        assert!(s < 0.7 * f, "smoothed {s} vs filtered {f}");
        assert_eq!(t.smoothed(HISTORY), None);
        assert!(t.smoothed(HISTORY - 1).is_some());
    }

    #[test]
    fn smoother_starts_over_with_a_new_track() {
        let mut t = Tracker::new(0, TrackerParams::default());
        let pose = OdomPose::default();
        for _ in 0..10 {
            t.step_with(&pose, &[det(0.0, 0.1, 0)], Some(0), 0.032);
        }
        assert_eq!(t.history_len(), 10);
        assert!(t.smoothed(9).is_some() && t.smoothed(10).is_none());
        // no detection for longer than the coast limit: the next one starts a new track
        for _ in 0..60 {
            t.step_with(&pose, &[], None, 0.032);
        }
        t.step_with(&pose, &[det(1.0, 0.2, 0)], Some(0), 0.032);
        assert_eq!(t.history_len(), 1);
        let p = t.smoothed(0).unwrap();
        assert!((libm::hypot(p.0, p.1) - 0.2).abs() < 1e-9);
    }

    #[test]
    fn restarts_from_the_nearest_copy() {
        let mut t = Tracker::new(0, TrackerParams::default());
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
        let mut t = Tracker::new(0, TrackerParams::default());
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
        let mut t = Tracker::new(0, TrackerParams::default());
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
        let mut t = Tracker::new(0, TrackerParams::default());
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
