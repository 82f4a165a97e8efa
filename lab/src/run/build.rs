//! Building a run: a scenario file turned into a world, its input and output bindings and
//! its rigid drives, with the time step fixed.

use std::collections::BTreeMap;

use maizedem_core::{
    timestep, BondClass, Capacity, ClumpMass, ContactLawKind, Error as CoreError, GeometryBody, Interaction, LawKind, Material, Owned,
    PlasticParams, Shape, SphereDesc, Store, Vec3, ViscousParams, World, WorldBuffers, WorldConfig,
};

use super::bindings::{Binding, BodyQuantity, BondQuantity, Component, InputTarget, Inputs, Outputs};
use super::stepping::RigidDrive;
use crate::error::{LabError, Result};
use crate::scenario::{BondClassDef, ChainDef, GeometryDef, OutputDef, Scenario, ShapeDef, Strength, STANDARD_OUTPUTS};

/// A built scenario, before its inputs are applied.
pub(super) struct Built {
    pub(super) world: World<Owned>,
    pub(super) inputs: Inputs,
    pub(super) outputs: Outputs,
    pub(super) drives: Vec<RigidDrive>,
    /// Nominal sub-step (s).
    pub(super) dt: f64,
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
                return Err(LabError::invalid(format!("particle '{r}': chain '{chain}' has {count} spheres")));
            }
        }
        Err(LabError::invalid(format!("unknown particle '{r}' (a sphere name or chain:index)")))
    }
    fn geometry(&self, g: &str) -> Result<u32> {
        self.geometry.get(g).copied().ok_or_else(|| LabError::invalid(format!("unknown geometry '{g}'")))
    }
    fn material(&self, m: &str) -> Result<u16> {
        self.materials.get(m).copied().ok_or_else(|| LabError::invalid(format!("unknown material '{m}'")))
    }
    fn class(&self, c: &str) -> Result<u16> {
        self.classes.get(c).copied().ok_or_else(|| LabError::invalid(format!("unknown bond class '{c}'")))
    }
}

fn bond_class(c: &BondClassDef) -> BondClass {
    let strength = |s: &Strength| match s {
        Strength::Value(v) => *v,
        Strength::Named(_) => f64::INFINITY,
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
            None if c.viscous_time > 0.0 => LawKind::Viscous(ViscousParams { time_constant: c.viscous_time }),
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
    let dir = Vec3::from(c.direction).normalize();
    (0..c.count).map(move |k| Vec3::from(c.start) + dir * (c.spacing * k as f64))
}

/// A sum of counts that stops at `usize::MAX` instead of wrapping.
fn sum(counts: impl IntoIterator<Item = usize>) -> usize {
    counts.into_iter().fold(0, usize::saturating_add)
}

fn shape_count(g: &GeometryDef) -> usize {
    g.shapes.iter().map(|s| if let ShapeDef::Mesh { triangles, .. } = s { triangles.len() } else { 1 }).sum()
}

/// Build a scenario's world. Capacities are those of `[capacity]` where given; else the
/// particle, clump, body and shape counts are exact, bonds are counted (formation is
/// retried once with the number it reports), and contact lists get 16 and 8 slots per
/// particle.
///
/// The buffers must fit in `memory_budget` bytes ([`Capacity::check_memory`]), checked
/// before anything is allocated, and are allocated fallibly: a scenario asking for more
/// gets an error, never an abort of the host process.
pub(super) fn build(s: &Scenario, memory_budget: usize) -> Result<Built> {
    let f = s.file();
    // Saturating: the counts come from the file, and a sum that wrapped would pass the
    // memory check with a small capacity (a saturated one fails it).
    let particles = sum([f.spheres.len(), sum(f.chains.iter().map(|c| c.count)), sum(f.clumps.iter().map(|c| c.spheres.len()))]);
    let explicit_bonds = f.bonds.explicit.len().saturating_add(sum(f.chains.iter().filter(|c| c.bond_class.is_some()).map(|c| c.count.saturating_sub(1))));
    let formed_guess = if f.bonds.form.is_some() { particles.saturating_mul(6) } else { 0 };
    let mut cap = Capacity {
        particles,
        clumps: f.clumps.len(),
        bonds: f.capacity.bonds.unwrap_or(explicit_bonds.saturating_add(formed_guess)).max(1),
        contacts: f.capacity.contacts.unwrap_or(particles.saturating_mul(16).saturating_add(64)),
        geometry_contacts: f.capacity.geometry_contacts.unwrap_or(particles.saturating_mul(8).saturating_add(64)),
        geometry_bodies: f.geometry.len(),
        shapes: sum(f.geometry.iter().map(shape_count)),
    };
    cap.check_memory(memory_budget)?;
    match build_with(s, &cap) {
        Err(LabError::Core(CoreError::CapacityExceeded { store: Store::Bonds, needed, .. })) if f.capacity.bonds.is_none() => {
            cap.bonds = needed;
            cap.check_memory(memory_budget)?;
            build_with(s, &cap)
        }
        other => other,
    }
}

/// What a run may take for its world's buffers unless told otherwise: half the machine's
/// physical memory (Linux: `MemTotal` of /proc/meminfo), 4 GiB where that cannot be read.
pub fn default_memory_budget() -> usize {
    let total_kb = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        t.lines().find_map(|l| l.strip_prefix("MemTotal:").and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok()))
    });
    match total_kb {
        Some(kb) => usize::try_from(kb.saturating_mul(1024) / 2).unwrap_or(usize::MAX),
        None => 4 << 30,
    }
}

