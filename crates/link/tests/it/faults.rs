//! Faults (issue #17, item 5): the simulated e-puck2 (`fake-epuck --fault`)
//! drops its link, stalls, stops reading, sends garbage or truncated replies, or
//! delays them, while the driver runs in real time. The stop latency is measured
//! from the fake's own logs: faults.csv says when the last good sensor reply went
//! out before the fault, commands.csv when the robot was next told to stop.

use std::io::Write;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use wallfollow_link::driver::{self, Connect, DriveError, DriveOptions, DriveResult, STOP_AFTER};
use wallfollow_link::fake::{FakeOptions, FaultSpec};
use wallfollow_link::transport::LinkUrl;

use crate::common::{TempDir, shipped, start_with};

/// A row of a CSV file as column -> value.
type Row = std::collections::BTreeMap<String, String>;

fn csv_rows(path: &Path) -> Vec<Row> {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let head: Vec<String> = r.headers().unwrap().iter().map(str::to_owned).collect();
    r.records()
        .map(|rec| head.iter().cloned().zip(rec.unwrap().iter().map(str::to_owned)).collect())
        .collect()
}

fn num(row: &Row, key: &str) -> f64 {
    row[key].parse().unwrap_or_else(|_| panic!("{key} in {row:?}"))
}

/// What a fault run left behind.
struct FaultRun {
    drive: DriveResult,
    /// commands.csv rows of the faulted robot.
    commands: Vec<Row>,
    /// faults.csv rows.
    faults: Vec<Row>,
    took: Duration,
    _dir: TempDir,
}

impl FaultRun {
    /// The first zero-speed command `robot` received at or after wall time `t_s`,
    /// minus `t_s`.
    fn zero_after(&self, t_s: f64) -> Option<Duration> {
        self.commands
            .iter()
            .find(|r| num(r, "wall_s") >= t_s && r["left_steps_s"] == "0" && r["right_steps_s"] == "0")
            .map(|r| Duration::from_secs_f64(num(r, "wall_s") - t_s))
    }

    /// How soon after the last good sensor reply before the fault the robot was
    /// told to stop (faults.csv's `last_good_s` to commands.csv's first zero).
    fn stop_latency(&self) -> Duration {
        let f = &self.faults[0];
        let last_good = num(f, "last_good_s");
        self.zero_after(last_good).unwrap_or_else(|| panic!("no zero command after {last_good}: {f:?}"))
    }

    fn summary(&self, robot: &str) -> &driver::RobotSummary {
        &self.drive.summary.robots[robot]
    }
}

/// Runs `scenario` in real time with every robot served on `kind` (`pty` or
/// `tcp`) and `robot` given `fault`; the driver runs `drive_s` with
/// `reconnect_s`.
fn fault_run(
    scenario: &str,
    kind: &str,
    robot: &str,
    fault: &str,
    drive_s: f64,
    reconnect_s: f64,
) -> FaultRun {
    let dir = TempDir::new(&format!("fault-{}", fault.replace(|c: char| !c.is_alphanumeric(), "_")));
    let fake_out = dir.0.join("fake");
    let s = shipped(scenario, &["experiment.duration_s=60"]);
    let url = if kind == "pty" { "pty" } else { "tcp://127.0.0.1:0" };
    let opts = FakeOptions {
        robots: s.robots.iter().map(|r| (r.name.clone(), url.parse::<LinkUrl>().unwrap())).collect(),
        faults: vec![(robot.to_owned(), fault.parse::<FaultSpec>().unwrap())],
        ..FakeOptions::default()
    };
    let fake = start_with(s, opts, &fake_out);
    let d = shipped(scenario, &[&format!("experiment.duration_s={drive_s}")]);
    let connects: Vec<Connect> = fake.urls.iter().map(|(n, u)| format!("{n}={u}").parse().unwrap()).collect();
    let urls = driver::plan(&d, &connects).unwrap();
    let t = Instant::now();
    let drive = driver::drive(
        &d,
        &urls,
        &dir.0.join("robot"),
        DriveOptions { lockstep: false, reconnect_s },
        &AtomicBool::new(false),
    )
    .expect("the driver writes its outputs");
    let took = t.elapsed();
    let report = fake.finish();
    assert!(!report.faults.is_empty(), "{fault}: the fault never started");
    let commands =
        csv_rows(&fake_out.join("commands.csv")).into_iter().filter(|r| r["robot"] == robot).collect();
    let faults = csv_rows(&fake_out.join("faults.csv"));
    assert_eq!(faults.len(), report.faults.len());
    assert!(
        !matches!(drive.error, Some(DriveError::Panicked(_))),
        "{fault}: a control thread panicked: {:?}",
        drive.error
    );
    FaultRun { drive, commands, faults, took, _dir: dir }
}

