//! Integration tests of wallfollow-link: the driver against scripted robots
//! (sercom on a pty, WiFi on loopback TCP), with and without faults.

mod driver;
mod mock;
