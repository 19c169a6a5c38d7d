//! Step 7's eight particles ([`super::lanes`]) in AVX-512 registers, reading and writing
//! the vector arrays as they lie in memory: eight `Vec3` are 24 consecutive `f64`, three
//! registers. The kicks and the drift act component by component, so they run on those
//! registers directly, with each particle's 1/m and 1/I spread over its three components
//! by a permute; only the squared lengths (|v|², |ω|², |x − x_ref|²) need the components
//! of a particle in one lane, and get them by six two-source permutes of the squares.
//! Every value is computed with the operations of the scalar path in its order, so the
//! bits are the same (`tests::lanes_give_the_scalar_bits_and_findings`).
//!
//! The guard's "finite sum of the components" is tested here as "every component below
//! 10^300 in size", which implies it: a group that passes would pass the scalar test, and
//! one that does not (or holds a component that large) goes to the scalar path, which
//! decides, as for any other finding.

use super::{Block, FinishConsts, Finished, ParticleData, Velocities};
use crate::contact::lanes::W;
use crate::math::Vec3;
use std::arch::x86_64::*;

/// Three registers of 24 consecutive `f64`.
type Flat = [__m512d; 3];

/// Particle (lane) of each of the 24 values of eight consecutive `Vec3`: value k is
/// component k % 3 of particle k / 3.
const PARTICLE: [[i64; W]; 3] = [[0, 0, 0, 1, 1, 1, 2, 2], [2, 3, 3, 3, 4, 4, 4, 5], [5, 5, 6, 6, 6, 7, 7, 7]];

/// Component of each of the 24 values (0 = x).
const COMPONENT: [[usize; W]; 3] = [[0, 1, 2, 0, 1, 2, 0, 1], [2, 0, 1, 2, 0, 1, 2, 0], [1, 2, 0, 1, 2, 0, 1, 2]];

/// Gathering component c of the eight particles from the three registers: the first
/// two-source permute takes what lies in registers 0 and 1 (indices 8–15 are register
/// 1's), the second keeps those and adds what lies in register 2.
const TRANSPOSE: [([i64; W], [i64; W]); 3] = [
    ([0, 3, 6, 9, 12, 15, 0, 0], [0, 1, 2, 3, 4, 5, 10, 13]),
    ([1, 4, 7, 10, 13, 0, 0, 0], [0, 1, 2, 3, 4, 8, 11, 14]),
    ([2, 5, 8, 11, 14, 0, 0, 0], [0, 1, 2, 3, 4, 9, 12, 15]),
];

#[inline(always)]
unsafe fn idx(i: &[i64; W]) -> __m512i {
    _mm512_loadu_si512(i.as_ptr() as *const _)
}

/// `a[at..at + W]`, panicking (as the scalar path's indexing) when out of range.
#[inline(always)]
unsafe fn load3(a: &[Vec3], at: usize) -> Flat {
    let p = a[at..].first_chunk::<W>().expect("W slots from at").as_ptr() as *const f64;
    [_mm512_loadu_pd(p), _mm512_loadu_pd(p.add(8)), _mm512_loadu_pd(p.add(16))]
}

#[inline(always)]
unsafe fn store3(a: &mut [Vec3], at: usize, v: Flat) {
    let p = a[at..].first_chunk_mut::<W>().expect("W slots from at").as_mut_ptr() as *mut f64;
    _mm512_storeu_pd(p, v[0]);
    _mm512_storeu_pd(p.add(8), v[1]);
    _mm512_storeu_pd(p.add(16), v[2]);
}

#[inline(always)]
unsafe fn load(a: &[f64], at: usize) -> __m512d {
    _mm512_loadu_pd(a[at..].first_chunk::<W>().expect("W slots from at").as_ptr())
}

/// Each particle's value of `s` (one lane per particle) at its three components.
#[inline(always)]
unsafe fn spread(s: __m512d) -> Flat {
    let p = |k: usize| _mm512_permutexvar_pd(idx(&PARTICLE[k]), s);
    [p(0), p(1), p(2)]
}

/// The vector `v` in component order, as three registers of 24 values.
#[inline(always)]
unsafe fn pattern(v: Vec3) -> Flat {
    let c = v.to_array();
    let p = |k: usize| _mm512_loadu_pd(COMPONENT[k].map(|j| c[j]).as_ptr());
    [p(0), p(1), p(2)]
}

#[inline(always)]
unsafe fn map2(a: Flat, b: Flat, f: impl Fn(__m512d, __m512d) -> __m512d) -> Flat {
    [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2])]
}

/// `(x·x + y·y) + z·z` of each particle, one lane per particle.
#[inline(always)]
unsafe fn length_squared(v: Flat) -> __m512d {
    let sq = map2(v, v, |a, b| _mm512_mul_pd(a, b));
    let c = |k: usize| {
        let (first, second) = &TRANSPOSE[k];
        _mm512_permutex2var_pd(_mm512_permutex2var_pd(sq[0], idx(first), sq[1]), idx(second), sq[2])
    };
    _mm512_add_pd(_mm512_add_pd(c(0), c(1)), c(2))
}

