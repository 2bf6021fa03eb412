//! The closed-loop table: each row one run, scored by its tracking error before and after the
//! drift, its limit violations, its solve times and the weight versions it took.

use std::collections::BTreeMap;

use serde::Serialize;

use super::run::{run_loop, ClosedLoopError, LoopController, LoopTrace};
use super::scenario::ControlScenario;
use crate::adaptation::AdapterConfig;
use crate::data::{generate_dataset, DatasetConfig, Normalisation};
use crate::evaluation::evaluate;
use crate::experiment::ScenarioValidation;
use crate::model_file::ModelFile;
use crate::stats::{median, percentile};

/// One row of the closed-loop table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControlRow {
    /// "mpc" or "pi", with a variant after a space ("mpc dither").
    pub controller: String,
    /// "unadapted", "adapted (default)", "adapted (paper)", "retrained", or for PI "none".
    pub model: String,
    /// Offset-free action (the PI's integral always is).
    pub offset_free: bool,
    /// τ Σ e² over the scored samples (from the warm-up on), e the normalised tracking error,
    /// per controlled output and their mean "avg".
    pub ise: BTreeMap<String, f64>,
    /// The same over the samples after the drift's end.
    pub ise_after_drift: BTreeMap<String, f64>,
    /// The same over the samples from the warm-up to the drift's start.
    pub ise_before_drift: BTreeMap<String, f64>,
    /// Commands outside a box or rate limit.
    pub violations: usize,
    /// Median MPC solve time (ms) (0 for PI).
    pub solve_ms_median: f64,
    /// 99th percentile of the MPC solve time (ms).
    pub solve_ms_p99: f64,
    /// Median Gauss-Newton iterations per step.
    pub iterations_median: f64,
    /// Steps that held the last command after a failed solve.
    pub held: usize,
    /// Weight versions the controller took.
    pub versions_taken: u64,
    /// Versions refused: not in force at the adapter, malformed or old, or worse on the check
    /// window.
    pub versions_refused: u64,
    /// The open-loop error [1e-5] of the model in force at the end on the drift split (the
    /// drift inputs on the plant at the run's end), `None` for PI.
    pub open_loop_error_after: Option<f64>,
}

/// One run to make: a label pair and its controller.
#[derive(Debug, Clone)]
pub struct RowPlan {
    /// The row's `controller`.
    pub controller: String,
    /// The row's `model`.
    pub model: String,
    /// The run's controller.
    pub run: LoopController,
    /// The scenario (the dither rows change its control section).
    pub scenario: ControlScenario,
}

fn errors(
    trace: &LoopTrace,
    measure: &Normalisation,
    cv: &[usize],
    names: &[String],
    tau: f64,
    from: f64,
    until: f64,
) -> BTreeMap<String, f64> {
    let mut sums = vec![0.0; cv.len()];
    for (k, &t) in trace.times.iter().enumerate() {
        if t < from || t >= until {
            continue;
        }
        for (i, &c) in cv.iter().enumerate() {
            let scale = 2.0 / (measure.output_max[c] - measure.output_min[c]);
            sums[i] += tau * ((trace.outputs[k][i] - trace.reference[k][i]) * scale).powi(2);
        }
    }
    let mut map: BTreeMap<String, f64> = names.iter().cloned().zip(sums.iter().copied()).collect();
    map.insert("avg".into(), sums.iter().sum::<f64>() / sums.len().max(1) as f64);
    map
}

