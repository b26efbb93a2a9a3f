//! A successful run writes the seven outputs, in the documented formats, and
//! nothing else.

use crate::common::{OUTPUTS, TempDir, read, read_string, run_ok, shipped, snapshot, stdout};

const LEADER_METRICS: [&str; 7] = [
    "contacts",
    "min_clearance_m",
    "laps",
    "wall_distance_error_rms_m",
    "wall_distance_error_max_m",
    "straight_wall_distance_error_rms_m",
    "zigzag_rms_m",
];

#[test]
fn fig4_run_writes_the_seven_outputs() {
    let tmp = TempDir::new("fig4");
    let out = tmp.join("out/nested");
    let o = run_ok(&shipped("paper-fig4.toml"), &out, &["--set", "experiment.duration_s=5"]);
    assert!(stdout(&o).contains("summary.json"), "stdout: {}", stdout(&o));

    // Exactly the seven files: no staging directory or other leftovers.
    let files = snapshot(&out);
    let mut expected: Vec<String> = OUTPUTS.iter().map(|s| s.to_string()).collect();
    expected.sort();
    assert_eq!(crate::common::names(&files), expected);
    for f in OUTPUTS {
        assert!(!read(&out.join(f)).is_empty(), "{f} is empty");
    }

    // summary.json
    let summary: serde_json::Value =
        serde_json::from_str(&read_string(&out.join("summary.json"))).expect("summary.json is not JSON");
    assert_eq!(summary["scenario"], "paper-fig4");
    assert_eq!(summary["duration_s"].as_f64(), Some(5.0));
    assert_eq!(summary["seed"].as_u64(), Some(7));
    let leader = summary["robots"]["leader"].as_object().expect("robots.leader is not an object");
    for k in LEADER_METRICS {
        let v = leader.get(k).unwrap_or_else(|| panic!("robots.leader has no {k}: {leader:?}"));
        let x = v.as_f64().unwrap_or_else(|| panic!("robots.leader.{k} is not a number: {v}"));
        assert!(x.is_finite() && x >= 0.0, "robots.leader.{k} = {x}");
    }
    assert!(leader["contacts"].is_u64(), "contacts is a count: {}", leader["contacts"]);

    // trajectory.csv: header, one row per step, all rows as wide as the header.
    let mut traj = csv::Reader::from_path(out.join("trajectory.csv")).expect("trajectory.csv");
    let header: Vec<String> =
        traj.headers().expect("trajectory.csv header").iter().map(String::from).collect();
    assert_eq!(&header[..5], ["t", "robot", "x", "y", "theta"], "trajectory.csv header");
    let steps = summary["steps"].as_u64().expect("steps");
    assert_eq!(steps, (5.0_f64 / 0.032).round() as u64);
    let rows: Vec<csv::StringRecord> =
        traj.records().collect::<Result<_, _>>().expect("trajectory.csv rows as wide as the header");
    assert_eq!(rows.len() as u64, steps, "one row per step for the one robot");
    let mut last_t = 0.0;
    for r in &rows {
        assert_eq!(r.len(), header.len(), "row {r:?}");
        assert_eq!(&r[1], "leader");
        let t: f64 = r[0].parse().unwrap();
        assert!(t > last_t, "time must increase: {t} after {last_t}");
        last_t = t;
        for v in r.iter().skip(2).take(3) {
            assert!(v.parse::<f64>().is_ok_and(f64::is_finite), "row {r:?}");
        }
    }

    // ir.csv: one row per trajectory row, the largest of its eight values ir_max.
    let mut ir = csv::Reader::from_path(out.join("ir.csv")).expect("ir.csv");
    let ir_header: Vec<String> = ir.headers().expect("ir.csv header").iter().map(String::from).collect();
    assert_eq!(ir_header, ["t", "robot", "ir0", "ir1", "ir2", "ir3", "ir4", "ir5", "ir6", "ir7"]);
    let ir_rows: Vec<csv::StringRecord> = ir.records().collect::<Result<_, _>>().expect("ir.csv rows");
    assert_eq!(ir_rows.len(), rows.len(), "one ir.csv row per trajectory row");
    let ir_max = header.iter().position(|h| h == "ir_max").expect("ir_max column");
    for (i, r) in ir_rows.iter().zip(&rows) {
        assert_eq!((&i[0], &i[1]), (&r[0], &r[1]), "same time and robot");
        let max = i.iter().skip(2).map(|v| v.parse::<u16>().expect("raw IR value")).max();
        assert_eq!(max.map(|m| m.to_string()).as_deref(), Some(&r[ir_max]), "{i:?} against {r:?}");
    }

    // world.json: the scenario resolved for readers of the directory.
    let world: serde_json::Value =
        serde_json::from_str(&read_string(&out.join("world.json"))).expect("world.json is not JSON");
    assert_eq!(world["scenario"], "paper-fig4");
    assert_eq!(world["source"], "simulation");
    assert_eq!(world["robots"][0]["name"], "leader");
    assert!(world["walls"][0]["segments"].as_array().is_some_and(|s| !s.is_empty()), "{world}");

    // detections.csv has a header; plots have their formats' signatures.
    let det = read_string(&out.join("detections.csv"));
    assert!(det.starts_with("t,robot,"), "detections.csv header: {:?}", det.lines().next());
    let svg = read_string(&out.join("trajectory.svg"));
    assert!(svg.contains("<svg") && svg.trim_end().ends_with("</svg>"), "trajectory.svg is not SVG");
    assert_eq!(&read(&out.join("trajectory.png"))[..8], b"\x89PNG\r\n\x1a\n", "trajectory.png is not PNG");
}

