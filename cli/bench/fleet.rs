//! The fleet section's figures: how many plants one adapter process keeps up with. The section
//! that measures them is still to come; until then the report carries `"fleet": null` and
//! `"fleet_max_plants": null`, which are the only nulls it may hold.
//!
//! To add it: a `run(&Sizes, &Path) -> Result<FleetFigures>` here that prints its table, a
//! size field in [`super::Sizes`], and its result passed to [`super::BenchReport::new`] in
//! [`super::run`] instead of `None`.

use serde::Serialize;

/// What the fleet section measures.
#[derive(Debug, Clone, Serialize)]
// Constructed only once the section exists.
#[allow(dead_code)]
pub struct FleetFigures {
    /// The most plants one `lifelong-adapter --plants` process served while keeping up.
    pub max_plants: u64,
}
