//! Sampled simulation of reactor 2: zero-order-hold inputs, classical Runge-Kutta inside each
//! sample, parameters evaluated at every stage's own time.
//!
//! Ten RK4 substeps per 0.1 s sample keep the relative error against a DOP853 integrator at
//! rtol 1e-11 near 1e-10 (see `tests/reference.rs`), four orders of magnitude inside the 1e-6
//! requirement, while a 1000-sample sequence still takes well under a millisecond.

use super::{derivative, Input, Parameters, State};
use crate::plant::integrate::{integrate_sample, run_sampled};
use crate::plant::DriftSchedule;

/// Sampling time τ (s).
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
        let breakpoints = self.drift.breakpoints();
        integrate_sample(x, t_k, TAU, SUBSTEPS_PER_SAMPLE, &breakpoints, |t, inside, x| {
            derivative(x, u, &self.drift.parameters_between(&self.base, t, inside))
        })
    }
}

/// Outputs y_0 … y_{T-1} of `plant` started at `x0` at t = 0 and driven by `inputs`:
/// y_k = x(t_k), the state before u_k acts, as in the reference vectors.
pub fn simulate(plant: &Plant, x0: &State, inputs: &[Input]) -> Vec<State> {
    run_sampled(x0, inputs, |x| *x, |x, u, k| plant.step(x, u, Plant::sample_time(k)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{Change, Shape};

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
            drift: vec![Change { parameter: "kA".into(), shape: Shape::Step { t: 0.05, to: 0.2 } }],
        });
        let u = [25.0, 0.6, 0.35, 420.0, 5.0, 100.0];
        let x0 = [35.0, 0.55, 0.38, 400.0];
        let x1 = step.step(&x0, &u, 0.0);
        let before = Plant::nominal();
        let after = Plant { base: Parameters { ka: 0.2, ..Parameters::NOMINAL }, ..Plant::default() };
        let rk4 = |plant: &Plant, x: &State, t: f64| {
            crate::plant::integrate::rk4_step(x, t, 0.01, |_, x| derivative(x, &u, &plant.base))
        };
        let mut half = x0;
        for i in 0..5 {
            half = rk4(&before, &half, i as f64 * 0.01);
        }
        for i in 0..5 {
            half = rk4(&after, &half, 0.05 + i as f64 * 0.01);
        }
        for i in 0..4 {
            assert!((x1[i] - half[i]).abs() < 1e-12 * half[i].abs());
        }
    }
}
