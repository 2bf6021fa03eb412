//! The control section as written (by signal name, in plant units) and its validated form (by
//! index, in the model's normalised units).
//!
//! Written as TOML, e.g.
//!
//! ```toml
//! horizon = 50
//! moves = 10
//! [[manipulated]]
//! name = "F20"
//! min = 3.0
//! max = 7.0
//! max_rate = 0.2     # per sample
//! move_weight = 0.1
//! [[controlled]]
//! name = "xA2"
//! weight = 1.0
//! ```
//!
//! Weights apply to normalised signals (inputs to [-1, 1] by their ranges, outputs by the
//! training data's extremes), so that a weight of one means the same on every signal.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::ControlError;
use crate::data::Normalisation;
use crate::observer::EstimatorConfig;
use crate::signals::Signals;

/// One manipulated input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ManipulatedInput {
    /// The input's name in the plant's signals.
    pub name: String,
    /// Lowest command, plant units.
    pub min: f64,
    /// Highest command, plant units.
    pub max: f64,
    /// Largest change between two consecutive commands, plant units per sample; no rate limit
    /// when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_rate: Option<f64>,
    /// R: weight of a normalised move Δu² (> 0, which keeps each solve strictly convex).
    #[serde(default = "default_move_weight")]
    pub move_weight: f64,
}

/// One controlled output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ControlledOutput {
    /// The output's name in the plant's signals.
    pub name: String,
    /// Q: weight of the normalised tracking error squared (≥ 0).
    #[serde(default = "default_weight")]
    pub weight: f64,
}

/// The solver's budget and tolerances.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct SolverSettings {
    /// Gauss-Newton iterations per step (each one QP on the moves), at least 1.
    pub max_iterations: usize,
    /// Active-set iterations per QP, at least 1.
    pub max_qp_iterations: usize,
    /// Wall-clock budget of a step (ms); none when absent. A step that runs out keeps its best
    /// feasible iterate; results then depend on the machine, so the experiments leave it unset.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_budget_ms: Option<f64>,
    /// Converged when an iteration lowers the cost by less than this fraction of it.
    pub tolerance: f64,
    /// Initial Levenberg-Marquardt damping μ (added to the Gauss-Newton Hessian as μ I).
    pub initial_damping: f64,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            max_iterations: 10,
            max_qp_iterations: 200,
            time_budget_ms: None,
            tolerance: 1e-6,
            initial_damping: 1e-6,
        }
    }
}

/// When a new version of the weights is taken.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct SwapSettings {
    /// W: if set, a new version is taken only if, simulated from the state estimate of W
    /// samples ago over the inputs since, it predicts the controlled outputs measured since at
    /// least as well as the version in force. Every accepted version is taken when absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub check_samples: Option<usize>,
}

/// A controller's settings, by signal name; see the module documentation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ControlConfig {
    /// Np: predicted samples.
    #[serde(default = "default_horizon")]
    pub horizon: usize,
    /// Nc: free moves per manipulated input over the horizon.
    #[serde(default = "default_moves")]
    pub moves: usize,
    /// Samples each move is held (move blocking), Nc values summing to Np; equal blocks (the
    /// last takes the remainder) when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub blocks: Option<Vec<usize>>,
    /// The inputs the controller sets; the plant's other inputs are measured disturbances,
    /// held at their last value over the horizon.
    pub manipulated: Vec<ManipulatedInput>,
    /// The outputs that track a reference.
    pub controlled: Vec<ControlledOutput>,
    /// Offset-free tracking: the predictions are corrected by a filtered estimate of the
    /// output disturbance d̂ (measured minus estimated output).
    #[serde(default = "default_true")]
    pub offset_free: bool,
    /// α in (0, 1]: d̂ ← (1 − α) d̂ + α (y − ŷ) each sample.
    #[serde(default = "default_filter")]
    pub disturbance_filter: f64,
    /// The state estimator on the model in force. The default, the open-loop estimate, puts
    /// all of the model's error into d̂, which makes the loop offset-free exactly; a Kalman
    /// filter moves part of the error into the state, where the prediction forgets it over the
    /// horizon and leaves part of an offset.
    #[serde(default)]
    pub estimator: EstimatorConfig,
    /// Solver budget.
    #[serde(default)]
    pub solver: SolverSettings,
    /// Model swap policy.
    #[serde(default)]
    pub swap: SwapSettings,
    /// A dither added to the commands; none when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dither: Option<Dither>,
}

