//! Section 6: the soak. One `lifelong-adapter` process fed an accelerated run (the simulator at
//! speed 0, as fast as the adapter takes the samples) of 10^6 samples: its resident memory, open
//! file handles and threads read from /proc as the samples go by, and every window counted. The
//! adapter keeps only its window, so nothing may grow after the warm-up.

use super::latest::{proc_status_field, Latest};
use super::procs::{wait_until, SimAndAdapter, WorkDir};
use super::stats::{bar, percentile, print_rows};
use super::Sizes;
use crate::plot::{line_chart, Curve};
use anyhow::{anyhow, bail, Result};
use lifelong::messages::Metrics;
use lifelong::topics::{self, PlantId};
use plotters::style::RGBColor;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const PLANT: &str = "bench-soak";
const WARMUP: u64 = 10;
const HORIZON: u64 = 10;
/// How long the adapter may take no sample after the simulator finished.
const STALL: Duration = Duration::from_secs(10);
/// How often the adapter process is read.
const READ_EVERY: Duration = Duration::from_millis(100);

/// The adapter process after some samples.
#[derive(Debug, Clone, Serialize)]
pub struct SoakPoint {
    pub samples: u64,
    /// The median of the resident sizes read over the last tenth of the samples up to here: one
    /// reading swings by a megabyte with the inbox's fill and the allocator's trimming.
    pub rss_mib: f64,
    pub open_files: u64,
    pub threads: u64,
}

#[derive(Debug, Clone, Serialize)]
pub struct SoakFigures {
    pub samples: u64,
    pub seconds: f64,
    pub points: Vec<SoakPoint>,
    /// RSS at the last point over the second, the end of the warm-up [%].
    pub rss_growth_percent: f64,
    /// The largest single RSS reading after the warm-up over the warm-up's RSS [%].
    pub rss_peak_growth_percent: f64,
    /// RSS readings taken, one every 100 ms.
    pub rss_readings: u64,
    pub open_files_growth: i64,
    pub threads_growth: i64,
    pub windows_expected: u64,
    pub windows_solved: u64,
    pub gaps: u64,
    pub rejected: u64,
}

/// Windows an adapter with a warm-up of `WARMUP` and horizon `HORIZON` closes on `samples`
/// consecutive samples: one every N after the warm-up (checked against a core in the tests).
fn windows_on(samples: u64) -> u64 {
    samples.saturating_sub(WARMUP) / HORIZON
}

/// What the soak runs: the samples at which the process is read (the second ends the warm-up,
/// the last is the run) and where its memory curve is drawn, if anywhere.
#[derive(Debug, Clone)]
pub struct SoakRun {
    points: Vec<u64>,
    plot: Option<PathBuf>,
}

impl SoakRun {
    /// The run size's points, or every power of ten from 10^4 below `samples` and `samples`.
    pub fn new(sizes: &Sizes, samples: Option<u64>, plot: Option<PathBuf>) -> Result<Self> {
        let points = match samples {
            None => sizes.soak_points.to_vec(),
            Some(n) if n < 20_000 => bail!("--soak-samples {n}: at least 20000, past the warm-up's 10^4"),
            Some(n) => {
                let mut points: Vec<u64> = std::iter::successors(Some(10_000u64), |p| p.checked_mul(10))
                    .take_while(|&p| p < n)
                    .collect();
                points.push(n);
                points
            }
        };
        Ok(Self { points, plot })
    }
}

