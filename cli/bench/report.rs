//! The `--json` object: the headline figures flat at the top (what a comparison of machines
//! reads first), then every section's figures and the machine. It is checked to hold no null,
//! so that a NaN (which serde_json writes as null) never passes as a figure.

use super::fleet::FleetFigures;
use super::latency::LatencyFigures;
use super::machine::Machine;
use super::memory::MemoryFigures;
use super::mhe::MheFigures;
use super::recorder::RecorderFigures;
use super::registry::RegistryFigures;
use super::soak::SoakFigures;
use anyhow::{bail, Context, Result};
use serde::Serialize;
use serde_json::Value;

#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// `full`, `quick` or `smoke`.
    pub run: &'static str,
    pub seconds: f64,
    /// Plants at 10 Hz one adapter process keeps up with.
    pub fleet_max_plants: u64,
    /// One MHE update, LSTM, N = 10, μ = 0.1 [ms].
    pub mhe_solve_ms_median: f64,
    /// One MHE update, LSTM, N = 10, the default setting (its probation included) [ms].
    pub mhe_default_solve_ms_median: f64,
    /// io sample latency on loopback, 99th percentile [ms].
    pub sample_latency_p99_ms: f64,
    /// io sample latency on loopback, median [ms].
    pub sample_latency_median_ms: f64,
    /// The recording writer in process [messages/s].
    pub recorder_msgs_per_s: f64,
    /// Through Zenoh into the recorder service, a lower bound [messages/s].
    pub recorder_zenoh_msgs_per_s: f64,
    /// Adapter RSS at the longest run over the shortest.
    pub adapter_rss_ratio: f64,
    /// RSS per further adapter [KiB].
    pub adapter_per_plant_kib: f64,
    /// RSS per plant of a fleet of idle plants, each past the filling of what it holds [KiB].
    pub idle_fleet_per_plant_kib: f64,
    /// The process's RSS holding that fleet (10 000 plants in a full run) [MiB].
    pub idle_fleet_rss_mib: f64,
    /// RSS growth per plant of one `lifelong-adapter` process holding a fleet of idle plants
    /// registered over Zenoh (10 000 in a full run), its declarations included [KiB].
    pub registry_per_plant_kib: f64,
    /// That process's RSS [MiB].
    pub registry_rss_mib: f64,
    pub machine: Machine,
    /// Each section's figures under the section's name.
    #[serde(flatten)]
    pub sections: Sections,
}

/// The figures of every section, in the order they run.
#[derive(Debug, Clone, Serialize)]
pub struct Sections {
    pub memory: MemoryFigures,
    pub mhe: MheFigures,
    pub recorder: RecorderFigures,
    pub latency: LatencyFigures,
    pub fleet: FleetFigures,
    pub registry: RegistryFigures,
    pub soak: SoakFigures,
}

impl BenchReport {
    pub fn new(run: &'static str, seconds: f64, machine: Machine, sections: Sections) -> Result<Self> {
        let Sections { memory, mhe, recorder, latency, fleet, registry, .. } = &sections;
        Ok(Self {
            run,
            seconds,
            fleet_max_plants: fleet.max_plants,
            mhe_solve_ms_median: mhe.lstm_n10_median("paper").context("no LSTM N = 10 row")?,
            mhe_default_solve_ms_median: mhe
                .lstm_n10_median("default")
                .context("no LSTM row for the default setting")?,
            sample_latency_p99_ms: latency.p99_ms,
            sample_latency_median_ms: latency.median_ms,
            recorder_msgs_per_s: recorder.in_process.msgs_per_s,
            recorder_zenoh_msgs_per_s: recorder.zenoh.recorded_msgs_per_s,
            adapter_rss_ratio: memory.ratio_last_to_first,
            adapter_per_plant_kib: memory.per_plant_kib,
            idle_fleet_per_plant_kib: memory.idle_fleet_per_plant_kib,
            idle_fleet_rss_mib: memory.idle_fleet_rss_mib,
            registry_per_plant_kib: registry.per_plant_kib,
            registry_rss_mib: registry.rss_mib,
            machine,
            sections,
        })
    }

    /// The pretty-printed object, refused if a figure is missing or not finite.
    pub fn to_json(&self) -> Result<String> {
        let value = serde_json::to_value(self)?;
        let mut nulls = Vec::new();
        find_nulls(&value, String::new(), &mut nulls);
        if !nulls.is_empty() {
            bail!("figures missing or not finite: {}", nulls.join(", "));
        }
        Ok(serde_json::to_string_pretty(&value)? + "\n")
    }
}

/// JSON pointers of every null in `value`.
fn find_nulls(value: &Value, at: String, out: &mut Vec<String>) {
    match value {
        Value::Null => out.push(at),
        Value::Array(items) => {
            items.iter().enumerate().for_each(|(i, v)| find_nulls(v, format!("{at}/{i}"), out))
        }
        Value::Object(map) => map.iter().for_each(|(k, v)| find_nulls(v, format!("{at}/{k}"), out)),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::find_nulls;

    #[test]
    fn nulls_are_found_by_pointer() {
        let v = serde_json::json!({"a": 1.0, "b": [2.0, null], "fleet": null, "c": {"d": f64::NAN}});
        let mut nulls = Vec::new();
        find_nulls(&v, String::new(), &mut nulls);
        nulls.sort();
        assert_eq!(nulls, ["/b/1", "/c/d", "/fleet"]);
    }
}
