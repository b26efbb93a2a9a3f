//! Path following (beyond the paper): the follower remembers where its target has
//! been, in its own odometry frame, and steers along that remembered path with a
//! pure-pursuit law, holding the spacing `D` *along the path*. It therefore turns
//! where the target turned instead of cutting inside at concave corners (the flaw
//! the paper reports in section 4.3; modeling.md: pursuit of the current position
//! cuts in by about `D^2 / (2 R_c)`).

use crate::kinematics::OdomPose;
use crate::math::sqrt;

/// Most points a trail keeps (oldest dropped first). A constant, not a parameter:
/// it sizes the trail's fixed array (the control crate is no_std without an
/// allocator); at the path follower's 1 cm spacing it holds 2.56 m of path.
pub const TRAIL_CAPACITY: usize = 256;

/// Where a point projects on a [`Trail`] ([`Trail::project`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Index (from the oldest point) of the segment it falls on.
    pub segment: usize,
    /// The nearest point of that segment, m.
    pub point: (f64, f64),
    /// Arc length from `point` to the trail's end, m.
    pub rest_m: f64,
}

/// The remembered path of the target: points at least `min_step_m` apart, oldest
/// first, in a fixed-size ring (no allocation; `no_std`).
#[derive(Debug, Clone)]
pub struct Trail {
    pts: [(f64, f64); TRAIL_CAPACITY],
    start: usize,
    len: usize,
    min_step_m: f64,
    /// Index (from the oldest point) of the segment the follower was last projected on.
    cursor: usize,
    /// Points before this index are final; the rest (the tail) are replaced by
    /// [`Trail::reset_tail`] when newer estimates of them arrive.
    committed: usize,
}

