//! The particle–particle force pass: every pair of the list through the batched law
//! ([`crate::contact::batch`]), eight contacts per call.
//!
//! Each block of the list (see [`super::pairs`]) first picks its candidates (pairs with a
//! record, and pairs without one whose spheres touch; those that cannot touch yet, by their
//! gap at the list's build and the displacements since, are skipped without reading their
//! particles: [`super::pairs::reach`]), packs them eight at a time into lanes, evaluates,
//! writes back the histories, and adds each contact to its particles in pair order (or to
//! the block's spills). A pair's result depends only on its own inputs, and the sums
//! have a fixed order, so neither the packing nor the thread count changes a bit.
//!
//! The same code is compiled three times: for AVX-512 (its pick; the law as with AVX2, see
//! [`block_avx512`]), for AVX2, and portably (whatever the build target has);
//! [`PairKernel::best`] picks the widest the CPU supports at run time. All three give
//! identical results (`tests/batched_law_is_the_scalar_law.rs`).

use super::pairs::{Pair, PairList, Spill, Spills};
use crate::contact::batch::{evaluate_lanes, LawConsts, PairLanes};
use crate::contact::lanes::{L, M, V3, W};
use crate::contact::{ContactHistory, PairConst};
use crate::math::Vec3;
use std::array::from_fn;

/// Which compilation of the pair pass (and of step 7, `finish.rs`) runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PairKernel {
    /// Compiled for the build target only (runs anywhere the build runs).
    Portable,
    /// Compiled with AVX2 (x86-64).
    Avx2,
    /// The pick compiled with AVX-512F, the law with AVX2 (x86-64; see [`block_avx512`]).
    Avx512,
}

impl PairKernel {
    /// Every compilation, widest first.
    pub const ALL: [PairKernel; 3] = [PairKernel::Avx512, PairKernel::Avx2, PairKernel::Portable];

    /// The widest kernel this CPU runs.
    pub fn best() -> Self {
        PairKernel::ALL.into_iter().find(|k| k.available()).unwrap_or(PairKernel::Portable)
    }

    /// Whether this CPU can run the kernel.
    pub fn available(self) -> bool {
        match self {
            PairKernel::Portable => true,
            #[cfg(target_arch = "x86_64")]
            PairKernel::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            PairKernel::Avx512 => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512dq")
                    && std::arch::is_x86_feature_detected!("avx512vl")
                    && std::arch::is_x86_feature_detected!("avx2")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// Its name: `portable`, `avx2` or `avx512`.
    pub fn name(self) -> &'static str {
        match self {
            PairKernel::Portable => "portable",
            PairKernel::Avx2 => "avx2",
            PairKernel::Avx512 => "avx512",
        }
    }

    /// The kernel called `name` (see [`PairKernel::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        PairKernel::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// What the pair pass reads besides the list (slot order, SI units).
#[derive(Clone, Copy)]
pub struct PairInputs<'a> {
    /// Positions [m].
    pub x: &'a [Vec3],
    /// Velocities [m/s].
    pub v: &'a [Vec3],
    /// Angular velocities [rad/s].
    pub omega: &'a [Vec3],
    /// Radii [m].
    pub radius: &'a [f64],
    /// Law constants by the pair's parameter index.
    pub laws: &'a [LawConsts],
    /// Time step [s].
    pub dt: f64,
}

/// Particle count from which the world has the pair pass prefetch (see [`evaluate_pairs`]).
/// Measured side by side on one thread (`benches/ab_steps.sh`, tiled beds of 4 contacts per
/// particle): the prefetch makes the pair pass 0.92x as long at 10^5 particles, 0.89x at
/// 3·10^5 and 0.93x at 10^6, where the particle data no longer stay in the caches from one
/// step to the next, but 1.03-1.04x as long at 10^4 and on the 29 000 bed, where they do
/// and the extra instructions only cost. Since the pass reads the pairs' constants instead
/// of masses and inertias and prefetches its streams ([`prefetch_streams`]), the prefetch
/// makes the step on the 29 000 bed 0.957x and 0.966x as long (10 and 12 rounds; 0.943x
/// with the builds' order swapped, 12 rounds), and 0.919x and 0.952x with AVX2 (10 rounds
/// each, the order swapped in the second), so it starts at 2^14; 10^4 was not remeasured.
/// Since the batches run after the pick of each segment and prefetch themselves
/// ([`prefetch_pair`]), a build without it took 1.015x the step on the 29 000 bed (10
/// rounds): within the noise of that sitting, so the threshold stayed.
pub const PREFETCH_FROM: usize = 1 << 14;

/// How many candidates ahead of the batch the prefetch reads. On the Skylake-SP machine, 8,
/// 12 and 16 pairs of the list ahead of the pick measured the same at 3·10^5 particles, when
/// the pick and the batches ran in one loop (24 was 1.02x and 48 1.06x as long as 12). On the
/// AMD EPYC (Zen 3) machine, with the AVX2 pick, on the 29 000 bed (`benches/ab_steps.sh`, 14
/// rounds each): 8 made the step 0.880x as long as 16 (0.896x with the order swapped), 4
/// 0.900x, 32 1.008x, and no batch prefetch at all 0.907x (the same as 8, side by side).
pub const PREFETCH_AHEAD: usize = 8;

/// Evaluate every pair of `list` with `kernel` (which must be [`PairKernel::available`]).
/// `f` and `t` (slot order) receive each particle's sum over the contacts of its own
/// block [N, N·m]; what goes to later blocks is left in the list's spills (see
/// [`super::pairs`]). `record`: also write each contact's force into `list.force`, for the
/// probes; `list.forces_unknown` is set when it does not. Not recording saves three stores
/// per contact and the array's memory traffic: 0.95–1.005x the step time side by side on
/// the 29 000 bed (within the noise of a sitting), 0.97x at 10^6 particles.
///
/// `prefetch`: the batches also prefetch the constants and the second particle's data of
/// the candidate [`PREFETCH_AHEAD`] places ahead (worth it from [`PREFETCH_FROM`] particles
/// on); this changes no bit.
///
/// `d2`: the largest squared displacement of a particle since the list was built [m²], per
/// block of the list, or one value for all (+∞ when unknown). The pick skips, without
/// reading their particles, the pairs without a record whose [`Pair::gap_bound`] exceeds
/// their block's reach ([`PairList::block_reach`]): they cannot touch, so the exact test
/// would not take them either, and no bit changes.
#[allow(clippy::too_many_arguments)]
pub fn evaluate_pairs(
    list: &mut PairList,
    inp: &PairInputs,
    f: &mut [Vec3],
    t: &mut [Vec3],
    kernel: PairKernel,
    record: bool,
    prefetch: bool,
    d2: &[f64],
) {
    let blocks = into_blocks(list, inp, f, t, kernel, record, d2);
    let spills = crate::parallel::map_blocks(
        blocks,
        |b| b.pairs.len(),
        |mut b| {
            run_block(&mut b, inp, kernel, prefetch);
            b.spills
        },
    );
    list.spills = spills;
}

/// [`evaluate_pairs`], calling `then(k, f, t, extra, earlier)` after block k's pass with
/// the block's sums `f` and `t` (its slots only), `extra[k]`, and the spills of the blocks
/// from [`PairList::lowest_sources`]`[k]` to k − 1, in block order: all that block k
/// receives (pairs reach only later blocks, and none from before that). On the pool's
/// threads as [`crate::parallel::map_blocks_then`]: a thread calls `then` for a block of its
/// own run right after the block's pass when every block that sends to it is of that run,
/// and for the others once every pass is done. Returns what `then` returned, in block
/// order. The same bits as [`evaluate_pairs`] on any number of threads.
#[allow(clippy::too_many_arguments)]
pub fn evaluate_pairs_then<X: Send, R: Send>(
    list: &mut PairList,
    inp: &PairInputs,
    f: &mut [Vec3],
    t: &mut [Vec3],
    kernel: PairKernel,
    record: bool,
    prefetch: bool,
    d2: &[f64],
    extra: Vec<X>,
    then: impl Fn(usize, &mut [Vec3], &mut [Vec3], X, &[&Spills]) -> R + Sync,
) -> Vec<R> {
    let needs = list.lowest_sources();
    let blocks = into_blocks(list, inp, f, t, kernel, record, d2);
    assert_eq!(extra.len(), blocks.len(), "one extra per block");
    let (spills, out) = crate::parallel::map_blocks_then(
        blocks.into_iter().zip(extra).collect(),
        |(b, _)| b.pairs.len(),
        &needs,
        |_, (mut b, x)| {
            run_block(&mut b, inp, kernel, prefetch);
            let Block { f, t, spills, .. } = b;
            (spills, (f, t, x))
        },
        |k, (f, t, x), sent| {
            let earlier: Vec<&Spills> =
                sent[needs[k]..k].iter().map(|s| s.get().expect("an earlier block's pass done")).collect();
            then(k, f, t, x, &earlier)
        },
    );
    list.spills = spills;
    out
}

/// Check the inputs and cut the list and the sums into the blocks of the pass.
fn into_blocks<'a>(
    list: &'a mut PairList,
    inp: &PairInputs,
    f: &'a mut [Vec3],
    t: &'a mut [Vec3],
    kernel: PairKernel,
    record: bool,
    d2: &[f64],
) -> Vec<Block<'a>> {
    assert!(kernel.available(), "pair kernel {} is not supported by this CPU", kernel.name());
    let (n, n_blocks, size) = (list.particle_count(), list.block_count(), list.block);
    assert!(f.len() == n && t.len() == n && list.force.len() == list.pairs.len());
    // The batch reads every input at the slots the pick checked against x and radius.
    assert!([inp.x, inp.v, inp.omega].iter().all(|a| a.len() == n), "one position, velocity, ω per particle");
    assert!(inp.radius.len() == n, "one radius per particle");
    assert!(list.konst.len() == list.pairs.len(), "the list's constants are set (PairList::set_constants)");
    assert!(list.hist.len() == list.pairs.len(), "one history per pair");
    let bounds = list.blocks();
    assert!(d2.len() == 1 || d2.len() == n_blocks, "one displacement, or one per block");
    let reach = list.block_reach(d2);
    list.forces_unknown = !record;
    // Each block takes its spill lists (reused from the last pass) and gives them back.
    let mut spills = std::mem::take(&mut list.spills);
    spills.resize_with(n_blocks, Spills::default);
    let PairList { pairs, hist, konst, force, .. } = list;
    let (mut pairs, mut hist, mut konst, mut force) = (&mut pairs[..], &mut hist[..], &konst[..], &mut force[..]);
    let (mut f, mut t) = (f, t);
    let mut blocks = Vec::with_capacity(n_blocks);
    for (k, ((lo, hi, len), spills)) in bounds.into_iter().zip(spills).enumerate() {
        let (p_b, p_rest) = std::mem::take(&mut pairs).split_at_mut(len);
        let (hist_b, hist_rest) = std::mem::take(&mut hist).split_at_mut(len);
        let (konst_b, konst_rest) = konst.split_at(len);
        konst = konst_rest;
        let (force_b, force_rest) = std::mem::take(&mut force).split_at_mut(len);
        let (f_b, f_rest) = std::mem::take(&mut f).split_at_mut(hi - lo);
        let (t_b, t_rest) = std::mem::take(&mut t).split_at_mut(hi - lo);
        (pairs, hist, force, f, t) = (p_rest, hist_rest, force_rest, f_rest, t_rest);
        blocks.push(Block {
            first: lo,
            pairs: p_b,
            hist: hist_b,
            konst: konst_b,
            force: force_b,
            record,
            reach: reach[k],
            f: f_b,
            t: t_b,
            spills,
            n_blocks,
            size,
        });
    }
    blocks
}