/// A fault that lasts a while: the robot is stopped within 200 ms of the last
/// good packet, the link is recovered, and the run goes on to its end.
#[track_caller]
fn stopped_and_recovered(r: &FaultRun, robot: &str, what: &str) -> Duration {
    assert!(r.drive.error.is_none(), "{what}: {:?}", r.drive.error);
    let latency = r.stop_latency();
    eprintln!("{what}: zero speeds {:.1} ms after the last good packet", latency.as_secs_f64() * 1e3);
    assert!(latency < STOP_AFTER, "{what}: stopped {latency:?} after the last good packet");
    let s = r.summary(robot);
    assert!(s.stops >= 1 && s.recoveries >= 1, "{what}: {s:?}");
    assert!(2 * s.good_periods >= s.periods, "{what}: recovered and ran on: {s:?}");
    latency
}

#[test]
fn a_stall_over_sercom_stops_the_robot_within_200_ms_and_the_link_recovers() {
    let r = fault_run("paper-fig5.toml", "pty", "leader", "stall@0.8+0.4", 2.0, 2.0);
    stopped_and_recovered(&r, "leader", "sercom stall@0.8+0.4");
    // the other robot's link was not touched
    assert_eq!(r.summary("follower").stops, 0);
}

#[test]
fn a_stall_that_lasts_ends_the_run_with_a_clear_error() {
    let r = fault_run("paper-fig5.toml", "pty", "follower", "stall@0.8", 3.0, 0.5);
    let latency = r.stop_latency();
    eprintln!(
        "sercom stall@0.8: zero speeds {:.1} ms after the last good packet",
        latency.as_secs_f64() * 1e3
    );
    assert!(latency < STOP_AFTER, "{latency:?}");
    let e = r.drive.error.as_ref().expect("a link that stays silent ends the run");
    let msg = e.to_string();
    assert!(matches!(e, DriveError::LinkLost { .. }), "{msg}");
    for want in ["robot follower", "no reply in time", "was not back after 0.5 s", "zero speeds were sent"] {
        assert!(msg.contains(want), "{msg:?} should say {want:?}");
    }
    assert!(r.took < Duration::from_secs(3), "gave up in time: {:?}", r.took);
    // the robot was told to stop before the driver gave up, and never driven again
    let last = r.commands.last().unwrap();
    assert_eq!((last["left_steps_s"].as_str(), last["right_steps_s"].as_str()), ("0", "0"));
}

#[test]
fn garbage_truncated_and_delayed_sercom_replies_stop_the_robot_in_time() {
    for fault in ["garbage@0.8", "truncate@0.8", "delay:300@0.8+0.3"] {
        let r = fault_run("paper-fig5.toml", "pty", "leader", fault, 2.0, 2.0);
        stopped_and_recovered(&r, "leader", &format!("sercom {fault}"));
    }
}

#[test]
fn a_dropped_serial_link_gets_zero_speeds_as_soon_as_it_is_back() {
    let r = fault_run("paper-fig5.toml", "pty", "leader", "drop@0.8+0.4", 2.5, 2.0);
    assert!(r.drive.error.is_none(), "{:?}", r.drive.error);
    let f = &r.faults[0];
    // nothing reached the robot while the link was down
    let (from, to) = (num(f, "started_s"), num(f, "ended_s"));
    assert!(!r.commands.iter().any(|c| num(c, "wall_s") > from + 0.01 && num(c, "wall_s") < to), "{f:?}");
    let back = r.zero_after(to).expect("zeros once the link was back");
    eprintln!("sercom drop@0.8+0.4: zero speeds {:.1} ms after the link came back", back.as_secs_f64() * 1e3);
    assert!(back < Duration::from_millis(500), "{back:?}");
    let s = r.summary("leader");
    assert!(s.recoveries >= 1 && 2 * s.good_periods >= s.periods, "{s:?}");
}

