//! The driver against [`crate::mock`] robots: what it sends, what it writes, and
//! how it stops a robot when the link fails.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use wallfollow_experiment::scenario::{self, Scenario};
use wallfollow_link::driver::{self, Connect, DriveError, DriveOptions, STOP_AFTER};
use wallfollow_wire::RabMessage;

use crate::mock::{FaultKind, Mock, Script};

/// A leader (wall follower, needs R&B) and a Braitenberg robot (does not).
fn scenario(duration_s: f64) -> Scenario {
    let text = format!(
        r#"
name = "driver-test"
[experiment]
duration_s = {duration_s}
seed = 1
[[arena.walls]]
points = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
closed = true
[[robots]]
name = "leader"
pose = [0.3, 0.07, 0.0]
controller = "wall_follow"
[robots.wall_follow]
side = "right"
[[robots]]
name = "wanderer"
pose = [0.5, 0.5, 0.0]
controller = "braitenberg"
"#
    );
    scenario::parse(&text, "driver-test.toml", &[], None).unwrap()
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wallfollow-driver-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn connects(pairs: &[(&str, &str)]) -> Vec<Connect> {
    pairs.iter().map(|(n, u)| format!("{n}={u}").parse().unwrap()).collect()
}

fn lockstep(reconnect_s: f64) -> DriveOptions {
    DriveOptions { lockstep: true, reconnect_s }
}

/// The wall return a leader 5 cm from a wall on its right receives: its own id,
/// bearing -pi/2 (a negative bearing, signed on the wire).
fn wall_return() -> RabMessage {
    let cal = wallfollow_wire::RangeCalibration::default();
    RabMessage::from_detection(0, 0.10, -std::f64::consts::FRAC_PI_2, &cal)
}

fn read(dir: &std::path::Path, f: &str) -> String {
    std::fs::read_to_string(dir.join(f)).unwrap()
}

#[test]
fn plan_refuses_missing_unknown_doubled_links_and_rab_over_wifi() {
    let s = scenario(1.0);
    let e = driver::plan(&s, &connects(&[("leader", "serial:///dev/null")])).unwrap_err();
    assert!(matches!(&e, DriveError::MissingLink { robot } if robot == "wanderer"), "{e}");
    let e = driver::plan(&s, &connects(&[("leadr", "tcp://h")])).unwrap_err();
    assert!(e.to_string().contains("robots are: leader, wanderer"), "{e}");
    let two = connects(&[("leader", "tcp://a"), ("leader", "tcp://b")]);
    assert!(matches!(driver::plan(&s, &two), Err(DriveError::Duplicate(_))));
    let e =
        driver::plan(&s, &connects(&[("leader", "tcp://10.0.0.9"), ("wanderer", "tcp://x")])).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, DriveError::NeedsRab { .. }));
    assert!(msg.contains("serial:///dev/rfcomm0") && msg.contains("robot leader"), "{msg}");
    // the Braitenberg robot may use WiFi
    let ok = driver::plan(&s, &connects(&[("leader", "serial:///dev/x"), ("wanderer", "tcp://x")])).unwrap();
    assert_eq!(ok.len(), 2);
    // and so may the IR wall follower
    let set = [
        "robots.leader.wall_follow.sensing=ir".parse().unwrap(),
        "robots.leader.wall_follow.distance_m=0.03".parse().unwrap(),
    ];
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-fig4.toml"),
    )
    .unwrap();
    let ir = scenario::parse(&text, "paper-fig4.toml", &set, None).unwrap();
    assert_eq!(driver::plan(&ir, &connects(&[("leader", "tcp://127.0.0.1")])).unwrap().len(), 1);
}