/// One block's pass, compiled as `kernel`.
fn run_block(b: &mut Block, inp: &PairInputs, kernel: PairKernel, prefetch: bool) {
    match (kernel, prefetch) {
        // SAFETY: `into_blocks` checked that the CPU has the kernel's features.
        #[cfg(target_arch = "x86_64")]
        (PairKernel::Avx512, false) => unsafe { block_avx512::<false>(b, inp) },
        #[cfg(target_arch = "x86_64")]
        (PairKernel::Avx512, true) => unsafe { block_avx512::<true>(b, inp) },
        #[cfg(target_arch = "x86_64")]
        (PairKernel::Avx2, false) => unsafe { block_avx2::<false>(b, inp) },
        #[cfg(target_arch = "x86_64")]
        (PairKernel::Avx2, true) => unsafe { block_avx2::<true>(b, inp) },
        (_, false) => block::<false, false, false>(b, inp),
        (_, true) => block::<false, false, true>(b, inp),
    }
}

/// The law constants of a batch's eight pairs as lanes.
struct LawLanes {
    k_e: L,
    k_t: L,
    k_p: L,
    inv_k_e: L,
    k_cp: L,
    mu: L,
    mu_r: L,
}

impl LawLanes {
    /// Each constant's lanes from `lanes(the field's getter)`.
    #[inline(always)]
    fn of(lanes: impl Fn(fn(&LawConsts) -> f64) -> L) -> Self {
        LawLanes {
            k_e: lanes(|c| c.k_e),
            k_t: lanes(|c| c.k_t),
            k_p: lanes(|c| c.k_p),
            inv_k_e: lanes(|c| c.inv_k_e),
            k_cp: lanes(|c| c.k_cp),
            mu: lanes(|c| c.mu),
            mu_r: lanes(|c| c.mu_r),
        }
    }
}

/// One block's share of the pass: its pairs, their last forces, its particles' sums.
struct Block<'a> {
    /// Slot of the block's first particle.
    first: usize,
    pairs: &'a mut [Pair],
    /// The pairs' histories (`PairList::hist`).
    hist: &'a mut [ContactHistory],
    /// The pairs' constants (`PairList::konst`).
    konst: &'a [PairConst],
    force: &'a mut [Vec3],
    /// Whether to write `force`.
    record: bool,
    /// What a pair's gap bound must exceed for the pick to skip it (see [`evaluate_pairs`]).
    reach: f64,
    /// The block's particles' sums [N, N·m], written at the block's end (see [`Sums`]).
    f: &'a mut [Vec3],
    t: &'a mut [Vec3],
    /// What goes to later blocks (the list's, taken for the pass).
    spills: Spills,
    /// Blocks in the list.
    n_blocks: usize,
    /// Particles per block.
    size: usize,
}

/// The AVX-512 pair pass: the pick with AVX-512 ([`pick_avx512`], a call per segment), the
/// batch with AVX2, whose 256-bit vectors the law's lanes then fill two at a time. With the
/// whole pass compiled for AVX-512 (the law on 512-bit vectors), on the Xeon Ice Lake-SP
/// machine measured (1 thread, the 29 000 bed, the kernels alternating every 20 steps in one
/// process, 6 runs of 200 steps per kernel): the step took 1.17x the time of the AVX2 kernel's
/// (1.14–1.18); with the AVX2 pick but the whole pass still compiled for AVX-512, 1.19x (so
/// the law on 512-bit vectors is what costs); with the whole pass as the AVX2 kernel's and
/// only step 7 with AVX-512, 0.991x. As now: 0.979x the AVX2 kernel's (median of 10 runs,
/// 0.937–1.029; 2 threads 0.978x, 6 runs; the 319 000 bed 0.986x, 5 runs). The same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn block_avx512<const PREFETCH: bool>(b: &mut Block, inp: &PairInputs) {
    block::<true, true, PREFETCH>(b, inp)
}

