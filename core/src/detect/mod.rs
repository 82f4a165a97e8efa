//! Contact detection: a hashed multi-level cell grid (O(N) build) feeding Verlet lists with
//! a skin.
//!
//! The grid sorts particles into cubic cells by counting sort over a fixed number of hash
//! buckets, so memory does not depend on the domain size; spheres of very different sizes
//! go to levels of their own cell size ([`CellGrid`]), so the cost stays O(N) with them. Candidate pairs come out in
//! ascending (i, j) order after a sort of the new list, which makes every later loop
//! deterministic. A list is rebuilt only when some particle has moved more than half the
//! skin since the last build (for geometry: when particle plus geometry motion could have
//! closed the skin), and contact history is carried over by merging the sorted lists.

use core::ops::DerefMut;

#[cfg(feature = "std")]
pub mod census;

use crate::body::{Motion, Particle, NONE};
use crate::bond::Bond;
use crate::contact::{Pair, WallPair};
use crate::error::{Error, Result, Store};
use crate::geometry::{proximity, GeometryBody, ShapeEntry};
use crate::math::Vec3;
use crate::storage::Pool;

/// Most levels of the multi-level grid. Level k holds radii from r_min·2^k, so 12 levels
/// cover a 4096× size range; larger spheres share the top level (still exact, only slower).
pub const MAX_LEVELS: usize = 12;

/// One level of the grid: the particles of one size class, in cells sized for them.
#[derive(Clone, Copy, Debug)]
struct Level {
    /// Smallest radius of the level (the next level starts at its own `lower`).
    lower: f64,
    /// 1 / cell edge (m⁻¹).
    inv: f64,
    /// First hash bucket of the level.
    base: u32,
    /// Buckets of the level − 1 (a power of two − 1).
    mask: u32,
    /// Lowest and highest cell of its particles (multi-level builds): a finer particle
    /// probes only the cells of this box, none when it is farther than a cell away.
    lo: [i32; 3],
    hi: [i32; 3],
}

const NO_LEVEL: Level = Level { lower: 0.0, inv: 1.0, base: 0, mask: 0, lo: [i32::MAX; 3], hi: [i32::MIN; 3] };

/// Hashed cell grid over caller-provided buffers, with one level per size class.
///
/// One cell edge for all particles would have to fit the largest sphere, so a few 20× spheres
/// put ~20³ small spheres in every small sphere's neighbourhood. Instead each particle sits in
/// the level of its size class (radii within a factor 2), whose cells are 2 r_max(level) +
/// skin wide, and looks for partners in its own level and the coarser ones only: a pair of
/// different levels is found once, from its smaller particle, and a coarse cell's 27
/// neighbours hold few spheres. The levels share one bucket table, cut into disjoint
/// power-of-two ranges, so the buffers are those of a single grid. With sizes within a factor
/// 2 there is one level: a plain single grid (the same hash, cells and pair order).
pub struct CellGrid<U, C> {
    /// Bucket starts (buckets + 1 entries).
    starts: U,
    /// Particle indices sorted by bucket.
    entries: U,
    /// Cell of each particle in its level.
    cells: C,
    /// All buckets − 1.
    mask: u32,
    len: usize,
    levels: usize,
    level: [Level; MAX_LEVELS],
}

const OFFSETS: [i32; 3] = [-1, 0, 1];

#[inline]
fn hash(c: [i32; 3], mask: u32) -> usize {
    let h = (c[0] as u32).wrapping_mul(73_856_093)
        ^ (c[1] as u32).wrapping_mul(19_349_663)
        ^ (c[2] as u32).wrapping_mul(83_492_791);
    (h & mask) as usize
}

#[inline]
fn cell_of(p: &Vec3, inv: f64) -> [i32; 3] {
    [libm::floor(p.x * inv) as i32, libm::floor(p.y * inv) as i32, libm::floor(p.z * inv) as i32]
}

