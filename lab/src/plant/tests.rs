//! Tests of the plant builder (`cargo test -p maizedem-lab --release plant`).

use super::*;
use crate::scenario::Scenario;

fn setup(name: &str) -> (ParameterSet, PlantData) {
    (ParameterSet::load(name).unwrap(), PlantData::load().unwrap())
}

#[test]
fn plant_data_parses() {
    let plant = PlantData::load().unwrap();
    assert_eq!(plant.internodes.len(), 10);
    assert_eq!(plant.nodes.len(), 11);
    assert_eq!((plant.section_a_ring, plant.section_b_ring), (38, 18));
    assert_eq!(plant.node_rings, (12, 6, 1));
    assert!((plant.core_porosity - 0.60).abs() < 1e-12);
    let in4 = plant.internode(4).unwrap();
    assert!((in4.diameter - 18.35e-3).abs() < 1e-12 && in4.core_count == 25475 && in4.density == 1134.0);
    assert!(plant.internode(6).unwrap().core_diameter_range.is_none());
}

#[test]
fn parameter_sets_answer_per_internode() {
    let plant = PlantData::load().unwrap();
    match ParameterSet::load("nope") {
        Err(crate::LabError::Unknown(m)) => assert!(m.contains("reference") && m.contains("calibrated-thesis"), "{m}"),
        other => panic!("{other:?}"),
    }
    for name in PARAMETER_SETS {
        let set = ParameterSet::load(name).unwrap();
        assert!((set.eta - 1.15).abs() < 1e-12 && (set.global_damping - 0.5).abs() < 1e-12);
        for p in 1..=10 {
            let mats = set.materials(&plant, p).unwrap();
            let skin = mats.iter().find(|m| m.name == format!("skin.IN-{p}")).unwrap();
            assert_eq!(skin.density, plant.internode(p).unwrap().density);
            let classes = set.bond_classes(&plant, p).unwrap();
            assert!(classes.iter().any(|c| c.name == format!("skin_longitudinal.IN-{p}")));
            assert!(classes.iter().all(|c| (c.damping - 0.5).abs() < 1e-12));
            let inter = set.interactions(&plant, p).unwrap();
            assert!(inter.iter().any(|i| i.materials == ["ear".to_string(), "steel".to_string()] || i.materials == ["steel".to_string(), "ear".to_string()]));
        }
    }
    // Table 7.1 overrides: IN-4 core E_P 200 MPa, skin L. S_T 500 MPa; IN-6 tr. E_B 80 MPa.
    let cal = ParameterSet::load("calibrated-thesis").unwrap();
    assert_eq!(cal.core_material(&plant, 4).unwrap().youngs_modulus, 200e6);
    assert_eq!(cal.bond_class(BondKind::SkinTransversal, 6).unwrap().youngs_modulus, 80e6);
    let ear_pe = cal.interactions_for(&[cal.ear().unwrap(), cal.polyethylene().unwrap()]).unwrap();
    assert_eq!(ear_pe.len(), 1);
    assert!((ear_pe[0].restitution - 0.88).abs() < 1e-12);
    let r = ParameterSet::load("reference").unwrap();
    assert_eq!(r.bond_class(BondKind::Core, 4).unwrap().youngs_modulus, 4e6);
    assert_eq!(r.bond_class(BondKind::ShankEar, 6).unwrap().name, "shank_ear");
}

#[test]
fn resolution_parses() {
    assert_eq!("thesis".parse::<Resolution>().unwrap(), Resolution::Thesis);
    assert_eq!("coarse".parse::<Resolution>().unwrap(), Resolution::Coarse);
    assert_eq!(Resolution::default(), Resolution::Coarse);
    assert!("fine".parse::<Resolution>().is_err());
}

