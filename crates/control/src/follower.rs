//! What the followers share: which robot they follow and how they see it (the mirror
//! filter of section 4.4, or beyond the paper the gated [`TargetTracker`]), their
//! odometry, and what they do when the target is lost.
//!
//! # Lost target
//! When no detection carries the target's id (out of range, blocked, packet loss),
//! a follower keeps its last tracking command for up to [`LostParams::hold_s`] (a
//! lost packet or two must not stop it); after that it stops advancing and turns on
//! the spot toward the side where it last saw the target, at
//! [`LostParams::search_turn_rad_s`]. Both count as [`Mode::TargetLost`]. Obstacle
//! avoidance keeps priority.
//!
//! Odometry is dead-reckoned from the follower's own wheel commands (an e-puck's
//! stepper motors report exactly those steps).

use crate::avoid::AvoidParams;
use crate::kinematics::OdomPose;
use crate::target_tracker::{TargetTracker, TargetTrackerParams};
use crate::wall_follow::saturate;
use crate::{Decision, Mode, Readings, RobotId, WheelCommand, epuck};

/// Which of the detections carrying the target's id to steer toward.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MirrorFilter {
    /// No filter: the first such detection the board delivers (its order is arbitrary).
    None,
    /// Section 4.4: drop the farther targets, keep the nearest (a mirror's path is longer).
    Farther,
    /// Beyond the paper: a gated Kalman track that rejects predicted mirror images.
    Gated,
}

/// The lost-target behaviour (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LostParams {
    /// How long the last tracking command is kept when the target is not received, s
    /// (default 0.5).
    pub hold_s: f64,
    /// Half the wheel speed difference while searching, rad/s (default 1.5).
    pub search_turn_rad_s: f64,
}

impl Default for LostParams {
    fn default() -> Self {
        LostParams { hold_s: 0.5, search_turn_rad_s: 1.5 }
    }
}

/// The parameters every follower has. Defaults reproduce the paper's experiment
/// (section 4.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowerParams {
    /// Id of the robot to follow.
    pub target: RobotId,
    /// `D`: centre-to-centre distance to hold, m (paper: 0.10).
    pub distance_m: f64,
    /// Mirror-target filter (paper: [`MirrorFilter::Farther`]).
    pub mirror_filter: MirrorFilter,
    /// The gated tracker's parameters (with [`MirrorFilter::Gated`], and a path
    /// follower's smoothing).
    pub tracker: TargetTrackerParams,
    /// Fig. 3 obstacle avoidance.
    pub avoid: AvoidParams,
    /// Lost-target behaviour.
    pub lost: LostParams,
    /// Wheel speed limit, rad/s (6.28 = 1000 steps/s).
    pub max_wheel_rad_s: f64,
    /// Wheel radius for odometry, m (e-puck 0.0205; set from the body).
    pub wheel_radius_m: f64,
    /// Axle length for odometry, m (e-puck 0.053; set from the body).
    pub axle_m: f64,
}

impl Default for FollowerParams {
    fn default() -> Self {
        FollowerParams {
            target: 0,
            distance_m: 0.10,
            mirror_filter: MirrorFilter::Farther,
            tracker: TargetTrackerParams::default(),
            avoid: AvoidParams::default(),
            lost: LostParams::default(),
            max_wheel_rad_s: epuck::MAX_WHEEL_RAD_S,
            wheel_radius_m: epuck::WHEEL_RADIUS_M,
            axle_m: epuck::AXLE_M,
        }
    }
}

/// What a follower knows of its target in one period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sighting {
    /// Bearing of the target from the follower, rad.
    pub bearing_rad: f64,
    /// Range of the target, m.
    pub range_m: f64,
    /// The target's position in the follower's odometry frame, m.
    pub position: (f64, f64),
    /// Index into [`Readings::rab`] of the detection it comes from (`None`: the
    /// gated tracker's prediction).
    pub used: Option<usize>,
}

