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
//! [`RangeNoise`](crate::spec::RangeNoise)), packet loss, a random delivery order, and the cap on messages.
//!
//! # Layout
//! The neighbourhood a receiver gathers once per period and its line-of-sight tests
//! are in `neighbourhood.rs`, the range models in `range.rs`, and each path kind in
//! a file of its own: `own_return.rs`, `direct.rs`, `wall_image.rs`,
//! `body_reflection.rs` (all methods of the one reception in progress of
//! `reception.rs`).

mod board;
mod body_reflection;
mod direct;
mod neighbourhood;
mod own_return;
mod range;
mod reception;
mod wall_image;

pub use board::{BoardFrame, RECEIVER_DEG};
pub use neighbourhood::{CLOSE_M, RabScratch};

use crate::bodies::Bodies;
use crate::geometry::Pose;
use crate::spec::{RabParams, RabReception};
use crate::walls::{SegmentId, Walls};
use rand::{Rng, RngExt};
use reception::{Reception, RxFrame};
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

/// The medium: the parameters of the range & bearing boards.
#[derive(Debug, Clone)]
pub struct RabMedium {
    params: RabParams,
    /// The board model's precomputed state (`None` for the ideal model).
    board: Option<board::Board>,
}

impl RabMedium {
    /// A medium with the given parameters (emission schedules, for the board
    /// model, seeded with 0: see [`Self::with_seed`]).
    pub fn new(params: RabParams) -> Self {
        Self::with_seed(params, 0)
    }

    /// A medium whose boards' emission schedules (phases, clock errors, jitter;
    /// board model only) derive from the world's master `seed`.
    pub fn with_seed(params: RabParams, seed: u64) -> Self {
        let board = match params.reception {
            RabReception::Ideal => None,
            RabReception::Board(b) => Some(board::Board::new(b, &params, seed)),
        };
        RabMedium { params, board }
    }

    /// Whether this is the board model ([`RabReception::Board`]).
    pub fn is_board(&self) -> bool {
        self.board.is_some()
    }

    /// The parameters.
    pub fn params(&self) -> &RabParams {
        &self.params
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
    /// - A reflection off a body of radius `a` has `L_eq = d_s + d_r + d_s d_r / f`
    ///   with `f <= a / 2` (module docs), so `L_eq >= d_s + d_r + 2 d_s d_r / a`. It is
    ///   received only if `L_eq / rho <= range`, where `d_s`, `d_r` are at least the
    ///   sender's and the receiver's distances to the body's surface: so only from
    ///   senders within a threshold of the body's centre that shrinks as the body is
    ///   farther from the receiver (`refl_thr2` in `neighbourhood.rs`). A body far
    ///   from the receiver therefore reflects only senders close to it, which [`Bodies::close_to`] lists when [`Bodies::index_close`]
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

    /// The reception: the neighbourhood, then every path kind in a fixed order (own
    /// returns off walls, then off bodies; then per sender within range in slot
    /// order: direct, wall images, body reflections), then the delivery. With
    /// `PRUNE` false every candidate path is tested exhaustively (the reference the
    /// pruned version is checked against); both give the same detections.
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
        if !self.params.enabled {
            return;
        }
        self.copies::<PRUNE, R>(me, poses, walls, bodies, true, rng, out, scratch);
        self.deliver(rng, out);
    }

    /// Every copy robot `me` receives, appended to `out` in the fixed order of
    /// [`Self::receive_impl`]: own returns first, then each sender's copies
    /// together. With `noisy` false no noise is drawn: readings hold the
    /// noiseless range (equivalent distance, or the wall-calibrated distance of an
    /// own return) and the true bearing.
    #[allow(clippy::too_many_arguments)]
    fn copies<const PRUNE: bool, R: Rng + ?Sized>(
        &self,
        me: usize,
        poses: &[Pose],
        walls: &Walls,
        bodies: &Bodies,
        noisy: bool,
        rng: &mut R,
        out: &mut Vec<Detection>,
        scratch: &mut RabScratch,
    ) {
        let p = &self.params;
        let rx = RxFrame::new(&poses[me]);
        let k_refl = 0.5 * p.range_m * p.body_reflectivity;
        scratch.gather(me, rx.position(), p.range_m, k_refl, walls, bodies);
        let rec = Reception::<PRUNE> { params: p, me, rx, walls, bodies, hood: scratch, k_refl, noisy };
        if p.own_returns {
            rec.own_wall_returns(rng, out);
            if p.body_reflectivity > 0.0 {
                rec.own_body_returns(rng, out);
            }
        }
        for sn in scratch.bodies() {
            if sn.dist > p.range_m {
                continue;
            }
            rec.direct(sn, rng, out);
            if !p.reflections {
                continue;
            }
            rec.wall_images(sn, rng, out);
            if p.body_reflectivity > 0.0 {
                rec.body_reflections(sn, rng, out);
            }
        }
    }

