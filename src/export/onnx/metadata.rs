//! What the graph says about itself beside its operators: the model's `metadata_props`, so that
//! a runtime that loads only the `.onnx` file knows the signals, their units, the sampling time
//! and where to start the state.

use super::proto::StringStringEntryProto;
use super::OnnxOptions;
use crate::model_file::ModelFile;
use crate::models::RecurrentModel;

/// The entries, in a fixed order (see `docs/export.md` for each key).
pub(super) fn entries(file: &ModelFile, options: &OnnxOptions) -> Vec<StringStringEntryProto> {
    let json = |v: serde_json::Value| v.to_string();
    let names = |s: &[crate::signals::Signal]| json(s.iter().map(|s| s.name.clone()).collect());
    let units = |s: &[crate::signals::Signal]| json(s.iter().map(|s| s.unit.clone()).collect());
    let signals = &file.signals;
    let model = &file.model;
    let scaling = if options.normalised { "normalised" } else { "physical" };
    let pairs = [
        ("family", model.family().to_string()),
        ("plant", signals.name.clone()),
        ("input_names", names(&signals.inputs)),
        ("input_units", units(&signals.inputs)),
        ("output_names", names(&signals.outputs)),
        ("output_units", units(&signals.outputs)),
        ("tau", json(signals.tau.into())),
        ("weights_version", options.weights_version.to_string()),
        ("initial_state", json(model.initial_state().into())),
        ("io_scaling", scaling.to_string()),
        ("normalisation", serde_json::to_string(&file.normalisation).unwrap_or_default()),
    ];
    pairs.into_iter().map(|(key, value)| StringStringEntryProto { key: key.to_string(), value }).collect()
}
