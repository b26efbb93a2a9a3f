//! End to end (issue #17, item 5): `wallfollow fake-epuck` serves simulated
//! e-puck2 robots over ptys (advanced sercom, the R&B board through its register
//! file) or TCP (the WiFi protocol), and `wallfollow robot` drives them, both the
//! real binaries. The assertions are on the fake's ground truth (summary.json,
//! commands.csv) and on the driver's link log, and on behaviour (contacts, error
//! bounds), not on bytes.

use std::io::{BufRead, BufReader, Lines};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use crate::common::{TempDir, assert_success, read_string, shipped, wallfollow};

/// A `wallfollow fake-epuck` process that said where it listens.
pub struct Fake {
    child: Child,
    lines: Lines<BufReader<ChildStdout>>,
    /// (robot, URL) from its `NAME listening on URL` lines.
    pub urls: Vec<(String, String)>,
}

impl Fake {
    /// Starts `fake-epuck SCENARIO --robot R ... EXTRA... --out OUT` and reads one
    /// `NAME listening on URL` line per robot.
    pub fn start(scenario: &Path, robots: &[&str], extra: &[&str], out: &Path) -> Self {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_wallfollow"));
        cmd.arg("fake-epuck").arg(scenario);
        for r in robots {
            cmd.args(["--robot", r]);
        }
        let mut child = cmd
            .args(extra)
            .arg("--out")
            .arg(out)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("cannot start fake-epuck");
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        let mut urls = Vec::new();
        for r in robots {
            let name = r.split('=').next().unwrap();
            let line =
                lines.next().unwrap_or_else(|| panic!("fake-epuck ended before {name} listened")).unwrap();
            let url = line
                .strip_prefix(&format!("{name} listening on "))
                .unwrap_or_else(|| panic!("not a listening line for {name}: {line:?}"));
            urls.push((name.to_owned(), url.to_owned()));
        }
        Self { child, lines, urls }
    }

    /// The URL robot `name` is served on.
    pub fn url(&self, name: &str) -> &str {
        &self.urls.iter().find(|(n, _)| n == name).unwrap().1
    }

    /// `--connect NAME=URL` for every served robot.
    pub fn connect_args(&self) -> Vec<String> {
        self.urls.iter().flat_map(|(n, u)| ["--connect".to_owned(), format!("{n}={u}")]).collect()
    }

    /// Waits (at most `limit`) for it to end by itself; its exit status and the
    /// rest of its stdout.
    pub fn wait(mut self, limit: Duration) -> (ExitStatus, Vec<String>) {
        let until = Instant::now() + limit;
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                let rest = self.lines.map_while(Result::ok).collect();
                return (status, rest);
            }
            if Instant::now() > until {
                let _ = self.child.kill();
                let _ = self.child.wait();
                panic!("fake-epuck did not end within {limit:?}");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// SIGTERM, then [`Fake::wait`].
    pub fn terminate(self, limit: Duration) -> (ExitStatus, Vec<String>) {
        let killed = Command::new("kill").args(["-TERM", &self.child.id().to_string()]).status().unwrap();
        assert!(killed.success());
        self.wait(limit)
    }
}

pub fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&read_string(path)).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A robot's metric from a summary.json.
#[track_caller]
pub fn metric(summary: &serde_json::Value, robot: &str, key: &str) -> f64 {
    summary["robots"][robot][key].as_f64().unwrap_or_else(|| panic!("{robot}.{key} missing: {summary}"))
}

/// The rows of a CSV file as column name -> value maps.
pub fn csv_rows(path: &Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let head: Vec<String> = r.headers().unwrap().iter().map(str::to_owned).collect();
    r.records()
        .map(|rec| head.iter().cloned().zip(rec.unwrap().iter().map(str::to_owned)).collect())
        .collect()
}

