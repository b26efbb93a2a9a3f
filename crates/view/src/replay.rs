//! One run as a self-contained replay page.

use serde::Serialize;
use wallfollow_runlog::{Provenance, RunLog};

use crate::pack::{Blob, Column, angle_u16, quantise};

/// Resolution of positions in the page, m (10 µm).
pub const XY_STEP_M: f64 = 1e-5;
/// Resolution of detection ranges in the page, m: 1 mm, or 2 cm in a run of
/// more than [`FINE_DETECTIONS`] detections (the R&B range noise is ~16 cm).
pub const RANGE_STEP_M: [f64; 2] = [1e-3, 2e-2];
/// Steps per turn of detection bearings in the page: 4096 (1.5 mrad), or 256
/// (25 mrad) in a run of more than [`FINE_DETECTIONS`] detections (the R&B
/// bearing noise is ~35 mrad).
pub const BEARING_STEPS: [u32; 2] = [4096, 256];
/// Detections up to which the page keeps them at the fine resolution: a
/// 10-robot, 10-minute run has 2.6 million, and at the coarse one its page stays
/// under 10 MB.
pub const FINE_DETECTIONS: usize = 1_000_000;
/// Provenance code of a detection without one (a run without ground truth).
pub const PROVENANCE_UNKNOWN: u8 = 4;
/// Steered index of a trajectory row whose controller steered on nothing.
pub const NOT_STEERED: u16 = u16::MAX;

const TEMPLATE: &str = include_str!("../web/replay.html");
const CSS: &str = include_str!("../web/replay.css");
const DECODE_JS: &str = include_str!("../web/decode.js");
const REPLAY_JS: &str = include_str!("../web/replay.js");

/// Where each robot's rows are in the columns.
#[derive(Debug, Serialize)]
struct RobotRows {
    row0: usize,
    rows: usize,
    det0: usize,
    dets: usize,
    ir0: usize,
    ir_rows: usize,
}

/// The page's metadata (JSON beside the blob).
#[derive(Debug, Serialize)]
struct Meta<'a> {
    viewer_version: &'static str,
    world: &'a wallfollow_runlog::World,
    summary: &'a serde_json::Value,
    modes: &'a [String],
    ground_truth: bool,
    has_detections: bool,
    has_ir: bool,
    xy_step_m: f64,
    range_step_m: f64,
    bearing_steps: u32,
    provenance_unknown: u8,
    not_steered: u16,
    robots: Vec<RobotRows>,
    columns: &'a [Column],
    raw_bytes: usize,
}

/// What [`replay_html`] made.
#[derive(Debug, Clone)]
pub struct Replay {
    /// The page.
    pub html: String,
    /// Trajectory rows (poses) in it.
    pub poses: usize,
    /// Detections in it.
    pub detections: usize,
    /// Bytes of the data before compression.
    pub raw_bytes: usize,
}

fn ms(t: f64) -> i32 {
    (t * 1000.0).round() as i32
}

