//! Bonded "stalk" benchmark: the problem of `shared/peers/stalk_common.py`, timed the way
//! the peers (Yade, LAMMPS) are timed.
//!
//! Rings of 18 spheres (r = 1 mm) on a circle of radius r/sin(π/18), rings 2 mm apart along
//! z from z = r; ring bonds (k, k+1 mod 18) and axial bonds (same k, next ring), all of rest
//! length 2r; ring 0 Fixed; gravity −9.81 m/s² along z; no damping. Bonds are our TBBM
//! (Timoshenko) with Λ = 1, E_B = 4 GPa, ν_B = 0.2, unbreakable; the peers use
//! Euler–Bernoulli parallel bonds (kn = EA/L, ks = GA/L, kb = EI/L, kt = GJ/L), so the
//! shear/bending stiffnesses differ slightly; the axial one (k1 = EA/L) is the same.
//!
//! Size: `STALK_RINGS` (555 → 9990 spheres), or `--rings N`, or `--spheres N`
//! (rings = ceil(N/18): 1000 → 56 rings, 100000 → 5556). Steps: `STALK_STEPS` (2000),
//! `STALK_WARMUP` (200). Threads: `STALK_THREADS` (1; 0 = all cores; more than one needs
//! `--features parallel`). Only the timed steps are measured (std::time::Instant).
//!
//! Mixed sizes: `--big-spheres K` adds K Fixed spheres of 20 r (20 mm) beside the stalk, 0.5 mm
//! from its surface (within the skin), six around it per 42 mm of height from z = 20 mm up,
//! like the maize ear's 23.7 mm spheres beside the stalk. They touch nothing (the stalk moves
//! sub-µm), so the stalk's figures are unchanged; they only make the contact detection see a
//! 20× size range. The stalk barely moves, so the timed loop has no list rebuild: the cost of
//! one is printed apart (the first step, which builds the lists, and the grid pass of a
//! rebuild with the multi-level grid and with one grid sized by the largest sphere).
//!
//! Memory: the size of each stored record, the bytes per particle, bond and contact slot of
//! every buffer the world allocates (records, scratch, grid and the parallel gather's share),
//! the buffers' total and the process's resident memory (VmRSS, peak VmHWM).
//!
//! Prints a summary and one line `RESULT {json}`.
//!
//!     cargo run --release -p maizedem-core --features std --example bench_stalk -- --spheres 100000

use std::time::Instant;

use maizedem_core::detect::census::{grid_pass, GridPass};
use maizedem_core::*;

const N_PER_RING: usize = 18;
const R_P: f64 = 1.0e-3;
const DZ: f64 = 2.0 * R_P;
const RHO: f64 = 1200.0;
const E_B: f64 = 4.0e9;
const NU_B: f64 = 0.2;
const E_P: f64 = 270.0e6;
const NU_P: f64 = 0.2;
const MU: f64 = 0.5;
const DT: f64 = 1.0e-7;
const SKIN: f64 = 1.0e-3; // LAMMPS skin; Yade verletDist 0.5 r on each side
const R_BIG: f64 = 20.0 * R_P;
const BIG_GAP: f64 = 0.5e-3;

fn env_usize(name: &str, default: usize) -> usize {
    match std::env::var(name) {
        Ok(s) => s.trim().parse().unwrap_or_else(|_| panic!("{name}={s:?} is not a non-negative integer")),
        Err(_) => default,
    }
}

fn sphere_id(ring: usize, k: usize) -> usize {
    ring * N_PER_RING + k
}

/// Resident and peak resident memory of this process (bytes), from /proc/self/status.
fn resident_bytes() -> (usize, usize) {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |name: &str| -> usize {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<usize>().ok())
            .map_or(0, |kb| kb * 1024)
    };
    (field("VmRSS:"), field("VmHWM:"))
}


fn parse_args() -> (usize, usize) {
    let mut rings = env_usize("STALK_RINGS", 555);
    let mut big = 0usize;
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |flag: &str| -> usize {
            let v = it.next().unwrap_or_else(|| panic!("{flag} needs a value"));
            v.parse().unwrap_or_else(|_| panic!("{flag} {v:?} is not an integer"))
        };
        match a.as_str() {
            "--rings" => rings = value("--rings"),
            "--spheres" => rings = value("--spheres").div_ceil(N_PER_RING),
            "--big-spheres" => big = value("--big-spheres"),
            "-h" | "--help" => {
                eprintln!("usage: bench_stalk [--rings N | --spheres N] [--big-spheres K]   (env: STALK_RINGS, STALK_STEPS, STALK_WARMUP)");
                std::process::exit(0);
            }
            other => panic!("unknown argument {other:?} (try --help)"),
        }
    }
    assert!(rings >= 2, "need at least 2 rings");
    (rings, big)
}

