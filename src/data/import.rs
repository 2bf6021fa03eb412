//! Datasets from logs: CSV files or recorded io samples of a real plant, cut into sequences and
//! assigned to splits, with the manifest `lifelong dataset` writes, so that every command reads
//! an imported dataset as it reads a simulated one.
//!
//! A log is a run of rows τ apart. A row whose time step is not τ, within
//! [`step_tolerance`] (1e-6 s + 1 % of τ: clocks jitter, and CSV writers round), starts a new
//! segment: the plant's state across the gap is unknown, so no sequence may span it. A clock
//! that stands still or runs backwards is refused: it is a broken log, not a gap. Each segment is
//! cut into sequences of `samples` samples; a remainder is kept as a shorter sequence if it
//! outlives the washout (at least `washout + 1` samples), else dropped and counted.
//!
//! Pure: it parses the text and recordings it is handed and returns sequences or an
//! [`ImportError`] naming the file, line and column; reading files is the binary's job.

use super::sequence::{finite_cell, BadCell};
use super::{
    sequence_file, DatasetManifest, Normalisation, Sequence, Split, SplitManifest, DATASET_FORMAT_VERSION,
};
use crate::messages::{decode, IoSample};
use crate::recording::Recording;
use crate::rng::Rng;
use crate::signals::Signals;
use crate::topics::{io_key, PlantId};

/// Largest difference between a time step and τ that still counts as τ (s).
pub fn step_tolerance(tau: f64) -> f64 {
    1e-6 + 0.01 * tau
}

/// Where in a log a problem is.
#[derive(Debug, Clone, PartialEq)]
pub enum Location {
    /// The log as a whole.
    Log,
    /// A CSV line (1-based), and the cell's 1-based column number and name when it is one cell.
    Line {
        /// 1-based line number.
        line: usize,
        /// 1-based column number and the column's name.
        column: Option<(usize, String)>,
    },
    /// A recorded io sample.
    Message {
        /// Its sequence number.
        seq: u64,
        /// Its log time [ns since the UNIX epoch].
        log_time: u64,
    },
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Location::Log => Ok(()),
            Location::Line { line, column: None } => write!(f, ":{line}"),
            Location::Line { line, column: Some((c, name)) } => write!(f, ":{line}, column {c} ({name})"),
            Location::Message { seq, log_time } => write!(f, ", sample seq {seq} (log time {log_time} ns)"),
        }
    }
}

/// Why a log was refused: the file, where in it, and what.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}{at}: {kind}")]
pub struct ImportError {
    /// The log's name, as the caller gave it.
    pub file: String,
    /// Where in it.
    pub at: Location,
    /// What is wrong.
    pub kind: ImportErrorKind,
}

/// What is wrong with a log.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ImportErrorKind {
    /// No header, no data row, or no sample on the plant's topic.
    #[error("no {0}")]
    Empty(&'static str),
    /// The header lacks a column the signal description names.
    #[error("no column '{0}' in the header (columns are matched by the signal description's names)")]
    MissingColumn(String),
    /// A header names a column twice.
    #[error("column '{0}' appears twice in the header")]
    DuplicateColumn(String),
    /// A row has another number of cells than the header.
    #[error("expected {expected} cells as in the header, found {found}")]
    CellCount {
        /// Cells in the header.
        expected: usize,
        /// Cells in the row.
        found: usize,
    },
    /// A cell is not a number.
    #[error("not a number: '{0}'")]
    NotANumber(String),
    /// A cell is NaN or infinite.
    #[error("not a finite number: '{0}'")]
    NonFinite(String),
    /// The clock stands still or goes backwards.
    #[error("time {found} does not advance past the previous row's {previous}")]
    BackwardsTime {
        /// This row's time.
        found: f64,
        /// The previous row's time.
        previous: f64,
    },
    /// A recorded sample is not an io sample.
    #[error("not an io sample: {0}")]
    BadMessage(String),
    /// A recorded sample has another number of inputs or outputs than the signals.
    #[error("{field} has {found} values, the signal description {expected}")]
    Dimension {
        /// "u" or "y".
        field: &'static str,
        /// Signals of that kind.
        expected: usize,
        /// Values in the sample.
        found: usize,
    },
    /// Too few sequences for the splits asked for.
    #[error("{sequences} sequences of at most {samples} samples cannot give {needed} splits at least one each (lower --sequence-samples or give more data)")]
    TooLittleData {
        /// Sequences cut from all the logs.
        sequences: usize,
        /// `--sequence-samples`.
        samples: usize,
        /// Splits asked for.
        needed: usize,
    },
    /// Settings that cannot work together.
    #[error("{0}")]
    Settings(String),
}

