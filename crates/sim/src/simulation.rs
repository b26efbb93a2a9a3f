//! The simulation loop: sense and decide for every robot (in parallel if asked),
//! then a deterministic commit of the moves and contacts, in robot order.
//!
//! Determinism: every robot draws its noise from its own streams, sensing reads only
//! the state at the start of the step, and moves are committed in index order, so
//! results are bit-identical for any thread count.

use crate::bodies::Bodies;
use crate::geometry::{Pose, Vec2, sweep_disc_disc, sweep_disc_segment};
use crate::ir::{IrModel, IrScratch};
use crate::kinematics::{actual_wheels, body_speeds, integrate};
use crate::rab::{Detection, RabMedium};
use crate::spec::{RobotSpec, WorldSpec};
use crate::walls::{SegmentId, Walls};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use wallfollow_control::{Controller, Decision, Mode, RabReading, Readings, RobotId, WheelCommand};

/// A robot's controller, as the simulator holds it.
pub type BoxedController = Box<dyn Controller + Send>;

/// Clearance below which two surfaces are in contact, m.
pub const CONTACT_TOLERANCE_M: f64 = 1e-5;
/// Gap left when a move is stopped at a contact, m.
const CONTACT_BACKOFF_M: f64 = 1e-7;
/// Largest heading change per collision sub-step, rad (chord sagitta < 0.5% of the turn radius).
const MAX_SUBSTEP_TURN_RAD: f64 = 0.2;
/// How far clearance is looked for, m (beyond, clearance reads this value).
pub const CLEARANCE_HORIZON_M: f64 = 0.1;

/// Independent noise streams per robot (ARGoS habit: one named stream per source,
/// so adding a sensor does not change another's noise).
#[derive(Debug, Clone, Copy)]
enum Stream {
    Ir = 0,
    Rab = 1,
}

fn stream(seed: u64, robot: usize, s: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(((robot as u64) << 8) | s as u64);
    rng
}

/// What a robot touched.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Contact {
    /// A wall segment.
    Wall(SegmentId),
    /// Another robot.
    Robot(RobotId),
}

/// The ground-truth state of one robot after a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState {
    /// Pose, world frame.
    pub pose: Pose,
    /// Wheel speeds that were applied in the last step (after limit and motor gain), rad/s.
    pub wheels: WheelCommand,
    /// The controller's last decision.
    pub decision: Decision,
    /// IR raw values read in the last step.
    pub ir_raw: [u16; 8],
    /// Distance from the body's rim to the nearest wall or other body, m (capped at
    /// [`CLEARANCE_HORIZON_M`]).
    pub clearance_m: f64,
    /// Whether the robot is in contact now.
    pub touching: bool,
    /// What stopped the robot's move in the last step, if anything.
    pub blocked_by: Option<Contact>,
    /// Number of contact events so far (a contact that starts; staying in contact is one event).
    pub contacts: u64,
}

struct Agent {
    controller: BoxedController,
    ir_rng: ChaCha8Rng,
    rab_rng: ChaCha8Rng,
    detections: Vec<Detection>,
    readings: Vec<RabReading>,
    ir_scratch: IrScratch,
}

/// Errors in a world description the simulator cannot run.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SimError {
    /// The number of controllers differs from the number of robots.
    #[error("{robots} robots but {controllers} controllers")]
    ControllerCount {
        /// Robots in the spec.
        robots: usize,
        /// Controllers given.
        controllers: usize,
    },
    /// A robot starts overlapping a wall.
    #[error("robot {robot:?} overlaps wall {wall} (segment {segment})")]
    RobotInWall {
        /// Robot name.
        robot: String,
        /// Wall index.
        wall: usize,
        /// Segment index within the wall.
        segment: usize,
    },
    /// Two robots start overlapping.
    #[error("robots {a:?} and {b:?} overlap")]
    RobotsOverlap {
        /// First robot.
        a: String,
        /// Second robot.
        b: String,
    },
    /// A parameter is out of its domain.
    #[error("{0}")]
    Invalid(String),
}