#[test]
fn thesis_geometry_reproduces_table_5_1() {
    let plant = PlantData::load().unwrap();
    for p in 1..=10 {
        let g = internode_geometry(&plant, Resolution::Thesis, p).unwrap();
        let row = plant.internode(p).unwrap();
        assert!((g.particle_diameter - row.skin_particle_diameter).abs() < 0.05e-3, "IN-{p}: d_p {} vs {}", g.particle_diameter, row.skin_particle_diameter);
        assert!((g.outer_diameter - row.diameter).abs() < 1e-12);
    }
    for q in 1..=11 {
        let n = node_geometry(&plant, q).unwrap();
        let row = plant.node(q).unwrap();
        assert!((n.particle_diameter - row.particle_diameter).abs() < 0.05e-3, "N-{q}");
        assert!((n.outer_diameter / n.particle_diameter - 4.864).abs() < 1e-3);
    }
}

#[test]
fn thesis_skin_counts_whole_internode() {
    let (set, plant) = setup("reference");
    // Section B (no core): the whole IN-6 is quick.
    let s6 = internode_sample(&set, &plant, Resolution::Thesis, 6, None, 1).unwrap();
    assert_eq!(s6.parts.len(), 1);
    assert_eq!(s6.parts[0].skin, 1332);
    assert_eq!(s6.spheres.len(), 1332);
    assert!((s6.length - 155.4e-3).abs() < 0.5e-3);
    // IN-4 skin from the layout (its core is built in the slow test below).
    let g = internode_geometry(&plant, Resolution::Thesis, 4).unwrap();
    assert_eq!(g.layers * g.ring, 4864);
}

#[test]
fn node_layer_geometry() {
    let (set, plant) = setup("reference");
    let seg = internode_with_nodes(&set, &plant, Resolution::Coarse, 6, 3).unwrap();
    let kinds: Vec<PartKind> = seg.parts.iter().map(|p| p.kind).collect();
    assert_eq!(kinds, vec![PartKind::Node(6), PartKind::Internode(6), PartKind::Node(7)]);
    let n = &seg.parts[0];
    assert_eq!(n.spheres.len(), 19);
    let d = n.particle_diameter;
    // Outer diameter of the layer = 4.864 d.
    let rmax = seg.spheres[n.spheres.clone()].iter().map(|s| (s.position[1].hypot(s.position[2])) + s.radius).fold(0.0, f64::max);
    assert!((2.0 * rmax / d - 4.8637).abs() < 1e-3);
    // Every node sphere touches at least two others (no overlap).
    let sp = &seg.spheres[n.spheres.clone()];
    for (i, a) in sp.iter().enumerate() {
        let mut touching = 0;
        for (j, b) in sp.iter().enumerate() {
            if i != j {
                let dist = ((a.position[1] - b.position[1]).powi(2) + (a.position[2] - b.position[2]).powi(2)).sqrt();
                assert!(dist > d * (1.0 - 1e-9));
                if dist < d * (1.0 + 1e-9) {
                    touching += 1;
                }
            }
        }
        assert!(touching >= 2);
    }
    // The first skin layer rests on the node: the closest node–skin pair touches, none overlaps.
    let mut closest = f64::INFINITY;
    for a in &seg.spheres[n.spheres.clone()] {
        for b in &seg.spheres[seg.parts[1].spheres.clone()] {
            let dist = ((a.position[0] - b.position[0]).powi(2) + (a.position[1] - b.position[1]).powi(2) + (a.position[2] - b.position[2]).powi(2)).sqrt();
            closest = closest.min(dist / (a.radius + b.radius));
        }
    }
    assert!((closest - 1.0).abs() < 1e-9, "closest node-skin pair at {closest} x touching");
    // Node bonds reach the skin on both sides.
    let c = seg.census();
    assert!(c.count("node") > 2 * 36, "node bonds {}", c.count("node"));
    for nb in &c.node_bonds {
        assert_eq!(nb.internal, 36);
    }
    assert!(c.node_bonds[0].above > 0 && c.node_bonds[1].below > 0);
    assert_eq!(c.unbonded, 0);
    assert_eq!(c.unmatched_pairs, 0);
}

fn core_checks(seg: &StalkSegment, p: usize, expect_count: Option<usize>) {
    core_checks_on(&PlantData::load().unwrap(), seg, p, expect_count)
}

