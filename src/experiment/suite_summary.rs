//! One line per plant and setting over a whole suite, what a sweep over many seeds is read
//! for: how many drift runs reach the reduction targeted, how far below the unadapted error a
//! drift typically ends, the worst run of each kind, and whether the plants that do not drift
//! were left alone. A setting is compared with another on these, not on one seed's rows.

use super::suite::SuiteRow;
use crate::plant::System;

/// The reduction every drift of the suite is asked to reach: 95 % below the unadapted error.
pub const REDUCTION_TARGET: f64 = 0.95;

/// A figure and the run it comes from.
#[derive(Debug, Clone, PartialEq)]
pub struct RunFigure {
    /// The figure.
    pub value: f64,
    /// The scenario's name.
    pub scenario: String,
    /// The seed drawn, `None` for the scenario file's own.
    pub seed: Option<u64>,
}

/// A setting over one plant's scenarios of a suite.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SettingSummary {
    /// The plant.
    pub system: System,
    /// The setting's label.
    pub setting: String,
    /// Runs of a scenario whose parameters drift.
    pub drift_runs: usize,
    /// Those ending at least [`REDUCTION_TARGET`] below the unadapted error.
    pub drifts_at_target: usize,
    /// The geometric mean over the drift runs of the adapted over the unadapted error after
    /// the drift: the share of the drift's error a typical run leaves, which one run's luck
    /// moves less than a count of runs over a threshold.
    pub typical_share: Option<f64>,
    /// The drift run with the lowest reduction.
    pub worst_reduction: Option<RunFigure>,
    /// The drift run with the highest harm ratio.
    pub worst_drift_harm: Option<RunFigure>,
    /// Runs of a scenario that does not drift.
    pub still_runs: usize,
    /// The still run with the highest adapted over unadapted error at its end.
    pub worst_still_end: Option<RunFigure>,
    /// The still run with the highest harm ratio.
    pub worst_still_harm: Option<RunFigure>,
    /// Windows put in force over every still run: on a plant that does not drift any is a
    /// change the data did not ask for.
    pub still_windows_in_force: usize,
}

/// What a scenario of the suite is: its plant, and whether its parameters drift.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioKind {
    /// The scenario's name, as in its rows.
    pub name: String,
    /// Its plant.
    pub system: System,
    /// Whether any parameter drifts.
    pub drifts: bool,
}

/// One summary per plant and setting, in the order they first appear in `rows`; rows of a
/// scenario missing from `kinds` are left out.
pub fn summarise(rows: &[SuiteRow], kinds: &[ScenarioKind]) -> Vec<SettingSummary> {
    let mut summaries: Vec<(SettingSummary, f64)> = Vec::new();
    for row in rows {
        let Some(kind) = kinds.iter().find(|k| k.name == row.scenario) else { continue };
        let at = summaries.iter().position(|(s, _)| s.system == kind.system && s.setting == row.setting);
        let (summary, log_share_sum) = match at {
            Some(i) => &mut summaries[i],
            None => {
                let summary = SettingSummary {
                    system: kind.system,
                    setting: row.setting.clone(),
                    ..Default::default()
                };
                summaries.push((summary, 0.0));
                summaries.last_mut().expect("just pushed")
            }
        };
        let score = &row.score;
        let figure = |value: f64| RunFigure { value, scenario: row.scenario.clone(), seed: row.seed };
        if kind.drifts {
            summary.drift_runs += 1;
            summary.drifts_at_target += usize::from(score.reduction >= REDUCTION_TARGET);
            *log_share_sum += (score.adapted_after.avg / score.unadapted_after.avg).ln();
            keep_lowest(&mut summary.worst_reduction, figure(score.reduction));
            keep_highest(&mut summary.worst_drift_harm, figure(score.harm_ratio));
        } else {
            summary.still_runs += 1;
            summary.still_windows_in_force += score.accepted;
            keep_highest(
                &mut summary.worst_still_end,
                figure(score.adapted_after.avg / score.unadapted_after.avg),
            );
            keep_highest(&mut summary.worst_still_harm, figure(score.harm_ratio));
        }
    }
    summaries
        .into_iter()
        .map(|(mut summary, log_share_sum)| {
            if summary.drift_runs > 0 {
                summary.typical_share = Some((log_share_sum / summary.drift_runs as f64).exp());
            }
            summary
        })
        .collect()
}

