//! Order statistics and the tables every section prints.

/// The `p` quantile (0..=1) of `values` by the nearest rank; NaN for no values.
pub fn percentile(values: &[f64], p: f64) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    match sorted.len() {
        0 => f64::NAN,
        n => sorted[((n - 1) as f64 * p).round() as usize],
    }
}

/// Median and 99th percentile of `values`, the pair every latency is reported as.
pub fn median_p99(values: &[f64]) -> (f64, f64) {
    (percentile(values, 0.5), percentile(values, 0.99))
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_quantiles() {
        let v: Vec<f64> = (1..=101).map(f64::from).rev().collect();
        assert_eq!(median_p99(&v), (51.0, 100.0));
        assert!(percentile(&[], 0.5).is_nan());
    }
}
