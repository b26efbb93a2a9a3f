//! A simulated e-puck2 that speaks the real wire protocols, backed by the
//! simulator (`wallfollow fake-epuck`). See the crate README for its behaviour.
//!
//! One world, stepped on the calling thread by [`run_fake`]; one server thread per
//! linked robot (`serial` for a pty, `wifi` for TCP). A linked robot's controller
//! in the world is a [`LinkedController`]: it records what the robot sensed (IR,
//! R&B detections into the board's [`RegisterFile`]) and returns the wheel speeds
//! last commanded over the link. The world and the servers share `Shared`.

mod fault;
mod serial;
mod wifi;

pub use fault::{FAULTS_COLUMNS, FaultKind, FaultRow, FaultSpec, FaultSpecError, MAX_DELAY_MS};

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use wallfollow_control::{Controller, Decision, Mode, Readings, WheelCommand};
use wallfollow_experiment::run::{Paced, Pacer, RunOptions, RunResult, run_paced_to_dir};
use wallfollow_experiment::scenario::Scenario;
use wallfollow_sim::{BoxedController, Simulation};
use wallfollow_wire::units::{STEPS_PER_REV, WheelUnits};
use wallfollow_wire::{RabMessage, RangeCalibration, RegisterFile, SensorPacket};

use crate::status::Status;
use crate::transport::{LinkUrl, Pty};

/// Battery value the simulated robot reports (raw ADC; a charged e-puck2 reads
/// about this much).
pub const BATTERY_RAW: u16 = 3800;

