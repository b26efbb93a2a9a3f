//! Integration tests of the simulator: no tunnelling, mirror symmetry, determinism,
//! the paper's wall follower at corners, and the leader disturbed by a follower.

mod alloc;
mod common;
mod corners;
mod determinism;
mod external;
mod extreme;
mod leader;
mod symmetry;
mod timing;
mod tunnelling;
mod wire;
