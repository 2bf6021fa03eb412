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
//! * [`supervisor`]: child processes started, signalled, reaped and killed on drop, for the
//!   demo, the benchmarks and the tests that run the services as processes.
//!
//! The library's engine does no I/O: it parses and writes text it is handed (and recordings on
//! any reader or writer it is handed). Files and networks belong to the binaries; the one
//! exception is [`supervisor`], which starts the service binaries for the CLI and the tests.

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
pub mod supervisor;
pub mod topics;
pub mod training;
