//! Non-bonded contacts: particle–particle and particle–geometry.
//!
//! A contact law turns the geometry of one contact (normal, overlap, relative velocities)
//! and its history into forces and torques. [`hertz_mindlin`] is the thesis's law (E.1–E.14
//! with rolling friction). The world picks one by [`LawKind`] (`WorldConfig::contact_law`)
//! and calls it only through [`evaluate`], [`normal_stiffness`] and [`normal_spring_force`]
//! (static dispatch, as bonds through `bond::LawKind` and `bond::respond`). Another law is
//! a new module implementing [`ContactLaw`], one variant of [`LawKind`] and its arm in
//! `with_law!` below.

pub mod hertz_mindlin;

use crate::material::PairProps;
use crate::math::Vec3;

/// A particle–particle contact candidate of the Verlet list, with its history. Pairs held
/// by an intact bond are not in the list (a bond breaking triggers a rebuild).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair {
    /// First particle (i < j).
    pub i: u32,
    /// Second particle.
    pub j: u32,
    /// Stored tangential displacement (m), world frame (Mindlin history).
    pub tangential: Vec3,
    /// In contact at the last evaluation.
    pub touching: bool,
}

impl Pair {
    /// An unused slot.
    pub const EMPTY: Pair = Pair { i: 0, j: 0, tangential: Vec3::new(0.0, 0.0, 0.0), touching: false };
    /// Sort key.
    #[inline]
    pub fn key(&self) -> u64 {
        ((self.i as u64) << 32) | self.j as u64
    }
}

/// A particle–shape contact candidate, with its history.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallPair {
    /// Particle.
    pub particle: u32,
    /// Shape index.
    pub shape: u32,
    /// Stored tangential displacement (m), world frame.
    pub tangential: Vec3,
    /// In contact at the last evaluation.
    pub touching: bool,
}

impl WallPair {
    /// An unused slot.
    pub const EMPTY: WallPair = WallPair { particle: 0, shape: 0, tangential: Vec3::new(0.0, 0.0, 0.0), touching: false };
    /// Sort key.
    #[inline]
    pub fn key(&self) -> u64 {
        ((self.particle as u64) << 32) | self.shape as u64
    }
}

/// Geometry and kinematics of one contact, as the law sees it.
#[derive(Clone, Copy, Debug)]
pub struct ContactInput {
    /// Unit normal, pointing from the other body towards body i.
    pub normal: Vec3,
    /// Overlap δ_n > 0 (m).
    pub overlap: f64,
    /// Velocity of i minus velocity of the other body at the contact point (m/s).
    pub relative_velocity: Vec3,
    /// Angular velocity of i minus that of the other body (rad/s).
    pub relative_angular_velocity: Vec3,
    /// Equivalent radius r* (m), Eq. E.4 (the particle radius against geometry).
    pub radius: f64,
    /// Equivalent mass m* (kg), Eq. E.8 (the particle's against geometry).
    pub mass: f64,
    /// Equivalent rotational inertia for limiting the rolling torque (kg·m²).
    pub inertia: f64,
    /// Lever arm from i's centre to the contact point (m).
    pub lever_i: f64,
    /// Lever arm from the other centre to the contact point (m) (0 for geometry).
    pub lever_j: f64,
    /// Time step (s).
    pub dt: f64,
    /// With body restitution (`ClumpRestitution::Body`), the local force–overlap exponent of
    /// the clump this contact belongs to (`Clump::contact_exponent`): the law sets its normal
    /// dashpot so that the clump as one body rebounds with e. None: the contact's own law.
    pub body_exponent: Option<f64>,
}

/// How the contacts of a rigid clump damp its impacts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ClumpRestitution {
    /// Every member contact is damped as a lone sphere's (E.5–E.6, as EDEM): a clump whose
    /// members engage one after another (summed force rising faster than δ^1.5) rebounds
    /// below e.
    #[default]
    Spheres,
    /// The restitution is the clump's, as one body: each member's normal dashpot is set for
    /// the local exponent of the clump's summed force–overlap curve, so a clump rebounds with
    /// e however many of its spheres engage (ours, not the thesis's model).
    Body,
}

