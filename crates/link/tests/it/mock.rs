//! A scripted robot for the driver's tests: advanced sercom on a pseudo-terminal
//! or the WiFi protocol on a loopback TCP port, lockstep (each sensor request
//! advances its step counters by one period at the last speeds), with the faults
//! the driver must survive, and a log of every speed command it received with
//! the time it arrived.

use std::io::{Read, Write};
use std::net::TcpListener;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use wallfollow_link::transport::Pty;
use wallfollow_wire::rab::RegisterFile;
use wallfollow_wire::sercom::{self, ChainParser, Command, Event, Reply};
use wallfollow_wire::wifi::{self, CommandDecoder};
use wallfollow_wire::{RabMessage, SensorPacket};

/// What goes wrong, from which sensor request on (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// Stops answering (keeps reading and logging commands).
    Stall,
    /// Answers with only half its reply, once.
    Truncate,
    /// Answers with garbage bytes after its reply, once.
    Garbage,
    /// Answers after a delay, once.
    Delay(Duration),
    /// Closes the link.
    Drop,
}

/// The mock's script.
#[derive(Debug, Clone)]
pub struct Script {
    /// Proximity values to report.
    pub prox: [u16; 8],
    /// R&B messages queued before every sensor request.
    pub rab: Vec<RabMessage>,
    /// Period, s (step counters advance by speed x dt per request).
    pub dt_s: f64,
    /// A fault and the request it starts at.
    pub fault: Option<(u64, FaultKind)>,
}

impl Default for Script {
    fn default() -> Self {
        Self { prox: [0; 8], rab: Vec::new(), dt_s: 0.032, fault: None }
    }
}

/// What the mock saw.
#[derive(Debug, Default)]
pub struct Log {
    /// Every speed command: arrival, left, right (steps/s).
    pub speeds: Vec<(Instant, i16, i16)>,
    /// When each good sensor reply was sent.
    pub replies: Vec<Instant>,
    /// Sensor requests received.
    pub requests: u64,
}

/// A running mock.
pub struct Mock {
    /// The URL to give `--connect`.
    pub url: String,
    /// Its log.
    pub log: Arc<Mutex<Log>>,
    _thread: JoinHandle<()>,
}

struct State {
    script: Script,
    steps: [f64; 2],
    speed: [i16; 2],
    rab: RegisterFile,
}

impl State {
    fn new(script: Script) -> Self {
        Self { script, steps: [0.0; 2], speed: [0; 2], rab: RegisterFile::new() }
    }

    /// The world one request later: the counters advance, the board's queue refills.
    fn sensors(&mut self) -> SensorPacket {
        for k in 0..2 {
            self.steps[k] += f64::from(self.speed[k]) * self.script.dt_s;
        }
        self.rab.clear();
        for m in &self.script.rab {
            self.rab.push(*m);
        }
        SensorPacket {
            prox: self.script.prox,
            steps: [self.steps[0].round() as i64 as i16, self.steps[1].round() as i64 as i16],
            ..SensorPacket::default()
        }
    }

    fn fault(&mut self, request: u64) -> Option<FaultKind> {
        match self.script.fault {
            Some((at, f @ (FaultKind::Stall | FaultKind::Drop))) if request >= at => Some(f),
            Some((at, f)) if request == at => Some(f),
            _ => None,
        }
    }
}

impl Mock {
    /// A sercom robot on a fresh pty (it prints the banner first).
    pub fn sercom(script: Script) -> Self {
        let pty = Pty::open().expect("pty");
        let url = format!("serial://{}", pty.path.display());
        let log = Arc::new(Mutex::new(Log::default()));
        let l = Arc::clone(&log);
        let thread = std::thread::spawn(move || serve_sercom(pty, script, &l));
        Self { url, log, _thread: thread }
    }

    /// A WiFi robot on 127.0.0.1 (one client; replies once per command).
    pub fn wifi(script: Script) -> Self {
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
        let url = format!("tcp://127.0.0.1:{}", listener.local_addr().unwrap().port());
        let log = Arc::new(Mutex::new(Log::default()));
        let l = Arc::clone(&log);
        let thread = std::thread::spawn(move || serve_wifi(listener, script, &l));
        Self { url, log, _thread: thread }
    }

    /// The log so far.
    pub fn log(&self) -> std::sync::MutexGuard<'_, Log> {
        self.log.lock().unwrap()
    }
}

