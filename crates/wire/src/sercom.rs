//! Advanced sercom v2, the binary protocol of the e-puck2 over Bluetooth (rfcomm)
//! or USB serial (e-puck2_main-processor `src/epuck1x/Asercom2.c`, `run_asercom2`).
//!
//! A command byte is the negated ASCII letter of the command (`switch ((int8_t)-c)`:
//! `-'D'` = `0xBC` set speed, `-'N'` = `0xB2` proximity, ...; the newer commands are
//! the negated numbers `0x8..=0x11`: `0xF8` all sensors ... `0xEF` ToF on/off).
//! Arguments follow their command byte; commands chain, and the chain ends with a
//! `0x00` byte (`do { switch ... ; get next command } while (c)`). The firmware
//! buffers every reply and sends them concatenated, no header, after the `0x00`
//! (`if (i != 0) e_send_uart1_char(buffer, i)`); a chain without replies gets
//! nothing. Unknown command bytes are "silently ignored" and take no arguments.
//! Everything is little-endian (the firmware's comment "binary mode (big endian)"
//! is wrong: it sends `n & 0xff` first).
//!
//! Per command, from the same function (letter, arguments -> reply):
//!
//! | byte | case | arguments | reply |
//! |---|---|---|---|
//! | `0xBC` | `'D'` set speed | left, right i16 | - |
//! | `0xBB` | `'E'` get speed | - | left, right i16 (4) |
//! | `0xB2` | `'N'` proximity | - | 8 x u16 calibrated (16) |
//! | `0xB1` | `'O'` ambient light | - | 8 x u16 (16) |
//! | `0xB0` | `'P'` set step counters | left, right i16 | - |
//! | `0xAF` | `'Q'` motor steps | - | left, right i16 (4) |
//! | `0x9E` | `'b'` battery | - | u16 raw (2) |
//! | `0xF8` | `0x8` all sensors | - | 103 ([`crate::SensorPacket`]) |
//! | `0xF7` | `0x9` all actuators | 19 ([`crate::Actuators`]) | - |
//! | `0xF6` | `0xA` RGB LEDs | 12 | - |
//! | `0xF5` | `0xB` button | - | 1 |
//! | `0xF4` | `0xC` microphones | - | 4 x u16 (8) |
//! | `0xF3` | `0xD` ToF | - | u16 mm (2) |
//! | `0xF2` | `0xE` SD state | - | 1 |
//! | `0xF1` | `0xF` magnetometer on/off | 1 | 1 (0 = success) |
//! | `0xF0` | `0x10` proximity mode 0 off, 1 fast, 2 slow | 1 | 1 (0 = success) |
//! | `0xEF` | `0x11` ToF on/off | 1 | 1 (0 = success) |
//! | `0xA9` | `'W'` I2C write | address, register, value | - |
//! | `0xA7` | `'Y'` I2C read | address, register | 1 |
//!
//! I2C addresses on this protocol are 8-bit: the firmware shifts them right by one
//! (`src/epuck1x/I2C/e_I2C_protocol.c`, `e_i2cp_read`: `read_reg(device_add>>1,
//! ...)`), so the range & bearing board (7-bit 0x20) is [`RAB_I2C_ADDR`] = `0x40`.
//!
//! At start-up the robot prints a text [`BANNER`] (`run_asercom2`,
//! `uart1_send_static_text("\f\aWELCOME to the SerCom protocol on e-Puck\r\n...")`)
//! that a client must discard: [`sync_chain`] and [`SyncScanner`] find the end of
//! it. There is no watchdog: the robot keeps its last speeds when the link drops.

use alloc::vec::Vec;

use crate::actuators::{ACTUATORS_LEN, Actuators};
use crate::sensors::{SERCOM_SENSORS_LEN, SensorPacket};
use crate::{le_i16, le_u16};

/// The range & bearing board's address as this protocol takes it (8-bit form of
/// the 7-bit 0x20).
pub const RAB_I2C_ADDR: u8 = 0x40;

/// Ends every chain.
pub const END: u8 = 0x00;