fn core_checks_on(plant: &PlantData, seg: &StalkSegment, p: usize, expect_count: Option<usize>) {
    let part = seg.parts.iter().find(|x| x.kind == PartKind::Internode(p)).unwrap();
    let rep = part.packing.as_ref().unwrap();
    let porosity = 1.0 - rep.solid_fraction;
    assert!((porosity - 0.60).abs() < 0.02, "porosity {porosity}");
    assert!(rep.max_overlap < 0.001, "overlap {}", rep.max_overlap);
    assert_eq!(rep.isolated, 0);
    if let Some(n) = expect_count {
        let rel = (part.core as f64 - n as f64) / n as f64;
        assert!(rel.abs() < 0.05, "core count {} vs {n}", part.core);
    }
    // Core spheres inside the core cylinder, clear of the skin.
    let g = internode_geometry(plant, seg.resolution, p).unwrap();
    let rc = g.core.unwrap().radius;
    for s in &seg.spheres[part.spheres.clone()] {
        if s.type_id % 10 == 3 {
            assert!(s.position[1].hypot(s.position[2]) + s.radius <= rc * (1.0 + 1e-9));
        }
    }
    let c = seg.census();
    assert_eq!(c.unbonded_core, 0, "unbonded core spheres");
    assert_eq!(c.unmatched_pairs, 0);
    eprintln!(
        "IN-{p} {:?}: skin {} core {} layers {} | packing {:.3} s, {} sweeps, {} rounds, overlap {:.2e} | bonds/particle {:.2}, per core {:.2}",
        seg.resolution, part.skin, part.core, part.layers, rep.seconds, rep.sweeps, rep.rounds, rep.max_overlap, c.bonds_per_particle, c.bonds_per_core_particle
    );
}

#[test]
fn coarse_core_in4() {
    let (set, plant) = setup("reference");
    let seg = internode_sample(&set, &plant, Resolution::Coarse, 4, None, 7).unwrap();
    core_checks(&seg, 4, None);
}

#[test]
fn section_b_pith_is_a_switch() {
    // The thesis's sets keep Section B hollow; the pith (ours, plant.toml
    // [structure.section_B_pith]) gives IN-8 a core packed and bonded like Section A's.
    for name in ["reference", "calibrated-thesis"] {
        let set = ParameterSet::load(name).unwrap();
        assert!(!set.section_b_pith());
        assert!(set.plant().unwrap().internodes.iter().filter(|r| r.section == Section::B).all(|r| r.core_diameter_range.is_none()));
    }
    let (set, hollow) = setup("reference");
    let plant = hollow.clone().with_section_b_pith();
    let r8 = plant.internode(8).unwrap();
    let (lo, hi) = r8.core_diameter_range.unwrap();
    // IN-5's ratio 0.6/1.2 … 1.0/1.2 on IN-8's 1.5 mm skin particle.
    assert!((lo - 0.75e-3).abs() < 1e-6 && (hi - 1.25e-3).abs() < 1e-6, "{lo} {hi}");
    assert!(plant.internode(4).unwrap().core_diameter_range == hollow.internode(4).unwrap().core_diameter_range);
    for res in [Resolution::Coarse, Resolution::Thesis] {
        let seg = internode_sample(&set, &plant, res, 8, Some(0.02), 3).unwrap();
        core_checks_on(&plant, &seg, 8, None);
        let c = seg.census();
        let (core, skin_core) = (c.count("core.IN-8"), c.count("skin_core.IN-8"));
        assert!(core > 0 && skin_core > 0, "{res:?}: core {core} skin_core {skin_core}");
        let empty = internode_sample(&set, &hollow, res, 8, Some(0.02), 3).unwrap();
        assert_eq!(empty.parts[0].core, 0);
        assert_eq!(empty.parts[0].skin, seg.parts[0].skin);
    }
}

#[test]
fn thesis_core_in4() {
    // The whole thesis IN-4 (4864 skin + ~25 500 core spheres); packs in ~1 s (release).
    let (set, plant) = setup("reference");
    let seg = internode_sample(&set, &plant, Resolution::Thesis, 4, None, 7).unwrap();
    assert_eq!(seg.parts[0].skin, 4864);
    core_checks(&seg, 4, Some(25475));
}

