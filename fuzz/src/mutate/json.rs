//! JSON-aware mutations. On a document that still parses: an edit of one node found by its path
//! (a number made NaN, 1e309, -0, a huge integer or a string; a key dropped, renamed or added;
//! an array shortened, emptied or lengthened; a value replaced by another node of the same
//! document, so that types are confused with values that are valid elsewhere). On the text,
//! parsing or not: a number token replaced, a key duplicated, a value nested deeper.

use super::{odd_float, pick};
use lifelong::rng::Rng;
use serde_json::{Map, Value};

/// Literals put in place of a number: the non-finite tokens that the decoders read as missing,
/// numbers past f64 and u64, negative zero, and values of other types.
const NUMBER_LITERALS: &[&str] = &[
    "NaN",
    "Infinity",
    "-Infinity",
    "1e309",
    "-1e309",
    "1e-400",
    "-0",
    "-0.0",
    "0",
    "-1",
    "1.5",
    "18446744073709551615",
    "18446744073709551616",
    "-9223372036854775809",
    "4294967296",
    "65536",
    "123456789012345678901234567890",
    "1e18446744073709551616",
    "0.1e-99999999999",
    "00",
    "1.",
    ".5",
    "+1",
    "\"1\"",
    "\"NaN\"",
    "null",
    "true",
    "[]",
    "{}",
    "[1]",
];

/// Applies one JSON-aware mutation to `data`.
pub fn mutate(rng: &mut Rng, data: &mut Vec<u8>) {
    let roll = rng.uniform();
    if roll < 0.55 {
        if let Ok(mut value) = serde_json::from_slice::<Value>(data) {
            edit_node(rng, &mut value);
            if let Ok(text) = serde_json::to_vec(&value) {
                *data = text;
                return;
            }
        }
    }
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let edited = if roll < 0.8 {
        replace_number(rng, text)
    } else if roll < 0.9 {
        duplicate_key(rng, text)
    } else {
        nest_deeper(rng, text)
    };
    if let Some(edited) = edited {
        *data = edited.into_bytes();
    }
}

/// A step from a node to one of its children.
#[derive(Debug, Clone)]
enum Step {
    Key(String),
    Index(usize),
}

/// The path of every node of `value`, the root's (empty) first.
fn paths(value: &Value) -> Vec<Vec<Step>> {
    let mut out = Vec::new();
    let mut stack = vec![(Vec::new(), value)];
    while let Some((path, node)) = stack.pop() {
        match node {
            Value::Object(map) => {
                for (k, v) in map {
                    let mut p = path.clone();
                    p.push(Step::Key(k.clone()));
                    stack.push((p, v));
                }
            }
            Value::Array(items) => {
                for (i, v) in items.iter().enumerate() {
                    let mut p = path.clone();
                    p.push(Step::Index(i));
                    stack.push((p, v));
                }
            }
            _ => {}
        }
        out.push(path);
    }
    out
}

fn node_mut<'a>(value: &'a mut Value, path: &[Step]) -> Option<&'a mut Value> {
    path.iter().try_fold(value, |node, step| match step {
        Step::Key(k) => node.get_mut(k.as_str()),
        Step::Index(i) => node.get_mut(*i),
    })
}

fn node<'a>(value: &'a Value, path: &[Step]) -> Option<&'a Value> {
    path.iter().try_fold(value, |node, step| match step {
        Step::Key(k) => node.get(k.as_str()),
        Step::Index(i) => node.get(*i),
    })
}

/// Edits one node of `value`, drawn uniformly among all nodes.
fn edit_node(rng: &mut Rng, value: &mut Value) {
    let all = paths(value);
    let path = pick(rng, &all).clone();
    // Another node of the document, to graft in place of this one.
    let donor_path: &Vec<Step> = pick(rng, &all);
    let donor = node(value, donor_path).cloned().unwrap_or(Value::Null);
    let Some(target) = node_mut(value, &path) else { return };
    if rng.uniform() < 0.15 {
        *target = donor;
        return;
    }
    match target {
        Value::Object(map) => edit_object(rng, map),
        Value::Array(items) => edit_array(rng, items),
        Value::Number(n) => {
            let x = n.as_f64().unwrap_or(0.0);
            *target = match rng.integer_in(0, 5) {
                0 => Value::from(-x),
                1 => Value::from(x * 1e300),
                2 => Value::from(x + 0.5),
                3 => Value::from(u64::MAX),
                4 => Value::from(i64::MIN),
                _ => other_type(rng),
            };
        }
        Value::String(s) => {
            *target = match rng.integer_in(0, 4) {
                0 => Value::from(""),
                1 => Value::from(format!("{s}{s}")),
                2 => Value::from(s.to_uppercase()),
                3 => Value::from("\u{0}\u{feff}é\u{10ffff}"),
                _ => other_type(rng),
            };
        }
        Value::Bool(b) => *target = if rng.uniform() < 0.5 { Value::Bool(!*b) } else { other_type(rng) },
        Value::Null => *target = other_type(rng),
    }
}

