//! The WiFi side of the fake: a TCP server that behaves as the e-puck2's ESP32
//! firmware (see `../shared/guide/epuck.md`, "Checked in the firmware and client
//! sources", and `wallfollow_wire::wifi`).
//!
//! One client at a time, no handshake, nothing sent until the first 21-byte
//! `0x80` packet. Then, in real time, it **streams**: every [`STREAM_PERIOD`] it
//! applies the oldest queued command (dropping all but the newest when 5 or more
//! are queued, as the firmware does) and sends a reply for the last request bits:
//! `0x01` + image (black: the world has no camera), `0x02` + sensor packet, or
//! `0x03` if nothing was requested. In lockstep it answers each packet once
//! instead (a packet requesting sensors is that robot's sensor request). When the
//! client goes, the wheels keep their last speeds and the server waits for the
//! next client. Replies go out through the robot's [`RobotFaults`] (`--fault`);
//! while a `drop` is on, the client is closed and new ones are closed at once.

use std::collections::VecDeque;
use std::io::Read;
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use wallfollow_wire::wifi::{
    Command, CommandDecoder, HEADER_EMPTY, HEADER_IMAGE, HEADER_SENSORS, IMAGE_LEN, REQUEST_IMAGE,
    REQUEST_SENSORS,
};

use super::Shared;
use super::fault::{Input, RobotFaults};

/// Time between two streamed replies (the firmware's loop runs at roughly 50-90
/// Hz, limited by the ESP32-F407 UART).
pub const STREAM_PERIOD: Duration = Duration::from_millis(15);

/// Commands queued at which the firmware drops all but the newest.
pub const BACKLOG_DROP: usize = 5;

/// Serves robot `slot` on `listener` until the process ends.
pub(super) fn serve(shared: Arc<Shared>, slot: usize, listener: TcpListener, mut faults: RobotFaults) {
    for conn in listener.incoming() {
        let Ok(stream) = conn else { continue };
        if faults.link_down(&shared) {
            // refused: closed at once
            continue;
        }
        let _ = stream.set_nodelay(true);
        match stream.try_clone() {
            Ok(w) => faults.attach(move || Ok(Box::new(w))),
            Err(_) => continue,
        }
        if shared.lockstep {
            lockstep_client(&shared, slot, stream, &mut faults);
        } else {
            streaming_client(&shared, slot, stream, &mut faults);
        }
    }
}

/// Applies a command's actuators to the world: the LEDs, then the step counters
/// or the speeds (in lockstep the packet's speeds are the robot's command for the
/// period last answered; its request, if any, is the next period's).
fn apply(shared: &Shared, slot: usize, c: &Command) {
    let mut w = shared.lock();
    let a = c.actuators;
    shared.show(&mut w, slot, &a.rgb);
    if a.sets_steps() {
        shared.set_steps(&mut w, slot, a.left_steps_s, a.right_steps_s);
    } else {
        shared.command(&mut w, slot, "wifi", a.left_steps_s, a.right_steps_s);
        shared.period_commanded(&mut w, slot);
    }
}

/// The reply bytes for `request`, with the sensors as they are now (the caller
/// holds whatever lock the request needed).
fn reply(shared: &Shared, slot: usize, request: u8, lockstep: bool) -> Vec<u8> {
    let mut out = Vec::new();
    if request & REQUEST_IMAGE != 0 {
        out.push(HEADER_IMAGE);
        out.resize(1 + IMAGE_LEN, 0);
    }
    if request & REQUEST_SENSORS != 0 {
        let mut w = if lockstep { shared.sensor_request(slot) } else { shared.lock() };
        out.push(HEADER_SENSORS);
        out.extend_from_slice(&shared.send_sensors(&mut w, slot, "wifi").encode_wifi());
    }
    if request & (REQUEST_IMAGE | REQUEST_SENSORS) == 0 {
        out.push(HEADER_EMPTY);
    }
    out
}

