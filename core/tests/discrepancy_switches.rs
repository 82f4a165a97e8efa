//! The model switches of the discrepancy workflow's candidate effects (docs/discrepancy.md),
//! each off by default: the viscous (Kelvin–Voigt) bond law on the scalar path, contacts in
//! parallel with intact bonds, Weibull bond strengths.

mod common;
use common::*;
use maizedem_core::*;

const R: f64 = 1e-3;
const E: f64 = 1e9;

/// Two bonded spheres, A fixed, B pulled along x at `speed`: the bond's axial force is
/// k1 (ΔL + τ ΔL̇) = k1 (v t + τ v) for the viscous law, through the whole world step (the
/// rates from the particles' velocities), and k1 v t for the elastic one.
#[test]
fn viscous_bond_in_a_world_carries_k1_tau_times_the_stretch_rate() {
    let tau = 2e-7;
    let speed = 1e-3;
    for law in [LawKind::Elastic, LawKind::Viscous(ViscousParams { time_constant: tau })] {
        let mut w = world(2, 1, WorldConfig::default());
        let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
        let c = w.add_bond_class(BondClass { law, ..BondClass::elastic(E, 0.3) }).unwrap();
        w.add_sphere(SphereDesc::new(Vec3::zeros(), R, m).motion(Motion::Fixed)).unwrap();
        w.add_sphere(SphereDesc::new(Vec3::new(2.0 * R, 0.0, 0.0), R, m).motion(Motion::Prescribed).velocity(Vec3::new(speed, 0.0, 0.0)))
            .unwrap();
        w.add_bonds(&[(0, 1, c)]).unwrap();
        let dt = 1e-8;
        let n = 1000;
        w.step_n(n, dt).unwrap();
        let b = &w.bonds()[0];
        let k1 = b.stiffness.k1;
        // the bond was evaluated at the start of the last step, after n − 1 steps of travel
        let stretch = speed * dt * (n - 1) as f64;
        let want = k1 * (stretch + if matches!(law, LawKind::Viscous(_)) { tau * speed } else { 0.0 });
        let got = b.load.axial();
        println!("{law:?}: axial {got:e} N, expected {want:e} N");
        assert!(rel(got, want) < 1e-6, "{got} vs {want}");
    }
}

/// The SIMD lanes take elastic bonds only: a full chunk of viscous bonds falls back to the
/// scalar path and gets its dashpot (a lane-computed viscous bond would carry k1 ΔL only).
/// Eight bonded pairs (every lane width), each pulled at its own speed.
#[test]
fn viscous_bonds_take_the_scalar_path_not_the_elastic_lanes() {
    let tau = 2e-7;
    let pairs = 8;
    let mut w = world(2 * pairs, pairs, WorldConfig::default());
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    let c =
        w.add_bond_class(BondClass { law: LawKind::Viscous(ViscousParams { time_constant: tau }), ..BondClass::elastic(E, 0.3) }).unwrap();
    let mut list = Vec::new();
    for k in 0..pairs {
        let y = 10.0 * R * k as f64;
        let v = 1e-3 * (1.0 + k as f64);
        w.add_sphere(SphereDesc::new(Vec3::new(0.0, y, 0.0), R, m).motion(Motion::Fixed)).unwrap();
        w.add_sphere(SphereDesc::new(Vec3::new(2.0 * R, y, 0.0), R, m).motion(Motion::Prescribed).velocity(Vec3::new(v, 0.0, 0.0)))
            .unwrap();
        list.push((2 * k as u32, 2 * k as u32 + 1, c));
    }
    w.add_bonds(&list).unwrap();
    let dt = 1e-8;
    w.step_n(10, dt).unwrap();
    for b in w.bonds() {
        let v = 1e-3 * (1.0 + (b.a / 2) as f64);
        let want = b.stiffness.k1 * v * (9.0 * dt + tau);
        assert!(rel(b.load.axial(), want) < 1e-6, "bond {}-{}: {} vs {want}", b.a, b.b, b.load.axial());
    }
}

/// Two overlapping spheres joined by an intact bond: no contact by default (the thesis),
/// one contact with `bonded_contacts`, whose normal force is the Hertz force of the overlap.
#[test]
fn bonded_contacts_switch_keeps_the_contact_of_a_bonded_pair() {
    for on in [false, true] {
        let mut w = world(2, 1, WorldConfig { bonded_contacts: on, ..Default::default() });
        let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
        let c = w.add_bond_class(BondClass::elastic(E, 0.3)).unwrap();
        let overlap = 1e-5;
        w.add_sphere(SphereDesc::new(Vec3::zeros(), R, m).motion(Motion::Fixed)).unwrap();
        // free (two held particles never touch); the contact energy is read at the start of
        // the first step, before anything moves
        w.add_sphere(SphereDesc::new(Vec3::new(2.0 * R - overlap, 0.0, 0.0), R, m)).unwrap();
        w.add_bonds(&[(0, 1, c)]).unwrap();
        w.step(1e-9).unwrap();
        let d = w.diagnostics();
        assert_eq!(d.contacts, u32::from(on), "bonded_contacts {on}");
        if on {
            // Hertz: F = 4/3 E* √R* δ^1.5, E* = E / (2 (1 − ν²)), R* = R / 2
            let e_star = 1e8 / (2.0 * (1.0 - 0.09));
            let f = 4.0 / 3.0 * e_star * (R / 2.0).sqrt() * overlap.powf(1.5);
            assert!(rel(d.contact_energy, 0.4 * f * overlap) < 1e-6, "contact energy {} vs {}", d.contact_energy, 0.4 * f * overlap);
        } else {
            assert_eq!(d.contact_energy, 0.0);
        }
    }
}

/// Weibull strengths through the world: 20 000 bonds of mean S_T and ζ = 0.1 get a sample
/// mean and CoV within 1.5 % of them, and the same seed draws the same Gaussian words
/// (the stream position is the same for both distributions).
#[test]
fn weibull_strengths_have_the_class_mean_and_cov() {
    let n = 20_001;
    let (s, zeta) = (50e6, 0.1);
    let mut pos = Vec::new();
    for dist in [StrengthDistribution::Gaussian, StrengthDistribution::Weibull] {
        let mut w = world(n, n, WorldConfig { seed: 7, strength_distribution: dist, ..Default::default() });
        let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
        let c = w.add_bond_class(BondClass { tensile_strength: s, strength_cov: [zeta; 3], ..BondClass::elastic(E, 0.3) }).unwrap();
        chain(&mut w, n, R, m, c);
        let xs: Vec<f64> = w.bonds().iter().map(|b| b.strength[0]).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64).sqrt();
        println!("{dist:?}: mean {mean:e}, cov {}", sd / mean);
        assert!(rel(mean, s) < 0.015 * zeta);
        assert!(rel(sd / mean, zeta) < 0.015);
        let below = xs.iter().filter(|&&x| x < s * (1.0 - 2.3263 * zeta)).count() as f64 / xs.len() as f64;
        println!("  share below the Gaussian 1 % quantile: {below}");
        pos.push(below);
    }
    // the Weibull's longer weak tail: 2.4 % below the Gaussian 1 % quantile, against ~1 %
    assert!(pos[1] > 2.0 * pos[0], "{pos:?}");
}
