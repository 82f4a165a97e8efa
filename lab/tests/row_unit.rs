//! RU — the header row unit (thesis 5.5, chapter 8): the support load, settling and the
//! settled snapshot, the stalk rollers' torque and work bookkeeping, energy balances.
//! Coarse resolution, short horizons. The settling and roller tests use `stalk=rigid`
//! (only the shank and the ear move): the flexible coarse plant takes ~0.14 s per step at
//! dt 2.1e-7 s, ~1.2 M steps to settle (docs/row_unit.md).

use maizedem_core::Vec3;
use maizedem_lab::experiment::ru::driver::{RowUnit, OUTPUTS};
use maizedem_lab::experiment::ru::{data, number, Speeds};
use maizedem_lab::experiment::Options;
use maizedem_lab::scenario::{MotionDef, SphereDef};
use maizedem_lab::Scenario;


fn out(ru: &RowUnit, name: &str) -> f64 {
    ru.output(name).unwrap()
}

/// Every sphere whose centre lies in the support's bore carries 8.77 N down (5.5), every
/// other none; the count is reported.
#[test]
fn support_load_is_8_77_n_per_support_particle() {
    let ru = RowUnit::new("RU").unwrap();
    let d = data().unwrap();
    let depth = number(&d, "support", "bore_depth_mm").unwrap() * 1e-3;
    let w = ru.run().world();
    let mut n = 0;
    for p in w.particles() {
        let f = p.external_force;
        if p.position.z < depth && p.clump == u32::MAX {
            assert!((f - Vec3::new(0.0, 0.0, -8.77)).norm() < 1e-12, "support sphere at z {} carries {f:?}", p.position.z);
            n += 1;
        } else {
            assert_eq!(f, Vec3::zeros(), "sphere at z {} carries {f:?}", p.position.z);
        }
    }
    eprintln!("{n} support spheres, {:.1} N down in total (the thesis: 5000 N at its resolution)", 8.77 * n as f64);
    assert!(n > 100, "{n} support spheres");
    // Nothing of the unit or the support overlaps the plant at the start (the stump rests on
    // the soil plane: touching, no overlap).
    let mut closest = f64::INFINITY;
    for sh in w.shapes() {
        let body = &w.geometry_bodies()[sh.body as usize];
        for p in w.particles() {
            let gap = maizedem_core::geometry::proximity(&sh.shape, body, &p.position).distance - p.radius;
            assert!(gap > -1e-9, "sphere at {:?} overlaps a shape of body {} by {:e} m", p.position, sh.body, -gap);
            if sh.body != 0 {
                closest = closest.min(gap);
            }
        }
    }
    eprintln!("closest gap between the plant and the unit at the start: {:.2} mm", closest * 1e3);
    assert!(closest > 0.0);
    // Options the row unit refuses.
    for bad in ["RU?rate=2", "RU?mass=2", "RU?lead=-1", "RU?gap=0", "RU?stalk=bent", "RU?front=1"] {
        assert!(maizedem_lab::load(bad).is_err(), "{bad} accepted");
    }
}

/// The shank and ear on the (rigid) stalk settle: the ear's speed stays below 1e-3 m/s for
/// the hold time (5.5); the settled state restores exactly; a limit that cannot be met is
/// a clear error.
#[test]
fn plant_settles_and_the_settled_state_restores() {
    let mut ru = RowUnit::new("RU?stalk=rigid").unwrap();
    let s = ru.settle().unwrap();
    eprintln!("settled at {:.4} s, ear speed {:.2e} m/s (hold max {:.2e})", s.time, s.ear_speed, s.hold_max);
    assert!(s.ear_speed < 1e-3 && s.hold_max < 1e-3);
    assert_eq!(ru.speeds(), Speeds::thesis().unwrap(), "speeds restored after settling");
    let snap = ru.save_state().unwrap();
    let before = ru.outputs();
    ru.advance(2e-3).unwrap();
    assert!(out(&ru, "time") > before[0]);
    ru.load_state(&snap).unwrap();
    assert_eq!(ru.outputs(), before, "restored outputs");
    // Never settling within the allowed time is an error that says so.
    let mut ru = RowUnit::new("RU?stalk=rigid").unwrap();
    let e = ru.settle_with(1e-12, 1e-3, 1e-3, 5e-3).unwrap_err().to_string();
    assert!(e.contains("did not settle"), "{e}");
}

