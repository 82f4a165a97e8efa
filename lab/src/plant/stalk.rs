//! The virtual stalk (5.2.1, 5.2.2): skin rings, poly-disperse core, nodes, type ids and
//! bond-formation rules.
//!
//! Geometry (derived in data/plant.toml `[structure]`): a ring of N touching spheres of
//! diameter d_p has centre radius R_ring = d_p / (2 sin(π/N)) and outer diameter
//! d_IN = 2 R_ring + d_p, so d_p = d_IN / (1 + 1/sin(π/N)). Rings are stacked at pitch d_p
//! with the same angles in every layer, and types alternate around the ring, so P?1 sits on
//! P?1 (longitudinal fibres) and every ring neighbour is a P?1–P?2 (transversal) pair. A
//! node is one layer of 19 spheres of d_N = d_node / (1 + 1/sin(π/12)) = d_node / 4.864:
//! 12 on a touching ring (at 15° + 30° k), 6 at radius d_N (at 60° k) and one on the axis,
//! every neighbour touching. The adjacent skin layers rest on the node: their centre plane
//! is where the closest node–skin pair touches (= (d_N + d_p)/2 only when a skin sphere sits
//! exactly over a node sphere), the node turned about the axis so that it bonds to both
//! internodes (see [`Layout`]). The stalk axis is +x; in a segment x = 0 is its lower end.
//!
//! Type ids: 10 p + k, k = 0 the node below IN-p (N-p), 1/2 the alternating skin, 3 the
//! core (P41, P42, P43, P40 for IN-4 as in 5.2.1); the node above IN-p is N-(p+1) = 10(p+1)
//! (P50), N-11 = 110.

use std::f64::consts::PI;
use std::str::FromStr;

use crate::error::{LabError, Result};
use crate::scenario::{
    BondClassDef, BondsDef, CapacityDef, FormDef, FormRule, InteractionDef, MaterialDef, Meta, MotionDef, Numerics, ScenarioFile, SphereDef,
};

use super::data::{core_material_name, node_material_name, skin_material_name, BondKind, ParameterSet, PlantData, Section};
use super::pack::{pack_core, CoreRegion, Deviates, PackReport, PackSettings};

/// Skin spheres per ring of the coarse resolution in Section A (thesis: 38).
pub const COARSE_RING_A: usize = 20;
/// Skin spheres per ring of the coarse resolution in Section B (thesis: 18).
pub const COARSE_RING_B: usize = 12;

/// Particle resolution of the stalk.
///
/// * `Thesis`: Table 5.1 — Section A rings of 38, Section B rings of 18 skin spheres; the
///   core diameters of Table 5.1.
/// * `Coarse` (the default, ours, for fast runs): Section A rings of [`COARSE_RING_A`] = 20,
///   Section B rings of [`COARSE_RING_B`] = 12 spheres. The skin particle diameter follows
///   from the same outer diameter d_IN (so it grows by d_p^coarse / d_p^thesis ≈ 1.77 in
///   Section A and ≈ 1.39 in Section B), the layer pitch is d_p, so there are fewer layers;
///   the core diameter range (and its mean and σ) is scaled by the same factor as the skin
///   diameter of that internode, with the same 60 % porosity. Nodes keep 12 + 6 + 1 spheres
///   of Table 5.1. The calibrated parameters (Table 7.1) belong to the thesis resolution;
///   used with `Coarse` they are a starting point, not a calibration.
///
/// Not stored in data/ (data/plant.toml describes the thesis model only).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Resolution {
    /// Table 5.1 counts.
    Thesis,
    /// 20-sphere / 12-sphere rings.
    #[default]
    Coarse,
}

impl Resolution {
    /// "thesis" or "coarse".
    pub fn name(self) -> &'static str {
        match self {
            Resolution::Thesis => "thesis",
            Resolution::Coarse => "coarse",
        }
    }

    /// Skin spheres per ring in a section.
    pub fn ring(self, plant: &PlantData, section: Section) -> usize {
        match (self, section) {
            (Resolution::Thesis, Section::A) => plant.section_a_ring,
            (Resolution::Thesis, Section::B) => plant.section_b_ring,
            (Resolution::Coarse, Section::A) => COARSE_RING_A,
            (Resolution::Coarse, Section::B) => COARSE_RING_B,
        }
    }
}

impl FromStr for Resolution {
    type Err = LabError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "thesis" => Ok(Resolution::Thesis),
            "coarse" => Ok(Resolution::Coarse),
            _ => Err(LabError::Unknown(format!("resolution '{s}' (valid: thesis, coarse)"))),
        }
    }
}

/// Type id 10 p + k.
pub fn type_id(p: usize, k: usize) -> u16 {
    (10 * p + k) as u16
}

/// Outer diameter over particle diameter of a ring of n touching spheres: 1 + 1/sin(π/n).
pub fn ring_factor(n: usize) -> f64 {
    1.0 + 1.0 / (PI / n as f64).sin()
}

/// Core of an internode at a resolution (Section A; Section B with the pith).
#[derive(Clone, Copy, Debug)]
pub struct CoreGeometry {
    /// Diameter range (m), truncation of the Gaussian.
    pub d_min: f64,
    /// (m)
    pub d_max: f64,
    /// Mean diameter (m): midpoint of the range.
    pub mean: f64,
    /// Standard deviation (m): range / 6.
    pub sd: f64,
    /// Radius of the core cylinder R_ring − d_p/2 (m).
    pub radius: f64,
    /// Porosity (0.60).
    pub porosity: f64,
}

