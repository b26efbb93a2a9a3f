//! Plane geometry: vectors, poses, segments, and the few exact queries the
//! simulator needs (ray casts, swept discs, nearest points).
//!
//! All lengths in metres, angles in radians (CCW positive). Everything here is
//! closed-form; the spatial index that keeps queries local lives in `grid.rs`.

use core::ops::{Add, Mul, Neg, Sub};

/// A 2-D vector or point, m.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vec2 {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
}

impl Vec2 {
    /// A vector from its components.
    #[inline]
    pub const fn new(x: f64, y: f64) -> Self {
        Vec2 { x, y }
    }
    /// Unit vector at angle `a`, rad.
    #[inline]
    pub fn from_angle(a: f64) -> Self {
        let (s, c) = crate::math::sin_cos(a);
        Vec2 { x: c, y: s }
    }
    /// Dot product.
    #[inline]
    pub fn dot(self, o: Vec2) -> f64 {
        self.x * o.x + self.y * o.y
    }
    /// z of the cross product.
    #[inline]
    pub fn cross(self, o: Vec2) -> f64 {
        self.x * o.y - self.y * o.x
    }
    /// Squared length.
    #[inline]
    pub fn norm2(self) -> f64 {
        self.dot(self)
    }
    /// Length.
    #[inline]
    pub fn norm(self) -> f64 {
        self.norm2().sqrt()
    }
    /// Angle of the vector, rad.
    #[inline]
    pub fn angle(self) -> f64 {
        crate::math::atan2(self.y, self.x)
    }
    /// Unit vector (or zero for zero).
    #[inline]
    pub fn normalized(self) -> Vec2 {
        let n = self.norm();
        if n > 0.0 { self * (1.0 / n) } else { self }
    }
    /// Rotated +90 degrees.
    #[inline]
    pub fn perp(self) -> Vec2 {
        Vec2 { x: -self.y, y: self.x }
    }
    /// Rotated by `a`, rad.
    #[inline]
    pub fn rotated(self, a: f64) -> Vec2 {
        let (s, c) = crate::math::sin_cos(a);
        Vec2 { x: c * self.x - s * self.y, y: s * self.x + c * self.y }
    }
}

impl Add for Vec2 {
    type Output = Vec2;
    #[inline]
    fn add(self, o: Vec2) -> Vec2 {
        Vec2 { x: self.x + o.x, y: self.y + o.y }
    }
}
impl Sub for Vec2 {
    type Output = Vec2;
    #[inline]
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2 { x: self.x - o.x, y: self.y - o.y }
    }
}
impl Mul<f64> for Vec2 {
    type Output = Vec2;
    #[inline]
    fn mul(self, k: f64) -> Vec2 {
        Vec2 { x: self.x * k, y: self.y * k }
    }
}
impl Neg for Vec2 {
    type Output = Vec2;
    #[inline]
    fn neg(self) -> Vec2 {
        Vec2 { x: -self.x, y: -self.y }
    }
}

/// A robot pose in the world frame: position (m) and heading (rad, CCW from +x).
/// Read as the transform `world_from_robot`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad.
    pub theta: f64,
}

impl Pose {
    /// A pose from its components.
    pub const fn new(x: f64, y: f64, theta: f64) -> Self {
        Pose { x, y, theta }
    }
    /// Position.
    #[inline]
    pub fn position(&self) -> Vec2 {
        Vec2 { x: self.x, y: self.y }
    }
    /// `p_world = world_from_robot * p_robot` for a point.
    #[inline]
    pub fn transform_point(&self, p_robot: Vec2) -> Vec2 {
        self.position() + p_robot.rotated(self.theta)
    }
    /// `p_robot = robot_from_world * p_world` for a point.
    #[inline]
    pub fn inverse_transform_point(&self, p_world: Vec2) -> Vec2 {
        (p_world - self.position()).rotated(-self.theta)
    }
    /// Bearing of a world point in the robot's frame, rad in (-pi, pi].
    #[inline]
    pub fn bearing_to(&self, p_world: Vec2) -> f64 {
        self.inverse_transform_point(p_world).angle()
    }
}

