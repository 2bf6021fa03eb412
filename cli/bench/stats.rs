//! Order statistics and the tables every section prints.

pub use lifelong::stats::{median_p99, percentile};

/// Prints a Markdown table (so that it can be pasted into the README as it is) under a title.
pub fn print_table(title: &str, header: &[&str], rows: &[Vec<String>]) {
    println!("\n{title}\n");
    println!("| {} |", header.join(" | "));
    let rule: Vec<&str> =
        header.iter().enumerate().map(|(i, _)| if i == 0 { "---" } else { "---:" }).collect();
    println!("| {} |", rule.join(" | "));
    for row in rows {
        println!("| {} |", row.join(" | "));
    }
}

/// Prints a table of one row per item, `row` giving an item's cells.
pub fn print_rows<T>(title: &str, header: &[&str], items: &[T], row: impl Fn(&T) -> Vec<String>) {
    let rows: Vec<Vec<String>> = items.iter().map(row).collect();
    print_table(title, header, &rows);
}

/// A progress bar on stderr (hidden when stderr is not a terminal, as indicatif does).
pub fn bar(len: u64, prefix: &'static str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix:>9} {pos:>8}/{len} [{elapsed_precise}] {wide_bar} {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_prefix(prefix);
    bar
}
