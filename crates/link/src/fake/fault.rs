//! Faults the simulated e-puck2 commits on its link when told to
//! (`wallfollow fake-epuck --fault NAME=SPEC`), so that a driver's safety rules can
//! be tested against the real protocols: link drops, stalls, a robot that stops
//! reading, garbage, truncated and delayed replies. The world behind the link is
//! not touched: a fault only changes what crosses the wire.
//!
//! A spec is `KIND[:MS][@T[+D]]`:
//!
//! | kind | what the robot does while the fault is on |
//! |---|---|
//! | `stall` | reads and executes every command (speeds are applied and logged) but sends no reply |
//! | `drop` | the link is gone both ways: serial input is discarded unexecuted and nothing is sent; TCP: the connection is closed and new ones are closed at once |
//! | `deaf` | stops reading its input (it piles up in the tty or socket buffer, and a writer blocks once that is full) and sends nothing; afterwards it reads what piled up |
//! | `garbage` | a reply comes with junk: sercom, the reply followed by 16 junk bytes (a reply longer than asked for: the protocol has no checksum, so that is the corruption it can see); WiFi, 16 junk bytes (no valid header) instead of the reply |
//! | `truncate` | a reply is cut to half its length, the rest never sent; over TCP the connection then closes (a stream is cut only with its connection; the next client is accepted) |
//! | `delay:MS` | every reply leaves MS milliseconds late, in order (a delay line, no reordering) |
//!
//! `@T`: the fault starts when the world's clock reaches T seconds (simulated
//! time: steps done x `dt_s`; in real time that is the time since the fake
//! started); 0 when not given. `+D`: it lasts D seconds of wall-clock time from
//! then (wall-clock, because in lockstep the world does not advance while a robot
//! is silent); without it, `garbage` and `truncate` hit one reply and the others
//! last to the end of the run.
//!
//! Every fault that started is a row of faults.csv ([`FAULTS_COLUMNS`]): when it
//! started and ended (wall-clock seconds since the fake started, as in
//! commands.csv) and when the last good sensor reply before it was sent, from
//! which a test reads how soon after that the robot was told to stop.

use std::io::{self, Write};
use std::sync::mpsc::{self, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::Shared;

/// Junk bytes a `garbage` fault sends: none of them a WiFi reply header (0x01,
/// 0x02, 0x03) or a sercom chain end.
const JUNK: [u8; 16] =
    [0x55, 0xAA, 0x7E, 0x81, 0xFF, 0x10, 0xC3, 0x3C, 0x55, 0xAA, 0x7E, 0x81, 0xFF, 0x10, 0xC3, 0x3C];

/// Longest delay a `delay:MS` fault accepts, ms.
pub const MAX_DELAY_MS: f64 = 60_000.0;

/// What goes wrong.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// No replies; commands still executed.
    Stall,
    /// The link is gone both ways.
    Drop,
    /// Input no longer read; no replies.
    Deaf,
    /// Junk with (sercom) or instead of (WiFi) a reply.
    Garbage,
    /// A reply cut to half its length.
    Truncate,
    /// Replies held back this long, in order.
    Delay(Duration),
}

/// One `--fault` for one robot: what, from when, for how long.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultSpec {
    /// What goes wrong.
    pub kind: FaultKind,
    /// World time at which it starts, s.
    pub at_s: f64,
    /// How long it lasts, wall-clock s (`None`: one reply for `garbage` and
    /// `truncate`, the rest of the run for the others).
    pub for_s: Option<f64>,
    /// The spec as given, for faults.csv.
    pub text: String,
}

/// A fault spec that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{spec:?}: {why} (expected KIND[:MS][@T[+D]], KIND one of stall, drop, deaf, garbage, truncate, delay:MS; e.g. stall@2+0.5)"
)]
pub struct FaultSpecError {
    /// The text given.
    pub spec: String,
    /// What is wrong.
    pub why: String,
}

fn seconds(text: &str, what: &str, min_exclusive: bool) -> Result<f64, String> {
    let v: f64 = text.parse().map_err(|_| format!("{what} {text:?} is not a number of seconds"))?;
    if !v.is_finite() || v < 0.0 || (min_exclusive && v == 0.0) || v > 1e6 {
        let bound = if min_exclusive { "> 0" } else { ">= 0" };
        return Err(format!("{what} must be {bound} and at most 1e6 s, got {text}"));
    }
    Ok(v)
}

