//! The one way every service reads its settings: `--config FILE.toml`, typed by a serde struct
//! of the service's that refuses unknown keys (plus the Zenoh keys, named as the Zenoh flags),
//! then the flags given on the command line on top, then the service's own checks, once, at
//! start. A refusal names the file, the key and what is wrong, and the service exits with status 2
//! ([`crate::exit::refused`]) before it opens anything.
//!
//! A service's `Args` flatten [`CommonArgs`] and implement [`ServiceArgs`]; its `main` calls
//! [`from_command_line`].

mod checks;
mod fields;
mod file;
mod list;

pub use checks::{non_negative, positive, required};
pub use file::{parse, FileFault, UnknownKey};
pub use list::List;

use crate::zenoh_config::ZenohArgs;
use clap::ArgMatches;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// The flags of every service: its settings file and its Zenoh connection.
#[derive(Debug, Clone, clap::Args)]
pub struct CommonArgs {
    /// Settings file (TOML): the service's settings and the Zenoh flags by name; flags given on
    /// the command line win.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// A service's command line, which names its settings file and holds the flags that go on top.
pub trait ServiceArgs: clap::Parser {
    /// The settings file's contents: a serde struct with `deny_unknown_fields`, every field
    /// defaulted, each field a key.
    type File: DeserializeOwned + Default;
    /// What the service runs with: the file's settings with the flags on top, checked.
    type Settings;

    /// The settings file and the Zenoh flags, which the file's Zenoh keys complete.
    fn common(&mut self) -> &mut CommonArgs;

    /// The file's settings (the defaults without a file) with the flags given on top, checked.
    ///
    /// # Errors
    /// A setting out of its domain, named.
    fn merge(&self, file: Self::File) -> anyhow::Result<Self::Settings>;
}

/// Why a service's settings were refused.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SettingsError {
    /// The command line does not make the service's `Args`.
    #[error("{0}")]
    CommandLine(String),
    /// The settings file cannot be read.
    #[error("cannot read the settings file {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The settings file is not TOML, or holds a key or a value the service does not take.
    #[error("{}: {fault}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong, where.
        fault: FileFault,
    },
    /// The settings of the file and the flags together, refused by the service's checks.
    #[error("invalid settings ({}): {reason}", origin(path.as_deref()))]
    Invalid {
        /// The settings file, if one was read.
        path: Option<PathBuf>,
        /// The setting and why, with its causes.
        reason: String,
    },
}

fn origin(path: Option<&Path>) -> String {
    match path {
        Some(path) => format!("{} and the flags", path.display()),
        None => "the flags".into(),
    }
}

/// The command line of this process and the settings it makes. Clap answers `--help` and
/// `--version` and refuses a bad command line itself (exiting); the settings file is read and
/// logged, so call this after [`crate::process::start`].
///
/// # Errors
/// [`SettingsError`]: the file unread, not TOML, an unknown key or value, or a setting refused.
pub fn from_command_line<A: ServiceArgs>() -> Result<(A, A::Settings), SettingsError> {
    from_matches(&A::command().get_matches())
}

/// [`from_command_line`] of a parsed command line.
///
/// # Errors
/// As [`from_command_line`].
pub fn from_matches<A: ServiceArgs>(matches: &ArgMatches) -> Result<(A, A::Settings), SettingsError> {
    let mut args = A::from_arg_matches(matches).map_err(|e| SettingsError::CommandLine(e.to_string()))?;
    let path = args.common().config.clone();
    let file = match &path {
        None => A::File::default(),
        Some(path) => {
            tracing::info!("settings from {}", path.display());
            let text = std::fs::read_to_string(path)
                .map_err(|source| SettingsError::Read { path: path.clone(), source })?;
            let (file, zenoh) =
                parse::<A::File>(&text).map_err(|fault| SettingsError::File { path: path.clone(), fault })?;
            args.common().zenoh.fill_from(zenoh, matches);
            file
        }
    };
    let settings = args.merge(file).map_err(|e| SettingsError::Invalid { path, reason: format!("{e:#}") })?;
    Ok((args, settings))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::zenoh_config::Mode;
    use clap::{CommandFactory, Parser};

    #[derive(Debug, Default, serde::Deserialize)]
    #[serde(default, deny_unknown_fields)]
    struct File {
        rate: Option<f64>,
        keys: List,
    }

    #[derive(Debug, Parser)]
    struct Args {
        #[arg(long)]
        rate: Option<f64>,
        #[arg(long, value_delimiter = ',')]
        keys: Option<Vec<String>>,
        #[command(flatten)]
        common: CommonArgs,
    }

    impl ServiceArgs for Args {
        type File = File;
        type Settings = (f64, Vec<String>);
        fn common(&mut self) -> &mut CommonArgs {
            &mut self.common
        }
        fn merge(&self, file: File) -> anyhow::Result<(f64, Vec<String>)> {
            let rate = self.rate.or(file.rate).unwrap_or(1.0);
            anyhow::ensure!(rate >= 0.0, "rate must be >= 0, got {rate}");
            Ok((rate, self.keys.clone().unwrap_or(file.keys.into_vec())))
        }
    }

    fn resolve(file: Option<&str>, flags: &[&str]) -> Result<(Args, (f64, Vec<String>)), SettingsError> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("service.toml");
        let mut argv = vec!["service".to_string()];
        if let Some(text) = file {
            std::fs::write(&path, text).unwrap();
            argv.extend(["--config".to_string(), path.display().to_string()]);
        }
        argv.extend(flags.iter().map(|f| f.to_string()));
        from_matches(&Args::command().try_get_matches_from(argv).unwrap())
    }

    #[test]
    fn the_flags_given_win_over_the_file_and_the_file_over_the_defaults() {
        let file = "rate = 0\nkeys = [\"a\", \"b\"]\nmode = \"router\"\nlisten = \"tcp/127.0.0.1:7001\"\n";
        let (args, (rate, keys)) = resolve(Some(file), &["--keys", "c"]).unwrap();
        assert_eq!((rate, keys), (0.0, vec!["c".to_string()]));
        assert_eq!(args.common.zenoh.mode, Mode::Router);
        assert_eq!(args.common.zenoh.listen, Some(vec!["tcp/127.0.0.1:7001".to_string()]));
        let (args, (rate, keys)) = resolve(Some(file), &["--rate", "3", "--mode", "peer"]).unwrap();
        assert_eq!((rate, keys), (3.0, vec!["a".to_string(), "b".to_string()]));
        assert_eq!(args.common.zenoh.mode, Mode::Peer);
        let (_, (rate, keys)) = resolve(None, &[]).unwrap();
        assert_eq!((rate, keys), (1.0, vec![]));
    }

    #[test]
    fn a_refusal_names_the_file_and_the_key() {
        let e = resolve(Some("rate = \"fast\"\n"), &[]).unwrap_err().to_string();
        assert!(e.contains("service.toml: line 1: `rate`: invalid type"), "{e}");
        let e = resolve(Some("rate = -1\n"), &[]).unwrap_err().to_string();
        assert!(e.contains("service.toml and the flags): rate must be >= 0, got -1"), "{e}");
        let e = resolve(None, &["--config", "/no/such/service.toml"]).unwrap_err().to_string();
        assert!(e.contains("cannot read the settings file /no/such/service.toml"), "{e}");
    }
}
