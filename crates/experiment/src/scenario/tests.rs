//! Scenario parsing: a valid round trip, overrides, and one test per error.

use super::*;
use std::f64::consts::PI;
use toml_edit::DocumentMut;
use wallfollow_control::{AvoidParams, IrWallParams, LostParams, MirrorFilter, Side, WallSensing};
use wallfollow_sim::{BodyParams, IrParams, Pose, RabParams, RangeNoise, Vec2};

const BASE: &str = r##"name = "paper-fig4"
description = "Leader follows the wall, follower tracks it"

[experiment]
duration_s = 120.0
seed = 7

[[arena.walls]]
points = [[0.0, 0.0], [1.2, 0.0], [1.2, 0.9], [0.0, 0.9]]
closed = true

[[robots]]
name = "leader"
pose = [0.30, 0.085, 0.0]
controller = "wall_follow"
color = "red"

[robots.wall_follow]
side = "right"
distance_m = 0.05

[[robots]]
name = "follower"
pose = [0.15, 0.085, 0.0]
controller = "track"
motor_gain = [1.0, 0.95]
color = "#1f77B4"

[robots.track]
target = "leader"
"##;

/// `text` with `from` replaced by `to` (which must occur).
fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "test edit: {from:?} not in the scenario");
    text.replacen(from, to, 1)
}

/// 1-based line of the first line of `text` containing `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    match text.lines().position(|l| l.contains(needle)) {
        Some(i) => i + 1,
        None => panic!("test: {needle:?} not in the scenario"),
    }
}

fn overrides(sets: &[&str]) -> Vec<Override> {
    sets.iter().map(|s| s.parse().unwrap_or_else(|e| panic!("test override {s}: {e}"))).collect()
}

fn ok(text: &str, sets: &[&str]) -> Scenario {
    parse(text, "test.toml", &overrides(sets), None).unwrap_or_else(|e| panic!("unexpected error: {e}"))
}

