use std::io::{Read, Write};
use std::path::PathBuf;

use wallfollow_wire::Actuators;
use wallfollow_wire::rab::{MESSAGE_REGS, RabMessage};
use wallfollow_wire::sercom::{BANNER, Chain, Command, RAB_I2C_ADDR, Reply};

use crate::common::{TempDir, shipped, start};
use wallfollow_link::transport::{LinkUrl, Serial};

fn open(url: &str) -> Serial {
    let LinkUrl::Serial(path) = url.parse::<LinkUrl>().unwrap() else { panic!("{url} is not serial") };
    assert!(PathBuf::from(&path).starts_with("/dev/pts"), "{url}");
    Serial::open(&path).unwrap()
}

fn exchange(port: &mut Serial, chain: &Chain) -> Vec<Reply> {
    port.write_all(&chain.encode()).unwrap();
    let mut reply = vec![0u8; chain.reply_len()];
    port.read_exact(&mut reply).unwrap();
    chain.decode_reply(&reply).unwrap().map(|(_, r)| r).collect()
}

/// One period of a driver: every sensor, the R&B board drained, and the speeds.
fn period(left: i16, right: i16) -> Chain {
    let mut c = Chain::new()
        .with(Command::SetAllActuators(Actuators::speeds(left, right)))
        .with(Command::GetAllSensors)
        .with(Command::GetProximity)
        .with(Command::GetSteps)
        .with(Command::GetSpeed);
    for _ in 0..3 {
        for reg in 0..MESSAGE_REGS as u8 {
            c.push(Command::I2cRead { addr: RAB_I2C_ADDR, reg });
        }
    }
    c
}

#[test]
fn a_sercom_chain_over_a_pty_gets_the_firmwares_bytes() {
    let dir = TempDir::new("chain");
    let s = shipped("paper-fig4.toml", &["experiment.duration_s=5"]);
    let dt = s.world.dt_s;
    let fake = start(s, &[("leader", "pty")], true, &dir.0);
    let mut port = open(fake.url("leader"));
    // the start-up banner comes first, whole
    let mut banner = vec![0u8; BANNER.len()];
    port.read_exact(&mut banner).unwrap();
    assert_eq!(banner, BANNER);
    // a chain without replies gets nothing; the proximity mode is acknowledged
    let acks = exchange(
        &mut port,
        &Chain::new()
            .with(Command::SetSpeed { left: 0, right: 0 })
            .with(Command::SetProximityMode(wallfollow_wire::sercom::ProximityMode::Slow)),
    );
    assert_eq!(acks, vec![Reply::Nothing, Reply::Ack(0)]);
    let mut heard = Vec::new();
    let periods = 40;
    for k in 1..=periods {
        let r = exchange(&mut port, &period(800, 1500));
        let Reply::AllSensors(p) = r[1] else { panic!("{:?}", r[1]) };
        assert_eq!(r[2], Reply::Proximity(p.prox));
        assert_eq!(r[3], Reply::Steps(p.steps));
        // the firmware clamps at 1100 steps/s
        assert_eq!(r[4], Reply::Speed([800, 1100]));
        // request k - 1 is answered at the start of step k - 1: k - 1 steps done,
        // each at 800 steps/s (the speeds set before a request are the previous
        // period's command)
        let want = 800.0 * dt * (k - 1) as f64;
        assert!((f64::from(p.steps[0]) - want).abs() <= 0.05 * want + 1.0, "{k}: {:?} vs {want}", p.steps);
        assert!(k == 1 || p.steps[1] > p.steps[0], "{k}: {:?}", p.steps);
        for m in r[5..].chunks(MESSAGE_REGS) {
            let mut regs = [0u8; MESSAGE_REGS];
            for (i, x) in m.iter().enumerate() {
                let Reply::I2c(v) = x else { panic!("{x:?}") };
                regs[i] = *v;
            }
            if let Some(msg) = RabMessage::from_registers(&regs) {
                heard.push(msg);
            }
        }
    }
    let report = fake.finish();
    assert_eq!(report.result.steps, periods);
    // the leader hears its own signal back from the wall on its right: signed bearings
    assert!(!heard.is_empty());
    assert!(heard.iter().all(|m| m.data == 0), "the leader's own id");
    assert!(heard.iter().any(|m| m.bearing < 0), "{heard:?}");
    // every speed command is in the log, as received
    assert_eq!(report.commands.len() as u64, 1 + periods);
    assert_eq!(report.commands[1].right_steps_s, 1500);
    let log = std::fs::read_to_string(dir.0.join("commands.csv")).unwrap();
    assert!(log.starts_with("wall_s,step,sim_t_s,robot,command,left_steps_s,right_steps_s\n"));
    assert_eq!(log.lines().count() as u64, 2 + periods);
    assert!(dir.0.join("trajectory.csv").exists() && dir.0.join("summary.json").exists());
}

