//! The validation gate: an update is put in force only if it predicts the recent windows that
//! its own solve did not see at least as well as the weights in force.
//!
//! Why: a window's solve cannot tell the plant's drift from what that window alone holds, its
//! measurement noise or a transient the model was never right about. Fitted, either moves the
//! weights away from a model that was right, and on a plant that does not move the moves add
//! up (the paper's setting takes a right LSTM from 0.20e-5 to 1.7e-5 in 100 s). A drift
//! persists from window to window, so an update that follows it also explains the windows just
//! before; one that fits a window's own noise does not. The gate keeps the last few windows'
//! samples (a bounded buffer, so memory stays constant) and the state estimate at their start,
//! and compares the two weight vectors on them, open loop from that state. A refused update is
//! still returned, as a candidate, and counted.
//!
//! The recent windows share their operating point with the update's own: a transient that
//! spans them all passes, and the model may be worse everywhere else (on the scenario suite's
//! still plants, one such update makes it 4.5 times worse for ten seconds). Optionally the gate
//! also keeps a few short stretches from further back, one every so many windows, and refuses
//! an update that loses more on them than a share κ of what it gains on the recent windows.
//! It keeps a right model right (harm at most 1.5 on the suite's still plants with κ = 0.5),
//! but the stretches hold the plant as it was, so it also holds a drift back, and the default
//! leaves it off. Two more options, also off by default: a dead zone, within which the weights
//! in force need no update (a multiple of the model's own error, plus the noise), and a change
//! ratio, which bounds how far an update moves the predictions on the older stretches' inputs
//! (not their outputs, which a drift makes stale) by what it gains on the recent windows; and a
//! significance, which asks the gain on the recent windows to stand out of its own spread from
//! window to window (a drift's gain is there in each window, a transient's in a few).

use super::config::GateSettings;
use crate::models::{AnyModel, ModelError, RecurrentModel};
use crate::stats::mean_and_standard_error;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Normalised samples and the state estimate at the first of them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GateStretch {
    /// State estimate at the first sample, under the weights in force when it was reached
    /// (unused for the NNARX, whose state is read from its first `lag` samples).
    pub start: Vec<f64>,
    /// The samples, oldest first.
    pub samples: Vec<(Vec<f64>, Vec<f64>)>,
}

impl GateStretch {
    /// The samples as (inputs, outputs).
    fn pairs(&self) -> impl ExactSizeIterator<Item = (&[f64], &[f64])> + Clone {
        self.samples.iter().map(|(u, y)| (u.as_slice(), y.as_slice()))
    }
}

/// What the gate holds, as a checkpoint carries it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GateState {
    /// The windows before the current one.
    pub recent: GateStretch,
    /// The older stretches, oldest first.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub archive: Vec<GateStretch>,
    /// The older stretch being filled, if one is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub filling: Option<GateStretch>,
    /// Samples that have left the recent windows since the last older stretch began.
    #[serde(default)]
    pub since_stretch: usize,
}

/// The dead zone of the gate: the mean squared error per output within which the weights in
/// force need no update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct DeadZone {
    /// D times the model's own error.
    pub(super) model: f64,
    /// The running variance of the measurement noise.
    pub(super) noise: f64,
}

impl DeadZone {
    /// The limit on the mean of `values` squared residuals: the model's share, and the noise's
    /// with three standard deviations of the mean of that many squared Gaussians (σ² √(2/n)),
    /// so that a right model on a noisy plant is not taken out of the zone by chance.
    pub(super) fn limit(&self, values: usize) -> f64 {
        let spread = (2.0 / values.max(1) as f64).sqrt();
        self.model + self.noise * (1.0 + 3.0 * spread)
    }
}