/// The start-up banner (`run_asercom2`), `\f\a` then two lines.
pub const BANNER: &[u8] =
    b"\x0c\x07WELCOME to the SerCom protocol on e-Puck\r\nthe EPFL education robot type \"H\" for help\r\n";

/// Command bytes (negated letters or numbers, see the module table).
pub mod op {
    /// `-'D'`: set speed.
    pub const SET_SPEED: u8 = 0xBC;
    /// `-'E'`: get speed.
    pub const GET_SPEED: u8 = 0xBB;
    /// `-'N'`: proximity.
    pub const GET_PROXIMITY: u8 = 0xB2;
    /// `-'O'`: ambient light.
    pub const GET_AMBIENT: u8 = 0xB1;
    /// `-'P'`: set the step counters.
    pub const SET_STEPS: u8 = 0xB0;
    /// `-'Q'`: motor steps.
    pub const GET_STEPS: u8 = 0xAF;
    /// `-'b'`: battery.
    pub const GET_BATTERY: u8 = 0x9E;
    /// `-0x8`: all sensors.
    pub const GET_ALL_SENSORS: u8 = 0xF8;
    /// `-0x9`: all actuators.
    pub const SET_ALL_ACTUATORS: u8 = 0xF7;
    /// `-0xA`: RGB LEDs.
    pub const SET_RGB: u8 = 0xF6;
    /// `-0xB`: button.
    pub const GET_BUTTON: u8 = 0xF5;
    /// `-0xC`: microphones.
    pub const GET_MICROPHONES: u8 = 0xF4;
    /// `-0xD`: time of flight.
    pub const GET_TOF: u8 = 0xF3;
    /// `-0xE`: SD card state.
    pub const GET_SD_STATE: u8 = 0xF2;
    /// `-0xF`: magnetometer on/off.
    pub const SET_MAGNETOMETER: u8 = 0xF1;
    /// `-0x10`: proximity sampling mode.
    pub const SET_PROXIMITY_MODE: u8 = 0xF0;
    /// `-0x11`: time of flight on/off.
    pub const SET_TOF: u8 = 0xEF;
    /// `-'W'`: I2C write.
    pub const I2C_WRITE: u8 = 0xA9;
    /// `-'Y'`: I2C read.
    pub const I2C_READ: u8 = 0xA7;
}

/// Proximity sampling (`0xF0`'s argument; `proximity_start(FAST_UPDATE)` /
/// `SLOW_UPDATE`). The firmware's R&B demos use slow sampling, which keeps the IR
/// pulses from drowning the board's signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProximityMode {
    /// 0: proximity sampling stopped.
    Off,
    /// 1: fast sampling (100 Hz).
    Fast,
    /// 2: slow sampling (20 Hz).
    Slow,
}

impl ProximityMode {
    /// The argument byte.
    pub fn byte(self) -> u8 {
        match self {
            Self::Off => 0,
            Self::Fast => 1,
            Self::Slow => 2,
        }
    }

    /// From the argument byte; the firmware stops sampling for any value but 1 and 2.
    pub fn from_byte(b: u8) -> Self {
        match b {
            1 => Self::Fast,
            2 => Self::Slow,
            _ => Self::Off,
        }
    }
}