fn build_with(s: &Scenario, cap: &Capacity) -> Result<Built> {
    let f = s.file();
    let n = &f.numerics;
    let config = WorldConfig {
        gravity: Vec3::from(n.gravity),
        integrator: n.integrator.core(),
        density_scale: n.density_scale,
        skin: n.skin,
        seed: n.seed,
        check_time_step: true,
        clump_restitution: n.clump_restitution.core(),
        mesh_contacts: n.mesh_contacts.core(),
        contact_law: ContactLawKind::HertzMindlin,
        threads: 1,
        bonded_contacts: n.bonded_contacts,
        strength_distribution: n.strength_distribution.core(),
    };
    let mut w = World::new(WorldBuffers::try_with_capacity(cap)?, config)?;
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
            .map_err(|e| LabError::invalid(format!("material '{}': {e}", m.name)))?;
        names.materials.insert(m.name.clone(), id);
    }
    for i in &f.interactions {
        let (a, b) = (names.material(&i.materials[0])?, names.material(&i.materials[1])?);
        w.set_interaction(a, b, Interaction { restitution: i.restitution, static_friction: i.static_friction, rolling_friction: i.rolling_friction, modulus_scale: i.modulus_scale })
            .map_err(|e| LabError::invalid(format!("interaction {:?}: {e}", i.materials)))?;
    }
    for c in &f.bond_classes {
        let id = w.add_bond_class(bond_class(c)).map_err(|e| LabError::invalid(format!("bond class '{}': {e}", c.name)))?;
        names.classes.insert(c.name.clone(), id);
    }
    for sp in &f.spheres {
        let d = SphereDesc::new(Vec3::from(sp.position), sp.radius, names.material(&sp.material)?)
            .type_id(sp.type_id)
            .motion(sp.motion.core())
            .velocity(Vec3::from(sp.velocity))
            .angular_velocity(Vec3::from(sp.angular_velocity));
        let i = w.add_sphere(d).map_err(|e| LabError::invalid(format!("sphere {:?}: {e}", sp.name)))?;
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
                .map_err(|e| LabError::invalid(format!("chain '{}': {e}", c.name)))?;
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
        let id = w.add_clump(&centres, &radii, mat, c.type_id, mass, c.motion.core()).map_err(|e| LabError::invalid(format!("clump '{}': {e}", c.name)))?;
        w.set_clump_velocity(id, Vec3::from(c.velocity), Vec3::from(c.angular_velocity))?;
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
        let mut body = GeometryBody::at(Vec3::from(g.position), names.material(&g.material)?);
        body.velocity = Vec3::from(g.velocity);
        body.angular_velocity = Vec3::from(g.angular_velocity);
        let id = w.add_geometry_body(body)?;
        names.geometry.insert(g.name.clone(), id);
        for sh in &g.shapes {
            match sh {
                ShapeDef::Plane { point, normal } => {
                    w.add_shape(id, Shape::Plane { point: Vec3::from(*point), normal: Vec3::from(*normal) })?;
                }
                ShapeDef::Cylinder { center, axis, radius, length } => {
                    w.add_shape(id, Shape::Cylinder { center: Vec3::from(*center), axis: Vec3::from(*axis), radius: *radius, half_length: 0.5 * length })?;
                }
                ShapeDef::Mesh { vertices, triangles } => {
                    for t in triangles {
                        let vx = |k: usize| -> Result<Vec3> {
                            vertices.get(k).map(|v| Vec3::from(*v)).ok_or_else(|| LabError::invalid(format!("geometry '{}': vertex {k} missing", g.name)))
                        };
                        w.add_shape(id, Shape::Triangle { vertices: [vx(t[0])?, vx(t[1])?, vx(t[2])?] })?;
                    }
                }
            }
        }
    }
    for l in &f.loads {
        let i = names.particle(&l.particle)?;
        w.set_external_load(i, Vec3::from(l.force), Vec3::from(l.torque))?;
    }
    // Time step: given, or a fraction of the stability limit; checked against the limit
    // here, so a scenario with an unstable dt is refused when built, not at its first step.
    let limit = w.stability_limit();
    let dt = if n.dt > 0.0 { n.dt } else { timestep::safe_dt(&limit, n.dt_safety) };
    if !dt.is_finite() {
        return Err(LabError::invalid("no stability limit (no free particle); set numerics.dt"));
    }
    timestep::check_stable(dt, &limit)?;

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
            _ => return Err(LabError::invalid(format!("input '{}' drives nothing", i.name))),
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
            return Err(LabError::invalid(format!("output '{}' defined twice", o.name)));
        }
        output_names.push(o.name.clone());
        outputs.push(b);
    }
    let tool = match &f.scenario.tool {
        Some(t) => {
            let b = names.geometry(t)?;
            let axis = match f.scenario.tool_axis {
                Some(a) => Vec3::from(a).try_normalize(0.0).ok_or_else(|| LabError::invalid("scenario.tool_axis is zero"))?,
                None => w.geometry_bodies()[b as usize].velocity.try_normalize(0.0).unwrap_or_else(Vec3::z),
            };
            Some((b, axis, w.geometry_bodies()[b as usize].position))
        }
        None => None,
    };
    let mut drives = Vec::new();
    for d in &f.rigid_drives {
        let (first, count) = *names.chains.get(&d.chain).ok_or_else(|| LabError::invalid(format!("rigid drive: unknown chain '{}'", d.chain)))?;
        let ps = w.particles();
        drives.push(RigidDrive {
            particles: (first..first + count as u32).map(|i| (i, ps[i as usize].position, ps[i as usize].orientation)).collect(),
            center: Vec3::from(d.center),
            omega: Vec3::from(d.angular_velocity),
        });
    }
    Ok(Built {
        world: w,
        inputs: Inputs { names: input_names, targets: inputs },
        outputs: Outputs { names: output_names, bindings: outputs, derived: vec![0.0; derived], tool },
        drives,
        dt,
    })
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
        let k = existing_names.iter().position(|n| n == r).ok_or_else(|| LabError::invalid(format!("{what}: no earlier output '{r}'")))?;
        if matches!(existing[k], Binding::RunningMax { .. } | Binding::TimePositive { .. } | Binding::Sample { .. } | Binding::Change { .. }) {
            return Err(LabError::invalid(format!("{what}: cannot derive from the derived output '{r}'")));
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
        let at = o.at.ok_or_else(|| LabError::invalid(format!("{what}: change_of needs at")))?;
        return Ok(Binding::Change { of: reference(r)?, slot: slots(1), at });
    }
    if let Some(r) = &o.block_mean_of {
        let window = o.window.ok_or_else(|| LabError::invalid(format!("{what}: block_mean_of needs window (s)")))?;
        if !(window > 0.0 && window.is_finite()) {
            return Err(LabError::invalid(format!("{what}: window {window} s must be > 0 and finite")));
        }
        return Ok(Binding::BlockMean { of: reference(r)?, slot: slots(3), window });
    }
    if let Some(r) = &o.sample_of {
        let at = o.at.ok_or_else(|| LabError::invalid(format!("{what}: sample_of needs at")))?;
        return Ok(Binding::Sample { of: reference(r)?, slot: slots(1), at });
    }
    let bond_q = || -> Result<BondQuantity> {
        Ok(match o.quantity.as_str() {
            "axial_force" => BondQuantity::Axial,
            "shear_force" => BondQuantity::Shear,
            "moment" => BondQuantity::Moment,
            "tensile_stress" => BondQuantity::Tensile,
            "intact" => BondQuantity::Intact,
            other => return Err(LabError::invalid(format!("{what}: unknown bond quantity '{other}'"))),
        })
    };
    if let Some(b) = o.bond {
        if b >= w.bonds().len() {
            return Err(LabError::invalid(format!("{what}: bond {b} does not exist ({} bonds)", w.bonds().len())));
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
        let index = *names.clumps.get(cn).ok_or_else(|| LabError::invalid(format!("{what}: unknown clump '{cn}'")))?;
        let cl = &w.clumps()[index as usize];
        return Ok(Binding::Clump { index, q, c, x0: cl.position, q0: cl.orientation });
    }
    Err(LabError::invalid(format!("{what}: say what it measures (particle, geometry, clump, bond, all_bonds, running_max, time_positive, sample_of, change_of, ratio_of or block_mean_of)")))
}

