//! One robot's link as the driver uses it: get this period's sensors, send wheel
//! speeds, stop, reconnect. Two kinds: advanced sercom v2 over a serial port
//! ([`SercomLink`], Bluetooth rfcomm, USB or a pty) and the WiFi protocol over TCP
//! ([`WifiLink`]).
//!
//! Both read on a thread of their own, so that every wait has an exact deadline
//! (a tty's read timeout counts in tenths of a second, too coarse for the 200 ms
//! stop rule) and so that the WiFi stream, which the firmware sends without being
//! asked, never piles up in the socket: the WiFi reader keeps only the newest
//! sensor packet.

use std::io::{self, Read, Write};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use wallfollow_wire::rab::{self, MESSAGE_REGS, QUEUE_LEN};
use wallfollow_wire::sercom::{self, Chain, Command, ProximityMode, RAB_I2C_ADDR, Reply, SyncScanner};
use wallfollow_wire::wifi::{self, ReplyDecoder};
use wallfollow_wire::{RabMessage, SensorPacket};

use crate::transport::{self, LinkUrl, Transport};

/// What one period's read gave.
#[derive(Debug, Clone)]
pub struct Sensed {
    /// The sensor packet (IR, motor steps, ...).
    pub packet: SensorPacket,
    /// The R&B board's messages this period, in the order the board queued them.
    pub rab: Vec<RabMessage>,
    /// From sending the request to the last byte of its reply (sercom), or from
    /// the previous command to the packet's arrival (WiFi).
    pub rtt: Duration,
}

/// Why a period got no fresh sensors.
#[derive(Debug, thiserror::Error)]
pub enum Fault {
    /// Nothing (or not all of a reply) arrived by the deadline.
    #[error("no reply in time ({got} of {expected} bytes)")]
    Timeout {
        /// Bytes that did arrive.
        got: usize,
        /// Bytes expected.
        expected: usize,
    },
    /// Bytes that fit no reply (more than was asked for, or no sync).
    #[error("malformed reply: {0}")]
    Malformed(&'static str),
    /// The link is gone (end of file, I/O error).
    #[error("link closed: {0}")]
    Closed(String),
    /// A write did not go out within [`WRITE_TIMEOUT`]: the robot stopped reading
    /// and its tty buffer or socket window is full.
    #[error("the robot took no bytes within {} ms (it stopped reading its link)", WRITE_TIMEOUT.as_millis())]
    WriteTimeout,
}

/// How long one write to a robot may wait for the link to take its bytes. A
/// robot that stopped reading fills its tty buffer (or TCP window), and a
/// blocking write would then hang the control loop past the 200 ms stop rule; so
/// writes give up after this (counted, `write_timeout` in link.csv) and the
/// period takes the safe stop path.
pub const WRITE_TIMEOUT: Duration = Duration::from_millis(40);

/// The proximity sampling the driver sets at connect (sercom `0xF0`, argument 1 =
/// fast). The firmware starts sampling fast (100 Hz) at boot (e-puck2
/// `src/main.c`, `proximity_start(FAST_UPDATE)`) and `run_asercom2` leaves it so,
/// but `0xF0` (`src/epuck1x/Asercom2.c`, case 0x10: `proximity_stop()`, then
/// `proximity_start(FAST_UPDATE)` for 1, `SLOW_UPDATE` (20 Hz) for 2, stopped for
/// anything else) persists across clients: a previous program may have left the
/// sensors stopped (frozen values) or slow (a fresh value only every 50 ms). The
/// controllers expect a fresh IR reading every 32 ms period, as the simulator
/// gives; both modes pulse the emitters for the same 0.3 ms, so the values are on
/// the same scale.
pub const PROXIMITY_MODE: ProximityMode = ProximityMode::Fast;

/// How long the proximity-mode command may take after the sync chain.
const PREPARE_WAIT: Duration = Duration::from_millis(300);

/// Whether an I/O error is a write that timed out.
fn timed_out(e: &io::Error) -> bool {
    matches!(e.kind(), io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut)
}

/// Counters of a link, for the link log.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkCounters {
    /// Bytes written.
    pub sent: u64,
    /// Bytes read.
    pub received: u64,
    /// Replies or stream stretches that were malformed (skipped).
    pub malformed: u64,
    /// Replies cut short.
    pub truncated: u64,
    /// Writes that timed out ([`WRITE_TIMEOUT`]).
    pub write_timeouts: u64,
}

