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
        ("signals.schema.json", schema_for!(crate::signals::Signals)),
        ("window-problem.schema.json", schema_for!(crate::adaptation::WindowProblemFile)),
        ("io.schema.json", schema_for!(crate::messages::IoSample)),
        ("truth.schema.json", schema_for!(crate::messages::Truth)),
        ("weights.schema.json", schema_for!(crate::messages::Weights)),
        ("metrics.schema.json", schema_for!(crate::messages::Metrics)),
        ("fleet.schema.json", schema_for!(crate::messages::FleetStatus)),
        ("model-in-force.schema.json", schema_for!(crate::messages::ModelInForce)),
        ("adapter-checkpoint.schema.json", schema_for!(crate::service::ServiceCheckpoint)),
        ("adapter-service.schema.json", schema_for!(crate::service::AdapterServiceConfig)),
        ("sim-service.schema.json", schema_for!(crate::service::SimConfig)),
    ]
}

/// The schema of a topic's messages, as recorded on its MCAP channel (`schemas/` holds the
/// same text under [`Topic::schema_file`](crate::topics::Topic::schema_file)).
pub fn for_topic(topic: crate::topics::Topic) -> Schema {
    use crate::topics::Topic;
    match topic {
        Topic::Io => schema_for!(crate::messages::IoSample),
        Topic::Truth => schema_for!(crate::messages::Truth),
        Topic::Weights | Topic::WeightsLatest => schema_for!(crate::messages::Weights),
        Topic::Metrics => schema_for!(crate::messages::Metrics),
        Topic::Fleet => schema_for!(crate::messages::FleetStatus),
        Topic::Model => schema_for!(crate::messages::ModelInForce),
    }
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

    #[test]
    fn every_topic_schema_is_a_file_in_the_list() {
        for topic in crate::topics::Topic::ALL {
            let listed = super::all().into_iter().find(|(name, _)| *name == topic.schema_file());
            assert_eq!(listed.map(|(_, s)| s), Some(super::for_topic(topic)));
        }
    }
}
