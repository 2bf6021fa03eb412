//! What every service binary (`lifelong-sim`, `lifelong-adapter`, `lifelong-mpc`,
//! `lifelong-recorder`, `lifelong-replay`) shares: the process around a service's logic.
//!
//! It is a crate of its own, a member of the workspace and a dependency of the service
//! binaries (`lifelong-services`) and of the CLI (`lifelong-cli`, whose demos and benchmarks
//! start the services), so that it is compiled once for all of them; and so that the library
//! `lifelong` stays free of what only a process does (signals, malloc tunables, the logger,
//! exit statuses, child processes, Zenoh sessions and their readiness). The crate knows nothing
//! of `lifelong`'s keys or messages: a caller passes the key expressions, so that the process
//! layer stays below the engine's types.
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
//! * [`supervisor`]: child processes started, signalled, reaped and killed on drop, for the
//!   demo, the benchmarks and the tests that run the services as processes.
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
pub mod supervisor;
pub mod zenoh_config;