/// An internode at a resolution.
#[derive(Clone, Copy, Debug)]
pub struct InternodeGeometry {
    /// Position index.
    pub p: usize,
    /// Section.
    pub section: Section,
    /// Skin spheres per ring.
    pub ring: usize,
    /// Skin particle diameter (m).
    pub particle_diameter: f64,
    /// Ring centre radius (m).
    pub ring_radius: f64,
    /// Outer diameter 2 R_ring + d_p (m) (= Table 5.1 d_IN).
    pub outer_diameter: f64,
    /// Layers: round(L_IN / d_p).
    pub layers: usize,
    /// Modelled length layers × d_p (m).
    pub length: f64,
    /// d_p of this resolution over d_p of the thesis resolution.
    pub scale: f64,
    /// Section A, and Section B with the pith; `None` = hollow.
    pub core: Option<CoreGeometry>,
}

/// IN-p at a resolution.
pub fn internode_geometry(plant: &PlantData, res: Resolution, p: usize) -> Result<InternodeGeometry> {
    let row = plant.internode(p)?;
    let ring = res.ring(plant, row.section);
    let d = row.diameter / ring_factor(ring);
    let d_thesis = row.diameter / ring_factor(Resolution::Thesis.ring(plant, row.section));
    let scale = d / d_thesis;
    let layers = ((row.length / d).round() as usize).max(1);
    let ring_radius = d / (2.0 * (PI / ring as f64).sin());
    let core = row.core_diameter_range.map(|(lo, hi)| CoreGeometry {
        d_min: lo * scale,
        d_max: hi * scale,
        mean: 0.5 * (lo + hi) * scale,
        sd: (hi - lo) / 6.0 * scale,
        radius: ring_radius - 0.5 * d,
        porosity: row.core_porosity,
    });
    Ok(InternodeGeometry { p, section: row.section, ring, particle_diameter: d, ring_radius, outer_diameter: 2.0 * ring_radius + d, layers, length: layers as f64 * d, scale, core })
}

/// A node (same at every resolution).
#[derive(Clone, Copy, Debug)]
pub struct NodeGeometry {
    /// Index q (N-q below IN-q).
    pub q: usize,
    /// Particle diameter d_node / 4.864 (m).
    pub particle_diameter: f64,
    /// Outer diameter (m).
    pub outer_diameter: f64,
    /// Outer ring, middle ring, centre.
    pub rings: (usize, usize, usize),
}

/// N-q.
pub fn node_geometry(plant: &PlantData, q: usize) -> Result<NodeGeometry> {
    let row = plant.node(q)?;
    let (outer, middle, centre) = plant.node_rings;
    let d = row.diameter / ring_factor(outer);
    Ok(NodeGeometry { q, particle_diameter: d, outer_diameter: d * ring_factor(outer), rings: (outer, middle, centre) })
}

/// Centres (y, z) of the node layer's spheres, the outer ring at π/n_outer + 2πk/n_outer and
/// the middle ring at 2πk/n_middle (every neighbour touching), all turned by `alpha` (rad).
pub fn node_layer(n: &NodeGeometry, alpha: f64) -> Vec<[f64; 2]> {
    let d = n.particle_diameter;
    let (outer, middle, centre) = n.rings;
    let mut v = Vec::new();
    let r_out = d / (2.0 * (PI / outer as f64).sin());
    for k in 0..outer {
        let a = alpha + PI / outer as f64 + 2.0 * PI * k as f64 / outer as f64;
        v.push([r_out * a.cos(), r_out * a.sin()]);
    }
    for k in 0..middle {
        let a = alpha + 2.0 * PI * k as f64 / middle as f64;
        v.push([d * a.cos(), d * a.sin()]);
    }
    for _ in 0..centre {
        v.push([0.0, 0.0]);
    }
    v
}

/// Centres (y, z) of a skin ring: sphere j at angle 2πj/N.
pub fn skin_ring(g: &InternodeGeometry) -> Vec<[f64; 2]> {
    (0..g.ring)
        .map(|j| {
            let a = 2.0 * PI * j as f64 / g.ring as f64;
            [g.ring_radius * a.cos(), g.ring_radius * a.sin()]
        })
        .collect()
}

/// Resting contact of a skin layer on a node layer: the axial centre distance at which the
/// closest pair just touches, h = √((r_N + r_p)² − ℓ_min²) (ℓ_min = smallest lateral offset
/// between a node and a skin centre), and the node–skin bonds formation then makes
/// (pairs with h² + ℓ² < η² (r_N + r_p)²). With the skin sphere exactly over a node sphere
/// (ℓ_min = 0) this is the plain touching distance (d_N + d_p)/2.
fn node_interface(node: &[[f64; 2]], r_node: f64, ring: &[[f64; 2]], r_skin: f64, eta: f64) -> (f64, usize) {
    let s = r_node + r_skin;
    let mut l2 = Vec::with_capacity(node.len() * ring.len());
    for a in node {
        for b in ring {
            l2.push((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2));
        }
    }
    let l2_min = l2.iter().cloned().fold(f64::INFINITY, f64::min);
    let h2 = (s * s - l2_min).max(0.0);
    let reach2 = eta * eta * s * s;
    // A hair inside the reach so rounding cannot decide a bond.
    let bonds = l2.iter().filter(|&&x| h2 + x < reach2 * (1.0 - 1e-9)).count();
    (h2.sqrt(), bonds)
}

