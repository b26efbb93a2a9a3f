//! `wallfollow view`: a run's replay page and a sweep's index page, and every
//! bad input as exit 2 with one line naming the file (and line).

use crate::common::{TempDir, assert_success, read_string, run_ok, shipped, stderr, stdout, wallfollow};
use std::path::Path;

#[track_caller]
fn assert_bad(args: &[&str], needles: &[&str]) {
    let o = wallfollow(args);
    let err = stderr(&o);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{args:?}: expected exit 2, got {:?}\nstderr: {err}",
        o.status.code()
    );
    assert_eq!(err.trim_end().lines().count(), 1, "one line expected: {err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} missing from: {err}");
    }
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

#[test]
fn a_run_gets_one_self_contained_replay_page() {
    let tmp = TempDir::new("view-run");
    let out = tmp.join("fig5");
    run_ok(&shipped("paper-fig5.toml"), &out, &["--set", "experiment.duration_s=3", "--no-plots"]);
    let o = wallfollow(["view", &s(&out)]);
    assert_success(&o, "view");
    assert!(stdout(&o).contains("replay.html"), "{}", stdout(&o));
    let html = read_string(&out.join("replay.html"));
    assert!(html.starts_with("<!DOCTYPE html>"));
    // self-contained: no address of anything outside the file, no external script or style
    for needle in ["http://", "https://", "src=", "href=", "@import", "url("] {
        assert!(!html.contains(needle), "the page refers to something outside it: {needle}");
    }
    assert!(html.contains("default-src 'none'"), "the page forbids loading anything");
    // the run's identity and the embedded code are there, the markers filled
    assert!(html.contains("\"scenario\":\"paper-fig5\""));
    assert!(html.contains("window.wallfollowReplay") && html.contains("function base64ToBytes"));
    assert!(!html.contains("{{") && !html.contains("/*{{"), "every marker filled");
    // --out elsewhere
    let other = tmp.join("elsewhere/page.html");
    std::fs::create_dir_all(other.parent().unwrap()).unwrap();
    assert_success(&wallfollow(["view", &s(&out), "--out", &s(&other)]), "view --out");
    assert_eq!(read_string(&other), html, "the page depends only on the run");
}

#[test]
fn bad_run_directories_exit_2_naming_the_file() {
    let tmp = TempDir::new("view-bad");
    let missing = tmp.join("nope");
    assert_bad(&["view", &s(&missing)], &[&s(&missing), "no such directory"]);
    let empty = tmp.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    assert_bad(&["view", &s(&empty)], &[&s(&empty), "not a run directory"]);

    let run = tmp.join("run");
    run_ok(&shipped("paper-fig4.toml"), &run, &["--set", "experiment.duration_s=0.5", "--no-plots"]);
    let traj = std::fs::read_to_string(run.join("trajectory.csv")).unwrap();
    let mut lines: Vec<&str> = traj.lines().collect();
    let bad = lines[2].replacen(",leader,", ",leader,x1,", 1);
    lines[2] = &bad;
    std::fs::write(run.join("trajectory.csv"), lines.join("\n") + "\n").unwrap();
    let f = s(&run.join("trajectory.csv"));
    assert_bad(&["view", &s(&run)], &[&format!("{f}:3:"), "fields where the header has"]);
    std::fs::write(run.join("trajectory.csv"), traj.replacen(",leader,", ",leader-x,", 1)).unwrap();
    assert_bad(&["view", &s(&run)], &[&format!("{f}:2:"), "robot \"leader-x\""]);
    std::fs::write(run.join("trajectory.csv"), &traj).unwrap();
    let det = s(&run.join("detections.csv"));
    std::fs::write(run.join("detections.csv"), "t,robot,index\n").unwrap();
    assert_bad(&["view", &s(&run)], &[&format!("{det}:1:"), "no column \"sender\""]);
    std::fs::remove_file(run.join("detections.csv")).unwrap();
    std::fs::write(run.join("world.json"), "{\"format\": 1,").unwrap();
    assert_bad(&["view", &s(&run)], &[&s(&run.join("world.json"))]);
    std::fs::remove_file(run.join("world.json")).unwrap();
    assert_bad(&["view", &s(&run)], &[&s(&run.join("world.json")), "missing"]);
    assert!(!run.join("replay.html").exists(), "nothing written");
}

#[test]
fn a_sweep_gets_an_index_of_its_runs_replays() {
    let tmp = TempDir::new("view-sweep");
    let spec = tmp.write(
        "spec.toml",
        &format!(
            "base = {:?}\nseeds = [1, 2]\n[set]\n\"experiment.duration_s\" = 1.0\n[grid]\n\"robots.leader.wall_follow.distance_m\" = [0.05, 0.06]\n",
            s(&shipped("paper-fig4.toml"))
        ),
    );
    let plain = tmp.join("plain");
    assert_success(&wallfollow(["sweep", &s(&spec), "--out", &s(&plain), "--jobs", "1"]), "sweep");
    assert_bad(&["view", &s(&plain)], &[&s(&plain.join("runs")), "--keep-runs"]);

    let out = tmp.join("kept");
    assert_success(
        &wallfollow(["sweep", &s(&spec), "--out", &s(&out), "--jobs", "1", "--keep-runs"]),
        "sweep",
    );
    let o = wallfollow(["view", &s(&out)]);
    assert_success(&o, "view SWEEP");
    assert!(stdout(&o).contains("4 runs, 4 replays"), "{}", stdout(&o));
    let index = read_string(&out.join("index.html"));
    for id in ["0000", "0001", "0002", "0003"] {
        assert!(out.join("runs").join(id).join("replay.html").is_file(), "runs/{id}/replay.html");
        assert!(index.contains(&format!("\"runs/{id}/replay.html\"")), "a link to run {id}");
    }
    assert!(
        index.contains("\"params\":[\"robots.leader.wall_follow.distance_m\"]"),
        "the grid parameter filters"
    );
    assert!(index.contains("function sortRows") && !index.contains("http://") && !index.contains("https://"));

    // a malformed results.csv names its line
    let results = out.join("results.csv");
    let text = read_string(&results);
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    lines[3].push_str(",extra");
    std::fs::write(&results, lines.join("\n") + "\n").unwrap();
    assert_bad(&["view", &s(&out)], &[&format!("{}:4:", s(&results)), "fields where the header has"]);
}
