//! The built-in controller kinds, registered like any other ([`register`]): the
//! leader's wall follower, the follower and the Braitenberg benchmark controller.
//! Their tables are `raw.rs`'s `Raw*` structs, their checks `validate.rs`'s.

use wallfollow_control::{
    Braitenberg, BraitenbergParams, IrWallParams, PathFollower, PursuitFollower, WallFollow,
    WallFollowParams, WallSensing, ir_wall,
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
        let mut params = validate::wall_follow(r.ctx, &r.table, &raw, r.body)?;
        let sensing = match raw.sensing.as_deref() {
            None => "rab",
            Some(s) => r.one_of("sensing", "sensing", s, &["rab", "ir"])?,
        };
        if sensing == "ir" {
            let ir = IrWallParams::default();
            params.sensing = WallSensing::Ir(ir);
            // the IR estimate reaches a few centimetres (ir_wall::max_set_point_m)
            let usable = ir_wall::max_set_point_m(params.side, params.body_radius_m, &ir);
            match raw.distance_m {
                None => params.distance_m = IR_DEFAULT_DISTANCE_M.min(usable),
                Some(d) if d > usable => {
                    return Err(r.error(
                        "distance_m",
                        format!(
                            "{d} m is beyond the IR wall estimate's range with sensing = \"ir\" \
                             (usable: 0 < distance_m <= {usable:.3} m; default {IR_DEFAULT_DISTANCE_M})"
                        ),
                    ));
                }
                Some(_) => {}
            }
            if raw.search_turn_rad_s.is_none() {
                // lost round a convex corner (a wall's end, a pillar) the wall is
                // within IR range only on a circle of radius R + body about it:
                // search on that circle (eq. (2)-(3): radius = omega_k l / difference)
                params.search_turn_rad_s =
                    params.forward_rad_s * r.body().axle_m / (params.distance_m + params.body_radius_m);
            }
        }
        Ok(ControllerSpec::WallFollow(params))
    }
}

/// The set point `R` of an IR-sensing wall follower when the scenario gives none,
/// m: well inside the IR estimate's reach
/// ([`ir_wall::max_set_point_m`], 0.047 m for the e-puck), so that the robot still
/// has a bearing when angled away from the wall.
pub(crate) const IR_DEFAULT_DISTANCE_M: f64 = 0.03;

impl ControllerParams for WallFollowParams {
    fn build(&self) -> BoxedController {
        Box::new(WallFollow::new(*self))
    }

    fn needs_rab(&self) -> bool {
        self.sensing.needs_rab()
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

    fn needs_rab(&self) -> bool {
        // both followers track the target's range & bearing signal
        true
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

    fn needs_rab(&self) -> bool {
        false
    }
}