/// Errors of the fake robot.
#[derive(Debug, thiserror::Error)]
pub enum FakeError {
    /// A `--robot` names no robot of the scenario.
    #[error("--robot {name}: the scenario has no robot {name:?} (robots: {known})")]
    UnknownRobot {
        /// The name given.
        name: String,
        /// The scenario's robots, comma-separated.
        known: String,
    },
    /// A robot is linked twice.
    #[error("--robot {0}: linked twice")]
    Duplicate(String),
    /// A `--robot` URL cannot be served.
    #[error("--robot {name}: {why}")]
    BadUrl {
        /// The robot.
        name: String,
        /// What is wrong.
        why: String,
    },
    /// Opening a link failed.
    #[error("{name}: cannot listen on {url}: {source}")]
    Listen {
        /// The robot.
        name: String,
        /// The URL.
        url: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A `--fault` that does not parse, or names a robot not served.
    #[error("--fault {name}: {why}")]
    BadFault {
        /// The robot (or the argument, if it has no NAME=).
        name: String,
        /// What is wrong.
        why: String,
    },
    /// The run failed.
    #[error("{0}")]
    Run(#[from] wallfollow_experiment::run::RunError),
    /// Writing the command log failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

impl FakeError {
    /// Input errors (found before anything runs) or failures.
    pub fn kind(&self) -> wallfollow_experiment::ErrorKind {
        use wallfollow_experiment::ErrorKind;
        match self {
            Self::UnknownRobot { .. } | Self::Duplicate(_) | Self::BadUrl { .. } | Self::BadFault { .. } => {
                ErrorKind::Input
            }
            Self::Run(e) => e.kind(),
            Self::Listen { .. } | Self::Io { .. } => ErrorKind::Failure,
        }
    }
}

/// How the fake runs.
#[derive(Debug, Clone, Default)]
pub struct FakeOptions {
    /// Robots served over links: name and URL (`tcp://HOST:PORT` or `pty`).
    pub robots: Vec<(String, LinkUrl)>,
    /// Advance the world one period per sensor request instead of in real time.
    pub lockstep: bool,
    /// Write plots too.
    pub plots: bool,
    /// Faults to commit on the links (`--fault NAME=SPEC`): robot name and spec.
    pub faults: Vec<(String, FaultSpec)>,
}

/// One row of the command log: a speed command a robot received.
#[derive(Debug, Clone, PartialEq)]
pub struct LoggedCommand {
    /// Wall-clock time since the fake started, s.
    pub wall_s: f64,
    /// Steps the world had done.
    pub step: u64,
    /// Robot name.
    pub robot: String,
    /// `sercom:set_speed`, `sercom:set_actuators`, `wifi`.
    pub command: &'static str,
    /// Left speed as received, steps/s (before the firmware's clamp).
    pub left_steps_s: i16,
    /// Right speed as received, steps/s.
    pub right_steps_s: i16,
}

/// One row of the sensor log: a whole sensor packet a robot sent (WiFi `0x02`
/// reply or sercom `0xF8`), the values as encoded on the wire.
#[derive(Debug, Clone, PartialEq)]
pub struct LoggedSensors {
    /// Wall-clock time since the fake started, s.
    pub wall_s: f64,
    /// Steps the world had done.
    pub step: u64,
    /// Robot name.
    pub robot: String,
    /// `wifi` or `sercom`.
    pub link: &'static str,
    /// IR proximity ps0..ps7, raw.
    pub prox: [u16; 8],
    /// Motor steps left, right (wrapped to 16 bits as sent).
    pub steps: [i16; 2],
    /// Battery, raw.
    pub battery_raw: u16,
}

/// What one linked robot holds.
#[derive(Debug)]
pub(crate) struct RobotSlot {
    pub(crate) name: String,
    /// Index in the scenario.
    index: usize,
    /// Wheel speeds last commanded (after the firmware's clamp), steps/s.
    pub(crate) cmd: [i16; 2],
    /// IR proximity sensed in the last step.
    ir: [u16; 8],
    /// Motor steps, accumulated exactly (the wire carries them wrapped to i16).
    steps: [f64; 2],
    /// The R&B board.
    pub(crate) rab: RegisterFile,
    /// What the robot shows on its RGB LEDs, decoded (`crate::status`): the
    /// mode and the steered R&B message its controller reports.
    pub(crate) status: Option<Status>,
    /// Lockstep: sensor requests made so far (request `n` is period `n`'s).
    requests: u64,
    /// Lockstep: steps whose sensing is in the slot (`n + 1` once step `n`
    /// sensed): request `n` is answered once this exceeds `n`.
    sensed: u64,
    /// Lockstep: periods whose wheel command is final (the command sent after
    /// the reply to request `n`, or request `n + 1` itself, finishes period `n`):
    /// step `n` moves once this exceeds `n`.
    commanded: u64,
    /// Lockstep: the speeds and status of the period last finished, as they were
    /// when it finished (later commands, such as a driver's stop after its last
    /// period, are the next period's).
    period: ([i16; 2], Option<Status>),
    /// Server-side counters.
    pub(crate) malformed: u64,
    /// WiFi commands dropped by the backlog rule.
    pub(crate) dropped: u64,
    /// The proximity mode last set over sercom (`0xF0`), if any.
    pub(crate) proximity_mode: Option<wallfollow_wire::sercom::ProximityMode>,
}

impl RobotSlot {
    /// Robot `index` of the scenario, at rest, before any request.
    fn new(name: String, index: usize) -> Self {
        RobotSlot {
            name,
            index,
            cmd: [0, 0],
            ir: [0; 8],
            steps: [0.0; 2],
            rab: RegisterFile::new(),
            status: None,
            requests: 0,
            sensed: 0,
            commanded: 0,
            period: ([0, 0], None),
            malformed: 0,
            dropped: 0,
            proximity_mode: None,
        }
    }

    /// Lockstep: every period before `upto` has its command (the speeds and
    /// status now).
    fn finish_periods(&mut self, upto: u64) {
        if upto > self.commanded {
            self.commanded = upto;
            self.period = (self.cmd, self.status);
        }
    }
}

/// The state the world and the servers share.
///
/// Lockstep, per linked robot and period `n`: the robot's sensor request `n`
/// lets step `n` start (once every linked robot made its request `n`); the step
/// senses, and the request is answered with what the robot sensed at its pose at
/// the start of the step; the step then waits for the robot's command for period
/// `n` (the speeds it sends after that reply) and moves the robot with it. So the
/// decision on the readings of step `n` moves the robot in step `n`, as in
/// `wallfollow run`.
#[derive(Debug)]
pub(crate) struct World {
    pub(crate) robots: Vec<RobotSlot>,
    /// Steps done.
    step: u64,
    /// The run is over.
    pub(crate) finished: bool,
    log: Vec<LoggedCommand>,
    /// Every whole sensor packet sent.
    sent: Vec<LoggedSensors>,
}

/// The world's shared state, its condition variable and the constants.
#[derive(Debug)]
pub(crate) struct Shared {
    world: Mutex<World>,
    cv: Condvar,
    lockstep: bool,
    dt_s: f64,
    started: Instant,
    pub(crate) units: WheelUnits,
    cal: RangeCalibration,
    /// Set on SIGINT/SIGTERM: the world stops waiting for commands.
    stop: Arc<AtomicBool>,
}

/// A sensor packet of a linked robot as it is now.
pub(crate) fn sensor_packet(slot: &RobotSlot) -> SensorPacket {
    SensorPacket {
        prox: slot.ir,
        steps: steps_i16(slot.steps),
        battery_raw: BATTERY_RAW,
        // the selector of the WiFi / Bluetooth mode the fake imitates
        selector: 15,
        ..SensorPacket::default()
    }
}

/// Step counters as the firmware sends them: rounded, wrapped to 16 bits.
pub(crate) fn steps_i16(steps: [f64; 2]) -> [i16; 2] {
    steps.map(|s| (s.round() as i64) as i16)
}

impl Shared {
    pub(crate) fn lock(&self) -> MutexGuard<'_, World> {
        // a server thread that panicked holding the lock leaves the data usable
        self.world.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Waits on the world's condition variable (at most 50 ms, so that a stop is
    /// seen).
    fn wait<'a>(&self, w: MutexGuard<'a, World>) -> MutexGuard<'a, World> {
        self.cv.wait_timeout(w, Duration::from_millis(50)).unwrap_or_else(|p| p.into_inner()).0
    }

    /// A sensor request of robot `slot`. In lockstep it is request `n`: it
    /// finishes period `n - 1`'s command, lets step `n` start, and waits until the
    /// step has sensed (or the run is over). Returns the lock, the slot holding
    /// what the robot sensed at the start of step `n`.
    pub(crate) fn sensor_request(&self, slot: usize) -> MutexGuard<'_, World> {
        let mut w = self.lock();
        if self.lockstep && !w.finished {
            let r = &mut w.robots[slot];
            let n = r.requests;
            r.requests += 1;
            r.finish_periods(n);
            self.cv.notify_all();
            while w.robots[slot].sensed <= n && !w.finished {
                w = self.wait(w);
            }
        }
        w
    }

