//! From the file as written ([`RawScenario`]) to a validated [`Scenario`]: every
//! semantic check, each with its own message.

use wallfollow_control::{
    AvoidParams, BraitenbergParams, FollowerParams, LostParams, MirrorFilter, PathParams, PursuitParams,
    RobotId, Side, TargetTrackerParams, WallFollowParams, epuck,
};

use crate::metrics::Role;
use wallfollow_sim::{
    BodyParams, IrParams, MAX_LATENCY_STEPS, Pose, RabParams, RabReception, RangeNoise, RobotSpec, Segment,
    Vec2, WallSpec, Wire, WorldSpec, latency_steps,
};

use super::bounds::{self, Sign, b};
use super::locate::{Context, FieldPath};
use super::raw::{
    RawBody, RawBraitenberg, RawRab, RawRobot, RawScenario, RawTrack, RawTracker, RawWallFollow,
};
use super::registry::{Registry, RobotContext};
use super::{FollowerSpec, RobotEntry, Scenario, ScenarioError};

type Result<T> = std::result::Result<T, ScenarioError>;

/// Control period used when `experiment.dt_s` is absent, s (Webots' e-puck default).
pub(crate) const DEFAULT_DT_S: f64 = 0.032;

/// Highest raw IR value (12-bit ADC).
const IR_MAX: i64 = 4095;

/// Colour names accepted for `color` (CSS values).
pub(crate) const COLORS: [(&str, [u8; 3]); 18] = [
    ("black", [0x00, 0x00, 0x00]),
    ("white", [0xff, 0xff, 0xff]),
    ("gray", [0x80, 0x80, 0x80]),
    ("grey", [0x80, 0x80, 0x80]),
    ("red", [0xff, 0x00, 0x00]),
    ("green", [0x00, 0x80, 0x00]),
    ("blue", [0x00, 0x00, 0xff]),
    ("yellow", [0xff, 0xff, 0x00]),
    ("orange", [0xff, 0xa5, 0x00]),
    ("purple", [0x80, 0x00, 0x80]),
    ("magenta", [0xff, 0x00, 0xff]),
    ("cyan", [0x00, 0xff, 0xff]),
    ("brown", [0xa5, 0x2a, 0x2a]),
    ("pink", [0xff, 0xc0, 0xcb]),
    ("olive", [0x80, 0x80, 0x00]),
    ("teal", [0x00, 0x80, 0x80]),
    ("navy", [0x00, 0x00, 0x80]),
    ("maroon", [0x80, 0x00, 0x00]),
];

pub(crate) fn positive(ctx: &Context<'_>, path: &FieldPath, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(ctx.error(path, format!("must be a finite number > 0, got {v}")))
    }
}

pub(crate) fn non_negative(ctx: &Context<'_>, path: &FieldPath, v: f64) -> Result<f64> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(ctx.error(path, format!("must be a finite number >= 0, got {v}")))
    }
}

pub(crate) fn finite(ctx: &Context<'_>, path: &FieldPath, v: f64) -> Result<f64> {
    if v.is_finite() { Ok(v) } else { Err(ctx.error(path, format!("must be a finite number, got {v}"))) }
}

/// `v` checked by `check` if given, else `default`.
pub(crate) fn opt(
    ctx: &Context<'_>,
    path: &FieldPath,
    v: Option<f64>,
    default: f64,
    check: fn(&Context<'_>, &FieldPath, f64) -> Result<f64>,
) -> Result<f64> {
    match v {
        Some(v) => check(ctx, path, v),
        None => Ok(default),
    }
}

/// `v` checked against the row `key` of the bounds table: its sign rule first
/// (`must be a finite number > 0, …`), then its range.
pub(crate) fn check(ctx: &Context<'_>, path: &FieldPath, v: f64, key: &str) -> Result<f64> {
    let Some(b) = bounds::bound(key) else { return finite(ctx, path, v) };
    let v = match b.sign {
        Sign::Positive => positive(ctx, path, v)?,
        Sign::NonNegative => non_negative(ctx, path, v)?,
        Sign::Any | Sign::Integer => finite(ctx, path, v)?,
    };
    if b.contains(v) { Ok(v) } else { Err(ctx.error(path, b.message(v))) }
}

/// `v` checked against the row `key` of the bounds table, `default` if absent.
pub(crate) fn num(
    ctx: &Context<'_>,
    path: &FieldPath,
    v: Option<f64>,
    default: f64,
    key: &str,
) -> Result<f64> {
    match v {
        Some(v) => check(ctx, path, v, key),
        None => Ok(default),
    }
}

/// An integer in `min..=max`; `what` describes the allowed values.
fn integer(
    ctx: &Context<'_>,
    path: &FieldPath,
    v: &toml::Value,
    min: i64,
    max: i64,
    what: &str,
) -> Result<i64> {
    match v {
        toml::Value::Integer(i) if (min..=max).contains(i) => Ok(*i),
        toml::Value::Integer(i) => Err(ctx.error(path, format!("must be {what}, got {i}"))),
        toml::Value::Float(f) => {
            Err(ctx.shape_error(path, format!("must be {what}, got {f} (not an integer)")))
        }
        other => Err(ctx.shape_error(path, format!("must be {what}, got a {}", other.type_str()))),
    }
}

/// `name` if it is one of `allowed`, else an error listing them.
pub(crate) fn one_of<'n>(
    ctx: &Context<'_>,
    path: &FieldPath,
    what: &str,
    name: &str,
    allowed: &[&'n str],
) -> Result<&'n str> {
    match allowed.iter().find(|a| **a == name) {
        Some(a) => Ok(a),
        None => {
            let list: Vec<String> = allowed.iter().map(|a| format!("\"{a}\"")).collect();
            Err(ctx.shape_error(
                path,
                format!("unknown {what} \"{name}\" (expected one of: {})", list.join(", ")),
            ))
        }
    }
}

