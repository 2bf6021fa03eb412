//! One closed-loop run: the simulated plant (drift and measurement noise as its scenario says),
//! a controller (the MPC on a model, optionally adapted online by an adapter inside the loop,
//! or the PI loops), the setpoint and disturbance schedules; the trace of what happened.

use crate::adaptation::{Adapter, AdapterConfig, Sample};
use crate::control::{ControlError, Controller, SwapCounters};
use crate::model_file::ModelFile;
use crate::rng::Rng;

use super::pi::{tune, PiController, PiTuning, StepTest};
use super::scenario::{at, ControlScenario};

/// The controller of a run.
#[derive(Debug, Clone)]
pub enum LoopController {
    /// The MPC on `file`'s model, adapted online by an adapter with these settings if given.
    Mpc {
        /// The model the controller starts with.
        file: Box<ModelFile>,
        /// The adapter inside the loop, if any.
        adapter: Option<Box<AdapterConfig>>,
        /// Offset-free action on or off (the scenario's setting is replaced).
        offset_free: bool,
    },
    /// One PI loop per controlled output, paired with the manipulated input of the same
    /// position in the control section, tuned by the rule of `pi`.
    Pi,
}

/// What a run did, sample by sample; plant units.
#[derive(Debug, Clone, Default)]
pub struct LoopTrace {
    /// Sample times (s).
    pub times: Vec<f64>,
    /// Setpoint of each controlled output.
    pub reference: Vec<Vec<f64>>,
    /// Noise-free plant output of each controlled output.
    pub outputs: Vec<Vec<f64>>,
    /// Each manipulated input as applied.
    pub manipulated: Vec<Vec<f64>>,
    /// Solve time per step (ms) (MPC only).
    pub solve_ms: Vec<f64>,
    /// Gauss-Newton iterations per step (MPC only).
    pub iterations: Vec<usize>,
    /// Steps whose solve failed and held the last command.
    pub held: usize,
    /// Commands outside a box or rate limit, counted against the limits as written.
    pub violations: usize,
    /// The controller's record of weight versions (MPC only).
    pub swaps: SwapCounters,
    /// Updates the adapter put in force (adapted rows only).
    pub adapter_accepted: usize,
    /// The model in force at the end, with its final weights (MPC only).
    pub final_model: Option<ModelFile>,
    /// The PI tunings (PI only).
    pub pi: Vec<PiTuning>,
}

/// Why a closed-loop run could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ClosedLoopError {
    /// The control section or a call was refused.
    #[error(transparent)]
    Control(#[from] ControlError),
    /// The adapter refused its settings.
    #[error("adapter settings: {0}")]
    Adapter(String),
    /// The model is of another plant than the scenario's.
    #[error("the model's signals are {model}'s, the scenario runs {scenario}")]
    OtherPlant {
        /// The model's plant.
        model: String,
        /// The scenario's.
        scenario: String,
    },
}

