//! The robustness oracle of issue #12 (`wallfollow_experiment::check`: no panic,
//! bounded steps, finite outputs or a clean one-line error) in CI, where the fuzzer
//! does not run (docs/fuzzing.md):
//! - every input the fuzzer found (tests/fuzz-regressions/*.toml, each with a
//!   comment header saying what it triggered) satisfies it;
//! - property tests hold it on the shipped scenarios with extreme and arbitrary
//!   values on random numeric fields, on random arenas with a few robots, and on
//!   random `--set` overrides.

use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use std::path::PathBuf;
use wallfollow_experiment::check::{EXTREMES, FUZZ_STEPS, Outcome, check_input, numeric_paths};

/// The shipped scenarios, the seed corpus of the fuzzer.
const SHIPPED: &[&str] = &[
    include_str!("../../../../scenarios/paper-fig4.toml"),
    include_str!("../../../../scenarios/paper-fig5.toml"),
    include_str!("../../../../scenarios/convoy-10.toml"),
    include_str!("../../../../scenarios/ir-leader.toml"),
    include_str!("../../../../scenarios/arenas/acute-37.toml"),
    include_str!("../../../../scenarios/arenas/acute-45.toml"),
    include_str!("../../../../scenarios/arenas/curved-room.toml"),
    include_str!("../../../../scenarios/arenas/pillars.toml"),
    include_str!("../../../../scenarios/arenas/thin-wall.toml"),
];

fn regressions() -> Vec<(PathBuf, String)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-regressions");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/fuzz-regressions exists")
        .map(|e| e.expect("readable").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("UTF-8 text");
            (p, text)
        })
        .collect()
}

/// Every input the fuzzer found holds the oracle now, and says what it was about.
#[test]
fn fuzz_regressions_hold_the_oracle() {
    let files = regressions();
    assert!(!files.is_empty(), "no regression inputs found");
    for (path, text) in &files {
        assert!(text.starts_with("# "), "{}: starts with a comment saying what it triggered", path.display());
        if let Err(e) = oracle(text) {
            panic!("{}: {e}", path.display());
        }
    }
}

/// The shipped scenarios run (the oracle's clean path is exercised, not only its
/// rejections).
#[test]
fn shipped_scenarios_run_within_the_budget() {
    for text in SHIPPED {
        match check_input(text, FUZZ_STEPS) {
            Ok(Outcome::Ran { steps, .. }) => assert_eq!(steps, FUZZ_STEPS),
            other => panic!("{other:?}"),
        }
    }
}

/// A value for a numeric field: one of the extremes, any float, any integer, or an
/// everyday value times a power of ten (often a small one, so that many inputs
/// pass validation and run).
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => (0..EXTREMES.len()).prop_map(|i| EXTREMES[i].to_owned()),
        1 => any::<f64>().prop_map(float),
        1 => any::<i64>().prop_map(|v| v.to_string()),
        2 => (-16i32..=16, -40i32..=40).prop_map(|(m, e)| float(f64::from(m) / 8.0 * 10f64.powi(e))),
        // near everyday sizes: mostly inside the bounds, so the run is reached
        4 => (-4i32..=16, -4i32..=3).prop_map(|(m, e)| float(f64::from(m) / 8.0 * 10f64.powi(e))),
    ]
}

fn float(v: f64) -> String {
    match v {
        v if v.is_nan() => "nan".to_owned(),
        v if v == f64::INFINITY => "inf".to_owned(),
        v if v == f64::NEG_INFINITY => "-inf".to_owned(),
        v => format!("{v:?}"),
    }
}

/// `base` with `edits` (indices into its numeric fields, values) as `#set` lines;
/// a wall point gets both values, as `[x, y]`.
fn mutated(base: &str, edits: &[(usize, String, String)]) -> String {
    let paths = numeric_paths(base);
    let mut text = base.to_owned();
    for (i, v, w) in edits {
        let path = &paths[i % paths.len()];
        if path.contains(".points.") {
            text.push_str(&format!("#set {path}=[{v}, {w}]\n"));
        } else {
            text.push_str(&format!("#set {path}={v}\n"));
        }
    }
    text
}

/// 0 to `n` edits for [`mutated`].
fn edits(n: usize) -> impl Strategy<Value = Vec<(usize, String, String)>> {
    prop::collection::vec((any::<usize>(), value(), value()), 0..=n)
}

/// A random room: a closed polygon round the origin (star-shaped, 3 to 8 corners,
/// radius from centimetres to kilometres), with robots near its centre.
fn arena() -> impl Strategy<Value = String> {
    let corners = prop::collection::vec(0.2..1.0f64, 3..=8);
    let robots = prop::collection::vec(((-0.3..0.3f64, -0.3..0.3f64, -4.0..4.0f64), 0..3u8), 1..=4);
    (corners, prop_oneof![Just(1.0), 0.01..100.0f64, Just(1e4)], robots, any::<u64>()).prop_map(
        |(radii, scale, robots, seed)| {
            let n = radii.len();
            let points: Vec<String> = radii
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    let a = std::f64::consts::TAU * i as f64 / n as f64;
                    format!("[{:?}, {:?}]", scale * r * a.cos(), scale * r * a.sin())
                })
                .collect();
            let mut text = format!(
                "name = \"random\"\n\n[experiment]\nduration_s = 1.0\nseed = {}\n\n[[arena.walls]]\npoints = [{}]\nclosed = true\n",
                seed >> 1,
                points.join(", ")
            );
            for (i, ((x, y, th), kind)) in robots.iter().enumerate() {
                let controller = ["wall_follow", "track", "braitenberg"][*kind as usize];
                text.push_str(&format!(
                    "\n[[robots]]\nname = \"r{i}\"\npose = [{:?}, {:?}, {th:?}]\ncontroller = \"{controller}\"\n",
                    x * scale,
                    y * scale
                ));
                if *kind == 1 {
                    // a follower of the robot before it (or of the next one, for the first)
                    let target = if i == 0 { 1 } else { i - 1 };
                    text.push_str(&format!("\n[robots.track]\ntarget = \"r{target}\"\n"));
                }
            }
            text
        },
    )
}