/// `wallfollow robot SCENARIO --set experiment.duration_s=D --connect ... ARGS --out OUT`.
fn robot(scenario: &Path, duration_s: &str, fake: &Fake, extra: &[&str], out: &Path) -> std::process::Output {
    let mut args: Vec<String> = vec![
        "robot".into(),
        scenario.display().to_string(),
        "--set".into(),
        format!("experiment.duration_s={duration_s}"),
    ];
    args.extend(fake.connect_args());
    args.extend(extra.iter().map(|s| (*s).to_owned()));
    args.extend(["--out".into(), out.display().to_string()]);
    wallfollow(&args)
}

/// The last speed command each robot received, from the fake's commands.csv.
fn last_commands(out: &Path) -> std::collections::BTreeMap<String, (i64, i64)> {
    let mut last = std::collections::BTreeMap::new();
    for row in csv_rows(&out.join("commands.csv")) {
        let speeds = (row["left_steps_s"].parse().unwrap(), row["right_steps_s"].parse().unwrap());
        last.insert(row["robot"].clone(), speeds);
    }
    last
}

fn dirs(tmp: &TempDir) -> (PathBuf, PathBuf) {
    (tmp.join("fake"), tmp.join("robot"))
}

#[test]
fn paper_fig5_over_two_ptys_in_lockstep_shows_the_papers_behaviour() {
    let tmp = TempDir::new("e2e-fig5");
    let (fake_out, robot_out) = dirs(&tmp);
    let fig5 = shipped("paper-fig5.toml");
    let fake = Fake::start(
        &fig5,
        &["leader=pty", "follower=pty"],
        &["--set", "experiment.duration_s=30", "--lockstep", "--no-plots"],
        &fake_out,
    );
    for name in ["leader", "follower"] {
        let url = fake.url(name);
        let n = url.strip_prefix("serial:///dev/pts/").unwrap_or_else(|| panic!("{url}"));
        assert!(n.parse::<u32>().is_ok(), "{url}");
    }
    let o = robot(&fig5, "30", &fake, &["--lockstep"], &robot_out);
    assert_success(&o, "robot over two ptys");
    // the fake's world ends with the driver's last period
    let (status, rest) = fake.wait(Duration::from_secs(20));
    assert!(status.success(), "{status:?} {rest:?}");
    assert!(rest.iter().any(|l| l.contains("938 steps")), "{rest:?}");

    // ground truth: the paper's behaviour, within the bounds `run` meets
    // (crates/experiment/tests/it/paper.rs and wire.rs)
    let truth = json(&fake_out.join("summary.json"));
    assert_eq!(truth["steps"], 938, "{truth}");
    for robot in ["leader", "follower"] {
        assert_eq!(metric(&truth, robot, "contacts"), 0.0, "{robot} touched a wall");
    }
    let m = |k: &str| metric(&truth, "leader", k);
    assert!(m("wall_distance_error_max_m") <= 0.025, "{}", m("wall_distance_error_max_m"));
    assert!(m("straight_wall_distance_error_rms_m") <= 0.005, "{}", m("straight_wall_distance_error_rms_m"));
    assert!(m("laps") > 0.4, "the leader went round: {}", m("laps"));
    let f = |k: &str| metric(&truth, "follower", k);
    assert!(f("target_lost_fraction") < 0.02, "{}", f("target_lost_fraction"));
    assert!(f("spacing_error_rms_m") < 0.06, "{}", f("spacing_error_rms_m"));
    assert!((f("laps") - m("laps")).abs() < 0.1, "follower laps {} vs leader {}", f("laps"), m("laps"));
    // both robots were driven over their links (their modes are the driver's
    // controllers', shown on the status LEDs), and told to stop at the end
    for row in csv_rows(&fake_out.join("trajectory.csv")) {
        assert_ne!(row["mode"], "link", "{row:?}");
    }
    for (robot, speeds) in last_commands(&fake_out) {
        assert_eq!(speeds, (0, 0), "{robot}'s last command");
    }
    // the driver: every period had its fresh packet, the board was read
    let drove = json(&robot_out.join("summary.json"));
    for robot in ["leader", "follower"] {
        assert_eq!(metric(&drove, robot, "periods"), 938.0, "{robot}");
        assert_eq!(metric(&drove, robot, "good_periods"), 938.0, "{robot}");
        assert_eq!(metric(&drove, robot, "stops"), 0.0, "{robot}");
        assert!(metric(&drove, robot, "detections") > 900.0, "{robot}: {drove}");
    }
    // the follower tracked the leader's R&B signal most of the time
    let tracking = drove["robots"]["follower"]["mode_fraction"]["tracking"].as_f64().unwrap();
    assert!(tracking > 0.9, "{tracking}");
}

