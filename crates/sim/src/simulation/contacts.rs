//! Contacts: what a robot touched, whether planned moves meet, clearances, and the
//! contact events counted on them.

use super::motion::{Move, WorldView};
use crate::geometry::Vec2;
use crate::geometry::sweep_disc_disc;
use crate::simulation::RobotState;
use crate::walls::SegmentId;
use wallfollow_control::RobotId;

/// Clearance below which two surfaces are in contact, m.
pub const CONTACT_TOLERANCE_M: f64 = 1e-5;
/// How far clearance is looked for, m (beyond, clearance reads this value).
pub const CLEARANCE_HORIZON_M: f64 = 0.1;

/// What a robot touched.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Contact {
    /// A wall segment.
    Wall(SegmentId),
    /// Another robot.
    Robot(RobotId),
}

/// Records a robot's clearance after its move and counts a contact on the rising
/// edge of touching (blocked, or within [`CONTACT_TOLERANCE_M`] of a surface).
pub(super) fn update_contacts(st: &mut RobotState, clearance: f64) {
    st.clearance_m = clearance;
    let touching = st.blocked_by.is_some() || clearance < CONTACT_TOLERANCE_M;
    if touching && !st.touching {
        st.contacts += 1;
    }
    st.touching = touching;
}

impl WorldView<'_> {
    /// Whether robot `i`'s planned move meets another robot's planned move (both
    /// treated as straight over the step: moves are a few mm, bodies cm).
    pub fn conflicts(&self, i: usize, planned: &[Move]) -> bool {
        let m = &planned[i];
        let rad = self.radii[i];
        let reach = rad + 2.0 * self.max_step_m;
        let h = Vec2::new(reach, reach);
        let mut hit = false;
        self.bodies.near(m.from - h, m.from + h, |j| {
            let j = j as usize;
            if hit || j == i {
                return;
            }
            let o = &planned[j];
            let a = m.from - o.from;
            let b = m.to.position() - o.to.position();
            if sweep_disc_disc(a, b, rad, Vec2::default(), self.radii[j]).is_some() {
                hit = true;
            }
        });
        hit
    }

    /// Phase 3's two questions for robot `i` in one pass over the bodies near it:
    /// whether its planned move meets another's ([`Self::conflicts`]; asked only
    /// if `check`, else `false`) and its clearance with every robot at its planned
    /// end ([`Self::clearance_with`]). The same answers as asking each: the
    /// clearance reads the same bodies in the same order, and the conflict test
    /// reads a superset of its own query's bodies (when that query's box lies in
    /// the clearance's, as it does unless a step's move approaches the clearance
    /// horizon; else the two are asked apart): those of its own box, where any
    /// body it could meet lies.
    pub fn conflicts_and_clearance(&self, i: usize, planned: &[Move], check: bool) -> (bool, f64) {
        let m = &planned[i];
        let rad = self.radii[i];
        let p = m.to.position();
        let h = CLEARANCE_HORIZON_M + rad;
        let s = h + self.max_step_m;
        // the boxes exactly as the two queries compute them (before the grid widens
        // both by the largest radius, which keeps one inside the other)
        let reach = rad + 2.0 * self.max_step_m;
        let (lo_c, hi_c) = (m.from - Vec2::new(reach, reach), m.from + Vec2::new(reach, reach));
        let (lo_s, hi_s) = (p - Vec2::new(s, s), p + Vec2::new(s, s));
        let inside = lo_s.x <= lo_c.x && lo_s.y <= lo_c.y && hi_c.x <= hi_s.x && hi_c.y <= hi_s.y;
        if !inside {
            let conflicts = check && self.conflicts(i, planned);
            return (conflicts, self.clearance_with(i, |j| planned[j].to.position()));
        }
        // the conflict test's own query box, as the grid widens it: a body whose
        // start lies outside cannot meet this move (it would have to come within the
        // two radii, and each move is shorter than `max_step_m`), and testing only
        // those inside keeps the sweeps to the ones the conflict query would make
        let r = Vec2::new(self.bodies.max_radius(), self.bodies.max_radius());
        let (lo_g, hi_g) = (lo_c - r, hi_c + r);
        let mut best = self.walls.clearance(p, h) - rad;
        let mut hit = false;
        self.bodies.near(lo_s, hi_s, |j| {
            let j = j as usize;
            if j == i {
                return;
            }
            let o = &planned[j];
            let d = (o.to.position() - p).norm() - rad - self.radii[j];
            best = best.min(d);
            let f = o.from;
            if check && !hit && f.x >= lo_g.x && f.y >= lo_g.y && f.x <= hi_g.x && f.y <= hi_g.y {
                let a = m.from - o.from;
                let b = p - o.to.position();
                hit = sweep_disc_disc(a, b, rad, Vec2::default(), self.radii[j]).is_some();
            }
        });
        (hit, best.min(CLEARANCE_HORIZON_M))
    }

    /// Rim-to-nearest-surface distance of robot `i`, m (capped).
    pub fn clearance(&self, i: usize) -> f64 {
        self.clearance_with(i, |j| self.poses[j].position())
    }

    /// [`Self::clearance`] with the robots at `at(j)` (each within the largest move
    /// of its start-of-step position).
    #[inline]
    pub fn clearance_with(&self, i: usize, at: impl Fn(usize) -> Vec2) -> f64 {
        let p = at(i);
        let rad = self.radii[i];
        let h = CLEARANCE_HORIZON_M + rad;
        let mut best = self.walls.clearance(p, h) - rad;
        let s = h + self.max_step_m;
        self.bodies.near(p - Vec2::new(s, s), p + Vec2::new(s, s), |j| {
            let j = j as usize;
            if j != i {
                let d = (at(j) - p).norm() - rad - self.radii[j];
                best = best.min(d);
            }
        });
        best.min(CLEARANCE_HORIZON_M)
    }
}
