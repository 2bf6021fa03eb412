//! `lifelong schemas`: writes the JSON Schemas of every file format.

use crate::files::write_atomic;
use anyhow::{Context, Result};
use clap::Args;
use schemars::{schema_for, Schema};
use std::path::PathBuf;

/// Write the JSON Schema of every file format (dataset manifest, drift schedule, scenario, ...)
/// into a directory. The repository's schemas/ holds their current versions.
#[derive(Debug, Args)]
pub struct SchemasArgs {
    /// Directory to write into (created if needed).
    #[arg(long, default_value = "schemas", value_name = "DIR")]
    out: PathBuf,
}

pub fn run(args: SchemasArgs) -> Result<()> {
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    for (name, schema) in all() {
        write_atomic(&args.out.join(name), lifelong::schemas::render(&schema).as_bytes())?;
        eprintln!("wrote {}", args.out.join(name).display());
    }
    Ok(())
}

/// Every schema, with the file name it has under `schemas/`.
fn all() -> Vec<(&'static str, Schema)> {
    vec![
        ("dataset.schema.json", schema_for!(lifelong::data::DatasetManifest)),
        ("drift.schema.json", schema_for!(lifelong::plant::DriftSchedule)),
        ("model.schema.json", schema_for!(lifelong::model_file::ModelFile)),
        ("scenario.schema.json", schema_for!(lifelong::scenario::Scenario)),
        ("signals.schema.json", schema_for!(lifelong::signals::Signals)),
        ("window-problem.schema.json", schema_for!(lifelong::adaptation::WindowProblemFile)),
        ("io.schema.json", schema_for!(lifelong::messages::IoSample)),
        ("truth.schema.json", schema_for!(lifelong::messages::Truth)),
        ("weights.schema.json", schema_for!(lifelong::messages::Weights)),
        ("metrics.schema.json", schema_for!(lifelong::messages::Metrics)),
        ("fleet.schema.json", schema_for!(lifelong::messages::FleetStatus)),
        ("model-in-force.schema.json", schema_for!(lifelong::messages::ModelInForce)),
        ("command.schema.json", schema_for!(lifelong::messages::PlantCommand)),
        ("mpc-metrics.schema.json", schema_for!(lifelong::messages::ControllerMetrics)),
        ("loop-metrics.schema.json", schema_for!(lifelong::messages::LoopMetrics)),
        ("adapter-checkpoint.schema.json", schema_for!(lifelong::service::ServiceCheckpoint)),
        ("adapter-service.schema.json", schema_for!(lifelong::service::AdapterServiceConfig)),
        ("sim-service.schema.json", schema_for!(lifelong::service::SimConfig)),
        ("mpc-service.schema.json", schema_for!(lifelong::service::MpcServiceConfig)),
    ]
}

#[cfg(test)]
mod tests {
    use lifelong::schemas::render;

    #[test]
    fn files_in_schemas_dir_are_up_to_date() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../schemas");
        for (name, schema) in super::all() {
            let on_disk = std::fs::read_to_string(format!("{dir}/{name}")).unwrap_or_default();
            assert!(
                on_disk == render(&schema),
                "schemas/{name} is out of date: run `cargo run -- schemas --out schemas`"
            );
        }
    }

    #[test]
    fn every_topic_schema_is_a_file_in_the_list() {
        for topic in lifelong::topics::Topic::ALL {
            let listed = super::all().into_iter().find(|(name, _)| *name == topic.schema_file());
            assert_eq!(listed.map(|(_, s)| s), Some(topic.schema()));
        }
    }
}