impl std::str::FromStr for FaultSpec {
    type Err = FaultSpecError;
    fn from_str(s: &str) -> Result<Self, FaultSpecError> {
        let err = |why: String| FaultSpecError { spec: s.to_owned(), why };
        let (head, when) = match s.split_once('@') {
            Some((h, w)) => (h, Some(w)),
            None => (s, None),
        };
        let (name, arg) = match head.split_once(':') {
            Some((n, a)) => (n, Some(a)),
            None => (head, None),
        };
        let kind = match (name, arg) {
            ("stall", None) => FaultKind::Stall,
            ("drop", None) => FaultKind::Drop,
            ("deaf", None) => FaultKind::Deaf,
            ("garbage", None) => FaultKind::Garbage,
            ("truncate", None) => FaultKind::Truncate,
            ("delay", Some(ms)) => {
                let v: f64 = ms.parse().map_err(|_| err(format!("delay {ms:?} is not a number of ms")))?;
                if !(v.is_finite() && v > 0.0 && v <= MAX_DELAY_MS) {
                    return Err(err(format!("delay must be > 0 and at most {MAX_DELAY_MS} ms, got {ms}")));
                }
                FaultKind::Delay(Duration::from_secs_f64(v / 1e3))
            }
            ("delay", None) => return Err(err("delay needs its length: delay:MS".into())),
            ("stall" | "drop" | "deaf" | "garbage" | "truncate", Some(_)) => {
                return Err(err(format!("{name} takes no :argument")));
            }
            _ => return Err(err(format!("unknown fault {name:?}"))),
        };
        let (at_s, for_s) = match when {
            None => (0.0, None),
            Some(w) => match w.split_once('+') {
                Some((t, d)) => {
                    (seconds(t, "T", false).map_err(err)?, Some(seconds(d, "D", true).map_err(err)?))
                }
                None => (seconds(w, "T", false).map_err(err)?, None),
            },
        };
        Ok(Self { kind, at_s, for_s, text: s.to_owned() })
    }
}

/// Columns of faults.csv.
pub const FAULTS_COLUMNS: [&str; 6] =
    ["robot", "fault", "started_s", "ended_s", "last_good_s", "replies_hit"];

/// One row of faults.csv: a fault that started.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultRow {
    /// The robot.
    pub robot: String,
    /// The spec as given.
    pub fault: String,
    /// When it started, wall-clock s since the fake started.
    pub started_s: f64,
    /// When it ended (`None`: at the end of the run).
    pub ended_s: Option<f64>,
    /// When the last good sensor reply before it was sent (`None`: none was).
    pub last_good_s: Option<f64>,
    /// Replies it withheld, changed or delayed.
    pub replies_hit: u64,
}

/// The fault log every robot's server writes into.
pub(crate) type FaultLog = Arc<Mutex<Vec<FaultRow>>>;

/// Which protocol a robot is served on (garbage differs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Proto {
    Sercom,
    Wifi,
}

/// What a server does with its input now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Input {
    /// Read and execute it.
    Read,
    /// Read it and throw it away (the link is down).
    Discard,
    /// Leave it unread.
    Wait,
}

#[derive(Debug, Clone, Copy)]
enum State {
    Pending,
    Active { since: Instant, row: usize },
    Done,
}

/// A reply waiting in the delay line.
struct Delayed {
    due: Instant,
    bytes: Vec<u8>,
    sensors: bool,
}

/// One robot's faults, held by its server thread.
pub(crate) struct RobotFaults {
    robot: String,
    proto: Proto,
    faults: Vec<(FaultSpec, State)>,
    log: FaultLog,
    started: Instant,
    dt_s: f64,
    /// Wall-clock s of the last good sensor reply sent.
    last_good: Arc<Mutex<Option<f64>>>,
    delay_line: Option<Sender<Delayed>>,
}

impl RobotFaults {
    pub(crate) fn new(
        robot: &str,
        proto: Proto,
        specs: Vec<FaultSpec>,
        log: FaultLog,
        shared: &Shared,
    ) -> Self {
        Self {
            robot: robot.to_owned(),
            proto,
            faults: specs.into_iter().map(|s| (s, State::Pending)).collect(),
            log,
            started: shared.started,
            dt_s: shared.dt_s,
            last_good: Arc::new(Mutex::new(None)),
            delay_line: None,
        }
    }

    fn has_delay(&self) -> bool {
        self.faults.iter().any(|(s, _)| matches!(s.kind, FaultKind::Delay(_)))
    }