fn edit_object(rng: &mut Rng, map: &mut Map<String, Value>) {
    let keys: Vec<String> = map.keys().cloned().collect();
    match rng.integer_in(0, 3) {
        0 if !keys.is_empty() => {
            map.remove(pick(rng, &keys));
        }
        1 if !keys.is_empty() => {
            let key = pick(rng, &keys).clone();
            if let Some(v) = map.remove(&key) {
                map.insert(format!("{key}_"), v);
            }
        }
        2 => map.clear(),
        _ => {
            map.insert("unexpected".into(), Value::from(1));
        }
    }
}

fn edit_array(rng: &mut Rng, items: &mut Vec<Value>) {
    match rng.integer_in(0, 5) {
        0 => {
            items.pop();
        }
        1 => items.clear(),
        2 if !items.is_empty() => {
            let i = rng.integer_in(0, items.len() as u64 - 1) as usize;
            items.remove(i);
        }
        3 if !items.is_empty() => {
            let i = rng.integer_in(0, items.len() as u64 - 1) as usize;
            let copy = items[i].clone();
            items.push(copy);
        }
        4 if !items.is_empty() => {
            // Far longer: what a dimension check must refuse before it costs anything.
            let n = *pick(rng, &[2usize, 10, 1000]);
            let copy = items.clone();
            for _ in 1..n {
                items.extend(copy.iter().cloned());
            }
        }
        _ => items.truncate(1),
    }
}

fn other_type(rng: &mut Rng) -> Value {
    match rng.integer_in(0, 6) {
        0 => Value::Null,
        1 => Value::Bool(true),
        2 => Value::from("x"),
        3 => Value::Array(vec![]),
        4 => Value::Object(Map::new()),
        5 => Value::from(-1),
        _ => Value::from("a".repeat(10_000)),
    }
}

/// Spans of number tokens outside string literals.
fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let (mut i, mut in_string) = (0, false);
    while i < bytes.len() {
        let b = bytes[i];
        if in_string {
            match b {
                b'\\' => i += 1,
                b'"' => in_string = false,
                _ => {}
            }
            i += 1;
            continue;
        }
        if b == b'"' {
            in_string = true;
            i += 1;
        } else if b == b'-' || b.is_ascii_digit() {
            let start = i;
            while i < bytes.len() && matches!(bytes[i], b'-' | b'+' | b'.' | b'e' | b'E' | b'0'..=b'9') {
                i += 1;
            }
            spans.push((start, i));
        } else {
            i += 1;
        }
    }
    spans
}

/// `text` with one number token replaced by a hostile literal or an odd float.
fn replace_number(rng: &mut Rng, text: &str) -> Option<String> {
    let spans = number_spans(text);
    if spans.is_empty() {
        return None;
    }
    let (start, end) = *pick(rng, &spans);
    let literal = if rng.uniform() < 0.75 { pick(rng, NUMBER_LITERALS).to_string() } else { odd_float(rng) };
    Some(format!("{}{literal}{}", &text[..start], &text[end..]))
}

/// The end of the JSON value that starts at `start` (after any whitespace): the position after
/// its last byte, or the text's end if it does not end.
fn value_end(text: &str, start: usize) -> usize {
    let bytes = text.as_bytes();
    let (mut i, mut depth, mut in_string) = (start, 0i64, false);
    while i < bytes.len() {
        let b = bytes[i];
        if in_string {
            match b {
                b'\\' => i += 1,
                b'"' => {
                    in_string = false;
                    if depth == 0 {
                        return i + 1;
                    }
                }
                _ => {}
            }
        } else {
            match b {
                b'"' => in_string = true,
                b'{' | b'[' => depth += 1,
                b'}' | b']' if depth == 0 => return i,
                b'}' | b']' => {
                    depth -= 1;
                    if depth == 0 {
                        return i + 1;
                    }
                }
                b',' if depth == 0 => return i,
                _ => {}
            }
        }
        i += 1;
    }
    bytes.len()
}

/// `text` with one `"key": value` member written twice in its object (serde takes the last, or
/// refuses a duplicate field).
fn duplicate_key(rng: &mut Rng, text: &str) -> Option<String> {
    let bytes = text.as_bytes();
    // A member starts at a quote right after `{` or `,` (serde_json writes no whitespace).
    let starts: Vec<usize> =
        (1..bytes.len()).filter(|&i| bytes[i] == b'"' && matches!(bytes[i - 1], b'{' | b',')).collect();
    if starts.is_empty() {
        return None;
    }
    let start = *pick(rng, &starts);
    let key_end = value_end(text, start);
    if bytes.get(key_end) != Some(&b':') {
        return None;
    }
    let end = value_end(text, key_end + 1);
    let member = &text[start..end];
    Some(format!("{},{member}{}", &text[..end], &text[end..]))
}

/// `text` with one number token wrapped in arrays, from a few levels to far past any recursion
/// limit.
fn nest_deeper(rng: &mut Rng, text: &str) -> Option<String> {
    let spans = number_spans(text);
    if spans.is_empty() {
        return None;
    }
    let (start, end) = *pick(rng, &spans);
    let depth = *pick(rng, &[2usize, 64, 127, 128, 129, 1000, 100_000]);
    let (open, close) = if rng.uniform() < 0.5 { ("[", "]") } else { ("{\"a\":", "}") };
    Some(format!(
        "{}{}{}{}{}",
        &text[..start],
        open.repeat(depth),
        &text[start..end],
        close.repeat(depth),
        &text[end..]
    ))
}