/// One command of a chain, with its arguments.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// `0xBC`: wheel speeds, steps/s.
    SetSpeed {
        /// Left, steps/s.
        left: i16,
        /// Right, steps/s.
        right: i16,
    },
    /// `0xBB`: the last speeds set.
    GetSpeed,
    /// `0xB2`: calibrated proximity ps0..ps7.
    GetProximity,
    /// `0xB1`: ambient light ps0..ps7.
    GetAmbient,
    /// `0xB0`: set the step counters.
    SetSteps {
        /// Left counter.
        left: i16,
        /// Right counter.
        right: i16,
    },
    /// `0xAF`: the step counters.
    GetSteps,
    /// `0x9E`: battery, raw.
    GetBattery,
    /// `0xF8`: every sensor, 103 bytes.
    GetAllSensors,
    /// `0xF7`: every actuator, 19 bytes.
    SetAllActuators(Actuators),
    /// `0xF6`: RGB LEDs 2, 4, 6, 8.
    SetRgb([u8; 12]),
    /// `0xF5`: button state.
    GetButton,
    /// `0xF4`: microphone volumes.
    GetMicrophones,
    /// `0xF3`: time-of-flight distance.
    GetTof,
    /// `0xF2`: SD card state.
    GetSdState,
    /// `0xF1`: magnetometer on (true) or off.
    SetMagnetometer(bool),
    /// `0xF0`: proximity sampling mode.
    SetProximityMode(ProximityMode),
    /// `0xEF`: time-of-flight sensor on (true) or off.
    SetTof(bool),
    /// `0xA9`: write `value` into register `reg` of the I2C device at 8-bit `addr`.
    I2cWrite {
        /// 8-bit address (7-bit << 1).
        addr: u8,
        /// Register.
        reg: u8,
        /// Value.
        value: u8,
    },
    /// `0xA7`: read register `reg` of the I2C device at 8-bit `addr`.
    I2cRead {
        /// 8-bit address (7-bit << 1).
        addr: u8,
        /// Register.
        reg: u8,
    },
}

/// Length of the arguments after a command byte, or `None` for a byte the
/// firmware ignores (no arguments, no reply).
pub fn args_len(op: u8) -> Option<usize> {
    Some(match op {
        op::SET_SPEED | op::SET_STEPS => 4,
        op::SET_ALL_ACTUATORS => ACTUATORS_LEN,
        op::SET_RGB => 12,
        op::SET_MAGNETOMETER | op::SET_PROXIMITY_MODE | op::SET_TOF => 1,
        op::I2C_WRITE => 3,
        op::I2C_READ => 2,
        op::GET_SPEED
        | op::GET_PROXIMITY
        | op::GET_AMBIENT
        | op::GET_STEPS
        | op::GET_BATTERY
        | op::GET_ALL_SENSORS
        | op::GET_BUTTON
        | op::GET_MICROPHONES
        | op::GET_TOF
        | op::GET_SD_STATE => 0,
        _ => return None,
    })
}

impl Command {
    /// The command byte.
    pub fn op(&self) -> u8 {
        match self {
            Self::SetSpeed { .. } => op::SET_SPEED,
            Self::GetSpeed => op::GET_SPEED,
            Self::GetProximity => op::GET_PROXIMITY,
            Self::GetAmbient => op::GET_AMBIENT,
            Self::SetSteps { .. } => op::SET_STEPS,
            Self::GetSteps => op::GET_STEPS,
            Self::GetBattery => op::GET_BATTERY,
            Self::GetAllSensors => op::GET_ALL_SENSORS,
            Self::SetAllActuators(_) => op::SET_ALL_ACTUATORS,
            Self::SetRgb(_) => op::SET_RGB,
            Self::GetButton => op::GET_BUTTON,
            Self::GetMicrophones => op::GET_MICROPHONES,
            Self::GetTof => op::GET_TOF,
            Self::GetSdState => op::GET_SD_STATE,
            Self::SetMagnetometer(_) => op::SET_MAGNETOMETER,
            Self::SetProximityMode(_) => op::SET_PROXIMITY_MODE,
            Self::SetTof(_) => op::SET_TOF,
            Self::I2cWrite { .. } => op::I2C_WRITE,
            Self::I2cRead { .. } => op::I2C_READ,
        }
    }

    /// Bytes of the robot's reply to this command.
    pub fn reply_len(&self) -> usize {
        match self {
            Self::SetSpeed { .. }
            | Self::SetSteps { .. }
            | Self::SetAllActuators(_)
            | Self::SetRgb(_)
            | Self::I2cWrite { .. } => 0,
            Self::GetSpeed | Self::GetSteps => 4,
            Self::GetProximity | Self::GetAmbient => 16,
            Self::GetBattery | Self::GetTof => 2,
            Self::GetAllSensors => SERCOM_SENSORS_LEN,
            Self::GetMicrophones => 8,
            Self::GetButton
            | Self::GetSdState
            | Self::SetMagnetometer(_)
            | Self::SetProximityMode(_)
            | Self::SetTof(_)
            | Self::I2cRead { .. } => 1,
        }
    }

