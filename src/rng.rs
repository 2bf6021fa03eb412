//! A small seeded random generator (xoshiro256**, seeded through SplitMix64).
//!
//! Datasets must come out byte for byte the same for a seed on every machine and every future
//! build, so the generator is written here rather than borrowed from a crate whose streams may
//! change between versions.

/// A xoshiro256** generator.
#[derive(Debug, Clone)]
pub struct Rng {
    s: [u64; 4],
}

fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Self {
        let mut state = seed;
        Self { s: std::array::from_fn(|_| splitmix64(&mut state)) }
    }

    /// An independent generator for the stream `path` under `seed`, e.g. `(seed, [split, index])`,
    /// so that each sequence of a dataset has its own stream whatever order they are made in.
    pub fn for_stream(seed: u64, path: &[u64]) -> Self {
        let mut state = seed;
        let mut mixed = splitmix64(&mut state);
        for &p in path {
            let mut s = mixed ^ p.wrapping_mul(0xD6E8_FEB8_6659_FD93);
            mixed = splitmix64(&mut s);
        }
        Self::new(mixed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1), 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub fn uniform_in(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Uniform integer in [lo, hi], both included (Lemire's multiply-shift, bias below 2^-64 · span).
    pub fn integer_in(&mut self, lo: u64, hi: u64) -> u64 {
        debug_assert!(lo <= hi);
        let span = hi - lo + 1;
        lo + ((u128::from(self.next_u64()) * u128::from(span)) >> 64) as u64
    }

    /// Standard normal, by the Box-Muller transform.
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // in (0, 1]: the logarithm stays finite
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u64> = (0..4).map(|_| Rng::new(7).next_u64()).collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]));
        let mut s1 = Rng::for_stream(7, &[0, 1]);
        let mut s2 = Rng::for_stream(7, &[1, 0]);
        assert_ne!(s1.next_u64(), s2.next_u64());
    }

    #[test]
    fn first_outputs_are_pinned() {
        // Pinned so that a change of the generator, which would change every dataset, is seen.
        let mut r = Rng::new(0);
        assert_eq!(r.next_u64(), 0x99EC_5F36_CB75_F2B4);
    }

    #[test]
    fn moments_and_ranges_are_right() {
        let mut r = Rng::new(42);
        let n = 200_000;
        let (mut sum, mut sum2) = (0.0, 0.0);
        for _ in 0..n {
            let z = r.normal();
            sum += z;
            sum2 += z * z;
        }
        assert!((sum / n as f64).abs() < 0.01);
        assert!((sum2 / n as f64 - 1.0).abs() < 0.02);
        let mut seen = [false; 5];
        for _ in 0..1000 {
            let k = r.integer_in(20, 24);
            assert!((20..=24).contains(&k));
            seen[(k - 20) as usize] = true;
        }
        assert!(seen.iter().all(|&s| s));
    }
}