fn parse_color(ctx: &Context<'_>, path: &FieldPath, s: &str) -> Result<[u8; 3]> {
    let lower = s.trim().to_ascii_lowercase();
    if let Some((_, rgb)) = COLORS.iter().find(|(n, _)| *n == lower) {
        return Ok(*rgb);
    }
    let hex = lower.strip_prefix('#').filter(|h| h.len() == 6 && h.chars().all(|c| c.is_ascii_hexdigit()));
    if let Some(hex) = hex {
        let byte = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).unwrap_or(0);
        return Ok([byte(0), byte(2), byte(4)]);
    }
    let names: Vec<&str> = COLORS.iter().map(|(n, _)| *n).collect();
    Err(ctx.shape_error(
        path,
        format!("unknown colour \"{s}\" (expected \"#rrggbb\" or one of: {})", names.join(", ")),
    ))
}

fn fmt_point(p: &[f64]) -> String {
    let parts: Vec<String> = p.iter().map(|v| v.to_string()).collect();
    format!("[{}]", parts.join(", "))
}

/// Checks everything and builds the scenario. `seed`, if given, replaces
/// `experiment.seed` (which must still be valid). `merged` is the text `raw` was
/// deserialised from; `registry` holds the controller kinds.
pub(crate) fn build(
    ctx: &Context<'_>,
    raw: RawScenario,
    seed: Option<u64>,
    merged: &str,
    registry: &Registry,
) -> Result<Scenario> {
    let root = FieldPath::root();
    // the controller tables deserialise (types, unknown fields) before any other check
    for (i, r) in raw.robots.iter().flatten().enumerate() {
        for (kind, value) in &r.tables {
            if let Some(k) = registry.get(kind) {
                k.check_table(merged, i, value).map_err(|e| super::deserialize_error(ctx, merged, &e))?;
            }
        }
    }
    if raw.name.trim().is_empty() {
        return Err(ctx.error(&root.k("name"), "must not be empty"));
    }

    // [experiment]
    let ep = root.k("experiment");
    let duration_s = check(ctx, &ep.k("duration_s"), raw.experiment.duration_s, b!("experiment.duration_s"))?;
    let file_seed = integer(ctx, &ep.k("seed"), &raw.experiment.seed, 0, i64::MAX, "an integer >= 0")?;
    let dt_s = match raw.experiment.dt_s {
        Some(dt) => {
            let dt = positive(ctx, &ep.k("dt_s"), dt)?;
            if dt > duration_s {
                return Err(ctx.error(
                    &ep.k("dt_s"),
                    format!("must not exceed experiment.duration_s ({duration_s} s), got {dt}"),
                ));
            }
            check(ctx, &ep.k("dt_s"), dt, b!("experiment.dt_s"))?
        }
        None if DEFAULT_DT_S > duration_s => {
            return Err(ctx.error(
                &ep.k("duration_s"),
                format!(
                    "must be at least one time step (dt_s = {DEFAULT_DT_S} s by default), got {duration_s}"
                ),
            ));
        }
        None => DEFAULT_DT_S,
    };
    let steps = (duration_s / dt_s).round();
    if steps > bounds::MAX_STEPS as f64 {
        return Err(ctx.error(
            &ep.k("duration_s"),
            format!(
                "gives {} steps at dt_s = {dt_s} s, more than the {} a run may have (37 days at 32 ms)",
                bounds::fmt_num(steps),
                bounds::MAX_STEPS
            ),
        ));
    }

    // [[arena.walls]]
    let wp = root.k("arena").k("walls");
    let raw_walls = raw.arena.and_then(|a| a.walls).unwrap_or_default();
    if raw_walls.is_empty() {
        return Err(ctx.error(&wp, "the arena has no walls: add at least one [[arena.walls]] with points"));
    }
    let mut walls = Vec::with_capacity(raw_walls.len());
    for (w, raw_wall) in raw_walls.iter().enumerate() {
        let pp = wp.i(w).k("points");
        let n = raw_wall.points.len();
        if n < 2 {
            return Err(ctx.error(&pp, format!("a wall needs at least 2 points, got {n}")));
        }
        if raw_wall.closed && n < 3 {
            return Err(ctx.error(&pp, format!("a closed wall needs at least 3 points, got {n}")));
        }
        for (j, p) in raw_wall.points.iter().enumerate() {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(
                    ctx.error(&pp.i(j), format!("coordinates must be finite, got {}", fmt_point(&p.0)))
                );
            }
            for v in p.iter() {
                check(ctx, &pp.i(j), *v, b!("arena.walls[i].points[j]"))?;
            }
        }
        let points = raw_wall.points.iter().map(|p| Vec2::new(p[0], p[1])).collect();
        walls.push(WallSpec { points, closed: raw_wall.closed });
    }

    // [[robots]]
    let rp = root.k("robots");
    let raw_robots = raw.robots.unwrap_or_default();
    if raw_robots.is_empty() {
        return Err(ctx.error(&rp, "the scenario has no robots: add at least one [[robots]]"));
    }
    if let Some(b) = bounds::bound(b!("robots"))
        && !b.contains(raw_robots.len() as f64)
    {
        return Err(ctx.error(&rp, b.message(raw_robots.len() as f64)));
    }
    let names: Vec<&str> = raw_robots.iter().map(|r| r.name.as_str()).collect();
    for (i, name) in names.iter().enumerate() {
        let np = rp.i(i).k("name");
        if name.trim().is_empty() {
            return Err(ctx.error(&np, "must not be empty"));
        }
        if let Some(j) = names[..i].iter().position(|m| m == name) {
            return Err(ctx.error(
                &np,
                format!(
                    "duplicate robot name \"{name}\" (robots[{j}] has it too, {})",
                    ctx.describe(&rp.i(j).k("name"))
                ),
            ));
        }
    }
    let mut specs = Vec::with_capacity(raw_robots.len());
    let mut entries = Vec::with_capacity(raw_robots.len());
    let mut targets: Vec<Option<usize>> = Vec::with_capacity(raw_robots.len());
    for (i, r) in raw_robots.iter().enumerate() {
        let (spec, entry, target) = robot(ctx, &rp.i(i), r, &names, merged, registry, dt_s)?;
        specs.push(spec);
        entries.push(entry);
        targets.push(target);
    }
    let kinds: Vec<&str> = entries.iter().map(|e| e.controller.kind()).collect();
    check_cycles(ctx, &rp, &names, &kinds, &targets)?;
    check_overlaps(ctx, &root, &walls, &specs)?;

    // [sensors.ir]
    let ir_raw = raw.sensors.ir.unwrap_or_default();
    let mut ir = IrParams::default();
    ir.noise_scale = num(
        ctx,
        &root.k("sensors").k("ir").k("noise_scale"),
        ir_raw.noise_scale,
        ir.noise_scale,
        b!("sensors.ir.noise_scale"),
    )?;
    let br_path = root.k("sensors").k("ir").k("body_reflection");
    ir.body_reflection = opt(ctx, &br_path, ir_raw.body_reflection, ir.body_reflection, positive)?;
    if ir.body_reflection > 1.0 {
        return Err(ctx.error(&br_path, format!("must be in (0, 1], got {}", ir.body_reflection)));
    }
    check(ctx, &br_path, ir.body_reflection, b!("sensors.ir.body_reflection"))?;
    let sp_path = root.k("sensors").k("ir").k("sample_period_s");
    let ir_period = ir_raw
        .sample_period_s
        .map(|v| check(ctx, &sp_path, v, b!("sensors.ir.sample_period_s")))
        .transpose()?;

    // [media]
    let wire = match raw.media.wire.as_deref() {
        None => Wire::Ideal,
        Some(s) => match one_of(ctx, &root.k("media").k("wire"), "wire model", s, &["ideal", "epuck2"])? {
            "epuck2" => Wire::Epuck2,
            _ => Wire::Ideal,
        },
    };
    let rab = rab(ctx, &root.k("media").k("rab"), &raw.media.rab.unwrap_or_default())?;
    // the e-puck2 samples its IR at 20 Hz when it works with the board (epuck.rs);
    // the ideal model keeps a reading every control period
    ir.sample_period_s = ir_period.unwrap_or(match rab.reception {
        RabReception::Board(_) => epuck::IR_SLOW_UPDATE_PERIOD_S,
        RabReception::Ideal => 0.0,
    });

    let seed = seed.unwrap_or(file_seed.unsigned_abs());
    let world = WorldSpec { walls, robots: specs, dt_s, seed, ir, rab };
    Ok(Scenario { name: raw.name, description: raw.description, duration_s, world, robots: entries, wire })
}

