//! Section 4: the adapter's resident memory over a long run (it keeps only its window, so it
//! must not grow with run time), what each further plant costs, and a fleet of 10 000 plants
//! idle between windows (the fleet's budget). In process: the `AdapterCore` the daemon wraps,
//! fed io samples one by one, and the `Fleet` the daemon runs, fed encoded samples.
//!
//! The plant run is generated block by block instead of by `SimCore`, which draws the whole
//! input sequence up front: 48 MB for 10^6 samples, which would sit in the figure measured.

use super::procs::wait_until;
use super::stats::{bar, print_rows};
use super::Sizes;
use crate::eval::read_model;
use anyhow::{anyhow, bail, Context, Result};
use lifelong::adaptation::AdapterConfig;
use lifelong::messages::{encode, IoSample};
use lifelong::models::RecurrentModel;
use lifelong::plant::SimulatedPlant;
use lifelong::rng::Rng;
use lifelong::scenario::Scenario;
use lifelong::service::{AdapterCore, Fleet, FleetEvent, FleetSettings};
use lifelong::topics::PlantId;
use serde::Serialize;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The LSTM, the paper's family: 10^6 samples (10^5 windows at N = 10) take about a minute on
/// the idle 2-core machine and 115 s with its cores shared, so it is measured and not a cheaper
/// family.
const MODEL: &str = "models/lstm.json";
/// Samples drawn from the excitation at a time.
const BLOCK: usize = 10_000;

/// The resident memory after some samples.
#[derive(Debug, Clone, Serialize)]
pub struct RssPoint {
    pub samples: u64,
    pub windows: u64,
    pub rss_mib: f64,
    /// Since the first sample [s].
    pub seconds: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct MemoryFigures {
    pub family: String,
    #[serde(rename = "N")]
    pub n: u64,
    /// Resident memory of this process before the adapter was created.
    pub rss_before_mib: f64,
    pub points: Vec<RssPoint>,
    /// RSS at the last point over RSS at the first.
    pub ratio_last_to_first: f64,
    /// RSS at the last point less RSS at the first.
    pub growth_mib: f64,
    pub samples_per_s: f64,
    /// Adapters created for the per-plant figure, each fed until it solved one window.
    pub cores: u64,
    /// RSS growth per adapter.
    pub per_plant_kib: f64,
    /// The idle fleet: plants registered, each fed until what it holds was full.
    pub idle_fleet_plants: u64,
    /// RSS growth of the idle fleet per plant [KiB].
    pub idle_fleet_per_plant_kib: f64,
    /// This process's RSS holding the idle fleet [MiB].
    pub idle_fleet_rss_mib: f64,
}

/// Resident memory of this process [bytes], VmRSS of /proc/self/status.
pub fn rss_bytes() -> Result<u64> {
    let status = std::fs::read_to_string("/proc/self/status").context("cannot read /proc/self/status")?;
    let kib: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .ok_or_else(|| anyhow!("no VmRSS in /proc/self/status"))?;
    Ok(kib * 1024)
}

fn mib(bytes: u64) -> f64 {
    bytes as f64 / (1024.0 * 1024.0)
}

/// The paper's drift scenario run without end: the excitation drawn `BLOCK` samples at a time
/// from one random stream, the plant stepped sample by sample.
struct EndlessRun {
    plant: SimulatedPlant,
    scenario: Scenario,
    rng: Rng,
    inputs: std::vec::IntoIter<Vec<f64>>,
    state: Vec<f64>,
    k: u64,
}

impl EndlessRun {
    fn new() -> Self {
        let scenario = Scenario::paper();
        Self {
            plant: scenario.plant(),
            rng: Rng::for_stream(scenario.seed, &[0]),
            state: scenario.initial_state(),
            scenario,
            inputs: Vec::new().into_iter(),
            k: 0,
        }
    }
}

impl Iterator for EndlessRun {
    type Item = IoSample;

