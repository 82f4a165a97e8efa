//! RU — the header row unit (thesis 5.5, chapter 8): the whole plant in the field, its stump
//! in the cylindrical–conical support, passing through one row unit of a maize header.
//!
//! **Plant.** The stalk N-1 … N-11 (every internode and node, [`segment`]) standing on the
//! soil (Z = 0 at the lower side of N-1, axis X = Y = 0; the segment's x is world Z, its
//! (y, z) world (X, Y), as in ED), the shank (Table 5.2) on IN-6 and the hanging ear
//! ([`hang`]; its centre of mass 93.99 cm above the soil) on the +X side. Bonds as in ED
//! (stalk–shank, shank, shank–ear fails in tension/bending) plus the whole stalk's own.
//! Gravity −Z (9.81 m/s², 5.5).
//!
//! **Support** (5.5, Figure 5.11(a)): a fixed body `support` — the soil plane Z = 0, a
//! 24-facet bore (data/row_unit.toml [support]: d 30 mm, or a hair wider than our stump if
//! that is wider; 25 mm deep) and a conical mouth (30°, 40 mm). Every sphere whose centre
//! lies in the bore carries a load of 8.77 N down (`load` `support{k}`, 5.5).
//!
//! **Row unit** (data/row_unit.toml; every dimension assumed, the speeds the thesis's):
//! geometry bodies, all travelling +Y at the forward speed:
//! `roller_left` / `roller_right` (core cylinder, 4 knives, conical tip; axes along Y at
//! X = ∓47.5 mm, turning so that their inner sides move down: ω_y = +ω / −ω), `deck`
//! (two deck plates with the 25 mm slot, and the row divider's V), `chopper` (2 blades
//! about a vertical axis beside the row, ω_z > 0: tips cross the slot moving rearward),
//! `chain_left_front`, `chain_left_rear`, `chain_right_front`, `chain_right_rear` (the
//! gathering chains' lugs on their sprockets; inner sides move rearward at the chain speed).
//!
//! **Inputs** (scenario level, one per body component: `<body>.vy`, `<body>.wy`/`.wz`).
//! The named machine inputs (`forward_speed`, `stalk_roller_speed`, `chopper_speed`,
//! `chain_speed`) and outputs are those of [`driver::RowUnit`], which also settles the plant
//! and saves the settled state (docs/row_unit.md).
//!
//! **Options.** `stalk` = `flexible` (default: the bonded plant) | `rigid` (every stalk
//! sphere Fixed, no stalk bonds, no core, no support loads: only the shank and the ear move;
//! a cheap check of the unit's bookkeeping, as ED's `stalk=rigid`); `gap` (mm, default
//! data/row_unit.toml [machine] initial_distance_mm): the rollers' front ends' distance to
//! the stalk surface at the start; `support_load` = `all` (default: 8.77 N on every sphere in
//! the bore, 5.5) | `skin` (not on the core spheres, which the load pushes through the
//! stump's weak core bonds: docs/row_unit.md); `resolution`, `set`, `seed`, `pith` (default 0 here: Section B hollow as in
//! the thesis; with the pith the whole plant needs 33 materials, over the engine's 32); `lead` (s, default 0):
//! the unit starts `lead` × forward speed farther away, so that a plain run (CLI) settles
//! the plant for `lead` s before the unit arrives (the thesis: 0.25 s); the driver settles
//! with the unit standing instead. `rate` and `mass` are refused (the passage is a dynamic
//! process at the machine's speeds; `mass` would change it).

pub mod driver;
pub mod parts;

use std::f64::consts::PI;

use super::common::Options;
use crate::error::{LabError, Result};
use crate::plant::{hang, segment, Ear, Layout, ParameterSet, Shank, ShankSite};
use crate::scenario::{BondsDef, ClumpDef, FormDef, FormRule, GeometryDef, InputDef, LoadDef, Meta, MotionDef, Numerics, OutputDef, ScenarioFile, ShapeDef, SphereDef};

/// Type id of shank sphere #1 (bonded to the IN-6 skin), #2…#9, #10, and of the ear (as ED).
pub use super::ed::{TYPE_EAR, TYPE_SHANK, TYPE_SHANK_BASE, TYPE_SHANK_TIP};
use super::ed::{shank_and_ear, ShankAndEar};

/// The row-unit data (data/row_unit.toml).
pub fn data() -> Result<toml::Table> {
    toml::from_str(include_str!("../../../../data/row_unit.toml")).map_err(|e| LabError::Parse(format!("data/row_unit.toml: {e}")))
}