/// [`pick`] compiled with AVX-512 ([`pick8_avx512`]), for [`block_avx512`].
/// Callers must run where AVX-512F, DQ and VL are available.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
unsafe fn pick_avx512(b: &Block, inp: &PairInputs, k0: usize, k1: usize, picked: &mut [u32], n: usize) -> usize {
    pick::<true, true>(b, inp, k0, k1, picked, n)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn block_avx2<const PREFETCH: bool>(b: &mut Block, inp: &PairInputs) {
    block::<false, true, PREFETCH>(b, inp)
}

/// How many pairs the pass picks before it evaluates the picked ones (see [`block`]).
const SEGMENT: usize = 256;

/// `HW`: the AVX-512 compilation (its pick, [`pick_avx512`]); `VEX`: the AVX2 or AVX-512
/// compilation (the AVX2 pick when not `HW`, and how the batch reads its inputs, see
/// [`each`]).
///
/// The pairs are taken [`SEGMENT`] at a time: first the segment's candidates are picked
/// (their indices appended to those left over from the last segment), then they are
/// evaluated eight at a time, and what is left (fewer than eight) waits for the next
/// segment. So the batches hold the same consecutive candidates as a pick that evaluated
/// every eighth at once, and each loop stays short.
#[inline(always)]
fn block<const HW: bool, const VEX: bool, const PREFETCH: bool>(b: &mut Block, inp: &PairInputs) {
    // This thread's sums, taken and given back (no closure: it would not get the target
    // features of `block_avx2` and `block_avx512`); no allocation once they are as long.
    // They are all zero between blocks (each block zeroes its own as it copies them out
    // below), so no pass clears them here.
    let mut store = SUMS.take();
    if store.len() < b.f.len() {
        store.resize(b.f.len(), Sums::default());
    }
    let sums = &mut store[..b.f.len()];
    b.spills.clear(b.n_blocks, b.size);
    // Fewer than W left over, at most SEGMENT picked, and room for the AVX-512 pick's
    // store of eight.
    let mut picked = [0u32; SEGMENT + 2 * W];
    let mut n = 0;
    let len = b.pairs.len();
    for k0 in (0..len).step_by(SEGMENT) {
        let k1 = (k0 + SEGMENT).min(len);
        n = match HW {
            // SAFETY: HW is set only in the AVX-512 build, which runs only where the CPU has
            // AVX-512F, DQ and VL (`PairKernel::available`).
            #[cfg(target_arch = "x86_64")]
            true => unsafe { pick_avx512(b, inp, k0, k1, &mut picked, n) },
            _ => pick::<HW, VEX>(b, inp, k0, k1, &mut picked, n),
        };
        let full = n - n % W;
        for c in (0..full).step_by(W) {
            if PREFETCH {
                for &k in picked[..full].iter().skip(c + PREFETCH_AHEAD).take(W) {
                    prefetch_pair(b, inp, k as usize);
                }
            }
            let idx: [usize; W] = from_fn(|l| picked[c + l] as usize);
            batch::<VEX>(b, inp, sums, &idx, W);
        }
        picked.copy_within(full..n, 0);
        n -= full;
    }
    if n > 0 {
        // Padding lanes repeat a real pair; they are not written back.
        let idx: [usize; W] = from_fn(|l| picked[if l < n { l } else { 0 }] as usize);
        batch::<VEX>(b, inp, sums, &idx, n);
    }
    for ((s, f), t) in sums.iter_mut().zip(&mut *b.f).zip(&mut *b.t) {
        (*f, *t) = (Vec3::new(s.f[0], s.f[1], s.f[2]), Vec3::new(s.t[0], s.t[1], s.t[2]));
        *s = Sums::default();
    }
    SUMS.set(store);
}

/// A particle's sums over the contacts of its block, force [N] and torque [N·m], each
/// padded to four numbers (32 bytes; the two in one cache line), so that adding a contact
/// takes per vector one 256-bit load, add and store in the AVX2 and AVX-512 builds instead
/// of a 128-bit and a scalar one. The block adds into these and copies them into its `f`
/// and `t` at its end. The same additions in the same order, so the same bits; the fourth
/// numbers stay zero. Measured in one process (the two write-backs alternating every 20
/// steps, AVX2, 1 thread, the 29 000 bed, 16 runs of 1 000 steps per sitting): the step
/// took 0.948x the time (0.920–0.970) in one sitting, 0.980x and 0.985x (0.935–1.005) in
/// two later ones; on 2 threads 0.959–0.992x (4 runs). Unchanged: the portable build
/// (0.984x, 1.008x; two runs) and a 319 000-particle bed (median 0.999x, 6 runs of 100 steps).
/// Zeroing each block's sums as it copies them out, instead of clearing them all before
/// the block (a 128 KiB memset, 1.4 % of a 1-thread step's samples): 0.9945x the step
/// time (median, 16 runs; AVX2, 1 thread, the 29 000 bed, alternated as above), 0.986–
/// 0.997x on the 319 000 bed (4 runs), 0.989–1.003x portably (6 runs).
#[derive(Clone, Copy, Default)]
#[repr(C, align(64))]
struct Sums {
    f: [f64; 4],
    t: [f64; 4],
}

impl Sums {
    /// Add force `f` and torque `t`, lane by lane.
    #[inline(always)]
    fn add(&mut self, f: Vec3, t: Vec3) {
        let (f, t) = ([f.x, f.y, f.z, 0.0], [t.x, t.y, t.z, 0.0]);
        for c in 0..4 {
            self.f[c] += f[c];
            self.t[c] += t[c];
        }
    }
}

thread_local! {
    /// The [`Sums`] of the block the thread is running (kept between blocks and steps, all
    /// zero between blocks).
    static SUMS: std::cell::RefCell<Vec<Sums>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Append to `picked[n..]` the block's candidates among pairs `k0..k1` (pairs with a record,
/// and pairs without one whose spheres touch: the law's creation rule; the others are
/// untouched and skipped) and return the new count. `picked` must have room for
/// `k1 − k0 + 8` more. `HW`: by [`pick8_avx512`]; else `VEX`: by [`pick8_avx2`]; else
/// pair by pair.
#[inline(always)]
fn pick<const HW: bool, const VEX: bool>(
    b: &Block,
    inp: &PairInputs,
    k0: usize,
    k1: usize,
    picked: &mut [u32],
    mut n: usize,
) -> usize {
    assert!(n + (k1 - k0) + W <= picked.len() && k1 <= b.pairs.len() && k1 <= u32::MAX as usize);
    let x = inp.x;
    let mut k = k0;
    #[cfg(target_arch = "x86_64")]
    if HW || VEX {
        // Eight pairs at a time (the same test, lane by lane); the scalar loop below
        // picks the last (k1 − k0) % 8.
        while k + W <= k1 {
            prefetch_streams(b, k);
            // SAFETY: HW is set only in the AVX-512 build, VEX only in the AVX2 and AVX-512
            // builds; k + 8 <= len, and picked has room for eight more (asserted above).
            n = unsafe {
                if HW {
                    pick8_avx512(b.pairs, k, x, inp.radius, b.reach, picked, n)
                } else {
                    pick8_avx2(b.pairs, k, x, inp.radius, b.reach, picked, n)
                }
            };
            k += W;
        }
    }
    for k in k..k1 {
        let pr = &b.pairs[k];
        if !pr.active && pr.gap_bound as f64 > b.reach {
            continue; // cannot touch (see `pairs::reach`)
        }
        picked[n] = k as u32;
        // `|`, not `||`: the distance of a pair with a record too, without a branch.
        let pick = pr.active | touches(pr, x, inp.radius);
        n += usize::from(pick); // branch-free
    }
    n
}

/// The law's creation rule for a pair without a record: its spheres touch,
/// `!(|x_i − x_j|² > (r_i + r_j)²)` (so NaN touches), the distance squared as
/// ((dx·dx + dy·dy) + dz·dz). Panics when a slot is out of `x` or `radius`.
#[inline(always)]
fn touches(pr: &Pair, x: &[Vec3], radius: &[f64]) -> bool {
    let (i, j) = (pr.i as usize, pr.j as usize);
    let sum = radius[i] + radius[j];
    let d2 = x[i].distance_squared(x[j]);
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // exactly the law's test, NaN included
    let touch = !(d2 > sum * sum);
    touch
}

/// The vector picks' test of the lanes set in `near` (pairs `chunk[l]` without a record
/// whose gap bound is within the reach), one by one by [`touches`]: the touching lanes' bits.
#[inline(always)]
fn touching_lanes(chunk: &[Pair; W], mut near: u8, x: &[Vec3], radius: &[f64]) -> u8 {
    let mut touching = 0;
    while near != 0 {
        let l = near.trailing_zeros() as usize; // below 8: near is a non-zero u8
        near &= near - 1;
        touching |= u8::from(touches(&chunk[l % W], x, radius)) << l; // `% W`: no bounds check
    }
    touching
}

/// The pick of pairs `k0..k0 + 8` by AVX-512: appends the picked pair indices, in order,
/// to `picked[n..]` and returns the new count. The same operations as the scalar pick (the
/// distance squared as ((dx·dx + dy·dy) + dz·dz), no fused multiply-add, and "not
/// greater", so NaN picks), so the same pairs. When every pair of the eight either has a
/// record or a gap bound above `reach` (see [`evaluate_pairs`]), the pick is the records
/// and the particles are not read. Panics, as the scalar pick's indexing does, when a slot
/// is out of `x` or `radius`.
///
/// The eight records are read as two 512-bit vectors, and the pairs that need the distance
/// (no record, gap bound within the reach) are tested one by one with the scalar pick's
/// operations. On the 29 000 bed a third of the chunks have such a pair, 1.2 on average;
/// testing those alone instead of all eight by vectors (a 256-bit row and a transpose per
/// position, radii by scalar loads) made the step 0.962x and 0.969x as long side by side
/// (`benches/ab_steps.sh`, 12 rounds each way; normalised by step 7: 0.949x), the same bits.
/// No AVX-512 gather instruction: on the Skylake-SP machine measured, the pair pass without
/// the gathers of the pick and of the batch's particle data ([`batch`]) took 0.75x the time
/// (10 rounds), the same bits.
///
/// It has no `#[target_feature]` of its own (Rust refuses `#[inline(always)]` with one) so
/// that it is inlined into [`pick_avx512`], whose AVX-512 its intrinsics then use: as a
/// call of its own (`#[inline]` and the feature) it took 14.6 % of the step's samples, with
/// a frame of six saved registers per eight pairs; inlined, the pair pass took 0.972x
/// the time (`benches/ab_steps.sh`, 16 rounds on the 29 000 bed), the same bits.
/// Callers must run where AVX-512F is available: only `pick::<true, ..>` calls it.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn pick8_avx512(
    pairs: &[Pair],
    k0: usize,
    x: &[Vec3],
    radius: &[f64],
    reach: f64,
    picked: &mut [u32],
    n: usize,
) -> usize {
    use std::arch::x86_64::*;
    assert!(n + W <= picked.len());
    let chunk: &[Pair; W] = pairs[k0..k0 + W].try_into().expect("eight pairs"); // panics past the list
                                                                                // The eight records (16 bytes each, repr(C)) in two 512-bit loads: qword 2l is pair l's
                                                                                // (i, j) word, i in the low half, and qword 2l + 1 its (gap_bound, params, active, pad).
    let at = chunk.as_ptr() as *const __m512i;
    let (lo, hi) = (_mm512_loadu_si512(at as *const _), _mm512_loadu_si512(at.add(1) as *const _));
    let ij = _mm512_permutex2var_epi64(lo, _mm512_set_epi64(14, 12, 10, 8, 6, 4, 2, 0), hi);
    let meta = _mm512_permutex2var_epi64(lo, _mm512_set_epi64(15, 13, 11, 9, 7, 5, 3, 1), hi);
    let (i, j) = (_mm512_and_si512(ij, _mm512_set1_epi64(0xffff_ffff)), _mm512_srli_epi64::<32>(ij));
    // The loads below read x[i], x[j], radius[i], radius[j]: every slot must be in both.
    let len = _mm512_set1_epi64(x.len().min(radius.len()) as i64);
    let outside = _mm512_cmpge_epu64_mask(i, len) | _mm512_cmpge_epu64_mask(j, len);
    assert!(outside == 0, "pairs {k0}..{}: a slot is out of the {} particles", k0 + W, x.len().min(radius.len()));
    // gap_bound (low 32 bits), params and active (byte ACTIVE_BYTE) in one 64-bit word.
    let active = _mm512_test_epi64_mask(meta, _mm512_set1_epi64(0xff << (8 * ACTIVE_BYTE)));
    let gap = _mm512_cvtps_pd(_mm256_castsi256_ps(_mm512_cvtepi64_epi32(meta)));
    let far = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(gap, _mm512_set1_pd(reach));
    // The pair indices as 32-bit lanes (the caller keeps them below 2^32).
    let ks = _mm256_add_epi32(_mm256_set1_epi32(k0 as i32), _mm256_set_epi32(7, 6, 5, 4, 3, 2, 1, 0));
    let out = picked.as_mut_ptr().add(n) as *mut __m256i;
    if active | far == 0xff {
        // No pair needs the distance: the pick is the records.
        _mm256_storeu_si256(out, _mm256_maskz_compress_epi32(active, ks));
        return n + active.count_ones() as usize;
    }
    // The others (about one pair in eight, in a third of the chunks on the 29 000 bed) by
    // the scalar test of `pick`, pair by pair.
    let pick = active | touching_lanes(chunk, !(active | far), x, radius);
    _mm256_storeu_si256(out, _mm256_maskz_compress_epi32(pick, ks));
    n + pick.count_ones() as usize
}

/// [`pick8_avx512`] with AVX2: the same picks by the same operations. The eight records are
/// read as four 256-bit vectors; their gap bounds and the words holding `active` are
/// shuffled into lane order (the gap bounds widened to `f64` and compared with the reach),
/// the pairs that need the distance are tested one by one with the scalar pick's
/// operations, and the picked indices are written by one store, their order taken from
/// [`COMPRESS`] (AVX2 has no compress instruction). A slot out of `x` or `radius` panics
/// at the indexing of a pair that needs the distance, or in the batch.
///
/// Against the scalar pick (which branches on each pair and computes the distance of every
/// pair with a record too), on the AMD EPYC (Zen 3) machine measured: the step 0.901x as
/// long (`benches/ab_steps.sh`, 16 rounds on the 29 000 bed; normalised by step 7: 0.936x),
/// 0.957x with the builds' order swapped (0.929x), the same bits.
/// Callers must run where AVX2 is available.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn pick8_avx2(
    pairs: &[Pair],
    k0: usize,
    x: &[Vec3],
    radius: &[f64],
    reach: f64,
    picked: &mut [u32],
    n: usize,
) -> usize {
    use std::arch::x86_64::*;
    assert!(n + W <= picked.len());
    let chunk: &[Pair; W] = pairs[k0..k0 + W].try_into().expect("eight pairs"); // panics past the list
                                                                                // Vector m holds the records of pairs 2m and 2m + 1 as eight 32-bit words: per 128-bit
                                                                                // half [i j gap_bound meta] (meta: params, active, pad).
    let at = chunk.as_ptr() as *const __m256i;
    let r0 = _mm256_castsi256_ps(_mm256_loadu_si256(at));
    let r1 = _mm256_castsi256_ps(_mm256_loadu_si256(at.add(1)));
    let r2 = _mm256_castsi256_ps(_mm256_loadu_si256(at.add(2)));
    let r3 = _mm256_castsi256_ps(_mm256_loadu_si256(at.add(3)));
    // [g0 w0 g2 w2 | g1 w1 g3 w3] (g: gap bound, w: meta) and the same of pairs 4 to 7; then
    // [g0 g2 g4 g6 | g1 g3 g5 g7] and the metas alike, then both in pair order.
    let gw0 = _mm256_shuffle_ps::<0b11_10_11_10>(r0, r1);
    let gw1 = _mm256_shuffle_ps::<0b11_10_11_10>(r2, r3);
    let order = _mm256_set_epi32(7, 3, 6, 2, 5, 1, 4, 0);
    let gap = _mm256_permutevar8x32_ps(_mm256_shuffle_ps::<0b10_00_10_00>(gw0, gw1), order);
    let meta = _mm256_permutevar8x32_ps(_mm256_shuffle_ps::<0b11_01_11_01>(gw0, gw1), order);
    // `active` is byte ACTIVE_BYTE − 4 of the meta word, 0 or 1: its bit 0 to the sign.
    let active = _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_slli_epi32::<{ 31 - 8 * (ACTIVE_BYTE as i32 - 4) }>(
        _mm256_castps_si256(meta),
    ))) as u8;
    let r = _mm256_set1_pd(reach);
    let far_lo = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(_mm256_cvtps_pd(_mm256_castps256_ps128(gap)), r));
    let far_hi = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(_mm256_cvtps_pd(_mm256_extractf128_ps::<1>(gap)), r));
    let far = (far_lo | far_hi << 4) as u8;
    let pick = active | touching_lanes(chunk, !(active | far), x, radius);
    let lanes = _mm256_cvtepu8_epi32(_mm_loadl_epi64(COMPRESS.as_ptr().add(pick as usize) as *const __m128i));
    let out = picked.as_mut_ptr().add(n) as *mut __m256i;
    _mm256_storeu_si256(out, _mm256_add_epi32(_mm256_set1_epi32(k0 as i32), lanes));
    n + pick.count_ones() as usize
}

