//! `wallfollow sweep`, `merge` and `plot`: bad input exits 2 before any run with one
//! line naming the spec and the key; failed runs exit 1 and are recorded; shards
//! merge into the results of one run; Slurm scripts.

use crate::common::{TempDir, assert_success, read_string, shipped, stderr, stdout, wallfollow};
use std::path::{Path, PathBuf};

/// A sweep of paper-fig4 with 1 s runs: 2 grid points × 2 seeds.
fn spec_text(grid: &str) -> String {
    format!(
        "base = {:?}\nseeds = [1, 2]\n[set]\n\"experiment.duration_s\" = 1.0\n[grid]\n{grid}\n",
        shipped("paper-fig4.toml").display().to_string()
    )
}

const GRID: &str = "\"robots.leader.wall_follow.distance_m\" = [0.05, 0.06]";

fn sweep(spec: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args: Vec<String> =
        vec!["sweep".into(), spec.display().to_string(), "--out".into(), out.display().to_string()];
    args.extend(extra.iter().map(|s| s.to_string()));
    wallfollow(&args)
}

/// Exit 2, one line on stderr that contains every needle, nothing written.
#[track_caller]
fn assert_bad(o: &std::process::Output, out: &Path, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "expected exit 2, got {:?}\nstderr: {err}", o.status.code());
    assert_eq!(err.trim_end().lines().count(), 1, "one line expected: {err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} missing from: {err}");
    }
    assert!(!out.exists(), "{} was written on bad input", out.display());
}

#[test]
fn bad_specs_exit_2_naming_spec_key_and_line() {
    let tmp = TempDir::new("sweep-bad");
    let out = tmp.join("out");
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "unknown path",
            spec_text("\"robots.leader.wall_follow.distanse_m\" = [0.05]"),
            vec![":6:", "grid.robots.leader.wall_follow.distanse_m = 0.05", "unknown field"],
        ),
        (
            "unknown robot",
            spec_text("\"robots.leadr.wall_follow.distance_m\" = [0.05]"),
            vec![":6:", "grid.robots.leadr.wall_follow.distance_m", "unknown robot \"leadr\""],
        ),
        (
            "empty grid",
            spec_text("\"media.rab.reflections\" = []"),
            vec![":6:", "grid.media.rab.reflections", "empty list"],
        ),
        (
            "wrong type",
            spec_text("\"media.rab.reflections\" = [true, \"yes\"]"),
            vec![":6:", "grid.media.rab.reflections = \"yes\"", "expected a boolean"],
        ),
        (
            "wrong type in set",
            spec_text(GRID).replace("= 1.0", "= \"long\""),
            vec![":4:", "set.experiment.duration_s"],
        ),
        (
            "not a list",
            spec_text("\"media.rab.reflections\" = true"),
            vec![":6:", "grid.media.rab.reflections", "list of values"],
        ),
        ("unknown key", spec_text(GRID).replace("seeds =", "seedz ="), vec![":2:", "seedz", "unknown key"]),
        ("bad seeds", spec_text(GRID).replace("[1, 2]", "[1, 1]"), vec![":2:", "seeds", "twice"]),
        ("syntax", spec_text(GRID).replace("[grid]", "[grid"), vec![":5:", "TOML syntax error"]),
        ("missing base", "seeds = [1]\n".to_owned(), vec!["base", "required"]),
        (
            "unreadable base",
            "base = \"nope.toml\"\n".to_owned(),
            vec![":1:", "base", "cannot read the base scenario"],
        ),
    ];
    for (what, text, needles) in cases {
        let spec = tmp.write("spec.toml", &text);
        let o = sweep(&spec, &out, &[]);
        let mut all = vec!["spec.toml"];
        all.extend(needles);
        assert_bad(&o, &out, &all);
        assert!(stderr(&o).starts_with(&format!("error: {}", spec.display())), "{what}: {}", stderr(&o));
    }
    let o = sweep(&tmp.join("absent.toml"), &out, &[]);
    assert_bad(&o, &out, &["absent.toml", "cannot read the sweep spec"]);
}

