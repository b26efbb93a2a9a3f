//! Integration tests of wallfollow-link: the driver against scripted robots
//! (sercom on a pty, WiFi on loopback TCP), with and without faults; the fake
//! e-puck2's sercom chains over a pty, its WiFi server, and lockstep determinism.

mod common;
mod driver;
mod faults;
mod mock;
mod serial;
mod wifi;
