//! The follower: moving-target tracking, paper eq. (8)-(9) (section 3.1), with the
//! obstacle avoidance of Fig. 3 (section 3.2) and the mirror-target filter of
//! section 4.4.
//!
//! # Signs
//! `phi_f` is the bearing of the target (CCW positive). Eq. (8) gives
//! `omega_fR - omega_fL = -2 omega_f_phi`, a counter-clockwise turn when positive, so
//! facing a target on the left (`phi_f > 0`) needs `omega_f_phi < 0`: we use
//! `omega_f_phi = -(k_p_phi phi_f + k_d_phi dphi_f/dt)`. The distance term
//! `omega_fd = k_p_d (d - D) + k_d_d d(d)/dt` drives forward when too far and
//! backward when too close.
//!
//! # Lost target
//! When no detection carries the target's id (out of range, blocked, packet loss),
//! the follower keeps its last tracking command for up to
//! [`TrackParams::lost_hold_s`] (a lost packet or two must not stop it); after that
//! it stops advancing and turns on the spot toward the side where it last saw the
//! target, at [`TrackParams::search_turn_rad_s`]. Both count as
//! [`Mode::TargetLost`]. Obstacle avoidance keeps priority.
//!
//! # Beyond the paper
//! [`MirrorFilter::Gated`] tracks the target with a Kalman filter in the follower's
//! odometry frame and rejects detections where a mirror image of the target must
//! appear ([`crate::tracker`]); the follower then steers on the filtered estimate and
//! coasts on the prediction when only a mirror is received. [`TrackMode::Path`]
//! follows the target's remembered path instead of pursuing its current position
//! ([`crate::path`]). Odometry is dead-reckoned from the follower's own wheel
//! commands (an e-puck's stepper motors report exactly those steps).
//!
//! A path follower's obstacle avoidance stays the safety layer, with changes for a
//! robot that drives along a path with the gated tracker (docs/model.md, "The
//! safety layer in path mode"):
//! it waits for, or gives way to, its own target seen by the IR; robots other than
//! its target beside it are not obstacles; it keeps the side it chose for up to a
//! quarter turn; and with nothing straight ahead it turns away while driving on.

use crate::epuck::IR_ANGLES_RAD;
use crate::kinematics::OdomPose;
use crate::math::wrap_angle;
use crate::path::{Trail, pursue};
use crate::tracker::{HISTORY, Tracker, TrackerParams};
use crate::wall_follow::saturate;
use crate::{Controller, Decision, IR_COUNT, Mode, Readings, RobotId, WheelCommand};

/// How the follower moves toward its target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackMode {
    /// The paper's eq. (8)-(9): face the target's current position, hold distance `D`.
    Pursuit,
    /// Follow the target's remembered path, holding `D` along the path.
    Path,
}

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

/// Parameters of the follower. Defaults reproduce the paper's experiment (section 4.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackParams {
    /// Id of the robot to follow.
    pub target: RobotId,
    /// `D`: centre-to-centre distance to hold, m (paper: 0.10).
    pub distance_m: f64,
    /// Obstacle threshold on raw IR values (paper: 150).
    pub ir_threshold: u16,
    /// Mirror-target filter (paper: [`MirrorFilter::Farther`]).
    pub mirror_filter: MirrorFilter,
    /// `k_p` of the angle term `omega_f_phi`, wheel rad/s per rad (default 5).
    pub kp_phi: f64,
    /// Derivative gain of the angle term, wheel rad/s per rad/s (default 0).
    pub kd_phi: f64,
    /// `k_p` of the distance term `omega_fd`, wheel rad/s per m (default 150).
    pub kp_d: f64,
    /// Derivative gain of the distance term, wheel rad/s per m/s (default 0).
    pub kd_d: f64,
    /// Wheel speed limit, rad/s (6.28 = 1000 steps/s).
    pub max_wheel_rad_s: f64,
    /// Forward wheel speed while avoiding, rad/s (default 0.5: mostly a turn on the spot).
    pub avoid_forward_rad_s: f64,
    /// Half the wheel speed difference while avoiding, rad/s (default 3.0).
    pub avoid_turn_rad_s: f64,
    /// Half the wheel speed difference while the target is lost, rad/s (default 1.5).
    pub search_turn_rad_s: f64,
    /// How long the last tracking command is kept when the target is not received, s
    /// (default 0.5).
    pub lost_hold_s: f64,
    /// Pursuit (the paper) or path following.
    pub mode: TrackMode,
    /// Path mode: pure-pursuit look-ahead along the remembered path, m (default 0.05).
    pub lookahead_m: f64,
    /// Path mode: turn rate toward a goal behind the robot, rad/s per rad (default 4).
    pub turn_gain: f64,
    /// Wheel radius for odometry, m (e-puck 0.0205; set from the body).
    pub wheel_radius_m: f64,
    /// Axle length for odometry, m (e-puck 0.053; set from the body).
    pub axle_m: f64,
    /// The gated tracker's parameters.
    pub tracker: TrackerParams,
    /// Path mode: fraction of the target's estimated speed fed forward (default 0.5).
    pub feed_forward: f64,
    /// Path mode: how long after the target passes a point the trail remembers it,
    /// s (default 0.64). The point is the tracker's fixed-lag (Rauch-Tung-Striebel)
    /// smoothed estimate, which uses the detections of that interval; 0 remembers
    /// the filtered estimate at once.
    pub smoothing_s: f64,
}

