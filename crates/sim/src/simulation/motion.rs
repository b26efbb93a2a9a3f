//! Motion: a robot's move along its arc for one step (paper eq. (1)-(3)), cut into
//! sub-steps, stopped at the first contact with a wall or another body and slid
//! along it.

use crate::bodies::Bodies;
use crate::geometry::{Disc, Pose, Vec2, sweep_disc_disc, sweep_disc_segment};
use crate::kinematics::{actual_wheels, body_speeds, integrate_from, integrate_from_keeping};
use crate::simulation::{Contact, RobotState};
use crate::spec::RobotSpec;
use crate::walls::Walls;
use wallfollow_control::{RobotId, WheelCommand};

/// Gap left when a move is stopped at a contact, m.
const CONTACT_BACKOFF_M: f64 = 1e-7;
/// Largest heading change per collision sub-step, rad (chord sagitta < 0.5% of the turn radius).
const MAX_SUBSTEP_TURN_RAD: f64 = 0.2;
/// Most collision sub-steps of one move: two full turns at [`MAX_SUBSTEP_TURN_RAD`].
/// A move that turns more in one step (only absurd wheel speeds, gains or axles do:
/// an e-puck turns at most 0.16 rad per 32 ms step) is checked at this many points
/// of its arc, so a step's cost never depends on the speeds.
const MAX_SUBSTEPS: usize = 64;

/// Where a moving disc first touches something ([`WorldView::first_contact`]).
#[derive(Debug, Clone, Copy)]
struct Hit {
    /// Fraction of the move done at the contact, in [0, 1].
    fraction: f64,
    /// Outward normal of the surface at the contact (unit).
    normal: Vec2,
    /// What it touched.
    with: Contact,
}

/// A planned move of one robot in one step.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Move {
    /// Where the robot starts, world frame, m.
    pub from: Vec2,
    /// Where it ends.
    pub to: Pose,
    /// The wheel speeds applied (after limit and motor gain), rad/s.
    pub wheels: WheelCommand,
    /// What stopped it, if anything.
    pub blocked: Option<Contact>,
    /// `(sin, cos)` of `to.theta` if the integration computed them (the next
    /// step's sensing reuses them instead of computing them again).
    pub end_sin_cos: Option<(f64, f64)>,
}

impl Move {
    /// `(sin, cos)` of `theta`, if this move kept those of a heading with the same
    /// bits (so exactly `math::sin_cos(theta)`).
    #[inline]
    pub fn sin_cos_of(&self, theta: f64) -> Option<(f64, f64)> {
        self.end_sin_cos.filter(|_| self.to.theta.to_bits() == theta.to_bits())
    }
}

impl Move {
    /// Commits the move to a robot's pose and state.
    pub fn apply_to(&self, pose: &mut Pose, st: &mut RobotState) {
        *pose = self.to;
        st.pose = self.to;
        st.wheels = self.wheels;
        st.blocked_by = self.blocked;
    }
}

/// The parts of the world that moves and clearances read (everything but the
/// controllers, which are not shared between threads).
pub(super) struct WorldView<'a> {
    pub robots: &'a [RobotSpec],
    pub walls: &'a Walls,
    pub bodies: &'a Bodies,
    /// The robots' poses (empty in the phase that reads planned moves only).
    pub poses: &'a [Pose],
    pub radii: &'a [f64],
    /// Farthest any robot can move in one step, m.
    pub max_step_m: f64,
}

