//! Half pair list (i < j by storage slot) in CSR order, with each pair's contact
//! history and constants in arrays beside it, and the fixed-order force reduction.
//!
//! Forces are summed without atomics and with the same bits for any thread count. The
//! particles are cut into blocks of consecutive slots (a function of the particle count,
//! not the thread count; [`block_size`]). A block's pairs (those whose first particle is in
//! the block) are evaluated in pair order by one task, which adds each contact to both
//! particles when both are in the block, and otherwise writes the second particle's share
//! to the block's spill list for the second particle's block. Then every block adds, to
//! its own particles, the spills sent to it by earlier blocks, in block order and pair
//! order, and then its wall contacts. So each particle's sum has one fixed order: its own
//! block's contacts in pair order, the other blocks' spills, the walls.
//!
//! `force[k]` keeps the force of pair k on its first particle in the last step, for probes
//! such as the stress bin. A step that is sure to be followed by another in the same run
//! does not write it (see `World::step_then`); `forces_unknown` says when it lacks the
//! last step's forces.

use crate::contact::{ContactHistory, PairConst};
use crate::materials::ContactParams;
use crate::math::Vec3;
use rayon::prelude::*;

/// One neighbour pair of the list (16 bytes; `repr(C)` because the AVX-512 pick of
/// `pair_kernel.rs` reads eight of them as two 512-bit vectors, `i` and `j` as one 64-bit
/// word and `gap_bound` to `pad` as another). Its history and constants are kept in
/// arrays of their own ([`PairList::hist`], [`PairList::konst`]): the pick reads only
/// these 16 bytes of every pair, the batch the rest only of the pairs it evaluates.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Pair {
    /// Slot of the first particle (i < j).
    pub i: u32,
    /// Slot of the second particle.
    pub j: u32,
    /// A lower bound of the pair's gap |x_i − x_j| − (r_i + r_j) at the positions of the
    /// last list build [m] ([`gap_bound`]), or −∞ when unknown. The pair pass skips a pair
    /// without a record, without reading its particles, while this exceeds twice the
    /// largest displacement since that build: such spheres cannot touch (see [`reach`]).
    pub gap_bound: f32,
    /// Index of the pair's contact parameters in the material table.
    pub params: u16,
    /// Whether a contact record exists (created on first touch, deleted on detachment);
    /// the record is [`PairList::hist`] at the pair's index.
    pub active: bool,
    /// Always 0: a named byte where there would be padding, so that every byte the AVX-512
    /// pick reads is initialised.
    pub pad: u8,
}

impl Default for Pair {
    /// The pair (0, 0) without a record, parameters 0 and an unknown gap (never skipped).
    fn default() -> Self {
        Pair { i: 0, j: 0, gap_bound: f32::NEG_INFINITY, params: 0, active: false, pad: 0 }
    }
}

const _: () = assert!(std::mem::size_of::<Pair>() == 16, "a pair in 16 bytes");

/// Relative margin of [`gap_bound`] and [`reach`]: far above the round-off of the
/// distances they bound (about 1e-16 relative), far below any gap that matters.
const GAP_MARGIN: f64 = 1e-6;

/// [`Pair::gap_bound`] for spheres of radii `r_i`, `r_j` [m] whose centres are `dist` [m]
/// apart: the gap less a margin of [`GAP_MARGIN`]·(r_i + r_j), rounded down to an `f32`.
/// So the true gap exceeds it by more than that margin, whatever the rounding.
pub fn gap_bound(dist: f64, r_i: f64, r_j: f64) -> f32 {
    let sum = r_i + r_j;
    let bound = dist - sum - GAP_MARGIN * sum;
    let rounded = bound as f32;
    if rounded as f64 > bound {
        rounded.next_down()
    } else if rounded.is_nan() {
        f32::NEG_INFINITY
    } else {
        rounded
    }
}