/// Keeps `figure` in `slot` if it is the first or higher than the one there; the first of
/// equal figures stays.
fn keep_highest(slot: &mut Option<RunFigure>, figure: RunFigure) {
    if slot.as_ref().is_none_or(|kept| figure.value > kept.value) {
        *slot = Some(figure);
    }
}

/// Keeps `figure` in `slot` if it is the first or lower than the one there.
fn keep_lowest(slot: &mut Option<RunFigure>, figure: RunFigure) {
    if slot.as_ref().is_none_or(|kept| figure.value < kept.value) {
        *slot = Some(figure);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::OutputErrors;
    use crate::experiment::{EndRatios, ScenarioScore};

    fn errors(avg: f64) -> OutputErrors {
        OutputErrors::new(&["y"], vec![avg])
    }

    fn row(scenario: &str, seed: u64, setting: &str, adapted: f64, unadapted: f64, harm: f64) -> SuiteRow {
        SuiteRow {
            scenario: scenario.into(),
            seed: Some(seed),
            model: None,
            setting: setting.into(),
            retrained_model: None,
            score: ScenarioScore {
                unadapted_before: errors(1.0),
                unadapted_after: errors(unadapted),
                adapted_after: errors(adapted),
                reduction: 1.0 - adapted / unadapted,
                ratio_to_before: adapted,
                solve_ms_median: 0.5,
                solve_ms_p99: 0.7,
                updates: 10,
                accepted: if adapted > unadapted { 3 } else { 0 },
                harm_ratio: harm,
                harm_at_s: 110.0,
                retrained_after: None,
                ends: EndRatios::new(200.0, errors(adapted), &errors(adapted), &errors(1.0), None),
            },
        }
    }

    #[test]
    fn a_summary_counts_the_drifts_at_the_target_and_keeps_each_kind_s_worst_run() {
        let kinds = [
            ScenarioKind { name: "ramp".into(), system: System::Reactor2, drifts: true },
            ScenarioKind { name: "still".into(), system: System::Reactor2, drifts: false },
        ];
        let rows = [
            row("ramp", 7, "default", 1.0, 100.0, 1.0),
            row("ramp", 8, "default", 10.0, 100.0, 1.3),
            row("still", 7, "default", 1.0, 1.0, 1.0),
            row("still", 8, "default", 1.2, 1.0, 1.6),
            row("ramp", 7, "paper", 6.0, 100.0, 2.0),
            row("unknown", 7, "paper", 1.0, 1.0, 9.0),
        ];
        let summaries = summarise(&rows, &kinds);
        assert_eq!(summaries.len(), 2);
        let default = &summaries[0];
        assert_eq!(
            (default.setting.as_str(), default.drift_runs, default.drifts_at_target),
            ("default", 2, 1)
        );
        // The geometric mean of 1 % and 10 % of the unadapted error.
        assert!((default.typical_share.unwrap() - 0.1f64.sqrt() * 0.1).abs() < 1e-12);
        let worst = default.worst_reduction.as_ref().unwrap();
        assert_eq!((worst.seed, (worst.value * 100.0).round()), (Some(8), 90.0));
        assert_eq!(default.worst_drift_harm.as_ref().unwrap().value, 1.3);
        assert_eq!(default.still_runs, 2);
        assert_eq!(default.worst_still_end.as_ref().unwrap().seed, Some(8));
        assert_eq!(default.worst_still_harm.as_ref().unwrap().value, 1.6);
        assert_eq!(default.still_windows_in_force, 3);
        // A setting with no still run, and the row of a scenario not in the suite left out.
        let paper = &summaries[1];
        assert_eq!((paper.drift_runs, paper.drifts_at_target, paper.still_runs), (1, 0, 0));
        assert!(paper.worst_still_harm.is_none() && paper.worst_drift_harm.as_ref().unwrap().value == 2.0);
    }
}