#[test]
fn thesis_core_in4_sample() {
    // A 20 mm thesis-resolution sample: same packing, fast.
    let (set, plant) = setup("reference");
    let seg = internode_sample(&set, &plant, Resolution::Thesis, 4, Some(0.02), 7).unwrap();
    let part = &seg.parts[0];
    let expect = (25475.0 * part.layers as f64 / 128.0).round() as usize;
    core_checks(&seg, 4, Some(expect));
}

#[test]
fn deterministic_for_a_seed() {
    let (set, plant) = setup("calibrated-thesis");
    let a = internode_sample(&set, &plant, Resolution::Coarse, 3, Some(0.03), 42).unwrap();
    let b = internode_sample(&set, &plant, Resolution::Coarse, 3, Some(0.03), 42).unwrap();
    let c = internode_sample(&set, &plant, Resolution::Coarse, 3, Some(0.03), 43).unwrap();
    assert_eq!(a.spheres.len(), b.spheres.len());
    for (x, y) in a.spheres.iter().zip(&b.spheres) {
        assert_eq!(x.position, y.position);
        assert_eq!(x.radius, y.radius);
        assert_eq!(x.type_id, y.type_id);
    }
    let differs = a.spheres.len() != c.spheres.len() || a.spheres.iter().zip(&c.spheres).any(|(x, y)| x.position != y.position);
    assert!(differs);
}

#[test]
fn coarse_sample_builds_and_forms_the_skin_bonds() {
    let (set, plant) = setup("reference");
    let seg = internode_sample(&set, &plant, Resolution::Coarse, 4, Some(0.05), 11).unwrap();
    assert_eq!(seg.parts.len(), 1);
    let (layers, ring) = (seg.layers, seg.parts[0].ring);
    assert_eq!(ring, COARSE_RING_A);
    assert!((seg.length - 0.05).abs() <= seg.parts[0].particle_diameter);
    let text = format!(
        "[scenario]\nname = \"in4_coarse_sample\"\ndescription = \"coarse IN-4 50 mm sample\"\nduration = 1e-3\n\n[numerics]\nintegrator = \"explicit_euler\"\ndt_safety = 0.1\n\n{}",
        seg.to_toml()
    );
    let scenario = Scenario::from_toml_str(&text).unwrap();
    let run = crate::Run::build(&scenario).unwrap();
    let w = run.world();
    assert_eq!(w.particles().len(), seg.spheres.len());
    let class_id = |name: &str| seg.bond_classes.iter().position(|c| c.name == name).unwrap() as u16;
    let count = |name: &str| w.bonds().iter().filter(|b| b.class == class_id(name)).count();
    let long = count("skin_longitudinal.IN-4");
    let tr = count("skin_transversal.IN-4");
    assert_eq!(tr, layers * ring, "transversal");
    assert_eq!(long, (layers - 1) * ring, "longitudinal");
    // The engine forms exactly what the census predicts.
    let census = seg.census();
    for (name, n) in &census.per_class {
        assert_eq!(count(name), *n, "{name}");
    }
    assert_eq!(census.unbonded_core, 0);
    // Same world through scenario_file().
    let meta = scenario.file().scenario.clone();
    assert_eq!(seg.scenario_file(meta).spheres.len(), seg.spheres.len());
    eprintln!(
        "coarse IN-4 50 mm: {} spheres, bonds {} (long {long}, tr {tr}, core {}, skin-core {}), bonds/particle {:.2}, per core {:.2}",
        seg.spheres.len(),
        w.bonds().len(),
        count("core.IN-4"),
        count("skin_core.IN-4"),
        census.bonds_per_particle,
        census.bonds_per_core_particle
    );
}

