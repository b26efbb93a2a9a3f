//! The simulation loop: sense and decide for every robot, plan every move against
//! the start-of-step state and find the robots whose moves meet (all in parallel if
//! asked), apply the others, re-plan those one by one in robot order, then
//! clearances and contacts (in parallel).
//!
//! Determinism: every robot draws its noise from its own streams, the parallel
//! phases read only the state at the start of their phase and write their own
//! robot's entry, and the serial re-planning goes in index order, so results are
//! bit-identical for any thread count.
//!
//! # Layout
//! This file holds the world and its public face; the phases of a step are in
//! `step.rs`, the parallel helpers in `parallel.rs`, a robot's move in `motion.rs`,
//! contacts and clearances in `contacts.rs`, and sensing (noise streams, the
//! per-thread buffers, the hand-over to the controller) in `sensing.rs`, and what
//! the e-puck2 wire does to readings and commands in `wire.rs`.

mod contacts;
mod motion;
mod parallel;
mod sensing;
mod step;
mod wire;

pub use contacts::{CLEARANCE_HORIZON_M, CONTACT_TOLERANCE_M, Contact};
pub use wire::Wire;

use crate::bodies::Bodies;
use crate::geometry::{Pose, Vec2};
use crate::ir::IrModel;
use crate::rab::{Detection, RabMedium};
use crate::spec::{RobotSpec, WorldSpec};
use crate::walls::Walls;
use motion::{Move, WorldView};
use parallel::PoolRef;
use sensing::Agent;
use step::{Outcome, Replan};
use wallfollow_control::{Controller, Decision, Mode, Readings, RobotId, WheelCommand};
use wire::Epuck2Wire;

/// A robot's controller, as the simulator holds it.
pub type BoxedController = Box<dyn Controller + Send>;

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
    /// Per robot, the e-puck2 wire's conversions, `None` for [`Wire::Ideal`].
    wires: Vec<Option<Epuck2Wire>>,
    /// Per-step buffers, kept to avoid allocating in the loop.
    moves: Vec<Move>,
    /// Per robot, what the conflict pass found (reused between steps).
    conflict: Vec<Outcome>,
    /// The conflicting robots of a step (reused between steps).
    replans: Vec<Replan>,
}

/// Every number of the world a step computes with is finite, and every size > 0:
/// a non-finite input would make every result non-finite. (Finite but absurd
/// values, such as a wheel of 1e300 m, are the scenario validator's to refuse;
/// the simulator runs them in bounded time, and the run reports the non-finite
/// poses they may produce.)
fn check_finite(spec: &WorldSpec) -> Result<(), SimError> {
    for (w, wall) in spec.walls.iter().enumerate() {
        if let Some(j) = wall.points.iter().position(|p| !(p.x.is_finite() && p.y.is_finite())) {
            return Err(SimError::Invalid(format!("wall {w}: point {j} is not finite")));
        }
    }
    let rab = &spec.rab;
    let mut numbers = vec![rab.range_m, rab.wall_reflectivity, rab.body_reflectivity, rab.bearing_noise_rad];
    if let crate::spec::RabReception::Board(b) = &rab.reception {
        numbers.extend([b.lobe_exponent, b.emit_period_s, b.emit_drift, b.emit_jitter_s, b.symbol_s]);
    }
    if !numbers.iter().all(|v| v.is_finite()) {
        return Err(SimError::Invalid("the range & bearing parameters must be finite".into()));
    }
    let ir_period = spec.ir.sample_period_s;
    if !(ir_period.is_finite() && ir_period >= 0.0) {
        return Err(SimError::Invalid(format!(
            "the IR sample period must be finite and >= 0, got {ir_period}"
        )));
    }
    for r in &spec.robots {
        let p = r.pose;
        let b = &r.body;
        let sizes =
            [b.radius_m, b.wheel_radius_m, b.axle_m, b.max_wheel_rad_s, r.motor_gain[0], r.motor_gain[1]];
        if !(p.x.is_finite() && p.y.is_finite() && p.theta.is_finite()) {
            return Err(SimError::Invalid(format!("robot {:?}: pose is not finite", r.name)));
        }
        if !sizes.iter().all(|v| v.is_finite() && *v > 0.0) {
            return Err(SimError::Invalid(format!(
                "robot {:?}: body sizes, wheel limit and motor gains must be finite and > 0",
                r.name
            )));
        }
        if latency_steps(r.latency_s, spec.dt_s).is_none() {
            return Err(SimError::Invalid(format!(
                "robot {:?}: latency must be finite, >= 0 and at most {MAX_LATENCY_STEPS} steps, got {} s",
                r.name, r.latency_s
            )));
        }
    }
    Ok(())
}

