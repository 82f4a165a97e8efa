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
            Error::InvalidParameter { name, value } => {
                write!(f, "invalid parameter {name} = {value}")
            }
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
