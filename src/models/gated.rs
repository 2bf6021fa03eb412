//! Where each weight of a gated network (LSTM, GRU) sits in Θ. Both families lay Θ out the same
//! way: for each gate its input weights W (hidden × inputs), recurrent weights U (hidden ×
//! hidden) and bias b, row-major, then the linear readout U_y (outputs × hidden) and b_y.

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