    /// Lockstep: the speeds robot `slot` just sent (a chain or a packet that
    /// set them, whole) are its command for the period last answered.
    pub(crate) fn period_commanded(&self, w: &mut World, slot: usize) {
        if self.lockstep {
            let r = &mut w.robots[slot];
            r.finish_periods(r.requests);
            self.cv.notify_all();
        }
    }

    /// What robot `slot` shows on its RGB LEDs (`0xF6`, `0xF7`, a WiFi packet).
    pub(crate) fn show(&self, w: &mut World, slot: usize, rgb: &[u8; 12]) {
        w.robots[slot].status = crate::status::decode(rgb);
    }

    /// Records a speed command of robot `slot` and applies it (clamped as the
    /// firmware's `motor_set_speed` clamps).
    pub(crate) fn command(&self, w: &mut World, slot: usize, command: &'static str, left: i16, right: i16) {
        let lim = self.units.limit_steps_s;
        w.robots[slot].cmd = [left.clamp(-lim, lim), right.clamp(-lim, lim)];
        let row = LoggedCommand {
            wall_s: self.started.elapsed().as_secs_f64(),
            step: w.step,
            robot: w.robots[slot].name.clone(),
            command,
            left_steps_s: left,
            right_steps_s: right,
        };
        w.log.push(row);
    }