fn default_move_weight() -> f64 {
    0.1
}
fn default_weight() -> f64 {
    1.0
}
fn default_horizon() -> usize {
    50
}
fn default_moves() -> usize {
    10
}
fn default_true() -> bool {
    true
}
fn default_filter() -> f64 {
    0.3
}

/// An affine map between plant units and the model's units, z = (v − offset) · scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Affine {
    offset: f64,
    scale: f64,
}

impl Affine {
    fn new(lo: f64, hi: f64) -> Self {
        // z = 2 (v − lo) / (hi − lo) − 1 = (v − (lo + hi) / 2) · 2 / (hi − lo)
        Self { offset: 0.5 * (lo + hi), scale: 2.0 / (hi - lo) }
    }
    pub(crate) fn to_model(self, v: f64) -> f64 {
        (v - self.offset) * self.scale
    }
    pub(crate) fn to_plant(self, z: f64) -> f64 {
        z / self.scale + self.offset
    }
    pub(crate) fn rate_to_model(self, dv: f64) -> f64 {
        dv * self.scale
    }
}

/// One manipulated input, validated: its index and its limits in model units.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Manipulated {
    pub(crate) index: usize,
    pub(crate) lo: f64,
    pub(crate) hi: f64,
    /// Largest move per sample in model units (infinite without a rate limit).
    pub(crate) rate: f64,
    pub(crate) weight: f64,
    /// The limits as written, plant units (max_rate infinite when absent): the command is
    /// clamped to these last, so that no rounding of the unit conversion can cross them.
    pub(crate) plant: (f64, f64, f64),
}

/// A dither on the manipulated inputs, to keep closed-loop data informative for the adapter: a
/// random sign, held `period_samples`, times the amplitude, added to each command (and clamped
/// with it to the limits, which it never breaks).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Dither {
    /// Samples each sign is held, at least 1.
    pub period_samples: usize,
    /// Amplitude by manipulated input, plant units (≥ 0); an input not named has none.
    pub amplitude: std::collections::BTreeMap<String, f64>,
    /// Seed of the signs.
    #[serde(default)]
    pub seed: u64,
}

/// A control section checked against a plant's signals and a model's normalisation.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlSetup {
    pub(crate) horizon: usize,
    /// Sample (from 0) at which each move starts.
    pub(crate) starts: Vec<usize>,
    pub(crate) manipulated: Vec<Manipulated>,
    /// Index and weight of each controlled output.
    pub(crate) controlled: Vec<(usize, f64)>,
    pub(crate) inputs: Vec<Affine>,
    pub(crate) outputs: Vec<Affine>,
    pub(crate) input_names: Vec<String>,
    pub(crate) output_names: Vec<String>,
    pub(crate) offset_free: bool,
    pub(crate) filter: f64,
    pub(crate) estimator: EstimatorConfig,
    pub(crate) solver: SolverSettings,
    pub(crate) swap: SwapSettings,
    /// Period and amplitude (plant units, per manipulated input) of the dither, and its seed.
    pub(crate) dither: Option<(usize, Vec<f64>, u64)>,
}

