//! Links to e-puck2 robots: byte pipes (TCP, serial, pseudo-terminals) and the
//! driver that runs a scenario's controllers on real robots over them
//! (`wallfollow robot`, issue #17 item 2).
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod driver;
pub mod transport;
