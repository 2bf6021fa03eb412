//! The quadruple-tank process (K. H. Johansson, "The quadruple-tank process: a multivariable
//! laboratory process with an adjustable zero", IEEE TCST 8(3), 2000), at the minimum-phase
//! operating point P−.
//!
//! Four tanks with levels h1..h4 [cm]; two pumps with voltages v1, v2 [V]. Pump 1 feeds tank 1
//! (fraction γ1) and tank 4 (fraction 1 − γ1), pump 2 feeds tank 2 (γ2) and tank 3 (1 − γ2);
//! tank 3 drains into tank 1, tank 4 into tank 2. The outflow of tank i is Torricelli's
//! q_i = a_i sqrt(2 g max(h_i, 0)) [cm³/s]. Only the two lower levels h1, h2 are measured.
//!
//! Pure numerics: nothing here reads or writes files.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Number of plant inputs u = [v1, v2].
pub const N_INPUTS: usize = 2;
/// Number of states x = [h1, h2, h3, h4].
pub const N_STATES: usize = 4;
/// Number of plant outputs y = [h1, h2].
pub const N_OUTPUTS: usize = 2;
/// Names of the inputs, in order; also the CSV column names.
pub const INPUT_NAMES: [&str; N_INPUTS] = ["v1", "v2"];
/// Names of the outputs, in order; also the CSV column names.
pub const OUTPUT_NAMES: [&str; N_OUTPUTS] = ["h1", "h2"];

/// Plant input vector u = (v1, v2), pump voltages (V).
pub type Input = [f64; N_INPUTS];
/// Plant state x = [h1, h2, h3, h4], tank levels (cm).
pub type State = [f64; N_STATES];
/// Plant output y = (h1, h2), the lower tank levels (cm).
pub type Output = [f64; N_OUTPUTS];

/// The initial state used when a sequence gives none: the levels the paper gives for P−
/// (close to, but not exactly, the steady state of the nominal model at v1 = v2 = 3 V).
pub const DEFAULT_INITIAL_STATE: State = [12.4, 12.7, 1.8, 1.4];

/// The physical parameters of the process (Table I of the paper, operating point P−).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Parameters {
    /// Cross-section of tank 1, A1 (cm²).
    #[serde(rename = "A1")]
    pub area1: f64,
    /// Cross-section of tank 2, A2 (cm²).
    #[serde(rename = "A2")]
    pub area2: f64,
    /// Cross-section of tank 3, A3 (cm²).
    #[serde(rename = "A3")]
    pub area3: f64,
    /// Cross-section of tank 4, A4 (cm²).
    #[serde(rename = "A4")]
    pub area4: f64,
    /// Cross-section of the outlet hole of tank 1, a1 (cm²).
    pub a1: f64,
    /// Cross-section of the outlet hole of tank 2, a2 (cm²).
    pub a2: f64,
    /// Cross-section of the outlet hole of tank 3, a3 (cm²).
    pub a3: f64,
    /// Cross-section of the outlet hole of tank 4, a4 (cm²).
    pub a4: f64,
    /// Acceleration of gravity, g [cm/s²].
    pub g: f64,
    /// Gain of pump 1, k1 [cm³/(V s)]: pump 1 delivers k1 v1.
    pub k1: f64,
    /// Gain of pump 2, k2 [cm³/(V s)]: pump 2 delivers k2 v2.
    pub k2: f64,
    /// Fraction of pump 1's flow going to tank 1, γ1 [-] (the rest goes to tank 4).
    pub gamma1: f64,
    /// Fraction of pump 2's flow going to tank 2, γ2 [-] (the rest goes to tank 3).
    pub gamma2: f64,
}