#[test]
fn multi_internode_segment() {
    let (set, plant) = setup("calibrated-thesis");
    let seg = segment(&set, &plant, Resolution::Coarse, (5, 0.8), (6, 0.2), 5).unwrap();
    let kinds: Vec<PartKind> = seg.parts.iter().map(|p| p.kind).collect();
    assert_eq!(kinds, vec![PartKind::Internode(5), PartKind::Node(6), PartKind::Internode(6)]);
    assert!(seg.spheres[0].position[0] > 0.0);
    assert!((seg.parts[0].x_range.0).abs() < 1e-15);
    let names: Vec<&str> = seg.materials.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, vec!["skin.IN-5", "core.IN-5", "node.N-6", "skin.IN-6", "steel", "polyethylene"]);
    let c = seg.census();
    assert_eq!(c.unmatched_pairs, 0);
    assert_eq!(c.unbonded, 0);
    assert!(seg.rules.iter().any(|r| r.types == [60, 53] && r.class == "node"));
    assert!(segment(&set, &plant, Resolution::Coarse, (6, 0.5), (5, 0.5), 5).is_err());
    assert!(segment(&set, &plant, Resolution::Coarse, (11, 0.0), (11, 0.5), 5).is_err());
}

/// Counts per internode at both resolutions (`cargo test --release plant_report -- --ignored --nocapture`).
#[test]
#[ignore = "report: prints the particle and bond counts of the whole stalk"]
fn plant_report() {
    let (set, plant) = setup("reference");
    for res in [Resolution::Thesis, Resolution::Coarse] {
        let t = std::time::Instant::now();
        let seg = segment(&set, &plant, res, (1, -10.0), (10, 10.0), 1).unwrap();
        let secs = t.elapsed().as_secs_f64();
        let c = seg.census();
        eprintln!("== {:?}: {} spheres, length {:.1} mm, built in {secs:.2} s; bonds/particle {:.2}, per core {:.2}, unbonded {} (core {}), unmatched {}",
            res, seg.spheres.len(), seg.length * 1e3, c.bonds_per_particle, c.bonds_per_core_particle, c.unbonded, c.unbonded_core, c.unmatched_pairs);
        for part in &seg.parts {
            match part.kind {
                PartKind::Internode(p) => {
                    let pk = part.packing.as_ref();
                    eprintln!("  IN-{p:<2} ring {:>2} d_p {:.3} mm layers {:>3} L {:.1} mm skin {:>5} core {:>5}{}",
                        part.ring, part.particle_diameter * 1e3, part.layers, (part.x_range.1 - part.x_range.0) * 1e3, part.skin, part.core,
                        pk.map_or(String::new(), |r| format!(" | porosity {:.4} overlap {:.2e} sweeps {} rounds {} {:.2} s", 1.0 - r.solid_fraction, r.max_overlap, r.sweeps, r.rounds, r.seconds)));
                }
                PartKind::Node(q) => {
                    let nb = c.node_bonds.iter().find(|x| x.q == q).copied().unwrap_or_default();
                    let pl = Layout::new(&plant, res, set.eta).unwrap().node_placement[q - 1];
                    let h = |x: Option<(f64, usize)>| x.map_or("-".to_string(), |(h, n)| format!("{:.3} mm ({n} pairs)", h * 1e3));
                    eprintln!("  N-{q:<3} d_N {:.3} mm spheres {} rot {:.2} deg, gap below {} above {} | bonds internal {} below {} above {}",
                        part.particle_diameter * 1e3, part.skin + part.core, pl.rotation.to_degrees(), h(pl.below), h(pl.above), nb.internal, nb.below, nb.above);
                }
            }
        }
        for (name, n) in &c.per_class {
            eprintln!("  {name}: {n}");
        }
    }
}

#[test]
fn coarse_sample_stays_at_rest() {
    // Formed at its packing, the sample is (nearly) in equilibrium: stepping it breaks no bond.
    let (set, plant) = setup("reference");
    let seg = internode_sample(&set, &plant, Resolution::Coarse, 4, Some(0.02), 3).unwrap();
    // The thesis's numerics: explicit Euler, time step safety factor 0.1 (5.3.1, 6.6).
    let text = format!("[scenario]\nname = \"rest\"\nduration = 1e-3\n\n[numerics]\nintegrator = \"explicit_euler\"\ndt_safety = 0.1\n\n{}", seg.to_toml());
    let mut run = crate::Run::build(&Scenario::from_toml_str(&text).unwrap()).unwrap();
    let bonds = run.world().bonds().len();
    let ke = run.output_index("kinetic_energy").unwrap();
    let broken = run.output_index("broken_bonds").unwrap();
    let dt = run.dt();
    run.step(2000).unwrap();
    let (k, b) = (run.output(ke).unwrap(), run.output(broken).unwrap());
    eprintln!("rest: {} spheres, {bonds} bonds, dt {dt:.3e} s, after 2000 steps KE {k:.3e} J, broken {b}", seg.spheres.len());
    assert_eq!(b, 0.0);
    assert!(k < 1e-12, "kinetic energy {k} J");
}