/// How a node sits between its internodes.
#[derive(Clone, Copy, Debug)]
pub struct NodePlacement {
    /// Rotation of the node layer about the axis (rad), chosen so the node bonds to both
    /// neighbouring skin rings (max of the smaller side's bond count, then of the total, on a
    /// 0.25° grid over the 60° symmetry period).
    pub rotation: f64,
    /// Centre distance to the last layer of IN-(q−1) and its skin bonds (None for N-1).
    pub below: Option<(f64, usize)>,
    /// Centre distance to the first layer of IN-q and its skin bonds (None for N-11).
    pub above: Option<(f64, usize)>,
}

/// Axial layout of the whole stalk at a resolution: N-1, IN-1, N-2, …, IN-10, N-11 from x = 0
/// (x = 0 at the lower side of N-1).
///
/// Node spacing (the thesis does not give it; data/plant.toml assumes touching at
/// (d_N + d_p)/2): the skin layer next to a node rests on it, i.e. its centre plane is at the
/// distance where the closest node–skin pair touches (see [`NodePlacement`]). Plain
/// (d_N + d_p)/2 touches only where a skin sphere sits exactly over a node sphere; otherwise
/// no pair is within η and the node is not bonded to the internode at all (e.g. thesis
/// N-8/IN-8 and coarse N-7…N-11, at any node rotation).
#[derive(Clone, Debug)]
pub struct Layout {
    /// Internodes 1…10 (index p − 1).
    pub internodes: Vec<InternodeGeometry>,
    /// Nodes 1…11 (index q − 1).
    pub nodes: Vec<NodeGeometry>,
    /// Lower end of IN-p (first layer centre − d_p/2) (index p − 1) (m).
    pub internode_start: Vec<f64>,
    /// Centre plane of N-q (index q − 1) (m).
    pub node_centre: Vec<f64>,
    /// Placement of N-q (index q − 1).
    pub node_placement: Vec<NodePlacement>,
    /// Total length (m): N-1 lower side to N-11 upper side.
    pub length: f64,
}

impl Layout {
    /// Layout of the stalk for bond formation with contact radius multiplier η.
    pub fn new(plant: &PlantData, res: Resolution, eta: f64) -> Result<Layout> {
        let internodes: Vec<InternodeGeometry> = (1..=10).map(|p| internode_geometry(plant, res, p)).collect::<Result<_>>()?;
        let nodes: Vec<NodeGeometry> = (1..=11).map(|q| node_geometry(plant, q)).collect::<Result<_>>()?;
        let mut placement = Vec::new();
        for q in 1..=11usize {
            let n = &nodes[q - 1];
            let rn = 0.5 * n.particle_diameter;
            let below = if q >= 2 { Some(&internodes[q - 2]) } else { None };
            let above = if q <= 10 { Some(&internodes[q - 1]) } else { None };
            let side = |g: Option<&InternodeGeometry>, alpha: f64| g.map(|g| node_interface(&node_layer(n, alpha), rn, &skin_ring(g), 0.5 * g.particle_diameter, eta));
            let mut best: Option<(usize, usize, NodePlacement)> = None;
            for k in 0..240 {
                let alpha = (k as f64 * 0.25).to_radians();
                let (b, a) = (side(below, alpha), side(above, alpha));
                let counts: Vec<usize> = [b, a].iter().flatten().map(|x| x.1).collect();
                let (lo, sum) = (counts.iter().copied().min().unwrap_or(0), counts.iter().sum::<usize>());
                if best.as_ref().is_none() || best.as_ref().is_some_and(|(l, s, _)| (lo, sum) > (*l, *s)) {
                    best = Some((lo, sum, NodePlacement { rotation: alpha, below: b, above: a }));
                }
            }
            let (lo, _, pl) = best.unwrap();
            if lo == 0 {
                return Err(LabError::Invalid(format!("node N-{q}: no rotation bonds it to both neighbouring internodes")));
            }
            for (h, g) in [(pl.below, below), (pl.above, above)] {
                if let (Some((h, _)), Some(g)) = (h, g) {
                    if h <= 0.5 * g.particle_diameter {
                        return Err(LabError::Invalid(format!("node N-{q}: resting distance {h} m reaches into IN-{}", g.p)));
                    }
                }
            }
            placement.push(pl);
        }
        let mut internode_start = Vec::new();
        let mut node_centre = Vec::new();
        let mut x = 0.5 * nodes[0].particle_diameter;
        for q in 1..=11usize {
            node_centre.push(x);
            if q <= 10 {
                let g = &internodes[q - 1];
                let first = x + placement[q - 1].above.unwrap().0;
                internode_start.push(first - 0.5 * g.particle_diameter);
                let last = first + (g.layers - 1) as f64 * g.particle_diameter;
                x = last + placement[q].below.unwrap().0;
            }
        }
        let length = x + 0.5 * nodes[10].particle_diameter;
        Ok(Layout { internodes, nodes, internode_start, node_centre, node_placement: placement, length })
    }

