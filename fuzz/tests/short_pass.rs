//! The CI's short pass: 10^4 inputs per decoder from the fixed seed, with no panic, no broken
//! invariant, and each decoder seen both to accept and to refuse (a decoder that refused
//! everything, or a mutator that broke nothing, would pass unseen otherwise). Times are
//! reported, not asserted: the machine's load is not the decoder's fault.

use lifelong_fuzz::{build, run, Options, DEFAULT_SEED, NAMES};

const INPUTS: u64 = 10_000;

#[test]
fn every_decoder_survives_ten_thousand_inputs() {
    let options = Options { inputs: INPUTS, seed: DEFAULT_SEED, artifacts: None, progress: false };
    let mut failures = Vec::new();
    for name in NAMES {
        let target = build(name).expect("a listed decoder builds");
        let report = run::run(target.as_ref(), &options);
        eprintln!(
            "{name}: {} accepted, {} refused, {} panics, {} violations, max {:.2} ms, {:.1} s",
            report.accepted, report.refused, report.panics, report.violations, report.max_ms, report.seconds
        );
        assert_eq!(report.inputs, INPUTS);
        if report.panics > 0 || report.violations > 0 {
            failures.push(format!("{name}: {:?} {:?}", report.first_panic, report.first_violation));
        }
        if report.accepted == 0 || report.refused == 0 {
            failures.push(format!("{name}: {} accepted, {} refused", report.accepted, report.refused));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn a_seed_replays_the_same_inputs() {
    let target = build("io").expect("io builds");
    let mutator = lifelong_fuzz::mutate::Mutator::new(target.corpus(), target.format());
    for index in [0, 1, 977] {
        let a = run::input(&mutator, "io", DEFAULT_SEED, index);
        assert_eq!(a, run::input(&mutator, "io", DEFAULT_SEED, index));
    }
    let differ = (0..64).any(|i| run::input(&mutator, "io", 1, i) != run::input(&mutator, "io", 2, i));
    assert!(differ, "two seeds made the same inputs");
}