/// A disc: a robot's body seen from above.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Disc {
    /// Centre, world frame, m.
    pub centre: Vec2,
    /// Radius, m.
    pub radius: f64,
}

/// A wall segment from `a` to `b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// Start point.
    pub a: Vec2,
    /// End point.
    pub b: Vec2,
}

impl Segment {
    /// A segment between two points.
    pub const fn new(a: Vec2, b: Vec2) -> Self {
        Segment { a, b }
    }

    /// Closest point of the segment to `p` and its parameter `t` in [0, 1].
    #[inline]
    pub fn closest_point(&self, p: Vec2) -> (Vec2, f64) {
        let d = self.b - self.a;
        let l2 = d.norm2();
        let t = if l2 > 0.0 { ((p - self.a).dot(d) / l2).clamp(0.0, 1.0) } else { 0.0 };
        (self.a + d * t, t)
    }

    /// Distance from `p` to the segment.
    #[inline]
    pub fn distance(&self, p: Vec2) -> f64 {
        (self.closest_point(p).0 - p).norm()
    }

    /// Length.
    pub fn length(&self) -> f64 {
        (self.b - self.a).norm()
    }

    /// First hit of the ray `o + s * dir` (|dir| = 1) with the segment: `s` in
    /// `[0, max_s]`, m.
    #[inline]
    pub fn ray_hit(&self, o: Vec2, dir: Vec2, max_s: f64) -> Option<f64> {
        let e = self.b - self.a;
        let den = dir.cross(e);
        if den.abs() < 1e-15 {
            return None;
        }
        let w = self.a - o;
        let s = w.cross(e) / den;
        let u = w.cross(dir) / den;
        if (0.0..=max_s).contains(&s) && (0.0..=1.0).contains(&u) { Some(s) } else { None }
    }

    /// Whether the open segment `p -> q` properly crosses or touches this segment.
    #[inline]
    pub fn intersects(&self, p: Vec2, q: Vec2) -> bool {
        let d = q - p;
        let len = d.norm();
        if len == 0.0 {
            return false;
        }
        self.ray_hit(p, d * (1.0 / len), len).is_some()
    }
}

/// First time `t` in [0, 1] at which a disc of radius `r` moving from `a` to `b`
/// touches the segment `seg`, or `None`. A disc already overlapping the segment and
/// moving away from it does not collide.
pub fn sweep_disc_segment(a: Vec2, b: Vec2, r: f64, seg: &Segment) -> Option<f64> {
    let d = b - a;
    let len = d.norm();
    let mut best: Option<f64> = None;
    let mut take = |t: f64| {
        if best.is_none_or(|b| t < b) {
            best = Some(t);
        }
    };
    // Already touching: collide at once only if moving toward the segment.
    let (c0, _) = seg.closest_point(a);
    let to = c0 - a;
    if to.norm() < r {
        if d.dot(to) > 0.0 {
            return Some(0.0);
        }
        return None;
    }
    if len == 0.0 {
        return None;
    }
    let dir = d * (1.0 / len);
    // The two sides of the capsule.
    let e = seg.b - seg.a;
    let el = e.norm();
    if el > 0.0 {
        let n = e.perp() * (1.0 / el);
        for side in [n, -n] {
            let off = Segment::new(seg.a + side * r, seg.b + side * r);
            if let Some(s) = off.ray_hit(a, dir, len) {
                take(s / len);
            }
        }
    }
    // The two end caps.
    for c in [seg.a, seg.b] {
        if let Some(s) = ray_circle(a, dir, c, r, len) {
            take(s / len);
        }
    }
    best
}