/// Scores a trace; `measure` normalises the errors (the unadapted model's), `after` is the
/// adapted model's open-loop error after the run, if measured.
pub fn score(
    plan: &RowPlan,
    trace: &LoopTrace,
    measure: &Normalisation,
    open_loop_error_after: Option<f64>,
) -> ControlRow {
    let scenario = &plan.scenario;
    let signals = scenario.plant.system.signals();
    let names: Vec<String> = scenario.control.controlled.iter().map(|c| c.name.clone()).collect();
    let cv: Vec<usize> =
        names.iter().filter_map(|n| signals.outputs.iter().position(|s| &s.name == n)).collect();
    let tau = signals.tau;
    let end = f64::INFINITY;
    let (warmup, start, stop) = (scenario.warmup_s, scenario.drift_start(), scenario.drift_end());
    let offset_free = match &plan.run {
        LoopController::Mpc { offset_free, .. } => *offset_free,
        LoopController::Pi => true,
    };
    let (solve_ms_median, solve_ms_p99, iterations_median) = if trace.solve_ms.is_empty() {
        (0.0, 0.0, 0.0)
    } else {
        let iterations: Vec<f64> = trace.iterations.iter().map(|&i| i as f64).collect();
        (median(&trace.solve_ms), percentile(&trace.solve_ms, 0.99), median(&iterations))
    };
    ControlRow {
        controller: plan.controller.clone(),
        model: plan.model.clone(),
        offset_free,
        ise: errors(trace, measure, &cv, &names, tau, warmup, end),
        ise_after_drift: errors(trace, measure, &cv, &names, tau, stop.max(warmup), end),
        ise_before_drift: errors(trace, measure, &cv, &names, tau, warmup, start),
        violations: trace.violations,
        solve_ms_median,
        solve_ms_p99,
        iterations_median,
        held: trace.held,
        versions_taken: trace.swaps.taken,
        versions_refused: trace.swaps.not_accepted + trace.swaps.invalid + trace.swaps.worse,
        open_loop_error_after,
    }
}

/// The rows of the closed-loop table for `scenario`: the MPC on the unadapted model, adapted
/// online with each of `adapters` (name, settings), on `retrained` if given, each with and
/// without offset-free action; the adapted rows again with `dither` (the first adapter, offset-
/// free, if a dither is given); and the PI loops.
pub fn control_plans(
    scenario: &ControlScenario,
    unadapted: &ModelFile,
    retrained: Option<&ModelFile>,
    adapters: &[(String, AdapterConfig)],
    dither: Option<crate::control::Dither>,
) -> Vec<RowPlan> {
    let mut plans = Vec::new();
    let mpc = |file: &ModelFile, adapter: Option<&AdapterConfig>, offset_free| LoopController::Mpc {
        file: Box::new(file.clone()),
        adapter: adapter.map(|a| Box::new(a.clone())),
        offset_free,
    };
    for offset_free in [true, false] {
        let plan =
            |model: String, run| RowPlan { controller: "mpc".into(), model, run, scenario: scenario.clone() };
        plans.push(plan("unadapted".into(), mpc(unadapted, None, offset_free)));
        for (name, config) in adapters {
            plans.push(plan(format!("adapted ({name})"), mpc(unadapted, Some(config), offset_free)));
        }
        if let Some(r) = retrained {
            plans.push(plan("retrained".into(), mpc(r, None, offset_free)));
        }
    }
    if let (Some(dither), Some((name, config))) = (dither, adapters.first()) {
        let mut dithered = scenario.clone();
        dithered.control.dither = Some(dither);
        for (model, adapter) in [("unadapted".to_string(), None), (format!("adapted ({name})"), Some(config))]
        {
            plans.push(RowPlan {
                controller: "mpc dither".into(),
                model,
                run: mpc(unadapted, adapter, true),
                scenario: dithered.clone(),
            });
        }
    }
    plans.push(RowPlan {
        controller: "pi".into(),
        model: "none".into(),
        run: LoopController::Pi,
        scenario: scenario.clone(),
    });
    plans
}

/// Runs every plan and scores it; the adapted models' open-loop error is measured on the drift
/// split of `unadapted`'s dataset at the run's end.
///
/// # Errors
/// [`ClosedLoopError`] from the first run that cannot be made.
pub fn run_plans(
    plans: &[RowPlan],
    unadapted: &ModelFile,
) -> Result<Vec<(ControlRow, LoopTrace)>, ClosedLoopError> {
    let Some(first) = plans.first() else {
        return Ok(Vec::new());
    };
    let system = first.scenario.plant.system;
    let data = DatasetConfig::benchmark(system, unadapted.provenance.data_seed);
    let dataset = generate_dataset(&data);
    let (measure, washout) = (&dataset.manifest.normalisation, dataset.manifest.washout_samples);
    let validation = ScenarioValidation::new(&first.scenario.plant, &data, measure, washout);
    let mut rows = Vec::new();
    for plan in plans {
        let trace = run_loop(&plan.scenario, &plan.run)?;
        let after = match &trace.final_model {
            Some(m) => evaluate(m, &validation.after, measure, washout).ok().map(|e| e.avg * 1e5),
            None => None,
        };
        rows.push((score(plan, &trace, &unadapted.normalisation, after), trace));
    }
    Ok(rows)
}