#[test]
fn whole_coarse_stalk_fits_the_engine() {
    // 28 materials before merging; the engine holds 16 (and 32 bond classes).
    let (set, plant) = setup("calibrated-thesis");
    let mut seg = segment(&set, &plant, Resolution::Coarse, (1, -10.0), (10, 10.0), 2).unwrap();
    assert_eq!(seg.parts.len(), 21);
    assert_eq!(seg.materials.len(), 28);
    seg.merge_identical_materials();
    assert!(seg.materials.len() <= 16, "{} materials", seg.materials.len());
    assert!(seg.bond_classes.len() <= 32, "{} classes", seg.bond_classes.len());
    let t = std::time::Instant::now();
    let text = format!("[scenario]\nname = \"stalk\"\nduration = 1e-3\n\n{}", seg.to_toml());
    let run = crate::Run::build(&Scenario::from_toml_str(&text).unwrap()).unwrap();
    let census = seg.census();
    let total: usize = census.per_class.iter().map(|x| x.1).sum();
    assert_eq!(run.world().bonds().len(), total);
    eprintln!("whole coarse stalk: {} spheres, {} materials, {} classes, {total} bonds, built in {:.2} s", seg.spheres.len(), seg.materials.len(), seg.bond_classes.len(), t.elapsed().as_secs_f64());
}

/// calibrated-coarse.toml (generated by `python -m maizedem.calibrate`) is the reference set
/// with the fitted factors of [fit.IN-p] applied: E_B and strengths of a class scaled
/// together (the longitudinal skin's E_B also by its stiffness-only factor), E_P of the
/// particles (the core's also by `core_particles`); the numbers the lab reads agree with the
/// factors stored.
#[test]
fn calibrated_coarse_is_the_reference_set_times_the_stored_factors() {
    let text = include_str!("../../../data/parameters/calibrated-coarse.toml");
    let file: toml::Table = toml::from_str(text).unwrap();
    let fit = file["fit"].as_table().unwrap();
    assert!(fit["command"].as_str().unwrap().starts_with("python -m maizedem.calibrate"));
    let plant = PlantData::load().unwrap();
    let (refset, cal) = (ParameterSet::load("reference").unwrap(), ParameterSet::load("calibrated-coarse").unwrap());
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-3 * b.abs();
    for p in 1..=10 {
        let f = fit[&format!("IN-{p}")]["factors"].as_table().unwrap();
        let num = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)).unwrap();
        let k = |g: &str| num(&f[g]);
        // E_B of the longitudinal skin also carries its stiffness-only factor (when fitted)
        let stiffness = f.get("skin_longitudinal_stiffness").map_or(1.0, num);
        for (kind, g, e_only) in [(BondKind::SkinTransversal, "skin_transversal", 1.0), (BondKind::SkinLongitudinal, "skin_longitudinal", stiffness)] {
            let (r, c) = (refset.bond_class(kind, p).unwrap(), cal.bond_class(kind, p).unwrap());
            assert!(close(c.youngs_modulus, k(g) * e_only * r.youngs_modulus), "IN-{p} {g}: E_B {} vs {} × {e_only} × {}", c.youngs_modulus, k(g), r.youngs_modulus);
            assert!(close(c.tensile_strength.value(), k(g) * r.tensile_strength.value()), "IN-{p} {g}: S_T");
            assert!(close(c.shear_strength.value(), k(g) * r.shear_strength.value()), "IN-{p} {g}: S_S");
            assert_eq!(c.poisson_ratio, r.poisson_ratio);
        }
        let e_skin = cal.skin_material(&plant, p).unwrap().youngs_modulus;
        assert!(close(e_skin, k("skin_particles") * refset.skin_material(&plant, p).unwrap().youngs_modulus), "IN-{p} skin E_P");
        if p <= 5 {
            let (r, c) = (refset.bond_class(BondKind::Core, p).unwrap(), cal.bond_class(BondKind::Core, p).unwrap());
            assert!(close(c.youngs_modulus, k("core") * r.youngs_modulus), "IN-{p} core E_B");
            // the core particles' E_P also carries core_particles (fit 13; absent = 1)
            let particles = f.get("core_particles").map_or(1.0, num);
            assert!(
                close(cal.core_material(&plant, p).unwrap().youngs_modulus, k("core") * particles * refset.core_material(&plant, p).unwrap().youngs_modulus),
                "IN-{p} core E_P"
            );
        }
    }
}

