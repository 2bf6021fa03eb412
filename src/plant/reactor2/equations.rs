//! The right-hand side of eq. (7): mass, species and energy balances of reactor 2.

use super::Parameters;

/// Number of plant inputs u = [H1, xA1, xB1, T1, F20, Q2].
pub const N_INPUTS: usize = 6;
/// Number of plant outputs y = x = [H2, xA2, xB2, T2].
pub const N_OUTPUTS: usize = 4;
/// Names of the inputs, in order; also the CSV column names.
pub const INPUT_NAMES: [&str; N_INPUTS] = ["H1", "xA1", "xB1", "T1", "F20", "Q2"];
/// Names of the outputs (= states), in order; also the CSV column names.
pub const OUTPUT_NAMES: [&str; N_OUTPUTS] = ["H2", "xA2", "xB2", "T2"];

/// Plant input vector u = [H1, xA1, xB1, T1, F20, Q2].
pub type Input = [f64; N_INPUTS];
/// Plant state, which is also its output: x = y = [H2, xA2, xB2, T2].
pub type State = [f64; N_OUTPUTS];

/// The initial state used when a sequence gives none: the one of the reference vectors.
pub const DEFAULT_INITIAL_STATE: State = [35.0, 0.55, 0.38, 400.0];

/// dx/dt of reactor 2 for state `x`, input `u` and parameters `p`, exactly as eq. (7) prints it.
pub fn derivative(x: &State, u: &Input, p: &Parameters) -> State {
    let [h2, xa2, xb2, t2] = *x;
    let [h1, xa1, xb1, t1, f20, q2] = *u;
    let f1 = p.kv1 * h1;
    let f2 = p.kv2 * h2;
    let ka2 = p.ka * (-p.ea_r / t2).exp();
    let kb2 = p.kb * (-p.eb_r / t2).exp();
    let holdup = p.rho * p.a2 * h2;
    [
        (f20 + f1 - f2) / (p.rho * p.a2),
        (f20 * p.xa0 + f1 * xa1 - f2 * xa2) / holdup - ka2 * xa2,
        (f1 * xb1 - f2 * xb2) / holdup + ka2 * xa2 - kb2 * xb2,
        (f20 * p.t0 + f1 * t1 - f2 * t2) / holdup - (ka2 * xa2 * p.dha + kb2 * xb2 * p.dhb) / p.cp
            + q2 / (p.rho * p.a2 * p.cp * h2),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_settles_where_inflow_equals_outflow() {
        // F20 + kv1 H1 = kv2 H2  =>  H2 = (5 + 0.5 * 25) / 0.5 = 35.
        let u = [25.0, 0.6, 0.35, 420.0, 5.0, 0.0];
        let dx = derivative(&[35.0, 0.5, 0.4, 410.0], &u, &Parameters::NOMINAL);
        assert!(dx[0].abs() < 1e-12);
    }

    #[test]
    fn reactions_use_the_signed_activation_energies() {
        // With no flow at all, only the reactions act: dxA2/dt = -kA exp(100 / T2) xA2.
        let u = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let x = [35.0, 0.5, 0.0, 400.0];
        let p = Parameters { kv2: 0.0, ..Parameters::NOMINAL };
        let dx = derivative(&x, &u, &p);
        let expected = -0.336 * (100.0f64 / 400.0).exp() * 0.5;
        assert!((dx[1] - expected).abs() < 1e-15);
    }
}