/// A running world.
pub struct Simulation {
    robots: Vec<RobotSpec>,
    walls: Walls,
    bodies: Bodies,
    radii: Vec<f64>,
    ir: IrModel,
    rab: RabMedium,
    agents: Vec<Agent>,
    states: Vec<RobotState>,
    poses: Vec<Pose>,
    dt_s: f64,
    /// Farthest any robot can move in one step, m (bounds the body-grid queries).
    max_step_m: f64,
    steps: u64,
    threads: usize,
    #[cfg(feature = "parallel")]
    pool: Option<rayon::ThreadPool>,
}

impl Simulation {
    /// Builds a world; `controllers[i]` drives `spec.robots[i]`.
    pub fn new(spec: &WorldSpec, controllers: Vec<BoxedController>) -> Result<Self, SimError> {
        if controllers.len() != spec.robots.len() {
            return Err(SimError::ControllerCount {
                robots: spec.robots.len(),
                controllers: controllers.len(),
            });
        }
        if !(spec.dt_s.is_finite() && spec.dt_s > 0.0) {
            return Err(SimError::Invalid(format!("dt_s must be positive, got {}", spec.dt_s)));
        }
        if spec.ir.table.is_empty() {
            return Err(SimError::Invalid("the IR response table is empty".into()));
        }
        if spec.robots.len() > RobotId::MAX as usize {
            return Err(SimError::Invalid(format!("at most {} robots", RobotId::MAX)));
        }
        let walls = Walls::new(&spec.walls);
        let radii: Vec<f64> = spec.robots.iter().map(|r| r.body.radius_m).collect();
        let mut bodies = Bodies::new();
        bodies.rebuild(spec.robots.iter().map(|r| r.pose.position()), &radii);
        for (i, r) in spec.robots.iter().enumerate() {
            let p = r.pose.position();
            let rad = r.body.radius_m;
            let mut bad = None;
            walls.near(p - Vec2::new(rad, rad), p + Vec2::new(rad, rad), |k, s| {
                if bad.is_none() && s.distance(p) < rad {
                    bad = Some(k);
                }
            });
            if let Some(k) = bad {
                let id = walls.id(k);
                return Err(SimError::RobotInWall {
                    robot: r.name.clone(),
                    wall: id.wall as usize,
                    segment: id.segment as usize,
                });
            }
            for (j, o) in spec.robots.iter().enumerate().skip(i + 1) {
                if (o.pose.position() - p).norm() < rad + o.body.radius_m {
                    let _ = j;
                    return Err(SimError::RobotsOverlap { a: r.name.clone(), b: o.name.clone() });
                }
            }
        }
        let agents = controllers
            .into_iter()
            .enumerate()
            .map(|(i, controller)| Agent {
                controller,
                ir_rng: stream(spec.seed, i, Stream::Ir),
                rab_rng: stream(spec.seed, i, Stream::Rab),
                detections: Vec::new(),
                readings: Vec::new(),
                ir_scratch: IrScratch::default(),
            })
            .collect();
        let states = spec
            .robots
            .iter()
            .map(|r| RobotState {
                pose: r.pose,
                wheels: WheelCommand::default(),
                decision: Decision {
                    wheels: WheelCommand::default(),
                    mode: Mode::Tracking,
                    steered_to: None,
                },
                ir_raw: [0; 8],
                clearance_m: CLEARANCE_HORIZON_M,
                touching: false,
                blocked_by: None,
                contacts: 0,
            })
            .collect();
        let mut sim = Simulation {
            poses: spec.robots.iter().map(|r| r.pose).collect(),
            robots: spec.robots.clone(),
            walls,
            bodies,
            radii,
            ir: IrModel::new(spec.ir.clone()),
            rab: RabMedium::new(spec.rab),
            agents,
            states,
            dt_s: spec.dt_s,
            max_step_m: spec
                .robots
                .iter()
                .map(|r| {
                    r.body.max_wheel_rad_s
                        * r.body.wheel_radius_m
                        * r.motor_gain[0].max(r.motor_gain[1])
                        * spec.dt_s
                })
                .fold(0.0, f64::max)
                + 1e-3,
            steps: 0,
            threads: 1,
            #[cfg(feature = "parallel")]
            pool: None,
        };
        for i in 0..sim.robots.len() {
            sim.states[i].clearance_m = sim.clearance(i);
            sim.states[i].touching = sim.states[i].clearance_m < CONTACT_TOLERANCE_M;
        }
        Ok(sim)
    }