/// One log's segments: runs of samples τ apart, in physical units, with the rows it read.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Segments {
    /// The runs, in log order.
    pub segments: Vec<Sequence>,
    /// Data rows (or samples) read.
    pub rows: usize,
}

/// Appends samples to segments, starting a new one where the step is not τ.
struct Segmenter {
    tau: f64,
    tolerance: f64,
    last: Option<f64>,
    out: Segments,
}

impl Segmenter {
    fn new(tau: f64) -> Self {
        Self { tau, tolerance: step_tolerance(tau), last: None, out: Segments::default() }
    }

    /// Adds a sample at time `t`; `gap` forces a new segment. Returns the previous time if the
    /// clock did not advance.
    fn push(&mut self, t: f64, gap: bool, u: &[f64], y: &[f64]) -> Result<(), f64> {
        let contiguous = match self.last {
            Some(previous) if t <= previous => return Err(previous),
            Some(previous) => !gap && (t - previous - self.tau).abs() <= self.tolerance,
            None => false,
        };
        if !contiguous {
            self.out.segments.push(Sequence::default());
        }
        let segment = self.out.segments.last_mut().expect("a segment was just started");
        segment.inputs.push(u.to_vec());
        segment.outputs.push(y.to_vec());
        self.last = Some(t);
        self.out.rows += 1;
        Ok(())
    }
}

/// Reads a CSV log of a plant with these signals: columns matched by name in any order, extra
/// columns ignored, time in the description's `time_column` (`t` by default).
///
/// # Errors
/// [`ImportError`] naming `file`, the line and the column of the first problem.
pub fn parse_csv_log(file: &str, text: &str, signals: &Signals) -> Result<Segments, ImportError> {
    let err = |at, kind| ImportError { file: file.to_string(), at, kind };
    let at = |line, column: Option<(usize, &str)>| Location::Line {
        line,
        column: column.map(|(c, n)| (c + 1, n.to_string())),
    };
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
    let (header_line, header) = lines
        .by_ref()
        .find(|(_, l)| !l.trim().is_empty())
        .ok_or_else(|| err(Location::Log, ImportErrorKind::Empty("header")))?;
    let cells: Vec<&str> = header.split(',').map(str::trim).collect();
    for (i, name) in cells.iter().enumerate() {
        if !name.is_empty() && cells[..i].contains(name) {
            return Err(err(
                at(header_line, Some((i, name))),
                ImportErrorKind::DuplicateColumn(name.to_string()),
            ));
        }
    }
    let wanted: Vec<&str> = std::iter::once(signals.time_column())
        .chain(signals.input_names())
        .chain(signals.output_names())
        .collect();
    let columns: Vec<usize> = wanted
        .iter()
        .map(|name| {
            cells
                .iter()
                .position(|c| c == name)
                .ok_or_else(|| err(at(header_line, None), ImportErrorKind::MissingColumn(name.to_string())))
        })
        .collect::<Result<_, _>>()?;
    let n_u = signals.n_inputs();
    let mut segmenter = Segmenter::new(signals.tau);
    let mut values = vec![0.0; wanted.len()];
    let mut row: Vec<&str> = Vec::with_capacity(cells.len());
    for (line, content) in lines {
        if content.trim().is_empty() {
            continue;
        }
        row.clear();
        row.extend(content.split(','));
        if row.len() != cells.len() {
            let kind = ImportErrorKind::CellCount { expected: cells.len(), found: row.len() };
            return Err(err(at(line, None), kind));
        }
        for (value, &c) in values.iter_mut().zip(&columns) {
            let cell = row[c].trim();
            *value = finite_cell(cell).map_err(|bad| {
                let kind = match bad {
                    BadCell::NotANumber => ImportErrorKind::NotANumber(cell.into()),
                    BadCell::NonFinite => ImportErrorKind::NonFinite(cell.into()),
                };
                err(at(line, Some((c, cells[c]))), kind)
            })?;
        }
        segmenter.push(values[0], false, &values[1..1 + n_u], &values[1 + n_u..]).map_err(|previous| {
            let kind = ImportErrorKind::BackwardsTime { found: values[0], previous };
            err(at(line, Some((columns[0], cells[columns[0]]))), kind)
        })?;
    }
    if segmenter.out.rows == 0 {
        return Err(err(at(header_line + 1, None), ImportErrorKind::Empty("data row")));
    }
    Ok(segmenter.out)
}