/// Drives the leader of paper-fig4 for `periods` lockstep periods and returns the
/// ground truth files.
fn lockstep_run(tag: &str, periods: usize) -> (Vec<u8>, Vec<u8>, Vec<u8>) {
    let dir = TempDir::new(tag);
    let s = shipped("paper-fig4.toml", &["experiment.duration_s=10"]);
    let fake = start(s, &[("leader", "pty")], true, &dir.0);
    let mut port = open(fake.url("leader"));
    let mut banner = vec![0u8; BANNER.len()];
    port.read_exact(&mut banner).unwrap();
    let mut cmd = (0i16, 0i16);
    for _ in 0..periods {
        let r = exchange(&mut port, &period(cmd.0, cmd.1));
        let Reply::AllSensors(p) = r[1] else { panic!() };
        // a reactive rule on the sensors: steer off the right-hand IR
        let right = i32::from(p.prox[1]) + i32::from(p.prox[2]);
        cmd = (500 - (right / 4).min(400) as i16, 500);
    }
    fake.finish();
    let read = |n: &str| std::fs::read(dir.0.join(n)).unwrap();
    (read("trajectory.csv"), read("detections.csv"), read("summary.json"))
}

#[test]
fn lockstep_runs_are_deterministic() {
    let a = lockstep_run("det-a", 60);
    let b = lockstep_run("det-b", 60);
    assert_eq!(a.0, b.0, "trajectory.csv");
    assert_eq!(a.1, b.1, "detections.csv");
    assert_eq!(a.2, b.2, "summary.json");
    let traj = String::from_utf8(a.0).unwrap();
    // header + one row per step, the commanded speeds (rad/s) in it
    assert_eq!(traj.lines().count(), 61);
    assert!(traj.lines().nth(1).unwrap().contains(",link,"));
}

#[test]
fn lockstep_waits_for_every_linked_robot() {
    use std::sync::mpsc;
    use std::time::Duration;
    use wallfollow_wire::wifi::{Command as Wifi, Reply as WifiReply, ReplyDecoder};
    let dir = TempDir::new("both");
    let s = shipped("paper-fig5.toml", &["experiment.duration_s=5"]);
    let fake = start(s, &[("leader", "pty"), ("follower", "tcp://127.0.0.1:0")], true, &dir.0);
    let mut port = open(fake.url("leader"));
    let mut banner = vec![0u8; BANNER.len()];
    port.read_exact(&mut banner).unwrap();
    let (tx, rx) = mpsc::channel();
    let leader = std::thread::spawn(move || {
        for _ in 0..3 {
            let r = exchange(&mut port, &Chain::new().with(Command::GetSteps));
            tx.send(r).unwrap();
            // the period's command, as a driver sends it after the reply (the world
            // senses the follower after the leader has its command)
            port.write_all(&Chain::new().with(Command::SetSpeed { left: 100, right: 100 }).encode()).unwrap();
        }
    });
    // the leader asked: nothing moves until the follower asks too
    assert!(rx.recv_timeout(Duration::from_millis(300)).is_err());
    let addr = fake.url("follower").strip_prefix("tcp://").unwrap().to_owned();
    let mut sock = std::net::TcpStream::connect(addr).unwrap();
    let mut dec = ReplyDecoder::new();
    let mut b = [0u8; 256];
    for _ in 0..3 {
        sock.write_all(&Wifi::sensors_and_speeds(200, 200).to_bytes()).unwrap();
        let mut got = false;
        while !got {
            let n = sock.read(&mut b).unwrap();
            got = dec.feed(&b[..n]).any(|r| matches!(r, WifiReply::Sensors(_)));
        }
        assert!(rx.recv_timeout(Duration::from_secs(5)).is_ok());
    }
    leader.join().unwrap();
    assert_eq!(fake.finish().result.steps, 3);
}

#[test]
fn the_driver_sets_fast_proximity_sampling_when_it_connects() {
    use std::sync::atomic::AtomicBool;
    use wallfollow_link::driver::{self, Connect, DriveOptions, PROXIMITY_MODE};
    use wallfollow_wire::sercom::ProximityMode;
    assert_eq!(PROXIMITY_MODE, ProximityMode::Fast, "the firmware's boot mode, 100 Hz");
    let dir = TempDir::new("prox-mode");
    let s = shipped("paper-fig4.toml", &["experiment.duration_s=10"]);
    let fake = start(s, &[("leader", "pty")], true, &dir.0.join("fake"));
    let d = shipped("paper-fig4.toml", &["experiment.duration_s=0.32"]);
    let c: Connect = format!("leader={}", fake.url("leader")).parse().unwrap();
    let urls = driver::plan(&d, &[c]).unwrap();
    let opts = DriveOptions { lockstep: true, reconnect_s: 1.0 };
    let r = driver::drive(&d, &urls, &dir.0.join("robot"), opts, &AtomicBool::new(false)).unwrap();
    assert!(r.error.is_none(), "{:?}", r.error);
    let report = fake.finish();
    assert_eq!(report.proximity_modes, vec![("leader".to_owned(), Some(ProximityMode::Fast))]);
    assert_eq!(report.counters[0].1, 0, "the fake took every byte the driver sent");
}