/// A robot's link as the control loop uses it.
pub trait RobotLink: Send {
    /// This period's sensors, waiting at most until `deadline`; with `rab`, also
    /// polls the R&B board until its queue is empty (at most [`QUEUE_LEN`]).
    fn sense(&mut self, deadline: Instant, rab: bool) -> Result<Sensed, Fault>;
    /// Sends the wheel speeds, steps/s (already clamped). `more`: the next
    /// period's sensors are wanted (WiFi asks for them in the same packet; a
    /// simulated robot in lockstep advances its world on each such request).
    fn command(&mut self, left: i16, right: i16, more: bool) -> Result<(), Fault>;
    /// What the RGB LEDs show from the next [`Self::command`] on
    /// ([`crate::status`]): sent with it (over sercom only when it changed).
    fn show(&mut self, rgb: [u8; 12]);

    /// Zero speeds, asking for nothing.
    fn stop(&mut self) -> Result<(), Fault> {
        self.command(0, 0, false)
    }
    /// Re-establishes the protocol on a link that misbehaved (reopening it if it
    /// closed); sends zero speeds as its first act. Gives up at `deadline`.
    fn recover(&mut self, deadline: Instant) -> Result<(), Fault>;
    /// The counters so far.
    fn counters(&self) -> LinkCounters;
    /// Whether the link is known to be closed.
    fn closed(&self) -> bool;
}

/// Opens a link of the kind its URL says and brings it to a known state (zero
/// speeds sent, sercom's banner flushed).
pub fn open(url: &LinkUrl, deadline: Instant) -> Result<Box<dyn RobotLink>, Fault> {
    match url {
        LinkUrl::Tcp { .. } => Ok(Box::new(WifiLink::open(url.clone())?)),
        LinkUrl::Serial(_) => {
            let mut l = SercomLink::open(url.clone())?;
            l.prepare(deadline)?;
            Ok(Box::new(l))
        }
        LinkUrl::Pty => Err(Fault::Closed("a pty is served by a simulated robot, not connected to".into())),
    }
}

fn closed(e: &io::Error) -> Fault {
    Fault::Closed(e.to_string())
}

/// How long a reader thread blocks in one read before it looks at its quit flag.
const READ_POLL: Duration = Duration::from_millis(50);

/// A link that is quiet this long after the sync chain's reply has no stale bytes left.
const QUIET: Duration = Duration::from_millis(30);

// ---------------------------------------------------------------- sercom

/// Advanced sercom v2 over a serial port: one chain per request, replies after
/// the chain's `0x00` (`wallfollow_wire::sercom`).
pub struct SercomLink {
    url: LinkUrl,
    out: Option<Box<dyn Transport>>,
    rx: Option<Receiver<io::Result<Vec<u8>>>>,
    quit: Arc<AtomicBool>,
    reader: Option<JoinHandle<()>>,
    /// Bytes read but not yet part of a reply.
    pending: Vec<u8>,
    is_closed: bool,
    counters: LinkCounters,
    /// R&B slots asked for in the first chain of a period: one more than the
    /// messages last period, so a steady flow takes one round trip.
    slots: usize,
    /// What the RGB LEDs should show, and what they were last set to on this
    /// connection.
    leds: [u8; 12],
    leds_sent: Option<[u8; 12]>,
}