/// Reads the io samples a recording holds of `plant` (`lifelong/<plant>/io`), in file order. A
/// seq that is not the last one plus one, a new run, or a time step that is not τ starts a new
/// segment.
///
/// # Errors
/// [`ImportError`] naming `file` and the sample (seq and log time) of the first problem.
pub fn parse_recording(
    file: &str,
    recording: &Recording,
    plant: &PlantId,
    signals: &Signals,
) -> Result<Segments, ImportError> {
    let err = |at, kind| ImportError { file: file.to_string(), at, kind };
    let key = io_key(plant);
    let mut segmenter = Segmenter::new(signals.tau);
    let mut last: Option<(u64, Option<u64>)> = None;
    for message in recording.on_topic(&key) {
        let sample = decode::<IoSample>(&message.data).map_err(|e| {
            let at = Location::Message { seq: u64::from(message.sequence), log_time: message.log_time };
            err(at, ImportErrorKind::BadMessage(e.to_string()))
        })?;
        let at = Location::Message { seq: sample.seq, log_time: message.log_time };
        for (field, values, expected) in
            [("u", &sample.u, signals.n_inputs()), ("y", &sample.y, signals.n_outputs())]
        {
            if values.len() != expected {
                return Err(err(at, ImportErrorKind::Dimension { field, expected, found: values.len() }));
            }
        }
        let gap = last.is_some_and(|(seq, run)| run != sample.run || sample.seq != seq.wrapping_add(1));
        // A restarted plant's clock may start again: only within one run must it advance.
        if last.is_some_and(|(_, run)| run != sample.run) {
            segmenter.last = None;
        }
        segmenter
            .push(sample.t, gap, &sample.u, &sample.y)
            .map_err(|previous| err(at, ImportErrorKind::BackwardsTime { found: sample.t, previous }))?;
        last = Some((sample.seq, sample.run));
    }
    if segmenter.out.rows == 0 {
        return Err(err(Location::Log, ImportErrorKind::Empty("io sample of this plant")));
    }
    Ok(segmenter.out)
}

/// How segments become a dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportConfig {
    /// Samples per sequence.
    pub samples: usize,
    /// Samples the error measure discards at the start of each sequence.
    pub washout: usize,
    /// Fraction of the sequences for the test split, in (0, 1).
    pub test_fraction: f64,
    /// Fraction for the validation split, in [0, 1); 0 = no validation split.
    pub validation_fraction: f64,
    /// Seed of the assignment to splits.
    pub seed: u64,
}

impl Default for ImportConfig {
    fn default() -> Self {
        Self { samples: 1000, washout: 100, test_fraction: 0.2, validation_fraction: 0.0, seed: 1 }
    }
}

/// An imported dataset in memory.
#[derive(Debug, Clone)]
pub struct ImportedDataset {
    /// Its manifest, as `lifelong dataset` writes one (no plant, excitation or initial state).
    pub manifest: DatasetManifest,
    /// Each split's sequences, in the manifest's order.
    pub splits: Vec<(Split, Vec<Sequence>)>,
    /// Samples of remainders too short to outlive the washout.
    pub dropped_samples: usize,
}