    /// Gives the server's writer to the delay line (if any fault delays): from
    /// then on every reply goes through it, in order, so that a reply sent after a
    /// delay ended does not overtake the delayed ones.
    pub(crate) fn attach(&mut self, writer: impl FnOnce() -> io::Result<Box<dyn Write + Send>>) {
        if !self.has_delay() {
            return;
        }
        let Ok(mut w) = writer() else { return };
        let (tx, rx) = mpsc::channel::<Delayed>();
        let last_good = Arc::clone(&self.last_good);
        let started = self.started;
        let spawned =
            std::thread::Builder::new().name(format!("fake-delay-{}", self.robot)).spawn(move || {
                for d in rx {
                    let now = Instant::now();
                    if d.due > now {
                        std::thread::sleep(d.due - now);
                    }
                    if w.write_all(&d.bytes).and_then(|()| w.flush()).is_err() {
                        return;
                    }
                    if d.sensors {
                        *last_good.lock().unwrap_or_else(|p| p.into_inner()) =
                            Some(started.elapsed().as_secs_f64());
                    }
                }
            });
        self.delay_line = spawned.ok().map(|_| tx);
    }

    /// Starts and ends faults by the world's clock and the wall clock.
    fn update(&mut self, shared: &Shared) {
        if self.faults.iter().all(|(_, s)| matches!(s, State::Done)) {
            return;
        }
        let sim_t = shared.lock().step as f64 * self.dt_s;
        let now = Instant::now();
        let wall = |t: Instant| t.duration_since(self.started).as_secs_f64();
        for (spec, state) in &mut self.faults {
            match *state {
                State::Pending if sim_t + 1e-9 >= spec.at_s => {
                    let mut log = self.log.lock().unwrap_or_else(|p| p.into_inner());
                    log.push(FaultRow {
                        robot: self.robot.clone(),
                        fault: spec.text.clone(),
                        started_s: wall(now),
                        ended_s: None,
                        last_good_s: *self.last_good.lock().unwrap_or_else(|p| p.into_inner()),
                        replies_hit: 0,
                    });
                    *state = State::Active { since: now, row: log.len() - 1 };
                }
                State::Active { since, row } => {
                    if let Some(d) = spec.for_s
                        && now >= since + Duration::from_secs_f64(d)
                    {
                        // when it was due to end (it is noticed at the next event)
                        let ended = wall(since + Duration::from_secs_f64(d));
                        self.log.lock().unwrap_or_else(|p| p.into_inner())[row].ended_s = Some(ended);
                        *state = State::Done;
                    }
                }
                _ => {}
            }
        }
    }

    fn active(&self, pred: impl Fn(FaultKind) -> bool) -> bool {
        self.faults.iter().any(|(s, st)| matches!(st, State::Active { .. }) && pred(s.kind))
    }

    /// What to do with the input now.
    pub(crate) fn input(&mut self, shared: &Shared) -> Input {
        self.update(shared);
        if self.active(|k| k == FaultKind::Deaf) {
            Input::Wait
        } else if self.active(|k| k == FaultKind::Drop) {
            Input::Discard
        } else {
            Input::Read
        }
    }

    /// Whether the link is down now (`drop`): a TCP server closes its client and
    /// refuses new ones.
    pub(crate) fn link_down(&mut self, shared: &Shared) -> bool {
        self.update(shared);
        self.active(|k| k == FaultKind::Drop)
    }

    fn hit(&mut self, kind: impl Fn(FaultKind) -> bool) {
        for (spec, state) in &mut self.faults {
            if let State::Active { row, .. } = *state
                && kind(spec.kind)
            {
                self.log.lock().unwrap_or_else(|p| p.into_inner())[row].replies_hit += 1;
                if spec.for_s.is_none() && matches!(spec.kind, FaultKind::Garbage | FaultKind::Truncate) {
                    let ended = self.started.elapsed().as_secs_f64();
                    self.log.lock().unwrap_or_else(|p| p.into_inner())[row].ended_s = Some(ended);
                    *state = State::Done;
                }
                return;
            }
        }
    }

