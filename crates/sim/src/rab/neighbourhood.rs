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
    /// The direction bin of its centre seen from the receiver (the bin a test of
    /// its direct path looks in).
    dir_bin: u8,
}

impl Neighbour {
    /// Whether this body is one of the receiver's "close" bodies, checked against
    /// every sender (the others reflect only senders within [`CLOSE_M`] of them).
    #[inline]
    pub fn is_close(&self) -> bool {
        self.refl_thr2 > CLOSE_THR2
    }
}

/// A wall segment within range of the receiver, with its index in [`Walls`] and the
/// quantities every path off it reuses, computed once per reception with the same
/// expressions the per-path code used (so every result is bit for bit the same).
#[derive(Debug, Clone, Copy)]
pub(super) struct NearSegment {
    /// Index of the segment in [`Walls::segments`].
    pub index: u32,
    /// The segment.
    pub segment: Segment,
    /// `b - a`, m.
    pub e: Vec2,
    /// `|b - a|`, m (0 for a degenerate segment: then `n` is not used).
    pub el: f64,
    /// Unit normal `e.perp() / el` (left of `a -> b`).
    pub n: Vec2,
    /// Signed distance of the receiver from the segment's line, `(r - a) . n`, m.
    pub dr: f64,
}

impl NearSegment {
    /// The segment `segment` (index `index`) seen from a receiver at `r`.
    #[inline]
    fn new(index: u32, segment: Segment, r: Vec2) -> Self {
        let e = segment.b - segment.a;
        let el = e.norm();
        let (n, dr) = if el == 0.0 {
            (Vec2::default(), 0.0)
        } else {
            let n = e.perp() * (1.0 / el);
            (n, (r - segment.a).dot(n))
        };
        NearSegment { index, segment, e, el, n, dr }
    }
}

/// The squared reflection threshold of a body of radius `rad` whose centre is
/// `dist` from the receiver (see [`super::RabMedium::receive_with`]); `k_refl` is
/// `range rho_body / 2`. m^2.
///
/// A copy reflected by the body has `L_eq = d_s + d_r + d_s d_r / f` with
/// `f <= a / 2` (module docs of [`super`]), so `L_eq >= d_s + d_r + 2 d_s d_r / a`,
/// where `d_r >= D = dist - a` and `d_s >= |s - c| - a` (the reflection point is on
/// the rim). It is received only if `L_eq <= rho range = 2 k_refl`, which needs
/// `|s - c| <= a + a (2 k_refl - D) / (a + 2 D)`; the threshold is that bound,
/// widened by a relative 1e-9 (rounding never drops a copy), squared.
#[inline]
fn refl_thr2(k_refl: f64, rad: f64, dist: f64) -> f64 {
    let surface = dist - rad;
    // with branches only into selects, so that the gathering's loop vectorises
    let slack = (2.0 * k_refl * (1.0 + 1e-9) - surface).max(0.0);
    let t = (rad * slack / (rad + 2.0 * surface) + rad) * (1.0 + 1e-9) + 1e-12;
    // nothing from farther than the bound's `d_s = 0`: no sender is received then
    let t = if slack > 0.0 { t } else { 0.0 };
    if surface > 0.0 { t * t } else { f64::INFINITY }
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

/// Room per direction bin, in bodies: the last place is a spare that the filling
/// writes to when a body does not cover the bin (so the filling has no branch per
/// bin), so a bin holds `BIN_CAP - 1` bodies; a bin that would hold more is
/// "overflowing" and a test in its direction looks at every body instead (the same
/// answer: the index only skips bodies that cannot cut the path).
const BIN_CAP: usize = 32;

/// Spans of at most this many bins are filled by a loop of fixed length (most
/// bodies cover one to three bins); longer ones (bodies close to the receiver) by a
/// loop over their bins.
const SHORT_SPAN: usize = 4;

/// A monotone stand-in for the angle of `v` (the "diamond angle"): 0 along +x,
/// 1 along +y, 2 along -x, 3 along -y, in [0, 4] (4 only by rounding just below +x).
/// One division, no trigonometry.
#[inline]
#[cfg(test)]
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
    bin_at(scaled_pseudo_angle(v))
}

/// [`pseudo_angle`] times `BINS / 4`, with its arithmetic unchanged but without a
/// branch (so a loop of it vectorises): a point (`s == 0`) gives NaN, which
/// [`bin_at`] turns into bin 0 as [`pseudo_angle`]'s 0 is.
#[inline]
fn scaled_pseudo_angle(v: Vec2) -> f64 {
    let s = v.x.abs() + v.y.abs();
    let t = v.y / s;
    let right = if v.y < 0.0 { 4.0 + t } else { t };
    let pa = if v.x >= 0.0 { right } else { 2.0 - t };
    pa * (BINS as f64 / 4.0)
}

