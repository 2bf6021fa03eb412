//! Where each weight of a gated network (LSTM, GRU) sits in Θ, and what both families do alike
//! with it. Both lay Θ out the same way: for each gate its input weights W (hidden × inputs),
//! recurrent weights U (hidden × hidden) and bias b, row-major, then the linear readout U_y
//! (outputs × hidden) and b_y. Both also read out linearly from their hidden state, draw their
//! weights the same way and accumulate a gate's gradient as the same rank-one update, so those
//! are written here once.

use super::base::SizeConfig;
use super::equations::Equations;
use super::error::{sizes_ok, ModelError};
use super::init::{fan_in_scale, SplitMix64};
use super::linalg::{axpy, dot, gate_row_bound, gemv_t_acc, ger_acc};
use super::traits::Family;

/// What is fixed for a gated family, whatever its number of units.
pub(crate) struct GatedShape {
    /// The family.
    pub family: Family,
    /// Number of gates.
    pub gates: usize,
    /// State values per unit (the LSTM's `c` and `h`, the GRU's `h`).
    pub states_per_unit: usize,
}

/// The size configuration of a gated network: its number of units.
pub(crate) trait GatedConfig {
    /// The family's fixed shape.
    const SHAPE: GatedShape;
    /// Number of units.
    fn hidden(&self) -> usize;
}

impl<C: GatedConfig> SizeConfig for C {
    const FAMILY: Family = C::SHAPE.family;

    fn check(&self, n_inputs: usize, n_outputs: usize) -> Result<(), ModelError> {
        if !sizes_ok(&[self.hidden(), n_inputs, n_outputs]) {
            return Err(ModelError::InvalidConfig(format!(
                "{} needs hidden, n_inputs and n_outputs in 1..=MAX_DIMENSION (got {}, {n_inputs}, {n_outputs})",
                C::SHAPE.family,
                self.hidden()
            )));
        }
        Ok(())
    }
    fn state_len(&self, _n_inputs: usize, _n_outputs: usize) -> usize {
        C::SHAPE.states_per_unit * self.hidden()
    }
    fn param_len(&self, n_inputs: usize, n_outputs: usize) -> usize {
        gated_param_count(C::SHAPE.gates, [n_inputs, self.hidden(), n_outputs])
    }
}

/// The parameter layout of a gated network with [`GATES`](GatedLayout::GATES) gates; the
/// offsets are provided from the sizes.
pub(crate) trait GatedLayout {
    /// Number of gates (the LSTM's f, i, o, c̃; the GRU's z, f, r).
    const GATES: usize;

    /// Inputs, hidden units and outputs.
    fn sizes(&self) -> [usize; 3];

    /// Weights of one gate: W, U and b.
    fn gate_len(&self) -> usize {
        let [nu, nh, _] = self.sizes();
        nh * nu + nh * nh + nh
    }
    /// Offset of `W_gate` in Θ.
    fn w(&self, gate: usize) -> usize {
        gate * self.gate_len()
    }
    /// Offset of `U_gate` in Θ.
    fn u(&self, gate: usize) -> usize {
        let [nu, nh, _] = self.sizes();
        self.w(gate) + nh * nu
    }
    /// Offset of `b_gate` in Θ.
    fn b(&self, gate: usize) -> usize {
        let [_, nh, _] = self.sizes();
        self.u(gate) + nh * nh
    }
    /// Offset of `U_y` in Θ.
    fn uy(&self) -> usize {
        Self::GATES * self.gate_len()
    }
    /// Offset of `b_y` in Θ.
    fn by(&self) -> usize {
        let [_, nh, ny] = self.sizes();
        self.uy() + ny * nh
    }