    /// Appends the command byte and its arguments.
    pub fn encode_into(&self, out: &mut Vec<u8>) {
        out.push(self.op());
        match *self {
            Self::SetSpeed { left, right } | Self::SetSteps { left, right } => {
                out.extend_from_slice(&left.to_le_bytes());
                out.extend_from_slice(&right.to_le_bytes());
            }
            Self::SetAllActuators(a) => out.extend_from_slice(&a.to_bytes()),
            Self::SetRgb(rgb) => out.extend_from_slice(&rgb),
            Self::SetMagnetometer(on) | Self::SetTof(on) => out.push(u8::from(on)),
            Self::SetProximityMode(m) => out.push(m.byte()),
            Self::I2cWrite { addr, reg, value } => out.extend_from_slice(&[addr, reg, value]),
            Self::I2cRead { addr, reg } => out.extend_from_slice(&[addr, reg]),
            _ => {}
        }
    }

    /// Rebuilds a command from its byte and exactly [`args_len`] argument bytes
    /// (the robot's side); `None` for an unknown byte or a wrong argument count.
    pub fn from_parts(op: u8, args: &[u8]) -> Option<Self> {
        if args_len(op)? != args.len() {
            return None;
        }
        let pair = || (le_i16(args, 0), le_i16(args, 2));
        Some(match op {
            op::SET_SPEED => {
                let (left, right) = pair();
                Self::SetSpeed { left, right }
            }
            op::SET_STEPS => {
                let (left, right) = pair();
                Self::SetSteps { left, right }
            }
            op::GET_SPEED => Self::GetSpeed,
            op::GET_PROXIMITY => Self::GetProximity,
            op::GET_AMBIENT => Self::GetAmbient,
            op::GET_STEPS => Self::GetSteps,
            op::GET_BATTERY => Self::GetBattery,
            op::GET_ALL_SENSORS => Self::GetAllSensors,
            op::SET_ALL_ACTUATORS => {
                let mut a = [0u8; ACTUATORS_LEN];
                a.copy_from_slice(args);
                Self::SetAllActuators(Actuators::from_bytes(&a))
            }
            op::SET_RGB => {
                let mut rgb = [0u8; 12];
                rgb.copy_from_slice(args);
                Self::SetRgb(rgb)
            }
            op::GET_BUTTON => Self::GetButton,
            op::GET_MICROPHONES => Self::GetMicrophones,
            op::GET_TOF => Self::GetTof,
            op::GET_SD_STATE => Self::GetSdState,
            // Asercom2.c: `if (rx_buff[0] == 1) mpu9250_magnetometer_setup()`.
            op::SET_MAGNETOMETER => Self::SetMagnetometer(args[0] == 1),
            op::SET_PROXIMITY_MODE => Self::SetProximityMode(ProximityMode::from_byte(args[0])),
            // Asercom2.c: `if (rx_buff[0] == 0) VL53L0X_stop(); else VL53L0X_start()`.
            op::SET_TOF => Self::SetTof(args[0] != 0),
            op::I2C_WRITE => Self::I2cWrite { addr: args[0], reg: args[1], value: args[2] },
            op::I2C_READ => Self::I2cRead { addr: args[0], reg: args[1] },
            _ => return None,
        })
    }

