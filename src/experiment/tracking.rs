//! Tracking error over a drift run: how well the weights in force at time t explain the plant
//! as it is at t. Table III scores only the last weights against the drifted plant; this shows
//! the way there, and what happens to a model that keeps adapting once the plant stops moving.

use crate::adaptation::Update;
use crate::data::{generate_dataset, DatasetConfig, Normalisation, Sequence, Split};
use crate::evaluation::evaluate;
use crate::model_file::ModelFile;
use crate::models::{ModelError, RecurrentModel};
use crate::plant::{PlantParameters, SimulatedPlant};

/// One adaptation run to follow: its label and its updates, in order.
pub struct TrackedRun<'a> {
    /// Legend entry.
    pub label: String,
    /// Every update of the run.
    pub updates: &'a [Update],
}

/// The average MSE [1e-5] of each run's weights in force at the times `times`, on the
/// drift-validation inputs with the plant's parameters at that time held constant (the
/// sequences the drift split has, simulated on the plant of that moment).
pub struct Tracking {
    /// Times (s).
    pub times: Vec<f64>,
    /// The unadapted model at each time.
    pub unadapted: Vec<f64>,
    /// Each run's model at each time, in the order of the runs given.
    pub runs: Vec<Vec<f64>>,
}

/// Scores `runs` every `every_s` seconds over [from, until] against `plant` as it is at each
/// time; `config` gives the drift split's inputs (its plant is replaced), `measure` the table's
/// normalisation.
///
/// # Errors
/// [`ModelError`] if a run's weights do not fit the model.
pub fn track(
    file: &ModelFile,
    runs: &[TrackedRun],
    plant: &SimulatedPlant,
    config: &DatasetConfig,
    measure: &Normalisation,
    washout: usize,
    [from, until, every_s]: [f64; 3],
) -> Result<Tracking, ModelError> {
    let mut tracking =
        Tracking { times: Vec::new(), unadapted: Vec::new(), runs: vec![Vec::new(); runs.len()] };
    let points = ((until - from) / every_s).floor() as usize;
    let mut model = file.clone();
    // The sequences of the plant last simulated, and the errors already measured on them: both
    // stay valid while the plant does not move, and a run's error while its weights do not.
    let mut simulated: Option<(PlantParameters, Vec<Sequence>)> = None;
    let mut unadapted: Option<f64> = None;
    let mut measured: Vec<Option<(&[f64], f64)>> = vec![None; runs.len()];
    for t in (0..=points).map(|i| from + i as f64 * every_s) {
        let parameters = plant.parameters_at(t);
        if simulated.as_ref().is_some_and(|(p, _)| *p != parameters) {
            simulated = None;
            unadapted = None;
            measured.iter_mut().for_each(|m| *m = None);
        }
        let (_, sequences) = simulated.get_or_insert_with(|| {
            let counts = [0, 0, config.counts[Split::Drift as usize]];
            let moment = DatasetConfig { counts, drifted: parameters, ..config.clone() };
            let mut dataset = generate_dataset(&moment);
            (parameters, std::mem::take(&mut dataset.sequences[Split::Drift as usize]))
        });
        let sequences = &*sequences;
        let unadapted = match unadapted {
            Some(error) => error,
            None => *unadapted.insert(evaluate(file, sequences, measure, washout)?.avg * 1e5),
        };
        tracking.times.push(t);
        tracking.unadapted.push(unadapted);
        for ((run, errors), last) in runs.iter().zip(&mut tracking.runs).zip(&mut measured) {
            let theta =
                weights_in_force(run.updates, t, |k| plant.sample_time(k)).unwrap_or(file.model.params());
            let error = match *last {
                Some((seen, error)) if seen == theta => error,
                _ if theta == file.model.params() => unadapted,
                _ => {
                    model.model.set_params(theta)?;
                    evaluate(&model, sequences, measure, washout)?.avg * 1e5
                }
            };
            *last = Some((theta, error));
            errors.push(error);
        }
    }
    Ok(tracking)
}

/// The weights in force at time `t`: those of the last update whose window ended by then
/// (sample k at `sample_time(k)`); `None` before the first.
pub fn weights_in_force(updates: &[Update], t: f64, sample_time: impl Fn(usize) -> f64) -> Option<&[f64]> {
    let last = updates.iter().rev().find(|u| sample_time(u.seq_end as usize) <= t)?;
    Some(&last.theta)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adaptation::TerminationReason;

    fn update(seq_end: u64, weight: f64) -> Update {
        Update {
            version: seq_end,
            seq_end,
            theta: vec![weight],
            cost_before: 1.0,
            cost_after: 0.5,
            iterations: 1,
            termination: TerminationReason::CostConverged,
            solve_ms: 0.1,
            accepted: true,
            guarded: false,
            candidate: None,
        }
    }

    #[test]
    fn the_weights_in_force_are_the_last_update_ended_by_then() {
        let updates = [update(1000, 1.0), update(1010, 2.0), update(1020, 3.0)];
        let at = |t| weights_in_force(&updates, t, |k| k as f64 / 10.0);
        assert_eq!(at(99.9), None);
        assert_eq!(at(100.0), Some(&[1.0][..]));
        assert_eq!(at(101.5), Some(&[2.0][..]));
        assert_eq!(at(250.0), Some(&[3.0][..]));
    }

    #[test]
    fn once_the_plant_has_drifted_the_error_is_table_two_after_the_drift() {
        let file = ModelFile::from_json(include_str!("../../models/lstm.json")).unwrap();
        let config = DatasetConfig::paper(file.provenance.data_seed);
        let dataset = generate_dataset(&config);
        let (measure, washout) = (&dataset.manifest.normalisation, dataset.manifest.washout_samples);
        let plant = crate::scenario::Scenario::paper().plant();
        let mut moved = update(1000, 0.0);
        moved.theta = file.model.params().to_vec();
        moved.theta[0] += 0.5;
        let moved = [moved];
        let runs = [TrackedRun { label: "moved".into(), updates: &moved }];
        let tracking = track(&file, &runs, &plant, &config, measure, washout, [50.0, 250.0, 100.0]).unwrap();
        assert_eq!(tracking.times, [50.0, 150.0, 250.0]);
        let drifted = &dataset.sequences[Split::Drift as usize];
        let table = evaluate(&file, drifted, measure, washout).unwrap().avg * 1e5;
        assert_eq!(tracking.unadapted[2], table);
        // Before the drift the plant is the nominal one: far better than after it.
        assert!(tracking.unadapted[0] < table / 10.0, "{:?}", tracking.unadapted);
        assert!(tracking.unadapted[0] < tracking.unadapted[1] && tracking.unadapted[1] < table);
        // Before its first update a run is the unadapted model; after it, its own weights.
        assert_eq!(tracking.runs[0][0], tracking.unadapted[0]);
        assert_ne!(tracking.runs[0][2], tracking.unadapted[2]);
    }
}
