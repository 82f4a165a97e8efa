//! Per-bond strengths σ_max = S (ζ N + 1), N standard normal (E.38, E.41, E.44), drawn
//! from a seeded PCG stream so the same seed gives the same plant.

use rand_core::Rng;

/// One standard normal deviate (Box–Muller, one of the pair used, so each draw consumes
/// exactly two u64 and the stream stays aligned whatever the values).
pub fn standard_normal<R: Rng>(rng: &mut R) -> f64 {
    // u1 in (0, 1], u2 in [0, 1) from 53-bit mantissas.
    let u1 = ((rng.next_u64() >> 11) as f64 + 1.0) * (1.0 / 9007199254740992.0);
    let u2 = (rng.next_u64() >> 11) as f64 * (1.0 / 9007199254740992.0);
    libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(2.0 * core::f64::consts::PI * u2)
}

/// Strength of one bond for mean `mean` (Pa; infinite = that failure mode is off) and
/// coefficient of variation `cov`. A draw below zero is clipped to zero (that bond fails at
/// the first load in that mode), which only matters for ζ ≳ 0.3.
pub fn draw<R: Rng>(mean: f64, cov: f64, rng: &mut R) -> f64 {
    let n = standard_normal(rng);
    if !mean.is_finite() {
        return f64::INFINITY;
    }
    (mean * (cov * n + 1.0)).max(0.0)
}
