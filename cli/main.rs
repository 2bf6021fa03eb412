//! `lifelong`: the offline command-line tool (simulate the plant, make datasets, train and
//! evaluate models, solve window problems, run the paper's experiments).

mod adapt_offline;
mod bench;
mod compare;
mod control;
mod convergence;
mod dataset;
mod demo;
mod demo_closed_loop;
mod error_table;
mod eval;
mod export;
mod figures;
mod files;
mod import;
mod inspect;
mod mhe;
mod observers;
mod plants;
mod plot;
mod recover;
mod retrained;
mod schemas;
mod simulate;
mod stationary;
mod suite;
mod suite_tables;
mod sweep;
mod train;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Lifelong learning of recurrent neural network plant models: the reactor-2 benchmark, its
/// datasets, and the tools around the moving-horizon weight update.
#[derive(Debug, Parser)]
#[command(name = "lifelong", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Simulate a plant (reactor 2, the quadruple tank) on an input file or a scenario's
    /// excitation, and write its outputs.
    Simulate(simulate::SimulateArgs),
    /// Generate a plant's train / test / drift data sets (reactor 2's are the paper's).
    Dataset(dataset::DatasetArgs),
    /// Build a dataset from a real plant's logs (CSV files or a recording's io samples), for
    /// every command that reads datasets.
    Import(import::ImportArgs),
    /// Train a model (LSTM, GRU, NNARX, ESN) on a dataset's training split.
    Train(train::TrainArgs),
    /// Evaluate a model on a split of a dataset (the table error measure).
    Eval(eval::EvalArgs),
    /// Write a model's one-step function in an interchange format (ONNX) for other runtimes.
    ///
    /// ONNX (opset 17, every tensor DOUBLE): graph inputs x [N, n_x] (the model's state, in its
    /// normalised units) and u [N, n_u], outputs x_next [N, n_x] and y [N, n_y], N the number of
    /// states stepped at once. u and y are in physical units, the model file's normalisation part
    /// of the graph, unless --normalised. The metadata name the signals and their units, tau,
    /// the weights version and the initial state. See docs/export.md.
    Export(export::ExportArgs),
    /// Table II: several models before and after the drift, unadapted.
    Compare(compare::CompareArgs),
    /// Proposition 1: weight error over windows on a plant that is the network itself.
    Convergence(convergence::ConvergenceArgs),
    /// Plot a model's open-loop prediction against the ground truth (Figures 3 and 4).
    Figures(figures::FiguresArgs),
    /// Export or solve one moving-horizon window problem.
    Mhe(mhe::MheArgs),
    /// Compare the state estimators on plants whose true state is known.
    Observers(observers::ObserversArgs),
    /// The paper's drift experiment (Tables II and III), any scenario, or a suite of them.
    Sweep(Box<sweep::SweepArgs>),
    /// Write the JSON Schemas of every file format.
    Schemas(schemas::SchemasArgs),
    /// The services on loopback through the paper's drift scenario: the drift table of the
    /// daemon-adapted model, a recording and plots.
    Demo(demo::DemoArgs),
    /// A recording's channels, message counts and time span.
    Inspect(inspect::InspectArgs),
    /// The adapter run on a recording's io samples, checked against its recorded weights.
    AdaptOffline(adapt_offline::AdaptOfflineArgs),
    /// A finished copy of a recording that was cut off.
    Recover(recover::RecoverArgs),
    /// The MPC in closed loop on a drifting plant: unadapted, adapted online, retrained, PI.
    Control(control::ControlArgs),
    /// Every speed figure on this machine: MHE updates, recorder, sample latency, memory, fleet, soak.
    Bench(bench::BenchArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(args) => simulate::run(args),
        Command::Dataset(args) => dataset::run(args),
        Command::Import(args) => import::run(args),
        Command::Train(args) => train::run(args),
        Command::Eval(args) => eval::run(args),
        Command::Export(args) => export::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Convergence(args) => convergence::run(args),
        Command::Figures(args) => figures::run(args),
        Command::Mhe(args) => mhe::run(args),
        Command::Observers(args) => observers::run(args),
        Command::Sweep(args) => sweep::run(*args),
        Command::Schemas(args) => schemas::run(args),
        Command::Demo(args) => demo::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::AdaptOffline(args) => adapt_offline::run(args),
        Command::Recover(args) => recover::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Control(args) => control::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