impl SercomLink {
    fn open(url: LinkUrl) -> Result<Self, Fault> {
        let mut l = Self {
            url,
            out: None,
            rx: None,
            quit: Arc::new(AtomicBool::new(false)),
            reader: None,
            pending: Vec::new(),
            is_closed: true,
            counters: LinkCounters::default(),
            slots: 1,
            leds: [0; 12],
            leds_sent: None,
        };
        l.connect()?;
        Ok(l)
    }

    fn connect(&mut self) -> Result<(), Fault> {
        self.disconnect();
        let mut t = transport::connect(&self.url).map_err(|e| closed(&e))?;
        t.set_read_timeout(Some(READ_POLL)).map_err(|e| closed(&e))?;
        t.set_write_timeout(Some(WRITE_TIMEOUT)).map_err(|e| closed(&e))?;
        let mut r = t.try_clone_box().map_err(|e| closed(&e))?;
        let (tx, rx) = mpsc::channel();
        let quit = Arc::new(AtomicBool::new(false));
        let q = Arc::clone(&quit);
        let reader = std::thread::Builder::new()
            .name("sercom-reader".into())
            .spawn(move || {
                let mut buf = [0u8; 4096];
                while !q.load(Ordering::Relaxed) {
                    match r.read(&mut buf) {
                        // a tty's read timeout returns 0 bytes
                        Ok(0) => {}
                        Ok(n) => {
                            if tx.send(Ok(buf[..n].to_vec())).is_err() {
                                return;
                            }
                        }
                        Err(e)
                            if matches!(
                                e.kind(),
                                io::ErrorKind::WouldBlock
                                    | io::ErrorKind::TimedOut
                                    | io::ErrorKind::Interrupted
                            ) => {}
                        Err(e) => {
                            let _ = tx.send(Err(e));
                            return;
                        }
                    }
                }
            })
            .map_err(|e| closed(&e))?;
        self.out = Some(t);
        self.rx = Some(rx);
        self.quit = quit;
        self.reader = Some(reader);
        self.pending.clear();
        self.is_closed = false;
        // a reopened port may be a reset robot: its LEDs are set again
        self.leds_sent = None;
        Ok(())
    }

    fn disconnect(&mut self) {
        self.quit.store(true, Ordering::Relaxed);
        self.out = None;
        self.rx = None;
        if let Some(h) = self.reader.take() {
            // the reader wakes within READ_POLL; one that blocks longer (a tty that
            // ignores its timeout) is left to end on its own
            let until = Instant::now() + 4 * READ_POLL;
            while !h.is_finished() && Instant::now() < until {
                std::thread::sleep(Duration::from_millis(2));
            }
            if h.is_finished() {
                let _ = h.join();
            }
        }
        self.is_closed = true;
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), Fault> {
        let Some(out) = self.out.as_mut() else {
            return Err(Fault::Closed("not connected".into()));
        };
        match out.write_all(bytes).and_then(|()| out.flush()) {
            Ok(()) => {
                self.counters.sent += bytes.len() as u64;
                Ok(())
            }
            Err(e) if timed_out(&e) => {
                // the port is open but the robot does not read: the recovery's
                // END byte and sync chain resynchronise a chain cut short
                self.counters.write_timeouts += 1;
                Err(Fault::WriteTimeout)
            }
            Err(e) => {
                self.is_closed = true;
                Err(closed(&e))
            }
        }
    }

