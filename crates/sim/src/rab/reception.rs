//! One reception in progress: the receiver's frame, its neighbourhood, and how a
//! detection is built from a path. Each path kind (own return, direct, wall image,
//! body reflection) is a method of [`Reception`] in a file of its own.

use super::neighbourhood::RabScratch;
use super::{Detection, Provenance};
use crate::bodies::Bodies;
use crate::geometry::{Pose, Vec2};
use crate::spec::RabParams;
use crate::walls::Walls;
use rand::Rng;
use wallfollow_control::{RabReading, RobotId};

/// The receiver's frame: its position and the rotation `robot_from_world`, computed
/// once per reception rather than per detection.
#[derive(Debug, Clone, Copy)]
pub(super) struct RxFrame {
    at: Vec2,
    /// `(sin, cos)` of minus the heading.
    sin_cos: (f64, f64),
}

impl RxFrame {
    /// The frame of a receiver at `pose`.
    pub fn new(pose: &Pose) -> Self {
        RxFrame { at: pose.position(), sin_cos: crate::math::sin_cos(-pose.theta) }
    }

    /// The receiver's position, world frame, m.
    #[inline]
    pub fn position(&self) -> Vec2 {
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

/// What every path kind of one reception reads: the parameters, the receiver and
/// its gathered neighbourhood. With `PRUNE` false every candidate path is tested
/// exhaustively (the reference the pruned reception is checked against).
pub(super) struct Reception<'a, const PRUNE: bool> {
    /// The medium's parameters.
    pub params: &'a RabParams,
    /// The receiver's index.
    pub me: usize,
    /// The receiver's frame.
    pub rx: RxFrame,
    /// All walls.
    pub walls: &'a Walls,
    /// All bodies at the start of the step.
    pub bodies: &'a Bodies,
    /// The receiver's neighbourhood, gathered for this reception.
    pub hood: &'a RabScratch,
    /// The body-reflection bound per metre of radius, `range rho_body / 2`, m.
    pub k_refl: f64,
    /// Whether copies get their noise (the ideal model). The board model gathers
    /// noiseless copies, draws nothing per copy, and adds its noise per frame.
    pub noisy: bool,
}

impl<const PRUNE: bool> Reception<'_, PRUNE> {
    /// The receiver's id.
    #[inline]
    pub fn me_id(&self) -> RobotId {
        self.me as RobotId
    }

    /// The range estimate of another robot's copy at equivalent distance `d_eq`
    /// (m): noisy per [`RabParams::range_noise`], or `d_eq` itself when not `noisy`.
    #[inline]
    pub fn range_est<R: Rng + ?Sized>(&self, d_eq: f64, rng: &mut R) -> f64 {
        if self.noisy { super::range::noisy_range(self.params.range_noise, d_eq, rng) } else { d_eq }
    }

    /// The range estimate of an own return that reads `d` (m) without noise.
    #[inline]
    pub fn own_est<R: Rng + ?Sized>(&self, d: f64, rng: &mut R) -> f64 {
        if self.noisy { super::range::own_range(d, self.params.own_range_sigma, rng) } else { d }
    }

    /// Builds the detection of a source seen at the world point `apparent` (the
    /// sender or the reflection point) with range estimate `range_est` (m) and true
    /// path length `path_m` (m), adding the bearing noise (one standard normal
    /// drawn from `rng`) when `noisy`.
    #[inline]
    pub fn detect<R: Rng + ?Sized>(
        &self,
        apparent: Vec2,
        range_est: f64,
        path_m: f64,
        sender: RobotId,
        provenance: Provenance,
        rng: &mut R,
    ) -> Detection {
        let true_bearing = self.rx.bearing_to(apparent);
        let bearing = if self.noisy {
            let zb = crate::normal::standard_normal(rng);
            crate::math::wrap_angle(true_bearing + zb * self.params.bearing_noise_rad)
        } else {
            true_bearing
        };
        Detection {
            reading: RabReading { bearing_rad: bearing, range_m: range_est, sender },
            provenance,
            true_bearing_rad: true_bearing,
            path_m,
        }
    }
}
