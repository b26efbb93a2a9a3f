//! Sensing and deciding: each robot's noise streams, the per-thread sensing
//! buffers, and one robot's IR and range & bearing readings handed to its
//! controller (through the e-puck2 wire's quantisation if the world has it,
//! `wire.rs`; its wheel command comes back the same way).

use crate::bodies::Bodies;
use crate::geometry::Pose;
use crate::ir::{IrModel, IrScratch};
use crate::rab::{BoardFrame, Detection, RabMedium, RabScratch};
use crate::simulation::wire::Epuck2Wire;
use crate::simulation::{BoxedController, RobotState};
use crate::walls::Walls;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use wallfollow_control::{RabReading, Readings, RobotId, WheelCommand};

/// Independent noise streams per robot (ARGoS habit: one named stream per source,
/// so adding a sensor does not change another's noise).
#[derive(Debug, Clone, Copy)]
enum Stream {
    Ir = 0,
    Rab = 1,
}

/// The noise stream `s` of robot `robot` in a world seeded with `seed`.
fn stream(seed: u64, robot: usize, s: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(((robot as u64) << 8) | s as u64);
    rng
}

/// A robot's controller with its noise streams and its reception buffers.
pub(super) struct Agent {
    pub controller: BoxedController,
    ir_rng: ChaCha8Rng,
    rab_rng: ChaCha8Rng,
    /// What it received in the last step, with provenance.
    pub detections: Vec<Detection>,
    /// The board model's register-level view of each detection (same index; empty
    /// for the ideal model).
    pub board_frames: Vec<BoardFrame>,
    readings: Vec<RabReading>,
    /// The IR readings of the last update, handed over again until the next one
    /// (`IrParams::sample_period_s`).
    ir_held: [u16; 8],
    /// Phase of the IR updates, s: they fall at `ir_phase_s + k * period`.
    ir_phase_s: f64,
    /// Wheel commands decided but not applied yet, oldest at `pending_head` (empty
    /// without latency): a ring of `round(latency_s / dt_s)` commands.
    pending: Vec<WheelCommand>,
    pending_head: usize,
}

/// Salt of the IR sampling phase's hash (the board's schedules use 1-3).
const IR_PHASE_SALT: u64 = 0x4952;

impl Agent {
    /// Robot `i`'s agent in a world seeded with `seed`, with room for `rab_cap`
    /// detections up front (so the buffers reach their high-water mark early: no
    /// allocation in the warm loop).
    /// `ir_period_s` is the IR sampling period (0 = every step) and
    /// `latency_steps` the steps between deciding a command and applying it.
    pub fn new(
        controller: BoxedController,
        seed: u64,
        i: usize,
        rab_cap: usize,
        ir_period_s: f64,
        latency_steps: usize,
    ) -> Self {
        Agent {
            controller,
            ir_rng: stream(seed, i, Stream::Ir),
            rab_rng: stream(seed, i, Stream::Rab),
            detections: Vec::with_capacity(rab_cap),
            board_frames: Vec::new(),
            readings: Vec::with_capacity(rab_cap),
            ir_held: [0; 8],
            ir_phase_s: ir_period_s * crate::hash::unit(seed, i, 0, IR_PHASE_SALT),
            pending: vec![WheelCommand::default(); latency_steps],
            pending_head: 0,
        }
    }

    /// Whether the IR readings update in the step starting at `t` (period `dt`):
    /// the first step, and every step whose interval `(t - dt, t]` holds an update
    /// instant `ir_phase_s + k * period`.
    fn ir_due(&self, period: f64, t: f64, dt: f64, step: u64) -> bool {
        if period <= 0.0 || step == 0 {
            return true;
        }
        let k = |x: f64| ((x - self.ir_phase_s) / period).floor();
        k(t) > k(t - dt)
    }

    /// The command to apply now, given the one just decided (itself without latency).
    fn delay(&mut self, decided: WheelCommand) -> WheelCommand {
        if self.pending.is_empty() {
            return decided;
        }
        let applied = std::mem::replace(&mut self.pending[self.pending_head], decided);
        self.pending_head = (self.pending_head + 1) % self.pending.len();
        applied
    }