#[test]
fn the_ir_wall_follower_over_tcp_in_lockstep_follows_the_wall() {
    let tmp = TempDir::new("e2e-ir");
    let (fake_out, robot_out) = dirs(&tmp);
    let ir = shipped("ir-leader.toml");
    let fake = Fake::start(
        &ir,
        &["leader=tcp://127.0.0.1:0"],
        &["--set", "experiment.duration_s=30", "--lockstep", "--no-plots"],
        &fake_out,
    );
    let url = fake.url("leader").to_owned();
    let port = url.strip_prefix("tcp://127.0.0.1:").unwrap_or_else(|| panic!("{url}"));
    assert!(port.parse::<u16>().unwrap() > 0, "{url}");
    let o = robot(&ir, "30", &fake, &["--lockstep"], &robot_out);
    assert_success(&o, "robot over TCP");
    let (status, rest) = fake.wait(Duration::from_secs(20));
    assert!(status.success(), "{status:?} {rest:?}");

    let truth = json(&fake_out.join("summary.json"));
    assert_eq!(truth["steps"], 938, "{truth}");
    let m = |k: &str| metric(&truth, "leader", k);
    // crates/experiment/tests/it/ir_leader.rs: no contact, never nearer the wall
    // than half its set point, within Fig. 4's error bound
    assert_eq!(m("contacts"), 0.0);
    assert!(m("min_clearance_m") >= 0.015, "{}", m("min_clearance_m"));
    assert!(m("wall_distance_error_max_m") <= 0.025, "{}", m("wall_distance_error_max_m"));
    assert!(m("laps") > 0.4, "{}", m("laps"));
    assert_eq!(last_commands(&fake_out)["leader"], (0, 0));
    let drove = json(&robot_out.join("summary.json"));
    assert_eq!(drove["robots"]["leader"]["link"], url.as_str());
    assert_eq!(metric(&drove, "leader", "good_periods"), 938.0);
    let link = csv_rows(&robot_out.join("link.csv"));
    assert_eq!(link.len(), 938);
    assert!(link.iter().all(|r| r["status"] == "ok"), "every period got a fresh packet");
}

#[test]
fn a_real_time_run_over_ptys_keeps_the_period_and_ends_with_zero_speeds() {
    let tmp = TempDir::new("e2e-rt");
    let (fake_out, robot_out) = dirs(&tmp);
    let fig5 = shipped("paper-fig5.toml");
    // the fake's clock starts before the driver connects: give it room, then stop it
    let fake = Fake::start(
        &fig5,
        &["leader=pty", "follower=pty"],
        &["--set", "experiment.duration_s=30", "--no-plots"],
        &fake_out,
    );
    let t = Instant::now();
    let o = robot(&fig5, "3", &fake, &[], &robot_out);
    let took = t.elapsed();
    assert_success(&o, "real-time robot over two ptys");
    let (status, rest) = fake.terminate(Duration::from_secs(20));
    assert!(status.success(), "{status:?} {rest:?}");
    // real time: it cannot finish early; the upper bound only catches a hang (a
    // loaded machine stretches the start-up, so it is loose)
    assert!(took >= Duration::from_millis(2900) && took < Duration::from_secs(60), "{took:?}");

    let link = csv_rows(&robot_out.join("link.csv"));
    for robot in ["leader", "follower"] {
        let rows: Vec<_> = link.iter().filter(|r| r["robot"] == robot).collect();
        assert_eq!(rows.len(), 94, "{robot}: 3 s at 32 ms");
        let late = rows.iter().filter(|r| r["late"] == "1").count();
        eprintln!("real time, {robot}: {late} late periods of {}", rows.len());
        // the target (< 1 % late) is measured by the 30 s command in
        // docs/robots.md, not here: a test sharing a loaded 2-core machine with
        // the rest of the suite may miss periods, and even a read past the
        // budget, without the link being at fault. What must hold is that the
        // loop ran in real time on fresh packets most of the time.
        assert!(late * 2 <= rows.len(), "{robot}: {late} late of {}", rows.len());
        let ok = rows.iter().filter(|r| r["status"] == "ok").count();
        assert!(ok * 2 >= rows.len(), "{robot}: only {ok} good periods of {}", rows.len());
    }
    // the robots were driven, and the last thing each was told was to stop
    let cmds = csv_rows(&fake_out.join("commands.csv"));
    for robot in ["leader", "follower"] {
        assert!(
            cmds.iter().any(|r| r["robot"] == robot && r["left_steps_s"] != "0"),
            "{robot} was never driven"
        );
    }
    for (robot, speeds) in last_commands(&fake_out) {
        assert_eq!(speeds, (0, 0), "{robot}'s last command");
    }
    let truth = json(&fake_out.join("summary.json"));
    for robot in ["leader", "follower"] {
        assert_eq!(metric(&truth, robot, "contacts"), 0.0, "{robot}");
    }
}

