//! The step on several threads (feature `parallel`): bonds and contacts evaluated in
//! parallel into per-item loads, then gathered per particle in the sequential order
//! ([`crate::gather`]); damping and integration per particle in parallel, their sums taken
//! in particle order. Bit-identical to the one-thread step for any thread count.

use rayon::prelude::*;

use super::step::{apply_bond, apply_pair, bond_loads, clear_particle, damp_particle, pair_load, BondSums, PairSums};
use super::World;
use crate::body::Motion;
use crate::bond::lanes::LANES;
use crate::diagnostics::Diagnostics;
use crate::error::{Error, Result};
use crate::gather::Adjacency;
use crate::integrate;
use crate::storage::Storage;

/// Items per task: small enough to balance, large enough that a task outweighs its hand-off.
const MIN_LEN: usize = 128;

/// A world's threads.
pub(super) struct Pool(rayon::ThreadPool);

impl Pool {
    /// The pool for `threads` (0: one per core); none for one thread.
    pub(super) fn new(threads: usize) -> Result<Option<Pool>> {
        let n = if threads == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { threads };
        if n <= 1 {
            return Ok(None);
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map(|p| Some(Pool(p)))
            .map_err(|_| Error::InvalidParameter { name: "threads", value: threads as f64 })
    }

    /// Threads of the pool.
    pub(super) fn threads(&self) -> usize {
        self.0.current_num_threads()
    }

    /// `f(k, &mut a[k], &mut b[k])` for every k (a and b of one length), in parallel; called
    /// inside `self.0.install`, so on this pool.
    fn zip<A: Send, B: Send>(&self, a: &mut [A], b: &mut [B], f: impl Fn(usize, &mut A, &mut B) + Sync) {
        a.par_iter_mut().zip(b.par_iter_mut()).enumerate().with_min_len(MIN_LEN).for_each(|(k, (x, y))| f(k, x, y));
    }
}

impl Pool {
    /// `f(a_chunk, b_chunk)` for the chunks of `len` items of a and b (of one length), in
    /// parallel.
    fn zip_chunks<A: Send, B: Send>(&self, a: &mut [A], b: &mut [B], len: usize, f: impl Fn(&mut [A], &mut [B]) + Sync) {
        a.par_chunks_mut(len).zip(b.par_chunks_mut(len)).with_min_len(MIN_LEN / len).for_each(|(x, y)| f(x, y));
    }
}

impl<S: Storage> World<S> {
    /// Stages 2 to 4 on the pool (the one-thread order of every sum kept; see the module),
    /// all in one hand-over to the pool: its threads share each stage's items.
    pub(super) fn stages_parallel(&mut self, dt: f64, d: &mut Diagnostics) -> Result<()> {
        let pool = self.pool.take().expect("stages_parallel needs the pool");
        let r = pool.0.install(|| {
            self.forces_on(&pool, dt, d)?;
            let ke = self.integrate_particles_on(&pool, dt);
            self.integrate_bodies(dt, d, ke);
            Ok(())
        });
        self.pool = Some(pool);
        r
    }

    /// Stage 4's particles; returns their kinetic energy (summed in particle order).
    fn integrate_particles_on(&mut self, pool: &Pool, dt: f64) -> f64 {
        let (s, scheme) = (self.config.density_scale, self.config.integrator);
        let n = self.particles.len();
        pool.zip(self.particles.as_mut_slice(), &mut self.particle_scratch[..n], |_, p, e| {
            e[0] = integrate::particle(p, dt, s, scheme).unwrap_or(0.0);
        });
        let mut ke = 0.0;
        for (p, e) in self.particles.as_slice().iter().zip(&self.particle_scratch[..n]) {
            if p.motion == Motion::Free {
                ke += e[0];
            }
        }
        ke
    }

