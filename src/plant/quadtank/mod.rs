//! The quadruple tank (K. H. Johansson, IEEE TCST 2000) at its minimum-phase point P−: the
//! second benchmark plant, of another kind than reactor 2 (levels driven by pumps, two of four
//! states measured). Arrays sized by its two inputs and four states stay in here.

mod equations;
mod plant;

pub use equations::{
    derivative, output, Input, Output, Parameters, State, DEFAULT_INITIAL_STATE, INPUT_NAMES, N_INPUTS,
    N_OUTPUTS, N_STATES, OUTPUT_NAMES,
};
pub use plant::{simulate, Plant, SUBSTEPS_PER_SAMPLE, TAU};
