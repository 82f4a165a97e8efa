//! Contact detection: a hashed cell grid (O(N) build) feeding Verlet lists with a skin.
//!
//! The grid sorts particles into cubic cells by counting sort over a fixed number of hash
//! buckets, so memory does not depend on the domain size. Candidate pairs come out in
//! ascending (i, j) order after a sort of the new list, which makes every later loop
//! deterministic. A list is rebuilt only when some particle has moved more than half the
//! skin since the last build (for geometry: when particle plus geometry motion could have
//! closed the skin), and contact history is carried over by merging the sorted lists.

use core::ops::DerefMut;

use crate::body::{Motion, Particle, NONE};
use crate::bond::Bond;
use crate::contact::{Pair, WallPair};
use crate::error::{Error, Result, Store};
use crate::geometry::{proximity, GeometryBody, ShapeEntry};
use crate::math::Vec3;
use crate::storage::Pool;

/// Hashed cell grid over caller-provided buffers.
pub struct CellGrid<U, C> {
    /// Bucket starts (buckets + 1 entries).
    starts: U,
    /// Particle indices sorted by bucket.
    entries: U,
    /// Cell of each particle.
    cells: C,
    mask: u32,
    cell_size: f64,
    len: usize,
}

const OFFSETS: [i32; 3] = [-1, 0, 1];

#[inline]
fn hash(c: [i32; 3], mask: u32) -> usize {
    let h = (c[0] as u32).wrapping_mul(73_856_093)
        ^ (c[1] as u32).wrapping_mul(19_349_663)
        ^ (c[2] as u32).wrapping_mul(83_492_791);
    (h & mask) as usize
}

impl<U: DerefMut<Target = [u32]>, C: DerefMut<Target = [[i32; 3]]>> CellGrid<U, C> {
    /// Grid over `starts` (power of two + 1 long), `entries` and `cells` (one per particle).
    pub fn new(starts: U, entries: U, cells: C) -> Result<Self> {
        let buckets = starts.len().saturating_sub(1);
        if buckets == 0 || !buckets.is_power_of_two() {
            return Err(Error::BufferMismatch { what: "cell_starts must be 2^k + 1 long" });
        }
        if entries.len() != cells.len() {
            return Err(Error::BufferMismatch { what: "cell_entries and cell_coords must have the particle capacity" });
        }
        Ok(CellGrid { starts, entries, cells, mask: (buckets - 1) as u32, cell_size: 1.0, len: 0 })
    }

    /// Sort `particles` into cells of edge `cell_size` (m).
    pub fn build(&mut self, particles: &[Particle], cell_size: f64) {
        let n = particles.len();
        self.len = n;
        self.cell_size = cell_size;
        let inv = 1.0 / cell_size;
        let buckets = self.mask as usize + 1;
        for s in self.starts.iter_mut() {
            *s = 0;
        }
        for (i, p) in particles.iter().enumerate() {
            let c = [
                libm::floor(p.position.x * inv) as i32,
                libm::floor(p.position.y * inv) as i32,
                libm::floor(p.position.z * inv) as i32,
            ];
            self.cells[i] = c;
            self.starts[hash(c, self.mask) + 1] += 1;
        }
        for b in 0..buckets {
            self.starts[b + 1] += self.starts[b];
        }
        for i in 0..n {
            let b = hash(self.cells[i], self.mask);
            let at = self.starts[b] as usize;
            self.entries[at] = i as u32;
            self.starts[b] += 1;
        }
        for b in (1..=buckets).rev() {
            self.starts[b] = self.starts[b - 1];
        }
        self.starts[0] = 0;
    }

