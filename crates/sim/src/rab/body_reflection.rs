//! First-order reflections off other robots' bodies, each a convex mirror (module
//! docs of [`super`]), and the bound that limits which bodies can reflect a sender
//! strongly enough (derived in [`super::RabMedium::receive_with`]).

use super::neighbourhood::{CLOSE_M, Neighbour};
use super::reception::Reception;
use super::{Detection, Provenance};
use crate::geometry::Vec2;
use rand::Rng;
use wallfollow_control::RobotId;

/// A specular point on a disc: where a signal reflects, and how obliquely.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct SpecularPoint {
    /// The reflection point on the disc's rim, world frame, m.
    pub at: Vec2,
    /// Cosine of the angle of incidence (between the incoming ray and the normal).
    pub cos_incidence: f64,
}

/// Convex-mirror equivalent path length (m) of a reflection off a disc of radius
/// `radius` (m), source `d_s` and receiver `d_r` (m) from the reflection point,
/// incidence cosine `cos_i` (module docs of [`super`]).
#[inline]
pub(super) fn convex_equivalent_path(d_s: f64, d_r: f64, radius: f64, cos_i: f64) -> f64 {
    let f = 0.5 * radius * cos_i.max(1e-3);
    let d_i = d_s * f / (d_s + f);
    if d_i <= 0.0 { f64::INFINITY } else { d_s * (d_r + d_i) / d_i }
}

/// The specular point on a disc (centre `c`, radius `a`) for a signal from `s` to `r`,
/// both outside it: where the normal bisects the angle `s-q-r`. Fixed-point
/// iteration on the normal; `None` if there is none (a degenerate geometry, or a
/// point not seen from both ends).
pub(super) fn disc_specular_point(s: Vec2, r: Vec2, c: Vec2, a: f64) -> Option<SpecularPoint> {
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
    Some(SpecularPoint { at: q, cos_incidence: cos_i })
}

impl<const PRUNE: bool> Reception<'_, PRUNE> {
    /// The reflections of sender `sn`'s message off the other bodies of the
    /// neighbourhood, in slot order. With `PRUNE`, only the bodies that pass the
    /// bound: the receiver's close bodies, and the others only if the sender is
    /// within their threshold, found through the sender's close-pair list when
    /// [`crate::bodies::Bodies::index_close`] built one.
    pub(super) fn body_reflections<R: Rng + ?Sized>(
        &self,
        sn: &Neighbour,
        rng: &mut R,
        out: &mut Vec<Detection>,
    ) {
        let (si, s) = (sn.index, sn.centre);
        let mut reflect = |bn: &Neighbour| {
            if bn.index != si
                && (!PRUNE || (bn.centre - s).norm2() < bn.refl_thr2)
                && let Some(d) = self.body_reflection(sn, bn, rng)
            {
                out.push(d);
            }
        };
        let near = self.hood.bodies();
        match self.bodies.close_to(si, CLOSE_M) {
            Some(list) if PRUNE => {
                // the receiver's close bodies, merged in slot order with the
                // other bodies near the sender (the order of `near`)
                let mut a = self.hood.close_bodies().peekable();
                for &slot in list {
                    // a body near the sender but not a neighbour of the receiver (or
                    // the receiver itself) is not in the neighbourhood
                    let Some(k) = self.hood.hood_index(slot) else {
                        continue;
                    };
                    let bn = &near[k];
                    if bn.is_close() {
                        continue; // a close body: taken from `a`
                    }
                    while let Some(bn) = a.next_if(|bn| bn.slot < slot) {
                        reflect(bn);
                    }
                    reflect(bn);
                }
                a.for_each(reflect);
            }
            _ => near.iter().for_each(reflect),
        }
    }

    /// The reflection of sender `sn`'s message off body `bn` toward the receiver, if
    /// strong enough (`L_eq / rho_body` within range) and unobstructed; read at
    /// `L_eq / rho_body` with the configured noise.
    fn body_reflection<R: Rng + ?Sized>(
        &self,
        sn: &Neighbour,
        bn: &Neighbour,
        rng: &mut R,
    ) -> Option<Detection> {
        let p = self.params;
        let r = self.rx.position();
        let (si, s) = (sn.index, sn.centre);
        let (b, c, a) = (bn.index, bn.centre, bn.radius);
        let SpecularPoint { at: q, cos_incidence: cos_i } = disc_specular_point(s, r, c, a)?;
        let d_s = (s - q).norm();
        let d_r = (r - q).norm();
        let l_eq = convex_equivalent_path(d_s, d_r, a, cos_i);
        if l_eq / p.body_reflectivity > p.range_m {
            return None;
        }
        let skip = [self.me, si, b];
        if self.hood.wall_blocks(s, q, None, None)
            || self.hood.wall_blocks(q, r, None, None)
            || self.hood.body_blocks(s, q, skip)
            || self.hood.body_blocks_to_rx::<PRUNE>(q, d_r, skip)
        {
            return None;
        }
        let est = self.range_est(l_eq / p.body_reflectivity, rng);
        Some(self.detect(q, est, d_s + d_r, si as RobotId, Provenance::Body(b as RobotId), rng))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disc_specular_point_is_symmetric() {
        let sp =
            disc_specular_point(Vec2::new(-1.0, 1.0), Vec2::new(1.0, 1.0), Vec2::new(0.0, 0.0), 0.1).unwrap();
        assert!(
            (sp.at - Vec2::new(0.0, 0.1)).norm() < 1e-9
                && (sp.cos_incidence - 0.9f64.hypot(0.0) / 0.9f64.hypot(1.0)).abs() < 0.01
        );
    }

    #[test]
    fn equivalent_path_of_a_head_on_return() {
        // d_s = d_r = d, f = a / 2: L_eq = d (d + d_i) / d_i with d_i = d f / (d + f)
        let (d, a) = (0.03, 0.035);
        let f = a / 2.0;
        let d_i = d * f / (d + f);
        let l = convex_equivalent_path(d, d, a, 1.0);
        assert!((l - d * (d + d_i) / d_i).abs() < 1e-15 && l > 2.0 * d);
    }
}
