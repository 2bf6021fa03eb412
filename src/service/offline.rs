//! The adapter run offline on a recording: the recorded io samples fed, in recorded order, to
//! the same [`AdapterCore`] the daemon runs, and the updates compared with the recorded ones.

use super::adapter::{AdapterCore, CoreError};
use crate::adaptation::AdapterConfig;
use crate::messages::{decode, Rejections, Weights};
use crate::model_file::ModelFile;
use crate::recording::Recording;
use crate::topics::{io_key, weights_key, PlantId};
use std::collections::BTreeMap;

/// What an offline run gave.
#[derive(Debug, Clone, PartialEq)]
pub struct OfflineReport {
    /// io messages fed.
    pub io_messages: usize,
    /// Those refused, by reason.
    pub rejected: Rejections,
    /// Every update produced, in order.
    pub produced: Vec<Weights>,
    /// Weight messages in the recording (decodable ones).
    pub recorded: usize,
    /// Recorded versions reproduced exactly.
    pub matched: usize,
    /// Recorded versions produced differently, with the first difference.
    pub mismatches: Vec<(u64, String)>,
    /// Recorded versions not produced at all.
    pub missing: Vec<u64>,
}

impl OfflineReport {
    /// True when every recorded version was reproduced, bit for bit.
    pub fn reproduced(&self) -> bool {
        self.recorded > 0 && self.matched == self.recorded
    }
}

/// The first difference between two updates other than the wall-clock solve time, comparing
/// numbers bit for bit; `None` when they are the same.
pub fn update_difference(a: &Weights, b: &Weights) -> Option<String> {
    let bits = |x: Option<f64>| x.map(f64::to_bits);
    if a.version != b.version || a.seq_end != b.seq_end || a.t.to_bits() != b.t.to_bits() {
        return Some(format!(
            "version/seq_end/t {}/{}/{} against {}/{}/{}",
            a.version, a.seq_end, a.t, b.version, b.seq_end, b.t
        ));
    }
    if a.theta.len() != b.theta.len() {
        return Some(format!("{} weights against {}", a.theta.len(), b.theta.len()));
    }
    if let Some(i) = a.theta.iter().zip(&b.theta).position(|(x, y)| x.to_bits() != y.to_bits()) {
        return Some(format!("theta[{i}] {} against {}", a.theta[i], b.theta[i]));
    }
    if bits(a.cost_before) != bits(b.cost_before) || bits(a.cost_after) != bits(b.cost_after) {
        return Some(format!(
            "costs {:?}/{:?} against {:?}/{:?}",
            a.cost_before, a.cost_after, b.cost_before, b.cost_after
        ));
    }
    if (a.iterations, a.termination, a.accepted, a.guarded, &a.model)
        != (b.iterations, b.termination, b.accepted, b.guarded, &b.model)
    {
        return Some("iterations, termination, accepted, guarded or model differ".into());
    }
    let candidate_bits =
        |c: &Option<Vec<f64>>| c.as_ref().map(|c| c.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
    if candidate_bits(&a.candidate) != candidate_bits(&b.candidate) {
        return Some("the gated candidates differ".into());
    }
    None
}

/// Runs the adapter of `file` with `config` on the io samples of `plant` in `recording` and
/// compares its updates with the recorded weights of `plant`.
///
/// # Errors
/// [`CoreError::Config`] if the settings are invalid.
pub fn adapt_recording(
    recording: &Recording,
    file: &ModelFile,
    config: AdapterConfig,
    plant: &PlantId,
) -> Result<OfflineReport, CoreError> {
    let mut core = AdapterCore::new(file, config)?;
    let mut produced = Vec::new();
    let io = io_key(plant);
    let mut io_messages = 0;
    for m in recording.on_topic(&io) {
        io_messages += 1;
        if let Ok(Some(update)) = core.handle_payload(&m.data) {
            produced.push(update);
        }
    }
    let weights = weights_key(plant);
    let recorded: BTreeMap<u64, Weights> = recording
        .on_topic(&weights)
        .filter_map(|m| decode::<Weights>(&m.data).ok())
        .map(|w| (w.version, w))
        .collect();
    let by_version: BTreeMap<u64, &Weights> = produced.iter().map(|w| (w.version, w)).collect();
    let mut report = OfflineReport {
        io_messages,
        rejected: core.counters().rejected,
        produced: Vec::new(),
        recorded: recorded.len(),
        matched: 0,
        mismatches: Vec::new(),
        missing: Vec::new(),
    };
    for (version, want) in &recorded {
        match by_version.get(version) {
            Some(got) => match update_difference(got, want) {
                None => report.matched += 1,
                Some(why) => report.mismatches.push((*version, why)),
            },
            None => report.missing.push(*version),
        }
    }
    report.produced = produced;
    Ok(report)
}
