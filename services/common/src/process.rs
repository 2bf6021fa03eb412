//! A service process's start and run: the allocator's tunables and the logger first, then the
//! service's future on a runtime, its result an exit status; and giving the allocator's free
//! pages back once a burst of work is over.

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

/// Gives the pages that the allocator holds free back to the system once a service has gone
/// quiet after a burst of work.
///
/// glibc returns freed memory to the system only from the top of an arena, so after a burst
/// (a replay or a simulator at full speed filling every plant's inbox, a backlog after a pause)
/// an idle daemon keeps much of its peak resident size: 2000 registered plants fed at full
/// speed held 4.6 KiB each of freed memory (72.9 against 68.3 KiB per plant once released).
/// `malloc_trim` hands back every free page of every arena. It is not called while work goes
/// on: the pages would be faulted in again at once, and the resident size would saw up and
/// down instead of staying flat.
#[derive(Debug, Default)]
pub struct FreePageRelease {
    /// The work counter at the last period.
    seen: u64,
    /// The work counter at the last release.
    released: u64,
}

impl FreePageRelease {
    /// A release that has seen no work yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Called once a period with the work done so far (`work_done`, never going down) and the
    /// work waiting: releases the free pages when the last period did no work, none is
    /// waiting, and some was done since the last release, so once per quiet spell. Whether it
    /// released.
    pub fn after_period(&mut self, work_done: u64, waiting: u64) -> bool {
        let quiet = work_done == self.seen && waiting == 0;
        self.seen = work_done;
        if !quiet || work_done == self.released {
            return false;
        }
        release_free_pages();
        self.released = work_done;
        true
    }
}

/// Hands the allocator's free pages back to the system; nothing where the allocator is not glibc's.
fn release_free_pages() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only walks the allocator's own free lists, under its own locks.
    unsafe {
        libc::malloc_trim(0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn releases_once_per_quiet_spell_after_work() {
        let mut release = FreePageRelease::new();
        assert!(!release.after_period(0, 0), "no work yet");
        assert!(!release.after_period(5, 0), "work in this period");
        assert!(!release.after_period(5, 3), "work waiting");
        assert!(release.after_period(5, 0), "a quiet period after work");
        assert!(!release.after_period(5, 0), "released already in this quiet spell");
        assert!(!release.after_period(9, 0), "work again");
        assert!(release.after_period(9, 0));
    }
}
