//! Settings of the moving-horizon adapter.

use super::noise::NoiseFollowing;
use super::probation::ProbationSettings;
use super::refit::RefitSettings;
use super::robust::WindowLoss;
use super::solver::SolverSettings;
use crate::observer::EstimatorConfig;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Why adapter settings were refused: the setting at fault, by its name in a settings file
/// (`horizon`, `gate.dead_zone`, `prior.readout_mu`, ...), and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{reason}")]
pub struct SettingsError {
    /// The setting at fault.
    pub setting: &'static str,
    /// What is wrong, in a sentence that names the setting.
    pub reason: String,
}

pub(super) fn invalid(setting: &'static str, reason: impl Into<String>) -> SettingsError {
    SettingsError { setting, reason: reason.into() }
}

/// `Ok` for a finite `value` >= 0, else the error naming `setting`.
pub(super) fn non_negative(setting: &'static str, value: f64) -> Result<(), SettingsError> {
    match value.is_finite() && value >= 0.0 {
        true => Ok(()),
        false => Err(invalid(setting, format!("{setting} must be finite and >= 0, got {value}"))),
    }
}

/// How the prior term weighs the distance to the previous weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PriorWeighting {
    /// The paper's μ ‖Θ − Θ*_{k-N}‖².
    Scalar,
    /// The paper's prior with its own weight for the linear output layer (U_y, b_y of the LSTM
    /// and GRU): μ ‖Θ_rec − Θ*_rec‖² + μ_y ‖Θ_y − Θ*_y‖². A drift of the plant's parameters is
    /// mostly a change of what the hidden state means for the outputs: a nearly free readout
    /// (small μ_y) follows it while a strong μ keeps the dynamics the offline training found.
    /// The ESN's trained weights are all readout (μ_y); the NNARX has no separate readout (μ).
    SplitReadout {
        /// Weight μ_y of the readout's distance to its previous value, > 0.
        readout_mu: f64,
    },
    /// μ ‖Θ − Θ*‖² plus Σ_j β F_j (Θ_j − Θ*_j)², F the diagonal of the Gauss-Newton curvature
    /// JᵀJ accumulated over past windows with a forgetting factor: weights that past data
    /// pinned down move less (an online form of elastic weight consolidation / arrival cost).
    Curvature {
        /// Strength β of the accumulated curvature.
        strength: f64,
        /// Forgetting factor of the accumulation per window, in (0, 1].
        decay: f64,
    },
    /// The full information of past windows as the prior matrix, M ← λ (M + ΦᵀΦ) + (1 − λ) μ I,
    /// starting from μ I: the arrival cost of recursive least squares with forgetting factor
    /// λ, which remembers all past data instead of only the last solution. For the ESN, whose
    /// update is linear, this is exact and solved in closed form; other families refuse it.
    Information {
        /// Forgetting factor λ per window, in (0, 1].
        decay: f64,
    },
    /// The arrival cost of an extended Kalman filter on the weights, ‖Θ − Θ*‖²_{P⁻¹}: P starts
    /// at I/μ and absorbs every window's Gauss-Newton information JᵀJ (at the new Θ*), then
    /// P ← P/λ + q I, so past windows keep pinning the directions they identified while the
    /// drift can still be followed. For any family with a Jacobian; O(n² m) per window.
    ArrivalCost {
        /// Forgetting factor λ per window, in (0, 1].
        forgetting: f64,
        /// Random-walk variance q added to P's diagonal per window, >= 0.
        process_noise: f64,
        /// Fraction ρ of the way P moves back to the scalar prior's I/μ per window, in [0, 1):
        /// P ← (1 − ρ) P + ρ I/μ, a forgetting that never weakens the prior below μ.
        #[serde(default)]
        relaxation: f64,
        /// Factor on P₀ for the readout weights (U_y, b_y of the LSTM and GRU), >= 1 lets the
        /// linear output layer move more than the recurrent weights; 1 for other families.
        #[serde(default = "one")]
        readout_scale: f64,
    },
}