/// What a pair's [`Pair::gap_bound`] must exceed for the pair pass to skip the pair when
/// no particle has moved more than sqrt(`max_d2`) [m] since the list was built: twice
/// that distance (both spheres may have moved towards each other), with a margin for its
/// round-off; +∞ (skip nothing) when it is not finite.
///
/// Why a skipped pair cannot touch: |x_i − x_j| ≥ |x_i⁰ − x_j⁰| − |x_i − x_i⁰| − |x_j − x_j⁰|
/// (the triangle inequality, ⁰ at the build), so its gap is at least `gap_bound` plus the
/// margin of [`gap_bound`] less this reach: more than 10⁻⁶·(r_i + r_j) > 0. Its squared
/// distance then exceeds (r_i + r_j)² by far more than the round-off of either, so the
/// law's creation test (d² ≤ (r_i + r_j)²) would not take it either: skipping it changes
/// no bit.
pub fn reach(max_d2: f64) -> f64 {
    reach_between(max_d2, max_d2)
}

/// [`reach`] for pairs whose first particle has moved at most sqrt(`d2_i`) [m] and whose
/// second at most sqrt(`d2_j`) since the build: the sum of the two distances, with the same
/// margin (`reach(d2) = reach_between(d2, d2)`, bit for bit).
pub fn reach_between(d2_i: f64, d2_j: f64) -> f64 {
    let reach = (d2_i.sqrt() + d2_j.sqrt()) * (1.0 + GAP_MARGIN);
    if reach.is_finite() {
        reach
    } else {
        f64::INFINITY
    }
}

/// The larger of `m` and `x`, NaN once either is (so a NaN displacement gives an infinite
/// reach, as in [`reach`]).
fn max_or_nan(m: f64, x: f64) -> f64 {
    if x > m || x.is_nan() {
        x
    } else {
        m
    }
}

/// Particles per block of the force reduction for `n` particles (see the module
/// documentation): the largest power of two ≤ n/8, between 256 and 2048, so that a small
/// bed still has at least 8 blocks for the threads. A function of `n` only, never of the
/// thread count.
pub fn block_size(n: usize) -> usize {
    let target = (n / 8).max(256);
    (1usize << target.ilog2()).min(2048)
}

/// What a contact sends to a particle in a later block: force [N] and torque [N·m].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Spill {
    /// Slot of the particle it acts on.
    pub slot: u32,
    /// Force [N].
    pub f: Vec3,
    /// Torque [N·m].
    pub t: Vec3,
}

/// The spills of one block, by target block, each target's in pair order. Pushed straight
/// to their target's list: on the 29 000 bed (AVX2) the step took 0.973x the time of
/// pushing them to one list and grouping that by a counting sort after the block (12 runs
/// alternating the two every 20 steps in one process, 0.952–0.983).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Spills {
    /// `to[c]`: the spills to block c, in pair order (lists reused every step).
    to: Vec<Vec<Spill>>,
    /// log2 of the block size: the target block of slot s is s >> shift (a division per
    /// spill would cost tens of cycles; the block size is a power of two, [`block_size`]).
    shift: u32,
}

impl Spills {
    /// Empty lists for a pass over `n_blocks` blocks of `block` slots.
    pub fn clear(&mut self, n_blocks: usize, block: usize) {
        assert!(block.is_power_of_two(), "blocks of {block} slots: not a power of two");
        self.shift = block.trailing_zeros();
        self.to.resize_with(n_blocks, Vec::new);
        self.to.iter_mut().for_each(Vec::clear);
    }

    /// Add a spill to its target block's list (panics if the slot is beyond the blocks).
    #[inline(always)]
    pub fn push(&mut self, s: Spill) {
        self.to[(s.slot >> self.shift) as usize].push(s);
    }

    /// The spills to block `c`.
    pub fn to_block(&self, c: usize) -> &[Spill] {
        self.to.get(c).map_or(&[], |v| &v[..])
    }

    /// How many spills in all.
    pub fn len(&self) -> usize {
        self.to.iter().map(Vec::len).sum()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.to.iter().all(Vec::is_empty)
    }
}

