//! The e-puck's 8 IR proximity sensors (ps0 front-right ... ps7 front-left).
//!
//! Each sensor is a fan of rays from its mounting point around its mounting
//! direction (Webots positions and angles; three rays over +-15 degrees as in Enki,
//! epuck.md), reading the nearest obstacle any of them hits. That distance maps to a raw value through the measured response table (Webots
//! `E-puckDistanceSensor.proto` lookup table: linear interpolation, clamped beyond
//! its ends), with Gaussian noise of sigma = table fraction x value. Raw values are
//! rounded and clamped to 0..=4095 as the robot reports them.

use crate::bodies::Bodies;
use crate::geometry::{Disc, Pose, Segment, Vec2, ray_circle};
use crate::spec::IrParams;
use crate::walls::Walls;
use rand::Rng;

/// A sensor's response at a distance ([`IrModel::response`]), raw units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IrResponse {
    /// Mean raw value.
    pub mean: f64,
    /// Standard deviation of the noise.
    pub sigma: f64,
}

/// The IR sensor model.
#[derive(Debug, Clone)]
pub struct IrModel {
    params: IrParams,
    max_range_m: f64,
    /// Farthest a wall can be from the robot's centre and still be read, m.
    reach_m: f64,
    /// Farthest a body's rim can be from the robot's centre and still be read, m
    /// (bodies read `1 / body_reflection` times farther than walls).
    body_reach_m: f64,
    /// [`Self::response`] with nothing in range.
    far: IrResponse,
    /// Ray directions per sensor (robot frame): the mounting direction plus the
    /// aperture offsets.
    dirs: Vec<[Vec2; 8]>,
}

impl IrModel {
    /// A model from its parameters (the table must be non-empty, distances increasing).
    pub fn new(params: IrParams) -> Self {
        let max_range_m = params.table.last().map_or(0.0, |t| t.0);
        let offsets: &[f64] =
            if params.ray_offsets_rad.is_empty() { &[0.0] } else { &params.ray_offsets_rad };
        let dirs = offsets.iter().map(|o| params.angles_rad.map(|a| Vec2::from_angle(a + o))).collect();
        // a small margin so that rounding in rotating the mounting points never makes
        // the gather drop an obstacle a sensor would read
        let mount = params.positions.iter().map(|p| p.norm()).fold(0.0, f64::max) + 1e-9;
        let reach_m = mount + max_range_m;
        let body_reach_m = mount + max_range_m * params.body_reflection;
        let mut model =
            IrModel { params, max_range_m, reach_m, body_reach_m, far: IrResponse::default(), dirs };
        model.far = model.response(f64::INFINITY);
        model
    }

    /// Farthest a body's rim can be from a robot's centre and still be gathered
    /// for its sensors ([`IrScratch::bodies`]), m.
    pub fn body_reach_m(&self) -> f64 {
        self.body_reach_m
    }

    /// Time between two updates of the readings, s (0 = every control period;
    /// [`IrParams::sample_period_s`]).
    pub fn sample_period_s(&self) -> f64 {
        self.params.sample_period_s
    }

    /// Farthest distance the table distinguishes, m (Webots: 0.07).
    pub fn max_range_m(&self) -> f64 {
        self.max_range_m
    }

    /// The response at distance `d` m from the sensor.
    pub fn response(&self, d: f64) -> IrResponse {
        let t = &self.params.table;
        let (raw, frac) = if d <= t[0].0 {
            (t[0].1, t[0].2)
        } else if d >= t[t.len() - 1].0 {
            let l = t[t.len() - 1];
            (l.1, l.2)
        } else {
            let k = t.partition_point(|e| e.0 <= d);
            let (a, b) = (t[k - 1], t[k]);
            let u = (d - a.0) / (b.0 - a.0);
            (a.1 + u * (b.1 - a.1), a.2 + u * (b.2 - a.2))
        };
        IrResponse { mean: raw, sigma: frac * raw }
    }

