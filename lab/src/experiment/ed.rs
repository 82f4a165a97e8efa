//! ED — ear detachment (3.5, 4.2.6, 5.2.3, 6.1.4, 7.2): deck plates with a 25 mm slot, closed
//! at the ear's end by a front plate, move up along the stalk at 600 mm/min × `rate` and lift
//! a hanging ear until the shank–ear bond breaks. Detachment force = the peak tool force
//! before the break.
//!
//! **Specimen.** The stalk from the centre plane of N-5 to that of N-7: N-5, IN-5 (Section A,
//! skin + core), N-6, IN-6 (Section B, hollow), N-7, built by [`segment`]. The shank: 10
//! spheres of d = 10.5 mm on the Table 5.2 curve; the ear: one clump of the 23 spheres of
//! Table 5.3 (214.6 g).
//!
//! **Frame (ours).** Z up along the stalk axis (the stalk stands), Z = 0 at the lower side of
//! N-5; the stalk axis is X = Y = 0. The segment's axis +x is world Z, its (y, z) are world
//! (X, Y) (a cyclic permutation, a proper rotation), so IN-6 skin column 0 lies on +X. The
//! shank and the ear lie in the X–Z plane (Y = 0), on the +X side. Gravity −Z.
//!
//! **Shank and ear** ([`hang`](crate::plant::hang), which says how Table 5.2's frame is read
//! and how the ear is tilted): the shank grows from IN-6, its sphere #1 on the skin envelope;
//! the ear hangs from #10 with its centre of mass 9.42 cm from the stalk axis (≈ 61° below
//! horizontal, coarse) and 93.99 cm above the soil, taking the soil at the lower side of N-1
//! (no stump; assumed) — #1 lands about 3/4 up IN-6 and the ear tip near N-6; the height is
//! clamped to keep #1 a layer away from the nodes. Bonds: #1 with every IN-6 skin sphere
//! within η (r_a + r_b) (formation, class `stalk_shank`), #k–#k+1 (explicit, class `shank`;
//! #9–#10 are 5 mm apart, Table 5.2), #10 with ear sphere 1 (formation, class `shank_ear`,
//! tension + bending stress E.40 against S_T; the others are unbreakable). #10 sits about
//! 2.7 mm (surface to surface) behind the ear's butt: within η reach of sphere 1 only.
//!
//! **Apparatus.** A U-shaped steel deck, one geometry body `deck` moving +Z from 10 mm below
//! the lowest point of the ear ([ED] start_position) for the [ED] stroke (250 mm); tool =
//! `deck`, tool_axis +Z. Its parts (boxes, data/apparatus.toml [ED]; the thesis prints no
//! dimension — its CAD model was imported unchanged, 5.2.3 — so every size is assumed there):
//! two side (deck) plates 250 × 120 × 5 mm at |Y| ≥ 12.5 mm, X from −50 to 200 mm: the stalk
//! (N-5 d = 20.9 mm) and the shank pass through the 25 mm slot, the ear (d = 47.5 mm) cannot;
//! and the front plate, which closes the slot (|Y| ≤ 12.5 mm, coplanar, 5 mm thick) from
//! X = 110 mm — beyond the 103 mm reach of the shank stretched straight along the slot —
//! to the plates' far end. The hanging ear's tip (X ≈ 130 mm) is its lowest point, so it
//! first lies on the front plate (6.1.4: "the maize ear lays on the front plate"), then slides
//! to the side plates and stretches the shank (6.1.4, Figure 6.7(d)). `front_plate=none`
//! keeps the open slot of before: the narrow tip spheres (r < 12.5 mm) dip into it and the
//! slot edges catch the ear near its tip (first contact ≈ 19 mm instead of 10 mm).
//!
//! What the front plate does (coarse, rate 3): with friction 0.9 and the ear 61.5° below
//! horizontal, the contact force on the tip lies inside the friction cone along the line to
//! the shank, so the ear is first wedged: lifted without turning, pressed along its axis
//! into the shank (bond in compression), the force rising about linearly (6.1.4's lifting
//! section). `set=reference` (shank E_B 400 MPa) breaks there, through the bending term of
//! E.40 with the bond in compression. With 7.2's 200 MPa (`set=calibrated-thesis`, and
//! `set=calibrated-coarse`, the default: S_T fitted by `calibrate --ed-only`, the ear damped
//! as one body) the ear slips out of the wedge, turns up on the front plate, lies on the side
//! plates, stands up on its butt across the slot and stretches the shank until the bond
//! breaks, mostly in bending. Pure tension could not give the thesis's 457 N anyway:
//! N/A = S_T at 3.5 kN (40 MPa × π (5.25 mm)²). The forces and deck positions of each set,
//! with and without the plate: docs/numerics.md, "ED: what the front plate does".
//!
//! **Stalk** (`stalk=`): `rigid` (default) — every stalk sphere Fixed, no stalk bonds, the
//! IN-5 core left out (unreachable inside the fixed skin); the shank is bonded to fixed skin
//! spheres. dt ≈ 6e-6 s (set by the shank). `clamped` — the flexible stalk of the thesis
//! with the spheres whose centre lies in the lowest 20 mm (N-5 and the first IN-5 layers,
//! skin and core) Fixed (clamp length assumed; [ED] clamp_location "lower end of IN-5 held
//! fixed"). Its dt is 3.5e-7 s (IN-5 skin and node–core bonds) and its steps are costly
//! (20 k bonds, and list rebuilds every ~10 steps once the plates hit the ear), so any run
//! ≲ 60 s needs ~20 m/s: not quasi-static (the plates hit the ear with ~200 kN at rate
//! 2000). Step costs of both:
//! docs/numerics.md, "ED: the cost of a step".
//!
//! **Probes.** `tool_force`, `broken_bonds.shank_ear` (standard); bond 0 is the shank–ear
//! bond (#10 is particle 0 and its only formation partner is ear sphere 1; formation runs over
//! pairs (i, j > i) in particle order before the explicit bonds — checked by a test):
//! `shank_ear_axial`, `shank_ear_stress` (E.40), `shank_ear_intact`; `attached_tool_force` =
//! tool_force ÷ intact (the ratio output is 0 when the divisor is 0, so it is the tool force
//! while attached, 0 after), `acquired_attached_force` = its mean over each sample of the
//! testing machine (100 Hz, [ED] acquisition_rate_hz, over the same deck travel: 1/rate of
//! the period in our faster run), `detachment_force` = the running max of that (the peak
//! force the machine recorded before the break: the detachment force), and
//! `detachment_force_instant` = the running max of the every-step force. The two differ by
//! the sub-sample impacts: the plates' first touch on the ear (∝ v^1.2, ≈ 50–90 N at the
//! default rate) and, with the front plate, the ear slipping out of its wedge onto the plate
//! (a spike of well under a sample, above the force recorded at the break: docs/numerics.md,
//! "ED: the wedge-slip spike"). `detachment_displacement` = the
//! deck travel at the break; `peak_tool_force` = running max of tool_force over the whole run
//! (after the break it catches the loose ear's impacts); peaks of the bond's axial force and
//! stress; the ear's vertical velocity, lift and turn; `quasi_static_index` (16 probes, the
//! FMU's limit).
//!
//! **Options.** `resolution`, `set`, `rate` (default [`DEFAULT_RATE`], `stalk=clamped`
//! [`DEFAULT_RATE_CLAMPED`]), `mass`, `seed`, `stalk` = `rigid` | `clamped`, `gravity` =
//! `off` (default) | `on` (9.81 m/s², −Z), `front_plate` = `on` (default) | `none` (the open
//! slot of the set-up before the front plate). Gravity is off because the thesis's ED runs
//! had none (5.3: "the only external loading … came from the displacement of the plunger")
//! and because the Table 5.2 / ear placement is the shape under the ear's weight, built
//! stress-free here:
//! with gravity on the ear sags a further ~6.6 mm and swings before the plates arrive (and
//! falls freely after the break, which costs steps); its weight, 2.1 N, is ~1 % of the forces.
//! `internode` is not used (the specimen is always IN-5 + IN-6).
//!
//! Integrator: symplectic Euler at 0.5 of the stability limit; bond damping ι of the set.

