//! `wallfollow robot`: a scenario's controllers driving real e-puck2 robots, one
//! link per robot (issue #17, item 2).
//!
//! Each robot gets a thread. Every control period (the scenario's `dt_s`, the
//! paper's 32 ms) it reads the sensors (IR, motor steps and, for a controller that
//! needs it, the R&B board's queue), turns them into the [`Readings`] the
//! simulator would give, steps the controller and sends the wheel command in
//! steps/s, clamped to the firmware's +-1100 ([`WheelUnits`]).
//!
//! Safety ([`STOP_AFTER`]): zero speeds are sent when the run ends for any reason
//! (duration reached, SIGINT/SIGTERM, an error, the program leaving), and whenever
//! no fresh sensor packet arrived for 200 ms: a period's read waits at most until
//! [`SENSE_BUDGET`] after the last good packet, and a failed read is followed at
//! once by zeros. A link that failed is recovered (resynchronised, or reopened if
//! it closed; both send zeros first) for up to `reconnect_s`; then the run ends
//! with [`DriveError::LinkLost`]. Nothing the robot sends can crash the driver:
//! replies are decoded by `wallfollow_wire`, which never panics, and bad ones are
//! counted and skipped.

mod link;
mod output;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use wallfollow_control::Readings;
use wallfollow_control::kinematics::Pose;
use wallfollow_experiment::ErrorKind;
use wallfollow_experiment::scenario::Scenario;
use wallfollow_wire::RangeCalibration;
use wallfollow_wire::units::{WheelUnits, step_delta};

pub use link::{
    Fault, LinkCounters, PROXIMITY_MODE, RobotLink, Sensed, SercomLink, WRITE_TIMEOUT, WifiLink, open,
    reading_of,
};
pub use output::{LINK_COLUMNS, RobotSummary, RunSummary};

use crate::transport::{LinkUrl, UrlError};

/// No fresh sensor packet for this long and the robot is told to stop.
pub const STOP_AFTER: Duration = Duration::from_millis(200);

/// How long after the last good packet a period's read may wait: what is left of
/// [`STOP_AFTER`] is the margin to send the zeros.
pub const SENSE_BUDGET: Duration = Duration::from_millis(150);

/// How long opening a link (and flushing sercom's banner) may take.
const OPEN_TIMEOUT: Duration = Duration::from_secs(3);

/// One `--connect NAME=URL`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Connect {
    /// The robot's name in the scenario.
    pub robot: String,
    /// Its link.
    pub url: LinkUrl,
}

impl std::str::FromStr for Connect {
    type Err = DriveError;
    fn from_str(s: &str) -> Result<Self, DriveError> {
        let (robot, url) = s.split_once('=').ok_or_else(|| DriveError::BadConnect(s.to_owned()))?;
        if robot.is_empty() {
            return Err(DriveError::BadConnect(s.to_owned()));
        }
        let url: LinkUrl = url.parse().map_err(|e| DriveError::Url { robot: robot.to_owned(), source: e })?;
        if url == LinkUrl::Pty {
            return Err(DriveError::PtyUrl(robot.to_owned()));
        }
        Ok(Self { robot: robot.to_owned(), url })
    }
}

/// How the driver runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveOptions {
    /// Do not pace the periods on the wall clock: each period starts as soon as
    /// the previous one ended (for a simulated robot run with `fake-epuck
    /// --lockstep`, whose world advances one period per sensor request). Late
    /// periods are not counted then.
    pub lockstep: bool,
    /// How long to try to get a failed link back before giving up, s.
    pub reconnect_s: f64,
}

impl Default for DriveOptions {
    fn default() -> Self {
        Self { lockstep: false, reconnect_s: 5.0 }
    }
}