    /// Distance from sensor `k` of a robot at `pose` to the nearest obstacle within
    /// the table's range, as the sensor perceives it (a body's distance divided by its
    /// reflection factor), m (`None` when nothing is in range). `me` is the robot's
    /// own body index (skipped).
    pub fn distance(&self, k: usize, pose: &Pose, me: usize, walls: &Walls, bodies: &Bodies) -> Option<f64> {
        let mut scratch = IrScratch::default();
        scratch.gather(
            pose,
            crate::math::sin_cos(pose.theta),
            me,
            self.reach_m,
            self.body_reach_m,
            walls,
            bodies,
        );
        self.distance_in(k, pose, &scratch)
    }

    fn distance_in(&self, k: usize, pose: &Pose, near: &IrScratch) -> Option<f64> {
        // world_from_robot rotation, computed once per robot in `gather`
        let (sn, cs) = near.sin_cos;
        let rot = |v: Vec2| Vec2::new(cs * v.x - sn * v.y, sn * v.x + cs * v.y);
        let o = pose.position() + rot(self.params.positions[k]);
        let mut best = self.max_range_m;
        let mut hit = false;
        // a body reads as a wall `1 / body_reflection` times farther
        let kb = self.params.body_reflection;
        // the sensor reads its nearest obstacle over its rays (its aperture); an
        // obstacle out of this sensor's reach is skipped once for all its rays
        let reach = self.max_range_m;
        for seg in &near.segments {
            if seg.distance(o) > reach {
                continue;
            }
            for dirs in &self.dirs {
                if let Some(t) = seg.ray_hit(o, rot(dirs[k]), best) {
                    best = t;
                    hit = true;
                }
            }
        }
        for &Disc { centre: c, radius: r } in &near.discs {
            if (c - o).norm() - r > reach * kb {
                continue;
            }
            for dirs in &self.dirs {
                if let Some(t) = ray_circle(o, rot(dirs[k]), c, r, best * kb) {
                    best = t / kb;
                    hit = true;
                }
            }
        }
        hit.then_some(best)
    }

    /// Reads all 8 sensors of robot `me` at `pose`, drawing noise from `rng`.
    /// `scratch` holds the nearby obstacles between calls (no allocation once warm).
    #[allow(clippy::too_many_arguments)]
    pub fn sense<R: Rng + ?Sized>(
        &self,
        pose: &Pose,
        me: usize,
        walls: &Walls,
        bodies: &Bodies,
        rng: &mut R,
        scratch: &mut IrScratch,
    ) -> [u16; 8] {
        self.sense_at(pose, crate::math::sin_cos(pose.theta), me, walls, bodies, rng, scratch)
    }

    /// [`Self::sense`] given `(sin, cos)` of the robot's heading (exactly
    /// `math::sin_cos(pose.theta)`: the simulator keeps them from the last move).
    #[allow(clippy::too_many_arguments)]
    pub fn sense_at<R: Rng + ?Sized>(
        &self,
        pose: &Pose,
        sin_cos: (f64, f64),
        me: usize,
        walls: &Walls,
        bodies: &Bodies,
        rng: &mut R,
        scratch: &mut IrScratch,
    ) -> [u16; 8] {
        scratch.gather(pose, sin_cos, me, self.reach_m, self.body_reach_m, walls, bodies);
        // nothing within reach (the usual case in a swarm): every sensor reads far
        let empty = scratch.segments.is_empty() && scratch.discs.is_empty();
        let mut out = [0u16; 8];
        // the eight noise draws, in sensor order (nothing else draws from `rng`)
        let z: [f64; 8] = crate::normal::standard_normals(rng);
        for (k, (o, noise)) in out.iter_mut().zip(z).enumerate() {
            let IrResponse { mean, sigma } =
                match if empty { None } else { self.distance_in(k, pose, scratch) } {
                    Some(d) => self.response(d),
                    None => self.far,
                };
            let v = (mean + noise * sigma * self.params.noise_scale).clamp(0.0, 4095.0);
            // round half up; v >= 0
            *o = (v + 0.5) as u16;
        }
        out
    }
}

