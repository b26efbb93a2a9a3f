//! The tracker's constant-velocity Kalman filter: state `(x, y, vx, vy)` of the
//! target in the follower's odometry frame, white-acceleration process noise
//! (raised while a manoeuvre is detected), and the update in the board's own terms,
//! bearing and log-range (an extended Kalman update), or in the plane.

use super::TargetTracker;
use super::association::{MANOEUVRE_ACCEL_SCALE, MANOEUVRE_THRESHOLD};
use crate::RabReading;
use crate::kinematics::OdomPose;
use crate::math::{atan2, cos, sin, wrap_angle};

/// The measurement matrix of a position measured in the plane.
pub(super) const PLANE: [[f64; 4]; 2] = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]];

/// A period's prediction, before its update: state, covariance and the time step
/// from the previous period (s).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Prediction {
    /// Predicted state.
    pub x: [f64; 4],
    /// Its covariance.
    pub p: [[f64; 4]; 4],
    /// Time from the previous period, s.
    pub dt: f64,
}

impl TargetTracker {
    pub(super) fn predict(&mut self, dt: f64) {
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
        self.pred = Prediction { x: self.x, p: self.p, dt };
    }

    /// Measurement covariance of a detection at `bearing`, `range` seen from `pose`,
    /// in the odometry frame.
    pub(super) fn meas_cov(&self, pose: &OdomPose, bearing: f64, range: f64) -> [[f64; 2]; 2] {
        let a = pose.theta + bearing;
        let (c, s) = (cos(a), sin(a));
        let sr = range * self.params.log_range_sigma;
        let sb = range * self.params.bearing_sigma_rad;
        let (vr, vb) = (sr * sr, sb * sb);
        [[c * c * vr + s * s * vb, c * s * (vr - vb)], [c * s * (vr - vb), s * s * vr + c * c * vb]]
    }

    /// Kalman update with a linearised measurement `H` (2x4), innovation `nu` and
    /// measurement covariance `r`.
    pub(super) fn update_with(&mut self, h: [[f64; 4]; 2], nu: (f64, f64), r: [[f64; 2]; 2]) {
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
    pub(super) fn update_polar(&mut self, pose: &OdomPose, d: &RabReading) {
        let Some(PolarInnovation { jacobian: h, nu }) = polar_innovation(pose, d, self.position()) else {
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
    pub(super) fn polar_noise(&self) -> [[f64; 2]; 2] {
        let (sb, sr) = (self.params.bearing_sigma_rad, self.params.log_range_sigma);
        [[sb * sb, 0.0], [0.0, sr * sr]]
    }

    pub(super) fn init(&mut self, z: (f64, f64), r: [[f64; 2]; 2]) {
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
        self.pred = Prediction { x: self.x, p: self.p, dt: 0.0 };
        self.hist_len = 0;
        self.hist_start = 0;
    }
}

/// The Jacobian of `(bearing, ln range)` with respect to a point's position.
pub(super) type Jacobian2 = [[f64; 2]; 2];

/// A detection against a point, in bearing and log-range ([`polar_innovation`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct PolarInnovation {
    /// Jacobian of `(bearing, ln range)` with respect to the point's position.
    pub jacobian: Jacobian2,
    /// Innovation `(wrap(b - b_q), ln r - ln r_q)`, rad and log units.
    pub nu: (f64, f64),
}

/// A detection against an odometry point `q` seen from `pose`, in bearing and
/// log-range: the Jacobian of `(bearing, ln range)` with respect to `q`'s position
/// and the innovation `(wrap(b - b_q), ln r - ln r_q)`; `None` within 1 mm of the
/// follower (no bearing) or for a zero range.
pub(super) fn polar_innovation(pose: &OdomPose, d: &RabReading, q: (f64, f64)) -> Option<PolarInnovation> {
    let (dx, dy) = (q.0 - pose.x, q.1 - pose.y);
    let rho2 = dx * dx + dy * dy;
    if rho2 < 1e-6 || d.range_m < 1e-6 {
        return None;
    }
    let h = [[-dy / rho2, dx / rho2], [dx / rho2, dy / rho2]];
    let nu = (
        wrap_angle(d.bearing_rad - (atan2(dy, dx) - pose.theta)),
        crate::math::ln(d.range_m) - 0.5 * crate::math::ln(rho2),
    );
    Some(PolarInnovation { jacobian: h, nu })
}

/// Inverse of a 4x4 matrix by Gauss-Jordan elimination with partial pivoting, or
/// `None` if it is singular.
pub(super) fn inverse4(m: &[[f64; 4]; 4]) -> Option<[[f64; 4]; 4]> {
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
}
