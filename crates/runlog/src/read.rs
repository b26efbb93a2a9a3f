//! Reading a run directory.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::world::{Source, WORLD_FORMAT, World};
use crate::{IR_COLUMNS, RunLogError, files};

/// Where an R&B signal came from (detections.csv's `provenance`, known only in
/// simulation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Provenance {
    /// Straight from the sender.
    Direct,
    /// Reflected once off a wall segment (a mirror image, paper section 4.1).
    Wall,
    /// Reflected off a wall corner (vertex).
    Corner,
    /// Reflected off another robot's body.
    Body,
}

impl Provenance {
    /// Every kind, in the order of their codes ([`Provenance::code`]).
    pub const ALL: [Provenance; 4] =
        [Provenance::Direct, Provenance::Wall, Provenance::Corner, Provenance::Body];

    /// The name used in the logs.
    pub fn name(self) -> &'static str {
        match self {
            Provenance::Direct => "direct",
            Provenance::Wall => "wall",
            Provenance::Corner => "corner",
            Provenance::Body => "body",
        }
    }

    /// 0 direct, 1 wall, 2 corner, 3 body.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// The kind a log names, if any.
    pub fn parse(s: &str) -> Option<Provenance> {
        Provenance::ALL.into_iter().find(|p| p.name() == s)
    }
}

/// One robot's rows of trajectory.csv, as columns (one entry per row, in file
/// order: increasing time).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Track {
    /// Time, s.
    pub t: Vec<f64>,
    /// Position x, m (ground truth in simulation, odometry on robots).
    pub x: Vec<f64>,
    /// Position y, m.
    pub y: Vec<f64>,
    /// Heading, rad.
    pub theta: Vec<f64>,
    /// Controller mode, an index into [`RunLog::modes`].
    pub mode: Vec<u16>,
    /// Left wheel speed, rad/s (`None` where the log has none).
    pub left_rad_s: Vec<Option<f64>>,
    /// Right wheel speed, rad/s.
    pub right_rad_s: Vec<Option<f64>>,
    /// Clearance to the nearest wall or body, m (simulation only).
    pub clearance_m: Vec<Option<f64>>,
    /// Contacts so far (simulation only).
    pub contacts: Vec<Option<u64>>,
    /// Largest raw IR reading.
    pub ir_max: Vec<Option<u16>>,
    /// The robot whose detection the controller steered on (index into
    /// [`World::robots`]).
    pub steered_sender: Vec<Option<usize>>,
    /// That detection's provenance (simulation only).
    pub steered_provenance: Vec<Option<Provenance>>,
}

impl Track {
    /// Rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether the robot has no rows.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The last row at or before `t`, if any (`t` in s).
    pub fn at(&self, t: f64) -> Option<usize> {
        self.t.partition_point(|&x| x <= t).checked_sub(1)
    }
}

/// One row of detections.csv.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// Time, s.
    pub t: f64,
    /// Index of the detection in its robot's step.
    pub index: u32,
    /// The sender (index into [`World::robots`]); `None` for a name the run does
    /// not know.
    pub sender: Option<usize>,
    /// Measured bearing, rad, robot frame.
    pub bearing_rad: f64,
    /// Measured range, m.
    pub range_m: f64,
    /// True provenance (simulation only).
    pub provenance: Option<Provenance>,
    /// The reflecting surface, an index into [`RunLog::surfaces`] (simulation only).
    pub surface: Option<u32>,
    /// True bearing of the signal, rad (simulation only).
    pub true_bearing_rad: Option<f64>,
    /// Path length of the signal, m (simulation only).
    pub path_m: Option<f64>,
    /// Whether the controller steered on it.
    pub steered: bool,
}

/// One robot's rows of ir.csv.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct IrTrack {
    /// Time, s.
    pub t: Vec<f64>,
    /// Raw readings of ps0..ps7.
    pub values: Vec<[u16; 8]>,
}

