//! `lifelong schemas`: writes the JSON Schemas of every file format.

use crate::files::write_atomic;
use anyhow::{Context, Result};
use clap::Args;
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
    for (name, schema) in lifelong::schemas::all() {
        write_atomic(&args.out.join(name), lifelong::schemas::render(&schema).as_bytes())?;
        eprintln!("wrote {}", args.out.join(name).display());
    }
    Ok(())
}