    /// x of position (p, f): lower end of IN-p + f × its modelled length, clamped to the stalk.
    pub fn x_of(&self, pos: (usize, f64)) -> Result<f64> {
        let (p, f) = pos;
        if !(1..=10).contains(&p) || !f.is_finite() {
            return Err(LabError::Invalid(format!("stalk position ({p}, {f}): p must be 1…10 and the fraction finite")));
        }
        Ok((self.internode_start[p - 1] + f * self.internodes[p - 1].length).clamp(0.0, self.length))
    }

    /// Position (p, f) of the centre plane of node N-q, expressed on IN-q (IN-10 for N-11).
    pub fn node_position(&self, q: usize) -> Result<(usize, f64)> {
        if !(1..=11).contains(&q) {
            return Err(LabError::Invalid(format!("node N-{q} does not exist (N-1…N-11)")));
        }
        let p = q.min(10);
        Ok((p, (self.node_centre[q - 1] - self.internode_start[p - 1]) / self.internodes[p - 1].length))
    }
}

/// What a piece of a segment is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PartKind {
    /// Layers of internode IN-p.
    Internode(usize),
    /// Node N-q.
    Node(usize),
}

/// One piece of a segment, in axial order.
#[derive(Clone, Debug)]
pub struct Part {
    /// Internode or node.
    pub kind: PartKind,
    /// Axial extent in segment coordinates (m).
    pub x_range: (f64, f64),
    /// Indices of its spheres in [`StalkSegment::spheres`].
    pub spheres: std::ops::Range<usize>,
    /// Skin spheres (node: outer ring).
    pub skin: usize,
    /// Core spheres (node: middle ring + centre).
    pub core: usize,
    /// Skin layers (node: 1).
    pub layers: usize,
    /// Spheres per ring (node: outer ring).
    pub ring: usize,
    /// Skin (node) particle diameter (m).
    pub particle_diameter: f64,
    /// Outer diameter (m).
    pub outer_diameter: f64,
    /// Core packing (internodes with a core).
    pub packing: Option<PackReport>,
}

/// A built piece of stalk, ready to go into a scenario.
#[derive(Clone, Debug)]
pub struct StalkSegment {
    /// Every sphere (Free), skin layer by layer, then the core sorted by x, per part.
    pub spheres: Vec<SphereDef>,
    /// The materials the spheres use, plus steel and polyethylene (for the apparatus).
    pub materials: Vec<MaterialDef>,
    /// All pairs of `materials` (particle–particle, particle–geometry).
    pub interactions: Vec<InteractionDef>,
    /// The bond classes the rules name.
    pub bond_classes: Vec<BondClassDef>,
    /// Formation rules: type pairs → class.
    pub rules: Vec<FormRule>,
    /// Contact radius multiplier η of the parameter set.
    pub eta: f64,
    /// Global damping ι of the parameter set (already on every class as `damping`).
    pub global_damping: f64,
    /// Largest outer diameter of the internode rings (m).
    pub outer_diameter: f64,
    /// Length (m), from x = 0.
    pub length: f64,
    /// Skin layers (rings) over all internode parts.
    pub layers: usize,
    /// Resolution.
    pub resolution: Resolution,
    /// Parts in axial order.
    pub parts: Vec<Part>,
}

/// Settings of the core packing used by [`segment`]: stop when the largest overlap is below
/// 0.1 % of the smaller radius (1 % takes ~80 sweeps, 0.1 % ~125 — cheap, and a formed
/// sample then sits at rest), at most 5000 sweeps and 200 isolated-sphere rounds.
pub(crate) fn pack_settings(eta: f64) -> PackSettings {
    PackSettings { overlap_tol: 0.001, max_sweeps: 5000, max_rounds: 200, eta }
}

