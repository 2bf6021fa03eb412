//! lifelong: lifelong learning of recurrent neural network plant models.

pub mod models;
