//! `lifelong control`: the MPC in closed loop on a drifting simulated plant, with the
//! unadapted model, the model adapted online inside the loop (the default setting and the
//! paper's), the model retrained on the drifted plant, and PI loops; the tracking table.

use crate::eval::read_model;
use crate::files::read_text;
use crate::plants::{check_system, shipped_model};
use crate::plot::{line_chart, Curve, BEST, MODEL, TRUTH, TUNED};
use anyhow::{Context, Result};
use clap::Args;
use lifelong::adaptation::Preset;
use lifelong::control::Dither;
use lifelong::experiment::closed_loop::{control_plans, run_plans, ControlRow, ControlScenario, LoopTrace};
use lifelong::plant::System;
use plotters::style::RGBColor;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Run a closed-loop scenario (scenarios/control/<plant>.toml: setpoint steps, measured
/// disturbances, the benchmark drift, the suite's measurement noise) once per row: the MPC on
/// the unadapted model, on the model adapted online by the adapter inside the loop (the
/// default setting and `--preset paper`'s), on the model retrained on the drifted plant, each
/// with and without offset-free action; the adapted loop and the unadapted one again with a
/// dither of 2 % of each manipulated input's range; and one PI loop per controlled output
/// tuned by the SIMC rule. Deterministic for the scenario's seed (solve times aside).
#[derive(Debug, Args)]
pub struct ControlArgs {
    /// The plant: reactor2 (the default) or quadtank; chooses the default scenario and models.
    #[arg(long, value_name = "SYSTEM")]
    system: Option<System>,
    /// Closed-loop scenario [default: scenarios/control/<system>.toml].
    #[arg(long, value_name = "FILE")]
    scenario: Option<PathBuf>,
    /// Model the controller starts with [default: the plant's shipped lstm].
    #[arg(long, value_name = "FILE")]
    model: Option<PathBuf>,
    /// Model retrained on the drifted plant [default: the plant's shipped lstm-retrained].
    #[arg(long, value_name = "FILE")]
    retrained: Option<PathBuf>,
    /// Print `{"rows": [...]}` instead of the table.
    #[arg(long)]
    json: bool,
    /// Write the figures (controlled outputs with setpoints, manipulated inputs with limits).
    #[arg(long, value_name = "DIR")]
    figures: Option<PathBuf>,
}

#[derive(Serialize)]
struct Report<'a> {
    rows: Vec<&'a ControlRow>,
}

pub fn run(args: ControlArgs) -> Result<()> {
    let system = args.system.unwrap_or_default();
    let model_path = args.model.clone().unwrap_or_else(|| shipped_model(system, "lstm"));
    let file = read_model(&model_path)?;
    let system = check_system(&file, args.system)?;
    let retrained_path = args.retrained.clone().unwrap_or_else(|| shipped_model(system, "lstm-retrained"));
    let retrained = if retrained_path.exists() { Some(read_model(&retrained_path)?) } else { None };
    let scenario_path =
        args.scenario.clone().unwrap_or_else(|| PathBuf::from(format!("scenarios/control/{system}.toml")));
    let scenario = ControlScenario::from_toml(&read_text(&scenario_path)?)
        .with_context(|| format!("{}: refused", scenario_path.display()))?;
    if scenario.plant.system != system {
        anyhow::bail!("{} runs {}, the model is of {system}", scenario_path.display(), scenario.plant.system);
    }
    let adapters: Vec<(String, _)> =
        [Preset::Default, Preset::Paper].iter().map(|p| (p.name().to_string(), p.config())).collect();
    let dither = Dither {
        period_samples: 10,
        amplitude: scenario
            .control
            .manipulated
            .iter()
            .map(|m| (m.name.clone(), 0.02 * (m.max - m.min)))
            .collect(),
        seed: scenario.plant.seed,
    };
    let plans = control_plans(&scenario, &file, retrained.as_ref(), &adapters, Some(dither));
    let rows = run_plans(&plans, &file)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&Report { rows: rows.iter().map(|r| &r.0).collect() })?);
    } else {
        print_table(&scenario, &rows);
    }
    if let Some(dir) = &args.figures {
        figures(dir, &scenario, &rows)?;
    }
    Ok(())
}

fn cells(map: &std::collections::BTreeMap<String, f64>, names: &[String]) -> String {
    names
        .iter()
        .chain(std::iter::once(&"avg".to_string()))
        .map(|n| format!("{:.3}", map[n] * 1e3))
        .collect::<Vec<_>>()
        .join(" | ")
}

