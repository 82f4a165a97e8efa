//! Timoshenko beam bonds (TBBM, thesis Appendix E.2).
//!
//! A bond is a massless cylindrical beam between two particle centres. One step of a bond
//! is: [`kinematics`] (co-rotational local deformation from the two particles' poses) →
//! a [`BondLaw`] (local end loads from the deformation: [`elastic`] or [`plasticity`]) →
//! [`breakage`] (stresses E.37, E.40, E.43 against the bond's drawn strengths). The step
//! runs kinematics and the elastic law on several bonds at once ([`lanes`]).
//!
//! A new constitutive law is a new module implementing [`BondLaw`] plus one variant of
//! [`LawKind`] and its arm in [`respond`]. A law that keeps state between steps (plastic
//! strains, damage) declares how many words of the bond's [`BondHistory`] it uses.

pub mod breakage;
pub mod elastic;
pub mod kinematics;
pub mod lanes;
pub mod plasticity;
pub mod strength;
pub mod viscous;

use crate::math::{Quat, Vec3};
pub use breakage::{BondStresses, FailureMode};
pub use kinematics::LocalDeformation;
pub use plasticity::{PlasticParams, PlasticState};
pub use viscous::ViscousParams;

/// Most bond classes a world holds.
pub const MAX_BOND_CLASSES: usize = 32;

/// Most words of history a bond law may keep per bond (what [`plasticity`] needs).
pub const MAX_HISTORY: usize = 5;

/// Per-bond history of its law, as LAMMPS bond styles declare `nhistory`: the first
/// [`BondLaw::HISTORY_LEN`] words belong to the bond's law, which alone reads and writes
/// them (plasticity keeps its strains there, see [`PlasticState`]); the rest stay zero.
/// Zero at formation.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct BondHistory(pub [f64; MAX_HISTORY]);

impl BondHistory {
    /// No history (a new bond).
    pub const ZERO: BondHistory = BondHistory([0.0; MAX_HISTORY]);
}

/// Constitutive law of a bond class.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LawKind {
    /// Linear elastic Timoshenko beam (the thesis's TBBM).
    Elastic,
    /// Elastic–plastic beam: yield in axial force and uniform bending moment with linear
    /// hardening/softening (SPEC §2.4; off unless a class asks for it).
    Plastic(PlasticParams),
    /// Kelvin–Voigt beam: the elastic beam with a dashpot τ K in parallel ([`viscous`];
    /// a candidate effect of the discrepancy workflow, off unless a class asks for it).
    Viscous(ViscousParams),
}

impl LawKind {
    /// True for a law that reads the deformation rates of [`LocalDeformation`] (the step
    /// fills them only then).
    #[inline]
    pub fn reads_rates(&self) -> bool {
        matches!(self, LawKind::Viscous(_))
    }
}

/// Parameters shared by all bonds of one class (thesis Tables 5.4, 5.5, 7.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondClass {
    /// Bond Young's modulus E_B (Pa).
    pub youngs_modulus: f64,
    /// Bond Poisson's ratio ν_B (-).
    pub poisson_ratio: f64,
    /// Bond radius multiplier Λ (-), r_b = Λ·min(r_A, r_B) (E.17).
    pub radius_multiplier: f64,
    /// Mean tensile strength S_T (Pa); `f64::INFINITY` switches tensile failure off.
    pub tensile_strength: f64,
    /// Mean compressive strength S_C (Pa); `f64::INFINITY` switches it off.
    pub compressive_strength: f64,
    /// Mean shear strength S_S (Pa); `f64::INFINITY` switches it off.
    pub shear_strength: f64,
    /// Coefficients of variation ζ of (tensile, compressive, shear) strength (-) (E.38, E.41, E.44).
    pub strength_cov: [f64; 3],
    /// Non-viscous global damping ι (-) of the bond forces and moments (E.45–E.46).
    pub damping: f64,
    /// Constitutive law.
    pub law: LawKind,
}

impl BondClass {
    /// True when some failure mode has a finite strength (bonds of this class can break).
    #[inline]
    pub fn can_break(&self) -> bool {
        self.tensile_strength.is_finite() || self.compressive_strength.is_finite() || self.shear_strength.is_finite()
    }

    /// An elastic, unbreakable class with modulus `e` (Pa) and Poisson ratio `nu`, Λ = 1,
    /// no damping.
    pub fn elastic(e: f64, nu: f64) -> Self {
        BondClass {
            youngs_modulus: e,
            poisson_ratio: nu,
            radius_multiplier: 1.0,
            tensile_strength: f64::INFINITY,
            compressive_strength: f64::INFINITY,
            shear_strength: f64::INFINITY,
            strength_cov: [0.0; 3],
            damping: 0.0,
            law: LawKind::Elastic,
        }
    }

