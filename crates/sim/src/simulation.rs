//! The simulation loop: sense and decide for every robot, plan every move against
//! the start-of-step state and find the robots whose moves meet (all in parallel if
//! asked), apply the others, re-plan those one by one in robot order, then
//! clearances and contacts (in parallel).
//!
//! Determinism: every robot draws its noise from its own streams, the parallel
//! phases read only the state at the start of their phase and write their own
//! robot's entry, and the serial re-planning goes in index order, so results are
//! bit-identical for any thread count.

use crate::bodies::Bodies;
use crate::geometry::{Pose, Vec2, sweep_disc_disc, sweep_disc_segment};
use crate::ir::{IrModel, IrScratch};
use crate::kinematics::{actual_wheels, body_speeds, integrate_from};
use crate::rab::{Detection, RabMedium, RabScratch};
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
}

thread_local! {
    /// Per-thread sensing buffers: what is near the robot being sensed. Kept per
    /// thread rather than per robot so memory does not grow with the swarm; their
    /// content never outlives one robot's sensing, so results do not depend on it.
    static SCRATCH: std::cell::RefCell<(IrScratch, RabScratch)> =
        std::cell::RefCell::new((IrScratch::with_capacity(32), RabScratch::with_capacity(128)));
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
    pool: PoolRef,
    /// Per-step buffers, kept to avoid allocating in the loop.
    moves: Vec<Move>,
    /// Per robot, what the conflict pass found (reused between steps).
    conflict: Vec<Outcome>,
    /// Robots whose clearance must be recomputed after the conflicting moves.
    dirty: Vec<bool>,
}

/// What the conflict pass finds for one robot: whether its planned move conflicts,
/// and its contact state before the step (to redo the contact update if its
/// clearance changes).
#[derive(Debug, Clone, Copy, Default)]
struct Outcome {
    conflict: bool,
    touching: bool,
    contacts: u64,
}

/// Commits a move to a robot's pose and state.
fn apply_to(m: &Move, pose: &mut Pose, st: &mut RobotState) {
    *pose = m.to;
    st.pose = m.to;
    st.wheels = m.wheels;
    st.blocked_by = m.blocked;
}

/// Records a robot's clearance after its move and counts a contact on the rising
/// edge of touching (blocked, or within [`CONTACT_TOLERANCE_M`] of a surface).
fn update_contacts(st: &mut RobotState, clearance: f64) {
    st.clearance_m = clearance;
    let touching = st.blocked_by.is_some() || clearance < CONTACT_TOLERANCE_M;
    if touching && !st.touching {
        st.contacts += 1;
    }
    st.touching = touching;
}

/// A planned move of one robot in one step.
#[derive(Debug, Clone, Copy, Default)]
struct Move {
    from: Vec2,
    to: Pose,
    wheels: WheelCommand,
    blocked: Option<Contact>,
}

/// Blocks of robots per thread in a parallel phase: more blocks than threads let an
/// idle thread take over work from a busy one (robots near walls cost more).
#[cfg(feature = "parallel")]
const CHUNKS_PER_THREAD: usize = 8;

#[cfg(feature = "parallel")]
type PoolRef = Option<std::sync::Arc<rayon::ThreadPool>>;
#[cfg(not(feature = "parallel"))]
type PoolRef = Option<()>;