impl WorldView<'_> {
    /// Plans robot `i`'s move along its arc for `dt` against the walls and the other
    /// robots where they are now, stopping translation at the first contact (a disc
    /// may always turn in place). Reads only; [`Move::apply_to`] commits it.
    pub fn plan_move(&self, i: usize, wheels: WheelCommand, dt: f64) -> Move {
        self.plan_move_from(i, wheels, dt, crate::math::sin_cos(self.poses[i].theta))
    }

    /// [`Self::plan_move`] given `(sin, cos)` of the robot's heading.
    pub fn plan_move_from(&self, i: usize, wheels: WheelCommand, dt: f64, sin_cos: (f64, f64)) -> Move {
        self.plan_move_near(i, wheels, dt, sin_cos, None)
    }

    /// [`Self::plan_move_from`], with the other bodies the move can touch given as
    /// `near` (discs and robot indices, in the body grid's slot order, robot `i`
    /// not among them; at least every body within reach of any point of the move)
    /// instead of queried from the grid: the same move, as a body out of reach is
    /// never touched and the grid's queries report the others in the same order.
    pub fn plan_move_near(
        &self,
        i: usize,
        wheels: WheelCommand,
        dt: f64,
        sin_cos: (f64, f64),
        near: Option<(&[Disc], &[u32])>,
    ) -> Move {
        let spec = &self.robots[i];
        let (l, r) = actual_wheels(&spec.body, spec.motor_gain, wheels.left_rad_s, wheels.right_rad_s);
        let (v, w) = body_speeds(&spec.body, l, r);
        let start = self.poses[i];
        let (end, end_sin_cos) = integrate_from_keeping(start, sin_cos, v, w, dt);
        let rad = spec.body.radius_m;
        let n = substeps(w * dt);
        let mut cur = start.position();
        let mut blocked = None;
        for k in 1..=n {
            let next = if k == n {
                end.position()
            } else {
                integrate_from(start, sin_cos, v, w, dt * k as f64 / n as f64).position()
            };
            match self.first_contact(i, cur, next, rad, near) {
                None => cur = next,
                Some(Hit { fraction: t, normal, with }) => {
                    let len = (next - cur).norm();
                    let back = if len > 0.0 { CONTACT_BACKOFF_M / len } else { 0.0 };
                    let stop = cur + (next - cur) * (t - back).max(0.0);
                    // slide along the contact for the rest of this sub-step
                    let rest = (next - cur) * (1.0 - t);
                    let into = rest.dot(normal);
                    let slide = if into < 0.0 { rest - normal * into } else { rest };
                    let target = stop + slide;
                    match self.first_contact(i, stop, target, rad, near) {
                        None => cur = target,
                        Some(Hit { fraction: t2, .. }) => {
                            let l2 = slide.norm();
                            let b2 = if l2 > 0.0 { CONTACT_BACKOFF_M / l2 } else { 0.0 };
                            cur = stop + slide * (t2 - b2).max(0.0);
                        }
                    }
                    blocked = Some(with);
                    break;
                }
            }
        }
        Move {
            from: start.position(),
            to: Pose { x: cur.x, y: cur.y, theta: end.theta },
            wheels: WheelCommand { left_rad_s: l, right_rad_s: r },
            blocked,
            end_sin_cos,
        }
    }

    /// First contact of robot `i`'s disc moving from `a` to `b` (none if a point
    /// is not finite: such a move is reported by the run, not resolved here).
    /// The other bodies are `near`'s if given (see [`Self::plan_move_near`]), else
    /// the grid's.
    fn first_contact(
        &self,
        i: usize,
        a: Vec2,
        b: Vec2,
        rad: f64,
        near: Option<(&[Disc], &[u32])>,
    ) -> Option<Hit> {
        if !(a.x.is_finite() && a.y.is_finite() && b.x.is_finite() && b.y.is_finite()) {
            return None;
        }
        let m = rad + (b - a).norm();
        let lo = Vec2::new(a.x.min(b.x), a.y.min(b.y)) - Vec2::new(m, m);
        let hi = Vec2::new(a.x.max(b.x), a.y.max(b.y)) + Vec2::new(m, m);
        let mut best: Option<Hit> = None;
        self.walls.near(lo, hi, |k, s| {
            if let Some(t) = sweep_disc_segment(a, b, rad, s)
                && best.is_none_or(|bb| t < bb.fraction)
            {
                let p = a + (b - a) * t;
                let normal = (p - s.closest_point(p).0).normalized();
                best = Some(Hit { fraction: t, normal, with: Contact::Wall(self.walls.id(k)) });
            }
        });
        // other robots: the grid holds start-of-step positions; robots move at most
        // a few mm per step, so widen the query by the largest possible move
        let mut body = |j: usize, c: Vec2, rc: f64| {
            if let Some(t) = sweep_disc_disc(a, b, rad, c, rc)
                && best.is_none_or(|bb| t < bb.fraction)
            {
                let p = a + (b - a) * t;
                best = Some(Hit {
                    fraction: t,
                    normal: (p - c).normalized(),
                    with: Contact::Robot(j as RobotId),
                });
            }
        };
        if let Some((discs, index)) = near {
            for (d, &j) in discs.iter().zip(index) {
                body(j as usize, d.centre, d.radius);
            }
            return best;
        }
        let slack = self.max_step_m;
        self.bodies.near(lo - Vec2::new(slack, slack), hi + Vec2::new(slack, slack), |j| {
            let j = j as usize;
            if j != i {
                body(j, self.poses[j].position(), self.radii[j]);
            }
        });
        best
    }
}

/// Collision sub-steps of a move turning by `turn` rad: one per
/// [`MAX_SUBSTEP_TURN_RAD`], at least 1, at most [`MAX_SUBSTEPS`] (also for a
/// non-finite turn).
fn substeps(turn: f64) -> usize {
    let n = (turn.abs() / MAX_SUBSTEP_TURN_RAD).ceil();
    if n.is_finite() {
        (n.max(1.0) as usize).min(MAX_SUBSTEPS)
    } else if n.is_nan() {
        1
    } else {
        MAX_SUBSTEPS
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sub-step count is bounded whatever the turn (a motor gain of 1e9 once
    /// made one step take 46 s).
    #[test]
    fn substeps_are_bounded() {
        assert_eq!(substeps(0.0), 1);
        assert_eq!(substeps(0.15), 1);
        assert_eq!(substeps(-0.5), 3);
        assert_eq!(substeps(1e9), MAX_SUBSTEPS);
        assert_eq!(substeps(f64::INFINITY), MAX_SUBSTEPS);
        assert_eq!(substeps(f64::NAN), 1);
    }
}
