//! The Zenoh connection of every service: its flags (`--zenoh-config`, `--mode`, `--listen`,
//! `--connect`, zenoh's `CommonArgs`), the same four keys in a settings file, and the
//! `zenoh::Config` they make.

use crate::settings::List;
use anyhow::{anyhow, bail, Result};
use clap::parser::ValueSource;
use clap::{ArgMatches, Args, ValueEnum};
use serde::Deserialize;
use std::path::PathBuf;

/// Zenoh's session modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Talks to the peers it connects to or that connect to it (the default).
    Peer,
    /// Talks only through the router it connects to.
    Client,
    /// A router: clients meet through it (see the README's router topology).
    Router,
}

impl Mode {
    fn as_str(self) -> &'static str {
        match self {
            Mode::Peer => "peer",
            Mode::Client => "client",
            Mode::Router => "router",
        }
    }
}

/// The Zenoh flags of every service (zenoh's `CommonArgs`).
#[derive(Debug, Clone, Args)]
pub struct ZenohArgs {
    /// A Zenoh config file (JSON5). When given it is the whole Zenoh config: --mode, --listen
    /// and --connect are ignored.
    #[arg(long, value_name = "FILE.json5")]
    pub zenoh_config: Option<PathBuf>,
    /// Zenoh mode.
    #[arg(long, value_enum, default_value_t = Mode::Peer)]
    pub mode: Mode,
    /// Endpoints to listen on, comma-separated (e.g. tcp/127.0.0.1:7447); "" for none.
    /// Default: the service's own port in peer and router mode, none in client mode.
    #[arg(long, value_delimiter = ',', value_name = "ENDPOINT,...")]
    pub listen: Option<Vec<String>>,
    /// Endpoints to connect to, comma-separated; "" for none. Default: the service's peers.
    #[arg(long, value_delimiter = ',', value_name = "ENDPOINT,...")]
    pub connect: Option<Vec<String>>,
}

/// The Zenoh keys of a settings file, named as the flags: `zenoh_config`, `mode`, `listen` and
/// `connect` (a list, or a comma-separated string as on the command line).
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ZenohSettings {
    /// `--zenoh-config`.
    pub zenoh_config: Option<PathBuf>,
    /// `--mode`.
    pub mode: Option<Mode>,
    /// `--listen`.
    pub listen: Option<List>,
    /// `--connect`.
    pub connect: Option<List>,
}