/// A run directory, read.
#[derive(Debug, Clone)]
pub struct RunLog {
    /// The directory.
    pub dir: PathBuf,
    /// world.json.
    pub world: World,
    /// summary.json, as JSON (simulated and robot runs have different layouts).
    pub summary: serde_json::Value,
    /// Mode names, in order of first appearance in trajectory.csv.
    pub modes: Vec<String>,
    /// Per robot (world order), its trajectory.
    pub tracks: Vec<Track>,
    /// Per robot, its detections in file order (increasing time); empty without
    /// detections.csv.
    pub detections: Vec<Vec<Detection>>,
    /// Reflecting surfaces named in detections.csv (`wall<i>.segment<j>` or a
    /// robot's name).
    pub surfaces: Vec<String>,
    /// Per robot, its IR readings; empty without ir.csv.
    pub ir: Vec<IrTrack>,
    /// Whether detections.csv was there.
    pub has_detections: bool,
    /// Whether ir.csv was there.
    pub has_ir: bool,
}

impl RunLog {
    /// Whether poses and provenance are ground truth (a simulated run), not
    /// odometry and board reports.
    pub fn ground_truth(&self) -> bool {
        self.world.source == Source::Simulation
    }

    /// The name of a detection's reflecting surface.
    pub fn surface(&self, d: &Detection) -> Option<&str> {
        d.surface.and_then(|i| self.surfaces.get(i as usize)).map(String::as_str)
    }

    /// Earliest and latest time of any trajectory row, s (`[0, 0]` without rows).
    pub fn time_range(&self) -> [f64; 2] {
        let first = self.tracks.iter().filter_map(|t| t.t.first()).copied().fold(f64::INFINITY, f64::min);
        let last = self.tracks.iter().filter_map(|t| t.t.last()).copied().fold(f64::NEG_INFINITY, f64::max);
        if first.is_finite() { [first, last] } else { [0.0, 0.0] }
    }

    /// Trajectory rows of all robots.
    pub fn pose_count(&self) -> usize {
        self.tracks.iter().map(Track::len).sum()
    }

    /// Reads the run directory `dir`: world.json, summary.json and trajectory.csv
    /// must be there; detections.csv and ir.csv are read when present.
    pub fn read(dir: &Path) -> Result<RunLog, RunLogError> {
        if !dir.is_dir() {
            return Err(RunLogError::NoDir(dir.to_path_buf()));
        }
        let summary_path = dir.join(files::SUMMARY);
        let traj_path = dir.join(files::TRAJECTORY);
        if !summary_path.is_file() && !traj_path.is_file() {
            return Err(RunLogError::NotRunDir(dir.to_path_buf()));
        }
        let world_path = dir.join(files::WORLD);
        if !world_path.is_file() {
            return Err(RunLogError::Missing {
                path: world_path,
                why: "written by wallfollow 0.1 runs since the replay viewer; run the scenario again",
            });
        }
        let world: World = read_json(&world_path)?;
        if world.format > WORLD_FORMAT {
            return Err(RunLogError::Json {
                path: world_path,
                message: format!(
                    "format {} is newer than this reader's {WORLD_FORMAT}: use a newer wallfollow",
                    world.format
                ),
            });
        }
        if !summary_path.is_file() {
            return Err(RunLogError::Missing { path: summary_path, why: "the run's metrics" });
        }
        let summary: serde_json::Value = read_json(&summary_path)?;
        if !summary.is_object() {
            return Err(RunLogError::Json { path: summary_path, message: "not a JSON object".into() });
        }
        if !traj_path.is_file() {
            return Err(RunLogError::Missing {
                path: traj_path,
                why: "the poses; a run with --no-logs has none: run it again without",
            });
        }
        let names: HashMap<&str, usize> =
            world.robots.iter().enumerate().map(|(i, r)| (r.name.as_str(), i)).collect();
        let n = world.robots.len();
        let mut modes = Vec::new();
        let tracks = read_trajectory(&traj_path, &names, n, &mut modes)?;
        let det_path = dir.join(files::DETECTIONS);
        let has_detections = det_path.is_file();
        let mut surfaces = Vec::new();
        let detections = if has_detections {
            read_detections(&det_path, &names, n, &mut surfaces)?
        } else {
            vec![Vec::new(); n]
        };
        let ir_path = dir.join(files::IR);
        let has_ir = ir_path.is_file();
        let ir = if has_ir { read_ir(&ir_path, &names, n)? } else { vec![IrTrack::default(); n] };
        Ok(RunLog {
            dir: dir.to_path_buf(),
            world,
            summary,
            modes,
            tracks,
            detections,
            surfaces,
            ir,
            has_detections,
            has_ir,
        })
    }
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, RunLogError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| RunLogError::Io { path: path.to_path_buf(), source })?;
    serde_json::from_str(&text)
        .map_err(|e| RunLogError::Json { path: path.to_path_buf(), message: e.to_string() })
}

