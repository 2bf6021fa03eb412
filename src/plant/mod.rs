//! The simulated benchmark plants: reactor 2 of the paper (eq. 7, Table I) and the quadruple
//! tank (Johansson 2000), their parameter drifts and their sampled simulation.
//!
//! [`System`] and [`SimulatedPlant`] show every plant as rows of numbers in its signals'
//! order; each plant's own arrays stay in its module. Pure numerics: nothing here reads or
//! writes files.

mod drift;
mod integrate;
pub mod quadtank;
pub mod reactor2;
mod system;

pub use drift::{Change, ChangeEntry, DriftError, DriftSchedule, NamedParameters, Shape, ShapeKind};
pub use system::{PlantParameters, SimulatedPlant, System, UnknownParameter, UnknownSystem};