impl Parameters {
    /// The nominal plant at P−: Table I of the paper, with k1, k2, γ1, γ2 of P−.
    pub const NOMINAL: Parameters = Parameters {
        area1: 28.0,
        area2: 32.0,
        area3: 28.0,
        area4: 32.0,
        a1: 0.071,
        a2: 0.057,
        a3: 0.071,
        a4: 0.057,
        g: 981.0,
        k1: 3.33,
        k2: 3.35,
        gamma1: 0.70,
        gamma2: 0.60,
    };

    /// Every parameter name, in declaration order, spelled as in files and messages.
    pub const NAMES: [&str; 13] =
        ["A1", "A2", "A3", "A4", "a1", "a2", "a3", "a4", "g", "k1", "k2", "gamma1", "gamma2"];

    /// The value of the parameter called `name`, or `None` for an unknown name.
    pub fn get(&self, name: &str) -> Option<f64> {
        let mut copy = *self;
        copy.slot_mut(name).copied()
    }

    /// Sets the parameter called `name`; returns false (and changes nothing) for an unknown name.
    pub fn set(&mut self, name: &str, value: f64) -> bool {
        match self.slot_mut(name) {
            Some(slot) => {
                *slot = value;
                true
            }
            None => false,
        }
    }

    fn slot_mut(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "A1" => &mut self.area1,
            "A2" => &mut self.area2,
            "A3" => &mut self.area3,
            "A4" => &mut self.area4,
            "a1" => &mut self.a1,
            "a2" => &mut self.a2,
            "a3" => &mut self.a3,
            "a4" => &mut self.a4,
            "g" => &mut self.g,
            "k1" => &mut self.k1,
            "k2" => &mut self.k2,
            "gamma1" => &mut self.gamma1,
            "gamma2" => &mut self.gamma2,
            _ => return None,
        })
    }
}

impl Default for Parameters {
    fn default() -> Self {
        Self::NOMINAL
    }
}

impl crate::plant::NamedParameters for Parameters {
    fn get_named(&self, name: &str) -> Option<f64> {
        self.get(name)
    }

    fn set_named(&mut self, name: &str, value: f64) -> bool {
        self.set(name, value)
    }
}

/// dx/dt (cm/s) for levels `x` (cm), pump voltages `u` (V) and parameters `p`:
///
/// ```text
/// dh1/dt = (−q1 + q3 + γ1 k1 v1) / A1        dh3/dt = (−q3 + (1 − γ2) k2 v2) / A3
/// dh2/dt = (−q2 + q4 + γ2 k2 v2) / A2        dh4/dt = (−q4 + (1 − γ1) k1 v1) / A4
/// ```
///
/// with q_i = a_i sqrt(2 g max(h_i, 0)): an empty (or numerically negative) tank has no outflow.
pub fn derivative(x: &[f64; 4], u: &[f64; 2], p: &Parameters) -> [f64; 4] {
    let [h1, h2, h3, h4] = *x;
    let [v1, v2] = *u;
    let q = |a: f64, h: f64| a * (2.0 * p.g * h.max(0.0)).sqrt();
    let (q1, q2, q3, q4) = (q(p.a1, h1), q(p.a2, h2), q(p.a3, h3), q(p.a4, h4));
    [
        (-q1 + q3 + p.gamma1 * p.k1 * v1) / p.area1,
        (-q2 + q4 + p.gamma2 * p.k2 * v2) / p.area2,
        (-q3 + (1.0 - p.gamma2) * p.k2 * v2) / p.area3,
        (-q4 + (1.0 - p.gamma1) * p.k1 * v1) / p.area4,
    ]
}

