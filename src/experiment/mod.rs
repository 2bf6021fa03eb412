//! The paper's drift experiment (Section III-D) and any other scenario's: a plant run excited
//! by the data protocol while its parameters drift, the adapter updating during the drift; the
//! plant samples it is fed, and how the adapted model is scored. Everything here returns data;
//! what a table or a figure shows of it is the caller's.
//!
//! # Layout
//! * `samples`: [`scenario_samples`], what a scenario's simulator publishes.
//! * `run`: [`run_adaptation`], an adapter fed those samples, updating over an interval.
//! * `window`: [`export_window`], one window problem of such a run.
//! * `tracking`: [`track`], the error of the weights in force at each time against the plant
//!   as it is then.
//! * `scoring`: [`ScenarioValidation`] and [`score_scenario`], a scenario's before / after
//!   errors, its reduction, its harm ratio, and its errors at the drift's end and the run's
//!   end as ratios to the before-drift error and to the retrained model ([`EndRatios`]).
//! * `retrained`: [`RetrainRecipe`], the retrained baseline of a scenario: an LSTM trained
//!   from scratch on the plant at its end, and the key a cache keeps it under.
//! * `suite`: [`SuitePlant`], a directory's scenarios scored with several settings.
//! * `suite_summary`: [`summarise`], each setting over a whole suite, many seeds included.
//! * `settings`: [`RowSettings`], the adapter settings of the sweep's rows.
//! * `row`: [`SweepRow`], one row of Table III.
//! * `drift`: [`DriftExperiment`], a model and a scenario set up for the sweep's runs.
//! * `forgetting`: [`forgetting_rows`], the adapter fed a narrow band of inputs.
//! * `stationary`: [`stationary_rows`], the rows again on plants that do not drift.
//! * `sweep`: [`run_sweep`], all of the sweep's tables.
//! * `error`: [`SweepError`], why the sweep could not be run.
//! * `closed_loop`: the MPC in closed loop on a drifting plant, behind `lifelong control`.

pub mod closed_loop;
mod drift;
mod error;
mod forgetting;
mod retrained;
mod row;
mod run;
mod samples;
mod scoring;
mod settings;
mod stationary;
mod suite;
mod suite_summary;
mod sweep;
mod tracking;
mod window;

pub use drift::{DriftExperiment, Unadapted};
pub use error::SweepError;
pub use forgetting::{forgetting_rows, Forgetting, FORGETTING_MU};
pub use retrained::{RetrainError, RetrainRecipe};
pub use row::{prior_label, SweepRow, DEFAULT_LABEL};
pub use run::{run_adaptation, AdaptationRun};
pub use samples::scenario_samples;
pub use scoring::{
    score_scenario, EndRatios, ScenarioScore, ScenarioValidation, ScoringError, TRACKING_EVERY_S,
};
pub use settings::{RowSettings, PAPER_GRID, TUNED};
pub use stationary::{stationary_rows, StationaryRow};
pub use suite::{SuitePlant, SuiteRow, SuiteSetting};
pub use suite_summary::{summarise, RunFigure, ScenarioKind, SettingSummary, REDUCTION_TARGET};
pub use sweep::{run_sweep, SweepOutcome, SweepPlan, SweepReport};
pub use tracking::{track, weights_in_force, TrackedRun, Tracking};
pub use window::{export_window, WindowExportError};