    /// The sensor packet robot `slot` sends now over `link` (`wifi`, `sercom`),
    /// recorded in the sensor log.
    pub(crate) fn send_sensors(&self, w: &mut World, slot: usize, link: &'static str) -> SensorPacket {
        let p = sensor_packet(&w.robots[slot]);
        let row = LoggedSensors {
            wall_s: self.started.elapsed().as_secs_f64(),
            step: w.step,
            robot: w.robots[slot].name.clone(),
            link,
            prox: p.prox,
            steps: p.steps,
            battery_raw: p.battery_raw,
        };
        w.sent.push(row);
        p
    }

    /// Sets a robot's step counters (sercom `0xB0`, or `0xF7` with the steps flag).
    pub(crate) fn set_steps(&self, w: &mut World, slot: usize, left: i16, right: i16) {
        w.robots[slot].steps = [f64::from(left), f64::from(right)];
    }
}

/// The controller of a linked robot inside the world: records what it sensed and
/// drives at the speeds last commanded over its link.
pub struct LinkedController {
    shared: Arc<Shared>,
    slot: usize,
}

impl Controller for LinkedController {
    /// Step `n`: records what the robot sensed (for the reply to its request
    /// `n`), then, in lockstep, waits for its command for period `n`; returns the
    /// speeds last commanded, with the mode and steered message the robot shows
    /// on its LEDs (`link` and none if it shows none).
    fn step(&mut self, readings: &Readings<'_>) -> Decision {
        let sh = &*self.shared;
        let mut w = sh.lock();
        let n = w.step;
        let r = &mut w.robots[self.slot];
        r.ir = readings.ir_raw;
        for d in readings.rab {
            let data = u16::try_from(d.sender).unwrap_or(u16::MAX);
            r.rab.push(RabMessage::from_detection(data, d.range_m, d.bearing_rad, &sh.cal));
        }
        r.sensed = n + 1;
        if sh.lockstep {
            sh.cv.notify_all();
            while w.robots[self.slot].commanded <= n && !w.finished && !sh.stop.load(Ordering::Relaxed) {
                w = sh.wait(w);
            }
        }
        let r = &w.robots[self.slot];
        let ([l, rr], status) = if sh.lockstep { r.period } else { (r.cmd, r.status) };
        let status = status.unwrap_or_default();
        Decision {
            wheels: WheelCommand {
                left_rad_s: sh.units.steps_s_to_rad_s(l),
                right_rad_s: sh.units.steps_s_to_rad_s(rr),
            },
            mode: status.mode.unwrap_or(Mode::Custom("link")),
            // an index the period's readings do not have is no steering
            steered_to: status.steered.filter(|&k| k < readings.rab.len()),
        }
    }
}

/// Paces the world: real time, or step `n` once every linked robot made its
/// sensor request `n`.
struct FakePacer {
    shared: Arc<Shared>,
    stop: Arc<AtomicBool>,
}

impl Pacer for FakePacer {
    fn before_step(&mut self, _sim: &Simulation, step: u64) -> bool {
        if self.shared.lockstep {
            let mut w = self.shared.lock();
            while !w.robots.iter().all(|r| r.requests > step) {
                if self.stop.load(Ordering::Relaxed) {
                    return false;
                }
                w = self.shared.wait(w);
            }
        } else {
            let due = self.shared.started + Duration::from_secs_f64(step as f64 * self.shared.dt_s);
            loop {
                if self.stop.load(Ordering::Relaxed) {
                    return false;
                }
                let now = Instant::now();
                if now >= due {
                    break;
                }
                std::thread::sleep((due - now).min(Duration::from_millis(20)));
            }
        }
        !self.stop.load(Ordering::Relaxed)
    }

    fn after_step(&mut self, sim: &Simulation) {
        let per_rad = STEPS_PER_REV / (2.0 * std::f64::consts::PI);
        let dt = sim.dt_s();
        let mut w = self.shared.lock();
        for r in &mut w.robots {
            let wheels = sim.states()[r.index].wheels;
            r.steps[0] += wheels.left_rad_s * dt * per_rad;
            r.steps[1] += wheels.right_rad_s * dt * per_rad;
        }
        w.step += 1;
        self.shared.cv.notify_all();
    }
}