/// Runs `f(i, &mut a[i], &mut b[i], &mut c[i])` for every index, on the pool's
/// threads in contiguous blocks if there is a pool (the order of calls does not
/// matter: each call reads shared state only and writes its own items).
fn par_zip3<A: Send, B: Send, C: Send>(
    pool: &PoolRef,
    threads: usize,
    a: &mut [A],
    b: &mut [B],
    c: &mut [C],
    f: &(dyn Fn(usize, &mut A, &mut B, &mut C) + Sync),
) {
    #[cfg(feature = "parallel")]
    if let Some(pool) = pool {
        let per = a.len().div_ceil(CHUNKS_PER_THREAD * threads.max(1)).max(1);
        pool.scope(|scope| {
            for (blk, ((ba, bb), bc)) in
                a.chunks_mut(per).zip(b.chunks_mut(per)).zip(c.chunks_mut(per)).enumerate()
            {
                scope.spawn(move |_| {
                    for (k, ((x, y), z)) in ba.iter_mut().zip(bb.iter_mut()).zip(bc.iter_mut()).enumerate() {
                        f(blk * per + k, x, y, z);
                    }
                });
            }
        });
        return;
    }
    let _ = (pool, threads);
    for (i, ((x, y), z)) in a.iter_mut().zip(b.iter_mut()).zip(c.iter_mut()).enumerate() {
        f(i, x, y, z);
    }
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
            // other robots, through the body grid (the first overlapping pair by index)
            let mut other = None;
            bodies.near(p - Vec2::new(rad, rad), p + Vec2::new(rad, rad), |j| {
                let j = j as usize;
                let o = &spec.robots[j];
                if j > i
                    && (o.pose.position() - p).norm() < rad + o.body.radius_m
                    && other.is_none_or(|k| j < k)
                {
                    other = Some(j);
                }
            });
            if let Some(j) = other {
                return Err(SimError::RobotsOverlap { a: r.name.clone(), b: spec.robots[j].name.clone() });
            }
        }
        let rab_cap = if spec.rab.enabled { 64 } else { 0 };
        let agents = controllers
            .into_iter()
            .enumerate()
            .map(|(i, controller)| Agent {
                controller,
                ir_rng: stream(spec.seed, i, Stream::Ir),
                rab_rng: stream(spec.seed, i, Stream::Rab),
                // room for a typical neighbourhood up front, so the buffers reach
                // their high-water mark early (no allocation in the warm loop)
                detections: Vec::with_capacity(rab_cap),
                readings: Vec::with_capacity(rab_cap),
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
            pool: None,
            moves: Vec::new(),
            conflict: Vec::new(),
            dirty: Vec::new(),
        };
        for i in 0..sim.robots.len() {
            sim.states[i].clearance_m = sim.view().clearance(i);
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
                rayon::ThreadPoolBuilder::new()
                    .num_threads(self.threads)
                    .build()
                    .ok()
                    .map(std::sync::Arc::new)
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
        self.step_n(1);
    }

    /// Advances the world by `n` control periods, as `n` calls of [`Self::step`]
    /// would (the same results), with one hand-over to the threads for all of them.
    pub fn step_n(&mut self, n: u64) {
        // The steps run on the pool's first worker while the others stay awake,
        // taking the blocks of each parallel phase as soon as they are pushed. Left
        // to sleep between phases, a worker here was woken too late to take part in
        // most phases (measured: see docs/performance.md).
        #[cfg(feature = "parallel")]
        if let Some(pool) = self.pool.clone() {
            use std::sync::Mutex;
            use std::sync::atomic::{AtomicBool, Ordering};
            /// Tells the helpers the step is over, even if it panics.
            struct Done<'a>(&'a AtomicBool);
            impl Drop for Done<'_> {
                fn drop(&mut self) {
                    self.0.store(true, Ordering::Release);
                }
            }
            let done = AtomicBool::new(false);
            let this = Mutex::new(self);
            pool.broadcast(|ctx| {
                if ctx.index() == 0 {
                    let _done = Done(&done);
                    let mut sim = this.lock().unwrap_or_else(|e| e.into_inner());
                    for _ in 0..n {
                        sim.step_inner();
                    }
                } else {
                    // nothing to take: let the system run another thread, if any
                    // wants this core (more threads than cores), else come straight back
                    while !done.load(Ordering::Acquire) {
                        if !matches!(rayon::yield_now(), Some(rayon::Yield::Executed)) {
                            std::thread::yield_now();
                        }
                    }
                }
            });
            return;
        }
        for _ in 0..n {
            self.step_inner();
        }
    }

    fn step_inner(&mut self) {
        let dt = self.dt_s;
        // 1. index the bodies where they are at the start of the step
        self.bodies.rebuild(self.poses.iter().map(|p| p.position()), &self.radii);
        let rp = self.rab.params();
        if rp.enabled && rp.reflections && rp.body_reflectivity > 0.0 {
            self.bodies.index_close(crate::rab::CLOSE_M);
        }
        let ctx = SenseCtx {
            ir: &self.ir,
            rab: &self.rab,
            walls: &self.walls,
            bodies: &self.bodies,
            poses: &self.poses,
            dt,
        };
        let pool = self.pool.clone();
        let pool = &pool;
        let n = self.robots.len();
        let mut moves = std::mem::take(&mut self.moves);
        let mut conflict = std::mem::take(&mut self.conflict);
        moves.resize(n, Move::default());
        conflict.resize(n, Outcome::default());
        {
            // 2. sense, decide and plan every move, from the state at the start of the
            // step. The view is built field by field (not `self.view()`): agents and
            // states are borrowed mutably beside it
            let view = WorldView {
                robots: &self.robots,
                walls: &self.walls,
                bodies: &self.bodies,
                poses: &self.poses,
                radii: &self.radii,
                max_step_m: self.max_step_m,
            };
            let this = &view;
            par_zip3(
                pool,
                self.threads,
                &mut self.agents,
                &mut self.states,
                &mut moves,
                &|i, agent, state, m| {
                    let sin_cos = ctx.sense_and_decide(i, agent, state);
                    *m = this.plan_move_from(i, state.decision.wheels, dt, sin_cos);
                },
            );
        }
        {
            // 3. In one pass: whether each planned move conflicts (a move stopped by
            // another robot's start-of-step position is re-planned too: that robot may
            // have moved away); each robot's clearance as if every move went as
            // planned; and, for the robots without conflict, the move applied and the
            // contact update. The pass reads planned moves only, never poses.
            let view = WorldView {
                robots: &self.robots,
                walls: &self.walls,
                bodies: &self.bodies,
                poses: &[],
                radii: &self.radii,
                max_step_m: self.max_step_m,
            };
            let this = &view;
            let planned = &moves;
            par_zip3(
                pool,
                self.threads,
                &mut conflict,
                &mut self.poses,
                &mut self.states,
                &|i, o, pose, st| {
                    let m = &planned[i];
                    let conflicts =
                        matches!(m.blocked, Some(Contact::Robot(_))) || this.conflicts(i, planned);
                    let clearance = this.clearance_with(i, |j| planned[j].to.position());
                    *o = Outcome { conflict: conflicts, touching: st.touching, contacts: st.contacts };
                    if !conflicts {
                        apply_to(m, pose, st);
                        update_contacts(st, clearance);
                    }
                },
            );
        }
        // 4. the conflicting robots, re-planned one by one in index order against the
        // positions so far
        for (i, o) in conflict.iter().enumerate() {
            if o.conflict {
                let m = self.view().plan_move(i, self.states[i].decision.wheels, dt);
                self.apply_move(i, &m);
            }
        }
        // 5. a clearance computed from the planned moves is recomputed if its query
        // could see a robot whose move was re-planned (a query reads the bodies whose
        // start-of-step centres lie within its box, widened by the largest radius),
        // and the contact update redone from the state before the step
        let mut dirty = std::mem::take(&mut self.dirty);
        dirty.clear();
        dirty.resize(n, false);
        let reach = CLEARANCE_HORIZON_M + 2.0 * self.bodies.max_radius() + 2.0 * self.max_step_m;
        let h = Vec2::new(reach, reach);
        for (i, o) in conflict.iter().enumerate() {
            if o.conflict {
                dirty[i] = true;
                let from = moves[i].from;
                self.bodies.near(from - h, from + h, |k| dirty[k as usize] = true);
            }
        }
        for k in (0..n).filter(|&k| dirty[k]) {
            let clearance = self.view().clearance(k);
            let st = &mut self.states[k];
            st.touching = conflict[k].touching;
            st.contacts = conflict[k].contacts;
            update_contacts(st, clearance);
        }
        self.moves = moves;
        self.conflict = conflict;
        self.dirty = dirty;
        self.steps += 1;
    }

    fn view(&self) -> WorldView<'_> {
        WorldView {
            robots: &self.robots,
            walls: &self.walls,
            bodies: &self.bodies,
            poses: &self.poses,
            radii: &self.radii,
            max_step_m: self.max_step_m,
        }
    }

    fn apply_move(&mut self, i: usize, m: &Move) {
        apply_to(m, &mut self.poses[i], &mut self.states[i]);
    }
}