/// For each mask of eight lanes, the positions of its set bits in ascending order (then
/// zeros): the AVX2 pick's compress.
#[cfg(target_arch = "x86_64")]
static COMPRESS: [[u8; 8]; 256] = {
    let mut table = [[0u8; 8]; 256];
    let mut mask = 0;
    while mask < 256 {
        let (mut l, mut n) = (0, 0);
        while l < 8 {
            if mask >> l & 1 == 1 {
                table[mask][n] = l as u8;
                n += 1;
            }
            l += 1;
        }
        mask += 1;
    }
    table
};

const _: () = assert!(
    std::mem::size_of::<Pair>() == 16 && std::mem::offset_of!(Pair, i) == 0 && std::mem::offset_of!(Pair, j) == 4,
    "the AVX-512 pick reads eight pairs as 128 bytes, (i, j) as the first word of each"
);
/// A record of four `f64` (32 bytes, `repr(C)`, in the order of [`Row4::numbers`]) that
/// [`rows4`] reads as one row: a pair's constants and its history.
trait Row4 {
    /// The four numbers, in memory order.
    fn numbers(&self) -> [f64; 4];
}
impl Row4 for PairConst {
    #[inline(always)]
    fn numbers(&self) -> [f64; 4] {
        [self.f_ce, self.c_n, self.c_t, self.lever]
    }
}
impl Row4 for ContactHistory {
    #[inline(always)]
    fn numbers(&self) -> [f64; 4] {
        [self.delta_max, self.spring.x, self.spring.y, self.spring.z]
    }
}

/// The four numbers of each `a[s[l]]` as four lanes: by [`rows4_avx2`] in the AVX2 and
/// AVX-512 builds (`VEX`), else by field reads.
/// Callers must set `VEX` only where AVX2 is available, and have `s[l] < a.len()` for
/// every lane.
#[inline(always)]
unsafe fn rows4<const VEX: bool, T: Row4>(a: &[T], s: &[usize; W]) -> [L; 4] {
    #[cfg(target_arch = "x86_64")]
    if VEX {
        return rows4_avx2(a, s);
    }
    let rows: [[f64; 4]; W] = from_fn(|l| a[s[l]].numbers());
    from_fn(|c| L(from_fn(|l| rows[l][c])))
}
const _: () = assert!(std::mem::size_of::<PairConst>() == 32 && std::mem::align_of::<PairConst>() == 8);
const _: () = assert!(std::mem::size_of::<ContactHistory>() == 32 && std::mem::offset_of!(ContactHistory, spring) == 8);
/// Byte of `active` in the 64-bit word that starts at `gap_bound` (read by the AVX-512 pick).
const ACTIVE_BYTE: usize = std::mem::offset_of!(Pair, active) - std::mem::offset_of!(Pair, gap_bound);
const _: () = assert!(ACTIVE_BYTE >= 4 && ACTIVE_BYTE < 8, "gap_bound and active in one 64-bit word");
const _: () = assert!(
    std::mem::offset_of!(Pair, gap_bound) == 8 && std::mem::offset_of!(Pair, pad) == 15,
    "the second word is gap_bound, params, active and pad: no padding in it"
);

/// `*at(l)` for each lane. With `VEX` (code compiled for AVX2 or AVX-512) by plain
/// scalar loads in `asm!`, two lanes per `vmovsd` + `vmovhpd`: the compiler cannot merge
/// these into a gather instruction, as it otherwise does with eight loads that fill one
/// vector, and the gathers were slower on the Skylake-SP machine measured (see
/// [`pick8_avx512`]). The portable build has no gather instruction: plain reads.
#[inline(always)]
fn each<'a, const VEX: bool>(at: impl Fn(usize) -> &'a f64) -> [f64; W] {
    #[cfg(target_arch = "x86_64")]
    if VEX {
        use std::arch::x86_64::__m128d;
        let two = |l: usize| {
            let v: __m128d;
            // SAFETY: reads the 8 bytes behind each of two references and nothing else;
            // VEX is set only in the AVX2 and AVX-512 compilations, which run only where
            // the CPU has them (`PairKernel::available`).
            unsafe {
                std::arch::asm!(
                    "vmovsd {v}, qword ptr [{p}]",
                    "vmovhpd {v}, {v}, qword ptr [{q}]",
                    p = in(reg) at(l),
                    q = in(reg) at(l + 1),
                    v = out(xmm_reg) v,
                    options(pure, readonly, nostack, preserves_flags)
                );
            }
            v
        };
        // SAFETY: four pairs of f64 are eight f64, in lane order.
        return unsafe { std::mem::transmute::<[__m128d; 4], [f64; W]>([two(0), two(2), two(4), two(6)]) };
    }
    from_fn(|l| *at(l))
}

