//! A minimal kernel of the swarm workload (benchmark.md): the lower bound that
//! `wallfollow bench swarm --kernel` measures the simulator's IR path against
//! (issue #15).
//!
//! It does what a robot-step of the workload must do and nothing else: the 8 IR
//! sensors' 24 rays against the walls and the bodies within reach, the response
//! table, the Braitenberg vehicle and the exact arc of the move, on flat arrays of
//! positions and headings with a body grid rebuilt every step by a counting sort.
//! No controller objects, no per-robot state beyond the pose, no logging, one
//! thread. Two features of the real path can be added one at a time, so that the
//! report can show what each adds to the cost:
//!
//! - `noise`: every reading drawn with its Gaussian noise, from one ChaCha8
//!   stream per robot, as the simulator draws it ([`standard_normal`]);
//! - `contacts`: every move swept against the walls and the bodies near it and
//!   stopped at the first contact, and each robot's clearance (rim to the nearest
//!   surface) computed for the contact count, as the simulator does once per step
//!   (without its sub-steps, slides, conflict pass or re-planning).
//!
//! The kernel's trajectories are not the simulator's (no contacts by default,
//! robots may pass through each other); its cost per robot-step is what matters.

use crate::report::bench::{DT_S, layout};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use wallfollow_control::BraitenbergParams;
use wallfollow_sim::geometry::{ray_circle, sweep_disc_disc, sweep_disc_segment};
use wallfollow_sim::ir::IrModel;
use wallfollow_sim::kinematics::{actual_wheels, body_speeds, integrate_from};
use wallfollow_sim::normal::standard_normal;
use wallfollow_sim::{BodyParams, IrParams, Pose, Segment, Vec2};

/// What the kernel adds to its minimal robot-step (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct KernelFeatures {
    /// Gaussian noise on every reading.
    pub noise: bool,
    /// Moves stopped at the first contact, clearances and the contact count.
    pub contacts: bool,
}

impl KernelFeatures {
    /// The name the bench line gives this kernel: `rays` plus each feature on
    /// (`rays+noise+contacts`).
    pub fn name(&self) -> String {
        let mut s = String::from("rays");
        if self.noise {
            s.push_str("+noise");
        }
        if self.contacts {
            s.push_str("+contacts");
        }
        s
    }
}

/// Most rays per sensor the kernel casts (the default aperture has 3).
const MAX_RAYS: usize = 8;

/// Gap left when a move is stopped at a contact, m (the simulator's).
const BACKOFF_M: f64 = 1e-7;
/// Clearance below which a robot touches, m (the simulator's).
const TOUCH_M: f64 = 1e-5;
/// How far clearance is looked for, m (the simulator's horizon).
const HORIZON_M: f64 = 0.1;

/// The bodies' grid: robot indices sorted by cell (counting sort), with their
/// positions copied in that order so a query reads contiguous memory.
struct Grid {
    inv_cell: f64,
    nx: usize,
    ny: usize,
    starts: Vec<u32>,
    /// Robot index per slot.
    index: Vec<u32>,
    /// Position per slot.
    at: Vec<Vec2>,
    /// Per cell, where its next slot goes while filling.
    fill: Vec<u32>,
}

impl Grid {
    fn new(side: f64, cell: f64, n: usize) -> Self {
        let nx = ((side / cell).floor() as usize + 1).max(1);
        Grid {
            inv_cell: 1.0 / cell,
            nx,
            ny: nx,
            starts: vec![0; nx * nx + 1],
            index: vec![0; n],
            at: vec![Vec2::default(); n],
            fill: vec![0; nx * nx + 1],
        }
    }

    #[inline]
    fn col(&self, v: f64) -> usize {
        let c = v * self.inv_cell;
        if c <= 0.0 { 0 } else { (c as usize).min(self.nx - 1) }
    }

    #[inline]
    fn row(&self, v: f64) -> usize {
        let c = v * self.inv_cell;
        if c <= 0.0 { 0 } else { (c as usize).min(self.ny - 1) }
    }