/// The bin of a scaled pseudo-angle: it is never negative, so the cast truncates
/// as a floor (and turns NaN into 0).
#[inline]
fn bin_at(spa: f64) -> usize {
    (spa as i32).clamp(0, BINS as i32 - 1) as usize
}

/// The direction bins a body covers, from `first` to `last` counter-clockwise
/// (wrapping past bin `BINS - 1` when `first > last`).
#[derive(Debug, Clone, Copy)]
struct BinSpan {
    first: u8,
    last: u8,
}

impl BinSpan {
    /// How many bins after `first` the span goes on (0 for one bin).
    #[inline]
    fn extra(self) -> usize {
        (self.last as usize).wrapping_sub(self.first as usize) % BINS
    }

    /// Calls `f` for every bin of the span, counter-clockwise.
    #[cfg(test)]
    fn for_each(self, mut f: impl FnMut(usize)) {
        (0..=self.extra()).for_each(|i| f((self.first as usize + i) % BINS));
    }
}

/// A receiver's neighbourhood (bodies and wall segments within range), gathered
/// once per period and reused between calls.
///
/// The bodies are also indexed by the directions they cover as seen from the
/// receiver: a body can cut a path that ends at the receiver only if it covers that
/// path's direction, so each line-of-sight test against bodies looks at the few
/// bodies of one bin instead of the whole neighbourhood.
///
/// Everything is built in three short passes over the bodies near the receiver:
/// the ones within reach; their distances, thresholds and pseudo-angles, a loop
/// without branches that runs two bodies at a time (its square roots and divisions
/// were most of the gathering); and the neighbours with the direction index, whose
/// filling has no branch per bin (a body that does not cover a bin is written to
/// its spare place): the branches a mispredicting CPU pays for were the rest.
#[derive(Debug, Clone)]
pub struct RabScratch {
    /// The receiver's position, world frame, m.
    at: Vec2,
    bodies: Vec<Neighbour>,
    segments: Vec<NearSegment>,
    /// Bodies near enough to the receiver to reflect any sender's signal to it
    /// (indices into `bodies`); the others only reflect senders close to them.
    close: Vec<u32>,
    /// How many bodies cover each direction bin (more than `BIN_CAP - 1`: the bin
    /// overflowed, see [`BIN_CAP`]).
    bin_len: [u32; BINS],
    /// `bin_items[b * BIN_CAP..][..bin_len[b]]` are the bodies (indices into
    /// `bodies`) that cover direction bin `b`, in increasing order.
    bin_items: Box<[u32; BINS * BIN_CAP]>,
    /// Per body slot of [`Bodies`], 1 + its index in `bodies`, or 0 if it is not in
    /// the neighbourhood (only the entries of the last gathering are non-zero).
    hood_of_slot: Vec<u32>,
    /// The gathering's candidates, one column per quantity (see [`Self::gather`]).
    cand: Candidates,
}

/// The bodies within reach of a receiver, filled by the first pass of
/// [`RabScratch::gather`] (one push each), and the columns its second pass
/// computes from them: plain numbers, so that the second pass's square roots and
/// divisions run as a loop the compiler vectorises.
#[derive(Debug, Clone, Default)]
struct Candidates {
    /// The bodies within reach, in the order of [`Bodies::near_discs`].
    within: Vec<Candidate>,
    /// Second pass: `|centre - r|`, m.
    dist: Vec<f64>,
    /// Second pass: the reflection threshold ([`Neighbour::refl_thr2`]), m^2.
    thr2: Vec<f64>,
    /// Second pass: the scaled pseudo-angles ([`scaled_pseudo_angle`]) of the
    /// centre, and of the first and the last direction the body covers.
    pa_dir: Vec<f64>,
    pa_first: Vec<f64>,
    pa_last: Vec<f64>,
}

/// A body within reach of the receiver.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    /// Robot index.
    index: u32,
    /// Slot in [`Bodies`].
    slot: u32,
    /// Centre, world frame, m.
    centre: Vec2,
    /// `centre - r`, m.
    v: Vec2,
    /// Radius, m.
    rad: f64,
    /// `|centre - r|^2`, m^2.
    d2: f64,
}