/// How a sphere's contacts with the triangles of one geometry body count.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MeshContacts {
    /// One touch is one contact: a triangle contact whose closest point lies on a triangle
    /// of the same body that the sphere overlaps more deeply (a shared edge or vertex) is
    /// dropped, so a split flat face pushes like a plane.
    #[default]
    Merged,
    /// Every overlapping triangle is a contact of its own: up to twice the force on a shared
    /// edge, more at a shared vertex. What the engine did before 2026-12-19; kept for the
    /// parameter sets fitted with it.
    PerTriangle,
}

/// What a contact law returns.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactOutput {
    /// Force on body i at the contact point (N); the other body gets the opposite.
    pub force: Vec3,
    /// Normal part of the force (N), spring + dashpot (may be slightly negative at the end of a damped rebound).
    pub normal_force: f64,
    /// Rolling-resistance torque on i (N·m).
    pub rolling_torque_i: Vec3,
    /// Rolling-resistance torque on the other body (N·m).
    pub rolling_torque_j: Vec3,
    /// Elastic energy stored in the contact (J).
    pub elastic_energy: f64,
    /// Power dissipated (W): damping, sliding and rolling friction.
    pub dissipation: f64,
}

/// A non-bonded contact law.
pub trait ContactLaw {
    /// Forces for contact `c` with material-pair constants `p`; updates the stored
    /// tangential displacement `tangential`.
    fn evaluate(&self, p: &PairProps, c: &ContactInput, tangential: &mut Vec3) -> ContactOutput;

    /// Normal stiffness dF_n/dδ_n (N/m) at overlap `overlap` and equivalent radius `radius`:
    /// the world shares a clump's mass among its contacts by it.
    fn normal_stiffness(&self, p: &PairProps, radius: f64, overlap: f64) -> f64;

    /// Normal spring force (N) at overlap `overlap` and equivalent radius `radius`: with the
    /// stiffness it gives a clump's force–overlap exponent (`Clump::contact_exponent`).
    fn normal_spring_force(&self, p: &PairProps, radius: f64, overlap: f64) -> f64;
}

/// Contact law of a world (static dispatch over the laws, as `bond::LawKind` for bonds); a
/// law with parameters carries them in its variant.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum LawKind {
    /// Hertz–Mindlin no-slip with EDEM type A rolling friction ([`hertz_mindlin`]).
    #[default]
    HertzMindlin,
}

/// `$call` with `$law` bound to the law of `$kind`: the one list of contact laws, read by
/// every dispatch function below (a new law adds its arm here).
macro_rules! with_law {
    ($kind:expr, $law:ident => $call:expr) => {
        match $kind {
            LawKind::HertzMindlin => {
                let $law = hertz_mindlin::HertzMindlin;
                $call
            }
        }
    };
}

/// [`ContactLaw::evaluate`] of the law `kind`.
#[inline]
pub fn evaluate(kind: LawKind, p: &PairProps, c: &ContactInput, tangential: &mut Vec3) -> ContactOutput {
    with_law!(kind, law => law.evaluate(p, c, tangential))
}

/// [`ContactLaw::normal_stiffness`] of the law `kind`.
#[inline]
pub fn normal_stiffness(kind: LawKind, p: &PairProps, radius: f64, overlap: f64) -> f64 {
    with_law!(kind, law => law.normal_stiffness(p, radius, overlap))
}

/// [`ContactLaw::normal_spring_force`] of the law `kind`.
#[inline]
pub fn normal_spring_force(kind: LawKind, p: &PairProps, radius: f64, overlap: f64) -> f64 {
    with_law!(kind, law => law.normal_spring_force(p, radius, overlap))
}