fn body(ctx: &Context<'_>, bp: &FieldPath, raw: &RawBody) -> Result<BodyParams> {
    let d = BodyParams::default();
    Ok(BodyParams {
        radius_m: num(ctx, &bp.k("radius_m"), raw.radius_m, d.radius_m, b!("robots.<name>.body.radius_m"))?,
        wheel_radius_m: num(
            ctx,
            &bp.k("wheel_radius_m"),
            raw.wheel_radius_m,
            d.wheel_radius_m,
            b!("robots.<name>.body.wheel_radius_m"),
        )?,
        axle_m: num(ctx, &bp.k("axle_m"), raw.axle_m, d.axle_m, b!("robots.<name>.body.axle_m"))?,
        max_wheel_rad_s: num(
            ctx,
            &bp.k("max_wheel_rad_s"),
            raw.max_wheel_rad_s,
            d.max_wheel_rad_s,
            b!("robots.<name>.body.max_wheel_rad_s"),
        )?,
    })
}

/// One robot: its world spec, entry, and the index of its target if it is a follower.
fn robot(
    ctx: &Context<'_>,
    p: &FieldPath,
    r: &RawRobot,
    names: &[&str],
    merged: &str,
    registry: &Registry,
    dt_s: f64,
) -> Result<(RobotSpec, RobotEntry, Option<usize>)> {
    if !r.pose.iter().all(|v| v.is_finite()) {
        return Err(
            ctx.error(&p.k("pose"), format!("must be finite [x, y, heading], got {}", fmt_point(&r.pose.0)))
        );
    }
    check(ctx, &p.k("pose"), r.pose[0], b!("robots.<name>.pose[0..1]"))?;
    check(ctx, &p.k("pose"), r.pose[1], b!("robots.<name>.pose[0..1]"))?;
    check(ctx, &p.k("pose"), r.pose[2], b!("robots.<name>.pose[2]"))?;
    let motor_gain = r.motor_gain.map_or([1.0, 1.0], |g| g.0);
    if !motor_gain.iter().all(|g| g.is_finite() && *g > 0.0) {
        return Err(ctx.error(
            &p.k("motor_gain"),
            format!("both gains must be finite numbers > 0, got {}", fmt_point(&motor_gain)),
        ));
    }
    for g in motor_gain {
        check(ctx, &p.k("motor_gain"), g, b!("robots.<name>.motor_gain"))?;
    }
    let color = r.color.as_deref().map(|c| parse_color(ctx, &p.k("color"), c)).transpose()?;
    let body = body(ctx, &p.k("body"), r.body.as_ref().unwrap_or(&RawBody::default()))?;
    let latency_s = latency(ctx, &p.k("latency_s"), r.latency_s, dt_s)?;

    let kinds = registry.names();
    let kind = one_of(ctx, &p.k("controller"), "controller", &r.controller, &kinds)?;
    for table in kinds.iter().filter(|t| r.table(t).is_some()) {
        if *table != kind {
            return Err(ctx.error(
                &p.k(table),
                format!(
                    "a [robots.{table}] table is only allowed with controller = \"{table}\" \
                     (this robot's controller is \"{kind}\")"
                ),
            ));
        }
    }
    let rc = RobotContext {
        ctx,
        robot: p.clone(),
        table: p.k(kind),
        body: &body,
        names,
        index: robot_index(p).unwrap_or_default(),
        kind,
        merged,
    };
    let controller = match registry.get(kind) {
        Some(k) => k.configure(r.table(kind), &rc)?,
        None => return Err(ctx.error(&p.k("controller"), format!("unknown controller \"{kind}\""))),
    };
    let target = match controller.role() {
        Role::Follower { target, .. } => Some(target),
        _ => None,
    };
    let spec = RobotSpec {
        name: r.name.clone(),
        pose: Pose::new(r.pose[0], r.pose[1], r.pose[2]),
        body,
        motor_gain,
        latency_s,
    };
    Ok((spec, RobotEntry { name: r.name.clone(), color, controller }, target))
}