/// Serde default of the settings whose neutral value is 1 (here and in `probation`).
pub(super) fn one() -> f64 {
    1.0
}

/// Settings of the validation gate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GateSettings {
    /// Windows before the update's own that it must predict at least as well, >= 1.
    pub windows: usize,
    /// Older stretches kept besides, 0 for none.
    #[serde(default)]
    pub archive: usize,
    /// Windows in one older stretch, >= 1 when `archive` > 0.
    #[serde(default = "three")]
    pub archive_windows: usize,
    /// Windows between the starts of two older stretches, >= `archive_windows`.
    #[serde(default = "ten")]
    pub archive_every: usize,
    /// κ >= 0: an update may lose on the older stretches (squared error summed) at most κ
    /// times what it gains on the recent windows.
    #[serde(default)]
    pub archive_give_back: f64,
    /// D >= 0, the dead zone: no update is put in force while the weights in force explain the
    /// recent windows within D times the model's own error (its validation loss, from its
    /// file) plus the measurement noise; 0 for none. A model is never exact, and where it is
    /// as right as it can be, an update can only fit what it gets wrong in the operating
    /// region of the moment, and be worse everywhere else.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub dead_zone: f64,
    /// λ >= 0: an update may change the model's predictions on the older stretches' inputs,
    /// per value, by at most λ times its gain per value on the recent windows; 0 for no such
    /// check.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub change_ratio: f64,
    /// z >= 0: the update's gain on the recent windows must exceed z standard errors of its
    /// per-window gains, not only be positive; 0 for any gain. Measurement noise and a
    /// transient the model never got right leave gains that differ from window to window and
    /// average near zero; a drift's gain is there in every window.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub significance: f64,
}

/// Serde skip of the settings left out when 0, off (here and in `probation`).
pub(super) fn is_zero(value: &f64) -> bool {
    *value == 0.0
}

impl GateSettings {
    /// A gate over the `windows` recent windows only.
    pub fn recent(windows: usize) -> Self {
        Self {
            windows,
            archive: 0,
            archive_windows: three(),
            archive_every: ten(),
            archive_give_back: 0.0,
            dead_zone: 0.0,
            change_ratio: 0.0,
            significance: 0.0,
        }
    }

    fn validate(&self) -> Result<(), SettingsError> {
        if self.windows == 0 {
            return Err(invalid("gate.windows", "the validation gate needs at least 1 window"));
        }
        let older_fit = self.archive_windows >= 1
            && self.archive_every >= self.archive_windows
            && self.archive_give_back.is_finite()
            && self.archive_give_back >= 0.0;
        if self.archive > 0 && !older_fit {
            return Err(invalid("gate.archive", "the gate's older stretches need 1 <= archive_windows <= archive_every and a finite archive_give_back >= 0"));
        }
        non_negative("gate.dead_zone", self.dead_zone)?;
        non_negative("gate.change_ratio", self.change_ratio)?;
        non_negative("gate.significance", self.significance)?;
        if self.change_ratio > 0.0 && self.archive == 0 {
            return Err(invalid(
                "gate.change_ratio",
                "the gate's change_ratio is measured on its older stretches: set archive >= 1",
            ));
        }
        Ok(())
    }
}

fn three() -> usize {
    3
}

fn ten() -> usize {
    10
}

