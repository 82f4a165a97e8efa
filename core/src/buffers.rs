//! The buffers a world runs in, and the capacities that size them.

use crate::body::{Clump, Particle};
use crate::bond::Bond;
use crate::contact::{Pair, WallPair};
use crate::gather::{BondLoad, PairLoad};
use crate::geometry::{GeometryBody, ShapeEntry};
use crate::math::Vec3;
use crate::storage::Storage;

/// Capacities of a world, fixed at creation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Capacity {
    /// Particles (clump members included).
    pub particles: usize,
    /// Clumps.
    pub clumps: usize,
    /// Bonds.
    pub bonds: usize,
    /// Particle–particle contact candidates (Verlet pairs, bonded pairs included).
    pub contacts: usize,
    /// Particle–geometry contact candidates.
    pub geometry_contacts: usize,
    /// Geometry bodies.
    pub geometry_bodies: usize,
    /// Shapes (planes, cylinders, triangles).
    pub shapes: usize,
}

impl Capacity {
    /// Hash buckets of the cell grid: the next power of two ≥ 2 × particles (at least 64).
    pub fn cell_buckets(&self) -> usize {
        self.particles.saturating_mul(2).max(64).checked_next_power_of_two().unwrap_or(usize::MAX)
    }

    /// Bytes of the buffers per particle, bond and contact slot, and in total. Saturates at
    /// `usize::MAX` instead of overflowing (a capacity read from a file may be absurd).
    pub fn bytes(&self) -> MemoryReport {
        use core::mem::size_of;
        let per_particle = size_of::<Particle>() + size_of::<Vec3>() + size_of::<u32>() + size_of::<[i32; 3]>() + size_of::<[f64; 2]>();
        let per_bond = size_of::<Bond>() + size_of::<u32>();
        let per_contact = 2 * size_of::<Pair>();
        let per_geometry_contact = 2 * size_of::<WallPair>();
        let gather = self.gather_bytes();
        let cell_buckets = size_of::<u32>().saturating_mul(self.cell_buckets().saturating_add(1));
        let total = [
            gather,
            per_particle.saturating_mul(self.particles),
            cell_buckets,
            size_of::<Clump>().saturating_mul(self.clumps),
            per_bond.saturating_mul(self.bonds),
            per_contact.saturating_mul(self.contacts),
            per_geometry_contact.saturating_mul(self.geometry_contacts),
            size_of::<GeometryBody>().saturating_mul(self.geometry_bodies),
            size_of::<ShapeEntry>().saturating_mul(self.shapes),
        ]
        .iter()
        .fold(0usize, |a, &b| a.saturating_add(b));
        MemoryReport { per_particle, per_bond, per_contact, per_geometry_contact, gather, cell_buckets, total }
    }

    /// Bytes of the buffers of the parallel gather ([`crate::gather`]): what
    /// [`WorldBuffers::with_capacity`] allocates with the feature `parallel`, else 0.
    pub fn gather_bytes(&self) -> usize {
        if !cfg!(feature = "parallel") {
            return 0;
        }
        use core::mem::size_of;
        let rows = (2 * size_of::<u32>()).saturating_mul(self.particles.saturating_add(1));
        rows.saturating_add((size_of::<BondLoad>() + 2 * size_of::<u32>()).saturating_mul(self.bonds))
            .saturating_add((size_of::<PairLoad>() + 2 * size_of::<u32>()).saturating_mul(self.contacts))
    }

    /// Refuse a capacity whose buffers would take more than `budget` bytes, before anything
    /// is allocated: [`Error::CapacityExceeded`] of [`Store::Memory`](crate::error::Store)
    /// naming both figures.
    pub fn check_memory(&self, budget: usize) -> crate::Result<()> {
        let needed = self.bytes().total;
        if needed > budget {
            return Err(crate::Error::CapacityExceeded { store: crate::error::Store::Memory, capacity: budget, needed });
        }
        Ok(())
    }
}

/// Memory of a world's buffers (bytes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryReport {
    /// Per particle slot (state, Verlet reference, grid entry, scratch).
    pub per_particle: usize,
    /// Per bond slot (bond and its sorted-order entry).
    pub per_bond: usize,
    /// Per contact slot (pair and its rebuild scratch).
    pub per_contact: usize,
    /// Per geometry contact slot.
    pub per_geometry_contact: usize,
    /// The parallel gather's per-item loads and adjacency (0 without the feature `parallel`).
    pub gather: usize,
    /// The cell grid's bucket table (≈ 2–4 × 4 B per particle slot).
    pub cell_buckets: usize,
    /// All buffers.
    pub total: usize,
}