    /// Decodes this command's reply from exactly [`Command::reply_len`] bytes
    /// (`None` if the length is wrong).
    pub fn decode_reply(&self, b: &[u8]) -> Option<Reply> {
        if b.len() != self.reply_len() {
            return None;
        }
        let u16x8 = || {
            let mut v = [0u16; 8];
            for (k, x) in v.iter_mut().enumerate() {
                *x = le_u16(b, 2 * k);
            }
            v
        };
        Some(match self {
            Self::SetSpeed { .. }
            | Self::SetSteps { .. }
            | Self::SetAllActuators(_)
            | Self::SetRgb(_)
            | Self::I2cWrite { .. } => Reply::Nothing,
            Self::GetSpeed => Reply::Speed([le_i16(b, 0), le_i16(b, 2)]),
            Self::GetSteps => Reply::Steps([le_i16(b, 0), le_i16(b, 2)]),
            Self::GetProximity => Reply::Proximity(u16x8()),
            Self::GetAmbient => Reply::Ambient(u16x8()),
            Self::GetBattery => Reply::Battery(le_u16(b, 0)),
            Self::GetTof => Reply::Tof(le_u16(b, 0)),
            Self::GetAllSensors => Reply::AllSensors(SensorPacket::decode(b).ok()?),
            Self::GetMicrophones => {
                Reply::Microphones([le_u16(b, 0), le_u16(b, 2), le_u16(b, 4), le_u16(b, 6)])
            }
            Self::GetButton => Reply::Button(b[0]),
            Self::GetSdState => Reply::SdState(b[0]),
            Self::SetMagnetometer(_) | Self::SetProximityMode(_) | Self::SetTof(_) => Reply::Ack(b[0]),
            Self::I2cRead { .. } => Reply::I2c(b[0]),
        })
    }
}

/// A command's reply, decoded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reply {
    /// The command has no reply.
    Nothing,
    /// `0xBB`: speeds left, right, steps/s.
    Speed([i16; 2]),
    /// `0xAF`: step counters left, right.
    Steps([i16; 2]),
    /// `0xB2`: proximity ps0..ps7.
    Proximity([u16; 8]),
    /// `0xB1`: ambient ps0..ps7.
    Ambient([u16; 8]),
    /// `0x9E`: battery, raw.
    Battery(u16),
    /// `0xF3`: ToF, mm.
    Tof(u16),
    /// `0xF8`: every sensor.
    AllSensors(SensorPacket),
    /// `0xF4`: microphones.
    Microphones([u16; 4]),
    /// `0xF5`: button.
    Button(u8),
    /// `0xF2`: SD state.
    SdState(u8),
    /// `0xF1`/`0xF0`/`0xEF`: the firmware's status byte (0 = success).
    Ack(u8),
    /// `0xA7`: the register's value.
    I2c(u8),
}

impl Reply {
    /// Appends the reply's bytes as the robot sends them (a simulated robot's side).
    pub fn encode_into(&self, out: &mut Vec<u8>) {
        match self {
            Self::Nothing => {}
            Self::Speed(v) | Self::Steps(v) => {
                for x in v {
                    out.extend_from_slice(&x.to_le_bytes());
                }
            }
            Self::Proximity(v) | Self::Ambient(v) => {
                for x in v {
                    out.extend_from_slice(&x.to_le_bytes());
                }
            }
            Self::Microphones(v) => {
                for x in v {
                    out.extend_from_slice(&x.to_le_bytes());
                }
            }
            Self::Battery(x) | Self::Tof(x) => out.extend_from_slice(&x.to_le_bytes()),
            Self::AllSensors(p) => out.extend_from_slice(&p.encode_sercom()),
            Self::Button(x) | Self::SdState(x) | Self::Ack(x) | Self::I2c(x) => out.push(*x),
        }
    }
}

/// A chain's reply had the wrong length.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("chain reply of {got} bytes, expected {expected}")]
pub struct ReplyLengthError {
    /// What the chain's commands add up to.
    pub expected: usize,
    /// What was given.
    pub got: usize,
}

/// A chain of commands: encodes to the bytes to send (ending `0x00`) and decodes
/// the concatenated reply.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Chain {
    commands: Vec<Command>,
}

impl Chain {
    /// An empty chain.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends a command.
    pub fn push(&mut self, c: Command) -> &mut Self {
        self.commands.push(c);
        self
    }

    /// Appends a command (builder style).
    pub fn with(mut self, c: Command) -> Self {
        self.commands.push(c);
        self
    }

    /// The commands.
    pub fn commands(&self) -> &[Command] {
        &self.commands
    }