/// The lanes of `a[s[l]]`: for each slot one 256-bit load (its x, y, z and the next
/// vector's x, unused), transposed four at a time ([`four_rows_avx2`]), instead of 24
/// scalar loads into lanes ([`each`]); used for x, v and ω in the AVX2 and AVX-512 batch. With
/// `PAIR_KERNEL=avx2` on the Skylake-SP machine measured, the step took 0.944x the time
/// (`benches/ab_steps.sh`, 10 rounds on the 29 000 bed; 0.927x with the order swapped), the
/// same bits; callgrind counts 10.9 % fewer instructions per step.
/// Callers must run where AVX2 is available, with `s[l] + 1 < a.len()` for every lane.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn rows3_avx2(a: &[Vec3], s: &[usize; W]) -> V3 {
    use std::arch::x86_64::__m256d;
    let ([x0, y0, z0, _], [x1, y1, z1, _]) = (four_rows_avx2(a, s, 0), four_rows_avx2(a, s, 4));
    let lanes = |lo: __m256d, hi: __m256d| L(std::mem::transmute::<[__m256d; 2], [f64; W]>([lo, hi]));
    V3 { x: lanes(x0, x1), y: lanes(y0, y1), z: lanes(z0, z1) }
}

/// The first four numbers of `a[s[h]]` to `a[s[h + 3]]` as four vectors (number k of the four
/// elements in vector k): four 256-bit rows, 4 unpacks and 4 lane permutes (no closures: they
/// would not get the caller's target features). For `Vec3` the fourth is the next vector's
/// x and unused. Callers must have 32 readable bytes at each `a[s[l]]`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn four_rows_avx2<T>(a: &[T], s: &[usize; W], h: usize) -> [std::arch::x86_64::__m256d; 4] {
    use std::arch::x86_64::*;
    let at = |l: usize| a.as_ptr().add(s[l]) as *const f64;
    let (r0, r1) = (_mm256_loadu_pd(at(h)), _mm256_loadu_pd(at(h + 1)));
    let (r2, r3) = (_mm256_loadu_pd(at(h + 2)), _mm256_loadu_pd(at(h + 3)));
    // [a0 a1 c0 c1], [b0 b1 d0 d1] of the first two rows (a, b, c, d: the four numbers); the
    // same of the next two.
    let (ac01, bd01) = (_mm256_unpacklo_pd(r0, r1), _mm256_unpackhi_pd(r0, r1));
    let (ac23, bd23) = (_mm256_unpacklo_pd(r2, r3), _mm256_unpackhi_pd(r2, r3));
    [
        _mm256_permute2f128_pd::<0x20>(ac01, ac23),
        _mm256_permute2f128_pd::<0x20>(bd01, bd23),
        _mm256_permute2f128_pd::<0x31>(ac01, ac23),
        _mm256_permute2f128_pd::<0x31>(bd01, bd23),
    ]
}

/// The four `f64` of each `a[s[l]]` (a record of 32 bytes), as four lanes: one 256-bit load
/// per record, transposed four at a time ([`four_rows_avx2`]). Reads the pairs' constants
/// (a [`PairConst`], `repr(C)`: f_ce, c_n, c_t, lever) and their histories (a
/// [`ContactHistory`], `repr(C)`: δ_max, spring x, y, z).
/// Callers must run where AVX2 is available, with `s[l] < a.len()` for every lane.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn rows4_avx2<T: Row4>(a: &[T], s: &[usize; W]) -> [L; 4] {
    use std::arch::x86_64::__m256d;
    let ([f0, n0, t0, l0], [f1, n1, t1, l1]) = (four_rows_avx2(a, s, 0), four_rows_avx2(a, s, 4));
    let lanes = |lo: __m256d, hi: __m256d| L(std::mem::transmute::<[__m256d; 2], [f64; W]>([lo, hi]));
    [lanes(f0, f1), lanes(n0, n1), lanes(t0, t1), lanes(l0, l1)]
}

/// How many pairs ahead of the vector picks (AVX-512 and AVX2) [`prefetch_streams`] asks
/// for the pair records and the pairs' constants.
const STREAM_AHEAD: (usize, usize) = (48, 24);

