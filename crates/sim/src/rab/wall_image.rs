//! First-order specular reflections off wall segments, by the image-source method
//! (modeling.md): the sender mirrored across a segment's line, joined to the
//! receiver, reflects off the segment where that line crosses it.

use super::neighbourhood::{NearSegment, Neighbour};
use super::reception::Reception;
use super::{Detection, Provenance};
use crate::geometry::mirror_point;
use rand::Rng;
use wallfollow_control::RobotId;

impl<const PRUNE: bool> Reception<'_, PRUNE> {
    /// The reflections of sender `sn`'s message off every wall segment of the
    /// neighbourhood, in the neighbourhood's order.
    pub(super) fn wall_images<R: Rng + ?Sized>(&self, sn: &Neighbour, rng: &mut R, out: &mut Vec<Detection>) {
        for seg in self.hood.segments() {
            if let Some(d) = self.wall_image(sn, seg, rng) {
                out.push(d);
            }
        }
    }

    /// The reflection of sender `sn`'s message off the wall segment `seg`: both on
    /// the same side of it, the reflection point inside it, the path `L` with
    /// `L / rho_wall` within range and unobstructed on both legs. Read at
    /// `L / rho_wall` with the configured noise.
    fn wall_image<R: Rng + ?Sized>(
        &self,
        sn: &Neighbour,
        seg: &NearSegment,
        rng: &mut R,
    ) -> Option<Detection> {
        let p = self.params;
        let r = self.rx.position();
        let (si, s) = (sn.index, sn.centre);
        // the segment's frame and the receiver's side, computed once per reception
        let NearSegment { index: k, segment: seg, e, el, n, dr } = *seg;
        if el == 0.0 {
            return None;
        }
        let ds = (s - seg.a).dot(n);
        if ds * dr <= 0.0 {
            return None; // not on the same side
        }
        let img = mirror_point(s, seg.a, n);
        let path = (img - r).norm();
        if path / p.wall_reflectivity > p.range_m {
            return None;
        }
        let den = (img - r).dot(n);
        if den == 0.0 {
            return None;
        }
        let t = (seg.a - r).dot(n) / den;
        if !(0.0 < t && t < 1.0) {
            return None;
        }
        let q = r + (img - r) * t;
        let u = (q - seg.a).dot(e) / (el * el);
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let skip = [self.me, si, si];
        if self.hood.wall_blocks(s, q, Some(k), None)
            || self.hood.wall_blocks(q, r, Some(k), None)
            || self.hood.body_blocks(s, q, skip)
            || self.hood.body_blocks_to_rx::<PRUNE>(q, path * t, skip)
        {
            return None;
        }
        let est = self.range_est(path / p.wall_reflectivity, rng);
        Some(self.detect(q, est, path, si as RobotId, Provenance::Wall(self.walls.id(k)), rng))
    }
}
