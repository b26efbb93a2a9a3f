//! A receiver's neighbourhood: the bodies and wall segments within range, gathered
//! once per period, indexed by direction, and the line-of-sight tests every path
//! kind makes against them.

use crate::bodies::Bodies;
use crate::geometry::{Segment, Vec2};
use crate::walls::Walls;

/// A neighbour of a receiver: a robot body within range.
#[derive(Debug, Clone, Copy)]
pub(super) struct Neighbour {
    /// The robot's index.
    pub index: usize,
    /// Centre of its body, world frame, m.
    pub centre: Vec2,
    /// Radius of its body, m.
    pub radius: f64,
    /// Distance from the receiver to the centre, m.
    pub dist: f64,
    /// A sender farther than `sqrt(refl_thr2)` from this body's centre cannot reach
    /// the receiver through a reflection off it: such a copy would be too weak (the
    /// bound is derived in [`super::RabMedium::receive_with`]), m^2.
    pub refl_thr2: f64,
    /// The body's slot in [`Bodies`] (see [`Bodies::near_discs`]).
    pub slot: u32,
}

impl Neighbour {
    /// The neighbour of a receiver at distance `dist` from the centre `centre` of
    /// robot `index`'s body (radius `radius`, slot `slot`); `k_refl` is
    /// `range rho_body / 2`, m.
    #[inline]
    pub fn new(index: usize, centre: Vec2, radius: f64, dist: f64, k_refl: f64, slot: u32) -> Self {
        Neighbour { index, centre, radius, dist, refl_thr2: refl_thr2(k_refl, radius, dist), slot }
    }

    /// Whether this body is one of the receiver's "close" bodies, checked against
    /// every sender (the others reflect only senders within [`CLOSE_M`] of them).
    #[inline]
    pub fn is_close(&self) -> bool {
        self.refl_thr2 > CLOSE_THR2
    }
}

/// A wall segment within range of the receiver, with its index in [`Walls`].
#[derive(Debug, Clone, Copy)]
pub(super) struct NearSegment {
    /// Index of the segment in [`Walls::segments`].
    pub index: u32,
    /// The segment.
    pub segment: Segment,
}

/// The squared reflection threshold of a body of radius `rad` whose centre is
/// `dist` from the receiver (see [`super::RabMedium::receive_with`]); `k_refl` is
/// `range rho_body / 2`. m^2.
#[inline]
fn refl_thr2(k_refl: f64, rad: f64, dist: f64) -> f64 {
    let surface = dist - rad;
    if surface > 0.0 {
        let t = k_refl * rad / surface + rad;
        t * t
    } else {
        f64::INFINITY
    }
}

/// Bodies whose reflection threshold is above this (squared, m^2) are the receiver's
/// "close" bodies and are checked against every sender; the others are checked only
/// against the senders near them.
const CLOSE_THR2: f64 = CLOSE_M * CLOSE_M;

/// Radius of the close-pair index ([`Bodies::index_close`]) the medium uses, m: a
/// body that is not one of the receiver's close bodies reflects only senders within
/// this distance of its centre.
pub const CLOSE_M: f64 = 0.15;

/// Directions seen from the receiver are cut into this many bins of equal
/// pseudo-angle (about 11 deg each) for the line-of-sight index.
const BINS: usize = 32;

/// A monotone stand-in for the angle of `v` (the "diamond angle"): 0 along +x,
/// 1 along +y, 2 along -x, 3 along -y, in [0, 4] (4 only by rounding just below +x).
/// One division, no trigonometry.
#[inline]
fn pseudo_angle(v: Vec2) -> f64 {
    let s = v.x.abs() + v.y.abs();
    if s == 0.0 {
        return 0.0;
    }
    // t = sin-like in [-1, 1]: the four cases of the quadrants fold into selects
    let t = v.y / s;
    let right = if v.y < 0.0 { 4.0 + t } else { t };
    if v.x >= 0.0 { right } else { 2.0 - t }
}

/// The direction bin of `v`.
#[inline]
fn bin_of(v: Vec2) -> usize {
    ((pseudo_angle(v) * (BINS as f64 / 4.0)) as usize).min(BINS - 1)
}

/// The direction bins a body covers, from `first` to `last` counter-clockwise
/// (wrapping past bin `BINS - 1` when `first > last`).
#[derive(Debug, Clone, Copy)]
struct BinSpan {
    first: u8,
    last: u8,
}

