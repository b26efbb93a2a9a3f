//! A wallfollow run as an MCAP file (<https://mcap.dev>) that Foxglove and
//! Lichtblick open as they open other robot logs.
//!
//! [`export`] reads nothing itself: it takes a run directory as
//! `wallfollow-runlog` read it ([`RunLog`]) and writes JSON-encoded channels with
//! JSON schemas ([`schema`]):
//!
//! | topic | schema | messages |
//! | --- | --- | --- |
//! | `/tf` | `foxglove.FrameTransform` | one per trajectory row: frame `<robot>` in `world` |
//! | `/robots/<name>/pose` | `foxglove.PoseInFrame` | one per trajectory row |
//! | `/robots/<name>/state` | `wallfollow.RobotState` | one per trajectory row: mode, wheels, steered detection |
//! | `/robots/<name>/detections` | `wallfollow.Detections` | one per step with a trajectory or detection row: that step's detections (maybe none) |
//! | `/robots/<name>/rays` | `foxglove.SceneUpdate` | as detections: one line per detection, receiver to the apparent sender, coloured by provenance |
//! | `/robots/<name>/ir` | `wallfollow.IrReadings` | one per ir.csv row: ps0..ps7 |
//! | `/scene/walls` | `foxglove.SceneUpdate` | one, at the first step: the walls as boxes and outlines |
//! | `/scene/robots` | `foxglove.SceneUpdate` | one, at the first step: each robot's disc, heading and name, locked to its frame |
//!
//! Detections and rays exist only for runs with detections.csv, IR only with
//! ir.csv. A metadata record `wallfollow` holds the scenario, seed, source and
//! versions, world.json and summary.json.
//!
//! Message log and publish times are the run's sim time in nanoseconds
//! (`round(t * 1e9)` of the logs' `t`, s); the file has no wall-clock time
//! anywhere, so the same run gives the same bytes.
#![forbid(unsafe_code)]

pub mod msg;
pub mod schema;

use std::collections::BTreeMap;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use wallfollow_runlog::{Provenance, RunLog};

use msg::{Color, Entity, Pose, Time, Vec3};

/// Frame of every world-frame pose, line and wall.
pub const WORLD_FRAME: &str = "world";
/// Height of the walls drawn in the scene, m (the logs are planar).
pub const WALL_HEIGHT_M: f64 = 0.05;
/// Thickness of the walls drawn in the scene, m.
pub const WALL_THICKNESS_M: f64 = 0.005;
/// Height of a robot's disc, m (an e-puck is about 5 cm tall).
pub const ROBOT_HEIGHT_M: f64 = 0.045;
/// Width of a detection ray, m; the steered one is three times as wide.
pub const RAY_WIDTH_M: f64 = 0.002;

/// Why an MCAP file could not be written. Each is one line naming the file.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// A log time cannot be an MCAP time (negative, not finite, or too large).
    #[error("{}: robot {robot}: time {t} s is not a time after the start", .path.display())]
    Time {
        /// The log that holds it.
        path: PathBuf,
        /// The robot whose row it is.
        robot: String,
        /// The time, s.
        t: f64,
    },
    /// The output file could not be created, written or moved into place.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The MCAP file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The MCAP writer refused (an I/O error, or too many channels).
    #[error("{}: {source}", .path.display())]
    Mcap {
        /// The MCAP file.
        path: PathBuf,
        /// The cause.
        source: mcap::McapError,
    },
}

impl ExportError {
    /// Whether the input is at fault (a time in the run, or an output path that
    /// cannot be written), rather than the writing itself.
    pub fn is_input(&self) -> bool {
        !matches!(self, ExportError::Mcap { .. })
    }
}

/// How many messages a file got.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ExportStats {
    /// Per topic, in channel order: the topic and its message count.
    pub topics: Vec<(String, u64)>,
    /// All messages.
    pub messages: u64,
    /// Size of the file, bytes.
    pub bytes: u64,
}

