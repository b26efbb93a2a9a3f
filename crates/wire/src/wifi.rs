//! The e-puck2's WiFi link (selector 15): TCP, the robot is the server on port
//! 1000, one client at a time, no handshake.
//!
//! PC -> robot, 21 bytes ([`Command`]): `[0]` `0x80`; `[1]` request bits (bit0
//! image, bit1 sensors); `[2..=20]` the 19-byte actuator payload
//! ([`crate::Actuators`]: `[2]` settings, `[3-4]` left and `[5-6]` right speed i16
//! LE, `[7]` LEDs, `[8-19]` RGB, `[20]` sound), which the ESP32 forwards verbatim
//! as a `0xF7` command to the main processor.
//!
//! Robot -> PC: a header byte, then `0x01` + image (160 x 120 RGB565, 38400 bytes),
//! `0x02` + sensor packet (104 bytes, [`crate::SensorPacket`]), or `0x03` alone
//! (nothing requested). Older firmware streamed `0x03` bytes before the first
//! command: they decode as empty replies.
//!
//! Sources: gctronic `epuck_driver_cpp`, branch `e-puck2_wifi`,
//! `src/epuck2_driver_cpp.cpp` (`command[0] = 0x80`, `command[1]` "Sensors
//! enabled" = 2, "Camera and sensors enabled" = 3; `updateSensorsData`: `switch
//! (header)` with `0x01` camera, `0x02` sensors, `0x03` empty, `unsigned char
//! sensor[104]`, `robot_addr.sin_port = htons(1000)`) and `unifr_api_epuck`
//! `epuck/epuck_wifi.py` (`COMMAND_PACKET_SIZE = 21`, `SENSORS_PACKET_SIZE = 104`,
//! `IMAGE_PACKET_SIZE = 160 * 120 * 2`, `__receive_from_robot`). The robot-side
//! behaviour (streaming, backlog drop) is in `../shared/guide/epuck.md`, read from
//! the ESP32 code.
//!
//! The robot **streams** replies continuously once commanded, so a client must
//! read on its own thread and keep only the newest packet: [`ReplyDecoder`] is fed
//! whatever chunks the socket yields.

use crate::actuators::{ACTUATORS_LEN, Actuators};
use crate::sensors::{SensorPacket, WIFI_SENSORS_LEN};

/// The default TCP port of the robot's server.
pub const PORT: u16 = 1000;
/// Length of a command packet, bytes.
pub const COMMAND_LEN: usize = 2 + ACTUATORS_LEN;
/// First byte of every command packet.
pub const COMMAND_HEADER: u8 = 0x80;
/// Request bit: send an image.
pub const REQUEST_IMAGE: u8 = 0x01;
/// Request bit: send a sensor packet.
pub const REQUEST_SENSORS: u8 = 0x02;
/// Reply header: image follows.
pub const HEADER_IMAGE: u8 = 0x01;
/// Reply header: sensor packet follows.
pub const HEADER_SENSORS: u8 = 0x02;
/// Reply header: nothing follows.
pub const HEADER_EMPTY: u8 = 0x03;
/// Image width, pixels.
pub const IMAGE_WIDTH: usize = 160;
/// Image height, pixels.
pub const IMAGE_HEIGHT: usize = 120;
/// Image length, bytes (RGB565, 2 bytes a pixel).
pub const IMAGE_LEN: usize = IMAGE_WIDTH * IMAGE_HEIGHT * 2;

/// One PC -> robot command packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Command {
    /// Byte 1: [`REQUEST_IMAGE`] | [`REQUEST_SENSORS`].
    pub request: u8,
    /// Bytes 2..=20.
    pub actuators: Actuators,
}

impl Command {
    /// Request the sensor packet and drive at the given speeds, steps/s.
    pub fn sensors_and_speeds(left_steps_s: i16, right_steps_s: i16) -> Self {
        Self { request: REQUEST_SENSORS, actuators: Actuators::speeds(left_steps_s, right_steps_s) }
    }

