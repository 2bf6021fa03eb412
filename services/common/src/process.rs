//! A service process's start and run: the allocator's tunables and the logger first, then the
//! service's future on a runtime, its result an exit status.

use crate::exit::exit_code;
use std::process::ExitCode;

/// The malloc arenas a service uses (see [`start`]).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const MALLOC_ARENAS: libc::c_int = 2;

/// What every service does first, before any thread: caps malloc's arenas, then logging.
///
/// glibc gives each thread that meets contention its own arena, up to 8 per core, and keeps
/// what each one freed; with Zenoh's, tokio's and the workers' threads allocating in turn, a
/// service's resident size then creeps up for hours without any leak (+3 to +7 % from 10^5 to 10^6
/// samples in the soak; +1.4 % with two arenas). `MALLOC_ARENA_MAX` in the environment wins.
pub fn start() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    if std::env::var_os("MALLOC_ARENA_MAX").is_none() {
        // SAFETY: mallopt only sets a tunable of the allocator; it is called before any thread.
        unsafe {
            libc::mallopt(libc::M_ARENA_MAX, MALLOC_ARENAS);
        }
    }
    crate::logging::init();
}

/// Runs a service's future on a multi-thread runtime; its exit status as in [`exit_code`].
pub fn serve(service: impl std::future::Future<Output = anyhow::Result<()>>) -> ExitCode {
    match tokio::runtime::Builder::new_multi_thread().enable_all().build() {
        Ok(runtime) => exit_code(runtime.block_on(service)),
        Err(e) => exit_code(Err(anyhow::anyhow!("cannot start the async runtime: {e}"))),
    }
}
