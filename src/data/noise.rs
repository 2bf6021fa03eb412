//! White Gaussian measurement noise on the outputs, seeded.

use crate::rng::Rng;

/// Adds N(0, σ_i²) to output i of every sample, σ in physical units. The plant's state is not
/// touched: the noise is on the measurement only.
pub fn add_measurement_noise(outputs: &mut [Vec<f64>], sigma: &[f64], rng: &mut Rng) {
    for y in outputs {
        for (v, s) in y.iter_mut().zip(sigma) {
            *v += s * rng.normal();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_has_the_requested_spread_per_output() {
        let mut y = vec![vec![0.0; 4]; 20_000];
        add_measurement_noise(&mut y, &[1.0, 0.0, 0.01, 2.0], &mut Rng::new(1));
        let sd = |i: usize| (y.iter().map(|v| v[i] * v[i]).sum::<f64>() / y.len() as f64).sqrt();
        assert!((sd(0) - 1.0).abs() < 0.03);
        assert_eq!(sd(1), 0.0);
        assert!((sd(2) - 0.01).abs() < 0.0003);
        assert!((sd(3) - 2.0).abs() < 0.06);
    }
}