#[test]
fn faults_over_wifi_stop_the_robot_within_200_ms() {
    for fault in ["stall@0.8+0.4", "delay:300@0.8+0.3"] {
        let r = fault_run("ir-leader.toml", "tcp", "leader", fault, 2.0, 2.0);
        stopped_and_recovered(&r, "leader", &format!("wifi {fault}"));
    }
    // a truncated packet: the stream is cut with its connection; reconnected
    let r = fault_run("ir-leader.toml", "tcp", "leader", "truncate@0.8", 2.0, 2.0);
    stopped_and_recovered(&r, "leader", "wifi truncate@0.8");
    assert!(r.summary("leader").truncated >= 1, "{:?}", r.summary("leader"));
    // a dropped link: closed, refused for 0.4 s, then back with zeros first
    let r = fault_run("ir-leader.toml", "tcp", "leader", "drop@0.8+0.4", 2.5, 2.0);
    assert!(r.drive.error.is_none(), "{:?}", r.drive.error);
    let back = r.zero_after(num(&r.faults[0], "ended_s")).expect("zeros once the link was back");
    eprintln!("wifi drop@0.8+0.4: zero speeds {:.1} ms after the link came back", back.as_secs_f64() * 1e3);
    assert!(back < Duration::from_millis(500), "{back:?}");
    // garbage instead of one streamed packet: skipped and counted, the next one is used
    let r = fault_run("ir-leader.toml", "tcp", "leader", "garbage@0.8", 2.0, 2.0);
    assert!(r.drive.error.is_none(), "{:?}", r.drive.error);
    assert!(r.summary("leader").malformed >= 1, "{:?}", r.summary("leader"));
    if r.summary("leader").stops > 0 {
        assert!(r.stop_latency() < STOP_AFTER);
    }
}

#[test]
fn a_robot_that_stops_reading_cannot_block_the_driver() {
    // the robot stops reading at 0.8 s; its tty buffer is then filled (from a
    // second handle on the port), so the driver's next write finds no room
    let dir = TempDir::new("deaf");
    let s = shipped("paper-fig5.toml", &["experiment.duration_s=60"]);
    let opts = FakeOptions {
        robots: vec![("leader".into(), LinkUrl::Pty), ("follower".into(), LinkUrl::Pty)],
        faults: vec![("leader".into(), "deaf@0.8".parse().unwrap())],
        ..FakeOptions::default()
    };
    let fake = start_with(s, opts, &dir.0.join("fake"));
    let leader = fake.url("leader").strip_prefix("serial://").unwrap().to_owned();
    let d = shipped("paper-fig5.toml", &["experiment.duration_s=4"]);
    let connects: Vec<Connect> = fake.urls.iter().map(|(n, u)| format!("{n}={u}").parse().unwrap()).collect();
    let urls = driver::plan(&d, &connects).unwrap();
    let filler = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(950));
        fill_tty(Path::new(&leader))
    });
    let t = Instant::now();
    let out = dir.0.join("robot");
    let opts = DriveOptions { lockstep: false, reconnect_s: 1.5 };
    let drive = driver::drive(&d, &urls, &out, opts, &AtomicBool::new(false)).unwrap();
    let took = t.elapsed();
    let filled = filler.join().unwrap();
    let report = fake.finish();
    assert!(filled > 0, "the tty took no filler bytes");
    assert!(!report.faults.is_empty());
    let e = drive.error.expect("a robot that does not read ends the run");
    let msg = e.to_string();
    eprintln!("deaf: filled {filled} bytes, took {took:?}, {:?}\n{msg}", drive.summary.robots["leader"]);
    assert!(matches!(e, DriveError::LinkLost { .. }), "{msg}");
    assert!(msg.contains("robot leader") && msg.contains("took no bytes"), "{msg}");
    assert!(took < Duration::from_secs(4), "the driver was not blocked: {took:?}");
    let leader = &drive.summary.robots["leader"];
    assert!(leader.write_timeouts >= 1, "{leader:?}");
    let json = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(json.contains("\"write_timeouts\""), "summary.json counts them");
}

/// Fills a tty's output buffer from a non-blocking handle of its own, with chain
/// ends (`0x00`: harmless empty chains if the robot ever reads them), in smaller
/// and smaller writes (the kernel's buffers have room for a few bytes after they
/// refuse a kilobyte), until it has taken not one byte for 300 ms; returns the
/// bytes it took.
fn fill_tty(path: &Path) -> usize {
    use std::os::unix::fs::OpenOptionsExt;
    let nonblock = (rustix::fs::OFlags::NONBLOCK | rustix::fs::OFlags::NOCTTY).bits() as i32;
    let mut f = std::fs::OpenOptions::new().write(true).custom_flags(nonblock).open(path).unwrap();
    let chunk = [0u8; 1024];
    let mut size = chunk.len();
    let mut total = 0;
    let until = Instant::now() + Duration::from_secs(3);
    let mut refused_since: Option<Instant> = None;
    while Instant::now() < until {
        match f.write(&chunk[..size]) {
            Ok(n) => {
                total += n;
                refused_since = None;
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                if size > 1 {
                    size = (size / 4).max(1);
                    continue;
                }
                let since = *refused_since.get_or_insert_with(Instant::now);
                if since.elapsed() > Duration::from_millis(300) {
                    break;
                }
                std::thread::sleep(Duration::from_millis(5));
            }
            Err(e) => panic!("{e}"),
        }
    }
    total
}
