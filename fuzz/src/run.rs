//! One decoder's pass: inputs drawn from the seed, each decoded under `catch_unwind` with the
//! panic hook silenced and timed, its verdict counted, and the first input of each kind of
//! finding written to a file so that it replays without the fuzzer.

use crate::mutate::Mutator;
use crate::report::{DecoderReport, Finding, SLOW_MS};
use crate::targets::{Target, Verdict};
use indicatif::{ProgressBar, ProgressStyle};
use lifelong::rng::Rng;
use std::cell::RefCell;
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How a pass runs.
#[derive(Debug, Clone)]
pub struct Options {
    /// Inputs per decoder.
    pub inputs: u64,
    /// Seed of every input.
    pub seed: u64,
    /// Folder the findings are written to (made when there is one).
    pub artifacts: Option<PathBuf>,
    /// Show a progress bar (on a terminal).
    pub progress: bool,
}

thread_local! {
    /// The last panic's message and location, as the silenced hook saw it.
    static LAST_PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// The stream of inputs of decoder `name`: a hash of the name, so that adding a decoder
/// changes no other decoder's inputs.
pub fn stream(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3))
}

/// Input `index` of `target` for `seed`: the same bytes on every run.
pub fn input(mutator: &Mutator, name: &str, seed: u64, index: u64) -> Vec<u8> {
    mutator.input(&mut Rng::for_stream(seed, &[stream(name), index]))
}

/// Runs `options.inputs` inputs through `target`.
pub fn run(target: &dyn Target, options: &Options) -> DecoderReport {
    let mutator = Mutator::new(target.corpus(), target.format());
    let mut report = DecoderReport { corpus: mutator.corpus().len(), ..DecoderReport::default() };
    let bar = progress_bar(target.name(), options);
    let started = Instant::now();
    let previous_hook = panic::take_hook();
    panic::set_hook(Box::new(|info| LAST_PANIC.with(|p| *p.borrow_mut() = Some(info.to_string()))));
    for index in 0..options.inputs {
        let bytes = input(&mutator, target.name(), options.seed, index);
        let start = Instant::now();
        let verdict = panic::catch_unwind(AssertUnwindSafe(|| target.check(&bytes)));
        let ms = start.elapsed().as_secs_f64() * 1e3;
        report.inputs += 1;
        report.max_ms = report.max_ms.max(ms);
        let keep = |slot: &mut Option<Finding>, kind: &str, what: String| {
            if slot.is_none() {
                let file = options
                    .artifacts
                    .as_deref()
                    .and_then(|dir| save(dir, target.name(), kind, options.seed, index, &bytes));
                *slot = Some(Finding { index, file, what });
            }
        };
        if ms > SLOW_MS {
            report.slow += 1;
            keep(&mut report.first_slow, "slow", format!("{ms:.1} ms"));
        }
        match verdict {
            Ok(Verdict::Accepted) => report.accepted += 1,
            Ok(Verdict::Refused) => report.refused += 1,
            Ok(Verdict::Broken(why)) => {
                report.accepted += 1;
                report.violations += 1;
                keep(&mut report.first_violation, "violation", why);
            }
            Err(_) => {
                report.panics += 1;
                let what = LAST_PANIC.with(|p| p.borrow_mut().take()).unwrap_or_else(|| "a panic".into());
                keep(&mut report.first_panic, "panic", what);
            }
        }
        if index % 1024 == 0 {
            if let Some(bar) = &bar {
                bar.set_position(index);
            }
        }
    }
    panic::set_hook(previous_hook);
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    report.seconds = started.elapsed().as_secs_f64();
    report
}

fn progress_bar(name: &str, options: &Options) -> Option<ProgressBar> {
    if !options.progress {
        return None;
    }
    let bar = ProgressBar::new(options.inputs);
    let style = ProgressStyle::with_template("{prefix:>11} [{bar:40}] {pos}/{len} ({per_sec}, {eta})")
        .map(|s| s.progress_chars("=> "));
    if let Ok(style) = style {
        bar.set_style(style);
    }
    bar.set_prefix(name.to_string());
    Some(bar)
}

/// Writes a finding's input; `None` if it cannot be written (the count stands regardless).
fn save(dir: &Path, name: &str, kind: &str, seed: u64, index: u64, bytes: &[u8]) -> Option<PathBuf> {
    std::fs::create_dir_all(dir).ok()?;
    let path = dir.join(format!("{name}-{kind}-seed{seed}-input{index}.bin"));
    std::fs::write(&path, bytes).ok()?;
    Some(path)
}
