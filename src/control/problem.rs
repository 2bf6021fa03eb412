//! One MPC step as an optimisation problem over the moves, with its exact input sensitivities.
//!
//! The decision variables are the moves z, `z[j · n_mv + m]` the change of manipulated input
//! m at the start of block j (block 0 starts now, so move 0 is relative to the last command).
//! Input m over the horizon is then `u_m(i) = u_m(−1) + Σ_{j : s_j ≤ i} z[j · n_mv + m]`, with
//! s_j the block starts; every other input holds its last measured value. From the state
//! estimate x_0 = x̂_k the model predicts x_{i+1} = f(x_i, u_i), ŷ_{i+1} = g(x_{i+1}) for
//! i = 0 … Np − 1, and the cost is
//!
//! J(z) = Σ_{i=1}^{Np} Σ_c q_c (ŷ_{i,c} + d̂_c − r_c)² + Σ_j Σ_m r_m z_{j,m}²
//!
//! in the model's normalised units. Its sensitivities follow by forward chaining of the step
//! Jacobians: with X_i = ∂x_i/∂z, X_0 = 0, X_{i+1} = A_i X_i + B_i E_i and ∂ŷ_i/∂z = C_i X_i,
//! where E_i selects the moves already started at sample i.

use nalgebra::DMatrix;

use super::config::ControlSetup;
use super::ControlError;
use crate::models::{ModelError, RecurrentModel};

/// One step's problem: the model in force, the state estimate, the inputs held and the
/// corrected reference.
pub struct MpcProblem<'a> {
    model: &'a dyn RecurrentModel,
    setup: &'a ControlSetup,
    x0: &'a [f64],
    base: &'a [f64],
    target: Vec<f64>,
}

/// Linear constraints G z ≤ h on the moves: the rate limits |z_{j,m}| ≤ δ_m and the limits on
/// the levels lo_m ≤ u_m(−1) + Σ_{i ≤ j} z_{i,m} ≤ hi_m.
#[derive(Debug, Clone, PartialEq)]
pub struct Constraints {
    /// G, one row per constraint.
    pub g: DMatrix<f64>,
    /// h.
    pub h: Vec<f64>,
}