/// A `--set` argument: a numeric or other path of the scenario (or a made-up one)
/// and a value (an extreme, a number, or random text).
fn set_arg(paths: Vec<String>) -> impl Strategy<Value = String> {
    let n = paths.len();
    let path = prop_oneof![
        4 => (0..n).prop_map(move |i| paths[i].clone()),
        1 => "[a-z_]{1,8}(\\.[a-z0-9_]{1,8}){0,3}",
        1 => prop::sample::select(vec![
            "robots.leader.pose", "robots.leader.controller", "arena.walls", "arena.walls.0.points",
            "robots.follower.track.target", "media.rab.range_noise", "name", "experiment",
        ]).prop_map(str::to_owned),
    ];
    let value = prop_oneof![
        4 => value(),
        1 => "[ -~]{0,12}",
        1 => prop::sample::select(vec![
            "\"measured\\n\"", "[[0.0, 0.0], [1e19, 0.0]]", "[1, 1e9]", "\"leader\"", "\"follower\"",
            "\"none\"", "\"gated\"", "\"path\"", "{ x = 1 }",
        ]).prop_map(str::to_owned),
    ];
    (path, value).prop_map(|(p, v)| format!("{p}={v}"))
}

/// [`check_input`] on a thread of its own, failing if it takes more than 20 s (a
/// hang): CI must fail on a hang, not wait for it.
fn oracle(text: &str) -> Result<(), String> {
    let (tx, rx) = std::sync::mpsc::channel();
    let owned = text.to_owned();
    let worker = std::thread::spawn(move || {
        let r = check_input(&owned, FUZZ_STEPS).map(|_| ()).map_err(|v| v.to_string());
        let _ = tx.send(r);
    });
    match rx.recv_timeout(std::time::Duration::from_secs(20)) {
        Ok(r) => r,
        // the sender is gone without a result: the worker panicked; show its panic
        Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => match worker.join() {
            Err(p) => Err(format!(
                "panicked: {}",
                p.downcast_ref::<String>()
                    .map(String::as_str)
                    .or(p.downcast_ref::<&str>().copied())
                    .unwrap_or("?")
            )),
            Ok(()) => Err("worker ended without a result".to_owned()),
        },
        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => Err("hang: no result after 20 s".to_owned()),
    }
}

/// Scenario texts: a shipped scenario with extreme or arbitrary values on up to 4
/// of its numeric fields.
fn extreme_scenario() -> impl Strategy<Value = String> {
    (0..SHIPPED.len(), edits(4)).prop_map(|(base, edits)| mutated(SHIPPED[base], &edits))
}

/// Scenario texts: a random room with robots, and 0 to 2 extreme values.
fn arena_scenario() -> impl Strategy<Value = String> {
    (arena(), edits(2)).prop_map(|(text, edits)| mutated(&text, &edits))
}

/// Scenario texts: paper-fig5 with 1 to 3 random `--set` arguments.
fn overridden_scenario() -> impl Strategy<Value = String> {
    prop::collection::vec(set_arg(numeric_paths(SHIPPED[1])), 1..=3).prop_map(|args| {
        let mut text = SHIPPED[1].to_owned();
        for a in &args {
            text.push_str(&format!("#set {a}\n"));
        }
        text
    })
}

/// The generators reach the run, not only the validator's rejections: of 200
/// inputs of each, a share is accepted and runs (so the property tests check
/// finite outputs, not only clean errors). Prints the shares.
#[test]
fn generators_reach_the_run() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let count = |strategy: BoxedStrategy<String>, name: &str, at_least: usize| {
        let mut runner = TestRunner::deterministic();
        let (mut ran, mut rejected, mut failed) = (0, 0, 0);
        for _ in 0..200 {
            let text = strategy.new_tree(&mut runner).expect("generates").current();
            match check_input(&text, 2) {
                Ok(Outcome::Ran { .. }) => ran += 1,
                Ok(Outcome::Rejected(_)) => rejected += 1,
                Ok(Outcome::Failed(_)) => failed += 1,
                Err(v) => panic!("{v}\n{text}"),
            }
        }
        println!("{name}: {ran} ran, {rejected} rejected, {failed} failed of 200");
        assert!(ran >= at_least, "{name}: only {ran} of 200 inputs ran");
    };
    // measured: 59, 44 and 13 of 200 (most random overrides are malformed on purpose)
    count(extreme_scenario().boxed(), "extreme values", 30);
    count(arena_scenario().boxed(), "random arenas", 20);
    count(overridden_scenario().boxed(), "random overrides", 6);
}

proptest! {
    #![proptest_config(ProptestConfig {
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("proptest-regressions"))),
        max_shrink_iters: 256,
        ..ProptestConfig::with_cases(256)
    })]

    /// The shipped scenarios with extreme or arbitrary values on random numeric fields.
    #[test]
    fn extreme_values_on_shipped_scenarios(text in extreme_scenario()) {
        let r = oracle(&text);
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
    }

    /// Random rooms with 1 to 4 robots of every kind, some with extreme values too.
    #[test]
    fn random_arenas(text in arena_scenario()) {
        let r = oracle(&text);
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
    }

    /// Random `--set` arguments (well-formed or not) on paper-fig5.
    #[test]
    fn random_overrides(text in overridden_scenario()) {
        let r = oracle(&text);
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
    }
}
