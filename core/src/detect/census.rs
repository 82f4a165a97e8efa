//! The cost of one grid pass of a list rebuild, for benchmarks and diagnostics (the step
//! does not use it): the grid built over `ps`, its candidate pairs handed out and each tested
//! for reach, timed.

use std::time::Instant;
use std::vec;

use super::CellGrid;
use crate::body::Particle;
use crate::buffers::Capacity;

/// Candidates the grid handed out, those within reach (r_i + r_j + skin), the grid's levels,
/// and the best wall time of a pass (µs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridPass {
    /// Candidate pairs handed out.
    pub candidates: usize,
    /// Of them, the pairs within reach.
    pub in_reach: usize,
    /// Levels of the grid (1 for the single grid).
    pub levels: usize,
    /// Best wall time of one pass over `reps` (µs).
    pub best_us: f64,
}

/// One grid pass over `ps` with the multi-level grid the step uses (`LEVELS`) or the single
/// grid sized by the largest sphere, best of `reps` (one symbol each, so a profiler tells
/// them apart).
#[inline(never)]
pub fn grid_pass<const LEVELS: bool>(ps: &[Particle], skin: f64, reps: usize) -> GridPass {
    let cap = Capacity { particles: ps.len(), clumps: 0, bonds: 0, contacts: 0, geometry_contacts: 0, geometry_bodies: 0, shapes: 0 };
    let (mut starts, mut entries, mut cells) = (vec![0u32; cap.cell_buckets() + 1], vec![0u32; ps.len()], vec![[0i32; 3]; ps.len()]);
    let mut grid = CellGrid::new(&mut starts[..], &mut entries[..], &mut cells[..]).expect("buffers sized for the particles");
    let r_max = ps.iter().fold(0.0f64, |m, p| m.max(p.radius));
    let mut out = GridPass { candidates: 0, in_reach: 0, levels: 0, best_us: f64::INFINITY };
    for _ in 0..reps.max(1) {
        let t0 = Instant::now();
        let (mut seen, mut near) = (0usize, 0usize);
        let mut visit = |i: usize, j: usize| {
            seen += 1;
            let reach = ps[i].radius + ps[j].radius + skin;
            near += ((ps[i].position - ps[j].position).norm_squared() < reach * reach) as usize;
        };
        if LEVELS {
            grid.build_levels(ps, r_max, skin);
            grid.for_each_candidate(ps, visit);
        } else {
            grid.build(ps, 2.0 * r_max + skin);
            grid.for_each_near_pair(&mut visit);
        }
        let us = t0.elapsed().as_secs_f64() * 1e6;
        out = GridPass { candidates: seen, in_reach: near, levels: grid.levels(), best_us: out.best_us.min(us) };
    }
    out
}