pub fn run(soak: &SoakRun, bin_dir: &Path) -> Result<SoakFigures> {
    let samples = *soak.points.last().ok_or_else(|| anyhow!("no soak points"))?;
    let work = WorkDir::new("soak")?;
    let pair = SimAndAdapter::new(&work, WARMUP)?;
    let adapter = pair.spawn_adapter(bin_dir, &work, &["--plant", PLANT, "--metrics-interval", "0.2"])?;
    let latest: Latest<Metrics> =
        Latest::subscribe(pair.adapter_port, topics::metrics_key(&PlantId::new(PLANT)?))?;
    let duration = (samples as f64 / 10.0).to_string();
    let mut sim = pair.spawn_sim(
        bin_dir,
        &work,
        &["--plant", PLANT, "--speed", "0", "--duration", &duration, "--truth-every", "1000"],
    )?;
    let progress = bar(samples, "soak");
    let started = Instant::now();
    let mut points = Vec::new();
    let mut next = soak.points.iter().copied().peekable();
    // 15 minutes, or 5000 samples a second for a longer run.
    let deadline = started + Duration::from_secs(900.max(samples / 5000));
    let (mut last_used, mut last_change) = (0, Instant::now());
    // (samples taken, RSS [KiB]) every READ_EVERY.
    let mut readings: Vec<(u64, u64)> = Vec::new();
    let mut last = None;
    let used_now = || latest.get().map_or(0, |m| m.samples_used);
    let timed_out =
        || format!("the soak took over {:?} ({} of {samples} samples)", deadline - started, used_now());
    wait_until(deadline, READ_EVERY, timed_out, || {
        let metrics = latest.get();
        let used = metrics.as_ref().map_or(0, |m| m.samples_used);
        progress.set_position(used);
        let pid = adapter.pid();
        readings.push((used, proc_status_field(pid, "VmRSS:")?));
        while next.peek().is_some_and(|&p| used >= p) {
            points.push(SoakPoint {
                samples: used,
                rss_mib: median_rss_before(&readings, used) / 1024.0,
                open_files: std::fs::read_dir(format!("/proc/{pid}/fd"))?.count() as u64,
                threads: proc_status_field(pid, "Threads:")?,
            });
            next.next();
        }
        if let (Some(m), None) = (metrics, next.peek()) {
            last = Some(m);
            return Ok(true);
        }
        if used != last_used {
            (last_used, last_change) = (used, Instant::now());
        }
        if !sim.running() && last_change.elapsed() > STALL {
            bail!("the simulator finished and the adapter stopped at {used} of {samples} samples");
        }
        Ok(false)
    })?;
    let last = last.ok_or_else(|| anyhow!("no metrics from the adapter"))?;
    progress.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    sim.wait_success(Duration::from_secs(60))?;
    let mut adapter = adapter;
    adapter.stop(Duration::from_secs(60))?;
    latest.close();
    let (first, end) = (warm_up_end(&points), &points[points.len() - 1]);
    let peak_kib = readings.iter().filter(|(used, _)| *used > first.samples).map(|r| r.1).max().unwrap_or(0);
    let figures = SoakFigures {
        samples,
        seconds,
        rss_growth_percent: (end.rss_mib / first.rss_mib - 1.0) * 100.0,
        rss_peak_growth_percent: (peak_kib as f64 / 1024.0 / first.rss_mib - 1.0) * 100.0,
        rss_readings: readings.len() as u64,
        open_files_growth: end.open_files as i64 - first.open_files as i64,
        threads_growth: end.threads as i64 - first.threads as i64,
        windows_expected: windows_on(last.samples_used),
        windows_solved: last.windows_solved,
        gaps: last.gaps,
        rejected: last.rejected.total(),
        points,
    };
    print(&figures);
    if let Some(path) = &soak.plot {
        plot(path, &figures, &readings)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(figures)
}

/// The point growth is counted from, the warm-up's end (the second): what a fresh process
/// allocates as it meets its first bursts is not growth. `points` is not empty.
fn warm_up_end(points: &[SoakPoint]) -> &SoakPoint {
    &points[1.min(points.len() - 1)]
}

/// Every RSS reading against the samples taken, with the ±5 % band around the warm-up's RSS.
fn plot(path: &Path, f: &SoakFigures, readings: &[(u64, u64)]) -> Result<()> {
    let warm_mib = warm_up_end(&f.points).rss_mib;
    let mib: Vec<(f64, f64)> =
        readings.iter().map(|&(used, kib)| (used as f64, kib as f64 / 1024.0)).collect();
    let band = |factor: f64, label: &str| Curve {
        label: label.into(),
        color: RGBColor(150, 150, 150),
        dashed: true,
        points: vec![(0.0, warm_mib * factor), (f.samples as f64, warm_mib * factor)],
    };
    let curves = [
        Curve {
            label: "RSS, every 100 ms".into(),
            color: RGBColor(31, 119, 180),
            dashed: false,
            points: mib,
        },
        band(1.05, "warm-up RSS + 5 %"),
        band(0.95, "warm-up RSS - 5 %"),
    ];
    let title = format!(
        "lifelong-adapter soak: {} samples in {:.0} s, RSS {:+.1} % after the warm-up (peak {:+.1} %)",
        f.samples, f.seconds, f.rss_growth_percent, f.rss_peak_growth_percent
    );
    line_chart(path, &title, "samples taken", "resident memory [MiB]", &curves)
}

/// The median RSS [KiB] of the readings over the last tenth of the samples up to `used`
/// (the last reading at least).
fn median_rss_before(readings: &[(u64, u64)], used: u64) -> f64 {
    let mut window: Vec<f64> =
        readings.iter().filter(|(u, _)| *u >= used - used / 10 && *u <= used).map(|r| r.1 as f64).collect();
    if window.is_empty() {
        window.extend(readings.last().map(|r| r.1 as f64));
    }
    percentile(&window, 0.5)
}

fn print(f: &SoakFigures) {
    print_rows(
        &format!(
            "soak: one lifelong-adapter process, {} samples in {:.0} s; RSS {:+.1} % (peak {:+.1} %), \
             open files {:+}, threads {:+} after the warm-up (the second row); windows {} of {}, gaps {}, \
             refused {}. RSS: median of the readings (every 100 ms, {} in all) over the last tenth of \
             the samples up to the row",
            f.samples,
            f.seconds,
            f.rss_growth_percent,
            f.rss_peak_growth_percent,
            f.open_files_growth,
            f.threads_growth,
            f.windows_solved,
            f.windows_expected,
            f.gaps,
            f.rejected,
            f.rss_readings
        ),
        &["samples", "RSS MiB", "open files", "threads"],
        &f.points,
        |p| {
            vec![
                p.samples.to_string(),
                format!("{:.1}", p.rss_mib),
                p.open_files.to_string(),
                p.threads.to_string(),
            ]
        },
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use lifelong::adaptation::AdapterConfig;
    use lifelong::model_file::ModelFile;
    use lifelong::scenario::Scenario;
    use lifelong::service::{AdapterCore, SimCore};

    #[test]
    fn a_points_rss_is_the_median_over_its_last_tenth() {
        let readings = [(10, 900), (85, 5000), (91, 100), (95, 300), (99, 200), (100, 400), (120, 7000)];
        // 91..=100: 100, 300, 200, 400 (the nearest rank of an even count is the upper one).
        assert_eq!(median_rss_before(&readings, 100), 300.0);
        // 99..=110: 200, 400.
        assert_eq!(median_rss_before(&readings, 110), 400.0);
        // None in 45..=50: the last reading.
        assert_eq!(median_rss_before(&readings, 50), 7000.0);
    }

    #[test]
    fn the_window_count_is_the_adapters() {
        let file = ModelFile::from_json(include_str!("../../models/esn.json")).unwrap();
        for seconds in [1.5, 15.0, 16.3] {
            let config = AdapterConfig {
                warmup: WARMUP as usize,
                horizon: HORIZON as usize,
                adapt_between_s: Some([0.0, f64::INFINITY]),
                ..AdapterConfig::default()
            };
            let mut core = AdapterCore::new(&file, config).unwrap();
            let scenario = Scenario { duration_s: seconds, ..Scenario::paper() };
            let n = scenario.samples() as u64;
            let windows =
                SimCore::new(&scenario).filter(|(io, _)| core.handle_sample(io).unwrap().is_some()).count();
            assert_eq!(windows as u64, windows_on(n), "{n} samples");
        }
    }
}