    /// Runs sensing and control on `threads` threads (1 = this thread). Results do
    /// not depend on it.
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = threads.max(1);
        #[cfg(feature = "parallel")]
        {
            self.pool = if self.threads > 1 {
                rayon::ThreadPoolBuilder::new().num_threads(self.threads).build().ok()
            } else {
                None
            };
        }
    }

    /// Control period, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Steps done.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.steps as f64 * self.dt_s
    }

    /// The robots as specified.
    pub fn robots(&self) -> &[RobotSpec] {
        &self.robots
    }

    /// The robots' current states.
    pub fn states(&self) -> &[RobotState] {
        &self.states
    }

    /// What robot `i` received in the last step, with provenance.
    pub fn detections(&self, i: usize) -> &[Detection] {
        &self.agents[i].detections
    }

    /// The walls.
    pub fn walls(&self) -> &Walls {
        &self.walls
    }

    /// Advances the world by one control period.
    pub fn step(&mut self) {
        let dt = self.dt_s;
        self.bodies.rebuild(self.poses.iter().map(|p| p.position()), &self.radii);
        // 1. sense and decide, from the state at the start of the step
        let ctx = SenseCtx {
            ir: &self.ir,
            rab: &self.rab,
            walls: &self.walls,
            bodies: &self.bodies,
            poses: &self.poses,
            dt,
        };
        let sense = |(i, (agent, state)): (usize, (&mut Agent, &mut RobotState))| {
            ctx.sense_and_decide(i, agent, state)
        };
        #[cfg(feature = "parallel")]
        if let Some(pool) = &self.pool {
            // one contiguous block of robots per thread: each robot's result depends
            // only on the start-of-step state and its own streams
            let n = self.agents.len();
            let per = n.div_ceil(self.threads).max(1);
            let sense = &sense;
            pool.scope(|scope| {
                let blocks = self.agents.chunks_mut(per).zip(self.states.chunks_mut(per)).enumerate();
                for (b, (agents, states)) in blocks {
                    scope.spawn(move |_| {
                        for (k, pair) in agents.iter_mut().zip(states.iter_mut()).enumerate() {
                            sense((b * per + k, pair));
                        }
                    });
                }
            });
        } else {
            self.agents.iter_mut().zip(self.states.iter_mut()).enumerate().for_each(sense);
        }
        #[cfg(not(feature = "parallel"))]
        self.agents.iter_mut().zip(self.states.iter_mut()).enumerate().for_each(sense);
        // 2. commit the moves, in robot order
        for i in 0..self.robots.len() {
            self.commit_move(i, dt);
        }
        // 3. contacts and clearances, after everyone moved
        for i in 0..self.robots.len() {
            let c = self.clearance(i);
            let st = &mut self.states[i];
            st.clearance_m = c;
            let touching = st.blocked_by.is_some() || c < CONTACT_TOLERANCE_M;
            if touching && !st.touching {
                st.contacts += 1;
            }
            st.touching = touching;
        }
        self.steps += 1;
    }

    /// Moves robot `i` along its arc for `dt`, stopping translation at the first
    /// contact (a disc may always turn in place).
    fn commit_move(&mut self, i: usize, dt: f64) {
        let spec = &self.robots[i];
        let st = self.states[i];
        let (l, r) = actual_wheels(
            &spec.body,
            spec.motor_gain,
            st.decision.wheels.left_rad_s,
            st.decision.wheels.right_rad_s,
        );
        let (v, w) = body_speeds(&spec.body, l, r);
        let start = self.poses[i];
        let end = integrate(start, v, w, dt);
        let rad = spec.body.radius_m;
        let n = ((w * dt).abs() / MAX_SUBSTEP_TURN_RAD).ceil().max(1.0) as usize;
        let mut cur = start.position();
        let mut blocked = None;
        for k in 1..=n {
            let next = if k == n {
                end.position()
            } else {
                integrate(start, v, w, dt * k as f64 / n as f64).position()
            };
            match self.first_contact(i, cur, next, rad) {
                None => cur = next,
                Some((t, normal, with)) => {
                    let len = (next - cur).norm();
                    let back = if len > 0.0 { CONTACT_BACKOFF_M / len } else { 0.0 };
                    let stop = cur + (next - cur) * (t - back).max(0.0);
                    // slide along the contact for the rest of this sub-step
                    let rest = (next - cur) * (1.0 - t);
                    let into = rest.dot(normal);
                    let slide = if into < 0.0 { rest - normal * into } else { rest };
                    let target = stop + slide;
                    match self.first_contact(i, stop, target, rad) {
                        None => cur = target,
                        Some((t2, _, _)) => {
                            let l2 = slide.norm();
                            let b2 = if l2 > 0.0 { CONTACT_BACKOFF_M / l2 } else { 0.0 };
                            cur = stop + slide * (t2 - b2).max(0.0);
                        }
                    }
                    blocked = Some(with);
                    break;
                }
            }
        }
        self.poses[i] = Pose { x: cur.x, y: cur.y, theta: end.theta };
        let st = &mut self.states[i];
        st.pose = self.poses[i];
        st.wheels = WheelCommand { left_rad_s: l, right_rad_s: r };
        st.blocked_by = blocked;
    }

    /// First contact of robot `i`'s disc moving from `a` to `b`: (fraction, outward
    /// normal at the contact, what it touched).
    fn first_contact(&self, i: usize, a: Vec2, b: Vec2, rad: f64) -> Option<(f64, Vec2, Contact)> {
        let m = rad + (b - a).norm();
        let lo = Vec2::new(a.x.min(b.x), a.y.min(b.y)) - Vec2::new(m, m);
        let hi = Vec2::new(a.x.max(b.x), a.y.max(b.y)) + Vec2::new(m, m);
        let mut best: Option<(f64, Vec2, Contact)> = None;
        self.walls.near(lo, hi, |k, s| {
            if let Some(t) = sweep_disc_segment(a, b, rad, s)
                && best.is_none_or(|bb| t < bb.0)
            {
                let p = a + (b - a) * t;
                let normal = (p - s.closest_point(p).0).normalized();
                best = Some((t, normal, Contact::Wall(self.walls.id(k))));
            }
        });
        // other robots: the grid holds start-of-step positions; robots move at most
        // a few mm per step, so widen the query by the largest possible move
        let slack = self.bodies.max_radius() + self.max_step_m;
        self.bodies.near(lo - Vec2::new(slack, slack), hi + Vec2::new(slack, slack), |j| {
            let j = j as usize;
            if j == i {
                return;
            }
            let c = self.poses[j].position();
            if let Some(t) = sweep_disc_disc(a, b, rad, c, self.radii[j])
                && best.is_none_or(|bb| t < bb.0)
            {
                let p = a + (b - a) * t;
                best = Some((t, (p - c).normalized(), Contact::Robot(j as RobotId)));
            }
        });
        best
    }

    /// Rim-to-nearest-surface distance of robot `i`, m (capped).
    fn clearance(&self, i: usize) -> f64 {
        let p = self.poses[i].position();
        let rad = self.radii[i];
        let h = CLEARANCE_HORIZON_M + rad;
        let mut best = self.walls.clearance(p, h) - rad;
        let s = h + self.bodies.max_radius() + self.max_step_m;
        self.bodies.near(p - Vec2::new(s, s), p + Vec2::new(s, s), |j| {
            let j = j as usize;
            if j != i {
                let d = (self.poses[j].position() - p).norm() - rad - self.radii[j];
                best = best.min(d);
            }
        });
        best.min(CLEARANCE_HORIZON_M)
    }
}

struct SenseCtx<'a> {
    ir: &'a IrModel,
    rab: &'a RabMedium,
    walls: &'a Walls,
    bodies: &'a Bodies,
    poses: &'a [Pose],
    dt: f64,
}

impl SenseCtx<'_> {
    fn sense_and_decide(&self, i: usize, agent: &mut Agent, state: &mut RobotState) {
        let pose = &self.poses[i];
        let ir_raw =
            self.ir.sense(pose, i, self.walls, self.bodies, &mut agent.ir_rng, &mut agent.ir_scratch);
        self.rab.receive(i, self.poses, self.walls, self.bodies, &mut agent.rab_rng, &mut agent.detections);
        agent.readings.clear();
        agent.readings.extend(agent.detections.iter().map(|d| d.reading));
        let readings = Readings { dt_s: self.dt, ir_raw, rab: &agent.readings, self_id: i as RobotId };
        state.decision = agent.controller.step(&readings);
        state.ir_raw = ir_raw;
    }
}