    /// Check every field; names the first bad one.
    pub fn validate(&self) -> crate::Result<()> {
        use crate::error::check_finite;
        check_finite("bond.youngs_modulus", self.youngs_modulus, true)?;
        check_finite("bond.radius_multiplier", self.radius_multiplier, true)?;
        if !(self.poisson_ratio > -1.0 && self.poisson_ratio < 0.5) {
            return Err(crate::Error::InvalidParameter { name: "bond.poisson_ratio", value: self.poisson_ratio });
        }
        for (name, s) in [
            ("bond.tensile_strength", self.tensile_strength),
            ("bond.compressive_strength", self.compressive_strength),
            ("bond.shear_strength", self.shear_strength),
        ] {
            if s.is_nan() || s <= 0.0 {
                return Err(crate::Error::InvalidParameter { name, value: s });
            }
        }
        for z in self.strength_cov {
            if !z.is_finite() || z < 0.0 {
                return Err(crate::Error::InvalidParameter { name: "bond.strength_cov", value: z });
            }
        }
        if !(self.damping >= 0.0 && self.damping < 1.0) {
            return Err(crate::Error::InvalidParameter { name: "bond.damping", value: self.damping });
        }
        match self.law {
            LawKind::Plastic(p) => p.validate(self.youngs_modulus)?,
            LawKind::Viscous(v) => v.validate()?,
            LawKind::Elastic => {}
        }
        Ok(())
    }
}

/// Section and stiffness constants of one bond (E.22–E.30), fixed at formation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondStiffness {
    /// Bond radius r_b (m).
    pub radius: f64,
    /// Cross-section A_b = π r_b² (m²).
    pub area: f64,
    /// Second moment of area I_b = π r_b⁴ / 4 (m⁴).
    pub inertia: f64,
    /// Rest length L_b (m).
    pub length: f64,
    /// k1 = E A / L (N/m).
    pub k1: f64,
    /// k3 = 6 E I / (L² (1+Φ)) (N/rad); k2 = 2 k3 / L is not needed in the co-rotational form.
    pub k3: f64,
    /// k4 = E I / (L (1+ν)) = G J / L (N·m/rad).
    pub k4: f64,
    /// k5 = E I (4+Φ) / (L (1+Φ)) (N·m/rad).
    pub k5: f64,
    /// k6 = E I (2−Φ) / (L (1+Φ)) (N·m/rad).
    pub k6: f64,
}

impl BondStiffness {
    /// Stiffness of a bond of class `c` between radii `ra`, `rb` at rest length `length`.
    pub fn new(c: &BondClass, ra: f64, rb: f64, length: f64) -> Self {
        let r = c.radius_multiplier * ra.min(rb);
        let pi = core::f64::consts::PI;
        let area = pi * r * r;
        let inertia = pi * r * r * r * r / 4.0;
        let e = c.youngs_modulus;
        let l = length;
        // Timoshenko shear coefficient Φ (E.30); equals 12EI/(κGAL²) with κ = 0.9.
        let phi = 20.0 * r * r * (1.0 + c.poisson_ratio) / (3.0 * l * l);
        BondStiffness {
            radius: r,
            area,
            inertia,
            length: l,
            k1: e * area / l,
            k3: 6.0 * e * inertia / (l * l * (1.0 + phi)),
            k4: e * inertia / (l * (1.0 + c.poisson_ratio)),
            k5: e * inertia * (4.0 + phi) / (l * (1.0 + phi)),
            k6: e * inertia * (2.0 - phi) / (l * (1.0 + phi)),
        }
    }

    /// k2 = 12 E I / (L³ (1+Φ)) (N/m): transverse stiffness (E.23).
    pub fn k2(&self) -> f64 {
        2.0 * self.k3 / self.length
    }

    /// Largest translational and rotational stiffness components (for time-step bounds).
    pub fn max_components(&self) -> (f64, f64, f64, f64) {
        let kt = self.k1.max(self.k2());
        let kr_own = self.k4.max(self.k5);
        let kr_other = self.k4.max(self.k6.abs());
        (kt, self.k3, kr_own, kr_other)
    }
}

/// End loads of a bond in its co-rotated local frame (x along the bond, from A to B).
///
/// These are the forces/moments the particles apply to the beam ends (K·u); the beam
/// applies the opposite to the particles. The force on end A is `-force_b`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LocalLoad {
    /// Force at end B (N): x = axial tension, y/z = shear.
    pub force_b: Vec3,
    /// Moment at end A (N·m): x = torsion, y/z = bending.
    pub moment_a: Vec3,
    /// Moment at end B (N·m).
    pub moment_b: Vec3,
}

impl LocalLoad {
    /// Axial force N (N), tension positive.
    #[inline]
    pub fn axial(&self) -> f64 {
        self.force_b.x
    }
    /// Magnitude of the shear force (N).
    #[inline]
    pub fn shear(&self) -> f64 {
        libm::sqrt(self.force_b.y * self.force_b.y + self.force_b.z * self.force_b.z)
    }
}

