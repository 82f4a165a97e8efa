//! The world: bodies, bonds, geometry and the step pipeline.
//!
//! One [`World::step`] runs these stages, in this order:
//!
//! 1. **detect** — rebuild the Verlet lists if something moved more than the skin allows;
//! 2. **bond forces** — co-rotational deformation → bond law → end loads, stresses, E.45–E.46 damping;
//! 3. **contact forces** — Hertz–Mindlin between particles, then against geometry;
//! 4. **integrate** — clumps gather member forces; particles, clumps and geometry advance;
//! 5. **update bonds** — bonds whose stress reached their strength break, for good;
//! 6. **diagnostics** — energies, counts.
//!
//! Nothing allocates; every error leaves the world as it was before the call (stage 1
//! fails before anything moves; the stability check runs before stage 1).

use heapless::Vec as HVec;

use crate::body::{union_mass_properties, Clump, ClumpMass, Motion, Particle, SphereDesc, NONE};
use crate::bond::{self, breakage, kinematics, Bond, BondClass, BondStatus, BondStiffness, FailureMode, MAX_BOND_CLASSES};
use crate::buffers::WorldBuffers;
use crate::contact::hertz_mindlin::HertzMindlin;
use crate::contact::{ClumpRestitution, ContactInput, ContactLaw, MeshContacts, Pair, WallPair};
use crate::detect::{self, CellGrid};
use crate::diagnostics::Diagnostics;
use crate::error::{check_finite, Error, Result, Store, TimeStepCriterion};
use crate::geometry::{proximity, GeometryBody, Shape, ShapeEntry};
use crate::integrate::{self, Integrator};
use crate::material::{Interaction, Material, PairProps, MAX_MATERIALS};
use crate::math::{is_finite, rotation_vector, Mat3, Quat, Vec3};
use crate::storage::{Pool, Storage};
use crate::timestep;

/// Settings of a world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldConfig {
    /// Time step (s).
    pub dt: f64,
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
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            dt: 1e-7,
            gravity: Vec3::zeros(),
            integrator: Integrator::SymplecticEuler,
            density_scale: 1.0,
            skin: 0.0,
            seed: 0,
            check_time_step: true,
            clump_restitution: ClumpRestitution::Spheres,
            mesh_contacts: MeshContacts::Merged,
        }
    }
}

/// Stability limits of the current world (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StabilityLimit {
    /// Rayleigh time of the smallest particle (Eq. 2.5), with density scaling.
    pub rayleigh: f64,
    /// 2/ω_max of the bonded network (block-Gershgorin bound); with explicit Euler
    /// times ι_min/π (ι_min the weakest bond damping; 0 without damping: refused).
    pub bond: f64,
}

