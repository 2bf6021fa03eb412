//! Byte-level mutations, blind to any format: flips, inserts of random bytes or of tokens that
//! mean something to one of the decoders, deletions, duplications, truncations, overwrites with
//! boundary integers (where a length or an offset sits in a binary format), and splices.

use super::pick;
use lifelong::rng::Rng;

/// Bytes with a meaning to some decoder: JSON's, TOML's and CSV's structure, quotes and escapes,
/// line ends, invalid UTF-8, the MCAP magic, and the bare non-finite tokens.
const TOKENS: &[&[u8]] = &[
    b"{",
    b"}",
    b"[",
    b"]",
    b"\"",
    b"'",
    b",",
    b":",
    b"=",
    b".",
    b"\\",
    b"\\u0000",
    b"\\ud800",
    b"\n",
    b"\r\n",
    b"\r",
    b"#",
    b"'''",
    b"\"\"\"",
    b"[[",
    b"]]",
    b"\xff",
    b"\xc3",
    b"\x00",
    b"\xef\xbb\xbf",
    b"\x89MCAP0\r\n",
    b"NaN",
    b"-Infinity",
    b"1e999",
    b"null",
    b"true",
    b"-",
    b"e",
    b"0",
];

/// Integers at the edges of the widths a binary format stores lengths and offsets in.
const BOUNDARIES: [u64; 10] =
    [0, 1, 0x7f, 0xff, 0xffff, 0x7fff_ffff, 0xffff_ffff, 1 << 32, i64::MAX as u64, u64::MAX];

/// Applies one byte-level mutation to `data`; `other` is a second input to splice from.
pub fn mutate(rng: &mut Rng, data: &mut Vec<u8>, other: &[u8]) {
    let len = data.len();
    let at = |rng: &mut Rng| rng.integer_in(0, len as u64) as usize;
    match rng.integer_in(0, 9) {
        0 if len > 0 => {
            let i = rng.integer_in(0, len as u64 - 1) as usize;
            data[i] ^= 1 << rng.integer_in(0, 7);
        }
        1 if len > 0 => {
            let i = rng.integer_in(0, len as u64 - 1) as usize;
            data[i] = rng.next_u64() as u8;
        }
        2 => {
            let i = at(rng);
            let n = rng.integer_in(1, 8) as usize;
            let bytes: Vec<u8> = (0..n).map(|_| rng.next_u64() as u8).collect();
            data.splice(i..i, bytes);
        }
        3 => {
            let i = at(rng);
            let token = *pick(rng, TOKENS);
            data.splice(i..i, token.iter().copied());
        }
        4 if len > 0 => {
            let (start, end) = range(rng, len);
            data.drain(start..end);
        }
        5 if len > 0 => {
            let (start, end) = range(rng, len);
            let copy = data[start..end].to_vec();
            let i = at(rng);
            data.splice(i..i, copy);
        }
        6 => data.truncate(at(rng)),
        7 if len > 0 => {
            let value = *pick(rng, &BOUNDARIES);
            let width = *pick(rng, &[1usize, 2, 4, 8]);
            let i = rng.integer_in(0, len as u64 - 1) as usize;
            let bytes = value.to_le_bytes();
            for (k, b) in bytes[..width].iter().enumerate() {
                if let Some(slot) = data.get_mut(i + k) {
                    *slot = *b;
                }
            }
        }
        8 => splice(rng, data, other),
        _ if len > 0 => {
            // Swap two ranges' first bytes: reorders without changing the length.
            let i = rng.integer_in(0, len as u64 - 1) as usize;
            let j = rng.integer_in(0, len as u64 - 1) as usize;
            data.swap(i, j);
        }
        _ => data.push(rng.next_u64() as u8),
    }
}

/// The head of `data` up to a random point followed by the tail of `other` from a random point.
pub fn splice(rng: &mut Rng, data: &mut Vec<u8>, other: &[u8]) {
    let cut = rng.integer_in(0, data.len() as u64) as usize;
    let from = rng.integer_in(0, other.len() as u64) as usize;
    data.truncate(cut);
    data.extend_from_slice(&other[from..]);
}

/// A short range (most often) or a long one inside `0..len`, `len` > 0.
fn range(rng: &mut Rng, len: usize) -> (usize, usize) {
    let start = rng.integer_in(0, len as u64 - 1) as usize;
    let longest = if rng.uniform() < 0.8 { 16 } else { len };
    let n = rng.integer_in(1, longest.min(len - start) as u64) as usize;
    (start, start + n)
}
