//! The particle–particle force pass: every pair of the list through the batched law
//! ([`crate::contact::batch`]), eight contacts per call.
//!
//! Each chunk of the list first picks its candidates (pairs with a record, and pairs
//! without one whose spheres touch), packs them eight at a time into lanes, evaluates,
//! and writes back the histories and both sides' outputs. A pair's result depends only on
//! its own inputs, so neither the packing nor the thread count changes a bit.
//!
//! The same code is compiled three times: for AVX-512, for AVX2, and portably (whatever
//! the build target has); [`PairKernel::best`] picks the widest the CPU supports at run
//! time. All three give identical results (`tests/batched_law_is_the_scalar_law.rs`).

use super::pairs::{Pair, PairList, PairOut};
use crate::contact::batch::{evaluate_lanes, LawConsts, PairLanes};
use crate::contact::lanes::{L, M, V3, W};
use crate::math::Vec3;
use rayon::prelude::*;
use std::array::from_fn;

/// Which compilation of the pair pass runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PairKernel {
    /// Compiled for the build target only (runs anywhere the build runs).
    Portable,
    /// Compiled with AVX2 (x86-64).
    Avx2,
    /// Compiled with AVX-512F (x86-64).
    Avx512,
}

impl PairKernel {
    /// The widest kernel this CPU runs.
    pub fn best() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return PairKernel::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return PairKernel::Avx2;
            }
        }
        PairKernel::Portable
    }

    /// Whether this CPU can run the kernel.
    pub fn available(self) -> bool {
        match self {
            PairKernel::Portable => true,
            #[cfg(target_arch = "x86_64")]
            PairKernel::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            PairKernel::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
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
        [PairKernel::Portable, PairKernel::Avx2, PairKernel::Avx512].into_iter().find(|k| k.name() == name)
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
    /// Law constants by the pair's parameter index.
    pub laws: &'a [LawConsts],
    /// Time step [s].
    pub dt: f64,
}

/// Pairs per parallel task (fixed, so the work split does not depend on the thread count;
/// results would not either).
const CHUNK: usize = 2048;

/// Scattered writes into `rev_out`. Each pair writes only its own position `rev_pos[k]`,
/// and `rev_pos` is a permutation, so no two writes alias.
struct RevWriter(*mut PairOut);
// SAFETY: see the type's documentation: every index is written by exactly one pair.
unsafe impl Sync for RevWriter {}

/// Evaluate every pair of `list` with `kernel` (which must be [`PairKernel::available`]).
pub fn evaluate_pairs(list: &mut PairList, inp: &PairInputs, kernel: PairKernel) {
    assert!(kernel.available(), "pair kernel {} is not supported by this CPU", kernel.name());
    assert_eq!(list.rev_out.len(), list.pairs.len());
    let rev = RevWriter(list.rev_out.as_mut_ptr());
    let (rev, rev_pos) = (&rev, &list.rev_pos[..]);
    list.pairs.par_chunks_mut(CHUNK).zip(list.fwd_out.par_chunks_mut(CHUNK)).enumerate().for_each(
        |(c, (pairs, fwd))| {
            let out = Out { fwd, rev, rev_pos: &rev_pos[c * CHUNK..c * CHUNK + pairs.len()] };
            match kernel {
                // SAFETY: `available()` was checked above.
                #[cfg(target_arch = "x86_64")]
                PairKernel::Avx512 => unsafe { chunk_avx512(pairs, out, inp) },
                #[cfg(target_arch = "x86_64")]
                PairKernel::Avx2 => unsafe { chunk_avx2(pairs, out, inp) },
                _ => chunk(pairs, out, inp),
            }
        },
    );
}

/// Where a chunk writes its outputs.
struct Out<'a> {
    fwd: &'a mut [PairOut],
    rev: &'a RevWriter,
    rev_pos: &'a [u32],
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
unsafe fn chunk_avx512(pairs: &mut [Pair], out: Out, inp: &PairInputs) {
    chunk(pairs, out, inp)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn chunk_avx2(pairs: &mut [Pair], out: Out, inp: &PairInputs) {
    chunk(pairs, out, inp)
}

#[inline(always)]
fn chunk(pairs: &mut [Pair], mut out: Out, inp: &PairInputs) {
    let x = inp.x;
    let mut idx = [0usize; W];
    let mut n = 0;
    for k in 0..pairs.len() {
        // Branch-free pick: pairs with a record, and pairs without one whose spheres touch
        // (the law's creation rule; the others are untouched and skipped).
        let pr = &pairs[k];
        let sum = pr.ri + pr.rj;
        let d2 = x[pr.i as usize].distance_squared(x[pr.j as usize]);
        idx[n] = k;
        n += usize::from(pr.active | !(d2 > sum * sum));
        if n == W {
            batch(pairs, &mut out, inp, &idx, W);
            n = 0;
        }
    }
    if n > 0 {
        for l in n..W {
            idx[l] = idx[0]; // padding lanes repeat a real pair; they are not written back
        }
        batch(pairs, &mut out, inp, &idx, n);
    }
}

/// Gather the pairs `idx` into lanes, evaluate, and write back the first `n` lanes.
#[inline(always)]
fn batch(pairs: &mut [Pair], out: &mut Out, inp: &PairInputs, idx: &[usize; W], n: usize) {
    let pr: [&Pair; W] = from_fn(|l| &pairs[idx[l]]);
    let (i, j): ([usize; W], [usize; W]) = (from_fn(|l| pr[l].i as usize), from_fn(|l| pr[l].j as usize));
    let law: [&LawConsts; W] = from_fn(|l| &inp.laws[pr[l].params as usize]);
    let of = |a: &[Vec3], s: &[usize; W]| V3 {
        x: L(from_fn(|l| a[s[l]].x)),
        y: L(from_fn(|l| a[s[l]].y)),
        z: L(from_fn(|l| a[s[l]].z)),
    };
    let lanes = PairLanes {
        xi: of(inp.x, &i),
        xj: of(inp.x, &j),
        vi: of(inp.v, &i),
        vj: of(inp.v, &j),
        wi: of(inp.omega, &i),
        wj: of(inp.omega, &j),
        spring: V3 {
            x: L(from_fn(|l| pr[l].hist.spring.x)),
            y: L(from_fn(|l| pr[l].hist.spring.y)),
            z: L(from_fn(|l| pr[l].hist.spring.z)),
        },
        ri: L(from_fn(|l| pr[l].ri)),
        rj: L(from_fn(|l| pr[l].rj)),
        k_p: L(from_fn(|l| law[l].k_p)),
        k_e: L(from_fn(|l| law[l].k_e)),
        inv_k_e: L(from_fn(|l| law[l].inv_k_e)),
        k_cp: L(from_fn(|l| law[l].k_cp)),
        k_t: L(from_fn(|l| law[l].k_t)),
        mu: L(from_fn(|l| law[l].mu)),
        mu_r: L(from_fn(|l| law[l].mu_r)),
        f_ce: L(from_fn(|l| pr[l].konst.f_ce)),
        c_n: L(from_fn(|l| pr[l].konst.c_n)),
        c_t: L(from_fn(|l| pr[l].konst.c_t)),
        lever: L(from_fn(|l| pr[l].konst.lever)),
        delta_max: L(from_fn(|l| pr[l].hist.delta_max)),
        active: M::from_bools(from_fn(|l| pr[l].active)),
    };
    let r = evaluate_lanes(&lanes, inp.dt);
    let get = |v: &V3, l: usize| Vec3::new(v.x.0[l], v.y.0[l], v.z.0[l]);
    for l in 0..n {
        debug_assert!(r.touching.lane(l));
        let k = idx[l];
        let pr = &mut pairs[k];
        pr.active = r.active.lane(l);
        pr.hist.delta_max = r.delta_max.0[l];
        pr.hist.spring = get(&r.spring, l);
        let f = get(&r.force_i, l);
        out.fwd[k] = PairOut { f, t: get(&r.torque_i, l) };
        // SAFETY: `rev_pos` is a permutation of 0..len (built in `PairList::from_rows`), so
        // this pair is the only writer of this element, and it is in bounds.
        unsafe { *out.rev.0.add(out.rev_pos[k] as usize) = PairOut { f: -f, t: get(&r.torque_j, l) } };
    }
}
