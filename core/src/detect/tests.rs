//! The multi-level grid against brute force, and its candidate count with 20× spheres.

extern crate std;
use std::vec;
use std::vec::Vec;

use super::*;

/// splitmix64: a reproducible stream of uniform numbers in [0, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn sphere(position: Vec3, radius: f64) -> Particle {
    Particle { position, radius, ..Particle::EMPTY }
}

struct Grid {
    starts: Vec<u32>,
    entries: Vec<u32>,
    cells: Vec<[i32; 3]>,
}

impl Grid {
    /// Buffers as a world of capacity `n` has them.
    fn for_capacity(n: usize) -> Self {
        let buckets = (2 * n).max(64).next_power_of_two();
        Grid { starts: vec![0; buckets + 1], entries: vec![0; n], cells: vec![[0; 3]; n] }
    }

    fn grid(&mut self) -> CellGrid<&mut [u32], &mut [[i32; 3]]> {
        CellGrid::new(&mut self.starts[..], &mut self.entries[..], &mut self.cells[..]).unwrap()
    }
}

fn r_max(ps: &[Particle]) -> f64 {
    ps.iter().fold(0.0f64, |m, p| m.max(p.radius))
}

fn in_reach(ps: &[Particle], i: usize, j: usize, skin: f64) -> bool {
    let reach = ps[i].radius + ps[j].radius + skin;
    (ps[i].position - ps[j].position).norm_squared() < reach * reach
}

/// Every pair i < j closer than r_i + r_j + skin, by testing all of them.
fn brute_force(ps: &[Particle], skin: f64) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for i in 0..ps.len() {
        for j in i + 1..ps.len() {
            if in_reach(ps, i, j, skin) {
                out.push((i, j));
            }
        }
    }
    out
}

/// The grid's candidates (as given, unsorted) over a multi-level build.
fn candidates(g: &mut Grid, ps: &[Particle], skin: f64) -> (Vec<(usize, usize)>, usize) {
    let mut grid = g.grid();
    grid.build_levels(ps, r_max(ps), skin);
    let mut out = Vec::new();
    grid.for_each_candidate(ps, |i, j| out.push((i, j)));
    (out, grid.levels())
}

/// Spheres of radii r0·30^u (u uniform) in a box, with some at the exact level thresholds
/// and a few clustered around the origin (negative cell coordinates).
fn mixed_set(rng: &mut Rng, n: usize, r0: f64) -> Vec<Particle> {
    let edge = 25.0 * r0 * libm::cbrt(n as f64);
    (0..n)
        .map(|k| {
            let r = match k % 7 {
                0 => 2.0 * r0,
                1 => 16.0 * r0,
                _ => r0 * libm::pow(30.0, rng.next()),
            };
            let span = if k % 5 == 0 { 4.0 * r0 } else { edge };
            let p = Vec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5) * span;
            sphere(p, r)
        })
        .collect()
}

#[test]
fn multi_level_grid_finds_the_brute_force_pairs_once() {
    let mut rng = Rng(29);
    for round in 0..12 {
        let n = 150 + 60 * round;
        let r0 = 1.0e-3 * (1.0 + rng.next());
        let ps = mixed_set(&mut rng, n, r0);
        let skin = r0 * [0.0, 0.1, 0.5, 2.0][round % 4];
        let mut g = Grid::for_capacity(n);
        let (mut found, levels) = candidates(&mut g, &ps, skin);
        assert!(levels >= 4, "radii over 30× make at least 4 levels, got {levels}");
        assert!(found.iter().all(|&(i, j)| i < j), "candidates come as (i < j)");
        found.sort_unstable();
        let all = found.len();
        found.dedup();
        assert_eq!(found.len(), all, "round {round}: a pair came twice");
        found.retain(|&(i, j)| in_reach(&ps, i, j, skin));
        assert_eq!(found, brute_force(&ps, skin), "round {round}: n {n}, skin {skin:e}");
    }
}

#[test]
fn a_small_bucket_table_falls_back_to_one_level_and_stays_exact() {
    let mut rng = Rng(7);
    let ps = mixed_set(&mut rng, 200, 1.0e-3);
    // 4 buckets cannot hold the levels' shares: one level of cells sized by the largest.
    let mut g = Grid { starts: vec![0; 5], entries: vec![0; 200], cells: vec![[0; 3]; 200] };
    let (mut found, levels) = candidates(&mut g, &ps, 1.0e-4);
    assert_eq!(levels, 1);
    found.retain(|&(i, j)| in_reach(&ps, i, j, 1.0e-4));
    found.sort_unstable();
    assert_eq!(found, brute_force(&ps, 1.0e-4));
}

#[test]
fn similar_sizes_give_the_one_level_grid_and_its_order() {
    let mut rng = Rng(3);
    let n = 500;
    let ps: Vec<Particle> = (0..n)
        .map(|_| sphere(Vec3::new(rng.next(), rng.next(), rng.next()) * 0.03, 1.0e-3 * (1.0 + 0.99 * rng.next())))
        .collect();
    let skin = 5.0e-4;
    let mut g = Grid::for_capacity(n);
    let (multi, levels) = candidates(&mut g, &ps, skin);
    assert_eq!(levels, 1);
    let mut grid = g.grid();
    grid.build(&ps, 2.0 * r_max(&ps) + skin);
    let mut single = Vec::new();
    grid.for_each_near_pair(|i, j| single.push((i, j)));
    assert_eq!(multi, single, "same pairs in the same order as the single grid");
}