fn serve_sercom(pty: Pty, script: Script, log: &Mutex<Log>) {
    // the pty (master and the slave it holds open) lives as long as this thread
    let mut rd = pty.master.try_clone().unwrap();
    let mut wr = pty.master.try_clone().unwrap();
    let _ = wr.write_all(sercom::BANNER);
    let mut st = State::new(script);
    let mut parser = ChainParser::new();
    let mut replies = Vec::new();
    let mut buf = [0u8; 4096];
    let mut request = 0u64;
    let mut fault = None;
    loop {
        let n = match rd.read(&mut buf) {
            Ok(0) | Err(_) => return,
            Ok(n) => n,
        };
        let mut input = &buf[..n];
        while let Some(ev) = parser.next_event(&mut input) {
            match ev {
                Event::Command(c) => {
                    match c {
                        Command::SetSpeed { left, right } => {
                            st.speed = [left, right];
                            log.lock().unwrap().speeds.push((Instant::now(), left, right));
                        }
                        Command::GetAllSensors => {
                            fault = st.fault(request);
                            request += 1;
                            log.lock().unwrap().requests = request;
                        }
                        _ => {}
                    }
                    let reply = match c {
                        Command::GetAllSensors => Reply::AllSensors(st.sensors()),
                        Command::GetSpeed => Reply::Speed(st.speed),
                        Command::I2cRead { addr: sercom::RAB_I2C_ADDR, reg } => Reply::I2c(st.rab.read(reg)),
                        c => c.decode_reply(&vec![0u8; c.reply_len()]).unwrap(),
                    };
                    reply.encode_into(&mut replies);
                }
                Event::End => {
                    let mut out = std::mem::take(&mut replies);
                    let good = out.len() >= 103;
                    if matches!(fault, Some(FaultKind::Stall)) {
                        // silent from now on, whatever is asked
                        continue;
                    }
                    match fault.take() {
                        Some(FaultKind::Drop) => return,
                        Some(FaultKind::Truncate) => out.truncate(out.len() / 2),
                        Some(FaultKind::Garbage) => out.extend_from_slice(&[0x55; 7]),
                        Some(FaultKind::Delay(d)) => {
                            // written late by another thread: commands are still read
                            let mut w = wr.try_clone().unwrap();
                            std::thread::spawn(move || {
                                std::thread::sleep(d);
                                let _ = w.write_all(&out);
                            });
                            continue;
                        }
                        _ => {}
                    }
                    if !out.is_empty() && wr.write_all(&out).is_err() {
                        return;
                    }
                    if good {
                        log.lock().unwrap().replies.push(Instant::now());
                    }
                }
                Event::Unknown(_) | Event::AsciiLine => {}
            }
        }
    }
}

fn serve_wifi(listener: TcpListener, script: Script, log: &Mutex<Log>) {
    let mut st = State::new(script);
    let mut request = 0u64;
    while let Ok((sock, _)) = listener.accept() {
        let mut rd = sock.try_clone().unwrap();
        let mut wr = sock;
        let mut dec = CommandDecoder::new();
        let mut buf = [0u8; 4096];
        loop {
            let n = match rd.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(n) => n,
            };
            let mut input = &buf[..n];
            while let Some(c) = dec.next_command(&mut input) {
                st.speed = [c.actuators.left_steps_s, c.actuators.right_steps_s];
                log.lock().unwrap().speeds.push((Instant::now(), st.speed[0], st.speed[1]));
                if c.request & wifi::REQUEST_SENSORS == 0 {
                    continue;
                }
                let fault = st.fault(request);
                request += 1;
                log.lock().unwrap().requests = request;
                let mut out = vec![wifi::HEADER_SENSORS];
                out.extend_from_slice(&st.sensors().encode_wifi());
                match fault {
                    Some(FaultKind::Stall) => continue,
                    Some(FaultKind::Drop) => return,
                    Some(FaultKind::Truncate) => out.truncate(out.len() / 2),
                    Some(FaultKind::Garbage) => out.splice(0..0, [0x55u8; 7]).for_each(drop),
                    Some(FaultKind::Delay(d)) => {
                        let mut w = wr.try_clone().unwrap();
                        std::thread::spawn(move || {
                            std::thread::sleep(d);
                            let _ = w.write_all(&out);
                        });
                        continue;
                    }
                    None => {}
                }
                if wr.write_all(&out).is_err() {
                    break;
                }
                log.lock().unwrap().replies.push(Instant::now());
            }
        }
    }
}
