//! What a world is made of: the plain-data description a [`crate::Simulation`] is
//! built from. The experiment layer fills it from scenario files; the simulator
//! knows nothing of files.

use crate::geometry::{Pose, Vec2};
use wallfollow_control::epuck;

/// A wall: a polyline, closed (rooms, pillars) or open (thin free-standing walls).
#[derive(Debug, Clone, PartialEq)]
pub struct WallSpec {
    /// Vertices, m, world frame. At least two.
    pub points: Vec<Vec2>,
    /// Whether the last vertex joins the first.
    pub closed: bool,
}

/// The e-puck's body and drive (paper eq. (1)-(3)). Defaults from
/// [`wallfollow_control::epuck`], which names the sources.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyParams {
    /// Body radius, m (ARGoS: 0.035; Enki: 0.037).
    pub radius_m: f64,
    /// Wheel radius `R_w` of eq. (3), m (0.0205: 41 mm wheels).
    pub wheel_radius_m: f64,
    /// Axle length `l` of eq. (2), m (ARGoS, GCtronic: 0.053).
    pub axle_m: f64,
    /// Wheel speed limit, rad/s (e-puck1: 1000 steps/s at 1000 steps/rev = 6.283 rad/s).
    pub max_wheel_rad_s: f64,
}

impl Default for BodyParams {
    fn default() -> Self {
        BodyParams {
            radius_m: epuck::BODY_RADIUS_M,
            wheel_radius_m: epuck::WHEEL_RADIUS_M,
            axle_m: epuck::AXLE_M,
            max_wheel_rad_s: epuck::MAX_WHEEL_RAD_S,
        }
    }
}

/// One robot of the world.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSpec {
    /// Unique name (used in logs and errors).
    pub name: String,
    /// Initial pose.
    pub pose: Pose,
    /// Body and drive.
    pub body: BodyParams,
    /// Motor efficiency (left, right): the wheel turns at `gain * command` after the
    /// speed limit, so two robots given the same command drift apart (paper section 3).
    pub motor_gain: [f64; 2],
    /// Sensing-to-actuation latency, s: the wheel command decided from the readings
    /// of step `n` drives the wheels from step `n + round(latency_s / dt_s)` on
    /// (quantised to whole steps of the world; the robot stands still until its first
    /// command arrives). 0 (the default) applies each command in the step it is
    /// decided in. No published figure for the e-puck2 (docs/model.md, "Timing of
    /// the robot's loop").
    pub latency_s: f64,
}

/// The 8 IR proximity sensors (one model for all robots).
#[derive(Debug, Clone, PartialEq)]
pub struct IrParams {
    /// Sensor positions in the robot frame, m (default [`epuck::IR_POSITIONS_M`]).
    pub positions: [Vec2; 8],
    /// Sensor directions in the robot frame, rad CCW from forward (default
    /// [`epuck::IR_ANGLES_RAD`]).
    pub angles_rad: [f64; 8],
    /// Response table: (distance from the sensor m, raw value, noise sigma as a
    /// fraction of the value), increasing distances; linear interpolation, clamped at
    /// both ends (default [`epuck::IR_RESPONSE`]).
    pub table: Vec<(f64, f64, f64)>,
    /// Multiplier of the table's noise (0 = noiseless, 1 = the table's).
    pub noise_scale: f64,
    /// Angular offsets of each sensor's rays from its mounting direction, rad: the
    /// sensor reads the nearest obstacle any ray hits (Enki: three rays over
    /// +-15 degrees, epuck.md). Empty means one ray.
    pub ray_offsets_rad: Vec<f64>,
    /// Reflection factor of robot bodies relative to a white wall, in (0, 1]: a body at
    /// distance `d` reads as a wall at `d / factor` (Webots' reflection factor,
    /// `0.2 + 0.8 red (1 - 0.5 roughness)(1 - 0.5 occlusion)`, epuck.md). Default 0.5,
    /// an assumption: the e-puck's transparent shell and green boards are not a white
    /// wall.
    pub body_reflection: f64,
    /// Time between two updates of the readings, s; 0 (the default) = every control
    /// period. In between, a controller reads the last update (held), as the e-puck2
    /// firmware's `get_prox` returns the last published measurement. The e-puck2
    /// samples at 100 Hz, or at 20 Hz (`SLOW_UPDATE`, 0.05 s) when working with the
    /// range & bearing extension (e-puck2 main-processor firmware,
    /// `src/sensors/proximity.h` and `proximity.c`: a 160 Hz PWM, 8 cycles per
    /// update). Each robot's updates fall at its own phase (a hash of the seed and the
    /// robot).
    pub sample_period_s: f64,
}