/// [`hang`]: the shank's #1 rests on the skin envelope, #10 is within bond-forming reach of
/// the ear's first sphere only and overlaps none, and the ear's centre of mass lies at the
/// measured 9.42 cm from the stalk axis and, where the span allows, at the wanted height;
/// where it does not, the base is held a skin layer plus a shank radius inside the span.
#[test]
fn the_ear_hangs_at_its_measured_position() {
    let (ear, shank) = (Ear::load().unwrap(), Shank::load().unwrap());
    assert!((ear.cm_height - 0.9399).abs() < 1e-12 && (ear.cm_radial - 0.0942).abs() < 1e-12);
    let eta = 1.15;
    let site = ShankSite { skin_radius: 8.0e-3, skin_particle_diameter: 2.0e-3, span: (0.0, 0.2) };
    let dist = |a: [f64; 3], b: [f64; 4]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    for cm_height in [0.12, -0.5, 1.0] {
        let h = hang(&ear, &shank, eta, &site, cm_height).unwrap();
        let rs = h.shank_radius;
        assert_eq!(h.shank.len(), 10);
        assert!((h.shank[0][0] - (site.skin_radius + rs)).abs() < 1e-15, "#1 at radius {}", h.shank[0][0]);
        let tip = h.shank[9];
        let d1 = dist(tip, h.ear[0]);
        assert!(d1 < eta * (rs + h.ear[0][3]) && d1 > rs + h.ear[0][3], "#10 to sphere 1: {d1} m");
        for s in &h.ear[1..] {
            assert!(dist(tip, *s) >= eta * (rs + s[3]), "#10 within reach of another ear sphere");
        }
        // the ear's centre of mass: on its axis, at Ear::centre_of_mass from the butt end
        let axis: Vec<f64> = (0..3).map(|k| (h.ear[1][k] - h.ear[0][k]) / (ear.spheres[1].0 - ear.spheres[0].0)).collect();
        let cm: Vec<f64> = (0..3).map(|k| h.ear[0][k] + axis[k] * (ear.centre_of_mass() - ear.spheres[0].0)).collect();
        assert!((cm[0].hypot(cm[1]) - ear.cm_radial).abs() < 1e-12, "CM {} m from the axis", cm[0].hypot(cm[1]));
        assert!(h.tilt > 0.0 && h.tilt < std::f64::consts::FRAC_PI_2 && axis[2] < 0.0, "tilted down-outward");
        let margin = site.skin_particle_diameter + rs;
        let base = h.shank[0][2] - shank.centres[0].1;
        if cm_height == 0.12 {
            assert!((cm[2] - cm_height).abs() < 1e-12, "CM height {} m", cm[2]);
        } else {
            // too low or too high for the span: #1 held `margin` inside it
            let want = if cm_height < 0.12 { site.span.0 + margin } else { site.span.1 - margin };
            assert!((base + shank.centres[0].1 - want).abs() < 1e-12, "#1 at {} m, span {:?}", h.shank[0][2], site.span);
        }
    }
    assert!(hang(&ear, &shank, 1.0, &site, 0.12).is_err(), "η = 1: #10 cannot be bonded without touching");
}
