//! A CSV log imported as a dataset (`lifelong import --csv`), read by [`parse_csv_log`] against
//! reactor 2's signals. Segments that pass hold one finite row per data line, each of the
//! signals' widths, and the rows add up.

use super::sim::run;
use super::{all_finite, ensure, Target, Verdict};
use crate::mutate::Format;
use lifelong::data::{parse_csv_log, Segments};
use lifelong::plant::System;
use lifelong::signals::Signals;

/// The CSV log decoder, with the signals it reads against.
pub struct CsvLog {
    signals: Signals,
}

impl CsvLog {
    /// The decoder for reactor 2's logs.
    pub fn new() -> Self {
        Self { signals: Signals::reactor2() }
    }

    /// A log of `rows` samples of the benchmark run, its columns in `order` (indices into time,
    /// inputs, outputs; an index past them is a note column), starting at `t0`.
    fn log(&self, rows: usize, order: &[usize], t0: f64) -> String {
        let names: Vec<&str> = std::iter::once(self.signals.time_column())
            .chain(self.signals.input_names())
            .chain(self.signals.output_names())
            .collect();
        let header: Vec<&str> = order.iter().map(|&i| names.get(i).copied().unwrap_or("note")).collect();
        let mut text = header.join(",");
        text.push('\n');
        for (io, _) in run(System::Reactor2, rows) {
            let values: Vec<f64> = std::iter::once(io.t + t0).chain(io.u).chain(io.y).collect();
            let cells: Vec<String> = order
                .iter()
                .map(|&i| values.get(i).map_or_else(|| "ok".to_string(), |v| v.to_string()))
                .collect();
            text.push_str(&cells.join(","));
            text.push('\n');
        }
        text
    }
}

impl Target for CsvLog {
    fn name(&self) -> &'static str {
        "csv"
    }

    fn format(&self) -> Format {
        Format::Csv
    }

    fn corpus(&self) -> Vec<Vec<u8>> {
        let in_order: Vec<usize> = (0..11).collect();
        let shuffled = [10, 3, 11, 0, 1, 2, 4, 5, 6, 7, 8, 9];
        let mut two_runs = self.log(6, &in_order, 0.0);
        let later = self.log(6, &in_order, 50.0);
        two_runs.push_str(later.split_once('\n').map_or("", |(_, rows)| rows));
        [
            self.log(12, &in_order, 0.0),
            self.log(8, &shuffled, 100.0),
            two_runs.replace('\n', "\r\n"),
            two_runs,
        ]
        .into_iter()
        .map(String::into_bytes)
        .collect()
    }

    fn check(&self, input: &[u8]) -> Verdict {
        let Ok(text) = std::str::from_utf8(input) else { return Verdict::Refused };
        match parse_csv_log("fuzz.csv", text, &self.signals) {
            Err(_) => Verdict::Refused,
            Ok(segments) => Verdict::from_invariants(segments_hold(&segments, &self.signals)),
        }
    }
}

/// The invariants of imported segments, from a CSV log or a recording.
pub(crate) fn segments_hold(s: &Segments, signals: &Signals) -> Result<(), String> {
    ensure(s.rows > 0 && !s.segments.is_empty(), || "no row accepted".into())?;
    let mut rows = 0;
    for segment in &s.segments {
        ensure(!segment.inputs.is_empty() && segment.inputs.len() == segment.outputs.len(), || {
            format!("a segment of {} inputs and {} outputs", segment.inputs.len(), segment.outputs.len())
        })?;
        for (u, y) in segment.inputs.iter().zip(&segment.outputs) {
            ensure(u.len() == signals.n_inputs() && y.len() == signals.n_outputs(), || {
                format!("a row of {} inputs and {} outputs", u.len(), y.len())
            })?;
            all_finite("u", u)?;
            all_finite("y", y)?;
        }
        rows += segment.inputs.len();
    }
    ensure(rows == s.rows, || format!("{rows} rows in the segments, {} counted", s.rows))
}
