//! Section 5: fleet throughput. For a rising number of plants M, one `lifelong-sim --plants M`
//! publishes every plant at 10 Hz in real time and one `lifelong-adapter --plants 'bench-*'`
//! serves them all; the adapter keeps up when every window is solved and the 99th percentile of
//! its window latency (a window's last sample arriving to its update published) stays under
//! one window, N·τ, and the simulator really published at 10 Hz (its publishing time within 5 %
//! of the plant time). The largest M that keeps up is the figure; the ladder stops at the first
//! M that does not. Both processes share this machine's cores, as they would on one box.

use super::latest::{proc_status_field, Latest};
use super::procs::{SimAndAdapter, WorkDir};
use super::stats::print_rows;
use super::Sizes;
use anyhow::{anyhow, Context, Result};
use lifelong::adaptation::AdapterConfig;
use lifelong::messages::FleetStatus;
use lifelong::model_file::ModelFile;
use lifelong::plant::reactor2::TAU;
use lifelong::scenario::Scenario;
use lifelong::service::{AdapterCore, SimCore};
use lifelong::topics::{self, PlantId};
use serde::Serialize;
use services_common::supervisor::Supervised;
use std::path::Path;
use std::time::{Duration, Instant};

/// Plant ids `bench-0000` ...; the adapter's name.
const PREFIX: &str = "bench";
/// Samples of warm-up after the start, so the windows begin after one second.
const WARMUP: usize = 10;
/// The horizon of the target, N = 10: a window a second at 10 Hz.
const HORIZON: usize = 10;
/// The simulator's publishing time over the run's plant time beyond which the plants were not
/// sampled at 10 Hz (the machine could not run both processes) and the rung fails.
const MAX_PACE: f64 = 1.05;
/// How often the adapter's fleet status is looked at while the plants register.
const STATUS_POLL: Duration = Duration::from_millis(50);

/// One rung of the ladder.
#[derive(Debug, Clone, Serialize)]
pub struct FleetTrial {
    pub plants: u64,
    /// Windows every plant closes in the run.
    pub windows_expected: u64,
    pub windows_solved: u64,
    pub window_latency_ms_median: f64,
    pub window_latency_ms_p99: f64,
    pub window_latency_ms_max: f64,
    /// The adapter's CPU time over the run per plant and second of run [ms/s].
    pub cpu_ms_per_plant_s: f64,
    /// The adapter's resident memory at the end, per plant [KiB].
    pub rss_kib_per_plant: f64,
    /// The simulator's publishing time over the run's plant time (1: every plant at 10 Hz).
    pub sim_pace: f64,
    pub kept_up: bool,
}

/// What the fleet section measures.
#[derive(Debug, Clone, Serialize)]
pub struct FleetFigures {
    /// The most plants one `lifelong-adapter --plants` process served while keeping up.
    pub max_plants: u64,
    /// Window length N·τ, the latency bound [ms].
    pub window_ms: f64,
    /// Plant time of each run [s].
    pub run_s: f64,
    pub workers: u64,
    pub trials: Vec<FleetTrial>,
}

pub fn run(sizes: &Sizes, bin_dir: &Path) -> Result<FleetFigures> {
    let window_ms = HORIZON as f64 * TAU * 1e3;
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get()) as u64;
    let windows_expected = windows_per_plant(sizes.fleet_run_s)?;
    let mut trials = Vec::new();
    for &plants in sizes.fleet_plants {
        eprintln!("fleet: {plants} plants at 10 Hz for {} s", sizes.fleet_run_s);
        let trial = trial(bin_dir, plants, sizes.fleet_run_s, windows_expected, window_ms)
            .with_context(|| format!("{plants} plants"))?;
        let kept_up = trial.kept_up;
        trials.push(trial);
        if !kept_up {
            break;
        }
    }
    let max_plants = trials.iter().filter(|t| t.kept_up).map(|t| t.plants).max().unwrap_or(0);
    let figures = FleetFigures { max_plants, window_ms, run_s: sizes.fleet_run_s, workers, trials };
    print(&figures);
    Ok(figures)
}

/// The bench's adapter settings: the default setting (N = 10) with a short warm-up and updates
/// all along, as in the settings file the adapter process is started with.
pub(super) fn adapter_config() -> AdapterConfig {
    AdapterConfig { warmup: WARMUP, adapt_between_s: Some([0.0, f64::INFINITY]), ..AdapterConfig::default() }
}

/// Windows one plant closes in a run of `run_s`: the adapter itself counts them on the run.
pub(super) fn windows_per_plant(run_s: f64) -> Result<u64> {
    let file = ModelFile::from_json(
        &std::fs::read_to_string("models/lstm.json")
            .context("cannot read models/lstm.json (run the bench from the repository's root)")?,
    )?;
    let mut core = AdapterCore::new(&file, adapter_config())?;
    let scenario = Scenario { duration_s: run_s, ..Scenario::paper() };
    let mut windows = 0;
    for (io, _) in SimCore::new(&scenario) {
        windows += u64::from(core.handle_sample(&io).map_err(|e| anyhow!("{e}"))?.is_some());
    }
    Ok(windows)
}

