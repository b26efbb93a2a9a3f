//! The path follower (beyond the paper): it follows the target's remembered path
//! ([`crate::path`]) instead of pursuing its current position, holding `D` along the
//! path, so it turns where the target turned instead of cutting inside at concave
//! corners. The path is the [`TargetTracker`]'s fixed-lag (Rauch-Tung-Striebel)
//! smoothed estimate of where the target was. Target, mirror filter, lost target and
//! odometry are the followers' shared ones ([`crate::follower`]); obstacle avoidance
//! is Fig. 3's ([`crate::avoid`]).
//!
//! With the gated tracker ([`MirrorFilter::Gated`]) the avoidance stays the safety
//! layer, with changes for a robot that drives along a path (docs/model.md, "The
//! safety layer in path mode"): it waits for, or gives way to, its own target seen
//! by the IR; robots other than its target beside it are not obstacles; it keeps
//! the side it chose for up to a quarter turn; and with nothing straight ahead it
//! turns away while driving on. The look-ahead is then corner-aware as well.

use crate::avoid::{Avoid, obstacle, turn_away, without_robots_beside};
use crate::follower::{FollowerCore, FollowerParams, MirrorFilter, Sighting, select_target};
use crate::kinematics::OdomPose;
use crate::math::wrap_angle;
use crate::path::{Projection, Trail, pursue};
use crate::target_tracker::{HISTORY, TargetTracker};
use crate::{Controller, Decision, Mode, Readings, WheelCommand};

/// Parameters of the path follower.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathParams {
    /// Target, spacing `D`, mirror filter, avoidance, lost target, drive.
    pub follower: FollowerParams,
    /// Spacing gain: forward speed per m of spacing error along the path, as wheel
    /// rad/s per m (default 150, the pursuit's `k_p` of `omega_fd`).
    pub kp_d: f64,
    /// Pure-pursuit look-ahead along the remembered path, m (default 0.05).
    pub lookahead_m: f64,
    /// Turn rate toward a goal behind the robot, rad/s per rad (default 4).
    pub turn_gain: f64,
    /// Fraction of the target's estimated speed fed forward (default 0.5).
    pub feed_forward: f64,
    /// How long after the target passes a point the trail remembers it, s (default
    /// 0.64). The point is the tracker's fixed-lag (Rauch-Tung-Striebel) smoothed
    /// estimate, which uses the detections of that interval; 0 remembers the
    /// filtered estimate at once.
    pub smoothing_s: f64,
    /// With the gated tracker, the follower yields to (waits for) an IR obstacle that
    /// is its own target estimated closer than `D` plus this, m (default 0.02) ...
    pub yield_margin_m: f64,
    /// ... and within this bearing of straight ahead, rad (default 1.2: the front
    /// sensors' field).
    pub yield_bearing_rad: f64,
    /// Longest wait for a target seen as an obstacle before avoiding it anyway, s
    /// (default 1.0).
    pub yield_max_s: f64,
    /// While waiting, the follower backs away from its target when the target comes
    /// nearer faster than this, m/s (default 0.02) ...
    pub back_off_closing_m_s: f64,
    /// ... at this speed, m/s (default 0.03), if its rear IR sensors (ps3, ps4) see
    /// nothing.
    pub back_off_speed_m_s: f64,
    /// While avoiding, the follower keeps turning to the side it chose for at most
    /// this, rad (default pi/2, a quarter turn); then the stronger side again.
    pub avoid_turn_budget_rad: f64,
    /// Corner-aware look-ahead: the goal is the farthest point, up to `lookahead_m`
    /// along the trail, whose chord from the follower's projection keeps the trail
    /// within this, m (default 0.003) ...
    pub corner_tol_m: f64,
    /// ... but at least this far along, m (default 0.015).
    pub corner_min_m: f64,
}

