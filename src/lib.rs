//! lifelong: lifelong learning of recurrent neural network plant models.
//!
//! # Layout
//! * [`adaptation`]: the moving-horizon weight update: window problems, solver, adapter.
//! * [`control`]: model predictive control on the model in force, its estimator and its swaps.
//! * [`convergence`]: Proposition 1 measured on a plant that is the network itself.
//! * [`plant`]: reactor 2 of the benchmark, its parameter drifts and its sampled simulation.
//! * [`rng`]: the seeded random generator behind every random choice, stable across versions.
//! * [`data`]: the excitation protocol, sequence files, datasets (simulated or imported from
//!   logs), normalisation and the error measure every table uses.
//! * [`models`]: the recurrent model families behind one trait, with exact derivatives.
//! * [`training`]: offline training (Adam on subsequences, early stopping, L-BFGS polish).
//! * [`model_file`]: the trained-model file format (the training settings kept as data).
//! * [`export`]: a model in an interchange format (ONNX) for other runtimes, and the check
//!   vector to verify them with.
//! * [`evaluation`]: open-loop prediction and the table error measure.
//! * [`scenario`]: plant runs described in TOML.
//! * [`signals`]: a plant's inputs and outputs by name, unit and range, and its sampling time.
//! * [`schemas`]: how a JSON Schema is written (the catalogue of every format is `lifelong schemas`).
//! * [`messages`]: the messages the services exchange, with their checks: a leaf, which the
//!   services' cores convert to and from the engine's types.
//! * [`topics`]: the Zenoh key expressions of those messages and their schemas.
//! * [`service`]: the services' logic without the network (adapter daemon, simulator).
//! * [`recording`]: MCAP recordings of the messages, written and read.
//! * [`experiment`]: the drift experiments and the scenario suite behind `lifelong sweep`,
//!   returning typed rows.
//!
//! The library does no I/O: it parses and writes text it is handed (and recordings on any
//! reader or writer it is handed). Files, processes and networks belong to the binaries, which
//! are packages of their own (`lifelong-cli`, `lifelong-services`), so that a program that
//! depends on this crate pulls in no network, terminal or plotting crate.
//!
//! # Example
//!
//! A trained model file, its open-loop prediction of a plant's sequence, and the adapter that
//! keeps it accurate on the plant's samples (the paper's drift scenario on reactor 2; the
//! default setting, whose first update comes after its warm-up):
//!
//! ```
//! use lifelong::adaptation::{Adapter, AdapterConfig, Sample};
//! use lifelong::data::Sequence;
//! use lifelong::model_file::ModelFile;
//! use lifelong::scenario::Scenario;
//! use lifelong::service::SimCore;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! // A model as `lifelong train` writes it.
//! let file = ModelFile::from_json(include_str!("../models/lstm.json"))?;
//!
//! // 60 s of the plant, one sample every τ, in physical units.
//! let scenario = Scenario { duration_s: 60.0, ..Scenario::paper() };
//! let samples: Vec<_> = SimCore::new(&scenario).map(|(io, _truth)| io).collect();
//!
//! // The model's prediction of the plant's outputs from its inputs alone.
//! let sequence = Sequence {
//!     inputs: samples.iter().map(|s| s.u.clone()).collect(),
//!     outputs: samples.iter().map(|s| s.y.clone()).collect(),
//! };
//! let predicted = lifelong::evaluation::predict(&file, &sequence)?;
//! assert_eq!(predicted.len(), samples.len());
//!
//! // The adapter takes the samples one by one and publishes a new Θ every N of them.
//! let mut adapter = Adapter::for_model_file(&file, AdapterConfig::default())?;
//! let mut updates = Vec::new();
//! for s in &samples {
//!     let sample = Sample { seq: s.seq, t: s.t, u: s.u.clone(), y: s.y.clone() };
//!     if let Some(update) = adapter.push(&sample)? {
//!         updates.push(update);
//!     }
//! }
//! let last = updates.last().expect("60 s hold many windows");
//! assert_eq!(last.theta.len(), adapter.theta().len());
//! assert_eq!(adapter.version(), last.version);
//! # Ok(())
//! # }
//! ```

#![warn(missing_docs)]

pub mod adaptation;
pub mod control;
pub mod convergence;
pub mod data;
pub mod evaluation;
pub mod experiment;
pub mod export;
pub mod messages;
pub mod model_file;
pub mod models;
pub mod observer;
pub mod plant;
pub mod recording;
pub mod rng;
pub mod scenario;
pub mod schemas;
pub mod service;
pub mod signals;
pub mod stats;
pub mod topics;
pub mod training;