    /// The bytes to send: each command with its arguments, then `0x00`.
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.commands.len() * 3 + 1);
        for c in &self.commands {
            c.encode_into(&mut out);
        }
        out.push(END);
        out
    }

    /// Bytes of the whole reply.
    pub fn reply_len(&self) -> usize {
        self.commands.iter().map(Command::reply_len).sum()
    }

    /// Splits a whole reply (exactly [`Chain::reply_len`] bytes) into each
    /// command's reply, in order, without allocating.
    pub fn decode_reply<'c>(
        &'c self,
        reply: &'c [u8],
    ) -> Result<impl Iterator<Item = (Command, Reply)> + 'c, ReplyLengthError> {
        let expected = self.reply_len();
        if reply.len() != expected {
            return Err(ReplyLengthError { expected, got: reply.len() });
        }
        let mut at = 0;
        Ok(self.commands.iter().map(move |c| {
            let n = c.reply_len();
            let part = &reply[at..at + n];
            at += n;
            // The length is the command's own: decoding cannot fail.
            (*c, c.decode_reply(part).unwrap_or(Reply::Nothing))
        }))
    }
}

/// The chain whose reply marks the end of the banner and of any stale bytes:
/// set both speeds to 0 (which is also the safe state to start in) and read them
/// back twice. The reply is eight `0x00` bytes, which the banner (printable text,
/// `\f`, `\a`, `\r`, `\n`) never contains.
pub fn sync_chain() -> Chain {
    Chain::new().with(Command::SetSpeed { left: 0, right: 0 }).with(Command::GetSpeed).with(Command::GetSpeed)
}

/// Length of [`sync_chain`]'s reply, bytes.
pub const SYNC_REPLY_LEN: usize = 8;

/// Finds [`sync_chain`]'s reply in the byte stream: feed it what arrives after
/// sending the sync chain; it reports where the reply ended. Stale bytes before
/// it (banner, the tail of a reply a previous session did not read) are dropped.
/// A driver should first drain until the line is quiet, so that the eight zeros
/// cannot come from stale sensor data, and resend the sync chain if bytes keep
/// arriving after it.
#[derive(Debug, Clone, Copy, Default)]
pub struct SyncScanner {
    zeros: usize,
    /// Bytes discarded before the sync reply.
    pub discarded: u64,
}

impl SyncScanner {
    /// A scanner that has seen nothing.
    pub fn new() -> Self {
        Self::default()
    }

    /// Scans `chunk`; `Some(i)` when the sync reply ends at `chunk[i - 1]` (bytes
    /// from `i` on belong to later replies).
    pub fn feed(&mut self, chunk: &[u8]) -> Option<usize> {
        for (i, &b) in chunk.iter().enumerate() {
            if b == 0 {
                self.zeros += 1;
                if self.zeros == SYNC_REPLY_LEN {
                    self.zeros = 0;
                    return Some(i + 1);
                }
            } else {
                self.discarded += self.zeros as u64 + 1;
                self.zeros = 0;
            }
        }
        None
    }
}

/// What the robot's side makes of the bytes it receives ([`ChainParser`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event {
    /// A whole command with its arguments.
    Command(Command),
    /// A command byte the firmware does not know: ignored, no arguments.
    Unknown(u8),
    /// The `0x00` that ends a chain: the robot now sends the buffered replies.
    End,
    /// A line of the ASCII protocol (a first byte below 0x80), skipped to its
    /// `\r` or `\n`.
    AsciiLine,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ParseState {
    /// Between chains.
    Idle,
    /// Inside a chain, a command byte (or `0x00`) is due.
    InChain,
    /// Collecting `need` argument bytes of `op`.
    Args { op: u8, need: usize },
    /// Inside an ASCII line.
    Ascii,
}

/// The robot's side of advanced sercom: a streaming parser of chains, for a
/// simulated robot. It follows `run_asercom2`: between chains a `0x00` is
/// ignored, a byte with the top bit set starts a chain, any other byte starts an
/// ASCII line; inside a chain every non-zero byte is a command byte.
#[derive(Debug, Clone)]
pub struct ChainParser {
    state: ParseState,
    args: [u8; ACTUATORS_LEN],
    have: usize,
}