impl Default for IrParams {
    fn default() -> Self {
        IrParams {
            // the e-puck's facts (Webots' E-puck.proto and E-puckDistanceSensor.proto)
            positions: epuck::IR_POSITIONS_M.map(|[x, y]| Vec2::new(x, y)),
            angles_rad: epuck::IR_ANGLES_RAD,
            table: epuck::IR_RESPONSE.iter().map(|p| (p.distance_m, p.raw, p.sigma_fraction)).collect(),
            noise_scale: 1.0,
            // Enki's three rays over +-15 degrees (epuck.md)
            ray_offsets_rad: epuck::IR_RAY_OFFSETS_RAD.to_vec(),
            body_reflection: 0.5,
            sample_period_s: 0.0,
        }
    }
}

/// How the range is estimated from received intensity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RangeNoise {
    /// The paper's law, intensity proportional to 1 / distance (section 4.2), with a
    /// multiplicative lognormal error of `sigma` (log units).
    Inverse {
        /// Standard deviation of `ln(range_est / range_true)`.
        sigma: f64,
    },
    /// ARGoS's measured e-puck model: received power lognormal with the (mu, sigma)
    /// measured on real boards at 0-80 cm, converted back with
    /// `range_cm = exp(9.06422 - 0.00565075 * power)` (epuck.md). Heavy-tailed.
    Measured,
}

/// How a receiver turns the copies of a message that reach it into readings
/// (docs/model.md, "Range and bearing").
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum RabReception {
    /// Every copy (direct, wall image, corner, body) is a separate, perfectly
    /// resolved detection every control period.
    #[default]
    Ideal,
    /// The e-RandB board: frames on each board's own schedule, the 12 receivers
    /// summing every copy of a frame, the firmware's bearing and range, collisions and
    /// the register file's queue (`rab/board.rs`).
    Board(BoardParams),
}

/// The e-RandB board model's parameters. Sources: argos3-epuck
/// `erab_firmware/e-RandB_firmware_parametric/` (cited per field); where a field
/// has no source, it says so.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardParams {
    /// Exponent `k` of each receiver's angular sensitivity `max(0, cos(delta))^k`,
    /// `delta` the angle between the arrival direction and the receiver's axis. No
    /// measured lobe is published; 0.5 is the lobe the firmware's range formula
    /// assumes (`IRReception.c` divides `peak^4` by `cos^2` of the offset, which is
    /// constant exactly when `peak ~ cos^(1/2)`). Swept in docs/model.md.
    pub lobe_exponent: f64,
    /// Emission period, s; 0 = the control period. The board sends one frame per
    /// write of register 14 (`I2CSlaveDrv.c` -> `WriteAllIrData`), i.e. once per
    /// loop of the robot's controller.
    pub emit_period_s: f64,
    /// Each robot's clock error: its emission period is `emit_period_s (1 + e)`,
    /// `e` uniform in `[-emit_drift, emit_drift]` per robot. No source (a software
    /// loop's rate error); 0.01.
    pub emit_drift: f64,
    /// Per-frame jitter of the emission time, uniform in `[0, emit_jitter_s)`, s.
    /// No source (the robot loop's timing); 0.001.
    pub emit_jitter_s: f64,
    /// Duration of one Manchester half-bit, s: Timer1 `PR1 = 4000` at `Tcy` = 50 ns
    /// (`PWMEmission.c`), 200 us.
    pub symbol_s: f64,
    /// Payload bits per frame (`DataLength.c`: default 16; 8, 16, 24 or 32).
    pub data_bits: u32,
    /// Decoded messages the board keeps for the robot; newer ones are dropped when
    /// full (`queue.h` `QUEUESIZEFINAL` = 10, `QueueInFinal`).
    pub queue_len: usize,
}