    fn next(&mut self) -> Option<IoSample> {
        let u = match self.inputs.next() {
            Some(u) => u,
            None => {
                self.inputs = self.scenario.excitation().generate(&mut self.rng, BLOCK).into_iter();
                self.inputs.next()?
            }
        };
        let t = self.plant.sample_time(self.k as usize);
        let sample = IoSample { seq: self.k, t, u: u.clone(), y: self.plant.output(&self.state), run: None };
        self.state = self.plant.step(&self.state, &u, t);
        self.k += 1;
        Some(sample)
    }
}

pub fn run(sizes: &Sizes) -> Result<MemoryFigures> {
    let file = read_model(Path::new(MODEL))?;
    let config = AdapterConfig::default();
    let total = *sizes.memory_checkpoints.last().context("no memory checkpoints")?;
    eprintln!(
        "memory: one {} adapter over {total} samples, then {} adapters",
        file.model.family(),
        sizes.memory_cores
    );
    let rss_before = rss_bytes()?;
    let mut core = AdapterCore::new(&file, config.clone()).map_err(|e| anyhow!("{MODEL}: {e}"))?;
    let progress = bar(total, "memory");
    let clock = Instant::now();
    let mut points = Vec::new();
    let mut checkpoints = sizes.memory_checkpoints.iter().peekable();
    for sample in EndlessRun::new().take(total as usize) {
        core.handle_sample(&sample).map_err(|e| anyhow!("sample {}: {e}", sample.seq))?;
        let fed = sample.seq + 1;
        if fed % 1000 == 0 {
            progress.set_position(fed);
        }
        if checkpoints.peek() == Some(&&fed) {
            checkpoints.next();
            points.push(RssPoint {
                samples: fed,
                windows: core.counters().windows,
                rss_mib: mib(rss_bytes()?),
                seconds: clock.elapsed().as_secs_f64(),
            });
        }
    }
    let seconds = clock.elapsed().as_secs_f64();
    progress.finish_and_clear();
    drop(core);
    let (first, last) = match (points.first(), points.last()) {
        (Some(f), Some(l)) => (f.clone(), l.clone()),
        _ => bail!("no memory checkpoint reached"),
    };
    let per_plant_kib = per_plant(&file, &config, sizes.memory_cores)?;
    let idle = idle_fleet(&file, &config, sizes.idle_fleet_plants)?;
    let figures = MemoryFigures {
        family: file.model.family().to_string(),
        n: config.horizon as u64,
        rss_before_mib: mib(rss_before),
        ratio_last_to_first: last.rss_mib / first.rss_mib,
        growth_mib: last.rss_mib - first.rss_mib,
        samples_per_s: total as f64 / seconds,
        points,
        cores: sizes.memory_cores as u64,
        per_plant_kib,
        idle_fleet_plants: sizes.idle_fleet_plants as u64,
        idle_fleet_per_plant_kib: idle.growth_bytes as f64 / 1024.0 / sizes.idle_fleet_plants as f64,
        idle_fleet_rss_mib: mib(idle.rss_bytes),
    };
    print(&figures);
    Ok(figures)
}

/// RSS growth per adapter [KiB] over `cores` adapters, each fed the warm-up and one window.
fn per_plant(file: &lifelong::model_file::ModelFile, config: &AdapterConfig, cores: usize) -> Result<f64> {
    let feed: Vec<IoSample> = EndlessRun::new().take(config.warmup + config.horizon + 1).collect();
    let before = rss_bytes()?;
    let mut fleet = Vec::with_capacity(cores);
    for _ in 0..cores {
        let mut core = AdapterCore::new(file, config.clone()).map_err(|e| anyhow!("{MODEL}: {e}"))?;
        for sample in &feed {
            core.handle_sample(sample).map_err(|e| anyhow!("sample {}: {e}", sample.seq))?;
        }
        if core.counters().windows != 1 {
            bail!(
                "an adapter fed {} samples solved {} windows, not one",
                feed.len(),
                core.counters().windows
            );
        }
        fleet.push(core);
    }
    let after = rss_bytes()?;
    drop(fleet);
    Ok(after.saturating_sub(before) as f64 / 1024.0 / cores as f64)
}

/// What the idle fleet holds.
struct IdleFleet {
    /// RSS growth from before the fleet to holding every plant [bytes].
    growth_bytes: u64,
    /// RSS holding every plant [bytes].
    rss_bytes: u64,
}

/// RSS of one `Fleet` of `plants` plants (the daemon's, with a worker per core), each fed as
/// encoded io samples the warm-up and the windows that fill what it holds, so that it
/// holds all it holds in a long run, and then left idle, as between windows.
fn idle_fleet(
    file: &lifelong::model_file::ModelFile,
    config: &AdapterConfig,
    plants: usize,
) -> Result<IdleFleet> {
    let windows_each = config.windows_until_full() + 1;
    let feed: Vec<Vec<u8>> = EndlessRun::new()
        .take(config.warmup + windows_each * config.horizon + 1)
        .map(|s| encode(&s))
        .collect::<Result<_, _>>()?;
    let ids: Vec<PlantId> =
        (0..plants).map(|i| PlantId::new(&format!("idle-{i:05}"))).collect::<Result<_, _>>()?;
    let before = rss_bytes()?;
    let windows = Arc::new(AtomicU64::new(0));
    let counted = Arc::clone(&windows);
    let (file, config) = (file.clone(), config.clone());
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get());
    let fleet = Fleet::new(
        FleetSettings { workers, backlog: 256 },
        Box::new(move |_| AdapterCore::new(&file, config.clone()).map_err(|e| e.to_string())),
        Box::new(|_, _| {}),
        Box::new(move |event| {
            if let FleetEvent::Update { .. } = event {
                counted.fetch_add(1, Ordering::Relaxed);
            }
        }),
    );
    let wanted = (plants * windows_each) as u64;
    // As a fleet sampled in real time: every plant's sample k, then the workers catch up
    // before sample k + 1, so the inboxes stay short as they do beside real plants.
    let progress = bar(feed.len() as u64, "idle fleet");
    let deadline = Instant::now() + Duration::from_secs(900);
    for (k, payload) in feed.iter().enumerate() {
        for id in &ids {
            if !fleet.submit(id, payload.clone(), Instant::now()) {
                bail!("the fleet refused {id}");
            }
        }
        let taken = || Ok(fleet.stats().backlog == 0);
        let timed_out = || format!("the idle fleet did not take sample {k} of its plants in 900 s");
        wait_until(deadline, Duration::from_millis(2), timed_out, taken)?;
        progress.set_position(k as u64 + 1);
    }
    let solved = || windows.load(Ordering::Relaxed);
    let timed_out = || format!("{} of {wanted} windows of the idle fleet solved in 900 s", solved());
    wait_until(deadline, Duration::from_millis(20), timed_out, || Ok(solved() >= wanted))?;
    progress.finish_and_clear();
    let stats = fleet.stats();
    if stats.plants != plants || stats.backlog != 0 {
        bail!(
            "the idle fleet holds {} plants with {} samples waiting, not {plants} idle",
            stats.plants,
            stats.backlog
        );
    }
    let rss = rss_bytes()?;
    drop(fleet);
    Ok(IdleFleet { growth_bytes: rss.saturating_sub(before), rss_bytes: rss })
}

fn print(f: &MemoryFigures) {
    print_rows(
        &format!(
            "Adapter resident memory ({} N = {}, in process; {:.1} MiB before it; {:.0} samples/s)",
            f.family, f.n, f.rss_before_mib, f.samples_per_s
        ),
        &["samples", "windows", "RSS MiB", "s"],
        &f.points,
        |p| {
            vec![
                p.samples.to_string(),
                p.windows.to_string(),
                format!("{:.1}", p.rss_mib),
                format!("{:.1}", p.seconds),
            ]
        },
    );
    println!(
        "\nRSS ratio last / first {:.3} (growth {:+.2} MiB); per plant {:.0} KiB (RSS growth over {} adapters, one window each)",
        f.ratio_last_to_first, f.growth_mib, f.per_plant_kib, f.cores
    );
    println!(
        "idle fleet: {} plants registered, each until its state was full, then idle: {:.0} KiB per plant, process RSS {:.0} MiB",
        f.idle_fleet_plants, f.idle_fleet_per_plant_kib, f.idle_fleet_rss_mib
    );
}