fn mix_seed(seed: u64, p: usize) -> u64 {
    seed ^ (p as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
}

/// Build the stalk between two positions (internode p, fraction along it: 0 = its lower end,
/// 1 = its upper end; fractions outside 0…1 reach into the neighbours and are clamped to the
/// ends of the stalk). The segment holds the skin layers whose centre plane lies in the span,
/// the core of those layers, and the nodes whose centre plane lies in it — so (p, 0)…(p, 1)
/// is the bare internode; [`Layout::node_position`] gives positions that include nodes.
/// Geometry in m, axis +x, x = 0 at the lower end of the first part.
pub fn segment(set: &ParameterSet, plant: &PlantData, res: Resolution, from: (usize, f64), to: (usize, f64), seed: u64) -> Result<StalkSegment> {
    let layout = Layout::new(plant, res, set.eta)?;
    let (xa, xb) = (layout.x_of(from)?, layout.x_of(to)?);
    if xb <= xa {
        return Err(LabError::Invalid(format!("stalk segment {from:?} → {to:?}: the end must lie above the start")));
    }
    let eps = 1e-9;
    // Pieces: (kind, first layer, last layer) in axial order.
    let mut pieces: Vec<(PartKind, usize, usize)> = Vec::new();
    for q in 1..=11 {
        let c = layout.node_centre[q - 1];
        if c >= xa - eps && c <= xb + eps {
            pieces.push((PartKind::Node(q), 0, 0));
        }
        if q <= 10 {
            let g = &layout.internodes[q - 1];
            let s = layout.internode_start[q - 1];
            let d = g.particle_diameter;
            let lo = ((xa - s) / d - 0.5 - 1e-9).ceil().max(0.0);
            let hi = ((xb - s) / d - 0.5 + 1e-9).floor().min(g.layers as f64 - 1.0);
            if lo <= hi {
                pieces.push((PartKind::Internode(q), lo as usize, hi as usize));
            }
        }
    }
    if pieces.is_empty() {
        return Err(LabError::Invalid(format!("stalk segment {from:?} → {to:?} holds no layer")));
    }
    let lower = |k: &(PartKind, usize, usize)| match k.0 {
        PartKind::Node(q) => layout.node_centre[q - 1] - 0.5 * layout.nodes[q - 1].particle_diameter,
        PartKind::Internode(p) => layout.internode_start[p - 1] + k.1 as f64 * layout.internodes[p - 1].particle_diameter,
    };
    let upper = |k: &(PartKind, usize, usize)| match k.0 {
        PartKind::Node(q) => layout.node_centre[q - 1] + 0.5 * layout.nodes[q - 1].particle_diameter,
        PartKind::Internode(p) => layout.internode_start[p - 1] + (k.2 + 1) as f64 * layout.internodes[p - 1].particle_diameter,
    };
    let shift = lower(&pieces[0]);
    let length = upper(pieces.last().unwrap()) - shift;

    // Node spheres first (the core packing needs them as fixed neighbours).
    let mut node_spheres: Vec<(usize, Vec<[f64; 4]>)> = Vec::new();
    for pc in &pieces {
        if let PartKind::Node(q) = pc.0 {
            let n = &layout.nodes[q - 1];
            let r = 0.5 * n.particle_diameter;
            let x = layout.node_centre[q - 1] - shift;
            let v: Vec<[f64; 4]> = node_layer(n, layout.node_placement[q - 1].rotation).iter().map(|c| [x, c[0], c[1], r]).collect();
            node_spheres.push((q, v));
        }
    }
    let sphere = |c: &[f64; 4], material: &str, t: u16| SphereDef {
        name: None,
        position: [c[0], c[1], c[2]],
        radius: c[3],
        material: material.to_string(),
        type_id: t,
        motion: MotionDef::Free,
        velocity: [0.0; 3],
        angular_velocity: [0.0; 3],
    };

    let mut spheres = Vec::new();
    let mut parts = Vec::new();
    let mut materials: Vec<MaterialDef> = Vec::new();
    let mut classes: Vec<BondClassDef> = Vec::new();
    let mut rules: Vec<FormRule> = Vec::new();
    let mut layers_total = 0;
    let mut outer_diameter: f64 = 0.0;
    let internodes_in: Vec<usize> = pieces.iter().filter_map(|p| if let PartKind::Internode(p) = p.0 { Some(p) } else { None }).collect();
    for pc in &pieces {
        let first = spheres.len();
        match pc.0 {
            PartKind::Node(q) => {
                let n = &layout.nodes[q - 1];
                let list = &node_spheres.iter().find(|(k, _)| *k == q).unwrap().1;
                let mat = node_material_name(q);
                for c in list {
                    spheres.push(sphere(c, &mat, type_id(q, 0)));
                }
                materials.push(set.node_material(plant, q)?);
                rules.push(FormRule { types: [type_id(q, 0), type_id(q, 0)], class: BondKind::Node.class_name(q.min(10)) });
                for &p in internodes_in.iter().filter(|&&p| p + 1 == q || p == q) {
                    let ks: &[usize] = if layout.internodes[p - 1].core.is_some() { &[1, 2, 3] } else { &[1, 2] };
                    for &k in ks {
                        rules.push(FormRule { types: [type_id(q, 0), type_id(p, k)], class: BondKind::Node.class_name(p) });
                    }
                }
                if !classes.iter().any(|c| c.name == BondKind::Node.class_name(q.min(10))) {
                    classes.push(set.bond_class(BondKind::Node, q.min(10))?);
                }
                let x0 = layout.node_centre[q - 1] - 0.5 * n.particle_diameter - shift;
                parts.push(Part {
                    kind: pc.0,
                    x_range: (x0, x0 + n.particle_diameter),
                    spheres: first..spheres.len(),
                    skin: n.rings.0,
                    core: n.rings.1 + n.rings.2,
                    layers: 1,
                    ring: n.rings.0,
                    particle_diameter: n.particle_diameter,
                    outer_diameter: n.outer_diameter,
                    packing: None,
                });
            }
            PartKind::Internode(p) => {
                let g = &layout.internodes[p - 1];
                let d = g.particle_diameter;
                let s = layout.internode_start[p - 1] - shift;
                let skin_mat = skin_material_name(p);
                let ring = skin_ring(g);
                let mut skin: Vec<[f64; 4]> = Vec::new();
                for k in pc.1..=pc.2 {
                    let x = s + (k as f64 + 0.5) * d;
                    for (j, yz) in ring.iter().enumerate() {
                        let c = [x, yz[0], yz[1], 0.5 * d];
                        spheres.push(sphere(&c, &skin_mat, type_id(p, 1 + j % 2)));
                        skin.push(c);
                    }
                }
                let layers = pc.2 - pc.1 + 1;
                layers_total += layers;
                outer_diameter = outer_diameter.max(g.outer_diameter);
                materials.push(set.skin_material(plant, p)?);
                classes.extend(set.internode_bond_classes(plant, p)?);
                let long = BondKind::SkinLongitudinal.class_name(p);
                let tr = BondKind::SkinTransversal.class_name(p);
                rules.push(FormRule { types: [type_id(p, 1), type_id(p, 1)], class: long.clone() });
                rules.push(FormRule { types: [type_id(p, 2), type_id(p, 2)], class: long });
                rules.push(FormRule { types: [type_id(p, 1), type_id(p, 2)], class: tr });
                let x0 = s + pc.1 as f64 * d;
                let x1 = s + (pc.2 + 1) as f64 * d;
                let mut core_count = 0;
                let mut packing = None;
                if let Some(cg) = g.core {
                    // Clear of the node layers in the segment (they reach past the skin's
                    // end planes when the skin rests on them).
                    let mut region = CoreRegion { x0, x1, radius: cg.radius };
                    for (q, list) in &node_spheres {
                        if *q == p {
                            region.x0 = region.x0.max(list[0][0] + list[0][3]);
                        }
                        if *q == p + 1 {
                            region.x1 = region.x1.min(list[0][0] - list[0][3]);
                        }
                    }
                    let (x0, x1) = (region.x0, region.x1);
                    let mut rng = Deviates::new(mix_seed(seed, p));
                    let target = (1.0 - cg.porosity) * PI * cg.radius * cg.radius * (x1 - x0);
                    let mut radii = Vec::new();
                    let mut vol = 0.0;
                    loop {
                        let dd = rng.truncated_normal(cg.mean, cg.sd, cg.d_min, cg.d_max);
                        let v = PI / 6.0 * dd * dd * dd;
                        // Stop at the count whose volume is nearest the target.
                        if vol + 0.5 * v > target {
                            break;
                        }
                        vol += v;
                        radii.push(0.5 * dd);
                    }
                    let mut fixed = skin.clone();
                    for (q, list) in &node_spheres {
                        if *q == p || *q == p + 1 {
                            fixed.extend(list.iter().copied());
                        }
                    }
                    let (pos, report) = pack_core(&radii, region, &fixed, &mut rng, pack_settings(set.eta));
                    let mut order: Vec<usize> = (0..pos.len()).collect();
                    order.sort_by(|&a, &b| pos[a][0].total_cmp(&pos[b][0]).then(a.cmp(&b)));
                    let core_mat = core_material_name(p);
                    for i in order {
                        spheres.push(sphere(&[pos[i][0], pos[i][1], pos[i][2], radii[i]], &core_mat, type_id(p, 3)));
                    }
                    core_count = radii.len();
                    packing = Some(report);
                    materials.push(set.core_material(plant, p)?);
                    rules.push(FormRule { types: [type_id(p, 3), type_id(p, 3)], class: BondKind::Core.class_name(p) });
                    rules.push(FormRule { types: [type_id(p, 3), type_id(p, 1)], class: BondKind::SkinCore.class_name(p) });
                    rules.push(FormRule { types: [type_id(p, 3), type_id(p, 2)], class: BondKind::SkinCore.class_name(p) });
                }
                parts.push(Part {
                    kind: pc.0,
                    x_range: (x0, x1),
                    spheres: first..spheres.len(),
                    skin: layers * g.ring,
                    core: core_count,
                    layers,
                    ring: g.ring,
                    particle_diameter: d,
                    outer_diameter: g.outer_diameter,
                    packing,
                });
            }
        }
    }
    if outer_diameter == 0.0 {
        outer_diameter = parts.iter().map(|p| p.outer_diameter).fold(0.0, f64::max);
    }
    materials.push(set.steel()?);
    materials.push(set.polyethylene()?);
    let interactions = set.interactions_for(&materials)?;
    Ok(StalkSegment {
        spheres,
        materials,
        interactions,
        bond_classes: classes,
        rules,
        eta: set.eta,
        global_damping: set.global_damping,
        outer_diameter,
        length,
        layers: layers_total,
        resolution: res,
        parts,
    })
}

/// A sample of IN-p of about `length_m` (the skin layers whose centre lies within
/// ±length/2 of mid-internode), or the whole internode without its nodes (None).
pub fn internode_sample(set: &ParameterSet, plant: &PlantData, res: Resolution, p: usize, length_m: Option<f64>, seed: u64) -> Result<StalkSegment> {
    let g = internode_geometry(plant, res, p)?;
    match length_m {
        None => segment(set, plant, res, (p, 0.0), (p, 1.0), seed),
        Some(l) => {
            if !(l > 0.0 && l <= g.length + 1e-12) {
                return Err(LabError::Invalid(format!("sample of IN-{p}: length {l} m must be in (0, {}] m", g.length)));
            }
            let h = 0.5 * l / g.length;
            segment(set, plant, res, (p, 0.5 - h), (p, 0.5 + h), seed)
        }
    }
}

/// IN-p with the node below (N-p) and the node above (N-(p+1)).
pub fn internode_with_nodes(set: &ParameterSet, plant: &PlantData, res: Resolution, p: usize, seed: u64) -> Result<StalkSegment> {
    let layout = Layout::new(plant, res, set.eta)?;
    let a = layout.node_position(p)?;
    let b = layout.node_position(p + 1)?;
    segment(set, plant, res, a, b, seed)
}

/// Bonds the engine's formation (pairs closer than η (r_a + r_b) whose types match a rule)
/// will make on a segment.
#[derive(Clone, Debug, Default)]
pub struct BondCensus {
    /// (class name, bonds), in the order of the segment's classes.
    pub per_class: Vec<(String, usize)>,
    /// Bonds per sphere (2 × bonds / spheres) of the whole segment.
    pub bonds_per_particle: f64,
    /// Bonds per core sphere (every bond of a core sphere counted once for it).
    pub bonds_per_core_particle: f64,
    /// Core spheres.
    pub core_spheres: usize,
    /// Core spheres with no bond.
    pub unbonded_core: usize,
    /// Spheres of any kind with no bond.
    pub unbonded: usize,
    /// Pairs within reach whose types match no rule.
    pub unmatched_pairs: usize,
    /// Bonds of every node of the segment: within the node layer, to the internode below,
    /// to the internode above.
    pub node_bonds: Vec<NodeBonds>,
}

/// Bonds of one node layer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NodeBonds {
    /// N-q.
    pub q: usize,
    /// Between its own spheres (36 for 12 + 6 + 1 touching spheres).
    pub internal: usize,
    /// To IN-(q−1) (skin and core).
    pub below: usize,
    /// To IN-q.
    pub above: usize,
}

