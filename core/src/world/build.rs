//! Setting a world up: materials, interactions, bond classes, spheres, clumps, bonds,
//! geometry, and the setters that drive it between steps.

use crate::body::{union_mass_properties, Clump, ClumpMass, Motion, Particle, SphereDesc, NONE};
use crate::bond::{self, kinematics, Bond, BondClass, BondStiffness, MAX_BOND_CLASSES};
use crate::error::{check_finite, Error, Result, Store};
use crate::geometry::{GeometryBody, Shape, ShapeEntry};
use crate::integrate::{self, Integrator};
use crate::material::{Interaction, Material, PairProps, MAX_MATERIALS};
use crate::math::{is_finite, Mat3, Quat, Vec3};
use crate::storage::Storage;

use super::World;

impl<S: Storage> World<S> {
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
            let dist = self.config.strength_distribution;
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
                    fresh[needed] = make_bond(ps, i, j, c, &classes[c as usize], dist, rng);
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
            let bd = make_bond(
                self.particles.as_slice(),
                a as usize,
                b as usize,
                c,
                &self.classes[c as usize],
                self.config.strength_distribution,
                &mut self.rng,
            );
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
}

/// A new bond between particles i and j at their current poses.
fn make_bond(
    ps: &[Particle],
    i: usize,
    j: usize,
    class_id: u16,
    c: &BondClass,
    dist: bond::strength::StrengthDistribution,
    rng: &mut bond::strength::StrengthStream,
) -> Bond {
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
            rng.draw_from(dist, c.tensile_strength, c.strength_cov[0]),
            rng.draw_from(dist, c.compressive_strength, c.strength_cov[1]),
            rng.draw_from(dist, c.shear_strength, c.strength_cov[2]),
        ],
        ..Bond::EMPTY
    }
}