    /// The 21 bytes on the wire.
    pub fn to_bytes(&self) -> [u8; COMMAND_LEN] {
        let mut b = [0u8; COMMAND_LEN];
        b[0] = COMMAND_HEADER;
        b[1] = self.request;
        b[2..].copy_from_slice(&self.actuators.to_bytes());
        b
    }

    /// Reads 21 bytes; `None` unless byte 0 is `0x80`.
    pub fn from_bytes(b: &[u8; COMMAND_LEN]) -> Option<Self> {
        if b[0] != COMMAND_HEADER {
            return None;
        }
        let mut a = [0u8; ACTUATORS_LEN];
        a.copy_from_slice(&b[2..]);
        Some(Self { request: b[1], actuators: Actuators::from_bytes(&a) })
    }
}

/// What the reply stream carried.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reply<'a> {
    /// A whole sensor packet.
    Sensors(SensorPacket),
    /// An empty reply (`0x03`).
    Empty,
    /// A piece of an image: `data` goes at byte `offset` of the 38400-byte image.
    /// The pieces of one image come in order and end with [`Reply::ImageEnd`].
    ImageChunk {
        /// Where `data` starts in the image, bytes.
        offset: usize,
        /// Bytes straight from the chunk fed.
        data: &'a [u8],
    },
    /// The image whose chunks were just given is complete.
    ImageEnd,
}

/// Counters of a decoder's stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stats {
    /// Whole sensor packets decoded.
    pub sensor_packets: u64,
    /// Whole images passed.
    pub images: u64,
    /// Empty replies.
    pub empty: u64,
    /// Runs of bytes that were no valid header (each run counts once).
    pub malformed: u64,
    /// Bytes skipped in those runs.
    pub garbage_bytes: u64,
    /// Packets cut short by [`ReplyDecoder::reset`] (the link dropped mid-packet).
    pub truncated: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Header,
    Sensors { have: usize },
    Image { have: usize },
}

/// Streaming decoder of the robot's replies: feed it any chunks (one byte, a
/// partial packet, several packets) and it yields each reply once complete.
///
/// A byte that is no valid header where a header is due is garbage: it is
/// skipped, counted, and decoding resumes at the next `0x01`/`0x02`/`0x03` byte.
/// The stream has no checksum, so garbage that happens to contain a header byte
/// decodes as a packet: the reader keeps only the newest packet anyway, and a
/// reconnect ([`ReplyDecoder::reset`]) starts clean. Alloc-free: holds one 104-byte
/// buffer; images are passed through in pieces, never buffered.
#[derive(Debug, Clone)]
pub struct ReplyDecoder {
    state: State,
    buf: [u8; WIFI_SENSORS_LEN],
    in_garbage: bool,
    stats: Stats,
}

impl Default for ReplyDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl ReplyDecoder {
    /// A decoder waiting for a header.
    pub fn new() -> Self {
        Self { state: State::Header, buf: [0; WIFI_SENSORS_LEN], in_garbage: false, stats: Stats::default() }
    }

    /// The counters so far.
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// Whether a packet is partly received.
    pub fn mid_packet(&self) -> bool {
        self.state != State::Header
    }

    /// Forget a partial packet (the link dropped or was reopened); counts it as
    /// truncated if there was one.
    pub fn reset(&mut self) {
        if self.mid_packet() {
            self.stats.truncated += 1;
        }
        self.state = State::Header;
        self.in_garbage = false;
    }

    /// The replies in `chunk`, in order (the iterator must be run to the end for
    /// the whole chunk to be consumed; dropping it early loses the rest).
    pub fn feed<'d, 'a>(&'d mut self, chunk: &'a [u8]) -> Replies<'d, 'a> {
        Replies { dec: self, input: chunk }
    }