/// What can go wrong.
#[derive(Debug, thiserror::Error)]
pub enum DriveError {
    /// A `--connect` that is not `NAME=URL`.
    #[error(
        "--connect {0:?}: expected NAME=URL (e.g. leader=serial:///dev/rfcomm0 or leader=tcp://192.168.1.20)"
    )]
    BadConnect(String),
    /// A URL that does not parse.
    #[error("--connect {robot}: {source}")]
    Url {
        /// The robot.
        robot: String,
        /// The cause.
        source: UrlError,
    },
    /// `pty` names a link a simulated robot serves.
    #[error(
        "--connect {0}=pty: a driver connects to a robot's link (serial://PATH or tcp://HOST[:PORT]); `pty` is for fake-epuck"
    )]
    PtyUrl(String),
    /// A `--connect` for a robot the scenario does not have.
    #[error("--connect {robot}: no robot of that name in the scenario (robots are: {robots})")]
    UnknownRobot {
        /// The name given.
        robot: String,
        /// The scenario's robots.
        robots: String,
    },
    /// Two links for one robot.
    #[error("--connect {0}: given twice")]
    Duplicate(String),
    /// A robot of the scenario without a link.
    #[error("robot {robot}: no link (every robot of the scenario needs one: --connect {robot}=URL)")]
    MissingLink {
        /// The robot.
        robot: String,
    },
    /// A controller that needs the R&B board on a WiFi link.
    #[error(
        "robot {robot}: its {kind} controller needs the range & bearing board, which the WiFi link {url} cannot deliver (the stock firmware's sensor packet has no R&B data): connect it over Bluetooth or USB serial instead (--connect {robot}=serial:///dev/rfcomm0), or give it `sensing = \"ir\"` if it is a wall follower"
    )]
    NeedsRab {
        /// The robot.
        robot: String,
        /// Its controller kind.
        kind: &'static str,
        /// The link given.
        url: String,
    },
    /// Opening a link failed.
    #[error("robot {robot}: cannot open {url}: {fault}")]
    Open {
        /// The robot.
        robot: String,
        /// The link.
        url: String,
        /// What happened.
        fault: Fault,
    },
    /// A link failed and did not come back.
    #[error(
        "robot {robot}: link {url} failed at t = {t_s:.3} s ({first}) and was not back after {reconnect_s} s of trying (last: {fault}); zero speeds were sent (the outputs cover the run up to then)"
    )]
    LinkLost {
        /// The robot.
        robot: String,
        /// The link.
        url: String,
        /// Run time at the failure, s.
        t_s: f64,
        /// The fault that started it, as text.
        first: String,
        /// The last fault (of the recovery, or the first if none was tried).
        fault: Fault,
        /// How long recovery was tried, s.
        reconnect_s: f64,
    },
    /// Writing an output failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A robot's thread panicked (a bug: the robots were told to stop).
    #[error("robot {0}: the control thread panicked; zero speeds were sent")]
    Panicked(String),
}

impl DriveError {
    /// Bad input (found before anything moved, exit 2) or a failure (exit 1).
    pub fn kind(&self) -> ErrorKind {
        match self {
            Self::BadConnect(_)
            | Self::Url { .. }
            | Self::PtyUrl(_)
            | Self::UnknownRobot { .. }
            | Self::Duplicate(_)
            | Self::MissingLink { .. }
            | Self::NeedsRab { .. } => ErrorKind::Input,
            Self::Open { .. } | Self::LinkLost { .. } | Self::Io { .. } | Self::Panicked(_) => {
                ErrorKind::Failure
            }
        }
    }
}