use super::common::{apparatus, number, probe, quasi_static_probe, Options};
use crate::error::{LabError, Result};
use crate::plant::{hang, segment, BondKind, Ear, Layout, ParameterSet, Shank, ShankSite, StalkSegment};
use crate::scenario::{BondClassDef, BondsDef, ClumpDef, FormRule, GeometryDef, InteractionDef, MaterialDef, Meta, MotionDef, Numerics, OutputDef, ScenarioFile, ShapeDef, SphereDef};

/// Default loading-rate factor (deck speed 600 mm/min × rate) of `stalk=rigid` (the
/// default): 0.03 m/s, 1.37 M steps over the 250 mm stroke; the plates' first impact on the
/// ear (∝ v^1.2) stays below the pre-break peak (at rate 5 it did not, without the front
/// plate). Run times and figures: docs/numerics.md, "ED loading rate, `stalk=rigid`".
pub const DEFAULT_RATE: f64 = 3.0;
/// Default loading-rate factor of `stalk=clamped`: 20 m/s, 21 k steps (dt 3.5e-7 s). Not
/// quasi-static: the plates hit the ear with ~200 kN. No rate is both ≲ 60 s and
/// meaningful for the flexible stalk (rate 5 would take ~8 M steps). Run time:
/// docs/numerics.md, "ED loading rate, `stalk=clamped`".
pub const DEFAULT_RATE_CLAMPED: f64 = 2000.0;

