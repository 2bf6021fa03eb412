//! The sweep's stationary plants: each adapted configuration run again on plants that do not
//! drift while it adapts. Table III scores adaptation on a drifting plant, where lagging the
//! drift and wandering on the model's own error mix; here they come apart. With no drift at
//! all, any error above the unadapted model's is what adapting costs a model that is already
//! right; with kA held at its drifted value (from t = 0, or stepped to it at 100 s), what is
//! left after the adaptation is what it cannot gain even without a drift to follow.

use super::drift::DriftExperiment;
use super::error::SweepError;
use super::row::SweepRow;
use super::run::run_adaptation;
use super::samples::scenario_samples;
use crate::data::{OutputErrors, Sequence};
use crate::evaluation::evaluate;
use crate::plant::{Change, DriftSchedule, Shape, System};
use crate::scenario::Scenario;
use serde::Serialize;

/// One configuration on the three stationary plants.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StationaryRow {
    /// The row's label.
    pub prior: String,
    /// μ.
    pub mu: f64,
    /// N.
    #[serde(rename = "N")]
    pub n: usize,
    /// The plant never drifts; scored on the test split.
    pub no_drift: OutputErrors,
    /// kA at its drifted value from t = 0; scored on the drift split.
    pub drifted_from_start: OutputErrors,
    /// kA stepped to its drifted value at 100 s; scored on the drift split.
    pub step_at_100_s: OutputErrors,
}

/// The paper's drift changed into a hold of its end value from `t` on.
fn held_from(t: f64) -> Vec<Change> {
    DriftSchedule::paper()
        .drift
        .into_iter()
        .map(|change| {
            let to = match change.shape {
                Shape::Ramp { to, .. } | Shape::Step { to, .. } => to,
            };
            Change { shape: Shape::Step { t, to }, ..change }
        })
        .collect()
}

/// The stationary plants hold reactor 2's drift: another plant has none.
///
/// # Errors
/// [`SweepError::NoStationaryPlants`] for any other plant.
pub(super) fn has_stationary_plants(system: System) -> Result<(), SweepError> {
    match system {
        System::Reactor2 => Ok(()),
        system => Err(SweepError::NoStationaryPlants { system }),
    }
}

/// Runs every row's settings on the three plants, adapting over the experiment's interval;
/// the plants are reactor 2's, so the experiment's model must be too.
///
/// # Errors
/// [`SweepError::NoStationaryPlants`] for a model of another plant; [`SweepError`] if a row's
/// settings are invalid or the model cannot run.
pub fn stationary_rows(
    experiment: &DriftExperiment,
    rows: &[SweepRow],
) -> Result<Vec<StationaryRow>, SweepError> {
    has_stationary_plants(experiment.system())?;
    let file = experiment.file();
    let validation = experiment.validation();
    let (test, drift) = (&validation.before[..], &validation.after[..]);
    let [from, until] = experiment.adapt_between_s();
    let plant = |changes: Vec<Change>| scenario_samples(&Scenario { drift: changes, ..Scenario::paper() });
    let [still, from_start, stepped] = [plant(Vec::new()), plant(held_from(0.0)), plant(held_from(100.0))];
    let score = |row: &SweepRow, samples: &[_], sequences: &[Sequence]| -> Result<OutputErrors, SweepError> {
        let run = run_adaptation(file, &row.config, samples, from, until)?;
        Ok(evaluate(&run.adapted, sequences, &validation.measure, validation.washout)?)
    };
    rows.iter()
        .map(|row| {
            Ok(StationaryRow {
                prior: row.label(),
                mu: row.mu,
                n: row.n,
                no_drift: score(row, &still, test)?,
                drifted_from_start: score(row, &from_start, drift)?,
                step_at_100_s: score(row, &stepped, drift)?,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adaptation::{AdapterConfig, WindowLoss};
    use crate::data::{generate_dataset, DatasetConfig, Split};
    use crate::experiment::{AdaptationRun, RowSettings};
    use crate::model_file::ModelFile;

    #[test]
    fn the_held_plants_hold_the_papers_end_value() {
        let end = match DriftSchedule::paper().drift[0].shape {
            Shape::Ramp { to, .. } => to,
            Shape::Step { .. } => unreachable!("the paper's drift is a ramp"),
        };
        let held = held_from(100.0);
        assert_eq!(held.len(), 1);
        assert_eq!(held[0].shape, Shape::Step { t: 100.0, to: end });
        let plant = Scenario { drift: held, ..Scenario::paper() }.plant();
        assert_eq!(
            plant.parameters_at(99.9),
            Scenario { drift: Vec::new(), ..Scenario::paper() }.plant().parameters_at(0.0)
        );
        assert_eq!(crate::plant::NamedParameters::get_named(&plant.parameters_at(100.0), "kA"), Some(end));
    }

    #[test]
    fn without_updates_the_columns_are_table_two() {
        let file = ModelFile::from_json(include_str!("../../models/lstm.json")).unwrap();
        let dataset = generate_dataset(&DatasetConfig::paper(file.provenance.data_seed));
        let (measure, washout) = (&dataset.manifest.normalisation, dataset.manifest.washout_samples);
        let splits =
            [&dataset.sequences[Split::Test as usize][..], &dataset.sequences[Split::Drift as usize][..]];
        let before = evaluate(&file, splits[0], measure, washout).unwrap();
        let after = evaluate(&file, splits[1], measure, washout).unwrap();
        let experiment = |until: f64| {
            DriftExperiment::new(
                &file,
                System::Reactor2,
                Scenario::paper(),
                Some(until),
                RowSettings::default(),
            )
            .unwrap()
        };
        // A window longer than the whole run: the adapter never updates.
        let never = AdapterConfig { horizon: 5000, loss: WindowLoss::huber(0.1), ..AdapterConfig::paper() };
        let idle = AdaptationRun { updates: Vec::new(), adapted: file.clone() };
        let row = SweepRow { mu: 0.1, n: 10, ..SweepRow::new("scalar", never, &idle, before.clone()) };
        let rows = stationary_rows(&experiment(300.0), std::slice::from_ref(&row)).unwrap();
        assert_eq!(rows[0].prior, "scalar + Huber");
        assert_eq!(rows[0].no_drift, before);
        assert_eq!(rows[0].drifted_from_start, after);
        assert_eq!(rows[0].step_at_100_s, after);
        // With updates, adapting changes what the model predicts.
        let row = SweepRow { config: AdapterConfig { horizon: 10, ..row.config }, ..row };
        let adapted = stationary_rows(&experiment(110.0), &[row]).unwrap();
        assert_ne!(adapted[0].no_drift, before);
        assert!(adapted[0].step_at_100_s.avg < after.avg);
    }
}
