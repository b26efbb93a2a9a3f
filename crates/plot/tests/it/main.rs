//! The plot crate through its public API: every renderer returns a whole SVG
//! document or a PNG image of the size the picture asks for, the same bytes when
//! drawn twice, whatever the robots' names hold.
//! One integration-test binary for the crate.

mod render;
