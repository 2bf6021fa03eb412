//! Time to generate the paper's 171 sequences (simulation only, and with their CSV text), the
//! figure quoted in the README. Run with `cargo bench --bench dataset`.

use lifelong::data::{generate_dataset, write_sequence, DatasetConfig};
use lifelong::stats::median;
use std::time::Instant;

fn main() {
    let config = DatasetConfig::paper(1);
    let runs = 7;
    let mut simulate = Vec::new();
    let mut with_text = Vec::new();
    for _ in 0..runs {
        let start = Instant::now();
        let dataset = generate_dataset(&config);
        simulate.push(start.elapsed().as_secs_f64());
        let bytes: usize = dataset
            .sequences
            .iter()
            .flatten()
            .map(|s| write_sequence(s, &dataset.manifest.signals).len())
            .sum();
        with_text.push(start.elapsed().as_secs_f64());
        std::hint::black_box(bytes);
    }
    println!("dataset: 171 sequences x 1000 samples, median of {runs} runs");
    println!("  simulate:            {:.3} s", median(&simulate));
    println!("  simulate + CSV text: {:.3} s", median(&with_text));
}