impl BinSpan {
    /// Calls `f` for every bin of the span, counter-clockwise.
    #[inline]
    fn for_each(self, mut f: impl FnMut(usize)) {
        let (lo, hi) = (self.first as usize, self.last as usize);
        if lo <= hi {
            (lo..=hi).for_each(&mut f);
        } else {
            (lo..BINS).chain(0..=hi).for_each(&mut f);
        }
    }
}

/// A receiver's neighbourhood (bodies and wall segments within range), gathered
/// once per period and reused between calls.
///
/// The bodies are also indexed by the directions they cover as seen from the
/// receiver: a body can cut a path that ends at the receiver only if it covers that
/// path's direction, so each line-of-sight test against bodies looks at the few
/// bodies of one bin instead of the whole neighbourhood.
#[derive(Debug, Clone)]
pub struct RabScratch {
    /// The receiver's position, world frame, m.
    at: Vec2,
    bodies: Vec<Neighbour>,
    segments: Vec<NearSegment>,
    /// Bodies near enough to the receiver to reflect any sender's signal to it
    /// (indices into `bodies`); the others only reflect senders close to them.
    close: Vec<u32>,
    /// `bin_items[bin_start[b]..bin_start[b + 1]]` are the bodies (indices into
    /// `bodies`) that cover direction bin `b`.
    bin_start: [u32; BINS + 1],
    bin_items: Vec<u32>,
    /// Per body, the bins it covers.
    spans: Vec<BinSpan>,
}

impl Default for RabScratch {
    fn default() -> Self {
        Self::with_capacity(0)
    }
}

impl RabScratch {
    /// Buffers with room for `n` neighbours and `n / 4` wall segments.
    pub fn with_capacity(n: usize) -> Self {
        RabScratch {
            at: Vec2::default(),
            bodies: Vec::with_capacity(n),
            segments: Vec::with_capacity(n / 4),
            close: Vec::with_capacity(n / 4),
            bin_start: [0; BINS + 1],
            bin_items: Vec::with_capacity(4 * n),
            spans: Vec::with_capacity(n),
        }
    }

    /// Gathers the neighbourhood of the receiver `me` at `r` and indexes it: every
    /// body and wall segment within `range` (m; all paths of length <= range stay
    /// within it). `k_refl` is the body-reflection bound per metre of radius
    /// (`range rho_body / 2`, m).
    pub(super) fn gather(
        &mut self,
        me: usize,
        r: Vec2,
        range: f64,
        k_refl: f64,
        walls: &Walls,
        bodies: &Bodies,
    ) {
        self.at = r;
        self.bodies.clear();
        self.segments.clear();
        self.close.clear();
        let h = Vec2::new(range, range);
        bodies.near_discs(r - h, r + h, |j, c, rad, slot| {
            let j = j as usize;
            if j == me {
                return;
            }
            let v = c - r;
            let reach = range + rad;
            if v.norm2() > reach * reach {
                return;
            }
            let dist = v.norm();
            self.bodies.push(Neighbour::new(j, c, rad, dist, k_refl, slot));
        });
        walls.near(r - h, r + h, |k, seg| {
            if seg.distance(r) <= range {
                self.segments.push(NearSegment { index: k, segment: *seg });
            }
        });
        // the direction index: each body's bins, counted, then filled
        self.spans.clear();
        let mut count = [0u32; BINS];
        for (k, nb) in self.bodies.iter().enumerate() {
            // widened a little so that rounding never drops a body from a bin it
            // touches (an extra candidate costs one exact test, nothing else)
            let a = nb.radius * (1.0 + 1e-9) + 1e-12;
            let v = nb.centre - r;
            let span = if nb.dist <= a {
                BinSpan { first: 0, last: BINS as u8 - 1 } // the receiver is inside: every direction
            } else {
                let c = (nb.dist * nb.dist - a * a).sqrt();
                let first = bin_of(v * c - v.perp() * a);
                let last = bin_of(v * c + v.perp() * a);
                BinSpan { first: first as u8, last: last as u8 }
            };
            self.spans.push(span);
            span.for_each(|b| count[b] += 1);
            if nb.is_close() {
                self.close.push(k as u32);
            }
        }
        let mut acc = 0;
        for (start, &c) in self.bin_start.iter_mut().zip(&count) {
            *start = acc;
            acc += c;
        }
        self.bin_start[BINS] = acc;
        self.bin_items.clear();
        self.bin_items.resize(acc as usize, 0);
        let mut fill = [0u32; BINS];
        fill.copy_from_slice(&self.bin_start[..BINS]);
        for (k, &span) in self.spans.iter().enumerate() {
            span.for_each(|b| {
                self.bin_items[fill[b] as usize] = k as u32;
                fill[b] += 1;
            });
        }
    }

