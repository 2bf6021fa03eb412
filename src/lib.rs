//! lifelong: lifelong learning of recurrent neural network plant models.
//!
//! # Layout
//! * [`plant`]: reactor 2 of the benchmark, its parameter drifts and its sampled simulation.
//! * [`rng`]: the seeded random generator behind every random choice, stable across versions.
//! * [`data`]: the excitation protocol, sequence files, datasets, normalisation and the error
//!   measure every table uses.
//!
//! The library does no I/O: it parses and writes text it is handed. Files, processes and
//! networks belong to the binaries.

pub mod data;
pub mod models;
pub mod plant;
pub mod rng;
pub mod scenario;
pub mod schemas;