/// Settings of the adapter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct AdapterConfig {
    /// N: a window holds N + 1 samples and an update is solved every N samples.
    pub horizon: usize,
    /// W: samples back each window problem reaches (it holds W + 1 samples), at least N. The
    /// paper's problem has W = N (absent); a longer W makes overlapping windows, each solved
    /// every N samples with more data.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window: Option<usize>,
    /// μ: weight of the prior ‖Θ − Θ*_{k-N}‖².
    pub mu: f64,
    /// The prior's form.
    pub prior: PriorWeighting,
    /// How the window's residuals are counted: the paper's squares, or Huber's loss.
    pub loss: WindowLoss,
    /// Every prior weight multiplied by 1 + σ̂² / σ₀², σ̂ a running estimate of the white
    /// measurement noise (see `noise`); `false`: the weights as set. Left out of a settings
    /// file, the default setting's.
    #[serde(with = "super::switch")]
    #[schemars(with = "super::switch::Switch<NoiseFollowing>")]
    pub noise_following: Option<NoiseFollowing>,
    /// The validation gate (see `gate`): an update is put in force only if it predicts the
    /// windows before its own at least as well as the weights in force; `false`: every update
    /// that lowers its window's cost is. Left out of a settings file, the default setting's:
    /// off, as probation replaces it (a gate needs `probation = false`).
    #[serde(with = "super::switch")]
    #[schemars(with = "super::switch::Switch<GateSettings>")]
    pub gate: Option<GateSettings>,
    /// Probation (see `probation`): the adapter follows the plant on a line of weights of its
    /// own, and puts a copy of it in force only after it predicted the windows that followed
    /// it significantly better than the weights in force; `false`: every update the gate (if
    /// set) lets through is. Instead of the gate. Left out of a settings file, the default
    /// setting's.
    #[serde(with = "super::switch")]
    #[schemars(with = "super::switch::Switch<ProbationSettings>")]
    pub probation: Option<ProbationSettings>,
    /// A memory of the last samples and, every few windows, a refit of probation's line on
    /// it (see `refit`); needs probation. Absent: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refit: Option<RefitSettings>,
    /// Samples the state estimate runs before the first window (and after a gap), so that it
    /// forgets its arbitrary start: the 10 s washout.
    pub warmup: usize,
    /// Check the δISS residual of every new Θ; a step that would break a condition that held
    /// is shrunk, and rejected if shrinking does not help.
    pub stability_guard: bool,
    /// Updates run only for samples whose time seq·τ is in [from, until) seconds; outside,
    /// windows still roll and the state estimate follows the plant. Absent: always (a service
    /// beside a plant). The paper adapts during the drift only: [100, 200].
    /// An open end (`inf`) is written to JSON, which has no infinity, as the largest float,
    /// and read back as `inf`.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "open_ended_interval")]
    #[schemars(with = "Option<[f64; 2]>")]
    pub adapt_between_s: Option<[f64; 2]>,
    /// The state estimate at each window's start: the model run open loop with the weights in
    /// force (the default), or an observer that corrects it with the measured outputs.
    pub estimator: EstimatorConfig,
    /// The solver's tolerances and budgets.
    pub solver: SolverSettings,
}

/// The default setting, chosen on the scenario suite (`lifelong sweep --suite scenarios/suite`,
/// docs/adaptation.md, "Robust by default"): the paper's N = 10 with the split readout prior
/// (μ = 10 on the dynamics, μ_y = 0.03 on the readout), Huber's loss (K = 0.1), a prior that
/// follows the measurement noise (σ₀ = 1e-3) and probation (trials of 2 windows, one every
/// window, z = 2 and a gain of a tenth of the cost in force, a dead zone of 10 with a memory
/// of about 10 windows and a hysteresis of a quarter). On every drift of both plants' suites
/// it is never worse than the unadapted model at any scored time, and on seeds 7 to 24 no
/// update went into force on a plant that does not drift; on the paper's noise-free drift it
/// ends at 0.60e-5 (the paper's setting 1.45e-5), with 0.1 % measurement noise at 0.71e-5
/// (32.46e-5), and a noisy reactor that does not drift ends 300 s of updates at the unadapted
/// error (the paper's setting: 145 times).
impl Default for AdapterConfig {
    fn default() -> Self {
        Self {
            mu: 10.0,
            prior: PriorWeighting::SplitReadout { readout_mu: 0.03 },
            loss: WindowLoss::huber(0.1),
            noise_following: Some(NoiseFollowing::with_reference(1e-3)),
            probation: Some(ProbationSettings::DEFAULT),
            ..Self::paper()
        }
    }
}

