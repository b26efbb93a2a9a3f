//! The world of wallfollow: walls, e-puck bodies, exact kinematics (paper eq. (1)-(3)),
//! contacts, and sensor models (IR proximity, range & bearing with reflections).
//!
//! It knows nothing of files or plots: a [`WorldSpec`] and one controller per robot
//! go in, [`Simulation::step`] advances the world, and the ground truth (poses,
//! decisions, detections with provenance, contacts) can be read after every step.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod bodies;
pub mod geometry;
pub mod grid;
mod hash;
pub mod ir;
pub mod kinematics;
pub mod math;
pub mod normal;
pub mod rab;
pub mod simulation;
pub mod spec;
pub mod walls;

pub use geometry::{Disc, Pose, Segment, Vec2};
pub use rab::{Detection, Provenance};
pub use simulation::{
    BoxedController, Contact, MAX_LATENCY_STEPS, RobotState, SimError, Simulation, Wire, latency_steps,
};
pub use spec::{
    BoardParams, BodyParams, IrParams, RabParams, RabReception, RangeNoise, RobotSpec, WallSpec, WorldSpec,
};
pub use walls::{SegmentId, Walls};