/// The gate: its settings in samples, and what it holds.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct ValidationGate {
    /// Recent samples kept: the last `windows` windows before the current one and, for the
    /// NNARX, the `lag` samples its first state is read from.
    capacity: usize,
    /// The NNARX's lag, 0 for the families whose state is estimated.
    lag: usize,
    /// Samples of one older stretch (lag included), 0 when the gate keeps none.
    stretch_len: usize,
    /// Samples between the starts of two older stretches.
    stretch_every: usize,
    /// Older stretches kept.
    stretches: usize,
    /// κ: the share of its gain on the recent windows an update may lose on the older ones.
    give_back: f64,
    /// λ: the change of the predictions on the older stretches' inputs an update may make, per
    /// value, in units of its gain per value on the recent windows; 0 for no such check.
    change_ratio: f64,
    /// z: the standard errors of its per-window gains an update's mean gain must exceed; 0
    /// for any gain.
    significance: f64,
    /// Samples of one window.
    horizon: usize,
    /// The recent samples, oldest first, flat: each sample's inputs, then its outputs. A
    /// sample costs its values and no allocation of its own: the default's 100 samples of the
    /// LSTM's 2 inputs and 4 outputs hold 5 KiB, where a pair of vectors a sample held 17.
    recent: Vec<f64>,
    /// Inputs and outputs of a sample.
    n_u: usize,
    n_y: usize,
    /// State estimate at `recent[0]`, under the weights in force when it was reached.
    recent_start: Vec<f64>,
    /// The older stretches, oldest first.
    archive: VecDeque<GateStretch>,
    /// The older stretch being filled.
    filling: Option<GateStretch>,
    /// Samples that have left the recent windows since the last older stretch began.
    since_stretch: usize,
}

impl ValidationGate {
    /// A gate of `settings` over windows of `horizon` samples of `model`'s inputs and outputs.
    pub(super) fn new(settings: GateSettings, horizon: usize, model: &AnyModel) -> Self {
        // The NNARX reads its first state from its first `lag` samples; the others start from
        // their estimate.
        let lag = model.as_nnarx().map_or(0, |m| m.config().lag);
        Self {
            capacity: settings.windows * horizon + lag,
            lag,
            stretch_len: if settings.archive > 0 { settings.archive_windows * horizon + lag } else { 0 },
            stretch_every: settings.archive_every * horizon,
            stretches: settings.archive,
            give_back: settings.archive_give_back,
            change_ratio: settings.change_ratio,
            significance: settings.significance,
            horizon,
            recent: Vec::new(),
            n_u: model.n_inputs(),
            n_y: model.n_outputs(),
            recent_start: Vec::new(),
            archive: VecDeque::new(),
            filling: None,
            since_stretch: 0,
        }
    }

    /// Forgets every sample (after a gap in the stream).
    pub(super) fn clear(&mut self) {
        self.restore_unchecked(&GateState::default());
    }

    /// What it holds, for a checkpoint.
    pub(super) fn snapshot(&self) -> GateState {
        GateState {
            recent: GateStretch {
                start: self.recent_start.clone(),
                samples: self.recent_samples().map(|(u, y)| (u.to_vec(), y.to_vec())).collect(),
            },
            archive: self.archive.iter().cloned().collect(),
            filling: self.filling.clone(),
            since_stretch: self.since_stretch,
        }
    }

    fn restore_unchecked(&mut self, state: &GateState) {
        self.recent = state.recent.samples.iter().flat_map(|(u, y)| u.iter().chain(y)).copied().collect();
        self.recent_start = state.recent.start.clone();
        self.archive = state.archive.iter().cloned().collect();
        self.filling = state.filling.clone();
        self.since_stretch = state.since_stretch;
    }