impl Level {
    #[inline]
    fn bucket(&self, c: [i32; 3]) -> usize {
        self.base as usize + hash(c, self.mask)
    }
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
        let mask = (buckets - 1) as u32;
        Ok(CellGrid { starts, entries, cells, mask, len: 0, levels: 1, level: [NO_LEVEL; MAX_LEVELS] })
    }

    /// Number of levels of the last build.
    pub fn levels(&self) -> usize {
        self.levels
    }

    /// The level of a particle of radius `r` (the last level whose `lower` ≤ r).
    #[inline]
    fn level_of(&self, r: f64) -> usize {
        let mut k = 0;
        while k + 1 < self.levels && r >= self.level[k + 1].lower {
            k += 1;
        }
        k
    }

    /// Sort `particles` into one level of cells of edge `cell_size` (m), whatever their size.
    pub fn build(&mut self, particles: &[Particle], cell_size: f64) {
        self.levels = 1;
        self.level[0] = Level { inv: 1.0 / cell_size, mask: self.mask, ..NO_LEVEL };
        self.sort(particles);
    }

    /// Sort `particles` into levels by size (radii r_min·2^k ≤ r < r_min·2^(k+1), empty
    /// classes left out), each level in cells of 2 r_max(level) + `skin`, so that every pair
    /// closer than r_i + r_j + `skin` is found by [`Self::for_each_candidate`]. `r_max` is
    /// the largest radius. One level (the grid of [`Self::build`] with cells of 2 `r_max` +
    /// `skin`) when the sizes are within a factor 2 or the bucket table is too small to share.
    pub fn build_levels(&mut self, particles: &[Particle], r_max: f64, skin: f64) {
        let r_min = particles.iter().fold(f64::INFINITY, |m, p| m.min(p.radius));
        // Within a factor 2 (or no particles: r_min = ∞), one level.
        if r_max < 2.0 * r_min {
            return self.build(particles, 2.0 * r_max + skin);
        }
        // Size classes: count and largest radius of each (thresholds doubled, so exact).
        let mut count = [0usize; MAX_LEVELS];
        let mut largest = [0.0f64; MAX_LEVELS];
        for p in particles {
            let (mut k, mut t) = (0, 2.0 * r_min);
            while k + 1 < MAX_LEVELS && p.radius >= t {
                k += 1;
                t *= 2.0;
            }
            count[k] += 1;
            largest[k] = largest[k].max(p.radius);
        }
        // The populated classes become the levels; each gets a power-of-two share of the
        // buckets, ≥ its particle count, doubled while the table has room.
        let buckets = self.mask as usize + 1;
        let mut share = [0usize; MAX_LEVELS];
        let (mut levels, mut total) = (0usize, 0usize);
        let mut lower = r_min;
        for k in 0..MAX_LEVELS {
            if count[k] > 0 {
                let lower = if levels == 0 { 0.0 } else { lower };
                self.level[levels] = Level { lower, inv: 1.0 / (2.0 * largest[k] + skin), ..NO_LEVEL };
                share[levels] = count[k].next_power_of_two();
                total += share[levels];
                levels += 1;
            }
            lower *= 2.0;
        }
        if total > buckets {
            return self.build(particles, 2.0 * r_max + skin);
        }
        while 2 * total <= buckets {
            total *= 2;
            share.iter_mut().for_each(|s| *s *= 2);
        }
        let mut base = 0usize;
        for (l, s) in self.level[..levels].iter_mut().zip(share) {
            l.base = base as u32;
            l.mask = (s - 1) as u32;
            base += s;
        }
        self.levels = levels;
        self.sort(particles);
    }

    /// Counting sort of the particles into the buckets of their levels.
    fn sort(&mut self, particles: &[Particle]) {
        let n = particles.len();
        self.len = n;
        let buckets = self.mask as usize + 1;
        for s in self.starts.iter_mut() {
            *s = 0;
        }
        for (i, p) in particles.iter().enumerate() {
            let l = &mut self.level[self.level_of(p.radius)];
            let c = cell_of(&p.position, l.inv);
            self.cells[i] = c;
            self.starts[l.bucket(c) + 1] += 1;
            if self.levels > 1 {
                for (a, &x) in c.iter().enumerate() {
                    l.lo[a] = l.lo[a].min(x);
                    l.hi[a] = l.hi[a].max(x);
                }
            }
        }
        for b in 0..buckets {
            self.starts[b + 1] += self.starts[b];
        }
        for (i, p) in particles.iter().enumerate() {
            let b = self.level[self.level_of(p.radius)].bucket(self.cells[i]);
            let at = self.starts[b] as usize;
            self.entries[at] = i as u32;
            self.starts[b] += 1;
        }
        for b in (1..=buckets).rev() {
            self.starts[b] = self.starts[b - 1];
        }
        self.starts[0] = 0;
    }

    /// Call `f(i, j)` for every pair i < j in the same or adjacent cells (each once), after
    /// [`Self::build`] (one level; pairs in ascending i, then by cell offset and j).
    #[inline]
    pub fn for_each_near_pair(&self, mut f: impl FnMut(usize, usize)) {
        debug_assert_eq!(self.levels, 1, "for_each_near_pair needs a one-level build");
        let l = self.level[0];
        for i in 0..self.len {
            let ci = self.cells[i];
            for dx in OFFSETS {
                for dy in OFFSETS {
                    for dz in OFFSETS {
                        let c = [ci[0].wrapping_add(dx), ci[1].wrapping_add(dy), ci[2].wrapping_add(dz)];
                        let b = l.bucket(c);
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

    /// Call `f(i, j)` with i < j for every pair in adjacent cells of a common level (each
    /// once), after [`Self::build_levels`] or [`Self::build`] over the same `particles`:
    /// a superset of the pairs closer than r_i + r_j + skin. Particle i meets its own level
    /// and the coarser ones (its cell there from its position), so a pair of two levels comes
    /// from its smaller particle only. One level: exactly [`Self::for_each_near_pair`].
    #[inline]
    pub fn for_each_candidate(&self, particles: &[Particle], mut f: impl FnMut(usize, usize)) {
        if self.levels == 1 {
            return self.for_each_near_pair(f);
        }
        for (i, p) in particles.iter().enumerate().take(self.len) {
            let own = self.level_of(p.radius);
            for (k, l) in self.level[..self.levels].iter().enumerate().skip(own) {
                let ci = if k == own { self.cells[i] } else { cell_of(&p.position, l.inv) };
                // The neighbour cells that lie in the level's box (often none for a sparse
                // coarse level: the few big spheres are elsewhere).
                let range = |a: usize| (ci[a].saturating_sub(1).max(l.lo[a]), ci[a].saturating_add(1).min(l.hi[a]));
                let (x, y, z) = (range(0), range(1), range(2));
                for cx in x.0..=x.1 {
                    for cy in y.0..=y.1 {
                        for cz in z.0..=z.1 {
                            let c = [cx, cy, cz];
                            let b = l.bucket(c);
                            let (s, e) = (self.starts[b] as usize, self.starts[b + 1] as usize);
                            for &j in &self.entries[s..e] {
                                let j = j as usize;
                                // A bucket holds one level only; in the own level keep j > i.
                                if self.cells[j] == c && (k > own || j > i) {
                                    f(i.min(j), i.max(j));
                                }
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
    keep_bonded: bool,
    list: &mut Pool<P>,
    fresh: &mut Pool<P>,
) -> Result<()>
where
    P: DerefMut<Target = [Pair]>,
    U: DerefMut<Target = [u32]>,
    C: DerefMut<Target = [[i32; 3]]>,
{
    grid.build_levels(particles, r_max, skin);
    fresh.clear();
    let mut needed = 0usize;
    grid.for_each_candidate(particles, |i, j| {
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
            // An intact bond excludes contact: leave the pair out of the list (unless
            // `keep_bonded`: contact in parallel with the bond, WorldConfig::bonded_contacts).
            if !keep_bonded {
                let key = crate::bond::pair_key(i, j);
                if let Ok(k) = bond_order.binary_search_by_key(&key, |&o| bonds[o as usize].key()) {
                    if bonds[bond_order[k] as usize].is_intact() {
                        return;
                    }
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
/// closer than radius + skin to a particle centre. Shape by shape, a particle outside the
/// shape's bounding sphere inflated by its radius and the skin cannot be one and skips the
/// proximity query; the list is then sorted by (particle, shape), the order of the queries
/// done particle by particle, so it is the same list.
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
    for (s, sh) in shapes.iter().enumerate() {
        let body = &bodies[sh.body as usize];
        let bound = sh.shape.bounding_sphere().map(|(c, r)| (body.position + body.orientation * c, r));
        for (i, p) in particles.iter().enumerate() {
            if matches!(p.motion, Motion::Fixed | Motion::Prescribed) {
                continue;
            }
            if let Some((c, r)) = bound {
                // 1e-9 of margin: the bound must never cut a pair the query would keep.
                let reach = (r + p.radius + skin) * (1.0 + 1e-9);
                if (p.position - c).norm_squared() > reach * reach {
                    continue;
                }
            }
            let prox = proximity(&sh.shape, body, &p.position);
            if prox.distance < p.radius + skin && prox.distance > -p.radius {
                needed += 1;
                let _ = fresh.push(WallPair { particle: i as u32, shape: s as u32, ..WallPair::EMPTY });
            }
        }
    }
    if needed > fresh.capacity() {
        return Err(Error::CapacityExceeded { store: Store::GeometryContacts, capacity: fresh.capacity(), needed });
    }
    fresh.as_mut_slice().sort_unstable_by_key(|w| w.key());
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

#[cfg(test)]
mod tests;
