//! Controllers of the paper "Wall-following Control of Multi-Robot Based on Moving
//! Target Tracking and Obstacle Avoidance": readings in, wheel speeds out.
//!
//! This crate knows nothing of the simulator. A controller receives a [`Readings`]
//! (raw IR proximity values and range & bearing detections, exactly what an e-puck
//! reports) and returns a [`Decision`] (wheel angular speeds plus what it was doing,
//! for logging). The same code drives a simulated robot or, later, a real e-puck2.
//!
//! It is `no_std` (it needs no allocator): math goes through [`libm`].
//!
//! Conventions (paper section 2): robot frame x forward, y left; angles in radians,
//! counter-clockwise positive, forward = 0. Distances in metres, wheel speeds in rad/s.
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod avoid;
pub mod braitenberg;
pub mod epuck;
pub mod follower;
pub mod ir_wall;
pub mod kinematics;
pub mod math;
pub mod path;
pub mod path_follower;
pub mod pursuit;
pub mod target_tracker;
pub mod wall_follow;

pub use avoid::AvoidParams;
pub use braitenberg::{Braitenberg, BraitenbergParams};
pub use follower::{FollowerParams, LostParams, MirrorFilter};
pub use ir_wall::{IrWallEstimate, IrWallParams};
pub use kinematics::OdomPose;
pub use path_follower::{PathFollower, PathParams};
pub use pursuit::{PursuitFollower, PursuitParams};
pub use target_tracker::{TargetTracker, TargetTrackerParams};
pub use wall_follow::{Side, WallFollow, WallFollowParams, WallSensing};

/// Number of IR proximity sensors on the e-puck (ps0 front-right ... ps7 front-left,
/// numbered clockwise seen from above).
pub const IR_COUNT: usize = 8;

/// Identifier a robot's range & bearing board puts in every message it sends. The
/// real e-RandB payload is 2 bytes (epuck.md), so a real swarm uses ids below 65536;
/// the simulator allows more for swarm-scale studies.
pub type RobotId = u32;

/// One message received by the range & bearing board, as the board reports it.
///
/// A message may have reached the receiver directly or after a reflection: the
/// board cannot tell (paper section 4.4), so neither can a controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RabReading {
    /// Bearing of the arriving signal in the receiver's frame, rad, CCW positive, forward 0.
    pub bearing_rad: f64,
    /// Range estimated from the received intensity, m (typical 0.02-0.8).
    pub range_m: f64,
    /// Sender id carried in the payload. A robot's own id marks its own signal
    /// returned by a surface: that is how the leader senses walls (paper section 4.2).
    pub sender: RobotId,
}

/// Everything a controller sees in one control period.
#[derive(Debug, Clone, Copy)]
pub struct Readings<'a> {
    /// Control period, s (typical 0.032).
    pub dt_s: f64,
    /// Raw IR proximity values ps0..ps7 as the robot reports them (0..4095, higher is closer).
    pub ir_raw: [u16; IR_COUNT],
    /// Range & bearing messages received this period, in the board's delivery order.
    pub rab: &'a [RabReading],
    /// This robot's own id.
    pub self_id: RobotId,
}

/// Wheel angular speeds, rad/s (positive drives the robot forward).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelCommand {
    /// Left wheel, rad/s.
    pub left_rad_s: f64,
    /// Right wheel, rad/s.
    pub right_rad_s: f64,
}

/// What a controller was doing in a control period (logged, shown in replays).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Mode {
    /// Following a wall with eq. (4)-(7).
    WallFollow,
    /// No wall return this period: holding the last command (wall follower).
    WallLost,
    /// Tracking the target with eq. (8)-(9).
    Tracking,
    /// Avoiding an obstacle seen by the IR sensors (Fig. 3).
    Avoiding,
    /// The target was not received: the follower's lost-target behaviour.
    TargetLost,
    /// Braitenberg obstacle avoidance (benchmark workload).
    Braitenberg,
    /// A mode of a controller written outside this crate, by the name it is logged
    /// under (lower case and underscores, like the others: `"docking"`). Names
    /// that a built-in mode logs are best avoided: the logs could not tell them apart.
    Custom(&'static str),
}

impl Mode {
    /// Stable lower-case name used in logs (a [`Mode::Custom`] mode's own name).
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::WallFollow => "wall_follow",
            Mode::WallLost => "wall_lost",
            Mode::Tracking => "tracking",
            Mode::Avoiding => "avoiding",
            Mode::TargetLost => "target_lost",
            Mode::Braitenberg => "braitenberg",
            Mode::Custom(name) => name,
        }
    }
}

/// A controller's output for one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// Wheel speeds to apply until the next period.
    pub wheels: WheelCommand,
    /// What the controller was doing.
    pub mode: Mode,
    /// Index into [`Readings::rab`] of the detection the controller steered toward
    /// (the wall return for a wall follower, the chosen target copy for a follower).
    pub steered_to: Option<usize>,
}

/// A robot controller: called once per control period.
pub trait Controller {
    /// Decide the wheel speeds from this period's readings.
    fn step(&mut self, readings: &Readings<'_>) -> Decision;
}

impl<C: Controller + ?Sized> Controller for &mut C {
    fn step(&mut self, readings: &Readings<'_>) -> Decision {
        (**self).step(readings)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mode_names_are_stable_and_custom_modes_keep_theirs() {
        let names = [
            (Mode::WallFollow, "wall_follow"),
            (Mode::WallLost, "wall_lost"),
            (Mode::Tracking, "tracking"),
            (Mode::Avoiding, "avoiding"),
            (Mode::TargetLost, "target_lost"),
            (Mode::Braitenberg, "braitenberg"),
            (Mode::Custom("docking"), "docking"),
        ];
        for (m, n) in names {
            assert_eq!(m.as_str(), n);
        }
        assert_ne!(Mode::Custom("a"), Mode::Custom("b"));
    }
}