    /// The bodies within range of the receiver, in the order of
    /// [`Bodies::near_discs`] (slot order).
    #[inline]
    pub(super) fn bodies(&self) -> &[Neighbour] {
        &self.bodies
    }

    /// The wall segments within range of the receiver, in the order of [`Walls::near`].
    #[inline]
    pub(super) fn segments(&self) -> &[NearSegment] {
        &self.segments
    }

    /// The receiver's close bodies ([`Neighbour::is_close`]), in slot order.
    #[inline]
    pub(super) fn close_bodies(&self) -> impl Iterator<Item = &Neighbour> + '_ {
        self.close.iter().map(|&k| &self.bodies[k as usize])
    }

    /// The bodies (indices into [`Self::bodies`]) that cover the direction `v` from
    /// the receiver.
    #[inline]
    fn in_direction(&self, v: Vec2) -> &[u32] {
        let b = bin_of(v);
        &self.bin_items[self.bin_start[b] as usize..self.bin_start[b + 1] as usize]
    }

    /// Whether a wall segment of the neighbourhood, other than `skip_a` and `skip_b`
    /// (indices in [`Walls`]), cuts the segment `a -> b`.
    #[inline]
    pub(super) fn wall_blocks(&self, a: Vec2, b: Vec2, skip_a: Option<u32>, skip_b: Option<u32>) -> bool {
        self.segments
            .iter()
            .any(|s| Some(s.index) != skip_a && Some(s.index) != skip_b && s.segment.intersects(a, b))
    }

    /// Whether a body of the neighbourhood other than the robots in `skip` cuts the
    /// segment `a -> b` (both within range of the receiver).
    #[inline]
    pub(super) fn body_blocks(&self, a: Vec2, b: Vec2, skip: [usize; 3]) -> bool {
        let r = self.at;
        let d = b - a;
        let inv_l2 = inv(d.norm2());
        let reach = (a - r).norm().max((b - r).norm());
        self.bodies.iter().any(|nb| !skip.contains(&nb.index) && cuts(nb, a, d, inv_l2, reach))
    }

    /// [`Self::body_blocks`] for a segment from `q` to the receiver, `len` = |q - r|
    /// (m). With `PRUNE` it tests only the bodies that cover the segment's direction
    /// ([`Self::in_direction`]); without, every body (the reference).
    #[inline]
    pub(super) fn body_blocks_to_rx<const PRUNE: bool>(&self, q: Vec2, len: f64, skip: [usize; 3]) -> bool {
        let r = self.at;
        if !PRUNE {
            return self.body_blocks(q, r, skip);
        }
        let d = r - q;
        let inv_l2 = inv(d.norm2());
        self.in_direction(q - r).iter().any(|&k| {
            let nb = &self.bodies[k as usize];
            !skip.contains(&nb.index) && cuts(nb, q, d, inv_l2, len)
        })
    }
}

/// `1 / l2`, or 0 for a point.
#[inline]
fn inv(l2: f64) -> f64 {
    if l2 > 0.0 { 1.0 / l2 } else { 0.0 }
}

/// Whether the disc of neighbour `nb` cuts the segment from `a` along `d`
/// (`inv_l2` = 1 / |d|^2, or 0 for a point), given that a body whose surface is
/// farther than `reach` from the receiver cannot.
#[inline]
fn cuts(nb: &Neighbour, a: Vec2, d: Vec2, inv_l2: f64, reach: f64) -> bool {
    if nb.dist - nb.radius > reach {
        return false;
    }
    let t = ((nb.centre - a).dot(d) * inv_l2).clamp(0.0, 1.0);
    (a + d * t - nb.centre).norm2() < nb.radius * nb.radius
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pseudo_angle_is_monotone_in_the_angle() {
        let mut last = -1.0;
        for k in 0..3600 {
            let a = k as f64 * std::f64::consts::TAU / 3600.0;
            let pa = pseudo_angle(Vec2::new(a.cos(), a.sin()));
            assert!(pa > last && (0.0..4.0).contains(&pa), "{a}: {pa} after {last}");
            last = pa;
        }
    }

    #[test]
    fn a_span_wraps_past_the_last_bin() {
        let mut seen = Vec::new();
        BinSpan { first: BINS as u8 - 2, last: 1 }.for_each(|b| seen.push(b));
        assert_eq!(seen, vec![BINS - 2, BINS - 1, 0, 1]);
        seen.clear();
        BinSpan { first: 3, last: 5 }.for_each(|b| seen.push(b));
        assert_eq!(seen, vec![3, 4, 5]);
    }
}
