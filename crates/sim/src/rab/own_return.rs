//! A robot's own signal returned by the surfaces around it: how a leader senses
//! walls (paper section 4.2). Calibrated on walls: a flat wall at distance `d`
//! (path `2d`) reads `d`.

use super::body_reflection::convex_equivalent_path;
use super::reception::Reception;
use super::{Detection, Provenance};
use crate::walls::Adjoining;
use rand::Rng;
use wallfollow_control::RobotId;

impl<const PRUNE: bool> Reception<'_, PRUNE> {
    /// The own signal returned by the walls: one copy per return point of
    /// [`crate::walls::Walls::returns`] (feet of perpendiculars, convex corners, open
    /// ends) within `range rho_wall / 2` and in sight, read at its distance `d` with
    /// log-normal noise.
    pub(super) fn own_wall_returns<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut Vec<Detection>) {
        let p = self.params;
        let r = self.rx.position();
        let walls = self.walls;
        let me = self.me;
        let max_d = 0.5 * p.range_m * p.wall_reflectivity;
        walls.returns(r, max_d, |q, d, seg| {
            let Adjoining { at_a: pa, at_b: pb } = walls.neighbours(seg);
            let s = walls.segments()[seg as usize];
            let at_vertex = (q - s.a).norm2() == 0.0 || (q - s.b).norm2() == 0.0;
            let skip_other = if at_vertex { if (q - s.a).norm2() == 0.0 { pa } else { pb } } else { None };
            if self.hood.wall_blocks(r, q, Some(seg), skip_other)
                || self.hood.body_blocks_to_rx::<PRUNE>(q, d, [me, me, me])
            {
                return;
            }
            let id = walls.id(seg);
            let prov = if at_vertex { Provenance::Corner(id) } else { Provenance::Wall(id) };
            let est = self.own_est(d, rng);
            out.push(self.detect(q, est, 2.0 * d, self.me_id(), prov, rng));
        });
    }

    /// The own signal returned by the other robots' bodies (convex mirrors, module
    /// docs of [`super`]): one copy per body whose surface is within `range / 2` and
    /// in sight, read as `(L_eq / 2) rho_wall / rho_body` with log-normal noise.
    pub(super) fn own_body_returns<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut Vec<Detection>) {
        let p = self.params;
        let r = self.rx.position();
        let range = p.range_m;
        for nb in self.hood.bodies() {
            let (j, c, a) = (nb.index, nb.centre, nb.radius);
            let dc = nb.dist;
            let d = dc - a;
            if d <= 0.0 || d > 0.5 * range {
                continue;
            }
            // too weak, known without the divisions below: L_eq = d + d (d + f) / f
            // with f = a / 2 exceeds 2 d^2 / a, and it is read only if
            // L_eq / rho_body <= range, i.e. d^2 < a range rho_body / 2 = a k_refl
            // (the margin covers the rounding of the exact test, ~1e-15)
            if d * d > a * self.k_refl * (1.0 + 1e-9) {
                continue;
            }
            let q = c + (r - c) * (a / dc);
            let l_eq = convex_equivalent_path(d, d, a, 1.0);
            // calibrated on walls: reads (L_eq / 2) rho_wall / rho_body
            let est_true = 0.5 * l_eq * p.wall_reflectivity / p.body_reflectivity;
            if 2.0 * est_true / p.wall_reflectivity > range
                || self.hood.wall_blocks(r, q, None, None)
                || self.hood.body_blocks_to_rx::<PRUNE>(q, d, [self.me, j, j])
            {
                continue;
            }
            let est = self.own_est(est_true, rng);
            out.push(self.detect(q, est, 2.0 * d, self.me_id(), Provenance::Body(j as RobotId), rng));
        }
    }
}
