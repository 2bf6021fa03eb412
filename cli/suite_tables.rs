//! The tables `lifelong sweep --suite` prints: every row, each scenario's worst seed, and each
//! setting over the whole suite.

use crate::suite::SuiteReport;
use lifelong::experiment::{summarise, RunFigure, ScenarioKind, SuiteRow, REDUCTION_TARGET};

/// Every row: one per scenario, seed and setting.
pub(crate) fn print_table(report: &SuiteReport) {
    println!("Scenario suite ({}): average MSE [1e-5] against the noise-free plant", report.model);
    println!(
        "(after: at the run's end; × before: over the unadapted error before the drift; × retrained: over the model retrained on the plant at the scenario's end; drift's end: the weights in force then)"
    );
    println!(
        "| scenario | setting | before drift | after, unadapted | after, retrained | after, adapted | reduction | × before | × retrained | drift's end [s] | drift's end: × before | drift's end: × retrained | solve median [ms] | harm ratio (at) | accepted |"
    );
    println!("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    let optional = |v: Option<f64>| v.map_or_else(String::new, |v| format!("{v:.2}"));
    for row in &report.rows {
        let s = &row.score;
        let scenario =
            row.seed.map_or_else(|| row.scenario.clone(), |seed| format!("{} (seed {seed})", row.scenario));
        println!(
            "| {scenario} | {} | {:.2} | {:.2} | {} | {:.2} | {:.1} % | {:.2} | {} | {} | {:.2} | {} | {:.3} | {:.2} ({:.0} s) | {}/{} |",
            row.setting,
            s.unadapted_before.avg * 1e5,
            s.unadapted_after.avg * 1e5,
            optional(s.retrained_after.as_ref().map(|r| r.avg * 1e5)),
            s.adapted_after.avg * 1e5,
            s.reduction * 100.0,
            s.ratio_to_before,
            optional(s.ends.ratio_to_retrained),
            s.ends.drift_end_s,
            s.ends.ratio_to_before_at_drift_end,
            optional(s.ends.ratio_to_retrained_at_drift_end),
            s.solve_ms_median,
            s.harm_ratio,
            s.harm_at_s,
            s.accepted,
            s.updates
        );
    }
}

/// Each scenario and setting at its worst seed: for a drift the lowest reduction, the highest
/// ratio to the before-drift error and the seeds that reach 95 %; for a plant that does not
/// drift the highest adapted over unadapted error at the end; for both the highest harm ratio.
pub(crate) fn print_worst_seeds(report: &SuiteReport, kinds: &[ScenarioKind]) {
    let mut groups: Vec<(&str, &str, Vec<&SuiteRow>)> = Vec::new();
    for row in &report.rows {
        match groups.iter_mut().find(|(s, t, _)| *s == row.scenario && *t == row.setting) {
            Some((_, _, rows)) => rows.push(row),
            None => groups.push((&row.scenario, &row.setting, vec![row])),
        }
    }
    let most =
        |rows: &[&SuiteRow], f: fn(&SuiteRow) -> f64| rows.iter().map(|r| f(r)).fold(f64::MIN, f64::max);
    println!();
    println!("Worst seed of each scenario and setting");
    println!("| scenario | setting | seeds | worst reduction, or adapted / unadapted at the end | worst × before | seeds at 95 % | worst harm ratio |");
    println!("| --- | --- | ---: | ---: | ---: | ---: | ---: |");
    for (scenario, setting, rows) in groups {
        let harm = most(&rows, |r| r.score.harm_ratio);
        if kinds.iter().any(|k| k.name == scenario && !k.drifts) {
            let end = most(&rows, |r| r.score.adapted_after.avg / r.score.unadapted_after.avg);
            println!("| {scenario} | {setting} | {} | {end:.2} × | | | {harm:.2} |", rows.len());
        } else {
            let reduction = -most(&rows, |r| -r.score.reduction);
            let ratio = most(&rows, |r| r.score.ratio_to_before);
            let met = rows.iter().filter(|r| r.score.reduction >= REDUCTION_TARGET).count();
            println!(
                "| {scenario} | {setting} | {} | {:.1} % | {ratio:.2} | {met}/{} | {harm:.2} |",
                rows.len(),
                reduction * 100.0,
                rows.len()
            );
        }
    }
}

/// Each plant and setting over every run of the suite (see [`summarise`]): what settings are
/// compared on when the suite ran on many seeds.
pub(crate) fn print_setting_summaries(report: &SuiteReport, kinds: &[ScenarioKind]) {
    println!();
    println!("Each setting over the suite (typical share: the geometric mean over the drift runs of the adapted over the unadapted error)");
    println!("| plant | setting | drift runs at {:.0} % | typical share | worst reduction | worst drift harm | still runs | worst still end | worst still harm | still windows in force |", REDUCTION_TARGET * 100.0);
    println!("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    for s in summarise(&report.rows, kinds) {
        let share = s.typical_share.map_or_else(String::new, |share| format!("{:.2} %", share * 100.0));
        let at_target =
            if s.drift_runs > 0 { format!("{}/{}", s.drifts_at_target, s.drift_runs) } else { String::new() };
        let in_force = if s.still_runs > 0 { s.still_windows_in_force.to_string() } else { String::new() };
        println!(
            "| {} | {} | {at_target} | {share} | {} | {} | {} | {} | {} | {in_force} |",
            s.system,
            s.setting,
            cell(s.worst_reduction.as_ref(), |v| format!("{:.1} %", v * 100.0)),
            cell(s.worst_drift_harm.as_ref(), |v| format!("{v:.2}")),
            s.still_runs,
            cell(s.worst_still_end.as_ref(), |v| format!("{v:.2} ×")),
            cell(s.worst_still_harm.as_ref(), |v| format!("{v:.2}")),
        );
    }
}

/// A figure and the run it comes from, e.g. `88.4 % (reactor2-04-kB-ramp, seed 12)`; empty
/// when there is none.
fn cell(figure: Option<&RunFigure>, value: impl Fn(f64) -> String) -> String {
    figure.map_or_else(String::new, |f| match f.seed {
        Some(seed) => format!("{} ({}, seed {seed})", value(f.value), f.scenario),
        None => format!("{} ({})", value(f.value), f.scenario),
    })
}