    fn forces_on(&mut self, pool: &Pool, dt: f64, d: &mut Diagnostics) -> Result<()> {
        self.refresh_rows();
        let n = self.particles.len();
        // Bonds.
        let (nb, ps, classes, kernel) = (self.bonds.len(), self.particles.as_slice(), &self.classes[..], self.bond_kernel);
        pool.zip_chunks(self.bonds.as_mut_slice(), &mut self.bond_loads[..nb], LANES, |b, l| bond_loads(kernel, b, ps, classes, l));
        let mut sums = BondSums::start(&mut self.pending_breaks, &mut self.pending_overflow);
        for (k, l) in self.bond_loads[..nb].iter().enumerate() {
            sums.add(k, l);
        }
        sums.finish(d);
        // Contacts between particles.
        self.clump_contact_stiffness();
        let (s, mode, law) = self.contact_settings();
        let (np, ps, cs, props) = (self.pairs.len(), self.particles.as_slice(), self.clumps.as_slice(), &self.props);
        pool.zip(self.pairs.as_mut_slice(), &mut self.pair_loads[..np], |_, pair, l| {
            *l = pair_load(pair, ps, cs, props, s, mode, law, dt);
        });
        let mut sums = PairSums::default();
        for l in &self.pair_loads[..np] {
            sums.add(l);
        }
        sums.finish(d, dt, np);
        // Each particle gathers its bonds, then its contacts, in their order; without
        // geometry contacts or clumps its force is then final, and it is damped in the same
        // pass, else in a pass of its own after those.
        let fused = self.wall_pairs.is_empty() && self.clumps.is_empty();
        let g = self.config.gravity;
        let bond_rows = Adjacency { starts: &self.bond_rows.starts[..], entries: &self.bond_rows.entries[..] };
        let pair_rows = Adjacency { starts: &self.pair_rows.starts[..], entries: &self.pair_rows.entries[..] };
        let (bond_loads, pair_loads) = (&self.bond_loads[..nb], &self.pair_loads[..np]);
        pool.zip(self.particles.as_mut_slice(), &mut self.particle_scratch[..n], |i, p, x| {
            clear_particle(p, &g);
            for &e in bond_rows.row(i) {
                let l = &bond_loads[(e >> 1) as usize];
                if l.intact {
                    apply_bond(p, l, e & 1 == 1);
                }
            }
            for &e in pair_rows.row(i) {
                let l = &pair_loads[(e >> 1) as usize];
                if l.touching {
                    apply_pair(p, l, e & 1 == 1);
                }
            }
            if fused {
                *x = damping_record(p, dt);
            }
        });
        self.clear_bodies();
        self.geometry_contacts(dt, d);
        self.gather_clump_forces();
        if !fused {
            pool.zip(self.particles.as_mut_slice(), &mut self.particle_scratch[..n], |_, p, x| *x = damping_record(p, dt));
        }
        // The dissipation summed and the first blow-up found in particle order.
        let mut dissipated = 0.0;
        for (i, x) in self.particle_scratch[..n].iter().enumerate() {
            if x[1] == 2.0 {
                return Err(Error::NonFiniteState { particle: i });
            }
            if x[1] == 1.0 {
                dissipated -= x[0];
            }
        }
        self.clump_damping(dt, dissipated, d);
        Ok(())
    }

    /// Rebuild the bond and contact rows of the gather if the bonds or the list changed.
    fn refresh_rows(&mut self) {
        let n = self.particles.len();
        if self.bond_rows_stale {
            let bonds = self.bonds.as_slice();
            self.bond_rows.build(n, bonds.len(), |k| (bonds[k].a, bonds[k].b));
            self.bond_rows_stale = false;
        }
        if self.pair_rows_stale {
            let pairs = self.pairs.as_slice();
            self.pair_rows.build(n, pairs.len(), |k| (pairs[k].i, pairs[k].j));
            self.pair_rows_stale = false;
        }
    }
}

/// [`damp_particle`] as a scratch record: [work term, 1] when damped, [0, 0] when not,
/// [0, 2] for a non-finite force or torque.
#[inline]
fn damping_record(p: &mut crate::body::Particle, dt: f64) -> [f64; 2] {
    match damp_particle(p, dt) {
        Err(()) => [0.0, 2.0],
        Ok(Some(w)) => [w, 1.0],
        Ok(None) => [0.0, 0.0],
    }
}