/// A robot's `latency_s` at `p` (0 if absent): applied in whole steps of `dt_s`,
/// so a latency other than 0 must be at least half a step (it would round to none)
/// and at most [`MAX_LATENCY_STEPS`] steps.
fn latency(ctx: &Context<'_>, p: &FieldPath, v: Option<f64>, dt_s: f64) -> Result<f64> {
    let l = num(ctx, p, v, 0.0, b!("robots.<name>.latency_s"))?;
    if l > 0.0 && l < dt_s / 2.0 {
        return Err(ctx.error(
            p,
            format!(
                "must be 0 or at least half a step (dt_s / 2 = {} s): the delay is applied in whole \
                 steps of dt_s, got {}",
                bounds::fmt_num(dt_s / 2.0),
                bounds::fmt_num(l)
            ),
        ));
    }
    if latency_steps(l, dt_s).is_none() {
        return Err(ctx.error(
            p,
            format!(
                "gives {} steps of delay at dt_s = {dt_s} s, more than the {MAX_LATENCY_STEPS} a robot may \
                 have, got {}",
                bounds::fmt_num((l / dt_s).round()),
                bounds::fmt_num(l)
            ),
        ));
    }
    Ok(l)
}

pub(crate) fn wall_follow(
    ctx: &Context<'_>,
    p: &FieldPath,
    raw: &RawWallFollow,
    body: &BodyParams,
) -> Result<WallFollowParams> {
    let d = WallFollowParams::default();
    let side = match raw.side.as_deref() {
        None => d.side,
        Some(s) => match one_of(ctx, &p.k("side"), "side", s, &["left", "right"])? {
            "left" => Side::Left,
            _ => Side::Right,
        },
    };
    Ok(WallFollowParams {
        side,
        distance_m: num(
            ctx,
            &p.k("distance_m"),
            raw.distance_m,
            d.distance_m,
            b!("robots.<name>.wall_follow.distance_m"),
        )?,
        body_radius_m: body.radius_m,
        forward_rad_s: num(
            ctx,
            &p.k("forward_rad_s"),
            raw.forward_rad_s,
            d.forward_rad_s,
            b!("robots.<name>.wall_follow.forward_rad_s"),
        )?,
        kp_phi: num(ctx, &p.k("kp_phi"), raw.kp_phi, d.kp_phi, b!("robots.<name>.wall_follow.kp_phi"))?,
        kd_phi: num(ctx, &p.k("kd_phi"), raw.kd_phi, d.kd_phi, b!("robots.<name>.wall_follow.kd_phi"))?,
        kp_r: num(ctx, &p.k("kp_r"), raw.kp_r, d.kp_r, b!("robots.<name>.wall_follow.kp_r"))?,
        kd_r: num(ctx, &p.k("kd_r"), raw.kd_r, d.kd_r, b!("robots.<name>.wall_follow.kd_r"))?,
        max_wheel_rad_s: body.max_wheel_rad_s,
        search_turn_rad_s: num(
            ctx,
            &p.k("search_turn_rad_s"),
            raw.search_turn_rad_s,
            d.search_turn_rad_s,
            b!("robots.<name>.wall_follow.search_turn_rad_s"),
        )?,
        lost_hold_s: num(
            ctx,
            &p.k("lost_hold_s"),
            raw.lost_hold_s,
            d.lost_hold_s,
            b!("robots.<name>.wall_follow.lost_hold_s"),
        )?,
        ..d
    })
}