/// What a finished fake run produced.
#[derive(Debug)]
pub struct FakeReport {
    /// The run's result (as `run`'s).
    pub result: RunResult,
    /// Every speed command received.
    pub commands: Vec<LoggedCommand>,
    /// Every whole sensor packet sent.
    pub sensors: Vec<LoggedSensors>,
    /// Per linked robot: name, malformed inputs, WiFi commands dropped.
    pub counters: Vec<(String, u64, u64)>,
    /// Per linked robot: name and the proximity mode last set over sercom
    /// (`0xF0`; `None`: never set).
    pub proximity_modes: Vec<(String, Option<wallfollow_wire::sercom::ProximityMode>)>,
    /// Every fault that started (faults.csv).
    pub faults: Vec<FaultRow>,
}

/// Columns of commands.csv.
pub const COMMANDS_COLUMNS: [&str; 7] =
    ["wall_s", "step", "sim_t_s", "robot", "command", "left_steps_s", "right_steps_s"];

/// Columns of sensors.csv.
pub const SENSORS_COLUMNS: [&str; 16] = [
    "wall_s",
    "step",
    "sim_t_s",
    "robot",
    "link",
    "prox0",
    "prox1",
    "prox2",
    "prox3",
    "prox4",
    "prox5",
    "prox6",
    "prox7",
    "left_steps",
    "right_steps",
    "battery_raw",
];

/// A listening link, before the world starts.
enum Listener {
    Pty(Pty),
    Tcp(TcpListener),
}

