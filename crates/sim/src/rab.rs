//! The range & bearing medium (e-RandB board) with first-order reflections.
//!
//! Every robot emits each control period from its centre. A receiver gets, for each
//! sender within range, the direct path (if no wall or body blocks it) and, when
//! reflections are on, every first-order specular reflection off a wall segment
//! (image-source method, modeling.md) or off another robot's body; and its own
//! signal returned by surfaces, which is how a leader senses walls (paper section
//! 4.2). All copies of a message carry the sender's id: controllers cannot tell them
//! apart. Each detection keeps its true provenance for logs and metrics.
//!
//! # Intensity and range
//! Intensity follows the paper's law, inversely proportional to the path length `L`
//! (section 4.2), scaled by the reflectivity `rho` of the surface. A receiver turns
//! intensity into range as if the path were direct, so a reflected copy appears at
//! `L / rho`, farther than its path. A robot's own returns are calibrated on walls:
//! a flat wall at distance `d` (path `2d`) reads `d`.
//!
//! A robot body is a convex mirror: it spreads what it reflects. In 2-D, a cylinder of
//! radius `a` seen at incidence `i` images a source at distance `d_s` as a virtual
//! source `d_i = d_s f / (d_s + f)` behind its surface, `f = a cos(i) / 2`; a receiver
//! at `d_r` from the reflection point then gets the intensity of a direct path of
//! length `L_eq = d_s (d_r + d_i) / d_i`. So a follower 10 cm behind a leader returns
//! the leader's signal about 3 times weaker than a wall at the same distance, and
//! disturbs the leader's wall sensing only when closer (paper section 4.3).
//!
//! A message is received when its equivalent distance `L / rho` is within
//! [`RabParams::range_m`]. Then: bearing noise (Gaussian), range noise (per
//! [`RangeNoise`]), packet loss, a random delivery order, and the cap on messages.

use crate::bodies::Bodies;
use crate::geometry::{Pose, Vec2, mirror_point};
use crate::spec::{RabParams, RangeNoise};
use crate::walls::{SegmentId, Walls};
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};
use wallfollow_control::{RabReading, RobotId};

/// Where a detection really came from (ground truth, hidden from controllers).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Provenance {
    /// The direct path from the sender.
    Direct,
    /// One specular reflection off a wall segment (interior of the segment).
    Wall(SegmentId),
    /// The return from a wall vertex (a convex corner or an open wall end); the id
    /// names a segment that ends there.
    Corner(SegmentId),
    /// One reflection off a robot's body.
    Body(RobotId),
}

impl Provenance {
    /// Whether this is a reflected copy (anything but the direct path).
    pub fn is_reflection(&self) -> bool {
        !matches!(self, Provenance::Direct)
    }
}

/// One detection: what the controller sees, plus the truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// What the board reports.
    pub reading: RabReading,
    /// Where it came from.
    pub provenance: Provenance,
    /// True bearing of the arriving signal in the receiver's frame, rad.
    pub true_bearing_rad: f64,
    /// True geometric path length, m (twice the distance for an own return).
    pub path_m: f64,
}

/// A neighbour of a receiver: body index, centre, radius, centre distance.
#[derive(Debug, Clone, Copy)]
struct Neighbour {
    index: usize,
    centre: Vec2,
    radius: f64,
    dist: f64,
    /// A sender farther than `sqrt(refl_thr2)` from this body's centre cannot reach
    /// the receiver through a reflection off it: such a copy would be too weak (the
    /// bound is derived in [`RabMedium::receive_with`]).
    refl_thr2: f64,
    /// The body's slot in [`Bodies`] (see [`Bodies::near_discs`]).
    slot: u32,
}

/// The squared reflection threshold of a body of radius `rad` whose centre is
/// `dist` from the receiver (see [`RabMedium::receive_with`]); `k_refl` is
/// `range rho_body / 2`.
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