    /// Moves whatever the reader has into `pending`, waiting until `until` for
    /// the first chunk (`None`: do not wait). `Ok(false)` if nothing came.
    fn pull(&mut self, until: Option<Instant>) -> Result<bool, Fault> {
        let Some(rx) = self.rx.as_ref() else {
            return Err(Fault::Closed("not connected".into()));
        };
        let first = match until {
            None => rx.try_recv().map_err(|e| match e {
                mpsc::TryRecvError::Empty => RecvTimeoutError::Timeout,
                mpsc::TryRecvError::Disconnected => RecvTimeoutError::Disconnected,
            }),
            Some(t) => rx.recv_timeout(t.saturating_duration_since(Instant::now())),
        };
        let mut got = false;
        let mut chunk = match first {
            Ok(c) => Some(c),
            Err(RecvTimeoutError::Timeout) => None,
            Err(RecvTimeoutError::Disconnected) => {
                self.is_closed = true;
                return Err(Fault::Closed("reader ended".into()));
            }
        };
        while let Some(c) = chunk {
            match c {
                Ok(bytes) => {
                    self.counters.received += bytes.len() as u64;
                    self.pending.extend_from_slice(&bytes);
                    got = true;
                }
                Err(e) => {
                    self.is_closed = true;
                    return Err(closed(&e));
                }
            }
            chunk = rx.try_recv().ok();
        }
        Ok(got)
    }

    /// Sends `chain` and returns exactly its reply, read by `deadline`.
    fn exchange(&mut self, chain: &Chain, deadline: Instant) -> Result<Vec<u8>, Fault> {
        // bytes before a request are stale: a desynchronised stream
        self.pull(None)?;
        if !self.pending.is_empty() {
            self.counters.malformed += 1;
            self.pending.clear();
            return Err(Fault::Malformed("bytes nobody asked for"));
        }
        self.write(&chain.encode())?;
        let expected = chain.reply_len();
        while self.pending.len() < expected {
            if Instant::now() >= deadline {
                let got = self.pending.len();
                if got > 0 {
                    self.counters.truncated += 1;
                }
                self.pending.clear();
                return Err(Fault::Timeout { got, expected });
            }
            self.pull(Some(deadline))?;
        }
        if self.pending.len() > expected {
            self.counters.malformed += 1;
            self.pending.clear();
            return Err(Fault::Malformed("a longer reply than asked for"));
        }
        Ok(std::mem::take(&mut self.pending))
    }

    /// [`SercomLink::sync`], then sets the proximity mode ([`PROXIMITY_MODE`]),
    /// which the robot must acknowledge with 0.
    fn prepare(&mut self, deadline: Instant) -> Result<(), Fault> {
        self.sync(deadline)?;
        let chain = Chain::new().with(Command::SetProximityMode(PROXIMITY_MODE));
        let reply = self.exchange(&chain, deadline.max(Instant::now() + PREPARE_WAIT))?;
        match chain.decode_reply(&reply).ok().and_then(|mut r| r.next()) {
            Some((_, Reply::Ack(0))) => Ok(()),
            Some((_, Reply::Ack(_))) => Err(Fault::Malformed("the robot refused the proximity mode (0xF0)")),
            _ => Err(Fault::Malformed("no answer to the proximity mode (0xF0)")),
        }
    }

    /// Flushes the banner and anything stale: waits for the line to be quiet,
    /// sends [`sercom::sync_chain`] (which sets both speeds to 0) and scans for its
    /// reply, then waits for quiet again; retried until `deadline`.
    fn sync(&mut self, deadline: Instant) -> Result<(), Fault> {
        while Instant::now() < deadline {
            // drain until quiet
            while self.pull(Some((Instant::now() + QUIET).min(deadline)))? {}
            self.pending.clear();
            self.write(&sercom::sync_chain().encode())?;
            let mut scan = SyncScanner::new();
            let give_up = (Instant::now() + Duration::from_millis(300)).min(deadline);
            loop {
                if let Some(end) = scan.feed(&self.pending) {
                    let rest = self.pending.len() - end;
                    self.pending.clear();
                    if rest == 0 && !self.pull(Some((Instant::now() + QUIET).min(deadline)))? {
                        return Ok(());
                    }
                    // more after the sync reply: not in step yet, again
                    self.pending.clear();
                    break;
                }
                self.pending.clear();
                if Instant::now() >= give_up {
                    break;
                }
                self.pull(Some(give_up))?;
            }
        }
        Err(Fault::Malformed(
            "no answer to the sync chain (is the robot in advanced sercom mode, selector 3?)",
        ))
    }
}

