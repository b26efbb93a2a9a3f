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
}

/// A receiver's neighbourhood (bodies and wall segments within range), gathered
/// once per period and reused between calls.
#[derive(Debug, Clone, Default)]
pub struct RabScratch {
    bodies: Vec<Neighbour>,
    segments: Vec<(u32, crate::geometry::Segment)>,
}

impl RabScratch {
    /// Buffers with room for `n` neighbours and `n / 4` wall segments.
    pub fn with_capacity(n: usize) -> Self {
        RabScratch { bodies: Vec::with_capacity(n), segments: Vec::with_capacity(n / 4) }
    }

    fn gather(&mut self, me: usize, r: Vec2, range: f64, walls: &Walls, bodies: &Bodies) {
        self.bodies.clear();
        self.segments.clear();
        let h = Vec2::new(range, range);
        bodies.near(r - h, r + h, |j| {
            let j = j as usize;
            if j == me {
                return;
            }
            let c = bodies.centre(j);
            let rad = bodies.radius(j);
            let dist = (c - r).norm();
            if dist <= range + rad {
                self.bodies.push(Neighbour { index: j, centre: c, radius: rad, dist });
            }
        });
        walls.near(r - h, r + h, |k, seg| {
            if seg.distance(r) <= range {
                self.segments.push((k, *seg));
            }
        });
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
        pose: &Pose,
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
        out.clear();
        let p = &self.params;
        if !p.enabled {
            return;
        }
        let pose = &poses[me];
        let r = pose.position();
        let me_id = me as RobotId;
        let own_sigma = p.own_range_sigma;
        let range = p.range_m;

        // The receiver's neighbourhood, gathered once: every body and wall segment
        // within range (all paths of length <= range stay within it).
        scratch.gather(me, r, range, walls, bodies);
        let near = &scratch.bodies;
        let segs = &scratch.segments;
        // whether a body (other than `skip`) cuts the segment a -> b (both within range
        // of the receiver r; a body farther from r than both ends cannot cut it)
        let body_blocks = |a: Vec2, b: Vec2, skip: [usize; 3]| {
            let d = b - a;
            let l2 = d.norm2();
            let reach = (a - r).norm().max((b - r).norm());
            near.iter().any(|nb| {
                if nb.dist - nb.radius > reach || skip.contains(&nb.index) {
                    return false;
                }
                let t = if l2 > 0.0 { ((nb.centre - a).dot(d) / l2).clamp(0.0, 1.0) } else { 0.0 };
                (a + d * t - nb.centre).norm2() < nb.radius * nb.radius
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
                if wall_blocks(r, q, Some(seg), skip_other) || body_blocks(r, q, [me, me, me]) {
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
                        || body_blocks(r, q, [me, j, j])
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
        let k_body = range * p.body_reflectivity * 0.5 * bodies.max_radius();
        let sqrt_k = k_body.sqrt();
        for sn in near.iter() {
            let (si, s, dist) = (sn.index, sn.centre, sn.dist);
            if dist > range {
                continue;
            }
            let sid = si as RobotId;
            // direct path
            if !wall_blocks(s, r, None, None) && !body_blocks(s, r, [me, si, si]) {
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
                    || body_blocks(q, r, [me, si, si])
                {
                    continue;
                }
                let est = self.noisy_range(path / p.wall_reflectivity, rng);
                out.push(self.detect(pose, q, est, path, sid, Provenance::Wall(walls.id(k)), rng));
            }
            // body reflections: only a body near the receiver or near the sender can
            // return enough (d_s d_r <= range rho f, module docs)
            if p.body_reflectivity > 0.0 {
                for bn in near.iter() {
                    let (b, c, a) = (bn.index, bn.centre, bn.radius);
                    if b == si {
                        continue;
                    }
                    // l_eq >= 2 d_s d_r / a: too weak unless d_s d_r <= range rho a / 2
                    let d_r_surface = bn.dist - a;
                    if d_r_surface > sqrt_k && d_r_surface * ((c - s).norm() - a) > k_body {
                        continue;
                    }
                    let Some((q, cos_i)) = disc_specular_point(s, r, c, a) else { continue };
                    let d_s = (s - q).norm();
                    let d_r = (r - q).norm();
                    let l_eq = convex_equivalent_path(d_s, d_r, a, cos_i);
                    if l_eq / p.body_reflectivity > range {
                        continue;
                    }
                    if wall_blocks(s, q, None, None)
                        || wall_blocks(q, r, None, None)
                        || body_blocks(s, q, [me, si, b])
                        || body_blocks(q, r, [me, si, b])
                    {
                        continue;
                    }
                    let est = self.noisy_range(l_eq / p.body_reflectivity, rng);
                    out.push(self.detect(pose, q, est, d_s + d_r, sid, Provenance::Body(b as RobotId), rng));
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
