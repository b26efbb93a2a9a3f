//! world.json: what a reader of a run directory needs of the scenario, resolved
//! (walls as polylines and their segments, robots' colours, sizes and start
//! poses, the IR ring), so that no reader parses scenario files.

use serde::{Deserialize, Serialize};

/// `format` of the world.json this crate writes; a reader refuses a larger one.
pub const WORLD_FORMAT: u32 = 1;

/// Where a run's poses come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// The simulator (`wallfollow run`, `wallfollow fake-epuck`): ground-truth
    /// poses, detections with their true provenance.
    Simulation,
    /// Real robots (`wallfollow robot`): poses from wheel odometry, detections as
    /// the R&B boards reported them (no provenance, no clearance, no contacts).
    Robot,
}

/// world.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct World {
    /// Version of this file's layout ([`WORLD_FORMAT`]).
    pub format: u32,
    /// Version of wallfollow that wrote the run.
    pub wallfollow_version: String,
    /// The scenario's name.
    pub scenario: String,
    /// The scenario's description, if it has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Where the poses come from.
    pub source: Source,
    /// The world's seed.
    pub seed: u64,
    /// Control period, s.
    pub dt_s: f64,
    /// The scenario's duration, s (the run may have stopped earlier: the logs say).
    pub duration_s: f64,
    /// The arena's walls, in the scenario's order (`wall<i>` in detections.csv).
    pub walls: Vec<Wall>,
    /// The robots, in the scenario's order (index = R&B id).
    pub robots: Vec<Robot>,
    /// The IR ring.
    pub ir: IrRing,
    /// R&B medium: reception range, m (0 with the medium disabled).
    pub rab_range_m: f64,
}

impl World {
    /// Index of the robot called `name`.
    pub fn robot_index(&self, name: &str) -> Option<usize> {
        self.robots.iter().position(|r| r.name == name)
    }

    /// The bounding box of the walls and the robots' start discs: `[min_x, min_y,
    /// max_x, max_y]`, m.
    pub fn bounds(&self) -> [f64; 4] {
        let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
        let mut add = |x: f64, y: f64, r: f64| {
            b[0] = b[0].min(x - r);
            b[1] = b[1].min(y - r);
            b[2] = b[2].max(x + r);
            b[3] = b[3].max(y + r);
        };
        for w in &self.walls {
            for p in &w.points {
                add(p[0], p[1], 0.0);
            }
        }
        for r in &self.robots {
            add(r.start[0], r.start[1], r.radius_m);
        }
        if b[0] > b[2] { [-1.0, -1.0, 1.0, 1.0] } else { b }
    }
}

/// A wall: a polyline, closed or open.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    /// Vertices, m, world frame.
    pub points: Vec<[f64; 2]>,
    /// Whether the last vertex joins the first.
    pub closed: bool,
    /// The wall's segments `[ax, ay, bx, by]`, m: segment `j` (`wall<i>.segment<j>`
    /// in detections.csv) runs from vertex `j` to vertex `j + 1` (to vertex 0 after
    /// the last one, when closed).
    pub segments: Vec<[f64; 4]>,
}

impl Wall {
    /// A wall from its vertices, with its segments.
    pub fn new(points: Vec<[f64; 2]>, closed: bool) -> Wall {
        let n = points.len();
        let count = if closed && n > 2 { n } else { n.saturating_sub(1) };
        let segments = (0..count)
            .map(|j| {
                let a = points[j];
                let b = points[(j + 1) % n];
                [a[0], a[1], b[0], b[1]]
            })
            .collect();
        Wall { points, closed, segments }
    }
}

/// A robot of the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Robot {
    /// Unique name (the `robot` column of the logs).
    pub name: String,
    /// Colour, sRGB: the scenario's `color`, or the plots' default for its index.
    pub color: [u8; 3],
    /// Body radius, m.
    pub radius_m: f64,
    /// Start pose: x m, y m, theta rad.
    pub start: [f64; 3],
    /// Controller kind (`wall_follow`, `track`, `braitenberg`, ...).
    pub controller: String,
    /// The robot it follows (a `track` controller), by name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<String>,
    /// The IR value above which its controller avoids an obstacle (raw count), if
    /// it has one (paper section 3.3: 150).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ir_threshold: Option<u16>,
}

/// The eight IR proximity sensors (ps0..ps7, the columns ir0..ir7 of ir.csv).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IrRing {
    /// Sensor positions in the robot frame, m.
    pub positions_m: [[f64; 2]; 8],
    /// Sensor directions in the robot frame, rad CCW from forward.
    pub angles_rad: [f64; 8],
    /// Largest raw value (4095 on the e-puck's 12-bit ADC).
    pub max_raw: u16,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_walls_join_the_last_vertex_to_the_first() {
        let sq = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let w = Wall::new(sq.clone(), true);
        assert_eq!(w.segments.len(), 4);
        assert_eq!(w.segments[3], [0.0, 1.0, 0.0, 0.0]);
        let open = Wall::new(sq, false);
        assert_eq!(open.segments.len(), 3);
        assert_eq!(open.segments[0], [0.0, 0.0, 1.0, 0.0]);
        // a closed two-point wall is one segment, not a doubled one
        assert_eq!(Wall::new(vec![[0.0, 0.0], [1.0, 0.0]], true).segments.len(), 1);
    }
}