impl AdapterConfig {
    /// The settings tables written `false` when off (see `switch`): those on by default, and
    /// the gate, which was until probation replaced it. A reader of settings written before
    /// they were always written takes a left out one as off.
    pub const SWITCHED: [&'static str; 3] = ["noise_following", "gate", "probation"];

    /// The paper's setting, Table III's best: N = 10, the scalar prior μ = 0.1, squared
    /// residuals, every update that lowers its window's cost put in force.
    pub fn paper() -> Self {
        Self {
            horizon: 10,
            window: None,
            mu: 0.1,
            prior: PriorWeighting::Scalar,
            loss: WindowLoss::Squared,
            noise_following: None,
            gate: None,
            probation: None,
            refit: None,
            warmup: crate::data::WASHOUT_SAMPLES,
            stability_guard: true,
            adapt_between_s: None,
            estimator: EstimatorConfig::OpenLoop,
            solver: SolverSettings::default(),
        }
    }

    /// Windows after which what the adapter holds between windows has reached its full size:
    /// the gate's buffer of recent windows full, or probation's trials all under way. A
    /// measure of an adapter's memory feeds it this many windows (0 when it holds neither).
    pub fn windows_until_full(&self) -> usize {
        let gate = self.gate.as_ref().map_or(0, |g| g.windows);
        let probation = self.probation.as_ref().map_or(0, |p| p.windows);
        gate.max(probation)
    }

    /// W, the window length in samples back from its last sample.
    pub fn window_len(&self) -> usize {
        self.window.unwrap_or(self.horizon)
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if self.horizon == 0 {
            return Err(invalid("horizon", "horizon must be at least 1"));
        }
        if self.window_len() < self.horizon {
            return Err(invalid(
                "window",
                format!("window ({}) must be at least the horizon ({})", self.window_len(), self.horizon),
            ));
        }
        if let Some([from, until]) = self.adapt_between_s {
            if !(from.is_finite() && from < until) {
                return Err(invalid(
                    "adapt_between_s",
                    format!("adapt_between_s needs a finite from < until, got [{from}, {until}]"),
                ));
            }
        }
        self.loss.validate()?;
        if let Some(noise) = &self.noise_following {
            noise.validate()?;
        }
        if let Some(gate) = &self.gate {
            gate.validate()?;
        }
        if let Some(probation) = &self.probation {
            probation.validate()?;
            if self.gate.is_some() {
                return Err(invalid(
                    "probation",
                    "the validation gate and probation cannot both be on, and probation is on by default: set probation = false to use the gate, or gate = false to keep probation",
                ));
            }
        }
        if let Some(refit) = &self.refit {
            refit.validate()?;
            if self.probation.is_none() {
                return Err(invalid(
                    "refit",
                    "a refit goes into force through probation's trials: it needs probation",
                ));
            }
        }
        if !(self.mu.is_finite() && self.mu >= 0.0) {
            return Err(invalid("mu", format!("mu must be finite and >= 0, got {}", self.mu)));
        }
        // A NaN tolerance never stops the solver and a NaN damping makes every step NaN: each is
        // a finite number >= 0 (0: that test off, or Gauss-Newton steps).
        let s = &self.solver;
        for (setting, value) in [
            ("solver.max_ms", s.max_ms),
            ("solver.cost_tolerance", s.cost_tolerance),
            ("solver.step_tolerance", s.step_tolerance),
            ("solver.gradient_tolerance", s.gradient_tolerance),
            ("solver.initial_damping", s.initial_damping),
        ] {
            non_negative(setting, value)?;
        }
        if let PriorWeighting::Curvature { strength, decay } = self.prior {
            if !(strength.is_finite() && strength >= 0.0 && decay > 0.0 && decay <= 1.0) {
                return Err(invalid("prior", "curvature prior needs strength >= 0 and decay in (0, 1]"));
            }
        }
        if let PriorWeighting::SplitReadout { readout_mu } = self.prior {
            if !(readout_mu.is_finite() && readout_mu > 0.0) {
                return Err(invalid(
                    "prior.readout_mu",
                    format!("split readout prior needs readout_mu finite and > 0, got {readout_mu}"),
                ));
            }
        }
        if let PriorWeighting::Information { decay } = self.prior {
            if !(decay > 0.0 && decay <= 1.0) || self.mu <= 0.0 {
                return Err(invalid("prior", "information prior needs decay in (0, 1] and mu > 0"));
            }
        }
        if let PriorWeighting::ArrivalCost { forgetting, process_noise, relaxation, readout_scale } =
            self.prior
        {
            let valid = forgetting > 0.0
                && forgetting <= 1.0
                && process_noise.is_finite()
                && process_noise >= 0.0
                && (0.0..1.0).contains(&relaxation)
                && readout_scale.is_finite()
                && readout_scale > 0.0;
            if !valid || self.mu <= 0.0 {
                return Err(invalid("prior", 
                    "arrival cost needs forgetting in (0, 1], process_noise >= 0, relaxation in [0, 1), readout_scale > 0 and mu > 0",
                ));
            }
        }
        Ok(())
    }
}

/// A named adapter setting, for the flag `--preset NAME`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preset {
    /// [`AdapterConfig::default`], the setting the scenario suite chose.
    Default,
    /// [`AdapterConfig::paper`], the paper's μ = 0.1, N = 10.
    Paper,
}