/// First hit `s` in [0, max_s] of the ray `o + s * dir` (|dir| = 1) entering the
/// circle of centre `c`, radius `r`. A ray starting inside does not hit.
#[inline]
pub fn ray_circle(o: Vec2, dir: Vec2, c: Vec2, r: f64, max_s: f64) -> Option<f64> {
    let m = o - c;
    let b = m.dot(dir);
    let cc = m.norm2() - r * r;
    if cc < 0.0 {
        return None;
    }
    if b > 0.0 {
        return None;
    }
    let disc = b * b - cc;
    if disc < 0.0 {
        return None;
    }
    let s = -b - disc.sqrt();
    if (0.0..=max_s).contains(&s) { Some(s.max(0.0)) } else { None }
}

/// First time `t` in [0, 1] at which a disc of radius `r` moving from `a` to `b`
/// touches a static disc (centre `c`, radius `rc`). Overlapping and separating: none.
pub fn sweep_disc_disc(a: Vec2, b: Vec2, r: f64, c: Vec2, rc: f64) -> Option<f64> {
    let d = b - a;
    let rr = r + rc;
    let to = c - a;
    if to.norm2() < rr * rr {
        return if d.dot(to) > 0.0 { Some(0.0) } else { None };
    }
    let len = d.norm();
    if len == 0.0 {
        return None;
    }
    ray_circle(a, d * (1.0 / len), c, rr, len).map(|s| s / len)
}

/// Image of point `s` mirrored across the line through `p` with unit normal `n`:
/// `s' = s - 2 ((s - p) . n) n` (image-source method, modeling.md).
#[inline]
pub fn mirror_point(s: Vec2, p: Vec2, n: Vec2) -> Vec2 {
    s - n * (2.0 * (s - p).dot(n))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seg(ax: f64, ay: f64, bx: f64, by: f64) -> Segment {
        Segment::new(Vec2::new(ax, ay), Vec2::new(bx, by))
    }

    #[test]
    fn closest_point_and_distance() {
        let s = seg(0.0, 0.0, 1.0, 0.0);
        assert_eq!(s.distance(Vec2::new(0.5, 0.3)), 0.3);
        assert!((s.distance(Vec2::new(-0.3, 0.4)) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn ray_hits() {
        let s = seg(1.0, -1.0, 1.0, 1.0);
        assert_eq!(s.ray_hit(Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), 2.0), Some(1.0));
        assert_eq!(s.ray_hit(Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), 0.5), None);
        assert_eq!(s.ray_hit(Vec2::new(0.0, 0.0), Vec2::new(-1.0, 0.0), 2.0), None);
        let c = ray_circle(Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 0.0), 0.25, 2.0);
        assert_eq!(c, Some(0.75));
    }

    #[test]
    fn swept_disc_stops_at_contact() {
        let s = seg(1.0, -1.0, 1.0, 1.0);
        let t = sweep_disc_segment(Vec2::new(0.0, 0.0), Vec2::new(2.0, 0.0), 0.1, &s).unwrap();
        assert!((t - 0.45).abs() < 1e-12);
        // passing the end cap
        let t = sweep_disc_segment(Vec2::new(0.0, 1.05), Vec2::new(2.0, 1.05), 0.1, &s).unwrap();
        let x = 2.0 * t;
        assert!(((x - 1.0).powi(2) + 0.05f64.powi(2) - 0.01).abs() < 1e-9);
        // moving away while touching is free
        assert_eq!(sweep_disc_segment(Vec2::new(0.95, 0.0), Vec2::new(0.0, 0.0), 0.1, &s), None);
        let t = sweep_disc_disc(Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), 0.1, Vec2::new(1.0, 0.0), 0.1);
        assert!((t.unwrap() - 0.8).abs() < 1e-12);
    }

    #[test]
    fn mirror_across_line() {
        let m = mirror_point(Vec2::new(0.3, 0.2), Vec2::new(0.0, 0.0), Vec2::new(0.0, 1.0));
        assert_eq!(m, Vec2::new(0.3, -0.2));
    }

    #[test]
    fn pose_transforms_round_trip() {
        let p = Pose::new(1.0, 2.0, 0.7);
        let q = Vec2::new(0.3, -0.1);
        let w = p.transform_point(q);
        let back = p.inverse_transform_point(w);
        assert!((back - q).norm() < 1e-12);
    }
}
