//! Sampled simulation of the quadruple tank: zero-order-hold voltages, classical Runge-Kutta
//! inside each 2 s sample, parameters evaluated at every stage's own time.
//!
//! Away from empty tanks 10 substeps per sample already agree with a DOP853 integrator at
//! rtol 1e-12 to 6e-12. Next to an empty tank the outflow √h is not smooth and RK4 falls to
//! about second order: a run that drains tank 3 to 1e-4 cm needs 43 substeps for 1e-6. 100
//! substeps keep that case near 2e-7 (`tests/reference.rs`), and a 1000-sample sequence still
//! takes about a millisecond.

use super::{derivative, output, Input, Output, Parameters, State};
use crate::plant::integrate::{integrate_sample, run_sampled};
use crate::plant::DriftSchedule;

/// Sampling time τ (s).
pub const TAU: f64 = 2.0;
/// RK4 substeps per sample (more when a drift breakpoint splits a sample).
pub const SUBSTEPS_PER_SAMPLE: usize = 100;

/// The quadruple tank with a base parameter set and a drift schedule on top of it.
#[derive(Debug, Clone, Default)]
pub struct Plant {
    /// Parameters before any drift.
    pub base: Parameters,
    /// Changes of the parameters over time.
    pub drift: DriftSchedule,
}

impl Plant {
    /// The parameters in force at time `t`.
    pub fn parameters_at(&self, t: f64) -> Parameters {
        self.drift.parameters_at(&self.base, t)
    }

    /// Time of sample `k`, k τ (exact: τ is a whole number of seconds).
    pub fn sample_time(k: usize) -> f64 {
        k as f64 * TAU
    }

    /// State at t_k + τ from state `x` at t_k, voltages `u` held over the sample.
    pub fn step(&self, x: &State, u: &Input, t_k: f64) -> State {
        let breakpoints = self.drift.breakpoints();
        integrate_sample(x, t_k, TAU, SUBSTEPS_PER_SAMPLE, &breakpoints, |t, inside, x| {
            derivative(x, u, &self.drift.parameters_between(&self.base, t, inside))
        })
    }
}

/// Outputs y_0 … y_{T-1} (the levels h1, h2) of `plant` started at `x0` at t = 0 and driven
/// by `inputs`: y_k = (h1, h2)(t_k), before u_k acts.
pub fn simulate(plant: &Plant, x0: &State, inputs: &[Input]) -> Vec<Output> {
    run_sampled(x0, inputs, output, |x, u, k| plant.step(x, u, Plant::sample_time(k)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_steady_state_holds_and_the_first_output_is_the_start() {
        // Steady levels from the flow balances at v = (2.5, 3.5) V.
        let p = Parameters::NOMINAL;
        let u = [2.5, 3.5];
        let level = |q: f64, a: f64| (q / a).powi(2) / (2.0 * p.g);
        let (q4, q3) = ((1.0 - p.gamma1) * p.k1 * u[0], (1.0 - p.gamma2) * p.k2 * u[1]);
        let (q1, q2) = (q3 + p.gamma1 * p.k1 * u[0], q4 + p.gamma2 * p.k2 * u[1]);
        let x = [level(q1, p.a1), level(q2, p.a2), level(q3, p.a3), level(q4, p.a4)];
        let y = simulate(&Plant::default(), &x, &[u; 50]);
        assert_eq!(y[0], [x[0], x[1]]);
        for yk in &y {
            for i in 0..2 {
                assert!((yk[i] - x[i]).abs() < 1e-12 * x[i], "{yk:?} vs {x:?}");
            }
        }
    }

    #[test]
    fn a_weaker_pump_lowers_the_tank_it_feeds() {
        let worn = Plant { base: Parameters { k1: 2.83, ..Parameters::NOMINAL }, ..Plant::default() };
        let u = [[3.0, 3.0]; 200];
        let x0 = super::super::DEFAULT_INITIAL_STATE;
        let (nominal, worn) = (simulate(&Plant::default(), &x0, &u), simulate(&worn, &x0, &u));
        assert!(worn[199][0] < nominal[199][0] - 1.0, "{:?} vs {:?}", worn[199], nominal[199]);
    }
}
