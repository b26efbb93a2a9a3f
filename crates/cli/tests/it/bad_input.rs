//! Bad input: every problem exits with code 2, prints one line on stderr that
//! starts with the file name, points at the line (or the `--set`) responsible and
//! names the field or robot, and writes nothing to the output directory.

use crate::common::{OUTPUTS, TempDir, names, run_ok, snapshot, stderr, stdout, wallfollow};
use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// A valid scenario: a leader following the walls and a follower tracking it.
const BASE: &str = r#"# integration-test scenario
name = "it-base"

[experiment]
duration_s = 2.0
seed = 3

[[arena.walls]]
points = [[0.0, 0.0], [1.2, 0.0], [1.2, 0.9], [0.0, 0.9]]
closed = true

[[robots]]
name = "leader"
pose = [0.30, 0.075, 0.0]
controller = "wall_follow"

[robots.wall_follow]
side = "right"
distance_m = 0.05

[[robots]]
name = "follower"
pose = [0.15, 0.075, 0.0]
controller = "track"

[robots.track]
target = "leader"
distance_m = 0.10
ir_threshold = 150
mirror_filter = "farther"
"#;

/// BASE with the single occurrence of `from` replaced by `to`.
fn edit(from: &str, to: &str) -> String {
    edit_text(BASE, from, to)
}

fn edit_text(text: &str, from: &str, to: &str) -> String {
    assert_eq!(text.matches(from).count(), 1, "{from:?} must occur exactly once in the scenario");
    text.replacen(from, to, 1)
}

/// 1-based number of the one line of `text` that contains `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    let lines: Vec<usize> =
        text.lines().enumerate().filter(|(_, l)| l.contains(needle)).map(|(i, _)| i + 1).collect();
    assert_eq!(lines.len(), 1, "{needle:?} must be on exactly one line of the scenario");
    lines[0]
}

