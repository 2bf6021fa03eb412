//! The table of the sweep's stationary plants: each adapted configuration run again on plants
//! that do not drift while it adapts ([`lifelong::experiment::stationary_rows`]).

use lifelong::data::OutputErrors;
use lifelong::experiment::StationaryRow;

/// The table, with the unadapted before-drift error the no-drift column is to be read against.
pub fn print_table(rows: &[StationaryRow], before: &OutputErrors) {
    println!(
        "\nStationary plants: the same adaptation on plants that do not drift while it runs (average MSE [1e-5]; unadapted before the drift: {:.2})",
        before.avg * 1e5
    );
    println!("| prior | μ | N | no drift (test split) | kA drifted from t = 0 | kA stepped at 100 s |");
    println!("| --- | ---: | ---: | ---: | ---: | ---: |");
    for r in rows {
        println!(
            "| {} | {} | {} | {:.2} | {:.2} | {:.2} |",
            r.prior,
            r.mu,
            r.n,
            r.no_drift.avg * 1e5,
            r.drifted_from_start.avg * 1e5,
            r.step_at_100_s.avg * 1e5
        );
    }
}