impl Default for BoardParams {
    fn default() -> Self {
        BoardParams {
            lobe_exponent: 0.5,
            emit_period_s: 0.0,
            emit_drift: 0.01,
            emit_jitter_s: 0.001,
            symbol_s: 200e-6,
            data_bits: 16,
            queue_len: 10,
        }
    }
}

impl BoardParams {
    /// A frame's duration, s: `2 (header 3 + data + CRC 4)` half-bits
    /// (`PWMEmission.h` `getFrameBits`): 9.2 ms for 16 data bits.
    pub fn frame_s(&self) -> f64 {
        (2 * (3 + self.data_bits + 4)) as f64 * self.symbol_s
    }
}

/// The range & bearing medium (e-RandB board; epuck.md, modeling.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RabParams {
    /// Whether robots emit and receive at all.
    pub enabled: bool,
    /// Whether reflected copies of other robots' messages (off walls and bodies) reach
    /// receivers: the source of the mirror target (paper section 4.4).
    pub reflections: bool,
    /// Whether a robot receives its own signal returned by walls and bodies: the
    /// leader's wall sensing (paper section 4.2). Independent of `reflections`, so
    /// mirror targets can be switched off without blinding the leader.
    pub own_returns: bool,
    /// Maximum path length a message travels, m (ARGoS: 0.8).
    pub range_m: f64,
    /// Fraction of intensity a wall reflects (0-1).
    pub wall_reflectivity: f64,
    /// Fraction of intensity a robot body reflects (0-1), before the convex-mirror spreading.
    pub body_reflectivity: f64,
    /// Bearing noise, standard deviation, rad (a few degrees, epuck.md).
    pub bearing_noise_rad: f64,
    /// Range-from-intensity model for messages from other robots.
    pub range_noise: RangeNoise,
    /// Standard deviation of `ln(range_est / range_true)` for a robot's own returns
    /// (wall sensing; strong signals at short range).
    pub own_range_sigma: f64,
    /// Probability that a message (direct or reflected copy) is lost.
    pub loss_probability: f64,
    /// Most messages delivered per receiver per control period; the rest are dropped
    /// at random (0 = no cap; the real board delivers about 5, epuck.md).
    pub max_messages: usize,
    /// How copies become readings (default [`RabReception::Ideal`]).
    pub reception: RabReception,
}

impl Default for RabParams {
    fn default() -> Self {
        RabParams {
            enabled: true,
            reflections: true,
            own_returns: true,
            range_m: 0.8,
            wall_reflectivity: 0.7,
            body_reflectivity: 0.7,
            bearing_noise_rad: 2.0f64.to_radians(),
            range_noise: RangeNoise::Inverse { sigma: 0.3 },
            own_range_sigma: 0.03,
            loss_probability: 0.05,
            max_messages: 0,
            reception: RabReception::Ideal,
        }
    }
}

/// A whole world: arena, robots, sensors, media, time step and seed.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldSpec {
    /// Walls.
    pub walls: Vec<WallSpec>,
    /// Robots, in a fixed order (their index is their R&B id).
    pub robots: Vec<RobotSpec>,
    /// Control period and integration step, s (Webots' e-puck default: 0.032).
    pub dt_s: f64,
    /// Master seed; each noise source draws from its own stream derived from it.
    pub seed: u64,
    /// IR proximity sensors.
    pub ir: IrParams,
    /// Range & bearing medium.
    pub rab: RabParams,
}