    /// Call `f(i, j)` for every pair i < j in the same or adjacent cells (each once).
    #[inline]
    pub fn for_each_near_pair(&self, mut f: impl FnMut(usize, usize)) {
        for i in 0..self.len {
            let ci = self.cells[i];
            for dx in OFFSETS {
                for dy in OFFSETS {
                    for dz in OFFSETS {
                        let c = [ci[0].wrapping_add(dx), ci[1].wrapping_add(dy), ci[2].wrapping_add(dz)];
                        let b = hash(c, self.mask);
                        let (s, e) = (self.starts[b] as usize, self.starts[b + 1] as usize);
                        for &j in &self.entries[s..e] {
                            let j = j as usize;
                            if j > i && self.cells[j] == c {
                                f(i, j);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// True when neither particle moves on its own (no point in a contact between them).
#[inline]
fn both_held(a: &Particle, b: &Particle) -> bool {
    matches!(a.motion, Motion::Fixed | Motion::Prescribed) && matches!(b.motion, Motion::Fixed | Motion::Prescribed)
}

/// Rebuild the particle–particle Verlet list into `fresh`, carrying history over from
/// `list`, then swap them. On capacity overflow nothing changes and the error gives the
/// number of pairs needed.
#[allow(clippy::too_many_arguments)]
pub fn rebuild_pairs<P, U, C>(
    particles: &[Particle],
    grid: &mut CellGrid<U, C>,
    skin: f64,
    r_max: f64,
    bonds: &[Bond],
    bond_order: &[u32],
    list: &mut Pool<P>,
    fresh: &mut Pool<P>,
) -> Result<()>
where
    P: DerefMut<Target = [Pair]>,
    U: DerefMut<Target = [u32]>,
    C: DerefMut<Target = [[i32; 3]]>,
{
    grid.build(particles, 2.0 * r_max + skin);
    fresh.clear();
    let mut needed = 0usize;
    grid.for_each_near_pair(|i, j| {
        let (a, b) = (&particles[i], &particles[j]);
        if a.clump != NONE && a.clump == b.clump {
            return;
        }
        if both_held(a, b) {
            return;
        }
        let reach = a.radius + b.radius + skin;
        if (a.position - b.position).norm_squared() < reach * reach {
            let (i, j) = (i.min(j) as u32, i.max(j) as u32);
            // An intact bond excludes contact: leave the pair out of the list.
            let key = crate::bond::pair_key(i, j);
            if let Ok(k) = bond_order.binary_search_by_key(&key, |&o| bonds[o as usize].key()) {
                if bonds[bond_order[k] as usize].is_intact() {
                    return;
                }
            }
            needed += 1;
            let _ = fresh.push(Pair { i, j, ..Pair::EMPTY });
        }
    });
    if needed > fresh.capacity() {
        return Err(Error::CapacityExceeded { store: Store::Contacts, capacity: fresh.capacity(), needed });
    }
    fresh.as_mut_slice().sort_unstable_by_key(|p| p.key());
    // Carry history over (both lists sorted by key).
    let old = list.as_slice();
    let mut k = 0;
    for p in fresh.as_mut_slice() {
        let key = p.key();
        while k < old.len() && old[k].key() < key {
            k += 1;
        }
        if k < old.len() && old[k].key() == key {
            p.tangential = old[k].tangential;
            p.touching = old[k].touching;
        }
    }
    core::mem::swap(list, fresh);
    Ok(())
}

/// Rebuild the particle–geometry list (see [`rebuild_pairs`]). Candidates are shapes
/// closer than radius + skin to a particle centre.
pub fn rebuild_wall_pairs<W>(
    particles: &[Particle],
    bodies: &[GeometryBody],
    shapes: &[ShapeEntry],
    skin: f64,
    list: &mut Pool<W>,
    fresh: &mut Pool<W>,
) -> Result<()>
where
    W: DerefMut<Target = [WallPair]>,
{
    fresh.clear();
    let mut needed = 0usize;
    for (i, p) in particles.iter().enumerate() {
        if matches!(p.motion, Motion::Fixed | Motion::Prescribed) {
            continue;
        }
        for (s, sh) in shapes.iter().enumerate() {
            let prox = proximity(&sh.shape, &bodies[sh.body as usize], &p.position);
            if prox.distance < p.radius + skin && prox.distance > -p.radius {
                needed += 1;
                let _ = fresh.push(WallPair { particle: i as u32, shape: s as u32, ..WallPair::EMPTY });
            }
        }
    }
    if needed > fresh.capacity() {
        return Err(Error::CapacityExceeded { store: Store::GeometryContacts, capacity: fresh.capacity(), needed });
    }
    let old = list.as_slice();
    let mut k = 0;
    for w in fresh.as_mut_slice() {
        let key = w.key();
        while k < old.len() && old[k].key() < key {
            k += 1;
        }
        if k < old.len() && old[k].key() == key {
            w.tangential = old[k].tangential;
            w.touching = old[k].touching;
        }
    }
    core::mem::swap(list, fresh);
    Ok(())
}

/// Largest squared displacement of any particle from its position at the last build.
#[inline]
pub fn max_displacement_sq(particles: &[Particle], reference: &[Vec3]) -> f64 {
    let mut m = 0.0f64;
    for (p, r) in particles.iter().zip(reference) {
        m = m.max((p.position - r).norm_squared());
    }
    m
}