    /// Sends one reply (`sensors`: it carries a sensor packet) through the faults
    /// that are on: withheld, changed, delayed or as it is.
    pub(crate) fn send(
        &mut self,
        shared: &Shared,
        w: &mut dyn Write,
        reply: &[u8],
        sensors: bool,
    ) -> io::Result<()> {
        self.update(shared);
        let silent = |k| matches!(k, FaultKind::Stall | FaultKind::Drop | FaultKind::Deaf);
        if self.active(silent) {
            self.hit(silent);
            return Ok(());
        }
        let mut bytes = reply.to_vec();
        let mut good = sensors;
        if self.active(|k| k == FaultKind::Garbage) {
            self.hit(|k| k == FaultKind::Garbage);
            match self.proto {
                Proto::Sercom => bytes.extend_from_slice(&JUNK),
                Proto::Wifi => bytes = JUNK.to_vec(),
            }
            good = false;
        } else if self.active(|k| k == FaultKind::Truncate) {
            self.hit(|k| k == FaultKind::Truncate);
            bytes.truncate(bytes.len() / 2);
            good = false;
            if self.proto == Proto::Wifi {
                // a TCP stream is cut only with its connection
                w.write_all(&bytes)?;
                w.flush()?;
                return Err(io::Error::new(io::ErrorKind::ConnectionAborted, "truncated: the link closes"));
            }
        }
        let delay = self.faults.iter().find_map(|(s, st)| match (s.kind, st) {
            (FaultKind::Delay(d), State::Active { .. }) => Some(d),
            _ => None,
        });
        if delay.is_some() {
            self.hit(|k| matches!(k, FaultKind::Delay(_)));
        }
        if let Some(tx) = &self.delay_line {
            let due = Instant::now() + delay.unwrap_or_default();
            // a closed delay line (its writer failed): the link is gone
            return tx
                .send(Delayed { due, bytes, sensors: good })
                .map_err(|_| io::Error::new(io::ErrorKind::BrokenPipe, "the delay line ended"));
        }
        w.write_all(&bytes)?;
        w.flush()?;
        if good {
            *self.last_good.lock().unwrap_or_else(|p| p.into_inner()) =
                Some(self.started.elapsed().as_secs_f64());
        }
        Ok(())
    }
}

/// Writes faults.csv.
pub(crate) fn write_faults(path: &std::path::Path, rows: &[FaultRow]) -> io::Result<()> {
    let file = wallfollow_fsio::AtomicFile::create(path)?;
    let mut w = csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(file);
    let opt = |v: Option<f64>| v.map(|x| format!("{x:.6}")).unwrap_or_default();
    w.write_record(FAULTS_COLUMNS)?;
    for r in rows {
        w.write_record([
            r.robot.clone(),
            r.fault.clone(),
            format!("{:.6}", r.started_s),
            opt(r.ended_s),
            opt(r.last_good_s),
            r.replies_hit.to_string(),
        ])?;
    }
    let f = w.into_inner().map_err(|e| e.into_error())?;
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse() {
        let s: FaultSpec = "stall@2+0.5".parse().unwrap();
        assert_eq!((s.kind, s.at_s, s.for_s), (FaultKind::Stall, 2.0, Some(0.5)));
        let s: FaultSpec = "drop@1.25".parse().unwrap();
        assert_eq!((s.kind, s.at_s, s.for_s), (FaultKind::Drop, 1.25, None));
        let s: FaultSpec = "delay:300@1+2".parse().unwrap();
        assert_eq!((s.kind, s.at_s, s.for_s), (FaultKind::Delay(Duration::from_millis(300)), 1.0, Some(2.0)));
        let s: FaultSpec = "delay:20".parse().unwrap();
        assert_eq!((s.kind, s.at_s, s.for_s), (FaultKind::Delay(Duration::from_millis(20)), 0.0, None));
        assert_eq!("garbage@3".parse::<FaultSpec>().unwrap().kind, FaultKind::Garbage);
        assert_eq!("truncate@3+1".parse::<FaultSpec>().unwrap().kind, FaultKind::Truncate);
        assert_eq!("deaf@0.5".parse::<FaultSpec>().unwrap().kind, FaultKind::Deaf);
        assert_eq!("stall@2".parse::<FaultSpec>().unwrap().text, "stall@2");
    }

    #[test]
    fn bad_specs_say_what_is_wrong() {
        for (bad, want) in [
            ("melt@1", "unknown fault \"melt\""),
            ("delay@1", "delay needs its length"),
            ("delay:0", "delay must be > 0"),
            ("delay:x", "not a number of ms"),
            ("stall:5@1", "stall takes no :argument"),
            ("stall@-1", "T must be >= 0"),
            ("stall@1+0", "D must be > 0"),
            ("stall@inf", "T must be"),
            ("drop@x", "T \"x\" is not a number"),
            ("drop@1+NaN", "D must be"),
        ] {
            let e = bad.parse::<FaultSpec>().unwrap_err().to_string();
            assert!(e.contains(want), "{bad}: {e}");
            assert!(e.contains("KIND[:MS][@T[+D]]"), "{e}");
        }
    }
}
