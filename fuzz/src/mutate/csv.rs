//! CSV-aware mutations of a log: a cell replaced by a hostile one (NaN, inf, 1e309, empty, not
//! a number, a time that goes back), a row dropped, doubled or moved, a cell dropped or added, a
//! header name doubled or renamed, blank lines and carriage returns.

use super::{odd_float, pick};
use lifelong::rng::Rng;

/// Cells put in place of a value.
const CELLS: &[&str] = &[
    "",
    " ",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "infinity",
    "1e309",
    "-1e309",
    "1e-400",
    "-0",
    "0x10",
    "1,2",
    "abc",
    " 1 ",
    "+1",
    ".5",
    "5.",
    "1e",
    "18446744073709551616",
    "\"1\"",
    "0",
    "-1",
    "1e308",
    "\u{feff}1",
];

/// Applies one CSV-aware mutation to `data`.
pub fn mutate(rng: &mut Rng, data: &mut Vec<u8>) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    if lines.is_empty() {
        return;
    }
    let n = lines.len();
    let row = |rng: &mut Rng| rng.integer_in(0, n as u64 - 1) as usize;
    match rng.integer_in(0, 8) {
        0..=2 => {
            let i = row(rng);
            let mut cells: Vec<String> = lines[i].split(',').map(str::to_string).collect();
            let c = rng.integer_in(0, cells.len() as u64 - 1) as usize;
            cells[c] = match rng.integer_in(0, 3) {
                0 | 1 => pick(rng, CELLS).to_string(),
                2 => odd_float(rng),
                // The same column of another row: a time that repeats or goes back.
                _ => lines[row(rng)].split(',').nth(c).unwrap_or("").to_string(),
            };
            lines[i] = cells.join(",");
        }
        3 => {
            lines.remove(row(rng));
        }
        4 => {
            let copy = lines[row(rng)].clone();
            lines.insert(row(rng), copy);
        }
        5 => {
            let (i, j) = (row(rng), row(rng));
            lines.swap(i, j);
        }
        6 => {
            let i = row(rng);
            if rng.uniform() < 0.5 {
                if let Some((head, _)) = lines[i].rsplit_once(',') {
                    lines[i] = head.to_string();
                }
            } else {
                lines[i].push_str(",1");
            }
        }
        7 => {
            // The header: a name doubled, renamed, or emptied.
            let mut cells: Vec<String> = lines[0].split(',').map(str::to_string).collect();
            let c = rng.integer_in(0, cells.len() as u64 - 1) as usize;
            let d = rng.integer_in(0, cells.len() as u64 - 1) as usize;
            cells[c] = match rng.integer_in(0, 2) {
                0 => cells[d].clone(),
                1 => format!("{}x", cells[c]),
                _ => String::new(),
            };
            lines[0] = cells.join(",");
        }
        _ => {
            let i = rng.integer_in(0, n as u64) as usize;
            lines.insert(i, pick(rng, &["", "\r", ",,,,", " "]).to_string());
        }
    }
    let end = if rng.uniform() < 0.1 { "\r\n" } else { "\n" };
    let mut out = lines.join(end);
    out.push_str(end);
    *data = out.into_bytes();
}