/// Moment about the roller's axis of the forces its contacts put on the probe spheres
/// (each touches nothing else: no bonds, fixed stalk spheres are not in contact lists), with
/// the sign of the reaction on the roller: −Σ [(x_p − o) × (F_p − m g) + T_p].
fn contact_moment(ru: &RowUnit, body: usize, side: f64) -> f64 {
    let w = ru.run().world();
    let b = &w.geometry_bodies()[body];
    let g = w.config().gravity;
    let mut m = Vec3::zeros();
    for p in w.particles().iter().filter(|p| p.type_id == PROBE && p.position.x * side > 0.0) {
        m -= (p.position - b.position).cross(&(p.force - g * p.mass)) + p.torque;
    }
    m.y
}

const PROBE: u16 = 250;

/// The rollers' reported torque is the moment of their contact forces about their axes,
/// their work is ∫ (τ·ω + F·v) dt of the reported loads, and the energy balance holds:
/// work of the driven bodies + loss of potential = Δ(kinetic + bond + contact) +
/// dissipated + released. The rigid plant (fixed spheres have no geometry contacts) with
/// two free probe spheres (r 3 mm) in front of the rollers' knife annulus, 39 mm from each
/// roller axis in line with a knife, 1 mm ahead of the knives' front ends. The loads are
/// those of the step, the positions (levers) those after its integration (moved by v dt ≈
/// 1e-5 m): so the moment matches the torque to 1e-5, not to round-off.
#[test]
fn roller_torque_work_and_energy_balance() {
    let mut f = maizedem_lab::experiment::build("RU", &Options::parse("stalk=rigid").unwrap()).unwrap();
    for side in [-1.0, 1.0] {
        let r = &f.geometry[if side < 0.0 { 1 } else { 2 }];
        assert_eq!(r.name, if side < 0.0 { "roller_left" } else { "roller_right" });
        // Where a knife is at the start: the left's at 90° (top), the right's (turned 45°) at 45°.
        let t: f64 = if side < 0.0 { 90f64.to_radians() } else { 45f64.to_radians() };
        let pos = [r.position[0] + 39e-3 * t.cos(), r.position[1] + 4e-3, r.position[2] + 39e-3 * t.sin()];
        f.spheres.push(SphereDef { name: None, position: pos, radius: 3e-3, material: "shank".into(), type_id: PROBE, motion: MotionDef::Free, velocity: [0.0; 3], angular_velocity: [0.0; 3] });
    }
    // A fifth of the default step: at 0.5 of the limit the knife–probe impacts are resolved
    // by few steps and the balance was off by 6.8 % (measured); at 0.1 by 0.2 %.
    f.numerics.dt_safety = 0.1;
    let mut ru = RowUnit::from_scenario(&Scenario::from_file(f).unwrap()).unwrap();
    let dt = ru.run().dt();
    let w0 = ru.outputs();
    let k = |n: &str| OUTPUTS.iter().position(|o| o.0 == n).unwrap();
    let (mut int_l, mut int_r, mut steps_in_contact, mut worst) = (0.0, 0.0, 0, 0.0f64);
    let omega = Speeds::thesis().unwrap().roller;
    let v = Speeds::thesis().unwrap().forward;
    let n = (12e-3 / dt).ceil() as usize;
    let mut peak: f64 = 0.0;
    for _ in 0..n {
        ru.advance(dt).unwrap();
        let w = ru.run().world();
        let (l, r) = (&w.geometry_bodies()[1], &w.geometry_bodies()[2]);
        int_l -= (l.torque.y * omega + l.force.y * v) * dt;
        int_r -= (-r.torque.y * omega + r.force.y * v) * dt;
        for (body, side, tau) in [(1, -1.0, l.torque.y), (2, 1.0, r.torque.y)] {
            let m = contact_moment(&ru, body, side);
            if tau != 0.0 {
                worst = worst.max((m - tau).abs() / tau.abs().max(1e-3));
                steps_in_contact += 1;
                peak = peak.max(tau.abs());
            } else {
                assert_eq!(m, 0.0);
            }
        }
    }
    let o = ru.outputs();
    eprintln!("{n} steps of {dt:.3e} s: {steps_in_contact} roller-steps in contact, peak |τ| {peak:.3e} N·m, worst |moment − torque|/|torque| {worst:.2e}; work {:.4e} / {:.4e} J, ∫(τω + F·v) {:.4e} / {:.4e} J", o[k("work_roller_left")], o[k("work_roller_right")], int_l, int_r);
    assert!(steps_in_contact > 10, "the rollers touched the probes in {steps_in_contact} roller-steps");
    assert!(worst < 1e-5, "torque vs contact moment: {worst:e}");
    for (a, b) in [(o[k("work_roller_left")], int_l), (o[k("work_roller_right")], int_r)] {
        assert!(a > 0.0 && (a - b).abs() <= 1e-9 * a.abs(), "roller work {a:e} vs ∫(τω + F·v) dt {b:e}");
    }
    // Energy balance over the run.
    let work: f64 = ["work_roller_left", "work_roller_right", "work_chopper", "work_deck", "work_chains", "work_support"].iter().map(|n| o[k(n)] - w0[k(n)]).sum();
    let lhs = work - (o[k("potential_energy")] - w0[k("potential_energy")]);
    let rhs: f64 = ["kinetic_energy", "bond_energy", "contact_energy", "dissipated_energy", "released_energy"].iter().map(|n| o[k(n)] - w0[k(n)]).sum();
    eprintln!("energy: work {work:.5e} J, work + potential loss {lhs:.5e} J, Δ(kinetic + bond + contact) + dissipated + released {rhs:.5e} J");
    assert!((lhs - rhs).abs() <= 0.02 * lhs.abs(), "energy balance: {lhs:e} vs {rhs:e}");
}