/// Writes `log` as the MCAP file `out`, atomically (a temporary file next to it,
/// renamed into place: a failure leaves `out` as it was).
///
/// # Errors
/// [`ExportError::Time`] for a time MCAP cannot hold; [`ExportError::Io`] or
/// [`ExportError::Mcap`] when `out` cannot be written (its directory missing or
/// read-only, `out` a directory...).
pub fn export(log: &RunLog, out: &Path) -> Result<ExportStats, ExportError> {
    let io = |source| ExportError::Io { path: out.to_path_buf(), source };
    let file = wallfollow_fsio::AtomicFile::create(out).map_err(io)?;
    let (stats, file) = write_to(log, BufWriter::new(file), out)?;
    let file = file.into_inner().map_err(|e| io(e.into_error()))?;
    file.commit().map_err(io)?;
    Ok(stats)
}

/// Writes `log` as MCAP into `w` (`out` names it in errors); returns the counts
/// and the writer.
///
/// # Errors
/// As [`export`].
pub fn write_to<W: Write + Seek>(log: &RunLog, w: W, out: &Path) -> Result<(ExportStats, W), ExportError> {
    let mc = |source| ExportError::Mcap { path: out.to_path_buf(), source };
    let mut writer = options().create(w).map_err(mc)?;
    let mut ex = Exporter::new(log, out, &mut writer).map_err(mc)?;
    ex.write_all(&mut writer)?;
    let topics = ex.counts();
    writer.write_metadata(&metadata(log)).map_err(mc)?;
    writer.finish().map_err(mc)?;
    let mut w = writer.into_inner();
    let bytes = w.stream_position().map_err(|source| ExportError::Io { path: out.to_path_buf(), source })?;
    let messages = topics.iter().map(|(_, n)| n).sum();
    Ok((ExportStats { topics, messages, bytes }, w))
}

/// The writer's options: zstd-compressed chunks when the `zstd` feature is on
/// (single-threaded, so the bytes do not depend on the machine's cores), no
/// profile, and this crate as the library.
fn options() -> mcap::WriteOptions {
    let o = mcap::WriteOptions::new()
        .profile("")
        .library(format!("wallfollow {}", env!("CARGO_PKG_VERSION")))
        .chunk_size(Some(mcap::WriteOptions::DEFAULT_CHUNK_SIZE));
    #[cfg(feature = "zstd")]
    let o = o.compression(Some(mcap::Compression::Zstd)).compression_threads(0).compression_level(0);
    #[cfg(not(feature = "zstd"))]
    let o = o.compression(None);
    o
}

/// The metadata record: what identifies the run.
fn metadata(log: &RunLog) -> mcap::records::Metadata {
    let w = &log.world;
    let mut m = BTreeMap::new();
    m.insert("scenario".into(), w.scenario.clone());
    if let Some(d) = &w.description {
        m.insert("description".into(), d.clone());
    }
    m.insert("seed".into(), w.seed.to_string());
    let source = match w.source {
        wallfollow_runlog::Source::Simulation => "simulation",
        wallfollow_runlog::Source::Robot => "robot",
    };
    m.insert("source".into(), source.into());
    m.insert("run_wallfollow_version".into(), w.wallfollow_version.clone());
    m.insert("exporter".into(), format!("wallfollow {}", env!("CARGO_PKG_VERSION")));
    m.insert("dt_s".into(), w.dt_s.to_string());
    m.insert("world.json".into(), serde_json::to_string(w).unwrap_or_default());
    m.insert("summary.json".into(), serde_json::to_string(&log.summary).unwrap_or_default());
    mcap::records::Metadata { name: "wallfollow".into(), metadata: m }
}

/// Colour of a detection ray by provenance (unknown: grey).
pub fn provenance_color(p: Option<Provenance>) -> [u8; 3] {
    match p {
        Some(Provenance::Direct) => [0x1f, 0x77, 0xb4],
        Some(Provenance::Wall) => [0xff, 0x7f, 0x0e],
        Some(Provenance::Corner) => [0x94, 0x67, 0xbd],
        Some(Provenance::Body) => [0x17, 0xbe, 0xcf],
        None => [0x7f, 0x7f, 0x7f],
    }
}

