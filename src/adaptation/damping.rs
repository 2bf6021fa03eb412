//! The Levenberg-Marquardt damping schedule and the tests on each trial step, shared by the
//! scalar-prior solver ([`super::LevenbergMarquardt`]) and the arrival-cost solver
//! ([`super::solve_with_arrival_cost`]): they differ in how a step is computed, not in how it
//! is judged.
//!
//! A trial is accepted when it lowers the cost and its gain ratio ρ (actual over predicted
//! decrease) is positive; the damping then shrinks by Nielsen's rule, λ ← λ·max(1/3,
//! 1 − (2ρ − 1)³), and otherwise doubles its growth factor, λ ← λν, ν ← 2ν. Twelve rejections in a
//! row end the solve.

use super::solver::{SolverSettings, TerminationReason};

/// Rejected trials in a row after which a solve gives up.
const MAX_REJECTIONS: usize = 12;

/// The damping λ of one solve and its growth factor ν.
#[derive(Debug, Clone)]
pub(super) struct Damping {
    lambda: f64,
    nu: f64,
    rejections: usize,
}

/// What a trial step comes to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Verdict {
    /// Take the step: the cost fell by `decrease`.
    Accept { decrease: f64 },
    /// Keep the current point, with more damping.
    Reject,
    /// Keep the current point and stop: no damping tried lowered the cost.
    GiveUp,
}

impl Damping {
    /// Starts at `lambda`, kept at least 1e-12 so that the damping can always grow.
    pub(super) fn new(lambda: f64) -> Self {
        Self { lambda: lambda.max(1e-12), nu: 2.0, rejections: 0 }
    }

    /// The damping of the next step.
    pub(super) fn lambda(&self) -> f64 {
        self.lambda
    }

    /// A step that could not be computed (its small system was not positive definite): more
    /// damping, not counted as a rejection.
    pub(super) fn no_step(&mut self) {
        self.lambda *= self.nu;
        self.nu *= 2.0;
    }

    /// Judges a trial of cost `trial_cost` from `cost`, whose model predicted a decrease of
    /// `predicted`, and updates the damping.
    pub(super) fn judge(&mut self, cost: f64, trial_cost: f64, predicted: f64) -> Verdict {
        let rho = if predicted > 0.0 { (cost - trial_cost) / predicted } else { -1.0 };
        if trial_cost.is_finite() && trial_cost < cost && rho > 0.0 {
            self.lambda *= (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
            self.nu = 2.0;
            self.rejections = 0;
            return Verdict::Accept { decrease: cost - trial_cost };
        }
        self.lambda *= self.nu;
        self.nu *= 2.0;
        self.rejections += 1;
        if self.rejections >= MAX_REJECTIONS {
            Verdict::GiveUp
        } else {
            Verdict::Reject
        }
    }
}

/// After an accepted step of length `step_norm` that lowered the cost by `decrease` to `cost`
/// at weights of norm `theta_norm`: why the solve has converged, if it has.
pub(super) fn converged(
    settings: &SolverSettings,
    decrease: f64,
    cost: f64,
    step_norm: f64,
    theta_norm: f64,
) -> Option<TerminationReason> {
    if decrease < settings.cost_tolerance * cost {
        Some(TerminationReason::CostConverged)
    } else if step_norm < settings.step_tolerance * (theta_norm + settings.step_tolerance) {
        Some(TerminationReason::StepConverged)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_good_step_is_taken_and_the_damping_shrinks_by_nielsens_rule() {
        let mut damping = Damping::new(1.0);
        // ρ = 1: the model predicted the decrease exactly, λ falls to a third.
        assert_eq!(damping.judge(10.0, 6.0, 4.0), Verdict::Accept { decrease: 4.0 });
        assert!((damping.lambda() - 1.0 / 3.0).abs() < 1e-15);
        // ρ = 0.25: λ ← λ·(1 − (−0.5)³) = λ·1.125.
        let before = damping.lambda();
        assert_eq!(damping.judge(6.0, 5.0, 4.0), Verdict::Accept { decrease: 1.0 });
        assert!((damping.lambda() - before * 1.125).abs() < 1e-15);
    }

    #[test]
    fn bad_steps_grow_the_damping_ever_faster_until_the_solve_gives_up() {
        let mut damping = Damping::new(1.0);
        // Higher cost, a non-finite cost, or a predicted increase: all rejected.
        assert_eq!(damping.judge(1.0, 2.0, 1.0), Verdict::Reject);
        assert_eq!(damping.lambda(), 2.0);
        assert_eq!(damping.judge(1.0, f64::NAN, 1.0), Verdict::Reject);
        assert_eq!(damping.lambda(), 8.0);
        assert_eq!(damping.judge(1.0, 0.5, -1.0), Verdict::Reject);
        assert_eq!(damping.lambda(), 64.0);
        for _ in 3..MAX_REJECTIONS - 1 {
            assert_eq!(damping.judge(1.0, 2.0, 1.0), Verdict::Reject);
        }
        assert_eq!(damping.judge(1.0, 2.0, 1.0), Verdict::GiveUp);
        // A step that cannot be computed grows λ too, but is not a rejection.
        let mut damping = Damping::new(0.0);
        assert_eq!(damping.lambda(), 1e-12);
        damping.no_step();
        assert_eq!(damping.lambda(), 2e-12);
    }

    #[test]
    fn convergence_is_a_small_decrease_or_a_short_step() {
        let settings =
            SolverSettings { cost_tolerance: 1e-3, step_tolerance: 1e-6, ..SolverSettings::default() };
        assert_eq!(converged(&settings, 1e-4, 1.0, 1.0, 1.0), Some(TerminationReason::CostConverged));
        assert_eq!(converged(&settings, 1.0, 1.0, 1e-7, 1.0), Some(TerminationReason::StepConverged));
        assert_eq!(converged(&settings, 1.0, 1.0, 1e-3, 1.0), None);
    }
}