impl Drop for SercomLink {
    fn drop(&mut self) {
        self.disconnect();
    }
}

/// The chain that reads `slots` R&B messages: per slot, register 0 (pops the next
/// message into the latch) then registers 1..=9 (argos3-epuck `I2CSlaveDrv.c`,
/// `read_register`). A slot whose register 0 reads 0 found the queue empty.
fn push_rab_slots(chain: &mut Chain, slots: usize) {
    for _ in 0..slots {
        for reg in 0..MESSAGE_REGS as u8 {
            chain.push(Command::I2cRead { addr: RAB_I2C_ADDR, reg });
        }
    }
}

/// The messages of a reply's R&B slots; `true` if every slot held one (the queue
/// may have more).
fn rab_from_replies(replies: impl Iterator<Item = Reply>, out: &mut Vec<RabMessage>) -> bool {
    let bytes: Vec<u8> = replies.filter_map(|r| if let Reply::I2c(b) = r { Some(b) } else { None }).collect();
    let mut all_full = true;
    for slot in bytes.chunks_exact(MESSAGE_REGS) {
        let mut regs = [0u8; MESSAGE_REGS];
        regs.copy_from_slice(slot);
        match RabMessage::from_registers(&regs) {
            Some(m) => out.push(m),
            None => all_full = false,
        }
    }
    all_full
}

impl RobotLink for SercomLink {
    fn sense(&mut self, deadline: Instant, rab: bool) -> Result<Sensed, Fault> {
        let start = Instant::now();
        let mut chain = Chain::new().with(Command::GetAllSensors);
        let first_slots = if rab { self.slots.clamp(1, QUEUE_LEN) } else { 0 };
        push_rab_slots(&mut chain, first_slots);
        let reply = self.exchange(&chain, deadline)?;
        let mut replies = chain.decode_reply(&reply).map_err(|_| Fault::Malformed("reply length"))?;
        let packet = match replies.next() {
            Some((_, Reply::AllSensors(p))) => p,
            _ => return Err(Fault::Malformed("no sensor packet")),
        };
        let mut msgs = Vec::new();
        let mut more = rab && rab_from_replies(replies.map(|(_, r)| r), &mut msgs);
        while more && msgs.len() < QUEUE_LEN {
            let mut chain = Chain::new();
            push_rab_slots(&mut chain, QUEUE_LEN - msgs.len());
            let reply = self.exchange(&chain, deadline)?;
            let replies = chain.decode_reply(&reply).map_err(|_| Fault::Malformed("reply length"))?;
            more = rab_from_replies(replies.map(|(_, r)| r), &mut msgs);
        }
        if rab {
            self.slots = msgs.len() + 1;
        }
        Ok(Sensed { packet, rab: msgs, rtt: start.elapsed() })
    }

    fn command(&mut self, left: i16, right: i16, _more: bool) -> Result<(), Fault> {
        let mut chain = Chain::new().with(Command::SetSpeed { left, right });
        let leds = (self.leds_sent != Some(self.leds)).then_some(self.leds);
        if let Some(rgb) = leds {
            chain.push(Command::SetRgb(rgb));
        }
        self.write(&chain.encode())?;
        if leds.is_some() {
            self.leds_sent = leds;
        }
        Ok(())
    }

    fn show(&mut self, rgb: [u8; 12]) {
        self.leds = rgb;
    }

    fn recover(&mut self, deadline: Instant) -> Result<(), Fault> {
        let mut last = Fault::Closed(format!("{}: could not reconnect", self.url));
        if !self.is_closed {
            // zeros first, whatever state the robot's parser is in: a chain's end
            // byte, then a stop chain
            let _ = self.write(&[sercom::END]);
            let _ = self.stop();
            if !self.is_closed {
                match self.prepare(deadline) {
                    Ok(()) => return Ok(()),
                    Err(f) => last = f,
                }
            }
        }
        while Instant::now() < deadline {
            match self.connect().and_then(|()| self.prepare(deadline)) {
                Ok(()) => return Ok(()),
                Err(f) => last = f,
            }
            std::thread::sleep(
                Duration::from_millis(100).min(deadline.saturating_duration_since(Instant::now())),
            );
        }
        Err(last)
    }

