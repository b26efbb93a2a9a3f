//! `--set` and `--seed` change results; `validate` accepts the shipped scenarios.

use crate::common::{
    TempDir, assert_success, read, read_string, run_ok, shipped, stderr, stdout, wallfollow,
};

fn summary(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&read_string(&dir.join("summary.json"))).expect("summary.json is not JSON")
}

#[test]
fn wall_distance_override_changes_results() {
    let tmp = TempDir::new("r6");
    let fig4 = shipped("paper-fig4.toml");
    let (a, b) = (tmp.join("r5"), tmp.join("r6"));
    run_ok(&fig4, &a, &["--set", "experiment.duration_s=5", "--no-plots"]);
    run_ok(
        &fig4,
        &b,
        &[
            "--set",
            "experiment.duration_s=5",
            "--set",
            "robots.leader.wall_follow.distance_m=0.06",
            "--no-plots",
        ],
    );
    assert_ne!(read(&a.join("trajectory.csv")), read(&b.join("trajectory.csv")), "trajectory unchanged");
    let (sa, sb) = (summary(&a), summary(&b));
    assert_ne!(sa["robots"]["leader"], sb["robots"]["leader"], "leader metrics unchanged");
    assert_eq!(sa["duration_s"].as_f64(), Some(5.0));
}

#[test]
fn seed_changes_results() {
    let tmp = TempDir::new("seed");
    let fig5 = shipped("paper-fig5.toml");
    let (a, b) = (tmp.join("s7"), tmp.join("s8"));
    run_ok(&fig5, &a, &["--set", "experiment.duration_s=3", "--no-plots"]);
    run_ok(&fig5, &b, &["--set", "experiment.duration_s=3", "--no-plots", "--seed", "8"]);
    assert_eq!(summary(&a)["seed"].as_u64(), Some(7), "the file's seed");
    assert_eq!(summary(&b)["seed"].as_u64(), Some(8), "--seed replaces it");
    assert_ne!(read(&a.join("trajectory.csv")), read(&b.join("trajectory.csv")), "trajectory unchanged");
    assert_ne!(read(&a.join("detections.csv")), read(&b.join("detections.csv")), "detections unchanged");
}

#[test]
fn validate_accepts_shipped_scenarios() {
    for name in ["paper-fig4.toml", "paper-fig5.toml"] {
        let path = shipped(name);
        let o = wallfollow(["validate".as_ref(), path.as_os_str()]);
        assert_success(&o, name);
        let out = stdout(&o);
        assert!(out.contains(&path.display().to_string()) && out.contains("ok"), "{name}: {out}");
        assert!(stderr(&o).is_empty(), "{name}: {}", stderr(&o));
    }
}

/// Overrides apply before validation, in order: a valid `--set` repairs a bad
/// file value, and the last of two `--set`s on one field wins.
#[test]
fn overrides_apply_before_validation_and_in_order() {
    let tmp = TempDir::new("order");
    let text = read_string(&shipped("paper-fig4.toml")).replacen("duration_s = 120.0", "duration_s = nan", 1);
    assert!(text.contains("duration_s = nan"));
    let file = tmp.write("nan.toml", &text);
    let o = wallfollow([
        "validate".as_ref(),
        file.as_os_str(),
        "--set".as_ref(),
        "experiment.duration_s=1".as_ref(),
    ]);
    assert_success(&o, "a --set repairing the file");
    assert!(stdout(&o).contains("1 s"), "{}", stdout(&o));

    let out = tmp.join("out");
    run_ok(
        &file,
        &out,
        &["--set", "experiment.duration_s=abc", "--set", "experiment.duration_s=0.64", "--no-plots"],
    );
    assert_eq!(summary(&out)["steps"].as_u64(), Some(20), "the last --set wins");
}
