//! The files `wallfollow robot` writes: trajectory.csv and detections.csv with
//! `wallfollow run`'s columns (poses from wheel odometry; what only ground truth
//! knows left empty), ir.csv (the eight IR values of every sensor packet),
//! link.csv (one row per robot per period), summary.json (what can be computed
//! without ground truth) and world.json (the scenario resolved, source `robot`).
//! Each is written whole to a temporary file and moved into place.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};
use wallfollow_experiment::run::{DETECTIONS_COLUMNS, IR_COLUMNS, TRAJECTORY_COLUMNS, world_json};
use wallfollow_experiment::scenario::Scenario;
use wallfollow_fsio::AtomicFile;

use super::{DriveError, DriveOptions, RobotRun};
use crate::transport::LinkUrl;

/// Columns of link.csv: run time (s), robot, period number, bytes sent and
/// received in the period, the sensor read's round-trip time (ms, empty if it
/// failed), whether the period ended after its deadline (0/1, always 0 in
/// lockstep), and the period's status (`ok`, `timeout`, `malformed`, `closed`,
/// `write_timeout`: a write the robot did not take in time).
pub const LINK_COLUMNS: [&str; 8] =
    ["t", "robot", "period", "sent_bytes", "received_bytes", "rtt_ms", "late", "status"];

/// One robot's part of summary.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotSummary {
    /// Controller kind.
    pub controller: String,
    /// The link, as a URL.
    pub link: String,
    /// Control periods run.
    pub periods: u64,
    /// Periods with a fresh sensor packet.
    pub good_periods: u64,
    /// Periods that ended after their deadline (real time only).
    pub late_periods: u64,
    /// `late_periods / periods`.
    pub late_fraction: f64,
    /// Periods without sensors, each followed at once by zero speeds.
    pub stops: u64,
    /// Times the link was resynchronised or reopened.
    pub recoveries: u64,
    /// Malformed replies skipped.
    pub malformed: u64,
    /// Replies cut short.
    pub truncated: u64,
    /// Writes the robot did not take within `WRITE_TIMEOUT` (it stopped reading).
    #[serde(default)]
    pub write_timeouts: u64,
    /// Bytes sent.
    pub bytes_sent: u64,
    /// Bytes received.
    pub bytes_received: u64,
    /// Mean round-trip time of the sensor reads, ms.
    pub rtt_ms_mean: f64,
    /// 99th percentile of the round-trip times, ms.
    pub rtt_ms_p99: f64,
    /// Largest round-trip time, ms.
    pub rtt_ms_max: f64,
    /// Longest time between two fresh sensor packets, ms.
    pub max_stale_ms: f64,
    /// Distance the wheels rolled (mean of both), m.
    pub odometry_distance_m: f64,
    /// Final odometry pose: x m, y m, theta rad (world frame, from the start pose).
    pub final_pose: [f64; 3],
    /// R&B messages received.
    pub detections: u64,
    /// Fraction of periods per controller mode (`no_sensors`: no fresh packet).
    pub mode_fraction: BTreeMap<String, f64>,
}

/// summary.json of `wallfollow robot`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Control period, s.
    pub dt_s: f64,
    /// The scenario's duration, s.
    pub duration_s: f64,
    /// Wall-clock time the run took, s.
    pub elapsed_s: f64,
    /// Whether periods were paced by the link (lockstep) or the clock.
    pub lockstep: bool,
    /// Each robot's figures, by name.
    pub robots: BTreeMap<String, RobotSummary>,
    /// The scenario's name.
    pub scenario: String,
    /// Periods the scenario asks for.
    pub steps: u64,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> DriveError + '_ {
    move |source| DriveError::Io { path: path.to_path_buf(), source }
}

fn csv_writer(path: &Path) -> Result<csv::Writer<AtomicFile>, DriveError> {
    let f = AtomicFile::create(path).map_err(io(path))?;
    Ok(csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(f))
}

