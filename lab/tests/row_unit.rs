//! RU — the header row unit (thesis 5.5, chapter 8): settling, support load, roller torque
//! and work bookkeeping, energy balance. Coarse resolution, short horizons.

use maizedem_lab::experiment::ru::driver::{RowUnit, OUTPUTS};

#[test]
#[ignore]
fn census() {
    let t = std::time::Instant::now();
    let ru = RowUnit::new("RU").unwrap();
    let w = ru.run().world();
    eprintln!("built in {:.1} s: particles {}, bonds {}, dt {:.3e}, classes {}", t.elapsed().as_secs_f64(), w.particles().len(), w.bonds().len(), ru.run().dt(), ru.run().output_names().iter().filter(|n| n.starts_with("broken_bonds.")).count());
    eprintln!("{}", maizedem_lab::load("RU").unwrap().file().scenario.description);
    let mut ru = ru;
    let t = std::time::Instant::now();
    let h = ru.run().dt() * 200.0; ru.advance(h).unwrap();
    let el = t.elapsed().as_secs_f64();
    eprintln!("200 steps {el:.2} s: {:.2} ms/step", el / 200.0 * 1e3);
    let o = ru.outputs();
    for (k, (n, _, _)) in OUTPUTS.iter().enumerate() { eprintln!("{n} = {:.4e}", o[k]); }
}

#[test]
#[ignore]
fn materials() {
    let f = maizedem_lab::experiment::build("RU", &Default::default());
    let e = f.unwrap();
    for m in &e.materials { eprintln!("{} E {:.3e} nu {} rho {}", m.name, m.youngs_modulus, m.poisson_ratio, m.density); }
}

#[test]
#[ignore]
fn classes() {
    let e = maizedem_lab::experiment::build("RU", &Default::default()).unwrap();
    for c in &e.bond_classes { eprintln!("{} E {:.3e} st {:?} cov {:?} d {}", c.name, c.youngs_modulus, c.tensile_strength, c.strength_cov, c.damping); }
    eprintln!("{:?}", e.bonds.form.as_ref().unwrap().rules.iter().map(|r| (r.types, r.class.clone())).collect::<Vec<_>>());
}
