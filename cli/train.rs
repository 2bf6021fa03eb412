//! `lifelong train`: fits a model to a dataset's training split and writes a model file.

use crate::dataset::LoadedDataset;
use crate::files::write_atomic;
use crate::simulate::read_toml;
use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use lifelong::data::Split;
use lifelong::evaluation::to_series;
use lifelong::model_file::{ModelFile, Provenance, MODEL_FORMAT_VERSION};
use lifelong::models::{AnyModel, Family, ModelConfig, RecurrentModel};
use lifelong::training::{
    fit_esn_readout, split_validation, train, Control, Observer, Phase, Progress, TrainingConfig,
};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Train a model on DIR's training split: open-loop simulation MSE after the washout, Adam on
/// truncated subsequences with early stopping on the dataset's validation split if it has one,
/// else on held-out training sequences, then an optional
/// L-BFGS polish. The ESN's readout is fitted in closed form (ridge regression) instead.
/// Ctrl-C stops training and writes the best model so far.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Model family.
    #[arg(long, value_enum)]
    model: FamilyArg,
    /// Dataset directory (from `lifelong dataset`).
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// Model file to write.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Seed of the initial weights and of the batch order.
    #[arg(long)]
    seed: Option<u64>,
    /// Maximum Adam epochs.
    #[arg(long)]
    epochs: Option<usize>,
    /// L-BFGS polish iterations after Adam (0 = none).
    #[arg(long)]
    polish: Option<usize>,
    /// Weight of the δISS penalty (0 = none).
    #[arg(long)]
    stability_penalty: Option<f64>,
    /// Wall-clock budget in seconds (0 = none); the best model so far is kept.
    #[arg(long)]
    max_seconds: Option<f64>,
    /// Hidden units (LSTM, GRU: default 10; ESN reservoir: 300) or hidden layer width (NNARX: 32).
    #[arg(long)]
    hidden: Option<usize>,
    /// NNARX only: number of past outputs and inputs in the state (default 3).
    #[arg(long)]
    lag: Option<usize>,
    /// Training settings file (TOML; the fields of TrainingConfig in schemas/model.schema.json).
    /// Flags override it.
    #[arg(long, value_name = "FILE.toml")]
    config: Option<PathBuf>,
    /// A log line every 25 epochs instead of a progress bar.
    #[arg(long)]
    quiet: bool,
}

/// The four families, as clap values.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum FamilyArg {
    /// Long short-term memory.
    Lstm,
    /// Gated recurrent unit.
    Gru,
    /// Neural NARX.
    Nnarx,
    /// Echo state network.
    Esn,
}

impl From<FamilyArg> for Family {
    fn from(f: FamilyArg) -> Self {
        match f {
            FamilyArg::Lstm => Family::Lstm,
            FamilyArg::Gru => Family::Gru,
            FamilyArg::Nnarx => Family::Nnarx,
            FamilyArg::Esn => Family::Esn,
        }
    }
}

/// Training's progress: a bar (or, without one, a log line every 25 epochs), and a flag that
/// stops training when set.
pub(crate) struct Bar {
    pub(crate) bar: Option<ProgressBar>,
    pub(crate) interrupted: Arc<AtomicBool>,
}