    /// `‖[W_g U_g b_g]‖∞` of one gate, the bound on its pre-activation that
    /// the δISS conditions use.
    fn gate_bound(&self, theta: &[f64], gate: usize) -> f64 {
        let [nu, nh, _] = self.sizes();
        let (w, u, b) = (self.w(gate), self.u(gate), self.b(gate));
        gate_row_bound(&theta[w..u], nu, &theta[u..b], nh, &theta[b..b + nh])
    }
    /// Readout `y = U_y h + b_y` from the hidden state `h`.
    fn gated_readout(&self, theta: &[f64], h: &[f64], y: &mut [f64]) {
        let [_, nh, ny] = self.sizes();
        let (uy, by) = (self.uy(), self.by());
        for (j, yj) in y[..ny].iter_mut().enumerate() {
            *yj = theta[by + j] + dot(&theta[uy + j * nh..uy + (j + 1) * nh], h);
        }
    }
    /// The readout's share of a backward step: `dy ⊗ [h; 1]` added to the
    /// gradient of `U_y`, `b_y`, and `U_yᵀ dy` to the adjoint of `h` if given.
    fn readout_adjoint(
        &self,
        theta: &[f64],
        h: &[f64],
        dy: &[f64],
        grad: &mut [f64],
        lam_h: Option<&mut [f64]>,
    ) {
        let [_, nh, ny] = self.sizes();
        let (uy, by) = (self.uy(), self.by());
        ger_acc(&mut grad[uy..uy + ny * nh], dy, h);
        axpy(1.0, dy, &mut grad[by..by + ny]);
        if let Some(lam_h) = lam_h {
            gemv_t_acc(&theta[uy..uy + ny * nh], dy, lam_h);
        }
    }
    /// A gate's share of a backward step: each gate row only drives its unit,
    /// so `δa ⊗ [u; s; 1]` is added to the gradient of `W`, `U` and `b`, with
    /// `s` the recurrent argument of the gate.
    fn gate_gradient(&self, gate: usize, da: &[f64], u: &[f64], s: &[f64], grad: &mut [f64]) {
        let [nu, nh, _] = self.sizes();
        let (w, r, b) = (self.w(gate), self.u(gate), self.b(gate));
        ger_acc(&mut grad[w..w + nh * nu], da, u);
        ger_acc(&mut grad[r..r + nh * nh], da, s);
        axpy(1.0, da, &mut grad[b..b + nh]);
    }
}

/// Draws the weights of a gated network from `seed`: each gate's `W` and `U`
/// uniform in `±1/sqrt(n_u + n_h)`, then `U_y` uniform in `±1/sqrt(n_h)`;
/// the biases are left as they are.
pub(crate) fn draw_gated_weights<M: GatedLayout + Equations>(model: &mut M, seed: u64) {
    let [nu, nh, _] = model.sizes();
    let mut rng = SplitMix64::new(seed);
    let scale = fan_in_scale(nu + nh);
    for gate in 0..M::GATES {
        let (w, b) = (model.w(gate), model.b(gate));
        rng.fill_symmetric(&mut model.base_mut().theta[w..b], scale);
    }
    let (uy, by) = (model.uy(), model.by());
    rng.fill_symmetric(&mut model.base_mut().theta[uy..by], fan_in_scale(nh));
}

/// Length of Θ for a gated network of these sizes.
pub(crate) fn gated_param_count(gates: usize, [inputs, hidden, outputs]: [usize; 3]) -> usize {
    gates * (hidden * inputs + hidden * hidden + hidden) + outputs * (hidden + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Sizes([usize; 3]);
    impl GatedLayout for Sizes {
        const GATES: usize = 3;
        fn sizes(&self) -> [usize; 3] {
            self.0
        }
    }

    #[test]
    fn the_blocks_tile_theta_without_gaps() {
        let layout = Sizes([2, 5, 4]);
        let mut end = 0;
        for gate in 0..Sizes::GATES {
            assert_eq!(layout.w(gate), end);
            assert_eq!(layout.u(gate), layout.w(gate) + 5 * 2);
            assert_eq!(layout.b(gate), layout.u(gate) + 5 * 5);
            end = layout.b(gate) + 5;
        }
        assert_eq!(layout.uy(), end);
        assert_eq!(layout.by(), end + 4 * 5);
        assert_eq!(layout.by() + 4, gated_param_count(Sizes::GATES, [2, 5, 4]));
    }
}
