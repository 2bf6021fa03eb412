//! The services' shared code under the paths the `lifelong` CLI names it by: `cli/main.rs`
//! includes this file as its `zenoh_common` module (the demo fetches the adapted weights through
//! it, the benchmarks open their sessions). The code itself is the `services-common` crate
//! (`services/common/src/`), compiled once for the CLI and the four services.

#![allow(unused_imports)] // the CLI uses a few of these

pub use services_common::exit::exit_code;
pub use services_common::files::{read_text, write_atomic, write_atomic_synced};
pub use services_common::process::{serve, start};
pub use services_common::readiness::{wait_connected, wait_for_subscribers, wait_for_tokens};
pub use services_common::session::{
    close, declare_blocking_publisher, declare_incoming_key, log_time_ns, now_ns, open,
};
pub use services_common::shutdown::Shutdown;
pub use services_common::zenoh_config::{connect_count, zenoh_config, Mode, ZenohArgs};