/// Type id of shank sphere #1 (bonded to the IN-6 skin).
pub const TYPE_SHANK_BASE: u16 = 201;
/// Type id of shank spheres #2…#9.
pub const TYPE_SHANK: u16 = 202;
/// Type id of shank sphere #10 (bonded to the ear).
pub const TYPE_SHANK_TIP: u16 = 210;
/// Type id of the ear clump.
pub const TYPE_EAR: u16 = 220;

/// What a stalk segment carrying the shank and the ear on IN-6 adds (ED; the row unit RU too).
pub(super) struct ShankAndEar {
    /// The segment's materials without polyethylene, then the shank's and the ear's.
    pub(super) materials: Vec<MaterialDef>,
    /// Their interactions.
    pub(super) interactions: Vec<InteractionDef>,
    /// The segment's classes, then stalk–shank, shank and shank–ear of IN-6.
    pub(super) bond_classes: Vec<BondClassDef>,
    /// The segment's rules (none for a rigid stalk: a fixed, unbonded body, whose bonds would
    /// carry no load), then shank tip–ear and shank base–IN-6 skin.
    pub(super) rules: Vec<FormRule>,
    /// The shank's chain of bonds between consecutive spheres.
    pub(super) explicit: Vec<(String, String, String)>,
}

/// [`ShankAndEar`] of segment `seg` (its polyethylene removed) with `shank_spheres` shank
/// spheres named by `name` (1-based).
pub(super) fn shank_and_ear(
    set: &ParameterSet,
    seg: &mut StalkSegment,
    shank_mat: &MaterialDef,
    ear_mat: &MaterialDef,
    rigid: bool,
    shank_spheres: usize,
    name: impl Fn(usize) -> String,
) -> Result<ShankAndEar> {
    seg.materials.retain(|m| m.name != "polyethylene");
    let mut materials = seg.materials.clone();
    materials.push(shank_mat.clone());
    materials.push(ear_mat.clone());
    let interactions = set.interactions_for(&materials)?;
    let mut bond_classes = seg.bond_classes.clone();
    for k in [BondKind::StalkShank, BondKind::Shank, BondKind::ShankEar] {
        bond_classes.push(set.bond_class(k, 6)?);
    }
    let mut rules = if rigid { Vec::new() } else { seg.rules.clone() };
    rules.push(FormRule { types: [TYPE_SHANK_TIP, TYPE_EAR], class: BondKind::ShankEar.class_name(6) });
    for k in [1, 2] {
        rules.push(FormRule { types: [TYPE_SHANK_BASE, crate::plant::type_id(6, k)], class: BondKind::StalkShank.class_name(6) });
    }
    let explicit = (1..shank_spheres).map(|k| (name(k), name(k + 1), BondKind::Shank.class_name(6))).collect();
    Ok(ShankAndEar { materials, interactions, bond_classes, rules, explicit })
}

/// Verlet skin of `stalk=rigid` (m).
const RIGID_SKIN: f64 = 5e-3;
/// Plates start this far below the lowest point of the ear (data/apparatus.toml [ED]
/// start_position: "plates 10 mm below the lowest point of the ear").
const START_GAP: f64 = 10e-3;
/// Length of the clamped lower end of the specimen (assumed).
const CLAMP_LENGTH: f64 = 20e-3;
/// Plate extent along X (slot direction) behind the stalk axis (m).
const PLATE_BEHIND: f64 = 50e-3;

/// A closed box mesh from `lo` to `hi`.
fn box_mesh(lo: [f64; 3], hi: [f64; 3]) -> ShapeDef {
    let mut vertices = Vec::new();
    for k in 0..8 {
        vertices.push([if k & 1 == 0 { lo[0] } else { hi[0] }, if k & 2 == 0 { lo[1] } else { hi[1] }, if k & 4 == 0 { lo[2] } else { hi[2] }]);
    }
    // Faces as quads of vertex indices (bit 0 = x, bit 1 = y, bit 2 = z).
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let mut triangles = Vec::new();
    for q in quads {
        triangles.push([q[0], q[1], q[2]]);
        triangles.push([q[0], q[2], q[3]]);
    }
    ShapeDef::Mesh { vertices, triangles }
}