/// A receiver's neighbourhood (bodies and wall segments within range), gathered
/// once per period and reused between calls.
///
/// The bodies are also indexed by the directions they cover as seen from the
/// receiver: a body can cut a path that ends at the receiver only if it covers that
/// path's direction, so each line-of-sight test against bodies looks at the few
/// bodies of one bin instead of the whole neighbourhood.
#[derive(Debug, Clone)]
pub struct RabScratch {
    bodies: Vec<Neighbour>,
    segments: Vec<(u32, crate::geometry::Segment)>,
    /// Bodies near enough to the receiver to reflect any sender's signal to it
    /// (indices into `bodies`); the others only reflect senders close to them.
    close: Vec<u32>,
    /// `bin_items[bin_start[b]..bin_start[b + 1]]` are the bodies (indices into
    /// `bodies`) that cover direction bin `b`.
    bin_start: [u32; BINS + 1],
    bin_items: Vec<u32>,
    /// Per body, its first and last bin (counter-clockwise).
    spans: Vec<(u8, u8)>,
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
            bodies: Vec::with_capacity(n),
            segments: Vec::with_capacity(n / 4),
            close: Vec::with_capacity(n / 4),
            bin_start: [0; BINS + 1],
            bin_items: Vec::with_capacity(4 * n),
            spans: Vec::with_capacity(n),
        }
    }

    /// Gathers the neighbourhood of the receiver `me` at `r` and indexes it. `k_refl`
    /// is the body-reflection bound per metre of radius (`range rho_body / 2`).
    fn gather(&mut self, me: usize, r: Vec2, range: f64, k_refl: f64, walls: &Walls, bodies: &Bodies) {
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
            let refl_thr2 = refl_thr2(k_refl, rad, dist);
            self.bodies.push(Neighbour { index: j, centre: c, radius: rad, dist, refl_thr2, slot });
        });
        walls.near(r - h, r + h, |k, seg| {
            if seg.distance(r) <= range {
                self.segments.push((k, *seg));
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
                (0, BINS as u8 - 1) // the receiver is inside: every direction
            } else {
                let c = (nb.dist * nb.dist - a * a).sqrt();
                let lo = bin_of(v * c - v.perp() * a);
                let hi = bin_of(v * c + v.perp() * a);
                (lo as u8, hi as u8)
            };
            self.spans.push(span);
            for_bins(span, |b| count[b] += 1);
            if nb.refl_thr2 > CLOSE_THR2 {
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
            for_bins(span, |b| {
                self.bin_items[fill[b] as usize] = k as u32;
                fill[b] += 1;
            });
        }
    }

    /// The bodies (indices into `bodies`) that cover the direction `v` from the receiver.
    #[inline]
    fn in_direction(&self, v: Vec2) -> &[u32] {
        let b = bin_of(v);
        &self.bin_items[self.bin_start[b] as usize..self.bin_start[b + 1] as usize]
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

/// Calls `f` for every bin from `span.0` to `span.1` counter-clockwise.
#[inline]
fn for_bins(span: (u8, u8), mut f: impl FnMut(usize)) {
    let (lo, hi) = (span.0 as usize, span.1 as usize);
    if lo <= hi {
        (lo..=hi).for_each(&mut f);
    } else {
        (lo..BINS).chain(0..=hi).for_each(&mut f);
    }
}

/// The receiver's frame: its position and the rotation `robot_from_world`, computed
/// once per reception rather than per detection.
struct RxFrame {
    at: Vec2,
    /// `(sin, cos)` of minus the heading.
    sin_cos: (f64, f64),
}

impl RxFrame {
    fn new(pose: &Pose) -> Self {
        RxFrame { at: pose.position(), sin_cos: (-pose.theta).sin_cos() }
    }

    #[inline]
    fn position(&self) -> Vec2 {
        self.at
    }

    /// Bearing of a world point in the robot's frame, rad in (-pi, pi]; the same
    /// arithmetic as [`Pose::bearing_to`].
    #[inline]
    fn bearing_to(&self, p_world: Vec2) -> f64 {
        let v = p_world - self.at;
        let (s, c) = self.sin_cos;
        Vec2::new(c * v.x - s * v.y, s * v.x + c * v.y).angle()
    }
}

/// The medium: parameters plus the measured noise table.
#[derive(Debug, Clone)]
pub struct RabMedium {
    params: RabParams,
}

/// ARGoS's e-puck R&B received-power model, measured on real boards (epuck.md):
/// distance cm, mu and sigma of ln(power).
const MEASURED: [(f64, f64, f64); 9] = [
    (0.0, 7.6469, 0.357),
    (2.0, 7.5965, 0.319),
    (5.0, 7.2496, 0.193),
    (10.0, 7.0846, 0.153),
    (15.0, 6.9845, 0.109),
    (30.0, 6.9174, 0.122),
    (45.0, 6.8232, 0.153),
    (60.0, 6.8286, 0.142),
    (80.0, 6.8286, 0.142),
];

/// Convex-mirror equivalent path length of a reflection off a disc (module docs).
#[inline]
fn convex_equivalent_path(d_s: f64, d_r: f64, radius: f64, cos_i: f64) -> f64 {
    let f = 0.5 * radius * cos_i.max(1e-3);
    let d_i = d_s * f / (d_s + f);
    if d_i <= 0.0 { f64::INFINITY } else { d_s * (d_r + d_i) / d_i }
}

/// The specular point on a disc (centre `c`, radius `a`) for a signal from `s` to `r`,
/// both outside it: where the normal bisects the angle `s-q-r`. Fixed-point
/// iteration on the normal; returns the point and the cosine of incidence.
fn disc_specular_point(s: Vec2, r: Vec2, c: Vec2, a: f64) -> Option<(Vec2, f64)> {
    let mut n = ((s - c).normalized() + (r - c).normalized()).normalized();
    if n.norm2() == 0.0 {
        return None;
    }
    let mut q = c + n * a;
    for _ in 0..4 {
        let u1 = (s - q).normalized();
        let u2 = (r - q).normalized();
        let m = (u1 + u2).normalized();
        if m.norm2() == 0.0 {
            return None;
        }
        n = m;
        q = c + n * a;
    }
    let cos_i = (s - q).normalized().dot(n);
    if cos_i <= 0.0 || (r - q).dot(n) <= 0.0 {
        return None;
    }
    Some((q, cos_i))
}

impl RabMedium {
    /// A medium with the given parameters.
    pub fn new(params: RabParams) -> Self {
        RabMedium { params }
    }

    /// The parameters.
    pub fn params(&self) -> &RabParams {
        &self.params
    }

    /// Range estimate from the equivalent distance `d_eq` (m) of a message from
    /// another robot, with the configured noise.
    fn noisy_range<R: Rng + ?Sized>(&self, d_eq: f64, rng: &mut R) -> f64 {
        let z: f64 = StandardNormal.sample(rng);
        match self.params.range_noise {
            RangeNoise::Inverse { sigma } => d_eq * (sigma * z).exp(),
            RangeNoise::Measured => {
                let cm = d_eq * 100.0;
                let t = &MEASURED;
                let (mu, sd) = if cm >= t[t.len() - 1].0 {
                    (t[t.len() - 1].1, t[t.len() - 1].2)
                } else {
                    let k = t.partition_point(|e| e.0 <= cm).max(1);
                    let (a, b) = (t[k - 1], t[k]);
                    let u = (cm - a.0) / (b.0 - a.0);
                    (a.1 + u * (b.1 - a.1), a.2 + u * (b.2 - a.2))
                };
                let power = (mu + sd * z).exp();
                (9.06422 - 0.00565075 * power).exp() / 100.0
            }
        }
    }

    /// Builds a detection of a source seen at world point `apparent` (the sender or the
    /// reflection point) with equivalent distance `range_true`, adding noise.
    #[allow(clippy::too_many_arguments)]
    fn detect<R: Rng + ?Sized>(
        &self,
        pose: &RxFrame,
        apparent: Vec2,
        range_est: f64,
        path_m: f64,
        sender: RobotId,
        provenance: Provenance,
        rng: &mut R,
    ) -> Detection {
        let true_bearing = pose.bearing_to(apparent);
        let zb: f64 = StandardNormal.sample(rng);
        let bearing = wallfollow_control::math::wrap_angle(true_bearing + zb * self.params.bearing_noise_rad);
        Detection {
            reading: RabReading { bearing_rad: bearing, range_m: range_est, sender },
            provenance,
            true_bearing_rad: true_bearing,
            path_m,
        }
    }

    /// Everything robot `me` (at `poses[me]`) receives this period, appended to `out`
    /// (cleared first). `bodies` holds all robots' discs at the start of the step.
    pub fn receive<R: Rng + ?Sized>(
        &self,
        me: usize,
        poses: &[Pose],
        walls: &Walls,
        bodies: &Bodies,
        rng: &mut R,
        out: &mut Vec<Detection>,
    ) {
        self.receive_with(me, poses, walls, bodies, rng, out, &mut RabScratch::default());
    }

    /// [`Self::receive`] with reusable buffers (no allocation once they are warm).
    ///
    /// The result is that of testing every path; two bounds only skip paths that
    /// yield nothing (a property test checks the two agree, detection for detection):
    /// - Line of sight to the receiver is tested only against the bodies that cover
    ///   the path's direction ([`RabScratch`]).
    /// - A reflection off a body of radius `a` has `L_eq = d_s d_r / d_i + d_s` with
    ///   `d_i < f <= a / 2` (module docs), so `L_eq > 2 d_s d_r / a`. It is received
    ///   only if `L_eq / rho <= range`, which needs `d_s d_r < range rho a / 2`, where
    ///   `d_s`, `d_r` are at least the sender's and the receiver's distances to the
    ///   body's surface. A body far from the receiver therefore reflects only senders
    ///   close to it, which [`Bodies::close_to`] lists when [`Bodies::index_close`]
    ///   was built with [`CLOSE_M`] (otherwise every body is tried).
    #[allow(clippy::too_many_arguments)]
    pub fn receive_with<R: Rng + ?Sized>(
        &self,
        me: usize,
        poses: &[Pose],
        walls: &Walls,
        bodies: &Bodies,
        rng: &mut R,
        out: &mut Vec<Detection>,
        scratch: &mut RabScratch,
    ) {
        self.receive_impl::<true, R>(me, poses, walls, bodies, rng, out, scratch);
    }

    /// The reception. With `PRUNE` false every candidate path is tested exhaustively
    /// (the reference the pruned version is checked against); both give the same
    /// detections.
    #[allow(clippy::too_many_arguments)]
    fn receive_impl<const PRUNE: bool, R: Rng + ?Sized>(
        &self,
        me: usize,
        poses: &[Pose],
        walls: &Walls,
        bodies: &Bodies,
        rng: &mut R,
        out: &mut Vec<Detection>,
        scratch: &mut RabScratch,
    ) {
        out.clear();
        let p = &self.params;
        if !p.enabled {
            return;
        }
        let pose = &RxFrame::new(&poses[me]);
        let r = pose.position();
        let me_id = me as RobotId;
        let own_sigma = p.own_range_sigma;
        let range = p.range_m;
        let k_refl = 0.5 * range * p.body_reflectivity;

        // The receiver's neighbourhood, gathered once: every body and wall segment
        // within range (all paths of length <= range stay within it).
        scratch.gather(me, r, range, k_refl, walls, bodies);
        let scratch = &*scratch;
        let near = &scratch.bodies;
        let segs = &scratch.segments;
        // whether the disc of neighbour `nb` cuts a -> b, given that a body farther
        // from r than `reach` cannot
        // (`inv_l2` = 1 / |d|^2, or 0 for a point)
        let cuts = |nb: &Neighbour, a: Vec2, d: Vec2, inv_l2: f64, reach: f64| {
            if nb.dist - nb.radius > reach {
                return false;
            }
            let t = ((nb.centre - a).dot(d) * inv_l2).clamp(0.0, 1.0);
            (a + d * t - nb.centre).norm2() < nb.radius * nb.radius
        };
        let inv = |l2: f64| if l2 > 0.0 { 1.0 / l2 } else { 0.0 };
        // whether a body (other than `skip`) cuts the segment a -> b (both within range
        // of the receiver r)
        let body_blocks = |a: Vec2, b: Vec2, skip: [usize; 3]| {
            let d = b - a;
            let inv_l2 = inv(d.norm2());
            let reach = (a - r).norm().max((b - r).norm());
            near.iter().any(|nb| !skip.contains(&nb.index) && cuts(nb, a, d, inv_l2, reach))
        };
        // the same for a segment from q to the receiver, `len` = |q - r|
        let body_blocks_to_r = |q: Vec2, len: f64, skip: [usize; 3]| {
            if !PRUNE {
                return body_blocks(q, r, skip);
            }
            let d = r - q;
            let inv_l2 = inv(d.norm2());
            scratch.in_direction(q - r).iter().any(|&k| {
                let nb = &near[k as usize];
                !skip.contains(&nb.index) && cuts(nb, q, d, inv_l2, len)
            })
        };
        // whether a wall segment (other than two skipped) cuts a -> b
        let wall_blocks = |a: Vec2, b: Vec2, skip_a: Option<u32>, skip_b: Option<u32>| {
            segs.iter().any(|&(k, seg)| Some(k) != skip_a && Some(k) != skip_b && seg.intersects(a, b))
        };

        // Own signal returned by walls: path 2d, calibrated so a wall reads d.
        if p.own_returns {
            let max_d = 0.5 * range * p.wall_reflectivity;
            walls.returns(r, max_d, |q, d, seg| {
                let (pa, pb) = walls.neighbours(seg);
                let s = walls.segments()[seg as usize];
                let at_vertex = (q - s.a).norm2() == 0.0 || (q - s.b).norm2() == 0.0;
                let skip_other =
                    if at_vertex { if (q - s.a).norm2() == 0.0 { pa } else { pb } } else { None };
                if wall_blocks(r, q, Some(seg), skip_other) || body_blocks_to_r(q, d, [me, me, me]) {
                    return;
                }
                let id = walls.id(seg);
                let prov = if at_vertex { Provenance::Corner(id) } else { Provenance::Wall(id) };
                let z: f64 = StandardNormal.sample(rng);
                let est = d * (own_sigma * z).exp();
                out.push(self.detect(pose, q, est, 2.0 * d, me_id, prov, rng));
            });
            // Own signal returned by other robots' bodies (convex mirrors).
            if p.body_reflectivity > 0.0 {
                for nb in near.iter() {
                    let (j, c, a) = (nb.index, nb.centre, nb.radius);
                    let dc = nb.dist;
                    let d = dc - a;
                    if d <= 0.0 || d > 0.5 * range {
                        continue;
                    }
                    let q = c + (r - c) * (a / dc);
                    let l_eq = convex_equivalent_path(d, d, a, 1.0);
                    // calibrated on walls: reads (L_eq / 2) rho_wall / rho_body
                    let est_true = 0.5 * l_eq * p.wall_reflectivity / p.body_reflectivity;
                    if 2.0 * est_true / p.wall_reflectivity > range
                        || wall_blocks(r, q, None, None)
                        || body_blocks_to_r(q, d, [me, j, j])
                    {
                        continue;
                    }
                    let z: f64 = StandardNormal.sample(rng);
                    let est = est_true * (own_sigma * z).exp();
                    out.push(self.detect(pose, q, est, 2.0 * d, me_id, Provenance::Body(j as RobotId), rng));
                }
            }
        }

        // Other robots' messages.
        for sn in near.iter() {
            let (si, s, dist) = (sn.index, sn.centre, sn.dist);
            if dist > range {
                continue;
            }
            let sid = si as RobotId;
            // direct path
            if !wall_blocks(s, r, None, None) && !body_blocks_to_r(s, dist, [me, si, si]) {
                let est = self.noisy_range(dist, rng);
                out.push(self.detect(pose, s, est, dist, sid, Provenance::Direct, rng));
            }
            if !p.reflections {
                continue;
            }
            // wall reflections: image of the sender across each segment's line
            for &(k, seg) in segs.iter() {
                let e = seg.b - seg.a;
                let el = e.norm();
                if el == 0.0 {
                    continue;
                }
                let n = e.perp() * (1.0 / el);
                let ds = (s - seg.a).dot(n);
                let dr = (r - seg.a).dot(n);
                if ds * dr <= 0.0 {
                    continue; // not on the same side
                }
                let img = mirror_point(s, seg.a, n);
                let path = (img - r).norm();
                if path / p.wall_reflectivity > range {
                    continue;
                }
                let den = (img - r).dot(n);
                if den == 0.0 {
                    continue;
                }
                let t = (seg.a - r).dot(n) / den;
                if !(0.0 < t && t < 1.0) {
                    continue;
                }
                let q = r + (img - r) * t;
                let u = (q - seg.a).dot(e) / (el * el);
                if !(0.0..=1.0).contains(&u) {
                    continue;
                }
                if wall_blocks(s, q, Some(k), None)
                    || wall_blocks(q, r, Some(k), None)
                    || body_blocks(s, q, [me, si, si])
                    || body_blocks_to_r(q, path * t, [me, si, si])
                {
                    continue;
                }
                let est = self.noisy_range(path / p.wall_reflectivity, rng);
                out.push(self.detect(pose, q, est, path, sid, Provenance::Wall(walls.id(k)), rng));
            }
            // body reflections: only bodies that pass the bound (pruning, above)
            if p.body_reflectivity > 0.0 {
                let mut reflect = |bn: &Neighbour| {
                    if bn.index != si && (!PRUNE || (bn.centre - s).norm2() < bn.refl_thr2) {
                        self.body_reflection(
                            pose,
                            sn,
                            bn,
                            me,
                            &body_blocks,
                            &body_blocks_to_r,
                            &wall_blocks,
                            rng,
                            out,
                        );
                    }
                };
                match bodies.close_to(si, CLOSE_M) {
                    Some(list) if PRUNE => {
                        // the receiver's close bodies, merged in slot order with the
                        // other bodies near the sender (the order of `near`)
                        let mut a = scratch.close.iter().map(|&k| &near[k as usize]).peekable();
                        for &slot in list {
                            let (j, c, rad) = bodies.slot(slot);
                            let j = j as usize;
                            if j == me {
                                continue;
                            }
                            let v = c - r;
                            let reach = range + rad;
                            if v.norm2() > reach * reach {
                                continue; // not a neighbour of the receiver
                            }
                            let dist = v.norm();
                            let thr2 = refl_thr2(k_refl, rad, dist);
                            if thr2 > CLOSE_THR2 {
                                continue; // a close body: taken from `a`
                            }
                            while let Some(bn) = a.next_if(|bn| bn.slot < slot) {
                                reflect(bn);
                            }
                            let bn =
                                Neighbour { index: j, centre: c, radius: rad, dist, refl_thr2: thr2, slot };
                            reflect(&bn);
                        }
                        a.for_each(reflect);
                    }
                    _ => near.iter().for_each(reflect),
                }
            }
        }

        // Losses, arbitrary delivery order, cap.
        if p.loss_probability > 0.0 {
            let lp = p.loss_probability;
            out.retain(|_| rng.random::<f64>() >= lp);
        }
        for i in (1..out.len()).rev() {
            let j = rng.random_range(0..=i);
            out.swap(i, j);
        }
        if p.max_messages > 0 && out.len() > p.max_messages {
            out.truncate(p.max_messages);
        }
    }

    /// The reflection of sender `sn`'s message off body `bn` toward the receiver, if
    /// strong enough and unobstructed.
    #[allow(clippy::too_many_arguments)]
    fn body_reflection<R: Rng + ?Sized>(
        &self,
        pose: &RxFrame,
        sn: &Neighbour,
        bn: &Neighbour,
        me: usize,
        body_blocks: &impl Fn(Vec2, Vec2, [usize; 3]) -> bool,
        body_blocks_to_r: &impl Fn(Vec2, f64, [usize; 3]) -> bool,
        wall_blocks: &impl Fn(Vec2, Vec2, Option<u32>, Option<u32>) -> bool,
        rng: &mut R,
        out: &mut Vec<Detection>,
    ) {
        let p = &self.params;
        let r = pose.position();
        let (si, s) = (sn.index, sn.centre);
        let (b, c, a) = (bn.index, bn.centre, bn.radius);
        let Some((q, cos_i)) = disc_specular_point(s, r, c, a) else { return };
        let d_s = (s - q).norm();
        let d_r = (r - q).norm();
        let l_eq = convex_equivalent_path(d_s, d_r, a, cos_i);
        if l_eq / p.body_reflectivity > p.range_m {
            return;
        }
        if wall_blocks(s, q, None, None)
            || wall_blocks(q, r, None, None)
            || body_blocks(s, q, [me, si, b])
            || body_blocks_to_r(q, d_r, [me, si, b])
        {
            return;
        }
        let est = self.noisy_range(l_eq / p.body_reflectivity, rng);
        out.push(self.detect(pose, q, est, d_s + d_r, si as RobotId, Provenance::Body(b as RobotId), rng));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::WallSpec;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn quiet() -> RabParams {
        RabParams {
            bearing_noise_rad: 0.0,
            range_noise: RangeNoise::Inverse { sigma: 0.0 },
            own_range_sigma: 0.0,
            ..Default::default()
        }
    }

    fn setup(poses: &[Pose]) -> (Walls, Bodies) {
        let walls = Walls::new(&[WallSpec {
            points: vec![Vec2::new(-2.0, 0.0), Vec2::new(2.0, 0.0)],
            closed: false,
        }]);
        let mut bodies = Bodies::new();
        let radii = vec![0.035; poses.len()];
        bodies.rebuild(poses.iter().map(|p| p.position()), &radii);
        (walls, bodies)
    }

    #[test]
    fn own_return_off_flat_wall_reads_distance_along_normal() {
        let poses = [Pose::new(0.0, 0.085, 0.0)];
        let (walls, bodies) = setup(&poses);
        let m = RabMedium::new(quiet());
        let mut out = Vec::new();
        m.receive(0, &poses, &walls, &bodies, &mut ChaCha8Rng::seed_from_u64(1), &mut out);
        assert_eq!(out.len(), 1);
        let d = out[0];
        assert!((d.reading.range_m - 0.085).abs() < 1e-12);
        assert!((d.reading.bearing_rad + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(matches!(d.provenance, Provenance::Wall(_)) && d.reading.sender == 0);
    }

    #[test]
    fn mirror_target_geometry_matches_modeling_notes() {
        // modeling.md: both 5 cm from the wall, 10 cm apart: mirror ~45 deg toward the
        // wall at path 14.1 cm.
        let poses = [Pose::new(0.10, 0.05, 0.0), Pose::new(0.0, 0.05, 0.0)];
        let (walls, bodies) = setup(&poses);
        let m = RabMedium::new(RabParams { wall_reflectivity: 1.0, body_reflectivity: 0.0, ..quiet() });
        let mut out = Vec::new();
        m.receive(1, &poses, &walls, &bodies, &mut ChaCha8Rng::seed_from_u64(1), &mut out);
        let from0: Vec<_> = out.iter().filter(|d| d.reading.sender == 0).collect();
        assert_eq!(from0.len(), 2, "{out:?}");
        let direct = from0.iter().find(|d| d.provenance == Provenance::Direct).unwrap();
        let mirror = from0.iter().find(|d| d.provenance != Provenance::Direct).unwrap();
        assert!((direct.reading.range_m - 0.10).abs() < 1e-12 && direct.reading.bearing_rad.abs() < 1e-12);
        assert!((mirror.path_m - 0.02f64.sqrt()).abs() < 1e-12);
        assert!((mirror.reading.bearing_rad + std::f64::consts::FRAC_PI_4).abs() < 1e-12);
    }

    #[test]
    fn reflections_off_gives_direct_only_and_walls_block() {
        let poses = [Pose::new(0.10, 0.05, 0.0), Pose::new(0.0, -0.05, 0.0)];
        let (walls, bodies) = setup(&poses);
        let m = RabMedium::new(RabParams { reflections: false, ..quiet() });
        let mut out = Vec::new();
        m.receive(1, &poses, &walls, &bodies, &mut ChaCha8Rng::seed_from_u64(1), &mut out);
        // only robot 1's own wall return: robot 0's message is blocked by the wall
        assert!(out.iter().all(|d| d.reading.sender == 1), "the wall is between them: {out:?}");
        assert_eq!(out.len(), 1);
    }

    #[test]
    fn a_body_reflects_weaker_than_a_wall() {
        // robot 1 is 10 cm behind robot 0: its body return reads much farther than 6.5 cm
        let poses = [Pose::new(0.10, 0.5, 0.0), Pose::new(0.0, 0.5, 0.0)];
        let (walls, bodies) = setup(&poses);
        let m = RabMedium::new(quiet());
        let mut out = Vec::new();
        m.receive(0, &poses, &walls, &bodies, &mut ChaCha8Rng::seed_from_u64(1), &mut out);
        let body = out.iter().find(|d| d.provenance == Provenance::Body(1)).expect("body return");
        assert!(body.reading.range_m > 0.15, "{body:?}");
        assert!((body.path_m - 2.0 * 0.065).abs() < 1e-12);
    }

    #[test]
    fn disc_specular_point_is_symmetric() {
        let (q, cos_i) =
            disc_specular_point(Vec2::new(-1.0, 1.0), Vec2::new(1.0, 1.0), Vec2::new(0.0, 0.0), 0.1).unwrap();
        assert!(
            (q - Vec2::new(0.0, 0.1)).norm() < 1e-9
                && (cos_i - 0.9f64.hypot(0.0) / 0.9f64.hypot(1.0)).abs() < 0.01
        );
    }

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

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        /// The pruned reception gives exactly the exhaustive one's detections, noise
        /// and delivery order included (pruning only skips paths that yield nothing,
        /// so the random draws happen in the same order).
        #[test]
        fn pruning_changes_nothing(
            robots in proptest::collection::vec((0.05f64..1.45, 0.05f64..1.45, -3.2f64..3.2), 2..40),
            wall in (0.0f64..1.5, 0.0f64..1.5, 0.0f64..1.5, 0.0f64..1.5),
            radius in 0.02f64..0.09,
            seed in 0u64..1000,
        ) {
            let poses: Vec<Pose> = robots.iter().map(|&(x, y, t)| Pose::new(x, y, t)).collect();
            let walls = Walls::new(&[
                WallSpec {
                    points: vec![Vec2::new(0.0, 0.0), Vec2::new(1.5, 0.0), Vec2::new(1.5, 1.5), Vec2::new(0.0, 1.5)],
                    closed: true,
                },
                WallSpec { points: vec![Vec2::new(wall.0, wall.1), Vec2::new(wall.2, wall.3)], closed: false },
            ]);
            let mut bodies = Bodies::new();
            bodies.rebuild(poses.iter().map(|p| p.position()), &vec![radius; poses.len()]);
            if seed % 2 == 0 {
                bodies.index_close(CLOSE_M); // the other half runs without the index
            }
            let m = RabMedium::new(RabParams { loss_probability: 0.0, ..Default::default() });
            let (mut fast, mut slow) = (Vec::new(), Vec::new());
            let mut scratch = RabScratch::default();
            for me in 0..poses.len() {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                m.receive_impl::<true, _>(me, &poses, &walls, &bodies, &mut rng, &mut fast, &mut scratch);
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                m.receive_impl::<false, _>(me, &poses, &walls, &bodies, &mut rng, &mut slow, &mut scratch);
                proptest::prop_assert_eq!(&fast, &slow, "receiver {}", me);
            }
        }
    }

    #[test]
    fn pruning_holds_in_a_crowd_too_dense_for_the_close_lists() {
        // 49 small robots 3 cm apart: more close neighbours than a list holds
        let poses: Vec<Pose> = (0..49)
            .map(|i| Pose::new(0.5 + 0.03 * (i % 7) as f64, 0.5 + 0.03 * (i / 7) as f64, i as f64))
            .collect();
        let walls =
            Walls::new(&[WallSpec { points: vec![Vec2::new(0.0, 0.4), Vec2::new(2.0, 0.4)], closed: false }]);
        let mut bodies = Bodies::new();
        bodies.rebuild(poses.iter().map(|p| p.position()), &vec![0.012; poses.len()]);
        bodies.index_close(CLOSE_M);
        assert!(bodies.close_to(24, CLOSE_M).is_none(), "the centre robot's list overflows");
        let m = RabMedium::new(RabParams { loss_probability: 0.0, ..Default::default() });
        let (mut fast, mut slow) = (Vec::new(), Vec::new());
        let mut scratch = RabScratch::default();
        let mut body_copies = 0;
        for me in 0..poses.len() {
            let mut rng = ChaCha8Rng::seed_from_u64(9);
            m.receive_impl::<true, _>(me, &poses, &walls, &bodies, &mut rng, &mut fast, &mut scratch);
            let mut rng = ChaCha8Rng::seed_from_u64(9);
            m.receive_impl::<false, _>(me, &poses, &walls, &bodies, &mut rng, &mut slow, &mut scratch);
            assert_eq!(fast, slow, "receiver {me}");
            body_copies += fast.iter().filter(|d| matches!(d.provenance, Provenance::Body(_))).count();
        }
        assert!(body_copies > 0, "bodies reflect in such a crowd");
    }

    #[test]
    fn measured_model_median_is_about_right() {
        let m = RabMedium::new(RabParams { range_noise: RangeNoise::Measured, ..quiet() });
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut v: Vec<f64> = (0..2001).map(|_| m.noisy_range(0.10, &mut rng)).collect();
        v.sort_by(f64::total_cmp);
        let med = v[1000];
        assert!((0.08..0.13).contains(&med), "median {med}");
        assert!(v[1700] > 0.2, "heavy tail: {}", v[1700]);
    }
}