/// The follower's parameters and the index of its target.
/// `[robots.track.tracker]`: the gated tracker's parameters, each defaulting to
/// `d`'s.
fn tracker(
    ctx: &Context<'_>,
    p: &FieldPath,
    raw: Option<&RawTracker>,
    d: &TargetTrackerParams,
) -> Result<TargetTrackerParams> {
    let Some(raw) = raw else { return Ok(*d) };
    Ok(TargetTrackerParams {
        bearing_sigma_rad: num(
            ctx,
            &p.k("bearing_sigma_rad"),
            raw.bearing_sigma_rad,
            d.bearing_sigma_rad,
            b!("robots.<name>.track.tracker.bearing_sigma_rad"),
        )?,
        log_range_sigma: num(
            ctx,
            &p.k("log_range_sigma"),
            raw.log_range_sigma,
            d.log_range_sigma,
            b!("robots.<name>.track.tracker.log_range_sigma"),
        )?,
        gate: num(ctx, &p.k("gate"), raw.gate, d.gate, b!("robots.<name>.track.tracker.gate"))?,
        accel_sigma: num(
            ctx,
            &p.k("accel_sigma"),
            raw.accel_sigma,
            d.accel_sigma,
            b!("robots.<name>.track.tracker.accel_sigma"),
        )?,
        coast_limit_s: num(
            ctx,
            &p.k("coast_limit_s"),
            raw.coast_limit_s,
            d.coast_limit_s,
            b!("robots.<name>.track.tracker.coast_limit_s"),
        )?,
        body_return_margin_m: num(
            ctx,
            &p.k("body_return_margin_m"),
            raw.body_return_margin_m,
            d.body_return_margin_m,
            b!("robots.<name>.track.tracker.body_return_margin_m"),
        )?,
        behind_wall_margin_m: num(
            ctx,
            &p.k("behind_wall_margin_m"),
            raw.behind_wall_margin_m,
            d.behind_wall_margin_m,
            b!("robots.<name>.track.tracker.behind_wall_margin_m"),
        )?,
        blended: raw.blended.unwrap_or(d.blended),
        ..*d
    })
}