impl ControlSetup {
    /// Number of manipulated inputs.
    pub fn n_manipulated(&self) -> usize {
        self.manipulated.len()
    }
    /// Number of controlled outputs.
    pub fn n_controlled(&self) -> usize {
        self.controlled.len()
    }
    /// Np.
    pub fn horizon(&self) -> usize {
        self.horizon
    }
    /// Nc.
    pub fn moves(&self) -> usize {
        self.starts.len()
    }
    /// Number of decision variables, Nc · n_mv.
    pub fn n_variables(&self) -> usize {
        self.starts.len() * self.manipulated.len()
    }
    /// Index in the plant's inputs of each manipulated input.
    pub fn manipulated_indices(&self) -> Vec<usize> {
        self.manipulated.iter().map(|m| m.index).collect()
    }
    /// Index in the plant's outputs of each controlled output.
    pub fn controlled_indices(&self) -> Vec<usize> {
        self.controlled.iter().map(|c| c.0).collect()
    }
    /// Names of the controlled outputs.
    pub fn controlled_names(&self) -> Vec<&str> {
        self.controlled.iter().map(|c| self.output_names[c.0].as_str()).collect()
    }
    /// Names of the manipulated inputs.
    pub fn manipulated_names(&self) -> Vec<&str> {
        self.manipulated.iter().map(|m| self.input_names[m.index].as_str()).collect()
    }
    /// Limits of each manipulated input in plant units: (min, max, max_rate per sample).
    pub fn limits(&self) -> Vec<(f64, f64, f64)> {
        self.manipulated.iter().map(|m| m.plant).collect()
    }
    /// Whether the predictions are corrected by the disturbance estimate.
    pub fn offset_free(&self) -> bool {
        self.offset_free
    }
}

fn finite_weight(name: &str, value: f64, strict: bool) -> Result<f64, ControlError> {
    let ok = value.is_finite() && if strict { value > 0.0 } else { value >= 0.0 };
    if ok {
        Ok(value)
    } else {
        Err(ControlError::BadWeight {
            name: name.into(),
            required: if strict { "> 0" } else { ">= 0" },
            value,
        })
    }
}

fn unique<'a>(names: impl Iterator<Item = &'a str>) -> Result<(), ControlError> {
    let mut seen = std::collections::BTreeSet::new();
    for name in names {
        if !seen.insert(name) {
            return Err(ControlError::Duplicate(name.into()));
        }
    }
    Ok(())
}

impl ControlConfig {
    /// Parses a TOML control section (not yet validated: see [`validate`](Self::validate)).
    ///
    /// # Errors
    /// [`ControlError::Format`] for malformed, missing or unknown fields.
    pub fn from_toml(text: &str) -> Result<Self, ControlError> {
        toml::from_str(text).map_err(|e| ControlError::Format(e.to_string()))
    }

    /// Move start samples: the given blocks, or Nc equal blocks, the last taking the rest.
    fn starts(&self) -> Result<Vec<usize>, ControlError> {
        let (np, nc) = (self.horizon, self.moves);
        if np == 0 || nc == 0 || nc > np {
            return Err(ControlError::BadHorizon(format!(
                "need 1 <= moves <= horizon, found moves {nc}, horizon {np}"
            )));
        }
        let blocks = match &self.blocks {
            Some(b) => b.clone(),
            None => {
                let len = np / nc;
                (0..nc).map(|j| if j + 1 == nc { np - len * (nc - 1) } else { len }).collect()
            }
        };
        if blocks.len() != nc || blocks.contains(&0) || blocks.iter().sum::<usize>() != np {
            return Err(ControlError::BadHorizon(format!(
                "blocks must be {nc} positive lengths summing to {np}, found {blocks:?}"
            )));
        }
        Ok(blocks.iter().scan(0, |start, len| Some(std::mem::replace(start, *start + len))).collect())
    }