impl Default for PathParams {
    fn default() -> Self {
        PathParams {
            follower: FollowerParams::default(),
            kp_d: 150.0,
            lookahead_m: 0.05,
            turn_gain: 4.0,
            feed_forward: 0.5,
            smoothing_s: 0.64,
            yield_margin_m: 0.02,
            yield_bearing_rad: 1.2,
            yield_max_s: 1.0,
            back_off_closing_m_s: 0.02,
            back_off_speed_m_s: 0.03,
            avoid_turn_budget_rad: core::f64::consts::FRAC_PI_2,
            corner_tol_m: 0.003,
            corner_min_m: 0.015,
        }
    }
}

/// Spacing of the points a path follower remembers, m. A constant, not a parameter:
/// with [`crate::path::TRAIL_CAPACITY`] points it sets how much path the fixed-size
/// trail holds (2.56 m, more than the look-ahead and spacing need), and the trail's
/// storage is sized for it.
const TRAIL_STEP_M: f64 = 0.01;

/// The side a path follower turns to while avoiding, and its heading when it chose it.
#[derive(Debug, Clone, Copy)]
struct AvoidSide {
    side: Avoid,
    since_theta: f64,
}

/// The follower of the target's remembered path.
#[derive(Debug, Clone)]
pub struct PathFollower {
    params: PathParams,
    core: FollowerCore,
    trail: Trail,
    /// how long the follower has been waiting for its target ahead, s
    yield_s: f64,
    /// the way it is turning away from an obstacle, until clear
    avoiding: Option<AvoidSide>,
}

