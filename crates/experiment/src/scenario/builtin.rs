//! The built-in controller kinds, registered like any other ([`register`]): the
//! leader's wall follower, the follower and the Braitenberg benchmark controller.
//! Their tables are `raw.rs`'s `Raw*` structs, their checks `validate.rs`'s.

use wallfollow_control::{
    Braitenberg, BraitenbergParams, PathFollower, PursuitFollower, WallFollow, WallFollowParams,
};
use wallfollow_sim::BoxedController;

use super::raw::{RawBraitenberg, RawTrack, RawWallFollow};
use super::registry::{ControllerKind, ControllerParams, Registry, RobotContext};
use super::{ControllerSpec, FollowerSpec, ScenarioError, validate};
use crate::metrics::Role;

/// The built-in kinds, in the order error messages list them.
pub(crate) fn register(r: Registry) -> Registry {
    r.with(WallFollowKind).with(TrackKind).with(BraitenbergKind)
}

/// `controller = "wall_follow"`: [`WallFollowParams`], eq. (4)-(7).
struct WallFollowKind;

impl ControllerKind for WallFollowKind {
    type Table = RawWallFollow;

    fn name(&self) -> &'static str {
        "wall_follow"
    }

    fn configure(
        &self,
        table: Option<RawWallFollow>,
        r: &RobotContext<'_>,
    ) -> Result<ControllerSpec, ScenarioError> {
        let raw = table.unwrap_or_default();
        Ok(ControllerSpec::WallFollow(validate::wall_follow(r.ctx, &r.table, &raw, r.body)?))
    }
}

impl ControllerParams for WallFollowParams {
    fn build(&self) -> BoxedController {
        Box::new(WallFollow::new(*self))
    }

    fn role(&self) -> Role {
        Role::WallFollower { distance_m: self.distance_m }
    }
}

/// `controller = "track"`: a follower ([`FollowerSpec`]: the paper's pursuit,
/// eq. (8)-(9), or the path follower); needs its table (the target).
struct TrackKind;

impl ControllerKind for TrackKind {
    type Table = RawTrack;

    fn name(&self) -> &'static str {
        "track"
    }

    fn configure(
        &self,
        table: Option<RawTrack>,
        r: &RobotContext<'_>,
    ) -> Result<ControllerSpec, ScenarioError> {
        let Some(raw) = table.as_ref() else {
            return Err(r.ctx.error(
                &r.table,
                "controller = \"track\" needs a [robots.track] table with target = \"<robot name>\"",
            ));
        };
        let (params, _target) = validate::track(r.ctx, &r.table, raw, r.body, &r.robot, r.names)?;
        Ok(ControllerSpec::Track(params))
    }
}

impl ControllerParams for FollowerSpec {
    fn build(&self) -> BoxedController {
        match self {
            FollowerSpec::Pursuit(p) => Box::new(PursuitFollower::new(*p)),
            FollowerSpec::Path(p) => Box::new(PathFollower::new(*p)),
        }
    }

    fn role(&self) -> Role {
        Role::Follower { target: self.follower().target as usize, distance_m: self.follower().distance_m }
    }
}

/// `controller = "braitenberg"`: [`BraitenbergParams`] (benchmark workload).
struct BraitenbergKind;

impl ControllerKind for BraitenbergKind {
    type Table = RawBraitenberg;

    fn name(&self) -> &'static str {
        "braitenberg"
    }

    fn configure(
        &self,
        table: Option<RawBraitenberg>,
        r: &RobotContext<'_>,
    ) -> Result<ControllerSpec, ScenarioError> {
        Ok(ControllerSpec::Braitenberg(validate::braitenberg(r.ctx, &r.table, table.as_ref(), r.body)?))
    }
}

impl ControllerParams for BraitenbergParams {
    fn build(&self) -> BoxedController {
        Box::new(Braitenberg::new(*self))
    }
}