/// Pairs every robot of the scenario with its link, in scenario order, and
/// refuses what cannot work: a missing, unknown or doubled link, or a controller
/// that needs the R&B board on a WiFi link. Nothing is opened.
pub fn plan(s: &Scenario, connects: &[Connect]) -> Result<Vec<LinkUrl>, DriveError> {
    let names = || s.robots.iter().map(|r| r.name.as_str()).collect::<Vec<_>>().join(", ");
    let mut by_name: BTreeMap<&str, &LinkUrl> = BTreeMap::new();
    for c in connects {
        if s.robot_index(&c.robot).is_none() {
            return Err(DriveError::UnknownRobot { robot: c.robot.clone(), robots: names() });
        }
        if by_name.insert(&c.robot, &c.url).is_some() {
            return Err(DriveError::Duplicate(c.robot.clone()));
        }
    }
    let mut urls = Vec::with_capacity(s.robots.len());
    for r in &s.robots {
        let url =
            by_name.get(r.name.as_str()).ok_or_else(|| DriveError::MissingLink { robot: r.name.clone() })?;
        if matches!(url, LinkUrl::Tcp { .. }) && needs_rab(&r.controller) {
            return Err(DriveError::NeedsRab {
                robot: r.name.clone(),
                kind: r.controller.kind(),
                url: url.to_string(),
            });
        }
        urls.push((*url).clone());
    }
    Ok(urls)
}

/// Whether a robot's controller reads the R&B board
/// ([`wallfollow_experiment::scenario::ControllerSpec::needs_rab`]).
fn needs_rab(c: &wallfollow_experiment::scenario::ControllerSpec) -> bool {
    c.needs_rab()
}

/// One trajectory.csv row (the columns of `wallfollow run`'s; what needs ground
/// truth is left empty).
#[derive(Debug, Clone)]
struct TrajRow {
    t: f64,
    pose: Pose,
    mode: &'static str,
    left_rad_s: f64,
    right_rad_s: f64,
    ir_max: u16,
    /// The sensor packet's eight IR values (ir.csv); `None` without a fresh packet.
    ir: Option<[u16; 8]>,
    steered_sender: Option<u32>,
}

/// One detections.csv row.
#[derive(Debug, Clone)]
struct DetRow {
    t: f64,
    index: usize,
    sender: u32,
    bearing_rad: f64,
    range_m: f64,
    steered: bool,
}

/// One link-log row.
#[derive(Debug, Clone)]
struct LinkRow {
    t: f64,
    period: u64,
    sent: u64,
    received: u64,
    rtt_ms: Option<f64>,
    late: bool,
    status: &'static str,
}

/// What one robot's thread did.
#[derive(Debug, Default)]
struct RobotRun {
    traj: Vec<TrajRow>,
    dets: Vec<DetRow>,
    link: Vec<LinkRow>,
    counters: LinkCounters,
    periods: u64,
    good: u64,
    late: u64,
    stops: u64,
    recoveries: u64,
    distance_m: f64,
    max_stale_ms: f64,
    modes: BTreeMap<&'static str, u64>,
}

/// Sends zero speeds when dropped (the thread's exit, whatever the reason).
struct StopGuard<'a>(&'a mut dyn RobotLink);

impl Drop for StopGuard<'_> {
    fn drop(&mut self) {
        let _ = self.0.stop();
    }
}

/// Everything a robot's thread needs.
struct RobotTask<'a> {
    index: usize,
    name: &'a str,
    url: &'a LinkUrl,
    controller: wallfollow_sim::BoxedController,
    rab: bool,
    units: WheelUnits,
    cal: RangeCalibration,
    axle_m: f64,
    pose: Pose,
    dt_s: f64,
    periods: u64,
}

/// The result of [`drive`].
#[derive(Debug)]
pub struct DriveResult {
    /// summary.json's content.
    pub summary: RunSummary,
    /// The first error, if the run ended on one (the outputs are written anyway).
    pub error: Option<DriveError>,
}