fn err(text: &str, sets: &[&str]) -> ScenarioError {
    match parse(text, "test.toml", &overrides(sets), None) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

/// Checks the field, line and message parts of an error, and that it is one line
/// starting with the file name.
#[track_caller]
fn check(e: &ScenarioError, field: &str, line: Option<usize>, parts: &[&str]) -> String {
    let msg = e.to_string();
    assert!(!msg.contains('\n'), "not one line: {msg}");
    assert!(msg.starts_with("test.toml"), "no file name: {msg}");
    assert_eq!(e.field(), Some(field), "field of: {msg}");
    assert_eq!(e.line(), line, "line of: {msg}");
    if let Some(l) = line {
        assert!(msg.starts_with(&format!("test.toml:{l}: ")), "line not shown: {msg}");
    }
    for p in parts {
        assert!(msg.contains(p), "{p:?} not in: {msg}");
    }
    msg
}

/// An error in the file itself: the field, at the line of the first line holding `at`.
#[track_caller]
fn check_at(text: &str, e: &ScenarioError, field: &str, at: &str, parts: &[&str]) -> String {
    check(e, field, Some(line_of(text, at)), parts)
}

// ---------------------------------------------------------------- valid files

#[test]
fn valid_scenario_round_trip() {
    let s = ok(BASE, &[]);
    assert_eq!(s.name, "paper-fig4");
    assert_eq!(s.description.as_deref(), Some("Leader follows the wall, follower tracks it"));
    assert_eq!(s.duration_s, 120.0);
    let w = &s.world;
    assert_eq!(w.dt_s, 0.032);
    assert_eq!(w.seed, 7);
    assert_eq!(w.walls.len(), 1);
    assert!(w.walls[0].closed);
    assert_eq!(w.walls[0].points[2], Vec2::new(1.2, 0.9));
    assert_eq!(w.robots.len(), 2);
    assert_eq!(w.robots[0].name, "leader");
    assert_eq!(w.robots[0].pose, Pose::new(0.30, 0.085, 0.0));
    assert_eq!(w.robots[0].body, BodyParams::default());
    assert_eq!(w.robots[0].motor_gain, [1.0, 1.0]);
    assert_eq!(w.robots[1].name, "follower");
    assert_eq!(w.robots[1].motor_gain, [1.0, 0.95]);
    assert_eq!(w.ir, IrParams::default());
    assert_eq!(w.rab, RabParams::default());

    assert_eq!(s.robots.len(), 2);
    assert_eq!(s.robots[0].name, "leader");
    assert_eq!(s.robots[0].color, Some([255, 0, 0]));
    assert_eq!(s.robots[1].color, Some([0x1f, 0x77, 0xb4]));
    assert_eq!(s.robot_index("follower"), Some(1));
    let body = BodyParams::default();
    match &s.robots[0].controller {
        ControllerSpec::WallFollow(p) => {
            assert_eq!(p.side, Side::Right);
            assert_eq!(p.distance_m, 0.05);
            assert_eq!(p.body_radius_m, body.radius_m);
            assert_eq!(p.max_wheel_rad_s, body.max_wheel_rad_s);
            assert_eq!(p.kp_r, WallFollowParams::default().kp_r);
        }
        other => panic!("leader: {other:?}"),
    }
    match &s.robots[1].controller {
        ControllerSpec::Track(spec) => {
            assert_eq!(spec.mode(), "pursuit");
            let p = spec.follower();
            assert_eq!(p.target, 0);
            assert_eq!(p.distance_m, 0.10);
            assert_eq!(p.avoid.ir_threshold, 150);
            assert_eq!(p.mirror_filter, MirrorFilter::Farther);
            assert_eq!(p.max_wheel_rad_s, body.max_wheel_rad_s);
        }
        other => panic!("follower: {other:?}"),
    }
    assert_eq!(s.robots[0].controller.kind(), "wall_follow");
    assert_eq!(s.robots[1].controller.kind(), "track");
    let mut c = s.robots[1].controller.build();
    let r = wallfollow_control::Readings { dt_s: 0.032, ir_raw: [0; 8], rab: &[], self_id: 1 };
    assert_eq!(c.step(&r).mode, wallfollow_control::Mode::TargetLost);
}

#[test]
fn every_table_and_field() {
    let text = r##"name = "all"
[experiment]
duration_s = 10
seed = 3
dt_s = 0.01
[[arena.walls]]
points = [[0, 0], [1, 0]]
[[arena.walls]]
points = [[0, 1], [1, 1], [1, 2]]
closed = false
[[robots]]
name = "a"
pose = [0.5, 0.5, 1.0]
controller = "braitenberg"
[robots.body]
radius_m = 0.04
wheel_radius_m = 0.02
axle_m = 0.05
max_wheel_rad_s = 5.0
[robots.braitenberg]
bias = 0.3
max_speed_m_s = 0.12
[[robots]]
name = "b"
pose = [0.7, 0.5, 0.0]
controller = "wall_follow"
[robots.body]
radius_m = 0.03
max_wheel_rad_s = 4.0
[robots.wall_follow]
side = "left"
distance_m = 0.04
forward_rad_s = 3.0
kp_phi = 1
kd_phi = 2
kp_r = 3
kd_r = 4
search_turn_rad_s = 0.5
lost_hold_s = 0.1
[[robots]]
name = "c"
pose = [0.3, 0.5, 0.0]
controller = "track"
[robots.track]
target = "a"
distance_m = 0.12
ir_threshold = 200
mirror_filter = "none"
kp_phi = 1
kd_phi = 2
kp_d = 3
kd_d = 4
avoid_forward_rad_s = 5
avoid_turn_rad_s = 6
search_turn_rad_s = 7
lost_hold_s = 0.2
[sensors.ir]
noise_scale = 0.5
[media.rab]
enabled = false
reflections = false
own_returns = false
range_m = 0.5
wall_reflectivity = 1.0
body_reflectivity = 0.0
bearing_noise_deg = 180.0
range_noise = "measured"
range_noise_sigma = 0.2
own_range_sigma = 0.01
loss_probability = 0.25
max_messages = 5
"##;
    let s = ok(text, &[]);
    let w = &s.world;
    assert_eq!((w.dt_s, w.seed, s.duration_s), (0.01, 3, 10.0));
    assert_eq!(w.walls[1].points.len(), 3);
    assert!(!w.walls[1].closed);
    let body = BodyParams { radius_m: 0.04, wheel_radius_m: 0.02, axle_m: 0.05, max_wheel_rad_s: 5.0 };
    assert_eq!(w.robots[0].body, body);
    match &s.robots[0].controller {
        ControllerSpec::Braitenberg(p) => {
            assert_eq!((p.bias, p.max_speed_m_s, p.wheel_radius_m), (0.3, 0.12, 0.02));
        }
        other => panic!("{other:?}"),
    }
    match &s.robots[1].controller {
        ControllerSpec::WallFollow(p) => {
            let expect = WallFollowParams {
                side: Side::Left,
                distance_m: 0.04,
                body_radius_m: 0.03,
                forward_rad_s: 3.0,
                kp_phi: 1.0,
                kd_phi: 2.0,
                kp_r: 3.0,
                kd_r: 4.0,
                max_wheel_rad_s: 4.0,
                search_turn_rad_s: 0.5,
                lost_hold_s: 0.1,
                ..WallFollowParams::default()
            };
            assert_eq!(*p, expect);
        }
        other => panic!("{other:?}"),
    }
    match &s.robots[2].controller {
        ControllerSpec::Track(p) => {
            let expect = FollowerSpec::Pursuit(PursuitParams {
                follower: FollowerParams {
                    target: 0,
                    distance_m: 0.12,
                    mirror_filter: MirrorFilter::None,
                    max_wheel_rad_s: BodyParams::default().max_wheel_rad_s,
                    avoid: AvoidParams {
                        ir_threshold: 200,
                        forward_rad_s: 5.0,
                        turn_rad_s: 6.0,
                        ..Default::default()
                    },
                    lost: LostParams { search_turn_rad_s: 7.0, hold_s: 0.2 },
                    ..FollowerParams::default()
                },
                kp_phi: 1.0,
                kd_phi: 2.0,
                kp_d: 3.0,
                kd_d: 4.0,
            });
            assert_eq!(*p, expect);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(w.ir.noise_scale, 0.5);
    let rab = RabParams {
        enabled: false,
        reflections: false,
        own_returns: false,
        range_m: 0.5,
        wall_reflectivity: 1.0,
        body_reflectivity: 0.0,
        bearing_noise_rad: PI,
        range_noise: RangeNoise::Measured,
        own_range_sigma: 0.01,
        loss_probability: 0.25,
        max_messages: 5,
        reception: wallfollow_sim::RabReception::Ideal,
    };
    assert_eq!(w.rab, rab);
}

#[test]
fn inverse_range_noise_takes_its_sigma() {
    let text = format!("{BASE}[media.rab]\nrange_noise = \"inverse\"\nrange_noise_sigma = 0.25\n");
    assert_eq!(ok(&text, &[]).world.rab.range_noise, RangeNoise::Inverse { sigma: 0.25 });
    let text = format!("{BASE}[media.rab]\nrange_noise_sigma = 0.3\n");
    assert_eq!(ok(&text, &[]).world.rab.range_noise, RangeNoise::Inverse { sigma: 0.3 });
}

#[test]
fn overrides_by_robot_name_and_seed() {
    let sets = [
        "robots.leader.wall_follow.distance_m=0.06",
        "robots.follower.track.mirror_filter=none",
        "experiment.duration_s=30",
        "media.rab.reflections=false",
        "robots.follower.pose.2=1.5",
        "robots.leader.color=\"#000000\"",
    ];
    let s = parse(BASE, "test.toml", &overrides(&sets), Some(99)).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.duration_s, 30.0);
    assert_eq!(s.world.seed, 99);
    assert!(!s.world.rab.reflections);
    assert!(s.world.rab.enabled && s.world.rab.own_returns);
    assert_eq!(s.world.robots[1].pose.theta, 1.5);
    assert_eq!(s.robots[0].color, Some([0, 0, 0]));
    match (&s.robots[0].controller, &s.robots[1].controller) {
        (ControllerSpec::WallFollow(w), ControllerSpec::Track(t)) => {
            assert_eq!(w.distance_m, 0.06);
            assert_eq!(t.follower().mirror_filter, MirrorFilter::None);
        }
        other => panic!("{other:?}"),
    }
    // without the seed argument, the file's
    assert_eq!(ok(BASE, &sets).world.seed, 7);
}

#[test]
fn override_creates_a_table_in_the_right_robot() {
    // The leader has no [robots.body]: the new table must land on the leader, not
    // after the follower.
    let s = ok(BASE, &["robots.leader.body.radius_m=0.03"]);
    assert_eq!(s.world.robots[0].body.radius_m, 0.03);
    assert_eq!(s.world.robots[1].body.radius_m, BodyParams::default().radius_m);
    match &s.robots[0].controller {
        ControllerSpec::WallFollow(p) => assert_eq!(p.body_radius_m, 0.03),
        other => panic!("{other:?}"),
    }
}

#[test]
fn override_into_inline_tables_and_arrays() {
    let text = edit(
        BASE,
        "[robots.wall_follow]\nside = \"right\"\ndistance_m = 0.05\n",
        "wall_follow = { side = \"right\" }\n",
    );
    let s = ok(&text, &["robots.leader.wall_follow.distance_m=0.07", "arena.walls.0.points.1=[1.3, 0.0]"]);
    assert_eq!(s.world.walls[0].points[1], Vec2::new(1.3, 0.0));
    match &s.robots[0].controller {
        ControllerSpec::WallFollow(p) => assert_eq!((p.side, p.distance_m), (Side::Right, 0.07)),
        other => panic!("{other:?}"),
    }
}

#[test]
fn robots_as_an_inline_array() {
    let start = BASE.find("[[robots]]").unwrap_or(0);
    let text = format!(
        "{}robots = [\n  {{ name = \"a\", pose = [0.5, 0.5, 0.0], controller = \"braitenberg\" }},\n  \
         {{ name = \"b\", pose = [0.7, 0.5, 0.0], controller = \"track\", track = {{ target = \"a\" }} }},\n]\n",
        &BASE[..start]
    );
    // `robots = [...]` must come before the first table header
    let text = text.replacen("robots = [", "ROBOTS", 1);
    let (head, robots) = text.split_once("ROBOTS").unwrap_or_default();
    let text = format!("robots = [{robots}{head}");
    let s = ok(&text, &["robots.b.track.distance_m=0.2"]);
    match &s.robots[1].controller {
        ControllerSpec::Track(p) => assert_eq!((p.follower().target, p.follower().distance_m), (0, 0.2)),
        other => panic!("{other:?}"),
    }
    let e = err(&text, &["robots.b.track.distance_m=-1"]);
    check(&e, "robots.b.track.distance_m", None, &["--set robots.b.track.distance_m=-1"]);
    let text = edit(&text, "target = \"a\"", "target = \"z\"");
    check_at(&text, &err(&text, &[]), "robots.b.track.target", "target = \"z\"", &["unknown robot \"z\""]);
}

#[test]
fn override_parsing() {
    let o: Override = "robots.leader.wall_follow.distance_m = 0.06".parse().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(o.path, "robots.leader.wall_follow.distance_m");
    assert_eq!(o.value, " 0.06");
    let o: Override = "description=a=b".parse().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((o.path.as_str(), o.value.as_str()), ("description", "a=b"));
    for bad in ["experiment.duration_s", "=3", "a..b=1"] {
        let e = bad.parse::<Override>().err().unwrap_or_else(|| panic!("{bad} parsed"));
        let msg = e.to_string();
        assert!(msg.contains(bad) && msg.contains("PATH=VALUE"), "{msg}");
    }
}

#[test]
fn apply_override_on_a_document() {
    let mut doc: DocumentMut = BASE.parse().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(apply_override(&mut doc, "media.rab.range_m", "0.5"), Ok(()));
    assert_eq!(apply_override(&mut doc, "robots.follower.track.target", "leader"), Ok(()));
    assert_eq!(doc["media"]["rab"]["range_m"].as_float(), Some(0.5));
    let e = apply_override(&mut doc, "robots.nobody.pose", "[0, 0, 0]").err();
    assert_eq!(e.as_deref(), Some("unknown robot \"nobody\" (robots are: leader, follower)"));
    let s = ok(&doc.to_string(), &[]);
    assert_eq!(s.world.rab.range_m, 0.5);
}

#[test]
fn bare_strings_and_toml_values() {
    assert_eq!(overrides::parse_value("none").as_str(), Some("none"));
    assert_eq!(overrides::parse_value("\"quoted\"").as_str(), Some("quoted"));
    assert_eq!(overrides::parse_value(" 3 ").as_integer(), Some(3));
    assert_eq!(overrides::parse_value("true").as_bool(), Some(true));
    assert!(overrides::parse_value("[1.0, 2.0]").is_array());
}

// ------------------------------------------------------------- syntax and I/O

#[test]
fn syntax_error_has_line_and_column() {
    let text = edit(BASE, "seed = 7", "seed == 7");
    let e = err(&text, &[]);
    let msg = e.to_string();
    assert!(matches!(e, ScenarioError::Syntax { .. }), "{msg}");
    assert!(!msg.contains('\n'), "{msg}");
    let l = line_of(&text, "seed == 7");
    assert_eq!(e.line(), Some(l), "{msg}");
    assert!(msg.starts_with(&format!("test.toml:{l}:")) && msg.contains("TOML syntax error"), "{msg}");
    // an unclosed array is reported where the parser notices it
    let text = edit(BASE, "seed = 7", "seed = [7");
    let e = err(&text, &[]);
    assert_eq!(e.line(), Some(line_of(&text, "[[arena.walls]]")), "{e}");
}

#[test]
fn duplicate_key_is_a_syntax_error() {
    let text = edit(BASE, "seed = 7", "seed = 7\nseed = 8");
    let e = err(&text, &[]);
    assert_eq!(e.line(), Some(line_of(&text, "seed = 8")), "{e}");
    assert!(e.to_string().contains("duplicate key"), "{e}");
}

#[test]
fn missing_file_names_the_path() {
    let path = Path::new("/nonexistent/dir/missing-scenario.toml");
    let e = match load(path, &[], None) {
        Ok(_) => panic!("loaded"),
        Err(e) => e,
    };
    let msg = e.to_string();
    assert!(matches!(e, ScenarioError::Io { .. }));
    assert!(msg.starts_with("/nonexistent/dir/missing-scenario.toml: cannot read"), "{msg}");
    assert!(!msg.contains('\n'), "{msg}");
}

#[test]
fn load_reads_a_file() {
    let dir = std::env::temp_dir().join(format!("wallfollow-scenario-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    let path = dir.join("ok.toml");
    std::fs::write(&path, BASE).unwrap_or_else(|e| panic!("{e}"));
    let s = load(&path, &overrides(&["experiment.seed=11"]), None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.world.seed, 11);
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, edit(BASE, "seed = 7", "seed = -7")).unwrap_or_else(|e| panic!("{e}"));
    let e = load(&bad, &[], None).err().unwrap_or_else(|| panic!("loaded"));
    assert!(e.to_string().starts_with(&format!("{}:6: experiment.seed:", bad.display())), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

// ------------------------------------------- unknown keys, types, missing fields

#[test]
fn unknown_key_names_field_and_line() {
    let text = edit(BASE, "distance_m = 0.05", "distanse_m = 0.05");
    let e = err(&text, &[]);
    check_at(
        &text,
        &e,
        "robots.leader.wall_follow.distanse_m",
        "distanse_m",
        &["unknown field `distanse_m`"],
    );
}

#[test]
fn unknown_top_level_table() {
    let text = format!("{BASE}[medias.rab]\nrange_m = 0.5\n");
    let e = err(&text, &[]);
    check_at(&text, &e, "medias", "[medias.rab]", &["unknown field `medias`"]);
}

#[test]
fn wrong_type_names_field_and_line() {
    let text = edit(BASE, "duration_s = 120.0", "duration_s = \"long\"");
    let e = err(&text, &[]);
    check_at(
        &text,
        &e,
        "experiment.duration_s",
        "duration_s",
        &["invalid type: string \"long\", expected a number"],
    );
}

#[test]
fn wrong_array_length_in_second_robot() {
    let text = edit(BASE, "pose = [0.15, 0.085, 0.0]", "pose = [0.15, 0.085]");
    let e = err(&text, &[]);
    check_at(&text, &e, "robots.follower.pose", "pose = [0.15", &["expected exactly 3 numbers, got 2"]);
}

#[test]
fn too_long_array_is_an_error_not_truncated() {
    let text = edit(BASE, "pose = [0.15, 0.085, 0.0]", "pose = [0.15, 0.085, 0.0, 7.0]");
    let e = err(&text, &[]);
    check_at(&text, &e, "robots.follower.pose", "pose = [0.15", &["expected exactly 3 numbers, got 4"]);
}

#[test]
fn missing_required_fields() {
    let text = edit(BASE, "seed = 7\n", "");
    let e = err(&text, &[]);
    check_at(&text, &e, "experiment.seed", "[experiment]", &["required, but missing"]);

    let text = edit(BASE, "name = \"paper-fig4\"\n", "");
    let e = err(&text, &[]);
    check(&e, "name", None, &["required, but missing"]);

    let text = edit(BASE, "controller = \"track\"\n", "");
    let e = err(&text, &[]);
    check(&e, "robots.follower.controller", Some(line_of(&text, "name = \"follower\"") - 1), &["missing"]);
}

// ----------------------------------------------------------------- overrides

#[test]
fn override_type_error_names_the_override() {
    let e = err(BASE, &["robots.leader.wall_follow.distance_m=abc"]);
    let msg = check(
        &e,
        "robots.leader.wall_follow.distance_m",
        None,
        &[
            "test.toml: --set robots.leader.wall_follow.distance_m=abc: robots.leader.wall_follow.distance_m:",
            "invalid type: string \"abc\"",
        ],
    );
    assert_eq!(e.override_text(), Some("robots.leader.wall_follow.distance_m=abc"), "{msg}");
}

#[test]
fn override_unknown_key_names_the_override() {
    let e = err(BASE, &["robots.leader.wall_follow.distanse_m=0.06"]);
    check(
        &e,
        "robots.leader.wall_follow.distanse_m",
        None,
        &["--set robots.leader.wall_follow.distanse_m=0.06", "unknown field `distanse_m`"],
    );
    // a whole new table with a wrong name
    let e = err(BASE, &["media.rob.range_m=0.5"]);
    check(&e, "media.rob", None, &["--set media.rob.range_m=0.5", "unknown field `rob`"]);
}

#[test]
fn override_semantic_error_names_the_override() {
    let e = err(BASE, &["experiment.duration_s=-1"]);
    check(
        &e,
        "experiment.duration_s",
        None,
        &["--set experiment.duration_s=-1", "must be a finite number > 0"],
    );
    let e = err(BASE, &["robots.follower.track.target=leadr"]);
    check(
        &e,
        "robots.follower.track.target",
        None,
        &["--set robots.follower.track.target=leadr", "unknown robot \"leadr\""],
    );
}

#[test]
fn override_unknown_robot() {
    let e = err(BASE, &["robots.leadr.wall_follow.distance_m=0.06"]);
    let msg = check(
        &e,
        "robots.leadr.wall_follow.distance_m",
        None,
        &[
            "test.toml: --set robots.leadr.wall_follow.distance_m=0.06: unknown robot \"leadr\" (robots are: leader, follower)",
        ],
    );
    assert!(matches!(e, ScenarioError::Override { .. }), "{msg}");
}

#[test]
fn override_through_a_value() {
    let e = err(BASE, &["experiment.duration_s.x=1"]);
    check(
        &e,
        "experiment.duration_s.x",
        None,
        &["--set experiment.duration_s.x=1", "`experiment.duration_s` is a float, not a table"],
    );
    let e = err(BASE, &["robots.leader=1"]);
    check(&e, "robots.leader", None, &["names a robot"]);
    let e = err(BASE, &["arena.walls.3.closed=true"]);
    check(&e, "arena.walls.3.closed", None, &["has 1 elements, no index 3"]);
}

#[test]
fn file_errors_keep_their_lines_after_overrides_add_lines() {
    // Overrides that insert lines before the error must not shift its line.
    let text = edit(BASE, "target = \"leader\"", "target = \"leadr\"");
    let e = err(&text, &["robots.leader.body.radius_m=0.03", "robots.leader.wall_follow.kp_r=100", "name=x"]);
    check_at(
        &text,
        &e,
        "robots.follower.track.target",
        "target = \"leadr\"",
        &["unknown robot \"leadr\" (robots are: leader, follower)"],
    );
    let text = edit(BASE, "target = \"leader\"", "target = \"leader\"\nkp_dd = 1");
    let e = err(&text, &["robots.leader.body.radius_m=0.03"]);
    check_at(&text, &e, "robots.follower.track.kp_dd", "kp_dd", &["unknown field"]);
}

#[test]
fn renamed_robot_is_addressed_by_its_new_name() {
    let e = err(BASE, &["robots.follower.name=f2", "robots.f2.track.distance_m=0"]);
    check(&e, "robots.f2.track.distance_m", None, &["--set robots.f2.track.distance_m=0"]);
}

// --------------------------------------------------------- experiment checks

#[test]
fn bad_durations() {
    for (value, shown) in [("nan", "NaN"), ("inf", "inf"), ("-5.0", "-5"), ("0.0", "0"), ("-inf", "-inf")] {
        let text = edit(BASE, "duration_s = 120.0", &format!("duration_s = {value}"));
        let e = err(&text, &[]);
        check_at(
            &text,
            &e,
            "experiment.duration_s",
            "duration_s",
            &[&format!("must be a finite number > 0, got {shown}")],
        );
    }
}

#[test]
fn bad_dt() {
    for value in ["0.0", "-0.01", "nan"] {
        let text = edit(BASE, "seed = 7", &format!("seed = 7\ndt_s = {value}"));
        let e = err(&text, &[]);
        check_at(&text, &e, "experiment.dt_s", "dt_s", &["must be a finite number > 0"]);
    }
    let text = edit(BASE, "seed = 7", "seed = 7\ndt_s = 200.0");
    let e = err(&text, &[]);
    check_at(
        &text,
        &e,
        "experiment.dt_s",
        "dt_s",
        &["must not exceed experiment.duration_s (120 s), got 200"],
    );
    let text = edit(BASE, "duration_s = 120.0", "duration_s = 0.01");
    let e = err(&text, &[]);
    check_at(
        &text,
        &e,
        "experiment.duration_s",
        "duration_s",
        &["at least one time step (dt_s = 0.032 s by default)"],
    );
}

#[test]
fn bad_seed() {
    let text = edit(BASE, "seed = 7", "seed = -1");
    let e = err(&text, &[]);
    check_at(&text, &e, "experiment.seed", "seed", &["must be an integer >= 0, got -1"]);
    let text = edit(BASE, "seed = 7", "seed = 1.5");
    let e = err(&text, &[]);
    check_at(&text, &e, "experiment.seed", "seed", &["got 1.5 (not an integer)"]);
}

#[test]
fn empty_name() {
    let text = edit(BASE, "name = \"paper-fig4\"", "name = \" \"");
    check_at(&text, &err(&text, &[]), "name", "name = \" \"", &["must not be empty"]);
}

// -------------------------------------------------------------- arena checks

#[test]
fn empty_arena() {
    let walls = "[[arena.walls]]\npoints = [[0.0, 0.0], [1.2, 0.0], [1.2, 0.9], [0.0, 0.9]]\nclosed = true\n";
    let text = edit(BASE, walls, "");
    check(&err(&text, &[]), "arena.walls", None, &["the arena has no walls"]);
    let text = edit(BASE, walls, "[arena]\nwalls = []\n");
    check_at(&text, &err(&text, &[]), "arena.walls", "walls = []", &["the arena has no walls"]);
}

#[test]
fn wall_with_too_few_points() {
    let text = format!("{BASE}[[arena.walls]]\npoints = [[2.0, 2.0]]\n");
    let e = err(&text, &[]);
    check_at(&text, &e, "arena.walls[1].points", "[[2.0, 2.0]]", &["a wall needs at least 2 points, got 1"]);
    let text = format!("{BASE}[[arena.walls]]\npoints = [[2.0, 2.0], [3.0, 2.0]]\nclosed = true\n");
    let e = err(&text, &[]);
    check_at(
        &text,
        &e,
        "arena.walls[1].points",
        "[[2.0, 2.0], [3.0, 2.0]]",
        &["a closed wall needs at least 3 points, got 2"],
    );
}

#[test]
fn wall_with_non_finite_point() {
    let text = format!("{BASE}[[arena.walls]]\npoints = [[2.0, 2.0], [nan, 2.0]]\n");
    let e = err(&text, &[]);
    check_at(
        &text,
        &e,
        "arena.walls[1].points[1]",
        "[nan, 2.0]",
        &["coordinates must be finite, got [NaN, 2]"],
    );
}

// -------------------------------------------------------------- robot checks

#[test]
fn no_robots() {
    let text = BASE.split("[[robots]]").next().unwrap_or_default().to_owned();
    check(&err(&text, &[]), "robots", None, &["the scenario has no robots"]);
}

#[test]
fn duplicate_robot_names() {
    let text = edit(BASE, "name = \"follower\"", "name = \"leader\"");
    let text = edit(&text, "target = \"leader\"", "target = \"x\"");
    let e = err(&text, &[]);
    let first = line_of(&text, "name = \"leader\"");
    let second =
        first + line_of(&text[text.find("name = \"leader\"").unwrap_or(0) + 1..], "name = \"leader\"") - 1;
    check(
        &e,
        "robots[1].name",
        Some(second),
        &["duplicate robot name \"leader\"", &format!("robots[0] has it too, line {first}")],
    );
}

#[test]
fn empty_robot_name() {
    let text = edit(BASE, "name = \"follower\"", "name = \"\"");
    check_at(&text, &err(&text, &[]), "robots[1].name", "name = \"\"", &["must not be empty"]);
}

#[test]
fn robot_overlapping_a_wall() {
    let text = edit(BASE, "pose = [0.30, 0.085, 0.0]", "pose = [0.30, 0.02, 0.0]");
    let e = err(&text, &[]);
    check_at(
        &text,
        &e,
        "robots.leader.pose",
        "pose = [0.30, 0.02",
        &[
            "robot \"leader\" overlaps wall 0",
            &format!("arena.walls[0], line {}", line_of(&text, "[[arena.walls]]")),
            "0.0200 m from the wall, less than its radius 0.035 m",
        ],
    );
}

#[test]
fn robot_overlapping_the_closing_segment() {
    // (0, 0.9) -> (0, 0) is the closing segment of the square.
    let text = edit(BASE, "pose = [0.15, 0.085, 0.0]", "pose = [0.01, 0.45, 0.0]");
    let e = err(&text, &[]);
    check_at(&text, &e, "robots.follower.pose", "pose = [0.01", &["robot \"follower\" overlaps wall 0"]);
    // open, the same wall leaves room
    let text = edit(&text, "closed = true", "closed = false");
    ok(&text, &[]);
}

#[test]
fn robot_radius_from_body_counts() {
    let text = edit(BASE, "color = \"red\"", "color = \"red\"\nbody = { radius_m = 0.09 }");
    let e = err(&text, &[]);
    check_at(
        &text,
        &e,
        "robots.leader.pose",
        "pose = [0.30",
        &["robot \"leader\" overlaps wall 0", "radius 0.09 m"],
    );
}

#[test]
fn robots_overlapping_each_other() {
    let text = edit(BASE, "pose = [0.15, 0.085, 0.0]", "pose = [0.25, 0.085, 0.0]");
    let e = err(&text, &[]);
    check_at(
        &text,
        &e,
        "robots.follower.pose",
        "pose = [0.25",
        &[
            "robot \"follower\" overlaps robot \"leader\"",
            &format!("line {}", line_of(&text, "pose = [0.30")),
            "0.0500 m apart, less than the sum of their radii 0.07 m",
        ],
    );
}

#[test]
fn bad_pose_gain_body_colour() {
    let text = edit(BASE, "pose = [0.30, 0.085, 0.0]", "pose = [0.30, 0.085, inf]");
    check_at(&text, &err(&text, &[]), "robots.leader.pose", "inf]", &["must be finite"]);
    let text = edit(BASE, "motor_gain = [1.0, 0.95]", "motor_gain = [1.0, 0.0]");
    check_at(&text, &err(&text, &[]), "robots.follower.motor_gain", "motor_gain", &["> 0, got [1, 0]"]);
    let text = edit(BASE, "color = \"red\"", "color = \"red\"\n[robots.body]\naxle_m = -0.05");
    check_at(
        &text,
        &err(&text, &[]),
        "robots.leader.body.axle_m",
        "axle_m",
        &["must be a finite number > 0"],
    );
    let text = edit(BASE, "color = \"red\"", "color = \"purpel\"");
    check_at(
        &text,
        &err(&text, &[]),
        "robots.leader.color",
        "purpel",
        &["unknown colour \"purpel\"", "#rrggbb"],
    );
    let text = edit(BASE, "color = \"red\"", "color = \"#12345g\"");
    check_at(&text, &err(&text, &[]), "robots.leader.color", "#12345g", &["unknown colour"]);
}

// --------------------------------------------------------- controller checks

#[test]
fn unknown_controller_kind() {
    let text = edit(BASE, "controller = \"wall_follow\"", "controller = \"wall_folow\"");
    check_at(
        &text,
        &err(&text, &[]),
        "robots.leader.controller",
        "wall_folow",
        &["unknown controller \"wall_folow\" (expected one of: \"wall_follow\", \"track\", \"braitenberg\")"],
    );
}

#[test]
fn controller_table_on_another_controller() {
    let text = edit(BASE, "controller = \"wall_follow\"", "controller = \"braitenberg\"");
    check_at(
        &text,
        &err(&text, &[]),
        "robots.leader.wall_follow",
        "[robots.wall_follow]",
        &[
            "a [robots.wall_follow] table is only allowed with controller = \"wall_follow\"",
            "this robot's controller is \"braitenberg\"",
        ],
    );
    let text = edit(BASE, "controller = \"track\"", "controller = \"wall_follow\"");
    check_at(
        &text,
        &err(&text, &[]),
        "robots.follower.track",
        "[robots.track]",
        &["only allowed with controller = \"track\""],
    );
    let text = format!("{BASE}[robots.braitenberg]\nbias = 0.1\n");
    check_at(
        &text,
        &err(&text, &[]),
        "robots.follower.braitenberg",
        "[robots.braitenberg]",
        &["only allowed"],
    );
}

#[test]
fn track_without_table_or_target() {
    let text = edit(BASE, "[robots.track]\ntarget = \"leader\"\n", "");
    let e = err(&text, &[]);
    check(
        &e,
        "robots.follower.track",
        Some(line_of(&text, "name = \"follower\"") - 1),
        &["needs a [robots.track] table"],
    );
    let text = edit(BASE, "target = \"leader\"", "distance_m = 0.1");
    check_at(
        &text,
        &err(&text, &[]),
        "robots.follower.track.target",
        "[robots.track]",
        &["required, but missing"],
    );
}

#[test]
fn unknown_target() {
    let text = edit(BASE, "target = \"leader\"", "target = \"leadr\"");
    let e = err(&text, &[]);
    let msg = check_at(&text, &e, "robots.follower.track.target", "leadr", &[]);
    let l = line_of(&text, "leadr");
    assert_eq!(
        msg,
        format!(
            "test.toml:{l}: robots.follower.track.target: unknown robot \"leadr\" (robots are: leader, follower)"
        )
    );
}

#[test]
fn robot_following_itself() {
    let text = edit(BASE, "target = \"leader\"", "target = \"follower\"");
    check_at(
        &text,
        &err(&text, &[]),
        "robots.follower.track.target",
        "target",
        &["robot \"follower\" cannot follow itself"],
    );
}

#[test]
fn cycle_of_targets() {
    let text = format!(
        "{}\n[[robots]]\nname = \"c\"\npose = [0.6, 0.3, 0.0]\ncontroller = \"track\"\n[robots.track]\ntarget = \"d\"\n\n\
         [[robots]]\nname = \"d\"\npose = [0.8, 0.3, 0.0]\ncontroller = \"track\"\n[robots.track]\ntarget = \"c\"\n",
        BASE
    );
    let e = err(&text, &[]);
    check_at(&text, &e, "robots.c.track.target", "target = \"d\"", &["cycle (c -> d -> c)", "not \"track\""]);
}

#[test]
fn bad_track_distance_and_threshold() {
    for d in ["0e0", "-0.1"] {
        let text = edit(BASE, "target = \"leader\"", &format!("target = \"leader\"\ndistance_m = {d}"));
        check_at(
            &text,
            &err(&text, &[]),
            "robots.follower.track.distance_m",
            &format!("distance_m = {d}"),
            &["must be a finite number > 0"],
        );
    }
    for (t, part) in [
        ("5000", "got 5000"),
        ("-1", "got -1"),
        ("150.5", "got 150.5 (not an integer)"),
        ("\"high\"", "got a string"),
    ] {
        let text = edit(BASE, "target = \"leader\"", &format!("target = \"leader\"\nir_threshold = {t}"));
        check_at(
            &text,
            &err(&text, &[]),
            "robots.follower.track.ir_threshold",
            "ir_threshold",
            &["must be an integer in 0..=4095", part],
        );
    }
    let text = edit(BASE, "target = \"leader\"", "target = \"leader\"\nmirror_filter = \"nearest\"");
    check_at(
        &text,
        &err(&text, &[]),
        "robots.follower.track.mirror_filter",
        "nearest",
        &["unknown mirror filter \"nearest\" (expected one of: \"none\", \"farther\", \"gated\")"],
    );
    let text = edit(BASE, "target = \"leader\"", "target = \"leader\"\nmode = \"chase\"");
    check_at(
        &text,
        &err(&text, &[]),
        "robots.follower.track.mode",
        "chase",
        &["unknown track mode \"chase\" (expected one of: \"pursuit\", \"path\")"],
    );
}

#[test]
fn bad_wall_follow_params() {
    let text = edit(BASE, "distance_m = 0.05", "distance_m = 0.0");
    check_at(
        &text,
        &err(&text, &[]),
        "robots.leader.wall_follow.distance_m",
        "distance_m",
        &["must be a finite number > 0"],
    );
    let text = edit(BASE, "side = \"right\"", "side = \"rigth\"");
    check_at(&text, &err(&text, &[]), "robots.leader.wall_follow.side", "rigth", &["unknown side \"rigth\""]);
    let text = edit(BASE, "distance_m = 0.05", "distance_m = 0.05\nkp_r = nan");
    check_at(&text, &err(&text, &[]), "robots.leader.wall_follow.kp_r", "kp_r", &["must be a finite number"]);
}

#[test]
fn wall_follow_sensing_defaults_to_the_board_and_ir_needs_none() {
    let s = ok(BASE, &[]);
    let ControllerSpec::WallFollow(p) = &s.robots[0].controller else { panic!("not a wall follower") };
    assert_eq!(p.sensing, WallSensing::Rab);
    assert!(s.robots[0].controller.needs_rab() && s.robots[1].controller.needs_rab());
    // sensing = "ir" without distance_m: the IR default set point, and a search
    // circle of radius R + body (forward 3.9 rad/s, axle 0.053 m)
    let text = edit(BASE, "distance_m = 0.05\n", "sensing = \"ir\"\n");
    let s = ok(&text, &[]);
    let ControllerSpec::WallFollow(p) = &s.robots[0].controller else { panic!("not a wall follower") };
    assert_eq!(p.sensing, WallSensing::Ir(IrWallParams::default()));
    assert_eq!(p.distance_m, builtin::IR_DEFAULT_DISTANCE_M);
    assert!((p.search_turn_rad_s - 3.9 * 0.053 / (0.03 + 0.035)).abs() < 1e-12);
    assert!(!s.robots[0].controller.needs_rab());
    // a given R within range and a given search turn are kept
    let s = ok(
        BASE,
        &[
            "robots.leader.wall_follow.sensing=\"ir\"",
            "robots.leader.wall_follow.distance_m=0.04",
            "robots.leader.wall_follow.search_turn_rad_s=2",
        ],
    );
    let ControllerSpec::WallFollow(p) = &s.robots[0].controller else { panic!("not a wall follower") };
    assert_eq!((p.distance_m, p.search_turn_rad_s), (0.04, 2.0));
}

#[test]
fn bad_wall_follow_sensing() {
    let text = edit(BASE, "distance_m = 0.05", "distance_m = 0.05\nsensing = \"sonar\"");
    check_at(
        &text,
        &err(&text, &[]),
        "robots.leader.wall_follow.sensing",
        "sonar",
        &["unknown sensing \"sonar\"", "\"rab\", \"ir\""],
    );
    // the paper's R = 5 cm is beyond what the IR sensors can estimate a wall at
    let text = edit(BASE, "distance_m = 0.05", "distance_m = 0.05\nsensing = \"ir\"");
    let msg = check_at(
        &text,
        &err(&text, &[]),
        "robots.leader.wall_follow.distance_m",
        "distance_m",
        &["0.05 m is beyond the IR wall estimate's range", "usable: 0 < distance_m <= 0.047 m"],
    );
    assert!(msg.contains("default 0.03"), "{msg}");
}

// -------------------------------------------------------- sensors and medium

#[test]
fn probabilities_out_of_range() {
    let cases = [
        ("loss_probability", "1.0", "must be in [0, 1), got 1"),
        ("loss_probability", "-0.1", "must be in [0, 1), got -0.1"),
        ("wall_reflectivity", "0.0", "must be in (0, 1], got 0"),
        ("wall_reflectivity", "1.5", "must be in (0, 1], got 1.5"),
        ("body_reflectivity", "1.01", "must be in [0, 1], got 1.01"),
        ("body_reflectivity", "nan", "must be in [0, 1], got NaN"),
    ];
    for (field, value, part) in cases {
        let text = format!("{BASE}[media.rab]\n{field} = {value}\n");
        check_at(&text, &err(&text, &[]), &format!("media.rab.{field}"), field, &[part]);
    }
}

#[test]
fn negative_noise() {
    let text = format!("{BASE}[sensors.ir]\nnoise_scale = -1.0\n");
    check_at(
        &text,
        &err(&text, &[]),
        "sensors.ir.noise_scale",
        "noise_scale",
        &["must be a finite number >= 0, got -1"],
    );
    for field in ["bearing_noise_deg", "range_noise_sigma", "own_range_sigma"] {
        let text = format!("{BASE}[media.rab]\n{field} = -0.5\n");
        check_at(
            &text,
            &err(&text, &[]),
            &format!("media.rab.{field}"),
            field,
            &["must be a finite number >= 0, got -0.5"],
        );
    }
}

#[test]
fn bad_rab_enums_and_counts() {
    let text = format!("{BASE}[media.rab]\nrange_noise = \"gaussian\"\n");
    check_at(
        &text,
        &err(&text, &[]),
        "media.rab.range_noise",
        "gaussian",
        &["unknown range noise model \"gaussian\" (expected one of: \"inverse\", \"measured\")"],
    );
    let text = format!("{BASE}[media.rab]\nmax_messages = -3\n");
    check_at(
        &text,
        &err(&text, &[]),
        "media.rab.max_messages",
        "max_messages",
        &["integer >= 0 (0 = no cap), got -3"],
    );
    let text = format!("{BASE}[media.rab]\nrange_m = 0\n");
    check_at(
        &text,
        &err(&text, &[]),
        "media.rab.range_m",
        "range_m",
        &["must be a finite number > 0, got 0"],
    );
    let e = err(BASE, &["media.rab.enabled=yes"]);
    check(
        &e,
        "media.rab.enabled",
        None,
        &["--set media.rab.enabled=yes", "invalid type: string \"yes\", expected a boolean"],
    );
}

#[test]
fn errors_say_whether_the_shape_or_a_value_is_wrong() {
    let shape = |sets: &[&str]| {
        let e = err(BASE, sets);
        assert!(matches!(e, ScenarioError::Invalid { problem: Problem::Shape, .. }), "{sets:?}: {e}");
        assert!(!e.is_value_error());
    };
    let value = |sets: &[&str]| {
        let e = err(BASE, sets);
        assert!(e.is_value_error(), "{sets:?}: {e}");
    };
    shape(&["robots.leader.wall_follow.distance_m=\"far\""]); // wrong type
    shape(&["robots.leader.wall_follow.distanse_m=0.05"]); // unknown field
    shape(&["robots.leader.wall_follow.side=\"up\""]); // unknown name
    shape(&["robots.follower.track.target=\"nobody\""]); // unknown robot
    shape(&["robots.leader.color=\"mauve\""]); // unknown colour
    shape(&["experiment.seed=1.5"]); // not an integer
    value(&["robots.leader.wall_follow.distance_m=-0.05"]); // out of range
    value(&["experiment.duration_s=0"]);
    value(&["robots.follower.track.target=\"follower\""]); // follows itself
    for e in [err(BASE, &["experiment.duration_s=0"]), err("not = [toml", &[])] {
        assert_eq!(e.kind(), crate::ErrorKind::Input, "{e}");
    }
    assert!(!err("not = [toml", &[]).is_value_error(), "a syntax error is not a value error");
}

#[test]
fn track_mode_path_maps_to_the_path_follower_with_its_own_fields() {
    let sets = [
        "robots.follower.track.mode=path",
        "robots.follower.track.mirror_filter=gated",
        "robots.follower.track.lookahead_m=0.07",
        "robots.follower.track.smoothing_s=0",
        "robots.follower.track.kp_d=120",
        "robots.follower.track.distance_m=0.11",
    ];
    let s = ok(BASE, &sets);
    match &s.robots[1].controller {
        ControllerSpec::Track(FollowerSpec::Path(p)) => {
            assert_eq!((p.lookahead_m, p.smoothing_s, p.kp_d), (0.07, 0.0, 120.0));
            assert_eq!((p.follower.distance_m, p.follower.mirror_filter), (0.11, MirrorFilter::Gated));
            assert_eq!(p.turn_gain, PathParams::default().turn_gain);
        }
        other => panic!("{other:?}"),
    }
    // pursuit fields are still validated in path mode
    let e = err(BASE, &["robots.follower.track.mode=path", "robots.follower.track.kp_phi=nan"]);
    assert!(e.to_string().contains("robots.follower.track.kp_phi"), "{e}");
}

#[test]
fn the_beyond_paper_followers_tunables_reach_their_params() {
    let sets = [
        "robots.follower.track.mode=path",
        "robots.follower.track.mirror_filter=gated",
        "robots.follower.track.tracker.gate=5",
        "robots.follower.track.tracker.behind_wall_margin_m=0.05",
        "robots.follower.track.feed_forward=0.8",
        "robots.follower.track.corner_tol_m=0.004",
        "robots.follower.track.yield_max_s=2",
        "robots.follower.track.avoid_robot_beside_range_m=0.2",
    ];
    let s = ok(BASE, &sets);
    match &s.robots[1].controller {
        ControllerSpec::Track(FollowerSpec::Path(p)) => {
            let t = p.follower.tracker;
            assert_eq!((t.gate, t.behind_wall_margin_m), (5.0, 0.05));
            assert_eq!(t.coast_limit_s, wallfollow_control::TargetTrackerParams::default().coast_limit_s);
            assert_eq!((p.feed_forward, p.corner_tol_m, p.yield_max_s), (0.8, 0.004, 2.0));
            assert_eq!(p.follower.avoid.robot_beside_range_m, 0.2);
            assert_eq!(p.corner_min_m, PathParams::default().corner_min_m);
        }
        other => panic!("{other:?}"),
    }
    // the pursuit follower's gated tracker takes them too
    let s = ok(BASE, &["robots.follower.track.tracker.accel_sigma=0.3"]);
    match &s.robots[1].controller {
        ControllerSpec::Track(FollowerSpec::Pursuit(p)) => assert_eq!(p.follower.tracker.accel_sigma, 0.3),
        other => panic!("{other:?}"),
    }
    // bad values and unknown keys name the field
    for (set, field) in [
        ("robots.follower.track.tracker.gate=0", "robots.follower.track.tracker.gate"),
        (
            "robots.follower.track.tracker.bearing_sigma_rad=nan",
            "robots.follower.track.tracker.bearing_sigma_rad",
        ),
        ("robots.follower.track.feed_forward=-1", "robots.follower.track.feed_forward"),
        ("robots.follower.track.corner_tol_m=0", "robots.follower.track.corner_tol_m"),
        (
            "robots.follower.track.avoid_robot_beside_bearing_rad=-0.1",
            "robots.follower.track.avoid_robot_beside_bearing_rad",
        ),
        ("robots.follower.track.tracker.gates=5", "gates"),
    ] {
        let e = err(BASE, &[set]);
        assert!(e.to_string().contains(field), "{set}: {e}");
    }
}

#[test]
fn the_board_reception_model_and_its_keys() {
    use wallfollow_sim::{BoardParams, RabReception};
    assert_eq!(ok(BASE, &[]).world.rab.reception, RabReception::Ideal);
    let text = format!("{BASE}[media.rab]\nreception = \"board\"\n");
    assert_eq!(ok(&text, &[]).world.rab.reception, RabReception::Board(BoardParams::default()));
    let s = ok(
        &text,
        &[
            "media.rab.board_lobe_exponent=2.0",
            "media.rab.board_emit_period_s=0.1",
            "media.rab.board_emit_drift=0.0",
            "media.rab.board_emit_jitter_s=0.005",
            "media.rab.board_data_bits=32",
            "media.rab.board_queue_len=5",
        ],
    );
    let expect = BoardParams {
        lobe_exponent: 2.0,
        emit_period_s: 0.1,
        emit_drift: 0.0,
        emit_jitter_s: 0.005,
        data_bits: 32,
        queue_len: 5,
        ..Default::default()
    };
    assert_eq!(s.world.rab.reception, RabReception::Board(expect));
    assert_eq!(ok(BASE, &["media.rab.reception=\"ideal\""]).world.rab.reception, RabReception::Ideal);
}

/// `sensors.ir.sample_period_s`: every control period with the ideal model, the
/// e-puck2's 20 Hz with the board (its firmware's `SLOW_UPDATE`), or as given;
/// `latency_s`: 0 unless given, in whole steps of `dt_s`.
#[test]
fn ir_sampling_and_latency_keys() {
    let board = "media.rab.reception=\"board\"";
    assert_eq!(ok(BASE, &[]).world.ir.sample_period_s, 0.0);
    assert_eq!(ok(BASE, &[board]).world.ir.sample_period_s, 0.05);
    assert_eq!(ok(BASE, &[board, "sensors.ir.sample_period_s=0"]).world.ir.sample_period_s, 0.0);
    assert_eq!(ok(BASE, &["sensors.ir.sample_period_s=0.01"]).world.ir.sample_period_s, 0.01);
    let s = ok(BASE, &[]);
    assert!(s.world.robots.iter().all(|r| r.latency_s == 0.0));
    let s = ok(BASE, &["robots.follower.latency_s=0.064"]);
    assert_eq!((s.world.robots[0].latency_s, s.world.robots[1].latency_s), (0.0, 0.064));
    // half a step is the least other than 0; under it would round to no delay
    ok(BASE, &["robots.leader.latency_s=0.016"]);
    let e = err(BASE, &["robots.leader.latency_s=0.0159"]);
    assert_eq!(e.field(), Some("robots.leader.latency_s"), "{e}");
    assert!(e.to_string().contains("half a step (dt_s / 2 = 0.016 s)"), "{e}");
    let e = err(BASE, &["experiment.dt_s=1e-4", "robots.leader.latency_s=0.5"]);
    assert!(e.to_string().contains("5000 steps") && e.to_string().contains("1000"), "{e}");
}

/// The tracker's blend correction: off unless asked for, on either model.
#[test]
fn the_trackers_blend_correction_is_off_unless_asked_for() {
    use crate::scenario::ControllerSpec;
    let blended = |sets: &[&str]| {
        let s = ok(BASE, sets);
        match &s.robots[1].controller {
            ControllerSpec::Track(f) => f.follower().tracker.blended,
            other => panic!("{other:?}"),
        }
    };
    let board = "media.rab.reception=\"board\"";
    assert!(!blended(&[]));
    assert!(!blended(&[board]));
    assert!(blended(&[board, "robots.follower.track.tracker.blended=true"]));
    assert!(blended(&["robots.follower.track.tracker.blended=true"]));
    let e = err(BASE, &["robots.follower.track.tracker.blended=1"]);
    assert!(e.to_string().contains("robots.follower.track.tracker.blended"), "{e}");
}

// ---------------------------------------------------------------- bounds

/// A third robot with the Braitenberg controller, for its table's rows.
fn with_braitenberg() -> String {
    format!("{BASE}\n[[robots]]\nname = \"bb\"\npose = [0.9, 0.6, 0.0]\ncontroller = \"braitenberg\"\n")
}

/// The `--set` path of a row of the bounds table, on [`with_braitenberg`]'s robots
/// (`None` for the rows that are not one settable number).
fn bound_path(field: &str) -> Option<String> {
    let robot = if field.contains(".wall_follow.") || field.contains(".body.") {
        "leader"
    } else if field.contains(".track.") {
        "follower"
    } else {
        "bb"
    };
    match field {
        "robots" | "arena.walls[i].points[j]" | "robots.<name>.motor_gain" => None,
        "robots.<name>.pose[0..1]" => Some("robots.leader.pose.0".into()),
        "robots.<name>.pose[2]" => Some("robots.leader.pose.2".into()),
        f => Some(f.replace("<name>", robot)),
    }
}

/// Every row of the bounds table, set by `--set` just outside its range, is an
/// error naming the field and the limit; at its limits (where the other checks
/// allow) it loads. `--set` goes through the same validation as the file.
#[test]
fn every_bound_is_enforced_through_set() {
    use super::bounds::{BOUNDS, Sign, fmt_num};
    let text = with_braitenberg();
    let mut checked = 0;
    for b in BOUNDS {
        let Some(path) = bound_path(b.field) else { continue };
        let num = |v: f64| if b.sign == Sign::Integer { format!("{}", v as i64) } else { format!("{v:e}") };
        let over = if b.max == 0.0 { 1.0 } else { b.max * 2.0 };
        let mut outside = vec![over];
        if b.min > 0.0 && b.sign != Sign::Integer {
            outside.push(b.min / 2.0);
        }
        if b.min < 0.0 {
            outside.push(b.min * 2.0);
        }
        for v in outside {
            let set = format!("{path}={}", num(v));
            let e = if b.field.contains(".board_") {
                err(&text, &["media.rab.reception=\"board\"", set.as_str()])
            } else {
                err(&text, &[set.as_str()])
            };
            let msg = e.to_string();
            let field = path.replace(".pose.0", ".pose").replace(".pose.2", ".pose");
            assert_eq!(e.field(), Some(field.as_str()), "{set}: {msg}");
            assert!(e.is_value_error(), "{set}: {msg}");
            assert!(!msg.contains('\n'), "{msg}");
            if b.sign != Sign::Integer || b.field.ends_with("max_messages") {
                let limit = if v > b.max { b.max } else { b.min };
                // the unit intervals keep their own message, `must be in [0, 1)`
                assert!(
                    msg.contains(&fmt_num(limit)) || msg.contains("must be in "),
                    "{set}: {msg} should name the limit {}",
                    fmt_num(limit)
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 55, "{checked}");
    // the limits themselves are allowed
    for set in [
        "robots.leader.body.wheel_radius_m=0.5",
        "robots.leader.body.wheel_radius_m=0.001",
        "robots.leader.body.axle_m=0.001",
        "robots.leader.motor_gain=[0.01, 10]",
        "experiment.dt_s=1e-4",
        "robots.leader.wall_follow.kp_r=-1e5",
        "media.rab.range_m=100",
    ] {
        ok(&text, &[set]);
    }
    // the board's emission period: 0 or at least 1 ms
    let board = "media.rab.reception=\"board\"";
    ok(&text, &[board, "media.rab.board_emit_period_s=0"]);
    ok(&text, &[board, "media.rab.board_emit_period_s=0.001"]);
    let e = err(&text, &[board, "media.rab.board_emit_period_s=1e-9"]);
    assert_eq!(e.field(), Some("media.rab.board_emit_period_s"), "{e}");
    assert!(e.to_string().contains("must be 0 (the control period) or at least 0.001 s"), "{e}");
}

/// The cases of issue #12 that ran forever, panicked or gave NaN are refused.
#[test]
fn the_issues_extreme_values_are_refused() {
    let cases = [
        ("arena.walls.0.points.2=[1.2, 1e19]", "arena.walls[0].points[2]", "at most 1000 m"),
        ("robots.leader.pose.0=1e19", "robots.leader.pose", "at most 1000 m"),
        ("robots.leader.motor_gain=[1, 1e9]", "robots.leader.motor_gain", "at most 10"),
        ("robots.leader.body.axle_m=1e-12", "robots.leader.body.axle_m", "at least 0.001 m"),
        ("robots.leader.body.wheel_radius_m=1e9", "robots.leader.body.wheel_radius_m", "at most 0.5 m"),
        ("robots.leader.body.wheel_radius_m=1e308", "robots.leader.body.wheel_radius_m", "got 1e308"),
        ("experiment.dt_s=5e-324", "experiment.dt_s", "at least 1e-4 s"),
        ("experiment.duration_s=1e308", "experiment.duration_s", "at most 1e6 s"),
    ];
    for (set, field, part) in cases {
        let e = err(BASE, &[set]);
        assert_eq!(e.field(), Some(field), "{set}: {e}");
        assert!(e.to_string().contains(part), "{set}: {e}");
    }
    // the step cap, under the duration's own bound
    let e = err(BASE, &["experiment.duration_s=1e6", "experiment.dt_s=1e-3"]);
    assert_eq!(e.field(), Some("experiment.duration_s"), "{e}");
    assert!(e.to_string().contains("1e9 steps") && e.to_string().contains("100000000"), "{e}");
}

/// The robot count's bound.
#[test]
fn too_many_robots_are_refused() {
    use std::fmt::Write as _;
    let mut text = String::from(
        "name = \"many\"\n[experiment]\nduration_s = 1.0\nseed = 1\n[[arena.walls]]\npoints = [[0, 0], [1, 0]]\n",
    );
    for i in 0..100_001 {
        let _ = write!(
            text,
            "[[robots]]\nname = \"r{i}\"\npose = [{}, 5, 0]\ncontroller = \"braitenberg\"\n",
            i % 1000
        );
    }
    let e = err(&text, &[]);
    assert_eq!(e.field(), Some("robots"), "{e}");
    assert!(e.to_string().contains("at most 100000 robots"), "{e}");
}