/// The pair list with its forward (by i) index, last forces and spill buffers.
#[derive(Clone, Debug, Default)]
pub struct PairList {
    /// Pairs sorted by (i, j).
    pub pairs: Vec<Pair>,
    /// Contact history of each pair, `hist[k]` for `pairs[k]` (δ_max and the tangential
    /// spring seen from i; the default while the pair has no record); 32 bytes per pair.
    pub hist: Vec<ContactHistory>,
    /// Constants of each pair, `konst[k]` for `pairs[k]` (f_ce, dashpots, rolling lever: they
    /// depend only on the two particles and the parameters), set by
    /// [`PairList::set_constants`] when the list is built; 32 bytes per pair.
    pub konst: Vec<PairConst>,
    /// `fwd_start[i]..fwd_start[i+1]`: pairs whose first particle is i.
    pub fwd_start: Vec<u32>,
    /// Force of each pair with a contact record on its first particle in the last step that
    /// recorded forces [N] (zero for a new list; stale for pairs without a record).
    pub force: Vec<Vec3>,
    /// Whether `force` lacks the forces of the last step: false for a new list, after a step
    /// that kept them (every step that can end a run normally) and after loading a
    /// checkpoint that holds them; true after a step that did not (it was to be followed by
    /// another, and ended the run by an error) and after loading an older checkpoint.
    pub forces_unknown: bool,
    /// Per block: what its contacts send to later blocks (scratch, reused every step).
    pub spills: Vec<Spills>,
    /// Particles per block ([`block_size`] of the particle count).
    pub block: usize,
    /// Per block: the other blocks that hold the second particle of one of its pairs,
    /// ascending (set by [`PairList::index_targets`] when the list is built; empty before).
    pub targets: Vec<Vec<u32>>,
}

impl PairList {
    /// A list of default pairs whose first particle i has `lengths[i]` pairs (to be
    /// filled by [`PairList::fill_rows`]).
    pub fn with_row_lengths(lengths: &[u32]) -> Self {
        let n = lengths.len();
        let mut fwd_start = Vec::with_capacity(n + 1);
        fwd_start.push(0u32);
        let mut total = 0u32;
        for &len in lengths {
            total = total.checked_add(len).expect("at most 2^32 neighbour pairs");
            fwd_start.push(total);
        }
        let total = total as usize;
        let block = block_size(n);
        let spills = vec![Spills::default(); n.div_ceil(block)];
        PairList {
            pairs: vec![Pair::default(); total],
            hist: vec![ContactHistory::default(); total],
            konst: Vec::new(),
            fwd_start,
            force: vec![Vec3::ZERO; total],
            forces_unknown: false,
            spills,
            block,
            targets: Vec::new(),
        }
    }

    /// Each block in order: the slots `lo..hi` of its particles and its number of pairs.
    pub fn blocks(&self) -> Vec<(usize, usize, usize)> {
        let (n, block) = (self.particle_count(), self.block.max(1));
        (0..n)
            .step_by(block)
            .map(|lo| {
                let hi = (lo + block).min(n);
                (lo, hi, (self.fwd_start[hi] - self.fwd_start[lo]) as usize)
            })
            .collect()
    }

    /// Fill every particle's row in parallel: `fill(i, row, hist)` gets the pairs of i and
    /// their histories.
    pub fn fill_rows(&mut self, fill: impl Fn(usize, &mut [Pair], &mut [ContactHistory]) + Sync) {
        let blocks = self.blocks();
        let starts = &self.fwd_start;
        let (mut rest, mut rest_hist) = (&mut self.pairs[..], &mut self.hist[..]);
        let mut groups = Vec::with_capacity(blocks.len());
        for (lo, hi, len) in blocks {
            let (group, tail) = std::mem::take(&mut rest).split_at_mut(len);
            let (group_hist, tail_hist) = std::mem::take(&mut rest_hist).split_at_mut(len);
            (rest, rest_hist) = (tail, tail_hist);
            groups.push((lo, hi, group, group_hist));
        }
        groups.into_par_iter().for_each(|(lo, hi, group, group_hist)| {
            let base = starts[lo];
            for i in lo..hi {
                let row = (starts[i] - base) as usize..(starts[i + 1] - base) as usize;
                fill(i, &mut group[row.clone()], &mut group_hist[row]);
            }
        });
    }