    /// The range & bearing readings handed to the controller in the last step
    /// (after the wire).
    pub fn readings(&self) -> &[RabReading] {
        &self.readings
    }
}

thread_local! {
    /// Per-thread sensing buffers: what is near the robot being sensed. Kept per
    /// thread rather than per robot so memory does not grow with the swarm; their
    /// content never outlives one robot's sensing, so results do not depend on it.
    static SCRATCH: std::cell::RefCell<(IrScratch, RabScratch)> =
        std::cell::RefCell::new((IrScratch::with_capacity(32), RabScratch::with_capacity(128)));
}

/// Calls `f` with this thread's IR buffers: right after
/// [`SenseCtx::sense_and_decide`] said it gathered, what is near the robot it
/// sensed.
pub(super) fn with_ir_scratch<R>(f: impl FnOnce(&IrScratch) -> R) -> R {
    SCRATCH.with_borrow(|(ir, _)| f(ir))
}

/// What sensing reads: the sensor models and the world at the start of the step.
pub(super) struct SenseCtx<'a> {
    pub ir: &'a IrModel,
    pub rab: &'a RabMedium,
    pub walls: &'a Walls,
    pub bodies: &'a Bodies,
    pub poses: &'a [Pose],
    /// Control period, s.
    pub dt: f64,
    /// Simulated time at the start of the step, s.
    pub time_s: f64,
    /// Steps done before this one.
    pub step: u64,
    /// Per robot, what the e-puck2 wire does to readings and commands (`None`:
    /// nothing).
    pub wires: &'a [Option<Epuck2Wire>],
}

impl SenseCtx<'_> {
    /// Senses and decides for robot `i`; returns `(sin, cos)` of its heading
    /// (`sin_cos` if given: exactly those of its heading, computed before) and
    /// whether it read the IR sensors now (then this thread's IR buffers hold what
    /// is near the robot until the next sensing on this thread: [`with_ir_scratch`]).
    pub fn sense_and_decide(
        &self,
        i: usize,
        agent: &mut Agent,
        state: &mut RobotState,
        sin_cos: Option<(f64, f64)>,
    ) -> ((f64, f64), bool) {
        let pose = &self.poses[i];
        let sin_cos = sin_cos.unwrap_or_else(|| crate::math::sin_cos(pose.theta));
        let period = self.ir.sample_period_s();
        let ir_due = agent.ir_due(period, self.time_s, self.dt, self.step);
        let (mut ir_raw, sin_cos) = SCRATCH.with_borrow_mut(|(ir, rab)| {
            let raw = if ir_due {
                self.ir.sense_at(pose, sin_cos, i, self.walls, self.bodies, &mut agent.ir_rng, ir)
            } else {
                agent.ir_held
            };
            if self.rab.is_board() {
                self.rab.receive_board(
                    i,
                    self.time_s,
                    self.dt,
                    self.poses,
                    self.walls,
                    self.bodies,
                    &mut agent.rab_rng,
                    &mut agent.detections,
                    &mut agent.board_frames,
                    rab,
                );
            } else {
                self.rab.receive_with(
                    i,
                    self.poses,
                    self.walls,
                    self.bodies,
                    &mut agent.rab_rng,
                    &mut agent.detections,
                    rab,
                );
            }
            (raw, sin_cos)
        });
        agent.ir_held = ir_raw;
        agent.readings.clear();
        agent.readings.extend(agent.detections.iter().map(|d| d.reading));
        let wire = self.wires[i].as_ref();
        if let Some(w) = wire {
            w.readings(&mut ir_raw, &mut agent.readings);
        }
        let readings = Readings { dt_s: self.dt, ir_raw, rab: &agent.readings, self_id: i as RobotId };
        state.decision = agent.controller.step(&readings);
        if let Some(w) = wire {
            // the command as the robot applies it; the move and any re-plan use it
            state.decision.wheels = w.wheels(state.decision.wheels);
        }
        // the command the wheels get now (the one decided `latency_steps` ago)
        state.decision.wheels = agent.delay(state.decision.wheels);
        state.ir_raw = ir_raw;
        (sin_cos, ir_due)
    }
}
