//! The replay's data: columns of integers (quantised values, some delta-coded),
//! byte-shuffled, concatenated, zlib-compressed and base64-encoded. The page's
//! decoder (web/decode.js) undoes each step; web/test/decode.test.js checks it
//! against the same rules.

use serde::Serialize;
use std::io::Write;

/// One column of the blob, as the page reads it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Column {
    /// Name (`x`, `theta`, `det_bearing`, ...).
    pub name: String,
    /// Element type: `u8`, `u16`, `i32` or `u32`.
    #[serde(rename = "type")]
    pub kind: &'static str,
    /// Elements.
    pub len: usize,
    /// Byte offset in the decompressed blob.
    pub offset: usize,
    /// Whether the values are differences from the previous element (the first
    /// from 0), to be summed (wrapping, in the element type).
    pub delta: bool,
}

/// Columns being packed.
#[derive(Debug, Default)]
pub struct Blob {
    bytes: Vec<u8>,
    /// The columns, in order.
    pub columns: Vec<Column>,
}

/// Bytes of an element type.
fn width(kind: &str) -> usize {
    match kind {
        "u8" => 1,
        "u16" => 2,
        _ => 4,
    }
}

impl Blob {
    /// Appends a column of little-endian elements of `width(kind)` bytes each,
    /// byte-shuffled: all first bytes, then all second bytes, ... (the high
    /// bytes of small numbers are alike, which the compressor exploits).
    fn push(&mut self, name: &str, kind: &'static str, delta: bool, le: &[u8]) {
        let w = width(kind);
        let len = le.len() / w;
        let offset = self.bytes.len();
        for plane in 0..w {
            self.bytes.extend(le.iter().skip(plane).step_by(w));
        }
        self.columns.push(Column { name: name.to_owned(), kind, len, offset, delta });
    }

    /// A column of bytes.
    pub fn u8s(&mut self, name: &str, v: &[u8]) {
        self.push(name, "u8", false, v);
    }

    /// A column of u16.
    pub fn u16s(&mut self, name: &str, v: &[u16]) {
        let le: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.push(name, "u16", false, &le);
    }

    /// A column of u16 stored as wrapping differences (angles on a circle of
    /// 65536 steps).
    pub fn u16s_delta(&mut self, name: &str, v: &[u16]) {
        let le: Vec<u8> = wrapping_deltas(v, u16::wrapping_sub).flat_map(u16::to_le_bytes).collect();
        self.push(name, "u16", true, &le);
    }

    /// A column of i32 stored as wrapping differences.
    pub fn i32s_delta(&mut self, name: &str, v: &[i32]) {
        let le: Vec<u8> = wrapping_deltas(v, i32::wrapping_sub).flat_map(i32::to_le_bytes).collect();
        self.push(name, "i32", true, &le);
    }

    /// A column of u32.
    pub fn u32s(&mut self, name: &str, v: &[u32]) {
        let le: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.push(name, "u32", false, &le);
    }

    /// Uncompressed bytes.
    pub fn raw_len(&self) -> usize {
        self.bytes.len()
    }

    /// The blob compressed (zlib, RFC 1950: the page's `DecompressionStream('deflate')`)
    /// and base64-encoded.
    pub fn encode(&self) -> String {
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
        // writing into memory cannot fail
        let _ = z.write_all(&self.bytes);
        let packed = z.finish().unwrap_or_default();
        base64(&packed)
    }
}

/// Each element minus the one before it (the first minus 0), by `sub`.
fn wrapping_deltas<T: Copy + Default>(v: &[T], sub: fn(T, T) -> T) -> impl Iterator<Item = T> + '_ {
    let mut prev = T::default();
    v.iter().map(move |&x| {
        let d = sub(x, prev);
        prev = x;
        d
    })
}

/// Standard base64 (RFC 4648, with padding), as the page's `atob` reads it.
pub fn base64(bytes: &[u8]) -> String {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// `v` rounded to a multiple of `step`, as an integer (saturating).
pub fn quantise(v: f64, step: f64) -> i32 {
    (v / step).round() as i32
}

/// An angle (rad) as a step of 65536 per turn, wrapped.
pub fn angle_u16(rad: f64) -> u16 {
    let turns = rad / std::f64::consts::TAU;
    ((turns - turns.floor()) * 65536.0).round() as u32 as u16
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (plain, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), enc);
        }
        assert_eq!(base64(&[0xff, 0xfe, 0x00]), "//4A");
    }

    #[test]
    fn columns_are_shuffled_and_delta_coded() {
        let mut b = Blob::default();
        b.u8s("a", &[1, 2]);
        b.u16s("b", &[0x0102, 0x0304]);
        b.i32s_delta("c", &[5, 3]);
        assert_eq!(b.columns[1].offset, 2);
        assert_eq!(b.columns[2].offset, 6);
        // u16 planes: low bytes, then high bytes
        assert_eq!(&b.bytes[2..6], &[0x02, 0x04, 0x01, 0x03]);
        // deltas 5, -2 = 0xfffffffe: planes of 4 bytes
        assert_eq!(&b.bytes[6..14], &[5, 0xfe, 0, 0xff, 0, 0xff, 0, 0xff]);
        assert_eq!(b.raw_len(), 14);
    }

    #[test]
    fn angles_wrap_onto_65536_steps() {
        assert_eq!(angle_u16(0.0), 0);
        assert_eq!(angle_u16(std::f64::consts::PI), 32768);
        assert_eq!(angle_u16(-std::f64::consts::FRAC_PI_2), 49152);
        assert_eq!(angle_u16(std::f64::consts::TAU), 0);
        assert_eq!(quantise(0.123456, 1e-5), 12346);
        assert_eq!(quantise(-0.000004, 1e-5), 0);
    }
}