    fn rebuild(&mut self, pos: &[Vec2], cells: &mut Vec<u32>) {
        cells.clear();
        cells.extend(pos.iter().map(|p| (self.row(p.y) * self.nx + self.col(p.x)) as u32));
        self.starts.iter_mut().for_each(|s| *s = 0);
        for &c in cells.iter() {
            self.starts[c as usize + 1] += 1;
        }
        for k in 1..self.starts.len() {
            self.starts[k] += self.starts[k - 1];
        }
        self.fill.copy_from_slice(&self.starts);
        for (i, &c) in cells.iter().enumerate() {
            let s = self.fill[c as usize] as usize;
            self.fill[c as usize] += 1;
            self.index[s] = i as u32;
            self.at[s] = pos[i];
        }
    }

    /// `f(robot, position)` for every body in the cells the box `[lo, hi]` overlaps.
    #[inline]
    fn near(&self, lo: Vec2, hi: Vec2, mut f: impl FnMut(u32, Vec2)) {
        let (x0, x1, y0, y1) = (self.col(lo.x), self.col(hi.x), self.row(lo.y), self.row(hi.y));
        for y in y0..=y1 {
            let s = self.starts[y * self.nx + x0] as usize;
            let e = self.starts[y * self.nx + x1 + 1] as usize;
            for (&j, &c) in self.index[s..e].iter().zip(&self.at[s..e]) {
                f(j, c);
            }
        }
    }
}

