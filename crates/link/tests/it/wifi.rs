use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use wallfollow_wire::wifi::{Command, Reply, ReplyDecoder};

use crate::common::{TempDir, shipped, start};

fn connect(url: &str) -> TcpStream {
    let addr = url.strip_prefix("tcp://").unwrap();
    let s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    s
}

#[test]
fn wifi_is_silent_until_commanded_then_streams() {
    let dir = TempDir::new("wifi");
    let s = shipped("paper-fig4.toml", &["experiment.duration_s=30"]);
    let fake = start(s, &[("leader", "tcp://127.0.0.1:0")], false, &dir.0);
    let mut sock = connect(fake.url("leader"));
    // nothing before the first packet
    sock.set_read_timeout(Some(Duration::from_millis(200))).unwrap();
    let mut b = [0u8; 64];
    assert!(sock.read(&mut b).is_err(), "the robot spoke first");
    sock.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    sock.write_all(&Command::sensors_and_speeds(300, 300).to_bytes()).unwrap();
    // then it streams: many sensor packets for one command
    let mut dec = ReplyDecoder::new();
    let mut packets = Vec::new();
    let t0 = Instant::now();
    while packets.len() < 10 && t0.elapsed() < Duration::from_secs(5) {
        let n = sock.read(&mut b).unwrap();
        for r in dec.feed(&b[..n]) {
            if let Reply::Sensors(p) = r {
                packets.push(p);
            }
        }
    }
    assert!(packets.len() >= 10, "{} packets", packets.len());
    assert_eq!(dec.stats().malformed, 0);
    // the wheels turn at the commanded speed
    assert!(packets.last().unwrap().steps[0] > packets[0].steps[0]);
    // the link drops: the robot keeps driving
    drop(sock);
    let before = {
        let mut s2 = connect(fake.url("leader"));
        s2.write_all(&Command { request: 2, ..Command::sensors_and_speeds(300, 300) }.to_bytes()).unwrap();
        first_packet(&mut s2).steps[0]
    };
    std::thread::sleep(Duration::from_millis(300));
    let mut s3 = connect(fake.url("leader"));
    // a command that only asks (speeds 300 again so nothing changes)
    s3.write_all(&Command::sensors_and_speeds(300, 300).to_bytes()).unwrap();
    let after = first_packet(&mut s3).steps[0];
    assert!(after > before + 50, "{before} -> {after}");
    let report = fake.finish();
    assert!(report.commands.iter().all(|c| c.command == "wifi" && c.left_steps_s == 300));
}

fn first_packet(s: &mut TcpStream) -> wallfollow_wire::SensorPacket {
    let mut dec = ReplyDecoder::new();
    let mut b = [0u8; 256];
    loop {
        let n = s.read(&mut b).unwrap();
        for r in dec.feed(&b[..n]) {
            if let Reply::Sensors(p) = r {
                return p;
            }
        }
    }
}

#[test]
fn wifi_lockstep_answers_each_packet_once() {
    let dir = TempDir::new("wifi-lock");
    let s = shipped("paper-fig4.toml", &["experiment.duration_s=5"]);
    let fake = start(s, &[("leader", "tcp://127.0.0.1:0")], true, &dir.0);
    let mut sock = connect(fake.url("leader"));
    let mut dec = ReplyDecoder::new();
    let mut b = [0u8; 256];
    for k in 0..20u64 {
        // request 0: an empty reply, and no step
        let c = if k % 2 == 0 {
            Command::sensors_and_speeds(400, 400)
        } else {
            Command { request: 0, ..Command::sensors_and_speeds(400, 400) }
        };
        sock.write_all(&c.to_bytes()).unwrap();
        let mut got = None;
        while got.is_none() {
            let n = sock.read(&mut b).unwrap();
            for r in dec.feed(&b[..n]) {
                got = Some(r.clone_kind());
            }
        }
        assert_eq!(got.unwrap(), if k % 2 == 0 { "sensors" } else { "empty" });
    }
    let report = fake.finish();
    assert_eq!(report.result.steps, 10);
}

trait Kind {
    fn clone_kind(&self) -> &'static str;
}

impl Kind for Reply<'_> {
    fn clone_kind(&self) -> &'static str {
        match self {
            Reply::Sensors(_) => "sensors",
            Reply::Empty => "empty",
            Reply::ImageChunk { .. } | Reply::ImageEnd => "image",
        }
    }
}
