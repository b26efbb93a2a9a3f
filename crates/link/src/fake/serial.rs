//! The Bluetooth / USB serial side of the fake: advanced sercom v2 on a pty's
//! master, as `run_asercom2` (e-puck2 firmware `src/epuck1x/Asercom2.c`) answers.
//!
//! The banner first; then chains, parsed with `wallfollow_wire::sercom::
//! ChainParser`, executed command by command in byte order, and the buffered
//! replies written after the chain's `0x00` (nothing for a chain without
//! replies). ASCII lines are skipped unanswered. The first sensor read of a chain
//! (`0xF8`, `0xB2`, `0xB1`, `0xAF`) is the chain's sensor request (lockstep: the
//! world advances one period for it); later reads in the chain see the same step.
//! Replies go out through the robot's [`RobotFaults`] (`--fault`).
//! Speeds set after the chain's sensor request (or in a chain without one) are,
//! at the chain's `0x00`, the robot's command for the period last answered
//! (lockstep: that period's step then moves the robot); speeds set before the
//! request are the previous period's.

use std::io::{Read, Write};
use std::sync::Arc;

use wallfollow_wire::sercom::{BANNER, ChainParser, Command, Event, RAB_I2C_ADDR, Reply};

use super::fault::{Input, RobotFaults};
use super::{BATTERY_RAW, Shared, World, steps_i16};
use crate::transport::Pty;

/// Serves robot `slot` on `pty` until the process ends.
pub(super) fn serve(shared: Arc<Shared>, slot: usize, mut pty: Pty, mut faults: RobotFaults) {
    if pty.master.write_all(BANNER).is_err() {
        return;
    }
    faults.attach(|| Ok(Box::new(pty.master.try_clone()?)));
    let mut parser = ChainParser::new();
    let mut reply = Vec::new();
    let mut sensed_in_chain = false;
    let mut speeds_in_chain = false;
    let mut buf = [0u8; 512];
    loop {
        if faults.input(&shared) == Input::Wait {
            // deaf: the input piles up in the tty's buffer
            std::thread::sleep(std::time::Duration::from_millis(5));
            continue;
        }
        let n = match pty.master.read(&mut buf) {
            Ok(0) => {
                // no slave open at the moment: wait for a client
                std::thread::sleep(std::time::Duration::from_millis(5));
                continue;
            }
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(_) => {
                std::thread::sleep(std::time::Duration::from_millis(5));
                continue;
            }
        };
        if faults.input(&shared) == Input::Discard {
            // the link is down: what was sent is lost, a chain cut short with it
            parser = ChainParser::new();
            reply.clear();
            sensed_in_chain = false;
            continue;
        }
        let mut input = &buf[..n];
        while let Some(ev) = parser.next_event(&mut input) {
            match ev {
                Event::Command(c) => {
                    if is_sensor_read(&c) && !sensed_in_chain {
                        // the request finishes the period of the speeds before it
                        speeds_in_chain = false;
                    }
                    speeds_in_chain |= sets_speeds(&c);
                    let r = execute(&shared, slot, c, &mut sensed_in_chain);
                    r.encode_into(&mut reply);
                }
                Event::End => {
                    let sensors = std::mem::take(&mut sensed_in_chain);
                    if std::mem::take(&mut speeds_in_chain) {
                        // the chain's speeds (and LEDs) are the period's command
                        let mut w = shared.lock();
                        shared.period_commanded(&mut w, slot);
                    }
                    if !reply.is_empty() {
                        if faults.send(&shared, &mut pty.master, &reply, sensors).is_err() {
                            return;
                        }
                        reply.clear();
                    }
                }
                Event::Unknown(_) | Event::AsciiLine => {
                    shared.lock().robots[slot].malformed += 1;
                }
            }
        }
    }
}

/// Whether `c` sets the wheel speeds.
fn sets_speeds(c: &Command) -> bool {
    matches!(c, Command::SetSpeed { .. }) || matches!(c, Command::SetAllActuators(a) if !a.sets_steps())
}

fn is_sensor_read(c: &Command) -> bool {
    matches!(c, Command::GetAllSensors | Command::GetProximity | Command::GetAmbient | Command::GetSteps)
}

/// Runs one command against the world and returns its reply.
fn execute(shared: &Shared, slot: usize, c: Command, sensed_in_chain: &mut bool) -> Reply {
    let mut w: std::sync::MutexGuard<'_, World> = if is_sensor_read(&c) && !*sensed_in_chain {
        *sensed_in_chain = true;
        shared.sensor_request(slot)
    } else {
        shared.lock()
    };
    match c {
        Command::SetSpeed { left, right } => {
            shared.command(&mut w, slot, "sercom:set_speed", left, right);
            Reply::Nothing
        }
        Command::SetAllActuators(a) => {
            shared.show(&mut w, slot, &a.rgb);
            if a.sets_steps() {
                shared.set_steps(&mut w, slot, a.left_steps_s, a.right_steps_s);
            } else {
                shared.command(&mut w, slot, "sercom:set_actuators", a.left_steps_s, a.right_steps_s);
            }
            Reply::Nothing
        }
        Command::SetSteps { left, right } => {
            shared.set_steps(&mut w, slot, left, right);
            Reply::Nothing
        }
        Command::GetSpeed => Reply::Speed(w.robots[slot].cmd),
        Command::GetAllSensors => Reply::AllSensors(shared.send_sensors(&mut w, slot, "sercom")),
        Command::GetProximity => Reply::Proximity(w.robots[slot].ir),
        Command::GetAmbient => Reply::Ambient([0; 8]),
        Command::GetSteps => Reply::Steps(steps_i16(w.robots[slot].steps)),
        Command::GetBattery => Reply::Battery(BATTERY_RAW),
        Command::GetTof => Reply::Tof(0),
        Command::GetMicrophones => Reply::Microphones([0; 4]),
        Command::GetButton => Reply::Button(0),
        Command::GetSdState => Reply::SdState(0),
        Command::SetProximityMode(m) => {
            // `run_asercom2` case 0x10: proximity_stop(), then restart fast (1) or
            // slow (2); the fake's IR is the simulator's either way
            w.robots[slot].proximity_mode = Some(m);
            Reply::Ack(0)
        }
        Command::SetMagnetometer(_) | Command::SetTof(_) => Reply::Ack(0),
        Command::SetRgb(rgb) => {
            shared.show(&mut w, slot, &rgb);
            Reply::Nothing
        }
        Command::I2cWrite { addr, reg, value } => {
            if addr == RAB_I2C_ADDR {
                w.robots[slot].rab.write(reg, value);
            }
            Reply::Nothing
        }
        Command::I2cRead { addr, reg } => {
            // no other I2C device answers: the firmware's read then returns 0
            Reply::I2c(if addr == RAB_I2C_ADDR { w.robots[slot].rab.read(reg) } else { 0 })
        }
    }
}
