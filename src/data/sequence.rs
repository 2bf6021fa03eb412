//! The sequence file format: one CSV per sequence, as the reference vectors are written.
//!
//! Columns `t`, then the inputs, then the outputs, named by the plant's signal description (for
//! reactor 2 `t,H1,xA1,xB1,T1,F20,Q2,H2,xA2,xB2,T2`); row k holds t_k = k τ, the input u_k held
//! on [t_k, t_k + τ) and the output y_k = x(t_k), the state before u_k acts. An input-only file
//! stops after the last input. Parsing reports the line and column of the first problem it meets.

use crate::signals::Signals;
use std::fmt::Write as _;

/// Largest accepted difference between a row's `t` and k τ (s): files round t to a few decimals.
pub const TIME_TOLERANCE: f64 = 1e-6;

/// One input/output sequence in physical units; every row as long as the plant's inputs or
/// outputs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Sequence {
    /// u_0 … u_{T-1}.
    pub inputs: Vec<Vec<f64>>,
    /// y_0 … y_{T-1}; empty for an input-only file.
    pub outputs: Vec<Vec<f64>>,
}

impl Sequence {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.inputs.len()
    }

    /// True when the sequence has no sample.
    pub fn is_empty(&self) -> bool {
        self.inputs.is_empty()
    }

    /// True when the sequence carries outputs.
    pub fn has_outputs(&self) -> bool {
        !self.outputs.is_empty()
    }
}

/// Where in a sequence file a problem is, and what it is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}{}: {kind}", column.as_ref().map(|c| format!(", column {} ({})", c.0, c.1)).unwrap_or_default())]
pub struct SequenceError {
    /// 1-based line number.
    pub line: usize,
    /// 1-based column number and column name, when the problem is in one cell.
    pub column: Option<(usize, String)>,
    /// What is wrong.
    pub kind: SequenceErrorKind,
}

/// What is wrong in a sequence file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SequenceErrorKind {
    /// The file has no header or no data row.
    #[error("the file has no {0}")]
    Empty(&'static str),
    /// A header cell is not the expected column name.
    #[error("expected column '{expected}', found '{found}' (the header is t, the inputs, then optionally the outputs, as the signal description names them)")]
    WrongColumn {
        /// The expected name.
        expected: String,
        /// The name in the file.
        found: String,
    },
    /// The header or a row has fewer cells than it should.
    #[error("missing columns: expected {expected} cells, found {found}")]
    MissingColumns {
        /// Cells expected.
        expected: usize,
        /// Cells found.
        found: usize,
    },
    /// The header or a row has more cells than it should.
    #[error("extra columns: expected {expected} cells, found {found}")]
    ExtraColumns {
        /// Cells expected.
        expected: usize,
        /// Cells found.
        found: usize,
    },
    /// A cell is not a number.
    #[error("not a number: '{0}'")]
    NotANumber(String),
    /// A cell is NaN or infinite.
    #[error("not a finite number: '{0}'")]
    NonFinite(String),
    /// The time column does not advance by τ from 0.
    #[error(
        "wrong time step: t = {found}, expected {expected} (rows must be tau = {tau} s apart, starting at 0)"
    )]
    WrongTime {
        /// The time in the file.
        found: f64,
        /// k τ.
        expected: f64,
        /// The sampling time.
        tau: f64,
    },
}

fn header_names(signals: &Signals, with_outputs: bool) -> Vec<&str> {
    let mut names = vec!["t"];
    names.extend(signals.input_names());
    if with_outputs {
        names.extend(signals.output_names());
    }
    names
}

/// Parses a sequence file of a plant with these signals. Outputs are read if the header has
/// them.
///
/// # Errors
/// The first problem met, with its line and, where it is in one cell, its column.
pub fn parse_sequence(text: &str, signals: &Signals) -> Result<Sequence, SequenceError> {
    let n_inputs = signals.n_inputs();
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
    let err = |line, column: Option<(usize, &str)>, kind| SequenceError {
        line,
        column: column.map(|(c, n)| (c, n.to_string())),
        kind,
    };
    let (_, header) = lines.next().ok_or_else(|| err(1, None, SequenceErrorKind::Empty("header")))?;
    let cells: Vec<&str> = header.split(',').map(str::trim).collect();
    let with_outputs = cells.len() > 1 + n_inputs;
    let names = header_names(signals, with_outputs);
    for (i, (&found, &expected)) in cells.iter().zip(&names).enumerate() {
        if found != expected {
            let kind = SequenceErrorKind::WrongColumn { expected: expected.into(), found: found.into() };
            return Err(err(1, Some((i + 1, expected)), kind));
        }
    }
    let expected_cells = names.len();
    check_cell_count(1, cells.len(), expected_cells, &err)?;

    let mut sequence = Sequence::default();
    let mut rows: Vec<(usize, &str)> = lines.collect();
    while rows.last().is_some_and(|(_, l)| l.trim().is_empty()) {
        rows.pop();
    }
    if rows.is_empty() {
        return Err(err(2, None, SequenceErrorKind::Empty("data row")));
    }
    let mut values = vec![0.0; expected_cells];
    for (k, (line, row)) in rows.into_iter().enumerate() {
        let cells: Vec<&str> = row.split(',').map(str::trim).collect();
        check_cell_count(line, cells.len(), expected_cells, &err)?;
        for (i, cell) in cells.iter().enumerate() {
            let column = Some((i + 1, names[i]));
            values[i] = finite_cell(cell).map_err(|bad| {
                let kind = match bad {
                    BadCell::NotANumber => SequenceErrorKind::NotANumber(cell.to_string()),
                    BadCell::NonFinite => SequenceErrorKind::NonFinite(cell.to_string()),
                };
                err(line, column, kind)
            })?;
        }
        let expected_t = signals.sample_time(k);
        if (values[0] - expected_t).abs() > TIME_TOLERANCE {
            let kind =
                SequenceErrorKind::WrongTime { found: values[0], expected: expected_t, tau: signals.tau };
            return Err(err(line, Some((1, "t")), kind));
        }
        sequence.inputs.push(values[1..1 + n_inputs].to_vec());
        if with_outputs {
            sequence.outputs.push(values[1 + n_inputs..].to_vec());
        }
    }
    Ok(sequence)
}