/// The bar of a training of `epochs` Adam epochs.
pub(crate) fn training_bar(epochs: usize) -> ProgressBar {
    let bar = ProgressBar::new(epochs as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix:>6} {pos:>4}/{len} [{elapsed_precise}] {wide_bar} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

impl Observer for Bar {
    fn report(&mut self, p: &Progress) -> Control {
        let phase = match p.phase {
            Phase::Adam => "epoch",
            Phase::Polish => "polish",
        };
        let residual = p.stability_residual.map(|r| format!(" δISS {r:+.3}")).unwrap_or_default();
        let message = format!(
            "loss {:.3e}  val {:.3e}  best {:.3e}{residual}",
            p.train_loss, p.validation_loss, p.best_validation_loss
        );
        if let Some(bar) = &self.bar {
            if bar.length() != Some(p.of as u64) {
                bar.set_length(p.of as u64);
                bar.set_position(0);
            }
            bar.set_position(p.iteration as u64);
            bar.set_prefix(phase);
            bar.set_message(message);
        } else if p.iteration % 25 == 0 || p.iteration == p.of {
            eprintln!("{phase} {:>4}/{} {:>6.1} s  {message}", p.iteration, p.of, p.elapsed_s);
        }
        if self.interrupted.load(Ordering::SeqCst) {
            Control::Stop
        } else {
            Control::Continue
        }
    }
}

fn apply_size(config: ModelConfig, hidden: Option<usize>, lag: Option<usize>) -> ModelConfig {
    let config = match (config, lag) {
        (ModelConfig::Nnarx(mut c), Some(lag)) => {
            c.lag = lag;
            ModelConfig::Nnarx(c)
        }
        (config, _) => config,
    };
    let Some(h) = hidden else { return config };
    match config {
        ModelConfig::Lstm(mut c) => {
            c.hidden = h;
            ModelConfig::Lstm(c)
        }
        ModelConfig::Gru(mut c) => {
            c.hidden = h;
            ModelConfig::Gru(c)
        }
        ModelConfig::Nnarx(mut c) => {
            c.hidden = vec![h];
            ModelConfig::Nnarx(c)
        }
        ModelConfig::Esn(mut c) => {
            c.units = h;
            ModelConfig::Esn(c)
        }
    }
}

pub fn run(args: TrainArgs) -> Result<()> {
    let dataset = LoadedDataset::open(&args.data)?;
    let mut config: TrainingConfig = match &args.config {
        Some(path) => read_toml(path)?,
        None => TrainingConfig::default(),
    };
    config.seed = args.seed.unwrap_or(config.seed);
    config.epochs = args.epochs.unwrap_or(config.epochs);
    config.polish_iterations = args.polish.unwrap_or(config.polish_iterations);
    config.stability_penalty = args.stability_penalty.unwrap_or(config.stability_penalty);
    config.max_seconds = args.max_seconds.unwrap_or(config.max_seconds);
    if dataset.manifest.system.is_none() {
        // Imported sequences may be as short as their washout plus one sample: the losses skip
        // the dataset's washout, not the simulated benchmark's 10 s.
        config.washout = dataset.manifest.washout_samples;
        config.subsequence_washout = config.subsequence_washout.min(config.washout);
    }
    config.validate().context("invalid training settings")?;

    let normalisation = dataset.manifest.normalisation.clone();
    let sequences = dataset.sequences(Split::Train)?;
    let series = sequences.iter().map(|s| to_series(s, &normalisation)).collect();
    // A dataset with its own validation split (an imported one) is validated on it; otherwise
    // the last training sequences are held out, as the training settings say.
    let (training, validation) = if dataset.has(Split::Validation) {
        let held_out = dataset.sequences(Split::Validation)?;
        (series, held_out.iter().map(|s| to_series(s, &normalisation)).collect())
    } else {
        split_validation(series, config.validation_fraction)
    };
    let family = Family::from(args.model);
    if args.lag.is_some() && family != Family::Nnarx {
        anyhow::bail!("--lag applies to the NNARX only");
    }
    let model_config = apply_size(ModelConfig::default_for(family), args.hidden, args.lag);
    let signals = &dataset.manifest.signals;
    let mut model = AnyModel::new(model_config, signals.n_inputs(), signals.n_outputs(), config.seed)?;
    eprintln!(
        "training {family} ({} weights) on {} sequences, validating on {}",
        model.n_params(),
        training.len(),
        validation.len()
    );

    let interrupted = Arc::new(AtomicBool::new(false));
    let flag = interrupted.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
        .context("cannot install the Ctrl-C handler")?;
    let bar = (!args.quiet).then(|| training_bar(config.epochs));
    let outcome = match model.as_esn_mut() {
        Some(esn) => {
            let (outcome, ridge) = fit_esn_readout(esn, &training, &validation, config.washout)?;
            eprintln!("ridge readout: weight {ridge:e} chosen on the validation sequences");
            outcome
        }
        None => {
            let mut observer = Bar { bar, interrupted };
            let outcome = train(&mut model, &training, &validation, &config, &mut observer)?;
            if let Some(bar) = &observer.bar {
                bar.finish_and_clear();
            }
            outcome
        }
    };
    let file = ModelFile {
        format_version: MODEL_FORMAT_VERSION,
        signals: dataset.manifest.signals.clone(),
        model,
        normalisation,
        provenance: Provenance {
            program: format!("lifelong {}", env!("CARGO_PKG_VERSION")),
            data_seed: dataset.manifest.seed,
            training_sequences: training.len(),
            validation_sequences: validation.len(),
            training: serde_json::to_value(&config).context("cannot write the training settings")?,
            outcome: outcome.clone(),
        },
    };
    write_atomic(&args.out, file.to_json().as_bytes())?;
    let residual =
        file.model.stability_residual().map(|r| format!(", δISS residual {r:+.4}")).unwrap_or_default();
    eprintln!(
        "wrote {}: {} epochs + {} polish iterations in {:.1} s ({:?}), train {:.3e}, validation {:.3e}{residual}",
        args.out.display(),
        outcome.epochs,
        outcome.polish_iterations,
        outcome.seconds,
        outcome.stop_reason,
        outcome.train_loss,
        outcome.validation_loss
    );
    Ok(())
}
