//! A model's one-step function `(x, u) → (x⁺, y)` as an ONNX graph of standard operators.
//!
//! Inputs `x` `[N, n_x]` (the model's state, in the model's own normalised units) and `u`
//! `[N, n_u]`; outputs `x_next` `[N, n_x]` and `y` `[N, n_y]`. `N` is symbolic, so a runtime
//! steps any number of states at once, a row each. `u` and `y` are in physical units, the model
//! file's normalisation written as operators, unless [`OnnxOptions::normalised`]. Every tensor
//! is DOUBLE; the operators are those of the default domain at [`OPSET_VERSION`] (MatMul, Add,
//! Sub, Mul, Div, Sigmoid, Tanh, Slice, Concat). The graph's metadata name the signals, τ, the
//! weights version and the initial state (see `metadata`).
//!
//! # Layout
//! * `proto`: the ONNX protobuf messages, hand-written for prost.
//! * `graph`: the graph under construction and its few operators.
//! * `lstm`, `gru`, `esn`, `nnarx`: each family's step.
//! * `scaling`: the normalisation as operators.
//! * `metadata`: the `metadata_props` entries.

pub mod proto;

mod esn;
mod graph;
mod gru;
mod lstm;
mod metadata;
mod nnarx;
mod scaling;

use super::ExportError;
use crate::model_file::ModelFile;
use crate::models::{AnyModel, RecurrentModel};
use graph::Graph;
use prost::Message;
use proto::tensor_shape_proto::{dimension, Dimension};
use proto::{
    data_type, type_proto, GraphProto, ModelProto, OperatorSetIdProto, TensorShapeProto, TypeProto,
    ValueInfoProto,
};

/// The version of the default ONNX operator set the graph uses (ONNX 1.12 and later read it).
pub const OPSET_VERSION: i64 = 17;
/// The ONNX IR version written, the one that goes with [`OPSET_VERSION`].
pub const IR_VERSION: i64 = 8;
/// The largest file written: protobuf readers refuse a message of 2 GiB or more.
pub const MAX_BYTES: u64 = (1 << 31) - 1;
/// Name of the batch dimension of every input and output.
pub const BATCH: &str = "N";

/// How the graph is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct OnnxOptions {
    /// `u` and `y` in the model's normalised units (each in `[-1, 1]` over its range) instead of
    /// physical ones.
    pub normalised: bool,
    /// The version of the weights, recorded in the metadata (0: the model file's own).
    pub weights_version: u64,
}

/// What a family's step computes: the names of the next state and of the normalised output.
pub(crate) struct Step {
    x_next: String,
    y: String,
}

/// The encoded ONNX file of `file`'s model.
///
/// # Errors
/// [`ExportError::TooLarge`] for a model whose weights do not fit in one protobuf message.
pub fn to_bytes(file: &ModelFile, options: &OnnxOptions) -> Result<Vec<u8>, ExportError> {
    let model = to_model(file, options)?;
    let bytes = model.encode_to_vec();
    if bytes.len() as u64 > MAX_BYTES {
        return Err(ExportError::TooLarge {
            family: file.model.family().to_string(),
            bytes: bytes.len() as u64,
        });
    }
    Ok(bytes)
}

/// The ONNX model of `file`'s model, before encoding.
///
/// # Errors
/// [`ExportError::TooLarge`] if the weights alone would make a file over [`MAX_BYTES`]; it is
/// checked before they are copied.
pub fn to_model(file: &ModelFile, options: &OnnxOptions) -> Result<ModelProto, ExportError> {
    check_size(file.model.family().to_string(), weight_count(&file.model))?;
    let model = &file.model;
    let mut g = Graph::default();
    let u = if options.normalised {
        "u".to_string()
    } else {
        scaling::normalise_input(&mut g, &file.normalisation, "u")
    };
    let step = match model {
        AnyModel::Lstm(m) => lstm::step(&mut g, m, "x", &u),
        AnyModel::Gru(m) => gru::step(&mut g, m, "x", &u),
        AnyModel::Esn(m) => esn::step(&mut g, m, "x", &u),
        AnyModel::Nnarx(m) => nnarx::step(&mut g, m, "x", &u),
    };
    let y = if options.normalised {
        step.y
    } else {
        scaling::denormalise_output(&mut g, &file.normalisation, &step.y)
    };
    g.rename(&step.x_next, "x_next");
    g.rename(&y, "y");
    let units =
        if options.normalised { "normalised, each in [-1, 1] over its range" } else { "physical units" };
    let (nx, nu, ny) = (model.n_states(), model.n_inputs(), model.n_outputs());
    let state = "the model's state, in its normalised units";
    let graph = GraphProto {
        node: g.nodes,
        name: format!("{}_step", model.family()),
        initializer: g.initializers,
        doc_string: format!(
            "One step of a {} model of {}: (x, u) -> (x_next, y).",
            model.family(),
            file.signals.name
        ),
        input: vec![
            value("x", nx, state.to_string()),
            value("u", nu, format!("inputs {}, {units}", file.signals.input_names().join(", "))),
        ],
        output: vec![
            value("x_next", nx, format!("{state}, after the step")),
            value(
                "y",
                ny,
                format!(
                    "outputs {}, {units}, measured before u acts",
                    file.signals.output_names().join(", ")
                ),
            ),
        ],
    };
    Ok(ModelProto {
        ir_version: IR_VERSION,
        producer_name: "lifelong".into(),
        producer_version: env!("CARGO_PKG_VERSION").into(),
        domain: String::new(),
        model_version: options.weights_version as i64,
        doc_string: "A lifelong plant model: x_next = f(x, u), y = g(x).".into(),
        graph: Some(graph),
        opset_import: vec![OperatorSetIdProto { domain: String::new(), version: OPSET_VERSION }],
        metadata_props: metadata::entries(file, options),
    })
}

/// Values the graph holds as constants: the weights and, for the ESN, the reservoir.
fn weight_count(model: &AnyModel) -> u64 {
    let fixed = match model {
        AnyModel::Esn(m) => {
            let n = m.config().units as u64;
            n * n + n * model.n_inputs() as u64 + n
        }
        _ => 0,
    };
    model.n_params() as u64 + fixed
}

/// Refuses `values` doubles that would make a file over [`MAX_BYTES`].
fn check_size(family: String, values: u64) -> Result<(), ExportError> {
    let bytes = values.saturating_mul(8);
    if bytes > MAX_BYTES {
        return Err(ExportError::TooLarge { family, bytes });
    }
    Ok(())
}

/// A DOUBLE `[N, width]` graph input or output.
fn value(name: &str, width: usize, doc_string: String) -> ValueInfoProto {
    let dim = |value| Dimension { value: Some(value) };
    let shape = TensorShapeProto {
        dim: vec![
            dim(dimension::Value::DimParam(BATCH.into())),
            dim(dimension::Value::DimValue(width as i64)),
        ],
    };
    let tensor = type_proto::Tensor { elem_type: data_type::DOUBLE, shape: Some(shape) };
    ValueInfoProto {
        name: name.into(),
        r#type: Some(TypeProto { value: Some(type_proto::Value::TensorType(tensor)) }),
        doc_string,
    }
}

#[cfg(test)]
mod tests;
