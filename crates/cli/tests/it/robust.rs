//! Limits on what the user asks for (threads, jobs), one line per error whatever
//! the input holds, one sweep per output folder, and a clean stop on SIGINT and
//! SIGTERM (issue #12).

use crate::common::{TempDir, assert_success, read, run_ok, shipped, snapshot, stderr, stdout, wallfollow};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Exit 2 with exactly one line on stderr that contains every needle.
#[track_caller]
fn assert_one_line_exit_2(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "expected exit 2, got {:?}\nstderr: {err}", o.status.code());
    assert_eq!(err.lines().count(), 1, "one line expected: {err:?}");
    for n in needles {
        assert!(err.contains(n), "{n:?} missing from: {err}");
    }
}

/// A sweep spec over paper-fig4: `seeds` runs of `duration_s` each.
fn spec(tmp: &TempDir, seeds: usize, duration_s: f64) -> std::path::PathBuf {
    let text = format!(
        "base = {:?}\nreplicates = {seeds}\n[set]\n\"experiment.duration_s\" = {duration_s:?}\n",
        shipped("paper-fig4.toml").display().to_string()
    );
    tmp.write("spec.toml", &text)
}

#[test]
fn zero_threads_or_jobs_exit_2_naming_the_flag() {
    let tmp = TempDir::new("zero");
    let out = tmp.join("out");
    let fig4 = shipped("paper-fig4.toml");
    for flag in ["--threads", "--threads=0"] {
        let mut args =
            vec!["run".to_owned(), fig4.display().to_string(), "--out".into(), out.display().to_string()];
        args.extend(if flag.contains('=') {
            vec![flag.to_owned()]
        } else {
            vec![flag.to_owned(), "0".to_owned()]
        });
        assert_one_line_exit_2(&wallfollow(&args), &["--threads", "at least 1"]);
    }
    assert_one_line_exit_2(
        &wallfollow(["bench", "swarm", "--robots", "2", "--threads", "0"]),
        &["--threads", "at least 1"],
    );
    // the reception model needs --rab, and is ideal or board
    assert_one_line_exit_2(
        &wallfollow(["bench", "swarm", "--robots", "2", "--reception", "board"]),
        &["--rab"],
    );
    assert_one_line_exit_2(
        &wallfollow(["bench", "swarm", "--robots", "2", "--rab", "--reception", "boardd"]),
        &["--reception", "boardd"],
    );
    let o = wallfollow([
        "bench",
        "swarm",
        "--robots",
        "4",
        "--sim-seconds",
        "0.5",
        "--rab",
        "--reception",
        "board",
    ]);
    assert!(o.status.success() && stdout(&o).starts_with("{\"board\":true,"), "{}", stdout(&o));
    let spec = spec(&tmp, 1, 0.5);
    let o = wallfollow([
        "sweep",
        &spec.display().to_string(),
        "--out",
        &out.display().to_string(),
        "--jobs",
        "0",
    ]);
    assert_one_line_exit_2(&o, &["--jobs", "at least 1"]);
    assert!(!out.exists(), "nothing is written on bad input");
}

#[test]
fn huge_thread_and_job_counts_are_reduced_with_one_warning() {
    let tmp = TempDir::new("huge");
    let fig4 = shipped("paper-fig4.toml");
    let short = ["--set", "experiment.duration_s=1", "--no-plots"];
    let one = tmp.join("one");
    run_ok(&fig4, &one, &[&short[..], &["--threads", "1"]].concat());
    // 100,000 threads would not finish: the count is reduced before any starts
    let many = tmp.join("many");
    let o = run_ok(&fig4, &many, &[&short[..], &["--threads", "100000"]].concat());
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "one warning line: {err:?}");
    assert!(err.starts_with("warning: --threads 100000 is more than ") && err.contains("using "), "{err}");
    for f in ["summary.json", "trajectory.csv", "detections.csv"] {
        assert_eq!(read(&one.join(f)), read(&many.join(f)), "{f}: --threads 1 vs 100000");
    }

    let spec = spec(&tmp, 2, 0.5);
    let sweep = |out: &std::path::Path, jobs: &str| {
        wallfollow([
            "sweep",
            &spec.display().to_string(),
            "--out",
            &out.display().to_string(),
            "--jobs",
            jobs,
        ])
    };
    let out = tmp.join("sweep");
    let o = sweep(&out, "5000");
    assert_success(&o, "sweep --jobs 5000");
    let err = stderr(&o);
    assert!(err.contains("warning: --jobs 5000 is more than "), "{err}");
    assert!(!stdout(&o).contains("5000 jobs"), "{}", stdout(&o));
    let reference = tmp.join("sweep-1");
    let o = sweep(&reference, "1");
    assert_success(&o, "sweep --jobs 1");
    assert_eq!(read(&out.join("results.csv")), read(&reference.join("results.csv")), "--jobs 1 vs 5000");
}