    /// Consumes bytes from `input` until one reply is complete.
    fn next_reply<'a>(&mut self, input: &mut &'a [u8]) -> Option<Reply<'a>> {
        while let Some((&first, rest)) = input.split_first() {
            match self.state {
                State::Header => {
                    *input = rest;
                    match first {
                        HEADER_EMPTY => {
                            self.in_garbage = false;
                            self.stats.empty += 1;
                            return Some(Reply::Empty);
                        }
                        HEADER_SENSORS => {
                            self.in_garbage = false;
                            self.state = State::Sensors { have: 0 };
                        }
                        HEADER_IMAGE => {
                            self.in_garbage = false;
                            self.state = State::Image { have: 0 };
                        }
                        _ => {
                            if !self.in_garbage {
                                self.in_garbage = true;
                                self.stats.malformed += 1;
                            }
                            self.stats.garbage_bytes += 1;
                        }
                    }
                }
                State::Sensors { have } => {
                    let n = (WIFI_SENSORS_LEN - have).min(input.len());
                    self.buf[have..have + n].copy_from_slice(&input[..n]);
                    *input = &input[n..];
                    let have = have + n;
                    if have < WIFI_SENSORS_LEN {
                        self.state = State::Sensors { have };
                    } else {
                        self.state = State::Header;
                        self.stats.sensor_packets += 1;
                        // The buffer is exactly 104 bytes: decoding cannot fail.
                        if let Ok(p) = SensorPacket::decode(&self.buf) {
                            return Some(Reply::Sensors(p));
                        }
                    }
                }
                State::Image { have } => {
                    if have == IMAGE_LEN {
                        self.state = State::Header;
                        self.stats.images += 1;
                        return Some(Reply::ImageEnd);
                    }
                    let n = (IMAGE_LEN - have).min(input.len());
                    let (data, rest) = input.split_at(n);
                    *input = rest;
                    self.state = State::Image { have: have + n };
                    return Some(Reply::ImageChunk { offset: have, data });
                }
            }
        }
        // An image whose last byte came at the end of the chunk ends now.
        if self.state == (State::Image { have: IMAGE_LEN }) {
            self.state = State::Header;
            self.stats.images += 1;
            return Some(Reply::ImageEnd);
        }
        None
    }
}

/// Iterator over the replies of one chunk ([`ReplyDecoder::feed`]).
#[derive(Debug)]
pub struct Replies<'d, 'a> {
    dec: &'d mut ReplyDecoder,
    input: &'a [u8],
}

impl<'a> Iterator for Replies<'_, 'a> {
    type Item = Reply<'a>;
    fn next(&mut self) -> Option<Reply<'a>> {
        self.dec.next_reply(&mut self.input)
    }
}

/// The robot's side: a streaming decoder of 21-byte command packets, for a
/// simulated robot. Bytes before a `0x80` are skipped and counted.
#[derive(Debug, Clone, Default)]
pub struct CommandDecoder {
    buf: [u8; COMMAND_LEN],
    have: usize,
    in_garbage: bool,
    /// Runs of bytes skipped while looking for `0x80`.
    pub malformed: u64,
    /// Whole commands decoded.
    pub commands: u64,
}

impl CommandDecoder {
    /// A decoder waiting for `0x80`.
    pub fn new() -> Self {
        Self::default()
    }

    /// Consumes bytes from `input` until one command is complete.
    pub fn next_command(&mut self, input: &mut &[u8]) -> Option<Command> {
        while let Some((&b, rest)) = input.split_first() {
            *input = rest;
            if self.have == 0 && b != COMMAND_HEADER {
                if !self.in_garbage {
                    self.in_garbage = true;
                    self.malformed += 1;
                }
                continue;
            }
            self.in_garbage = false;
            self.buf[self.have] = b;
            self.have += 1;
            if self.have == COMMAND_LEN {
                self.have = 0;
                self.commands += 1;
                return Command::from_bytes(&self.buf);
            }
        }
        None
    }

