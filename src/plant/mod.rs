//! The benchmark plant: reactor 2 of the paper (eq. 7, Table I), its drifts and its simulation.
//!
//! Pure numerics: nothing here reads or writes files.

mod drift;
mod parameters;
mod reactor;
mod simulate;

pub use drift::{Change, ChangeEntry, DriftError, DriftSchedule, Shape, ShapeKind};
pub use parameters::{ParameterName, Parameters, UnknownParameter};
pub use reactor::{
    derivative, Input, State, DEFAULT_INITIAL_STATE, INPUT_NAMES, N_INPUTS, N_OUTPUTS, OUTPUT_NAMES,
};
pub use simulate::{simulate, Plant, SAMPLES_PER_SECOND, SUBSTEPS_PER_SAMPLE, TAU};
