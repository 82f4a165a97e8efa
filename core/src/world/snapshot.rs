//! Snapshots of the dynamic state (save, load, size) and its hash.

use crate::body::{Clump, Particle};
use crate::checksum::{fnv1a64, Fnv1a};
use crate::bond::{self, Bond};
use crate::contact::{Pair, WallPair};
use crate::diagnostics::Diagnostics;
use crate::error::{Error, Result, Store};
use crate::geometry::GeometryBody;
use crate::math::Vec3;
use crate::storage::Storage;

use super::World;

impl<S: Storage> World<S> {
    /// FNV-1a hash of the full dynamic state (positions, orientations, velocities, bond
    /// status and loads, contact histories): equal hashes mean bit-identical runs.
    pub fn state_hash(&self) -> u64 {
        let mut h = Fnv1a::new();
        for p in self.particles.as_slice() {
            vec3(&mut h, &p.position);
            vec3(&mut h, &p.velocity);
            vec3(&mut h, &p.angular_velocity);
            h.f64(p.orientation.w);
            vec3(&mut h, &p.orientation.imag());
        }
        for b in self.bonds.as_slice() {
            h.u64(b.is_intact() as u64);
            vec3(&mut h, &b.load.force_b);
            vec3(&mut h, &b.load.moment_a);
            vec3(&mut h, &b.load.moment_b);
        }
        for p in self.pairs.as_slice() {
            h.u64(p.key());
            vec3(&mut h, &p.tangential);
        }
        for c in self.clumps.as_slice() {
            vec3(&mut h, &c.position);
            vec3(&mut h, &c.angular_momentum);
        }
        h.finish()
    }

    /// Counts a snapshot must match: particles, clumps, bonds, bodies, shapes, and
    /// materials | classes << 16.
    fn structure_counts(&self) -> [u32; 6] {
        [
            self.particles.len() as u32,
            self.clumps.len() as u32,
            self.bonds.len() as u32,
            self.bodies.len() as u32,
            self.shapes.len() as u32,
            self.materials.len() as u32 | (self.classes.len() as u32) << 16,
        ]
    }

    /// Write the dynamic state into `out`; returns the bytes used. With a buffer too small
    /// (e.g. empty) nothing is written and the error's `needed` gives the size.
    pub fn save_state(&self, out: &mut [u8]) -> Result<usize> {
        use crate::state::{self, Snap, Writer};
        let mut w = Writer::new(out);
        let h = state::Header { counts: self.structure_counts() };
        state::put_header(&mut w, &h);
        state::put_u64(&mut w, self.pairs.len() as u64);
        state::put_u64(&mut w, self.wall_pairs.len() as u64);
        for p in self.particles.as_slice() {
            p.put(&mut w);
        }
        for r in &self.reference_positions[..self.particles.len()] {
            r.put(&mut w);
        }
        for c in self.clumps.as_slice() {
            c.put(&mut w);
        }
        for b in self.bonds.as_slice() {
            b.put(&mut w);
        }
        for p in self.pairs.as_slice() {
            p.put(&mut w);
        }
        for p in self.wall_pairs.as_slice() {
            p.put(&mut w);
        }
        for b in self.bodies.as_slice() {
            b.put(&mut w);
        }
        self.diagnostics.put(&mut w);
        let (seed, words) = self.rng.position();
        state::put_u64(&mut w, seed);
        state::put_u64(&mut w, words);
        state::put_u64(&mut w, self.lists_stale as u64 | (self.walls_stale as u64) << 1);
        state::put_f64(&mut w, self.skin);
        state::put_f64(&mut w, self.r_max);
        let body_len = w.len();
        let cap = w.capacity();
        if body_len + 8 > cap {
            return Err(Error::CapacityExceeded { store: Store::State, capacity: cap, needed: body_len + 8 });
        }
        let sum = fnv1a64(&out[..body_len]);
        out[body_len..body_len + 8].copy_from_slice(&sum.to_le_bytes());
        Ok(body_len + 8)
    }

    /// Bytes a snapshot of the current world takes.
    pub fn state_size(&self) -> usize {
        match self.save_state(&mut []) {
            Ok(n) => n,
            Err(Error::CapacityExceeded { needed, .. }) => needed,
            Err(_) => 0,
        }
    }