    /// Checks the section against a plant's signals and the model's normalisation.
    ///
    /// # Errors
    /// [`ControlError`] naming the first problem: an unknown or repeated signal, limits
    /// outside the model's input range or inverted, a bad weight, horizon or filter.
    pub fn validate(
        &self,
        signals: &Signals,
        normalisation: &Normalisation,
    ) -> Result<ControlSetup, ControlError> {
        let (nu, ny) = (signals.inputs.len(), signals.outputs.len());
        if normalisation.n_inputs() != nu || normalisation.n_outputs() != ny {
            return Err(ControlError::Dimension {
                what: "normalisation",
                expected: nu + ny,
                found: normalisation.n_inputs() + normalisation.n_outputs(),
            });
        }
        let starts = self.starts()?;
        if self.manipulated.is_empty() {
            return Err(ControlError::Empty("manipulated input"));
        }
        if self.controlled.is_empty() {
            return Err(ControlError::Empty("controlled output"));
        }
        unique(self.manipulated.iter().map(|m| m.name.as_str()))?;
        unique(self.controlled.iter().map(|c| c.name.as_str()))?;
        if !(self.disturbance_filter > 0.0 && self.disturbance_filter <= 1.0) {
            return Err(ControlError::BadSetting(format!(
                "disturbance_filter must be in (0, 1], found {}",
                self.disturbance_filter
            )));
        }
        let s = &self.solver;
        if s.max_iterations == 0 || s.max_qp_iterations == 0 {
            return Err(ControlError::BadSetting("solver iterations must be at least 1".into()));
        }
        let non_negative = |v: f64| v.is_finite() && v >= 0.0;
        if !(non_negative(s.tolerance) && non_negative(s.initial_damping)) {
            return Err(ControlError::BadSetting(
                "solver tolerance and damping must be finite and >= 0".into(),
            ));
        }
        if s.time_budget_ms.is_some_and(|t| !(t.is_finite() && t > 0.0)) {
            return Err(ControlError::BadSetting("time_budget_ms must be finite and > 0".into()));
        }
        if self.swap.check_samples == Some(0) {
            return Err(ControlError::BadSetting("swap.check_samples must be at least 1".into()));
        }
        let n = normalisation;
        let inputs: Vec<Affine> = (0..nu).map(|j| Affine::new(n.input_min[j], n.input_max[j])).collect();
        let outputs: Vec<Affine> = (0..ny).map(|j| Affine::new(n.output_min[j], n.output_max[j])).collect();
        let mut manipulated = Vec::new();
        for m in &self.manipulated {
            let index = signals
                .inputs
                .iter()
                .position(|s| s.name == m.name)
                .ok_or_else(|| ControlError::UnknownInput(m.name.clone()))?;
            let bad = |problem: String| ControlError::BadLimits { name: m.name.clone(), problem };
            if !(m.min.is_finite() && m.max.is_finite() && m.min <= m.max) {
                return Err(bad(format!("need finite min <= max, found [{}, {}]", m.min, m.max)));
            }
            let rate = match m.max_rate {
                Some(r) if !(r.is_finite() && r >= 0.0) => {
                    return Err(bad(format!("max_rate must be finite and >= 0, found {r}")))
                }
                Some(r) => inputs[index].rate_to_model(r),
                None => f64::INFINITY,
            };
            manipulated.push(Manipulated {
                index,
                lo: inputs[index].to_model(m.min),
                hi: inputs[index].to_model(m.max),
                rate,
                weight: finite_weight(&m.name, m.move_weight, true)?,
                plant: (m.min, m.max, m.max_rate.unwrap_or(f64::INFINITY)),
            });
        }
        let mut controlled = Vec::new();
        for c in &self.controlled {
            let index = signals
                .outputs
                .iter()
                .position(|s| s.name == c.name)
                .ok_or_else(|| ControlError::UnknownOutput(c.name.clone()))?;
            controlled.push((index, finite_weight(&c.name, c.weight, false)?));
        }
        let dither = match &self.dither {
            None => None,
            Some(d) => {
                if d.period_samples == 0 {
                    return Err(ControlError::BadSetting("dither.period_samples must be at least 1".into()));
                }
                for (name, a) in &d.amplitude {
                    if !self.manipulated.iter().any(|m| &m.name == name) {
                        return Err(ControlError::UnknownInput(name.clone()));
                    }
                    if !(a.is_finite() && *a >= 0.0) {
                        return Err(ControlError::BadSetting(format!(
                            "dither amplitude of {name} must be finite and >= 0"
                        )));
                    }
                }
                let amplitude = self
                    .manipulated
                    .iter()
                    .map(|m| d.amplitude.get(&m.name).copied().unwrap_or(0.0))
                    .collect();
                Some((d.period_samples, amplitude, d.seed))
            }
        };
        Ok(ControlSetup {
            dither,
            horizon: self.horizon,
            starts,
            manipulated,
            controlled,
            inputs,
            outputs,
            input_names: signals.inputs.iter().map(|s| s.name.clone()).collect(),
            output_names: signals.outputs.iter().map(|s| s.name.clone()).collect(),
            offset_free: self.offset_free,
            filter: self.disturbance_filter,
            estimator: self.estimator.clone(),
            solver: self.solver.clone(),
            swap: self.swap.clone(),
        })
    }
}