#[test]
fn no_plots_and_no_logs_skip_their_files() {
    let tmp = TempDir::new("skip");
    let fig4 = shipped("paper-fig4.toml");
    let a = tmp.join("a");
    run_ok(&fig4, &a, &["--set", "experiment.duration_s=1", "--no-plots"]);
    let got: Vec<String> = crate::common::names(&snapshot(&a));
    assert_eq!(got, ["detections.csv", "ir.csv", "summary.json", "trajectory.csv", "world.json"]);
    let b = tmp.join("b");
    run_ok(&fig4, &b, &["--set", "experiment.duration_s=1", "--no-logs", "--no-plots"]);
    assert_eq!(crate::common::names(&snapshot(&b)), ["summary.json", "world.json"]);
    assert_eq!(read(&a.join("summary.json")), read(&b.join("summary.json")), "logs do not change metrics");
}

/// A failing run into a directory with an earlier run's outputs leaves them
/// byte for byte as they were.
#[test]
fn invalid_set_keeps_earlier_outputs() {
    let tmp = TempDir::new("keep");
    let fig5 = shipped("paper-fig5.toml");
    let out = tmp.join("out");
    run_ok(&fig5, &out, &["--set", "experiment.duration_s=2"]);
    let before = snapshot(&out);
    assert_eq!(before.len(), OUTPUTS.len());
    let bad: [&[&str]; 5] = [
        &["--set", "experiment.duration_s=abc"],
        &["--set", "robots.nobody.pose.0=1"],
        &["--set", "robots.follower.track.distance_m=-1"],
        &["--set", "experiment.duration_s=2", "--set", "robots.leader.wall_follow.side=up"],
        &["--set", "no-equals-sign"],
    ];
    for extra in bad {
        let mut args = vec!["run".as_ref(), fig5.as_os_str(), "--out".as_ref(), out.as_os_str()];
        args.extend(extra.iter().map(std::ffi::OsStr::new));
        let o = crate::common::wallfollow(&args);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", crate::common::stderr(&o));
        assert!(snapshot(&out) == before, "{extra:?} changed {}", out.display());
    }
}