impl Trail {
    /// An empty trail.
    pub fn new(min_step_m: f64) -> Self {
        Trail { pts: [(0.0, 0.0); TRAIL_CAPACITY], start: 0, len: 0, min_step_m, cursor: 0, committed: 0 }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the trail is empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Point `i`, oldest first.
    pub fn get(&self, i: usize) -> (f64, f64) {
        self.pts[(self.start + i) % TRAIL_CAPACITY]
    }

    /// Forgets everything.
    pub fn clear(&mut self) {
        self.len = 0;
        self.start = 0;
        self.cursor = 0;
        self.committed = 0;
    }

    /// Makes every point so far final.
    pub fn commit(&mut self) {
        self.committed = self.len;
    }

    /// Drops the points pushed since the last [`Trail::commit`].
    pub fn reset_tail(&mut self) {
        self.len = self.committed;
        self.cursor = self.cursor.min(self.len.saturating_sub(2));
    }

    /// Appends a point if it is far enough from the last one.
    pub fn push(&mut self, p: (f64, f64)) {
        if self.len > 0 {
            let q = self.get(self.len - 1);
            if dist(p, q) < self.min_step_m {
                return;
            }
        }
        if self.len == TRAIL_CAPACITY {
            self.start = (self.start + 1) % TRAIL_CAPACITY;
            self.len -= 1;
            self.cursor = self.cursor.saturating_sub(1);
            self.committed = self.committed.saturating_sub(1);
        }
        let i = (self.start + self.len) % TRAIL_CAPACITY;
        self.pts[i] = p;
        self.len += 1;
    }

    /// Projects `p` on the trail, searching forward from the last projection (the
    /// follower only moves on); `None` with fewer than two points.
    pub fn project(&mut self, p: (f64, f64)) -> Option<Projection> {
        if self.len < 2 {
            return None;
        }
        let mut best = (f64::INFINITY, self.cursor.min(self.len - 2), self.get(0));
        for k in self.cursor.min(self.len - 2)..self.len - 1 {
            let (a, b) = (self.get(k), self.get(k + 1));
            let c = closest(a, b, p);
            let d = dist(c, p);
            if d < best.0 {
                best = (d, k, c);
            }
        }
        let (_, k, c) = best;
        self.cursor = k;
        let mut rest = dist(c, self.get(k + 1));
        for j in k + 1..self.len - 1 {
            rest += dist(self.get(j), self.get(j + 1));
        }
        Some(Projection { segment: k, point: c, rest_m: rest })
    }

    /// The point `ahead_m` further along the trail from `c` on segment `k`, or `None`
    /// if the trail ends sooner.
    pub fn ahead(&self, k: usize, c: (f64, f64), ahead_m: f64) -> Option<(f64, f64)> {
        let mut left = ahead_m;
        let mut from = c;
        for j in k + 1..self.len {
            let to = self.get(j);
            let l = dist(from, to);
            if l >= left && l > 0.0 {
                let u = left / l;
                return Some((from.0 + u * (to.0 - from.0), from.1 + u * (to.1 - from.1)));
            }
            left -= l;
            from = to;
        }
        None
    }

    /// Corner-aware look-ahead: the farthest point up to `ahead_m` along the trail
    /// from `c` on segment `k` such that the trail between them stays within `tol_m`
    /// of the straight chord (so a goal does not cut a corner the target turned),
    /// but at least `min_m` along. `None` if the trail ends before `min_m`.
    pub fn ahead_straight(
        &self,
        k: usize,
        c: (f64, f64),
        ahead_m: f64,
        min_m: f64,
        tol_m: f64,
    ) -> Option<(f64, f64)> {
        // one walk: the trail's vertices from c on with their arc length, and the
        // point `ahead_m` along (as `Trail::ahead` finds it)
        const MAX: usize = 64;
        let mut pts = [((0.0, 0.0), 0.0); MAX];
        let mut n = 0;
        let (mut left, mut along, mut from) = (ahead_m, 0.0, c);
        let mut end = None;
        for j in k + 1..self.len {
            let to = self.get(j);
            let l = dist(from, to);
            if l >= left && l > 0.0 {
                let u = left / l;
                end = Some((from.0 + u * (to.0 - from.0), from.1 + u * (to.1 - from.1)));
                break;
            }
            left -= l;
            along += l;
            from = to;
            if n < MAX {
                pts[n] = (to, along);
                n += 1;
            }
        }
        // candidates, farthest first: the look-ahead point, then each vertex
        let straight =
            |g: (f64, f64), upto: usize| pts[..upto].iter().all(|&(q, _)| segment_distance(c, g, q) <= tol_m);
        if let Some(g) = end
            && straight(g, n)
        {
            return Some(g);
        }
        for i in (0..n).rev() {
            let (g, a) = pts[i];
            if a < min_m {
                break;
            }
            if straight(g, i) {
                return Some(g);
            }
        }
        self.ahead(k, c, min_m)
    }
}

/// Distance from `q` to the segment `a`-`b`.
fn segment_distance(a: (f64, f64), b: (f64, f64), q: (f64, f64)) -> f64 {
    dist(closest(a, b, q), q)
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (a.0 - b.0, a.1 - b.1);
    sqrt(dx * dx + dy * dy)
}

fn closest(a: (f64, f64), b: (f64, f64), p: (f64, f64)) -> (f64, f64) {
    let (ex, ey) = (b.0 - a.0, b.1 - a.1);
    let l2 = ex * ex + ey * ey;
    let t = if l2 > 0.0 { (((p.0 - a.0) * ex + (p.1 - a.1) * ey) / l2).clamp(0.0, 1.0) } else { 0.0 };
    (a.0 + t * ex, a.1 + t * ey)
}

/// Pure pursuit toward an odometry-frame point: returns (forward speed m/s, turn rate
/// rad/s) for a robot at `pose` driving at `v` (m/s). A point behind the robot is
/// turned toward on the spot at `turn_gain` rad/s per rad of bearing.
pub fn pursue(pose: &OdomPose, goal: (f64, f64), v: f64, turn_gain: f64) -> (f64, f64) {
    let (b, r) = pose.polar_of(goal);
    if r < 1e-9 {
        return (0.0, 0.0);
    }
    if b.abs() > core::f64::consts::FRAC_PI_2 {
        return (0.0, turn_gain * b);
    }
    // curvature of the arc through the goal tangent to the heading: 2 sin(b) / r
    let kappa = 2.0 * libm::sin(b) / r;
    (v, v * kappa)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trail_projection_and_lookahead() {
        let mut t = Trail::new(0.005);
        for k in 0..=20 {
            t.push((k as f64 * 0.01, 0.0));
        }
        t.push((0.2, 0.001)); // too close: ignored
        assert_eq!(t.len(), 21);
        let Projection { segment: k, point: c, rest_m: rest } = t.project((0.05, 0.02)).unwrap();
        assert_eq!(k, 4);
        assert!((c.0 - 0.05).abs() < 1e-12 && c.1 == 0.0 && (rest - 0.15).abs() < 1e-12);
        let a = t.ahead(k, c, 0.03).unwrap();
        assert!((a.0 - 0.08).abs() < 1e-12);
        assert!(t.ahead(k, c, 1.0).is_none());
    }

    #[test]
    fn the_tail_is_replaced_the_committed_part_kept() {
        let mut t = Trail::new(0.0);
        for k in 0..5 {
            t.push((k as f64, 0.0));
        }
        t.commit();
        t.push((5.0, 1.0));
        t.push((6.0, 1.0));
        assert_eq!(t.len(), 7);
        t.reset_tail();
        assert_eq!(t.len(), 5);
        t.push((5.0, 0.0));
        assert_eq!(t.get(5), (5.0, 0.0));
        // the ring dropping its oldest point keeps the committed part's end
        let mut t = Trail::new(0.0);
        for k in 0..TRAIL_CAPACITY {
            t.push((k as f64, 0.0));
        }
        t.commit();
        t.push((1e3, 0.0));
        t.reset_tail();
        assert_eq!(t.len(), TRAIL_CAPACITY - 1);
        assert_eq!(t.get(t.len() - 1), ((TRAIL_CAPACITY - 1) as f64, 0.0));
    }

    #[test]
    fn corner_aware_look_ahead_stops_at_the_corner() {
        // 10 cm east, then north: from 3 cm before the corner a 5 cm look-ahead
        // would cut it; the corner-aware goal is the corner itself
        let mut t = Trail::new(0.0);
        for k in 0..=10 {
            t.push((k as f64 * 0.01, 0.0));
        }
        for k in 1..=10 {
            t.push((0.1, k as f64 * 0.01));
        }
        // (projections only move forward along the trail)
        // on a straight stretch the goal is the plain look-ahead point
        let Projection { segment: k, point: c, .. } = t.project((0.02, 0.0)).unwrap();
        assert_eq!(t.ahead_straight(k, c, 0.05, 0.015, 0.003), t.ahead(k, c, 0.05));
        let Projection { segment: k, point: c, .. } = t.project((0.07, 0.0)).unwrap();
        let plain = t.ahead(k, c, 0.05).unwrap();
        assert!((plain.0 - 0.1).abs() < 1e-12 && (plain.1 - 0.02).abs() < 1e-12);
        let g = t.ahead_straight(k, c, 0.05, 0.015, 0.003).unwrap();
        assert!((g.0 - 0.1).abs() < 1e-12 && g.1.abs() < 1e-12, "{g:?}");
        // at the corner, the goal goes up the new leg
        let Projection { segment: k, point: c, .. } = t.project((0.1, 0.0)).unwrap();
        let g = t.ahead_straight(k, c, 0.05, 0.015, 0.003).unwrap();
        assert!((g.0 - 0.1).abs() < 1e-12 && g.1 > 0.04, "{g:?}");
    }

    #[test]
    fn ring_drops_oldest() {
        let mut t = Trail::new(0.0);
        for k in 0..(TRAIL_CAPACITY + 10) {
            t.push((k as f64, 0.0));
        }
        assert_eq!(t.len(), TRAIL_CAPACITY);
        assert_eq!(t.get(0), (10.0, 0.0));
    }

    #[test]
    fn pursuit_turns_toward_the_goal() {
        let pose = OdomPose::default();
        let (v, w) = pursue(&pose, (0.1, 0.05), 0.05, 3.0);
        assert!(v > 0.0 && w > 0.0);
        let (v, w) = pursue(&pose, (-0.1, -0.05), 0.05, 3.0);
        assert!(v == 0.0 && w < 0.0);
    }
}
