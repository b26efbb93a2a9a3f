//! The direct path from a sender to the receiver.

use super::neighbourhood::Neighbour;
use super::reception::Reception;
use super::{Detection, Provenance};
use rand::Rng;
use wallfollow_control::RobotId;

impl<const PRUNE: bool> Reception<'_, PRUNE> {
    /// The direct path from sender `sn` (within range) to the receiver, if no wall
    /// or other body blocks it; read at its length with the configured noise.
    pub(super) fn direct<R: Rng + ?Sized>(&self, sn: &Neighbour, rng: &mut R, out: &mut Vec<Detection>) {
        let r = self.rx.position();
        let (si, s, dist) = (sn.index, sn.centre, sn.dist);
        if !self.hood.wall_blocks(s, r, None, None)
            && !self.hood.direct_blocked::<PRUNE>(sn, [self.me, si, si])
        {
            let est = self.range_est(dist, rng);
            out.push(self.detect(s, est, dist, si as RobotId, Provenance::Direct, rng));
        }
    }
}