impl Default for TrackParams {
    fn default() -> Self {
        TrackParams {
            target: 0,
            distance_m: 0.10,
            ir_threshold: 150,
            mirror_filter: MirrorFilter::Farther,
            kp_phi: 5.0,
            kd_phi: 0.0,
            kp_d: 150.0,
            kd_d: 0.0,
            max_wheel_rad_s: crate::epuck::MAX_WHEEL_RAD_S,
            avoid_forward_rad_s: 0.5,
            avoid_turn_rad_s: 3.0,
            search_turn_rad_s: 1.5,
            lost_hold_s: 0.5,
            mode: TrackMode::Pursuit,
            lookahead_m: 0.05,
            turn_gain: 4.0,
            wheel_radius_m: crate::epuck::WHEEL_RADIUS_M,
            axle_m: crate::epuck::AXLE_M,
            tracker: TrackerParams::default(),
            feed_forward: 0.5,
            smoothing_s: 0.64,
        }
    }
}

/// A path follower yields to (waits for) an IR obstacle that is its own target: the
/// target estimated closer than `D` plus this, m ...
const YIELD_MARGIN_M: f64 = 0.02;
/// ... and within this bearing of straight ahead, rad (the front sensors' field).
const YIELD_BEARING_RAD: f64 = 1.2;
/// Longest wait for a target seen as an obstacle before avoiding it anyway, s.
const YIELD_MAX_S: f64 = 1.0;

/// A path follower waiting for its target backs away from it when the target comes
/// nearer faster than this, m/s, ...
const BACK_OFF_CLOSING_M_S: f64 = 0.02;
/// ... at this speed, m/s, if its rear IR sensors (ps3, ps4) see nothing.
const BACK_OFF_SPEED_M_S: f64 = 0.03;

/// A robot received nearer than this, m, ...
const ROBOT_BESIDE_RANGE_M: f64 = 0.15;
/// ... within this of a sensor's bearing, rad, is what that sensor sees.
const ROBOT_BESIDE_BEARING_RAD: f64 = 0.6;

/// A path follower keeps turning to the side it chose for at most this, rad.
const AVOID_TURN_BUDGET_RAD: f64 = core::f64::consts::FRAC_PI_2;

/// Path mode: the look-ahead point is the farthest, up to `lookahead_m` along the
/// trail, whose chord from the follower's projection keeps the trail within this,
/// m ...
const CORNER_TOL_M: f64 = 0.003;
/// ... but at least this far along, m.
const CORNER_MIN_M: f64 = 0.015;

/// Spacing of the points a path follower remembers, m.
const TRAIL_STEP_M: f64 = 0.01;

/// What a follower knows of its target in one period: bearing (rad), range (m),
/// odometry-frame position, index of the detection used.
type Seen = Option<(f64, f64, (f64, f64), Option<usize>)>;

/// Which way Fig. 3 turns for a set of IR readings, if any sensor exceeds the threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Avoid {
    /// Obstacle on the right: turn left.
    TurnLeft,
    /// Obstacle on the left: turn right.
    TurnRight,
}

/// Fig. 3: the obstacle test. Right-side sensors are ps0-ps2, left-side ps5-ps7; the
/// rear pair ps3/ps4 does not block forward motion and is not used. When both sides
/// exceed the threshold, the side with the stronger reading wins.
pub fn obstacle(ir_raw: &[u16; IR_COUNT], threshold: u16) -> Option<Avoid> {
    let right = ir_raw[0].max(ir_raw[1]).max(ir_raw[2]);
    let left = ir_raw[5].max(ir_raw[6]).max(ir_raw[7]);
    if right > threshold && right >= left {
        Some(Avoid::TurnLeft)
    } else if left > threshold {
        Some(Avoid::TurnRight)
    } else {
        None
    }
}

