//! Materials and material-pair interaction properties (Table 5.4 style).

use crate::math::sqrt;

/// Most materials a world holds (particles and geometry together). The CB stalk IN-1…IN-6
/// with per-internode calibrated skin and core, seven node densities and steel needs 19.
pub const MAX_MATERIALS: usize = 32;

/// Elastic material of particles or geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Young's modulus E (Pa).
    pub youngs_modulus: f64,
    /// Poisson's ratio ν (-).
    pub poisson_ratio: f64,
    /// Density ρ (kg/m³).
    pub density: f64,
}

impl Material {
    /// Shear modulus G = E / 2(1+ν) (Pa).
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }
}

/// Properties a pair of materials carries when they touch (thesis Table 5.4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interaction {
    /// Coefficient of restitution e (-), in (0, 1].
    pub restitution: f64,
    /// Coefficient of static friction μ (-).
    pub static_friction: f64,
    /// Coefficient of rolling friction μ_r (-) (EDEM type A constant directional torque).
    pub rolling_friction: f64,
    /// Factor on the pair's contact moduli E* and G* (-), 1 = from the two materials. A
    /// pair can then be stiffer or softer than the bulk moduli give, e.g. a rind indented by a
    /// steel tool vs the same rind crushed against itself, without a second material.
    pub modulus_scale: f64,
}

impl Default for Interaction {
    /// e = 0.5, μ = 0.5, μ_r = 0, moduli from the materials: a neutral default; real runs set every pair they use.
    fn default() -> Self {
        Interaction { restitution: 0.5, static_friction: 0.5, rolling_friction: 0.0, modulus_scale: 1.0 }
    }
}

/// Pre-computed Hertz–Mindlin constants of a material pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairProps {
    /// Equivalent Young's modulus E* (Pa), Eq. E.3.
    pub e_star: f64,
    /// Equivalent shear modulus G* (Pa), Mindlin's form 1/G* = (2−ν_A)/G_A + (2−ν_B)/G_B.
    pub g_star: f64,
    /// Damping ratio factor β = ln e / sqrt(ln² e + π²) (≤ 0), Eq. E.6.
    pub beta: f64,
    /// Static friction μ.
    pub friction: f64,
    /// Rolling friction μ_r.
    pub rolling_friction: f64,
}

impl PairProps {
    /// Constants for materials `a`, `b` with interaction `i` (E* and G* times its
    /// `modulus_scale`).
    ///
    /// G*: the thesis prints E.12 as 1/G* = (1−ν²)/G + ..., which looks like a copy of E.3;
    /// we use Mindlin's (2−ν)/G form, which EDEM and the Hertz–Mindlin literature use.
    pub fn new(a: &Material, b: &Material, i: &Interaction) -> Self {
        let e_star = 1.0
            / ((1.0 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus
                + (1.0 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus);
        let g_star =
            1.0 / ((2.0 - a.poisson_ratio) / a.shear_modulus() + (2.0 - b.poisson_ratio) / b.shear_modulus());
        PairProps {
            e_star: e_star * i.modulus_scale,
            g_star: g_star * i.modulus_scale,
            beta: damping_beta(i.restitution),
            friction: i.static_friction,
            rolling_friction: i.rolling_friction,
        }
    }
}

/// β of Eq. E.6 from a restitution coefficient (0 for e = 1).
pub fn damping_beta(restitution: f64) -> f64 {
    if restitution >= 1.0 {
        return 0.0;
    }
    let l = libm::log(restitution.max(1e-12));
    l / sqrt(l * l + core::f64::consts::PI * core::f64::consts::PI)
}
