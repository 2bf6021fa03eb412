//! The baseline a plant runs today: one PI loop per controlled output, tuned by a documented
//! rule from a step test on the nominal plant.
//!
//! Tuning (Skogestad's SIMC rule for a first-order process): at the initial operating point,
//! input m of each pair is stepped by a tenth of its range on the plant at its nominal
//! parameters, everything else held; the step response of the paired output gives the gain K
//! (its change after `settle` samples over the step) and the time constant T (the time to 63 %
//! of that change, at least one sample). With the delay θ = τ (the zero-order hold) and the
//! closed-loop time constant τ_c = T, the rule gives K_c = T / (K (τ_c + θ)) and
//! T_i = min(T, 4 (τ_c + θ)). The loop runs in velocity form, u_k = u_{k−1} + K_c (e_k −
//! e_{k−1}) + K_c τ / T_i e_k, clamped to the box and rate limits: a clamped integral does not
//! wind up.

use serde::Serialize;

use crate::control::limit_command;
use crate::plant::SimulatedPlant;

/// The tuning of one loop and the step test it came from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PiTuning {
    /// Index of the controlled output.
    pub output: usize,
    /// Index of the manipulated input.
    pub input: usize,
    /// Process gain K, output units per input unit.
    pub gain: f64,
    /// Time constant T (s).
    pub time_constant: f64,
    /// K_c.
    pub kc: f64,
    /// T_i (s).
    pub ti: f64,
}

/// Where a step test is made: the plant (nominal, no drift), its state and input there, the
/// sampling time and the samples the response is followed for.
#[derive(Debug, Clone, Copy)]
pub struct StepTest<'a> {
    /// The plant stepped.
    pub plant: &'a SimulatedPlant,
    /// Its state at the operating point.
    pub x0: &'a [f64],
    /// Its input there.
    pub u0: &'a [f64],
    /// τ (s).
    pub tau: f64,
    /// Samples of the response.
    pub samples: usize,
}

/// Tunes the loop of `output` by `input` (whose range is `range`) by the SIMC rule from a step
/// test.
pub fn tune(test: &StepTest, output: usize, input: usize, range: (f64, f64)) -> PiTuning {
    let StepTest { plant, x0, u0, tau, samples: settle } = *test;
    let simulate = |u: &[f64]| {
        let mut x = x0.to_vec();
        let mut ys = Vec::with_capacity(settle);
        for k in 0..settle {
            x = plant.step(&x, u, k as f64 * tau);
            ys.push(plant.output(&x)[output]);
        }
        ys
    };
    let base = simulate(u0);
    let step = 0.1 * (range.1 - range.0);
    let mut u = u0.to_vec();
    u[input] += if u[input] + step <= range.1 { step } else { -step };
    let du = u[input] - u0[input];
    let stepped = simulate(&u);
    let change: Vec<f64> = stepped.iter().zip(&base).map(|(a, b)| a - b).collect();
    let final_change = change.last().copied().unwrap_or(0.0);
    let gain = final_change / du;
    let k63 = change.iter().position(|c| c.abs() >= 0.632 * final_change.abs()).unwrap_or(0);
    let time_constant = ((k63 + 1) as f64 * tau).max(tau);
    let theta = tau;
    let tc = time_constant;
    // A loop whose input does not move its output gets no gain rather than an infinite one.
    let kc = if gain.abs() > 1e-12 { time_constant / (gain * (tc + theta)) } else { 0.0 };
    let ti = time_constant.min(4.0 * (tc + theta));
    PiTuning { output, input, gain, time_constant, kc, ti }
}

/// Decentralised PI loops in velocity form; see the module documentation.
#[derive(Debug, Clone)]
pub struct PiController {
    loops: Vec<PiTuning>,
    limits: Vec<(f64, f64, f64)>,
    tau: f64,
    last_error: Vec<f64>,
    last: Vec<f64>,
}

impl PiController {
    /// Loops `loops` with the limits (min, max, rate per sample) of each loop's input, starting
    /// from the manipulated values `initial`.
    pub fn new(loops: Vec<PiTuning>, limits: Vec<(f64, f64, f64)>, tau: f64, initial: Vec<f64>) -> Self {
        let n = loops.len();
        Self { loops, limits, tau, last_error: vec![f64::NAN; n], last: initial }
    }

    /// The loops.
    pub fn loops(&self) -> &[PiTuning] {
        &self.loops
    }

    /// The manipulated values for the measured outputs `y` and the setpoints `reference`
    /// (one per loop).
    pub fn step(&mut self, y: &[f64], reference: &[f64]) -> Vec<f64> {
        for (i, l) in self.loops.iter().enumerate() {
            let e = reference[i] - y[l.output];
            if !e.is_finite() {
                continue;
            }
            let de = if self.last_error[i].is_finite() { e - self.last_error[i] } else { 0.0 };
            self.last_error[i] = e;
            let want = self.last[i] + l.kc * (de + self.tau / l.ti * e);
            self.last[i] = limit_command(want, self.last[i], self.limits[i]);
        }
        self.last.clone()
    }
}