/// The front plate (body frame of `deck`): a box closing the slot (|Y| ≤ `half`) from X =
/// `start` to `end`, its top `drop` below the deck plates' top (Z = 0), `thick` thick.
fn front_plate_mesh(start: f64, end: f64, half: f64, drop: f64, thick: f64) -> ShapeDef {
    box_mesh([start, -half, -drop - thick], [end, half, -drop])
}

/// Build the ED scenario.
pub fn build(o: &Options) -> Result<ScenarioFile> {
    o.only(&["gravity", "stalk", "front_plate", "ear_restitution"])?;
    let gravity_on = o.choice("gravity", &["off", "on"])? == "on";
    let front_mode = o.choice("front_plate", &["on", "none"])?;
    let front_on = front_mode == "on";
    let stalk_mode = o.choice("stalk", &["rigid", "clamped"])?;
    let rigid = stalk_mode == "rigid";
    let rate = o.rate.unwrap_or(if rigid { DEFAULT_RATE } else { DEFAULT_RATE_CLAMPED });
    let set = ParameterSet::load(&o.set)?;
    let clump_restitution = o.ear_restitution(&set)?;
    let plant = o.plant(&set)?;
    let ear = Ear::load()?;
    let shank = Shank::load()?;
    let app = apparatus()?;
    let slot = number(&app, "ED", "deck_plate_gap_mm")? * 1e-3;
    let speed = number(&app, "ED", "speed_mm_per_min")? * 1e-3 / 60.0 * rate;
    let plate_len = number(&app, "ED", "plate_length_mm")? * 1e-3;
    let plate_width = number(&app, "ED", "plate_width_mm")? * 1e-3;
    let plate_thick = number(&app, "ED", "plate_thickness_mm")? * 1e-3;
    let stroke = number(&app, "ED", "stroke_mm")? * 1e-3;
    let front_start = number(&app, "ED", "front_plate_start_mm")? * 1e-3;
    let front_drop = number(&app, "ED", "front_plate_top_below_deck_mm")? * 1e-3;
    let front_thick = number(&app, "ED", "front_plate_thickness_mm")? * 1e-3;
    // The testing machine's samples cover the same deck travel as in the test, so in our
    // faster run each lasts 1/rate of the machine's sample period.
    let acquisition_window = 1.0 / (number(&app, "ED", "acquisition_rate_hz")? * rate);
    let g = 9.81;

    // ---------------------------------------------------------------- stalk
    let res = o.resolution;
    let layout = Layout::new(&plant, res, set.eta)?;
    let mut seg = segment(&set, &plant, res, layout.node_position(5)?, layout.node_position(7)?, o.seed)?;
    // Layout x of the segment's x = 0 (lower side of N-5); the soil is at layout x = 0.
    let shift = layout.node_centre[4] - 0.5 * layout.nodes[4].particle_diameter;
    let g6 = layout.internodes[5];
    let in6_lo = layout.internode_start[5] - shift;
    let in6_hi = in6_lo + g6.length;

    // ---------------------------------------------------------------- shank and ear
    // The centre of mass at 93.99 cm above the soil (soil at the lower side of N-1).
    let site = ShankSite { skin_radius: 0.5 * g6.outer_diameter, skin_particle_diameter: g6.particle_diameter, span: (in6_lo, in6_hi) };
    let hanging = hang(&ear, &shank, set.eta, &site, ear.cm_height - shift)?;
    let rs = hanging.shank_radius;
    let ear_spheres = hanging.ear;
    let ear_low = ear_spheres.iter().map(|s| s[2] - s[3]).fold(f64::INFINITY, f64::min);
    let ear_far = ear_spheres.iter().map(|s| s[0] + s[3]).fold(0.0, f64::max);

    // Spheres: #10 first (particle 0, so the shank–ear bond is bond 0), #1…#9, the stalk.
    let shank_mat = set.shank()?;
    let ear_mat = set.ear()?;
    let steel = set.steel()?;
    let mut spheres = Vec::new();
    let name = |k: usize| format!("shank{k}");
    let order: Vec<usize> = std::iter::once(shank.centres.len() - 1).chain(0..shank.centres.len() - 1).collect();
    for &k in &order {
        let t = if k == 0 {
            TYPE_SHANK_BASE
        } else if k == shank.centres.len() - 1 {
            TYPE_SHANK_TIP
        } else {
            TYPE_SHANK
        };
        spheres.push(SphereDef {
            name: Some(name(k + 1)),
            position: hanging.shank[k],
            radius: rs,
            material: shank_mat.name.clone(),
            type_id: t,
            motion: MotionDef::Free,
            velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
        });
    }
    let mut fixed = 0usize;
    // Rigid: the core is unreachable inside the fixed skin and is left out.
    for s in seg.spheres.iter().filter(|s| !(rigid && s.type_id % 10 == 3)) {
        let mut s = s.clone();
        s.position = [s.position[1], s.position[2], s.position[0]];
        if rigid || s.position[2] < CLAMP_LENGTH {
            s.motion = MotionDef::Fixed;
            fixed += 1;
        }
        spheres.push(s);
    }
    let stalk_count = spheres.len() - shank.centres.len();

    let ShankAndEar { materials, interactions, bond_classes, rules, explicit } = shank_and_ear(&set, &mut seg, &shank_mat, &ear_mat, rigid, shank.centres.len(), name)?;

    // ---------------------------------------------------------------- deck plates
    let top0 = ear_low - START_GAP;
    let half = 0.5 * slot;
    let x_lo = -PLATE_BEHIND;
    let x_hi = x_lo + plate_len;
    if x_hi < ear_far {
        return Err(LabError::Invalid(format!("ED: the plates ({x_hi} m) do not reach under the ear tip ({ear_far} m)")));
    }
    let mut shapes = vec![
        box_mesh([x_lo, half, -plate_thick], [x_hi, half + plate_width, 0.0]),
        box_mesh([x_lo, -half - plate_width, -plate_thick], [x_hi, -half, 0.0]),
    ];
    if front_on {
        // The front plate closes the slot from `front_start` to the plates' far end.
        if !(front_start > 0.0 && front_start < x_hi) {
            return Err(LabError::Invalid(format!("ED: the front plate starts at {front_start} m, outside the deck plates (0…{x_hi} m)")));
        }
        shapes.push(front_plate_mesh(front_start, x_hi, half, front_drop, front_thick));
    }
    let duration = stroke / speed;

    // ---------------------------------------------------------------- outputs
    let outputs: Vec<OutputDef> = vec![
        OutputDef { bond: Some(0), quantity: "axial_force".into(), ..probe("shank_ear_axial", "N", "axial force of the shank–ear bond (bond 0), tension +") },
        OutputDef { bond: Some(0), quantity: "tensile_stress".into(), ..probe("shank_ear_stress", "Pa", "tensile stress N/A + r|M|/I of the shank–ear bond (E.40), fails at S_T") },
        OutputDef { bond: Some(0), quantity: "intact".into(), ..probe("shank_ear_intact", "1", "1 while the shank–ear bond holds") },
        OutputDef { ratio_of: Some(["tool_force".into(), "shank_ear_intact".into()]), ..probe("attached_tool_force", "N", "tool force while the shank–ear bond holds, 0 after") },
        OutputDef { ratio_of: Some(["tool_displacement".into(), "shank_ear_intact".into()]), ..probe("attached_displacement", "m", "tool displacement while the shank–ear bond holds, 0 after") },
        OutputDef { block_mean_of: Some("attached_tool_force".into()), window: Some(acquisition_window), ..probe("acquired_attached_force", "N", "attached_tool_force as the testing machine records it: its mean over each 100 Hz sample's deck travel") },
        OutputDef { running_max: Some("acquired_attached_force".into()), ..probe("detachment_force", "N", "peak of the recorded deck force before the shank–ear bond broke (the detachment force)") },
        OutputDef { running_max: Some("attached_tool_force".into()), ..probe("detachment_force_instant", "N", "peak of the every-step deck force before the break (holds sub-sample impacts)") },
        OutputDef { running_max: Some("attached_displacement".into()), ..probe("detachment_displacement", "m", "deck displacement when the shank–ear bond broke") },
        OutputDef { running_max: Some("tool_force".into()), ..probe("peak_tool_force", "N", "peak deck force over the whole run (after the break: impacts of the loose ear)") },
        OutputDef { running_max: Some("shank_ear_axial".into()), ..probe("shank_ear_peak_axial", "N", "largest axial force of the shank–ear bond") },
        OutputDef { running_max: Some("shank_ear_stress".into()), ..probe("shank_ear_peak_stress", "Pa", "largest tensile stress of the shank–ear bond") },
        OutputDef { clump: Some("ear".into()), quantity: "velocity".into(), component: Some("z".into()), ..probe("ear_velocity_z", "m/s", "vertical velocity of the ear") },
        OutputDef { clump: Some("ear".into()), quantity: "displacement".into(), component: Some("z".into()), ..probe("ear_lift", "m", "rise of the ear's centre of mass") },
        OutputDef { clump: Some("ear".into()), quantity: "rotation".into(), component: Some("y".into()), ..probe("ear_turn", "rad", "rotation of the ear about Y (− = tip up, towards horizontal)") },
        quasi_static_probe(),
    ];

    let gravity = if gravity_on { "on" } else { "off" };
    let front = if front_on { format!("front plate closing the slot beyond {:.0} mm from the stalk axis", front_start * 1e3) } else { "no front plate (slot open to the plates' end)".into() };
    Ok(ScenarioFile {
        scenario: Meta {
            name: format!("ED?resolution={}&set={}&rate={rate}&mass={}&seed={}&gravity={gravity}&stalk={stalk_mode}&front_plate={front_mode}{}{}", res.name(), o.set, o.mass, o.seed, o.pith_suffix(), o.ear_restitution_suffix()),
            description: format!(
                "Ear detachment: N-5…N-7 stalk ({stalk_mode}: {stalk_count} spheres, {fixed} fixed), shank #1 at {:.2} of IN-6, shank 10 × d {:.1} mm, ear clump {} spheres {:.1} g tilted {:.1}° below horizontal \
                 (CM {:.1} mm from the axis); deck plates, {:.0} mm slot, {front}, +Z at {speed:.4} m/s (600 mm/min × {rate}) from {:.1} mm below the ear, stroke {:.0} mm; \
                 gravity {gravity}; parameter set {}",
                (hanging.shank[0][2] - in6_lo) / g6.length,
                shank.diameter * 1e3,
                ear.spheres.len(),
                ear.mass * 1e3,
                hanging.tilt.to_degrees(),
                ear.cm_radial * 1e3,
                slot * 1e3,
                START_GAP * 1e3,
                stroke * 1e3,
                o.set
            ),
            duration,
            tool: Some("deck".into()),
            tool_axis: Some([0.0, 0.0, 1.0]),
        },
        numerics: Numerics {
            dt: 0.0,
            dt_safety: 0.5,
            // Rigid: a wide Verlet skin (the fixed stalk pairs are never listed, so a wide
            // skin costs little and keeps the rebuilds rare).
            skin: if rigid { RIGID_SKIN } else { 0.0 },
            gravity: if gravity_on { [0.0, 0.0, -g] } else { [0.0; 3] },
            density_scale: o.mass,
            seed: o.seed,
            clump_restitution,
            mesh_contacts: set.mesh_contacts(),
            ..Numerics::default()
        },
        capacity: Default::default(),
        materials,
        interactions,
        bond_classes,
        spheres,
        chains: Vec::new(),
        clumps: vec![ClumpDef {
            name: "ear".into(),
            spheres: ear_spheres,
            material: ear_mat.name.clone(),
            type_id: TYPE_EAR,
            mass: Some(ear.mass),
            motion: MotionDef::Free,
            velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
        }],
        bonds: BondsDef { form: Some(crate::scenario::FormDef { eta: set.eta, rules }), explicit },
        geometry: vec![GeometryDef {
            name: "deck".into(),
            material: steel.name.clone(),
            position: [0.0, 0.0, top0],
            velocity: [0.0, 0.0, speed],
            angular_velocity: [0.0; 3],
            shapes,
        }],
        loads: Vec::new(),
        rigid_drives: Vec::new(),
        inputs: Vec::new(),
        outputs,
        checks: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Scenario;

    fn file(q: &str) -> ScenarioFile {
        build(&Options::parse(q).unwrap()).unwrap()
    }

    /// Each recorded sample covers the deck travel of one 100 Hz sample of the test (3.5): at
    /// `rate` times the test's speed it lasts 1/(100 rate) s, and the detachment force is the
    /// running maximum of those means.
    #[test]
    fn the_recorded_force_is_the_machines_100_hz_mean() {
        for rate in [3.0, 5.0] {
            let f = file(&format!("rate={rate}"));
            let out = |n: &str| f.outputs.iter().find(|o| o.name == n).unwrap_or_else(|| panic!("no output {n}"));
            let acquired = out("acquired_attached_force");
            assert_eq!(acquired.block_mean_of.as_deref(), Some("attached_tool_force"));
            assert!((acquired.window.unwrap() - 1.0 / (100.0 * rate)).abs() < 1e-15);
            assert_eq!(out("detachment_force").running_max.as_deref(), Some("acquired_attached_force"));
            assert_eq!(out("detachment_force_instant").running_max.as_deref(), Some("attached_tool_force"));
            assert!(f.outputs.len() <= 16, "{} probes: the FMU exposes 16", f.outputs.len());
        }
    }

    #[test]
    fn bond_zero_is_the_shank_ear_bond() {
        for (set, stalk) in [("reference", "rigid"), ("calibrated-thesis", "rigid"), ("reference", "clamped")] {
            let f = file(&format!("set={set}&stalk={stalk}"));
            let run = crate::Run::build(&Scenario::from_file(f.clone()).unwrap()).unwrap();
            let w = run.world();
            let cls = |name: &str| f.bond_classes.iter().position(|c| c.name == name).unwrap() as u16;
            let b0 = &w.bonds()[0];
            let ps = w.particles();
            assert_eq!(b0.class, cls("shank_ear"));
            assert_eq!(b0.a, 0, "bond 0 starts at shank #10");
            assert_eq!(ps[b0.a as usize].type_id, TYPE_SHANK_TIP);
            assert_eq!(ps[b0.b as usize].type_id, TYPE_EAR);
            let n = |c: u16| w.bonds().iter().filter(|b| b.class == c).count();
            assert_eq!(n(cls("shank_ear")), 1);
            assert_eq!(n(cls("shank")), 9);
            assert!(n(cls("stalk_shank")) >= 2, "stalk–shank bonds: {}", n(cls("stalk_shank")));
            // Shank spheres #2…#10 touch nothing unbonded at the start; #1 only bonded skin.
            let cl = &w.clumps()[0];
            let r = (cl.position.x.powi(2) + cl.position.y.powi(2)).sqrt();
            // The engine's mass properties of the tilted union (a 96-cell grid in the world
            // frame) put it within ~3 µm of where the placement did along the ear's axis.
            assert!((r - 0.0942).abs() < 1e-5, "ear CM {r} m from the axis");
            let limit = run.dt();
            eprintln!(
                "{set} {stalk}: particles {}, bonds {}, stalk_shank {}, dt {limit:.3e}, ear CM ({:.4}, {:.4}, {:.4}), ear {:.4} kg",
                ps.len(),
                w.bonds().len(),
                n(cls("stalk_shank")),
                cl.position.x,
                cl.position.y,
                cl.position.z,
                cl.mass
            );
        }
    }

    /// Bounds [lo, hi] of a box mesh.
    fn bounds(shape: &ShapeDef) -> ([f64; 3], [f64; 3]) {
        let ShapeDef::Mesh { vertices, .. } = shape else { panic!("not a mesh") };
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for v in vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        (lo, hi)
    }

    /// The front plate closes the slot from [ED] front_plate_start_mm to the deck plates' far
    /// end, coplanar with them; the shank cannot reach it, the ear's lowest point lies over it.
    #[test]
    fn front_plate_closes_the_slot_beyond_the_shank() {
        let app = apparatus().unwrap();
        let start = number(&app, "ED", "front_plate_start_mm").unwrap() * 1e-3;
        let half = 0.5e-3 * number(&app, "ED", "deck_plate_gap_mm").unwrap();
        let f = file("");
        assert!(f.scenario.name.contains("front_plate=on"), "{}", f.scenario.name);
        let deck = &f.geometry[0];
        assert_eq!(deck.shapes.len(), 3, "two side plates and the front plate");
        let (side_lo, side_hi) = bounds(&deck.shapes[0]);
        let (lo, hi) = bounds(&deck.shapes[2]);
        assert!((lo[0] - start).abs() < 1e-12 && (hi[0] - side_hi[0]).abs() < 1e-12, "front plate X {} … {} m", lo[0], hi[0]);
        assert!((lo[1] + half).abs() < 1e-12 && (hi[1] - half).abs() < 1e-12, "front plate Y {} … {} m (the slot)", lo[1], hi[1]);
        assert!(hi[2].abs() < 1e-12 && (lo[2] - side_lo[2]).abs() < 1e-12, "front plate Z {} … {} m: coplanar with the side plates", lo[2], hi[2]);
        assert!(side_lo[1] >= half - 1e-12, "side plate at Y ≥ the half slot");
        // The shank, even stretched straight along the slot from #1, stays short of it.
        let shank: Vec<&SphereDef> = f.spheres.iter().filter(|s| (TYPE_SHANK_BASE..=TYPE_SHANK_TIP).contains(&s.type_id)).collect();
        assert_eq!(shank.len(), 10);
        let dist = |a: &SphereDef, b: &SphereDef| (0..3).map(|k| (a.position[k] - b.position[k]).powi(2)).sum::<f64>().sqrt();
        let path: f64 = (1..9).map(|k| dist(shank[k], shank[k + 1])).sum::<f64>() + dist(shank[9], shank[0]);
        let reach = shank[1].position[0] + path + shank[0].radius;
        assert!(reach < start, "stretched shank reaches {reach} m, front plate at {start} m");
        // The ear's lowest point lies over the front plate, 10 mm above the deck's top.
        let low = f.clumps[0].spheres.iter().min_by(|a, b| (a[2] - a[3]).total_cmp(&(b[2] - b[3]))).unwrap();
        assert!(low[0] > start && low[0] < hi[0] && low[1].abs() < half, "ear's lowest sphere at X {} m, Y {} m", low[0], low[1]);
        assert!((low[2] - low[3] - deck.position[2] - START_GAP).abs() < 1e-12);
        // front_plate=none: the open slot of before.
        let g = file("front_plate=none");
        assert!(g.scenario.name.contains("front_plate=none"));
        assert_eq!(g.geometry[0].shapes.len(), 2);
        assert_eq!(bounds(&g.geometry[0].shapes[0]), (side_lo, side_hi));
        assert!(build(&Options::parse("front_plate=maybe").unwrap()).is_err());
    }

    /// No pair of particles overlaps at the start unless bonded (or in one clump).
    #[test]
    fn no_unbonded_overlap_at_start() {
        let f = file("stalk=clamped");
        let run = crate::Run::build(&Scenario::from_file(f).unwrap()).unwrap();
        let w = run.world();
        let ps = w.particles();
        let bonded: std::collections::BTreeSet<(u32, u32)> = w.bonds().iter().map(|b| (b.a.min(b.b), b.a.max(b.b))).collect();
        // Shank and ear against everything.
        let movers: Vec<usize> = (0..ps.len()).filter(|&i| ps[i].type_id >= 200).collect();
        for &i in &movers {
            for j in 0..ps.len() {
                if i == j || (ps[i].clump != u32::MAX && ps[i].clump == ps[j].clump) || bonded.contains(&(i.min(j) as u32, i.max(j) as u32)) {
                    continue;
                }
                let d = (ps[i].position - ps[j].position).norm();
                assert!(d >= ps[i].radius + ps[j].radius - 1e-9, "particles {i} (type {}) and {j} (type {}) overlap by {}", ps[i].type_id, ps[j].type_id, ps[i].radius + ps[j].radius - d);
            }
        }
    }

    /// Trace a run: `ED_SPEC='ED?rate=…' ED_SAMPLES=200 cargo test -p maizedem-lab --release ed::tests::trace -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn trace() {
        let spec = std::env::var("ED_SPEC").unwrap_or_else(|_| "ED".into());
        let samples: usize = std::env::var("ED_SAMPLES").ok().and_then(|s| s.parse().ok()).unwrap_or(100);
        let query = spec.split_once('?').map_or("", |(_, q)| q);
        let s = crate::Scenario::from_file(build(&Options::parse(query).unwrap()).unwrap()).unwrap();
        let mut run = crate::Run::build(&s).unwrap();
        let names = run.output_names().to_vec();
        let pick = ["time", "tool_displacement", "tool_force", "detachment_force", "detachment_displacement", "peak_tool_force", "shank_ear_axial", "shank_ear_stress", "ear_lift", "ear_turn", "detachment_force_instant", "broken_bonds", "quasi_static_index"];
        let idx: Vec<usize> = pick.iter().map(|p| names.iter().position(|n| n == p).unwrap()).collect();
        eprintln!("{} dt {:.3e} steps {:.0}", s.name(), run.dt(), s.duration() / run.dt());
        eprintln!("{}", pick.join(" "));
        let t0 = std::time::Instant::now();
        for _ in 0..samples {
            run.advance(s.duration() / samples as f64).unwrap();
            let v: Vec<String> = idx.iter().map(|&i| format!("{:.4e}", run.output(i).unwrap())).collect();
            eprintln!("{}", v.join(" "));
        }
        eprintln!("wall {:.1} s", t0.elapsed().as_secs_f64());
        if let Ok(stem) = std::env::var("ED_VTK") {
            run.write_vtk(std::path::Path::new(&stem)).unwrap();
        }
    }
}