/// A log time in ns: `round(t * 1e9)`, or `None` if it is no MCAP time.
pub fn time_ns(t: f64) -> Option<u64> {
    let ns = (t * 1e9).round();
    (ns.is_finite() && ns >= 0.0 && ns < u64::MAX as f64).then_some(ns as u64)
}

/// One channel: its id and the next sequence number.
struct Channel {
    id: u16,
    topic: String,
    count: u64,
}

/// A robot's channels.
struct RobotChannels {
    pose: usize,
    state: usize,
    detections: Option<usize>,
    rays: Option<usize>,
    ir: Option<usize>,
}

struct Exporter<'a> {
    log: &'a RunLog,
    out: &'a Path,
    channels: Vec<Channel>,
    tf: usize,
    walls: usize,
    scene_robots: usize,
    robots: Vec<RobotChannels>,
    buf: Vec<u8>,
}

impl<'a> Exporter<'a> {
    fn new<W: Write + Seek>(
        log: &'a RunLog,
        out: &'a Path,
        w: &mut mcap::Writer<W>,
    ) -> Result<Exporter<'a>, mcap::McapError> {
        let mut schema_ids = BTreeMap::new();
        let mut schema = |w: &mut mcap::Writer<W>, name: &'static str, text: serde_json::Value| {
            if let Some(&id) = schema_ids.get(name) {
                return Ok(id);
            }
            let data = serde_json::to_vec(&text).expect("a JSON value serialises");
            let id = w.add_schema(name, "jsonschema", &data)?;
            schema_ids.insert(name, id);
            Ok::<u16, mcap::McapError>(id)
        };
        let mut channels: Vec<Channel> = Vec::new();
        let mut channel = |w: &mut mcap::Writer<W>, schema_id: u16, topic: String, robot: Option<&str>| {
            let mut meta = BTreeMap::new();
            if let Some(r) = robot {
                meta.insert("robot".to_string(), r.to_string());
            }
            let id = w.add_channel(schema_id, &topic, "json", &meta)?;
            channels.push(Channel { id, topic, count: 0 });
            Ok::<usize, mcap::McapError>(channels.len() - 1)
        };
        let scene = schema(w, schema::SCENE_UPDATE, schema::scene_update())?;
        let walls = channel(w, scene, "/scene/walls".into(), None)?;
        let scene_robots = channel(w, scene, "/scene/robots".into(), None)?;
        let tf_schema = schema(w, schema::FRAME_TRANSFORM, schema::frame_transform())?;
        let tf = channel(w, tf_schema, "/tf".into(), None)?;
        let mut robots = Vec::new();
        for r in &log.world.robots {
            let name = r.name.as_str();
            let base = format!("/robots/{name}");
            let s = schema(w, schema::POSE_IN_FRAME, schema::pose_in_frame())?;
            let pose = channel(w, s, format!("{base}/pose"), Some(name))?;
            let s = schema(w, schema::ROBOT_STATE, schema::robot_state())?;
            let state = channel(w, s, format!("{base}/state"), Some(name))?;
            let (detections, rays) = if log.has_detections {
                let s = schema(w, schema::DETECTIONS, schema::detections())?;
                let d = channel(w, s, format!("{base}/detections"), Some(name))?;
                let r = channel(w, scene, format!("{base}/rays"), Some(name))?;
                (Some(d), Some(r))
            } else {
                (None, None)
            };
            let ir = if log.has_ir {
                let s = schema(w, schema::IR_READINGS, schema::ir_readings())?;
                Some(channel(w, s, format!("{base}/ir"), Some(name))?)
            } else {
                None
            };
            robots.push(RobotChannels { pose, state, detections, rays, ir });
        }
        Ok(Exporter { log, out, channels, tf, walls, scene_robots, robots, buf: Vec::with_capacity(4096) })
    }

    fn counts(&self) -> Vec<(String, u64)> {
        self.channels.iter().map(|c| (c.topic.clone(), c.count)).collect()
    }

    /// Serialises `m` and writes it on channel `ch` at `t_ns`.
    fn put<W: Write + Seek, M: serde::Serialize>(
        &mut self,
        w: &mut mcap::Writer<W>,
        ch: usize,
        t_ns: u64,
        m: &M,
    ) -> Result<(), mcap::McapError> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, m).expect("messages serialise");
        let c = &mut self.channels[ch];
        c.count += 1;
        let header = mcap::records::MessageHeader {
            channel_id: c.id,
            sequence: u32::try_from(c.count).unwrap_or(u32::MAX),
            log_time: t_ns,
            publish_time: t_ns,
        };
        w.write_to_known_channel(&header, &self.buf)
    }

    fn write_all<W: Write + Seek>(&mut self, w: &mut mcap::Writer<W>) -> Result<(), ExportError> {
        let log = self.log;
        let out = self.out;
        let mc = |source| ExportError::Mcap { path: out.to_path_buf(), source };
        let traj_path = log.dir.join(wallfollow_runlog::files::TRAJECTORY);
        // every time, checked and converted once
        let n = log.world.robots.len();
        let mut track_ns: Vec<Vec<u64>> = Vec::with_capacity(n);
        for (r, tr) in log.tracks.iter().enumerate() {
            let name = &log.world.robots[r].name;
            let ns: Result<Vec<u64>, ExportError> =
                tr.t.iter()
                    .map(|&t| {
                        time_ns(t).ok_or_else(|| ExportError::Time {
                            path: traj_path.clone(),
                            robot: name.clone(),
                            t,
                        })
                    })
                    .collect();
            track_ns.push(ns?);
        }
        let check = |file: &str, r: usize, t: f64| {
            time_ns(t).ok_or_else(|| ExportError::Time {
                path: log.dir.join(file),
                robot: log.world.robots[r].name.clone(),
                t,
            })
        };
        let mut det_ns: Vec<Vec<u64>> = Vec::with_capacity(n);
        for (r, ds) in log.detections.iter().enumerate() {
            det_ns.push(
                ds.iter()
                    .map(|d| check(wallfollow_runlog::files::DETECTIONS, r, d.t))
                    .collect::<Result<_, _>>()?,
            );
        }
        let mut ir_ns: Vec<Vec<u64>> = Vec::with_capacity(n);
        for (r, ir) in log.ir.iter().enumerate() {
            ir_ns.push(
                ir.t.iter().map(|&t| check(wallfollow_runlog::files::IR, r, t)).collect::<Result<_, _>>()?,
            );
        }

        let first = track_ns.iter().filter_map(|v| v.first()).copied().min().unwrap_or(0);
        self.write_scene(w, first).map_err(mc)?;

        // k-way merge over the robots' tracks by time; each robot's detections and
        // IR rows go out with the trajectory row of their time (or, without one,
        // on their own just before the next row)
        let mut ti = vec![0usize; n];
        let mut di = vec![0usize; n];
        let mut ii = vec![0usize; n];
        let mut current = None;
        loop {
            let next = (0..n).filter(|&r| ti[r] < track_ns[r].len()).min_by_key(|&r| (track_ns[r][ti[r]], r));
            let Some(r) = next else { break };
            let t = track_ns[r][ti[r]];
            if current != Some(t) {
                // a new step: first every robot's rows of earlier times that no
                // trajectory row carries, so that the file stays in time order
                for (q, &done) in ti.iter().enumerate() {
                    let last = done.checked_sub(1);
                    self.flush_orphans(w, q, t, (&det_ns, &mut di), (&ir_ns, &mut ii), last).map_err(mc)?;
                }
                current = Some(t);
            }
            let k = ti[r];
            self.write_row(w, r, k, t).map_err(mc)?;
            let dets = take_while_eq(det_ns.get(r).map_or(&[][..], |v| &v[..]), &mut di[r], t);
            if self.robots[r].detections.is_some() {
                self.write_detections(w, r, dets, t, Some(k)).map_err(mc)?;
            }
            for j in take_while_eq(ir_ns.get(r).map_or(&[][..], |v| &v[..]), &mut ii[r], t) {
                self.write_ir(w, r, j, t).map_err(mc)?;
            }
            ti[r] += 1;
        }
        // after the last step, every robot's remaining rows, in time order
        loop {
            let next = (0..n)
                .filter_map(|q| {
                    let d = det_ns.get(q).and_then(|v| v.get(di[q]));
                    let i = ir_ns.get(q).and_then(|v| v.get(ii[q]));
                    d.into_iter().chain(i).min().map(|&t| (t, q))
                })
                .min();
            let Some((t, _)) = next else { break };
            for (q, &done) in ti.iter().enumerate() {
                let last = done.checked_sub(1);
                self.flush_orphans(w, q, t.saturating_add(1), (&det_ns, &mut di), (&ir_ns, &mut ii), last)
                    .map_err(mc)?;
            }
        }
        Ok(())
    }

    /// Detections and IR rows of robot `r` earlier than `t` that no trajectory
    /// row carried, each time on its own; rays are drawn from the pose of
    /// trajectory row `row` (the last one before them).
    fn flush_orphans<W: Write + Seek>(
        &mut self,
        w: &mut mcap::Writer<W>,
        r: usize,
        t: u64,
        (det_ns, di): (&[Vec<u64>], &mut [usize]),
        (ir_ns, ii): (&[Vec<u64>], &mut [usize]),
        row: Option<usize>,
    ) -> Result<(), mcap::McapError> {
        if let Some(dn) = det_ns.get(r) {
            while di[r] < dn.len() && dn[di[r]] < t {
                let tt = dn[di[r]];
                let dets = take_while_eq(dn, &mut di[r], tt);
                self.write_detections(w, r, dets, tt, row)?;
            }
        }
        if let Some(inn) = ir_ns.get(r) {
            while ii[r] < inn.len() && inn[ii[r]] < t {
                let k = ii[r];
                ii[r] += 1;
                self.write_ir(w, r, k, inn[k])?;
            }
        }
        Ok(())
    }

    fn write_scene<W: Write + Seek>(
        &mut self,
        w: &mut mcap::Writer<W>,
        t_ns: u64,
    ) -> Result<(), mcap::McapError> {
        let t = Time::from_ns(t_ns);
        let world = &self.log.world;
        let mut walls = Entity::new(t, WORLD_FRAME, "walls".into(), false);
        let grey = Color::rgb([0x40, 0x40, 0x40], 1.0);
        for wall in &world.walls {
            for s in &wall.segments {
                let (dx, dy) = (s[2] - s[0], s[3] - s[1]);
                walls.cubes.push(msg::Cube {
                    pose: Pose::planar(
                        0.5 * (s[0] + s[2]),
                        0.5 * (s[1] + s[3]),
                        0.5 * WALL_HEIGHT_M,
                        dy.atan2(dx),
                    ),
                    size: Vec3 { x: dx.hypot(dy), y: WALL_THICKNESS_M, z: WALL_HEIGHT_M },
                    color: Color::rgb([0x80, 0x80, 0x80], 0.6),
                });
            }
            walls.lines.push(msg::Line {
                kind: if wall.closed { 1 } else { 0 },
                pose: Pose::planar(0.0, 0.0, WALL_HEIGHT_M, 0.0),
                thickness: WALL_THICKNESS_M,
                scale_invariant: false,
                points: wall.points.iter().map(|p| Vec3 { x: p[0], y: p[1], z: 0.0 }).collect(),
                color: grey,
                colors: [],
                indices: [],
            });
        }
        let ch = self.walls;
        self.put(w, ch, t_ns, &msg::SceneUpdate { deletions: [], entities: vec![walls] })?;

        let mut entities = Vec::new();
        for r in &world.robots {
            let mut e = Entity::new(t, &r.name, format!("robot/{}", r.name), true);
            let c = Color::rgb(r.color, 1.0);
            e.cylinders.push(msg::Cylinder {
                pose: Pose::planar(0.0, 0.0, 0.5 * ROBOT_HEIGHT_M, 0.0),
                size: Vec3 { x: 2.0 * r.radius_m, y: 2.0 * r.radius_m, z: ROBOT_HEIGHT_M },
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: Color::rgb(r.color, 0.8),
            });
            e.arrows.push(msg::Arrow {
                pose: Pose::planar(0.0, 0.0, ROBOT_HEIGHT_M + 0.002, 0.0),
                shaft_length: 0.9 * r.radius_m,
                shaft_diameter: 0.2 * r.radius_m,
                head_length: 0.5 * r.radius_m,
                head_diameter: 0.5 * r.radius_m,
                color: Color { r: 0.0, g: 0.0, b: 0.0, a: 1.0 },
            });
            e.texts.push(msg::Text {
                pose: Pose::planar(0.0, 0.0, ROBOT_HEIGHT_M + 0.03, 0.0),
                billboard: true,
                font_size: 14.0,
                scale_invariant: true,
                color: c,
                text: r.name.clone(),
            });
            e.metadata.push(msg::KeyValue { key: "controller", value: r.controller.clone() });
            if let Some(target) = &r.target {
                e.metadata.push(msg::KeyValue { key: "target", value: target.clone() });
            }
            entities.push(e);
        }
        let ch = self.scene_robots;
        self.put(w, ch, t_ns, &msg::SceneUpdate { deletions: [], entities })
    }

    /// The trajectory row `k` of robot `r`: transform, pose, state.
    fn write_row<W: Write + Seek>(
        &mut self,
        w: &mut mcap::Writer<W>,
        r: usize,
        k: usize,
        t_ns: u64,
    ) -> Result<(), mcap::McapError> {
        let log = self.log;
        let tr = &log.tracks[r];
        let name = log.world.robots[r].name.as_str();
        let t = Time::from_ns(t_ns);
        let (x, y, th) = (tr.x[k], tr.y[k], tr.theta[k]);
        let tf = self.tf;
        self.put(
            w,
            tf,
            t_ns,
            &msg::FrameTransform {
                timestamp: t,
                parent_frame_id: WORLD_FRAME,
                child_frame_id: name,
                translation: Vec3 { x, y, z: 0.0 },
                rotation: msg::Quat::yaw(th),
            },
        )?;
        let ch = self.robots[r].pose;
        self.put(
            w,
            ch,
            t_ns,
            &msg::PoseInFrame { timestamp: t, frame_id: WORLD_FRAME, pose: Pose::planar(x, y, 0.0, th) },
        )?;
        let ch = self.robots[r].state;
        let state = msg::RobotState {
            timestamp: t,
            robot: name,
            mode: log.modes.get(usize::from(tr.mode[k])).map_or("", String::as_str),
            left_rad_s: tr.left_rad_s[k],
            right_rad_s: tr.right_rad_s[k],
            clearance_m: tr.clearance_m[k],
            contacts: tr.contacts[k],
            ir_max: tr.ir_max[k],
            steered_sender: tr.steered_sender[k]
                .and_then(|s| log.world.robots.get(s))
                .map(|s| s.name.as_str()),
            steered_provenance: tr.steered_provenance[k].map(Provenance::name),
        };
        self.put(w, ch, t_ns, &state)
    }

    /// Robot `r`'s detections `dets` (indices) at `t_ns`, and their rays from its
    /// pose in trajectory row `row` (no rays without one).
    fn write_detections<W: Write + Seek>(
        &mut self,
        w: &mut mcap::Writer<W>,
        r: usize,
        dets: std::ops::Range<usize>,
        t_ns: u64,
        row: Option<usize>,
    ) -> Result<(), mcap::McapError> {
        let (Some(dch), Some(rch)) = (self.robots[r].detections, self.robots[r].rays) else { return Ok(()) };
        let log = self.log;
        let name = log.world.robots[r].name.as_str();
        let t = Time::from_ns(t_ns);
        let ds = &log.detections[r][dets];
        let list = ds
            .iter()
            .map(|d| msg::Detection {
                index: d.index,
                sender: d.sender.and_then(|s| log.world.robots.get(s)).map(|s| s.name.as_str()),
                bearing_rad: d.bearing_rad,
                range_m: d.range_m,
                provenance: d.provenance.map(Provenance::name),
                surface: log.surface(d),
                true_bearing_rad: d.true_bearing_rad,
                path_m: d.path_m,
                steered: d.steered,
            })
            .collect();
        self.put(w, dch, t_ns, &msg::Detections { timestamp: t, robot: name, detections: list })?;
        let mut e = Entity::new(t, WORLD_FRAME, format!("rays/{name}"), false);
        if let Some(k) = row {
            let tr = &log.tracks[r];
            let (x, y, th) = (tr.x[k], tr.y[k], tr.theta[k]);
            let z = ROBOT_HEIGHT_M + 0.004;
            for d in ds {
                let a = th + d.bearing_rad;
                let width = if d.steered { 3.0 * RAY_WIDTH_M } else { RAY_WIDTH_M };
                e.lines.push(msg::Line {
                    kind: 0,
                    pose: Pose::planar(0.0, 0.0, 0.0, 0.0),
                    thickness: width,
                    scale_invariant: false,
                    points: vec![
                        Vec3 { x, y, z },
                        Vec3 { x: x + d.range_m * a.cos(), y: y + d.range_m * a.sin(), z },
                    ],
                    color: Color::rgb(provenance_color(d.provenance), if d.steered { 1.0 } else { 0.6 }),
                    colors: [],
                    indices: [],
                });
            }
        }
        self.put(w, rch, t_ns, &msg::SceneUpdate { deletions: [], entities: vec![e] })
    }

    fn write_ir<W: Write + Seek>(
        &mut self,
        w: &mut mcap::Writer<W>,
        r: usize,
        k: usize,
        t_ns: u64,
    ) -> Result<(), mcap::McapError> {
        let Some(ch) = self.robots[r].ir else { return Ok(()) };
        let log = self.log;
        let rb = &log.world.robots[r];
        let m = msg::IrReadings {
            timestamp: Time::from_ns(t_ns),
            robot: &rb.name,
            values: log.ir[r].values[k],
            threshold: rb.ir_threshold,
        };
        self.put(w, ch, t_ns, &m)
    }
}