/// A CSV file being read: its path, the column of each name, the current line.
struct Csv<'a> {
    path: &'a Path,
    cols: HashMap<String, usize>,
    line: u64,
}

impl Csv<'_> {
    fn err(&self, message: String) -> RunLogError {
        RunLogError::Csv { path: self.path.to_path_buf(), line: self.line, message }
    }

    fn col(&self, name: &str) -> Option<usize> {
        self.cols.get(name).copied()
    }

    fn need(&self, name: &str) -> Result<usize, RunLogError> {
        self.col(name).ok_or_else(|| RunLogError::Csv {
            path: self.path.to_path_buf(),
            line: 1,
            message: format!("no column \"{name}\" in the header"),
        })
    }

    fn field<'r>(&self, rec: &'r csv::StringRecord, col: usize) -> &'r str {
        rec.get(col).unwrap_or("")
    }

    fn number(&self, rec: &csv::StringRecord, col: usize, name: &str) -> Result<f64, RunLogError> {
        let s = self.field(rec, col);
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.err(format!("column {name}: \"{}\" is not a finite number", s.escape_debug()))),
        }
    }

    fn opt_number(
        &self,
        rec: &csv::StringRecord,
        col: Option<usize>,
        name: &str,
    ) -> Result<Option<f64>, RunLogError> {
        match col {
            Some(c) if !self.field(rec, c).is_empty() => self.number(rec, c, name).map(Some),
            _ => Ok(None),
        }
    }

    fn opt_int(
        &self,
        rec: &csv::StringRecord,
        col: Option<usize>,
        name: &str,
    ) -> Result<Option<u64>, RunLogError> {
        match col {
            Some(c) if !self.field(rec, c).is_empty() => {
                let s = self.field(rec, c);
                s.parse::<u64>().map(Some).map_err(|_| {
                    self.err(format!("column {name}: \"{}\" is not a whole number", s.escape_debug()))
                })
            }
            _ => Ok(None),
        }
    }

    fn robot(
        &self,
        rec: &csv::StringRecord,
        col: usize,
        names: &HashMap<&str, usize>,
    ) -> Result<usize, RunLogError> {
        let s = self.field(rec, col);
        names.get(s).copied().ok_or_else(|| {
            self.err(format!("robot \"{}\" is not one of world.json's robots", s.escape_debug()))
        })
    }
}

type Reader = csv::Reader<std::io::BufReader<std::fs::File>>;

/// Opens a CSV file and reads its header.
fn open_csv(path: &Path) -> Result<(Csv<'_>, Reader), RunLogError> {
    let file =
        std::fs::File::open(path).map_err(|source| RunLogError::Io { path: path.to_path_buf(), source })?;
    let mut rd = csv::ReaderBuilder::new().has_headers(true).from_reader(std::io::BufReader::new(file));
    let head = rd
        .headers()
        .map_err(|e| RunLogError::Csv { path: path.to_path_buf(), line: 1, message: csv_message(&e) })?
        .clone();
    let c = Csv { path, cols: head.iter().enumerate().map(|(i, h)| (h.to_owned(), i)).collect(), line: 1 };
    Ok((c, rd))
}

/// The next record into `rec` (false at the end), the line set.
fn next_record(c: &mut Csv<'_>, rd: &mut Reader, rec: &mut csv::StringRecord) -> Result<bool, RunLogError> {
    match rd.read_record(rec) {
        Ok(false) => Ok(false),
        Ok(true) => {
            c.line = rec.position().map_or(c.line + 1, |p| p.line());
            Ok(true)
        }
        Err(e) => {
            c.line = e.position().map_or(c.line + 1, |p| p.line());
            Err(c.err(csv_message(&e)))
        }
    }
}