/// The replay page of a run: the page's HTML, CSS and scripts (web/) with the
/// run's data packed in.
pub fn replay_html(run: &RunLog) -> Replay {
    let n = run.world.robots.len();
    let mut t = Vec::new();
    let mut x = Vec::new();
    let mut y = Vec::new();
    let mut theta = Vec::new();
    let mut mode = Vec::new();
    let mut dcount: Vec<u16> = Vec::new();
    let mut steer: Vec<u16> = Vec::new();
    let mut key: Vec<u16> = Vec::new();
    let mut bearing = Vec::new();
    let mut range = Vec::new();
    let mut ir_t = Vec::new();
    let mut ir_rows: Vec<[u16; 8]> = Vec::new();
    let mut robots = Vec::with_capacity(n);
    let total: usize = run.detections.iter().map(Vec::len).sum();
    let coarse = usize::from(total > FINE_DETECTIONS);
    let (bearing_steps, range_step_m) = (BEARING_STEPS[coarse], RANGE_STEP_M[coarse]);
    for i in 0..n {
        let tr = &run.tracks[i];
        let row0 = t.len();
        let det0 = key.len();
        let ir0 = ir_t.len();
        t.extend(tr.t.iter().map(|&v| ms(v)));
        x.extend(tr.x.iter().map(|&v| quantise(v, XY_STEP_M)));
        y.extend(tr.y.iter().map(|&v| quantise(v, XY_STEP_M)));
        theta.extend(tr.theta.iter().map(|&v| angle_u16(v)));
        mode.extend(tr.mode.iter().copied());
        // detections by trajectory row: those at or before the row's time and
        // after the previous row's (the first row takes earlier ones, the last
        // later ones), so the counts sum to all of the robot's detections
        let dets = &run.detections[i];
        let mut k = 0;
        for (r, &rt) in tr.t.iter().enumerate() {
            let start = k;
            let last = r + 1 == tr.t.len();
            let mut steered = NOT_STEERED;
            while k < dets.len() && (last || ms(dets[k].t) <= ms(rt)) {
                if dets[k].steered && steered == NOT_STEERED {
                    steered = u16::try_from(k - start).unwrap_or(NOT_STEERED);
                }
                k += 1;
            }
            dcount.push(u16::try_from(k - start).unwrap_or(u16::MAX));
            steer.push(steered);
        }
        for d in &dets[..k] {
            // sender (n: unknown) and provenance in one code
            let p = d.provenance.map_or(PROVENANCE_UNKNOWN, Provenance::code);
            key.push(u16::try_from(d.sender.map_or(n, |s| s) * 5 + usize::from(p)).unwrap_or(u16::MAX));
            let turns = d.bearing_rad / std::f64::consts::TAU;
            let b = ((turns - turns.floor()) * f64::from(bearing_steps)).round() as u32 % bearing_steps;
            bearing.push(b as u16);
            range.push((d.range_m / range_step_m).round().clamp(0.0, 65535.0) as u16);
        }
        let ir = &run.ir[i];
        ir_t.extend(ir.t.iter().map(|&v| ms(v)));
        ir_rows.extend(ir.values.iter().copied());
        robots.push(RobotRows { row0, rows: tr.len(), det0, dets: k, ir0, ir_rows: ir.t.len() });
    }
    let mut blob = Blob::default();
    blob.i32s_delta("t", &t);
    blob.i32s_delta("x", &x);
    blob.i32s_delta("y", &y);
    blob.u16s_delta("theta", &theta);
    narrow(&mut blob, "mode", &mode);
    narrow(&mut blob, "dcount", &dcount);
    // u8 when the row's detections are fewer than 255 (255: not steered)
    if dcount.iter().all(|&c| c < 255) {
        let s: Vec<u8> = steer.iter().map(|&s| if s == NOT_STEERED { 255 } else { s as u8 }).collect();
        blob.u8s("steer", &s);
    } else {
        blob.u16s("steer", &steer);
    }
    narrow(&mut blob, "det_key", &key);
    let residuals = predict_bearings(&key, &bearing, &dcount, bearing_steps);
    narrow(&mut blob, "det_bearing", &residuals);
    narrow(&mut blob, "det_range", &range);
    blob.i32s_delta("ir_t", &ir_t);
    let ir_by_sensor: Vec<u16> = (0..8).flat_map(|k| ir_rows.iter().map(move |r| r[k])).collect();
    blob.u16s("ir", &ir_by_sensor);
    let data = blob.encode();
    let meta = Meta {
        viewer_version: env!("CARGO_PKG_VERSION"),
        world: &run.world,
        summary: &run.summary,
        modes: &run.modes,
        ground_truth: run.ground_truth(),
        has_detections: run.has_detections,
        has_ir: run.has_ir,
        xy_step_m: XY_STEP_M,
        range_step_m,
        bearing_steps,
        provenance_unknown: PROVENANCE_UNKNOWN,
        not_steered: NOT_STEERED,
        robots,
        columns: &blob.columns,
        raw_bytes: blob.raw_len(),
    };
    // inside <script>: no "</" or "<!--" may end or change the element; a `<`
    // occurs only in JSON strings, where \u003c means the same
    let meta_json = serde_json::to_string(&meta).expect("the metadata serialises").replace('<', "\\u003c");
    let title = html_escape(&format!("{} - wallfollow replay", run.world.scenario));
    let html = fill(
        TEMPLATE,
        &[
            ("{{TITLE}}", &title),
            ("/*{{CSS}}*/", CSS),
            ("/*{{DECODE_JS}}*/", &script_safe(DECODE_JS)),
            ("/*{{REPLAY_JS}}*/", &script_safe(REPLAY_JS)),
            ("{{META}}", &meta_json),
            ("{{DATA}}", &data),
        ],
    );
    Replay { html, poses: t.len(), detections: key.len(), raw_bytes: blob.raw_len() }
}

