//! Half pair list (i < j by storage slot) in CSR order, with each pair's contact
//! history and last outputs stored next to it, and a reverse index so that every
//! particle can sum its own contacts in a fixed order (no atomics, any thread count).

use crate::contact::{ContactHistory, PairConst};
use crate::math::Vec3;

/// One neighbour pair of the list.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pair {
    /// Slot of the first particle (i < j).
    pub i: u32,
    /// Slot of the second particle.
    pub j: u32,
    /// Whether a contact record exists (created on first touch, deleted on detachment).
    pub active: bool,
    /// Contact history (δ_max, tangential spring seen from i).
    pub hist: ContactHistory,
    /// Constants of the pair (pull-off force, dashpots, rolling lever).
    pub konst: PairConst,
    /// Force on i [N] (valid while active; j gets the opposite).
    pub force_i: Vec3,
    /// Torque on i [N·m].
    pub torque_i: Vec3,
    /// Torque on j [N·m].
    pub torque_j: Vec3,
}

/// The pair list with its forward (by i) and reverse (by j) indexes.
#[derive(Clone, Debug, Default)]
pub struct PairList {
    /// Pairs sorted by (i, j).
    pub pairs: Vec<Pair>,
    /// `fwd_start[i]..fwd_start[i+1]`: pairs whose first particle is i.
    pub fwd_start: Vec<u32>,
    /// `rev_start[j]..rev_start[j+1]` indexes `rev_pair`: pairs whose second particle is j.
    pub rev_start: Vec<u32>,
    /// Pair indices grouped by j, ascending within each group.
    pub rev_pair: Vec<u32>,
}

impl PairList {
    /// Build from per-particle pair lists (entry i holds the pairs with first particle i,
    /// sorted by j).
    pub fn from_rows(rows: Vec<Vec<Pair>>) -> Self {
        let n = rows.len();
        let total: usize = rows.iter().map(Vec::len).sum();
        let mut pairs = Vec::with_capacity(total);
        let mut fwd_start = Vec::with_capacity(n + 1);
        fwd_start.push(0u32);
        for row in rows {
            pairs.extend(row);
            fwd_start.push(pairs.len() as u32);
        }
        let mut rev_start = vec![0u32; n + 1];
        for p in &pairs {
            rev_start[p.j as usize + 1] += 1;
        }
        for j in 0..n {
            rev_start[j + 1] += rev_start[j];
        }
        let mut fill = rev_start.clone();
        let mut rev_pair = vec![0u32; pairs.len()];
        for (k, p) in pairs.iter().enumerate() {
            rev_pair[fill[p.j as usize] as usize] = k as u32;
            fill[p.j as usize] += 1;
        }
        PairList { pairs, fwd_start, rev_start, rev_pair }
    }

    /// Number of pairs with a contact record.
    pub fn active_count(&self) -> usize {
        self.pairs.iter().filter(|p| p.active).count()
    }
}