fn finish(w: csv::Writer<AtomicFile>, path: &Path) -> Result<AtomicFile, DriveError> {
    w.into_inner().map_err(|e| DriveError::Io { path: path.to_path_buf(), source: e.into_error() })
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// Writes the six files and returns the summary.
pub(super) fn write(
    s: &Scenario,
    urls: &[LinkUrl],
    names: &[String],
    runs: &[RobotRun],
    opts: DriveOptions,
    elapsed_s: f64,
    out: &Path,
) -> Result<RunSummary, DriveError> {
    let name_of = |id: u32| names.get(id as usize).map_or_else(|| id.to_string(), Clone::clone);
    let traj_path = out.join("trajectory.csv");
    let det_path = out.join("detections.csv");
    let link_path = out.join("link.csv");
    let ir_path = out.join("ir.csv");
    let mut ir = csv_writer(&ir_path)?;
    let mut traj = csv_writer(&traj_path)?;
    let mut det = csv_writer(&det_path)?;
    let mut link = csv_writer(&link_path)?;
    let e = |p: &Path| {
        let p = p.to_path_buf();
        move |e: csv::Error| DriveError::Io { path: p, source: e.into() }
    };
    traj.write_record(TRAJECTORY_COLUMNS).map_err(e(&traj_path))?;
    det.write_record(DETECTIONS_COLUMNS).map_err(e(&det_path))?;
    link.write_record(LINK_COLUMNS).map_err(e(&link_path))?;
    ir.write_record(IR_COLUMNS).map_err(e(&ir_path))?;
    let mut robots = BTreeMap::new();
    for (i, run) in runs.iter().enumerate() {
        let name = names[i].as_str();
        for r in &run.traj {
            traj.write_record([
                format!("{:.3}", r.t).as_str(),
                name,
                &format!("{:.6}", r.pose.x),
                &format!("{:.6}", r.pose.y),
                &format!("{:.6}", r.pose.theta),
                r.mode,
                &format!("{:.4}", r.left_rad_s),
                &format!("{:.4}", r.right_rad_s),
                "",
                "",
                &r.ir_max.to_string(),
                &r.steered_sender.map(name_of).unwrap_or_default(),
                "",
            ])
            .map_err(e(&traj_path))?;
            if let Some(v) = r.ir {
                let mut row = vec![format!("{:.3}", r.t), name.to_owned()];
                row.extend(v.iter().map(u16::to_string));
                ir.write_record(&row).map_err(e(&ir_path))?;
            }
        }
        for d in &run.dets {
            det.write_record([
                format!("{:.3}", d.t).as_str(),
                name,
                &d.index.to_string(),
                &name_of(d.sender),
                &format!("{:.6}", d.bearing_rad),
                &format!("{:.6}", d.range_m),
                "",
                "",
                "",
                "",
                if d.steered { "1" } else { "0" },
            ])
            .map_err(e(&det_path))?;
        }
        let mut rtts = Vec::new();
        for l in &run.link {
            if let Some(r) = l.rtt_ms {
                rtts.push(r);
            }
            link.write_record([
                format!("{:.3}", l.t).as_str(),
                name,
                &l.period.to_string(),
                &l.sent.to_string(),
                &l.received.to_string(),
                &l.rtt_ms.map(|r| format!("{r:.3}")).unwrap_or_default(),
                if l.late { "1" } else { "0" },
                l.status,
            ])
            .map_err(e(&link_path))?;
        }
        rtts.sort_by(f64::total_cmp);
        let periods = run.periods.max(1) as f64;
        let last = run.traj.last().map_or_else(
            || {
                let p = &s.world.robots[i].pose;
                [p.x, p.y, p.theta]
            },
            |r| [r.pose.x, r.pose.y, r.pose.theta],
        );
        robots.insert(
            name.to_owned(),
            RobotSummary {
                controller: s.robots[i].controller.kind().to_owned(),
                link: urls[i].to_string(),
                periods: run.periods,
                good_periods: run.good,
                late_periods: run.late,
                late_fraction: run.late as f64 / periods,
                stops: run.stops,
                recoveries: run.recoveries,
                malformed: run.counters.malformed,
                truncated: run.counters.truncated,
                write_timeouts: run.counters.write_timeouts,
                bytes_sent: run.counters.sent,
                bytes_received: run.counters.received,
                rtt_ms_mean: if rtts.is_empty() { 0.0 } else { rtts.iter().sum::<f64>() / rtts.len() as f64 },
                rtt_ms_p99: percentile(&rtts, 0.99),
                rtt_ms_max: rtts.last().copied().unwrap_or(0.0),
                max_stale_ms: run.max_stale_ms,
                odometry_distance_m: run.distance_m,
                final_pose: last,
                detections: run.dets.len() as u64,
                mode_fraction: run
                    .modes
                    .iter()
                    .map(|(m, n)| ((*m).to_owned(), *n as f64 / periods))
                    .collect(),
            },
        );
    }
    let summary = RunSummary {
        dt_s: s.world.dt_s,
        duration_s: s.duration_s,
        elapsed_s,
        lockstep: opts.lockstep,
        robots,
        scenario: s.name.clone(),
        steps: wallfollow_experiment::run::step_count(s),
    };
    let summary_path = out.join("summary.json");
    let mut text = serde_json::to_string_pretty(&summary).map_err(|e| io(&summary_path)(e.into()))?;
    text.push('\n');
    let mut sf = AtomicFile::create(&summary_path).map_err(io(&summary_path))?;
    sf.write_all(text.as_bytes()).map_err(io(&summary_path))?;
    let world_path = out.join("world.json");
    let mut wf = AtomicFile::create(&world_path).map_err(io(&world_path))?;
    wf.write_all(world_json(s, wallfollow_runlog::Source::Robot).as_bytes()).map_err(io(&world_path))?;
    let files = [
        finish(traj, &traj_path)?,
        finish(det, &det_path)?,
        finish(ir, &ir_path)?,
        finish(link, &link_path)?,
        sf,
        wf,
    ];
    for f in files {
        let p = f.path().to_path_buf();
        f.commit().map_err(io(&p))?;
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::percentile;

    #[test]
    fn percentiles_of_sorted_values() {
        let v: Vec<f64> = (0..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 0.99), 99.0);
        assert_eq!(percentile(&v, 1.0), 100.0);
        assert_eq!(percentile(&[], 0.5), 0.0);
    }
}
