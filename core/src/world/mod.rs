//! The world: bodies, bonds, geometry and the step pipeline.
//!
//! - here: [`World`], [`WorldConfig`], [`World::new`] and the queries;
//! - `build.rs`: the set-up API (materials, bond classes, spheres, clumps, bonds, geometry)
//!   and the setters that drive a world between steps;
//! - `step.rs`: [`World::step`] and its stages;
//! - `snapshot.rs`: [`World::save_state`], [`World::load_state`], [`World::state_hash`].
//!
//! One [`World::step`] runs these stages, in this order:
//!
//! 1. **detect** — rebuild the Verlet lists if something moved more than the skin allows;
//! 2. **bond forces** — co-rotational deformation → bond law → end loads, stresses, E.45–E.46 damping;
//! 3. **contact forces** — the contact law (Hertz–Mindlin) between particles, then against geometry;
//! 4. **integrate** — clumps gather member forces; particles, clumps and geometry advance;
//! 5. **update bonds** — bonds whose stress reached their strength break, for good;
//! 6. **diagnostics** — energies, counts.
//!
//! Nothing allocates; every error leaves the world as it was before the call (stage 1
//! fails before anything moves; the stability check runs before stage 1).

mod build;
#[cfg(feature = "parallel")]
mod parallel;
mod snapshot;
mod step;

use heapless::Vec as HVec;

use crate::body::{Clump, Particle};
use crate::bond::lanes::Kernel;
use crate::bond::{self, Bond, BondClass, BondStiffness, FailureMode, MAX_BOND_CLASSES};
use crate::buffers::WorldBuffers;
use crate::contact::{ClumpRestitution, LawKind as ContactLawKind, MeshContacts, Pair, WallPair};
use crate::detect::CellGrid;
use crate::diagnostics::Diagnostics;
use crate::error::{Error, Result, Store};
use crate::gather::{Adjacency, BondLoad, PairLoad};
use crate::geometry::{GeometryBody, ShapeEntry};
use crate::integrate::Integrator;
use crate::material::{Interaction, Material, PairProps, MAX_MATERIALS};
use crate::math::{is_finite, Vec3};
use crate::storage::{Pool, Storage};

/// Settings of a world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldConfig {
    /// Gravity (m/s²).
    pub gravity: Vec3,
    /// Integration scheme.
    pub integrator: Integrator,
    /// Density (mass) scaling factor ≥ 1 applied to all inertia, not to weight (quasi-static
    /// acceleration; report it with the results).
    pub density_scale: f64,
    /// Verlet skin (m); 0 picks half the smallest particle radius at the first build.
    pub skin: f64,
    /// Seed of the PCG stream for bond strengths.
    pub seed: u64,
    /// Refuse a time step above the stability limit (on by default).
    pub check_time_step: bool,
    /// How clump impacts are damped: per member sphere (E.6, default) or as one body.
    pub clump_restitution: ClumpRestitution,
    /// How a sphere's contacts with the triangles of one body count (merged by default).
    pub mesh_contacts: MeshContacts,
    /// Contact law of every non-bonded contact (Hertz–Mindlin by default).
    pub contact_law: ContactLawKind,
    /// Threads a step runs on: 1 (default) steps on the caller's thread; n > 1 on a pool of
    /// n threads the world starts at creation, 0 on as many as the machine has cores. The
    /// results are bit-identical for every count ([`crate::gather`]). Only with the feature
    /// `parallel` and the gather buffers present; otherwise the step runs on one thread.
    pub threads: usize,
    /// Keep the contacts of particles joined by an intact bond (off by default: an intact
    /// bond excludes contact, as in the thesis). On, a bonded pair that overlaps also
    /// touches by the contact law, in parallel with its bond (a candidate effect of the
    /// discrepancy workflow, docs/discrepancy.md).
    pub bonded_contacts: bool,
    /// Distribution of the drawn bond strengths (Gaussian by default, E.38, E.41, E.44).
    pub strength_distribution: bond::strength::StrengthDistribution,
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            gravity: Vec3::zeros(),
            integrator: Integrator::SymplecticEuler,
            density_scale: 1.0,
            skin: 0.0,
            seed: 0,
            check_time_step: true,
            clump_restitution: ClumpRestitution::Spheres,
            mesh_contacts: MeshContacts::Merged,
            contact_law: ContactLawKind::HertzMindlin,
            threads: 1,
            bonded_contacts: false,
            strength_distribution: bond::strength::StrengthDistribution::Gaussian,
        }
    }
}

