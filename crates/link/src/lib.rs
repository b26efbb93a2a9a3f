//! Links to e-puck2 robots: byte pipes (TCP, serial, pseudo-terminals), the
//! driver that runs a scenario's controllers on real robots over them
//! (`wallfollow robot`, issue #17 item 2), and a simulated e-puck2 that speaks the
//! real wire protocols (`wallfollow fake-epuck`, item 4).
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod driver;
pub mod fake;
pub mod status;
pub mod transport;