#[test]
fn lockstep_run_over_sercom_and_wifi_writes_every_file_and_stops_the_robots() {
    let s = scenario(0.32);
    let leader = Mock::sercom(Script { rab: vec![wall_return()], ..Script::default() });
    let wanderer = Mock::wifi(Script { prox: [0, 0, 0, 0, 0, 0, 0, 900], ..Script::default() });
    let urls = driver::plan(&s, &connects(&[("leader", &leader.url), ("wanderer", &wanderer.url)])).unwrap();
    let out = out_dir("lockstep");
    let r = driver::drive(&s, &urls, &out, lockstep(1.0), &AtomicBool::new(false)).unwrap();
    assert!(r.error.is_none(), "{:?}", r.error);
    for name in ["leader", "wanderer"] {
        let rs = &r.summary.robots[name];
        assert_eq!((rs.periods, rs.good_periods, rs.stops), (10, 10, 0), "{name}: {rs:?}");
    }
    assert_eq!(r.summary.robots["leader"].detections, 10);
    for m in [&leader, &wanderer] {
        let log = m.log();
        assert_eq!(log.requests, 10);
        let &(_, l, r) = log.speeds.last().unwrap();
        assert_eq!((l, r), (0, 0), "the last command stops the robot");
        assert!(log.speeds.iter().any(|&(_, l, r)| l != 0 || r != 0), "the robot was driven");
        assert!(log.speeds.iter().all(|&(_, l, r)| l.abs() <= 1100 && r.abs() <= 1100));
    }
    let traj = read(&out, "trajectory.csv");
    assert!(traj.starts_with("t,robot,x,y,theta,mode,left_rad_s"));
    assert_eq!(traj.lines().count(), 1 + 20);
    let det = read(&out, "detections.csv");
    assert_eq!(det.lines().count(), 1 + 10);
    // the signed bearing came through: -pi/2, not 2pi - pi/2
    assert!(det.lines().nth(1).unwrap().contains(",leader,-1.570"), "{det}");
    let link = read(&out, "link.csv");
    assert_eq!(link.lines().count(), 1 + 20);
    assert!(link.lines().skip(1).all(|l| l.ends_with(",0,ok")), "{link}");
    let summary: serde_json::Value = serde_json::from_str(&read(&out, "summary.json")).unwrap();
    assert_eq!(summary["robots"]["leader"]["controller"], "wall_follow");
    // ir.csv: one row per period with a packet, its largest value trajectory.csv's ir_max
    let ir = read(&out, "ir.csv");
    assert!(ir.starts_with("t,robot,ir0,ir1,ir2,ir3,ir4,ir5,ir6,ir7\n"), "{ir}");
    assert_eq!(ir.lines().count(), 1 + 20);
    for (i, t) in ir.lines().skip(1).zip(traj.lines().skip(1)) {
        let i: Vec<&str> = i.split(',').collect();
        let t: Vec<&str> = t.split(',').collect();
        assert_eq!(i[..2], t[..2], "same time and robot");
        let max = i[2..].iter().map(|v| v.parse::<u16>().unwrap()).max().unwrap();
        assert_eq!(max.to_string(), t[10], "ir_max of {i:?}");
    }
    let world: serde_json::Value = serde_json::from_str(&read(&out, "world.json")).unwrap();
    assert_eq!(world["source"], "robot");
    assert_eq!(world["robots"][0]["name"], "leader");
}

/// The time from the last good reply the mock sent to the first zero-speed
/// command it got after it.
fn stop_latency(m: &Mock) -> Duration {
    let log = m.log();
    let last_reply = *log.replies.last().expect("some replies");
    let zero = log
        .speeds
        .iter()
        .find(|&&(t, l, r)| t >= last_reply && l == 0 && r == 0)
        .expect("a zero-speed command after the last reply")
        .0;
    zero - last_reply
}

fn fault_run(kind: FaultKind, wifi: bool) -> (Mock, driver::DriveResult, Duration) {
    let s = scenario(0.64);
    let script = Script { rab: vec![wall_return()], fault: Some((5, kind)), ..Script::default() };
    let leader = Mock::sercom(Script { fault: None, ..script.clone() });
    let wanderer = if wifi { Mock::wifi(script) } else { Mock::sercom(script) };
    let urls = driver::plan(&s, &connects(&[("leader", &leader.url), ("wanderer", &wanderer.url)])).unwrap();
    let out = out_dir(&format!("{kind:?}-{wifi}").replace(|c: char| !c.is_alphanumeric(), "_"));
    let t = Instant::now();
    let r = driver::drive(&s, &urls, &out, lockstep(0.5), &AtomicBool::new(false)).unwrap();
    (wanderer, r, t.elapsed())
}