/// Small spheres (r = 1 mm, one per (2.5 mm)³) filling a cube of `n_small` of them, and
/// 20 mm spheres on a jittered 80 mm lattice inside it (about a tenth of the volume).
fn ear_among_stalk(rng: &mut Rng, n_small: usize) -> Vec<Particle> {
    let (r, big, spacing) = (1.0e-3, 20.0e-3, 80.0e-3);
    let edge = 2.5e-3 * libm::cbrt(n_small as f64);
    let mut ps: Vec<Particle> = (0..n_small).map(|_| sphere(Vec3::new(rng.next(), rng.next(), rng.next()) * edge, r)).collect();
    let per_axis = (edge / spacing) as usize + 1;
    for a in 0..per_axis {
        for b in 0..per_axis {
            for c in 0..per_axis {
                let jitter = Vec3::new(rng.next(), rng.next(), rng.next()) * 20.0e-3;
                let p = Vec3::new(a as f64, b as f64, c as f64) * spacing + Vec3::repeat(big) + jitter;
                ps.push(sphere(p, big));
            }
        }
    }
    ps
}

#[test]
fn candidates_per_particle_stay_bounded_with_20x_spheres() {
    // Count-based: the candidates the grid hands out per particle, at N and 10 N.
    const BOUND: f64 = 40.0;
    let skin = 0.5e-3;
    let mut per_particle = [0.0f64; 2];
    for (k, n_small) in [10_000usize, 100_000].into_iter().enumerate() {
        let ps = ear_among_stalk(&mut Rng(11 + k as u64), n_small);
        let mut g = Grid::for_capacity(ps.len());
        let mut grid = g.grid();
        grid.build_levels(&ps, r_max(&ps), skin);
        assert_eq!(grid.levels(), 2);
        let mut count = 0usize;
        grid.for_each_candidate(&ps, |_, _| count += 1);
        per_particle[k] = count as f64 / ps.len() as f64;
        assert!(per_particle[k] < BOUND, "{} particles: {:.1} candidates per particle", ps.len(), per_particle[k]);
        if k == 0 {
            // The single grid sized by the 20 mm spheres hands out ≳ 100× more.
            grid.build(&ps, 2.0 * r_max(&ps) + skin);
            let mut single = 0usize;
            grid.for_each_near_pair(|_, _| single += 1);
            assert!(single > 100 * count, "single grid {single} candidates, levels {count}");
        }
    }
    assert!(per_particle[1] < 1.5 * per_particle[0], "per particle {per_particle:?}: grows with N");
}

/// The geometry list with the bounding-sphere cut equals the list of every (particle, shape)
/// the proximity query keeps, in (particle, shape) order: spheres of mixed sizes around a
/// turned and moved body with triangles, cylinders and a plane, some inside the cylinders.
#[test]
fn geometry_list_equals_the_query_of_every_pair() {
    use crate::geometry::{proximity, GeometryBody, Shape, ShapeEntry};
    use crate::math::Quat;
    let mut rng = Rng(7);
    let mut v = |s: f64| Vec3::new(s * (rng.next() - 0.5), s * (rng.next() - 0.5), s * (rng.next() - 0.5));
    let mut body = GeometryBody::at(Vec3::new(0.01, -0.02, 0.03), 0);
    body.orientation = Quat::from_scaled_axis(Vec3::new(0.3, -1.1, 0.7));
    let mut shapes = vec![ShapeEntry { body: 0, shape: Shape::Plane { point: Vec3::new(0.0, 0.0, -0.04), normal: Vec3::z() } }];
    for k in 0..12 {
        let c = v(0.08);
        shapes.push(ShapeEntry { body: 0, shape: Shape::Triangle { vertices: [c, c + v(0.03), c + v(0.03)] } });
        if k % 3 == 0 {
            let axis = v(1.0).normalize();
            shapes.push(ShapeEntry { body: 0, shape: Shape::Cylinder { center: v(0.06), axis, radius: 0.004 + 0.01 * k as f64 / 12.0, half_length: 0.02 } });
        }
    }
    let ps: Vec<Particle> = (0..3000).map(|k| sphere(body.position + v(0.12), if k % 10 == 0 { 0.006 } else { 0.0012 })).collect();
    let skin = 0.0008;
    let bodies = [body];
    let mut want = Vec::new();
    for (i, p) in ps.iter().enumerate() {
        for (s, sh) in shapes.iter().enumerate() {
            let prox = proximity(&sh.shape, &bodies[0], &p.position);
            if prox.distance < p.radius + skin && prox.distance > -p.radius {
                want.push((i as u32, s as u32));
            }
        }
    }
    let cap = want.len() + 10;
    let (mut a, mut b) = (vec![WallPair::EMPTY; cap], vec![WallPair::EMPTY; cap]);
    let mut list = Pool::new(&mut a[..], Store::GeometryContacts);
    let mut fresh = Pool::new(&mut b[..], Store::GeometryContacts);
    rebuild_wall_pairs(&ps, &bodies, &shapes, skin, &mut list, &mut fresh).unwrap();
    let got: Vec<(u32, u32)> = list.as_slice().iter().map(|w| (w.particle, w.shape)).collect();
    assert!(want.len() > 200, "the set-up must touch: {}", want.len());
    assert_eq!(got, want);
}
