//! `lifelong mhe`: standalone window problems: export one from the drift experiment, or solve
//! one and report cost, iterations and time, optionally against a general-purpose solver.

use crate::eval::read_model;
use crate::files::{read_text, write_atomic};
use anyhow::{bail, Context, Result};
use clap::Args;
use lifelong::adaptation::{
    reference_solve, AdapterConfig, LevenbergMarquardt, SolverSettings, WindowProblemFile,
};
use lifelong::experiment::{export_window, scenario_samples};
use lifelong::scenario::Scenario;
use lifelong::stats::median;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Export a window problem of the paper's drift experiment (model, state estimate, inputs,
/// outputs, μ, prior Θ; schemas/window-problem.schema.json), or solve one.
#[derive(Debug, Args)]
pub struct MheArgs {
    /// Write the problem of the first window ending at or after --at into FILE.
    #[arg(long, value_name = "FILE.json", conflicts_with = "solve")]
    export: Option<PathBuf>,
    /// Solve the problem in FILE.
    #[arg(long, value_name = "FILE.json")]
    solve: Option<PathBuf>,
    /// Model to adapt (export).
    #[arg(long, default_value = "models/lstm.json", value_name = "FILE")]
    model: PathBuf,
    /// N (export).
    #[arg(long, default_value_t = 10)]
    horizon: usize,
    /// μ (export).
    #[arg(long, default_value_t = 0.1)]
    mu: f64,
    /// Time in the drift run at which the window ends, in seconds (export); updates run from 100 s.
    #[arg(long, default_value_t = 150.0)]
    at: f64,
    /// Also solve with a general-purpose L-BFGS to a tight tolerance and compare (solve).
    #[arg(long)]
    reference: bool,
    /// Solve this many times and report the median time (solve).
    #[arg(long, default_value_t = 1)]
    repeat: usize,
    /// Print one JSON object (solve).
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Serialize)]
struct SolveReport {
    cost_before: f64,
    cost_after: f64,
    iterations: usize,
    termination: String,
    solve_ms: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    reference: Option<ReferenceReport>,
}

#[derive(Debug, Serialize)]
struct ReferenceReport {
    solver: &'static str,
    cost_after: f64,
    iterations: usize,
    solve_ms: f64,
    /// (cost_after − reference cost) / reference cost.
    relative_gap: f64,
}

pub fn run(args: MheArgs) -> Result<()> {
    match (&args.export, &args.solve) {
        (Some(path), None) => export(&args, path),
        (None, Some(path)) => solve(&args, path),
        _ => bail!("give --export FILE.json or --solve FILE.json"),
    }
}

fn export(args: &MheArgs, path: &Path) -> Result<()> {
    let file = read_model(&args.model)?;
    let config = AdapterConfig { horizon: args.horizon, mu: args.mu, ..AdapterConfig::paper() };
    let samples = scenario_samples(&Scenario::paper());
    let problem = export_window(&file, &config, &samples, 100.0, args.at)?;
    write_atomic(path, problem.to_json().as_bytes())?;
    eprintln!(
        "wrote {} (window ending at seq {}, N = {}, μ = {})",
        path.display(),
        problem.seq_end,
        args.horizon,
        args.mu
    );
    Ok(())
}

fn solve(args: &MheArgs, path: &Path) -> Result<()> {
    let file = WindowProblemFile::from_json(&read_text(path)?)
        .with_context(|| format!("{}: refused", path.display()))?;
    let mut model = file.model.model.clone();
    let start = file.problem.prior.clone();
    let mut solver = LevenbergMarquardt::new(SolverSettings::default());
    let mut times = Vec::new();
    let mut outcome = None;
    for _ in 0..args.repeat.max(1) {
        let o = solver.solve(&mut model, &file.problem, &start)?;
        times.push(o.seconds * 1e3);
        outcome = Some(o);
    }
    let outcome = outcome.context("no solve ran")?;
    let reference = if args.reference {
        let r = reference_solve(&mut model, &file.problem, &start, 1e-10, 20_000)?;
        Some(ReferenceReport {
            solver: "L-BFGS (strong Wolfe), gradient tolerance 1e-10",
            cost_after: r.cost_after,
            iterations: r.iterations,
            solve_ms: r.seconds * 1e3,
            relative_gap: (outcome.cost_after - r.cost_after) / r.cost_after,
        })
    } else {
        None
    };
    let report = SolveReport {
        cost_before: outcome.cost_before,
        cost_after: outcome.cost_after,
        iterations: outcome.iterations,
        termination: format!("{:?}", outcome.termination),
        solve_ms: median(&times),
        reference,
    };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "Levenberg-Marquardt: cost {:.6e} -> {:.6e} in {} iterations ({}), {:.3} ms{}",
            report.cost_before,
            report.cost_after,
            report.iterations,
            report.termination,
            report.solve_ms,
            if args.repeat > 1 { format!(" (median of {})", args.repeat) } else { String::new() }
        );
        if let Some(r) = &report.reference {
            println!(
                "{}: cost {:.6e} in {} iterations, {:.1} ms; LM's cost is {:+.4} % from it",
                r.solver,
                r.cost_after,
                r.iterations,
                r.solve_ms,
                r.relative_gap * 100.0
            );
        }
    }
    Ok(())
}