/// Runs the fake: opens every link, calls `ready(name, url)` once per robot when
/// all are listening, steps the world until its duration or until `stop` is set,
/// then writes the run's files and `commands.csv` into `out`.
pub fn run_fake(
    s: &Scenario,
    opts: &FakeOptions,
    out: &Path,
    stop: Arc<AtomicBool>,
    mut ready: impl FnMut(&str, &str),
) -> Result<FakeReport, FakeError> {
    for (name, _) in &opts.faults {
        if !opts.robots.iter().any(|(n, _)| n == name) {
            let served = opts.robots.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>().join(", ");
            return Err(FakeError::BadFault {
                name: name.clone(),
                why: format!(
                    "robot {name:?} is not served (served: {served}); faults need a --robot {name}=URL"
                ),
            });
        }
    }
    let mut slots = Vec::new();
    let mut listeners = Vec::new();
    for (name, url) in &opts.robots {
        let Some(index) = s.robot_index(name) else {
            let known = s.robots.iter().map(|r| r.name.as_str()).collect::<Vec<_>>().join(", ");
            return Err(FakeError::UnknownRobot { name: name.clone(), known });
        };
        if slots.iter().any(|r: &RobotSlot| r.index == index) {
            return Err(FakeError::Duplicate(name.clone()));
        }
        let listen_err = |source| FakeError::Listen { name: name.clone(), url: url.to_string(), source };
        let listener = match url {
            LinkUrl::Pty => Listener::Pty(Pty::open().map_err(listen_err)?),
            LinkUrl::Tcp { host, port } => {
                Listener::Tcp(TcpListener::bind((host.as_str(), *port)).map_err(listen_err)?)
            }
            LinkUrl::Serial(_) => {
                return Err(FakeError::BadUrl {
                    name: name.clone(),
                    why: "a simulated robot serves tcp://HOST:PORT or pty, not an existing serial device"
                        .into(),
                });
            }
        };
        slots.push(RobotSlot::new(name.clone(), index));
        listeners.push(listener);
    }
    let shared = Arc::new(Shared {
        world: Mutex::new(World {
            robots: slots,
            step: 0,
            finished: false,
            log: Vec::new(),
            sent: Vec::new(),
        }),
        cv: Condvar::new(),
        lockstep: opts.lockstep,
        dt_s: s.world.dt_s,
        started: Instant::now(),
        units: WheelUnits::default(),
        cal: RangeCalibration::default(),
        stop: Arc::clone(&stop),
    });
    let mut controllers: Vec<Option<BoxedController>> =
        s.robots.iter().map(|r| Some(r.controller.build())).collect();
    {
        let w = shared.lock();
        for (slot, r) in w.robots.iter().enumerate() {
            controllers[r.index] = Some(Box::new(LinkedController { shared: Arc::clone(&shared), slot }));
        }
    }
    let controllers: Vec<BoxedController> = controllers.into_iter().flatten().collect();
    let fault_log: fault::FaultLog = Arc::default();
    let linked: Vec<usize> = shared.lock().robots.iter().map(|r| r.index).collect();
    for (slot, l) in listeners.into_iter().enumerate() {
        let name = opts.robots[slot].0.clone();
        let sh = Arc::clone(&shared);
        let specs: Vec<FaultSpec> =
            opts.faults.iter().filter(|(n, _)| *n == name).map(|(_, f)| f.clone()).collect();
        let proto = match l {
            Listener::Pty(_) => fault::Proto::Sercom,
            Listener::Tcp(_) => fault::Proto::Wifi,
        };
        let faults = fault::RobotFaults::new(&name, proto, specs, Arc::clone(&fault_log), &shared);
        match l {
            Listener::Pty(pty) => {
                ready(&name, &pty.url().to_string());
                std::thread::Builder::new()
                    .name(format!("fake-serial-{name}"))
                    .spawn(move || serial::serve(sh, slot, pty, faults))
                    .map_err(|source| FakeError::Io { path: PathBuf::from("thread"), source })?;
            }
            Listener::Tcp(tcp) => {
                let url = match tcp.local_addr() {
                    Ok(a) => format!("tcp://{a}"),
                    Err(_) => opts.robots[slot].1.to_string(),
                };
                ready(&name, &url);
                std::thread::Builder::new()
                    .name(format!("fake-wifi-{name}"))
                    .spawn(move || wifi::serve(sh, slot, tcp, faults))
                    .map_err(|source| FakeError::Io { path: PathBuf::from("thread"), source })?;
            }
        }
    }
    let mut pacer = FakePacer { shared: Arc::clone(&shared), stop };
    let run_opts = RunOptions { threads: 1, logs: true, plots: opts.plots, ..RunOptions::default() };
    let result = run_paced_to_dir(s, out, run_opts, Paced { controllers, linked, pacer: &mut pacer });
    let (commands, sensors, counters, proximity_modes) = {
        let mut w = shared.lock();
        w.finished = true;
        shared.cv.notify_all();
        let counters = w.robots.iter().map(|r| (r.name.clone(), r.malformed, r.dropped)).collect();
        let modes = w.robots.iter().map(|r| (r.name.clone(), r.proximity_mode)).collect();
        (std::mem::take(&mut w.log), std::mem::take(&mut w.sent), counters, modes)
    };
    let result = result?;
    write_commands(&out.join("commands.csv"), &commands, s.world.dt_s)?;
    write_sensors(&out.join("sensors.csv"), &sensors, s.world.dt_s)?;
    let faults = fault_log.lock().unwrap_or_else(|p| p.into_inner()).clone();
    if !opts.faults.is_empty() {
        let path = out.join("faults.csv");
        fault::write_faults(&path, &faults).map_err(|source| FakeError::Io { path, source })?;
    }
    Ok(FakeReport { result, commands, sensors, counters, proximity_modes, faults })
}

fn write_commands(path: &Path, rows: &[LoggedCommand], dt_s: f64) -> Result<(), FakeError> {
    let io = |source| FakeError::Io { path: path.to_path_buf(), source };
    let file = wallfollow_fsio::AtomicFile::create(path).map_err(io)?;
    let mut w = csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(file);
    let csv_io = |e: csv::Error| FakeError::Io { path: path.to_path_buf(), source: e.into() };
    w.write_record(COMMANDS_COLUMNS).map_err(csv_io)?;
    for r in rows {
        w.write_record([
            format!("{:.6}", r.wall_s),
            r.step.to_string(),
            format!("{:.3}", r.step as f64 * dt_s),
            r.robot.clone(),
            r.command.to_owned(),
            r.left_steps_s.to_string(),
            r.right_steps_s.to_string(),
        ])
        .map_err(csv_io)?;
    }
    let f = w.into_inner().map_err(|e| io(e.into_error()))?;
    f.commit().map_err(io)
}