pub(crate) fn track(
    ctx: &Context<'_>,
    p: &FieldPath,
    raw: &RawTrack,
    body: &BodyParams,
    robot: &FieldPath,
    names: &[&str],
) -> Result<(FollowerSpec, usize)> {
    let d = FollowerParams::default();
    let (dp, dq) = (PursuitParams::default(), PathParams::default());
    let tp = p.k("target");
    let Some(target_name) = raw.target.as_deref() else {
        return Err(ctx.shape_error(&tp, "required, but missing: the name of the robot to follow"));
    };
    let Some(target) = names.iter().position(|n| *n == target_name) else {
        return Err(ctx.shape_error(
            &tp,
            format!("unknown robot \"{target_name}\" (robots are: {})", names.join(", ")),
        ));
    };
    if Some(target) == robot_index(robot) {
        return Err(ctx.error(&tp, format!("robot \"{target_name}\" cannot follow itself")));
    }
    let ir_threshold = match &raw.ir_threshold {
        None => d.avoid.ir_threshold,
        Some(v) => {
            let _ = b!("robots.<name>.track.ir_threshold"); // IR_MAX is its row's max
            let what = format!("an integer in 0..={IR_MAX} (the IR sensors' raw range)");
            let t = integer(ctx, &p.k("ir_threshold"), v, 0, IR_MAX, &what)?;
            u16::try_from(t).unwrap_or(d.avoid.ir_threshold)
        }
    };
    let mirror_filter = match raw.mirror_filter.as_deref() {
        None => d.mirror_filter,
        Some(s) => {
            match one_of(ctx, &p.k("mirror_filter"), "mirror filter", s, &["none", "farther", "gated"])? {
                "none" => MirrorFilter::None,
                "gated" => MirrorFilter::Gated,
                _ => MirrorFilter::Farther,
            }
        }
    };
    let path = match raw.mode.as_deref() {
        None => false,
        Some(s) => one_of(ctx, &p.k("mode"), "track mode", s, &["pursuit", "path"])? == "path",
    };
    // validated in the order of the fields in the file's documentation; each
    // controller keeps its own
    let distance_m =
        num(ctx, &p.k("distance_m"), raw.distance_m, d.distance_m, b!("robots.<name>.track.distance_m"))?;
    let kp_phi = num(ctx, &p.k("kp_phi"), raw.kp_phi, dp.kp_phi, b!("robots.<name>.track.kp_phi"))?;
    let kd_phi = num(ctx, &p.k("kd_phi"), raw.kd_phi, dp.kd_phi, b!("robots.<name>.track.kd_phi"))?;
    let kp_d = num(ctx, &p.k("kp_d"), raw.kp_d, dp.kp_d, b!("robots.<name>.track.kp_d"))?;
    let kd_d = num(ctx, &p.k("kd_d"), raw.kd_d, dp.kd_d, b!("robots.<name>.track.kd_d"))?;
    let avoid = AvoidParams {
        ir_threshold,
        forward_rad_s: num(
            ctx,
            &p.k("avoid_forward_rad_s"),
            raw.avoid_forward_rad_s,
            d.avoid.forward_rad_s,
            b!("robots.<name>.track.avoid_forward_rad_s"),
        )?,
        turn_rad_s: num(
            ctx,
            &p.k("avoid_turn_rad_s"),
            raw.avoid_turn_rad_s,
            d.avoid.turn_rad_s,
            b!("robots.<name>.track.avoid_turn_rad_s"),
        )?,
        robot_beside_range_m: num(
            ctx,
            &p.k("avoid_robot_beside_range_m"),
            raw.avoid_robot_beside_range_m,
            d.avoid.robot_beside_range_m,
            b!("robots.<name>.track.avoid_robot_beside_range_m"),
        )?,
        robot_beside_bearing_rad: num(
            ctx,
            &p.k("avoid_robot_beside_bearing_rad"),
            raw.avoid_robot_beside_bearing_rad,
            d.avoid.robot_beside_bearing_rad,
            b!("robots.<name>.track.avoid_robot_beside_bearing_rad"),
        )?,
    };
    let lost = LostParams {
        search_turn_rad_s: num(
            ctx,
            &p.k("search_turn_rad_s"),
            raw.search_turn_rad_s,
            d.lost.search_turn_rad_s,
            b!("robots.<name>.track.search_turn_rad_s"),
        )?,
        hold_s: num(
            ctx,
            &p.k("lost_hold_s"),
            raw.lost_hold_s,
            d.lost.hold_s,
            b!("robots.<name>.track.lost_hold_s"),
        )?,
    };
    let lookahead_m = num(
        ctx,
        &p.k("lookahead_m"),
        raw.lookahead_m,
        dq.lookahead_m,
        b!("robots.<name>.track.lookahead_m"),
    )?;
    let turn_gain =
        num(ctx, &p.k("turn_gain"), raw.turn_gain, dq.turn_gain, b!("robots.<name>.track.turn_gain"))?;
    let smoothing_s = num(
        ctx,
        &p.k("smoothing_s"),
        raw.smoothing_s,
        dq.smoothing_s,
        b!("robots.<name>.track.smoothing_s"),
    )?;
    let tracker = tracker(ctx, &p.k("tracker"), raw.tracker.as_ref(), &d.tracker)?;
    let path_params = PathParams {
        feed_forward: num(
            ctx,
            &p.k("feed_forward"),
            raw.feed_forward,
            dq.feed_forward,
            b!("robots.<name>.track.feed_forward"),
        )?,
        yield_margin_m: num(
            ctx,
            &p.k("yield_margin_m"),
            raw.yield_margin_m,
            dq.yield_margin_m,
            b!("robots.<name>.track.yield_margin_m"),
        )?,
        yield_bearing_rad: num(
            ctx,
            &p.k("yield_bearing_rad"),
            raw.yield_bearing_rad,
            dq.yield_bearing_rad,
            b!("robots.<name>.track.yield_bearing_rad"),
        )?,
        yield_max_s: num(
            ctx,
            &p.k("yield_max_s"),
            raw.yield_max_s,
            dq.yield_max_s,
            b!("robots.<name>.track.yield_max_s"),
        )?,
        back_off_closing_m_s: num(
            ctx,
            &p.k("back_off_closing_m_s"),
            raw.back_off_closing_m_s,
            dq.back_off_closing_m_s,
            b!("robots.<name>.track.back_off_closing_m_s"),
        )?,
        back_off_speed_m_s: num(
            ctx,
            &p.k("back_off_speed_m_s"),
            raw.back_off_speed_m_s,
            dq.back_off_speed_m_s,
            b!("robots.<name>.track.back_off_speed_m_s"),
        )?,
        avoid_turn_budget_rad: num(
            ctx,
            &p.k("avoid_turn_budget_rad"),
            raw.avoid_turn_budget_rad,
            dq.avoid_turn_budget_rad,
            b!("robots.<name>.track.avoid_turn_budget_rad"),
        )?,
        corner_tol_m: num(
            ctx,
            &p.k("corner_tol_m"),
            raw.corner_tol_m,
            dq.corner_tol_m,
            b!("robots.<name>.track.corner_tol_m"),
        )?,
        corner_min_m: num(
            ctx,
            &p.k("corner_min_m"),
            raw.corner_min_m,
            dq.corner_min_m,
            b!("robots.<name>.track.corner_min_m"),
        )?,
        ..dq
    };
    let follower = FollowerParams {
        target: RobotId::try_from(target).unwrap_or(RobotId::MAX),
        distance_m,
        mirror_filter,
        avoid,
        lost,
        max_wheel_rad_s: body.max_wheel_rad_s,
        wheel_radius_m: body.wheel_radius_m,
        axle_m: body.axle_m,
        tracker,
    };
    let params = if path {
        FollowerSpec::Path(PathParams { follower, kp_d, lookahead_m, turn_gain, smoothing_s, ..path_params })
    } else {
        FollowerSpec::Pursuit(PursuitParams { follower, kp_phi, kd_phi, kp_d, kd_d })
    };
    Ok((params, target))
}