impl ZenohSettings {
    /// The keys, which a settings file holds beside the service's own.
    pub const KEYS: [&'static str; 4] = ["zenoh_config", "mode", "listen", "connect"];
}

impl ZenohArgs {
    /// Takes a settings file's Zenoh keys for the flags not given on the command line
    /// (`matches`: the command line's, which alone tells a `--mode peer` given from the default).
    pub fn fill_from(&mut self, file: ZenohSettings, matches: &ArgMatches) {
        self.zenoh_config = self.zenoh_config.take().or(file.zenoh_config);
        if matches.value_source("mode") != Some(ValueSource::CommandLine) {
            self.mode = file.mode.unwrap_or(self.mode);
        }
        self.listen = self.listen.take().or(file.listen.map(List::into_vec));
        self.connect = self.connect.take().or(file.connect.map(List::into_vec));
    }
}

fn endpoints(given: &Option<Vec<String>>, default: &[&str]) -> Vec<String> {
    match given {
        Some(list) => list.iter().map(|e| e.trim().to_string()).filter(|e| !e.is_empty()).collect(),
        None => default.iter().map(|e| e.to_string()).collect(),
    }
}

/// The Zenoh config of a service: the `--zenoh-config` file if given; otherwise the mode,
/// endpoints (the service's defaults unless given), multicast scouting and gossip off (a
/// session then opens no UDP socket and meets only the endpoints named), and timestamps on
/// (the recorder's log times).
pub fn zenoh_config(
    args: &ZenohArgs,
    default_listen: &[&str],
    default_connect: &[&str],
) -> Result<zenoh::Config> {
    if let Some(path) = &args.zenoh_config {
        return zenoh::Config::from_file(path)
            .map_err(|e| anyhow!("cannot read the Zenoh config {}: {e}", path.display()));
    }
    let listen = endpoints(&args.listen, if args.mode == Mode::Client { &[] } else { default_listen });
    let connect = endpoints(&args.connect, default_connect);
    if args.mode == Mode::Client && connect.is_empty() {
        bail!("client mode needs a router to --connect to");
    }
    let mut config = zenoh::Config::default();
    let json = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
    let entries = [
        ("mode", format!("\"{}\"", args.mode.as_str())),
        ("scouting/multicast/enabled", "false".into()),
        ("scouting/gossip/enabled", "false".into()),
        ("timestamping/enabled", "true".into()),
        ("listen/endpoints", json(&listen)),
        ("connect/endpoints", json(&connect)),
    ];
    for (key, value) in entries {
        config.insert_json5(key, &value).map_err(|e| anyhow!("zenoh config {key} = {value}: {e}"))?;
    }
    Ok(config)
}

/// The number of endpoints a session was told to connect to (0 with a --zenoh-config file,
/// whose topology is its own).
pub fn connect_count(args: &ZenohArgs, default_connect: &[&str]) -> usize {
    if args.zenoh_config.is_some() {
        0
    } else {
        endpoints(&args.connect, default_connect).len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{CommandFactory, FromArgMatches, Parser};

    #[derive(Debug, Parser)]
    struct Flags {
        #[command(flatten)]
        zenoh: ZenohArgs,
    }

    fn flags(argv: &[&str]) -> (ZenohArgs, ArgMatches) {
        let matches = Flags::command().try_get_matches_from(argv).unwrap();
        (Flags::from_arg_matches(&matches).unwrap().zenoh, matches)
    }

    fn get(config: &zenoh::Config, key: &str) -> String {
        config.get_json(key).unwrap()
    }

    #[test]
    fn a_service_config_meets_only_the_loopback_endpoints_named() {
        let (args, _) = flags(&["svc", "--connect", "tcp/127.0.0.1:7447"]);
        let config = zenoh_config(&args, &["tcp/127.0.0.1:7448"], &[]).unwrap();
        assert_eq!(get(&config, "scouting/multicast/enabled"), "false");
        assert_eq!(get(&config, "scouting/gossip/enabled"), "false");
        assert_eq!(get(&config, "listen/endpoints"), r#"["tcp/127.0.0.1:7448"]"#);
        assert_eq!(get(&config, "connect/endpoints"), r#"["tcp/127.0.0.1:7447"]"#);
        assert_eq!(connect_count(&args, &[]), 1);
        let (none, _) = flags(&["svc", "--listen", "", "--mode", "client"]);
        assert!(zenoh_config(&none, &["tcp/127.0.0.1:7448"], &[]).is_err(), "a client needs a router");
    }

    #[test]
    fn the_file_fills_only_the_flags_not_given() {
        let file = ZenohSettings {
            zenoh_config: None,
            mode: Some(Mode::Router),
            listen: Some(List(vec!["tcp/127.0.0.1:7001".into()])),
            connect: Some(List(vec!["tcp/127.0.0.1:7002".into()])),
        };
        let (mut args, matches) = flags(&["svc", "--connect", "tcp/127.0.0.1:7003"]);
        args.fill_from(file.clone(), &matches);
        assert_eq!(args.mode, Mode::Router);
        assert_eq!(args.listen, Some(vec!["tcp/127.0.0.1:7001".to_string()]));
        assert_eq!(args.connect, Some(vec!["tcp/127.0.0.1:7003".to_string()]));
        // `--mode peer` is the default's value, and still wins over the file's once given.
        let (mut args, matches) = flags(&["svc", "--mode", "peer"]);
        args.fill_from(file, &matches);
        assert_eq!(args.mode, Mode::Peer);
    }
}