    /// Takes what a checkpoint holds; `Err` with what does not fit.
    pub(super) fn restore(&mut self, state: &GateState, model: &AnyModel) -> Result<(), String> {
        let (n_states, n_u, n_y) = (model.n_states(), model.n_inputs(), model.n_outputs());
        let stretches = std::iter::once(&state.recent).chain(&state.archive).chain(&state.filling);
        for stretch in stretches {
            if stretch.samples.iter().any(|(u, y)| u.iter().chain(y).any(|v| !v.is_finite())) {
                return Err("a gate stretch has a non-finite value".into());
            }
            if stretch.samples.iter().any(|(u, y)| u.len() != n_u || y.len() != n_y) {
                return Err(format!("gate samples must have {n_u} inputs and {n_y} outputs, as the model"));
            }
            let estimated = self.lag == 0 && !stretch.samples.is_empty();
            if estimated && (stretch.start.len() != n_states || stretch.start.iter().any(|v| !v.is_finite()))
            {
                return Err(format!("a gate stretch's start state needs {n_states} finite values"));
            }
        }
        if state.recent.samples.len() > self.capacity {
            return Err(format!(
                "{} recent gate samples, this gate holds at most {}",
                state.recent.samples.len(),
                self.capacity
            ));
        }
        if state.archive.len() > self.stretches
            || state.archive.iter().chain(&state.filling).any(|s| s.samples.len() > self.stretch_len)
        {
            return Err("the gate's older stretches do not fit its settings".into());
        }
        self.restore_unchecked(state);
        Ok(())
    }

    /// Takes the samples a window leaves behind, `state` being the estimate at the first of
    /// them; the oldest samples beyond the capacity leave, the start state run past them with
    /// `model`, the weights in force, and some of them start or fill an older stretch.
    pub(super) fn record(&mut self, left: &[(Vec<f64>, Vec<f64>)], state: &[f64], model: &AnyModel) {
        if self.recent.is_empty() {
            self.recent_start = state.to_vec();
        }
        let stride = self.stride();
        // Grown to what it holds and no further (at most the capacity and one window beyond
        // it): a vector left to grow doubles, and the buffer of every plant of a fleet would
        // be up to twice its size.
        self.recent.reserve_exact(left.len() * stride);
        for (u, y) in left {
            self.recent.extend_from_slice(u);
            self.recent.extend_from_slice(y);
        }
        let leaving = self.recent_len().saturating_sub(self.capacity);
        let mut next = vec![0.0; self.recent_start.len()];
        for k in 0..leaving {
            let (u, y) = self.recent[k * stride..(k + 1) * stride].split_at(self.n_u);
            if self.lag == 0 {
                model.step(&self.recent_start, u, &mut next);
            }
            // The stretch starts at the estimate before this sample, so it is kept first.
            if self.stretch_len > 0 {
                let sample = (u.to_vec(), y.to_vec());
                self.keep_older(sample);
            }
            if self.lag == 0 {
                std::mem::swap(&mut self.recent_start, &mut next);
            }
        }
        self.recent.drain(..leaving * stride);
    }

    /// Values a recent sample takes.
    fn stride(&self) -> usize {
        (self.n_u + self.n_y).max(1)
    }

    /// Recent samples held.
    fn recent_len(&self) -> usize {
        self.recent.len() / self.stride()
    }

