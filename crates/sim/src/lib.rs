//! The world of wallfollow: walls, e-puck bodies, exact kinematics, contacts, and
//! sensor models (IR proximity, range & bearing with reflections).
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod geometry;
pub mod spec;

pub use geometry::{Pose, Segment, Vec2};
pub use spec::{BodyParams, IrParams, RabParams, RangeNoise, RobotSpec, WallSpec, WorldSpec};
