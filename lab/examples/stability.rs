//! What sets the time step of a scenario: the Rayleigh and bond-network limits, per particle
//! type the smallest limit of its translational and rotational Gershgorin rows, and the bond
//! limit with the moment of inertia of every particle scaled by each J given (the bound of
//! core `timestep::bond_stability_limit` on copies of the particles). Figures for CB, SC and
//! TB: docs/numerics.md, "CB: what sets the time step and what a quasi-static run costs".
//!
//!     cargo run --release -p maizedem-lab --example stability -- "CB" 1 2 4 8 16
use maizedem_core::timestep;
use maizedem_lab::{load, Run};

fn main() {
    let mut args = std::env::args().skip(1);
    let spec = args.next().unwrap_or_else(|| "CB".into());
    let js: Vec<f64> = args.map(|a| a.parse().unwrap()).collect();
    let s = load(&spec).unwrap();
    let t0 = std::time::Instant::now();
    let r = Run::build(&s).unwrap();
    let w = r.world();
    let ds = w.config().density_scale;
    println!("{spec}: {} particles, {} bonds, dt {:.4e} s (build {:.1} s)", w.particles().len(), w.bonds().len(), r.dt(), t0.elapsed().as_secs_f64());
    let mut scratch = vec![[0.0; 2]; w.particles().len()];
    let mut ray = f64::INFINITY;
    for p in w.particles().iter().filter(|p| matches!(p.motion, maizedem_core::Motion::Free | maizedem_core::Motion::ClumpMember)) {
        ray = ray.min(timestep::rayleigh(p.radius, &w.materials()[p.material as usize], ds));
    }
    println!("rayleigh {ray:.4e} s");
    let free: Vec<_> = w.particles().iter().filter(|p| p.motion == maizedem_core::Motion::Free).collect();
    let m: f64 = free.iter().map(|p| p.mass).sum();
    let (x0, x1) = free.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.position.x), b.max(p.position.x)));
    println!("free mass {:.4} kg over x {:.1}..{:.1} mm", m * ds, x0 * 1e3, x1 * 1e3);
    per_type(w);
    for j in js.iter().copied().chain([1e12]) {
        let mut ps = w.particles().to_vec();
        for p in &mut ps {
            p.inertia *= j;
        }
        let lim = timestep::bond_stability_limit(&ps, w.clumps(), w.bonds(), ds, &mut scratch);
        // the row and the particle that bind
        let (mut best, mut at, mut row) = (0.0f64, 0usize, 0usize);
        for (k, r) in scratch.iter().enumerate() {
            for c in 0..2 {
                if r[c] > best {
                    best = r[c];
                    at = k;
                    row = c;
                }
            }
        }
        let p = &ps[at];
        let tmax = scratch.iter().map(|r| r[0]).fold(0.0, f64::max);
        let rmax = scratch.iter().map(|r| r[1]).fold(0.0, f64::max);
        println!(
            "J {j:>8}: bond limit {lim:.4e} s (transl. rows {:.4e}, rot. rows {:.4e}); binding: {} row of particle {at} (type {}, r {:.3} mm)",
            2.0 / tmax.sqrt(),
            2.0 / rmax.sqrt(),
            if row == 0 { "translational" } else { "rotational" },
            p.type_id,
            p.radius * 1e3
        );
    }
}

/// Per particle type: count, mass share, and the smallest limit 2/√row over its particles
/// (translational, rotational rows) at J = 1.
fn per_type(w: &maizedem_core::World<maizedem_core::Owned>) {
    let ds = w.config().density_scale;
    let mut scratch = vec![[0.0; 2]; w.particles().len()];
    timestep::bond_stability_limit(w.particles(), w.clumps(), w.bonds(), ds, &mut scratch);
    let mut by: std::collections::BTreeMap<u16, (usize, f64, f64, f64, f64, f64)> = Default::default();
    let total: f64 = w.particles().iter().filter(|p| p.motion == maizedem_core::Motion::Free).map(|p| p.mass).sum();
    for (p, r) in w.particles().iter().zip(&scratch) {
        if p.motion != maizedem_core::Motion::Free {
            continue;
        }
        let e = by.entry(p.type_id).or_insert((0, 0.0, f64::INFINITY, f64::INFINITY, 0.0, 0.0));
        e.0 += 1;
        e.1 += p.mass / total;
        e.2 = e.2.min(2.0 / r[0].sqrt());
        e.3 = e.3.min(2.0 / r[1].sqrt());
        e.4 = e.4.max(p.radius);
        e.5 += p.mass;
    }
    for (t, e) in by {
        println!("type {t:>3}: {:>6} free, mass share {:.4}, r_max {:.3} mm, min limit transl. {:.3e} s, rot. {:.3e} s", e.0, e.1, e.4 * 1e3, e.2, e.3);
    }
}