/// Index of the target detection to steer toward per the mirror filter: the first
/// (none) or the nearest (farther; the gated filter seeds its track the same way).
pub fn select_target(filter: MirrorFilter, target: RobotId, readings: &Readings<'_>) -> Option<usize> {
    let mut it = readings.rab.iter().enumerate().filter(|(_, d)| d.sender == target);
    match filter {
        MirrorFilter::None => it.next().map(|(i, _)| i),
        MirrorFilter::Farther | MirrorFilter::Gated => it
            .fold(None::<(usize, f64)>, |best, (i, d)| match best {
                Some((_, r)) if r <= d.range_m => best,
                _ => Some((i, d.range_m)),
            })
            .map(|(i, _)| i),
    }
}

/// A follower's state that does not depend on how it moves: odometry, the target
/// tracker, the last command and how long the target has been missing.
#[derive(Debug, Clone)]
pub(crate) struct FollowerCore {
    pub params: FollowerParams,
    pub last_bearing: f64,
    /// last tracking command
    pub last_command: Option<WheelCommand>,
    /// how long the target has been missing, s
    pub missing_s: f64,
    /// own pose by dead reckoning, and the wheel command being applied
    pub odom: OdomPose,
    pub applied: WheelCommand,
    pub tracker: TargetTracker,
}

impl FollowerCore {
    pub fn new(params: FollowerParams) -> Self {
        FollowerCore {
            params,
            last_bearing: 0.0,
            last_command: None,
            missing_s: 0.0,
            odom: OdomPose::default(),
            applied: WheelCommand::default(),
            tracker: TargetTracker::new(params.target, params.tracker),
        }
    }

    /// Dead-reckons the command applied during the last period.
    pub fn advance_odometry(&mut self, dt_s: f64) {
        let p = &self.params;
        self.odom.advance(
            self.applied.left_rad_s,
            self.applied.right_rad_s,
            dt_s,
            p.wheel_radius_m,
            p.axle_m,
        );
    }

    /// The gated tracker's sighting: its estimate, unless it has none or has coasted
    /// longer than its limit.
    pub fn observe_gated(&mut self, readings: &Readings<'_>) -> Option<Sighting> {
        let u = self.tracker.step(&self.odom, readings.rab, readings.self_id, readings.dt_s);
        if !self.tracker.is_initialised() || self.tracker.since_update_s() > self.params.tracker.coast_limit_s
        {
            return None;
        }
        let position = self.tracker.position();
        let (bearing_rad, range_m) = self.odom.polar_of(position);
        Some(Sighting { bearing_rad, range_m, position, used: u.used })
    }

    /// Notes whether the target was seen this period.
    pub fn note(&mut self, seen: Option<&Sighting>, dt_s: f64) {
        match seen {
            Some(s) => {
                self.last_bearing = s.bearing_rad;
                self.missing_s = 0.0;
            }
            None => self.missing_s += dt_s,
        }
    }

    /// The last tracking command, while the target has been missing no longer than
    /// the hold time.
    pub fn holding(&self) -> Option<WheelCommand> {
        self.last_command.filter(|_| self.missing_s <= self.params.lost.hold_s)
    }

    /// Turns on the spot toward where the target was last seen (and forgets the
    /// last command).
    pub fn search(&mut self) -> Decision {
        self.last_command = None;
        let p = &self.params;
        let t = if self.last_bearing >= 0.0 { p.lost.search_turn_rad_s } else { -p.lost.search_turn_rad_s };
        Decision { wheels: saturate(-t, t, p.max_wheel_rad_s), mode: Mode::TargetLost, steered_to: None }
    }

    /// A tracking decision, remembered as the last command.
    pub fn tracking(&mut self, left: f64, right: f64, used: Option<usize>) -> Decision {
        let wheels = saturate(left, right, self.params.max_wheel_rad_s);
        self.last_command = Some(wheels);
        Decision { wheels, mode: Mode::Tracking, steered_to: used }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RabReading;

    #[test]
    fn farther_filter_keeps_nearest_copy_of_target() {
        let det = |b, r, s| RabReading { bearing_rad: b, range_m: r, sender: s };
        let rab = [det(0.8, 0.14, 0), det(0.0, 0.5, 7), det(0.0, 0.10, 0)];
        let r = Readings { dt_s: 0.032, ir_raw: [0; 8], rab: &rab, self_id: 1 };
        assert_eq!(select_target(MirrorFilter::Farther, 0, &r), Some(2));
        assert_eq!(select_target(MirrorFilter::None, 0, &r), Some(0));
        assert_eq!(select_target(MirrorFilter::None, 5, &r), None);
    }
}