impl PathFollower {
    /// A follower with the given parameters.
    pub fn new(params: PathParams) -> Self {
        PathFollower {
            params,
            core: FollowerCore::new(params.follower),
            trail: Trail::new(TRAIL_STEP_M),
            yield_s: 0.0,
            avoiding: None,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &PathParams {
        &self.params
    }

    /// The follower's own pose by dead reckoning (its odometry frame).
    pub fn odometry(&self) -> OdomPose {
        self.core.odom
    }

    /// The target tracker (its estimate is in the odometry frame).
    pub fn tracker(&self) -> &TargetTracker {
        &self.core.tracker
    }

    /// The remembered path of the target, in the odometry frame.
    pub fn trail(&self) -> &Trail {
        &self.trail
    }

    /// How many periods behind the newest the smoother's estimate is remembered,
    /// from [`PathParams::smoothing_s`] (at most [`HISTORY`] - 1).
    fn smoothing_lag(&self, dt_s: f64) -> usize {
        if dt_s <= 0.0 || self.params.smoothing_s <= 0.0 {
            return 0;
        }
        (libm::round(self.params.smoothing_s / dt_s) as usize).min(HISTORY - 1)
    }

    /// This period's sighting of the target: its position is the tracker's (ungated
    /// with the none and farther filters: a path follower remembers smoothed
    /// positions, not raw detections).
    fn observe(&mut self, readings: &Readings<'_>) -> Option<Sighting> {
        let f = &self.params.follower;
        match f.mirror_filter {
            MirrorFilter::None | MirrorFilter::Farther => {
                let chosen = select_target(f.mirror_filter, f.target, readings);
                let core = &mut self.core;
                core.tracker.step_with(&core.odom, readings.rab, chosen, readings.dt_s);
                chosen.map(|i| {
                    let d = readings.rab[i];
                    Sighting {
                        bearing_rad: d.bearing_rad,
                        range_m: d.range_m,
                        position: core.tracker.position(),
                        used: Some(i),
                    }
                })
            }
            MirrorFilter::Gated => self.core.observe_gated(readings),
        }
    }

    /// Remembers where the target was, as the detections since tell it.
    fn remember(&mut self, seen: &Sighting, dt_s: f64) {
        let lag = self.smoothing_lag(dt_s);
        if lag == 0 {
            // no smoothing: where the target was seen, not where it was predicted
            if seen.used.is_some() {
                self.trail.push(seen.position);
            }
        } else {
            // the point `lag` periods old becomes final; the younger ones are
            // re-estimated from every detection since, each period
            self.trail.reset_tail();
            let mut recent = [(0.0, 0.0); HISTORY];
            let n = self.core.tracker.smoothed_recent(lag, |k, q| recent[k] = q);
            if n > lag {
                self.trail.push(recent[lag]);
                self.trail.commit();
            }
            for &q in recent[..n.min(lag)].iter().rev() {
                self.trail.push(q);
            }
        }
    }

    /// Whether the safety layer and corner-aware look-ahead apply: with the gated
    /// tracker. They rely on a track of the target that is not a mirror image and on
    /// a clean trail; with the farther filter, which lets mirror images through
    /// (path + farther locks on one about a tenth of the time), waiting for the
    /// "target" left a follower standing in its leader's way, and each mirror jump of
    /// the trail read as a corner.
    fn safety(&self) -> bool {
        self.params.follower.mirror_filter == MirrorFilter::Gated
    }

    /// How fast the tracked target comes nearer, m/s (negative: going away).
    fn closing_speed(&self) -> f64 {
        let (t, (vx, vy)) = (self.core.tracker.position(), self.core.tracker.velocity());
        let odom = &self.core.odom;
        let (dx, dy) = (t.0 - odom.x, t.1 - odom.y);
        -(dx * vx + dy * vy) / libm::hypot(dx, dy).max(1e-6)
    }

    /// Wheel speeds that follow the remembered path, holding `D` along it.
    fn follow_path(&mut self, target: (f64, f64), lag: usize) -> (f64, f64) {
        let p = self.params;
        let f = p.follower;
        let odom = self.core.odom;
        let me = (odom.x, odom.y);
        let (goal, along) = match self.trail.project(me) {
            Some(Projection { segment: k, point: c, rest_m: rest }) => {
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
                let goal = if self.safety() {
                    self.trail.ahead_straight(k, c, p.lookahead_m, p.corner_min_m, p.corner_tol_m)
                } else {
                    self.trail.ahead(k, c, p.lookahead_m)
                };
                (goal.unwrap_or(target), gap + rest + tail)
            }
            None => (target, odom.polar_of(target).1),
        };
        // a path is never shorter than the straight line (a noisy start of the trail
        // could make it look so, and the follower would back away)
        let along = along.max(odom.polar_of(target).1);
        // speed: feed-forward of part of the target's estimated speed (the estimate lags
        // when the target stops to turn) plus the spacing error
        let (vx, vy) = self.core.tracker.velocity();
        let ff = p.feed_forward * libm::hypot(vx, vy);
        let v_max = f.max_wheel_rad_s * f.wheel_radius_m;
        // D along the path, and never closer than D in a straight line either (round a
        // corner the path is longer than the line; closer, the follower's IR would see
        // its target)
        let straight = odom.polar_of(target).1;
        let v_along = ff + f.wheel_radius_m * p.kp_d * (along - f.distance_m);
        let v_line = ff + f.wheel_radius_m * p.kp_d * (straight - f.distance_m);
        // a path follower stops rather than backs up: its rear is not watched (Fig. 3
        // avoids obstacles ahead) and a convoy behind it would be hit
        let mut v = if straight < f.distance_m { v_along.min(v_line) } else { v_along }.clamp(0.0, v_max);
        if self.core.tracker.history_len() <= lag {
            // a young track (a few noisy ranges): wait until it has smoothed its
            // first trail point rather than drive on one reading into the target
            v = 0.0;
        }
        let (v, w) = if v <= 0.0 { (v, 0.0) } else { pursue(&odom, goal, v, p.turn_gain) };
        let half = 0.5 * w * f.axle_m;
        ((v - half) / f.wheel_radius_m, (v + half) / f.wheel_radius_m)
    }

    /// The safety layer's avoidance (module docs), or `None` with no obstacle.
    fn avoid(&mut self, readings: &Readings<'_>, seen: Option<&Sighting>) -> Option<Decision> {
        let p = self.params;
        let f = p.follower;
        let safety = self.safety();
        let ir = if safety {
            without_robots_beside(&readings.ir_raw, readings.rab, f.target, readings.self_id, &f.avoid)
        } else {
            readings.ir_raw
        };
        let a = obstacle(&ir, f.avoid.ir_threshold)?;
        // a path follower that sees its own target ahead, closer than D, waits for
        // it instead of turning away from the path (with the gated tracker: the
        // farther filter's estimate may be a mirror image, and waiting on it left a
        // follower standing in its leader's way)
        if safety
            && let Some(s) = seen
            && s.range_m < f.distance_m + p.yield_margin_m
            && s.bearing_rad.abs() < p.yield_bearing_rad
            && self.yield_s < p.yield_max_s
        {
            self.yield_s += readings.dt_s;
            self.core.last_command = None;
            let rear_clear = readings.ir_raw[3].max(readings.ir_raw[4]) <= f.avoid.ir_threshold;
            let back = if rear_clear && self.closing_speed() > p.back_off_closing_m_s {
                // it comes toward the follower (turning back, or out of an acute
                // corner whose exit passes near its entry): give way, straight back
                -p.back_off_speed_m_s / f.wheel_radius_m
            } else {
                0.0
            };
            let wheels = WheelCommand { left_rad_s: back, right_rad_s: back };
            return Some(Decision { wheels, mode: Mode::Avoiding, steered_to: None });
        }
        self.yield_s = 0.0;
        self.core.last_command = None;
        // it keeps the side it chose until it is clear: between two walls (an acute
        // corner) the stronger side alternates and Fig. 3 would dither in place for
        // ever
        let a = if safety {
            // ... for at most a quarter turn: then the stronger side again (a robot
            // that turned round would face the one following it)
            let theta = self.core.odom.theta;
            let chosen = *self.avoiding.get_or_insert(AvoidSide { side: a, since_theta: theta });
            if wrap_angle(theta - chosen.since_theta).abs() > p.avoid_turn_budget_rad {
                self.avoiding = Some(AvoidSide { side: a, since_theta: theta });
                a
            } else {
                chosen.side
            }
        } else {
            a
        };
        // with only a side or diagonal sensor over the threshold (a wall alongside,
        // nothing straight ahead) it turns away while it drives on: turning on the
        // spot there, then back to its path, it crept along the wall at a few
        // millimetres a second
        let clear_ahead = ir[0].max(ir[7]) <= f.avoid.ir_threshold;
        let forward = if safety && clear_ahead { f.avoid.turn_rad_s } else { f.avoid.forward_rad_s };
        Some(Decision {
            wheels: turn_away(a, forward, f.avoid.turn_rad_s, f.max_wheel_rad_s),
            mode: Mode::Avoiding,
            steered_to: None,
        })
    }

    fn decide(&mut self, readings: &Readings<'_>, seen: Option<Sighting>) -> Decision {
        if let Some(d) = self.avoid(readings, seen.as_ref()) {
            return d;
        }
        self.yield_s = 0.0;
        self.avoiding = None;
        match seen {
            Some(s) => {
                let (l, r) = self.follow_path(s.position, self.smoothing_lag(readings.dt_s));
                self.core.tracking(l, r, s.used)
            }
            None => match self.core.holding() {
                Some(wheels) => Decision { wheels, mode: Mode::TargetLost, steered_to: None },
                None => self.core.search(),
            },
        }
    }
}

impl Controller for PathFollower {
    fn step(&mut self, readings: &Readings<'_>) -> Decision {
        self.core.advance_odometry(readings.dt_s);
        let seen = self.observe(readings);
        if self.core.tracker.take_restarted() {
            // a new track: the old remembered path may belong to something else
            self.trail.clear();
        }
        self.core.note(seen.as_ref(), readings.dt_s);
        if let Some(s) = &seen {
            self.remember(s, readings.dt_s);
        }
        let decision = self.decide(readings, seen);
        self.core.applied = decision.wheels;
        decision
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::avoid::AvoidParams;
    use crate::kinematics::OdomPose;
    use crate::pursuit::{PursuitFollower, PursuitParams};
    use crate::{RabReading, WheelCommand};

    /// A follower's parameters with the gated tracker, otherwise the defaults.
    fn gated() -> FollowerParams {
        FollowerParams { mirror_filter: MirrorFilter::Gated, ..Default::default() }
    }

    /// A path follower with the gated tracker, otherwise the defaults.
    fn path_gated() -> PathFollower {
        PathFollower::new(PathParams { follower: gated(), ..Default::default() })
    }

    /// The paper's follower with its defaults.
    fn paper() -> PursuitFollower {
        PursuitFollower::new(PursuitParams::default())
    }

    /// A target driving straight, turning 90 degrees left on an arc of 8 cm, then
    /// straight again; the follower, with perfect readings, integrates its own true
    /// motion. Returns the worst distance to the target's path and the final spacing.
    fn run(mut f: impl Controller) -> (f64, f64) {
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
        let step = |f: &mut dyn Controller, v: [u16; 8]| {
            f.step(&Readings { dt_s: 0.032, ir_raw: v, rab: &rab, self_id: 1 })
        };
        let first = step(&mut f, ir(400, 300)).wheels;
        assert!(first.right_rad_s > first.left_rad_s, "turns left, away from the right");
        let d = step(&mut f, ir(300, 400));
        assert_eq!((d.mode, d.wheels), (Mode::Avoiding, first), "still turns left");
        // clear: the next obstacle is judged afresh
        step(&mut f, ir(50, 50));
        let d = step(&mut f, ir(300, 400)).wheels;
        assert!(d.right_rad_s < d.left_rad_s, "turns right");
        // the paper's follower dithers
        let mut p = paper();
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
        let mut p = paper();
        let d = p.step(&r).wheels;
        assert!(d.right_rad_s > d.left_rad_s);
    }

    #[test]
    fn path_mode_ignores_a_robot_beside_it_but_not_a_wall() {
        // ps2 (right side) over the threshold: a wall there makes the path follower
        // avoid (Fig. 3); a robot other than its target received there does not
        let mut ir = [50u16; 8];
        ir[2] = 400;
        let target = RabReading { bearing_rad: 0.0, range_m: 0.3, sender: 0 };
        let beside = RabReading { bearing_rad: -1.5, range_m: 0.08, sender: 2 };
        let mode = |rab: &[RabReading]| {
            let mut f = path_gated();
            f.step(&Readings { dt_s: 0.032, ir_raw: ir, rab, self_id: 1 }).mode
        };
        assert_eq!(mode(&[target]), Mode::Avoiding);
        assert_eq!(mode(&[target, beside]), Mode::Tracking);
        // the paper's follower avoids either
        let mut p = paper();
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
        let mut p = paper();
        let w = p.step(&r).wheels;
        assert!((forward(w) - AvoidParams::default().forward_rad_s).abs() < 1e-12);
        // straight ahead (ps0) it turns on the spot, as Fig. 3 does
        let mut ir = [50u16; 8];
        ir[0] = 400;
        let mut f = path_gated();
        let w = f.step(&Readings { dt_s: 0.032, ir_raw: ir, rab: &rab, self_id: 1 }).wheels;
        assert!((forward(w) - AvoidParams::default().forward_rad_s).abs() < 1e-12);
    }

    #[test]
    fn path_mode_follows_the_turn_and_keeps_up() {
        let (dev, spacing) = run(path_gated());
        assert!(dev < 0.01, "path deviation {dev}");
        assert!((spacing - 0.10).abs() < 0.03, "spacing {spacing}");
        let (dev_p, _) = run(PursuitFollower::new(PursuitParams { follower: gated(), ..Default::default() }));
        assert!(dev_p > 2.0 * dev, "pursuit cuts the corner more: {dev_p} vs {dev}");
    }
}
