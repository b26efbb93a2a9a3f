//! Fixed-lag Rauch-Tung-Striebel smoothing of the track: the filter's last
//! [`HISTORY`] periods in a ring, and the backward pass that re-estimates the
//! target's past positions from every detection since. A path follower remembers
//! these smoothed positions as the target's path.

use super::TargetTracker;
use super::kalman::inverse4;

/// Most periods the smoother remembers ([`TargetTracker::smoothed`]). A constant,
/// not a parameter: it sizes the tracker's fixed ring (no_std, no allocator) and so
/// bounds the path follower's `smoothing_s` (at most `HISTORY - 1` periods, about
/// 2 s at the e-puck's 32 ms period).
pub const HISTORY: usize = 64;

/// One period of the filter, as the fixed-lag smoother needs it.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Epoch {
    /// Prediction for this period (before its update) and its covariance.
    xp: [f64; 4],
    pp: [[f64; 4]; 4],
    /// Filtered state after this period's update and its covariance.
    xf: [f64; 4],
    pf: [[f64; 4]; 4],
    /// Time from the previous period, s.
    dt: f64,
}

impl TargetTracker {
    /// Number of periods the smoother holds (at most [`HISTORY`]).
    pub fn history_len(&self) -> usize {
        self.hist_len
    }

    /// Records this period's prediction and filtered state for the smoother.
    pub(super) fn record(&mut self) {
        if !self.initialised {
            return;
        }
        let e = Epoch { xp: self.pred.x, pp: self.pred.p, xf: self.x, pf: self.p, dt: self.pred.dt };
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::OdomPose;
    use crate::target_tracker::TargetTrackerParams;
    use crate::{RabReading, RobotId};

    fn det(b: f64, r: f64, s: RobotId) -> RabReading {
        RabReading { bearing_rad: b, range_m: r, sender: s }
    }

    #[test]
    fn smoothing_beats_filtering_on_a_noisy_straight_line() {
        // a target 10 cm ahead driving straight along y = 0 at 8 cm/s, seen with
        // noisy bearing (deterministic pseudo-noise): the lateral error of the
        // estimate 20 periods back, given the periods since, is smaller than that of
        // the filtered estimate when it was the newest
        let mut t = TargetTracker::new(0, TargetTrackerParams::default());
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
        let mut t = TargetTracker::new(0, TargetTrackerParams::default());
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
}