impl Preset {
    /// Every preset, by name.
    pub const ALL: [(&'static str, Preset); 2] = [("default", Preset::Default), ("paper", Preset::Paper)];

    /// Its name, as `--preset` takes it.
    pub fn name(self) -> &'static str {
        Self::ALL.iter().find(|(_, p)| *p == self).map_or("default", |(n, _)| n)
    }

    /// Its settings.
    pub fn config(self) -> AdapterConfig {
        match self {
            Preset::Default => AdapterConfig::default(),
            Preset::Paper => AdapterConfig::paper(),
        }
    }
}

impl std::str::FromStr for Preset {
    type Err = String;

    fn from_str(name: &str) -> Result<Self, String> {
        Self::ALL
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, p)| *p)
            .ok_or_else(|| format!("unknown preset '{name}' (default, paper)"))
    }
}

/// `adapt_between_s` through formats without infinities (JSON): `inf` as `f64::MAX` and back,
/// so that a checkpoint of an adapter with an open-ended interval reads back equal.
mod open_ended_interval {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(value: &Option<[f64; 2]>, s: S) -> Result<S::Ok, S::Error> {
        let finite = |v: f64| if v == f64::INFINITY { f64::MAX } else { v };
        value.map(|[from, until]| [finite(from), finite(until)]).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
        let open = |v: f64| if v == f64::MAX { f64::INFINITY } else { v };
        Ok(Option::<[f64; 2]>::deserialize(d)?.map(|[from, until]| [open(from), open(until)]))
    }
}

#[cfg(test)]
mod tests {
    use super::AdapterConfig;

    #[test]
    fn a_solver_setting_that_is_nan_or_negative_is_refused() {
        // Found by lifelong-fuzz: `step_tolerance = nan` in a settings file passed validation.
        for (value, refused) in
            [(f64::NAN, true), (f64::INFINITY, true), (-1e-9, true), (0.0, false), (1e-9, false)]
        {
            let mut c = AdapterConfig::default();
            c.solver.step_tolerance = value;
            assert_eq!(c.validate().is_err(), refused, "step_tolerance {value}");
            let mut c = AdapterConfig::default();
            c.solver.initial_damping = value;
            let e = c.validate();
            assert_eq!(e.is_err(), refused, "initial_damping {value}");
            if let Err(e) = e {
                assert!(e.to_string().contains("solver.initial_damping"), "{e}");
            }
        }
    }
}