    fn counters(&self) -> LinkCounters {
        self.counters
    }

    fn closed(&self) -> bool {
        self.is_closed
    }
}

// ---------------------------------------------------------------- WiFi

/// The newest sensor packet the WiFi reader decoded.
#[derive(Default)]
struct Newest {
    packet: Option<SensorPacket>,
    /// Packets decoded so far (the newest's number).
    seq: u64,
    arrived: Option<Instant>,
    closed: Option<String>,
    stats: wifi::Stats,
}

type Shared = Arc<(Mutex<Newest>, Condvar)>;

/// The WiFi protocol over TCP: a 21-byte command per period (speeds and the
/// sensor request); the robot streams sensor packets, a reader thread decodes
/// them and keeps the newest.
pub struct WifiLink {
    url: LinkUrl,
    out: Option<Box<dyn Transport>>,
    shared: Shared,
    quit: Arc<AtomicBool>,
    received: Arc<AtomicU64>,
    reader: Option<JoinHandle<()>>,
    /// The packet number last used.
    used: u64,
    sent: u64,
    write_timeouts: u64,
    /// Malformed and truncated replies of the connections before this one.
    past: wifi::Stats,
    last_command: Instant,
    /// What the RGB LEDs show (in every command packet).
    leds: [u8; 12],
}

impl WifiLink {
    fn open(url: LinkUrl) -> Result<Self, Fault> {
        let mut l = Self {
            url,
            out: None,
            shared: Arc::new((Mutex::new(Newest::default()), Condvar::new())),
            quit: Arc::new(AtomicBool::new(false)),
            received: Arc::new(AtomicU64::new(0)),
            reader: None,
            used: 0,
            sent: 0,
            write_timeouts: 0,
            past: wifi::Stats::default(),
            last_command: Instant::now(),
            leds: [0; 12],
        };
        l.connect()?;
        Ok(l)
    }

    fn connect(&mut self) -> Result<(), Fault> {
        self.disconnect();
        // the old connection's counters stay counted (its reader has ended, and
        // counted a packet cut short when the connection closed)
        let old = std::mem::take(&mut *self.shared.0.lock().unwrap_or_else(|p| p.into_inner()));
        self.past.malformed += old.stats.malformed;
        self.past.truncated += old.stats.truncated;
        let mut t = transport::connect(&self.url).map_err(|e| closed(&e))?;
        t.set_read_timeout(Some(READ_POLL)).map_err(|e| closed(&e))?;
        t.set_write_timeout(Some(WRITE_TIMEOUT)).map_err(|e| closed(&e))?;
        let mut r = t.try_clone_box().map_err(|e| closed(&e))?;
        let shared: Shared = Arc::new((Mutex::new(Newest::default()), Condvar::new()));
        let quit = Arc::new(AtomicBool::new(false));
        let (s, q, received) = (Arc::clone(&shared), Arc::clone(&quit), Arc::clone(&self.received));
        let reader = std::thread::Builder::new()
            .name("wifi-reader".into())
            .spawn(move || {
                let mut dec = ReplyDecoder::new();
                let mut buf = [0u8; 8192];
                let (lock, cv) = &*s;
                let end = |why: String, dec: &mut ReplyDecoder| {
                    dec.reset();
                    let mut n = lock.lock().unwrap_or_else(|p| p.into_inner());
                    n.closed = Some(why);
                    n.stats = dec.stats();
                    cv.notify_all();
                };
                while !q.load(Ordering::Relaxed) {
                    match r.read(&mut buf) {
                        Ok(0) => return end("the robot closed the connection".into(), &mut dec),
                        Ok(k) => {
                            received.fetch_add(k as u64, Ordering::Relaxed);
                            let mut newest = None;
                            let mut count = 0;
                            for reply in dec.feed(&buf[..k]) {
                                if let wifi::Reply::Sensors(p) = reply {
                                    newest = Some(p);
                                    count += 1;
                                }
                            }
                            let mut n = lock.lock().unwrap_or_else(|p| p.into_inner());
                            n.stats = dec.stats();
                            if let Some(p) = newest {
                                n.packet = Some(p);
                                n.seq += count;
                                n.arrived = Some(Instant::now());
                                cv.notify_all();
                            }
                        }
                        Err(e)
                            if matches!(
                                e.kind(),
                                io::ErrorKind::WouldBlock
                                    | io::ErrorKind::TimedOut
                                    | io::ErrorKind::Interrupted
                            ) => {}
                        Err(e) => return end(e.to_string(), &mut dec),
                    }
                }
            })
            .map_err(|e| closed(&e))?;
        self.out = Some(t);
        self.shared = shared;
        self.quit = quit;
        self.reader = Some(reader);
        self.used = 0;
        // the firmware is silent until its first command: zeros start the stream
        self.command(0, 0, true)
    }

