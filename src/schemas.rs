//! JSON Schemas of every file format, generated from the types that read and write them, so the
//! documents in `schemas/` cannot drift from the code (a test compares them).

use schemars::{schema_for, Schema};

/// Every schema, with the file name it has under `schemas/`.
pub fn all() -> Vec<(&'static str, Schema)> {
    vec![
        ("dataset.schema.json", schema_for!(crate::data::DatasetManifest)),
        ("drift.schema.json", schema_for!(crate::plant::DriftSchedule)),
        ("model.schema.json", schema_for!(crate::model_file::ModelFile)),
        ("scenario.schema.json", schema_for!(crate::scenario::Scenario)),
        ("window-problem.schema.json", schema_for!(crate::adaptation::WindowProblemFile)),
    ]
}

/// A schema as written to its file: pretty JSON with a trailing newline.
pub fn render(schema: &Schema) -> String {
    let mut text = serde_json::to_string_pretty(schema).unwrap_or_default();
    text.push('\n');
    text
}

#[cfg(test)]
mod tests {
    #[test]
    fn files_in_schemas_dir_are_up_to_date() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/schemas");
        for (name, schema) in super::all() {
            let on_disk = std::fs::read_to_string(format!("{dir}/{name}")).unwrap_or_default();
            assert!(
                on_disk == super::render(&schema),
                "schemas/{name} is out of date: run `cargo run -- schemas --out schemas`"
            );
        }
    }
}