/// A CSV error's cause without the position (the error names the line itself).
fn csv_message(e: &csv::Error) -> String {
    match e.kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
            format!("{len} fields where the header has {expected_len}")
        }
        csv::ErrorKind::Utf8 { .. } => "not UTF-8 text".to_owned(),
        csv::ErrorKind::Io(io) => io.to_string(),
        _ => e.to_string(),
    }
}

fn read_trajectory(
    path: &Path,
    names: &HashMap<&str, usize>,
    n: usize,
    modes: &mut Vec<String>,
) -> Result<Vec<Track>, RunLogError> {
    let mut tracks = vec![Track::default(); n];
    let mut mode_index: HashMap<String, u16> = HashMap::new();
    let (mut c, mut rd) = open_csv(path)?;
    let c = &mut c;
    let cols =
        [c.need("t")?, c.need("robot")?, c.need("x")?, c.need("y")?, c.need("theta")?, c.need("mode")?];
    let opt = [
        c.col("left_rad_s"),
        c.col("right_rad_s"),
        c.col("clearance_m"),
        c.col("contacts"),
        c.col("ir_max"),
        c.col("steered_sender"),
        c.col("steered_provenance"),
    ];
    let mut rec = csv::StringRecord::new();
    while next_record(c, &mut rd, &mut rec)? {
        let rec = &rec;
        let [ct, cr, cx, cy, cth, cm] = cols;
        let t = c.number(rec, ct, "t")?;
        let i = c.robot(rec, cr, names)?;
        let tr = &mut tracks[i];
        if tr.t.last().is_some_and(|&last| t < last) {
            return Err(c.err(format!("t {t} is before the robot's previous row")));
        }
        let mode = c.field(rec, cm);
        let m = match mode_index.get(mode) {
            Some(&m) => m,
            None => {
                let m = u16::try_from(modes.len()).map_err(|_| c.err("more than 65535 modes".into()))?;
                modes.push(mode.to_owned());
                mode_index.insert(mode.to_owned(), m);
                m
            }
        };
        tr.t.push(t);
        tr.x.push(c.number(rec, cx, "x")?);
        tr.y.push(c.number(rec, cy, "y")?);
        tr.theta.push(c.number(rec, cth, "theta")?);
        tr.mode.push(m);
        tr.left_rad_s.push(c.opt_number(rec, opt[0], "left_rad_s")?);
        tr.right_rad_s.push(c.opt_number(rec, opt[1], "right_rad_s")?);
        tr.clearance_m.push(c.opt_number(rec, opt[2], "clearance_m")?);
        tr.contacts.push(c.opt_int(rec, opt[3], "contacts")?);
        let ir = c.opt_int(rec, opt[4], "ir_max")?;
        tr.ir_max.push(
            ir.map(|v| u16::try_from(v).map_err(|_| c.err(format!("column ir_max: {v} is above 65535"))))
                .transpose()?,
        );
        let sender = match opt[5].map(|col| c.field(rec, col)) {
            None | Some("") => None,
            // a name the run does not know (a stranger's board) is kept as unknown
            Some(s) => names.get(s).copied(),
        };
        tr.steered_sender.push(sender);
        let prov = match opt[6].map(|col| c.field(rec, col)) {
            None | Some("") => None,
            Some(s) => Some(Provenance::parse(s).ok_or_else(|| {
                c.err(format!("column steered_provenance: unknown \"{}\"", s.escape_debug()))
            })?),
        };
        tr.steered_provenance.push(prov);
    }
    Ok(tracks)
}