/// The flexible whole plant's first steps in gravity with the support loads: loss of
/// potential (gravity and the 8.77 N loads) = Δ(kinetic + bond + contact) + dissipated.
#[test]
fn flexible_plant_energy_balance_first_steps() {
    let mut ru = RowUnit::new("RU").unwrap();
    let w0 = ru.outputs();
    let dt = ru.run().dt();
    for _ in 0..60 {
        ru.advance(dt).unwrap();
    }
    let o = ru.outputs();
    let k = |n: &str| OUTPUTS.iter().position(|x| x.0 == n).unwrap();
    let du = o[k("potential_energy")] - w0[k("potential_energy")];
    let rhs: f64 = ["kinetic_energy", "bond_energy", "contact_energy", "dissipated_energy", "released_energy"].iter().map(|n| o[k(n)] - w0[k(n)]).sum();
    eprintln!("flexible, 60 steps: potential loss {:.5e} J, Δ(kinetic + bond + contact) + dissipated + released {rhs:.5e} J", -du);
    assert!(-du > 0.0);
    assert!((-du - rhs).abs() <= 0.05 * (-du), "energy balance: {:e} vs {rhs:e}", -du);
}

/// A passage, for the figures (docs/row_unit.md): `RU_SPEC` (default "RU"), `RU_SETTLE=1`
/// to settle first (and `RU_SNAPSHOT=path` to save the settled state), `RU_T` simulated
/// seconds after that (default 1e-3), `RU_H` communication step (default 1e-5 s), `RU_CSV`
/// output file (every output of the driver per communication step). Prints progress and
/// the wall time per simulated second.
/// `RU_T=2e-3 RU_CSV=/tmp/ru.csv cargo test --release -p maizedem-lab --test row_unit passage -- --ignored --nocapture`
#[test]
#[ignore]
fn passage() {
    use std::io::Write;
    let env = |k: &str, d: &str| std::env::var(k).unwrap_or_else(|_| d.to_string());
    let spec = env("RU_SPEC", "RU");
    let t = std::time::Instant::now();
    let mut ru = RowUnit::new(&spec).unwrap();
    let w = ru.run().world();
    eprintln!("{spec}: built in {:.1} s, {} particles, {} bonds, dt {:.3e} s", t.elapsed().as_secs_f64(), w.particles().len(), w.bonds().len(), ru.run().dt());
    if env("RU_SETTLE", "0") == "1" {
        let t = std::time::Instant::now();
        let s = ru.settle().unwrap();
        eprintln!("settled at {:.4} s (ear {:.2e} m/s) in {:.1} s wall", s.time, s.ear_speed, t.elapsed().as_secs_f64());
        if let Ok(p) = std::env::var("RU_SNAPSHOT") {
            std::fs::write(&p, ru.save_state().unwrap()).unwrap();
        }
    }
    let horizon: f64 = env("RU_T", "1e-3").parse().unwrap();
    let h: f64 = env("RU_H", "1e-5").parse().unwrap();
    let mut csv = std::fs::File::create(env("RU_CSV", "/tmp/ru.csv")).unwrap();
    let names: Vec<&str> = OUTPUTS.iter().map(|o| o.0).collect();
    writeln!(csv, "{}", names.join(",")).unwrap();
    let n = (horizon / h).round() as usize;
    let (t0, wall, cpu0) = (ru.run().time(), std::time::Instant::now(), cpu_seconds());
    for i in 0..n {
        ru.advance(h).unwrap();
        let o = ru.outputs();
        writeln!(csv, "{}", o.iter().map(|x| format!("{x:.6e}")).collect::<Vec<_>>().join(",")).unwrap();
        if (i + 1) % (n / 20).max(1) == 0 {
            eprintln!("t {:.5} s: roller torques {:.2} / {:.2} N·m, chopper {:.2} N·m, ear force {:.2} N, broken {}, wall {:.0} s, CPU {:.0} s", o[0], o[1], o[2], o[3], o[4], o[10], wall.elapsed().as_secs_f64(), cpu_seconds() - cpu0);
        }
    }
    let sim = ru.run().time() - t0;
    let cpu = cpu_seconds() - cpu0;
    eprintln!("{sim:.4e} s simulated in {:.1} s wall, {cpu:.1} s CPU (this process): {:.3e} s wall, {:.3e} s CPU per simulated second", wall.elapsed().as_secs_f64(), wall.elapsed().as_secs_f64() / sim, cpu / sim);
}