#[test]
fn user_text_with_newlines_stays_on_one_line() {
    let tmp = TempDir::new("oneline");
    let out = tmp.join("out");
    let fig5 = shipped("paper-fig5.toml");
    let run = |set: &str| {
        wallfollow(["run", &fig5.display().to_string(), "--out", &out.display().to_string(), "--set", set])
    };
    // a TOML string whose value holds a newline, in a field that names a choice
    assert_one_line_exit_2(&run("media.rab.range_noise=\"measured\\n\""), &["range_noise", "measured\\n"]);
    // a robot renamed to a name with a newline: the follower's target is unknown and
    // the message lists the robots
    assert_one_line_exit_2(&run("robots.leader.name=\"lead\\ner\""), &["robots are:", "lead\\ner"]);
    // the --set text itself holds a raw newline
    assert_one_line_exit_2(&run("robots.nobody\n.x=1"), &["--set robots.nobody\\n.x=1"]);
    // a usage error of the argument parser
    let o = wallfollow([
        "run",
        &fig5.display().to_string(),
        "--out",
        &out.display().to_string(),
        "--threads",
        "x",
    ]);
    assert_one_line_exit_2(&o, &["--threads"]);
    assert_one_line_exit_2(&wallfollow(["run", "--no-such-flag"]), &["--no-such-flag"]);
    assert!(!out.exists(), "nothing is written on bad input");
}

