//! What the CLI's tests share: the repository's root and `lifelong` run from it.

use std::path::Path;
use std::process::{Command, Output};

/// The repository's root, where the shipped files are and where a user runs `lifelong` from
/// (these tests belong to the package in `cli/`).
pub fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("the CLI's package is in the repository")
}

/// `lifelong ARGS` run from the repository's root.
pub fn lifelong(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lifelong"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("lifelong runs")
}