/// A header of 1 + inputs cells is input-only, one of more is a full one; every row has as many
/// cells as its header should.
/// Why a cell is not a measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum BadCell {
    /// It does not parse as a number.
    NotANumber,
    /// It is NaN or infinite.
    NonFinite,
}

/// A cell's value: a finite number, as every sequence and log must hold (a NaN or an infinity
/// would pass the parse and poison every error measure after it).
pub(super) fn finite_cell(cell: &str) -> Result<f64, BadCell> {
    let v: f64 = cell.parse().map_err(|_| BadCell::NotANumber)?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(BadCell::NonFinite)
    }
}

fn check_cell_count(
    line: usize,
    found: usize,
    expected: usize,
    err: &impl Fn(usize, Option<(usize, &str)>, SequenceErrorKind) -> SequenceError,
) -> Result<(), SequenceError> {
    if found < expected {
        return Err(err(line, None, SequenceErrorKind::MissingColumns { expected, found }));
    }
    if found > expected {
        return Err(err(line, None, SequenceErrorKind::ExtraColumns { expected, found }));
    }
    Ok(())
}

/// Writes a sequence with its outputs in the file format; numbers in shortest round-trip form,
/// so a written file parses back to the same bits.
pub fn write_sequence(sequence: &Sequence, signals: &Signals) -> String {
    let mut out = String::with_capacity(sequence.len() * 200);
    out.push_str(&header_names(signals, sequence.has_outputs()).join(","));
    out.push('\n');
    for (k, u) in sequence.inputs.iter().enumerate() {
        let _ = write!(out, "{}", signals.sample_time(k));
        for v in u {
            let _ = write!(out, ",{v}");
        }
        if let Some(y) = sequence.outputs.get(k) {
            for v in y {
                let _ = write!(out, ",{v}");
            }
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "t,H1,xA1,xB1,T1,F20,Q2,H2,xA2,xB2,T2\n\
        0,25,0.6,0.35,420,5,0,35,0.55,0.38,400\n\
        0.1,25,0.6,0.35,420,5,0,35.1,0.5,0.4,401\n";

    fn kind(text: &str) -> (usize, Option<usize>, SequenceErrorKind) {
        let e = parse_sequence(text, &Signals::reactor2()).unwrap_err();
        (e.line, e.column.map(|c| c.0), e.kind)
    }

    #[test]
    fn round_trips_bit_for_bit() {
        let r2 = Signals::reactor2();
        let s = parse_sequence(GOOD, &r2).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s.outputs[1], [35.1, 0.5, 0.4, 401.0]);
        let again = parse_sequence(&write_sequence(&s, &r2), &r2).unwrap();
        assert_eq!(again, s);
        let inputs_only = Sequence { inputs: s.inputs.clone(), outputs: vec![] };
        let text = write_sequence(&inputs_only, &r2);
        assert!(text.starts_with("t,H1,xA1,xB1,T1,F20,Q2\n"));
        assert_eq!(parse_sequence(&text, &r2).unwrap(), inputs_only);
    }

    #[test]
    fn bad_cells_are_located() {
        let bad = GOOD.replace("0.1,25,0.6", "0.1,25,abc");
        assert_eq!(kind(&bad), (3, Some(3), SequenceErrorKind::NotANumber("abc".into())));
        let inf = GOOD.replace("35.1", "inf");
        assert_eq!(kind(&inf), (3, Some(8), SequenceErrorKind::NonFinite("inf".into())));
        let nan = GOOD.replace("35.1", "NaN");
        assert!(matches!(kind(&nan), (3, Some(8), SequenceErrorKind::NonFinite(_))));
    }

    #[test]
    fn wrong_shapes_and_times_are_located() {
        let missing = GOOD.replace(",401\n", "\n");
        assert!(matches!(
            kind(&missing),
            (3, None, SequenceErrorKind::MissingColumns { expected: 11, found: 10 })
        ));
        let extra = GOOD.replace(",401\n", ",401,7\n");
        assert!(matches!(
            kind(&extra),
            (3, None, SequenceErrorKind::ExtraColumns { expected: 11, found: 12 })
        ));
        let header = GOOD.replace("xB1,T1", "xB1,T9");
        assert!(matches!(kind(&header), (1, Some(5), SequenceErrorKind::WrongColumn { .. })));
        let short_header = GOOD.replace(",xB2,T2", "");
        assert!(matches!(kind(&short_header), (1, None, SequenceErrorKind::MissingColumns { .. })));
        let time = GOOD.replace("0.1,25", "0.2,25");
        assert!(matches!(kind(&time), (3, Some(1), SequenceErrorKind::WrongTime { .. })));
        assert!(matches!(kind("t,H1,xA1,xB1,T1,F20,Q2\n"), (2, None, SequenceErrorKind::Empty(_))));
        assert!(matches!(kind(""), (1, None, SequenceErrorKind::Empty(_))));
    }

    #[test]
    fn error_message_names_line_and_column() {
        let bad = GOOD.replace("0.1,25,0.6", "0.1,25,abc");
        let msg = parse_sequence(&bad, &Signals::reactor2()).unwrap_err().to_string();
        assert_eq!(msg, "line 3, column 3 (xA1): not a number: 'abc'");
    }
}
