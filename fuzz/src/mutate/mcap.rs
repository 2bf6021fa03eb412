//! MCAP-aware mutations. A recording is the magic, then records of an opcode (1 byte), a
//! length (8 bytes, little-endian) and a body, then the magic again. The mutations walk the
//! records and change one: its length set to a boundary value, its opcode changed, the first
//! fields of its body (times, sizes, CRCs, string lengths) overwritten with boundary integers,
//! or the record dropped, doubled or swapped with another.

use super::pick;
use lifelong::rng::Rng;

/// The magic at both ends of a recording.
const MAGIC_LEN: usize = 8;
/// Opcode byte and length field.
const RECORD_HEADER: usize = 9;

/// Applies one MCAP-aware mutation to `data`; a byte string that is not records is left alone.
pub fn mutate(rng: &mut Rng, data: &mut Vec<u8>) {
    let records = records(data);
    if records.is_empty() {
        return;
    }
    let &(start, end) = pick(rng, &records);
    match rng.integer_in(0, 6) {
        0 | 1 => {
            let body = end - start - RECORD_HEADER;
            let length = *pick(
                rng,
                &[
                    0,
                    1,
                    (body as u64).saturating_sub(1),
                    body as u64 + 1,
                    u64::from(u32::MAX),
                    u64::MAX,
                    1 << 62,
                    body as u64 * 2,
                ],
            );
            data[start + 1..start + RECORD_HEADER].copy_from_slice(&length.to_le_bytes());
        }
        2 => {
            data[start] = *pick(rng, &[0u8, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x0c, 0x0f, 0xff])
        }
        3 if end - start > RECORD_HEADER => {
            // A field near the body's start: a time, a size, a CRC or a string's length.
            let body = end - start - RECORD_HEADER;
            let offset = start + RECORD_HEADER + rng.integer_in(0, (body.min(40) - 1) as u64) as usize;
            let value = *pick(rng, &[0u64, 1, 0xffff_ffff, u64::MAX, 1 << 40, 0x7fff_ffff]);
            let width = *pick(rng, &[2usize, 4, 8]);
            for (k, b) in value.to_le_bytes()[..width].iter().enumerate() {
                if let Some(slot) = data.get_mut(offset + k) {
                    *slot = *b;
                }
            }
        }
        4 => {
            data.drain(start..end);
        }
        5 => {
            let copy = data[start..end].to_vec();
            data.splice(end..end, copy);
        }
        _ => {
            let &(other_start, other_end) = pick(rng, &records);
            if other_start > end {
                let (a, b) = (data[start..end].to_vec(), data[other_start..other_end].to_vec());
                data.splice(other_start..other_end, a);
                data.splice(start..end, b);
            }
        }
    }
}

/// The spans of the records, as far as they can be walked.
fn records(data: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut at = MAGIC_LEN;
    while at + RECORD_HEADER <= data.len() {
        let mut length = [0u8; 8];
        length.copy_from_slice(&data[at + 1..at + RECORD_HEADER]);
        let end = usize::try_from(u64::from_le_bytes(length))
            .ok()
            .and_then(|l| (at + RECORD_HEADER).checked_add(l))
            .filter(|&e| e <= data.len());
        let Some(end) = end else { break };
        out.push((at, end));
        at = end;
    }
    out
}