/// The indices from `*i` on whose time is `t` (and moves `*i` past them).
fn take_while_eq(ns: &[u64], i: &mut usize, t: u64) -> std::ops::Range<usize> {
    let start = *i;
    while *i < ns.len() && ns[*i] == t {
        *i += 1;
    }
    start..*i
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_times_are_rounded_nanoseconds() {
        assert_eq!(time_ns(0.032), Some(32_000_000));
        assert_eq!(time_ns(120.0), Some(120_000_000_000));
        assert_eq!(time_ns(0.1 + 0.2), Some(300_000_000));
        assert_eq!(time_ns(-0.001), None);
        assert_eq!(time_ns(f64::NAN), None);
        assert_eq!(time_ns(f64::INFINITY), None);
        assert_eq!(Time::from_ns(1_500_000_001).sec, 1);
        assert_eq!(Time::from_ns(1_500_000_001).nsec, 500_000_001);
    }

    #[test]
    fn equal_times_are_taken_together() {
        let ns = [1, 1, 2, 5, 5, 5];
        let mut i = 0;
        assert_eq!(take_while_eq(&ns, &mut i, 1), 0..2);
        assert_eq!(take_while_eq(&ns, &mut i, 1), 2..2);
        assert_eq!(take_while_eq(&ns, &mut i, 2), 2..3);
        assert_eq!(take_while_eq(&ns, &mut i, 5), 3..6);
        assert_eq!(i, 6);
    }

    #[test]
    fn a_yaw_quaternion_is_a_unit_rotation_about_z() {
        let q = msg::Quat::yaw(std::f64::consts::FRAC_PI_2);
        assert!((q.z - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12);
        assert!((q.w - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12);
        assert!((q.z * q.z + q.w * q.w - 1.0).abs() < 1e-12);
    }
}