/// A number from a section of data/row_unit.toml.
pub fn number(t: &toml::Table, section: &str, key: &str) -> Result<f64> {
    let v = t.get(section).and_then(|s| s.get(key)).ok_or_else(|| LabError::Invalid(format!("data/row_unit.toml: [{section}] {key} missing")))?;
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64)).ok_or_else(|| LabError::Invalid(format!("data/row_unit.toml: [{section}] {key} is not a number")))
}

/// The machine's speeds (SI): forward (m/s), stalk rollers (rad/s), chopper (rad/s),
/// gathering chains (m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Speeds {
    /// Forward speed of the unit (m/s).
    pub forward: f64,
    /// Stalk-roller angular speed (rad/s), + = inner sides moving down.
    pub roller: f64,
    /// Chopper angular speed (rad/s), + = tips crossing the slot rearward.
    pub chopper: f64,
    /// Gathering-chain speed (m/s), + = inner strands moving rearward.
    pub chain: f64,
}

/// rpm → rad/s.
pub fn rpm(x: f64) -> f64 {
    x * 2.0 * PI / 60.0
}

impl Speeds {
    /// The thesis's speeds (5.5): 2 m/s, 400 rpm, 3500 rpm, 4 m/s.
    pub fn thesis() -> Result<Speeds> {
        let d = data()?;
        Ok(Speeds {
            forward: number(&d, "machine", "forward_speed_m_per_s")?,
            roller: rpm(number(&d, "machine", "stalk_roller_speed_rpm")?),
            chopper: rpm(number(&d, "machine", "chopping_blade_speed_rpm")?),
            chain: number(&d, "machine", "gathering_chain_speed_m_per_s")?,
        })
    }
    /// All zero (the unit standing).
    pub const STILL: Speeds = Speeds { forward: 0.0, roller: 0.0, chopper: 0.0, chain: 0.0 };
}

/// The moving bodies and how each follows the speeds: (name, what its spin axis is, the
/// spin per unit of `Speeds` field: `Roller(sign)`, `Chopper`, `Sprocket(sign / r_pitch)`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Spin {
    /// A stalk roller: ω_y = sign × roller speed.
    Roller(f64),
    /// The chopper: ω_z = chopper speed.
    Chopper,
    /// A chain sprocket: ω_z = factor × chain speed (factor = ±1 / pitch radius).
    Sprocket(f64),
    /// No spin (deck plates and divider).
    None,
}

/// The moving bodies in geometry order (the fixed `support` is first, body 0).
pub fn bodies() -> Result<Vec<(&'static str, Spin)>> {
    let d = data()?;
    let rp = number(&d, "gathering_chains", "sprocket_pitch_radius_mm")? * 1e-3;
    Ok(vec![
        ("roller_left", Spin::Roller(1.0)),
        ("roller_right", Spin::Roller(-1.0)),
        ("deck", Spin::None),
        ("chopper", Spin::Chopper),
        ("chain_left_front", Spin::Sprocket(-1.0 / rp)),
        ("chain_left_rear", Spin::Sprocket(-1.0 / rp)),
        ("chain_right_front", Spin::Sprocket(1.0 / rp)),
        ("chain_right_rear", Spin::Sprocket(1.0 / rp)),
    ])
}

impl Spin {
    /// The body's angular velocity at `s`.
    pub fn omega(self, s: &Speeds) -> [f64; 3] {
        match self {
            Spin::Roller(sign) => [0.0, sign * s.roller, 0.0],
            Spin::Chopper => [0.0, 0.0, s.chopper],
            Spin::Sprocket(f) => [0.0, 0.0, f * s.chain],
            Spin::None => [0.0; 3],
        }
    }
    /// The world axis index of the spin (1 = Y, 2 = Z), None without spin.
    pub fn axis(self) -> Option<usize> {
        match self {
            Spin::Roller(_) => Some(1),
            Spin::Chopper | Spin::Sprocket(_) => Some(2),
            Spin::None => None,
        }
    }
}

/// Name of the support load on support sphere k.
pub fn support_load(k: usize) -> String {
    format!("support{k}")
}