/// Runs `scenario` in closed loop with `controller`.
///
/// # Errors
/// [`ClosedLoopError`] for a control section, a model or adapter settings that do not fit.
pub fn run_loop(
    scenario: &ControlScenario,
    controller: &LoopController,
) -> Result<LoopTrace, ClosedLoopError> {
    let system = scenario.plant.system;
    let signals = system.signals();
    let plant = scenario.plant.plant();
    let tau = signals.tau;
    let input_names: Vec<&str> = signals.inputs.iter().map(|s| s.name.as_str()).collect();
    let output_names: Vec<&str> = signals.outputs.iter().map(|s| s.name.as_str()).collect();
    let cv_names: Vec<&str> = scenario.control.controlled.iter().map(|c| c.name.as_str()).collect();
    let initial_input: Vec<f64> = input_names.iter().map(|n| scenario.initial_input[*n]).collect();
    let initial_reference: Vec<f64> = cv_names.iter().map(|n| scenario.setpoint[0].values[*n]).collect();
    let normalisation = match controller {
        LoopController::Mpc { file, .. } => file.normalisation.clone(),
        LoopController::Pi => crate::data::Normalisation {
            input_min: signals.inputs.iter().map(|s| s.min.unwrap_or(-1.0)).collect(),
            input_max: signals.inputs.iter().map(|s| s.max.unwrap_or(1.0)).collect(),
            output_min: vec![-1.0; output_names.len()],
            output_max: vec![1.0; output_names.len()],
        },
    };
    let setup = scenario.control.validate(&signals, &normalisation)?;
    let limits = setup.limits();
    let mv = setup.manipulated_indices();
    let cv = setup.controlled_indices();
    let mut trace = LoopTrace::default();
    let mut mpc = None;
    let mut adapter = None;
    let mut pi = None;
    match controller {
        LoopController::Mpc { file, adapter: settings, offset_free } => {
            if file.signals.name != signals.name {
                return Err(ClosedLoopError::OtherPlant {
                    model: file.signals.name.clone(),
                    scenario: signals.name.clone(),
                });
            }
            let mut config = scenario.control.clone();
            config.offset_free = *offset_free;
            mpc = Some(Controller::for_model_file(file, &config, &initial_input)?);
            if let Some(settings) = settings {
                let config = AdapterConfig {
                    adapt_between_s: Some(scenario.plant.adaptation_interval()),
                    ..(**settings).clone()
                };
                adapter = Some(
                    Adapter::for_model_file(file, config)
                        .map_err(|e| ClosedLoopError::Adapter(e.to_string()))?
                        .with_sampling_time(tau),
                );
            }
        }
        LoopController::Pi => {
            let nominal = plant.frozen(scenario.plant.base_parameters());
            let x0 = scenario.plant.initial_state();
            let samples = (200.0 / tau).ceil() as usize;
            let test = StepTest { plant: &nominal, x0: &x0, u0: &initial_input, tau, samples };
            let loops: Vec<PiTuning> =
                cv.iter().zip(&mv).zip(&limits).map(|((&o, &i), l)| tune(&test, o, i, (l.0, l.1))).collect();
            trace.pi = loops.clone();
            pi = Some(PiController::new(
                loops,
                limits.clone(),
                tau,
                mv.iter().map(|&i| initial_input[i]).collect(),
            ));
        }
    }
    let sigma = scenario.plant.noise_sigma();
    let mut noise = Rng::for_stream(scenario.plant.seed, &[1]);
    let mut x = scenario.plant.initial_state();
    let mut applied = initial_input.clone();
    let dist_names: Vec<&str> = input_names.clone();
    for k in 0..scenario.plant.samples() {
        let t = plant.sample_time(k);
        let y_true = plant.output(&x);
        let y: Vec<f64> = y_true.iter().zip(&sigma).map(|(v, s)| v + s * noise.normal()).collect();
        let reference = at(&scenario.setpoint, t, &cv_names, &initial_reference);
        let mut measured = at(&scenario.disturbance, t, &dist_names, &initial_input);
        for &i in &mv {
            measured[i] = applied[i];
        }
        let last: Vec<f64> = mv.iter().map(|&i| applied[i]).collect();
        if let Some(controller) = mpc.as_mut() {
            let command = controller.step(&measured, &y, &reference)?;
            trace.solve_ms.push(command.solve_ms);
            trace.iterations.push(command.iterations);
            trace.held += usize::from(command.status.holds());
            applied = command.inputs;
        } else if let Some(pi) = pi.as_mut() {
            let u = pi.step(&y, &reference);
            applied = measured.clone();
            for (m, &i) in mv.iter().enumerate() {
                applied[i] = u[m];
            }
        }
        for (m, &i) in mv.iter().enumerate() {
            let (min, max, rate) = limits[m];
            let v = applied[i];
            trace.violations += usize::from(!(v >= min && v <= max && (v - last[m]).abs() <= rate));
        }
        if let (Some(adapter), Some(controller)) = (adapter.as_mut(), mpc.as_mut()) {
            let sample = Sample { seq: k as u64, t, u: applied.clone(), y: y.clone() };
            if let Ok(Some(update)) = adapter.push(&sample) {
                trace.adapter_accepted += usize::from(update.accepted);
                controller.offer_update(&update);
            }
        }
        trace.times.push(t);
        trace.reference.push(reference);
        trace.outputs.push(cv.iter().map(|&c| y_true[c]).collect());
        trace.manipulated.push(mv.iter().map(|&i| applied[i]).collect());
        x = plant.step(&x, &applied, t);
    }
    if let (Some(controller), LoopController::Mpc { file, .. }) = (mpc.as_ref(), controller) {
        trace.swaps = controller.counters();
        let mut last = (**file).clone();
        last.model = controller.model().clone();
        trace.final_model = Some(last);
    }
    Ok(trace)
}
