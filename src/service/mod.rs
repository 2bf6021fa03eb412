//! The services' logic, free of any network: what the binaries under `services/` wrap in a
//! Zenoh session. Each core is synchronous and fed one message at a time, so tests and the
//! offline replay (`lifelong adapt-offline`) drive exactly the code that runs live.
//!
//! # Layout
//! * `adapter`: [`AdapterCore`], io payloads in, weight updates out, with the metrics.
//! * `fleet`: [`Fleet`], one core per plant on a bounded pool of worker threads.
//! * `checkpoint`: [`ServiceCheckpoint`], what the adapter daemon writes to resume.
//! * `sim`: [`SimCore`], the scenario's plant run, one sample at a time.
//! * `loop_sim`: [`LoopSimCore`], the plant run in closed loop, its manipulated inputs from
//!   the controller's commands.
//! * `mpc`: [`MpcCore`], io samples in, the controller's commands out.
//! * `config`: [`AdapterServiceConfig`], [`SimConfig`] and [`MpcServiceConfig`], the
//!   services' TOML files.
//! * `offline`: [`adapt_recording`], the core run on a recording, compared with it.
//! * `log_limit`: [`LogLimiter`], at most one log line per kind per interval.

mod adapter;
mod checkpoint;
mod config;
mod fleet;
mod log_limit;
mod loop_sim;
mod mpc;
mod offline;
mod sim;

pub use adapter::{adapter_sample, wire_termination, AdapterCore, CoreCounters, CoreError, Rejected};
pub use checkpoint::{model_fingerprint, ServiceCheckpoint, CHECKPOINT_FORMAT_VERSION};
pub use config::{
    parse_seconds_interval, AdapterServiceConfig, ConfigError, ControlSource, MpcServiceConfig, SimConfig,
};
pub use fleet::{
    CoreFactory, CoreRefusal, EventSink, Fleet, FleetEvent, FleetSettings, FleetStats, JoinError, Persist,
};
pub use log_limit::LogLimiter;
pub use loop_sim::{CommandRefused, LoopCounters, LoopSimCore};
pub use mpc::{MpcCore, MpcCounters, Refusal};
pub use offline::{adapt_recording, update_difference, OfflineReport};
pub use sim::SimCore;

#[cfg(test)]
mod loop_tests;
#[cfg(test)]
mod tests;