    /// Restore a snapshot taken by [`save_state`](Self::save_state) from a world of the
    /// same structure. The checksum and counts are verified first; on any error the world
    /// is unchanged.
    pub fn load_state(&mut self, snap: &[u8]) -> Result<()> {
        use crate::state::{self, Reader, Snap};
        if snap.len() < 8 {
            return Err(Error::BufferMismatch { what: "snapshot truncated" });
        }
        let (body, sum) = snap.split_at(snap.len() - 8);
        if fnv1a64(body) != u64::from_le_bytes(sum.try_into().unwrap_or([0; 8])) {
            return Err(Error::BufferMismatch { what: "snapshot checksum mismatch (corrupted)" });
        }
        let mut r = Reader::new(body);
        let h = state::get_header(&mut r)?;
        if h.counts != self.structure_counts() {
            return Err(Error::BufferMismatch { what: "snapshot is of a world with a different structure" });
        }
        let n_pairs = state::get_u64(&mut r)? as usize;
        let n_walls = state::get_u64(&mut r)? as usize;
        if n_pairs > self.pairs.capacity() || n_walls > self.wall_pairs.capacity() {
            return Err(Error::BufferMismatch { what: "snapshot has more contacts than this world's capacity" });
        }
        // Decode fully into a dry run first, so a bad field leaves the world untouched.
        {
            let mut dry = Reader::new(body);
            state::get_header(&mut dry)?;
            state::get_u64(&mut dry)?;
            state::get_u64(&mut dry)?;
            // Every index a step follows must point inside this world (a snapshot's
            // checksum is no proof: the bytes may have been made to pass it).
            let (n_particles, n_clumps, n_materials) = (self.particles.len(), self.clumps.len(), self.materials.len());
            for _ in 0..n_particles {
                let p = Particle::get(&mut dry)?;
                let member = p.motion == crate::body::Motion::ClumpMember;
                if p.material as usize >= n_materials || member != (p.clump != crate::body::NONE) || (member && p.clump as usize >= n_clumps) {
                    return Err(Error::BufferMismatch { what: "snapshot particle refers to a missing material or clump" });
                }
            }
            for _ in 0..n_particles {
                <Vec3 as Snap>::get(&mut dry)?;
            }
            for _ in 0..n_clumps {
                let c = Clump::get(&mut dry)?;
                if c.first_member as usize + c.member_count as usize > n_particles {
                    return Err(Error::BufferMismatch { what: "snapshot clump refers to missing members" });
                }
            }
            for _ in 0..self.bonds.len() {
                let b = Bond::get(&mut dry)?;
                if b.a as usize >= self.particles.len() || b.b as usize >= self.particles.len() || b.class as usize >= self.classes.len() {
                    return Err(Error::BufferMismatch { what: "snapshot bond refers to a missing particle or class" });
                }
            }
            for _ in 0..n_pairs {
                let p = Pair::get(&mut dry)?;
                if p.i >= p.j || p.j as usize >= self.particles.len() {
                    return Err(Error::BufferMismatch { what: "snapshot pair refers to a missing particle" });
                }
            }
            for _ in 0..n_walls {
                let p = WallPair::get(&mut dry)?;
                if p.particle as usize >= self.particles.len() || p.shape as usize >= self.shapes.len() {
                    return Err(Error::BufferMismatch { what: "snapshot wall pair refers to a missing shape" });
                }
            }
            for _ in 0..self.bodies.len() {
                if GeometryBody::get(&mut dry)?.material as usize >= n_materials {
                    return Err(Error::BufferMismatch { what: "snapshot geometry body refers to a missing material" });
                }
            }
            // Counters a step adds to: each bond breaks once (so a per-class or per-mode
            // count is at most the bonds), and no run reaches 2^63 steps or rebuilds.
            let d = Diagnostics::get(&mut dry)?;
            let n_bonds = self.bonds.len() as u64;
            if d.broken_per_class.iter().chain(&d.broken_per_mode).any(|&c| c as u64 > n_bonds) || d.step >= 1 << 63 || d.rebuilds.iter().any(|&r| r >= 1 << 63) {
                return Err(Error::BufferMismatch { what: "snapshot diagnostics counts are out of range" });
            }
            for _ in 0..3 {
                state::get_u64(&mut dry)?;
            }
            for _ in 0..2 {
                state::get_f64(&mut dry)?;
            }
            if dry.position() != body.len() {
                return Err(Error::BufferMismatch { what: "snapshot has trailing bytes" });
            }
        }
        for p in self.particles.as_mut_slice() {
            *p = Particle::get(&mut r)?;
        }
        let n = self.particles.len();
        for x in &mut self.reference_positions[..n] {
            *x = <Vec3 as Snap>::get(&mut r)?;
        }
        for c in self.clumps.as_mut_slice() {
            *c = Clump::get(&mut r)?;
        }
        for b in self.bonds.as_mut_slice() {
            *b = Bond::get(&mut r)?;
        }
        self.pairs.clear();
        for _ in 0..n_pairs {
            self.pairs.push(Pair::get(&mut r)?)?;
        }
        self.wall_pairs.clear();
        for _ in 0..n_walls {
            self.wall_pairs.push(WallPair::get(&mut r)?)?;
        }
        for b in self.bodies.as_mut_slice() {
            *b = GeometryBody::get(&mut r)?;
        }
        self.diagnostics = Diagnostics::get(&mut r)?;
        let seed = state::get_u64(&mut r)?;
        let words = state::get_u64(&mut r)?;
        self.rng = bond::strength::StrengthStream::at(seed, words);
        let flags = state::get_u64(&mut r)?;
        self.lists_stale = flags & 1 != 0;
        self.walls_stale = flags & 2 != 0;
        self.skin = state::get_f64(&mut r)?;
        self.r_max = state::get_f64(&mut r)?;
        self.order_valid = false;
        self.pair_rows_stale = true;
        self.stability = None;
        Ok(())
    }
}

fn vec3(h: &mut Fnv1a, v: &Vec3) {
    h.f64(v.x);
    h.f64(v.y);
    h.f64(v.z);
}
