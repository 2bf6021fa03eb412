//! Reactor 2 of the paper's benchmark (eq. 7, Table I): its equations, its parameters and its
//! sampled simulation. Arrays sized by its six inputs and four states stay in here.

mod equations;
mod parameters;
mod plant;

pub use equations::{
    derivative, Input, State, DEFAULT_INITIAL_STATE, INPUT_NAMES, N_INPUTS, N_OUTPUTS, OUTPUT_NAMES,
};
pub use parameters::{ParameterName, Parameters, UnknownParameter};
pub use plant::{simulate, Plant, SAMPLES_PER_SECOND, SUBSTEPS_PER_SAMPLE, TAU};