/// Ask for the cache lines of the pair records (16 B each) and the pairs' constants (32 B)
/// of eight pairs [`STREAM_AHEAD`] places ahead of pair `k0` (a hint: it reads nothing and
/// changes nothing). Both arrays are read in order, so the hardware prefetchers should
/// fetch them, yet the pass stalled on their loads: on the 29 000 bed, with the AVX-512
/// pick, the step took 0.944x and 0.949x the time with this hint (`benches/ab_steps.sh`, 10
/// and 12 rounds; 0.961x with the builds' order swapped), and 0.982x when only the
/// constants were asked for; 96 and 48 places ahead measured the same as 48 and 24.
#[inline(always)]
fn prefetch_streams(b: &Block, k0: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let (pairs, konst) = (
            b.pairs.as_ptr().wrapping_add(k0 + STREAM_AHEAD.0) as *const i8,
            b.konst.as_ptr().wrapping_add(k0 + STREAM_AHEAD.1) as *const i8,
        );
        // SAFETY: a prefetch never faults and never reads into the program; the addresses
        // are formed without dereferencing (wrapping_add).
        for line in 0..W * std::mem::size_of::<Pair>() / 64 {
            unsafe { _mm_prefetch::<_MM_HINT_T0>(pairs.wrapping_add(64 * line)) };
        }
        for line in 0..W * std::mem::size_of::<PairConst>() / 64 {
            unsafe { _mm_prefetch::<_MM_HINT_T0>(konst.wrapping_add(64 * line)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (b, k0);
}

/// Ask for the cache lines that the batch reads of pair `k` of the block and not of its
/// first particle: the pair's constants and the second particle's position, velocity, ω and
/// radius (a hint: it reads nothing and changes nothing).
#[inline(always)]
fn prefetch_pair(b: &Block, inp: &PairInputs, k: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let line = |p: *const i8| {
            // SAFETY: a prefetch never faults and never reads into the program; the
            // address is formed without dereferencing (wrapping_add).
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p) }
        };
        let j = b.pairs.get(k).map_or(0, |pr| pr.j as usize);
        line(b.konst.as_ptr().wrapping_add(k) as *const i8);
        line(inp.x.as_ptr().wrapping_add(j) as *const i8);
        line(inp.v.as_ptr().wrapping_add(j) as *const i8);
        line(inp.omega.as_ptr().wrapping_add(j) as *const i8);
        line(inp.radius.as_ptr().wrapping_add(j) as *const i8);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (b, inp, k);
}

/// Gather the pairs `idx` into lanes, evaluate, and write back the first `n` lanes: their
/// histories, and their forces and torques into the block's `sums` or its spills.
#[inline(always)]
fn batch<const VEX: bool>(b: &mut Block, inp: &PairInputs, sums: &mut [Sums], idx: &[usize; W], n: usize) {
    debug_assert!(idx.iter().all(|&k| k < b.pairs.len()));
    // SAFETY: every index is one of the block's pairs: `pick` appends only k < k1 <= the
    // block's pair count (asserted there), and `block` passes only what `pick` appended.
    let pr: [&Pair; W] = from_fn(|l| unsafe { b.pairs.get_unchecked(idx[l]) });
    let (i, j): ([usize; W], [usize; W]) = (from_fn(|l| pr[l].i as usize), from_fn(|l| pr[l].j as usize));
    // One parameter set for the whole batch (one material) is the common case: broadcast.
    let params0 = pr[0].params;
    let uniform = pr.iter().all(|p| p.params == params0);
    let law = if uniform {
        let c = &inp.laws[params0 as usize];
        LawLanes::of(|get| L::splat(get(c)))
    } else {
        let law: [&LawConsts; W] = from_fn(|l| &inp.laws[pr[l].params as usize]);
        LawLanes::of(|get| L(from_fn(|l| get(law[l]))))
    };
    let of = |a: &[Vec3], s: &[usize; W]| V3 {
        x: L(each::<VEX>(|l| &a[s[l]].x)),
        y: L(each::<VEX>(|l| &a[s[l]].y)),
        z: L(each::<VEX>(|l| &a[s[l]].z)),
    };
    let of1 = |a: &[f64], s: &[usize; W]| L(each::<VEX>(|l| &a[s[l]]));
    let (r_i, r_j) = (of1(inp.radius, &i), of1(inp.radius, &j));
    // The pairs' constants and histories: one 256-bit row per pair in the AVX-512 and AVX2
    // builds (`rows4`), not a gather instruction per number, which the compiler makes of
    // field reads.
    debug_assert_eq!((b.konst.len(), b.hist.len()), (b.pairs.len(), b.pairs.len()));
    // SAFETY: VEX is set only in the AVX2 and AVX-512 builds. Every index is
    // below the block's pair count (as for `pr` above: `pick` appends no other), which is the
    // length of `konst` and of `hist`: `evaluate_pairs` checks that the list's arrays are as
    // long and cuts them into blocks alike.
    let [f_ce, c_n, c_t, lever] = unsafe { rows4::<VEX, _>(b.konst, idx) };
    let [delta_max, spring_x, spring_y, spring_z] = unsafe { rows4::<VEX, _>(b.hist, idx) };
    // x, v and ω: one 256-bit load per vector in the AVX-512 and AVX2 builds when every slot
    // is below the last (the rows also read the next vector's x). Not through the closure
    // `of`: a closure does not get `block_avx512`'s (`block_avx2`'s) target features, and
    // would call each intrinsic out of line.
    let by_scalars =
        || ([of(inp.x, &i), of(inp.x, &j)], [of(inp.v, &i), of(inp.v, &j)], [of(inp.omega, &i), of(inp.omega, &j)]);
    #[cfg(target_arch = "x86_64")]
    let ([xi, xj], [vi, vj], [wi, wj]) = {
        let n_particles = inp.x.len(); // also that of v and ω (`evaluate_pairs` checks)
        let fits = VEX && i.iter().chain(&j).all(|&s| s + 1 < n_particles);
        // Direct calls, not through a closure: a closure that the compiler does not inline
        // (as it did not once `batch` grew) lacks the target features and calls each
        // intrinsic out of line (the step took 3x as long).
        if fits {
            // SAFETY: VEX is set only in the AVX2 and AVX-512 builds; the slots as above.
            unsafe {
                (
                    [rows3_avx2(inp.x, &i), rows3_avx2(inp.x, &j)],
                    [rows3_avx2(inp.v, &i), rows3_avx2(inp.v, &j)],
                    [rows3_avx2(inp.omega, &i), rows3_avx2(inp.omega, &j)],
                )
            }
        } else {
            by_scalars()
        }
    };
    #[cfg(not(target_arch = "x86_64"))]
    let ([xi, xj], [vi, vj], [wi, wj]) = by_scalars();
    let lanes = PairLanes {
        xi,
        xj,
        vi,
        vj,
        wi,
        wj,
        spring: V3 { x: spring_x, y: spring_y, z: spring_z },
        ri: r_i,
        rj: r_j,
        k_p: law.k_p,
        k_e: law.k_e,
        inv_k_e: law.inv_k_e,
        k_cp: law.k_cp,
        k_t: law.k_t,
        mu: law.mu,
        mu_r: law.mu_r,
        f_ce,
        c_n,
        c_t,
        lever,
        delta_max,
        active: M::from_bools(from_fn(|l| pr[l].active)),
    };
    let r = evaluate_lanes(&lanes, inp.dt);
    let get = |v: &V3, l: usize| Vec3::new(v.x.0[l], v.y.0[l], v.z.0[l]);
    // Write back and sum in pair order (lanes hold ascending pairs).
    let active = r.active.bits();
    for (l, &k) in idx.iter().enumerate().take(n) {
        debug_assert!(r.touching.lane(l));
        // SAFETY: k is one of the block's pairs, below the length of `pairs` and of `hist`
        // (as for `pr` and the rows above). Without the two bounds checks the step took
        // about 0.98x the time (AVX2, 1 thread, both versions in one process).
        let pr = unsafe { b.pairs.get_unchecked_mut(k) };
        pr.active = (active >> l) & 1 != 0;
        *unsafe { b.hist.get_unchecked_mut(k) } =
            ContactHistory { delta_max: r.delta_max.0[l], spring: get(&r.spring, l) };
        let (f, t_i, t_j) = (get(&r.force_i, l), get(&r.torque_i, l), get(&r.torque_j, l));
        if b.record {
            b.force[k] = f;
        }
        let (i, j) = (pr.i as usize - b.first, pr.j as usize - b.first);
        sums[i].add(f, t_i);
        if let Some(s) = sums.get_mut(j) {
            s.add(-f, t_j);
        } else {
            b.spills.push(Spill { slot: pr.j, f: -f, t: t_j });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{seeded_rng, uniform};
    use crate::materials::ContactParams;

    /// 600 particles of radius 0.45–0.55 mm on a jittered lattice of 0.95 mm, so that
    /// most neighbours touch; every pair within 0.1 mm of touching listed; random
    /// velocities; the paper's law (with an arbitrary damping ratio).
    /// The particle arrays of [`bed`], slot order.
    struct Columns {
        x: Vec<Vec3>,
        v: Vec<Vec3>,
        omega: Vec<Vec3>,
        radius: Vec<f64>,
        mass: Vec<f64>,
        inv_inertia: Vec<f64>,
    }

    impl Columns {
        /// The pass's inputs over these arrays with the law table `laws`, Δt = 0.1 µs.
        fn inputs<'a>(&'a self, laws: &'a [LawConsts]) -> PairInputs<'a> {
            PairInputs { x: &self.x, v: &self.v, omega: &self.omega, radius: &self.radius, laws, dt: 1e-7 }
        }
    }

    /// What two passes over a copy of `list0` leave: the list, the forces and the torques.
    /// Twice: contacts are created in the first pass and carried in the second.
    fn two_passes(
        list0: &PairList,
        inp: &PairInputs,
        kernel: PairKernel,
        record: bool,
        prefetch: bool,
        d2: &[f64],
    ) -> (PairList, Vec<Vec3>, Vec<Vec3>) {
        let n = inp.x.len();
        let mut list = list0.clone();
        let (mut f, mut t) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n]);
        for _ in 0..2 {
            evaluate_pairs(&mut list, inp, &mut f, &mut t, kernel, record, prefetch, d2);
        }
        (list, f, t)
    }

    /// The bits of every component.
    fn bits(v: &[Vec3]) -> Vec<u64> {
        v.iter().flat_map(|a| a.to_array().map(f64::to_bits)).collect()
    }

    /// Two results of [`two_passes`] with recorded forces are the same bits: histories,
    /// pair forces, sums and spills.
    fn assert_same_pass(
        a: &(PairList, Vec<Vec3>, Vec<Vec3>),
        b: &(PairList, Vec<Vec3>, Vec<Vec3>),
        kernel: PairKernel,
    ) {
        assert_eq!((&a.0.pairs, &a.0.hist), (&b.0.pairs, &b.0.hist), "{kernel:?}: records and histories");
        assert_eq!(bits(&a.0.force), bits(&b.0.force), "{kernel:?}: pair forces");
        assert_eq!((bits(&a.1), bits(&a.2)), (bits(&b.1), bits(&b.2)), "{kernel:?}: sums");
        for (sa, sb) in a.0.spills.iter().zip(&b.0.spills) {
            assert_eq!(sa, sb, "{kernel:?}: spills");
        }
    }

    fn bed() -> (Columns, PairList, LawConsts) {
        let mut rng = seeded_rng(11);
        let mut u = |s: f64| (2.0 * uniform(&mut rng) - 1.0) * s;
        let mut kin = Vec::new();
        let mut props = Vec::new();
        for a in 0..600 {
            let at = Vec3::new((a % 10) as f64, (a / 10 % 10) as f64, (a / 100) as f64) * 0.95e-3;
            let x = at + Vec3::new(u(5e-5), u(5e-5), u(5e-5));
            kin.push([x, Vec3::new(u(0.1), u(0.1), u(0.1)), Vec3::new(u(100.0), u(100.0), u(100.0))]);
            let r = 0.5e-3 + u(0.05e-3);
            let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
            props.push([r, m, 1.0 / (0.4 * m * r * r)]);
        }
        let near = |i: usize, j: usize| {
            let gap = kin[i][0].distance(kin[j][0]) - props[i][0] - props[j][0];
            gap < 1e-4
        };
        let n = kin.len();
        let rows: Vec<u32> = (0..n).map(|i| (i + 1..n).filter(|&j| near(i, j)).count() as u32).collect();
        let mut list = PairList::with_row_lengths(&rows);
        list.fill_rows(|i, row, _| {
            for (pr, j) in row.iter_mut().zip((i + 1..n).filter(|&j| near(i, j))) {
                *pr = Pair { i: i as u32, j: j as u32, ..Pair::default() };
            }
        });
        let params = ContactParams {
            k_p: 1e5,
            k_e: 1e6,
            k_cp: 1e4,
            f_ce_per_r: 1.5 * std::f64::consts::PI * 2.0,
            k_t: 8e5,
            mu: 0.15,
            mu_r: 0.01,
            beta: 0.2,
            tensile: true,
        };
        let col = |c: usize| kin.iter().map(|k| k[c]).collect::<Vec<_>>();
        let prop = |c: usize| props.iter().map(|p| p[c]).collect::<Vec<_>>();
        let columns =
            Columns { x: col(0), v: col(1), omega: col(2), radius: prop(0), mass: prop(1), inv_inertia: prop(2) };
        list.set_constants(&columns.radius, &columns.mass, &columns.inv_inertia, &[params]);
        (columns, list, LawConsts::new(&params).expect("tensile"))
    }

    #[test]
    fn neither_the_prefetch_nor_unrecorded_forces_change_a_bit() {
        let (columns, list0, law) = bed();
        let laws = [law];
        let inp = columns.inputs(&laws);
        assert!(list0.block_count() > 1 && list0.pairs.len() > 1500, "{} pairs", list0.pairs.len());
        for kernel in PairKernel::ALL.into_iter().filter(|k| k.available()) {
            let run =
                |prefetch: bool, record: bool| two_passes(&list0, &inp, kernel, record, prefetch, &[f64::INFINITY]);
            let (a, b, unrecorded) = (run(false, true), run(true, true), run(false, false));
            let active = a.0.active_count();
            assert!(active > 500 && a.1.iter().any(|f| *f != Vec3::ZERO), "{active} contacts");
            assert!(a.0.spills.iter().any(|s| !s.is_empty()), "some contacts reach a later block");
            assert_same_pass(&a, &b, kernel);
            // Without recording: the same histories and sums, no pair force written.
            let c = unrecorded;
            assert_eq!((&a.0.pairs, &a.0.hist), (&c.0.pairs, &c.0.hist), "{kernel:?}: records and histories");
            assert_eq!((bits(&a.1), bits(&a.2)), (bits(&c.1), bits(&c.2)), "{kernel:?}: sums");
            assert!(!a.0.forces_unknown && c.0.forces_unknown);
            assert!(
                c.0.force.iter().all(|f| *f == Vec3::ZERO) && (0..c.0.pairs.len()).all(|k| c.0.force_on_i(k).is_none())
            );
        }
    }

    /// Set every pair's gap bound from the present positions (the list's build).
    fn set_gap_bounds(list: &mut PairList, c: &Columns) {
        for pr in &mut list.pairs {
            let (i, j) = (pr.i as usize, pr.j as usize);
            pr.gap_bound = crate::neighbor::pairs::gap_bound(c.x[i].distance(c.x[j]), c.radius[i], c.radius[j]);
        }
    }

    /// The skip of far pairs (gap bounds from the positions of the build, a reach from the
    /// largest displacement since) changes no bit, with every kernel: the same histories,
    /// forces, sums and spills as a pass that tests every pair. The particles moved by up to
    /// 7 µm, so that some pairs listed apart now touch (new contacts) and the reach does not
    /// cover every pair; others are skipped.
    #[test]
    fn skipping_pairs_beyond_the_reach_changes_no_bit() {
        let (mut columns, mut list0, law) = bed();
        let laws = [law];
        set_gap_bounds(&mut list0, &columns);
        let mut rng = seeded_rng(3);
        let mut u = |s: f64| (2.0 * uniform(&mut rng) - 1.0) * s;
        let mut max_d2: f64 = 0.0;
        for x in &mut columns.x {
            let d = Vec3::new(u(4e-6), u(4e-6), u(4e-6));
            *x += d;
            max_d2 = max_d2.max(d.length_squared());
        }
        let reach = crate::neighbor::pairs::reach(max_d2);
        let (inp, x) = (columns.inputs(&laws), &columns.x);
        let sum = |p: &Pair| columns.radius[p.i as usize] + columns.radius[p.j as usize];
        let touching = |p: &Pair| x[p.i as usize].distance(x[p.j as usize]) <= sum(p);
        let skipped = list0.pairs.iter().filter(|p| p.gap_bound as f64 > reach).count();
        let new_contacts = list0.pairs.iter().filter(|p| p.gap_bound > 0.0 && touching(p)).count();
        assert!(skipped > 100 && skipped + 100 < list0.pairs.len(), "{skipped} of {} skipped", list0.pairs.len());
        assert!(new_contacts > 5, "{new_contacts} pairs apart at the build touch now");
        assert!(list0.pairs.iter().all(|p| !(p.gap_bound as f64 > reach && touching(p))), "the bound holds");
        for kernel in PairKernel::ALL.into_iter().filter(|k| k.available()) {
            let run = |d2: &[f64]| two_passes(&list0, &inp, kernel, true, false, d2);
            let (all, skipping) = (run(&[f64::INFINITY]), run(&[max_d2]));
            assert!(all.0.active_count() > 500, "{} contacts", all.0.active_count());
            assert_same_pass(&all, &skipping, kernel);
        }
    }

    /// The same with a reach per block ([`PairList::block_reach`]): the particles of the
    /// last block moved by up to 7 µm, the others by up to 0.7 µm, so the first block's
    /// pairs that reach only the first two blocks skip pairs that one reach for all would
    /// test; still the same histories, forces, sums and spills as testing every pair.
    #[test]
    fn skipping_pairs_beyond_their_blocks_reach_changes_no_bit() {
        let (mut columns, mut list0, law) = bed();
        let laws = [law];
        set_gap_bounds(&mut list0, &columns);
        list0.index_targets();
        let (n_blocks, shift) = (list0.block_count(), list0.block.trailing_zeros());
        assert!(n_blocks == 3, "{n_blocks} blocks");
        let mut rng = seeded_rng(4);
        let mut u = |s: f64| (2.0 * uniform(&mut rng) - 1.0) * s;
        let mut d2 = vec![0.0f64; n_blocks];
        for (s, x) in columns.x.iter_mut().enumerate() {
            let b = s >> shift;
            let size = if b == n_blocks - 1 { 4e-6 } else { 4e-7 };
            let d = Vec3::new(u(size), u(size), u(size));
            *x += d;
            d2[b] = d2[b].max(d.length_squared());
        }
        let reach = list0.block_reach(&d2);
        let one = crate::neighbor::pairs::reach(d2.iter().copied().fold(0.0, f64::max));
        let block_of = |p: &Pair| p.i as usize >> shift;
        let (inp, x) = (columns.inputs(&laws), &columns.x);
        let sum = |p: &Pair| columns.radius[p.i as usize] + columns.radius[p.j as usize];
        let touching = |p: &Pair| x[p.i as usize].distance(x[p.j as usize]) <= sum(p);
        let skipped = |p: &Pair| p.gap_bound as f64 > reach[block_of(p)];
        let only_by_block = list0.pairs.iter().filter(|p| !p.active && skipped(p) && p.gap_bound as f64 <= one).count();
        assert!(reach[0] < 0.5 * one, "block 0 reaches {} m, all {one} m", reach[0]);
        assert!(only_by_block > 20, "{only_by_block} pairs skipped only by their block's reach");
        assert!(list0.pairs.iter().all(|p| !(skipped(p) && touching(p))), "the bound holds");
        for kernel in PairKernel::ALL.into_iter().filter(|k| k.available()) {
            let run = |d2: &[f64]| two_passes(&list0, &inp, kernel, true, false, d2);
            let (all, skipping) = (run(&[f64::INFINITY]), run(&d2));
            assert!(all.0.active_count() > 500, "{} contacts", all.0.active_count());
            assert_same_pass(&all, &skipping, kernel);
        }
    }

    /// The gap bound lies below the gap by about 10⁻⁶ of the radii, rounded down to `f32`;
    /// the reach is twice the displacement, and +∞ (skip nothing) when unknown.
    #[test]
    fn gap_bound_and_reach() {
        use crate::neighbor::pairs::{gap_bound, reach};
        for (dist, r_i, r_j) in
            [(2.1e-3, 1e-3, 1e-3), (1.0e-3, 0.5e-3, 0.5e-3), (0.9e-3, 0.5e-3, 0.45e-3), (3e-3, 1e-3, 0.7e-3)]
        {
            let gap = dist - r_i - r_j;
            let b = gap_bound(dist, r_i, r_j) as f64;
            let margin = gap - b;
            assert!(margin >= 1e-6 * (r_i + r_j) && margin < 1.01e-6 * (r_i + r_j) + 1e-10, "{dist}: {margin}");
        }
        assert_eq!(gap_bound(f64::NAN, 1e-3, 1e-3), f32::NEG_INFINITY);
        assert_eq!(Pair::default().gap_bound, f32::NEG_INFINITY, "an unknown gap is never skipped");
        assert!((reach(1e-10) - 2e-5).abs() < 1e-10 && reach(1e-10) > 2e-5);
        assert_eq!(reach(0.0), 0.0);
        assert_eq!(reach(f64::NAN), f64::INFINITY);
        assert_eq!(reach(f64::INFINITY), f64::INFINITY);
    }

    /// A block's reach takes its own displacement and the largest of its own and its target
    /// blocks'; one reach for all when there is one displacement or no index; NaN reaches all.
    #[test]
    fn block_reach_by_targets() {
        use crate::neighbor::pairs::{reach, reach_between};
        let (_, mut list, _) = bed();
        assert_eq!(list.block_count(), 3);
        let d2 = [1e-12, 4e-12, 9e-12];
        assert_eq!(list.block_reach(&d2), vec![reach(9e-12); 3], "not indexed yet");
        list.index_targets();
        let t = list.targets.clone();
        assert!(t.iter().enumerate().all(|(b, t)| t.iter().all(|&c| c as usize > b)), "only later blocks: {t:?}");
        assert!(!t[0].is_empty() && t[2].is_empty(), "{t:?}");
        let want: Vec<f64> =
            (0..3).map(|b| reach_between(d2[b], t[b].iter().map(|&c| d2[c as usize]).fold(d2[b], f64::max))).collect();
        assert_eq!(list.block_reach(&d2), want);
        assert_eq!(list.block_reach(&d2)[2], reach(9e-12), "the last block only reaches itself");
        assert_eq!(list.block_reach(&[4e-12]), vec![reach(4e-12); 3], "one displacement for all");
        assert_eq!(reach_between(4e-12, 4e-12), reach(4e-12));
        let bad = list.block_reach(&[1e-12, f64::NAN, 9e-12]);
        assert!(bad[1] == f64::INFINITY && (t[0].contains(&1) == (bad[0] == f64::INFINITY)), "{bad:?}");
    }

    /// A pair whose slot is not a particle stops the pass with a panic (every kernel),
    /// before any load reads outside the arrays.
    #[test]
    #[should_panic(expected = "out of")]
    fn a_slot_outside_the_particles_panics() {
        let (columns, mut list, law) = bed();
        let laws = [law];
        let (inp, x) = (columns.inputs(&laws), &columns.x);
        list.pairs[3].j = x.len() as u32 + 5;
        let (mut f, mut t) = (vec![Vec3::ZERO; x.len()], vec![Vec3::ZERO; x.len()]);
        evaluate_pairs(&mut list, &inp, &mut f, &mut t, PairKernel::best(), true, false, &[f64::INFINITY]);
    }

    /// The AVX-512 and AVX2 picks take exactly the pairs the scalar rule takes, in order, at
    /// every offset in the list: touching exactly (d² = (r_i + r_j)², on a grid of quarter
    /// units, so no rounding), apart, overlapping, with and without a record, and with a NaN
    /// position (picked, as `!(d² > s²)` is true for NaN).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_vector_picks_are_the_scalar_pick() {
        let kernels: Vec<PairKernel> =
            [PairKernel::Avx512, PairKernel::Avx2].into_iter().filter(|k| k.available()).collect();
        if kernels.is_empty() {
            eprintln!("neither AVX-512 nor AVX2 on this CPU: nothing to compare");
            return;
        }
        type Pick8 = unsafe fn(&[Pair], usize, &[Vec3], &[f64], f64, &mut [u32], usize) -> usize;
        let pick8 = |kernel: PairKernel| -> Pick8 {
            match kernel {
                PairKernel::Avx512 => pick8_avx512,
                _ => pick8_avx2,
            }
        };
        let mut rng = seeded_rng(5);
        let mut q = |n: f64| (uniform(&mut rng) * n).floor() * 0.25;
        let n = 24;
        let mut x: Vec<Vec3> = (0..n).map(|_| Vec3::new(q(8.0), q(8.0), q(4.0))).collect();
        x[7].y = f64::NAN;
        let mut radius: Vec<f64> = (0..n).map(|_| 0.25 + q(3.0)).collect();
        // Exact touches of 0 with 1 and with 3 (pairs 0 and 2, without a record).
        x[..4].copy_from_slice(&[Vec3::ZERO, Vec3::X, Vec3::new(0.0, 0.75, 0.0), Vec3::new(0.75, 1.0, 0.0)]);
        radius[..4].copy_from_slice(&[0.5, 0.5, 0.25, 0.75]);
        let pairs: Vec<Pair> = (0..n)
            .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
            .enumerate()
            .map(|(k, (i, j))| Pair { i: i as u32, j: j as u32, active: k % 3 == 1, ..Pair::default() })
            .collect();
        let rule = |p: &Pair| {
            let sum = radius[p.i as usize] + radius[p.j as usize];
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            let pick = p.active | !(x[p.i as usize].distance_squared(x[p.j as usize]) > sum * sum);
            pick
        };
        let sum2 = |p: &Pair| (radius[p.i as usize] + radius[p.j as usize]).powi(2);
        let d2 = |p: &Pair| x[p.i as usize].distance_squared(x[p.j as usize]);
        let fresh = || pairs.iter().filter(|p| !p.active);
        assert!(fresh().filter(|p| d2(p) == sum2(p)).count() >= 2, "exact touches");
        assert!(fresh().filter(|p| d2(p).is_nan()).count() >= 3, "NaN distances");
        assert!(fresh().filter(|p| d2(p) > sum2(p)).count() >= 50, "pairs apart");
        assert!(fresh().filter(|p| d2(p) < sum2(p)).count() >= 10, "overlaps");
        // Spread out three times (so that many pairs are apart), with gap bounds of positions
        // up to 0.2 away from the present ones and the reach of that displacement: the same
        // picks as the rule, some chunks of eight without the distance, some with.
        let xs: Vec<Vec3> = x.iter().map(|&p| 3.0 * p).collect();
        let built: Vec<Vec3> =
            xs.iter().enumerate().map(|(k, &p)| p + Vec3::new(0.1 * (k % 3) as f64, 0.0, 0.0)).collect();
        let mut bounded = pairs.clone();
        for p in &mut bounded {
            let (i, j) = (p.i as usize, p.j as usize);
            p.gap_bound = crate::neighbor::pairs::gap_bound(built[i].distance(built[j]), radius[i], radius[j]);
        }
        let reach = crate::neighbor::pairs::reach(0.2 * 0.2);
        let rule_s = |p: &Pair| {
            let sum = radius[p.i as usize] + radius[p.j as usize];
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            let pick = p.active | !(xs[p.i as usize].distance_squared(xs[p.j as usize]) > sum * sum);
            pick
        };
        let decided = |k0: usize| bounded[k0..k0 + W].iter().all(|p| p.active || p.gap_bound as f64 > reach);
        let fast = (0..=pairs.len() - W).filter(|&k0| decided(k0)).count();
        assert!(fast > 10 && fast + 10 < pairs.len() - W, "{fast} chunks of eight need no distance");
        let near_apart = bounded.iter().filter(|p| !p.active && p.gap_bound as f64 <= reach && !rule_s(p)).count();
        assert!(near_apart >= 3, "{near_apart} pairs within the reach but apart");
        for &kernel in &kernels {
            let same_picks = |pairs: &[Pair], x: &[Vec3], reach: f64, rule: &dyn Fn(&Pair) -> bool| {
                for k0 in 0..=pairs.len() - W {
                    for n0 in [0, 3, 7] {
                        let mut picked = [u32::MAX; 2 * W];
                        // SAFETY: the CPU has the kernel's instructions (filtered above).
                        let n1 = unsafe { pick8(kernel)(pairs, k0, x, &radius, reach, &mut picked, n0) };
                        let want: Vec<u32> = (k0..k0 + W).filter(|&k| rule(&pairs[k])).map(|k| k as u32).collect();
                        let at = format!("{kernel:?}: pairs {k0}..{}, {n0} picked before", k0 + W);
                        assert_eq!(&picked[n0..n1], &want[..], "{at}");
                        assert!(picked[..n0].iter().all(|&k| k == u32::MAX), "{at}: the earlier picks are kept");
                    }
                }
            };
            same_picks(&pairs, &x, f64::INFINITY, &rule);
            same_picks(&bounded, &xs, reach, &rule_s);
            // A slot outside the particles stops it before a load reads there: the AVX-512
            // pick checks every slot (pair 13 has a record), the AVX2 pick those it reads
            // (pair 12 has none; the batch checks the others).
            let mut bad = pairs.clone();
            let (k, expected) = match kernel {
                PairKernel::Avx512 => (13, "a slot is out of the 24 particles"),
                _ => (12, "out of bounds"),
            };
            assert_eq!(bad[k].active, kernel == PairKernel::Avx512);
            bad[k].j = n as u32;
            let caught = std::panic::catch_unwind(|| {
                // SAFETY: as above.
                unsafe { pick8(kernel)(&bad, 8, &x, &radius, f64::INFINITY, &mut [0; 2 * W], 0) }
            });
            let message = caught.expect_err("a panic").downcast::<String>().expect("a message");
            assert!(message.contains(expected), "{kernel:?}: {message}");
        }
    }

    /// The AVX2 rows and their transposes (read by the AVX2 and AVX-512 batch) give every
    /// lane's vector, the same bits as reading it: repeated slots, neighbours, the last slot
    /// allowed (`n − 2`), and NaN.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_rows_are_the_vectors() {
        if !PairKernel::Avx2.available() {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        let mut rng = seeded_rng(9);
        let n = 40;
        let mut a: Vec<Vec3> =
            (0..n).map(|_| Vec3::new(uniform(&mut rng) - 0.5, uniform(&mut rng), -uniform(&mut rng))).collect();
        a[5].y = f64::NAN;
        a[6] = Vec3::new(-0.0, f64::INFINITY, f64::MIN_POSITIVE / 4.0);
        let slot_sets = [[0, 1, 2, 3, 4, 5, 6, 7], [38, 0, 38, 5, 6, 6, 1, 37], [7, 6, 5, 4, 3, 2, 1, 0]];
        let random: Vec<[usize; W]> =
            (0..50).map(|_| from_fn(|_| (uniform(&mut rng) * (n - 1) as f64) as usize)).collect();
        for s in slot_sets.iter().chain(&random) {
            // SAFETY: the CPU has AVX2 (checked above); every slot is below n − 1.
            let v = unsafe { rows3_avx2(&a, s) };
            for (l, &slot) in s.iter().enumerate() {
                let got = [v.x.0[l], v.y.0[l], v.z.0[l]].map(f64::to_bits);
                assert_eq!(got, a[slot].to_array().map(f64::to_bits), "lane {l}, slot {slot}");
            }
        }
    }
    /// The transposed rows of the pair constants are each lane's `PairConst`, bit for bit,
    /// up to the last pair (the rows read nothing past a record).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_constant_rows_are_the_constants() {
        let mut rng = seeded_rng(10);
        let n = 40;
        let mut u = || uniform(&mut rng) - 0.5;
        let mut konst: Vec<PairConst> =
            (0..n).map(|_| PairConst { f_ce: u(), c_n: u(), c_t: u(), lever: u() }).collect();
        konst[5].c_t = f64::NAN;
        konst[6] = PairConst { f_ce: -0.0, c_n: f64::INFINITY, c_t: f64::MIN_POSITIVE / 4.0, lever: -1.0 };
        let slot_sets = [[0, 1, 2, 3, 4, 5, 6, 7], [39, 0, 39, 5, 6, 6, 1, 38], [39, 38, 37, 36, 35, 34, 33, 32]];
        let random: Vec<[usize; W]> = (0..50).map(|_| from_fn(|_| ((u() + 0.5) * n as f64) as usize)).collect();
        if !PairKernel::Avx2.available() {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        for s in slot_sets.iter().chain(&random) {
            // SAFETY: the CPU has AVX2 (checked above); every slot is below n.
            let lanes = unsafe { rows4_avx2(&konst, s) };
            for (l, &k) in s.iter().enumerate() {
                let got = lanes.map(|v| v.0[l].to_bits());
                let c = konst[k];
                assert_eq!(got, [c.f_ce, c.c_n, c.c_t, c.lever].map(f64::to_bits), "lane {l}, pair {k}");
            }
        }
    }
}