fn print_table(scenario: &ControlScenario, rows: &[(ControlRow, LoopTrace)]) {
    let names: Vec<String> = scenario.control.controlled.iter().map(|c| c.name.clone()).collect();
    println!(
        "Closed loop on {} ({}): ISE [1e-3 s] of the normalised tracking error from {} s to the drift's start at {} s, and after its end at {} s",
        scenario.plant.system,
        scenario.name,
        scenario.warmup_s,
        scenario.drift_start(),
        scenario.drift_end()
    );
    println!();
    let cols =
        names.iter().chain(std::iter::once(&"avg".to_string())).cloned().collect::<Vec<_>>().join(" | ");
    println!("controller | model | offset-free | before drift {cols} | after drift {cols} | violations | held | solve ms median / p99 | iterations | versions taken / refused | open-loop error after [1e-5]");
    println!("{}", vec!["---"; 3 + 2 * (names.len() + 1) + 6].join(" | "));
    for (row, _) in rows {
        println!(
            "{} | {} | {} | {} | {} | {} | {} | {:.2} / {:.2} | {} | {} / {} | {}",
            row.controller,
            row.model,
            if row.offset_free { "yes" } else { "no" },
            cells(&row.ise_before_drift, &names),
            cells(&row.ise_after_drift, &names),
            row.violations,
            row.held,
            row.solve_ms_median,
            row.solve_ms_p99,
            row.iterations_median,
            row.versions_taken,
            row.versions_refused,
            row.open_loop_error_after.map_or("-".into(), |e| format!("{e:.2}")),
        );
    }
    for (_, trace) in rows {
        for l in &trace.pi {
            println!(
                "PI tuning (SIMC): output {} by input {}: K = {:.4}, T = {:.1} s, Kc = {:.4}, Ti = {:.1} s",
                l.output, l.input, l.gain, l.time_constant, l.kc, l.ti
            );
        }
    }
}

const GREY: RGBColor = RGBColor(120, 120, 120);

fn figures(dir: &Path, scenario: &ControlScenario, rows: &[(ControlRow, LoopTrace)]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
    let system = scenario.plant.system;
    let shown: Vec<(&ControlRow, &LoopTrace, RGBColor)> = rows
        .iter()
        .filter(|(r, _)| r.offset_free && !r.controller.contains("dither") && r.model != "adapted (paper)")
        .zip([MODEL, TUNED, BEST, GREY, TRUTH].into_iter().cycle())
        .map(|((r, t), c)| (r, t, c))
        .collect();
    let label = |r: &ControlRow| format!("{} {}", r.controller, r.model);
    // One curve per row shown of the signal `series` picks from a trace.
    let rows_of = |series: &dyn Fn(&LoopTrace) -> Vec<(f64, f64)>| -> Vec<Curve> {
        shown
            .iter()
            .map(|(r, t, color)| Curve { label: label(r), color: *color, dashed: false, points: series(t) })
            .collect()
    };
    for (i, c) in scenario.control.controlled.iter().enumerate() {
        let mut curves = rows_of(&|t| t.times.iter().zip(&t.outputs).map(|(&x, y)| (x, y[i])).collect());
        if let Some((_, t, _)) = shown.first() {
            curves.push(Curve {
                label: "setpoint".into(),
                color: RGBColor(0, 0, 0),
                dashed: true,
                points: t.times.iter().zip(&t.reference).map(|(&x, y)| (x, y[i])).collect(),
            });
        }
        let path = dir.join(format!("control-{system}-{}.png", c.name));
        line_chart(
            &path,
            &format!("{system}: {} in closed loop (offset-free)", c.name),
            "t [s]",
            &c.name,
            &curves,
        )?;
    }
    for (i, m) in scenario.control.manipulated.iter().enumerate() {
        let mut curves = rows_of(&|t| t.times.iter().zip(&t.manipulated).map(|(&x, u)| (x, u[i])).collect());
        if let Some((_, t, _)) = shown.first() {
            let (t0, t1) = (t.times[0], t.times[t.times.len() - 1]);
            for (name, v) in [("min", m.min), ("max", m.max)] {
                curves.push(Curve {
                    label: name.into(),
                    color: RGBColor(0, 0, 0),
                    dashed: true,
                    points: vec![(t0, v), (t1, v)],
                });
            }
        }
        let path = dir.join(format!("control-{system}-{}.png", m.name));
        line_chart(&path, &format!("{system}: {} with its limits", m.name), "t [s]", &m.name, &curves)?;
    }
    Ok(())
}
