//! Section 6: a fleet registered over Zenoh. One `lifelong-adapter --plants 'idle-*'` process
//! and one `lifelong-sim --plants M --speed 0`: every plant announces itself, the adapter makes
//! its state and declares its keys and token, the simulator feeds each plant the warm-up and
//! the windows that fill what it holds (its probation trials) as fast as the adapter takes
//! them, and then every plant is idle, as between windows. The figure is the adapter process's
//! resident memory then: what 10 000 plants cost in the daemon, its Zenoh declarations included
//! (the in-process `Fleet` of the memory section leaves those out).

use super::fleet::{adapter_config, spawn_fleet_adapter, windows_per_plant};
use super::latest::proc_status_field;
use super::procs::{SimAndAdapter, WorkDir};
use super::stats::print_rows;
use super::Sizes;
use anyhow::{anyhow, bail, Context, Result};
use lifelong::plant::reactor2::TAU;
use serde::Serialize;
use services_common::supervisor::Supervised;
use std::path::Path;
use std::time::{Duration, Instant};

/// Plant ids `idle-0000` ...; the adapter's name.
const PREFIX: &str = "idle";
/// How often the adapter's fleet status is looked at.
const STATUS_POLL: Duration = Duration::from_millis(100);

/// What the section measures.
#[derive(Debug, Clone, Serialize)]
pub struct RegistryFigures {
    pub plants: u64,
    /// Windows each plant closed: enough to fill what it holds, and one more.
    pub windows_each: u64,
    pub windows_solved: u64,
    /// From the simulator's start to every plant having its adapter state [s].
    pub register_s: f64,
    /// From then to every window solved [s].
    pub feed_s: f64,
    /// The adapter process's resident memory before any plant, and with every plant idle.
    pub rss_empty_mib: f64,
    pub rss_mib: f64,
    /// RSS growth from the empty adapter per plant [KiB].
    pub per_plant_kib: f64,
}

pub fn run(sizes: &Sizes, bin_dir: &Path) -> Result<RegistryFigures> {
    let plants = sizes.registry_plants;
    let config = adapter_config();
    // The simulator's run: the warm-up, the windows that fill the adapter's state and one more,
    // and a sample to spare.
    let windows = config.windows_until_full() + 1;
    let duration_s = (config.warmup + windows * config.horizon + 1) as f64 * TAU;
    let windows_each = windows_per_plant(duration_s)?;
    eprintln!("registry: {plants} plants over Zenoh, {windows_each} windows each, then idle");
    let work = WorkDir::new("registry")?;
    let pair = SimAndAdapter::new(&work, config.warmup as u64)?;
    let (mut adapter, latest) = spawn_fleet_adapter(&pair, bin_dir, &work, PREFIX)?;
    let status = |_: &Supervised| latest.get().is_some();
    adapter.wait_for(Duration::from_secs(60), STATUS_POLL, "publish its fleet status", status)?;
    let rss_empty_kib = proc_status_field(adapter.pid(), "VmRSS:")?;
    let started = Instant::now();
    let (plants_s, duration) = (plants.to_string(), duration_s.to_string());
    let flags = [
        "--plant",
        PREFIX,
        "--plants",
        &plants_s,
        "--speed",
        "0",
        "--duration",
        &duration,
        "--truth-every",
        "1000",
    ];
    let bound = Duration::from_secs(900);
    let mut sim = pair.spawn_sim_waiting(bin_dir, &work, &flags, bound)?;
    let counted = |_: &Supervised| latest.get().map(|s| s.plants) == Some(plants);
    adapter.wait_for(bound, STATUS_POLL, &format!("count {plants} plants"), counted)?;
    let register_s = started.elapsed().as_secs_f64();
    sim.wait_success(bound).context("the simulator")?;
    let wanted = windows_each * plants;
    let solved = |_: &Supervised| latest.get().is_some_and(|s| s.windows_solved >= wanted && s.backlog == 0);
    adapter.wait_for(bound, STATUS_POLL, &format!("solve {wanted} windows"), solved)?;
    let feed_s = started.elapsed().as_secs_f64() - register_s;
    // Idle: the last updates published, their buffers returned, and the allocator's free pages
    // given back (at the adapter's first metrics period, 1 s, after one without a window).
    std::thread::sleep(Duration::from_secs(4));
    let rss_kib = proc_status_field(adapter.pid(), "VmRSS:")?;
    let status = latest.get().ok_or_else(|| anyhow!("no fleet status from the adapter"))?;
    adapter.stop(Duration::from_secs(60))?;
    latest.close();
    if status.plants != plants || status.plants_refused != 0 {
        bail!("the adapter holds {} plants ({} refused), not {plants}", status.plants, status.plants_refused);
    }
    let figures = RegistryFigures {
        plants,
        windows_each,
        windows_solved: status.windows_solved,
        register_s,
        feed_s,
        rss_empty_mib: rss_empty_kib as f64 / 1024.0,
        rss_mib: rss_kib as f64 / 1024.0,
        per_plant_kib: rss_kib.saturating_sub(rss_empty_kib) as f64 / plants as f64,
    };
    print(&figures);
    Ok(figures)
}

fn print(f: &RegistryFigures) {
    print_rows(
        "A fleet registered over Zenoh (one lifelong-adapter process, LSTM, default setting; fed until its state was full, then idle)",
        &["plants", "windows", "register s", "feed s", "RSS empty MiB", "RSS MiB", "KiB per plant"],
        &[f],
        |f| {
            vec![
                f.plants.to_string(),
                format!("{} of {}", f.windows_solved, f.windows_each * f.plants),
                format!("{:.1}", f.register_s),
                format!("{:.1}", f.feed_s),
                format!("{:.1}", f.rss_empty_mib),
                format!("{:.1}", f.rss_mib),
                format!("{:.1}", f.per_plant_kib),
            ]
        },
    );
}