#[test]
fn bad_shards_exit_2() {
    let tmp = TempDir::new("sweep-shard");
    let spec = tmp.write("spec.toml", &spec_text(GRID));
    let out = tmp.join("out");
    for bad in ["3/2", "0/0", "x", "2/2", "1"] {
        let o = sweep(&spec, &out, &["--shard", bad]);
        assert_bad(&o, &out, &["spec.toml", &format!("--shard \"{bad}\"")]);
    }
    let o = sweep(&spec, &out, &["--jobs", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn sweep_shards_merge_and_plot() {
    let tmp = TempDir::new("sweep-ok");
    let spec = tmp.write("spec.toml", &spec_text(GRID));
    let local = tmp.join("local");
    let o = sweep(&spec, &local, &["--jobs", "2"]);
    assert_success(&o, "sweep");
    assert!(stdout(&o).contains("4 run now, 0 already done, 0 failed"), "{}", stdout(&o));
    assert!(stderr(&o).is_empty(), "no progress bar when stderr is not a terminal: {}", stderr(&o));
    let csv = read_string(&local.join("results.csv"));
    assert_eq!(csv.lines().count(), 5);

    let o = sweep(&spec, &local, &[]);
    assert_success(&o, "sweep again");
    assert!(stdout(&o).contains("0 run now, 4 already done"), "{}", stdout(&o));

    let shards: Vec<PathBuf> = (0..3).map(|k| tmp.join(format!("shard-{k}"))).collect();
    for (k, d) in shards.iter().enumerate() {
        assert_success(&sweep(&spec, d, &["--shard", &format!("{k}/3"), "--jobs", "1"]), "shard");
    }
    let merged = tmp.join("merged");
    let mut args: Vec<String> = vec!["merge".into()];
    args.extend(shards.iter().map(|d| d.display().to_string()));
    args.extend(["--out".into(), merged.display().to_string()]);
    assert_success(&wallfollow(&args), "merge");
    assert_eq!(csv, read_string(&merged.join("results.csv")), "merged shards = local sweep");

    // a missing shard
    let o = wallfollow([
        "merge",
        &shards[0].display().to_string(),
        &shards[1].display().to_string(),
        "--out",
        &tmp.join("partial").display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("1 of 4 runs missing") && stderr(&o).contains("0002"), "{}", stderr(&o));

    // plots
    let svg = tmp.join("p.svg");
    let o = wallfollow([
        "plot",
        &local.display().to_string(),
        "--x",
        "robots.leader.wall_follow.distance_m",
        "--y",
        "leader.wall_distance_error_rms_m",
        "--out",
        &svg.display().to_string(),
    ]);
    assert_success(&o, "plot");
    assert!(read_string(&svg).starts_with("<svg"));
    let o = wallfollow(["plot", &local.display().to_string(), "--x", "seed", "--y", "leader.nope"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--y leader.nope: no such metric"), "{}", stderr(&o));
}

#[test]
fn failed_runs_are_recorded_and_exit_1() {
    let tmp = TempDir::new("sweep-fail");
    // a negative distance is not allowed: that point's runs fail, the others run
    let spec = tmp.write("spec.toml", &spec_text("\"robots.leader.wall_follow.distance_m\" = [0.05, -0.05]"));
    let out = tmp.join("out");
    let o = sweep(&spec, &out, &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("2 of 4 runs failed"), "{}", stderr(&o));
    let csv = read_string(&out.join("results.csv"));
    let rows: Vec<&str> = csv.lines().collect();
    assert!(rows[1].starts_with("0000,0.05,1,") && rows[1].ends_with(",ok,"), "{}", rows[1]);
    assert!(
        rows[3].starts_with("0002,-0.05,1,")
            && rows[3].contains(",failed,")
            && rows[3].contains("distance_m"),
        "{}",
        rows[3]
    );
}

#[test]
fn slurm_scripts_are_written() {
    let tmp = TempDir::new("sweep-slurm");
    let spec = tmp.write("spec.toml", &spec_text(GRID));
    let out = tmp.join("cluster");
    let o = sweep(&spec, &out, &["--slurm", "--array-size", "3", "--sbatch=--time=00:05:00"]);
    assert_success(&o, "sweep --slurm");
    let array = read_string(&out.join("slurm/sweep.sbatch"));
    assert!(
        array.contains("#SBATCH --array=0-2\n") && array.contains("#SBATCH --time=00:05:00\n"),
        "{array}"
    );
    assert!(array.contains("--shard \"$K/3\""), "{array}");
    let merge = read_string(&out.join("slurm/merge.sbatch"));
    assert!(merge.contains("/shard-2' \\\n  --out "), "{merge}");
    assert!(!out.join("results.csv").exists(), "--slurm runs nothing here");
    let o = sweep(&spec, &out, &["--array-size", "3"]);
    assert_eq!(o.status.code(), Some(2), "--array-size needs --slurm");
}

#[test]
fn killed_sweep_resumes_to_the_same_results() {
    let tmp = TempDir::new("sweep-kill");
    let text = spec_text(GRID).replace("seeds = [1, 2]", "replicates = 12").replace("= 1.0", "= 20.0");
    let spec = tmp.write("spec.toml", &text);
    let reference = tmp.join("reference");
    assert_success(&sweep(&spec, &reference, &["--jobs", "2"]), "uninterrupted sweep");
    let expected = read_string(&reference.join("results.csv"));
    assert_eq!(expected.lines().count(), 25);

    let out = tmp.join("out");
    let journal = out.join("journal.jsonl");
    for round in 0..3 {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_wallfollow"))
            .args(["sweep", &spec.display().to_string(), "--out", &out.display().to_string(), "--jobs", "2"])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // kill -9 once a few more runs are in the journal (or when it is done)
        let before = std::fs::read_to_string(&journal).map_or(0, |j| j.lines().count());
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
        loop {
            let now = std::fs::read_to_string(&journal).map_or(0, |j| j.lines().count());
            if now >= before + 3
                || child.try_wait().unwrap().is_some()
                || std::time::Instant::now() > deadline
            {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        eprintln!(
            "round {round}: {} runs in the journal",
            std::fs::read_to_string(&journal).map_or(0, |j| j.lines().count())
        );
        if let Ok(mut r) = csv::Reader::from_path(out.join("results.csv")) {
            // the reader refuses a row narrower or wider than the header
            let fields = r.headers().unwrap().len();
            for row in r.records() {
                let row = row.unwrap_or_else(|e| panic!("round {round}: torn results.csv: {e}"));
                assert_eq!(row.len(), fields, "round {round}: torn row {row:?}");
            }
        }
    }
    let o = sweep(&spec, &out, &[]);
    assert_success(&o, "resumed sweep");
    assert_eq!(expected, read_string(&out.join("results.csv")), "killed and resumed = uninterrupted");
    let j = read_string(&journal);
    let mut ids: Vec<&str> = j.lines().map(|l| &l[..l.find(",\"index\"").unwrap()]).collect();
    let n = ids.len();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), n, "no run recorded twice");
    assert_eq!(n, 24);
}

#[test]
fn keep_runs_writes_each_runs_outputs() {
    let tmp = TempDir::new("sweep-keep");
    let spec = tmp.write("spec.toml", &spec_text(GRID));
    let out = tmp.join("out");
    assert_success(&sweep(&spec, &out, &["--keep-runs", "--jobs", "2"]), "sweep --keep-runs");
    for id in ["0000", "0001", "0002", "0003"] {
        for f in crate::common::OUTPUTS {
            assert!(out.join("runs").join(id).join(f).is_file(), "runs/{id}/{f} missing");
        }
    }
    let summary = read_string(&out.join("runs/0003/summary.json"));
    assert!(summary.contains("\"seed\": 2"), "{summary}");
    // the same results as without --keep-runs
    let plain = tmp.join("plain");
    assert_success(&sweep(&spec, &plain, &[]), "sweep");
    assert_eq!(read_string(&out.join("results.csv")), read_string(&plain.join("results.csv")));
}

#[test]
fn report_board_refuses_a_spec_without_its_grid() {
    let tmp = TempDir::new("report-board-bad");
    let spec = tmp.write("spec.toml", &spec_text(GRID));
    let docs = tmp.join("docs");
    let args =
        ["report", "board", "--spec", &spec.display().to_string(), "--docs", &docs.display().to_string()];
    let o = wallfollow(args);
    assert_bad(&o, &docs, &["spec.toml", "media.rab.board_lobe_exponent", "report board"]);
    let o = wallfollow(["report", "board", "--spec", &tmp.join("absent.toml").display().to_string()]);
    assert_bad(&o, &docs, &["absent.toml", "cannot read the sweep spec"]);
}