    fn disconnect(&mut self) {
        self.quit.store(true, Ordering::Relaxed);
        self.out = None;
        if let Some(h) = self.reader.take() {
            let until = Instant::now() + 4 * READ_POLL;
            while !h.is_finished() && Instant::now() < until {
                std::thread::sleep(Duration::from_millis(2));
            }
            if h.is_finished() {
                let _ = h.join();
            }
        }
    }
}

impl WifiLink {
    /// Waits for a packet newer than the last one used, and leaves it unused
    /// (the next period's read takes it).
    fn wait_fresh(&mut self, deadline: Instant) -> Result<(), Fault> {
        let (lock, cv) = &*self.shared;
        let mut n = lock.lock().unwrap_or_else(|p| p.into_inner());
        loop {
            if n.seq > self.used {
                return Ok(());
            }
            if let Some(why) = &n.closed {
                return Err(Fault::Closed(why.clone()));
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(Fault::Timeout {
                    got: 0,
                    expected: wallfollow_wire::sensors::WIFI_SENSORS_LEN + 1,
                });
            }
            n = cv.wait_timeout(n, deadline - now).unwrap_or_else(|p| p.into_inner()).0;
        }
    }
}

/// How long a recovery waits for the robot's answer before it tries again.
const RECOVER_WAIT: Duration = Duration::from_millis(300);

impl Drop for WifiLink {
    fn drop(&mut self) {
        self.disconnect();
    }
}

impl RobotLink for WifiLink {
    fn sense(&mut self, deadline: Instant, _rab: bool) -> Result<Sensed, Fault> {
        let (lock, cv) = &*self.shared;
        let mut n = lock.lock().unwrap_or_else(|p| p.into_inner());
        loop {
            if let (true, Some(p), Some(at)) = (n.seq > self.used, n.packet, n.arrived) {
                self.used = n.seq;
                let rtt = at.saturating_duration_since(self.last_command);
                return Ok(Sensed { packet: p, rab: Vec::new(), rtt });
            }
            if let Some(why) = &n.closed {
                return Err(Fault::Closed(why.clone()));
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(Fault::Timeout {
                    got: 0,
                    expected: wallfollow_wire::sensors::WIFI_SENSORS_LEN + 1,
                });
            }
            n = cv.wait_timeout(n, deadline - now).unwrap_or_else(|p| p.into_inner()).0;
        }
    }