/// The measured outputs y = [h1, h2] of state `x`.
pub fn output(x: &[f64; 4]) -> [f64; 2] {
    [x[0], x[1]]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Steady levels for constant voltages, from the flow balances: q4 = (1 − γ1) k1 v1,
    /// q3 = (1 − γ2) k2 v2, then q1 = q3 + γ1 k1 v1 and q2 = q4 + γ2 k2 v2; h = (q / a)² / (2 g).
    fn steady_state(u: &Input, p: &Parameters) -> State {
        let level = |q: f64, a: f64| (q / a).powi(2) / (2.0 * p.g);
        let q4 = (1.0 - p.gamma1) * p.k1 * u[0];
        let q3 = (1.0 - p.gamma2) * p.k2 * u[1];
        let q1 = q3 + p.gamma1 * p.k1 * u[0];
        let q2 = q4 + p.gamma2 * p.k2 * u[1];
        [level(q1, p.a1), level(q2, p.a2), level(q3, p.a3), level(q4, p.a4)]
    }

    #[test]
    fn steady_state_has_zero_derivative() {
        let p = Parameters::NOMINAL;
        for u in [[3.0, 3.0], [2.0, 4.0], [3.7, 2.2]] {
            let x = steady_state(&u, &p);
            let dx = derivative(&x, &u, &p);
            for (i, d) in dx.iter().enumerate() {
                assert!(d.abs() < 1e-14, "u = {u:?}, dh{}/dt = {d}", i + 1);
            }
        }
        // At v1 = v2 = 3 V the model settles near, not at, the paper's P− levels.
        let x = steady_state(&[3.0, 3.0], &p);
        let expected = [12.2630, 12.7832, 1.6339, 1.4091];
        for i in 0..N_STATES {
            assert!((x[i] - expected[i]).abs() < 1e-4, "h{} = {}", i + 1, x[i]);
        }
    }

    #[test]
    fn derivative_matches_hand_arithmetic() {
        // Levels chosen so that sqrt(2 g h_i) = 20, 30, 10, 5 with g = 981.
        let x = [400.0 / 1962.0, 900.0 / 1962.0, 100.0 / 1962.0, 25.0 / 1962.0];
        let u = [2.0, 3.0];
        // q = (0.071·20, 0.057·30, 0.071·10, 0.057·5) = (1.42, 1.71, 0.71, 0.285);
        // γ1 k1 v1 = 4.662, γ2 k2 v2 = 6.03, (1 − γ2) k2 v2 = 4.02, (1 − γ1) k1 v1 = 1.998.
        let expected = [
            (-1.42 + 0.71 + 4.662) / 28.0,
            (-1.71 + 0.285 + 6.03) / 32.0,
            (-0.71 + 4.02) / 28.0,
            (-0.285 + 1.998) / 32.0,
        ];
        let dx = derivative(&x, &u, &Parameters::NOMINAL);
        for i in 0..N_STATES {
            assert!((dx[i] - expected[i]).abs() < 1e-14, "dh{}/dt = {} vs {}", i + 1, dx[i], expected[i]);
        }
    }

    #[test]
    fn an_empty_tank_has_no_outflow() {
        let p = Parameters::NOMINAL;
        let dx = derivative(&[-1e-3, 0.0, -2.0, 0.0], &[0.0, 0.0], &p);
        assert_eq!(dx, [0.0; 4]);
        // Tank 3 empty: tank 1 gets only pump 1's share.
        let dx = derivative(&[0.0, 0.0, -0.5, 0.0], &[1.0, 0.0], &p);
        assert!((dx[0] - 0.7 * 3.33 / 28.0).abs() < 1e-15);
    }

    #[test]
    fn names_reach_their_own_field() {
        let mut p = Parameters::NOMINAL;
        for (i, name) in Parameters::NAMES.iter().enumerate() {
            assert!(p.set(name, 1000.0 + i as f64), "{name}");
        }
        for (i, name) in Parameters::NAMES.iter().enumerate() {
            assert_eq!(p.get(name), Some(1000.0 + i as f64), "{name}");
        }
        let before = p;
        assert!(!p.set("gamma3", 1.0));
        assert!(!p.set("A5", 1.0));
        assert_eq!(p, before);
        assert_eq!(p.get("k3"), None);
        assert_eq!(Parameters::NOMINAL.get("A1"), Some(28.0));
        assert_eq!(Parameters::NOMINAL.get("a1"), Some(0.071));
    }
}