/// CPU time of this process so far (s), from /proc/self/stat (utime + stime, 100 ticks/s);
/// the machine is shared, so wall time overstates the cost.
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let f: Vec<&str> = s.rsplit_once(')').map(|x| x.1).unwrap_or("").split_whitespace().collect();
    let tick = |k: usize| f.get(k).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

/// Which bonds break in the first steps of the flexible plant, and where:
/// `RU_STEPS=300 cargo test -p maizedem-lab --test row_unit breakage_census -- --ignored --nocapture`.
#[test]
#[ignore]
fn breakage_census() {
    let mut ru = RowUnit::new(&std::env::var("RU_SPEC").unwrap_or_else(|_| "RU".into())).unwrap();
    let steps: usize = std::env::var("RU_STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(300);
    let dt = ru.run().dt();
    for _ in 0..steps {
        ru.advance(dt).unwrap();
    }
    let w = ru.run().world();
    let names = ru.run().output_names().to_vec();
    for n in names.iter().filter(|n| n.starts_with("broken_bonds.")) {
        let v = ru.output(n).unwrap();
        if v > 0.0 {
            eprintln!("{n}: {v}");
        }
    }
    let z: Vec<f64> = w.bonds().iter().filter(|b| !b.is_intact()).map(|b| w.particles()[b.a as usize].position.z).collect();
    let (lo, hi) = z.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| (l.min(x), h.max(x)));
    eprintln!("{} broken after {steps} steps ({:.2e} s); heights {:.1}…{:.1} mm; ear speed {:.2e} m/s", z.len(), ru.run().time(), lo * 1e3, hi * 1e3, ru.ear_speed());
}