/// Merge bond classes equal in every field but the name into the first of them, renaming
/// them in the rules and the explicit bonds: the whole plant has 34 classes, two over the
/// engine's MAX_BOND_CLASSES (32). With the calibrated sets `stalk_shank` equals `node`
/// (both unbreakable: nothing is lost) and each Section A internode's `skin_core` equals its
/// `core`, so their broken bonds are counted together under `core.IN-p`. Returns the
/// (merged, kept) names.
pub fn merge_identical_classes(classes: &mut Vec<crate::scenario::BondClassDef>, rules: &mut [FormRule], explicit: &mut [(String, String, String)]) -> Result<Vec<(String, String)>> {
    let key = |c: &crate::scenario::BondClassDef| {
        let mut c = c.clone();
        c.name.clear();
        toml::Value::try_from(&c).map(|v| v.to_string()).map_err(|e| LabError::Invalid(format!("bond class {}: {e}", c.name)))
    };
    let mut kept: Vec<(crate::scenario::BondClassDef, String)> = Vec::new();
    let mut rename: Vec<(String, String)> = Vec::new();
    for c in classes.drain(..) {
        let k = key(&c)?;
        match kept.iter().find(|(_, kk)| *kk == k) {
            Some((first, _)) => rename.push((c.name.clone(), first.name.clone())),
            None => kept.push((c, k)),
        }
    }
    *classes = kept.into_iter().map(|(c, _)| c).collect();
    let to = |n: &mut String| {
        if let Some((_, t)) = rename.iter().find(|(f, _)| f == n) {
            *n = t.clone();
        }
    };
    rules.iter_mut().for_each(|r| to(&mut r.class));
    explicit.iter_mut().for_each(|e| to(&mut e.2));
    Ok(rename)
}