/// Every buffer a [`World`](crate::World) uses. With [`Borrowed`](crate::storage::Borrowed)
/// storage these are caller slices (e.g. statics), with [`Owned`](crate::storage::Owned)
/// they are allocated once by [`WorldBuffers::with_capacity`]. The six buffers of the
/// parallel gather may be empty (with_capacity leaves them so without the feature `parallel`).
pub struct WorldBuffers<S: Storage> {
    /// Particles (capacity: particles).
    pub particles: S::Buf<Particle>,
    /// Positions at the last Verlet build (particles).
    pub reference_positions: S::Buf<Vec3>,
    /// Scratch row sums (particles).
    pub particle_scratch: S::Buf<[f64; 2]>,
    /// Cell grid bucket starts (cell_buckets + 1).
    pub cell_starts: S::Buf<u32>,
    /// Cell grid entries (particles).
    pub cell_entries: S::Buf<u32>,
    /// Cell of each particle (particles).
    pub cell_coords: S::Buf<[i32; 3]>,
    /// Clumps.
    pub clumps: S::Buf<Clump>,
    /// Bonds.
    pub bonds: S::Buf<Bond>,
    /// Bond indices sorted by particle pair (bonds).
    pub bond_order: S::Buf<u32>,
    /// Verlet pairs (contacts).
    pub pairs: S::Buf<Pair>,
    /// Rebuild scratch (contacts).
    pub pairs_scratch: S::Buf<Pair>,
    /// Particle–geometry pairs (geometry_contacts).
    pub wall_pairs: S::Buf<WallPair>,
    /// Rebuild scratch (geometry_contacts).
    pub wall_pairs_scratch: S::Buf<WallPair>,
    /// Geometry bodies.
    pub geometry_bodies: S::Buf<GeometryBody>,
    /// Shapes.
    pub shapes: S::Buf<ShapeEntry>,
    /// Loads of each bond for the parallel gather (bonds, or empty: then the step runs on
    /// one thread whatever `WorldConfig::threads` says).
    pub bond_loads: S::Buf<BondLoad>,
    /// Loads of each contact for the parallel gather (contacts, or empty).
    pub pair_loads: S::Buf<PairLoad>,
    /// Row starts of each particle's bonds (particles + 1, or empty).
    pub bond_rows: S::Buf<u32>,
    /// Each particle's bonds in bond order (2 × bonds, or empty).
    pub bond_entries: S::Buf<u32>,
    /// Row starts of each particle's contacts (particles + 1, or empty).
    pub pair_rows: S::Buf<u32>,
    /// Each particle's contacts in pair order (2 × contacts, or empty).
    pub pair_entries: S::Buf<u32>,
}

#[cfg(feature = "alloc")]
impl WorldBuffers<crate::storage::Owned> {
    /// Allocate every buffer once for capacity `c`; aborts the process if the memory is not
    /// there, as `Vec` does. An embedder that must survive that (a library, an FMU) uses
    /// [`Self::try_with_capacity`] behind [`Capacity::check_memory`].
    pub fn with_capacity(c: &Capacity) -> Self {
        Self::try_with_capacity(c).unwrap_or_else(|e| panic!("WorldBuffers::with_capacity: {e}"))
    }

    /// Allocate every buffer once for capacity `c`, by fallible reservation: a refused
    /// allocation is [`Error::CapacityExceeded`](crate::Error) of
    /// [`Store::Memory`](crate::error::Store) (`capacity` 0, `needed` the bytes asked for),
    /// never an abort. (With memory overcommit the kernel may grant more than it can back:
    /// check the total against a budget first.)
    pub fn try_with_capacity(c: &Capacity) -> crate::Result<Self> {
        // The gather buffers only with the feature `parallel`.
        let g = |n: usize| if cfg!(feature = "parallel") { n } else { 0 };
        let twice = |n: usize| n.checked_mul(2).ok_or(crate::Error::CapacityExceeded { store: crate::error::Store::Memory, capacity: 0, needed: usize::MAX });
        Ok(WorldBuffers {
            particles: try_buf(Particle::EMPTY, c.particles)?,
            reference_positions: try_buf(Vec3::zeros(), c.particles)?,
            particle_scratch: try_buf([0.0; 2], c.particles)?,
            cell_starts: try_buf(0u32, c.cell_buckets().saturating_add(1))?,
            cell_entries: try_buf(0u32, c.particles)?,
            cell_coords: try_buf([0i32; 3], c.particles)?,
            clumps: try_buf(Clump::EMPTY, c.clumps)?,
            bonds: try_buf(Bond::EMPTY, c.bonds)?,
            bond_order: try_buf(0u32, c.bonds)?,
            pairs: try_buf(Pair::EMPTY, c.contacts)?,
            pairs_scratch: try_buf(Pair::EMPTY, c.contacts)?,
            wall_pairs: try_buf(WallPair::EMPTY, c.geometry_contacts)?,
            wall_pairs_scratch: try_buf(WallPair::EMPTY, c.geometry_contacts)?,
            geometry_bodies: try_buf(GeometryBody::EMPTY, c.geometry_bodies)?,
            shapes: try_buf(ShapeEntry::EMPTY, c.shapes)?,
            bond_loads: try_buf(BondLoad::EMPTY, g(c.bonds))?,
            pair_loads: try_buf(PairLoad::EMPTY, g(c.contacts))?,
            bond_rows: try_buf(0u32, g(c.particles.saturating_add(1)))?,
            bond_entries: try_buf(0u32, g(twice(c.bonds)?))?,
            pair_rows: try_buf(0u32, g(c.particles.saturating_add(1)))?,
            pair_entries: try_buf(0u32, g(twice(c.contacts)?))?,
        })
    }
}

/// `n` copies of `value` in a boxed slice, or the memory error if the allocator refuses.
#[cfg(feature = "alloc")]
fn try_buf<T: Clone>(value: T, n: usize) -> crate::Result<alloc::boxed::Box<[T]>> {
    let mut v = alloc::vec::Vec::new();
    v.try_reserve_exact(n).map_err(|_| crate::Error::CapacityExceeded {
        store: crate::error::Store::Memory,
        capacity: 0,
        needed: n.saturating_mul(core::mem::size_of::<T>()),
    })?;
    v.resize(n, value);
    Ok(v.into_boxed_slice())
}