fn trial(
    bin_dir: &Path,
    plants: u64,
    run_s: f64,
    windows_expected: u64,
    window_ms: f64,
) -> Result<FleetTrial> {
    let work = WorkDir::new("fleet")?;
    let pair = SimAndAdapter::new(&work, WARMUP as u64)?;
    let (mut adapter, latest) = spawn_fleet_adapter(&pair, bin_dir, &work, PREFIX)?;
    let (plants_s, run_s_s) = (plants.to_string(), run_s.to_string());
    let mut sim = pair.spawn_sim(
        bin_dir,
        &work,
        &[
            "--plant",
            PREFIX,
            "--plants",
            &plants_s,
            "--drift-spread",
            "0.3",
            "--speed",
            "1",
            "--duration",
            &run_s_s,
            "--truth-every",
            "10",
        ],
    )?;
    // The simulator starts publishing once every plant has its adapter state: from then on the
    // run is timed.
    let counted = |_: &Supervised| latest.get().map(|s| s.plants) == Some(plants);
    adapter.wait_for(Duration::from_secs(150), STATUS_POLL, &format!("count {plants} plants"), counted)?;
    let cpu_before = cpu_seconds(adapter.pid())?;
    let started = Instant::now();
    // A simulator that cannot keep pace, or an adapter that falls behind, fails the rung, not
    // the bench: the simulator is stopped and the figures so far are kept.
    let finished = sim.wait_success(Duration::from_secs_f64(run_s * 3.0 + 30.0));
    if let Err(e) = &finished {
        eprintln!("fleet: {plants} plants did not finish: {e:#}");
        let _ = sim.stop(Duration::from_secs(10));
    }
    // The simulator's own account of its publishing time, without its start and end waits.
    let sim_wall = published_seconds(&sim.log()).unwrap_or_else(|| started.elapsed().as_secs_f64());
    // A status after the last window: two metrics periods.
    std::thread::sleep(Duration::from_millis(2500));
    let cpu_after = cpu_seconds(adapter.pid())?;
    let rss_kib = proc_status_field(adapter.pid(), "VmRSS:")? as f64;
    let status = latest.get();
    adapter.stop(Duration::from_secs(60))?;
    latest.close();
    let status = status.ok_or_else(|| anyhow!("no fleet status from the adapter"))?;
    let latency = |v: Option<f64>| v.unwrap_or(f64::INFINITY);
    let windows_needed = windows_expected * plants;
    let p99 = latency(status.window_latency_ms_p99);
    Ok(FleetTrial {
        plants,
        windows_expected: windows_needed,
        windows_solved: status.windows_solved,
        window_latency_ms_median: latency(status.window_latency_ms_median),
        window_latency_ms_p99: p99,
        window_latency_ms_max: latency(status.window_latency_ms_max),
        cpu_ms_per_plant_s: (cpu_after - cpu_before) * 1e3 / (plants as f64 * sim_wall),
        rss_kib_per_plant: rss_kib / plants as f64,
        sim_pace: sim_wall / run_s,
        kept_up: finished.is_ok()
            && sim_wall / run_s <= MAX_PACE
            && status.windows_solved == windows_needed
            && p99 < window_ms,
    })
}

/// Starts the adapter of every plant `<prefix>-*`, named `prefix`, with its fleet status every
/// second, and follows that status.
pub(super) fn spawn_fleet_adapter(
    pair: &SimAndAdapter,
    bin_dir: &Path,
    work: &WorkDir,
    prefix: &str,
) -> Result<(Supervised, Latest<FleetStatus>)> {
    let pattern = format!("{prefix}-*");
    let flags = ["--plants", &pattern, "--name", prefix, "--metrics-interval", "1"];
    let adapter = pair.spawn_adapter(bin_dir, work, &flags)?;
    let latest = Latest::subscribe(pair.adapter_port, topics::fleet_key(&PlantId::new(prefix)?))?;
    Ok((adapter, latest))
}

/// The seconds of `published N samples in X s` in the simulator's log.
fn published_seconds(log: &str) -> Option<f64> {
    let line = log.lines().rev().find(|l| l.contains("published ") && l.contains(" samples in "))?;
    line.rsplit_once(" samples in ")?.1.trim().trim_end_matches('s').trim().parse().ok()
}

/// User + system CPU time of a process [s], from /proc/PID/stat.
fn cpu_seconds(pid: u32) -> Result<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat"))?;
    // The fields after the parenthesised command name; utime and stime are the 12th and 13th.
    let after = stat.rsplit_once(')').map(|(_, rest)| rest).unwrap_or_default();
    let fields: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // Linux reports in clock ticks of 100 Hz (USER_HZ) on every common platform.
    Ok((ticks(11) + ticks(12)) / 100.0)
}

fn print(f: &FleetFigures) {
    print_rows(
        &format!(
            "fleet: one adapter ({} workers), LSTM N = 10, every plant at 10 Hz for {} s; keeps up = every \
             window solved, p99 latency < {:.0} ms and the simulator at pace (sim pace <= 1.05). Most \
             plants kept up with: {}",
            f.workers, f.run_s, f.window_ms, f.max_plants
        ),
        &[
            "plants",
            "windows solved",
            "latency median ms",
            "p99 ms",
            "max ms",
            "CPU ms/plant/s",
            "RSS KiB/plant",
            "sim pace",
            "keeps up",
        ],
        &f.trials,
        |t| {
            vec![
                t.plants.to_string(),
                format!("{} of {}", t.windows_solved, t.windows_expected),
                format!("{:.1}", t.window_latency_ms_median),
                format!("{:.1}", t.window_latency_ms_p99),
                format!("{:.1}", t.window_latency_ms_max),
                format!("{:.2}", t.cpu_ms_per_plant_s),
                format!("{:.0}", t.rss_kib_per_plant),
                format!("{:.2}", t.sim_pace),
                if t.kept_up { "yes".into() } else { "no".into() },
            ]
        },
    );
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_publishing_time_is_read_from_the_simulator_log() {
        let log =
            "2026 INFO lifelong_sim: 3 plant(s)\n2026 INFO lifelong_sim: published 450 samples in 15.02 s\n";
        assert_eq!(super::published_seconds(log), Some(15.02));
        assert_eq!(super::published_seconds("nothing"), None);
    }
}
