//! Property tests of the wire codecs: no decoder panics on any bytes or chunking,
//! and every encoder's output decodes back to what was encoded.

mod rab;
mod sercom;
mod wifi;