impl BondCensus {
    /// Bonds of a class.
    pub fn count(&self, class: &str) -> usize {
        self.per_class.iter().find(|(c, _)| c == class).map_or(0, |x| x.1)
    }
}

impl StalkSegment {
    /// Spheres.
    pub fn sphere_count(&self) -> usize {
        self.spheres.len()
    }

    /// Turn every sphere about the stalk axis (x, through y = z = 0) by `angle` (rad, from
    /// +y towards +z): the loading direction of 5.3.1 (Figure 5.8(a)), since the apparatus
    /// always loads along z. Bonds form from the turned positions, so they turn with them.
    pub fn turn_about_axis(&mut self, angle: f64) {
        let (sin, cos) = angle.sin_cos();
        for s in &mut self.spheres {
            let [x, y, z] = s.position;
            s.position = [x, cos * y - sin * z, sin * y + cos * z];
        }
    }

    /// The `[bonds.form]` of this segment.
    pub fn form(&self) -> FormDef {
        FormDef { eta: self.eta, rules: self.rules.clone() }
    }

    /// A scenario file with this segment (materials, interactions, classes, spheres, bond
    /// formation) under `meta`; add geometry, inputs and outputs to it.
    pub fn scenario_file(&self, meta: Meta) -> ScenarioFile {
        ScenarioFile {
            scenario: meta,
            numerics: Numerics::default(),
            capacity: CapacityDef::default(),
            materials: self.materials.clone(),
            interactions: self.interactions.clone(),
            bond_classes: self.bond_classes.clone(),
            spheres: self.spheres.clone(),
            chains: Vec::new(),
            clumps: Vec::new(),
            bonds: BondsDef { form: Some(self.form()), explicit: Vec::new() },
            geometry: Vec::new(),
            loads: Vec::new(),
            rigid_drives: Vec::new(),
            inputs: Vec::new(),
            outputs: Vec::new(),
            checks: Vec::new(),
        }
    }

