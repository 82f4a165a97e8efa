//! Per-item loads and the fixed adjacency that sums them per particle.
//!
//! The sequential step adds each bond's and each contact's loads onto its two particles as it
//! goes (bonds in bond order, then contacts in pair order). With several threads
//! (`WorldConfig::threads`, feature `parallel`) the bonds and contacts are evaluated in
//! parallel into one [`BondLoad`] / [`PairLoad`] per item, and each particle then gathers
//! its own terms over an [`Adjacency`]: its bonds in bond order, then its contacts in pair
//! order. That is the sequential order of the additions onto each particle, term for term,
//! with every term computed by the same expression (and x − f = x + (−f) exactly), so the
//! result is bit-identical to the sequential step for any number of threads.

use crate::bond::FailureMode;
use crate::math::Vec3;

/// Loads of one bond of this step, as the particles receive them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondLoad {
    /// Force on end A (N); end B gets its negative.
    pub force: Vec3,
    /// Torque on A (N·m).
    pub torque_a: Vec3,
    /// Torque on B (N·m).
    pub torque_b: Vec3,
    /// Strain energy (J).
    pub strain_energy: f64,
    /// Plastic work of this evaluation (J).
    pub plastic_work: f64,
    /// Damping ι of the bond's class.
    pub iota: f64,
    /// The bond was intact (evaluated) this step.
    pub intact: bool,
    /// Failure found by this evaluation.
    pub breaks: Option<FailureMode>,
}

impl BondLoad {
    /// An unused slot (also a broken bond's entry).
    pub const EMPTY: BondLoad = BondLoad {
        force: Vec3::new(0.0, 0.0, 0.0),
        torque_a: Vec3::new(0.0, 0.0, 0.0),
        torque_b: Vec3::new(0.0, 0.0, 0.0),
        strain_energy: 0.0,
        plastic_work: 0.0,
        iota: 0.0,
        intact: false,
        breaks: None,
    };
}

/// Loads of one particle–particle contact of this step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairLoad {
    /// Force on particle i (N); j gets its negative.
    pub force: Vec3,
    /// Torque on i (N·m), lever and rolling friction.
    pub torque_i: Vec3,
    /// Torque on j (N·m).
    pub torque_j: Vec3,
    /// Elastic energy (J).
    pub elastic_energy: f64,
    /// Dissipated power (W).
    pub dissipation: f64,
    /// The pair touched (and responds) this step.
    pub touching: bool,
}

impl PairLoad {
    /// An unused slot (also a pair that does not touch).
    pub const EMPTY: PairLoad = PairLoad {
        force: Vec3::new(0.0, 0.0, 0.0),
        torque_i: Vec3::new(0.0, 0.0, 0.0),
        torque_j: Vec3::new(0.0, 0.0, 0.0),
        elastic_energy: 0.0,
        dissipation: 0.0,
        touching: false,
    };
}

/// Compressed rows of items per particle: row `p` is `entries[starts[p]..starts[p + 1]]`,
/// each entry `2·item + side` (side 0: the item's first particle, 1: its second), items in
/// ascending order.
pub struct Adjacency<U> {
    /// Row starts (particles + 1).
    pub starts: U,
    /// Entries (2 × items).
    pub entries: U,
}

impl<U: core::ops::Deref<Target = [u32]>> Adjacency<U> {
    /// Row of particle `p`.
    #[inline]
    pub fn row(&self, p: usize) -> &[u32] {
        &self.entries[self.starts[p] as usize..self.starts[p + 1] as usize]
    }
}

impl<U: core::ops::DerefMut<Target = [u32]>> Adjacency<U> {
    /// Rebuild for `n` particles and the items whose particle pairs `ends(k)` yields, for
    /// k in `0..items` (a counting sort: each row comes out in item order).
    pub fn build(&mut self, n: usize, items: usize, ends: impl Fn(usize) -> (u32, u32)) {
        let starts = &mut self.starts[..n + 1];
        starts.fill(0);
        for k in 0..items {
            let (a, b) = ends(k);
            starts[a as usize + 1] += 1;
            starts[b as usize + 1] += 1;
        }
        for p in 0..n {
            starts[p + 1] += starts[p];
        }
        // Fill with `starts[p]` as the cursor of row p, then shift the cursors back.
        for k in 0..items {
            let (a, b) = ends(k);
            for (p, side) in [(a, 0), (b, 1)] {
                let at = &mut starts[p as usize];
                self.entries[*at as usize] = 2 * k as u32 + side;
                *at += 1;
            }
        }
        for p in (1..=n).rev() {
            starts[p] = starts[p - 1];
        }
        starts[0] = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_list_items_in_order_with_their_side() {
        let ends = [(0u32, 2u32), (1, 2), (0, 1), (2, 3)];
        let (mut starts, mut entries) = ([0u32; 6], [0u32; 8]);
        let mut adj = Adjacency { starts: &mut starts[..], entries: &mut entries[..] };
        adj.build(5, ends.len(), |k| ends[k]);
        assert_eq!(adj.row(0), &[0, 4]);
        assert_eq!(adj.row(1), &[2, 5]);
        assert_eq!(adj.row(2), &[1, 3, 6]);
        assert_eq!(adj.row(3), &[7]);
        assert_eq!(adj.row(4), &[] as &[u32]);
    }
}