/// The Braitenberg controller's parameters (`raw`: its table, if any).
pub(crate) fn braitenberg(
    ctx: &Context<'_>,
    bp: &FieldPath,
    raw: Option<&RawBraitenberg>,
    body: &BodyParams,
) -> Result<BraitenbergParams> {
    let d = BraitenbergParams::default();
    Ok(BraitenbergParams {
        bias: num(
            ctx,
            &bp.k("bias"),
            raw.and_then(|b| b.bias),
            d.bias,
            b!("robots.<name>.braitenberg.bias"),
        )?,
        max_speed_m_s: num(
            ctx,
            &bp.k("max_speed_m_s"),
            raw.and_then(|b| b.max_speed_m_s),
            d.max_speed_m_s,
            b!("robots.<name>.braitenberg.max_speed_m_s"),
        )?,
        wheel_radius_m: body.wheel_radius_m,
        ..d
    })
}

fn robot_index(p: &FieldPath) -> Option<usize> {
    match p.0.last() {
        Some(super::locate::Seg::Index(i)) => Some(*i),
        _ => None,
    }
}

/// Every chain of followers must end at a robot that is not a follower. `kinds`:
/// each robot's controller kind (whose table holds its `target`).
fn check_cycles(
    ctx: &Context<'_>,
    rp: &FieldPath,
    names: &[&str],
    kinds: &[&str],
    targets: &[Option<usize>],
) -> Result<()> {
    for (i, first) in targets.iter().enumerate() {
        let Some(mut j) = *first else { continue };
        let mut chain = vec![i];
        while let Some(next) = targets.get(j).copied().flatten() {
            if let Some(pos) = chain.iter().position(|&c| c == j) {
                let cycle: Vec<&str> = chain[pos..].iter().chain([&j]).map(|&c| names[c]).collect();
                return Err(ctx.error(
                    &rp.i(chain[pos]).k(kinds[chain[pos]]).k("target"),
                    format!(
                        "robots follow each other in a cycle ({}): a chain of followers must end at a \
                         robot whose controller is not \"track\"",
                        cycle.join(" -> ")
                    ),
                ));
            }
            chain.push(j);
            j = next;
        }
    }
    Ok(())
}

/// Walls as segments, closed polygons with their closing segment.
fn segments(wall: &WallSpec) -> impl Iterator<Item = Segment> + '_ {
    let closing = wall.closed.then(|| (wall.points.last(), wall.points.first()));
    let closing = closing.and_then(|(a, b)| Some(Segment::new(*a?, *b?)));
    wall.points.windows(2).map(|w| Segment::new(w[0], w[1])).chain(closing)
}