/// Runs the scenario on the robots at `urls` (from [`plan`], scenario order) for
/// its duration or until `stop` is set, then writes DIR/trajectory.csv,
/// DIR/detections.csv, DIR/ir.csv, DIR/link.csv, DIR/summary.json and DIR/world.json.
pub fn drive(
    s: &Scenario,
    urls: &[LinkUrl],
    out: &Path,
    opts: DriveOptions,
    stop: &AtomicBool,
) -> Result<DriveResult, DriveError> {
    std::fs::create_dir_all(out).map_err(|e| DriveError::Io { path: out.to_path_buf(), source: e })?;
    let periods = wallfollow_experiment::run::step_count(s);
    // one robot's failure ends everyone's run
    let abort = Arc::new(AtomicBool::new(false));
    let started = Instant::now();
    let mut links: Vec<Box<dyn RobotLink>> = Vec::with_capacity(urls.len());
    for (r, url) in s.robots.iter().zip(urls) {
        match link::open(url, Instant::now() + OPEN_TIMEOUT) {
            Ok(l) => links.push(l),
            Err(fault) => {
                // the links already open stop their robots as they drop
                for l in &mut links {
                    let _ = l.stop();
                }
                return Err(DriveError::Open { robot: r.name.clone(), url: url.to_string(), fault });
            }
        }
    }
    let tasks: Vec<RobotTask<'_>> = s
        .robots
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let spec = &s.world.robots[i];
            RobotTask {
                index: i,
                name: &r.name,
                url: &urls[i],
                controller: r.controller.build(),
                rab: needs_rab(&r.controller),
                units: WheelUnits { wheel_radius_m: spec.body.wheel_radius_m, ..WheelUnits::default() },
                cal: RangeCalibration::default(),
                axle_m: spec.body.axle_m,
                pose: Pose { x: spec.pose.x, y: spec.pose.y, theta: spec.pose.theta },
                dt_s: s.world.dt_s,
                periods,
            }
        })
        .collect();
    let t0 = Instant::now();
    let results: Vec<(RobotRun, Option<DriveError>)> = std::thread::scope(|scope| {
        let handles: Vec<_> = tasks
            .into_iter()
            .zip(links.iter_mut())
            .map(|(task, l)| {
                let abort = Arc::clone(&abort);
                let name = task.name.to_owned();
                let h = std::thread::Builder::new().name(format!("robot-{name}")).spawn_scoped(
                    scope,
                    move || {
                        let r = robot_loop(task, &mut **l, t0, opts, stop, &abort);
                        if r.1.is_some() {
                            abort.store(true, Ordering::Relaxed);
                        }
                        r
                    },
                );
                (name, h)
            })
            .collect();
        handles
            .into_iter()
            .map(|(name, h)| match h.map_err(|_| ()).and_then(|h| h.join().map_err(|_| ())) {
                Ok(r) => r,
                Err(()) => {
                    abort.store(true, Ordering::Relaxed);
                    (RobotRun::default(), Some(DriveError::Panicked(name)))
                }
            })
            .collect()
    });
    // belt and braces: every robot told to stop once more, then the links close
    for l in &mut links {
        let _ = l.stop();
    }
    drop(links);
    let elapsed_s = started.elapsed().as_secs_f64();
    let names: Vec<String> = s.robots.iter().map(|r| r.name.clone()).collect();
    let mut error = None;
    let mut runs = Vec::with_capacity(results.len());
    for (run, e) in results {
        if error.is_none() {
            error = e;
        }
        runs.push(run);
    }
    let summary = output::write(s, urls, &names, &runs, opts, elapsed_s, out)?;
    Ok(DriveResult { summary, error })
}