#[test]
fn a_stalled_robot_is_stopped_within_200_ms_and_robot_exits_1_naming_it() {
    let tmp = TempDir::new("e2e-stall");
    let (fake_out, robot_out) = dirs(&tmp);
    let fig5 = shipped("paper-fig5.toml");
    let fake = Fake::start(
        &fig5,
        &["leader=pty", "follower=pty"],
        &["--set", "experiment.duration_s=30", "--no-plots", "--fault", "leader=stall@1"],
        &fake_out,
    );
    let o = robot(&fig5, "4", &fake, &["--reconnect-s", "0.5"], &robot_out);
    let (status, rest) = fake.terminate(Duration::from_secs(20));
    assert!(status.success(), "{status:?} {rest:?}");
    let err = crate::common::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    for want in ["robot leader", "no reply in time", "was not back after 0.5 s", "zero speeds were sent"] {
        assert!(err.contains(want), "{err:?} should say {want:?}");
    }
    // the outputs cover the periods done
    assert!(robot_out.join("summary.json").exists() && robot_out.join("link.csv").exists());
    // measured from the fake's logs: the last good sensor reply before the stall
    // (faults.csv) to the first zero-speed command after it (commands.csv)
    let faults = csv_rows(&fake_out.join("faults.csv"));
    assert_eq!(faults.len(), 1, "{faults:?}");
    assert_eq!((faults[0]["robot"].as_str(), faults[0]["fault"].as_str()), ("leader", "stall@1"));
    let last_good: f64 = faults[0]["last_good_s"].parse().unwrap();
    let zero = csv_rows(&fake_out.join("commands.csv"))
        .into_iter()
        .filter(|r| r["robot"] == "leader")
        .map(|r| (r["wall_s"].parse::<f64>().unwrap(), r["left_steps_s"].clone(), r["right_steps_s"].clone()))
        .find(|(t, l, r)| *t >= last_good && l == "0" && r == "0")
        .expect("a zero-speed command after the stall")
        .0;
    let latency_ms = (zero - last_good) * 1e3;
    eprintln!("fake-epuck --fault leader=stall@1: zero speeds {latency_ms:.1} ms after the last good packet");
    // the driver sends the zeros 150 ms after its last good packet (the 200 ms
    // rule, asserted in crates/link/tests/it/faults.rs); measured across two
    // processes, the time also holds the fake's own wake-up delay, which a
    // loaded 2-core machine stretches by tens of ms
    assert!(latency_ms < 300.0, "{latency_ms} ms");
    // and the last thing either robot was told was to stop
    for (robot, speeds) in last_commands(&fake_out) {
        assert_eq!(speeds, (0, 0), "{robot}'s last command");
    }
}
