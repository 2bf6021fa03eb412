//! One window's time for the default setting and the paper's (LSTM, N = 10) on a few of the
//! suite's reactor-2 scenarios, repeated so that its median is steady and so that a profiler
//! sees mostly the window's own work. Run with `cargo bench --bench window`; pass scenario
//! files to time those instead, and `--default` or `--paper` to time one setting only.

use lifelong::adaptation::AdapterConfig;
use lifelong::experiment::{run_adaptation, scenario_samples};
use lifelong::model_file::ModelFile;
use lifelong::scenario::Scenario;
use lifelong::stats::median;

const SCENARIOS: [&str; 3] = [
    "scenarios/suite/reactor2-01-kA-ramp.toml",
    "scenarios/suite/reactor2-05-T0-ramp.toml",
    "scenarios/suite/reactor2-07-kA-step.toml",
];
const REPEATS: usize = 5;

fn main() {
    let model =
        std::fs::read_to_string("models/lstm.json").expect("run from the repository: models/lstm.json");
    let file = ModelFile::from_json(&model).expect("models/lstm.json");
    let given: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    let paths: Vec<String> =
        if given.is_empty() { SCENARIOS.iter().map(|s| s.to_string()).collect() } else { given };
    println!("window time [ms], LSTM, N = 10, median over {REPEATS} runs of each scenario's windows");
    for path in paths {
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        let scenario: Scenario = toml::from_str::<Scenario>(&text)
            .map_err(|e| e.to_string())
            .and_then(|s| s.validate().map_err(|e| e.to_string()))
            .unwrap_or_else(|e| panic!("{path}: {e}"));
        let samples = scenario_samples(&scenario);
        let [from, until] = scenario.adaptation_interval();
        let settings = [("default", AdapterConfig::default()), ("paper", AdapterConfig::paper())];
        let chosen: Vec<_> = settings.iter().filter(|(name, _)| wanted(name)).collect();
        for (name, config) in chosen {
            let mut times = Vec::new();
            for _ in 0..REPEATS {
                let run = run_adaptation(&file, config, &samples, from, until).expect("the setting fits");
                times.extend(run.updates.iter().map(|u| u.solve_ms));
            }
            println!("  {path:<48} {name:<8} {:.3} ({} windows)", median(&times), times.len());
        }
    }
}

/// Whether the setting `name` is timed: every one unless `--default` or `--paper` names one.
fn wanted(name: &str) -> bool {
    let flags: Vec<String> = std::env::args().filter(|a| a == "--default" || a == "--paper").collect();
    flags.is_empty() || flags.iter().any(|f| f[2..] == *name)
}
