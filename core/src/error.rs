//! Typed errors of the core. Nothing in the stepper panics on bad input; every fallible
//! call returns one of these, and the world is left as it was before the call.

use core::fmt;

/// Which fixed-capacity store ran out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Store {
    /// Particles (spheres, including clump members).
    Particles,
    /// Rigid clumps.
    Clumps,
    /// Bonds.
    Bonds,
    /// Particle–particle contact candidates (the Verlet pair list).
    Contacts,
    /// Particle–geometry contact candidates.
    GeometryContacts,
    /// Geometry bodies.
    GeometryBodies,
    /// Geometry shapes (planes, cylinders, triangles).
    Shapes,
    /// Materials table.
    Materials,
    /// Particle types table.
    ParticleTypes,
    /// Bond classes table.
    BondClasses,
    /// A state snapshot buffer.
    State,
    /// Bytes of a world's buffers, against a memory budget (`capacity` 0: the allocator
    /// refused them).
    Memory,
}

/// Errors returned by the core.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Error {
    /// A fixed-capacity store is full. `needed` is how many entries the operation required.
    CapacityExceeded {
        /// Which store.
        store: Store,
        /// Its capacity.
        capacity: usize,
        /// Entries the operation needed (at least capacity + 1).
        needed: usize,
    },
    /// The time step is above the stability limit.
    UnstableTimeStep {
        /// Requested step (s).
        dt: f64,
        /// Largest stable step found (s).
        limit: f64,
        /// Which criterion set the limit.
        criterion: TimeStepCriterion,
    },
    /// A parameter is NaN, infinite where a finite value is needed, or out of its range.
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Offending value.
        value: f64,
    },
    /// An index does not refer to an existing item.
    InvalidIndex {
        /// What kind of item.
        store: Store,
        /// The index passed.
        index: usize,
    },
    /// The simulation state became non-finite (a blow-up); the step was not committed.
    NonFiniteState {
        /// Particle where it was first seen.
        particle: usize,
    },
    /// Buffers given at creation are inconsistent (e.g. a scratch buffer shorter than its partner).
    BufferMismatch {
        /// Which buffer.
        what: &'static str,
    },
}

/// Which stability criterion limits the time step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeStepCriterion {
    /// Rayleigh wave time of the smallest particle (Eq. 2.5).
    Rayleigh,
    /// Largest eigenfrequency of the bonded network (block-Gershgorin bound).
    BondStiffness,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::CapacityExceeded { store: Store::Memory, capacity: 0, needed } => {
                write!(f, "out of memory: the allocator refused {needed} bytes ({:.3} GB) for the world's buffers", *needed as f64 * 1e-9)
            }
            Error::CapacityExceeded { store: Store::Memory, capacity, needed } => write!(
                f,
                "memory budget exceeded: the world's buffers need {needed} bytes ({:.3} GB) but the budget is {capacity} bytes ({:.3} GB)",
                *needed as f64 * 1e-9,
                *capacity as f64 * 1e-9
            ),
            Error::CapacityExceeded { store, capacity, needed } => write!(
                f,
                "capacity exceeded: {store:?} needs {needed} entries but capacity is {capacity}"
            ),
            Error::UnstableTimeStep { dt, limit, criterion } => write!(
                f,
                "time step {dt:e} s is above the stability limit {limit:e} s ({criterion:?})"
            ),
            Error::InvalidParameter { name, value } => match allowed_range(name) {
                Some(range) => write!(f, "invalid parameter {name} = {value}: it must be {range}"),
                None => write!(f, "invalid parameter {name} = {value}"),
            },
            Error::InvalidIndex { store, index } => write!(f, "no {store:?} entry with index {index}"),
            Error::NonFiniteState { particle } => {
                write!(f, "state became non-finite at particle {particle}; step not committed")
            }
            Error::BufferMismatch { what } => write!(f, "inconsistent buffer: {what}"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for Error {}

/// What the parameter `name` of an [`Error::InvalidParameter`] must be: the one table of the
/// ranges the core's checks apply, for the error's message (`core/tests/errors.rs` checks
/// that every name the core uses is listed).
pub fn allowed_range(name: &str) -> Option<&'static str> {
    Some(match name {
        "material.youngs_modulus" | "bond.youngs_modulus" => "finite and > 0 (Pa)",
        "bond_kernel" => "a kernel this CPU runs (0 portable, 1 SSE2, 2 AVX: Kernel::supported)",
        "material.density" | "clump.density" => "finite and > 0 (kg/m³)",
        "material.poisson_ratio" | "bond.poisson_ratio" => "in (−1, 0.5)",
        "interaction.restitution" => "in (0, 1]",
        "interaction.static_friction" | "interaction.rolling_friction" => "finite and ≥ 0",
        "interaction.modulus_scale" => "finite and > 0",
        "sphere.radius" | "clump.radius" => "finite and > 0 (m)",
        "clump.mass" => "finite and > 0 (kg)",
        "clump.members" => "at least one member sphere, with one radius per centre",
        "sphere.state" | "clump.centre" | "clump.velocity" | "geometry.state" | "geometry.position" | "geometry.velocity" | "gravity"
        | "external_load" | "kinematics" => "finite in every component",
        "sphere.motion" | "clump.motion" => "a motion a free or held particle can have (a clump member moves with its clump)",
        "kinematics.clump_member" => "a particle that is not a clump member (prescribe the clump)",
        "kinematics.fixed_velocity" | "clump.fixed_velocity" => "zero for a Fixed particle or clump (use Prescribed to move it)",
        "motion" => "an index of a particle or clump whose motion can be set",
        "bond.pair" => "two different existing particles",
        "bond.duplicate" => "a pair without a bond yet",
        "bond.radius_multiplier" | "bond.contact_radius_multiplier" => "finite and > 0",
        "bond.tensile_strength" | "bond.compressive_strength" | "bond.shear_strength" => "> 0 (Pa; inf switches the failure mode off)",
        "bond.strength_cov" => "finite and ≥ 0",
        "bond.damping" => "in [0, 1)",
        "plastic.yield_stress" => "finite and > 0 (Pa)",
        "viscous.time_constant" => "finite and ≥ 0 (s)",
        "plastic.hardening_modulus" => "finite and > −E_B, the bond's Young's modulus (Pa)",
        "shape" => "finite, with a nonzero normal or axis, radius and half-length > 0, or a triangle of nonzero area",
        "density_scale" => "finite and ≥ 1",
        "skin" => "finite and ≥ 0 (m)",
        "dt" | "communication_step" => "finite and > 0 (s)",
        "substeps" => "at most 1e12 sub-steps per communication step (a longer step or a shorter dt)",
        "threads" => "a number of threads the system can start",
        _ => return None,
    })
}

/// Result alias of the core.
pub type Result<T> = core::result::Result<T, Error>;

/// Check that `value` is finite (and, if `positive`, > 0); name it in the error.
#[inline]
pub(crate) fn check_finite(name: &'static str, value: f64, positive: bool) -> Result<f64> {
    if !value.is_finite() || (positive && value <= 0.0) {
        return Err(Error::InvalidParameter { name, value });
    }
    Ok(value)
}
