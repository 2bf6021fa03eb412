//! TOML-aware mutations, on lines: a value replaced by a hostile one (nan, inf, numbers past
//! i64, a string, an array, an inline table, a date, nesting past any limit), a key renamed,
//! dropped or written twice, a line moved under another table, a table header added or written
//! twice. Nesting goes to 10 000 levels, far past the parser's limit: deeper is only longer
//! (the parser's cost is linear in the size: 0.3 s for 3.2 MB of nesting).

use super::{odd_float, pick};
use lifelong::rng::Rng;

/// Values put in place of a key's value.
const VALUES: &[&str] = &[
    "nan",
    "+nan",
    "-nan",
    "inf",
    "+inf",
    "-inf",
    "1e309",
    "-1e309",
    "1e-400",
    "-0.0",
    "0",
    "0.0",
    "-1",
    "1",
    "2",
    "9223372036854775807",
    "9223372036854775808",
    "-9223372036854775809",
    "18446744073709551615",
    "0x7fffffffffffffff",
    "0o777",
    "0b1",
    "1_000",
    "\"\"",
    "\"x\"",
    "\"reactor2\"",
    "\"*\"",
    "\"\\u0000\"",
    "'''\nmultiple\nlines'''",
    "true",
    "false",
    "[]",
    "[1, \"a\"]",
    "[nan, inf]",
    "[[1], [2, 3]]",
    "{}",
    "{ a = 1 }",
    "1979-05-27T07:32:00Z",
    "1979-05-27",
    "07:32:00",
    "\"unterminated",
    "[1, 2",
];

/// Table headers inserted: the tables the decoders take, an array of tables, an unknown one.
const HEADERS: &[&str] = &[
    "[adapter]",
    "[adapter.gate]",
    "[adapter.probation]",
    "[adapter.refit]",
    "[probation]",
    "[gate]",
    "[[drift]]",
    "[[inputs]]",
    "[[outputs]]",
    "[excitation]",
    "[parameters]",
    "[noise]",
    "[unknown]",
    "[a.b.c.d]",
    "[\"quoted key\"]",
];

/// Applies one TOML-aware mutation to `data`.
pub fn mutate(rng: &mut Rng, data: &mut Vec<u8>) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    if lines.is_empty() {
        lines.push(String::new());
    }
    let assignments: Vec<usize> = (0..lines.len()).filter(|&i| assignment(&lines[i]).is_some()).collect();
    let n = lines.len();
    let any = |rng: &mut Rng| rng.integer_in(0, n as u64 - 1) as usize;
    match rng.integer_in(0, 9) {
        0..=2 if !assignments.is_empty() => {
            let i = *pick(rng, &assignments);
            let key = assignment(&lines[i]).map(|(k, _)| k.to_string()).unwrap_or_default();
            let value = if rng.uniform() < 0.8 { pick(rng, VALUES).to_string() } else { odd_float(rng) };
            lines[i] = format!("{key} = {value}");
        }
        3 if !assignments.is_empty() => {
            let i = *pick(rng, &assignments);
            if let Some((key, value)) = assignment(&lines[i]) {
                let renamed = match rng.integer_in(0, 2) {
                    0 => format!("{key}_"),
                    1 => key.to_uppercase(),
                    _ => format!("\"{key}\""),
                };
                lines[i] = format!("{renamed} = {value}");
            }
        }
        4 => {
            lines.remove(any(rng));
        }
        5 => {
            // The same key twice, or the same table twice: both are TOML errors.
            let i = any(rng);
            let copy = lines[i].clone();
            lines.insert(any(rng), copy);
        }
        6 => {
            // A line moved elsewhere lands in another table, or before the first one.
            let i = any(rng);
            let line = lines.remove(i);
            let j = rng.integer_in(0, lines.len() as u64) as usize;
            lines.insert(j, line);
        }
        7 => {
            let header = pick(rng, HEADERS).to_string();
            let j = rng.integer_in(0, n as u64) as usize;
            lines.insert(j, header);
        }
        8 if !assignments.is_empty() => {
            let i = *pick(rng, &assignments);
            let key = assignment(&lines[i]).map(|(k, _)| k.to_string()).unwrap_or_default();
            let depth = *pick(rng, &[2usize, 64, 128, 1000, 10_000]);
            lines[i] = if rng.uniform() < 0.5 {
                format!("{key} = {}1{}", "[".repeat(depth), "]".repeat(depth))
            } else {
                format!("{key} = {}1{}", "{ a = ".repeat(depth), " }".repeat(depth))
            };
        }
        _ => {
            // A dotted key into a table that may or may not exist.
            let j = rng.integer_in(0, n as u64) as usize;
            let value = pick(rng, VALUES);
            lines.insert(j, format!("adapter.{} = {value}", pick(rng, &["mu", "horizon", "gate", "x"])));
        }
    }
    let mut out = lines.join("\n");
    out.push('\n');
    *data = out.into_bytes();
}

/// The key and value of a `key = value` line.
fn assignment(line: &str) -> Option<(&str, &str)> {
    let trimmed = line.trim_start();
    if trimmed.starts_with('#') || trimmed.starts_with('[') {
        return None;
    }
    let (key, value) = line.split_once('=')?;
    Some((key.trim(), value.trim()))
}
