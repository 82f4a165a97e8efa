//! # maizedem-core
//!
//! An embeddable, `no_std`, allocation-free discrete element stepper for fibrous crops:
//! spheres and rigid multi-sphere clumps, joined by Timoshenko beam bonds (TBBM) with
//! stochastic breakage, touching through Hertz–Mindlin contacts, against moving analytic
//! and mesh geometry. Built from Á. Kovács, *Modelling of maize plant by the discrete
//! element method* (PhD thesis, BME 2019), Appendix E.
//!
//! Units are SI throughout (m, kg, s, N, Pa, rad); f64 everywhere.
//!
//! The step pipeline is described in [`world`]; ARCHITECTURE.md maps the modules.
//!
//! Features: `alloc` (owned buffers allocated once: [`WorldBuffers::with_capacity`]),
//! `std` (adds VTK output in [`vtk`]), `parallel` (std; the step on
//! [`WorldConfig::threads`] threads, bit-identical for any count: see [`gather`]).
#![no_std]
#![warn(missing_docs)]

#[cfg(feature = "alloc")]
extern crate alloc;
#[cfg(feature = "std")]
extern crate std;

pub mod body;
pub mod bond;
pub mod buffers;
pub mod checksum;
pub mod contact;
pub mod detect;
pub mod diagnostics;
pub mod error;
pub mod gather;
pub mod geometry;
pub mod integrate;
pub mod material;
pub mod math;
pub mod state;
pub mod storage;
#[cfg(test)]
mod test_rng;
pub mod timestep;
#[cfg(feature = "std")]
pub mod vtk;
pub mod world;

pub use body::{Clump, ClumpMass, Motion, Particle, SphereDesc, NONE};
pub use bond::strength::StrengthDistribution;
pub use bond::{Bond, BondClass, BondHistory, BondStatus, FailureMode, LawKind, PlasticParams, PlasticState, ViscousParams};
pub use buffers::{Capacity, MemoryReport, WorldBuffers};
pub use contact::{ClumpRestitution, LawKind as ContactLawKind, MeshContacts};
pub use diagnostics::Diagnostics;
pub use error::{Error, Result, Store, TimeStepCriterion};
pub use geometry::{GeometryBody, Shape};
pub use integrate::Integrator;
pub use material::{Interaction, Material};
pub use math::{Quat, Vec3};
pub use storage::{Borrowed, Storage};
#[cfg(feature = "alloc")]
pub use storage::Owned;
pub use world::{StabilityLimit, World, WorldConfig};

/// Library version.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
