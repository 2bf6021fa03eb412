use super::proto::tensor_shape_proto::dimension::Value as Dim;
use super::proto::type_proto::Value as Type;
use super::*;
use std::collections::{HashMap, HashSet};

/// The operators the module documentation promises.
const OPERATORS: [&str; 9] = ["MatMul", "Add", "Sub", "Mul", "Div", "Sigmoid", "Tanh", "Slice", "Concat"];

fn shipped(name: &str) -> ModelFile {
    let path = format!("{}/models/{name}", env!("CARGO_MANIFEST_DIR"));
    ModelFile::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

fn shape(v: &ValueInfoProto) -> (i32, Vec<Dim>) {
    let Some(TypeProto { value: Some(Type::TensorType(t)) }) = &v.r#type else {
        panic!("{} has no tensor type", v.name)
    };
    let dims = t.shape.as_ref().unwrap().dim.iter().map(|d| d.value.clone().unwrap()).collect();
    (t.elem_type, dims)
}

fn batch(width: usize) -> (i32, Vec<Dim>) {
    (data_type::DOUBLE, vec![Dim::DimParam("N".into()), Dim::DimValue(width as i64)])
}

#[test]
fn every_shipped_family_decodes_with_its_inputs_outputs_and_metadata() {
    for name in ["lstm.json", "gru.json", "esn.json", "nnarx.json", "quadtank/nnarx.json"] {
        let file = shipped(name);
        for normalised in [false, true] {
            let options = OnnxOptions { normalised, weights_version: 7 };
            let bytes = to_bytes(&file, &options).unwrap();
            let model = ModelProto::decode(bytes.as_slice()).unwrap();
            assert_eq!((model.ir_version, model.model_version), (IR_VERSION, 7));
            assert_eq!(model.opset_import, vec![OperatorSetIdProto { domain: String::new(), version: 17 }]);
            let graph = model.graph.as_ref().unwrap();
            let m = &file.model;
            let names = |v: &[ValueInfoProto]| v.iter().map(|v| v.name.clone()).collect::<Vec<_>>();
            assert_eq!(names(&graph.input), ["x", "u"], "{name}");
            assert_eq!(names(&graph.output), ["x_next", "y"], "{name}");
            assert_eq!(shape(&graph.input[0]), batch(m.n_states()));
            assert_eq!(shape(&graph.input[1]), batch(m.n_inputs()));
            assert_eq!(shape(&graph.output[0]), batch(m.n_states()));
            assert_eq!(shape(&graph.output[1]), batch(m.n_outputs()));
            let meta: HashMap<_, _> =
                model.metadata_props.iter().map(|e| (e.key.as_str(), e.value.as_str())).collect();
            assert_eq!(meta["family"], m.family().name());
            assert_eq!(meta["weights_version"], "7");
            assert_eq!(meta["io_scaling"], if normalised { "normalised" } else { "physical" });
            assert_eq!(meta["tau"].parse::<f64>().unwrap(), file.signals.tau);
            let inputs: Vec<String> = serde_json::from_str(meta["input_names"]).unwrap();
            assert_eq!(inputs, file.signals.input_names());
            let outputs: Vec<String> = serde_json::from_str(meta["output_names"]).unwrap();
            assert_eq!(outputs, file.signals.output_names());
            let x0: Vec<f64> = serde_json::from_str(meta["initial_state"]).unwrap();
            assert_eq!(x0, m.initial_state());
            let n: crate::data::Normalisation = serde_json::from_str(meta["normalisation"]).unwrap();
            assert_eq!(n, file.normalisation);
        }
    }
}

#[test]
fn the_nodes_use_the_documented_operators_in_topological_order() {
    for name in ["lstm.json", "gru.json", "esn.json", "nnarx.json"] {
        let file = shipped(name);
        let model = to_model(&file, &OnnxOptions::default()).unwrap();
        let graph = model.graph.unwrap();
        let mut known: HashSet<String> = ["x", "u"].map(String::from).into();
        known.extend(graph.initializer.iter().map(|t| t.name.clone()));
        assert_eq!(known.len(), graph.initializer.len() + 2, "{name}: a constant's name repeats");
        for node in &graph.node {
            assert!(OPERATORS.contains(&node.op_type.as_str()), "{name}: {}", node.op_type);
            for input in &node.input {
                assert!(known.contains(input), "{name}: {} reads {input} before it is written", node.name);
            }
            for output in &node.output {
                assert!(known.insert(output.clone()), "{name}: {output} is written twice");
            }
        }
        assert!(known.contains("x_next") && known.contains("y"), "{name}");
    }
}

#[test]
fn the_constants_hold_every_weight() {
    // A double per weight (and per reservoir value), whatever the layout.
    for name in ["lstm.json", "gru.json", "esn.json", "nnarx.json"] {
        let file = shipped(name);
        let graph =
            to_model(&file, &OnnxOptions { normalised: true, weights_version: 0 }).unwrap().graph.unwrap();
        let doubles: usize = graph
            .initializer
            .iter()
            .filter(|t| t.data_type == data_type::DOUBLE && !t.dims.is_empty())
            .map(|t| t.raw_data.len() / 8)
            .sum();
        assert_eq!(doubles as u64, weight_count(&file.model), "{name}");
    }
}

#[test]
fn a_model_over_the_size_limit_is_refused_before_its_weights_are_copied() {
    assert!(check_size("esn".into(), MAX_BYTES / 8).is_ok());
    let err = check_size("esn".into(), MAX_BYTES / 8 + 1).unwrap_err();
    assert!(matches!(err, ExportError::TooLarge { .. }));
    assert!(err.to_string().contains("esn model needs 2147483648 bytes"), "{err}");
}