/// Most steps a wheel command may be delayed ([`RobotSpec::latency_s`]): each
/// robot keeps that many commands.
pub const MAX_LATENCY_STEPS: usize = 1000;

/// `latency_s` in whole steps of `dt_s` (rounded to the nearest, halves up), `None`
/// if it is not finite, negative or more than [`MAX_LATENCY_STEPS`].
pub fn latency_steps(latency_s: f64, dt_s: f64) -> Option<usize> {
    let k = (latency_s / dt_s).round();
    (latency_s.is_finite() && latency_s >= 0.0 && k <= MAX_LATENCY_STEPS as f64).then_some(k as usize)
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
        check_finite(spec)?;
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
            .map(|(i, controller)| {
                let latency = latency_steps(spec.robots[i].latency_s, spec.dt_s).unwrap_or(0);
                Agent::new(controller, spec.seed, i, rab_cap, spec.ir.sample_period_s, latency)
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
            rab: RabMedium::with_seed(spec.rab, spec.seed),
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
            wires: vec![None; spec.robots.len()],
            moves: Vec::new(),
            conflict: Vec::new(),
            replans: Vec::new(),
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
        self.pool = parallel::pool_of(self.threads);
    }

    /// Passes every reading handed to a controller and every wheel command it gives
    /// through `wire` ([`Wire::Ideal`] by default: the world's values as they are).
    pub fn set_wire(&mut self, wire: Wire) {
        self.wires.fill(Epuck2Wire::of(wire));
    }

    /// [`Self::set_wire`] for robot `i` alone (a robot behind a real link gets
    /// [`Wire::Ideal`]: its link's bytes quantise). Panics if there is no robot `i`.
    pub fn set_robot_wire(&mut self, i: usize, wire: Wire) {
        self.wires[i] = Epuck2Wire::of(wire);
    }

    /// The wire between the world and the controllers: robot 0's
    /// ([`Self::robot_wire`]; [`Wire::Ideal`] in a world without robots).
    pub fn wire(&self) -> Wire {
        if self.wires.is_empty() { Wire::Ideal } else { self.robot_wire(0) }
    }

    /// The wire between the world and robot `i`'s controller.
    pub fn robot_wire(&self, i: usize) -> Wire {
        if self.wires[i].is_some() { Wire::Epuck2 } else { Wire::Ideal }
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

    /// What robot `i`'s controller was handed in the last step, exactly: the raw
    /// IR values ps0..ps7 and the range & bearing readings in delivery order,
    /// after the wire ([`Self::set_wire`]) if there is one (so they may differ from
    /// [`Self::detections`]' readings, which are the world's). Before the first
    /// step: zero IR and no readings. `dt_s` is the control period, s.
    ///
    /// # Panics
    /// If `i` is not a robot's index.
    pub fn readings(&self, i: usize) -> Readings<'_> {
        Readings {
            dt_s: self.dt_s,
            ir_raw: self.states[i].ir_raw,
            rab: self.agents[i].readings(),
            self_id: i as RobotId,
        }
    }

    /// Replaces robot `i`'s controller from the next step on and returns the one
    /// it had (a program that drives one robot from outside, such as the Python
    /// bindings, puts its own controller there). The robot's noise streams and
    /// state are untouched, so a controller that decides as the old one did gives
    /// the same run.
    ///
    /// # Panics
    /// If `i` is not a robot's index.
    pub fn set_controller(&mut self, i: usize, controller: BoxedController) -> BoxedController {
        std::mem::replace(&mut self.agents[i].controller, controller)
    }

    /// The board model's register-level view of what robot `i` received in the last
    /// step, one per detection (same index); empty for the ideal model.
    pub fn board_frames(&self, i: usize) -> &[crate::rab::BoardFrame] {
        &self.agents[i].board_frames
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
    /// would (the same results), with one hand-over to the threads for all of them
    /// (the steps run on the pool's first worker while the others stay awake).
    pub fn step_n(&mut self, n: u64) {
        // (a cheap copy without the `parallel` feature, an `Arc` with it)
        #[cfg_attr(not(feature = "parallel"), allow(clippy::clone_on_copy))]
        let pool = self.pool.clone();
        parallel::with_workers_awake(&pool, self, &|sim: &mut Simulation| {
            for _ in 0..n {
                sim.step_inner();
            }
            // the last step's phase 5, which a next step would have done
            sim.refresh_pending();
        });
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
}
