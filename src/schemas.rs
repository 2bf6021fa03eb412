//! How a JSON Schema is written: to its file under `schemas/` (by `lifelong schemas`, which
//! holds the catalogue of every file format and a test that the files are up to date) and on a
//! topic's MCAP channel ([`Topic::schema`](crate::topics::Topic::schema)), the same text.

use schemars::Schema;

/// A schema as written to its file: pretty JSON with a trailing newline.
pub fn render(schema: &Schema) -> String {
    let mut text = serde_json::to_string_pretty(schema).unwrap_or_default();
    text.push('\n');
    text
}