impl Candidates {
    fn clear(&mut self) {
        self.within.clear();
        self.dist.clear();
        self.thr2.clear();
        self.pa_dir.clear();
        self.pa_first.clear();
        self.pa_last.clear();
    }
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
            bin_len: [0; BINS],
            bin_items: Box::new([0; BINS * BIN_CAP]),
            hood_of_slot: Vec::new(),
            cand: Candidates::default(),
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
        // only the last gathering's entries are set: clear them (the map only
        // grows, so they are in bounds even if the bodies changed since)
        for nb in &self.bodies {
            self.hood_of_slot[nb.slot as usize] = 0;
        }
        if self.hood_of_slot.len() < bodies.len() {
            self.hood_of_slot.resize(bodies.len(), 0);
        }
        self.bodies.clear();
        self.segments.clear();
        self.close.clear();
        self.bin_len = [0; BINS];
        let h = Vec2::new(range, range);
        // three passes, each with the same arithmetic the one-pass version had (so
        // every quantity is bit for bit what it was): the bodies within reach;
        // their distances, thresholds and direction bins, as columns; the
        // neighbours and the direction index
        let c = &mut self.cand;
        c.clear();
        bodies.near_discs(r - h, r + h, |j, centre, rad, slot| {
            if j as usize == me {
                return;
            }
            let v = centre - r;
            let reach = range + rad;
            let d2 = v.norm2();
            if d2 > reach * reach {
                return;
            }
            c.within.push(Candidate { index: j, slot, centre, v, rad, d2 });
        });
        let n = c.within.len();
        c.dist.resize(n, 0.0);
        c.thr2.resize(n, 0.0);
        c.pa_dir.resize(n, 0.0);
        c.pa_first.resize(n, 0.0);
        c.pa_last.resize(n, 0.0);
        {
            // slices of one length, so the loop has no bounds checks and vectorises
            let within = &c.within[..n];
            let (dist, thr2) = (&mut c.dist[..n], &mut c.thr2[..n]);
            let (pa_dir, pa_first, pa_last) = (&mut c.pa_dir[..n], &mut c.pa_first[..n], &mut c.pa_last[..n]);
            for k in 0..n {
                let Candidate { v, rad, d2, .. } = within[k];
                dist[k] = d2.sqrt();
                thr2[k] = refl_thr2(k_refl, rad, dist[k]);
                // `v` is `centre - r` exactly as a test of the direct path forms it
                pa_dir[k] = scaled_pseudo_angle(v);
                // the bins the body covers, widened a little so that rounding never
                // drops it from a bin it touches (an extra candidate costs one exact
                // test, nothing else); from `d2`, not `dist`: the two square roots
                // do not wait for each other. A receiver inside the body (then `cw`
                // is NaN): every direction, set in the third pass (a select here
                // keeps the compiler from vectorising the loop).
                let a = rad * (1.0 + 1e-9) + 1e-12;
                let cw = (d2 - a * a).sqrt();
                pa_first[k] = scaled_pseudo_angle(v * cw - v.perp() * a);
                pa_last[k] = scaled_pseudo_angle(v * cw + v.perp() * a);
            }
        }
        let RabScratch { bodies: near, close, bin_len, bin_items, hood_of_slot, cand: c, .. } = self;
        let bin_items = &mut **bin_items;
        // the columns as slices of one length (no bounds check per quantity)
        let (within, dist, thr2) = (&c.within[..n], &c.dist[..n], &c.thr2[..n]);
        let (pa_dir, pa_first, pa_last) = (&c.pa_dir[..n], &c.pa_first[..n], &c.pa_last[..n]);
        for k in 0..n {
            let cd = within[k];
            let slot = cd.slot;
            let nb = Neighbour {
                index: cd.index as usize,
                centre: cd.centre,
                radius: cd.rad,
                dist: dist[k],
                refl_thr2: thr2[k],
                slot,
                dir_bin: bin_at(pa_dir[k]) as u8,
            };
            let a = cd.rad * (1.0 + 1e-9) + 1e-12;
            let span = if cd.d2 <= a * a {
                BinSpan { first: 0, last: BINS as u8 - 1 } // the receiver is inside: every direction
            } else {
                BinSpan { first: bin_at(pa_first[k]) as u8, last: bin_at(pa_last[k]) as u8 }
            };
            let k = k as u32;
            let (first, extra) = (span.first as usize, span.extra());
            if extra < SHORT_SPAN {
                for i in 0..SHORT_SPAN {
                    let b = (first + i) % BINS;
                    let at = (bin_len[b] as usize).min(BIN_CAP - 1);
                    bin_items[b * BIN_CAP + at] = k;
                    bin_len[b] += (i <= extra) as u32;
                }
            } else {
                for i in 0..=extra {
                    let b = (first + i) % BINS;
                    let at = (bin_len[b] as usize).min(BIN_CAP - 1);
                    bin_items[b * BIN_CAP + at] = k;
                    bin_len[b] += 1;
                }
            }
            if nb.is_close() {
                close.push(k);
            }
            hood_of_slot[slot as usize] = k + 1;
            near.push(nb);
        }
        walls.near(r - h, r + h, |k, seg| {
            if seg.distance(r) <= range {
                self.segments.push(NearSegment::new(k, *seg, r));
            }
        });
    }

    /// The index in [`Self::bodies`] of the body at slot `slot` of [`Bodies`], if it
    /// is in the neighbourhood (within `range` plus its radius of the receiver, and
    /// not the receiver).
    #[inline]
    pub(super) fn hood_index(&self, slot: u32) -> Option<usize> {
        match self.hood_of_slot[slot as usize] {
            0 => None,
            k => Some(k as usize - 1),
        }
    }

    /// How many direction bins of the last gathering overflowed (tests only).
    #[cfg(test)]
    pub(super) fn overflowing_bins(&self) -> usize {
        self.bin_len.iter().filter(|&&n| n as usize >= BIN_CAP).count()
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

    /// Whether a wall segment of the neighbourhood, other than `skip_a` and `skip_b`
    /// (indices in [`Walls`]), cuts the segment `a -> b`: [`Segment::intersects`]
    /// for each, with the direction and length of `a -> b` computed once.
    #[inline]
    pub(super) fn wall_blocks(&self, a: Vec2, b: Vec2, skip_a: Option<u32>, skip_b: Option<u32>) -> bool {
        if self.segments.is_empty() {
            return false;
        }
        let d = b - a;
        let len = d.norm();
        if len == 0.0 {
            return false;
        }
        let dir = d * (1.0 / len);
        self.segments.iter().any(|s| {
            Some(s.index) != skip_a && Some(s.index) != skip_b && s.segment.ray_hit(a, dir, len).is_some()
        })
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
    /// (its bin of the direction index); without, every body (the reference).
    #[inline]
    pub(super) fn body_blocks_to_rx<const PRUNE: bool>(&self, q: Vec2, len: f64, skip: [usize; 3]) -> bool {
        if !PRUNE {
            return self.body_blocks(q, self.at, skip);
        }
        self.body_blocks_in_bin(bin_of(q - self.at), q, len, skip)
    }

    /// [`Self::body_blocks_to_rx`] for the direct path from neighbour `sn` (its
    /// centre, `len` = its distance), whose direction bin is known.
    #[inline]
    pub(super) fn direct_blocked<const PRUNE: bool>(&self, sn: &Neighbour, skip: [usize; 3]) -> bool {
        if !PRUNE {
            return self.body_blocks(sn.centre, self.at, skip);
        }
        self.body_blocks_in_bin(sn.dir_bin as usize, sn.centre, sn.dist, skip)
    }

    /// Whether a body of direction bin `b` other than the robots in `skip` cuts the
    /// segment from `q` to the receiver (`b` the bin of `q - r`, `len` = |q - r|, m).
    #[inline]
    fn body_blocks_in_bin(&self, b: usize, q: Vec2, len: f64, skip: [usize; 3]) -> bool {
        let d = self.at - q;
        let inv_l2 = inv(d.norm2());
        let n = self.bin_len[b] as usize;
        if n >= BIN_CAP {
            // an overflowing bin: every body, with the same test
            return self.bodies.iter().any(|nb| !skip.contains(&nb.index) && cuts(nb, q, d, inv_l2, len));
        }
        // every candidate is tested, without branches (there are few, and whether
        // one blocks is unpredictable): the same answer as stopping at the first
        self.bin_items[b * BIN_CAP..b * BIN_CAP + n].iter().fold(false, |hit, &k| {
            let nb = &self.bodies[k as usize];
            hit | ((nb.index != skip[0])
                & (nb.index != skip[1])
                & (nb.index != skip[2])
                & cuts_flat(nb, q, d, inv_l2, len))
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

/// [`cuts`] computed without a branch: the same answer (the negated comparison is
/// [`cuts`]'s, which a NaN would pass the same way).
#[inline]
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn cuts_flat(nb: &Neighbour, a: Vec2, d: Vec2, inv_l2: f64, reach: f64) -> bool {
    let t = ((nb.centre - a).dot(d) * inv_l2).clamp(0.0, 1.0);
    !(nb.dist - nb.radius > reach) & ((a + d * t - nb.centre).norm2() < nb.radius * nb.radius)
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
    fn bin_of_is_the_floor_of_the_pseudo_angle() {
        let reference = |v: Vec2| ((pseudo_angle(v) * (BINS as f64 / 4.0)) as usize).min(BINS - 1);
        let mut vs = vec![Vec2::new(0.0, 0.0), Vec2::new(-0.0, 0.0), Vec2::new(1e-300, -1e-300)];
        for k in 0..20_000 {
            let a = k as f64 * std::f64::consts::TAU / 20_000.0;
            vs.push(Vec2::new(a.cos(), a.sin()) * (0.01 + k as f64 * 1e-4));
        }
        for k in -8..=8 {
            // the bins' edges and the axes
            let a = k as f64 * std::f64::consts::FRAC_PI_4;
            vs.extend([Vec2::new(a.cos(), a.sin()), Vec2::new(1.0, -0.0), Vec2::new(-1.0, -0.0)]);
        }
        for v in vs {
            assert_eq!(bin_of(v), reference(v), "{v:?}");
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
