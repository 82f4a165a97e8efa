//! Per-bond strengths σ_max = S (ζ N + 1), N standard normal (E.38, E.41, E.44), drawn
//! from a seeded PCG stream so the same seed gives the same plant; or, with
//! [`StrengthDistribution::Weibull`] (a candidate effect of the discrepancy workflow, not
//! the thesis's model), from the Weibull distribution of the same mean S and coefficient of
//! variation ζ: a longer weak tail, the weakest-link statistics of a brittle skin.

use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// Which distribution a bond's strengths are drawn from (each of the same mean and
/// coefficient of variation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StrengthDistribution {
    /// S (ζ N + 1), N standard normal, clipped at 0 (E.38, E.41, E.44; the thesis).
    #[default]
    Gaussian,
    /// Weibull of shape m and scale λ with λ Γ(1 + 1/m) = S and the CoV ζ
    /// (ζ² = Γ(1 + 2/m) / Γ(1 + 1/m)² − 1).
    Weibull,
}

/// CoV of a Weibull of shape `m`.
fn weibull_cov(m: f64) -> f64 {
    let g1 = libm::tgamma(1.0 + 1.0 / m);
    libm::sqrt((libm::tgamma(1.0 + 2.0 / m) / (g1 * g1) - 1.0).max(0.0))
}

/// The Weibull shape m of CoV `cov` (bisection in ln m on [0.2, 2000]: the CoV falls
/// monotonically with m, from 15.8 at m = 0.2 to 6.4e-4 at m = 2000).
pub fn weibull_shape(cov: f64) -> f64 {
    let (mut lo, mut hi) = (libm::log(0.2), libm::log(2000.0));
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if weibull_cov(libm::exp(mid)) > cov {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    libm::exp(0.5 * (lo + hi))
}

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

    /// A strength of mean `mean` and CoV `cov` from `dist`. Each draw consumes two u64
    /// whatever the distribution, so the stream stays aligned.
    pub fn draw_from(&mut self, dist: StrengthDistribution, mean: f64, cov: f64) -> f64 {
        match dist {
            StrengthDistribution::Gaussian => self.draw(mean, cov),
            StrengthDistribution::Weibull => {
                // u in (0, 1]: x = λ (−ln u)^(1/m)
                let u = ((self.next() >> 11) as f64 + 1.0) * (1.0 / 9007199254740992.0);
                let _ = self.next();
                if !mean.is_finite() {
                    return f64::INFINITY;
                }
                if cov <= 0.0 {
                    return mean;
                }
                let m = weibull_shape(cov);
                let scale = mean / libm::tgamma(1.0 + 1.0 / m);
                scale * libm::pow(-libm::log(u), 1.0 / m)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shape solves the CoV equation; m = 1 is the exponential (CoV 1), and the
    /// thesis's ζ = 0.1 gives m ≈ 12.15 (Γ tables).
    #[test]
    fn weibull_shape_solves_the_cov() {
        assert!((weibull_shape(1.0) - 1.0).abs() < 1e-9);
        for cov in [0.05, 0.1, 0.3, 0.6] {
            assert!((weibull_cov(weibull_shape(cov)) - cov).abs() < 1e-9 * cov.max(1.0), "{cov}");
        }
        assert!((weibull_shape(0.1) - 12.15).abs() < 0.02, "{}", weibull_shape(0.1));
    }

    /// 200 000 draws at ζ = 0.1 (m ≈ 12.15): sample mean and CoV within 1 % of the asked
    /// ones (the standard error of the mean is ζ/√n = 0.02 %); below the Gaussian's 1 %
    /// quantile S (1 − 2.326 ζ) lie 2.4 % of the Weibull's draws (1 − exp(−(q/λ)^m)), more
    /// than twice as many (the weak tail); both distributions consume the same words.
    #[test]
    fn weibull_draws_have_the_mean_and_cov() {
        let (mean, cov, n) = (2.0e6, 0.1, 200_000);
        let mut s = StrengthStream::new(3);
        let mut g = StrengthStream::new(3);
        let (mut sum, mut sum2) = (0.0, 0.0);
        let mut w_low = 0usize;
        let mut g_low = 0usize;
        let q = mean * (1.0 - 2.3263 * cov); // Gaussian 1 % quantile
        for _ in 0..n {
            let x = s.draw_from(StrengthDistribution::Weibull, mean, cov);
            let y = g.draw_from(StrengthDistribution::Gaussian, mean, cov);
            sum += x;
            sum2 += x * x;
            w_low += (x < q) as usize;
            g_low += (y < q) as usize;
        }
        let m = sum / n as f64;
        let sd = libm::sqrt(sum2 / n as f64 - m * m);
        assert!((m / mean - 1.0).abs() < 0.01, "mean {m}");
        assert!((sd / m / cov - 1.0).abs() < 0.01, "cov {}", sd / m);
        assert!((w_low as f64 / n as f64 - 0.0236).abs() < 0.002, "weibull share below q {w_low}");
        assert!(w_low > 2 * g_low, "weibull below the gaussian 1 % quantile: {w_low}, gaussian {g_low}");
        assert_eq!(s.position(), g.position());
    }
}