/// sensors.csv: one row per whole sensor packet sent, in the order sent (so the
/// k-th packet a client read on a link is the k-th row of its robot and link).
fn write_sensors(path: &Path, rows: &[LoggedSensors], dt_s: f64) -> Result<(), FakeError> {
    write_csv(
        path,
        &SENSORS_COLUMNS,
        rows.iter().map(|r| {
            let mut rec = vec![
                format!("{:.6}", r.wall_s),
                r.step.to_string(),
                format!("{:.3}", r.step as f64 * dt_s),
                r.robot.clone(),
                r.link.to_owned(),
            ];
            rec.extend(r.prox.iter().map(|v| v.to_string()));
            rec.extend(r.steps.iter().map(|v| v.to_string()));
            rec.push(r.battery_raw.to_string());
            rec
        }),
    )
}

fn write_csv(path: &Path, header: &[&str], rows: impl Iterator<Item = Vec<String>>) -> Result<(), FakeError> {
    let io = |source| FakeError::Io { path: path.to_path_buf(), source };
    let file = wallfollow_fsio::AtomicFile::create(path).map_err(io)?;
    let mut w = csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(file);
    let csv_io = |e: csv::Error| FakeError::Io { path: path.to_path_buf(), source: e.into() };
    w.write_record(header).map_err(csv_io)?;
    for rec in rows {
        w.write_record(rec).map_err(csv_io)?;
    }
    let f = w.into_inner().map_err(|e| io(e.into_error()))?;
    f.commit().map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_robot() -> Shared {
        let slot = RobotSlot {
            name: "leader".into(),
            ir: [1, 2, 3, 4, 5, 6, 7, 4095],
            // 32768.4 steps wrap to -32768 on the wire
            steps: [32768.4, -2.6],
            ..RobotSlot::new(String::new(), 0)
        };
        Shared {
            world: Mutex::new(World {
                robots: vec![slot],
                step: 7,
                finished: false,
                log: Vec::new(),
                sent: Vec::new(),
            }),
            cv: Condvar::new(),
            lockstep: false,
            dt_s: 0.032,
            started: Instant::now(),
            units: WheelUnits::default(),
            cal: RangeCalibration::default(),
            stop: Arc::new(AtomicBool::new(false)),
        }
    }

    #[test]
    fn every_sensor_packet_sent_is_logged_as_encoded() {
        let shared = one_robot();
        let mut w = shared.lock();
        let p = shared.send_sensors(&mut w, 0, "wifi");
        let bytes = p.encode_wifi();
        // what the client decodes: ps7 at offsets 51-52, steps at 79-82, battery 83-84
        assert_eq!([bytes[51], bytes[52]], [0xFF, 0x0F]);
        assert_eq!([bytes[79], bytes[80], bytes[81], bytes[82]], [0x00, 0x80, 0xFD, 0xFF]);
        w.robots[0].ir[0] = 99;
        shared.send_sensors(&mut w, 0, "sercom");
        let sent = std::mem::take(&mut w.sent);
        assert_eq!(sent.len(), 2);
        let r = &sent[0];
        assert_eq!((r.step, r.robot.as_str(), r.link), (7, "leader", "wifi"));
        assert_eq!(r.prox, [1, 2, 3, 4, 5, 6, 7, 4095]);
        assert_eq!(r.steps, [-32768, -3]);
        assert_eq!(r.battery_raw, BATTERY_RAW);
        assert_eq!((sent[1].prox[0], sent[1].link), (99, "sercom"));

        let dir = std::env::temp_dir().join(format!("wallfollow-fake-sensors-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("sensors.csv");
        write_sensors(&path, &sent, 0.032).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], SENSORS_COLUMNS.join(","));
        let row: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(row.len(), SENSORS_COLUMNS.len());
        assert_eq!(row[1..].join(","), "7,0.224,leader,wifi,1,2,3,4,5,6,7,4095,-32768,-3,3800");
        assert!(lines[2].contains(",sercom,99,"));
    }
}