fn read_detections(
    path: &Path,
    names: &HashMap<&str, usize>,
    n: usize,
    surfaces: &mut Vec<String>,
) -> Result<Vec<Vec<Detection>>, RunLogError> {
    let mut out = vec![Vec::new(); n];
    let mut surface_index: HashMap<String, u32> = HashMap::new();
    let (mut c, mut rd) = open_csv(path)?;
    let c = &mut c;
    let cols = [
        c.need("t")?,
        c.need("robot")?,
        c.need("index")?,
        c.need("sender")?,
        c.need("bearing_rad")?,
        c.need("range_m")?,
    ];
    let opt =
        [c.col("provenance"), c.col("surface"), c.col("true_bearing_rad"), c.col("path_m"), c.col("steered")];
    let mut rec = csv::StringRecord::new();
    while next_record(c, &mut rd, &mut rec)? {
        let rec = &rec;
        let [ct, cr, ci, cs, cb, crange] = cols;
        let t = c.number(rec, ct, "t")?;
        let i = c.robot(rec, cr, names)?;
        if out[i].last().is_some_and(|d: &Detection| t < d.t) {
            return Err(c.err(format!("t {t} is before the robot's previous row")));
        }
        let index = c.field(rec, ci);
        let index = index.parse::<u32>().map_err(|_| {
            c.err(format!("column index: \"{}\" is not a whole number", index.escape_debug()))
        })?;
        let sender = names.get(c.field(rec, cs)).copied();
        let provenance = match opt[0].map(|col| c.field(rec, col)) {
            None | Some("") => None,
            Some(s) => Some(
                Provenance::parse(s)
                    .ok_or_else(|| c.err(format!("column provenance: unknown \"{}\"", s.escape_debug())))?,
            ),
        };
        let surface = match opt[1].map(|col| c.field(rec, col)) {
            None | Some("") => None,
            Some(s) => Some(match surface_index.get(s) {
                Some(&k) => k,
                None => {
                    let k = u32::try_from(surfaces.len()).map_err(|_| c.err("too many surfaces".into()))?;
                    surfaces.push(s.to_owned());
                    surface_index.insert(s.to_owned(), k);
                    k
                }
            }),
        };
        let steered = match opt[4].map(|col| c.field(rec, col)) {
            None | Some("") | Some("0") => false,
            Some("1") => true,
            Some(s) => return Err(c.err(format!("column steered: \"{}\" is not 0 or 1", s.escape_debug()))),
        };
        let d = Detection {
            t,
            index,
            sender,
            bearing_rad: c.number(rec, cb, "bearing_rad")?,
            range_m: c.number(rec, crange, "range_m")?,
            provenance,
            surface,
            true_bearing_rad: c.opt_number(rec, opt[2], "true_bearing_rad")?,
            path_m: c.opt_number(rec, opt[3], "path_m")?,
            steered,
        };
        out[i].push(d);
    }
    Ok(out)
}

fn read_ir(path: &Path, names: &HashMap<&str, usize>, n: usize) -> Result<Vec<IrTrack>, RunLogError> {
    let mut out = vec![IrTrack::default(); n];
    let mut cols = [0usize; 10];
    let (mut c, mut rd) = open_csv(path)?;
    let c = &mut c;
    for (k, name) in IR_COLUMNS.iter().enumerate() {
        cols[k] = c.need(name)?;
    }
    let mut rec = csv::StringRecord::new();
    while next_record(c, &mut rd, &mut rec)? {
        let rec = &rec;
        let t = c.number(rec, cols[0], "t")?;
        let i = c.robot(rec, cols[1], names)?;
        if out[i].t.last().is_some_and(|&last| t < last) {
            return Err(c.err(format!("t {t} is before the robot's previous row")));
        }
        let mut v = [0u16; 8];
        for (k, slot) in v.iter_mut().enumerate() {
            let s = c.field(rec, cols[2 + k]);
            *slot = s.parse::<u16>().map_err(|_| {
                c.err(format!(
                    "column {}: \"{}\" is not a raw IR value (0..65535)",
                    IR_COLUMNS[2 + k],
                    s.escape_debug()
                ))
            })?;
        }
        out[i].t.push(t);
        out[i].values.push(v);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn provenance_names_round_trip() {
        for p in Provenance::ALL {
            assert_eq!(Provenance::parse(p.name()), Some(p));
            assert_eq!(Provenance::ALL[p.code() as usize], p);
        }
        assert_eq!(Provenance::parse(""), None);
        assert_eq!(Provenance::parse("Wall"), None);
    }

    #[test]
    fn a_track_finds_the_last_row_at_or_before_a_time() {
        let tr = Track { t: vec![0.032, 0.064, 0.096], ..Track::default() };
        assert_eq!(tr.at(0.0), None);
        assert_eq!(tr.at(0.032), Some(0));
        assert_eq!(tr.at(0.07), Some(1));
        assert_eq!(tr.at(10.0), Some(2));
    }
}
