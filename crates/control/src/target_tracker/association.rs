//! Which of a period's detections updates the track: mirror rejection across the
//! walls the follower senses with its own returns (image-source geometry), the gate
//! on the innovation covariance, the nearest gated copy, and the manoeuvre detector.

use super::kalman::{PolarInnovation, polar_innovation};
use super::{TargetTracker, TrackUpdate};
use crate::kinematics::OdomPose;
use crate::math::{atan2, cos, sin, sqrt, wrap_angle};
use crate::{RabReading, RobotId};

/// A manoeuvre is declared when the smoothed bearing innovation of the nearest copy
/// exceeds this many standard deviations ...
pub(super) const MANOEUVRE_THRESHOLD: f64 = 1.5;
/// ... and the constant-velocity model's acceleration noise is then this many times
/// larger, so the track keeps up with a target turning at a corner.
pub(super) const MANOEUVRE_ACCEL_SCALE: f64 = 4.0;
/// Weight of the newest bearing innovation in the smoothed one (about 3 periods).
pub(super) const MANOEUVRE_GAIN: f64 = 0.3;

/// Most wall returns considered for mirror prediction. A constant, not a parameter:
/// it sizes a fixed array on the stack (no allocator), and the e-puck's eight IR
/// sensors' worth of walls is already more than a period's own returns show.
const MAX_WALLS: usize = 8;

/// A wall the follower senses through one of its own returns: the point the
/// return came from and the unit normal from the follower toward it (odometry frame).
#[derive(Debug, Clone, Copy, Default)]
struct SensedWall {
    /// Where the return came from, m.
    point: (f64, f64),
    /// Unit outward normal (follower to wall).
    normal: (f64, f64),
}

impl TargetTracker {
    /// A board reading `d` of the target corrected by the blend the track predicts
    /// ([`super::TargetTrackerParams::blended`]): the direct copy from the track's
    /// position and one mirror image across each sensed wall the target is on the
    /// follower's side of, each weighted by its intensity (`1 / path`, times
    /// `mirror_reflectivity` for a mirror), blend into the bearing of their
    /// intensity-weighted unit vectors (the firmware's `atan2` over receivers summing
    /// every copy: for a broad lobe, proportional to that sum) and the range of
    /// their summed intensity. The reading moves by the direct prediction less the
    /// blended one. `d` as it is without a track or when no mirror is predicted.
    fn deblend(&self, pose: &OdomPose, d: &RabReading, walls: &[SensedWall]) -> RabReading {
        if !self.params.blended || !self.initialised {
            return *d;
        }
        let t = self.position();
        let (bd, ld) = pose.polar_of(t);
        if ld <= 1e-6 {
            return *d;
        }
        let (mut sx, mut sy, mut sum) = (cos(bd) / ld, sin(bd) / ld, 1.0 / ld);
        let mut mirrors = 0;
        for &SensedWall { point: w, normal: n } in walls {
            let side = (t.0 - w.0) * n.0 + (t.1 - w.1) * n.1;
            if side >= 0.0 {
                continue;
            }
            let m = (t.0 - 2.0 * side * n.0, t.1 - 2.0 * side * n.1);
            let (bm, lm) = pose.polar_of(m);
            if lm <= 1e-6 || !self.behind_is_reliable(pose, w, bm) {
                continue;
            }
            let i = self.params.mirror_reflectivity / lm;
            sx += i * cos(bm);
            sy += i * sin(bm);
            sum += i;
            mirrors += 1;
        }
        if mirrors == 0 {
            return *d;
        }
        let bb = atan2(sy, sx);
        let lb = 1.0 / sum;
        RabReading {
            bearing_rad: wrap_angle(d.bearing_rad - wrap_angle(bb - bd)),
            range_m: d.range_m * ld / lb,
            sender: d.sender,
        }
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
            crate::math::ln(d.range_m / r) / self.params.log_range_sigma
        } else {
            0.0
        };
        db * db + dr * dr
    }

    /// Bearing innovation of a detection against the track, in standard deviations
    /// of its predicted spread (`H P H' + R`, bearing part).
    fn bearing_innovation_sd(&self, pose: &OdomPose, d: &RabReading) -> f64 {
        let Some(PolarInnovation { jacobian: h, nu }) = polar_innovation(pose, d, self.position()) else {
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
        let Some(PolarInnovation { jacobian: h, nu }) = polar_innovation(pose, d, q) else {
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

    /// One period: predict by `dt`, then associate this period's detections with the
    /// track, rejecting mirror images across the walls the follower senses itself
    /// (its own returns: detections with sender `self_id`).
    pub fn step(&mut self, pose: &OdomPose, rab: &[RabReading], self_id: RobotId, dt: f64) -> TrackUpdate {
        self.since_update_s += dt;
        if self.initialised {
            self.predict(dt);
        }
        // the walls the follower senses: a point and the outward normal (robot -> wall)
        let mut walls = [SensedWall::default(); MAX_WALLS];
        let mut nw = 0;
        // the follower's own signal also returns from the target's body, along the
        // target's bearing and at about its range less its radius: such a return is
        // not a wall (a wall behind the target, on that bearing, reads farther)
        let sb3 = 3.0 * self.params.bearing_sigma_rad;
        let track = self.initialised.then(|| pose.polar_of(self.position()));
        let near_target = |b: f64, r: f64| {
            track.is_some_and(|(tb, tr)| {
                wrap_angle(b - tb).abs() < sb3 && r < tr + self.params.body_return_margin_m
            })
        };
        for d in rab.iter().filter(|d| d.sender == self_id) {
            if nw < MAX_WALLS && d.range_m > 1e-6 && !near_target(d.bearing_rad, d.range_m) {
                let w = pose.point_at(d.bearing_rad, d.range_m);
                let a = pose.theta + d.bearing_rad;
                walls[nw] = SensedWall { point: w, normal: (cos(a), sin(a)) };
                nw += 1;
            }
        }
        // a copy that appears behind a wall the follower senses cannot have come
        // straight: it is a mirror image
        let behind_wall = |d: &RabReading| {
            let here = pose.point_at(d.bearing_rad, d.range_m);
            walls[..nw].iter().any(|&SensedWall { point: w, normal: n }| {
                (here.0 - w.0) * n.0 + (here.1 - w.1) * n.1 > self.params.behind_wall_margin_m
                    && self.behind_is_reliable(pose, w, d.bearing_rad)
            })
        };
        let restart = !self.initialised || self.since_update_s > self.params.coast_limit_s;
        let mut rejected = 0u8;
        let mut best: Option<(usize, f64)> = None;
        let t = self.position();
        // the walls a reading's predicted blend is taken over (none without a track)
        let walls: &[SensedWall] = if restart { &[] } else { &walls[..nw] };
        for (i, d) in rab.iter().enumerate().filter(|(_, d)| d.sender == self.target) {
            let d = &self.deblend(pose, d, walls);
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
                walls.iter().any(|&SensedWall { point: w, normal: n }| {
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
                let z = self.bearing_innovation_sd(pose, &self.deblend(pose, d, walls));
                self.manoeuvre += MANOEUVRE_GAIN * (z.clamp(-4.0, 4.0) - self.manoeuvre);
            }
        } else {
            self.manoeuvre = 0.0;
        }
        match best {
            Some((i, _)) => {
                let d = self.deblend(pose, &rab[i], walls);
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
