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
use wallfollow_control::{RabReading, Readings, RobotId};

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
}

impl Agent {
    /// Robot `i`'s agent in a world seeded with `seed`, with room for `rab_cap`
    /// detections up front (so the buffers reach their high-water mark early: no
    /// allocation in the warm loop).
    pub fn new(controller: BoxedController, seed: u64, i: usize, rab_cap: usize) -> Self {
        Agent {
            controller,
            ir_rng: stream(seed, i, Stream::Ir),
            rab_rng: stream(seed, i, Stream::Rab),
            detections: Vec::with_capacity(rab_cap),
            board_frames: Vec::new(),
            readings: Vec::with_capacity(rab_cap),
        }
    }
}

thread_local! {
    /// Per-thread sensing buffers: what is near the robot being sensed. Kept per
    /// thread rather than per robot so memory does not grow with the swarm; their
    /// content never outlives one robot's sensing, so results do not depend on it.
    static SCRATCH: std::cell::RefCell<(IrScratch, RabScratch)> =
        std::cell::RefCell::new((IrScratch::with_capacity(32), RabScratch::with_capacity(128)));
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
    /// What the e-puck2 wire does to readings and commands (`None`: nothing).
    pub wire: Option<&'a Epuck2Wire>,
}

impl SenseCtx<'_> {
    /// Senses and decides for robot `i`; returns `(sin, cos)` of its heading.
    pub fn sense_and_decide(&self, i: usize, agent: &mut Agent, state: &mut RobotState) -> (f64, f64) {
        let pose = &self.poses[i];
        let (mut ir_raw, sin_cos) = SCRATCH.with_borrow_mut(|(ir, rab)| {
            let raw = self.ir.sense(pose, i, self.walls, self.bodies, &mut agent.ir_rng, ir);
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
            (raw, ir.heading_sin_cos())
        });
        agent.readings.clear();
        agent.readings.extend(agent.detections.iter().map(|d| d.reading));
        if let Some(w) = self.wire {
            w.readings(&mut ir_raw, &mut agent.readings);
        }
        let readings = Readings { dt_s: self.dt, ir_raw, rab: &agent.readings, self_id: i as RobotId };
        state.decision = agent.controller.step(&readings);
        if let Some(w) = self.wire {
            // the command as the robot applies it; the move and any re-plan use it
            state.decision.wheels = w.wheels(state.decision.wheels);
        }
        state.ir_raw = ir_raw;
        sin_cos
    }
}