fn main() {
    let (rings, n_big) = parse_args();
    let steps = env_usize("STALK_STEPS", 2000) as u64;
    let warmup = env_usize("STALK_WARMUP", 200) as u64;
    let ring_r = R_P / (std::f64::consts::PI / N_PER_RING as f64).sin();

    // ---- geometry and bond list (exactly stalk_common.positions() / bonds()) ----
    let t_setup = Instant::now();
    let n = rings * N_PER_RING;
    let mut positions = Vec::with_capacity(n);
    for j in 0..rings {
        let z = R_P + j as f64 * DZ;
        for k in 0..N_PER_RING {
            let a = 2.0 * std::f64::consts::PI * k as f64 / N_PER_RING as f64;
            positions.push(Vec3::new(ring_r * a.cos(), ring_r * a.sin(), z));
        }
    }
    let mut bond_list: Vec<(u32, u32, u16)> = Vec::with_capacity(2 * n);
    for j in 0..rings {
        for k in 0..N_PER_RING {
            let a = sphere_id(j, k) as u32;
            let b = sphere_id(j, (k + 1) % N_PER_RING) as u32;
            bond_list.push((a.min(b), a.max(b), 0)); // ring bond
            if j + 1 < rings {
                bond_list.push((a, sphere_id(j + 1, k) as u32, 0)); // axial bond
            }
        }
    }

    // ---- Verlet-list size, counted with the detector's own criterion ----
    // Pairs with |xi − xj| < 2r + skin, bonded pairs included, pairs of two Fixed spheres
    // (both in ring 0) excluded. Rings 2 apart are 4 mm > 3 mm apart, so only the same and
    // the next ring can be in reach.
    let reach = 2.0 * R_P + SKIN;
    let mut verlet_pairs = 0usize;
    for j in 0..rings {
        for k in 0..N_PER_RING {
            let i = sphere_id(j, k);
            for jj in j..(j + 2).min(rings) {
                if jj == 0 {
                    continue; // both in the clamped ring
                }
                for kk in 0..N_PER_RING {
                    let m = sphere_id(jj, kk);
                    if m > i && (positions[i] - positions[m]).norm_squared() < reach * reach {
                        verlet_pairs += 1;
                    }
                }
            }
        }
    }
    // Pairs held by an intact bond stay out of the list: the ring and axial bonds of rings ≥ 1.
    let verlet_pairs = verlet_pairs - 2 * (rings - 1) * N_PER_RING;
    // The big spheres: six around the stalk per 2 R_BIG + 2 mm of height, each with the
    // stalk spheres within reach (not those of the Fixed ring 0; big pairs are both Fixed).
    let big_at = |k: usize| {
        let a = std::f64::consts::PI / 3.0 * (k % 6) as f64;
        let d = ring_r + R_P + BIG_GAP + R_BIG;
        Vec3::new(d * a.cos(), d * a.sin(), R_BIG + (k / 6) as f64 * (2.0 * R_BIG + 2.0e-3))
    };
    let big_reach = R_P + R_BIG + SKIN;
    let big_pairs: usize = (0..n_big)
        .map(|k| {
            // Only the rings within reach in z (ring j at z = r + j dz), not the Fixed ring 0.
            let z = big_at(k).z;
            let ring = |z: f64| (((z - R_P) / DZ).max(0.0) as usize).min(rings);
            let (lo, hi) = (ring(z - big_reach).max(1), (ring(z + big_reach) + 1).min(rings));
            positions[lo.min(hi) * N_PER_RING..hi * N_PER_RING].iter().filter(|p| (**p - big_at(k)).norm_squared() < big_reach * big_reach).count()
        })
        .sum();
    let verlet_pairs = verlet_pairs + big_pairs;
    // The stalk barely moves (sub-µm), so the list size does not change; 1 % headroom.
    let contacts_cap = verlet_pairs + verlet_pairs / 100 + 16;

    let cap = Capacity {
        particles: n + n_big,
        clumps: 0,
        bonds: bond_list.len(),
        contacts: contacts_cap,
        geometry_contacts: 0,
        geometry_bodies: 0,
        shapes: 0,
    };
    let mem = cap.bytes();
    let threads = env_usize("STALK_THREADS", 1);
    let config = WorldConfig { gravity: Vec3::new(0.0, 0.0, -9.81), skin: SKIN, threads, ..Default::default() };
    let mut w = World::new(WorldBuffers::with_capacity(&cap), config).expect("world");
    let mat = w.add_material(Material { youngs_modulus: E_P, poisson_ratio: NU_P, density: RHO }).unwrap();
    w.set_interaction(mat, mat, Interaction { restitution: 1.0, static_friction: MU, rolling_friction: 0.0, modulus_scale: 1.0 }).unwrap();
    let class = w.add_bond_class(BondClass::elastic(E_B, NU_B)).unwrap();
    let bond_list: Vec<(u32, u32, u16)> = bond_list.into_iter().map(|(a, b, _)| (a, b, class)).collect();
    for (i, p) in positions.iter().enumerate() {
        let motion = if i < N_PER_RING { Motion::Fixed } else { Motion::Free };
        w.add_sphere(SphereDesc::new(*p, R_P, mat).motion(motion)).unwrap();
    }
    for k in 0..n_big {
        w.add_sphere(SphereDesc::new(big_at(k), R_BIG, mat).motion(Motion::Fixed)).unwrap();
    }
    w.add_bonds(&bond_list).unwrap();
    let limit = w.stability_limit();
    let setup_s = t_setup.elapsed().as_secs_f64();

    // ---- the first step (builds the lists), warm-up (untimed), then the timed loop ----
    let t_first = Instant::now();
    w.step(DT).expect("first step");
    let first_ms = t_first.elapsed().as_secs_f64() * 1e3;
    w.step_n(warmup.saturating_sub(1), DT).expect("warm-up");
    let rebuilds_before = w.diagnostics().rebuilds[0];
    let t0 = Instant::now();
    w.step_n(steps, DT).expect("timed steps");
    let loop_s = t0.elapsed().as_secs_f64();

    // ---- results ----
    let d = *w.diagnostics();
    let ps = w.particles();
    let probe_ring = 10.min(rings - 1);
    let probe = sphere_id(probe_ring, 0);
    let probe_d = ps[probe].position - positions[probe];
    let top = rings - 1;
    let top_dz = (0..N_PER_RING).map(|k| ps[sphere_id(top, k)].position.z - positions[sphere_id(top, k)].z).sum::<f64>()
        / N_PER_RING as f64;
    // KE from the stored (half-step, v_{n+1/2}) velocities, i.e. what Yade's
    // utils.kineticEnergy() sees; diagnostics().kinetic_energy is at t_n with v_n.
    let ke_half: f64 = ps
        .iter()
        .map(|p| 0.5 * (p.mass * p.velocity.norm_squared() + p.inertia * p.angular_velocity.norm_squared()))
        .sum();
    let nb = w.bonds().len();
    let pps = n as f64 * steps as f64 / loop_s;
    // The grid pass of a rebuild, both ways (the single grid once: at 10⁶ it takes seconds).
    let GridPass { candidates: multi_seen, in_reach: multi_near, levels, best_us: multi_us } = grid_pass::<true>(ps, SKIN, 3);
    let GridPass { candidates: single_seen, in_reach: single_near, best_us: single_us, .. } = grid_pass::<false>(ps, SKIN, 1);
    assert_eq!(multi_near, single_near, "both grids find the same pairs in reach");
    // Bytes per item: its records and scratch, plus its share of the grid's bucket table and
    // of the parallel gather (loads, adjacency rows and entries; empty without `parallel`).
    use std::mem::size_of;
    use maizedem_core::gather::{BondLoad, PairLoad};
    let np = cap.particles as f64;
    let gathered = if cfg!(feature = "parallel") { 1 } else { 0 };
    let share_particle = mem.per_particle as f64 + (mem.cell_buckets + gathered * 2 * 2 * size_of::<u32>() * (cap.particles + 1)) as f64 / np;
    let share_bond = mem.per_bond + gathered * (size_of::<BondLoad>() + 2 * size_of::<u32>());
    let share_contact = mem.per_contact + gathered * (size_of::<PairLoad>() + 2 * size_of::<u32>());
    let (rss, hwm) = resident_bytes();
    let bps = nb as f64 * steps as f64 / loop_s;

    println!("maizedem {} bonded stalk benchmark", VERSION);
    println!("  spheres {n} ({rings} rings x {N_PER_RING}), bonds {nb}, ring radius {ring_r:.6e} m");
    if n_big > 0 {
        println!("  + {n_big} Fixed spheres of r {R_BIG:e} m beside the stalk ({big_pairs} Verlet pairs with it)");
    }
    println!(
        "  dt {DT:e} s (stability: Rayleigh {:.3e} s, bonds {:.3e} s), warm-up {warmup}, timed {steps} steps",
        limit.rayleigh, limit.bond
    );
    println!(
        "  capacity: particles {}, bonds {}, contacts {} (Verlet pairs counted {verlet_pairs}), skin {:e} m",
        cap.particles, cap.bonds, cap.contacts, w.skin()
    );
    println!(
        "  records: Particle {} B, Bond {} B, Pair {} B (contact slot: pair + rebuild scratch)",
        size_of::<Particle>(),
        size_of::<Bond>(),
        size_of::<maizedem_core::contact::Pair>()
    );
    println!(
        "  memory: {share_particle:.1} B/particle, {share_bond} B/bond, {share_contact} B/contact slot (all buffers; gather {:.2} MB, \
grid buckets {:.2} MB); buffers {:.2} MB; resident {:.2} MB (peak {:.2} MB)",
        mem.gather as f64 / 1e6,
        mem.cell_buckets as f64 / 1e6,
        mem.total as f64 / 1e6,
        rss as f64 / 1e6,
        hwm as f64 / 1e6
    );
    println!(
        "  detection: first step (builds the lists) {first_ms:.2} ms; grid pass of a rebuild: {levels} levels {multi_seen} candidates \
{:.2} ms, one grid {single_seen} candidates {:.2} ms ({multi_near} pairs in reach)",
        multi_us / 1e3,
        single_us / 1e3
    );
    println!("  threads {threads}; set-up {setup_s:.3} s; timed loop {loop_s:.4} s");
    println!("  {pps:.4e} particle-steps/s, {bps:.4e} bond-steps/s, {:.1} ns per step per particle", loop_s / (n as f64 * steps as f64) * 1e9);
    println!(
        "  candidates {} (pairs held by intact bonds excluded), contacts {}, rebuilds {} (timed {}), intact bonds {}",
        d.contact_candidates,
        d.contacts,
        d.rebuilds[0],
        d.rebuilds[0] - rebuilds_before,
        d.bonds_intact
    );
    println!(
        "  KE {:.6e} J (t_n), {:.6e} J (half-step v); bond energy {:.6e} J",
        d.kinetic_energy, ke_half, d.bond_energy
    );
    println!(
        "  probe ring {probe_ring} sphere 0: d = ({:.4e}, {:.4e}, {:.6e}) m; top ring mean dz {top_dz:.6e} m",
        probe_d.x, probe_d.y, probe_d.z
    );
    println!(
        "RESULT {{\"code\": \"maizedem\", \"version\": \"{}\", \"threads\": {threads}, \"spheres\": {n}, \"rings\": {rings}, \"bonds\": {nb}, \
\"warmup\": {warmup}, \"steps\": {steps}, \"dt\": {DT:e}, \"setup_s\": {setup_s}, \"loop_s\": {loop_s}, \
\"particle_steps_per_s\": {pps}, \"bond_steps_per_s\": {bps}, \"candidates\": {}, \"candidates_nonbonded\": {}, \
\"rebuilds\": {}, \"rebuilds_timed\": {}, \"contacts\": {}, \"ke\": {:e}, \"ke_halfstep\": {ke_half:e}, \
\"bond_energy\": {:e}, \"probe_ring\": {probe_ring}, \"probe_dz\": {:e}, \"top_dz\": {top_dz:e}, \
\"bytes_per_particle\": {}, \"bytes_per_bond\": {}, \"bytes_per_contact\": {}, \"bytes_total\": {}, \
\"cap_contacts\": {}, \"skin\": {:e}, \"big_spheres\": {n_big}, \"share_particle\": {share_particle}, \"share_bond\": {share_bond}, \
\"share_contact\": {share_contact}, \"rss\": {rss}, \"rss_peak\": {hwm}, \"first_step_ms\": {first_ms}, \"levels\": {levels}, \
\"grid_candidates\": {multi_seen}, \"grid_us\": {multi_us}, \"single_grid_candidates\": {single_seen}, \"single_grid_us\": {single_us}}}",
        VERSION,
        d.contact_candidates,
        d.contact_candidates,
        d.rebuilds[0],
        d.rebuilds[0] - rebuilds_before,
        d.contacts,
        d.kinetic_energy,
        d.bond_energy,
        probe_d.z,
        mem.per_particle,
        mem.per_bond,
        mem.per_contact,
        mem.total,
        cap.contacts,
        w.skin()
    );
}