impl Default for ChainParser {
    fn default() -> Self {
        Self::new()
    }
}

impl ChainParser {
    /// A parser between chains.
    pub fn new() -> Self {
        Self { state: ParseState::Idle, args: [0; ACTUATORS_LEN], have: 0 }
    }

    /// Whether the parser is inside a chain or line.
    pub fn mid_chain(&self) -> bool {
        self.state != ParseState::Idle
    }

    fn start_op(&mut self, op: u8) -> Option<Event> {
        match args_len(op) {
            None => {
                self.state = ParseState::InChain;
                Some(Event::Unknown(op))
            }
            Some(0) => {
                self.state = ParseState::InChain;
                Command::from_parts(op, &[]).map(Event::Command)
            }
            Some(need) => {
                self.have = 0;
                self.state = ParseState::Args { op, need };
                None
            }
        }
    }

    /// Consumes bytes from `input` until one event is complete.
    pub fn next_event(&mut self, input: &mut &[u8]) -> Option<Event> {
        while let Some((&b, rest)) = input.split_first() {
            *input = rest;
            match self.state {
                ParseState::Idle => {
                    if b == END {
                        continue;
                    }
                    if b & 0x80 != 0 {
                        if let Some(e) = self.start_op(b) {
                            return Some(e);
                        }
                    } else if b != b'\r' && b != b'\n' {
                        self.state = ParseState::Ascii;
                    }
                }
                ParseState::InChain => {
                    if b == END {
                        self.state = ParseState::Idle;
                        return Some(Event::End);
                    }
                    if let Some(e) = self.start_op(b) {
                        return Some(e);
                    }
                }
                ParseState::Args { op, need } => {
                    self.args[self.have] = b;
                    self.have += 1;
                    if self.have == need {
                        self.state = ParseState::InChain;
                        if let Some(c) = Command::from_parts(op, &self.args[..need]) {
                            return Some(Event::Command(c));
                        }
                    }
                }
                ParseState::Ascii => {
                    if b == b'\r' || b == b'\n' {
                        self.state = ParseState::Idle;
                        return Some(Event::AsciiLine);
                    }
                }
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec;

    #[test]
    fn golden_chain_bytes() {
        let chain = Chain::new()
            .with(Command::SetSpeed { left: 800, right: -800 })
            .with(Command::GetProximity)
            .with(Command::GetSteps)
            .with(Command::I2cRead { addr: RAB_I2C_ADDR, reg: 0 })
            .with(Command::I2cWrite { addr: RAB_I2C_ADDR, reg: 12, value: 0 })
            .with(Command::SetProximityMode(ProximityMode::Slow))
            .with(Command::SetTof(false));
        assert_eq!(
            chain.encode(),
            vec![
                0xBC, 0x20, 0x03, 0xE0, 0xFC, 0xB2, 0xAF, 0xA7, 0x40, 0x00, 0xA9, 0x40, 12, 0, 0xF0, 2, 0xEF,
                0, 0x00
            ]
        );
        assert_eq!(chain.reply_len(), 16 + 4 + 1 + 1 + 1);
    }

    #[test]
    fn all_sensors_and_actuators_lengths() {
        let c =
            Chain::new().with(Command::GetAllSensors).with(Command::SetAllActuators(Actuators::speeds(1, 2)));
        let b = c.encode();
        assert_eq!(b.len(), 1 + 1 + 19 + 1);
        assert_eq!(&b[..4], &[0xF8, 0xF7, 0x00, 0x01]);
        assert_eq!(c.reply_len(), 103);
    }

    #[test]
    fn chain_reply_is_split_per_command() {
        let chain = Chain::new()
            .with(Command::GetSteps)
            .with(Command::SetSpeed { left: 0, right: 0 })
            .with(Command::I2cRead { addr: RAB_I2C_ADDR, reg: 3 })
            .with(Command::GetProximity);
        let mut reply = vec![0x20, 0x03, 0xE0, 0xFC, 0x8A];
        reply.extend((0..8u16).flat_map(|k| (100 * k).to_le_bytes()));
        let got: Vec<_> = chain.decode_reply(&reply).unwrap().map(|(_, r)| r).collect();
        assert_eq!(
            got,
            vec![
                Reply::Steps([800, -800]),
                Reply::Nothing,
                Reply::I2c(0x8A),
                Reply::Proximity([0, 100, 200, 300, 400, 500, 600, 700]),
            ]
        );
        assert_eq!(chain.decode_reply(&reply[1..]).err(), Some(ReplyLengthError { expected: 21, got: 20 }));
        // And the robot's side encodes the same bytes.
        let mut out = Vec::new();
        for r in &got {
            r.encode_into(&mut out);
        }
        assert_eq!(out, reply);
    }

    #[test]
    fn robot_side_parses_chains_split_anywhere() {
        let chain = Chain::new()
            .with(Command::GetAllSensors)
            .with(Command::I2cRead { addr: RAB_I2C_ADDR, reg: 0 })
            .with(Command::SetAllActuators(Actuators::speeds(-300, 300)));
        // A stray 0x00, an ASCII line, an unknown command, then the chain.
        let mut stream = vec![0x00];
        stream.extend_from_slice(b"H\r\n");
        stream.extend_from_slice(&[0x99, 0x00]);
        stream.extend(chain.encode());
        for split in 1..stream.len() {
            let mut p = ChainParser::new();
            let mut events = Vec::new();
            for part in [&stream[..split], &stream[split..]] {
                let mut input = part;
                while let Some(e) = p.next_event(&mut input) {
                    events.push(e);
                }
            }
            let mut want = vec![Event::AsciiLine, Event::Unknown(0x99), Event::End];
            want.extend(chain.commands().iter().map(|&c| Event::Command(c)));
            want.push(Event::End);
            assert_eq!(events, want, "split at {split}");
            assert!(!p.mid_chain());
        }
    }

    #[test]
    fn sync_scanner_skips_the_banner() {
        let mut stream = BANNER.to_vec();
        stream.extend([0u8; 8]);
        stream.push(0x42);
        let mut s = SyncScanner::new();
        assert_eq!(s.feed(&stream[..10]), None);
        assert_eq!(s.feed(&stream[10..]), Some(stream.len() - 10 - 1));
        assert_eq!(s.discarded, BANNER.len() as u64);
        assert!(!BANNER.contains(&0));
        assert_eq!(sync_chain().reply_len(), SYNC_REPLY_LEN);
        assert_eq!(sync_chain().encode(), vec![0xBC, 0, 0, 0, 0, 0xBB, 0xBB, 0x00]);
    }

    #[test]
    fn every_command_round_trips_through_the_parser() {
        let all = [
            Command::SetSpeed { left: -1, right: 1 },
            Command::GetSpeed,
            Command::GetProximity,
            Command::GetAmbient,
            Command::SetSteps { left: 5, right: -5 },
            Command::GetSteps,
            Command::GetBattery,
            Command::GetAllSensors,
            Command::SetAllActuators(Actuators::speeds(7, 8)),
            Command::SetRgb([9; 12]),
            Command::GetButton,
            Command::GetMicrophones,
            Command::GetTof,
            Command::GetSdState,
            Command::SetMagnetometer(true),
            Command::SetProximityMode(ProximityMode::Fast),
            Command::SetTof(true),
            Command::I2cWrite { addr: 0x40, reg: 13, value: 1 },
            Command::I2cRead { addr: 0x40, reg: 9 },
        ];
        for c in all {
            let mut b = Vec::new();
            c.encode_into(&mut b);
            assert_eq!(args_len(b[0]), Some(b.len() - 1));
            assert_eq!(Command::from_parts(b[0], &b[1..]), Some(c));
            let reply = vec![0u8; c.reply_len()];
            assert!(c.decode_reply(&reply).is_some());
            assert!(c.decode_reply(&[0u8; 200]).is_none());
        }
    }
}