/// One robot's control loop; returns what it did and the error that ended it.
fn robot_loop(
    mut task: RobotTask<'_>,
    link: &mut dyn RobotLink,
    t0: Instant,
    opts: DriveOptions,
    stop: &AtomicBool,
    abort: &AtomicBool,
) -> (RobotRun, Option<DriveError>) {
    let mut run = RobotRun::default();
    let guard = StopGuard(link);
    let dt = Duration::from_secs_f64(task.dt_s);
    let mut last_good = Instant::now();
    let mut last_steps: Option<[i16; 2]> = None;
    let mut error = None;
    for k in 0..task.periods {
        if stop.load(Ordering::Relaxed) || abort.load(Ordering::Relaxed) {
            break;
        }
        let start = if opts.lockstep {
            Instant::now()
        } else {
            let due = t0 + dt.mul_f64(k as f64);
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
            due
        };
        let t = if opts.lockstep { k as f64 * task.dt_s } else { start.duration_since(t0).as_secs_f64() };
        let before = guard.0.counters();
        run.periods += 1;
        let sensed = guard.0.sense(last_good + SENSE_BUDGET, task.rab);
        let (status, rtt_ms) = match sensed {
            Ok(sensed) => {
                let now = Instant::now();
                run.max_stale_ms = run.max_stale_ms.max(now.duration_since(last_good).as_secs_f64() * 1e3);
                last_good = now;
                run.good += 1;
                let rtt_ms = sensed.rtt.as_secs_f64() * 1e3;
                let (l, r, leds) = step_once(&mut task, &sensed, &mut last_steps, t, &mut run);
                guard.0.show(leds);
                if let Err(f) = guard.0.command(l, r, k + 1 < task.periods) {
                    // the speeds did not go out: stop (best effort) and recover
                    let _ = guard.0.stop();
                    run.stops += 1;
                    let status = status_of(&f);
                    run.link.push(link_row(t, k, before, guard.0.counters(), Some(rtt_ms), false, status));
                    if let Err(e) = recover(&task, guard.0, f, t, opts, &mut run, stop, abort) {
                        error = Some(e);
                        break;
                    }
                    last_good = Instant::now();
                    continue;
                }
                ("ok", Some(rtt_ms))
            }
            Err(fault) => {
                // no fresh packet: stop now, then get the link back
                let _ = guard.0.stop();
                run.stops += 1;
                *run.modes.entry("no_sensors").or_default() += 1;
                run.traj.push(TrajRow {
                    t,
                    pose: task.pose,
                    mode: "no_sensors",
                    left_rad_s: 0.0,
                    right_rad_s: 0.0,
                    ir_max: 0,
                    ir: None,
                    steered_sender: None,
                });
                let status = status_of(&fault);
                run.link.push(link_row(t, k, before, guard.0.counters(), None, false, status));
                if let Err(e) = recover(&task, guard.0, fault, t, opts, &mut run, stop, abort) {
                    error = Some(e);
                    break;
                }
                last_good = Instant::now();
                continue;
            }
        };
        let late = !opts.lockstep && Instant::now() > start + dt;
        if late {
            run.late += 1;
        }
        run.link.push(link_row(t, k, before, guard.0.counters(), rtt_ms, late, status));
    }
    run.counters = guard.0.counters();
    drop(guard);
    (run, error)
}

/// A failed period's status in link.csv.
fn status_of(f: &Fault) -> &'static str {
    match f {
        Fault::Timeout { .. } => "timeout",
        Fault::Malformed(_) => "malformed",
        Fault::Closed(_) => "closed",
        Fault::WriteTimeout => "write_timeout",
    }
}

#[allow(clippy::too_many_arguments)]
fn recover(
    task: &RobotTask<'_>,
    link: &mut dyn RobotLink,
    fault: Fault,
    t: f64,
    opts: DriveOptions,
    run: &mut RobotRun,
    stop: &AtomicBool,
    abort: &AtomicBool,
) -> Result<(), DriveError> {
    let give_up = Instant::now() + Duration::from_secs_f64(opts.reconnect_s.max(0.0));
    let first = fault.to_string();
    let mut last = fault;
    while Instant::now() < give_up && !stop.load(Ordering::Relaxed) && !abort.load(Ordering::Relaxed) {
        let slice = (Instant::now() + Duration::from_secs(1)).min(give_up);
        match link.recover(slice) {
            Ok(()) => {
                run.recoveries += 1;
                return Ok(());
            }
            Err(f) => last = f,
        }
    }
    if stop.load(Ordering::Relaxed) || abort.load(Ordering::Relaxed) {
        return Ok(());
    }
    Err(DriveError::LinkLost {
        robot: task.name.to_owned(),
        url: task.url.to_string(),
        t_s: t,
        first,
        fault: last,
        reconnect_s: opts.reconnect_s,
    })
}