    /// Whether a command is partly received.
    pub fn mid_packet(&self) -> bool {
        self.have != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuators::FLAG_CALIBRATE_PROX;

    #[test]
    fn golden_command_packet() {
        let mut c = Command::sensors_and_speeds(800, -800);
        c.actuators.flags = FLAG_CALIBRATE_PROX;
        c.actuators.leds = 0x10;
        c.actuators.rgb[0] = 100;
        c.actuators.rgb[11] = 50;
        c.actuators.sound = 0x08;
        assert_eq!(
            c.to_bytes(),
            [0x80, 0x02, 0x01, 0x20, 0x03, 0xE0, 0xFC, 0x10, 100, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 50, 0x08]
        );
        assert_eq!(Command::from_bytes(&c.to_bytes()), Some(c));
        let mut bad = c.to_bytes();
        bad[0] = 0x81;
        assert_eq!(Command::from_bytes(&bad), None);
    }

    fn sensor_stream(p: &SensorPacket) -> [u8; 105] {
        let mut s = [0u8; 105];
        s[0] = HEADER_SENSORS;
        s[1..].copy_from_slice(&p.encode_wifi());
        s
    }

    #[test]
    fn leading_empties_then_sensors_byte_by_byte() {
        let mut p = SensorPacket::default();
        p.prox[2] = 1234;
        p.steps = [-5, 7];
        let mut stream = [0u8; 108];
        stream[..3].copy_from_slice(&[3, 3, 3]);
        stream[3..].copy_from_slice(&sensor_stream(&p));
        let mut d = ReplyDecoder::new();
        let mut got = 0;
        let mut empties = 0;
        for b in stream.chunks(1) {
            for r in d.feed(b) {
                match r {
                    Reply::Sensors(q) => {
                        assert_eq!(q, p);
                        got += 1;
                    }
                    Reply::Empty => empties += 1,
                    other => panic!("{other:?}"),
                }
            }
        }
        assert_eq!((got, empties), (1, 3));
        assert_eq!(d.stats().malformed, 0);
        assert!(!d.mid_packet());
    }

    #[test]
    fn resynchronises_after_garbage_and_counts_truncation() {
        let p = SensorPacket { tof_mm: 99, ..SensorPacket::default() };
        let mut d = ReplyDecoder::new();
        let garbage = [0xFFu8, 0x55, 0x80];
        assert_eq!(d.feed(&garbage).count(), 0);
        let s = sensor_stream(&p);
        let r: alloc::vec::Vec<_> = d.feed(&s).collect();
        assert_eq!(r, [Reply::Sensors(p)]);
        assert_eq!(d.stats().malformed, 1);
        assert_eq!(d.stats().garbage_bytes, 3);
        // Half a packet, then the link drops.
        assert_eq!(d.feed(&s[..50]).count(), 0);
        d.reset();
        assert_eq!(d.stats().truncated, 1);
        assert_eq!(d.feed(&s).count(), 1);
        assert_eq!(d.stats().sensor_packets, 2);
    }

    #[test]
    fn image_passes_through_in_pieces() {
        let mut stream = alloc::vec![HEADER_IMAGE];
        stream.extend((0..IMAGE_LEN).map(|i| (i % 251) as u8));
        stream.push(HEADER_EMPTY);
        let mut d = ReplyDecoder::new();
        let mut image = alloc::vec![0u8; IMAGE_LEN];
        let mut ends = 0;
        let mut empties = 0;
        for chunk in stream.chunks(1000) {
            for r in d.feed(chunk) {
                match r {
                    Reply::ImageChunk { offset, data } => {
                        image[offset..offset + data.len()].copy_from_slice(data)
                    }
                    Reply::ImageEnd => ends += 1,
                    Reply::Empty => empties += 1,
                    Reply::Sensors(_) => panic!("no sensors sent"),
                }
            }
        }
        assert_eq!((ends, empties), (1, 1));
        assert_eq!(image[..], stream[1..=IMAGE_LEN]);
        assert_eq!(d.stats().images, 1);
    }

    #[test]
    fn robot_side_command_decoder() {
        let c = Command::sensors_and_speeds(-1, 1);
        let mut stream = alloc::vec![0x00, 0x12];
        stream.extend_from_slice(&c.to_bytes());
        stream.extend_from_slice(&c.to_bytes()[..10]);
        let mut d = CommandDecoder::new();
        let mut input = &stream[..];
        assert_eq!(d.next_command(&mut input), Some(c));
        assert_eq!(d.next_command(&mut input), None);
        assert!(d.mid_packet());
        assert_eq!((d.malformed, d.commands), (1, 1));
    }
}
