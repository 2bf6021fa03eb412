//! Markdown cells of per-output errors, under the plant's own output names.

use lifelong::data::OutputErrors;

/// `H2 | xA2 | xB2 | T2 | average` for reactor 2: the outputs' names, then the average.
pub fn header(e: &OutputErrors) -> String {
    let mut names: Vec<&str> = e.names().iter().map(String::as_str).collect();
    names.push("average");
    names.join(" | ")
}

/// The alignment row of [`header`]'s columns.
pub fn rule(e: &OutputErrors) -> String {
    vec!["---:"; e.names().len() + 1].join(" | ")
}

/// Every output's error and the average, in 1e-5, two decimals.
pub fn cells(e: &OutputErrors) -> String {
    let mut cells: Vec<String> = e.per_output().iter().map(|x| format!("{:.2}", x * 1e5)).collect();
    cells.push(format!("{:.2}", e.avg * 1e5));
    cells.join(" | ")
}