/// Runs the kernel: `n` robots of the benchmark layout for `steps` control steps
/// with `features`; returns the number of contact events (0 without `contacts`).
pub fn run_kernel(n: usize, steps: u64, features: KernelFeatures) -> u64 {
    let (side, poses) = layout(n);
    let params = IrParams::default();
    let ir = IrModel::new(params.clone());
    let body = BodyParams::default();
    let bp = BraitenbergParams::default();
    let rad = body.radius_m;
    let walls: Vec<Segment> = {
        let c = [Vec2::new(0.0, 0.0), Vec2::new(side, 0.0), Vec2::new(side, side), Vec2::new(0.0, side)];
        (0..4).map(|k| Segment { a: c[k], b: c[(k + 1) % 4] }).collect()
    };
    let range = ir.max_range_m();
    let kb = params.body_reflection;
    let mount = params.positions.iter().map(|p| p.norm()).fold(0.0, f64::max) + 1e-9;
    // walls within `reach` of the centre and bodies whose rims are within
    // `body_reach` can be read (the simulator's bounds)
    let reach = mount + range;
    let body_reach = mount + range * kb;
    let far = ir.response(f64::INFINITY);
    // ray directions, robot frame: 8 sensors x the aperture's offsets
    let dirs: Vec<[Vec2; 8]> = params
        .ray_offsets_rad
        .iter()
        .take(MAX_RAYS)
        .map(|o| params.angles_rad.map(|a| Vec2::from_angle(a + o)))
        .collect();
    let mut pos: Vec<Vec2> = poses.iter().map(|p| p.position()).collect();
    let mut theta: Vec<f64> = poses.iter().map(|p| p.theta).collect();
    let (mut next_pos, mut next_theta) = (pos.clone(), theta.clone());
    let mut rngs: Vec<ChaCha8Rng> = if features.noise {
        (0..n)
            .map(|i| {
                let mut r = ChaCha8Rng::seed_from_u64(1);
                r.set_stream(i as u64);
                r
            })
            .collect()
    } else {
        Vec::new()
    };
    let mut touching = vec![false; if features.contacts { n } else { 0 }];
    let mut contacts = 0u64;
    let max_step = body.max_wheel_rad_s * body.wheel_radius_m * DT_S + 1e-3;
    // what a robot gathers: enough for its rays, and with contacts for its move
    // and clearance too
    let (wall_h, h) = if features.contacts {
        (reach.max(HORIZON_M + rad + max_step), (body_reach + rad).max(HORIZON_M + 2.0 * rad + max_step))
    } else {
        (reach, body_reach + rad)
    };
    let mut grid = Grid::new(side, h, n);
    let mut cells = Vec::with_capacity(n);
    let mut near: Vec<(u32, Vec2)> = Vec::with_capacity(32);
    let mut near_walls: Vec<Segment> = Vec::with_capacity(4);
    let weight = 1.0 / (bp.ir_full_scale - bp.ir_floor);
    let wheel = bp.max_speed_m_s / bp.wheel_radius_m;
    for _ in 0..steps {
        grid.rebuild(&pos, &mut cells);
        for i in 0..n {
            let c = pos[i];
            let (sn, cs) = theta[i].sin_cos();
            let rot = |v: Vec2| Vec2::new(cs * v.x - sn * v.y, sn * v.x + cs * v.y);
            near_walls.clear();
            near_walls.extend(walls.iter().filter(|s| s.distance(c) <= wall_h));
            near.clear();
            grid.near(c - Vec2::new(h, h), c + Vec2::new(h, h), |j, p| {
                if j as usize != i && (p - c).norm2() <= h * h {
                    near.push((j, p));
                }
            });
            let (mut l, mut r) = (bp.bias, bp.bias);
            // the 24 rays in the world frame, once per robot
            let mut world_dirs = [[Vec2::default(); 8]; MAX_RAYS];
            for (w, d) in world_dirs.iter_mut().zip(&dirs) {
                *w = d.map(rot);
            }
            let world_dirs = &world_dirs[..dirs.len()];
            for k in 0..8 {
                let o = c + rot(params.positions[k]);
                let mut best = range;
                let mut hit = false;
                for s in &near_walls {
                    for d in world_dirs {
                        if let Some(t) = s.ray_hit(o, d[k], best) {
                            best = t;
                            hit = true;
                        }
                    }
                }
                for &(_, p) in &near {
                    if (p - o).norm2() > (range * kb + rad) * (range * kb + rad) {
                        continue;
                    }
                    for d in world_dirs {
                        if let Some(t) = ray_circle(o, d[k], p, rad, best * kb) {
                            best = t / kb;
                            hit = true;
                        }
                    }
                }
                let resp = if hit { ir.response(best) } else { far };
                let noise = if features.noise { standard_normal(&mut rngs[i]) * resp.sigma } else { 0.0 };
                let raw = ((resp.mean + noise).clamp(0.0, 4095.0) + 0.5) as u16;
                let x = ((f64::from(raw) - bp.ir_floor) * weight).clamp(0.0, 1.0);
                l += bp.weights_left[k] * x;
                r += bp.weights_right[k] * x;
            }
            let (wl, wr) =
                actual_wheels(&body, [1.0, 1.0], l.clamp(-1.0, 1.0) * wheel, r.clamp(-1.0, 1.0) * wheel);
            let (v, w) = body_speeds(&body, wl, wr);
            let end = integrate_from(Pose { x: c.x, y: c.y, theta: theta[i] }, (sn, cs), v, w, DT_S);
            let mut to = end.position();
            if features.contacts {
                // the move as a straight sweep, stopped at its first contact
                let mut first: Option<f64> = None;
                let mut keep = |t: Option<f64>| {
                    if let Some(t) = t
                        && first.is_none_or(|f| t < f)
                    {
                        first = Some(t);
                    }
                };
                for s in &near_walls {
                    keep(sweep_disc_segment(c, to, rad, s));
                }
                for &(_, p) in &near {
                    keep(sweep_disc_disc(c, to, rad, p, rad));
                }
                if let Some(t) = first {
                    let len = (to - c).norm();
                    let back = if len > 0.0 { BACKOFF_M / len } else { 0.0 };
                    to = c + (to - c) * (t - back).max(0.0);
                }
                // clearance from the start-of-step positions of the others
                let mut clear = HORIZON_M;
                for s in &near_walls {
                    clear = clear.min(s.distance(to) - rad);
                }
                for &(_, p) in &near {
                    clear = clear.min((p - to).norm() - 2.0 * rad);
                }
                let touch = first.is_some() || clear < TOUCH_M;
                contacts += u64::from(touch && !touching[i]);
                touching[i] = touch;
            }
            next_pos[i] = to;
            next_theta[i] = end.theta;
        }
        std::mem::swap(&mut pos, &mut next_pos);
        std::mem::swap(&mut theta, &mut next_theta);
    }
    contacts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kernel_runs_and_only_contacts_count_contacts() {
        for (noise, contacts) in [(false, false), (true, false), (false, true), (true, true)] {
            let f = KernelFeatures { noise, contacts };
            let got = run_kernel(64, 50, f);
            assert!(contacts || got == 0, "{}: {got}", f.name());
        }
        assert_eq!(KernelFeatures { noise: true, contacts: true }.name(), "rays+noise+contacts");
    }
}