/// What a bond law returns for one evaluation.
#[derive(Clone, Copy, Debug, Default)]
pub struct LawResponse {
    /// Local end loads.
    pub load: LocalLoad,
    /// Elastic strain energy stored in the bond (J).
    pub strain_energy: f64,
    /// Energy dissipated by plastic flow in this evaluation (J).
    pub plastic_work: f64,
}

/// A constitutive bond law: local end loads from the local deformation.
pub trait BondLaw {
    /// Words of [`BondHistory`] the law keeps (≤ [`MAX_HISTORY`]: [`respond`] refuses to
    /// compile for a law that asks for more); 0 for a law without state.
    const HISTORY_LEN: usize;

    /// Loads for deformation `def` of a bond with constants `k`; may update the first
    /// `HISTORY_LEN` words of `history` — called exactly once per bond per step.
    fn respond(&self, k: &BondStiffness, def: &LocalDeformation, history: &mut BondHistory) -> LawResponse;
}

/// State of a bond.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BondStatus {
    /// Carrying load.
    Intact,
    /// Broken for good in the given mode; the pair now touches by Hertz–Mindlin.
    Broken(FailureMode),
}

/// One bond.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bond {
    /// Particle at end A.
    pub a: u32,
    /// Particle at end B.
    pub b: u32,
    /// Bond class.
    pub class: u16,
    /// Intact or broken.
    pub status: BondStatus,
    /// Bond frame at formation in A's body frame (x along the bond).
    pub frame_in_a: Quat,
    /// Bond frame at formation in B's body frame.
    pub frame_in_b: Quat,
    /// Section and stiffness constants.
    pub stiffness: BondStiffness,
    /// Strengths drawn once at formation: (tensile, compressive, shear) (Pa).
    pub strength: [f64; 3],
    /// History of the class's law (all zero for elastic bonds).
    pub history: BondHistory,
    /// Loads of the last evaluation (local frame).
    pub load: LocalLoad,
    /// Step at which it broke (or u64::MAX).
    pub broken_at_step: u64,
}

impl Bond {
    /// An unused slot.
    pub const EMPTY: Bond = Bond {
        a: 0,
        b: 0,
        class: 0,
        status: BondStatus::Intact,
        frame_in_a: Quat::new_unchecked(nalgebra::Quaternion::new(1.0, 0.0, 0.0, 0.0)),
        frame_in_b: Quat::new_unchecked(nalgebra::Quaternion::new(1.0, 0.0, 0.0, 0.0)),
        stiffness: BondStiffness { radius: 0.0, area: 0.0, inertia: 0.0, length: 0.0, k1: 0.0, k3: 0.0, k4: 0.0, k5: 0.0, k6: 0.0 },
        strength: [0.0; 3],
        history: BondHistory::ZERO,
        load: LocalLoad { force_b: Vec3::new(0.0, 0.0, 0.0), moment_a: Vec3::new(0.0, 0.0, 0.0), moment_b: Vec3::new(0.0, 0.0, 0.0) },
        broken_at_step: u64::MAX,
    };

    /// True while the bond carries load.
    #[inline]
    pub fn is_intact(&self) -> bool {
        matches!(self.status, BondStatus::Intact)
    }

    /// Stresses (E.37, E.40, E.43) of the last evaluation's loads.
    #[inline]
    pub fn stresses(&self) -> BondStresses {
        breakage::stresses(&self.stiffness, &self.load)
    }

    /// Sort key of the particle pair (smaller index in the high half).
    #[inline]
    pub fn key(&self) -> u64 {
        pair_key(self.a, self.b)
    }
}

/// Order-independent key of a particle pair.
#[inline]
pub fn pair_key(a: u32, b: u32) -> u64 {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    ((lo as u64) << 32) | hi as u64
}

/// Evaluate the law of `class` (static dispatch over [`LawKind`]: one arm per law).
#[inline]
pub fn respond(class: &BondClass, k: &BondStiffness, def: &LocalDeformation, history: &mut BondHistory) -> LawResponse {
    match &class.law {
        LawKind::Elastic => respond_with(&elastic::Elastic, k, def, history),
        LawKind::Plastic(p) => respond_with(p, k, def, history),
        LawKind::Viscous(v) => respond_with(v, k, def, history),
    }
}

/// `law.respond`, refusing at compile time a law that keeps more history than a bond holds.
#[inline(always)]
fn respond_with<L: BondLaw>(law: &L, k: &BondStiffness, def: &LocalDeformation, history: &mut BondHistory) -> LawResponse {
    const { assert!(L::HISTORY_LEN <= MAX_HISTORY, "a bond law keeps more history than BondHistory holds (raise MAX_HISTORY)") };
    law.respond(k, def, history)
}