impl Constraints {
    /// The largest violation max_i (G_i z − h_i), ≤ 0 for a feasible z.
    pub fn violation(&self, z: &[f64]) -> f64 {
        (0..self.h.len())
            .map(|i| (0..z.len()).map(|j| self.g[(i, j)] * z[j]).sum::<f64>() - self.h[i])
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

impl<'a> MpcProblem<'a> {
    /// The problem from `x0` (the state estimate, model units), `base` (the full input vector
    /// in model units: manipulated entries the last command, the others the measured values to
    /// hold) and `target` (r − d̂ for each controlled output, model units).
    ///
    /// # Errors
    /// [`ControlError::Dimension`] for slices that do not fit the model or the setup.
    pub fn new(
        model: &'a dyn RecurrentModel,
        setup: &'a ControlSetup,
        x0: &'a [f64],
        base: &'a [f64],
        target: Vec<f64>,
    ) -> Result<Self, ControlError> {
        let check = |what, expected, found| {
            if expected == found {
                Ok(())
            } else {
                Err(ControlError::Dimension { what, expected, found })
            }
        };
        check("state", model.n_states(), x0.len())?;
        check("inputs", model.n_inputs(), base.len())?;
        check("inputs", model.n_inputs(), setup.inputs.len())?;
        check("outputs", model.n_outputs(), setup.outputs.len())?;
        check("target", setup.n_controlled(), target.len())?;
        Ok(Self { model, setup, x0, base, target })
    }

    /// The setup the problem was built from.
    pub fn setup(&self) -> &ControlSetup {
        self.setup
    }

    /// Number of variables, Nc · n_mv.
    pub fn n_variables(&self) -> usize {
        self.setup.n_variables()
    }

    /// The input sequence of moves `z`, Np samples row-major in model units.
    pub fn inputs(&self, z: &[f64]) -> Vec<f64> {
        let (np, nu, nmv) = (self.setup.horizon, self.base.len(), self.setup.n_manipulated());
        let mut u = self.base.to_vec();
        let mut out = Vec::with_capacity(np * nu);
        let mut next_move = 0;
        for i in 0..np {
            while next_move < self.setup.starts.len() && self.setup.starts[next_move] == i {
                for (m, mv) in self.setup.manipulated.iter().enumerate() {
                    u[mv.index] += z[next_move * nmv + m];
                }
                next_move += 1;
            }
            out.extend_from_slice(&u);
        }
        out
    }

    /// The predicted controlled outputs ŷ_1 … ŷ_Np for moves `z`, row-major.
    pub fn predict(&self, z: &[f64]) -> Vec<f64> {
        let (nx, ny) = (self.model.n_states(), self.model.n_outputs());
        let inputs = self.inputs(z);
        let nu = self.base.len();
        let mut x = self.x0.to_vec();
        let mut next = vec![0.0; nx];
        let mut y = vec![0.0; ny];
        let mut out = Vec::with_capacity(self.setup.horizon * self.setup.n_controlled());
        for u in inputs.chunks(nu) {
            self.model.step(&x, u, &mut next);
            std::mem::swap(&mut x, &mut next);
            self.model.output(&x, u, &mut y);
            out.extend(self.setup.controlled.iter().map(|c| y[c.0]));
        }
        out
    }

    /// J(z) for predicted controlled outputs `predicted`.
    fn cost_of(&self, z: &[f64], predicted: &[f64]) -> f64 {
        let nc = self.setup.n_controlled();
        let tracking: f64 = predicted
            .chunks(nc)
            .map(|y| {
                y.iter()
                    .zip(&self.target)
                    .zip(&self.setup.controlled)
                    .map(|((y, r), c)| c.1 * (y - r).powi(2))
                    .sum::<f64>()
            })
            .sum();
        let nmv = self.setup.n_manipulated();
        let moves: f64 =
            z.iter().enumerate().map(|(i, v)| self.setup.manipulated[i % nmv].weight * v * v).sum();
        tracking + moves
    }

    /// J(z); infinite if the prediction is not finite.
    pub fn cost(&self, z: &[f64]) -> f64 {
        let c = self.cost_of(z, &self.predict(z));
        if c.is_finite() {
            c
        } else {
            f64::INFINITY
        }
    }

    /// The predicted controlled outputs and their sensitivities ∂ŷ/∂z,
    /// (Np · n_cv) x (Nc · n_mv), by forward chaining (module documentation).
    ///
    /// # Errors
    /// [`ModelError`] if the prediction leaves the finite numbers.
    pub fn sensitivities(&self, z: &[f64]) -> Result<(Vec<f64>, DMatrix<f64>), ModelError> {
        let setup = self.setup;
        let (np, nx, ncv, nmv, n) = (
            setup.horizon,
            self.model.n_states(),
            setup.n_controlled(),
            setup.n_manipulated(),
            setup.n_variables(),
        );
        let nu = self.base.len();
        let inputs = self.inputs(z);
        let mut x = self.x0.to_vec();
        let mut next = vec![0.0; nx];
        let mut y = vec![0.0; self.model.n_outputs()];
        let mut dx = DMatrix::<f64>::zeros(nx, n);
        let mut outputs = Vec::with_capacity(np * ncv);
        let mut sens = DMatrix::<f64>::zeros(np * ncv, n);
        let mut started = 0;
        for i in 0..=np {
            let u = &inputs[i.min(np - 1) * nu..(i.min(np - 1) + 1) * nu];
            let jac = self.model.state_jacobians(&x, u)?;
            if i > 0 {
                self.model.output(&x, u, &mut y);
                for (r, c) in setup.controlled.iter().enumerate() {
                    outputs.push(y[c.0]);
                    let row = jac.c.row(c.0) * &dx;
                    sens.row_mut((i - 1) * ncv + r).copy_from(&row);
                }
            }
            if i == np {
                break;
            }
            while started < setup.starts.len() && setup.starts[started] <= i {
                started += 1;
            }
            let mut dnext = &jac.a * &dx;
            for j in 0..started {
                for (m, mv) in setup.manipulated.iter().enumerate() {
                    let mut col = dnext.column_mut(j * nmv + m);
                    col += jac.b.column(mv.index);
                }
            }
            dx = dnext;
            self.model.step(&x, u, &mut next);
            std::mem::swap(&mut x, &mut next);
        }
        Ok((outputs, sens))
    }

    /// J(z) and what a Gauss-Newton step needs: the weighted residuals √q_c (ŷ + d̂ − r) and
    /// their sensitivities (rows scaled alike).
    pub(crate) fn linearise(&self, z: &[f64]) -> Result<(f64, Vec<f64>, DMatrix<f64>), ModelError> {
        let (predicted, mut sens) = self.sensitivities(z)?;
        let cost = self.cost_of(z, &predicted);
        let ncv = self.setup.n_controlled();
        let mut residual = Vec::with_capacity(predicted.len());
        for (row, y) in predicted.iter().enumerate() {
            let c = row % ncv;
            let w = self.setup.controlled[c].1.sqrt();
            residual.push(w * (y - self.target[c]));
            sens.row_mut(row).scale_mut(w);
        }
        Ok((cost, residual, sens))
    }

    /// The rate and level constraints of the moves (see [`Constraints`]).
    pub fn constraints(&self) -> Constraints {
        let (nmv, nc) = (self.setup.n_manipulated(), self.setup.moves());
        let n = nmv * nc;
        let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
        for (m, mv) in self.setup.manipulated.iter().enumerate() {
            let last = self.base[mv.index];
            for j in 0..nc {
                if mv.rate.is_finite() {
                    for sign in [1.0, -1.0] {
                        let mut row = vec![0.0; n];
                        row[j * nmv + m] = sign;
                        rows.push((row, mv.rate));
                    }
                }
                let mut up = vec![0.0; n];
                for i in 0..=j {
                    up[i * nmv + m] = 1.0;
                }
                let down: Vec<f64> = up.iter().map(|v| -v).collect();
                rows.push((up, mv.hi - last));
                rows.push((down, last - mv.lo));
            }
        }
        let g = DMatrix::from_fn(rows.len(), n, |i, j| rows[i].0[j]);
        Constraints { g, h: rows.into_iter().map(|r| r.1).collect() }
    }

    /// The nearest feasible moves to `z` taken in order: each level clamped to the box and to
    /// the rate window around the previous level (never empty, as the previous level is in the
    /// box). A warm start made feasible this way stays feasible exactly.
    pub fn make_feasible(&self, z: &[f64]) -> Vec<f64> {
        let nmv = self.setup.n_manipulated();
        let mut out = vec![0.0; z.len()];
        for (m, mv) in self.setup.manipulated.iter().enumerate() {
            let mut level = self.base[mv.index];
            for j in 0..self.setup.moves() {
                let want = level + z[j * nmv + m];
                let lo = mv.lo.max(level - mv.rate);
                let hi = mv.hi.min(level + mv.rate);
                let next = want.clamp(lo.min(hi), hi.max(lo));
                out[j * nmv + m] = next - level;
                level = next;
            }
        }
        out
    }
}