impl StabilityLimit {
    /// The binding limit and its criterion.
    pub fn limit(&self) -> (f64, TimeStepCriterion) {
        if self.rayleigh <= self.bond {
            (self.rayleigh, TimeStepCriterion::Rayleigh)
        } else {
            (self.bond, TimeStepCriterion::BondStiffness)
        }
    }
}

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
        })
    }

    // ------------------------------------------------------------------ set-up

    /// Add a material; returns its index.
    pub fn add_material(&mut self, m: Material) -> Result<u16> {
        check_finite("material.youngs_modulus", m.youngs_modulus, true)?;
        check_finite("material.density", m.density, true)?;
        if !(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5) {
            return Err(Error::InvalidParameter { name: "material.poisson_ratio", value: m.poisson_ratio });
        }
        let id = self.materials.len();
        self.materials.push(m).map_err(|_| Error::CapacityExceeded { store: Store::Materials, capacity: MAX_MATERIALS, needed: id + 1 })?;
        for other in 0..=id {
            self.refresh_props(id, other);
        }
        Ok(id as u16)
    }

    /// Set the interaction properties of the material pair (a, b) (symmetric).
    pub fn set_interaction(&mut self, a: u16, b: u16, i: Interaction) -> Result<()> {
        let (a, b) = (a as usize, b as usize);
        for idx in [a, b] {
            if idx >= self.materials.len() {
                return Err(Error::InvalidIndex { store: Store::Materials, index: idx });
            }
        }
        if !(i.restitution > 0.0 && i.restitution <= 1.0) {
            return Err(Error::InvalidParameter { name: "interaction.restitution", value: i.restitution });
        }
        if !(i.static_friction >= 0.0 && i.static_friction.is_finite()) {
            return Err(Error::InvalidParameter { name: "interaction.static_friction", value: i.static_friction });
        }
        if !(i.rolling_friction >= 0.0 && i.rolling_friction.is_finite()) {
            return Err(Error::InvalidParameter { name: "interaction.rolling_friction", value: i.rolling_friction });
        }
        if !(i.modulus_scale > 0.0 && i.modulus_scale.is_finite()) {
            return Err(Error::InvalidParameter { name: "interaction.modulus_scale", value: i.modulus_scale });
        }
        self.interactions[a][b] = i;
        self.interactions[b][a] = i;
        self.refresh_props(a, b);
        Ok(())
    }

    fn refresh_props(&mut self, a: usize, b: usize) {
        let p = PairProps::new(&self.materials[a], &self.materials[b], &self.interactions[a][b]);
        self.props[a][b] = p;
        self.props[b][a] = p;
    }

    /// Add a bond class; returns its index.
    pub fn add_bond_class(&mut self, c: BondClass) -> Result<u16> {
        c.validate()?;
        let id = self.classes.len();
        self.classes
            .push(c)
            .map_err(|_| Error::CapacityExceeded { store: Store::BondClasses, capacity: MAX_BOND_CLASSES, needed: id + 1 })?;
        Ok(id as u16)
    }

    /// Add a sphere; returns its index. Mass from the material density, inertia 2/5 m r².
    pub fn add_sphere(&mut self, d: SphereDesc) -> Result<u32> {
        check_finite("sphere.radius", d.radius, true)?;
        for v in [d.position, d.velocity, d.angular_velocity] {
            if !is_finite(&v) {
                return Err(Error::InvalidParameter { name: "sphere.state", value: f64::NAN });
            }
        }
        let m = *self.material(d.material)?;
        if d.motion == Motion::ClumpMember {
            return Err(Error::InvalidParameter { name: "sphere.motion", value: f64::NAN });
        }
        let mass = m.density * 4.0 / 3.0 * core::f64::consts::PI * d.radius * d.radius * d.radius;
        let idx = self.particles.push(Particle {
            position: d.position,
            velocity: d.velocity,
            angular_velocity: d.angular_velocity,
            radius: d.radius,
            mass,
            inertia: 0.4 * mass * d.radius * d.radius,
            material: d.material,
            type_id: d.type_id,
            motion: d.motion,
            ..Particle::EMPTY
        })?;
        self.structure_changed();
        Ok(idx as u32)
    }

    /// Add a rigid clump of spheres given by world-frame `centres` and `radii`; returns the
    /// clump index. Its members are added as particles (consecutive indices).
    pub fn add_clump(
        &mut self,
        centres: &[Vec3],
        radii: &[f64],
        material: u16,
        type_id: u16,
        mass: ClumpMass,
        motion: Motion,
    ) -> Result<u32> {
        if centres.is_empty() || centres.len() != radii.len() {
            return Err(Error::InvalidParameter { name: "clump.members", value: centres.len() as f64 });
        }
        for (c, &r) in centres.iter().zip(radii) {
            check_finite("clump.radius", r, true)?;
            if !is_finite(c) {
                return Err(Error::InvalidParameter { name: "clump.centre", value: f64::NAN });
            }
        }
        if motion == Motion::ClumpMember {
            return Err(Error::InvalidParameter { name: "clump.motion", value: f64::NAN });
        }
        self.material(material)?;
        self.particles.reserve_check(centres.len())?;
        self.clumps.reserve_check(1)?;
        let (volume, com, inertia_unit) = union_mass_properties(centres, radii, 96);
        let total = match mass {
            ClumpMass::Density(rho) => check_finite("clump.density", rho, true)? * volume,
            ClumpMass::Total(kg) => check_finite("clump.mass", kg, true)?,
        };
        let density = total / volume;
        let inertia: Mat3 = inertia_unit * density;
        let eig = nalgebra::SymmetricEigen::new(inertia);
        let mut axes = eig.eigenvectors;
        if axes.determinant() < 0.0 {
            let c0 = -axes.column(0);
            axes.set_column(0, &c0);
        }
        // Eigenvectors of a symmetric matrix are orthonormal to rounding, so read the rotation
        // directly (Shepperd). `Quat::from_matrix` iterates to f64::EPSILON without a limit and
        // never returned for the EC ear at some heights (near-equal transverse moments).
        let orientation = Quat::new_normalize(Quat::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(axes)).into_inner());
        let sum_vol: f64 = radii.iter().map(|r| r * r * r).sum();
        let first = self.particles.len() as u32;
        let clump_index = self.clumps.len() as u32;
        for (c, &r) in centres.iter().zip(radii) {
            let share = total * r * r * r / sum_vol;
            self.particles.push(Particle {
                position: *c,
                radius: r,
                mass: share,
                inertia: 0.4 * share * r * r,
                material,
                type_id,
                motion: Motion::ClumpMember,
                clump: clump_index,
                clump_offset: orientation.inverse_transform_vector(&(c - com)),
                orientation,
                ..Particle::EMPTY
            })?;
        }
        self.clumps.push(Clump {
            position: com,
            orientation,
            mass: total,
            principal_inertia: eig.eigenvalues,
            first_member: first,
            member_count: centres.len() as u32,
            motion,
            ..Clump::EMPTY
        })?;
        self.structure_changed();
        Ok(clump_index)
    }

    /// Form bonds of class `class_for(type_a, type_b)` between every pair whose contact
    /// radii η·r overlap (E.15), at the current positions; returns how many were formed.
    /// Pairs already bonded, and members of one clump, are skipped. All or nothing: on
    /// capacity overflow no bond is added and the error gives the number needed.
    pub fn form_bonds(&mut self, eta: f64, mut class_for: impl FnMut(u16, u16) -> Option<u16>) -> Result<usize> {
        check_finite("bond.contact_radius_multiplier", eta, true)?;
        self.sort_bonds();
        let r_max = self.particles.as_slice().iter().fold(0.0f64, |m, p| m.max(p.radius));
        if self.particles.is_empty() {
            return Ok(0);
        }
        self.grid.build(self.particles.as_slice(), 2.0 * eta * r_max);
        let start = self.bonds.len();
        let rng_before = self.rng.clone();
        let mut needed = 0usize;
        let mut bad_class = None;
        {
            let ps = self.particles.as_slice();
            let classes = &self.classes;
            let rng = &mut self.rng;
            let order = &self.bond_order[..start];
            let (existing, fresh) = self.bonds.raw_mut().split_at_mut(start);
            let existing = &*existing;
            self.grid.for_each_near_pair(|i, j| {
                let (a, b) = (&ps[i], &ps[j]);
                if a.clump != NONE && a.clump == b.clump {
                    return;
                }
                let reach = eta * (a.radius + b.radius);
                if (a.position - b.position).norm_squared() >= reach * reach {
                    return;
                }
                let Some(c) = class_for(a.type_id, b.type_id) else { return };
                if (c as usize) >= classes.len() {
                    bad_class = Some(c);
                    return;
                }
                let key = bond::pair_key(i as u32, j as u32);
                if order.binary_search_by_key(&key, |&o| existing[o as usize].key()).is_ok() {
                    return;
                }
                if needed < fresh.len() {
                    fresh[needed] = make_bond(ps, i, j, c, &classes[c as usize], rng);
                }
                needed += 1;
            });
        }
        if let Some(c) = bad_class {
            self.rng = rng_before;
            return Err(Error::InvalidIndex { store: Store::BondClasses, index: c as usize });
        }
        if start + needed > self.bonds.capacity() {
            self.rng = rng_before;
            return Err(Error::CapacityExceeded { store: Store::Bonds, capacity: self.bonds.capacity(), needed: start + needed });
        }
        self.bonds.set_len(start + needed);
        self.bonds_changed();
        Ok(needed)
    }

    /// Add explicit bonds `(a, b, class)`; all or nothing. A pair that is already bonded,
    /// a self-bond, or two members of one clump is refused.
    pub fn add_bonds(&mut self, list: &[(u32, u32, u16)]) -> Result<()> {
        self.sort_bonds();
        self.bonds.reserve_check(list.len())?;
        let n = self.particles.len();
        for &(a, b, c) in list {
            for idx in [a, b] {
                if idx as usize >= n {
                    return Err(Error::InvalidIndex { store: Store::Particles, index: idx as usize });
                }
            }
            if c as usize >= self.classes.len() {
                return Err(Error::InvalidIndex { store: Store::BondClasses, index: c as usize });
            }
            let (pa, pb) = (&self.particles.as_slice()[a as usize], &self.particles.as_slice()[b as usize]);
            if a == b || (pa.clump != NONE && pa.clump == pb.clump) {
                return Err(Error::InvalidParameter { name: "bond.pair", value: a as f64 });
            }
        }
        let start = self.bonds.len();
        let rng_before = self.rng.clone();
        for &(a, b, c) in list {
            let bd = make_bond(self.particles.as_slice(), a as usize, b as usize, c, &self.classes[c as usize], &mut self.rng);
            self.bonds.push(bd)?;
        }
        // Refuse duplicates (against existing bonds and within the list).
        let len = self.bonds.len();
        for k in 0..len {
            self.bond_order[k] = k as u32;
        }
        let bonds = self.bonds.as_slice();
        self.bond_order[..len].sort_unstable_by_key(|&k| (bonds[k as usize].key(), k));
        let dup = self.bond_order[..len].windows(2).any(|w| bonds[w[0] as usize].key() == bonds[w[1] as usize].key());
        if dup {
            self.bonds.set_len(start);
            self.rng = rng_before;
            self.order_valid = false;
            self.sort_bonds();
            return Err(Error::InvalidParameter { name: "bond.duplicate", value: f64::NAN });
        }
        self.bonds_changed();
        Ok(())
    }

    /// Add a geometry body; returns its index.
    pub fn add_geometry_body(&mut self, body: GeometryBody) -> Result<u32> {
        self.material(body.material)?;
        if !is_finite(&body.position) || !is_finite(&body.velocity) || !is_finite(&body.angular_velocity) {
            return Err(Error::InvalidParameter { name: "geometry.state", value: f64::NAN });
        }
        let mut b = body;
        b.built_position = b.position;
        b.built_orientation = b.orientation;
        let i = self.bodies.push(b)?;
        self.walls_stale = true;
        Ok(i as u32)
    }

    /// Add a shape (body frame) to geometry body `body`; returns the shape index.
    pub fn add_shape(&mut self, body: u32, shape: Shape) -> Result<u32> {
        self.bodies.get(body as usize)?;
        let ok = match &shape {
            Shape::Plane { point, normal } => is_finite(point) && is_finite(normal) && normal.norm() > 0.0,
            Shape::Cylinder { center, axis, radius, half_length } => {
                is_finite(center) && is_finite(axis) && axis.norm() > 0.0 && *radius > 0.0 && *half_length > 0.0
            }
            Shape::Triangle { vertices } => {
                vertices.iter().all(is_finite) && (vertices[1] - vertices[0]).cross(&(vertices[2] - vertices[0])).norm() > 0.0
            }
        };
        if !ok {
            return Err(Error::InvalidParameter { name: "shape", value: f64::NAN });
        }
        let shape = match shape {
            Shape::Plane { point, normal } => Shape::Plane { point, normal: normal.normalize() },
            Shape::Cylinder { center, axis, radius, half_length } => Shape::Cylinder { center, axis: axis.normalize(), radius, half_length },
            t => t,
        };
        let i = self.shapes.push(ShapeEntry { body, shape })?;
        self.walls_stale = true;
        Ok(i as u32)
    }

    // ------------------------------------------------------------- run control

    /// Set the integration scheme (the stability limit depends on it).
    pub fn set_integrator(&mut self, scheme: Integrator) {
        self.config.integrator = scheme;
        self.stability = None;
    }

    /// Set the time step (s); checked against the stability limit at the next step.
    pub fn set_dt(&mut self, dt: f64) -> Result<()> {
        check_finite("dt", dt, true)?;
        self.config.dt = dt;
        Ok(())
    }

    /// Set gravity (m/s²).
    pub fn set_gravity(&mut self, g: Vec3) -> Result<()> {
        if !is_finite(&g) {
            return Err(Error::InvalidParameter { name: "gravity", value: f64::NAN });
        }
        self.config.gravity = g;
        Ok(())
    }

    /// Set the persistent external force (N) and torque (N·m) on particle `i`.
    pub fn set_external_load(&mut self, i: u32, force: Vec3, torque: Vec3) -> Result<()> {
        if !is_finite(&force) || !is_finite(&torque) {
            return Err(Error::InvalidParameter { name: "external_load", value: f64::NAN });
        }
        let p = self.particles.get_mut(i as usize)?;
        p.external_force = force;
        p.external_torque = torque;
        Ok(())
    }

    /// Set pose and velocities of a Prescribed or Fixed particle (kinematic driving). A Fixed
    /// particle takes a pose only: a non-zero velocity is refused (it stays at rest).
    pub fn set_particle_kinematics(&mut self, i: u32, position: Vec3, orientation: Quat, velocity: Vec3, angular_velocity: Vec3) -> Result<()> {
        if !is_finite(&position) || !is_finite(&velocity) || !is_finite(&angular_velocity) {
            return Err(Error::InvalidParameter { name: "kinematics", value: f64::NAN });
        }
        let p = self.particles.get_mut(i as usize)?;
        if p.motion == Motion::ClumpMember {
            return Err(Error::InvalidParameter { name: "kinematics.clump_member", value: i as f64 });
        }
        // A fixed particle stays at rest: a velocity would reach its contacts for a step.
        if p.motion == Motion::Fixed && (velocity.norm() > 0.0 || angular_velocity.norm() > 0.0) {
            return Err(Error::InvalidParameter { name: "kinematics.fixed_velocity", value: velocity.norm().max(angular_velocity.norm()) });
        }
        p.position = position;
        p.orientation = orientation;
        p.velocity = velocity;
        p.angular_velocity = angular_velocity;
        Ok(())
    }

    /// Set the velocity (m/s) and angular velocity (rad/s) of clump `c` (its angular
    /// momentum follows from the inertia at the current orientation). A Fixed clump refuses
    /// a non-zero velocity.
    pub fn set_clump_velocity(&mut self, c: u32, velocity: Vec3, angular_velocity: Vec3) -> Result<()> {
        if !is_finite(&velocity) || !is_finite(&angular_velocity) {
            return Err(Error::InvalidParameter { name: "clump.velocity", value: f64::NAN });
        }
        let s = self.config.density_scale;
        let cl = self.clumps.get_mut(c as usize)?;
        if cl.motion == Motion::Fixed && (velocity.norm() > 0.0 || angular_velocity.norm() > 0.0) {
            return Err(Error::InvalidParameter { name: "clump.fixed_velocity", value: velocity.norm().max(angular_velocity.norm()) });
        }
        cl.velocity = velocity;
        cl.angular_velocity = angular_velocity;
        cl.angular_momentum = cl.inertia_world() * angular_velocity * s;
        integrate::place_members(core::slice::from_ref(cl), self.particles.as_mut_slice());
        Ok(())
    }

    /// Change the motion mode of particle `i` (not for clump members).
    pub fn set_motion(&mut self, i: u32, motion: Motion) -> Result<()> {
        let p = self.particles.get_mut(i as usize)?;
        if p.motion == Motion::ClumpMember || motion == Motion::ClumpMember {
            return Err(Error::InvalidParameter { name: "motion", value: i as f64 });
        }
        p.motion = motion;
        self.structure_changed();
        Ok(())
    }

    /// Set the velocity (m/s) and angular velocity about its origin (rad/s) of geometry body `b`.
    pub fn set_body_velocity(&mut self, b: u32, velocity: Vec3, angular_velocity: Vec3) -> Result<()> {
        if !is_finite(&velocity) || !is_finite(&angular_velocity) {
            return Err(Error::InvalidParameter { name: "geometry.velocity", value: f64::NAN });
        }
        let g = self.bodies.get_mut(b as usize)?;
        g.velocity = velocity;
        g.angular_velocity = angular_velocity;
        Ok(())
    }

    /// Set the pose of geometry body `b` directly.
    pub fn set_body_pose(&mut self, b: u32, position: Vec3, orientation: Quat) -> Result<()> {
        if !is_finite(&position) {
            return Err(Error::InvalidParameter { name: "geometry.position", value: f64::NAN });
        }
        let g = self.bodies.get_mut(b as usize)?;
        g.position = position;
        g.orientation = orientation;
        Ok(())
    }

    /// Stability limits of the current world (computed once per change of structure).
    pub fn stability_limit(&mut self) -> StabilityLimit {
        if let Some(s) = self.stability {
            return s;
        }
        self.sort_bonds();
        let s = self.config.density_scale;
        let mut rayleigh = f64::INFINITY;
        // Held particles (Fixed, Prescribed) do not respond, so they set no limit.
        for p in self.particles.as_slice().iter().filter(|p| matches!(p.motion, Motion::Free | Motion::ClumpMember)) {
            let m = &self.materials[p.material as usize];
            rayleigh = rayleigh.min(timestep::rayleigh(p.radius, m, s));
        }
        let mut bond = timestep::bond_stability_limit(
            self.particles.as_slice(),
            self.clumps.as_slice(),
            self.bonds.as_slice(),
            s,
            &mut self.particle_scratch,
        );
        if self.config.integrator == Integrator::ExplicitEuler && bond.is_finite() {
            // Forward Euler amplifies an undamped oscillation every step by ~1 + (ω dt)²/2;
            // the non-viscous damping removes ~ι of it per half cycle. Stable while
            // π ω dt < 2 ι, i.e. dt < (ι/π) · (2/ω): scale the bound by the weakest damping.
            let classes = &self.classes;
            let iota = self.bonds.as_slice().iter().filter(|b| b.is_intact()).fold(f64::INFINITY, |m, b| m.min(classes[b.class as usize].damping));
            bond *= iota / core::f64::consts::PI;
        }
        let lim = StabilityLimit { rayleigh, bond };
        self.stability = Some(lim);
        lim
    }

    /// Advance one time step through the stages of the pipeline.
    pub fn step(&mut self) -> Result<()> {
        let dt = self.config.dt;
        if self.config.check_time_step {
            let (limit, criterion) = self.stability_limit().limit();
            if dt > limit {
                return Err(Error::UnstableTimeStep { dt, limit, criterion });
            }
        }
        self.sort_bonds();
        self.detect()?;
        let mut d = self.diagnostics;
        d.broken_this_step = 0;
        self.clear_forces();
        self.bond_forces(&mut d);
        self.clump_contact_stiffness();
        self.contact_forces(&mut d);
        self.geometry_forces(&mut d);
        self.gather_clump_forces();
        self.bond_damping(&mut d)?;
        self.integrate(&mut d);
        self.update_bonds(&mut d);
        d.step += 1;
        d.time += dt;
        self.diagnostics = d;
        Ok(())
    }

    /// Take `n` steps; stops at the first error.
    pub fn step_n(&mut self, n: u64) -> Result<()> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    // ------------------------------------------------------------------ stages

    /// Stage 1: rebuild the Verlet lists when the skin no longer covers the motion since
    /// the last build.
    fn detect(&mut self) -> Result<()> {
        if self.particles.is_empty() {
            return Ok(());
        }
        if self.skin <= 0.0 {
            let r_min = self.particles.as_slice().iter().fold(f64::INFINITY, |m, p| m.min(p.radius));
            self.skin = 0.5 * r_min;
        }
        let n = self.particles.len();
        let ps = self.particles.as_slice();
        let disp = libm::sqrt(detect::max_displacement_sq(ps, &self.reference_positions[..n]));
        let pairs_stale = self.lists_stale || disp >= 0.5 * self.skin;
        let mut geo_disp = 0.0f64;
        for b in self.bodies.as_slice() {
            let turn = rotation_vector(&(b.orientation * b.built_orientation.inverse())).norm();
            geo_disp = geo_disp.max((b.position - b.built_position).norm() + turn * b.reach);
        }
        let walls_stale = self.walls_stale || pairs_stale || disp + geo_disp >= self.skin;
        if !pairs_stale && !walls_stale {
            return Ok(());
        }
        let r_max = ps.iter().fold(0.0f64, |m, p| m.max(p.radius));
        if pairs_stale {
            detect::rebuild_pairs(
                ps,
                &mut self.grid,
                self.skin,
                r_max,
                self.bonds.as_slice(),
                &self.bond_order[..self.bonds.len()],
                &mut self.pairs,
                &mut self.pairs_scratch,
            )?;
        }
        if walls_stale && !self.shapes.is_empty() {
            if let Err(e) = detect::rebuild_wall_pairs(
                ps,
                self.bodies.as_slice(),
                self.shapes.as_slice(),
                self.skin,
                &mut self.wall_pairs,
                &mut self.wall_pairs_scratch,
            ) {
                // The particle list was rebuilt against the current positions; keep the
                // old references so the next attempt rebuilds both again.
                self.lists_stale = true;
                return Err(e);
            }
            for b in self.bodies.as_mut_slice() {
                b.built_position = b.position;
                b.built_orientation = b.orientation;
                let far = ps.iter().fold(0.0f64, |m, p| m.max((p.position - b.position).norm()));
                b.reach = far + r_max + self.skin;
            }
        }
        if pairs_stale || walls_stale {
            // Both lists now hold for the current positions: one reference for both.
            for (r, p) in self.reference_positions.iter_mut().zip(ps) {
                *r = p.position;
            }
            if pairs_stale {
                self.diagnostics.rebuilds[0] += 1;
            }
            self.diagnostics.rebuilds[1] += 1;
        }
        // A particle rebuild without a wall rebuild would shift the reference under the
        // wall list; the condition above rebuilds walls whenever pairs are rebuilt.
        self.lists_stale = false;
        self.walls_stale = false;
        self.r_max = r_max;
        Ok(())
    }

    /// Start the force sums: external loads and weight (unscaled mass).
    fn clear_forces(&mut self) {
        let g = self.config.gravity;
        for p in self.particles.as_mut_slice() {
            p.force = p.external_force;
            p.torque = p.external_torque;
            p.damping = 0.0;
            if p.motion != Motion::ClumpMember {
                p.force += g * p.mass;
            }
        }
        for c in self.clumps.as_mut_slice() {
            c.force = g * c.mass;
            c.torque = Vec3::zeros();
        }
        for b in self.bodies.as_mut_slice() {
            b.force = Vec3::zeros();
            b.torque = Vec3::zeros();
        }
    }

    /// Stage 2: bond forces.
    fn bond_forces(&mut self, d: &mut Diagnostics) {
        let ps = self.particles.as_mut_slice();
        let classes = &self.classes;
        let mut energy = 0.0;
        let mut dissipated = 0.0;
        let mut intact = 0u32;
        let pending = &mut self.pending_breaks;
        let overflow = &mut self.pending_overflow;
        pending.clear();
        *overflow = false;
        for (k, b) in self.bonds.as_mut_slice().iter_mut().enumerate() {
            if !b.is_intact() {
                continue;
            }
            intact += 1;
            let (ia, ib) = (b.a as usize, b.b as usize);
            let (pa, pb) = (&ps[ia], &ps[ib]);
            let (def, r) = kinematics::deformation(b, &pa.position, &pa.orientation, &pb.position, &pb.orientation);
            let class = &classes[b.class as usize];
            let resp = bond::respond(class, &b.stiffness, &def, &mut b.plastic);
            b.load = resp.load;
            if class.can_break() {
                if let Some(mode) = breakage::check(&breakage::stresses(&b.stiffness, &resp.load), &b.strength) {
                    if pending.push((k as u32, mode)).is_err() {
                        *overflow = true;
                    }
                }
            }
            energy += resp.strain_energy;
            dissipated += resp.plastic_work;
            // Loads on the particles: A gets +F_B (see LocalLoad), B gets −F_B.
            let f = r * resp.load.force_b;
            let ta = -(r * resp.load.moment_a);
            let tb = -(r * resp.load.moment_b);
            let iota = class.damping;
            let pa = &mut ps[ia];
            pa.force += f;
            pa.torque += ta;
            pa.damping = pa.damping.max(iota);
            let pb = &mut ps[ib];
            pb.force -= f;
            pb.torque += tb;
            pb.damping = pb.damping.max(iota);
        }
        d.bond_energy = energy;
        d.dissipated_energy += dissipated;
        d.bonds_intact = intact;
    }

    /// Stage 3 (before the contact forces): the total normal stiffness of each clump's
    /// contacts, by which they share the clump's mass (`inertial`), and, for body restitution,
    /// its summed spring force and deepest overlap (`Clump::contact_exponent`). Only clump
    /// members count.
    fn clump_contact_stiffness(&mut self) {
        if self.clumps.is_empty() {
            return;
        }
        let cs = self.clumps.as_mut_slice();
        for c in cs.iter_mut() {
            c.contact_stiffness = 0.0;
            c.contact_spring_force = 0.0;
            c.contact_depth = 0.0;
        }
        let add = |c: &mut Clump, props: &PairProps, radius: f64, overlap: f64| {
            c.contact_stiffness += HertzMindlin.normal_stiffness(props, radius, overlap);
            c.contact_spring_force += HertzMindlin.normal_spring_force(props, radius, overlap);
            c.contact_depth = c.contact_depth.max(overlap);
        };
        let ps = self.particles.as_slice();
        for pair in self.pairs.as_slice() {
            let (a, b) = (&ps[pair.i as usize], &ps[pair.j as usize]);
            if a.motion != Motion::ClumpMember && b.motion != Motion::ClumpMember {
                continue;
            }
            let reach = a.radius + b.radius;
            let overlap = reach - (a.position - b.position).norm();
            if overlap > 0.0 {
                let props = &self.props[a.material as usize][b.material as usize];
                for p in [a, b] {
                    if p.motion == Motion::ClumpMember {
                        add(&mut cs[p.clump as usize], props, a.radius * b.radius / reach, overlap);
                    }
                }
            }
        }
        let (bodies, shapes) = (self.bodies.as_slice(), self.shapes.as_slice());
        for w in self.wall_pairs.as_slice() {
            let a = &ps[w.particle as usize];
            if a.motion != Motion::ClumpMember {
                continue;
            }
            let sh = &shapes[w.shape as usize];
            let body = &bodies[sh.body as usize];
            let overlap = a.radius - proximity(&sh.shape, body, &a.position).distance;
            if overlap > 0.0 {
                let props = &self.props[a.material as usize][body.material as usize];
                add(&mut cs[a.clump as usize], props, a.radius, overlap);
            }
        }
    }

    /// Stage 3a: particle–particle contacts (Hertz–Mindlin).
    fn contact_forces(&mut self, d: &mut Diagnostics) {
        let dt = self.config.dt;
        let s = self.config.density_scale;
        let mode = self.config.clump_restitution;
        let ps = self.particles.as_mut_slice();
        let cs = self.clumps.as_slice();
        let mut energy = 0.0;
        let mut power = 0.0;
        let mut touching = 0u32;
        for pair in self.pairs.as_mut_slice() {
            let (i, j) = (pair.i as usize, pair.j as usize);
            let (a, b) = (&ps[i], &ps[j]);
            let delta = a.position - b.position;
            let reach = a.radius + b.radius;
            let dist2 = delta.norm_squared();
            if dist2 >= reach * reach {
                pair.touching = false;
                pair.tangential = Vec3::zeros();
                continue;
            }
            let dist = libm::sqrt(dist2);
            let n = delta / dist;
            let overlap = reach - dist;
            let lever_i = a.radius - 0.5 * overlap;
            let lever_j = b.radius - 0.5 * overlap;
            let xc = b.position + n * lever_j;
            let va = a.velocity + a.angular_velocity.cross(&(xc - a.position));
            let vb = b.velocity + b.angular_velocity.cross(&(xc - b.position));
            let props = &self.props[a.material as usize][b.material as usize];
            let radius = a.radius * b.radius / reach;
            // Only a clump member's mass depends on it (`inertial`).
            let k_n = if a.motion == Motion::ClumpMember || b.motion == Motion::ClumpMember { HertzMindlin.normal_stiffness(props, radius, overlap) } else { 0.0 };
            let (ma, ia) = inertial(a, cs, s, k_n);
            let (mb, ib) = inertial(b, cs, s, k_n);
            if !ma.is_finite() && !mb.is_finite() {
                // Two held bodies (a member of a held clump and a held particle or clump):
                // neither responds, and their infinite masses would make the dashpot ∞·0.
                pair.touching = false;
                pair.tangential = Vec3::zeros();
                continue;
            }
            let input = ContactInput {
                normal: n,
                overlap,
                relative_velocity: va - vb,
                relative_angular_velocity: a.angular_velocity - b.angular_velocity,
                radius,
                mass: harmonic(ma, mb),
                inertia: harmonic(ia, ib),
                lever_i,
                lever_j,
                dt,
                body_exponent: body_exponent(a, cs, mode).or_else(|| body_exponent(b, cs, mode)),
            };
            let out = HertzMindlin.evaluate(props, &input, &mut pair.tangential);
            pair.touching = true;
            touching += 1;
            energy += out.elastic_energy;
            power += out.dissipation;
            let (pa_pos, pb_pos) = (a.position, b.position);
            let pa = &mut ps[i];
            pa.force += out.force;
            pa.torque += (xc - pa_pos).cross(&out.force) + out.rolling_torque_i;
            let pb = &mut ps[j];
            pb.force -= out.force;
            pb.torque += (xc - pb_pos).cross(&-out.force) + out.rolling_torque_j;
        }
        d.contact_energy = energy;
        d.dissipated_energy += power * dt;
        d.contacts = touching;
        d.contact_candidates = self.pairs.len() as u32;
    }

    /// Stage 3b: particle–geometry contacts; reaction force and torque on each body.
    fn geometry_forces(&mut self, d: &mut Diagnostics) {
        let dt = self.config.dt;
        let s = self.config.density_scale;
        let mode = self.config.clump_restitution;
        let ps = self.particles.as_mut_slice();
        let cs = self.clumps.as_slice();
        let bodies = self.bodies.as_mut_slice();
        let shapes = self.shapes.as_slice();
        let mut energy = 0.0;
        let mut power = 0.0;
        let mut touching = 0u32;
        let merge = self.config.mesh_contacts == MeshContacts::Merged;
        let walls = self.wall_pairs.as_mut_slice();
        for k in 0..walls.len() {
            let w = &walls[k];
            let i = w.particle as usize;
            let sh = &shapes[w.shape as usize];
            let a = &ps[i];
            let body = &bodies[sh.body as usize];
            let prox = proximity(&sh.shape, body, &a.position);
            let overlap = a.radius - prox.distance;
            if overlap <= 0.0 || (merge && shadowed_on_mesh(walls, shapes, bodies, k, a, &prox, overlap)) {
                let w = &mut walls[k];
                w.touching = false;
                w.tangential = Vec3::zeros();
                continue;
            }
            let w = &mut walls[k];
            let xc = prox.point;
            let va = a.velocity + a.angular_velocity.cross(&(xc - a.position));
            let props = &self.props[a.material as usize][body.material as usize];
            let k_n = if a.motion == Motion::ClumpMember { HertzMindlin.normal_stiffness(props, a.radius, overlap) } else { 0.0 };
            let (m, inertia) = inertial(a, cs, s, k_n);
            if !m.is_finite() {
                // A member of a held clump against geometry: nothing responds.
                w.touching = false;
                w.tangential = Vec3::zeros();
                continue;
            }
            let input = ContactInput {
                normal: prox.normal,
                overlap,
                relative_velocity: va - body.point_velocity(&xc),
                relative_angular_velocity: a.angular_velocity - body.angular_velocity,
                radius: a.radius,
                mass: m,
                inertia,
                lever_i: (xc - a.position).norm(),
                lever_j: 0.0,
                dt,
                body_exponent: body_exponent(a, cs, mode),
            };
            let out = HertzMindlin.evaluate(props, &input, &mut w.tangential);
            w.touching = true;
            touching += 1;
            energy += out.elastic_energy;
            power += out.dissipation;
            let pos = a.position;
            let pa = &mut ps[i];
            pa.force += out.force;
            pa.torque += (xc - pos).cross(&out.force) + out.rolling_torque_i;
            let body = &mut bodies[sh.body as usize];
            body.force -= out.force;
            // The rolling-friction torque acts on the body too (equal and opposite).
            body.torque += (xc - body.position).cross(&-out.force) - out.rolling_torque_i;
        }
        for b in bodies.iter_mut() {
            // Power the body delivers to the particles: −(F_r·v + τ_r·ω).
            b.work -= (b.force.dot(&b.velocity) + b.torque.dot(&b.angular_velocity)) * dt;
        }
        d.contact_energy += energy;
        d.dissipated_energy += power * dt;
        d.geometry_contacts = touching;
        d.geometry_candidates = self.wall_pairs.len() as u32;
    }

    /// Sum member forces into their clumps (force, and torque about the centre of mass).
    fn gather_clump_forces(&mut self) {
        let ps = self.particles.as_slice();
        for c in self.clumps.as_mut_slice() {
            let first = c.first_member as usize;
            for p in &ps[first..first + c.member_count as usize] {
                c.force += p.force;
                c.torque += (p.position - c.position).cross(&p.force) + p.torque;
            }
        }
    }

    /// End of stage 3: the non-viscous damping of E.45–E.46 on bonded bodies.
    ///
    /// Applied, as in Cundall's local damping, to the unbalanced force and moment of each
    /// bonded particle (or clump): F_d,k = −ι |F_k| sign(v_k) per component. Applied per
    /// bond instead, it would act like dry friction (ι·|F_bond| can exceed the unbalanced
    /// force) and stop a loaded structure short of equilibrium.
    ///
    /// The same pass refuses non-finite forces (a blow-up) before anything moves.
    fn bond_damping(&mut self, d: &mut Diagnostics) -> Result<()> {
        let dt = self.config.dt;
        let mut dissipated = 0.0;
        for (i, p) in self.particles.as_mut_slice().iter_mut().enumerate() {
            if !(is_finite(&p.force) && is_finite(&p.torque)) {
                return Err(Error::NonFiniteState { particle: i });
            }
            if p.damping > 0.0 && p.motion == Motion::Free {
                let fd = damp(&p.force, &p.velocity, p.damping);
                let td = damp(&p.torque, &p.angular_velocity, p.damping);
                dissipated -= (fd.dot(&p.velocity) + td.dot(&p.angular_velocity)) * dt;
                p.force += fd;
                p.torque += td;
            }
        }
        let ps = self.particles.as_slice();
        for c in self.clumps.as_mut_slice() {
            let first = c.first_member as usize;
            let iota = ps[first..first + c.member_count as usize].iter().fold(0.0f64, |m, p| m.max(p.damping));
            if iota > 0.0 && c.motion == Motion::Free {
                let fd = damp(&c.force, &c.velocity, iota);
                let td = damp(&c.torque, &c.angular_velocity, iota);
                dissipated -= (fd.dot(&c.velocity) + td.dot(&c.angular_velocity)) * dt;
                c.force += fd;
                c.torque += td;
            }
        }
        d.dissipated_energy += dissipated;
        Ok(())
    }

    /// Stage 4: advance particles, clumps (and their members) and geometry.
    fn integrate(&mut self, d: &mut Diagnostics) {
        let dt = self.config.dt;
        let s = self.config.density_scale;
        let scheme = self.config.integrator;
        let e1 = integrate::particles(self.particles.as_mut_slice(), dt, s, scheme);
        let e2 = integrate::clumps(self.clumps.as_mut_slice(), dt, s, scheme);
        integrate::place_members(self.clumps.as_slice(), self.particles.as_mut_slice());
        integrate::geometry(self.bodies.as_mut_slice(), dt);
        d.kinetic_energy = e1.kinetic + e2.kinetic;
    }

    /// Stage 5: break bonds whose stress of this step reached their strength (found by
    /// stage 2; a full rescan only if more broke in one step than the pending list holds).
    fn update_bonds(&mut self, d: &mut Diagnostics) {
        if self.pending_breaks.is_empty() && !self.pending_overflow {
            return;
        }
        if self.pending_overflow {
            for k in 0..self.bonds.len() {
                let b = &self.bonds.as_slice()[k];
                if b.is_intact() && self.classes[b.class as usize].can_break() {
                    if let Some(mode) = breakage::check(&b.stresses(), &b.strength) {
                        self.break_bond(k, mode, d);
                    }
                }
            }
        } else {
            for i in 0..self.pending_breaks.len() {
                let (k, mode) = self.pending_breaks[i];
                self.break_bond(k as usize, mode, d);
            }
        }
        self.pending_breaks.clear();
        self.pending_overflow = false;
        // The pair now touches by Hertz–Mindlin: it must enter the Verlet list. (The cached
        // stability limit stays valid: breaking only lowers stiffness.)
        self.lists_stale = true;
    }

    /// Break bond `k` in `mode` for good and count it.
    fn break_bond(&mut self, k: usize, mode: FailureMode, d: &mut Diagnostics) {
        let b = &mut self.bonds.as_mut_slice()[k];
        b.status = BondStatus::Broken(mode);
        b.broken_at_step = d.step;
        d.broken_this_step += 1;
        d.bonds_intact -= 1;
        if (b.class as usize) < MAX_BOND_CLASSES {
            d.broken_per_class[b.class as usize] += 1;
        }
        d.broken_per_mode[match mode {
            FailureMode::Tension => 0,
            FailureMode::Compression => 1,
            FailureMode::Shear => 2,
        }] += 1;
        // Elastic energy of the bond at break (axial + bending/torsion, to first order).
        let (l, st) = (&b.load, &b.stiffness);
        d.released_energy += 0.5 * l.axial() * l.axial() / st.k1
            + 0.5 * (l.moment_a.norm_squared() + l.moment_b.norm_squared()) / st.k5.max(st.k4);
    }

    // --------------------------------------------------------------- internals

    fn structure_changed(&mut self) {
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

    // ---------------------------------------------------------------- queries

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

    /// FNV-1a hash of the full dynamic state (positions, orientations, velocities, bond
    /// status and loads, contact histories): equal hashes mean bit-identical runs.
    pub fn state_hash(&self) -> u64 {
        let mut h = Fnv(0xcbf2_9ce4_8422_2325);
        for p in self.particles.as_slice() {
            h.vec(&p.position);
            h.vec(&p.velocity);
            h.vec(&p.angular_velocity);
            h.f(p.orientation.w);
            h.vec(&p.orientation.imag());
        }
        for b in self.bonds.as_slice() {
            h.u(b.is_intact() as u64);
            h.vec(&b.load.force_b);
            h.vec(&b.load.moment_a);
            h.vec(&b.load.moment_b);
        }
        for p in self.pairs.as_slice() {
            h.u(p.key());
            h.vec(&p.tangential);
        }
        for c in self.clumps.as_slice() {
            h.vec(&c.position);
            h.vec(&c.angular_momentum);
        }
        h.0
    }
}