pub use crate::timestep::StabilityLimit;

type Buf<S, T> = <S as Storage>::Buf<T>;

/// A DEM world over caller-provided storage `S`.
pub struct World<S: Storage> {
    config: WorldConfig,
    particles: Pool<Buf<S, Particle>>,
    reference_positions: Buf<S, crate::math::Vec3>,
    particle_scratch: Buf<S, [f64; 2]>,
    grid: CellGrid<Buf<S, u32>, Buf<S, [i32; 3]>>,
    clumps: Pool<Buf<S, Clump>>,
    bonds: Pool<Buf<S, Bond>>,
    bond_order: Buf<S, u32>,
    pairs: Pool<Buf<S, Pair>>,
    pairs_scratch: Pool<Buf<S, Pair>>,
    wall_pairs: Pool<Buf<S, WallPair>>,
    wall_pairs_scratch: Pool<Buf<S, WallPair>>,
    bodies: Pool<Buf<S, GeometryBody>>,
    shapes: Pool<Buf<S, ShapeEntry>>,
    materials: HVec<Material, MAX_MATERIALS>,
    interactions: [[Interaction; MAX_MATERIALS]; MAX_MATERIALS],
    props: [[PairProps; MAX_MATERIALS]; MAX_MATERIALS],
    classes: HVec<BondClass, MAX_BOND_CLASSES>,
    rng: bond::strength::StrengthStream,
    diagnostics: Diagnostics,
    /// Verlet lists must be rebuilt before the next force evaluation.
    lists_stale: bool,
    walls_stale: bool,
    /// Skin in use (m) once the first build fixed it.
    skin: f64,
    r_max: f64,
    stability: Option<StabilityLimit>,
    /// `bond_order` is sorted for the current bonds.
    order_valid: bool,
    /// Bonds whose stress reached their strength in the bond stage of this step.
    pending_breaks: HVec<(u32, FailureMode), 256>,
    pending_overflow: bool,
    /// The parallel gather: per-item loads, each particle's bonds and contacts.
    #[cfg_attr(not(feature = "parallel"), allow(dead_code))]
    bond_loads: Buf<S, BondLoad>,
    #[cfg_attr(not(feature = "parallel"), allow(dead_code))]
    pair_loads: Buf<S, PairLoad>,
    #[cfg_attr(not(feature = "parallel"), allow(dead_code))]
    bond_rows: Adjacency<Buf<S, u32>>,
    #[cfg_attr(not(feature = "parallel"), allow(dead_code))]
    pair_rows: Adjacency<Buf<S, u32>>,
    /// `bond_rows` / `pair_rows` no longer match the bonds / the Verlet list.
    bond_rows_stale: bool,
    pair_rows_stale: bool,
    /// The registers of the bond kernel (the same bits on each: [`Kernel`]).
    bond_kernel: Kernel,
    /// The threads of `config.threads` (none for one).
    #[cfg(feature = "parallel")]
    pool: Option<parallel::Pool>,
}