fn count_malformed(shared: &Shared, slot: usize, dec: &mut CommandDecoder, seen: &mut u64) {
    if dec.malformed != *seen {
        shared.lock().robots[slot].malformed += dec.malformed - *seen;
        *seen = dec.malformed;
    }
}

fn lockstep_client(shared: &Shared, slot: usize, mut stream: TcpStream, faults: &mut RobotFaults) {
    let mut dec = CommandDecoder::new();
    let mut seen = 0;
    let mut buf = [0u8; 256];
    let _ = stream.set_read_timeout(Some(Duration::from_millis(20)));
    loop {
        match faults.input(shared) {
            Input::Discard => return,
            Input::Wait => {
                std::thread::sleep(Duration::from_millis(5));
                continue;
            }
            Input::Read => {}
        }
        let n = match stream.read(&mut buf) {
            Ok(0) => return,
            Ok(n) => n,
            Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {
                continue;
            }
            Err(_) => return,
        };
        let mut input = &buf[..n];
        while let Some(c) = dec.next_command(&mut input) {
            apply(shared, slot, &c);
            let r = reply(shared, slot, c.request, true);
            let sensors = c.request & REQUEST_SENSORS != 0;
            if faults.send(shared, &mut stream, &r, sensors).is_err() {
                return;
            }
        }
        count_malformed(shared, slot, &mut dec, &mut seen);
    }
}

fn streaming_client(shared: &Arc<Shared>, slot: usize, stream: TcpStream, faults: &mut RobotFaults) {
    let Ok(mut reader) = stream.try_clone() else { return };
    let mut writer = stream;
    let queue: Arc<Mutex<(VecDeque<Command>, bool)>> = Arc::new(Mutex::new((VecDeque::new(), false)));
    let q = Arc::clone(&queue);
    let sh = Arc::clone(shared);
    // `deaf`: the reader leaves the socket unread while this is set
    let deaf = Arc::new(AtomicBool::new(false));
    let d = Arc::clone(&deaf);
    let reader_thread = std::thread::spawn(move || {
        let mut dec = CommandDecoder::new();
        let mut seen = 0;
        let mut buf = [0u8; 1024];
        loop {
            if d.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(5));
                continue;
            }
            let n = match reader.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(n) => n,
            };
            let mut input = &buf[..n];
            let mut got = Vec::new();
            while let Some(c) = dec.next_command(&mut input) {
                got.push(c);
            }
            q.lock().unwrap_or_else(|p| p.into_inner()).0.extend(got);
            count_malformed(&sh, slot, &mut dec, &mut seen);
        }
        q.lock().unwrap_or_else(|p| p.into_inner()).1 = true;
    });
    let mut request: Option<u8> = None;
    loop {
        match faults.input(shared) {
            Input::Discard => break,
            input => deaf.store(input == Input::Wait, Ordering::Relaxed),
        }
        let (next, closed) = {
            let mut g = queue.lock().unwrap_or_else(|p| p.into_inner());
            if g.0.len() >= BACKLOG_DROP {
                let dropped = g.0.len() as u64 - 1;
                let keep = g.0.pop_back();
                g.0.clear();
                g.0.extend(keep);
                shared.lock().robots[slot].dropped += dropped;
            }
            (g.0.pop_front(), g.1)
        };
        if let Some(c) = next {
            apply(shared, slot, &c);
            request = Some(c.request);
        }
        if closed && request.is_none() {
            break;
        }
        if let Some(r) = request
            && (closed
                || faults
                    .send(shared, &mut writer, &reply(shared, slot, r, false), r & REQUEST_SENSORS != 0)
                    .is_err())
        {
            break;
        }
        std::thread::sleep(STREAM_PERIOD);
    }
    deaf.store(false, Ordering::Relaxed);
    let _ = writer.shutdown(std::net::Shutdown::Both);
    let _ = reader_thread.join();
}