    /// What the board delivers of the detections: each lost with
    /// [`RabParams::loss_probability`], the rest in a random order, at most
    /// [`RabParams::max_messages`] of them (0: no cap).
    fn deliver<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut Vec<Detection>) {
        let p = &self.params;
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
    use crate::geometry::Vec2;
    use crate::spec::{RangeNoise, WallSpec};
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
    fn pruning_holds_when_a_direction_bin_overflows() {
        // 45 small robots on one ray from robot 0: more bodies in one direction bin
        // than it holds, so tests in that direction look at every body
        let mut poses = vec![Pose::new(0.5, 0.5, 0.3)];
        poses.extend((1..46).map(|i| Pose::new(0.5 + 0.0165 * i as f64, 0.5 + 0.0004 * i as f64, i as f64)));
        let walls = Walls::new(&[WallSpec {
            points: vec![Vec2::new(0.0, 0.45), Vec2::new(2.0, 0.45)],
            closed: false,
        }]);
        let mut bodies = Bodies::new();
        bodies.rebuild(poses.iter().map(|p| p.position()), &vec![0.008; poses.len()]);
        bodies.index_close(CLOSE_M);
        let m = RabMedium::new(RabParams { loss_probability: 0.0, ..Default::default() });
        let (mut fast, mut slow) = (Vec::new(), Vec::new());
        let mut scratch = RabScratch::default();
        for me in 0..poses.len() {
            let mut rng = ChaCha8Rng::seed_from_u64(5);
            m.receive_impl::<true, _>(me, &poses, &walls, &bodies, &mut rng, &mut fast, &mut scratch);
            let mut rng = ChaCha8Rng::seed_from_u64(5);
            m.receive_impl::<false, _>(me, &poses, &walls, &bodies, &mut rng, &mut slow, &mut scratch);
            assert_eq!(fast, slow, "receiver {me}");
        }
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        m.receive_impl::<true, _>(0, &poses, &walls, &bodies, &mut rng, &mut fast, &mut scratch);
        assert!(scratch.overflowing_bins() > 0, "the ray's bin overflows");
        assert!(fast.iter().any(|d| d.reading.sender == 1), "the nearest one is in sight");
        assert!(
            !fast.iter().any(|d| d.reading.sender == 45 && d.provenance == Provenance::Direct),
            "the farthest is not"
        );
    }

    #[test]
    fn a_scratch_reused_across_worlds_gives_what_a_fresh_one_gives() {
        // the per-slot map of the neighbourhood outlives a reception: a large world,
        // then a small one, then the large one again, with one scratch
        let world = |k: usize| {
            let poses: Vec<Pose> = (0..k * k)
                .map(|i| Pose::new(0.1 + 0.09 * (i % k) as f64, 0.1 + 0.09 * (i / k) as f64, i as f64))
                .collect();
            let walls = Walls::new(&[WallSpec {
                points: vec![
                    Vec2::new(0.0, 0.0),
                    Vec2::new(2.0, 0.0),
                    Vec2::new(2.0, 2.0),
                    Vec2::new(0.0, 2.0),
                ],
                closed: true,
            }]);
            let mut bodies = Bodies::new();
            bodies.rebuild(poses.iter().map(|p| p.position()), &vec![0.035; poses.len()]);
            bodies.index_close(CLOSE_M);
            (poses, walls, bodies)
        };
        let m = RabMedium::new(RabParams { loss_probability: 0.0, ..Default::default() });
        let mut reused = RabScratch::default();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for k in [9, 3, 9] {
            let (poses, walls, bodies) = world(k);
            for me in 0..poses.len() {
                let mut rng = ChaCha8Rng::seed_from_u64(me as u64);
                m.receive_with(me, &poses, &walls, &bodies, &mut rng, &mut a, &mut reused);
                let mut rng = ChaCha8Rng::seed_from_u64(me as u64);
                m.receive_with(me, &poses, &walls, &bodies, &mut rng, &mut b, &mut RabScratch::default());
                assert_eq!(a, b, "{k} x {k}, receiver {me}");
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
}
