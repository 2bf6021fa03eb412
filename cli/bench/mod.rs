//! `lifelong bench`: every speed figure of the project in one run, with the machine it ran on:
//! the moving-horizon update per model family, the recorder's throughput, the sample latency on
//! loopback, the adapter's memory, the largest fleet one adapter process keeps up with, what a
//! fleet of 10 000 idle plants registered over Zenoh costs that process, and a soak of one
//! adapter process over 10^6 samples. Tables go to stdout, progress to stderr, and `--json`
//! writes one object for comparing machines or builds.
//!
//! Each section is one module with one function that measures, prints its table and returns its
//! figures; a new section is a new module, a field of [`Sections`], a variant of [`Section`]
//! and a line in `run_sections`.

mod fleet;
mod latency;
mod latest;
mod machine;
mod memory;
mod mhe;
mod mpc;
pub mod procs;
mod recorder;
mod registry;
mod report;
mod soak;
mod stats;

use crate::files::write_atomic;
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;

pub use report::{BenchReport, Sections};

/// Measure the project's speed on this machine: MHE update latency per model family, MCAP
/// recorder throughput (in process and through Zenoh), pub/sub sample latency on loopback, the
/// adapter's resident memory, the largest fleet one adapter process keeps up with, a fleet of
/// 10 000 idle plants registered with one adapter process over Zenoh, a soak of 10^6 samples,
/// and the MPC step (reactor 2 LSTM, Np = 50, Nc = 10) beside a general-purpose solve of the
/// same problems, with its io-to-command latency over Zenoh. The service binaries must sit
/// beside this one.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Fewer windows and smaller counts: about two minutes instead of 6 to 8.
    #[arg(long)]
    quick: bool,
    /// Also write every figure and the machine description as one JSON object into FILE.
    #[arg(long, value_name = "FILE.json")]
    json: Option<PathBuf>,
    /// Run only these sections (comma-separated), to rerun one figure; `--json` then writes
    /// the figures of these sections, with the keys of the full report.
    #[arg(long, value_enum, value_delimiter = ',', value_name = "SECTION,...")]
    only: Vec<Section>,
    /// Soak this many samples instead of the run size's (at least 20 000); the resident memory
    /// is tabled at every power of ten from 10^4 and at the end.
    #[arg(long, value_name = "SAMPLES")]
    soak_samples: Option<u64>,
    /// Also draw the soak's resident memory, every reading against the samples taken, with
    /// the ±5 % band around its value at the warm-up's end, into FILE.png.
    #[arg(long, value_name = "FILE.png")]
    soak_plot: Option<PathBuf>,
    /// Tiny counts that only exercise every section (for the tests; the figures mean little).
    #[arg(long, hide = true, conflicts_with = "quick")]
    smoke: bool,
}

/// The sections, in the order they run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Section {
    Memory,
    Mhe,
    Recorder,
    Latency,
    Fleet,
    Registry,
    Soak,
    Mpc,
}

impl Section {
    /// Every section, in the order they run.
    const ALL: [Section; 8] = [
        Section::Memory,
        Section::Mhe,
        Section::Recorder,
        Section::Latency,
        Section::Fleet,
        Section::Registry,
        Section::Soak,
        Section::Mpc,
    ];
}

/// How much work each section does; one value per run size, so the sizes sit side by side.
#[derive(Debug, Clone, Copy)]
pub struct Sizes {
    /// Name written into the report.
    pub name: &'static str,
    /// Updates run for drift-scenario times in [100 s, this) for the MHE rows.
    pub mhe_adapt_until_s: f64,
    /// Window end times of the L-BFGS comparison.
    pub reference_windows_s: &'static [f64],
    /// L-BFGS iteration budget of the comparison.
    pub reference_max_iterations: usize,
    /// Messages written by the in-process recorder.
    pub recorder_messages: u64,
    /// Messages published to the recorder service.
    pub zenoh_messages: u64,
    /// io samples received for the latency.
    pub latency_samples: u64,
    /// Samples fed to the adapter at which its resident memory is read; the last is the run.
    pub memory_checkpoints: &'static [u64],
    /// Adapters created for the memory per plant.
    pub memory_cores: usize,
    /// Plants registered in one in-process fleet, each fed until what it holds between
    /// windows is full, then idle.
    pub idle_fleet_plants: usize,
    /// The fleet sizes tried, in rising order, until one does not keep up.
    pub fleet_plants: &'static [u64],
    /// Plant time of each fleet run [s] (it runs in real time).
    pub fleet_run_s: f64,
    /// Plants registered with one adapter process over Zenoh, each fed until what it holds
    /// between windows is full, then idle.
    pub registry_plants: u64,
    /// Samples of the soak at which the adapter process is read; the second ends the warm-up,
    /// the last is the run.
    pub soak_points: &'static [u64],
    /// The MPC's closed-loop run [s], every how many steps one is solved again by the
    /// general-purpose method, and that method's budget of cost evaluations.
    pub mpc: (f64, u64, usize),
    /// Plant time of the MPC's loop over Zenoh [s] (10 samples a second).
    pub mpc_zenoh_s: f64,
}

