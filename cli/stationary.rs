//! The sweep's stationary plants: each adapted configuration run again on plants that do not
//! drift while it adapts. Table III scores adaptation on a drifting plant, where lagging the
//! drift and wandering on the model's own error mix; here they come apart. With no drift at
//! all, any error above the unadapted model's is what adapting costs a model that is already
//! right; with kA held at its drifted value (from t = 0, or stepped to it at 100 s), what is
//! left after the adaptation is what it cannot gain even without a drift to follow.

use crate::sweep::Row;
use anyhow::Result;
use lifelong::data::{Normalisation, OutputErrors, Sequence};
use lifelong::evaluation::evaluate;
use lifelong::experiment::{run_adaptation, scenario_samples};
use lifelong::model_file::ModelFile;
use lifelong::plant::{Change, DriftSchedule, Shape};
use lifelong::scenario::Scenario;
use serde::Serialize;

/// One configuration on the three stationary plants.
#[derive(Debug, Serialize)]
pub struct StationaryRow {
    prior: String,
    mu: f64,
    #[serde(rename = "N")]
    n: usize,
    /// The plant never drifts; scored on the test split.
    no_drift: OutputErrors,
    /// kA at its drifted value from t = 0; scored on the drift split.
    drifted_from_start: OutputErrors,
    /// kA stepped to its drifted value at 100 s; scored on the drift split.
    step_at_100_s: OutputErrors,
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

/// Runs every row's settings on the three plants, adapting for t in `adapt_between_s`.
pub fn stationary_rows(
    file: &ModelFile,
    rows: &[Row],
    [test, drift]: [&[Sequence]; 2],
    measure: &Normalisation,
    washout: usize,
    [from, until]: [f64; 2],
) -> Result<Vec<StationaryRow>> {
    let plant = |changes: Vec<Change>| scenario_samples(&Scenario { drift: changes, ..Scenario::paper() });
    let [still, from_start, stepped] = [plant(Vec::new()), plant(held_from(0.0)), plant(held_from(100.0))];
    let score = |row: &Row, samples: &[_], sequences: &[Sequence]| -> Result<OutputErrors> {
        let run = run_adaptation(file, &row.config, samples, from, until).map_err(anyhow::Error::msg)?;
        Ok(evaluate(&run.adapted, sequences, measure, washout)?)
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

/// The table, with the unadapted before-drift error the no-drift column is to be read against.
pub fn print_table(rows: &[StationaryRow], before: &OutputErrors) {
    println!(
        "\nStationary plants: the same adaptation on plants that do not drift while it runs (average MSE [1e-5]; unadapted before the drift: {:.2})",
        before.avg * 1e5
    );
    println!("| prior | μ | N | no drift (test split) | kA drifted from t = 0 | kA stepped at 100 s |");
    println!("| --- | ---: | ---: | ---: | ---: | ---: |");
    for r in rows {
        println!(
            "| {} | {} | {} | {:.2} | {:.2} | {:.2} |",
            r.prior,
            r.mu,
            r.n,
            r.no_drift.avg * 1e5,
            r.drifted_from_start.avg * 1e5,
            r.step_at_100_s.avg * 1e5
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lifelong::adaptation::{AdapterConfig, WindowLoss};
    use lifelong::data::{generate_dataset, DatasetConfig, Split};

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
        assert_eq!(lifelong::plant::NamedParameters::get_named(&plant.parameters_at(100.0), "kA"), Some(end));
    }

    #[test]
    fn without_updates_the_columns_are_table_two() {
        let file = crate::eval::read_model(std::path::Path::new("models/lstm.json")).unwrap();
        let dataset = generate_dataset(&DatasetConfig::paper(file.provenance.data_seed));
        let (measure, washout) = (&dataset.manifest.normalisation, dataset.manifest.washout_samples);
        let splits =
            [&dataset.sequences[Split::Test as usize][..], &dataset.sequences[Split::Drift as usize][..]];
        let before = evaluate(&file, splits[0], measure, washout).unwrap();
        let after = evaluate(&file, splits[1], measure, washout).unwrap();
        // A window longer than the whole run: the adapter never updates.
        let never = AdapterConfig { horizon: 5000, loss: WindowLoss::huber(0.1), ..AdapterConfig::paper() };
        let row = Row {
            prior: "scalar",
            loss: WindowLoss::huber(0.1),
            mu: 0.1,
            n: 10,
            solve_ms_median: 0.0,
            solve_ms_p99: 0.0,
            updates: 0,
            accepted: 0,
            guarded: 0,
            mse: before.clone(),
            config: never,
        };
        let rows =
            stationary_rows(&file, std::slice::from_ref(&row), splits, measure, washout, [100.0, 300.0])
                .unwrap();
        assert_eq!(rows[0].prior, "scalar + Huber");
        assert_eq!(rows[0].no_drift, before);
        assert_eq!(rows[0].drifted_from_start, after);
        assert_eq!(rows[0].step_at_100_s, after);
        // With updates, adapting changes what the model predicts.
        let row = Row { config: AdapterConfig { horizon: 10, ..row.config }, ..row };
        let adapted = stationary_rows(&file, &[row], splits, measure, washout, [100.0, 110.0]).unwrap();
        assert_ne!(adapted[0].no_drift, before);
        assert!(adapted[0].step_at_100_s.avg < after.avg);
    }
}
