//! Deterministic pseudo-random numbers for weight initialisation.
//!
//! A model built from a seed must be bit-for-bit reproducible across machines
//! and crate versions, so the generator lives here instead of coming from an
//! external crate whose streams may change between releases. SplitMix64 is
//! tiny, passes BigCrush and is more than enough for drawing initial weights.

/// SplitMix64 generator (Steele, Lea, Flood 2014).
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// Creates a generator; equal seeds give equal streams.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform draw in `[0, 1)` with 53 bits of resolution.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform draw in `[-scale, scale)`.
    pub fn symmetric(&mut self, scale: f64) -> f64 {
        scale * (2.0 * self.next_f64() - 1.0)
    }

    /// Fills `out` with uniform draws in `[-scale, scale)`.
    pub fn fill_symmetric(&mut self, out: &mut [f64], scale: f64) {
        for v in out {
            *v = self.symmetric(scale);
        }
    }
}

/// The usual `1/sqrt(fan_in)` range that keeps pre-activations of order one.
pub(crate) fn fan_in_scale(fan_in: usize) -> f64 {
    1.0 / (fan_in.max(1) as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_in_range() {
        let mut a = SplitMix64::new(7);
        let mut b = SplitMix64::new(7);
        for _ in 0..1000 {
            let x = a.symmetric(0.5);
            assert_eq!(x.to_bits(), b.symmetric(0.5).to_bits());
            assert!((-0.5..0.5).contains(&x));
        }
        assert_ne!(SplitMix64::new(1).next_u64(), SplitMix64::new(2).next_u64());
    }
}