/// The follower of eq. (8)-(9) with Fig. 3 avoidance.
#[derive(Debug, Clone)]
pub struct Track {
    params: TrackParams,
    last: Option<(f64, f64)>,
    last_bearing: f64,
    /// last tracking command and how long the target has been missing, s
    last_command: Option<WheelCommand>,
    missing_s: f64,
    /// own pose by dead reckoning, and the wheel command being applied
    odom: OdomPose,
    applied: WheelCommand,
    tracker: Tracker,
    trail: Trail,
    /// how long the follower has been waiting for its target ahead, s
    yield_s: f64,
    /// path mode: the way it is turning away from an obstacle, until clear
    avoiding: Option<(Avoid, f64)>,
}

impl Track {
    /// A follower with the given parameters.
    pub fn new(params: TrackParams) -> Self {
        Track {
            params,
            last: None,
            last_bearing: 0.0,
            last_command: None,
            missing_s: 0.0,
            odom: OdomPose::default(),
            applied: WheelCommand::default(),
            tracker: Tracker::new(params.target, params.tracker),
            trail: Trail::new(TRAIL_STEP_M),
            yield_s: 0.0,
            avoiding: None,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &TrackParams {
        &self.params
    }

    /// The follower's own pose by dead reckoning (its odometry frame).
    pub fn odometry(&self) -> OdomPose {
        self.odom
    }

    /// The target tracker (its estimate is in the odometry frame).
    pub fn tracker(&self) -> &Tracker {
        &self.tracker
    }

    /// Path mode: the remembered path of the target, in the odometry frame.
    pub fn trail(&self) -> &Trail {
        &self.trail
    }

    /// Index of the target detection to steer toward, per the mirror filter (none or
    /// farther; the gated filter uses its tracker, see [`Controller::step`]).
    pub fn select_target(&self, readings: &Readings<'_>) -> Option<usize> {
        let target = self.params.target;
        let mut it = readings.rab.iter().enumerate().filter(|(_, d)| d.sender == target);
        match self.params.mirror_filter {
            MirrorFilter::None => it.next().map(|(i, _)| i),
            MirrorFilter::Farther | MirrorFilter::Gated => it
                .fold(None::<(usize, f64)>, |best, (i, d)| match best {
                    Some((_, r)) if r <= d.range_m => best,
                    _ => Some((i, d.range_m)),
                })
                .map(|(i, _)| i),
        }
    }

    /// Path mode: how many periods behind the newest the smoother's estimate is
    /// remembered, from [`TrackParams::smoothing_s`] (at most [`HISTORY`] - 1).
    fn smoothing_lag(&self, dt_s: f64) -> usize {
        if dt_s <= 0.0 || self.params.smoothing_s <= 0.0 {
            return 0;
        }
        (libm::round(self.params.smoothing_s / dt_s) as usize).min(HISTORY - 1)
    }

    /// Eq. (8)-(9) for a target at bearing `phi_f` (rad) and range `d` (m).
    /// `elapsed_s` is the time since the previous target sample.
    fn track(&mut self, phi_f: f64, d: f64, elapsed_s: f64) -> (f64, f64) {
        let p = &self.params;
        let e_d = d - p.distance_m;
        let (dphi, dd) = match self.last {
            Some((lp, ld)) if elapsed_s > 0.0 => (wrap_angle(phi_f - lp) / elapsed_s, (e_d - ld) / elapsed_s),
            _ => (0.0, 0.0),
        };
        self.last = Some((phi_f, e_d));
        let omega_f_phi = -(p.kp_phi * phi_f + p.kd_phi * dphi);
        let omega_fd = p.kp_d * e_d + p.kd_d * dd;
        // eq. (8) with eq. (9): omega'_f_phi = -omega_f_phi
        (omega_f_phi + omega_fd, -omega_f_phi + omega_fd)
    }
}

impl Track {
    /// This period's observation of the target.
    fn observe(&mut self, readings: &Readings<'_>) -> Seen {
        let path = self.params.mode == TrackMode::Path;
        match self.params.mirror_filter {
            MirrorFilter::None | MirrorFilter::Farther => {
                let chosen = self.select_target(readings);
                if path {
                    // a path follower remembers smoothed positions, not raw detections
                    self.tracker.step_with(&self.odom, readings.rab, chosen, readings.dt_s);
                }
                chosen.map(|i| {
                    let d = readings.rab[i];
                    let pos = if path {
                        self.tracker.position()
                    } else {
                        self.odom.point_at(d.bearing_rad, d.range_m)
                    };
                    (d.bearing_rad, d.range_m, pos, Some(i))
                })
            }
            MirrorFilter::Gated => {
                let u = self.tracker.step(&self.odom, readings.rab, readings.self_id, readings.dt_s);
                if !self.tracker.is_initialised()
                    || self.tracker.since_update_s() > self.params.tracker.coast_limit_s
                {
                    return None;
                }
                let pos = self.tracker.position();
                let (b, r) = self.odom.polar_of(pos);
                Some((b, r, pos, u.used))
            }
        }
    }

    /// Whether the path follower's safety layer and corner-aware look-ahead apply:
    /// path mode with the gated tracker. They rely on a track of the target that is
    /// not a mirror image and on a clean trail; with the farther filter, which lets
    /// mirror images through (path + farther locks on one about a tenth of the
    /// time), waiting for the "target" left a follower standing in its leader's way,
    /// and each mirror jump of the trail read as a corner.
    fn path_safety(&self) -> bool {
        self.params.mode == TrackMode::Path && self.params.mirror_filter == MirrorFilter::Gated
    }

    /// How fast the tracked target comes nearer, m/s (negative: going away).
    fn closing_speed(&self) -> f64 {
        let (t, (vx, vy)) = (self.tracker.position(), self.tracker.velocity());
        let (dx, dy) = (t.0 - self.odom.x, t.1 - self.odom.y);
        -(dx * vx + dy * vy) / libm::hypot(dx, dy).max(1e-6)
    }

    /// Path mode: the IR readings with the side and diagonal sensors (ps1, ps2, ps5,
    /// ps6) that face a robot other than the target, received close by over range
    /// & bearing, set to 0. Such a robot beside or behind (the next one in a convoy)
    /// is not in the way of a robot driving on; counted as an obstacle, it kept a
    /// convoy robot turning on the spot, each turn bringing it into another sensor.
    fn without_robots_beside(&self, readings: &Readings<'_>) -> [u16; IR_COUNT] {
        let mut ir = readings.ir_raw;
        for k in [1, 2, 5, 6] {
            let faces_robot = readings.rab.iter().any(|d| {
                d.sender != self.params.target
                    && d.sender != readings.self_id
                    && d.range_m < ROBOT_BESIDE_RANGE_M
                    && wrap_angle(d.bearing_rad - IR_ANGLES_RAD[k]).abs() < ROBOT_BESIDE_BEARING_RAD
            });
            if faces_robot {
                ir[k] = 0;
            }
        }
        ir
    }

    /// Path mode: wheel speeds that follow the remembered path, holding `D` along it.
    fn follow_path(&mut self, target: (f64, f64), lag: usize) -> (f64, f64) {
        let p = self.params;
        let me = (self.odom.x, self.odom.y);
        let (goal, along) = match self.trail.project(me) {
            Some((k, c, rest)) => {
                let last = self.trail.get(self.trail.len() - 1);
                let tail = libm::hypot(target.0 - last.0, target.1 - last.1);
                // behind the trail's start (the follower has not reached the path yet):
                // the gap to it counts too
                let first = self.trail.get(0);
                let gap = if k == 0 && c == first { libm::hypot(me.0 - c.0, me.1 - c.1) } else { 0.0 };
                // the goal does not cut a corner the target turned (corner-aware
                // look-ahead); only on the gated tracker's trail: the farther filter
                // lets mirror images through, and each of their jumps would read as
                // a corner
                let goal = if self.path_safety() {
                    self.trail.ahead_straight(k, c, p.lookahead_m, CORNER_MIN_M, CORNER_TOL_M)
                } else {
                    self.trail.ahead(k, c, p.lookahead_m)
                };
                (goal.unwrap_or(target), gap + rest + tail)
            }
            None => (target, self.odom.polar_of(target).1),
        };
        // a path is never shorter than the straight line (a noisy start of the trail
        // could make it look so, and the follower would back away)
        let along = along.max(self.odom.polar_of(target).1);
        // speed: feed-forward of part of the target's estimated speed (the estimate lags
        // when the target stops to turn) plus the spacing error
        let (vx, vy) = self.tracker.velocity();
        let ff = p.feed_forward * libm::hypot(vx, vy);
        let v_max = p.max_wheel_rad_s * p.wheel_radius_m;
        // D along the path, and never closer than D in a straight line either (round a
        // corner the path is longer than the line; closer, the follower's IR would see
        // its target)
        let straight = self.odom.polar_of(target).1;
        let v_along = ff + p.wheel_radius_m * p.kp_d * (along - p.distance_m);
        let v_line = ff + p.wheel_radius_m * p.kp_d * (straight - p.distance_m);
        // a path follower stops rather than backs up: its rear is not watched (Fig. 3
        // avoids obstacles ahead) and a convoy behind it would be hit
        let mut v = if straight < p.distance_m { v_along.min(v_line) } else { v_along }.clamp(0.0, v_max);
        if self.tracker.history_len() <= lag {
            // a young track (a few noisy ranges): wait until it has smoothed its
            // first trail point rather than drive on one reading into the target
            v = 0.0;
        }
        let (v, w) = if v <= 0.0 { (v, 0.0) } else { pursue(&self.odom, goal, v, p.turn_gain) };
        let half = 0.5 * w * p.axle_m;
        ((v - half) / p.wheel_radius_m, (v + half) / p.wheel_radius_m)
    }

    fn decide(&mut self, readings: &Readings<'_>, seen: Seen, elapsed: f64) -> Decision {
        let p = self.params;
        let ir = if self.path_safety() { self.without_robots_beside(readings) } else { readings.ir_raw };
        if let Some(a) = obstacle(&ir, p.ir_threshold) {
            // a path follower that sees its own target ahead, closer than D, waits
            // for it instead of turning away from the path (with the gated tracker:
            // the farther filter's estimate may be a mirror image, and waiting on it
            // left a follower standing in its leader's way)
            if self.path_safety()
                && let Some((b, r, _, _)) = seen
                && r < p.distance_m + YIELD_MARGIN_M
                && b.abs() < YIELD_BEARING_RAD
                && self.yield_s < YIELD_MAX_S
            {
                self.yield_s += readings.dt_s;
                self.last_command = None;
                let rear_clear = readings.ir_raw[3].max(readings.ir_raw[4]) <= p.ir_threshold;
                let back = if rear_clear && self.closing_speed() > BACK_OFF_CLOSING_M_S {
                    // it comes toward the follower (turning back, or out of an acute
                    // corner whose exit passes near its entry): give way, straight back
                    -BACK_OFF_SPEED_M_S / p.wheel_radius_m
                } else {
                    0.0
                };
                let wheels = WheelCommand { left_rad_s: back, right_rad_s: back };
                return Decision { wheels, mode: Mode::Avoiding, steered_to: None };
            }
            self.yield_s = 0.0;
            self.last = None;
            self.last_command = None;
            // a path follower keeps the side it chose until it is clear: between two
            // walls (an acute corner) the stronger side alternates and Fig. 3 would
            // dither in place for ever
            let a = if self.path_safety() {
                // ... for at most a quarter turn: then the stronger side again (a
                // robot that turned round would face the one following it)
                let (side, start) = *self.avoiding.get_or_insert((a, self.odom.theta));
                if wrap_angle(self.odom.theta - start).abs() > AVOID_TURN_BUDGET_RAD {
                    self.avoiding = Some((a, self.odom.theta));
                    a
                } else {
                    side
                }
            } else {
                a
            };
            let t = match a {
                Avoid::TurnLeft => p.avoid_turn_rad_s,
                Avoid::TurnRight => -p.avoid_turn_rad_s,
            };
            // a path follower with only a side or diagonal sensor over the threshold
            // (a wall alongside, nothing straight ahead) turns away while it drives
            // on: turning on the spot there, then back to its path, it crept along
            // the wall at a few millimetres a second
            let clear_ahead = ir[0].max(ir[7]) <= p.ir_threshold;
            let forward =
                if self.path_safety() && clear_ahead { p.avoid_turn_rad_s } else { p.avoid_forward_rad_s };
            return Decision {
                wheels: saturate(forward - t, forward + t, p.max_wheel_rad_s),
                mode: Mode::Avoiding,
                steered_to: None,
            };
        }
        self.yield_s = 0.0;
        self.avoiding = None;
        match seen {
            Some((b, r, pos, used)) => {
                let (l, rr) = match p.mode {
                    TrackMode::Pursuit => self.track(b, r, elapsed),
                    TrackMode::Path => self.follow_path(pos, self.smoothing_lag(readings.dt_s)),
                };
                let wheels = saturate(l, rr, p.max_wheel_rad_s);
                self.last_command = Some(wheels);
                Decision { wheels, mode: Mode::Tracking, steered_to: used }
            }
            None => {
                if let Some(wheels) = self.last_command
                    && self.missing_s <= p.lost_hold_s
                {
                    return Decision { wheels, mode: Mode::TargetLost, steered_to: None };
                }
                self.last = None;
                self.last_command = None;
                let t = if self.last_bearing >= 0.0 { p.search_turn_rad_s } else { -p.search_turn_rad_s };
                Decision {
                    wheels: saturate(-t, t, p.max_wheel_rad_s),
                    mode: Mode::TargetLost,
                    steered_to: None,
                }
            }
        }
    }
}

impl Controller for Track {
    fn step(&mut self, readings: &Readings<'_>) -> Decision {
        let p = self.params;
        // dead-reckon the command applied during the last period
        self.odom.advance(
            self.applied.left_rad_s,
            self.applied.right_rad_s,
            readings.dt_s,
            p.wheel_radius_m,
            p.axle_m,
        );
        let seen = self.observe(readings);
        let elapsed = readings.dt_s + self.missing_s;
        if self.tracker.take_restarted() {
            // a new track: the old remembered path may belong to something else
            self.trail.clear();
        }
        if let Some((b, _, pos, used)) = seen {
            self.last_bearing = b;
            self.missing_s = 0.0;
            // remember where the target was, as the detections since tell it
            if p.mode == TrackMode::Path {
                let lag = self.smoothing_lag(readings.dt_s);
                if lag == 0 {
                    // no smoothing: where the target was seen, not where it was predicted
                    if used.is_some() {
                        self.trail.push(pos);
                    }
                } else {
                    // the point `lag` periods old becomes final; the younger ones are
                    // re-estimated from every detection since, each period
                    self.trail.reset_tail();
                    let mut recent = [(0.0, 0.0); HISTORY];
                    let n = self.tracker.smoothed_recent(lag, |k, q| recent[k] = q);
                    if n > lag {
                        self.trail.push(recent[lag]);
                        self.trail.commit();
                    }
                    for &q in recent[..n.min(lag)].iter().rev() {
                        self.trail.push(q);
                    }
                }
            }
        } else {
            self.missing_s += readings.dt_s;
        }
        let decision = self.decide(readings, seen, elapsed);
        self.applied = decision.wheels;
        decision
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RabReading;

    fn readings<'a>(rab: &'a [RabReading], ir: [u16; 8]) -> Readings<'a> {
        Readings { dt_s: 0.032, ir_raw: ir, rab, self_id: 1 }
    }

    fn det(b: f64, r: f64, s: RobotId) -> RabReading {
        RabReading { bearing_rad: b, range_m: r, sender: s }
    }

    #[test]
    fn faces_target_on_the_left() {
        let mut t = Track::new(TrackParams { target: 0, ..Default::default() });
        let rab = [det(0.5, 0.10, 0)];
        let d = t.step(&readings(&rab, [0; 8]));
        assert_eq!(d.mode, Mode::Tracking);
        assert!(d.wheels.right_rad_s > d.wheels.left_rad_s);
    }

    #[test]
    fn holds_distance() {
        let mut t = Track::new(TrackParams::default());
        let far = [det(0.0, 0.15, 0)];
        let w = t.step(&readings(&far, [0; 8])).wheels;
        assert!(w.left_rad_s > 0.0 && (w.left_rad_s - w.right_rad_s).abs() < 1e-12);
        let mut t = Track::new(TrackParams::default());
        let near = [det(0.0, 0.05, 0)];
        assert!(t.step(&readings(&near, [0; 8])).wheels.left_rad_s < 0.0);
    }

    #[test]
    fn fig3_avoidance_turns_away() {
        let mut t = Track::new(TrackParams::default());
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
    fn farther_filter_keeps_nearest_copy_of_target() {
        let rab = [det(0.8, 0.14, 0), det(0.0, 0.5, 7), det(0.0, 0.10, 0)];
        let r = readings(&rab, [0; 8]);
        let f = Track::new(TrackParams { mirror_filter: MirrorFilter::Farther, ..Default::default() });
        assert_eq!(f.select_target(&r), Some(2));
        let n = Track::new(TrackParams { mirror_filter: MirrorFilter::None, ..Default::default() });
        assert_eq!(n.select_target(&r), Some(0));
    }

    #[test]
    fn lost_target_turns_toward_last_bearing() {
        let mut t = Track::new(TrackParams::default());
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

#[cfg(test)]
mod path_tests {
    use super::*;
    use crate::RabReading;
    use crate::kinematics::OdomPose;

    /// A path follower with the gated tracker, otherwise the defaults.
    fn path_gated() -> Track {
        Track::new(TrackParams {
            mode: TrackMode::Path,
            mirror_filter: MirrorFilter::Gated,
            ..Default::default()
        })
    }

    /// A target driving straight, turning 90 degrees left on an arc of 8 cm, then
    /// straight again; the follower, with perfect readings, integrates its own true
    /// motion. Returns the worst distance to the target's path and the final spacing.
    fn run(mode: TrackMode) -> (f64, f64) {
        let mut f = Track::new(TrackParams {
            target: 0,
            mode,
            mirror_filter: MirrorFilter::Gated,
            ..Default::default()
        });
        let mut me = OdomPose::default();
        let mut tgt = OdomPose { x: 0.12, y: 0.0, theta: 0.0 };
        let dt = 0.032;
        let (mut worst_dev, mut spacing) = (0.0f64, 0.0);
        // the target's path, including before the start, where the follower waits
        let mut trail = [(0.0, 0.0); 1024];
        let mut n = 0;
        for k in 0..20 {
            trail[n] = (-0.5 + k as f64 * 0.031, 0.0);
            n += 1;
        }
        for k in 0..600 {
            let t = k as f64 * dt;
            let w = if (3.0..4.5708).contains(&t) { 1.0 } else { 0.0 };
            let v = 0.08;
            let (l, r) = ((v - w * 0.0265) / 0.0205, (v + w * 0.0265) / 0.0205);
            tgt.advance(l, r, dt, 0.0205, 0.053);
            trail[n] = (tgt.x, tgt.y);
            n += 1;
            let (b, rng) = me.polar_of((tgt.x, tgt.y));
            let rab = [RabReading { bearing_rad: b, range_m: rng, sender: 0 }];
            let d = f.step(&Readings { dt_s: dt, ir_raw: [0; 8], rab: &rab, self_id: 1 });
            me.advance(d.wheels.left_rad_s, d.wheels.right_rad_s, dt, 0.0205, 0.053);
            if t > 2.0 {
                let dev = trail[..n]
                    .iter()
                    .map(|p| libm::hypot(p.0 - me.x, p.1 - me.y))
                    .fold(f64::INFINITY, f64::min);
                worst_dev = worst_dev.max(dev);
                spacing = rng;
            }
        }
        (worst_dev, spacing)
    }

    #[test]
    fn path_mode_waits_for_a_smoothed_track() {
        let mut f = path_gated();
        // the target far ahead: a path follower would drive, but not on a track younger
        // than the smoothing interval
        let rab = [RabReading { bearing_rad: 0.0, range_m: 0.3, sender: 0 }];
        let r = Readings { dt_s: 0.032, ir_raw: [0; 8], rab: &rab, self_id: 1 };
        for _ in 0..20 {
            let d = f.step(&r);
            assert_eq!(d.mode, Mode::Tracking);
            assert_eq!((d.wheels.left_rad_s, d.wheels.right_rad_s), (0.0, 0.0));
        }
        let d = f.step(&r);
        assert!(d.wheels.left_rad_s > 0.0 && d.wheels.right_rad_s > 0.0);
    }

    #[test]
    fn path_mode_keeps_turning_one_way_between_two_walls() {
        // in an acute corner the stronger side alternates: the paper's Fig. 3 turns
        // back and forth, a path follower keeps the side it chose until it is clear
        let mut f = path_gated();
        let rab = [RabReading { bearing_rad: 2.5, range_m: 0.3, sender: 0 }];
        let ir = |right: u16, left: u16| {
            let mut v = [50u16; 8];
            v[1] = right;
            v[6] = left;
            v
        };
        let step =
            |f: &mut Track, v: [u16; 8]| f.step(&Readings { dt_s: 0.032, ir_raw: v, rab: &rab, self_id: 1 });
        let first = step(&mut f, ir(400, 300)).wheels;
        assert!(first.right_rad_s > first.left_rad_s, "turns left, away from the right");
        let d = step(&mut f, ir(300, 400));
        assert_eq!((d.mode, d.wheels), (Mode::Avoiding, first), "still turns left");
        // clear: the next obstacle is judged afresh
        step(&mut f, ir(50, 50));
        let d = step(&mut f, ir(300, 400)).wheels;
        assert!(d.right_rad_s < d.left_rad_s, "turns right");
        // the paper's follower dithers
        let mut p = Track::new(TrackParams::default());
        let a = step(&mut p, ir(400, 300)).wheels;
        let b = step(&mut p, ir(300, 400)).wheels;
        assert!(a.right_rad_s > a.left_rad_s && b.right_rad_s < b.left_rad_s);
    }

    #[test]
    fn path_mode_waits_for_its_target_seen_as_an_obstacle() {
        // the target 8 cm ahead, close enough for the IR: a path follower waits
        // rather than turning off its path; the paper's follower turns away
        let rab = [RabReading { bearing_rad: 0.05, range_m: 0.08, sender: 0 }];
        let mut ir = [50u16; 8];
        ir[0] = 300;
        let r = Readings { dt_s: 0.032, ir_raw: ir, rab: &rab, self_id: 1 };
        let mut f = path_gated();
        let d = f.step(&r);
        assert_eq!((d.mode, d.wheels), (Mode::Avoiding, WheelCommand::default()));
        let mut p = Track::new(TrackParams::default());
        let d = p.step(&r).wheels;
        assert!(d.right_rad_s > d.left_rad_s);
    }

    #[test]
    fn path_mode_ignores_a_robot_beside_it_but_not_a_wall() {
        // ps2 (right side) over the threshold: a wall there makes the path follower
        // avoid (Fig. 3); a robot other than its target received there does not
        let mut ir = [50u16; 8];
        ir[2] = 400;
        let params =
            TrackParams { mode: TrackMode::Path, mirror_filter: MirrorFilter::Gated, ..Default::default() };
        let target = RabReading { bearing_rad: 0.0, range_m: 0.3, sender: 0 };
        let beside = RabReading { bearing_rad: -1.5, range_m: 0.08, sender: 2 };
        let mode = |rab: &[RabReading]| {
            let mut f = Track::new(params);
            f.step(&Readings { dt_s: 0.032, ir_raw: ir, rab, self_id: 1 }).mode
        };
        assert_eq!(mode(&[target]), Mode::Avoiding);
        assert_eq!(mode(&[target, beside]), Mode::Tracking);
        // the paper's follower avoids either
        let mut p = Track::new(TrackParams::default());
        let d = p.step(&Readings { dt_s: 0.032, ir_raw: ir, rab: &[target, beside], self_id: 1 });
        assert_eq!(d.mode, Mode::Avoiding);
    }

    #[test]
    fn path_mode_drives_on_past_a_wall_beside_it() {
        // a wall seen only by the front-right diagonal sensor (ps1): a path follower
        // turns away while moving on; the paper's follower mostly turns on the spot
        let mut ir = [50u16; 8];
        ir[1] = 400;
        let rab = [RabReading { bearing_rad: 0.0, range_m: 0.3, sender: 0 }];
        let r = Readings { dt_s: 0.032, ir_raw: ir, rab: &rab, self_id: 1 };
        let mut f = path_gated();
        let d = f.step(&r);
        assert_eq!(d.mode, Mode::Avoiding);
        let forward = |w: WheelCommand| 0.5 * (w.left_rad_s + w.right_rad_s);
        assert!(d.wheels.right_rad_s > d.wheels.left_rad_s && forward(d.wheels) > 1.0, "{:?}", d.wheels);
        let mut p = Track::new(TrackParams::default());
        let w = p.step(&r).wheels;
        assert!((forward(w) - TrackParams::default().avoid_forward_rad_s).abs() < 1e-12);
        // straight ahead (ps0) it turns on the spot, as Fig. 3 does
        let mut ir = [50u16; 8];
        ir[0] = 400;
        let mut f = path_gated();
        let w = f.step(&Readings { dt_s: 0.032, ir_raw: ir, rab: &rab, self_id: 1 }).wheels;
        assert!((forward(w) - TrackParams::default().avoid_forward_rad_s).abs() < 1e-12);
    }

    #[test]
    fn path_mode_follows_the_turn_and_keeps_up() {
        let (dev, spacing) = run(TrackMode::Path);
        assert!(dev < 0.01, "path deviation {dev}");
        assert!((spacing - 0.10).abs() < 0.03, "spacing {spacing}");
        let (dev_p, _) = run(TrackMode::Pursuit);
        assert!(dev_p > 2.0 * dev, "pursuit cuts the corner more: {dev_p} vs {dev}");
    }
}
