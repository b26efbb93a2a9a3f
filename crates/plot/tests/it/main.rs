//! The plot crate through its public API: every writer leaves exactly its output
//! file (no temporary file behind), an SVG document or a PNG image with the size the
//! picture asks for, and the same bytes when drawn twice.
//! One integration-test binary for the crate.

mod writers;
