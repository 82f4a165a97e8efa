//! A built scenario: the world plus the bindings of inputs and outputs.

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::Path;

use maizedem_core::math::{quat_from_rotation_vector, rotation_vector};
use maizedem_core::{
    BondClass, Capacity, ClumpMass, ClumpRestitution, Error as CoreError, MeshContacts, GeometryBody, Integrator, Interaction, LawKind, Material, Owned,
    PlasticParams, Quat, Shape, SphereDesc, Store, Vec3, World, WorldBuffers, WorldConfig,
};

use crate::error::{LabError, Result};
use crate::scenario::{CheckDef, ChainDef, OutputDef, Scenario, ScenarioFile, ShapeDef, STANDARD_OUTPUTS};

fn v3(a: [f64; 3]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

fn invalid(m: impl Into<String>) -> LabError {
    LabError::Invalid(m.into())
}

/// Which vector component an output reads.
#[derive(Clone, Copy, Debug)]
enum Component {
    X,
    Y,
    Z,
    Norm,
}

impl Component {
    fn parse(c: Option<&str>, what: &str) -> Result<Self> {
        Ok(match c.unwrap_or("norm") {
            "x" => Component::X,
            "y" => Component::Y,
            "z" => Component::Z,
            "norm" => Component::Norm,
            other => return Err(invalid(format!("{what}: component '{other}' is not x, y, z or norm"))),
        })
    }
    fn of(self, v: &Vec3) -> f64 {
        match self {
            Component::X => v.x,
            Component::Y => v.y,
            Component::Z => v.z,
            Component::Norm => v.norm(),
        }
    }
    fn index(self) -> usize {
        match self {
            Component::X => 0,
            Component::Y => 1,
            Component::Z => 2,
            Component::Norm => 0,
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum BodyQuantity {
    Position,
    Displacement,
    Velocity,
    AngularVelocity,
    Rotation,
    Force,
    Torque,
    Work,
    AngularMomentum,
}

impl BodyQuantity {
    fn parse(q: &str, what: &str) -> Result<Self> {
        Ok(match q {
            "position" => BodyQuantity::Position,
            "displacement" => BodyQuantity::Displacement,
            "velocity" => BodyQuantity::Velocity,
            "angular_velocity" => BodyQuantity::AngularVelocity,
            "rotation" => BodyQuantity::Rotation,
            "force" => BodyQuantity::Force,
            "torque" => BodyQuantity::Torque,
            "work" => BodyQuantity::Work,
            "angular_momentum" => BodyQuantity::AngularMomentum,
            other => return Err(invalid(format!("{what}: unknown quantity '{other}'"))),
        })
    }
}

#[derive(Clone, Copy, Debug)]
enum BondQuantity {
    Axial,
    Shear,
    Moment,
    Tensile,
    Intact,
}

#[derive(Clone, Copy, Debug)]
enum Binding {
    Standard(usize),
    BrokenClass(usize),
    Particle { index: u32, q: BodyQuantity, c: Component, x0: Vec3, q0: Quat },
    Geometry { index: u32, q: BodyQuantity, c: Component, x0: Vec3, q0: Quat },
    Clump { index: u32, q: BodyQuantity, c: Component, x0: Vec3, q0: Quat },
    Bond { index: usize, q: BondQuantity },
    AllBonds { q: BondQuantity },
    RunningMax { slot: usize, of: usize },
    TimePositive { slot: usize, of: usize },
    Sample { slot: usize, of: usize, at: f64 },
    Change { slot: usize, of: usize, at: f64 },
    Ratio { num: usize, den: usize },
    /// Slots: [integral, elapsed, held mean].
    BlockMean { slot: usize, of: usize, window: f64 },
}

#[derive(Clone, Copy, Debug)]
enum InputTarget {
    GeometryVelocity { body: u32, axis: usize, angular: bool },
    ParticleForce { particle: u32, axis: usize, torque: bool },
    ParticleVelocity { particle: u32, axis: usize },
}

/// Particles moved as one rigid body on a prescribed rotation (kinematic driving).
#[derive(Clone, Debug)]
struct RigidDrive {
    particles: Vec<(u32, Vec3, Quat)>,
    center: Vec3,
    omega: Vec3,
}

/// A running scenario.
pub struct Run {
    world: World<Owned>,
    input_names: Vec<String>,
    inputs: Vec<(InputTarget, f64)>,
    output_names: Vec<String>,
    outputs: Vec<Binding>,
    derived: Vec<f64>,
    tool: Option<(u32, Vec3, Vec3)>,
    drives: Vec<RigidDrive>,
    dt: f64,
}

/// Name → index tables resolved while building.
struct Names {
    particles: BTreeMap<String, u32>,
    chains: BTreeMap<String, (u32, usize)>,
    clumps: BTreeMap<String, u32>,
    geometry: BTreeMap<String, u32>,
    materials: BTreeMap<String, u16>,
    classes: BTreeMap<String, u16>,
}

impl Names {
    fn particle(&self, r: &str) -> Result<u32> {
        if let Some(&i) = self.particles.get(r) {
            return Ok(i);
        }
        if let Some((chain, k)) = r.rsplit_once(':') {
            if let (Some(&(first, count)), Ok(k)) = (self.chains.get(chain), k.parse::<i64>()) {
                let idx = if k < 0 { count as i64 + k } else { k };
                if idx >= 0 && (idx as usize) < count {
                    return Ok(first + idx as u32);
                }
                return Err(invalid(format!("particle '{r}': chain '{chain}' has {count} spheres")));
            }
        }
        Err(invalid(format!("unknown particle '{r}' (a sphere name or chain:index)")))
    }
    fn geometry(&self, g: &str) -> Result<u32> {
        self.geometry.get(g).copied().ok_or_else(|| invalid(format!("unknown geometry '{g}'")))
    }
    fn material(&self, m: &str) -> Result<u16> {
        self.materials.get(m).copied().ok_or_else(|| invalid(format!("unknown material '{m}'")))
    }
    fn class(&self, c: &str) -> Result<u16> {
        self.classes.get(c).copied().ok_or_else(|| invalid(format!("unknown bond class '{c}'")))
    }
}

fn clump_restitution(name: &str) -> ClumpRestitution {
    if name == "body" {
        ClumpRestitution::Body
    } else {
        ClumpRestitution::Spheres
    }
}

fn integrator(name: &str) -> Integrator {
    if name == "explicit_euler" {
        Integrator::ExplicitEuler
    } else {
        Integrator::SymplecticEuler
    }
}

fn bond_class(c: &crate::scenario::BondClassDef) -> BondClass {
    let strength = |s: &crate::scenario::Strength| match s {
        crate::scenario::Strength::Value(v) => *v,
        crate::scenario::Strength::Named(_) => f64::INFINITY,
    };
    BondClass {
        youngs_modulus: c.youngs_modulus,
        poisson_ratio: c.poisson_ratio,
        radius_multiplier: c.radius_multiplier,
        tensile_strength: strength(&c.tensile_strength),
        compressive_strength: strength(&c.compressive_strength),
        shear_strength: strength(&c.shear_strength),
        strength_cov: c.strength_cov,
        damping: c.damping,
        law: match &c.plastic {
            None => LawKind::Elastic,
            Some(p) => LawKind::Plastic(PlasticParams {
                yield_stress: p.yield_stress,
                hardening_modulus: p.hardening_modulus,
                axial: p.axial,
                bending: p.bending,
            }),
        },
    }
}

fn chain_positions(c: &ChainDef) -> impl Iterator<Item = Vec3> + '_ {
    let dir = v3(c.direction).normalize();
    (0..c.count).map(move |k| v3(c.start) + dir * (c.spacing * k as f64))
}

fn shape_count(g: &crate::scenario::GeometryDef) -> usize {
    g.shapes.iter().map(|s| if let ShapeDef::Mesh { triangles, .. } = s { triangles.len() } else { 1 }).sum()
}

impl Run {
    /// Build a scenario's world. Capacities are those of `[capacity]` where given; else the
    /// particle, clump, body and shape counts are exact, bonds are counted (formation is
    /// retried once with the number it reports), and contact lists get 16 and 8 slots per
    /// particle.
    pub(crate) fn build(s: &Scenario) -> Result<Run> {
        let f = &s.file;
        let particles: usize = f.spheres.len() + f.chains.iter().map(|c| c.count).sum::<usize>() + f.clumps.iter().map(|c| c.spheres.len()).sum::<usize>();
        let explicit_bonds = f.bonds.explicit.len() + f.chains.iter().filter(|c| c.bond_class.is_some()).map(|c| c.count.saturating_sub(1)).sum::<usize>();
        let formed_guess = if f.bonds.form.is_some() { 6 * particles } else { 0 };
        let mut cap = Capacity {
            particles,
            clumps: f.clumps.len(),
            bonds: f.capacity.bonds.unwrap_or(explicit_bonds + formed_guess).max(1),
            contacts: f.capacity.contacts.unwrap_or(16 * particles + 64),
            geometry_contacts: f.capacity.geometry_contacts.unwrap_or(8 * particles + 64),
            geometry_bodies: f.geometry.len(),
            shapes: f.geometry.iter().map(shape_count).sum(),
        };
        match Self::build_with(s, &cap) {
            Err(LabError::Core(CoreError::CapacityExceeded { store: Store::Bonds, needed, .. })) if f.capacity.bonds.is_none() => {
                cap.bonds = needed;
                Self::build_with(s, &cap)
            }
            other => other,
        }
    }

    fn build_with(s: &Scenario, cap: &Capacity) -> Result<Run> {
        let f = &s.file;
        let n = &f.numerics;
        let config = WorldConfig {
            gravity: v3(n.gravity),
            integrator: integrator(&n.integrator),
            density_scale: n.density_scale,
            skin: n.skin,
            seed: n.seed,
            check_time_step: true,
            clump_restitution: clump_restitution(&n.clump_restitution),
            mesh_contacts: if n.mesh_contacts == "per_triangle" { MeshContacts::PerTriangle } else { MeshContacts::Merged },
            contact_law: maizedem_core::ContactLawKind::HertzMindlin,
        };
        let mut w = World::new(WorldBuffers::with_capacity(cap), config)?;
        let mut names = Names {
            particles: BTreeMap::new(),
            chains: BTreeMap::new(),
            clumps: BTreeMap::new(),
            geometry: BTreeMap::new(),
            materials: BTreeMap::new(),
            classes: BTreeMap::new(),
        };
        for m in &f.materials {
            let id = w
                .add_material(Material { youngs_modulus: m.youngs_modulus, poisson_ratio: m.poisson_ratio, density: m.density })
                .map_err(|e| invalid(format!("material '{}': {e}", m.name)))?;
            names.materials.insert(m.name.clone(), id);
        }
        for i in &f.interactions {
            let (a, b) = (names.material(&i.materials[0])?, names.material(&i.materials[1])?);
            w.set_interaction(a, b, Interaction { restitution: i.restitution, static_friction: i.static_friction, rolling_friction: i.rolling_friction, modulus_scale: i.modulus_scale })
                .map_err(|e| invalid(format!("interaction {:?}: {e}", i.materials)))?;
        }
        for c in &f.bond_classes {
            let id = w.add_bond_class(bond_class(c)).map_err(|e| invalid(format!("bond class '{}': {e}", c.name)))?;
            names.classes.insert(c.name.clone(), id);
        }
        for sp in &f.spheres {
            let d = SphereDesc::new(v3(sp.position), sp.radius, names.material(&sp.material)?)
                .type_id(sp.type_id)
                .motion(sp.motion.core())
                .velocity(v3(sp.velocity))
                .angular_velocity(v3(sp.angular_velocity));
            let i = w.add_sphere(d).map_err(|e| invalid(format!("sphere {:?}: {e}", sp.name)))?;
            if let Some(name) = &sp.name {
                names.particles.insert(name.clone(), i);
            }
        }
        for c in &f.chains {
            let mat = names.material(&c.material)?;
            let first = w.particles().len() as u32;
            let fixed: Vec<usize> = c.fixed.iter().map(|&k| if k < 0 { (c.count as i64 + k) as usize } else { k as usize }).collect();
            for (k, x) in chain_positions(c).enumerate() {
                let motion = if fixed.contains(&k) { maizedem_core::Motion::Fixed } else { c.motion.core() };
                w.add_sphere(SphereDesc::new(x, c.radius, mat).type_id(c.type_id).motion(motion))
                    .map_err(|e| invalid(format!("chain '{}': {e}", c.name)))?;
            }
            names.chains.insert(c.name.clone(), (first, c.count));
            if let Some(class) = &c.bond_class {
                let cl = names.class(class)?;
                let list: Vec<(u32, u32, u16)> = (0..c.count.saturating_sub(1) as u32).map(|k| (first + k, first + k + 1, cl)).collect();
                w.add_bonds(&list)?;
            }
        }
        for c in &f.clumps {
            let centres: Vec<Vec3> = c.spheres.iter().map(|s| Vec3::new(s[0], s[1], s[2])).collect();
            let radii: Vec<f64> = c.spheres.iter().map(|s| s[3]).collect();
            let mat = names.material(&c.material)?;
            let mass = match c.mass {
                Some(m) => ClumpMass::Total(m),
                None => ClumpMass::Density(f.materials.iter().find(|m| m.name == c.material).map(|m| m.density).unwrap_or(1.0)),
            };
            let id = w.add_clump(&centres, &radii, mat, c.type_id, mass, c.motion.core()).map_err(|e| invalid(format!("clump '{}': {e}", c.name)))?;
            w.set_clump_velocity(id, v3(c.velocity), v3(c.angular_velocity))?;
            names.clumps.insert(c.name.clone(), id);
        }
        if let Some(form) = &f.bonds.form {
            let mut rules = Vec::new();
            for r in &form.rules {
                rules.push((r.types, names.class(&r.class)?));
            }
            w.form_bonds(form.eta, |a, b| rules.iter().find(|(t, _)| (t[0] == a && t[1] == b) || (t[0] == b && t[1] == a)).map(|(_, c)| *c))?;
        }
        if !f.bonds.explicit.is_empty() {
            let mut list = Vec::new();
            for (a, b, c) in &f.bonds.explicit {
                list.push((names.particle(a)?, names.particle(b)?, names.class(c)?));
            }
            w.add_bonds(&list)?;
        }
        for g in &f.geometry {
            let mut body = GeometryBody::at(v3(g.position), names.material(&g.material)?);
            body.velocity = v3(g.velocity);
            body.angular_velocity = v3(g.angular_velocity);
            let id = w.add_geometry_body(body)?;
            names.geometry.insert(g.name.clone(), id);
            for sh in &g.shapes {
                match sh {
                    ShapeDef::Plane { point, normal } => {
                        w.add_shape(id, Shape::Plane { point: v3(*point), normal: v3(*normal) })?;
                    }
                    ShapeDef::Cylinder { center, axis, radius, length } => {
                        w.add_shape(id, Shape::Cylinder { center: v3(*center), axis: v3(*axis), radius: *radius, half_length: 0.5 * length })?;
                    }
                    ShapeDef::Mesh { vertices, triangles } => {
                        for t in triangles {
                            let vx = |k: usize| -> Result<Vec3> {
                                vertices.get(k).map(|v| v3(*v)).ok_or_else(|| invalid(format!("geometry '{}': vertex {k} missing", g.name)))
                            };
                            w.add_shape(id, Shape::Triangle { vertices: [vx(t[0])?, vx(t[1])?, vx(t[2])?] })?;
                        }
                    }
                }
            }
        }
        for l in &f.loads {
            let i = names.particle(&l.particle)?;
            w.set_external_load(i, v3(l.force), v3(l.torque))?;
        }
        // Time step: given, or a fraction of the stability limit.
        let limit = w.stability_limit();
        let (lim, criterion) = limit.limit();
        let dt = if n.dt > 0.0 { n.dt } else { n.dt_safety * lim };
        if !dt.is_finite() {
            return Err(invalid("no stability limit (no free particle); set numerics.dt"));
        }
        if dt > lim {
            return Err(LabError::Core(CoreError::UnstableTimeStep { dt, limit: lim, criterion }));
        }
        maizedem_core::timestep::check_dt(dt)?;

        // Inputs.
        let mut inputs = Vec::new();
        let mut input_names = Vec::new();
        for i in &f.inputs {
            let axis = match i.component.as_str() {
                "x" => 0,
                "y" => 1,
                _ => 2,
            };
            let target = match (&i.geometry, &i.particle) {
                (Some(g), _) => InputTarget::GeometryVelocity { body: names.geometry(g)?, axis, angular: i.quantity == "angular_velocity" },
                (None, Some(p)) => {
                    let particle = names.particle(p)?;
                    match i.quantity.as_str() {
                        "velocity" => InputTarget::ParticleVelocity { particle, axis },
                        q => InputTarget::ParticleForce { particle, axis, torque: q == "torque" },
                    }
                }
                _ => return Err(invalid(format!("input '{}' drives nothing", i.name))),
            };
            inputs.push((target, i.start));
            input_names.push(i.name.clone());
        }

        // Outputs.
        let mut output_names: Vec<String> = STANDARD_OUTPUTS.iter().map(|(n, _, _)| n.to_string()).collect();
        let mut outputs: Vec<Binding> = (0..STANDARD_OUTPUTS.len()).map(Binding::Standard).collect();
        for (k, c) in f.bond_classes.iter().enumerate() {
            output_names.push(format!("broken_bonds.{}", c.name));
            outputs.push(Binding::BrokenClass(k));
        }
        let mut derived = 0usize;
        for o in &f.outputs {
            let b = output_binding(o, &names, &w, &output_names, &outputs, &mut derived)?;
            if output_names.contains(&o.name) {
                return Err(invalid(format!("output '{}' defined twice", o.name)));
            }
            output_names.push(o.name.clone());
            outputs.push(b);
        }
        let tool = match &f.scenario.tool {
            Some(t) => {
                let b = names.geometry(t)?;
                let axis = match f.scenario.tool_axis {
                    Some(a) => v3(a).try_normalize(0.0).ok_or_else(|| invalid("scenario.tool_axis is zero"))?,
                    None => w.geometry_bodies()[b as usize].velocity.try_normalize(0.0).unwrap_or_else(Vec3::z),
                };
                Some((b, axis, w.geometry_bodies()[b as usize].position))
            }
            None => None,
        };
        let mut drives = Vec::new();
        for d in &f.rigid_drives {
            let (first, count) = *names.chains.get(&d.chain).ok_or_else(|| invalid(format!("rigid drive: unknown chain '{}'", d.chain)))?;
            let ps = w.particles();
            drives.push(RigidDrive {
                particles: (first..first + count as u32).map(|i| (i, ps[i as usize].position, ps[i as usize].orientation)).collect(),
                center: v3(d.center),
                omega: v3(d.angular_velocity),
            });
        }
        let mut run = Run { world: w, input_names, inputs, output_names, outputs, derived: vec![0.0; derived], tool, drives, dt };
        for k in 0..run.inputs.len() {
            run.apply_input(k)?;
        }
        run.apply_drives(0.0)?;
        Ok(run)
    }

    fn apply_input(&mut self, k: usize) -> Result<()> {
        let (target, value) = self.inputs[k];
        match target {
            InputTarget::GeometryVelocity { body, axis, angular } => {
                let g = self.world.geometry_bodies()[body as usize];
                let (mut v, mut wv) = (g.velocity, g.angular_velocity);
                if angular {
                    wv[axis] = value;
                } else {
                    v[axis] = value;
                }
                self.world.set_body_velocity(body, v, wv)?;
            }
            InputTarget::ParticleForce { particle, axis, torque } => {
                let p = self.world.particles()[particle as usize];
                let (mut f, mut t) = (p.external_force, p.external_torque);
                if torque {
                    t[axis] = value;
                } else {
                    f[axis] = value;
                }
                self.world.set_external_load(particle, f, t)?;
            }
            InputTarget::ParticleVelocity { particle, axis } => {
                let p = self.world.particles()[particle as usize];
                let mut v = p.velocity;
                v[axis] = value;
                self.world.set_particle_kinematics(particle, p.position, p.orientation, v, p.angular_velocity)?;
            }
        }
        Ok(())
    }

    /// Put rigidly driven particles on their pose at time `t`.
    fn apply_drives(&mut self, t: f64) -> Result<()> {
        for d in &self.drives {
            let rot = quat_from_rotation_vector(&(d.omega * t));
            for &(i, x0, q0) in &d.particles {
                let x = d.center + rot * (x0 - d.center);
                self.world.set_particle_kinematics(i, x, rot * q0, d.omega.cross(&(x - d.center)), d.omega)?;
            }
        }
        Ok(())
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.world.time()
    }
    /// Nominal sub-step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Number of inputs.
    pub fn input_count(&self) -> usize {
        self.inputs.len()
    }
    /// Number of outputs.
    pub fn output_count(&self) -> usize {
        self.outputs.len()
    }
    /// Index of a named input.
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.input_names.iter().position(|n| n == name)
    }
    /// Index of a named output.
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.output_names.iter().position(|n| n == name)
    }
    /// Names of the inputs.
    pub fn input_names(&self) -> &[String] {
        &self.input_names
    }
    /// Names of the outputs.
    pub fn output_names(&self) -> &[String] {
        &self.output_names
    }

    /// Set input `i` (takes effect from the next sub-step).
    pub fn set_input(&mut self, i: usize, value: f64) -> Result<()> {
        if i >= self.inputs.len() {
            return Err(LabError::Unknown(format!("input index {i} (the scenario has {})", self.inputs.len())));
        }
        if !value.is_finite() {
            return Err(invalid(format!("input '{}' = {value}: must be finite", self.input_names[i])));
        }
        let old = self.inputs[i].1;
        self.inputs[i].1 = value;
        if let Err(e) = self.apply_input(i) {
            self.inputs[i].1 = old;
            return Err(e);
        }
        Ok(())
    }

    /// Current value of input `i`.
    pub fn input(&self, i: usize) -> Result<f64> {
        self.inputs.get(i).map(|x| x.1).ok_or_else(|| LabError::Unknown(format!("input index {i}")))
    }

    /// Current value of output `i` (never allocates).
    pub fn output(&self, i: usize) -> Result<f64> {
        let b = self.outputs.get(i).ok_or_else(|| LabError::Unknown(format!("output index {i}")))?;
        Ok(self.evaluate(b))
    }

    fn evaluate(&self, b: &Binding) -> f64 {
        let w = &self.world;
        let d = w.diagnostics();
        match *b {
            Binding::Standard(k) => match k {
                0 => d.time,
                1 => d.kinetic_energy,
                2 => d.bond_energy,
                3 => d.contact_energy,
                4 => d.dissipated_energy,
                5 => d.broken_total() as f64,
                6 => d.contacts as f64,
                7 => d.geometry_contacts as f64,
                8 => self.tool.map_or(0.0, |(b, axis, x0)| (w.geometry_bodies()[b as usize].position - x0).dot(&axis)),
                9 => self.tool.map_or(0.0, |(b, axis, _)| -w.geometry_bodies()[b as usize].force.dot(&axis)),
                10 => self.tool.map_or(0.0, |(b, _, _)| w.geometry_bodies()[b as usize].work),
                _ => f64::NAN,
            },
            Binding::BrokenClass(k) => d.broken_per_class.get(k).copied().unwrap_or(0) as f64,
            Binding::Particle { index, q, c, x0, q0 } => {
                let p = &w.particles()[index as usize];
                body_value(&BodyState { position: p.position, velocity: p.velocity, angular_velocity: p.angular_velocity, orientation: p.orientation, force: p.force, torque: p.torque, angular_momentum: None, work: None }, q, c, &x0, &q0)
            }
            Binding::Geometry { index, q, c, x0, q0 } => {
                let g = &w.geometry_bodies()[index as usize];
                body_value(&BodyState { position: g.position, velocity: g.velocity, angular_velocity: g.angular_velocity, orientation: g.orientation, force: g.force, torque: g.torque, angular_momentum: None, work: Some(g.work) }, q, c, &x0, &q0)
            }
            Binding::Clump { index, q, c, x0, q0 } => {
                let cl = &w.clumps()[index as usize];
                body_value(&BodyState { position: cl.position, velocity: cl.velocity, angular_velocity: cl.angular_velocity, orientation: cl.orientation, force: cl.force, torque: cl.torque, angular_momentum: Some(cl.angular_momentum), work: None }, q, c, &x0, &q0)
            }
            Binding::Bond { index, q } => bond_value(&w.bonds()[index], q),
            Binding::AllBonds { q } => w.bonds().iter().filter(|b| b.is_intact()).map(|b| bond_value(b, q)).fold(0.0, f64::max),
            Binding::RunningMax { slot, .. } | Binding::TimePositive { slot, .. } | Binding::Sample { slot, .. } => self.derived[slot],
            Binding::BlockMean { slot, .. } => self.derived[slot + 2],
            Binding::Change { slot, of, .. } => self.evaluate(&self.outputs[of]) - self.derived[slot],
            Binding::Ratio { num, den } => {
                let d = self.evaluate(&self.outputs[den]);
                if d == 0.0 {
                    0.0
                } else {
                    self.evaluate(&self.outputs[num]) / d
                }
            }
        }
    }

    /// Update derived outputs after a sub-step of length `h`.
    fn update_derived(&mut self, h: f64) {
        let t = self.world.time();
        for k in 0..self.outputs.len() {
            match self.outputs[k] {
                Binding::RunningMax { slot, of } => {
                    let v = self.evaluate(&self.outputs[of]);
                    self.derived[slot] = self.derived[slot].max(v);
                }
                Binding::TimePositive { slot, of } if self.evaluate(&self.outputs[of]) > 0.0 => {
                    self.derived[slot] += h;
                }
                Binding::Sample { slot, of, at } | Binding::Change { slot, of, at } if t <= at + 0.5 * h => {
                    self.derived[slot] = self.evaluate(&self.outputs[of]);
                }
                Binding::BlockMean { slot, of, window } => {
                    // The value after the sub-step stands for the whole sub-step.
                    self.derived[slot] += h * self.evaluate(&self.outputs[of]);
                    self.derived[slot + 1] += h;
                    if self.derived[slot + 1] >= window * (1.0 - 1e-9) {
                        self.derived[slot + 2] = self.derived[slot] / self.derived[slot + 1];
                        self.derived[slot] = 0.0;
                        self.derived[slot + 1] = 0.0;
                    }
                }
                _ => {}
            }
        }
    }

    /// One communication step of length `h` (s): n = ceil(h/dt − 1e-9) equal sub-steps of
    /// h/n ≤ dt. Never allocates. On a core error the run stops after the last good sub-step.
    pub fn advance(&mut self, h: f64) -> Result<()> {
        if !(h > 0.0 && h.is_finite()) {
            return Err(invalid(format!("communication step {h} s: must be > 0 and finite")));
        }
        let n = (h / self.dt - 1e-9).ceil().max(1.0);
        if n > 1e12 {
            return Err(invalid(format!("communication step {h} s would take {n:e} sub-steps of {:e} s", self.dt)));
        }
        let n = n as u64;
        let sub = h / n as f64;
        for _ in 0..n {
            if !self.drives.is_empty() {
                let t = self.world.time();
                self.apply_drives(t)?;
            }
            self.world.step(sub)?;
            self.update_derived(sub);
        }
        Ok(())
    }

    /// Take `n` sub-steps of the nominal dt. Never allocates.
    pub fn step(&mut self, n: u64) -> Result<()> {
        for _ in 0..n {
            if !self.drives.is_empty() {
                let t = self.world.time();
                self.apply_drives(t)?;
            }
            self.world.step(self.dt)?;
            self.update_derived(self.dt);
        }
        Ok(())
    }

    /// Advance to time `t` (s) (no-op when already there).
    pub fn advance_to(&mut self, t: f64) -> Result<()> {
        let h = t - self.world.time();
        if h <= 1e-12 * t.abs().max(1e-300) {
            return Ok(());
        }
        self.advance(h)
    }

    /// Bytes a snapshot takes.
    pub fn state_size(&self) -> usize {
        self.world.state_size() + 8 * (self.inputs.len() + self.derived.len()) + 16
    }

    /// Snapshot into `out` (never allocates); returns the bytes used.
    pub fn save_state(&self, out: &mut [u8]) -> Result<usize> {
        let need = self.state_size();
        if out.len() < need {
            return Err(LabError::Core(CoreError::CapacityExceeded { store: Store::State, capacity: out.len(), needed: need }));
        }
        let wn = self.world.save_state(&mut out[..need - 16 - 8 * (self.inputs.len() + self.derived.len())])?;
        let mut at = wn;
        for x in self.inputs.iter().map(|x| x.1).chain(self.derived.iter().copied()) {
            out[at..at + 8].copy_from_slice(&x.to_le_bytes());
            at += 8;
        }
        out[at..at + 8].copy_from_slice(&(wn as u64).to_le_bytes());
        at += 8;
        let sum = maizedem_core::state::checksum(&out[..at]);
        out[at..at + 8].copy_from_slice(&sum.to_le_bytes());
        Ok(at + 8)
    }

    /// Restore a snapshot of this run (checksum and structure checked; on error the run is
    /// unchanged).
    pub fn load_state(&mut self, snap: &[u8]) -> Result<()> {
        let bad = |m: &str| LabError::Core(CoreError::BufferMismatch { what: if m.is_empty() { "snapshot" } else { "snapshot corrupted" } });
        let extra = 8 * (self.inputs.len() + self.derived.len());
        if snap.len() < 16 + extra {
            return Err(bad("x"));
        }
        let (body, sum) = snap.split_at(snap.len() - 8);
        if maizedem_core::state::checksum(body) != u64::from_le_bytes(sum.try_into().unwrap_or([0; 8])) {
            return Err(LabError::Core(CoreError::BufferMismatch { what: "snapshot checksum mismatch (corrupted)" }));
        }
        let wn = u64::from_le_bytes(body[body.len() - 8..].try_into().unwrap_or([0; 8])) as usize;
        if wn.checked_add(extra + 8) != Some(body.len()) {
            return Err(LabError::Core(CoreError::BufferMismatch { what: "snapshot is of a run with other inputs/outputs" }));
        }
        self.world.load_state(&body[..wn])?;
        let mut at = wn;
        let mut next = || {
            let x = f64::from_le_bytes(body[at..at + 8].try_into().unwrap_or([0; 8]));
            at += 8;
            x
        };
        for k in 0..self.inputs.len() {
            self.inputs[k].1 = next();
        }
        for k in 0..self.derived.len() {
            self.derived[k] = next();
        }
        Ok(())
    }

    /// The world.
    pub fn world(&self) -> &World<Owned> {
        &self.world
    }

    /// Write `<stem>_particles.vtk` and `<stem>_bonds.vtk`.
    pub fn write_vtk(&self, stem: &Path) -> Result<()> {
        maizedem_core::vtk::write_files(&self.world, stem).map_err(|e| LabError::Io(format!("{}: {e}", stem.display())))
    }
}

/// What a particle, geometry body or clump offers to a probe.
struct BodyState {
    position: Vec3,
    velocity: Vec3,
    angular_velocity: Vec3,
    orientation: Quat,
    force: Vec3,
    torque: Vec3,
    angular_momentum: Option<Vec3>,
    work: Option<f64>,
}

/// Value of body quantity `q`, component `c`, relative to the start pose (x0, q0); a
/// quantity the body does not have reads 0.
fn body_value(b: &BodyState, q: BodyQuantity, c: Component, x0: &Vec3, q0: &Quat) -> f64 {
    let v = match q {
        BodyQuantity::Position => b.position,
        BodyQuantity::Displacement => b.position - x0,
        BodyQuantity::Velocity => b.velocity,
        BodyQuantity::AngularVelocity => b.angular_velocity,
        BodyQuantity::Rotation => rotation_vector(&(b.orientation * q0.inverse())),
        BodyQuantity::Force => b.force,
        BodyQuantity::Torque => b.torque,
        BodyQuantity::AngularMomentum => b.angular_momentum.unwrap_or_else(Vec3::zeros),
        BodyQuantity::Work => return b.work.unwrap_or(0.0),
    };
    c.of(&v)
}

fn bond_value(b: &maizedem_core::Bond, q: BondQuantity) -> f64 {
    if !b.is_intact() {
        return 0.0;
    }
    match q {
        BondQuantity::Axial => b.load.axial(),
        BondQuantity::Shear => b.load.shear(),
        BondQuantity::Moment => b.load.moment_a.norm().max(b.load.moment_b.norm()),
        BondQuantity::Tensile => b.stresses().tensile,
        BondQuantity::Intact => 1.0,
    }
}

fn output_binding(
    o: &OutputDef,
    names: &Names,
    w: &World<Owned>,
    existing_names: &[String],
    existing: &[Binding],
    derived: &mut usize,
) -> Result<Binding> {
    let what = format!("output '{}'", o.name);
    let reference = |r: &str| -> Result<usize> {
        let k = existing_names.iter().position(|n| n == r).ok_or_else(|| invalid(format!("{what}: no earlier output '{r}'")))?;
        if matches!(existing[k], Binding::RunningMax { .. } | Binding::TimePositive { .. } | Binding::Sample { .. } | Binding::Change { .. }) {
            return Err(invalid(format!("{what}: cannot derive from the derived output '{r}'")));
        }
        Ok(k)
    };
    let mut slots = |n: usize| {
        *derived += n;
        *derived - n
    };
    if let Some(r) = &o.running_max {
        return Ok(Binding::RunningMax { of: reference(r)?, slot: slots(1) });
    }
    if let Some(r) = &o.time_positive {
        return Ok(Binding::TimePositive { of: reference(r)?, slot: slots(1) });
    }
    if let Some([a, b]) = &o.ratio_of {
        return Ok(Binding::Ratio { num: reference(a)?, den: reference(b)? });
    }
    if let Some(r) = &o.change_of {
        let at = o.at.ok_or_else(|| invalid(format!("{what}: change_of needs at")))?;
        return Ok(Binding::Change { of: reference(r)?, slot: slots(1), at });
    }
    if let Some(r) = &o.block_mean_of {
        let window = o.window.ok_or_else(|| invalid(format!("{what}: block_mean_of needs window (s)")))?;
        if !(window > 0.0 && window.is_finite()) {
            return Err(invalid(format!("{what}: window {window} s must be > 0 and finite")));
        }
        return Ok(Binding::BlockMean { of: reference(r)?, slot: slots(3), window });
    }
    if let Some(r) = &o.sample_of {
        let at = o.at.ok_or_else(|| invalid(format!("{what}: sample_of needs at")))?;
        return Ok(Binding::Sample { of: reference(r)?, slot: slots(1), at });
    }
    let bond_q = || -> Result<BondQuantity> {
        Ok(match o.quantity.as_str() {
            "axial_force" => BondQuantity::Axial,
            "shear_force" => BondQuantity::Shear,
            "moment" => BondQuantity::Moment,
            "tensile_stress" => BondQuantity::Tensile,
            "intact" => BondQuantity::Intact,
            other => return Err(invalid(format!("{what}: unknown bond quantity '{other}'"))),
        })
    };
    if let Some(b) = o.bond {
        if b >= w.bonds().len() {
            return Err(invalid(format!("{what}: bond {b} does not exist ({} bonds)", w.bonds().len())));
        }
        return Ok(Binding::Bond { index: b, q: bond_q()? });
    }
    if o.all_bonds {
        return Ok(Binding::AllBonds { q: bond_q()? });
    }
    let c = Component::parse(o.component.as_deref(), &what)?;
    let q = BodyQuantity::parse(&o.quantity, &what)?;
    let _ = c.index();
    if let Some(p) = &o.particle {
        let index = names.particle(p)?;
        let pp = &w.particles()[index as usize];
        return Ok(Binding::Particle { index, q, c, x0: pp.position, q0: pp.orientation });
    }
    if let Some(g) = &o.geometry {
        let index = names.geometry(g)?;
        let gb = &w.geometry_bodies()[index as usize];
        return Ok(Binding::Geometry { index, q, c, x0: gb.position, q0: gb.orientation });
    }
    if let Some(cn) = &o.clump {
        let index = *names.clumps.get(cn).ok_or_else(|| invalid(format!("{what}: unknown clump '{cn}'")))?;
        let cl = &w.clumps()[index as usize];
        return Ok(Binding::Clump { index, q, c, x0: cl.position, q0: cl.orientation });
    }
    Err(invalid(format!("{what}: say what it measures (particle, geometry, clump, bond, all_bonds, running_max, time_positive, sample_of, change_of, ratio_of or block_mean_of)")))
}

// ------------------------------------------------------------------ analytic answers

/// The analytic answer of one `[[check]]`, from the scenario's own parameters.
///
/// Formulas: `cantilever_timoshenko` (P L³/3EI + P L/κGA, κ = 0.9, the value E.30 implies),
/// `axial_bar` (P L/EA), `torsion_bar` (T L/GJ), `tensile_break` (S_T A_b),
/// `hertz_peak_force` and `hertz_contact_time` (sphere on a plane: Hertz theory with m*,
/// r*, E* of E.3–E.8), `incline_velocity` (g (sin θ − μ cos θ) Δt, Δt = duration − since), and
/// `zero` (expected 0, absolute tolerance).
pub(crate) fn analytic(f: &ScenarioFile, c: &CheckDef) -> Result<crate::scenario::Check> {
    let what = format!("check of '{}'", c.output);
    let chain = || -> Result<&ChainDef> {
        let n = c.chain.as_ref().ok_or_else(|| invalid(format!("{what}: needs chain")))?;
        f.chains.iter().find(|x| &x.name == n).ok_or_else(|| invalid(format!("{what}: unknown chain '{n}'")))
    };
    let class_of = |ch: &ChainDef| -> Result<&crate::scenario::BondClassDef> {
        let n = ch.bond_class.as_ref().ok_or_else(|| invalid(format!("{what}: chain '{}' is not bonded", ch.name)))?;
        f.bond_classes.iter().find(|x| &x.name == n).ok_or_else(|| invalid(format!("{what}: unknown bond class '{n}'")))
    };
    let load = || -> Result<&crate::scenario::LoadDef> {
        let n = c.load.as_ref().ok_or_else(|| invalid(format!("{what}: needs load")))?;
        f.loads.iter().find(|x| &x.name == n).ok_or_else(|| invalid(format!("{what}: unknown load '{n}'")))
    };
    let material = |n: &str| -> Result<&crate::scenario::MaterialDef> {
        f.materials.iter().find(|m| m.name == n).ok_or_else(|| invalid(format!("{what}: unknown material '{n}'")))
    };
    let beam = || -> Result<(f64, f64, f64, f64, f64, Vec3)> {
        let ch = chain()?;
        let bc = class_of(ch)?;
        let rb = bc.radius_multiplier * ch.radius;
        let l = ch.spacing * (ch.count as f64 - 1.0);
        let e = bc.youngs_modulus;
        let g = e / (2.0 * (1.0 + bc.poisson_ratio));
        Ok((l, rb, e, g, bc.poisson_ratio, v3(ch.direction).normalize()))
    };
    let (expected, absolute, description) = match c.analytic.as_str() {
        "cantilever_timoshenko" => {
            let (l, rb, e, g, _, dir) = beam()?;
            let force = v3(load()?.force);
            let p = (force - dir * force.dot(&dir)).norm();
            let a = PI * rb * rb;
            let i = PI * rb.powi(4) / 4.0;
            (p * l.powi(3) / (3.0 * e * i) + p * l / (0.9 * g * a), false, "Timoshenko cantilever tip deflection P L³/3EI + P L/κGA, κ = 0.9".to_string())
        }
        "axial_bar" => {
            let (l, rb, e, _, _, dir) = beam()?;
            let p = v3(load()?.force).dot(&dir);
            (p * l / (e * PI * rb * rb), false, "axial bar elongation P L/EA".into())
        }
        "torsion_bar" => {
            let (l, rb, _, g, _, dir) = beam()?;
            let t = v3(load()?.torque).dot(&dir);
            (t * l / (g * PI * rb.powi(4) / 2.0), false, "twist of a bar T L/GJ".into())
        }
        "tensile_break" => {
            let ch = chain()?;
            let bc = class_of(ch)?;
            let rb = bc.radius_multiplier * ch.radius;
            let st = match bc.tensile_strength {
                crate::scenario::Strength::Value(v) => v,
                _ => return Err(invalid(format!("{what}: the bond class has no tensile strength"))),
            };
            (st * PI * rb * rb, false, "bond breaks at S_T · A_b".into())
        }
        "hertz_peak_force" | "hertz_contact_time" => {
            let sn = c.sphere.as_ref().ok_or_else(|| invalid(format!("{what}: needs sphere")))?;
            let s = f.spheres.iter().find(|s| s.name.as_deref() == Some(sn.as_str())).ok_or_else(|| invalid(format!("{what}: unknown sphere '{sn}'")))?;
            let gn = c.geometry.as_ref().ok_or_else(|| invalid(format!("{what}: needs geometry")))?;
            let g = f.geometry.iter().find(|g| &g.name == gn).ok_or_else(|| invalid(format!("{what}: unknown geometry '{gn}'")))?;
            let (ms, mg) = (material(&s.material)?, material(&g.material)?);
            let e_star = 1.0 / ((1.0 - ms.poisson_ratio.powi(2)) / ms.youngs_modulus + (1.0 - mg.poisson_ratio.powi(2)) / mg.youngs_modulus);
            let m = ms.density * 4.0 / 3.0 * PI * s.radius.powi(3) * f.numerics.density_scale;
            let r = s.radius;
            let v = v3(s.velocity).norm();
            let delta = (15.0 * m * v * v / (16.0 * e_star * r.sqrt())).powf(0.4);
            if c.analytic == "hertz_peak_force" {
                (4.0 / 3.0 * e_star * r.sqrt() * delta.powf(1.5), false, "Hertz peak force 4/3 E* √r* δ_max^1.5".into())
            } else {
                // t_c = 2.94328 δ_max / v (exact Hertz constant: 2 ∫₀¹ dx/√(1−x^{5/2})).
                (2.943_28 * delta / v, false, "Hertz contact time 2.9433 δ_max / v".into())
            }
        }
        "incline_velocity" => {
            let g = v3(f.numerics.gravity);
            let gn = c.geometry.as_ref().ok_or_else(|| invalid(format!("{what}: needs geometry")))?;
            let geo = f.geometry.iter().find(|x| &x.name == gn).ok_or_else(|| invalid(format!("{what}: unknown geometry '{gn}'")))?;
            let normal = match geo.shapes.first() {
                Some(ShapeDef::Plane { normal, .. }) => v3(*normal).normalize(),
                _ => return Err(invalid(format!("{what}: geometry '{gn}' must start with a plane"))),
            };
            let clump = f.clumps.first().ok_or_else(|| invalid(format!("{what}: needs a clump")))?;
            let i = f
                .interactions
                .iter()
                .find(|i| i.materials.contains(&clump.material) && i.materials.contains(&geo.material))
                .ok_or_else(|| invalid(format!("{what}: no interaction between the clump and the plane")))?;
            let g_n = -g.dot(&normal);
            let g_t = (g + normal * g_n).norm();
            let a = (g_t - i.static_friction * g_n).max(0.0);
            let since = c.since.unwrap_or(0.0);
            (a * (f.scenario.duration - since), false, "gain of sliding speed g (sin θ − μ cos θ) Δt".into())
        }
        "zero" => (0.0, true, "no force (objectivity)".into()),
        other => return Err(invalid(format!("{what}: unknown analytic formula '{other}'"))),
    };
    // Written so that NaN is refused too.
    if c.tolerance.is_nan() || c.tolerance <= 0.0 {
        return Err(invalid(format!("{what}: tolerance must be > 0")));
    }
    Ok(crate::scenario::Check { output: c.output.clone(), expected, tolerance: c.tolerance, absolute, description })
}

#[cfg(test)]
mod tests {
    use crate::scenario::Scenario;

    /// A sphere falling from rest under 10 m/s², stepped at 0.1 ms; outputs follow.
    const FALL: &str = r#"
[scenario]
name = "fall"
duration = 0.1
[numerics]
dt = 1.0e-4
gravity = [0.0, 0.0, -10.0]
[[material]]
name = "grain"
youngs_modulus = 1.0e6
poisson_ratio = 0.3
density = 1000.0
[[sphere]]
name = "ball"
position = [0.0, 0.0, 1.0]
radius = 0.005
material = "grain"
"#;

    /// With symplectic Euler the falling speed after step k is g·k·h, so the mean over the
    /// steps k0+1 … k0+n of a window is g·h·(k0 + (n+1)/2) exactly.
    #[test]
    fn block_mean_holds_the_mean_of_the_last_closed_window() {
        let outputs = r#"
[[output]]
name = "fall_speed"
particle = "ball"
quantity = "velocity"
component = "norm"
[[output]]
name = "acquired_speed"
block_mean_of = "fall_speed"
window = 0.01
[[output]]
name = "peak_acquired_speed"
running_max = "acquired_speed"
"#;
        let mut run = Scenario::from_toml_str(&format!("{FALL}{outputs}")).unwrap().build().unwrap();
        let (speed, acquired, peak) = (run.output_index("fall_speed").unwrap(), run.output_index("acquired_speed").unwrap(), run.output_index("peak_acquired_speed").unwrap());
        let (g, h) = (10.0, 1.0e-4);
        run.advance(0.0099).unwrap(); // 99 steps: no window closed yet
        assert_eq!(run.output(acquired).unwrap(), 0.0);
        run.advance(0.0151).unwrap(); // 250 steps: windows 1–100 and 101–200 closed
        assert!((run.output(speed).unwrap() - g * h * 250.0).abs() < 1e-12);
        let expected = g * h * (100.0 + 101.0 / 2.0);
        assert!((run.output(acquired).unwrap() - expected).abs() < 1e-12 * expected, "{} vs {expected}", run.output(acquired).unwrap());
        assert!((run.output(peak).unwrap() - expected).abs() < 1e-12 * expected);
    }

    #[test]
    fn block_mean_without_a_window_is_refused() {
        let text = format!("{FALL}[[output]]\nname = \"acquired\"\nblock_mean_of = \"time\"\n");
        let err = Scenario::from_toml_str(&text).unwrap().build().err().expect("refused");
        assert!(err.to_string().contains("needs window"), "{err}");
    }
}
