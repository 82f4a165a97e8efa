//! Per-bond strengths σ_max = S (ζ N + 1), N standard normal (E.38, E.41, E.44), drawn
//! from a seeded PCG stream so the same seed gives the same plant.

use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// The seeded random stream of a world, counting what it consumed so that a snapshot can
/// restore it exactly (re-seed and advance).
#[derive(Clone, Debug)]
pub struct StrengthStream {
    seed: u64,
    words: u64,
    rng: Pcg64,
}

impl StrengthStream {
    /// Stream for `seed`.
    pub fn new(seed: u64) -> Self {
        StrengthStream { seed, words: 0, rng: Pcg64::seed_from_u64(seed) }
    }

    /// Stream for `seed` after `words` u64 draws.
    pub fn at(seed: u64, words: u64) -> Self {
        let mut rng = Pcg64::seed_from_u64(seed);
        rng.advance(words as u128);
        StrengthStream { seed, words, rng }
    }

    /// Seed and number of u64 consumed.
    pub fn position(&self) -> (u64, u64) {
        (self.seed, self.words)
    }

    #[inline]
    fn next(&mut self) -> u64 {
        self.words += 1;
        self.rng.next_u64()
    }

    /// One standard normal deviate (Box–Muller, one of the pair used, so each draw consumes
    /// exactly two u64 and the stream stays aligned whatever the values).
    pub fn standard_normal(&mut self) -> f64 {
        // u1 in (0, 1], u2 in [0, 1) from 53-bit mantissas.
        let u1 = ((self.next() >> 11) as f64 + 1.0) * (1.0 / 9007199254740992.0);
        let u2 = (self.next() >> 11) as f64 * (1.0 / 9007199254740992.0);
        libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(2.0 * core::f64::consts::PI * u2)
    }

    /// Strength of one bond for mean `mean` (Pa; infinite = that failure mode is off) and
    /// coefficient of variation `cov`. A draw below zero is clipped to zero (that bond fails
    /// at the first load in that mode), which only matters for ζ ≳ 0.3.
    pub fn draw(&mut self, mean: f64, cov: f64) -> f64 {
        let n = self.standard_normal();
        if !mean.is_finite() {
            return f64::INFINITY;
        }
        (mean * (cov * n + 1.0)).max(0.0)
    }
}