#[test]
fn a_stalled_robot_is_stopped_within_200_ms_and_the_run_ends_with_a_clear_error() {
    for wifi in [false, true] {
        let (m, r, took) = fault_run(FaultKind::Stall, wifi);
        let latency = stop_latency(&m);
        eprintln!("stall, wifi {wifi}: zero speeds {latency:?} after the last good packet");
        assert!(latency < STOP_AFTER, "wifi {wifi}: stopped {latency:?} after the last good packet");
        let e = r.error.expect("a stalled link ends the run");
        let msg = e.to_string();
        assert!(matches!(e, DriveError::LinkLost { .. }), "{msg}");
        assert!(msg.contains("robot wanderer") && msg.contains("zero speeds were sent"), "{msg}");
        assert!(took < Duration::from_secs(5), "{took:?}");
        assert_eq!(r.summary.robots["wanderer"].good_periods, 5);
    }
}

#[test]
fn a_dropped_link_stops_the_robot_then_gives_up() {
    for wifi in [false, true] {
        let (m, r, _) = fault_run(FaultKind::Drop, wifi);
        let log = m.log();
        // the link is gone: the last command the robot got was the one before the drop
        assert!(!log.speeds.is_empty());
        drop(log);
        let e = r.error.expect("a dropped link that does not come back ends the run");
        assert!(e.to_string().contains("was not back after 0.5 s"), "{e}");
    }
}

#[test]
fn truncated_garbage_and_delayed_replies_are_skipped_and_the_run_goes_on() {
    for kind in [FaultKind::Truncate, FaultKind::Garbage, FaultKind::Delay(Duration::from_millis(400))] {
        for wifi in [false, true] {
            let (m, r, _) = fault_run(kind, wifi);
            assert!(r.error.is_none(), "{kind:?} wifi {wifi}: {:?}", r.error);
            let w = &r.summary.robots["wanderer"];
            assert_eq!(w.periods, 20, "{kind:?} wifi {wifi}: {w:?}");
            assert!(w.good_periods >= 17, "{kind:?} wifi {wifi}: {w:?}");
            let log = m.log();
            // after the bad reply the robot got a zero within 200 ms of the last good one
            let bad_at = log.replies[4];
            let zero = log.speeds.iter().find(|&&(t, l, r)| t > bad_at && l == 0 && r == 0);
            if w.stops > 0 {
                let zero = zero.expect("a stop after the bad reply").0;
                eprintln!(
                    "{kind:?}, wifi {wifi}: zero speeds {:?} after the last good packet",
                    zero - bad_at
                );
                assert!(zero - bad_at < STOP_AFTER, "{kind:?} wifi {wifi}: {:?}", zero - bad_at);
            }
        }
    }
}

#[test]
fn real_time_run_keeps_the_period_over_a_serial_link() {
    // 2 s at the paper's 32 ms over a pty, paced by the clock
    let s = scenario(2.0);
    let leader = Mock::sercom(Script { rab: vec![wall_return()], ..Script::default() });
    let wanderer = Mock::sercom(Script::default());
    let urls = driver::plan(&s, &connects(&[("leader", &leader.url), ("wanderer", &wanderer.url)])).unwrap();
    let out = out_dir("real-time");
    let t = Instant::now();
    let opts = DriveOptions { lockstep: false, reconnect_s: 1.0 };
    let r = driver::drive(&s, &urls, &out, opts, &AtomicBool::new(false)).unwrap();
    let took = t.elapsed();
    assert!(r.error.is_none(), "{:?}", r.error);
    assert!(took >= Duration::from_millis(1900) && took < Duration::from_secs(4), "{took:?}");
    for (name, rs) in &r.summary.robots {
        assert_eq!(rs.periods, 63, "{name}");
        eprintln!(
            "{name}: late {} of {} periods, rtt p99 {:.2} ms",
            rs.late_periods, rs.periods, rs.rtt_ms_p99
        );
        // a loaded 2-core CI machine may miss a few; the target (< 1%) is measured in docs/robots.md
        assert!(rs.late_fraction < 0.1, "{name}: {rs:?}");
        assert_eq!(rs.stops, 0, "{name}: {rs:?}");
    }
    let log = leader.log();
    let &(_, l, r) = log.speeds.last().unwrap();
    assert_eq!((l, r), (0, 0));
}