/// Whether every value is below 10^300 in size (NaN is not).
#[inline(always)]
unsafe fn moderate(v: Flat) -> bool {
    let bound = _mm512_set1_pd(1e300);
    let small = |a: __m512d| _mm512_cmp_pd_mask::<_CMP_LT_OQ>(_mm512_abs_pd(a), bound);
    small(v[0]) & small(v[1]) & small(v[2]) == 0xff
}

/// [`super::lanes`] for particles `local..local + W` of the block, in AVX-512 registers:
/// the same results, the same findings, the same `false` (nothing written) when the guard
/// finds anything.
///
/// # Safety
/// The CPU must support AVX-512F.
#[target_feature(enable = "avx512f")]
#[inline]
pub(super) unsafe fn lanes(
    b: &mut Block,
    p: &ParticleData,
    c: &FinishConsts,
    local: usize,
    out: &mut Finished,
) -> bool {
    let i = b.first + local;
    let (dt, half) = (_mm512_set1_pd(c.dt), _mm512_set1_pd(0.5 * c.dt));
    let (dt3, half3) = ([dt; 3], [half; 3]);
    // integrate::half_kick: (f·(1/m) + g)·½Δt and (½Δt·τ)·(1/I), component by component.
    let (inv_m, inv_i) = (load(p.inv_mass, i), load(p.inv_inertia, i));
    let dv = map2(
        map2(map2(load3(b.f, local), spread(inv_m), |f, m| _mm512_mul_pd(f, m)), pattern(c.g), |a, g| {
            _mm512_add_pd(a, g)
        }),
        half3,
        |a, h| _mm512_mul_pd(a, h),
    );
    let dw =
        map2(map2(load3(b.t, local), half3, |t, h| _mm512_mul_pd(t, h)), spread(inv_i), |a, m| _mm512_mul_pd(a, m));
    let add = |a: __m512d, b: __m512d| _mm512_add_pd(a, b);
    let (v_now, w_now) = (map2(load3(b.vel.v(), local), dv, add), map2(load3(b.vel.w(), local), dw, add));
    // integrate::kick_problem: (|v|²·Δt)·Δt ≤ (0.25·r)·r, and a finite ω.
    let speed2 = length_squared(v_now);
    let r = load(p.radius, i);
    let room = _mm512_mul_pd(_mm512_mul_pd(_mm512_set1_pd(0.25), r), r);
    let slow = _mm512_cmp_pd_mask::<_CMP_LE_OQ>(_mm512_mul_pd(_mm512_mul_pd(speed2, dt), dt), room);
    if slow != 0xff || !moderate(w_now) {
        return false;
    }
    let nb = match &mut b.vel {
        Velocities::Kick { v, w } => {
            store3(v, local, v_now);
            store3(w, local, w_now);
            rest_measures(p, c, i, speed2, w_now, inv_i, out);
            return true;
        }
        Velocities::Ahead { next, .. } => next,
    };
    // integrate::kick_drift_one and its guard: inside [lo, hi] and finite v, ω.
    let (v_new, w_new) = (map2(v_now, dv, add), map2(w_now, dw, add));
    let x_new = map2(load3(p.x, i), map2(v_new, dt3, |v, t| _mm512_mul_pd(v, t)), add);
    let d2 = length_squared(map2(x_new, load3(p.x_ref, i), |a, b| _mm512_sub_pd(a, b)));
    let (lo, hi) = (pattern(c.lo), pattern(c.hi));
    let mut inside = 0xff;
    for k in 0..3 {
        inside &= _mm512_cmp_pd_mask::<_CMP_GE_OQ>(x_new[k], lo[k]) & _mm512_cmp_pd_mask::<_CMP_LE_OQ>(x_new[k], hi[k]);
    }
    if inside != 0xff || !moderate(v_new) || !moderate(w_new) {
        return false;
    }
    store3(nb.x, local, x_new);
    store3(nb.v, local, v_new);
    store3(nb.w, local, w_new);
    rest_measures(p, c, i, speed2, w_now, inv_i, out);
    // Every lane passed the box test, so no d² is NaN: the largest in any order.
    out.max_d2 = out.max_d2.max(_mm512_reduce_max_pd(d2));
    true
}

/// integrate::kinetic_energy and the speed of slots `i..i + W` (when asked for):
/// (0.5·m)·|v|² + (0.5·|ω|²)/(1/I), added to `out` lane by lane in slot order.
#[inline(always)]
unsafe fn rest_measures(
    p: &ParticleData,
    c: &FinishConsts,
    i: usize,
    speed2: __m512d,
    w: Flat,
    inv_i: __m512d,
    out: &mut Finished,
) {
    if !c.rest {
        return;
    }
    let half = _mm512_set1_pd(0.5);
    let ke = _mm512_add_pd(
        _mm512_mul_pd(_mm512_mul_pd(half, load(p.mass, i)), speed2),
        _mm512_div_pd(_mm512_mul_pd(half, length_squared(w)), inv_i),
    );
    let (mut e, mut s) = ([0.0; W], [0.0; W]);
    _mm512_storeu_pd(e.as_mut_ptr(), ke);
    _mm512_storeu_pd(s.as_mut_ptr(), _mm512_sqrt_pd(speed2));
    out.add_rest(&e, &s);
}
