//! Half pair list (i < j by storage slot) in CSR order, with each pair's contact
//! history stored next to it, and per-side output arrays laid out so that every particle
//! sums its own contacts from two contiguous runs, in a fixed order (no atomics, the
//! same bits for any thread count).
//!
//! Outputs: `fwd_out[k]` is what pair k exerts on its first particle i (pair order, so
//! i's pairs are contiguous); `rev_out[rev_pos[k]]` is what it exerts on j, stored in
//! j's run of the reverse index. Pairs without a contact record hold zero outputs, so
//! the gather needs no test (adding +0.0 never changes a sum that starts at +0.0).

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
    /// Index of the pair's contact parameters in the material table.
    pub params: u32,
    /// Radius of i [m] (copied here so the loop streams it instead of looking it up).
    pub ri: f64,
    /// Radius of j [m].
    pub rj: f64,
    /// Contact history (δ_max, tangential spring seen from i).
    pub hist: ContactHistory,
    /// Constants of the pair (pull-off force, dashpots, rolling lever).
    pub konst: PairConst,
}

/// Force [N] and torque [N·m] a contact exerts on one of its particles in the last step
/// (zero without a contact record).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairOut {
    /// Force [N].
    pub f: Vec3,
    /// Torque [N·m].
    pub t: Vec3,
}

/// The pair list with its forward (by i) and reverse (by j) indexes and outputs.
#[derive(Clone, Debug, Default)]
pub struct PairList {
    /// Pairs sorted by (i, j).
    pub pairs: Vec<Pair>,
    /// `fwd_start[i]..fwd_start[i+1]`: pairs whose first particle is i.
    pub fwd_start: Vec<u32>,
    /// `rev_start[j]..rev_start[j+1]`: positions in `rev_out` of the pairs whose second
    /// particle is j, ascending by pair index.
    pub rev_start: Vec<u32>,
    /// Position of pair k in `rev_out` (a permutation of 0..pairs.len()).
    pub rev_pos: Vec<u32>,
    /// Output on the first particle, by pair index.
    pub fwd_out: Vec<PairOut>,
    /// Output on the second particle, by reverse position.
    pub rev_out: Vec<PairOut>,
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
        let mut rev_pos = vec![0u32; pairs.len()];
        for (k, p) in pairs.iter().enumerate() {
            rev_pos[k] = fill[p.j as usize];
            fill[p.j as usize] += 1;
        }
        let (fwd_out, rev_out) = (vec![PairOut::default(); total], vec![PairOut::default(); total]);
        PairList { pairs, fwd_start, rev_start, rev_pos, fwd_out, rev_out }
    }

    /// Number of pairs with a contact record.
    pub fn active_count(&self) -> usize {
        self.pairs.iter().filter(|p| p.active).count()
    }

    /// Sum of the outputs on particle `s`: its forward pairs, then its reverse pairs.
    #[inline]
    pub fn sum_on(&self, s: usize) -> (Vec3, Vec3) {
        let mut f = Vec3::ZERO;
        let mut t = Vec3::ZERO;
        for o in &self.fwd_out[self.fwd_start[s] as usize..self.fwd_start[s + 1] as usize] {
            f += o.f;
            t += o.t;
        }
        for o in &self.rev_out[self.rev_start[s] as usize..self.rev_start[s + 1] as usize] {
            f += o.f;
            t += o.t;
        }
        (f, t)
    }

    /// Force on the first particle of pair `k` in the last step [N].
    pub fn force_on_i(&self, k: usize) -> Vec3 {
        self.fwd_out[k].f
    }
}