fn check_overlaps(
    ctx: &Context<'_>,
    root: &FieldPath,
    walls: &[WallSpec],
    robots: &[RobotSpec],
) -> Result<()> {
    let rp = root.k("robots");
    for (i, r) in robots.iter().enumerate() {
        let c = r.pose.position();
        let radius = r.body.radius_m;
        for (w, wall) in walls.iter().enumerate() {
            let d = segments(wall).map(|s| s.distance(c)).fold(f64::INFINITY, f64::min);
            if d < radius {
                let wp = root.k("arena").k("walls").i(w);
                return Err(ctx.error(
                    &rp.i(i).k("pose"),
                    format!(
                        "robot \"{}\" overlaps wall {w} (arena.walls[{w}], {}): its centre is {d:.4} m from the \
                         wall, less than its radius {radius} m",
                        r.name,
                        ctx.describe(&wp)
                    ),
                ));
            }
        }
        for (j, o) in robots[..i].iter().enumerate() {
            let d = (o.pose.position() - c).norm();
            let sum = radius + o.body.radius_m;
            if d < sum {
                return Err(ctx.error(
                    &rp.i(i).k("pose"),
                    format!(
                        "robot \"{}\" overlaps robot \"{}\" ({}): their centres are {d:.4} m apart, less than \
                         the sum of their radii {sum} m",
                        r.name,
                        o.name,
                        ctx.describe(&rp.i(j).k("pose"))
                    ),
                ));
            }
        }
    }
    Ok(())
}

fn rab(ctx: &Context<'_>, p: &FieldPath, raw: &RawRab) -> Result<RabParams> {
    let d = RabParams::default();
    let unit = |name: &str, v: Option<f64>, default: f64, lo_open: bool, hi_open: bool| -> Result<f64> {
        let Some(v) = v else { return Ok(default) };
        let lo_ok = if lo_open { v > 0.0 } else { v >= 0.0 };
        let hi_ok = if hi_open { v < 1.0 } else { v <= 1.0 };
        if v.is_finite() && lo_ok && hi_ok {
            Ok(v)
        } else {
            let range = format!("{}0, 1{}", if lo_open { "(" } else { "[" }, if hi_open { ")" } else { "]" });
            Err(ctx.error(&p.k(name), format!("must be in {range}, got {v}")))
        }
    };
    let bounded = |name: &str, key: &str, v: Option<f64>, default: f64, lo_open: bool, hi_open: bool| {
        let v = unit(name, v, default, lo_open, hi_open)?;
        check(ctx, &p.k(name), v, key)
    };
    let d_sigma = match d.range_noise {
        RangeNoise::Inverse { sigma } => sigma,
        RangeNoise::Measured => 0.1,
    };
    let sigma = num(
        ctx,
        &p.k("range_noise_sigma"),
        raw.range_noise_sigma,
        d_sigma,
        b!("media.rab.range_noise_sigma"),
    )?;
    let range_noise = match raw.range_noise.as_deref() {
        None => match d.range_noise {
            RangeNoise::Inverse { .. } => RangeNoise::Inverse { sigma },
            m => m,
        },
        Some(s) => {
            match one_of(ctx, &p.k("range_noise"), "range noise model", s, &["inverse", "measured"])? {
                "inverse" => RangeNoise::Inverse { sigma },
                _ => RangeNoise::Measured,
            }
        }
    };
    let max_messages = match &raw.max_messages {
        None => d.max_messages,
        Some(v) => {
            let n = integer(ctx, &p.k("max_messages"), v, 0, i64::MAX, "an integer >= 0 (0 = no cap)")?;
            check(ctx, &p.k("max_messages"), n as f64, b!("media.rab.max_messages"))?;
            usize::try_from(n).unwrap_or(usize::MAX)
        }
    };
    Ok(RabParams {
        enabled: raw.enabled.unwrap_or(d.enabled),
        reflections: raw.reflections.unwrap_or(d.reflections),
        own_returns: raw.own_returns.unwrap_or(d.own_returns),
        range_m: num(ctx, &p.k("range_m"), raw.range_m, d.range_m, b!("media.rab.range_m"))?,
        wall_reflectivity: bounded(
            "wall_reflectivity",
            b!("media.rab.wall_reflectivity"),
            raw.wall_reflectivity,
            d.wall_reflectivity,
            true,
            false,
        )?,
        body_reflectivity: bounded(
            "body_reflectivity",
            b!("media.rab.body_reflectivity"),
            raw.body_reflectivity,
            d.body_reflectivity,
            false,
            false,
        )?,
        bearing_noise_rad: match raw.bearing_noise_deg {
            Some(deg) => {
                check(ctx, &p.k("bearing_noise_deg"), deg, b!("media.rab.bearing_noise_deg"))?.to_radians()
            }
            None => d.bearing_noise_rad,
        },
        range_noise,
        own_range_sigma: num(
            ctx,
            &p.k("own_range_sigma"),
            raw.own_range_sigma,
            d.own_range_sigma,
            b!("media.rab.own_range_sigma"),
        )?,
        loss_probability: bounded(
            "loss_probability",
            b!("media.rab.loss_probability"),
            raw.loss_probability,
            d.loss_probability,
            false,
            true,
        )?,
        max_messages,
        reception: super::board::reception(ctx, p, raw)?,
    })
}
