//! `lifelong convergence`: Proposition 1 measured on a plant that is the network itself.

use crate::eval::read_model;
use crate::plot::{line_chart, Curve, MODEL};
use anyhow::Result;
use clap::Args;
use lifelong::adaptation::AdapterConfig;
use lifelong::convergence::convergence_run;
use std::path::PathBuf;

/// Proposition 1: the plant is the model's own network (weights Θ°, noise-free, excited by the
/// data protocol); the adapter starts from perturbed weights. Prints ε_k = ‖Θ° − Θ*_k‖² over
/// windows, the measured contraction per window, the effective δ and the bound
/// 2μ / (μ/2 + δ) of the proposition.
#[derive(Debug, Args)]
pub struct ConvergenceArgs {
    /// Model whose network plays the plant.
    #[arg(long, default_value = "models/lstm.json", value_name = "FILE")]
    model: PathBuf,
    /// μ (comma-separated for several runs).
    #[arg(long, default_value = "0.001,0.01,0.1", value_delimiter = ',')]
    mu: Vec<f64>,
    /// N.
    #[arg(long, default_value_t = 10)]
    horizon: usize,
    /// Relative size of the initial perturbation of every weight.
    #[arg(long, default_value_t = 0.05)]
    perturbation: f64,
    /// Samples of the run.
    #[arg(long, default_value_t = 5000)]
    samples: usize,
    /// Seed of the excitation and the perturbation.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Plot log10 ε over windows into this PNG.
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
    /// Print one JSON array (one report per μ).
    #[arg(long)]
    json: bool,
}

pub fn run(args: ConvergenceArgs) -> Result<()> {
    let file = read_model(&args.model)?;
    let mut reports = Vec::new();
    for &mu in &args.mu {
        let config = AdapterConfig { mu, horizon: args.horizon, ..AdapterConfig::paper() };
        reports.push(convergence_run(&file.model, &config, args.perturbation, args.samples, args.seed)?);
    }
    if args.json {
        println!("{}", serde_json::to_string(&reports)?);
    } else {
        println!("| μ | N | ε_0 | ε after 10 | ε after 100 | ε final | windows | contraction per window (median) | effective δ | bound 2μ/(μ/2+δ) |");
        println!("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
        for r in &reports {
            let at = |i: usize| {
                r.points.get(i).map(|p| format!("{:.3e}", p.epsilon)).unwrap_or_else(|| "-".into())
            };
            println!(
                "| {} | {} | {:.3e} | {} | {} | {} | {} | {:.4} | {:.3e} | {:.3} |",
                r.mu,
                r.horizon,
                r.epsilon_0,
                at(9),
                at(99),
                at(r.points.len().saturating_sub(1)),
                r.points.len(),
                r.measured_contraction,
                r.effective_delta,
                r.bound
            );
        }
    }
    if let Some(path) = &args.plot {
        let colors = [MODEL, crate::plot::TUNED, crate::plot::TRUTH];
        let curves: Vec<Curve> = reports
            .iter()
            .zip(colors.iter().cycle())
            .map(|(r, &color)| Curve {
                label: format!("μ = {}", r.mu),
                color,
                dashed: false,
                points: r.points.iter().map(|p| (p.window as f64, p.epsilon.log10())).collect(),
            })
            .collect();
        line_chart(path, "Weight error over windows (plant = network)", "window", "log10 ε", &curves)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