/// Waits for `child` to exit, at most `limit`; kills it and fails if it does not.
fn wait_for(child: &mut Child, limit: Duration, what: &str) -> Output {
    let start = Instant::now();
    while child.try_wait().expect("try_wait").is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("{what}: still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut err = String::new();
    let mut out = String::new();
    use std::io::Read;
    if let Some(mut e) = child.stderr.take() {
        let _ = e.read_to_string(&mut err);
    }
    if let Some(mut o) = child.stdout.take() {
        let _ = o.read_to_string(&mut out);
    }
    Output { status: child.try_wait().unwrap().unwrap(), stdout: out.into_bytes(), stderr: err.into_bytes() }
}

/// Polls `ready` every 20 ms for at most `limit`.
fn wait_until(limit: Duration, what: &str, mut ready: impl FnMut() -> bool) {
    let start = Instant::now();
    while !ready() {
        assert!(start.elapsed() < limit, "{what}: not within {limit:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_wallfollow"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("cannot start the wallfollow binary")
}

#[test]
fn a_second_sweep_into_a_folder_in_use_exits_2_at_once() {
    let tmp = TempDir::new("lock");
    // long enough to be running while the second sweep starts: it is killed below
    let spec = spec(&tmp, 500, 20.0);
    let out = tmp.join("out");
    let (spec_s, out_s) = (spec.display().to_string(), out.display().to_string());
    let mut first = spawn(&["sweep", &spec_s, "--out", &out_s, "--jobs", "1"]);
    let pid = first.id().to_string();
    let lock = out.join("sweep.lock");
    wait_until(Duration::from_secs(60), "the first sweep takes the lock", || {
        std::fs::read_to_string(&lock).is_ok_and(|t| t.trim() == pid)
    });
    let start = Instant::now();
    let second = wallfollow(["sweep", &spec_s, "--out", &out_s, "--jobs", "1"]);
    let waited = start.elapsed();
    let still_running = first.try_wait().unwrap().is_none();
    let _ = first.kill();
    let _ = first.wait();
    assert!(still_running, "the first sweep ended before the second was refused");
    assert_one_line_exit_2(&second, &[&out_s, &format!("pid {pid}"), "sweep.lock"]);
    assert!(waited < Duration::from_secs(30), "refused at once, not after {waited:?}");
}

#[test]
fn sigterm_and_sigint_stop_a_run_and_leave_the_folder_as_it_was() {
    let tmp = TempDir::new("signal");
    let fig4 = shipped("paper-fig4.toml");
    let out = tmp.join("out");
    run_ok(&fig4, &out, &["--set", "experiment.duration_s=1"]);
    let before = snapshot(&out);
    let out_s = out.display().to_string();
    for signal in ["TERM", "INT"] {
        // hours of simulated time: it can only end by the signal
        let mut child = spawn(&[
            "run",
            &fig4.display().to_string(),
            "--out",
            &out_s,
            "--set",
            "experiment.duration_s=36000",
        ]);
        let pid = child.id().to_string();
        // mid-run: the streamed logs' temporary files exist
        let mark = format!(".tmp-{pid}-");
        let has_temporaries = || {
            std::fs::read_dir(&out)
                .unwrap()
                .flatten()
                .any(|e| e.file_name().to_string_lossy().contains(&mark))
        };
        wait_until(Duration::from_secs(60), "the run starts writing", has_temporaries);
        std::thread::sleep(Duration::from_millis(200));
        let kill = Command::new("kill").args([&format!("-{signal}"), &pid]).status().expect("kill");
        assert!(kill.success(), "kill -{signal} {pid}");
        let o = wait_for(&mut child, Duration::from_secs(30), &format!("SIG{signal}"));
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "SIG{signal}: exit code; stderr: {err}");
        assert_eq!(err.lines().count(), 1, "SIG{signal}: one line: {err:?}");
        assert!(err.contains("interrupted at step"), "SIG{signal}: {err}");
        assert!(
            snapshot(&out) == before,
            "SIG{signal}: the folder changed: {:?}",
            crate::common::names(&snapshot(&out))
        );
        assert!(!has_temporaries(), "SIG{signal}: temporary files left");
    }
}

/// Issue #12, cases 1-3: inputs that made `run` panic (large coordinates), run
/// for ever (huge gains, wheels, tiny axles, time steps, durations) or give NaN
/// with exit 0 (a wheel of 1e308 m) are refused by validation: exit 2, one line
/// naming the file, the `--set` and the field (with the robot), nothing written.
#[test]
fn the_issues_extreme_values_exit_2_and_write_nothing() {
    let tmp = TempDir::new("extreme");
    let out = tmp.join("out");
    let cases: [(&str, &[&str], &str); 10] = [
        (
            "paper-fig4.toml",
            &["arena.walls.0.points.2=[1.2, 1e19]"],
            "arena.walls[0].points[2]: must be at most 1000 m",
        ),
        ("paper-fig5.toml", &["robots.leader.pose.0=1e19"], "robots.leader.pose: must be at most 1000 m"),
        (
            "paper-fig5.toml",
            &["robots.leader.motor_gain=[1, 1e9]"],
            "robots.leader.motor_gain: must be at most 10",
        ),
        (
            "paper-fig5.toml",
            &["robots.leader.body.axle_m=1e-12"],
            "robots.leader.body.axle_m: must be at least 0.001 m",
        ),
        (
            "paper-fig5.toml",
            &["robots.leader.body.wheel_radius_m=1e9"],
            "robots.leader.body.wheel_radius_m: must be at most 0.5 m",
        ),
        ("paper-fig5.toml", &["robots.leader.body.wheel_radius_m=1e300"], "got 1e300"),
        ("paper-fig5.toml", &["robots.leader.body.wheel_radius_m=1e308"], "got 1e308"),
        ("paper-fig5.toml", &["experiment.dt_s=5e-324"], "experiment.dt_s: must be at least 1e-4 s"),
        ("paper-fig5.toml", &["experiment.duration_s=1e308"], "experiment.duration_s: must be at most 1e6 s"),
        (
            "paper-fig5.toml",
            &["experiment.duration_s=1e6", "experiment.dt_s=1e-3"],
            "more than the 100000000",
        ),
    ];
    for (file, sets, part) in cases {
        let scenario = shipped(file);
        let mut args =
            vec!["run".to_owned(), scenario.display().to_string(), "--out".into(), out.display().to_string()];
        for s in sets {
            args.extend(["--set".to_owned(), (*s).to_owned()]);
        }
        let o = wallfollow(&args);
        let head = format!("error: {}: --set {}", scenario.display(), sets[0]);
        assert_one_line_exit_2(&o, &[&head, part]);
        assert!(!out.exists(), "{sets:?}: nothing is written on bad input");
    }
}

/// The same physical values, inside their bounds but at the limits, run promptly
/// (a few steps) and give finite numbers.
#[test]
fn values_at_the_bounds_run_a_few_steps_to_finite_results() {
    let tmp = TempDir::new("at-bounds");
    let fig5 = shipped("paper-fig5.toml");
    for (i, set) in [
        "robots.leader.motor_gain=[0.01, 10]",
        "robots.leader.body.axle_m=0.001",
        "robots.leader.body.wheel_radius_m=0.5",
        "robots.leader.body.max_wheel_rad_s=100",
        "robots.follower.track.kp_d=1e5",
    ]
    .into_iter()
    .enumerate()
    {
        let out = tmp.join(format!("out{i}"));
        run_ok(&fig5, &out, &["--set", "experiment.duration_s=0.2", "--set", set, "--no-plots"]);
        let summary = String::from_utf8_lossy(&read(&out.join("summary.json"))).into_owned();
        assert!(!summary.contains("null") && !summary.contains("NaN"), "{set}: {summary}");
        let traj = String::from_utf8_lossy(&read(&out.join("trajectory.csv"))).into_owned();
        assert!(!traj.contains("NaN") && !traj.contains("inf"), "{set}: {traj}");
    }
}

/// Issue #12, case 2 (66 MB/s of logs): a run whose logs are estimated above
/// `--max-output-bytes` (default 2 GB) exits 2 before writing anything, one line
/// naming the file and the estimate; `--no-logs`, a higher limit or 0 (no limit)
/// lets it run.
#[test]
fn a_run_whose_logs_would_be_too_large_exits_2_before_writing() {
    let tmp = TempDir::new("too-large");
    let out = tmp.join("out");
    let fig5 = shipped("paper-fig5.toml");
    let run = |extra: &[&str]| {
        let mut args =
            vec!["run".to_owned(), fig5.display().to_string(), "--out".into(), out.display().to_string()];
        args.extend(extra.iter().map(|s| (*s).to_owned()));
        wallfollow(&args)
    };
    // 10^6 s of the paper's two robots: 62.5 million trajectory rows, several GB
    let o = run(&["--set", "experiment.duration_s=1e6"]);
    let head = format!("error: running {}: the run would write about ", fig5.display());
    assert_one_line_exit_2(
        &o,
        &[&head, "GB of logs", "trajectory.csv", "62500000 rows", "--max-output-bytes 2000000000"],
    );
    assert!(!out.exists(), "nothing is written");
    // a small limit refuses a short run too, and says what to do
    let o = run(&["--set", "experiment.duration_s=1", "--max-output-bytes", "1000"]);
    assert_one_line_exit_2(&o, &["more than the limit of 1 kB (--max-output-bytes 1000)", "use --no-logs"]);
    assert!(!out.exists(), "nothing is written");
    // the limit is on the logs only
    let o =
        run(&["--set", "experiment.duration_s=1", "--max-output-bytes", "1000", "--no-logs", "--no-plots"]);
    assert_success(&o, "--no-logs under a small limit");
    for limit in ["1000000", "0"] {
        let o = run(&["--set", "experiment.duration_s=1", "--max-output-bytes", limit, "--no-plots"]);
        assert_success(&o, &format!("--max-output-bytes {limit}"));
    }
}

/// The inputs the fuzzer and the proptest oracle found (issue #12; copied from
/// /work/fuzz-findings, each with its note in its first comment lines), replayed
/// with their `#set` lines: refused with one line naming the field, or run to
/// finite results, never a panic, a hang or NaN with exit 0.
#[test]
fn fuzz_findings_are_refused_or_run_to_finite_results() {
    let tmp = TempDir::new("findings");
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/it/findings");
    // (file, Some(field) if refused, None if it runs)
    let cases = [
        ("convoy-short-run-infinite-gain-fails.toml", None),
        ("dt-tiny-unbounded-steps.toml", Some("experiment.dt_s: must be at least 1e-4 s")),
        ("grid-added-robot-1e300.toml", Some("robots.fz0.pose: must be at most 1000 m")),
        ("grid-huge-pose-fuzz-raw.toml", Some("robots.leader.pose: must be at most 1000 m")),
        ("grid-overflow-huge-pose.toml", Some("robots.r1.pose: must be at least -1000 m")),
    ];
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    files.sort();
    let mut listed: Vec<String> = cases.iter().map(|c| c.0.to_owned()).collect();
    listed.sort();
    assert_eq!(files, listed, "every finding has a case here");
    for (i, (file, refused)) in cases.into_iter().enumerate() {
        let path = dir.join(file);
        let text = String::from_utf8(read(&path)).unwrap();
        let out = tmp.join(format!("out{i}"));
        let mut args =
            vec!["run".to_owned(), path.display().to_string(), "--out".into(), out.display().to_string()];
        for set in text.lines().filter_map(|l| l.strip_prefix("#set ")) {
            args.extend(["--set".to_owned(), set.trim().to_owned()]);
        }
        args.push("--no-plots".into());
        let o = wallfollow(&args);
        match refused {
            Some(part) => {
                assert_one_line_exit_2(&o, &[&format!("error: {}", path.display()), part]);
                assert!(!out.exists(), "{file}: nothing is written");
            }
            None => {
                assert_success(&o, file);
                let summary = String::from_utf8(read(&out.join("summary.json"))).unwrap();
                assert!(!summary.contains("NaN"), "{file}: {summary}");
            }
        }
    }
}

/// Issue #12, case 8: the trajectory plot's pixel size does not grow with the
/// number of robots (the PNG was 148 + 26 N pixels high).
#[test]
fn the_plot_size_does_not_grow_with_the_robot_count() {
    use std::fmt::Write as _;
    let tmp = TempDir::new("plot-size");
    let png_size = |n: usize| {
        let mut text = String::from(
            "name = \"many\"\n[experiment]\nduration_s = 0.1\nseed = 1\n[[arena.walls]]\n\
             points = [[0, 0], [10, 0], [10, 10], [0, 10]]\nclosed = true\n",
        );
        for i in 0..n {
            let (x, y) = (0.5 + (i % 40) as f64 * 0.2, 0.5 + (i / 40) as f64 * 0.2);
            let _ = write!(
                text,
                "[[robots]]\nname = \"r{i}\"\npose = [{x}, {y}, 0]\ncontroller = \"braitenberg\"\n"
            );
        }
        let file = tmp.write(&format!("many-{n}.toml"), &text);
        let out = tmp.join(format!("out-{n}"));
        run_ok(&file, &out, &["--no-logs"]);
        let png = read(&out.join("trajectory.png"));
        // the IHDR chunk: width and height, big-endian, at bytes 16..24
        let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
        (be(&png[16..20]), be(&png[20..24]))
    };
    assert_eq!(png_size(60), png_size(400));
}

/// Issue #12, case 6: an over-long array is rejected (as docs/scenarios.md says),
/// from `--set` as from the file: exit 2, one line naming the field.
#[test]
fn over_long_arrays_are_rejected() {
    let tmp = TempDir::new("long-array");
    let out = tmp.join("out");
    let fig5 = shipped("paper-fig5.toml");
    let o = wallfollow([
        "run",
        &fig5.display().to_string(),
        "--out",
        &out.display().to_string(),
        "--set",
        "robots.leader.pose=[0.3, 0.075, 0.0, 9.0]",
    ]);
    assert_one_line_exit_2(&o, &["robots.leader.pose", "expected exactly 3 numbers, got 4"]);
    let text = String::from_utf8(read(&fig5))
        .unwrap()
        .replace("motor_gain = [1.0, 0.98]", "motor_gain = [1.0, 0.98, 1.0]");
    let file = tmp.write("long.toml", &text);
    let o = wallfollow(["validate", &file.display().to_string()]);
    assert_one_line_exit_2(&o, &["robots.leader.motor_gain", "expected exactly 2 numbers, got 3"]);
    assert!(!out.exists());
}