    /// The segment as scenario-file TOML (`[[material]]`, `[[interaction]]`,
    /// `[[bond_class]]`, `[[sphere]]`, `[bonds.form]`), to be appended to a `[scenario]`
    /// (and `[numerics]`, geometry ...) section. Written by the scenario format's own
    /// serialiser, so every field (modulus scales, plastic laws) is kept.
    pub fn to_toml(&self) -> String {
        #[derive(serde::Serialize)]
        struct Fragment<'a> {
            material: &'a [MaterialDef],
            interaction: &'a [InteractionDef],
            bond_class: &'a [BondClassDef],
            sphere: &'a [SphereDef],
            bonds: BondsDef,
        }
        let fragment = Fragment {
            material: &self.materials,
            interaction: &self.interactions,
            bond_class: &self.bond_classes,
            sphere: &self.spheres,
            bonds: BondsDef { form: Some(self.form()), explicit: Vec::new() },
        };
        let head = format!("# stalk segment: {} spheres, {} layers, length {:?} m, resolution {}\n", self.spheres.len(), self.layers, self.length, self.resolution.name());
        head + &toml::to_string(&fragment).expect("a stalk segment is plain TOML data")
    }

    /// The bonds formation will make (same criterion as the engine, E.15).
    pub fn census(&self) -> BondCensus {
        let n = self.spheres.len();
        let mut out = BondCensus { per_class: self.bond_classes.iter().map(|c| (c.name.clone(), 0)).collect(), ..Default::default() };
        if n == 0 {
            return out;
        }
        let node_type = |t: u16| matches!(t % 10, 0);
        let pos: Vec<[f64; 3]> = self.spheres.iter().map(|s| s.position).collect();
        let r_small = self.spheres.iter().filter(|s| !node_type(s.type_id)).map(|s| s.radius).fold(0.0, f64::max);
        let r_all = self.spheres.iter().map(|s| s.radius).fold(0.0, f64::max);
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &pos {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let cell = (2.0 * self.eta * r_small.max(1e-9)).max(1e-9);
        let mut degree = vec![0usize; n];
        let mut count_pair = |i: usize, j: usize, out: &mut BondCensus| {
            let (a, b) = (&self.spheres[i], &self.spheres[j]);
            let d = [a.position[0] - b.position[0], a.position[1] - b.position[1], a.position[2] - b.position[2]];
            let reach = self.eta * (a.radius + b.radius);
            if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] >= reach * reach {
                return;
            }
            let rule = self.rules.iter().find(|r| (r.types[0] == a.type_id && r.types[1] == b.type_id) || (r.types[0] == b.type_id && r.types[1] == a.type_id));
            match rule {
                Some(r) => {
                    if let Some(e) = out.per_class.iter_mut().find(|(c, _)| *c == r.class) {
                        e.1 += 1;
                    }
                    let (ta, tb) = if a.type_id % 10 == 0 { (a.type_id, b.type_id) } else { (b.type_id, a.type_id) };
                    if ta % 10 == 0 {
                        let q = (ta / 10) as usize;
                        let k = match out.node_bonds.iter().position(|x| x.q == q) {
                            Some(k) => k,
                            None => {
                                out.node_bonds.push(NodeBonds { q, ..Default::default() });
                                out.node_bonds.len() - 1
                            }
                        };
                        let nb = &mut out.node_bonds[k];
                        if tb == ta {
                            nb.internal += 1;
                        } else if (tb / 10) as usize == q {
                            nb.above += 1;
                        } else {
                            nb.below += 1;
                        }
                    }
                    degree[i] += 1;
                    degree[j] += 1;
                }
                None => out.unmatched_pairs += 1,
            }
        };
        // Small–small pairs through a grid; pairs with a node sphere by a wider search.
        let small: Vec<usize> = (0..n).filter(|&i| !node_type(self.spheres[i].type_id)).collect();
        let grid_pos: Vec<[f64; 3]> = small.iter().map(|&i| pos[i]).collect();
        let mut g = super::pack::Grid::new(lo, hi, cell);
        g.fill(&grid_pos);
        g.pairs(|a, b| count_pair(small[a], small[b], &mut out));
        let nodes: Vec<usize> = (0..n).filter(|&i| node_type(self.spheres[i].type_id)).collect();
        for (k, &i) in nodes.iter().enumerate() {
            let reach = self.eta * (self.spheres[i].radius + r_all);
            g.within(&pos[i], reach, |a| count_pair(i, small[a], &mut out));
            for &j in &nodes[k + 1..] {
                count_pair(i, j, &mut out);
            }
        }
        out.node_bonds.sort_by_key(|x| x.q);
        let bonds: usize = out.per_class.iter().map(|x| x.1).sum();
        out.bonds_per_particle = 2.0 * bonds as f64 / n as f64;
        let core: Vec<usize> = (0..n).filter(|&i| self.spheres[i].type_id % 10 == 3).collect();
        out.core_spheres = core.len();
        out.unbonded_core = core.iter().filter(|&&i| degree[i] == 0).count();
        out.unbonded = degree.iter().filter(|&&d| d == 0).count();
        out.bonds_per_core_particle = if core.is_empty() { 0.0 } else { core.iter().map(|&i| degree[i]).sum::<usize>() as f64 / core.len() as f64 };
        out
    }

    /// Merge materials with equal E, ν and ρ under the first one's name (the engine holds at
    /// most 16 materials). Returns the number removed.
    pub fn merge_identical_materials(&mut self) -> usize {
        let mut rename: Vec<(String, String)> = Vec::new();
        let mut kept: Vec<MaterialDef> = Vec::new();
        // Identical also in every contact: the merge below keeps one interaction per renamed
        // pair, so two materials whose pairs differ (e.g. an internode's skin–steel
        // modulus_scale) must keep their own names.
        let pair = |a: &str, b: &str| {
            self.interactions
                .iter()
                .find(|i| (i.materials[0] == a && i.materials[1] == b) || (i.materials[0] == b && i.materials[1] == a))
                .map(|i| (i.restitution, i.static_friction, i.rolling_friction, i.modulus_scale))
        };
        let same_contacts = |k: &str, m: &str| {
            let own = pair(k, k);
            own == pair(m, m) && own == pair(k, m) && self.materials.iter().all(|x| x.name == k || x.name == m || pair(k, &x.name) == pair(m, &x.name))
        };
        for m in &self.materials {
            match kept.iter().find(|k| k.youngs_modulus == m.youngs_modulus && k.poisson_ratio == m.poisson_ratio && k.density == m.density && same_contacts(&k.name, &m.name)) {
                Some(k) => rename.push((m.name.clone(), k.name.clone())),
                None => kept.push(m.clone()),
            }
        }
        if rename.is_empty() {
            return 0;
        }
        for s in &mut self.spheres {
            if let Some((_, to)) = rename.iter().find(|(from, _)| *from == s.material) {
                s.material = to.clone();
            }
        }
        let removed = rename.len();
        self.materials = kept;
        let mut seen: Vec<[String; 2]> = Vec::new();
        let mut inter = Vec::new();
        for mut i in std::mem::take(&mut self.interactions) {
            for m in &mut i.materials {
                if let Some((_, to)) = rename.iter().find(|(from, _)| from == m) {
                    *m = to.clone();
                }
            }
            let key = if i.materials[0] <= i.materials[1] { i.materials.clone() } else { [i.materials[1].clone(), i.materials[0].clone()] };
            if !seen.contains(&key) {
                seen.push(key);
                inter.push(i);
            }
        }
        self.interactions = inter;
        removed
    }
}
