//! Elastic–plastic beam bond (SPEC §2.4: the effect the thesis names as missing, 7.3).
//!
//! The elastic Timoshenko beam of [`elastic`](super::elastic) with two plastic strains kept
//! per bond: a plastic elongation e_p (axial) and a plastic relative end rotation φ_p
//! (bending, in the local y–z plane). Yield is checked on the axial force
//! N = k1 (ΔL − e_p) against N_y = σ_y A_b and on the uniform bending moment
//! M = (E I / L) (φ − φ_p), φ = θ_B⊥ − θ_A⊥, against the first-fibre yield moment
//! M_y = σ_y I_b / r_b. Hardening is linear and isotropic with plastic modulus H (Pa):
//! the yield level grows by H·A/L per metre (axial) and H·I/L per radian (bending) of
//! accumulated plastic flow; H < 0 softens (down to zero strength: a hinge). The return
//! mapping is the exact closed form for linear hardening, so loading past yield follows
//! the elastic slope k, then the elastic–plastic slope k·h/(k+h), and unloading follows k
//! back to the residual φ_p.

use super::elastic::{beam_loads, strain_energy};
use super::{BondHistory, BondLaw, BondStiffness, LawResponse, LocalDeformation};
use crate::math::Vec3;

/// Parameters of the elastic–plastic law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlasticParams {
    /// Yield stress σ_y (Pa).
    pub yield_stress: f64,
    /// Plastic hardening modulus H (Pa); negative for softening (H > −E_B).
    pub hardening_modulus: f64,
    /// Plastic flow in the axial force.
    pub axial: bool,
    /// Plastic flow in the bending moment.
    pub bending: bool,
}

impl PlasticParams {
    /// Check the parameters against the class's Young's modulus `e` (Pa).
    pub fn validate(&self, e: f64) -> crate::Result<()> {
        crate::error::check_finite("plastic.yield_stress", self.yield_stress, true)?;
        if !self.hardening_modulus.is_finite() || self.hardening_modulus <= -e {
            return Err(crate::Error::InvalidParameter { name: "plastic.hardening_modulus", value: self.hardening_modulus });
        }
        Ok(())
    }
}

/// Plastic state kept per bond: the law's view of the bond's [`BondHistory`], whose words
/// are [e_p, φ_p,y, φ_p,z, accumulated elongation, accumulated rotation].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PlasticState {
    /// Plastic elongation e_p (m).
    pub elongation: f64,
    /// Plastic relative rotation φ_p about local (y, z) (rad).
    pub rotation: [f64; 2],
    /// Accumulated axial plastic flow (m).
    pub accumulated_elongation: f64,
    /// Accumulated plastic rotation (rad).
    pub accumulated_rotation: f64,
}

impl PlasticState {
    /// No plastic strain.
    pub const ZERO: PlasticState =
        PlasticState { elongation: 0.0, rotation: [0.0; 2], accumulated_elongation: 0.0, accumulated_rotation: 0.0 };
}

impl From<&BondHistory> for PlasticState {
    fn from(h: &BondHistory) -> Self {
        let [elongation, ry, rz, accumulated_elongation, accumulated_rotation] = h.0;
        PlasticState { elongation, rotation: [ry, rz], accumulated_elongation, accumulated_rotation }
    }
}

impl From<PlasticState> for BondHistory {
    fn from(s: PlasticState) -> Self {
        BondHistory([s.elongation, s.rotation[0], s.rotation[1], s.accumulated_elongation, s.accumulated_rotation])
    }
}

/// One radial return for linear isotropic hardening: trial load magnitude `trial`,
/// elastic stiffness `k`, yield level `y0 + h·acc` (≥ 0). Returns the plastic increment
/// Δλ ≥ 0 and the work done in it.
#[inline]
fn radial_return(trial: f64, k: f64, y0: f64, h: f64, acc: f64) -> (f64, f64) {
    let level = (y0 + h * acc).max(0.0);
    let f = trial - level;
    if f <= 0.0 {
        return (0.0, 0.0);
    }
    // Softening below zero strength: flow at zero level (perfect hinge).
    let h_eff = if y0 + h * acc <= 0.0 { 0.0 } else { h };
    let dl = f / (k + h_eff);
    let end_level = (level + h_eff * dl).max(0.0);
    (dl, 0.5 * (level + end_level) * dl)
}

impl BondLaw for PlasticParams {
    const HISTORY_LEN: usize = 5;

    fn respond(&self, k: &BondStiffness, def: &LocalDeformation, history: &mut BondHistory) -> LawResponse {
        let mut state = PlasticState::from(&*history);
        let mut work = 0.0;
        if self.axial {
            let trial = k.k1 * (def.elongation - state.elongation);
            let h = self.hardening_modulus * k.area / k.length;
            let (dl, w) = radial_return(libm::fabs(trial), k.k1, self.yield_stress * k.area, h, state.accumulated_elongation);
            if dl > 0.0 {
                state.elongation += dl * libm::copysign(1.0, trial);
                state.accumulated_elongation += dl;
                work += w;
            }
        }
        if self.bending {
            let kb = 0.5 * (k.k5 - k.k6); // = E I / L, the uniform-bending stiffness
            let phi_y = def.rotation_b.y - def.rotation_a.y - state.rotation[0];
            let phi_z = def.rotation_b.z - def.rotation_a.z - state.rotation[1];
            let mag = libm::hypot(phi_y, phi_z);
            let h = self.hardening_modulus * k.inertia / k.length;
            let (dl, w) = radial_return(kb * mag, kb, self.yield_stress * k.inertia / k.radius, h, state.accumulated_rotation);
            if dl > 0.0 {
                state.rotation[0] += dl * phi_y / mag;
                state.rotation[1] += dl * phi_z / mag;
                state.accumulated_rotation += dl;
                work += w;
            }
        }
        let half = Vec3::new(0.0, 0.5 * state.rotation[0], 0.5 * state.rotation[1]);
        let ta = def.rotation_a + half;
        let tb = def.rotation_b - half;
        let dl = def.elongation - state.elongation;
        let load = beam_loads(k, dl, &ta, &tb);
        *history = state.into();
        LawResponse { strain_energy: strain_energy(&load, dl, &ta, &tb), load, plastic_work: work }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plastic_state_is_the_bond_history_word_for_word() {
        let s = PlasticState { elongation: 1.0, rotation: [2.0, 3.0], accumulated_elongation: 4.0, accumulated_rotation: 5.0 };
        let h = BondHistory::from(s);
        assert_eq!(h.0, [1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(PlasticState::from(&h), s);
        assert_eq!(PlasticState::from(&BondHistory::ZERO), PlasticState::ZERO);
        assert_eq!(<PlasticParams as BondLaw>::HISTORY_LEN, super::super::MAX_HISTORY);
    }
}
