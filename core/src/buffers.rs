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
        (2 * self.particles).max(64).next_power_of_two()
    }

    /// Bytes of the buffers per particle, bond and contact slot, and in total.
    pub fn bytes(&self) -> MemoryReport {
        use core::mem::size_of;
        let per_particle = size_of::<Particle>() + size_of::<Vec3>() + size_of::<u32>() + size_of::<[i32; 3]>() + size_of::<[f64; 2]>();
        let per_bond = size_of::<Bond>() + size_of::<u32>();
        let per_contact = 2 * size_of::<Pair>();
        let per_geometry_contact = 2 * size_of::<WallPair>();
        let gather = self.gather_bytes();
        let cell_buckets = size_of::<u32>() * (self.cell_buckets() + 1);
        let total = gather
            + per_particle * self.particles
            + cell_buckets
            + size_of::<Clump>() * self.clumps
            + per_bond * self.bonds
            + per_contact * self.contacts
            + per_geometry_contact * self.geometry_contacts
            + size_of::<GeometryBody>() * self.geometry_bodies
            + size_of::<ShapeEntry>() * self.shapes;
        MemoryReport { per_particle, per_bond, per_contact, per_geometry_contact, gather, cell_buckets, total }
    }

    /// Bytes of the buffers of the parallel gather ([`crate::gather`]): what
    /// [`WorldBuffers::with_capacity`] allocates with the feature `parallel`, else 0.
    pub fn gather_bytes(&self) -> usize {
        if !cfg!(feature = "parallel") {
            return 0;
        }
        use core::mem::size_of;
        let rows = 2 * size_of::<u32>() * (self.particles + 1);
        rows + (size_of::<BondLoad>() + 2 * size_of::<u32>()) * self.bonds + (size_of::<PairLoad>() + 2 * size_of::<u32>()) * self.contacts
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
    /// Allocate every buffer once for capacity `c`.
    pub fn with_capacity(c: &Capacity) -> Self {
        use alloc::vec;
        // The gather buffers only with the feature `parallel`.
        let g = |n: usize| if cfg!(feature = "parallel") { n } else { 0 };
        WorldBuffers {
            particles: vec![Particle::EMPTY; c.particles].into_boxed_slice(),
            reference_positions: vec![Vec3::zeros(); c.particles].into_boxed_slice(),
            particle_scratch: vec![[0.0; 2]; c.particles].into_boxed_slice(),
            cell_starts: vec![0u32; c.cell_buckets() + 1].into_boxed_slice(),
            cell_entries: vec![0u32; c.particles].into_boxed_slice(),
            cell_coords: vec![[0i32; 3]; c.particles].into_boxed_slice(),
            clumps: vec![Clump::EMPTY; c.clumps].into_boxed_slice(),
            bonds: vec![Bond::EMPTY; c.bonds].into_boxed_slice(),
            bond_order: vec![0u32; c.bonds].into_boxed_slice(),
            pairs: vec![Pair::EMPTY; c.contacts].into_boxed_slice(),
            pairs_scratch: vec![Pair::EMPTY; c.contacts].into_boxed_slice(),
            wall_pairs: vec![WallPair::EMPTY; c.geometry_contacts].into_boxed_slice(),
            wall_pairs_scratch: vec![WallPair::EMPTY; c.geometry_contacts].into_boxed_slice(),
            geometry_bodies: vec![GeometryBody::EMPTY; c.geometry_bodies].into_boxed_slice(),
            shapes: vec![ShapeEntry::EMPTY; c.shapes].into_boxed_slice(),
            bond_loads: vec![BondLoad::EMPTY; g(c.bonds)].into_boxed_slice(),
            pair_loads: vec![PairLoad::EMPTY; g(c.contacts)].into_boxed_slice(),
            bond_rows: vec![0u32; g(c.particles + 1)].into_boxed_slice(),
            bond_entries: vec![0u32; g(2 * c.bonds)].into_boxed_slice(),
            pair_rows: vec![0u32; g(c.particles + 1)].into_boxed_slice(),
            pair_entries: vec![0u32; g(2 * c.contacts)].into_boxed_slice(),
        }
    }
}