/// Cuts segments into sequences of `samples`; remainders of at most `washout` samples are
/// dropped. Returns the sequences and the number of samples dropped.
pub fn cut_segments(segments: &[Sequence], samples: usize, washout: usize) -> (Vec<Sequence>, usize) {
    let mut sequences = Vec::new();
    let mut dropped = 0;
    for segment in segments {
        for start in (0..segment.len()).step_by(samples.max(1)) {
            let end = (start + samples).min(segment.len());
            if end - start > washout {
                sequences.push(Sequence {
                    inputs: segment.inputs[start..end].to_vec(),
                    outputs: segment.outputs[start..end].to_vec(),
                });
            } else {
                dropped += end - start;
            }
        }
    }
    (sequences, dropped)
}

/// Builds the dataset: cuts the segments, shuffles the sequences with `seed` and gives the
/// first ones to test, the next to validation and the rest to train, then fits the
/// normalisation to the training split.
///
/// # Errors
/// [`ImportErrorKind::Settings`] for fractions or lengths that cannot work, and
/// [`ImportErrorKind::TooLittleData`] when a split asked for would be empty.
pub fn build_dataset(
    signals: &Signals,
    segments: &[Sequence],
    config: &ImportConfig,
) -> Result<ImportedDataset, ImportError> {
    let err = |kind| ImportError { file: "the logs".into(), at: Location::Log, kind };
    let settings = |text: String| err(ImportErrorKind::Settings(text));
    if config.samples <= config.washout {
        return Err(settings(format!(
            "--sequence-samples ({}) must exceed --washout ({})",
            config.samples, config.washout
        )));
    }
    let (test_f, val_f) = (config.test_fraction, config.validation_fraction);
    if !(f64::MIN_POSITIVE..1.0).contains(&test_f) || !(0.0..1.0).contains(&val_f) || test_f + val_f >= 1.0 {
        return Err(settings(format!(
            "--test-fraction ({test_f}) must be in (0, 1), --validation-fraction ({val_f}) in [0, 1), their sum below 1"
        )));
    }
    let (sequences, dropped_samples) = cut_segments(segments, config.samples, config.washout);
    let n = sequences.len();
    let needed = if val_f > 0.0 { 3 } else { 2 };
    let count = |f: f64| if f > 0.0 { ((n as f64 * f).round() as usize).max(1) } else { 0 };
    let (n_test, n_val) = (count(test_f), count(val_f));
    if n < needed || n_test + n_val >= n {
        return Err(err(ImportErrorKind::TooLittleData { sequences: n, samples: config.samples, needed }));
    }
    let mut order: Vec<usize> = (0..n).collect();
    let mut rng = Rng::new(config.seed);
    for i in (1..n).rev() {
        order.swap(i, rng.integer_in(0, i as u64) as usize);
    }
    let pick = |range: std::ops::Range<usize>| {
        let mut chosen = order[range].to_vec();
        chosen.sort_unstable();
        chosen.into_iter().map(|i| sequences[i].clone()).collect::<Vec<_>>()
    };
    let test = pick(0..n_test);
    let validation = pick(n_test..n_test + n_val);
    let train = pick(n_test + n_val..n);
    let normalisation = Normalisation::fit_to(signals, &train);
    let mut splits = vec![(Split::Train, train)];
    if n_val > 0 {
        splits.push((Split::Validation, validation));
    }
    splits.push((Split::Test, test));
    let manifest = DatasetManifest {
        format_version: DATASET_FORMAT_VERSION,
        signals: signals.clone(),
        system: None,
        seed: config.seed,
        tau: signals.tau,
        samples_per_sequence: config.samples,
        washout_samples: config.washout,
        inputs: signals.input_names().iter().map(|s| s.to_string()).collect(),
        outputs: signals.output_names().iter().map(|s| s.to_string()).collect(),
        initial_state: None,
        excitation: None,
        splits: splits
            .iter()
            .map(|(split, seqs)| SplitManifest {
                split: *split,
                parameters: None,
                files: (0..seqs.len()).map(|i| sequence_file(*split, i)).collect(),
            })
            .collect(),
        normalisation,
    };
    Ok(ImportedDataset { manifest, splits, dropped_samples })
}

#[cfg(test)]
mod tests;