/// Where the error must point.
enum At {
    /// The line of the file that contains this text.
    Line(&'static str),
    /// The `--set` override written so.
    Set(&'static str),
    /// Nowhere in particular: right after the file name comes `: `.
    Nowhere,
}

struct Case {
    /// Also the scenario's file name.
    slug: &'static str,
    /// The scenario text; `None`: the file does not exist.
    text: Option<String>,
    sets: Vec<&'static str>,
    at: At,
    /// Must appear in the message: the field, the robot, the value...
    mentions: Vec<&'static str>,
}

fn case(slug: &'static str, text: String, at: At, mentions: &[&'static str]) -> Case {
    Case { slug, text: Some(text), sets: Vec::new(), at, mentions: mentions.to_vec() }
}

fn set_case(slug: &'static str, set: &'static str, at: At, mentions: &[&'static str]) -> Case {
    Case { slug, text: Some(BASE.to_owned()), sets: vec![set], at, mentions: mentions.to_vec() }
}

/// Runs `args` and checks the one-line input error; returns the line.
fn expect_input_error(args: &[OsString], file: &Path, c: &Case, problems: &mut Vec<String>) -> String {
    let o = wallfollow(args);
    let err = stderr(&o);
    let mut fail = |why: String| problems.push(format!("[{}] {args:?}: {why}\nstderr: {err:?}", c.slug));
    if o.status.code() != Some(2) {
        fail(format!("exit code {:?}, expected 2", o.status.code()));
    }
    if !o.stdout.is_empty() {
        fail(format!("stdout is not empty: {:?}", stdout(&o)));
    }
    if !err.ends_with('\n') || err.trim_end_matches('\n').contains('\n') || err.contains('\r') {
        fail("stderr is not exactly one line".to_owned());
    }
    let line = err.trim_end().to_owned();
    let prefix = format!("error: {}", file.display());
    match line.strip_prefix(&prefix) {
        None => fail(format!("the message does not start with {prefix:?}")),
        Some(rest) => match &c.at {
            At::Line(needle) => {
                let n = line_of(c.text.as_deref().unwrap_or_default(), needle);
                if !rest.starts_with(&format!(":{n}:")) {
                    fail(format!("expected line {n} (the line with {needle:?}) right after the file name"));
                }
            }
            At::Set(set) => {
                if !rest.starts_with(&format!(": --set {set}")) {
                    fail(format!(
                        "expected `: --set {set}` right after the file name (not a line of the file)"
                    ));
                }
            }
            At::Nowhere => {
                if !rest.starts_with(": ") {
                    fail("expected no line number after the file name".to_owned());
                }
            }
        },
    }
    for m in &c.mentions {
        if !line.contains(m) {
            fail(format!("the message does not mention {m:?}"));
        }
    }
    line
}

/// Runs every case as `run` into a missing directory, as `run` into a directory
/// holding an earlier run's outputs, and as `validate`; collects every problem.
fn check_all(tag: &str, cases: &[Case]) {
    let tmp = TempDir::new(tag);
    let earlier = tmp.join("earlier");
    let base = tmp.write("base.toml", BASE);
    run_ok(&base, &earlier, &["--set", "experiment.duration_s=0.5"]);
    let before = snapshot(&earlier);
    let mut expected: Vec<String> = OUTPUTS.iter().map(|s| s.to_string()).collect();
    expected.sort();
    assert_eq!(names(&before), expected, "the earlier run's outputs");

    let mut problems = Vec::new();
    for c in cases {
        let file: PathBuf = match &c.text {
            Some(text) => tmp.write(&format!("{}.toml", c.slug), text),
            None => tmp.join(format!("{}.toml", c.slug)),
        };
        let missing = tmp.join(format!("out-{}", c.slug));
        let args = |command: &str, out: Option<&Path>| {
            let mut v: Vec<OsString> = vec![command.into(), file.clone().into()];
            if let Some(out) = out {
                v.extend(["--out".into(), out.into()]);
            }
            v.extend(c.sets.iter().flat_map(|s| ["--set".into(), OsString::from(s)]));
            v
        };

        let run_line = expect_input_error(&args("run", Some(&missing)), &file, c, &mut problems);
        if missing.exists() {
            problems.push(format!("[{}] run created {}", c.slug, missing.display()));
        }

        expect_input_error(&args("run", Some(&earlier)), &file, c, &mut problems);
        let after = snapshot(&earlier);
        if after != before {
            problems.push(format!(
                "[{}] run changed the earlier outputs in {}: {:?} -> {:?}",
                c.slug,
                earlier.display(),
                names(&before),
                names(&after)
            ));
        }

        let validate_line = expect_input_error(&args("validate", None), &file, c, &mut problems);
        if validate_line != run_line {
            problems.push(format!("[{}] validate says {validate_line:?} but run says {run_line:?}", c.slug));
        }
    }
    assert!(problems.is_empty(), "{} problem(s):\n{}", problems.len(), problems.join("\n\n"));
}

#[test]
fn syntax_errors() {
    check_all(
        "syntax",
        &[
            case("syntax-bool", edit("closed = true", "closed = tru"), At::Line("closed = tru"), &["TOML"]),
            case(
                "syntax-string",
                edit("name = \"follower\"", "name = \"follower"),
                At::Line("name = \"follower"),
                &["TOML"],
            ),
            case(
                "syntax-duplicate-key",
                edit("seed = 3\n", "seed = 3\nseed = 4\n"),
                At::Line("seed = 4"),
                &["TOML"],
            ),
        ],
    );
}

#[test]
fn unknown_keys() {
    check_all(
        "unknown",
        &[
            case(
                "typo-top-level",
                edit("name = \"it-base\"\n", "name = \"it-base\"\ndescripton = \"typo\"\n"),
                At::Line("descripton"),
                &["descripton"],
            ),
            case("typo-table", edit("[experiment]", "[experimnt]"), At::Line("[experimnt]"), &["experimnt"]),
            case(
                "typo-wall-follow",
                edit("distance_m = 0.05", "distanse_m = 0.05"),
                At::Line("distanse_m"),
                &["robots.leader.wall_follow.distanse_m"],
            ),
            case(
                "typo-track",
                edit("mirror_filter = ", "mirror_filtr = "),
                At::Line("mirror_filtr"),
                &["robots.follower.track.mirror_filtr"],
            ),
        ],
    );
}

#[test]
fn wrong_types_and_missing_fields() {
    check_all(
        "types",
        &[
            case(
                "type-duration-string",
                edit("duration_s = 2.0", "duration_s = \"2\""),
                At::Line("duration_s"),
                &["experiment.duration_s"],
            ),
            case(
                "type-seed-string",
                edit("seed = 3", "seed = \"three\""),
                At::Line("seed ="),
                &["experiment.seed"],
            ),
            case(
                "type-pose-element",
                edit("pose = [0.15, 0.075, 0.0]", "pose = [0.15, \"y\", 0.0]"),
                At::Line("\"y\""),
                &["robots.follower.pose"],
            ),
            case(
                "type-closed",
                edit("closed = true", "closed = 1"),
                At::Line("closed = 1"),
                &["arena.walls[0].closed"],
            ),
            case("missing-seed", edit("seed = 3\n", ""), At::Line("[experiment]"), &["experiment.seed"]),
        ],
    );
}

#[test]
fn bad_durations() {
    check_all(
        "durations",
        &[
            case(
                "duration-nan",
                edit("duration_s = 2.0", "duration_s = nan"),
                At::Line("duration_s"),
                &["experiment.duration_s", "NaN"],
            ),
            case(
                "duration-negative",
                edit("duration_s = 2.0", "duration_s = -1.0"),
                At::Line("duration_s"),
                &["experiment.duration_s", "-1"],
            ),
            case(
                "duration-zero",
                edit("duration_s = 2.0", "duration_s = 0.0"),
                At::Line("duration_s"),
                &["experiment.duration_s"],
            ),
            case(
                "duration-inf",
                edit("duration_s = 2.0", "duration_s = inf"),
                At::Line("duration_s"),
                &["experiment.duration_s"],
            ),
        ],
    );
}

#[test]
fn overlaps() {
    check_all(
        "overlaps",
        &[
            case(
                "overlap-wall",
                edit("pose = [0.30, 0.075, 0.0]", "pose = [0.30, 0.02, 0.0]"),
                At::Line("pose = [0.30, 0.02, 0.0]"),
                &["robots.leader.pose", "\"leader\"", "wall"],
            ),
            case(
                "overlap-robots",
                edit("pose = [0.15, 0.075, 0.0]", "pose = [0.28, 0.075, 0.0]"),
                At::Line("pose = [0.28, 0.075, 0.0]"),
                &["robots.follower.pose", "\"follower\"", "\"leader\""],
            ),
        ],
    );
}

#[test]
fn missing_file_and_empty_arena() {
    let walls = "[[arena.walls]]\npoints = [[0.0, 0.0], [1.2, 0.0], [1.2, 0.9], [0.0, 0.9]]\nclosed = true\n";
    check_all(
        "arena",
        &[
            Case {
                slug: "does-not-exist",
                text: None,
                sets: Vec::new(),
                at: At::Nowhere,
                mentions: vec!["cannot read"],
            },
            case(
                "arena-empty",
                edit(walls, "[arena]\nwalls = []\n"),
                At::Line("walls = []"),
                &["arena.walls"],
            ),
            case("arena-absent", edit(walls, ""), At::Nowhere, &["arena.walls"]),
        ],
    );
}

#[test]
fn bad_controllers_and_targets() {
    let leader_tables =
        "controller = \"wall_follow\"\n\n[robots.wall_follow]\nside = \"right\"\ndistance_m = 0.05\n";
    let cycle = edit(leader_tables, "controller = \"track\"\n\n[robots.track]\ntarget = \"follower\"\n");
    check_all(
        "controllers",
        &[
            case(
                "controller-unknown",
                edit("controller = \"wall_follow\"", "controller = \"wal_follow\""),
                At::Line("wal_follow"),
                &["robots.leader.controller", "wal_follow"],
            ),
            case(
                "target-unknown",
                edit("target = \"leader\"", "target = \"leadr\""),
                At::Line("leadr"),
                &["robots.follower.track.target", "leadr"],
            ),
            case(
                "target-self",
                edit("target = \"leader\"", "target = \"follower\""),
                At::Line("target = \"follower\""),
                &["robots.follower.track.target", "itself"],
            ),
            case(
                "target-cycle",
                cycle,
                At::Line("target = \"follower\""),
                &["robots.leader.track.target", "cycle", "leader -> follower -> leader"],
            ),
        ],
    );
}

#[test]
fn bad_wall_follow_sensing() {
    check_all(
        "sensing",
        &[
            case(
                "sensing-unknown",
                edit(
                    "distance_m = 0.05\n\n[[robots]]",
                    "distance_m = 0.05\nsensing = \"sonar\"\n\n[[robots]]",
                ),
                At::Line("sonar"),
                &["robots.leader.wall_follow.sensing", "sonar", "\"rab\", \"ir\""],
            ),
            case(
                "sensing-ir-beyond-range",
                edit("distance_m = 0.05\n\n[[robots]]", "distance_m = 0.05\nsensing = \"ir\"\n\n[[robots]]"),
                At::Line("distance_m = 0.05"),
                &[
                    "robots.leader.wall_follow.distance_m",
                    "beyond the IR",
                    "usable: 0 < distance_m <= 0.047 m",
                ],
            ),
            set_case(
                "sensing-ir-set",
                "robots.leader.wall_follow.sensing=\"ir\"",
                At::Line("distance_m = 0.05"),
                &["robots.leader.wall_follow.distance_m", "beyond the IR"],
            ),
        ],
    );
}

#[test]
fn bad_track_parameters() {
    check_all(
        "track",
        &[
            case(
                "d-zero",
                edit("distance_m = 0.10", "distance_m = 0.000"),
                At::Line("distance_m = 0.000"),
                &["robots.follower.track.distance_m"],
            ),
            case(
                "d-negative",
                edit("distance_m = 0.10", "distance_m = -0.1"),
                At::Line("distance_m = -0.1"),
                &["robots.follower.track.distance_m"],
            ),
            case(
                "ir-too-high",
                edit("ir_threshold = 150", "ir_threshold = 5000"),
                At::Line("ir_threshold"),
                &["robots.follower.track.ir_threshold", "5000"],
            ),
            case(
                "ir-negative",
                edit("ir_threshold = 150", "ir_threshold = -1"),
                At::Line("ir_threshold"),
                &["robots.follower.track.ir_threshold", "-1"],
            ),
            case(
                "ir-fraction",
                edit("ir_threshold = 150", "ir_threshold = 150.5"),
                At::Line("ir_threshold"),
                &["robots.follower.track.ir_threshold", "150.5"],
            ),
        ],
    );
}

#[test]
fn bad_overrides() {
    check_all(
        "overrides",
        &[
            set_case(
                "set-unknown-robot",
                "robots.nobody.pose.0=1",
                At::Set("robots.nobody.pose.0=1"),
                &["\"nobody\""],
            ),
            set_case(
                "set-wrong-type",
                "experiment.duration_s=abc",
                At::Set("experiment.duration_s=abc"),
                &["experiment.duration_s", "abc"],
            ),
            set_case(
                "set-nan",
                "experiment.duration_s=nan",
                At::Set("experiment.duration_s=nan"),
                &["experiment.duration_s", "NaN"],
            ),
            set_case(
                "set-unknown-key",
                "robots.leader.wall_follow.distanse_m=0.06",
                At::Set("robots.leader.wall_follow.distanse_m=0.06"),
                &["robots.leader.wall_follow.distanse_m"],
            ),
            set_case(
                "set-ir",
                "robots.follower.track.ir_threshold=5000",
                At::Set("robots.follower.track.ir_threshold=5000"),
                &["robots.follower.track.ir_threshold", "5000"],
            ),
            set_case(
                "set-self-target",
                "robots.follower.track.target=follower",
                At::Set("robots.follower.track.target=follower"),
                &["robots.follower.track.target", "itself"],
            ),
            set_case(
                "set-pose-into-wall",
                "robots.leader.pose=[0.30, 0.02, 0.0]",
                At::Set("robots.leader.pose=[0.30, 0.02, 0.0]"),
                &["robots.leader.pose", "wall"],
            ),
        ],
    );
}

/// `--set` without `=` is an input error like any other: exit code 2, one line
/// naming the file and the `--set`, nothing written.
#[test]
fn set_without_equals_sign() {
    check_all(
        "set-no-eq",
        &[set_case("set-no-eq", "experiment.duration_s", At::Set("experiment.duration_s"), &[])],
    );
}

/// An override of one element of a valid `pose` in the file that moves the robot
/// into a wall: the problem comes from the `--set`, not from the file's line.
#[test]
fn set_pose_element_into_wall_names_the_set() {
    check_all(
        "set-pose-elem",
        &[set_case(
            "set-pose-element",
            "robots.leader.pose.1=0.02",
            At::Set("robots.leader.pose.1=0.02"),
            &["robots.leader.pose", "wall"],
        )],
    );
}

#[test]
fn bad_board_reception_keys() {
    let with = |keys: &str| format!("{BASE}\n[media.rab]\n{keys}\n");
    check_all(
        "board",
        &[
            case(
                "board-unknown-model",
                with("reception = \"boardd\""),
                At::Line("reception = \"boardd\""),
                &["media.rab.reception", "boardd", "ideal", "board"],
            ),
            case(
                "board-key-without-board",
                with("board_lobe_exponent = 1.0"),
                At::Line("board_lobe_exponent"),
                &["media.rab.board_lobe_exponent", "needs reception"],
            ),
            case(
                "board-lobe-zero",
                with("reception = \"board\"\nboard_lobe_exponent = 0.0"),
                At::Line("board_lobe_exponent"),
                &["media.rab.board_lobe_exponent", "0"],
            ),
            case(
                "board-drift",
                with("reception = \"board\"\nboard_emit_drift = 1.5"),
                At::Line("board_emit_drift"),
                &["media.rab.board_emit_drift", "1.5"],
            ),
            case(
                "board-jitter",
                with("reception = \"board\"\nboard_emit_jitter_s = -1.0"),
                At::Line("board_emit_jitter_s"),
                &["media.rab.board_emit_jitter_s", "-1"],
            ),
            case(
                "board-period",
                with("reception = \"board\"\nboard_emit_period_s = -0.1"),
                At::Line("board_emit_period_s"),
                &["media.rab.board_emit_period_s", "-0.1"],
            ),
            case(
                "board-bits",
                with("reception = \"board\"\nboard_data_bits = 12"),
                At::Line("board_data_bits"),
                &["media.rab.board_data_bits", "8, 16, 24 or 32", "12"],
            ),
            case(
                "board-queue",
                with("reception = \"board\"\nboard_queue_len = 0"),
                At::Line("board_queue_len"),
                &["media.rab.board_queue_len", "0"],
            ),
        ],
    );
}

#[test]
fn bad_latency_and_ir_sampling() {
    let leader = |keys: &str| {
        edit("controller = \"wall_follow\"\n", &format!("controller = \"wall_follow\"\n{keys}\n"))
    };
    let ir = |keys: &str| format!("{BASE}\n[sensors.ir]\n{keys}\n");
    check_all(
        "timing",
        &[
            case(
                "latency-negative",
                leader("latency_s = -0.1"),
                At::Line("latency_s"),
                &["robots.leader.latency_s", ">= 0", "-0.1"],
            ),
            case(
                "latency-too-long",
                leader("latency_s = 2.0"),
                At::Line("latency_s"),
                &["robots.leader.latency_s", "at most 1 s", "2"],
            ),
            case(
                "latency-under-half-a-step",
                leader("latency_s = 0.01"),
                At::Line("latency_s"),
                &["robots.leader.latency_s", "half a step", "0.016", "0.01"],
            ),
            case(
                "latency-too-many-steps",
                edit("seed = 3\n", "seed = 3\ndt_s = 0.0005\n").replacen(
                    "controller = \"wall_follow\"\n",
                    "controller = \"wall_follow\"\nlatency_s = 0.9\n",
                    1,
                ),
                At::Line("latency_s"),
                &["robots.leader.latency_s", "1800 steps", "1000"],
            ),
            case(
                "latency-not-a-number",
                leader("latency_s = \"fast\""),
                At::Line("latency_s"),
                &["robots.leader.latency_s"],
            ),
            set_case(
                "latency-set",
                "robots.follower.latency_s=-1",
                At::Set("robots.follower.latency_s=-1"),
                &["robots.follower.latency_s", "-1"],
            ),
            case(
                "ir-period-negative",
                ir("sample_period_s = -0.05"),
                At::Line("sample_period_s"),
                &["sensors.ir.sample_period_s", ">= 0", "-0.05"],
            ),
            case(
                "ir-period-too-long",
                ir("sample_period_s = 20.0"),
                At::Line("sample_period_s"),
                &["sensors.ir.sample_period_s", "at most 10 s", "20"],
            ),
        ],
    );
}

#[test]
fn bad_wire_model() {
    let with = |keys: &str| format!("{BASE}\n[media]\n{keys}\n");
    check_all(
        "wire",
        &[
            case(
                "wire-unknown-model",
                with("wire = \"epuk2\""),
                At::Line("wire = \"epuk2\""),
                &["media.wire", "epuk2", "ideal", "epuck2"],
            ),
            case("wire-not-a-string", with("wire = 2"), At::Line("wire = 2"), &["media.wire", "string"]),
            set_case(
                "wire-unknown-set",
                "media.wire=\"usb\"",
                At::Set("media.wire=\"usb\""),
                &["media.wire", "usb", "epuck2"],
            ),
        ],
    );
}