impl<S: Storage> World<S> {
    /// Counts a snapshot must match: particles, clumps, bonds, bodies, shapes, and
    /// materials | classes << 16.
    fn structure_counts(&self) -> [u32; 6] {
        [
            self.particles.len() as u32,
            self.clumps.len() as u32,
            self.bonds.len() as u32,
            self.bodies.len() as u32,
            self.shapes.len() as u32,
            self.materials.len() as u32 | (self.classes.len() as u32) << 16,
        ]
    }

    /// Write the dynamic state into `out`; returns the bytes used. With a buffer too small
    /// (e.g. empty) nothing is written and the error's `needed` gives the size.
    pub fn save_state(&self, out: &mut [u8]) -> Result<usize> {
        use crate::state::{self, Snap, Writer};
        let mut w = Writer::new(out);
        let h = state::Header { counts: self.structure_counts() };
        state::put_header(&mut w, &h);
        state::put_u64(&mut w, self.pairs.len() as u64);
        state::put_u64(&mut w, self.wall_pairs.len() as u64);
        for p in self.particles.as_slice() {
            p.put(&mut w);
        }
        for r in &self.reference_positions[..self.particles.len()] {
            r.put(&mut w);
        }
        for c in self.clumps.as_slice() {
            c.put(&mut w);
        }
        for b in self.bonds.as_slice() {
            b.put(&mut w);
        }
        for p in self.pairs.as_slice() {
            p.put(&mut w);
        }
        for p in self.wall_pairs.as_slice() {
            p.put(&mut w);
        }
        for b in self.bodies.as_slice() {
            b.put(&mut w);
        }
        self.diagnostics.put(&mut w);
        let (seed, words) = self.rng.position();
        state::put_u64(&mut w, seed);
        state::put_u64(&mut w, words);
        state::put_u64(&mut w, self.lists_stale as u64 | (self.walls_stale as u64) << 1);
        state::put_f64(&mut w, self.skin);
        state::put_f64(&mut w, self.r_max);
        state::put_f64(&mut w, self.config.dt);
        let body_len = w.len();
        let cap = w.capacity();
        if body_len + 8 > cap {
            return Err(Error::CapacityExceeded { store: Store::State, capacity: cap, needed: body_len + 8 });
        }
        let sum = state::checksum(&out[..body_len]);
        out[body_len..body_len + 8].copy_from_slice(&sum.to_le_bytes());
        Ok(body_len + 8)
    }