    fn command(&mut self, left: i16, right: i16, more: bool) -> Result<(), Fault> {
        let mut c = wifi::Command::sensors_and_speeds(left, right);
        c.actuators.rgb = self.leds;
        if !more {
            c.request = 0;
        }
        let bytes = c.to_bytes();
        let Some(out) = self.out.as_mut() else {
            return Err(Fault::Closed("not connected".into()));
        };
        if let Err(e) = out.write_all(&bytes).and_then(|()| out.flush()) {
            // part of a command may have gone: the stream is out of step, so
            // the recovery reconnects
            self.out = None;
            if timed_out(&e) {
                self.write_timeouts += 1;
                return Err(Fault::WriteTimeout);
            }
            return Err(closed(&e));
        }
        self.sent += bytes.len() as u64;
        self.last_command = Instant::now();
        Ok(())
    }

    fn show(&mut self, rgb: [u8; 12]) {
        self.leds = rgb;
    }

    fn recover(&mut self, deadline: Instant) -> Result<(), Fault> {
        // back when a fresh packet answers a zero-speed command: on the open
        // connection first, then on a new one
        let mut last = Fault::Closed(format!("{}: could not reconnect", self.url));
        if !self.closed() && self.command(0, 0, true).is_ok() {
            match self.wait_fresh((Instant::now() + RECOVER_WAIT).min(deadline)) {
                Ok(()) => return Ok(()),
                Err(f) => last = f,
            }
        }
        while Instant::now() < deadline {
            match self.connect().and_then(|()| self.wait_fresh((Instant::now() + RECOVER_WAIT).min(deadline)))
            {
                Ok(()) => return Ok(()),
                Err(f) => last = f,
            }
            std::thread::sleep(
                Duration::from_millis(100).min(deadline.saturating_duration_since(Instant::now())),
            );
        }
        Err(last)
    }

    fn counters(&self) -> LinkCounters {
        let n = self.shared.0.lock().unwrap_or_else(|p| p.into_inner());
        LinkCounters {
            sent: self.sent,
            received: self.received.load(Ordering::Relaxed),
            malformed: self.past.malformed + n.stats.malformed,
            truncated: self.past.truncated + n.stats.truncated,
            write_timeouts: self.write_timeouts,
        }
    }

    fn closed(&self) -> bool {
        self.out.is_none() || self.shared.0.lock().map(|n| n.closed.is_some()).unwrap_or(true)
    }
}

/// The board's raw range and bearing as the [`wallfollow_control::RabReading`]
/// a controller takes (bearing in 1e-4 rad, signed; range by the calibration).
pub fn reading_of(m: &RabMessage, cal: &rab::RangeCalibration) -> wallfollow_control::RabReading {
    wallfollow_control::RabReading {
        bearing_rad: m.bearing_rad(),
        range_m: cal.range_m(m.range),
        sender: wallfollow_control::RobotId::from(m.data),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rab_slots_stop_at_the_first_empty_pop() {
        let m = RabMessage { data: 1, bearing: -12345, range: 900, peak: 900, receiver: 4 };
        let mut bytes: Vec<Reply> = m.to_registers().iter().map(|&b| Reply::I2c(b)).collect();
        // an empty pop: register 0 reads 0, the rest is the old latch
        let mut empty = m.to_registers();
        empty[0] = 0;
        bytes.extend(empty.iter().map(|&b| Reply::I2c(b)));
        let mut out = Vec::new();
        assert!(!rab_from_replies(bytes.into_iter(), &mut out));
        assert_eq!(out, vec![m]);
        let r = reading_of(&out[0], &rab::RangeCalibration::default());
        assert!((r.bearing_rad + 1.2345).abs() < 1e-12, "signed bearing: {}", r.bearing_rad);
        assert_eq!(r.sender, 1);
    }

    #[test]
    fn rab_chain_reads_registers_0_to_9_per_slot() {
        let mut c = Chain::new();
        push_rab_slots(&mut c, 2);
        assert_eq!(c.commands().len(), 20);
        assert_eq!(c.reply_len(), 20);
        assert_eq!(&c.encode()[..6], &[0xA7, 0x40, 0, 0xA7, 0x40, 1]);
    }
}
