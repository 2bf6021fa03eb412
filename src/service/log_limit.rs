//! Rate limiting of repeated log lines: a flood of bad samples gives one line per kind per
//! interval, with the number suppressed since the last one.

use std::collections::HashMap;
use std::hash::Hash;

/// One log line per kind per interval; time is passed in (milliseconds from any origin), so
/// the limiter is deterministic under test.
#[derive(Debug, Clone)]
pub struct LogLimiter<K> {
    interval_ms: u64,
    last: HashMap<K, (u64, u64)>,
}

impl<K: Eq + Hash + Clone> LogLimiter<K> {
    /// A limiter letting one line per kind through every `interval_ms`.
    pub fn new(interval_ms: u64) -> Self {
        Self { interval_ms, last: HashMap::new() }
    }

    /// Whether to log an event of `kind` at `now_ms`: `Some(n)` with the number of events of
    /// that kind suppressed since the last line, or `None` to stay quiet.
    pub fn allow(&mut self, kind: &K, now_ms: u64) -> Option<u64> {
        match self.last.get_mut(kind) {
            Some((at, suppressed)) if now_ms.saturating_sub(*at) < self.interval_ms => {
                *suppressed += 1;
                None
            }
            Some((at, suppressed)) => {
                let n = *suppressed;
                *at = now_ms;
                *suppressed = 0;
                Some(n)
            }
            None => {
                self.last.insert(kind.clone(), (now_ms, 0));
                Some(0)
            }
        }
    }
}