    /// Bytes a snapshot of the current world takes.
    pub fn state_size(&self) -> usize {
        match self.save_state(&mut []) {
            Ok(n) => n,
            Err(Error::CapacityExceeded { needed, .. }) => needed,
            Err(_) => 0,
        }
    }

    /// Restore a snapshot taken by [`save_state`](Self::save_state) from a world of the
    /// same structure. The checksum and counts are verified first; on any error the world
    /// is unchanged.
    pub fn load_state(&mut self, snap: &[u8]) -> Result<()> {
        use crate::state::{self, Reader, Snap};
        if snap.len() < 8 {
            return Err(Error::BufferMismatch { what: "snapshot truncated" });
        }
        let (body, sum) = snap.split_at(snap.len() - 8);
        if state::checksum(body) != u64::from_le_bytes(sum.try_into().unwrap_or([0; 8])) {
            return Err(Error::BufferMismatch { what: "snapshot checksum mismatch (corrupted)" });
        }
        let mut r = Reader::new(body);
        let h = state::get_header(&mut r)?;
        if h.counts != self.structure_counts() {
            return Err(Error::BufferMismatch { what: "snapshot is of a world with a different structure" });
        }
        let n_pairs = state::get_u64(&mut r)? as usize;
        let n_walls = state::get_u64(&mut r)? as usize;
        if n_pairs > self.pairs.capacity() || n_walls > self.wall_pairs.capacity() {
            return Err(Error::BufferMismatch { what: "snapshot has more contacts than this world's capacity" });
        }
        // Decode fully into a dry run first, so a bad field leaves the world untouched.
        {
            let mut dry = Reader::new(body);
            state::get_header(&mut dry)?;
            state::get_u64(&mut dry)?;
            state::get_u64(&mut dry)?;
            for _ in 0..self.particles.len() {
                Particle::get(&mut dry)?;
            }
            for _ in 0..self.particles.len() {
                <Vec3 as Snap>::get(&mut dry)?;
            }
            for _ in 0..self.clumps.len() {
                Clump::get(&mut dry)?;
            }
            for _ in 0..self.bonds.len() {
                let b = Bond::get(&mut dry)?;
                if b.a as usize >= self.particles.len() || b.b as usize >= self.particles.len() || b.class as usize >= self.classes.len() {
                    return Err(Error::BufferMismatch { what: "snapshot bond refers to a missing particle or class" });
                }
            }
            for _ in 0..n_pairs {
                let p = Pair::get(&mut dry)?;
                if p.j as usize >= self.particles.len() {
                    return Err(Error::BufferMismatch { what: "snapshot pair refers to a missing particle" });
                }
            }
            for _ in 0..n_walls {
                let p = WallPair::get(&mut dry)?;
                if p.particle as usize >= self.particles.len() || p.shape as usize >= self.shapes.len() {
                    return Err(Error::BufferMismatch { what: "snapshot wall pair refers to a missing shape" });
                }
            }
            for _ in 0..self.bodies.len() {
                GeometryBody::get(&mut dry)?;
            }
            Diagnostics::get(&mut dry)?;
            for _ in 0..3 {
                state::get_u64(&mut dry)?;
            }
            for _ in 0..3 {
                state::get_f64(&mut dry)?;
            }
            if dry.position() != body.len() {
                return Err(Error::BufferMismatch { what: "snapshot has trailing bytes" });
            }
        }
        for p in self.particles.as_mut_slice() {
            *p = Particle::get(&mut r)?;
        }
        let n = self.particles.len();
        for x in &mut self.reference_positions[..n] {
            *x = <Vec3 as Snap>::get(&mut r)?;
        }
        for c in self.clumps.as_mut_slice() {
            *c = Clump::get(&mut r)?;
        }
        for b in self.bonds.as_mut_slice() {
            *b = Bond::get(&mut r)?;
        }
        self.pairs.clear();
        for _ in 0..n_pairs {
            self.pairs.push(Pair::get(&mut r)?)?;
        }
        self.wall_pairs.clear();
        for _ in 0..n_walls {
            self.wall_pairs.push(WallPair::get(&mut r)?)?;
        }
        for b in self.bodies.as_mut_slice() {
            *b = GeometryBody::get(&mut r)?;
        }
        self.diagnostics = Diagnostics::get(&mut r)?;
        let seed = state::get_u64(&mut r)?;
        let words = state::get_u64(&mut r)?;
        self.rng = bond::strength::StrengthStream::at(seed, words);
        let flags = state::get_u64(&mut r)?;
        self.lists_stale = flags & 1 != 0;
        self.walls_stale = flags & 2 != 0;
        self.skin = state::get_f64(&mut r)?;
        self.r_max = state::get_f64(&mut r)?;
        self.config.dt = state::get_f64(&mut r)?;
        self.order_valid = false;
        self.stability = None;
        Ok(())
    }
}