    /// The recent samples, oldest first, as (inputs, outputs).
    fn recent_samples(&self) -> impl ExactSizeIterator<Item = (&[f64], &[f64])> + Clone + '_ {
        let n_u = self.n_u;
        self.recent.chunks_exact(self.stride()).map(move |sample| sample.split_at(n_u))
    }

    /// A sample leaving the recent windows, whose state estimate is the recent start: it
    /// starts an older stretch every `stretch_every` samples, or goes into the one filling.
    fn keep_older(&mut self, sample: (Vec<f64>, Vec<f64>)) {
        if self.filling.is_none() && self.since_stretch >= self.stretch_every {
            self.filling = Some(GateStretch { start: self.recent_start.clone(), samples: Vec::new() });
            self.since_stretch = 0;
        }
        self.since_stretch += 1;
        if let Some(filling) = self.filling.as_mut() {
            filling.samples.push(sample);
            if filling.samples.len() == self.stretch_len {
                self.archive.extend(self.filling.take());
                if self.archive.len() > self.stretches {
                    self.archive.pop_front();
                }
            }
        }
    }

    /// The verdict on `candidate` against `in_force`: true when it predicts the recent
    /// windows at least as well (with a significance z, by a mean gain per window above z
    /// standard errors), and loses on the older stretches at most κ times what it gains on the
    /// recent ones; false while there is no recent window to score (nothing then
    /// shows the update does no harm), and false while `in_force` explains the recent windows
    /// within the dead zone (it needs no update). The model's weights are left at `in_force`.
    ///
    /// # Errors
    /// [`ModelError`] if a weight vector does not fit the model.
    pub(super) fn passes(
        &self,
        model: &mut AnyModel,
        candidate: &[f64],
        in_force: &[f64],
        dead_zone: Option<DeadZone>,
    ) -> Result<bool, ModelError> {
        type Costs = (Option<Vec<f64>>, f64);
        let costs = |model: &mut AnyModel, theta: &[f64]| -> Result<Costs, ModelError> {
            model.set_params(theta)?;
            let mut older = 0.0;
            for stretch in &self.archive {
                older += self.cost(model, &stretch.start, stretch.pairs())?.unwrap_or(0.0);
            }
            Ok((self.sample_costs(model, &self.recent_start, self.recent_samples())?, older))
        };
        let (recent_in_force_each, older_in_force) = costs(model, in_force)?;
        let recent_in_force = recent_in_force_each.as_deref().map(|costs| costs.iter().sum::<f64>());
        let scored = self.recent_len().saturating_sub(self.lag) * model.n_outputs();
        if let (Some(zone), Some(f)) = (dead_zone, recent_in_force) {
            if f <= zone.limit(scored) * scored as f64 {
                return Ok(false);
            }
        }
        let (recent_candidate_each, older_candidate) = costs(model, candidate)?;
        let recent_candidate = recent_candidate_each.as_deref().map(|costs| costs.iter().sum::<f64>());
        let significant = match (&recent_candidate_each, &recent_in_force_each) {
            _ if self.significance == 0.0 => true,
            (Some(c), Some(f)) => self.significant_gain(c, f),
            _ => false,
        };
        let change = if self.change_ratio > 0.0 {
            Some(self.change_elsewhere(model, candidate, in_force)?)
        } else {
            None
        };
        model.set_params(in_force)?;
        Ok(match (recent_candidate, recent_in_force) {
            (Some(c), Some(f)) => {
                let justified = change.is_none_or(|(change, values)| {
                    values == 0
                        || change / values as f64 <= self.change_ratio * (f - c) / scored.max(1) as f64
                });
                c <= f
                    && older_candidate - older_in_force <= self.give_back * (f - c)
                    && justified
                    && significant
            }
            _ => false,
        })
    }

    /// Whether the per-window gains of the candidate over the weights in force (the sums of
    /// `in_force - candidate` over each window's samples) have a mean above `significance`
    /// standard errors; false with fewer than two windows, whose spread is unknown.
    fn significant_gain(&self, candidate: &[f64], in_force: &[f64]) -> bool {
        let gains: Vec<f64> = in_force
            .chunks(self.horizon.max(1))
            .zip(candidate.chunks(self.horizon.max(1)))
            .map(|(f, c)| f.iter().sum::<f64>() - c.iter().sum::<f64>())
            .collect();
        mean_and_standard_error(&gains).is_some_and(|(mean, se)| mean > self.significance * se)
    }

    /// The squared prediction error of `model` on `samples`, open loop from `start` (for the
    /// NNARX, from the state its first `lag` samples give); `None` with no sample to score.
    fn cost<'a>(
        &self,
        model: &AnyModel,
        start: &[f64],
        samples: impl ExactSizeIterator<Item = (&'a [f64], &'a [f64])> + Clone,
    ) -> Result<Option<f64>, ModelError> {
        Ok(self.sample_costs(model, start, samples)?.map(|costs| costs.iter().sum()))
    }

    /// [`Self::cost`] sample by sample: each sample's squared errors summed over the outputs.
    fn sample_costs<'a>(
        &self,
        model: &AnyModel,
        start: &[f64],
        samples: impl ExactSizeIterator<Item = (&'a [f64], &'a [f64])> + Clone,
    ) -> Result<Option<Vec<f64>>, ModelError> {
        if samples.len() <= self.lag {
            return Ok(None);
        }
        let predicted = self.predictions(model, start, samples.clone())?;
        let measured = samples.skip(self.lag).map(|(_, y)| y);
        let squares = predicted.chunks(model.n_outputs().max(1)).zip(measured);
        Ok(Some(squares.map(|(p, m)| p.iter().zip(m).map(|(a, b)| (a - b).powi(2)).sum::<f64>()).collect()))
    }

    /// How much `candidate` changes the model's predictions on the older stretches' inputs:
    /// the squared differences from `in_force`'s, summed, and how many values they are.
    fn change_elsewhere(
        &self,
        model: &mut AnyModel,
        candidate: &[f64],
        in_force: &[f64],
    ) -> Result<(f64, usize), ModelError> {
        let (mut change, mut values) = (0.0, 0);
        for stretch in &self.archive {
            model.set_params(in_force)?;
            let before = self.predictions(model, &stretch.start, stretch.pairs())?;
            model.set_params(candidate)?;
            let after = self.predictions(model, &stretch.start, stretch.pairs())?;
            change += before.iter().zip(&after).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
            values += before.len();
        }
        Ok((change, values))
    }

    /// The outputs `model` predicts on `samples`, open loop from `start` (for the NNARX, from
    /// the state its first `lag` samples give), flat, one row a sample after the lag.
    fn predictions<'a>(
        &self,
        model: &AnyModel,
        start: &[f64],
        samples: impl ExactSizeIterator<Item = (&'a [f64], &'a [f64])> + Clone,
    ) -> Result<Vec<f64>, ModelError> {
        if samples.len() <= self.lag {
            return Ok(Vec::new());
        }
        let mut x = match model.as_nnarx() {
            Some(nnarx) if self.lag > 0 => {
                let history = samples.clone().take(self.lag);
                let ys: Vec<f64> = history.clone().flat_map(|(_, y)| y.iter().copied()).collect();
                let us: Vec<f64> = history.flat_map(|(u, _)| u.iter().copied()).collect();
                nnarx.state_from_history(&ys, &us)?
            }
            _ => start.to_vec(),
        };
        let mut next = vec![0.0; x.len()];
        let mut y = vec![0.0; model.n_outputs()];
        let mut predicted = Vec::with_capacity((samples.len() - self.lag) * y.len());
        for (u, _) in samples.skip(self.lag) {
            model.output(&x, u, &mut y);
            predicted.extend_from_slice(&y);
            model.step(&x, u, &mut next);
            std::mem::swap(&mut x, &mut next);
        }
        Ok(predicted)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::{LstmConfig, ModelConfig};
    use crate::rng::Rng;

    #[test]
    fn an_update_may_change_the_predictions_elsewhere_by_at_most_lambda_times_its_gain() {
        let mut model = AnyModel::new(ModelConfig::Lstm(LstmConfig { hidden: 2 }), 6, 4, 1).unwrap();
        let in_force = model.params().to_vec();
        let settings = |ratio| GateSettings {
            archive: 2,
            archive_windows: 1,
            archive_every: 1,
            change_ratio: ratio,
            ..GateSettings::recent(2)
        };
        let mut rng = Rng::new(4);
        let mut sample = || ((0..6).map(|_| rng.normal()).collect(), vec![0.0; 4]);
        let left: Vec<(Vec<f64>, Vec<f64>)> = (0..40).map(|_| sample()).collect();
        let mut gate = ValidationGate::new(settings(0.0), 5, &model);
        for window in left.chunks(5) {
            gate.record(window, &model.initial_state(), &model);
        }
        assert_eq!(gate.archive.len(), 2);
        // The recent windows measure the weights in force's predictions plus an offset, which
        // the candidate's readout bias b_y (the last weights) takes up exactly: its gain per
        // value is offset², and every prediction elsewhere moves by the offset too, ratio 1.
        let offset = 0.3;
        let predicted = gate.predictions(&model, &gate.recent_start, gate.recent_samples()).unwrap();
        let stride = gate.stride();
        for (sample, p) in gate.recent.chunks_exact_mut(stride).zip(predicted.chunks(4)) {
            sample[6..].iter_mut().zip(p).for_each(|(y, p)| *y = p + offset);
        }
        let mut candidate = in_force.clone();
        let n = candidate.len();
        candidate[n - 4..].iter_mut().for_each(|b| *b += offset);
        let verdict = |gate: &mut ValidationGate, ratio: f64, model: &mut AnyModel| {
            gate.change_ratio = ratio;
            gate.give_back = 1e9;
            gate.passes(model, &candidate, &in_force, None).unwrap()
        };
        assert!(verdict(&mut gate, 0.0, &mut model), "no check: the gain is enough");
        assert!(verdict(&mut gate, 1.1, &mut model));
        assert!(!verdict(&mut gate, 0.9, &mut model), "the change elsewhere exceeds 0.9 times the gain");
        assert_eq!(model.params(), &in_force[..], "the model is left at the weights in force");
    }

    #[test]
    fn a_significant_gain_is_there_in_every_window_not_in_one() {
        let model = AnyModel::new(ModelConfig::Lstm(LstmConfig { hidden: 2 }), 6, 4, 1).unwrap();
        let gate =
            ValidationGate::new(GateSettings { significance: 2.0, ..GateSettings::recent(4) }, 2, &model);
        // Sample costs of the weights in force, two samples a window, four windows.
        let in_force = [1.0; 8];
        let everywhere = [0.8; 8];
        assert!(gate.significant_gain(&everywhere, &in_force), "a gain of 0.4 in each window");
        // The same total gain, all of it in one window: its mean is within 2 standard errors.
        let one_window = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.2, 0.2];
        assert!(!gate.significant_gain(&one_window, &in_force));
        assert!(!gate.significant_gain(&[1.1; 8], &in_force), "a loss");
        assert!(!gate.significant_gain(&[0.8; 2], &[1.0; 2]), "one window shows no spread");
    }

    #[test]
    fn older_stretches_are_kept_one_every_so_many_windows_and_bounded() {
        let model = AnyModel::new(ModelConfig::Lstm(LstmConfig { hidden: 2 }), 6, 4, 1).unwrap();
        let settings = GateSettings {
            windows: 2,
            archive: 2,
            archive_windows: 1,
            archive_every: 3,
            archive_give_back: 0.1,
            dead_zone: 0.0,
            change_ratio: 0.0,
            significance: 0.0,
        };
        let mut gate = ValidationGate::new(settings, 5, &model);
        // Sample k carries k in its first output, so the stretches show where they came from.
        let sample = |k: usize| (vec![0.0; 6], vec![k as f64, 0.0, 0.0, 0.0]);
        for window in 0..12 {
            let left: Vec<_> = (window * 5..window * 5 + 5).map(sample).collect();
            gate.record(&left, &vec![0.0; model.n_states()], &model);
        }
        let first = |s: &GateStretch| s.samples[0].1[0] as usize;
        let snapshot = gate.snapshot();
        assert_eq!(snapshot.recent.samples.len(), 10, "the last two windows");
        assert_eq!(first(&snapshot.recent), 50);
        // 50 samples have left the recent windows: a stretch of one window begins every 15 of
        // them (at 15, 30 and 45), and the last two are kept.
        let starts: Vec<usize> = snapshot.archive.iter().map(first).collect();
        assert_eq!(starts, [30, 45]);
        assert!(snapshot.archive.iter().all(|s| s.samples.len() == 5));
        assert_eq!(snapshot.filling, None);
        // A snapshot restores to the same gate; one that does not fit is refused.
        let mut copy = ValidationGate::new(settings, 5, &model);
        copy.restore(&snapshot, &model).unwrap();
        assert_eq!(copy, gate);
        let mut long = snapshot.clone();
        long.archive.push(long.archive[0].clone());
        assert!(copy.restore(&long, &model).is_err());
        let mut bad = snapshot;
        bad.recent.samples[0].1[2] = f64::NAN;
        assert!(copy.restore(&bad, &model).is_err());
        let mut short = gate.snapshot();
        short.recent.samples[0].0.pop();
        assert!(copy.restore(&short, &model).unwrap_err().contains("6 inputs"));
        assert_eq!(copy, gate, "a refused snapshot changes nothing");
    }
}