fn link_row(
    t: f64,
    period: u64,
    before: LinkCounters,
    after: LinkCounters,
    rtt_ms: Option<f64>,
    late: bool,
    status: &'static str,
) -> LinkRow {
    LinkRow {
        t,
        period,
        sent: after.sent - before.sent,
        received: after.received - before.received,
        rtt_ms,
        late,
        status,
    }
}

/// Odometry, readings, controller: the wheel command to send, steps/s, and what
/// the RGB LEDs show of the decision ([`crate::status`]).
fn step_once(
    task: &mut RobotTask<'_>,
    sensed: &Sensed,
    last_steps: &mut Option<[i16; 2]>,
    t: f64,
    run: &mut RobotRun,
) -> (i16, i16, [u8; 12]) {
    let steps = sensed.packet.steps;
    if let Some(prev) = *last_steps {
        let dl = task.units.steps_to_m(i64::from(step_delta(prev[0], steps[0])));
        let dr = task.units.steps_to_m(i64::from(step_delta(prev[1], steps[1])));
        let r = task.units.wheel_radius_m;
        // the arc the wheels rolled, as one unit-time step at dl/r, dr/r rad/s
        task.pose.advance(dl / r, dr / r, 1.0, r, task.axle_m);
        run.distance_m += 0.5 * (dl.abs() + dr.abs());
    }
    *last_steps = Some(steps);
    let rab: Vec<_> = sensed.rab.iter().map(|m| reading_of(m, &task.cal)).collect();
    let readings = Readings {
        dt_s: task.dt_s,
        ir_raw: sensed.packet.prox,
        rab: &rab,
        self_id: task.index as wallfollow_control::RobotId,
    };
    let d = task.controller.step(&readings);
    let left = task.units.rad_s_to_steps_s(d.wheels.left_rad_s);
    let right = task.units.rad_s_to_steps_s(d.wheels.right_rad_s);
    let steered = d.steered_to.filter(|&i| i < rab.len());
    for (i, r) in rab.iter().enumerate() {
        run.dets.push(DetRow {
            t,
            index: i,
            sender: r.sender,
            bearing_rad: r.bearing_rad,
            range_m: r.range_m,
            steered: steered == Some(i),
        });
    }
    let mode = d.mode.as_str();
    *run.modes.entry(mode).or_default() += 1;
    run.traj.push(TrajRow {
        t,
        pose: task.pose,
        mode,
        left_rad_s: task.units.steps_s_to_rad_s(left),
        right_rad_s: task.units.steps_s_to_rad_s(right),
        ir_max: sensed.packet.prox.iter().copied().max().unwrap_or(0),
        ir: Some(sensed.packet.prox),
        steered_sender: steered.map(|i| rab[i].sender),
    });
    (left, right, crate::status::encode(d.mode, steered))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn connect_args_parse() {
        let c: Connect = "leader=serial:///dev/rfcomm0".parse().unwrap();
        assert_eq!(c.robot, "leader");
        assert_eq!(c.url, LinkUrl::Serial("/dev/rfcomm0".into()));
        let c: Connect = "f=tcp://127.0.0.1".parse().unwrap();
        assert_eq!(c.url, LinkUrl::Tcp { host: "127.0.0.1".into(), port: 1000 });
        assert!(matches!("leader".parse::<Connect>(), Err(DriveError::BadConnect(_))));
        assert!(matches!("=tcp://x".parse::<Connect>(), Err(DriveError::BadConnect(_))));
        assert!(matches!("a=udp://x".parse::<Connect>(), Err(DriveError::Url { .. })));
        assert!(matches!("a=pty".parse::<Connect>(), Err(DriveError::PtyUrl(_))));
    }
}