/// Build the RU scenario.
pub fn build(o: &Options) -> Result<ScenarioFile> {
    o.only(&["lead", "gap", "stalk", "support_load", "ear_restitution"])?;
    let load_core = o.choice("support_load", &["all", "skin"])? == "all";
    let rigid = o.choice("stalk", &["flexible", "rigid"])? == "rigid";
    if o.rate.is_some() || o.mass != 1.0 {
        return Err(LabError::Invalid("RU: rate and mass are not options of the row unit (a dynamic passage at the machine's speeds)".into()));
    }
    let lead = match o.extra.get("lead") {
        None => 0.0,
        Some(v) => v.parse::<f64>().ok().filter(|x| x.is_finite() && *x >= 0.0).ok_or_else(|| LabError::Invalid(format!("RU lead = '{v}' is not a time ≥ 0 (s)")))?,
    };
    // Section B hollow (the thesis's model) unless asked: with the pith the whole plant
    // needs 33 materials, one more than the engine's MAX_MATERIALS (32).
    let mut o = o.clone();
    o.pith.get_or_insert(false);
    let o = &o;
    let d = data()?;
    let mm = 1e-3;
    let n = |s: &str, k: &str| number(&d, s, k);
    let gap0 = match o.extra.get("gap") {
        None => n("machine", "initial_distance_mm")? * mm,
        Some(v) => v.parse::<f64>().ok().filter(|x| x.is_finite() && *x > 0.0).ok_or_else(|| LabError::Invalid(format!("RU gap = '{v}' is not a distance > 0 (mm)")))? * mm,
    };
    if n("stalk_rollers", "inclination_deg")? != 0.0 {
        return Err(LabError::Invalid("data/row_unit.toml: only horizontal stalk rollers (inclination_deg = 0) are built".into()));
    }
    let speeds = Speeds::thesis()?;
    let set = ParameterSet::load(&o.set)?;
    let clump_restitution = o.ear_restitution(&set)?;
    let plant = o.plant(&set)?;
    let ear = Ear::load()?;
    let shank = Shank::load()?;
    let res = o.resolution;
    let g = n("settling", "gravity_m_per_s2")?;

    // ---------------------------------------------------------------- plant
    let layout = Layout::new(&plant, res, set.eta)?;
    let mut seg = segment(&set, &plant, res, layout.node_position(1)?, layout.node_position(11)?, o.seed)?;
    seg.merge_identical_materials();
    let shift = layout.node_centre[0] - 0.5 * layout.nodes[0].particle_diameter; // 0: soil at N-1's lower side
    let g6 = layout.internodes[5];
    let in6_lo = layout.internode_start[5] - shift;
    let site = ShankSite { skin_radius: 0.5 * g6.outer_diameter, skin_particle_diameter: g6.particle_diameter, span: (in6_lo, in6_lo + g6.length) };
    let hanging = hang(&ear, &shank, set.eta, &site, ear.cm_height - shift)?;
    let rs = hanging.shank_radius;

    let shank_mat = set.shank()?;
    let ear_mat = set.ear()?;
    let steel = set.steel()?;
    let mut spheres = Vec::new();
    let name = |k: usize| format!("shank{k}");
    let m = shank.centres.len();
    // #10 first (particle 0, its bond with ear sphere 1 is bond 0, as in ED), #1…#9, the stalk.
    for k in std::iter::once(m - 1).chain(0..m - 1) {
        let type_id = if k == 0 { TYPE_SHANK_BASE } else if k == m - 1 { TYPE_SHANK_TIP } else { TYPE_SHANK };
        spheres.push(SphereDef { name: Some(name(k + 1)), position: hanging.shank[k], radius: rs, material: shank_mat.name.clone(), type_id, motion: MotionDef::Free, velocity: [0.0; 3], angular_velocity: [0.0; 3] });
    }
    let bore_depth = n("support", "bore_depth_mm")? * mm;
    let mut loads = Vec::new();
    let f_support = n("support", "downward_force_per_particle_N")?;
    let mut r_stump: f64 = 0.0;
    // Rigid: the core is unreachable inside the fixed skin and is left out (as ED).
    for s in seg.spheres.iter().filter(|s| !(rigid && s.type_id % 10 == 3)) {
        let mut s = s.clone();
        s.position = [s.position[1], s.position[2], s.position[0] - shift];
        if rigid {
            s.motion = MotionDef::Fixed;
        } else if s.position[2] < bore_depth && (load_core || s.type_id % 10 != 3) {
            let k = loads.len();
            s.name = Some(support_load(k));
            loads.push(LoadDef { name: support_load(k), particle: support_load(k), force: [0.0, 0.0, -f_support], torque: [0.0; 3] });
            r_stump = r_stump.max(s.position[0].hypot(s.position[1]) + s.radius);
        }
        spheres.push(s);
    }
    let stalk_count = spheres.len() - m;
    let ShankAndEar { materials, interactions, mut bond_classes, mut rules, mut explicit } = shank_and_ear(&set, &mut seg, &shank_mat, &ear_mat, rigid, m, name)?;
    let merged = merge_identical_classes(&mut bond_classes, &mut rules, &mut explicit)?;

    // ---------------------------------------------------------------- support
    let r_bore = (0.5 * n("support", "bore_diameter_mm")? * mm).max(r_stump + 0.05 * mm);
    let support_shapes = parts::support(r_bore, bore_depth, n("support", "cone_half_angle_deg")?.to_radians(), n("support", "cone_height_mm")? * mm, n("support", "facets")? as usize);

    // ---------------------------------------------------------------- row unit
    let r_tip = 0.5 * n("stalk_rollers", "diameter_over_knives_mm")? * mm;
    let r_core = r_tip - n("stalk_rollers", "knife_height_mm")? * mm;
    let knives = n("stalk_rollers", "knives")? as usize;
    let knife_t = n("stalk_rollers", "knife_thickness_mm")? * mm;
    let length = n("stalk_rollers", "length_mm")? * mm;
    let cone = n("stalk_rollers", "cone_length_mm")? * mm;
    let half_c = 0.5 * n("stalk_rollers", "centre_distance_mm")? * mm;
    let phase = n("stalk_rollers", "knife_phase_deg")?.to_radians();
    let z_axis = n("stalk_rollers", "axis_height_mm")? * mm;
    // The stalk's radius at the rollers' height: its spheres' largest reach there.
    let r_here = seg.spheres.iter().filter(|s| (s.position[0] - shift - z_axis).abs() < r_tip).map(|s| s.position[1].hypot(s.position[2]) + s.radius).fold(0.0, f64::max);
    let y0 = -(r_here + gap0) - lead * speeds.forward;

    let gap = n("deck_plates", "gap_mm")? * mm;
    let z_deck = z_axis + n("deck_plates", "height_above_roller_axis_mm")? * mm;
    let (pw, pt, pl) = (n("deck_plates", "width_mm")? * mm, n("deck_plates", "thickness_mm")? * mm, n("deck_plates", "length_mm")? * mm);
    let (mouth, dl, dh) = (0.5 * n("row_divider", "mouth_width_mm")? * mm, n("row_divider", "length_mm")? * mm, n("row_divider", "height_mm")? * mm);
    let h = 0.5 * gap;
    let deck_shapes = vec![
        parts::aabb([h, -pl, -pt], [h + pw, 0.0, 0.0]),
        parts::aabb([-h - pw, -pl, -pt], [-h, 0.0, 0.0]),
        parts::quad([[h, 0.0, 0.0], [mouth, dl, 0.0], [mouth, dl, dh], [h, 0.0, dh]]),
        parts::quad([[-h, 0.0, 0.0], [-mouth, dl, 0.0], [-mouth, dl, dh], [-h, 0.0, dh]]),
    ];

    let (cr, cb) = (n("chopping_blade", "radius_mm")? * mm, n("chopping_blade", "blades")? as usize);
    let cw = n("chopping_blade", "width_mm")? * mm;
    let chopper_pos = [n("chopping_blade", "axis_offset_x_mm")? * mm, y0 + n("chopping_blade", "axis_u_mm")? * mm, z_axis - n("chopping_blade", "below_roller_axis_mm")? * mm];
    let chopper_shapes = parts::rotor(cb, 0.03, cr, cw, true, 0.0);

    let rp = n("gathering_chains", "sprocket_pitch_radius_mm")? * mm;
    let lug_len = n("gathering_chains", "lug_height_mm")? * mm;
    let (lugs, lug_h) = (n("gathering_chains", "lug_count")? as usize, n("gathering_chains", "lug_width_mm")? * mm);
    let sx = n("gathering_chains", "sprocket_x_mm")? * mm;
    let z_chain = z_deck + n("gathering_chains", "height_above_deck_mm")? * mm;
    // Lugs reach from the slot edge's inner side: tip at |X| = sx − (rp + lug_len − 10 mm - ...).
    let lug_r1 = sx - (h - 5.0 * mm);
    let lug_shapes = parts::rotor(lugs, lug_r1 - lug_len, lug_r1, lug_h, false, 0.0);
    if lug_r1 - lug_len <= 0.0 || (rp - lug_r1).abs() > lug_len {
        return Err(LabError::Invalid(format!("data/row_unit.toml: the chain lugs (r {:.1}…{:.1} mm) do not fit the sprocket (pitch r {:.1} mm)", (lug_r1 - lug_len) / mm, lug_r1 / mm, rp / mm)));
    }

    let mut geometry = vec![GeometryDef { name: "support".into(), material: steel.name.clone(), position: [0.0; 3], velocity: [0.0; 3], angular_velocity: [0.0; 3], shapes: support_shapes }];
    let mut inputs = Vec::new();
    for (body, spin) in bodies()? {
        let (position, shapes): ([f64; 3], Vec<ShapeDef>) = match body {
            "roller_left" => ([-half_c, y0, z_axis], parts::roller(r_core, r_tip, knives, knife_t, length, cone, 0.0)),
            "roller_right" => ([half_c, y0, z_axis], parts::roller(r_core, r_tip, knives, knife_t, length, cone, phase)),
            "deck" => ([0.0, y0, z_deck], deck_shapes.clone()),
            "chopper" => (chopper_pos, chopper_shapes.clone()),
            "chain_left_front" => ([-sx, y0 + n("gathering_chains", "front_sprocket_u_mm")? * mm, z_chain], lug_shapes.clone()),
            "chain_left_rear" => ([-sx, y0 + n("gathering_chains", "rear_sprocket_u_mm")? * mm, z_chain], lug_shapes.clone()),
            "chain_right_front" => ([sx, y0 + n("gathering_chains", "front_sprocket_u_mm")? * mm, z_chain], lug_shapes.clone()),
            "chain_right_rear" => ([sx, y0 + n("gathering_chains", "rear_sprocket_u_mm")? * mm, z_chain], lug_shapes.clone()),
            other => return Err(LabError::Invalid(format!("RU: no shapes for body {other}"))),
        };
        let w = spin.omega(&speeds);
        geometry.push(GeometryDef { name: body.into(), material: steel.name.clone(), position, velocity: [0.0, speeds.forward, 0.0], angular_velocity: w, shapes });
        inputs.push(InputDef { name: format!("{body}.vy"), geometry: Some(body.into()), particle: None, quantity: "velocity".into(), component: "y".into(), start: speeds.forward, description: format!("{body}: forward velocity (m/s)") });
        if let Some(a) = spin.axis() {
            let c = if a == 1 { "y" } else { "z" };
            inputs.push(InputDef { name: format!("{body}.w{c}"), geometry: Some(body.into()), particle: None, quantity: "angular_velocity".into(), component: c.into(), start: w[a], description: format!("{body}: angular velocity about {c} (rad/s)") });
        }
    }

    // ---------------------------------------------------------------- outputs
    let probe = super::common::probe;
    let mut outputs: Vec<OutputDef> = Vec::new();
    for (body, spin) in bodies()? {
        if let Some(a) = spin.axis() {
            let c = if a == 1 { "y" } else { "z" };
            outputs.push(OutputDef { geometry: Some(body.into()), quantity: "torque".into(), component: Some(c.into()), ..probe(&format!("{body}.torque_{c}"), "N·m", &format!("reaction torque of the plant on {body} about its axis ({c}); opposite to its spin when it resists")) });
        }
        outputs.push(OutputDef { geometry: Some(body.into()), quantity: "work".into(), ..probe(&format!("{body}.work"), "J", &format!("work done by {body} on the plant")) });
    }
    outputs.push(OutputDef { clump: Some("ear".into()), quantity: "force".into(), component: Some("norm".into()), ..probe("ear.force", "N", "total force on the ear, weight included (the driver's ear_force is without the weight)") });
    outputs.push(OutputDef { clump: Some("ear".into()), quantity: "velocity".into(), component: Some("norm".into()), ..probe("ear.speed", "m/s", "speed of the ear's centre of mass") });
    outputs.push(OutputDef { clump: Some("ear".into()), quantity: "position".into(), component: Some("z".into()), ..probe("ear.z", "m", "height of the ear's centre of mass") });

    let description = format!(
        "Header row unit (5.5, chapter 8): whole plant N-1…N-11 ({} stalk: {stalk_count} spheres, {} in the support with {f_support} N down each), shank on IN-6, ear clump; support bore r {:.2} mm, depth {:.0} mm; \
         rollers r {:.0}/{:.0} mm × {:.0} mm at {:.0} mm above the soil, deck plates {:.0} mm gap at {:.0} mm, chopper r {:.0} mm; the unit {:.1} mm from the stalk (lead {lead} s), \
         {} m/s forward, rollers {:.0} rpm, chopper {:.0} rpm, chains {} m/s; gravity {g}; parameter set {}; bond classes merged (equal): {}",
        if rigid { "rigid" } else { "flexible" },
        loads.len(),
        r_bore / mm,
        bore_depth / mm,
        r_core / mm,
        r_tip / mm,
        length / mm,
        z_axis / mm,
        gap / mm,
        z_deck / mm,
        cr / mm,
        -(y0 + r_here) / mm,
        speeds.forward,
        speeds.roller * 60.0 / (2.0 * PI),
        speeds.chopper * 60.0 / (2.0 * PI),
        speeds.chain,
        o.set,
        merged.iter().map(|(a, b)| format!("{a} → {b}")).collect::<Vec<_>>().join(", ")
    );
    Ok(ScenarioFile {
        scenario: Meta {
            name: format!("RU?resolution={}&set={}&seed={}&lead={lead}&gap={}&stalk={}&support_load={}{}{}", res.name(), o.set, o.seed, gap0 / mm, if rigid { "rigid" } else { "flexible" }, if load_core { "all" } else { "skin" }, o.pith_suffix(), o.ear_restitution_suffix()),
            description,
            duration: lead + 0.3,
            tool: Some("roller_left".into()),
            tool_axis: Some([0.0, 1.0, 0.0]),
        },
        numerics: Numerics { dt: 0.0, dt_safety: 0.5, skin: if rigid { 5e-3 } else { 0.0 }, gravity: [0.0, 0.0, -g], density_scale: 1.0, seed: o.seed, clump_restitution, mesh_contacts: set.mesh_contacts(), ..Numerics::default() },
        capacity: Default::default(),
        materials,
        interactions,
        bond_classes,
        spheres,
        chains: Vec::new(),
        clumps: vec![ClumpDef { name: "ear".into(), spheres: hanging.ear, material: ear_mat.name.clone(), type_id: TYPE_EAR, mass: Some(ear.mass), motion: MotionDef::Free, velocity: [0.0; 3], angular_velocity: [0.0; 3] }],
        bonds: BondsDef { form: Some(FormDef { eta: set.eta, rules }), explicit },
        geometry,
        loads,
        rigid_drives: Vec::new(),
        inputs,
        outputs,
        checks: Vec::new(),
    })
}