/// The walls and bodies within IR reach of one robot, gathered once for its 8 rays.
#[derive(Debug, Clone, Default)]
pub struct IrScratch {
    segments: Vec<Segment>,
    discs: Vec<Disc>,
    /// The robot index of each of `discs`.
    disc_index: Vec<u32>,
    sin_cos: (f64, f64),
}

impl IrScratch {
    /// Buffers with room for `n` nearby walls and bodies.
    pub fn with_capacity(n: usize) -> Self {
        IrScratch {
            segments: Vec::with_capacity(n),
            discs: Vec::with_capacity(n),
            disc_index: Vec::with_capacity(n),
            sin_cos: (0.0, 1.0),
        }
    }

    /// The bodies gathered for the robot last sensed, in the body grid's slot
    /// order (as every query of [`Bodies`] reports them), with their robot
    /// indices: every other body whose rim lies within [`IrModel::body_reach_m`]
    /// of the robot's centre.
    pub fn bodies(&self) -> (&[Disc], &[u32]) {
        (&self.discs, &self.disc_index)
    }

    /// `(sin, cos)` of the heading of the robot last gathered for.
    pub fn heading_sin_cos(&self) -> (f64, f64) {
        self.sin_cos
    }

    /// The walls within `reach` m and the bodies whose rims are within `body_reach`
    /// m of the robot's centre (the others no sensor can read).
    #[allow(clippy::too_many_arguments)]
    fn gather(
        &mut self,
        pose: &Pose,
        sin_cos: (f64, f64),
        me: usize,
        reach: f64,
        body_reach: f64,
        walls: &Walls,
        bodies: &Bodies,
    ) {
        self.segments.clear();
        self.discs.clear();
        self.disc_index.clear();
        self.sin_cos = sin_cos;
        let c = pose.position();
        let h = Vec2::new(reach, reach);
        walls.near(c - h, c + h, |_, s| {
            if s.distance(c) <= reach {
                self.segments.push(*s);
            }
        });
        let hb = Vec2::new(body_reach, body_reach);
        bodies.near_discs(c - hb, c + hb, |j, centre, rad, _| {
            let r = body_reach + rad;
            if j as usize != me && (centre - c).norm2() <= r * r {
                self.discs.push(Disc { centre, radius: rad });
                self.disc_index.push(j);
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::WallSpec;
    use rand::SeedableRng;

    #[test]
    fn response_matches_table_and_interpolates() {
        let m = IrModel::new(IrParams::default());
        for &(d, raw, frac) in &IrParams::default().table {
            let IrResponse { mean: r, sigma: s } = m.response(d);
            assert!((r - raw).abs() < 1e-9 && (s - frac * raw).abs() < 1e-9);
        }
        let mid = m.response(0.045).mean;
        assert!((mid - 0.5 * (158.03 + 120.0)).abs() < 1e-9);
        assert_eq!(m.response(1.0).mean, 67.19);
        assert_eq!(m.response(-1.0).mean, 4095.0);
        // the paper's threshold of 150 is at about 4.2 cm (epuck.md)
        let d150 = 0.04 + 0.01 * (158.03 - 150.0) / (158.03 - 120.0);
        assert!((m.response(d150).mean - 150.0).abs() < 1e-9 && (d150 - 0.0421).abs() < 1e-3);
    }

    #[test]
    fn right_sensor_sees_wall_on_the_right() {
        let walls = Walls::new(&[WallSpec {
            points: vec![Vec2::new(-1.0, 0.0), Vec2::new(1.0, 0.0)],
            closed: false,
        }]);
        let mut bodies = Bodies::new();
        let pose = Pose::new(0.0, 0.051, 0.0); // ps2 at y = 0.02 above the wall
        bodies.rebuild([pose.position()].into_iter(), &[0.035]);
        let m = IrModel::new(IrParams { noise_scale: 0.0, ..Default::default() });
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let raw = m.sense(&pose, 0, &walls, &bodies, &mut rng, &mut IrScratch::default());
        assert_eq!(raw[2], 384); // 383.84 at 2 cm
        assert_eq!(raw[5], 67); // nothing on the left
        assert!(raw[1] > 67 && raw[0] == 67, "{raw:?}"); // ps1 at 3.6 cm, ps0 out of range
    }
}
