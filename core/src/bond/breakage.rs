//! Bond failure: stresses E.37, E.40, E.43 against strengths drawn once per bond.

use super::{BondStiffness, LocalLoad};

/// How a bond failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FailureMode {
    /// Tensile stress reached σ_T,max (E.39–E.40).
    Tension,
    /// Compressive stress reached σ_C,max (E.36–E.37).
    Compression,
    /// Shear stress reached τ_max (E.42–E.43).
    Shear,
}

/// Bond stresses of one evaluation (Pa).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct BondStresses {
    /// σ_T = max over ends of N/A + r|M⊥|/I (E.40).
    pub tensile: f64,
    /// σ_C = −min over ends of N/A − r|M⊥|/I (E.37).
    pub compressive: f64,
    /// τ = |M_x| r / (2 I) + 4 |F⊥| / (3 A) (E.43).
    pub shear: f64,
}

/// Stresses of loads `l` on a bond with constants `k`.
#[inline]
pub fn stresses(k: &BondStiffness, l: &LocalLoad) -> BondStresses {
    let axial = l.axial() / k.area;
    let ra = k.radius / k.inertia;
    // sqrt(y² + z²), not hypot: no overflow is possible at bond scales and it is 3× cheaper.
    let bend_a = libm::sqrt(l.moment_a.y * l.moment_a.y + l.moment_a.z * l.moment_a.z) * ra;
    let bend_b = libm::sqrt(l.moment_b.y * l.moment_b.y + l.moment_b.z * l.moment_b.z) * ra;
    let bend = bend_a.max(bend_b);
    BondStresses {
        tensile: axial + bend,
        compressive: -(axial - bend),
        shear: libm::fabs(l.moment_a.x) * 0.5 * ra + 4.0 * l.shear() / (3.0 * k.area),
    }
}

/// The failure mode if any stress reached its strength `[tensile, compressive, shear]`;
/// when several did, the one furthest past its strength.
#[inline]
pub fn check(s: &BondStresses, strength: &[f64; 3]) -> Option<FailureMode> {
    // Nearly every bond is far from its strength: skip the divisions then. s < 0.999·σ
    // gives s/σ < 1 for any σ ≥ 0 (σ = 0: s < 0), so the result is that of the ratios.
    const SCREEN: f64 = 0.999;
    if s.tensile < SCREEN * strength[0] && s.compressive < SCREEN * strength[1] && s.shear < SCREEN * strength[2] {
        return None;
    }
    let ratios = [
        (s.tensile / strength[0], FailureMode::Tension),
        (s.compressive / strength[1], FailureMode::Compression),
        (s.shear / strength[2], FailureMode::Shear),
    ];
    let mut worst: Option<(f64, FailureMode)> = None;
    for (r, m) in ratios {
        // Strength 0 (a draw clipped at zero) fails at any positive stress.
        let r = if r.is_nan() { 0.0 } else { r };
        if r >= 1.0 && worst.is_none_or(|(w, _)| r > w) {
            worst = Some((r, m));
        }
    }
    worst.map(|(_, m)| m)
}