impl<S: Storage> World<S> {
    /// Create an empty world in `buffers`.
    pub fn new(buffers: WorldBuffers<S>, config: WorldConfig) -> Result<Self> {
        validate_config(&config)?;
        let np = buffers.particles.len();
        if buffers.reference_positions.len() != np || buffers.particle_scratch.len() != np {
            return Err(Error::BufferMismatch { what: "per-particle buffers must have the particle capacity" });
        }
        if buffers.bond_order.len() != buffers.bonds.len() {
            return Err(Error::BufferMismatch { what: "bond_order must have the bond capacity" });
        }
        if buffers.pairs_scratch.len() != buffers.pairs.len() || buffers.wall_pairs_scratch.len() != buffers.wall_pairs.len() {
            return Err(Error::BufferMismatch { what: "pair scratch buffers must match their lists" });
        }
        if buffers.cell_entries.len() != np {
            return Err(Error::BufferMismatch { what: "cell_entries must have the particle capacity" });
        }
        let gather = [buffers.bond_loads.len(), buffers.pair_loads.len(), buffers.bond_rows.len(), buffers.bond_entries.len(), buffers.pair_rows.len(), buffers.pair_entries.len()];
        let full = [buffers.bonds.len(), buffers.pairs.len(), np + 1, 2 * buffers.bonds.len(), np + 1, 2 * buffers.pairs.len()];
        if gather != [0; 6] && gather != full {
            return Err(Error::BufferMismatch { what: "the gather buffers must be empty or sized for bonds, contacts and particles" });
        }
        #[cfg(feature = "parallel")]
        let pool = if gather == full { parallel::Pool::new(config.threads)? } else { None };
        let default_props = PairProps { e_star: 0.0, g_star: 0.0, beta: 0.0, friction: 0.0, rolling_friction: 0.0 };
        Ok(World {
            config,
            particles: Pool::new(buffers.particles, Store::Particles),
            reference_positions: buffers.reference_positions,
            particle_scratch: buffers.particle_scratch,
            grid: CellGrid::new(buffers.cell_starts, buffers.cell_entries, buffers.cell_coords)?,
            clumps: Pool::new(buffers.clumps, Store::Clumps),
            bonds: Pool::new(buffers.bonds, Store::Bonds),
            bond_order: buffers.bond_order,
            pairs: Pool::new(buffers.pairs, Store::Contacts),
            pairs_scratch: Pool::new(buffers.pairs_scratch, Store::Contacts),
            wall_pairs: Pool::new(buffers.wall_pairs, Store::GeometryContacts),
            wall_pairs_scratch: Pool::new(buffers.wall_pairs_scratch, Store::GeometryContacts),
            bodies: Pool::new(buffers.geometry_bodies, Store::GeometryBodies),
            shapes: Pool::new(buffers.shapes, Store::Shapes),
            materials: HVec::new(),
            interactions: [[Interaction::default(); MAX_MATERIALS]; MAX_MATERIALS],
            props: [[default_props; MAX_MATERIALS]; MAX_MATERIALS],
            classes: HVec::new(),
            rng: bond::strength::StrengthStream::new(config.seed),
            diagnostics: Diagnostics::default(),
            lists_stale: true,
            walls_stale: true,
            skin: config.skin,
            r_max: 0.0,
            stability: None,
            order_valid: true,
            pending_breaks: HVec::new(),
            pending_overflow: false,
            bond_loads: buffers.bond_loads,
            pair_loads: buffers.pair_loads,
            bond_rows: Adjacency { starts: buffers.bond_rows, entries: buffers.bond_entries },
            pair_rows: Adjacency { starts: buffers.pair_rows, entries: buffers.pair_entries },
            bond_rows_stale: true,
            pair_rows_stale: true,
            bond_kernel: Kernel::best(),
            #[cfg(feature = "parallel")]
            pool,
        })
    }

    // --------------------------------------------------------------- internals

    fn structure_changed(&mut self) {
        self.bond_rows_stale = true;
        self.pair_rows_stale = true;
        self.lists_stale = true;
        self.walls_stale = true;
        self.stability = None;
    }

    /// After bonds `start..` were pushed: refresh the sorted order and the lists.
    fn bonds_changed(&mut self) {
        self.order_valid = false;
        self.sort_bonds();
        self.structure_changed();
    }

    /// Sort `bond_order` by particle pair (only after bonds were added).
    fn sort_bonds(&mut self) {
        if self.order_valid {
            return;
        }
        self.order_valid = true;
        self.bond_rows_stale = true;
        let len = self.bonds.len();
        for k in 0..len {
            self.bond_order[k] = k as u32;
        }
        let bonds = self.bonds.as_slice();
        self.bond_order[..len].sort_unstable_by_key(|&k| (bonds[k as usize].key(), k));
    }

    fn material(&self, m: u16) -> Result<&Material> {
        self.materials.get(m as usize).ok_or(Error::InvalidIndex { store: Store::Materials, index: m as usize })
    }