struct Fnv(u64);
impl Fnv {
    fn u(&mut self, x: u64) {
        for byte in x.to_le_bytes() {
            self.0 ^= byte as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn f(&mut self, x: f64) {
        self.u(x.to_bits())
    }
    fn vec(&mut self, v: &Vec3) {
        self.f(v.x);
        self.f(v.y);
        self.f(v.z);
    }
}

fn validate_config(c: &WorldConfig) -> Result<()> {
    check_finite("dt", c.dt, true)?;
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

/// A new bond between particles i and j at their current poses.
fn make_bond(ps: &[Particle], i: usize, j: usize, class_id: u16, c: &BondClass, rng: &mut bond::strength::StrengthStream) -> Bond {
    let (a, b) = (&ps[i], &ps[j]);
    let (fa, fb) = kinematics::initial_frames(&a.position, &a.orientation, &b.position, &b.orientation);
    let length = (b.position - a.position).norm();
    Bond {
        a: i as u32,
        b: j as u32,
        class: class_id,
        frame_in_a: fa,
        frame_in_b: fb,
        stiffness: BondStiffness::new(c, a.radius, b.radius, length),
        strength: [
            rng.draw(c.tensile_strength, c.strength_cov[0]),
            rng.draw(c.compressive_strength, c.strength_cov[1]),
            rng.draw(c.shear_strength, c.strength_cov[2]),
        ],
        ..Bond::EMPTY
    }
}

/// Non-viscous damping of E.45/E.46: −ι |F_k| sign(v_k) per component.
#[inline]
fn damp(f: &Vec3, v: &Vec3, iota: f64) -> Vec3 {
    let c = |fk: f64, vk: f64| if vk == 0.0 { 0.0 } else { -iota * libm::fabs(fk) * libm::copysign(1.0, vk) };
    Vec3::new(c(f.x, v.x), c(f.y, v.y), c(f.z, v.z))
}

/// True when the triangle contact `k` (particle `a`, closest point `prox`, overlap `overlap`)
/// is the same touch as a deeper one on another triangle of the same body: its closest
/// point lies on that triangle (a shared edge or vertex). Each triangle is a shape of its
/// own, so without this a sphere on the diagonal of a split face, or over a face near an
/// edge it shares, would be pushed once per triangle (twice the force on a shared edge).
/// A contact of the same sphere elsewhere on the body (a concave corner's second face) has
/// its closest point off the deeper triangle and stays. Equal depths: the lower index wins.
/// The wall pairs are sorted by particle, so its candidates are the neighbours of `k`.
#[inline]
fn shadowed_on_mesh(walls: &[WallPair], shapes: &[ShapeEntry], bodies: &[GeometryBody], k: usize, a: &Particle, prox: &crate::geometry::Proximity, overlap: f64) -> bool {
    let sh = &shapes[walls[k].shape as usize];
    if !matches!(sh.shape, Shape::Triangle { .. }) {
        return false;
    }
    let particle = walls[k].particle;
    let first = walls[..k].iter().rposition(|w| w.particle != particle).map_or(0, |q| q + 1);
    let end = walls[k + 1..].iter().position(|w| w.particle != particle).map_or(walls.len(), |q| k + 1 + q);
    let tol = 1e-9 * a.radius;
    (first..end).filter(|&q| q != k).any(|q| {
        let other = &shapes[walls[q].shape as usize];
        if other.body != sh.body || !matches!(other.shape, Shape::Triangle { .. }) {
            return false;
        }
        let body = &bodies[other.body as usize];
        let depth = a.radius - proximity(&other.shape, body, &a.position).distance;
        let deeper = depth > overlap || (depth == overlap && q < k);
        deeper && depth > 0.0 && proximity(&other.shape, body, &prox.point).distance <= tol
    })
}

/// Mass and rotational inertia a contact of normal stiffness `k_n` on this particle moves
/// (scaled); infinite when held. A clump member's contact gets the share k_n / ΣS_n of the
/// clump's mass (ΣS_n: all its members' contacts this step, `clump_contact_stiffness`).
/// With the whole mass at each, N contacts at once would damp √N times a single one of the
/// same total stiffness, and a clump landing on several members would rebound lower than e
/// (the EC radial drops).
#[inline]
fn inertial(p: &Particle, cs: &[Clump], s: f64, k_n: f64) -> (f64, f64) {
    match p.motion {
        Motion::Free => (s * p.mass, s * p.inertia),
        Motion::ClumpMember => {
            let c = &cs[p.clump as usize];
            if c.motion == Motion::Free {
                let imin = c.principal_inertia.x.min(c.principal_inertia.y).min(c.principal_inertia.z);
                let share = if k_n > 0.0 { k_n / c.contact_stiffness.max(k_n) } else { 1.0 };
                (s * c.mass * share, s * imin)
            } else {
                (f64::INFINITY, f64::INFINITY)
            }
        }
        _ => (f64::INFINITY, f64::INFINITY),
    }
}

/// The local exponent of the free clump `p` belongs to, when clump impacts are damped as one
/// body (`ClumpRestitution::Body`); None for a lone or held particle or per-sphere damping.
#[inline]
fn body_exponent(p: &Particle, cs: &[Clump], mode: ClumpRestitution) -> Option<f64> {
    match (mode, p.motion) {
        (ClumpRestitution::Body, Motion::ClumpMember) if cs[p.clump as usize].motion == Motion::Free => cs[p.clump as usize].contact_exponent(),
        _ => None,
    }
}

/// a·b/(a+b), with an infinite side giving the other.
#[inline]
fn harmonic(a: f64, b: f64) -> f64 {
    if !a.is_finite() {
        b
    } else if !b.is_finite() {
        a
    } else {
        a * b / (a + b)
    }
}
