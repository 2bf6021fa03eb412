//! A service's exit status: 0 when it ran and stopped, 1 when it failed, 2 when its command line
//! or settings were refused (clap's status for a usage error, which the settings file extends).

use crate::settings::SettingsError;
use std::process::ExitCode;

/// The status of settings refused: the user's to fix, nothing was started.
pub const REFUSED: u8 = 2;

/// 0 when `run` returned, 1 (with the error and its causes logged) when it failed.
pub fn exit_code(result: anyhow::Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            ExitCode::FAILURE
        }
    }
}

/// [`REFUSED`], with the reason on stderr as clap writes a usage error.
pub fn refused(error: &SettingsError) -> ExitCode {
    eprintln!("error: {error}");
    ExitCode::from(REFUSED)
}