    /// Step on `threads` threads from now on (0: one per core; see
    /// [`WorldConfig::threads`]). Results do not depend on it. Without the feature `parallel`
    /// or the gather buffers the step stays on one thread, which [`Self::threads`] reports.
    pub fn set_threads(&mut self, threads: usize) -> Result<()> {
        #[cfg(feature = "parallel")]
        {
            let gather_present = !self.bond_rows.starts.is_empty();
            self.pool = if gather_present { parallel::Pool::new(threads)? } else { None };
        }
        self.config.threads = threads;
        Ok(())
    }

    /// Run the bond kernel on `kernel`'s registers from now on (at creation the fastest this
    /// CPU has, [`Kernel::best`]). Results do not depend on it; it is there to check that.
    /// A kernel this CPU lacks is refused.
    pub fn set_bond_kernel(&mut self, kernel: Kernel) -> Result<()> {
        if !kernel.supported() {
            return Err(Error::InvalidParameter { name: "bond_kernel", value: kernel as u8 as f64 });
        }
        self.bond_kernel = kernel;
        Ok(())
    }

    /// The registers the bond kernel runs on.
    pub fn bond_kernel(&self) -> Kernel {
        self.bond_kernel
    }

    // ---------------------------------------------------------------- queries

    /// Threads a step runs on (1 unless the feature `parallel`, the gather buffers and a
    /// thread count above one are all present).
    pub fn threads(&self) -> usize {
        #[cfg(feature = "parallel")]
        if let Some(p) = &self.pool {
            return p.threads();
        }
        1
    }

    /// Settings.
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }
    /// Diagnostics of the last step.
    pub fn diagnostics(&self) -> &Diagnostics {
        &self.diagnostics
    }
    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.diagnostics.time
    }
    /// Particles.
    pub fn particles(&self) -> &[Particle] {
        self.particles.as_slice()
    }
    /// Clumps.
    pub fn clumps(&self) -> &[Clump] {
        self.clumps.as_slice()
    }
    /// Bonds.
    pub fn bonds(&self) -> &[Bond] {
        self.bonds.as_slice()
    }
    /// Bond classes.
    pub fn bond_classes(&self) -> &[BondClass] {
        &self.classes
    }
    /// Materials.
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }
    /// Geometry bodies.
    pub fn geometry_bodies(&self) -> &[GeometryBody] {
        self.bodies.as_slice()
    }
    /// Shapes.
    pub fn shapes(&self) -> &[ShapeEntry] {
        self.shapes.as_slice()
    }
    /// Verlet pairs (candidates and contacts).
    pub fn pairs(&self) -> &[Pair] {
        self.pairs.as_slice()
    }
    /// Particle–geometry pairs.
    pub fn wall_pairs(&self) -> &[WallPair] {
        self.wall_pairs.as_slice()
    }
    /// Skin in use (m) (0 until the first step fixes the default).
    pub fn skin(&self) -> f64 {
        self.skin
    }
    /// Capacities of the buffers.
    pub fn capacity(&self) -> crate::Capacity {
        crate::Capacity {
            particles: self.particles.capacity(),
            clumps: self.clumps.capacity(),
            bonds: self.bonds.capacity(),
            contacts: self.pairs.capacity(),
            geometry_contacts: self.wall_pairs.capacity(),
            geometry_bodies: self.bodies.capacity(),
            shapes: self.shapes.capacity(),
        }
    }
    /// Bond stiffness a bond of class `c` between particles `a`, `b` would get now.
    pub fn bond_stiffness_for(&self, a: u32, b: u32, c: u16) -> Result<BondStiffness> {
        let pa = self.particles.get(a as usize)?;
        let pb = self.particles.get(b as usize)?;
        let class = self.classes.get(c as usize).ok_or(Error::InvalidIndex { store: Store::BondClasses, index: c as usize })?;
        Ok(BondStiffness::new(class, pa.radius, pb.radius, (pb.position - pa.position).norm()))
    }
}

fn validate_config(c: &WorldConfig) -> Result<()> {
    if !is_finite(&c.gravity) {
        return Err(Error::InvalidParameter { name: "gravity", value: f64::NAN });
    }
    if !(c.density_scale >= 1.0 && c.density_scale.is_finite()) {
        return Err(Error::InvalidParameter { name: "density_scale", value: c.density_scale });
    }
    if !(c.skin >= 0.0 && c.skin.is_finite()) {
        return Err(Error::InvalidParameter { name: "skin", value: c.skin });
    }
    Ok(())
}