/// The run sizes: the default, `--quick` and `--smoke`.
#[derive(Debug, Clone, Copy)]
enum RunSize {
    Full,
    Quick,
    Smoke,
}

impl RunSize {
    /// This size's value in a row of the sizes table, `[full, quick, smoke]`.
    fn pick<T>(self, row: [T; 3]) -> T {
        let [full, quick, smoke] = row;
        match self {
            RunSize::Full => full,
            RunSize::Quick => quick,
            RunSize::Smoke => smoke,
        }
    }
}

impl Sizes {
    /// The sizes of a run, one row a figure: full, quick, smoke.
    fn of(run: RunSize) -> Sizes {
        Sizes {
            name: run.pick(["full", "quick", "smoke"]),
            mhe_adapt_until_s: run.pick([200.0, 130.0, 104.0]),
            reference_windows_s: run.pick([&[120.0, 150.0, 180.0], &[150.0], &[101.0]]),
            reference_max_iterations: run.pick([20_000, 5_000, 50]),
            recorder_messages: run.pick([1_000_000, 100_000, 2_000]),
            zenoh_messages: run.pick([200_000, 30_000, 500]),
            latency_samples: run.pick([3_000, 500, 30]),
            memory_checkpoints: run.pick([&[10_000, 100_000, 1_000_000], &[10_000, 100_000], &[200, 400]]),
            memory_cores: run.pick([100, 50, 3]),
            idle_fleet_plants: run.pick([10_000, 10_000, 20]),
            fleet_plants: run.pick([&[250, 500, 750, 1000, 1250, 1500, 1750, 2000, 2500], &[100, 500], &[3]]),
            fleet_run_s: run.pick([15.0, 8.0, 3.0]),
            registry_plants: run.pick([10_000, 2_000, 20]),
            soak_points: run.pick([
                &[10_000, 100_000, 1_000_000],
                &[10_000, 20_000, 100_000],
                &[500, 1_000, 2_000],
            ]),
            mpc: run.pick([(400.0, 400, 100_000), (100.0, 200, 30_000), (3.0, 10, 300)]),
            mpc_zenoh_s: run.pick([300.0, 100.0, 5.0]),
        }
    }
}

pub fn run(args: BenchArgs) -> Result<()> {
    let sizes = Sizes::of(match (args.smoke, args.quick) {
        (true, _) => RunSize::Smoke,
        (false, true) => RunSize::Quick,
        (false, false) => RunSize::Full,
    });
    let soak = soak::SoakRun::new(&sizes, args.soak_samples, args.soak_plot.clone())?;
    let started = Instant::now();
    let bin_dir = procs::bin_dir()?;
    procs::kill_services_on_interrupt()?;
    let machine = machine::describe();
    machine::print(&machine);
    let only = if args.only.is_empty() { Section::ALL.to_vec() } else { args.only.clone() };
    let sections = run_sections(&sizes, &soak, &bin_dir, &only)?;
    let report = BenchReport::new(sizes.name, started.elapsed().as_secs_f64(), machine, sections)?;
    eprintln!(
        "bench ({}, {} of {} sections) finished in {:.1} s",
        sizes.name,
        Section::ALL.iter().filter(|s| only.contains(s)).count(),
        Section::ALL.len(),
        started.elapsed().as_secs_f64()
    );
    if let Some(path) = &args.json {
        let text = report.to_json()?;
        write_atomic(path, text.as_bytes())?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// Runs the chosen sections in their order, printing their tables, and returns their figures.
fn run_sections(
    sizes: &Sizes,
    soak: &soak::SoakRun,
    bin_dir: &std::path::Path,
    only: &[Section],
) -> Result<Sections> {
    let mut sections = Sections::default();
    // Memory first, on a heap that no other section has grown: memory freed by them would be
    // reused by the adapters without showing in the resident size.
    for section in Section::ALL.into_iter().filter(|s| only.contains(s)) {
        match section {
            Section::Memory => sections.memory = Some(memory::run(sizes).context("memory section")?),
            Section::Mhe => sections.mhe = Some(mhe::run(sizes).context("MHE section")?),
            Section::Recorder => {
                sections.recorder = Some(recorder::run(sizes, bin_dir).context("recorder section")?)
            }
            Section::Latency => {
                sections.latency = Some(latency::run(sizes, bin_dir).context("latency section")?)
            }
            Section::Fleet => sections.fleet = Some(fleet::run(sizes, bin_dir).context("fleet section")?),
            Section::Registry => {
                sections.registry = Some(registry::run(sizes, bin_dir).context("registry section")?)
            }
            Section::Soak => sections.soak = Some(soak::run(soak, bin_dir).context("soak section")?),
            Section::Mpc => sections.mpc = Some(mpc::run(sizes, bin_dir).context("MPC section")?),
        }
    }
    Ok(sections)
}