/// Bearings as zigzag-coded differences from a prediction: the bearing of the
/// last detection with the same key (sender and provenance) and the same rank
/// among the row's detections of that key, in the rows before (every robot's rows
/// in order; 0 for the first); web/decode.js (`unpredictBearings`) undoes it. Slowly turning
/// bearings give small differences, which compress better than the bearings.
fn predict_bearings(key: &[u16], bearing: &[u16], dcount: &[u16], steps: u32) -> Vec<u16> {
    let steps = i64::from(steps);
    let mut out = Vec::with_capacity(bearing.len());
    let mut last: std::collections::HashMap<(u16, u16), i64> = std::collections::HashMap::new();
    let mut rank: std::collections::HashMap<u16, u16> = std::collections::HashMap::new();
    let mut j = 0;
    for &c in dcount {
        rank.clear();
        for _ in 0..c {
            let r = rank.entry(key[j]).or_insert(0);
            let slot = (key[j], *r);
            *r += 1;
            let q = i64::from(bearing[j]);
            let p = last.insert(slot, q).unwrap_or(0);
            let mut d = (q - p).rem_euclid(steps);
            if d >= steps / 2 {
                d -= steps;
            }
            let zz = if d >= 0 { 2 * d } else { -2 * d - 1 };
            out.push(zz as u16);
            j += 1;
        }
    }
    out
}

/// A column as bytes when every value fits, else as u16.
fn narrow(blob: &mut Blob, name: &str, v: &[u16]) {
    if v.iter().all(|&x| x < 256) {
        blob.u8s(name, &v.iter().map(|&x| x as u8).collect::<Vec<_>>());
    } else {
        blob.u16s(name, v);
    }
}

/// `template` with each marker replaced once, in one pass (a value holding a
/// marker is not replaced again).
pub(crate) fn fill(template: &str, pairs: &[(&str, &str)]) -> String {
    let mut out = String::with_capacity(template.len() + pairs.iter().map(|p| p.1.len()).sum::<usize>());
    let mut rest = template;
    loop {
        let next = pairs.iter().filter_map(|(m, v)| rest.find(m).map(|i| (i, *m, *v))).min_by_key(|p| p.0);
        match next {
            Some((i, m, v)) => {
                out.push_str(&rest[..i]);
                out.push_str(v);
                rest = &rest[i + m.len()..];
            }
            None => {
                out.push_str(rest);
                return out;
            }
        }
    }
}

/// A script's source made safe to inline: `</script` cannot occur in it.
pub(crate) fn script_safe(js: &str) -> String {
    js.replace("</script", "<\\/script")
}

/// Text for HTML element content or attributes.
pub(crate) fn html_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bearings_are_differences_from_the_last_of_the_same_key_and_rank() {
        // rows of 3, 2 and 2 detections (web/test/decode.test.js decodes the same)
        let key = [7, 7, 9, 7, 9, 9, 7];
        let q = [10, 4090, 100, 12, 98, 97, 4095];
        assert_eq!(predict_bearings(&key, &q, &[3, 2, 2], 4096), [20, 11, 200, 4, 3, 1, 25]);
    }

    #[test]
    fn markers_are_filled_once() {
        let s = fill("a{{X}}b{{Y}}c{{X}}", &[("{{X}}", "{{Y}}"), ("{{Y}}", "2")]);
        assert_eq!(s, "a{{Y}}b2c{{Y}}");
        assert_eq!(html_escape("<a href=\"x\">&'"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;");
        assert_eq!(script_safe("x = '</script>'"), "x = '<\\/script>'");
    }
}
