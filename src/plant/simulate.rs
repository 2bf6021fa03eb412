//! Sampled simulation of reactor 2: zero-order-hold inputs, classical Runge-Kutta inside each
//! sample, parameters evaluated at every stage's own time.
//!
//! Ten RK4 substeps per 0.1 s sample keep the relative error against a DOP853 integrator at
//! rtol 1e-11 near 1e-10 (see `tests/reference.rs`), four orders of magnitude inside the 1e-6
//! requirement, while a 1000-sample sequence still takes well under a millisecond.

use super::{derivative, DriftSchedule, Input, Parameters, State};

/// Sampling time τ [s].
pub const TAU: f64 = 0.1;
/// Samples per second, 1/τ; sample k is at t_k = k / SAMPLES_PER_SECOND exactly.
pub const SAMPLES_PER_SECOND: u32 = 10;
/// RK4 substeps per sample (more when a drift breakpoint splits a sample).
pub const SUBSTEPS_PER_SAMPLE: usize = 10;

/// Reactor 2 with a base parameter set and a drift schedule on top of it.
#[derive(Debug, Clone, Default)]
pub struct Plant {
    /// Parameters before any drift.
    pub base: Parameters,
    /// Changes of the parameters over time.
    pub drift: DriftSchedule,
}

impl Plant {
    /// The nominal plant of Table I, no drift.
    pub fn nominal() -> Self {
        Self::default()
    }

    /// A plant with the given drift on top of the nominal parameters.
    pub fn with_drift(drift: DriftSchedule) -> Self {
        Self { base: Parameters::NOMINAL, drift }
    }

    /// The parameters in force at time `t`.
    pub fn parameters_at(&self, t: f64) -> Parameters {
        self.drift.parameters_at(&self.base, t)
    }

    /// Time of sample `k`.
    pub fn sample_time(k: usize) -> f64 {
        k as f64 / f64::from(SAMPLES_PER_SECOND)
    }

    /// State at t_k + τ from state `x` at t_k, input `u` held over the sample.
    pub fn step(&self, x: &State, u: &Input, t_k: f64) -> State {
        let t_end = t_k + TAU;
        let mut x = *x;
        let mut t = t_k;
        let inner = self.drift.breakpoints();
        let cuts = inner.iter().copied().filter(|&b| b > t_k && b < t_end).chain([t_end]);
        for piece_end in cuts {
            // The small slack keeps 0.05 / 0.01 = 5.000000000000001 at five substeps.
            let substeps = (piece_end - t) / (TAU / SUBSTEPS_PER_SAMPLE as f64);
            let n = (substeps - 1e-9).ceil().max(1.0) as usize;
            let h = (piece_end - t) / n as f64;
            let (t0, inside) = (t, 0.5 * (t + piece_end));
            for i in 0..n {
                x = self.rk4(&x, u, t0 + i as f64 * h, h, inside);
            }
            t = piece_end;
        }
        x
    }

    /// One RK4 step of length `h` from `t`, inside the integration piece containing `inside`.
    fn rk4(&self, x: &State, u: &Input, t: f64, h: f64, inside: f64) -> State {
        let f = |t: f64, x: &State| derivative(x, u, &self.drift.parameters_between(&self.base, t, inside));
        let k1 = f(t, x);
        let k2 = f(t + h / 2.0, &axpy(x, h / 2.0, &k1));
        let k3 = f(t + h / 2.0, &axpy(x, h / 2.0, &k2));
        let k4 = f(t + h, &axpy(x, h, &k3));
        std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
    }
}

fn axpy(x: &State, a: f64, d: &State) -> State {
    std::array::from_fn(|i| x[i] + a * d[i])
}

/// Outputs y_0 … y_{T-1} of `plant` started at `x0` at t = 0 and driven by `inputs`:
/// y_k = x(t_k), the state before u_k acts, as in the reference vectors.
pub fn simulate(plant: &Plant, x0: &State, inputs: &[Input]) -> Vec<State> {
    let mut outputs = Vec::with_capacity(inputs.len());
    let mut x = *x0;
    for (k, u) in inputs.iter().enumerate() {
        outputs.push(x);
        if k + 1 < inputs.len() {
            x = plant.step(&x, u, Plant::sample_time(k));
        }
    }
    outputs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{Change, ParameterName, Shape};

    #[test]
    fn equilibrium_stays_put() {
        // Find a steady state by simulating long, then check one more sample barely moves it.
        let plant = Plant::nominal();
        let u = [25.0, 0.6, 0.35, 420.0, 5.0, 0.0];
        let mut x = [35.0, 0.5, 0.4, 410.0];
        for k in 0..2000 {
            x = plant.step(&x, &u, Plant::sample_time(k));
        }
        let next = plant.step(&x, &u, 200.0);
        for i in 0..4 {
            assert!((next[i] - x[i]).abs() < 1e-9 * x[i].abs(), "{i}: {} vs {}", next[i], x[i]);
        }
    }

    #[test]
    fn a_step_inside_a_sample_is_integrated_on_both_sides() {
        // A step in kA at t = 0.05 must give the same state as two half-sample integrations.
        let step = Plant::with_drift(DriftSchedule {
            drift: vec![Change { parameter: ParameterName::KA, shape: Shape::Step { t: 0.05, to: 0.2 } }],
        });
        let u = [25.0, 0.6, 0.35, 420.0, 5.0, 100.0];
        let x0 = [35.0, 0.55, 0.38, 400.0];
        let x1 = step.step(&x0, &u, 0.0);
        let before = Plant::nominal();
        let after = Plant { base: Parameters { ka: 0.2, ..Parameters::NOMINAL }, ..Plant::default() };
        let mut half = x0;
        for i in 0..5 {
            half = before.rk4(&half, &u, i as f64 * 0.01, 0.01, 0.0);
        }
        for i in 0..5 {
            half = after.rk4(&half, &u, 0.05 + i as f64 * 0.01, 0.01, 0.0);
        }
        for i in 0..4 {
            assert!((x1[i] - half[i]).abs() < 1e-12 * half[i].abs());
        }
    }
}
