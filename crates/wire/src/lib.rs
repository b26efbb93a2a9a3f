//! Byte-exact codecs of the e-puck2's PC protocols and of the range & bearing
//! (e-RandB) board's I2C register file: what a program on a PC sends to a real
//! e-puck2 and what it gets back (issue #17, item 1).
//!
//! - [`wifi`]: the WiFi link (TCP port 1000, selector 15): the 21-byte command
//!   packet and a streaming decoder of the robot's replies (`0x01` image, `0x02`
//!   sensor packet, `0x03` empty), plus the robot-side command decoder.
//! - [`sercom`]: "advanced sercom v2" over Bluetooth or USB serial: chains of
//!   negated command bytes ended by `0x00`, each command's reply length, a decoder
//!   of a chain's concatenated replies, the robot-side chain parser and the start-up
//!   banner flush.
//! - [`sensors`] and [`actuators`]: the 103/104-byte sensor packet and the 19-byte
//!   actuator payload both links share.
//! - [`rab`]: the e-RandB board's registers (signed bearing, raw range and its
//!   calibration), decoder and encoder, and a [`rab::RegisterFile`] a simulated
//!   robot serves `0xA7` reads from.
//! - [`units`]: wheel speeds rad/s or m/s <-> steps/s, clamped to the firmware's
//!   limit.
//! - [`quantise`]: the round trip each reading and command takes over the wire,
//!   for a simulation that should see exactly what a linked controller sees.
//!
//! Every layout was checked against the primary sources named in each module's
//! doc comment (firmware and client source files, with the function). Multi-byte
//! integers on both PC links are little-endian; the R&B board's registers are
//! big-endian.
//!
//! The crate is `no_std`, does no I/O and knows no simulator types. Decoders never
//! allocate and never panic, whatever bytes they are given (property tests and a
//! cargo-fuzz target in `fuzz/`); the chain builder uses `alloc`.
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

extern crate alloc;

pub mod actuators;
pub mod quantise;
pub mod rab;
pub mod sensors;
pub mod sercom;
pub mod units;
pub mod wifi;

pub use actuators::Actuators;
pub use rab::{RabMessage, RangeCalibration, RegisterFile};
pub use sensors::SensorPacket;

/// Little-endian `u16` at `b[i..i + 2]`. Callers pass in-bounds offsets of
/// fixed-size arrays.
pub(crate) fn le_u16(b: &[u8], i: usize) -> u16 {
    u16::from_le_bytes([b[i], b[i + 1]])
}

/// Little-endian `i16` at `b[i..i + 2]`.
pub(crate) fn le_i16(b: &[u8], i: usize) -> i16 {
    i16::from_le_bytes([b[i], b[i + 1]])
}