    /// The pairs with a contact record and their histories, in list order (with each
    /// pair's index).
    pub fn contacts(&self) -> impl Iterator<Item = (usize, &Pair, &ContactHistory)> {
        self.pairs.iter().zip(&self.hist).enumerate().filter(|(_, (p, _))| p.active).map(|(k, (p, h))| (k, p, h))
    }

    /// Set [`PairList::konst`] for the filled pairs from the particles' radii [m], masses [kg]
    /// and inverse moments of inertia [1/(kg·m²)] (slot order) and the parameter sets by
    /// [`Pair::params`]: the scalar law's [`PairConst::of_pair`], so the pair pass has the
    /// scalar law's bits.
    pub fn set_constants(&mut self, radius: &[f64], mass: &[f64], inv_inertia: &[f64], params: &[ContactParams]) {
        self.konst = self
            .pairs
            .par_iter()
            .with_min_len(4096)
            .map(|pr| {
                let (i, j) = (pr.i as usize, pr.j as usize);
                let of = |a: &[f64]| (a[i], a[j]);
                PairConst::of_pair(&params[pr.params as usize], of(radius), of(mass), of(inv_inertia))
            })
            .collect();
    }

    /// Set [`PairList::targets`] from the filled pairs.
    pub fn index_targets(&mut self) {
        let shift = self.block.max(1).trailing_zeros();
        let bounds = self.blocks();
        let starts = &self.fwd_start;
        self.targets = bounds
            .par_iter()
            .enumerate()
            .map(|(b, &(lo, hi, _))| {
                let mut t: Vec<u32> = self.pairs[starts[lo] as usize..starts[hi] as usize]
                    .iter()
                    .map(|pr| pr.j >> shift)
                    .filter(|&c| c as usize != b)
                    .collect();
                t.sort_unstable();
                t.dedup();
                t
            })
            .collect();
    }

    /// Per block c, the first block that may send it spills: the lowest b whose
    /// [`PairList::targets`] hold c (c itself when none does), or 0 for every block before
    /// [`PairList::index_targets`].
    pub fn lowest_sources(&self) -> Vec<usize> {
        let n_blocks = self.block_count();
        if self.targets.len() != n_blocks {
            return vec![0; n_blocks];
        }
        let mut lowest: Vec<usize> = (0..n_blocks).collect();
        for (b, targets) in self.targets.iter().enumerate() {
            for &c in targets {
                lowest[c as usize] = lowest[c as usize].min(b);
            }
        }
        lowest
    }

    /// Per block, the reach of its pairs ([`reach_between`]) when no particle of block c has
    /// moved more than sqrt(`d2[c]`) [m] since the build: with the block's own d2 and the
    /// largest of its own and its [`PairList::targets`]'. With a single `d2`, or before
    /// [`PairList::index_targets`], [`reach`] of the largest d2 for every block.
    pub fn block_reach(&self, d2: &[f64]) -> Vec<f64> {
        let n_blocks = self.block_count();
        let indexed = d2.len() == n_blocks && self.targets.len() == n_blocks;
        if !indexed {
            return vec![reach(d2.iter().copied().fold(0.0, max_or_nan)); n_blocks];
        }
        (0..n_blocks)
            .map(|b| {
                let far = self.targets[b].iter().map(|&c| d2[c as usize]).fold(d2[b], max_or_nan);
                reach_between(d2[b], far)
            })
            .collect()
    }

    /// Number of particles the list was built for.
    pub fn particle_count(&self) -> usize {
        self.fwd_start.len().saturating_sub(1)
    }

    /// Number of blocks of the force reduction.
    pub fn block_count(&self) -> usize {
        self.particle_count().div_ceil(self.block.max(1))
    }

    /// Number of pairs with a contact record.
    pub fn active_count(&self) -> usize {
        self.pairs.iter().filter(|p| p.active).count()
    }

    /// Force on the first particle of pair `k` (with a contact record) in the last step [N],
    /// or `None` when the last step did not keep forces (see `forces_unknown`).
    pub fn force_on_i(&self, k: usize) -> Option<Vec3> {
        (!self.forces_unknown).then(|| self.force[k])
    }
}
