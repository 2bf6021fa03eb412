//! What every service binary (`lifelong-sim`, `lifelong-adapter`, `lifelong-mpc`,
//! `lifelong-recorder`, `lifelong-replay`) shares: the process around a service's logic.
//!
//! It is a crate of its own, a member of the workspace and a path dependency of `lifelong`'s
//! binaries, so that it is compiled once for all of them, not once per binary; and so that the
//! library `lifelong` stays free of what only a process does (signals, malloc tunables, the
//! logger, exit statuses, Zenoh sessions and their readiness). A feature of the library would
//! have compiled the same code once too, but would have put it in the library's API and made the
//! library's build depend on what the binaries need. The crate knows nothing of `lifelong`'s
//! keys or messages (a package may not depend on the package whose binaries depend on it): a
//! caller passes the key expressions.
//!
//! Its errors are anyhow's, with context, as the binaries' own are: a service reports them and
//! exits, it never matches on them. The settings' errors are typed ([`settings::SettingsError`]),
//! since a refused setting is the user's to fix (exit status 2) and names the file and the key.
//!
//! # Layout
//! * [`zenoh_config`]: the Zenoh flags of every service and the `zenoh::Config` they make.
//! * [`session`]: opening and closing a session, declared publishers and keys, sample times.
//! * [`shutdown`]: [`shutdown::Shutdown`], set by SIGINT or SIGTERM.
//! * [`readiness`]: waits for liveliness tokens, connections and subscribers.
//! * [`files`]: atomic writes and reads that name the file.
//! * [`settings`]: the one way a service reads its TOML settings, with its flags on top.
//! * [`logging`]: the logger on stderr.
//! * [`exit`]: a service's exit status.
//! * [`process`]: what a service does first ([`process::start`]), how it runs
//!   ([`process::serve`]), and the allocator's free pages given back after a burst
//!   ([`process::FreePageRelease`]).

pub mod exit;
pub mod files;
pub mod logging;
pub mod process;
pub mod readiness;
pub mod session;
pub mod settings;
pub mod shutdown;
pub mod zenoh_config;
