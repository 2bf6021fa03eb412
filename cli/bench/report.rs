//! The `--json` object: the headline figures flat at the top (what a comparison of machines
//! reads first), then every section's figures and the machine. A run of some sections
//! (`--only`) writes the same keys for the sections it ran and leaves the others out, so that
//! one figure can be checked against a full report. It is checked to hold no null, so that a
//! NaN (which serde_json writes as null) never passes as a figure.

use super::fleet::FleetFigures;
use super::latency::LatencyFigures;
use super::machine::Machine;
use super::memory::MemoryFigures;
use super::mhe::MheFigures;
use super::mpc::MpcFigures;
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
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fleet_max_plants: Option<u64>,
    /// One MHE update, LSTM, N = 10, μ = 0.1 [ms].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mhe_solve_ms_median: Option<f64>,
    /// One MHE update, LSTM, N = 10, the default setting (its probation included) [ms].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mhe_default_solve_ms_median: Option<f64>,
    /// io sample latency on loopback, 99th percentile [ms].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sample_latency_p99_ms: Option<f64>,
    /// io sample latency on loopback, median [ms].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sample_latency_median_ms: Option<f64>,
    /// The recording writer in process [messages/s].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recorder_msgs_per_s: Option<f64>,
    /// Through Zenoh into the recorder service, a lower bound [messages/s].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recorder_zenoh_msgs_per_s: Option<f64>,
    /// Adapter RSS at the longest run over the shortest.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adapter_rss_ratio: Option<f64>,
    /// RSS per further adapter [KiB].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adapter_per_plant_kib: Option<f64>,
    /// RSS per plant of a fleet of idle plants, each past the filling of what it holds [KiB].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub idle_fleet_per_plant_kib: Option<f64>,
    /// The process's RSS holding that fleet (10 000 plants in a full run) [MiB].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub idle_fleet_rss_mib: Option<f64>,
    /// RSS growth per plant of one `lifelong-adapter` process holding a fleet of idle plants
    /// registered over Zenoh (10 000 in a full run), its declarations included [KiB].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub registry_per_plant_kib: Option<f64>,
    /// That process's RSS [MiB].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub registry_rss_mib: Option<f64>,
    /// The MPC step, reactor 2 LSTM, Np = 50, Nc = 10, median [ms].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mpc_step_ms_median: Option<f64>,
    /// Its 99th percentile [ms].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mpc_step_ms_p99: Option<f64>,
    /// io sample reaching lifelong-mpc to its command published, over Zenoh, p99 [ms].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mpc_command_latency_p99_ms: Option<f64>,
    pub machine: Machine,
    /// Each section's figures under the section's name.
    #[serde(flatten)]
    pub sections: Sections,
}

/// The figures of every section that ran, in the order they run.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Sections {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub memory: Option<MemoryFigures>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mhe: Option<MheFigures>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recorder: Option<RecorderFigures>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub latency: Option<LatencyFigures>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fleet: Option<FleetFigures>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub registry: Option<RegistryFigures>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub soak: Option<SoakFigures>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mpc: Option<MpcFigures>,
}

impl BenchReport {
    pub fn new(run: &'static str, seconds: f64, machine: Machine, sections: Sections) -> Result<Self> {
        let Sections { memory, mhe, recorder, latency, fleet, registry, mpc, .. } = &sections;
        let (mhe_solve_ms_median, mhe_default_solve_ms_median) = match mhe {
            Some(mhe) => (
                Some(mhe.lstm_n10_median("paper").context("no LSTM N = 10 row")?),
                Some(mhe.lstm_n10_median("default").context("no LSTM row for the default setting")?),
            ),
            None => (None, None),
        };
        Ok(Self {
            run,
            seconds,
            fleet_max_plants: fleet.as_ref().map(|f| f.max_plants),
            mhe_solve_ms_median,
            mhe_default_solve_ms_median,
            sample_latency_p99_ms: latency.as_ref().map(|l| l.p99_ms),
            sample_latency_median_ms: latency.as_ref().map(|l| l.median_ms),
            recorder_msgs_per_s: recorder.as_ref().map(|r| r.in_process.msgs_per_s),
            recorder_zenoh_msgs_per_s: recorder.as_ref().map(|r| r.zenoh.recorded_msgs_per_s),
            adapter_rss_ratio: memory.as_ref().map(|m| m.ratio_last_to_first),
            adapter_per_plant_kib: memory.as_ref().map(|m| m.per_plant_kib),
            idle_fleet_per_plant_kib: memory.as_ref().map(|m| m.idle_fleet_per_plant_kib),
            idle_fleet_rss_mib: memory.as_ref().map(|m| m.idle_fleet_rss_mib),
            registry_per_plant_kib: registry.as_ref().map(|r| r.per_plant_kib),
            registry_rss_mib: registry.as_ref().map(|r| r.rss_mib),
            mpc_step_ms_median: mpc.as_ref().map(|m| m.step_ms_median),
            mpc_step_ms_p99: mpc.as_ref().map(|m| m.step_ms_p99),
            mpc_command_latency_p99_ms: mpc.as_ref().map(|m| m.zenoh.latency_ms_p99),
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
