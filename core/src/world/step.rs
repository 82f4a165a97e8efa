//! The step pipeline and its stages (see the [module documentation](super)).

use heapless::Vec as HVec;

use crate::body::{Clump, Motion, Particle};
use crate::bond::lanes::{self, LANES};
use crate::bond::{self, breakage, kinematics, Bond, BondClass, BondStatus, FailureMode, LawKind, MAX_BOND_CLASSES};
use crate::contact::{self, ClumpRestitution, ContactInput, MeshContacts, Pair, WallPair};
use crate::detect;
use crate::diagnostics::Diagnostics;
use crate::error::{Error, Result};
use crate::geometry::{proximity, GeometryBody, Shape, ShapeEntry};
use crate::gather::{BondLoad, PairLoad};
use crate::integrate::{self, Integrator};
use crate::material::{PairProps, MAX_MATERIALS};
use crate::math::{is_finite, rotation_vector, Vec3};
use crate::storage::Storage;
use crate::timestep;

use super::{StabilityLimit, World};

impl<S: Storage> World<S> {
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
        let bond = timestep::bond_stability_limit(
            self.particles.as_slice(),
            self.clumps.as_slice(),
            self.bonds.as_slice(),
            s,
            &mut self.particle_scratch,
        );
        let bond = if self.config.integrator == Integrator::ExplicitEuler && bond.is_finite() {
            let classes = &self.classes;
            let iota = self.bonds.as_slice().iter().filter(|b| b.is_intact()).fold(f64::INFINITY, |m, b| m.min(classes[b.class as usize].damping));
            timestep::explicit_euler_bond_limit(bond, iota)
        } else {
            bond
        };
        let lim = StabilityLimit { rayleigh, bond };
        self.stability = Some(lim);
        lim
    }

    /// Advance one time step of `dt` (s) through the stages of the pipeline. `dt` must be
    /// finite and > 0 and, unless [`WorldConfig::check_time_step`](super::WorldConfig) is
    /// off, at most the stability limit ([`timestep::check_stable`]); a step these checks
    /// refuse leaves the world as it was. A driver advancing by a communication step `h`
    /// takes [`timestep::substeps`]`(h, dt_max)` steps.
    pub fn step(&mut self, dt: f64) -> Result<()> {
        self.check_time_step(dt)?;
        self.detect()?;
        let mut d = self.diagnostics;
        d.broken_this_step = 0;
        #[cfg(feature = "parallel")]
        let on_pool = self.pool.is_some();
        #[cfg(not(feature = "parallel"))]
        let on_pool = false;
        if on_pool {
            #[cfg(feature = "parallel")]
            self.stages_parallel(dt, &mut d)?;
        } else {
            self.clear_forces();
            self.bond_forces(&mut d);
            self.contact_forces(dt, &mut d)?;
            self.integrate(dt, &mut d);
        }
        self.update_bonds(&mut d);
        self.finish_diagnostics(d, dt);
        Ok(())
    }

    /// Take `n` steps of `dt` (s); stops at the first error.
    pub fn step_n(&mut self, n: u64, dt: f64) -> Result<()> {
        for _ in 0..n {
            self.step(dt)?;
        }
        Ok(())
    }

    /// Before stage 1: refuse a `dt` that is not finite and > 0, or (with
    /// `check_time_step`) above the stability limit.
    fn check_time_step(&mut self, dt: f64) -> Result<()> {
        timestep::check_dt(dt)?;
        if self.config.check_time_step {
            timestep::check_stable(dt, &self.stability_limit())?;
        }
        Ok(())
    }

    // ------------------------------------------------------------------ stages

    /// Stage 1: rebuild the Verlet lists when the skin no longer covers the motion since
    /// the last build (after sorting bonds added since the last step: the lists skip
    /// bonded pairs).
    fn detect(&mut self) -> Result<()> {
        self.sort_bonds();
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
        let mut geo_disp = 0.0f64;
        for b in self.bodies.as_slice() {
            let turn = rotation_vector(&(b.orientation * b.built_orientation.inverse())).norm();
            geo_disp = geo_disp.max((b.position - b.built_position).norm() + turn * b.reach);
        }
        // Pairs hold while every particle moved less than half the skin, the geometry list
        // while particle and geometry motion together stay under it. Both lists share one
        // reference of the particles' positions, so they are rebuilt together: a wall-only
        // rebuild would reset the reference under the pairs, which could then close by more
        // than the skin between their builds unseen.
        let stale = self.lists_stale || self.walls_stale || disp >= 0.5 * self.skin || disp + geo_disp >= self.skin;
        if !stale {
            return Ok(());
        }
        let r_max = ps.iter().fold(0.0f64, |m, p| m.max(p.radius));
        detect::rebuild_pairs(
            ps,
            &mut self.grid,
            self.skin,
            r_max,
            self.bonds.as_slice(),
            &self.bond_order[..self.bonds.len()],
            self.config.bonded_contacts,
            &mut self.pairs,
            &mut self.pairs_scratch,
        )?;
        self.pair_rows_stale = true;
        if !self.shapes.is_empty() {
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
            let shapes = self.shapes.as_slice();
            for (k, b) in self.bodies.as_mut_slice().iter_mut().enumerate() {
                b.built_position = b.position;
                b.built_orientation = b.orientation;
                // A turn of θ moves a point of the body's surface at q (body frame) by at
                // most θ|q|: |q| is bounded by the body's own extent (its shapes' bounding
                // spheres; a plane has none) and, for the points that can matter, by the
                // farthest particle's reach.
                let extent = shapes.iter().filter(|s| s.body as usize == k).fold(0.0f64, |m, s| m.max(s.shape.bounding_sphere().map_or(f64::INFINITY, |(c, r)| c.norm() + r)));
                let far = ps.iter().fold(0.0f64, |m, p| m.max((p.position - b.position).norm()));
                b.reach = extent.min(far + r_max + self.skin);
            }
        }
        // Both lists now hold for the current positions: one reference for both.
        for (r, p) in self.reference_positions.iter_mut().zip(ps) {
            *r = p.position;
        }
        self.diagnostics.rebuilds[0] += 1;
        self.diagnostics.rebuilds[1] += 1;
        self.lists_stale = false;
        self.walls_stale = false;
        self.r_max = r_max;
        Ok(())
    }

    /// Before stage 2: start the force sums with external loads and weight (unscaled mass).
    fn clear_forces(&mut self) {
        let g = self.config.gravity;
        for p in self.particles.as_mut_slice() {
            clear_particle(p, &g);
        }
        self.clear_bodies();
    }

    /// The clumps' and geometry bodies' part of [`Self::clear_forces`].
    pub(super) fn clear_bodies(&mut self) {
        let g = self.config.gravity;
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
        let (classes, kernel) = (&self.classes, self.bond_kernel);
        let mut sums = BondSums::start(&mut self.pending_breaks, &mut self.pending_overflow);
        let mut loads = [BondLoad::EMPTY; LANES];
        for (c, chunk) in self.bonds.as_mut_slice().chunks_mut(LANES).enumerate() {
            let loads = &mut loads[..chunk.len()];
            bond_loads(kernel, chunk, ps, classes, loads);
            for (j, (b, l)) in chunk.iter().zip(loads.iter()).enumerate() {
                if !l.intact {
                    continue;
                }
                sums.add(c * LANES + j, l);
                apply_bond(&mut ps[b.a as usize], l, false);
                apply_bond(&mut ps[b.b as usize], l, true);
            }
        }
        sums.finish(d);
    }

    /// Stage 3: contact forces. Each clump's contact stiffness first, then the contacts
    /// between particles and against geometry; clumps gather their members' forces and
    /// bonded bodies get the non-viscous damping, which also refuses non-finite forces (a
    /// blow-up) before anything moves.
    fn contact_forces(&mut self, dt: f64, d: &mut Diagnostics) -> Result<()> {
        self.clump_contact_stiffness();
        self.particle_contacts(dt, d);
        self.geometry_contacts(dt, d);
        self.gather_clump_forces();
        self.bond_damping(dt, d)
    }

    /// Stage 3, first: the total normal stiffness of each clump's
    /// contacts, by which they share the clump's mass (`inertial`), and, for body restitution,
    /// its summed spring force and deepest overlap (`Clump::contact_exponent`). Only clump
    /// members count.
    pub(super) fn clump_contact_stiffness(&mut self) {
        if self.clumps.is_empty() {
            return;
        }
        let cs = self.clumps.as_mut_slice();
        for c in cs.iter_mut() {
            c.contact_stiffness = 0.0;
            c.contact_spring_force = 0.0;
            c.contact_depth = 0.0;
        }
        let law = self.config.contact_law;
        let add = |c: &mut Clump, props: &PairProps, radius: f64, overlap: f64| {
            c.contact_stiffness += contact::normal_stiffness(law, props, radius, overlap);
            c.contact_spring_force += contact::normal_spring_force(law, props, radius, overlap);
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

    /// What every contact of a step reads from the configuration: density scale, clump
    /// restitution mode, contact law.
    pub(super) fn contact_settings(&self) -> (f64, ClumpRestitution, contact::LawKind) {
        (self.config.density_scale, self.config.clump_restitution, self.config.contact_law)
    }

    /// Stage 3a: particle–particle contacts (the world's contact law).
    fn particle_contacts(&mut self, dt: f64, d: &mut Diagnostics) {
        let (s, mode, law) = self.contact_settings();
        let ps = self.particles.as_mut_slice();
        let cs = self.clumps.as_slice();
        let mut sums = PairSums::default();
        for pair in self.pairs.as_mut_slice() {
            let l = pair_load(pair, ps, cs, &self.props, s, mode, law, dt);
            if !l.touching {
                continue;
            }
            sums.add(&l);
            apply_pair(&mut ps[pair.i as usize], &l, false);
            apply_pair(&mut ps[pair.j as usize], &l, true);
        }
        sums.finish(d, dt, self.pairs.len());
    }

    /// Stage 3b: particle–geometry contacts; reaction force and torque on each body.
    pub(super) fn geometry_contacts(&mut self, dt: f64, d: &mut Diagnostics) {
        let (s, mode, law) = self.contact_settings();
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
            let k_n = if a.motion == Motion::ClumpMember { contact::normal_stiffness(law, props, a.radius, overlap) } else { 0.0 };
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
            let out = contact::evaluate(law, props, &input, &mut w.tangential);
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
    pub(super) fn gather_clump_forces(&mut self) {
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
    fn bond_damping(&mut self, dt: f64, d: &mut Diagnostics) -> Result<()> {
        let mut dissipated = 0.0;
        for (i, p) in self.particles.as_mut_slice().iter_mut().enumerate() {
            match damp_particle(p, dt) {
                Err(()) => return Err(Error::NonFiniteState { particle: i }),
                Ok(Some(w)) => dissipated -= w,
                Ok(None) => {}
            }
        }
        self.clump_damping(dt, dissipated, d);
        Ok(())
    }

    /// The clumps' part of [`Self::bond_damping`], after the particles' `dissipated`.
    pub(super) fn clump_damping(&mut self, dt: f64, mut dissipated: f64, d: &mut Diagnostics) {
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
    }

    /// Stage 4: advance particles, clumps (and their members) and geometry.
    fn integrate(&mut self, dt: f64, d: &mut Diagnostics) {
        let e = integrate::particles(self.particles.as_mut_slice(), dt, self.config.density_scale, self.config.integrator);
        self.integrate_bodies(dt, d, e.kinetic);
    }

    /// Stage 4 after the particles (whose kinetic energy is `particles_ke`): clumps, their
    /// members, geometry.
    pub(super) fn integrate_bodies(&mut self, dt: f64, d: &mut Diagnostics, particles_ke: f64) {
        let s = self.config.density_scale;
        let scheme = self.config.integrator;
        let e2 = integrate::clumps(self.clumps.as_mut_slice(), dt, s, scheme);
        integrate::place_members(self.clumps.as_slice(), self.particles.as_mut_slice());
        integrate::geometry(self.bodies.as_mut_slice(), dt);
        d.kinetic_energy = particles_ke + e2.kinetic;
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

    /// Stage 6: the step's diagnostics (the energies and counts the stages measured) with
    /// the step counted and the clock advanced by `dt`.
    fn finish_diagnostics(&mut self, mut d: Diagnostics, dt: f64) {
        d.step += 1;
        d.time += dt;
        self.diagnostics = d;
    }
}

/// Start a particle's force sums with its external loads and weight (unscaled mass).
#[inline]
pub(super) fn clear_particle(p: &mut Particle, g: &Vec3) {
    p.force = p.external_force;
    p.torque = p.external_torque;
    p.damping = 0.0;
    if p.motion != Motion::ClumpMember {
        p.force += g * p.mass;
    }
}

/// One bond of stage 2: deformation, law, breakage check, and the loads on its particles
/// (`intact` false, nothing else set, for a broken bond).
#[inline]
pub(super) fn bond_load(b: &mut Bond, ps: &[Particle], classes: &[BondClass]) -> BondLoad {
    if !b.is_intact() {
        return BondLoad::EMPTY;
    }
    let (pa, pb) = (&ps[b.a as usize], &ps[b.b as usize]);
    let (mut def, r) = kinematics::deformation(b, &pa.position, &pa.orientation, &pb.position, &pb.orientation);
    let class = &classes[b.class as usize];
    if class.law.reads_rates() {
        (def.elongation_rate, def.rotation_rate) =
            bond::viscous::rates(&r, &pa.velocity, &pa.angular_velocity, &pb.velocity, &pb.angular_velocity);
    }
    let resp = bond::respond(class, &b.stiffness, &def, &mut b.history);
    b.load = resp.load;
    let breaks = if class.can_break() { breakage::check(&breakage::stresses(&b.stiffness, &resp.load), &b.strength) } else { None };
    // Loads on the particles: A gets +F_B (see LocalLoad), B gets −F_B.
    BondLoad {
        force: r * resp.load.force_b,
        torque_a: -(r * resp.load.moment_a),
        torque_b: -(r * resp.load.moment_b),
        strain_energy: resp.strain_energy,
        plastic_work: resp.plastic_work,
        iota: class.damping,
        intact: true,
        breaks,
    }
}

/// [`bond_load`] of each bond of `bonds` (at most [`LANES`]) into `out`: a full chunk of
/// intact elastic bonds by the lane kernel on `kernel`'s registers (bit-identical, see [`bond::lanes`]), each other
/// bond, and each lane the kernel hands back, alone. Not inlined: one copy of the kernel
/// serves the one-thread and the threaded step.
#[inline(never)]
pub(super) fn bond_loads(kernel: lanes::Kernel, bonds: &mut [Bond], ps: &[Particle], classes: &[BondClass], out: &mut [BondLoad]) {
    debug_assert!(bonds.len() <= LANES && out.len() == bonds.len());
    let mut res = [lanes::Lane::default(); LANES];
    let mut ok = [false; LANES];
    if let Ok(b) = <&[Bond; LANES]>::try_from(&*bonds) {
        let mut eligible = [false; LANES];
        for l in 0..LANES {
            eligible[l] = b[l].is_intact() && matches!(classes[b[l].class as usize].law, LawKind::Elastic);
        }
        if eligible.contains(&true) {
            let (pa, pb) = (b.each_ref().map(|b| &ps[b.a as usize]), b.each_ref().map(|b| &ps[b.b as usize]));
            ok = lanes::elastic(
                kernel,
                b.each_ref(),
                pa.map(|p| &p.position),
                pa.map(|p| &p.orientation),
                pb.map(|p| &p.position),
                pb.map(|p| &p.orientation),
                &mut res,
            );
            for l in 0..LANES {
                ok[l] &= eligible[l];
            }
        }
    }
    for (l, (b, o)) in bonds.iter_mut().zip(out.iter_mut()).enumerate() {
        if !ok[l] {
            *o = bond_load(b, ps, classes);
            continue;
        }
        let class = &classes[b.class as usize];
        let r = &res[l];
        b.load = r.load;
        let breaks = if class.can_break() { breakage::check(&breakage::stresses(&b.stiffness, &r.load), &b.strength) } else { None };
        *o = BondLoad {
            force: r.force,
            torque_a: r.torque_a,
            torque_b: r.torque_b,
            strain_energy: r.strain_energy,
            plastic_work: 0.0,
            iota: class.damping,
            intact: true,
            breaks,
        };
    }
}

/// Add bond loads `l` to end A (`side_b` false) or B.
#[inline]
pub(super) fn apply_bond(p: &mut Particle, l: &BondLoad, side_b: bool) {
    add_end_load(p, &l.force, if side_b { &l.torque_b } else { &l.torque_a }, side_b);
    p.damping = p.damping.max(l.iota);
}

/// `force` (its negative on the `second` end) and `torque` onto `p`.
#[inline]
fn add_end_load(p: &mut Particle, force: &Vec3, torque: &Vec3, second: bool) {
    if second {
        p.force -= force;
    } else {
        p.force += force;
    }
    p.torque += torque;
}

/// Stage 2's sums over the intact bonds, taken in bond order, and its pending breaks.
pub(super) struct BondSums<'a> {
    energy: f64,
    dissipated: f64,
    intact: u32,
    pending: &'a mut HVec<(u32, FailureMode), 256>,
    overflow: &'a mut bool,
}

impl<'a> BondSums<'a> {
    pub(super) fn start(pending: &'a mut HVec<(u32, FailureMode), 256>, overflow: &'a mut bool) -> Self {
        pending.clear();
        *overflow = false;
        BondSums { energy: 0.0, dissipated: 0.0, intact: 0, pending, overflow }
    }

    /// Count bond `k` (skipped unless intact).
    #[inline]
    pub(super) fn add(&mut self, k: usize, l: &BondLoad) {
        if !l.intact {
            return;
        }
        self.intact += 1;
        if let Some(mode) = l.breaks {
            if self.pending.push((k as u32, mode)).is_err() {
                *self.overflow = true;
            }
        }
        self.energy += l.strain_energy;
        self.dissipated += l.plastic_work;
    }

    pub(super) fn finish(self, d: &mut Diagnostics) {
        d.bond_energy = self.energy;
        d.dissipated_energy += self.dissipated;
        d.bonds_intact = self.intact;
    }
}

/// One pair of stage 3a: the contact law between its particles, and the loads on them
/// (`touching` false, nothing else set, when they do not touch or neither responds).
#[allow(clippy::too_many_arguments)]
#[inline]
pub(super) fn pair_load(
    pair: &mut Pair,
    ps: &[Particle],
    cs: &[Clump],
    props: &[[PairProps; MAX_MATERIALS]; MAX_MATERIALS],
    s: f64,
    mode: ClumpRestitution,
    law: contact::LawKind,
    dt: f64,
) -> PairLoad {
    let (a, b) = (&ps[pair.i as usize], &ps[pair.j as usize]);
    let delta = a.position - b.position;
    let reach = a.radius + b.radius;
    let dist2 = delta.norm_squared();
    if dist2 >= reach * reach {
        pair.touching = false;
        pair.tangential = Vec3::zeros();
        return PairLoad::EMPTY;
    }
    let dist = libm::sqrt(dist2);
    let n = delta / dist;
    let overlap = reach - dist;
    let lever_i = a.radius - 0.5 * overlap;
    let lever_j = b.radius - 0.5 * overlap;
    let xc = b.position + n * lever_j;
    let va = a.velocity + a.angular_velocity.cross(&(xc - a.position));
    let vb = b.velocity + b.angular_velocity.cross(&(xc - b.position));
    let props = &props[a.material as usize][b.material as usize];
    let radius = a.radius * b.radius / reach;
    // Only a clump member's mass depends on it (`inertial`).
    let k_n = if a.motion == Motion::ClumpMember || b.motion == Motion::ClumpMember { contact::normal_stiffness(law, props, radius, overlap) } else { 0.0 };
    let (ma, ia) = inertial(a, cs, s, k_n);
    let (mb, ib) = inertial(b, cs, s, k_n);
    if !ma.is_finite() && !mb.is_finite() {
        // Two held bodies (a member of a held clump and a held particle or clump):
        // neither responds, and their infinite masses would make the dashpot ∞·0.
        pair.touching = false;
        pair.tangential = Vec3::zeros();
        return PairLoad::EMPTY;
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
    let out = contact::evaluate(law, props, &input, &mut pair.tangential);
    pair.touching = true;
    PairLoad {
        force: out.force,
        torque_i: (xc - a.position).cross(&out.force) + out.rolling_torque_i,
        torque_j: (xc - b.position).cross(&-out.force) + out.rolling_torque_j,
        elastic_energy: out.elastic_energy,
        dissipation: out.dissipation,
        touching: true,
    }
}

/// Add contact loads `l` to particle i (`side_j` false) or j.
#[inline]
pub(super) fn apply_pair(p: &mut Particle, l: &PairLoad, side_j: bool) {
    add_end_load(p, &l.force, if side_j { &l.torque_j } else { &l.torque_i }, side_j);
}

/// Stage 3a's sums over the touching pairs, in pair order.
#[derive(Default)]
pub(super) struct PairSums {
    energy: f64,
    power: f64,
    touching: u32,
}

impl PairSums {
    #[inline]
    pub(super) fn add(&mut self, l: &PairLoad) {
        if l.touching {
            self.touching += 1;
            self.energy += l.elastic_energy;
            self.power += l.dissipation;
        }
    }

    pub(super) fn finish(self, d: &mut Diagnostics, dt: f64, candidates: usize) {
        d.contact_energy = self.energy;
        d.dissipated_energy += self.power * dt;
        d.contacts = self.touching;
        d.contact_candidates = candidates as u32;
    }
}

/// One particle's part of the damping of E.45–E.46 ([`World::bond_damping`]): Err for a
/// non-finite force or torque, else the work term it subtracts from the dissipated energy
/// when damped.
#[inline]
pub(super) fn damp_particle(p: &mut Particle, dt: f64) -> core::result::Result<Option<f64>, ()> {
    if !(is_finite(&p.force) && is_finite(&p.torque)) {
        return Err(());
    }
    if p.damping > 0.0 && p.motion == Motion::Free {
        let fd = damp(&p.force, &p.velocity, p.damping);
        let td = damp(&p.torque, &p.angular_velocity, p.damping);
        let w = (fd.dot(&p.velocity) + td.dot(&p.angular_velocity)) * dt;
        p.force += fd;
        p.torque += td;
        return Ok(Some(w));
    }
    Ok(None)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bond::{kinematics::initial_frames, BondStiffness, PlasticParams};
    use crate::math::quat_from_rotation_vector;

    use crate::test_rng::Lcg;

    fn bits(l: &BondLoad) -> [u64; 12] {
        let v = [l.force, l.torque_a, l.torque_b];
        let mut out = [0; 12];
        for (i, x) in v.iter().flat_map(|v| v.iter()).enumerate() {
            out[i] = x.to_bits();
        }
        out[9] = l.strain_energy.to_bits();
        out[10] = l.plastic_work.to_bits();
        out[11] = l.iota.to_bits();
        out
    }

    /// Chunks of bonds through `bond_loads` equal `bond_load` bond by bond, bit for bit:
    /// small and large turns (series and atan2 rotation vectors), half-turned bonds (the
    /// shortest arc's fallback), broken and plastic bonds among elastic ones.
    #[test]
    fn lane_kernel_is_bit_identical_to_one_bond_path() {
        use lanes::Kernel;
        let kernels = [Kernel::Portable, Kernel::Sse2, Kernel::Avx];
        let supported: heapless::Vec<Kernel, 3> = kernels.into_iter().filter(|k| k.supported()).collect();
        assert!(supported.contains(&Kernel::best()));
        for kernel in supported {
            lane_kernel_matches(kernel);
        }
    }

    fn lane_kernel_matches(kernel: lanes::Kernel) {
        let mut rng = Lcg(11);
        let classes = [
            BondClass { tensile_strength: 1e6, shear_strength: 1e6, ..BondClass::elastic(1e9, 0.3) },
            BondClass::elastic(4e9, 0.2),
            BondClass {
                law: LawKind::Plastic(PlasticParams { yield_stress: 1e6, hardening_modulus: 1e7, axial: true, bending: true }),
                ..BondClass::elastic(1e9, 0.3)
            },
        ];
        let n = 64;
        let mut ps = [Particle::EMPTY; 128];
        let mut bonds = [Bond::EMPTY; 64];
        let mut lanes_taken = 0;
        for round in 0..200 {
            for k in 0..n {
                let (a, b) = (2 * k, 2 * k + 1);
                let (pa, pb0, qa0, qb0, rest) = rng.bond_pose();
                let (fa, fb) = initial_frames(&pa, &qa0, &pb0, &qb0);
                let class = [0u16, 1, 1, 1, 1, 1, 2][(round + k) % 7];
                bonds[k] = Bond {
                    a: a as u32,
                    b: b as u32,
                    class,
                    frame_in_a: fa,
                    frame_in_b: fb,
                    stiffness: BondStiffness::new(&classes[class as usize], 0.5e-3, 0.5e-3, rest),
                    strength: [1e3 * (1.0 + rng.next()), 1e9, 1e4],
                    status: if (round * 7 + k) % 29 == 0 { BondStatus::Broken(FailureMode::Shear) } else { BondStatus::Intact },
                    ..Bond::EMPTY
                };
                let scale = [1e-9, 1e-5, 1e-3, 1e-2, 0.05, 0.35][(round + 3 * k) % 6];
                let mut pb = pb0 + rng.vec() * (scale * rest);
                if (round + k) % 23 == 0 {
                    pb = pa - (pb0 - pa); // turned half round
                }
                ps[a].position = pa;
                ps[b].position = pb;
                ps[a].orientation = quat_from_rotation_vector(&(rng.vec() * scale)) * qa0;
                ps[b].orientation = quat_from_rotation_vector(&(rng.vec() * scale)) * qb0;
            }
            let mut want_bonds = bonds;
            let want: [BondLoad; 64] = core::array::from_fn(|k| bond_load(&mut want_bonds[k], &ps, &classes));
            let mut got = [BondLoad::EMPTY; 64];
            let split = 1 + round % LANES; // full chunks and tails
            bond_loads(kernel, &mut bonds[..split], &ps, &classes, &mut got[..split]);
            for (c, o) in bonds[split..n].chunks_mut(LANES).zip(got[split..n].chunks_mut(LANES)) {
                bond_loads(kernel, c, &ps, &classes, o);
                if let Ok(c) = <&[Bond; LANES]>::try_from(&*c) {
                    let (pa, pb) = (c.map(|b| &ps[b.a as usize]), c.map(|b| &ps[b.b as usize]));
                    let mut res = [lanes::Lane::default(); LANES];
                    let ok = lanes::elastic(kernel, core::array::from_fn(|l| &c[l]), pa.map(|p| &p.position), pa.map(|p| &p.orientation), pb.map(|p| &p.position), pb.map(|p| &p.orientation), &mut res);
                    lanes_taken += ok.iter().zip(c).filter(|(ok, b)| **ok && b.is_intact() && b.class != 2).count();
                }
            }
            for k in 0..n {
                assert_eq!(bits(&got[k]), bits(&want[k]), "{kernel:?}, round {round} bond {k}: {:?} vs {:?}", got[k], want[k]);
                assert_eq!((got[k].intact, got[k].breaks), (want[k].intact, want[k].breaks), "round {round} bond {k}");
                assert_eq!(bonds[k], want_bonds[k], "round {round} bond {k}");
            }
        }
        // Most lanes went through the kernel (the test is not of the fallback alone).
        assert!(lanes_taken > 7000, "{kernel:?}: {lanes_taken}");
    }
}