/// The parts of the world that moves and clearances read (everything but the
/// controllers, which are not shared between threads).
struct WorldView<'a> {
    robots: &'a [RobotSpec],
    walls: &'a Walls,
    bodies: &'a Bodies,
    poses: &'a [Pose],
    radii: &'a [f64],
    max_step_m: f64,
}

impl WorldView<'_> {
    /// Plans robot `i`'s move along its arc for `dt` against the walls and the other
    /// robots where they are now, stopping translation at the first contact (a disc
    /// may always turn in place). Reads only; [`Self::apply_move`] commits it.
    fn plan_move(&self, i: usize, wheels: WheelCommand, dt: f64) -> Move {
        self.plan_move_from(i, wheels, dt, self.poses[i].theta.sin_cos())
    }

    /// [`Self::plan_move`] given `(sin, cos)` of the robot's heading.
    fn plan_move_from(&self, i: usize, wheels: WheelCommand, dt: f64, sin_cos: (f64, f64)) -> Move {
        let spec = &self.robots[i];
        let (l, r) = actual_wheels(&spec.body, spec.motor_gain, wheels.left_rad_s, wheels.right_rad_s);
        let (v, w) = body_speeds(&spec.body, l, r);
        let start = self.poses[i];
        let end = integrate_from(start, sin_cos, v, w, dt);
        let rad = spec.body.radius_m;
        let n = ((w * dt).abs() / MAX_SUBSTEP_TURN_RAD).ceil().max(1.0) as usize;
        let mut cur = start.position();
        let mut blocked = None;
        for k in 1..=n {
            let next = if k == n {
                end.position()
            } else {
                integrate_from(start, sin_cos, v, w, dt * k as f64 / n as f64).position()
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
        Move {
            from: start.position(),
            to: Pose { x: cur.x, y: cur.y, theta: end.theta },
            wheels: WheelCommand { left_rad_s: l, right_rad_s: r },
            blocked,
        }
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
        let slack = self.max_step_m;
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

    /// Whether robot `i`'s planned move meets another robot's planned move (both
    /// treated as straight over the step: moves are a few mm, bodies cm).
    fn conflicts(&self, i: usize, planned: &[Move]) -> bool {
        let m = &planned[i];
        let rad = self.radii[i];
        let reach = rad + 2.0 * self.max_step_m;
        let h = Vec2::new(reach, reach);
        let mut hit = false;
        self.bodies.near(m.from - h, m.from + h, |j| {
            let j = j as usize;
            if hit || j == i {
                return;
            }
            let o = &planned[j];
            let a = m.from - o.from;
            let b = m.to.position() - o.to.position();
            if sweep_disc_disc(a, b, rad, Vec2::default(), self.radii[j]).is_some() {
                hit = true;
            }
        });
        hit
    }

    /// Rim-to-nearest-surface distance of robot `i`, m (capped).
    fn clearance(&self, i: usize) -> f64 {
        self.clearance_with(i, |j| self.poses[j].position())
    }

    /// [`Self::clearance`] with the robots at `at(j)` (each within the largest move
    /// of its start-of-step position).
    #[inline]
    fn clearance_with(&self, i: usize, at: impl Fn(usize) -> Vec2) -> f64 {
        let p = at(i);
        let rad = self.radii[i];
        let h = CLEARANCE_HORIZON_M + rad;
        let mut best = self.walls.clearance(p, h) - rad;
        let s = h + self.max_step_m;
        self.bodies.near(p - Vec2::new(s, s), p + Vec2::new(s, s), |j| {
            let j = j as usize;
            if j != i {
                let d = (at(j) - p).norm() - rad - self.radii[j];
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
    /// Senses and decides for robot `i`; returns `(sin, cos)` of its heading.
    fn sense_and_decide(&self, i: usize, agent: &mut Agent, state: &mut RobotState) -> (f64, f64) {
        let pose = &self.poses[i];
        let (ir_raw, sin_cos) = SCRATCH.with_borrow_mut(|(ir, rab)| {
            let raw = self.ir.sense(pose, i, self.walls, self.bodies, &mut agent.ir_rng, ir);
            self.rab.receive_with(
                i,
                self.poses,
                self.walls,
                self.bodies,
                &mut agent.rab_rng,
                &mut agent.detections,
                rab,
            );
            (raw, ir.heading_sin_cos())
        });
        agent.readings.clear();
        agent.readings.extend(agent.detections.iter().map(|d| d.reading));
        let readings = Readings { dt_s: self.dt, ir_raw, rab: &agent.readings, self_id: i as RobotId };
        state.decision = agent.controller.step(&readings);
        state.ir_raw = ir_raw;
        sin_cos
    }
}
