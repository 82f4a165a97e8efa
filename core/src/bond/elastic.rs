//! Linear elastic Timoshenko beam (E.21–E.30) in the co-rotated frame.
//!
//! In that frame the transverse end displacements are zero (the x-axis is the chord), so
//! K·u of E.21 reduces to the terms below, with u = (0, θ_A, (ΔL,0,0), θ_B). The printed
//! E.21 has a sign slip in row 8, column 6 (+k3); the symmetric Timoshenko matrix has −k3,
//! which is what force balance F_A + F_B = 0 requires and what is used here.

use super::{BondHistory, BondLaw, BondStiffness, LawResponse, LocalDeformation, LocalLoad};
use crate::math::Vec3;

/// The elastic TBBM law.
pub struct Elastic;

/// K·u for end rotations `ta`, `tb` and elongation `dl` (the loads on the beam ends);
/// [`super::lanes`] repeats it lane-wise.
#[inline]
pub fn beam_loads(k: &BondStiffness, dl: f64, ta: &Vec3, tb: &Vec3) -> LocalLoad {
    let sy = ta.y + tb.y;
    let sz = ta.z + tb.z;
    LocalLoad {
        force_b: Vec3::new(k.k1 * dl, -k.k3 * sz, k.k3 * sy),
        moment_a: Vec3::new(k.k4 * (ta.x - tb.x), k.k5 * ta.y + k.k6 * tb.y, k.k5 * ta.z + k.k6 * tb.z),
        moment_b: Vec3::new(k.k4 * (tb.x - ta.x), k.k6 * ta.y + k.k5 * tb.y, k.k6 * ta.z + k.k5 * tb.z),
    }
}

/// Strain energy ½ uᵀKu of loads `l` at deformation (dl, ta, tb) (J).
#[inline]
pub fn strain_energy(l: &LocalLoad, dl: f64, ta: &Vec3, tb: &Vec3) -> f64 {
    0.5 * (l.force_b.x * dl + l.moment_a.dot(ta) + l.moment_b.dot(tb))
}

impl BondLaw for Elastic {
    const HISTORY_LEN: usize = 0;

    #[inline]
    fn respond(&self, k: &BondStiffness, def: &LocalDeformation, _history: &mut BondHistory) -> LawResponse {
        let load = beam_loads(k, def.elongation, &def.rotation_a, &def.rotation_b);
        LawResponse {
            strain_energy: strain_energy(&load, def.elongation, &def.rotation_a, &def.rotation_b),
            load,
            plastic_work: 0.0,
        }
    }
}
