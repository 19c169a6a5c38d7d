//! Step 7's eight particles ([`super::lanes`]) in AVX2 registers, reading and writing the
//! vector arrays as they lie in memory, as [`super::avx512`] does with AVX-512: eight
//! `Vec3` are 24 consecutive `f64`, six registers of four. The kicks and the drift act
//! component by component; each particle's 1/m and 1/I are spread over its components by
//! a permute, and only the squared lengths gather a particle's components into one lane
//! (per four particles, seven permutes and six blends). The same operations in the same
//! order as the scalar path, so the same bits; the guard as in [`super::avx512`].

use super::{Block, FinishConsts, Finished, ParticleData, Velocities};
use crate::contact::lanes::W;
use crate::math::Vec3;
use std::arch::x86_64::*;

/// Six registers of 24 consecutive `f64`.
type Flat = [__m256d; 6];
/// Eight per-particle values: particles 0–3 and 4–7.
type Per = [__m256d; 2];

/// `a[at..at + W]`, panicking (as the scalar path's indexing) when out of range.
#[inline(always)]
unsafe fn load3(a: &[Vec3], at: usize) -> Flat {
    let p = a[at..].first_chunk::<W>().expect("W slots from at").as_ptr() as *const f64;
    std::array::from_fn(|k| _mm256_loadu_pd(p.add(4 * k)))
}

#[inline(always)]
unsafe fn store3(a: &mut [Vec3], at: usize, v: Flat) {
    let p = a[at..].first_chunk_mut::<W>().expect("W slots from at").as_mut_ptr() as *mut f64;
    for (k, r) in v.into_iter().enumerate() {
        _mm256_storeu_pd(p.add(4 * k), r);
    }
}

#[inline(always)]
unsafe fn load(a: &[f64], at: usize) -> Per {
    let p = a[at..].first_chunk::<W>().expect("W slots from at").as_ptr();
    [_mm256_loadu_pd(p), _mm256_loadu_pd(p.add(4))]
}

/// Each particle's value at its three components: value k of the 24 is particle k / 3's.
#[inline(always)]
unsafe fn spread(s: Per) -> Flat {
    // Of four particles, values 0–3 are particles [0 0 0 1], 4–7 [1 1 2 2], 8–11 [2 3 3 3].
    let (s0, s1) = (s[0], s[1]);
    [
        _mm256_permute4x64_pd::<0x40>(s0),
        _mm256_permute4x64_pd::<0xA5>(s0),
        _mm256_permute4x64_pd::<0xFE>(s0),
        _mm256_permute4x64_pd::<0x40>(s1),
        _mm256_permute4x64_pd::<0xA5>(s1),
        _mm256_permute4x64_pd::<0xFE>(s1),
    ]
}

/// The vector `v` in component order, as six registers of 24 values (value k is
/// component k % 3).
#[inline(always)]
unsafe fn pattern(v: Vec3) -> Flat {
    let [x, y, z] = v.to_array();
    let (a, b, c) = (_mm256_setr_pd(x, y, z, x), _mm256_setr_pd(y, z, x, y), _mm256_setr_pd(z, x, y, z));
    [a, b, c, a, b, c]
}

#[inline(always)]
unsafe fn map2(a: Flat, b: Flat, f: impl Fn(__m256d, __m256d) -> __m256d) -> Flat {
    // Spelt out: with `std::array::from_fn` one of these loops stayed out of line and
    // called `_mm256_mul_pd` six times per group instead of inlining it (`objdump -d`);
    // spelt out, step 7 took 0.942x and 0.953x the time (`benches/ab_steps.sh` with
    // PAIR_KERNEL=avx2, 10 rounds each), the same bits.
    [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3]), f(a[4], b[4]), f(a[5], b[5])]
}

/// `(x·x + y·y) + z·z` of each particle.
#[inline(always)]
unsafe fn length_squared(v: Flat) -> Per {
    let sq = map2(v, v, |a, b| _mm256_mul_pd(a, b));
    [length_squared4(sq[0], sq[1], sq[2]), length_squared4(sq[3], sq[4], sq[5])]
}

/// `(x·x + y·y) + z·z` of four particles from their squares a = [x0 y0 z0 x1],
/// b = [y1 z1 x2 y2], c = [z2 x3 y3 z3].
#[inline(always)]
unsafe fn length_squared4(a: __m256d, b: __m256d, c: __m256d) -> __m256d {
    let x = _mm256_blend_pd::<0b1000>(
        _mm256_blend_pd::<0b0100>(_mm256_permute4x64_pd::<0b00_00_11_00>(a), b),
        _mm256_permute4x64_pd::<0b01_00_00_00>(c),
    );
    let y = _mm256_blend_pd::<0b1000>(
        _mm256_blend_pd::<0b0110>(_mm256_permute4x64_pd::<0b00_00_00_01>(a), _mm256_permute4x64_pd::<0b00_11_00_00>(b)),
        _mm256_permute4x64_pd::<0b10_00_00_00>(c),
    );
    let z = _mm256_blend_pd::<0b1100>(
        _mm256_blend_pd::<0b0010>(_mm256_permute4x64_pd::<0b00_00_00_10>(a), b),
        _mm256_permute4x64_pd::<0b11_00_00_00>(c),
    );
    _mm256_add_pd(_mm256_add_pd(x, y), z)
}

/// Whether every value is below 10^300 in size (NaN is not).
#[inline(always)]
unsafe fn moderate(v: Flat) -> bool {
    let (bound, sign) = (_mm256_set1_pd(1e300), _mm256_set1_pd(-0.0));
    v.iter().all(|&a| _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(_mm256_andnot_pd(sign, a), bound)) == 0b1111)
}

/// Whether `f(a, b)` holds in all eight lanes.
#[inline(always)]
unsafe fn all(a: Per, b: Per, f: impl Fn(__m256d, __m256d) -> __m256d) -> bool {
    _mm256_movemask_pd(f(a[0], b[0])) & _mm256_movemask_pd(f(a[1], b[1])) == 0b1111
}

#[inline(always)]
unsafe fn per2(a: Per, b: Per, f: impl Fn(__m256d, __m256d) -> __m256d) -> Per {
    [f(a[0], b[0]), f(a[1], b[1])]
}

/// [`super::lanes`] for particles `local..local + W` of the block, in AVX2 registers: the
/// same results, the same findings, the same `false` (nothing written) when the guard
/// finds anything.
///
/// # Safety
/// The CPU must support AVX2.
#[target_feature(enable = "avx2")]
#[inline]
pub(super) unsafe fn lanes(
    b: &mut Block,
    p: &ParticleData,
    c: &FinishConsts,
    local: usize,
    out: &mut Finished,
) -> bool {
    let i = b.first + local;
    let (dt, half) = (_mm256_set1_pd(c.dt), _mm256_set1_pd(0.5 * c.dt));
    let (dt6, half6) = ([dt; 6], [half; 6]);
    let (mul, add) = (|a, b| _mm256_mul_pd(a, b), |a, b| _mm256_add_pd(a, b));
    // integrate::half_kick: (f·(1/m) + g)·½Δt and (½Δt·τ)·(1/I), component by component.
    let (inv_m, inv_i) = (load(p.inv_mass, i), load(p.inv_inertia, i));
    let dv = map2(map2(map2(load3(b.f, local), spread(inv_m), mul), pattern(c.g), add), half6, mul);
    let dw = map2(map2(load3(b.t, local), half6, mul), spread(inv_i), mul);
    let (v_now, w_now) = (map2(load3(b.vel.v(), local), dv, add), map2(load3(b.vel.w(), local), dw, add));
    // integrate::kick_problem: (|v|²·Δt)·Δt ≤ (0.25·r)·r, and a finite ω.
    let speed2 = length_squared(v_now);
    let r = load(p.radius, i);
    let quarter = [_mm256_set1_pd(0.25); 2];
    let room = per2(per2(quarter, r, mul), r, mul);
    let step2 = per2(per2(speed2, [dt; 2], mul), [dt; 2], mul);
    if !all(step2, room, |a, b| _mm256_cmp_pd::<_CMP_LE_OQ>(a, b)) || !moderate(w_now) {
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
    let x_new = map2(load3(p.x, i), map2(v_new, dt6, mul), add);
    let d2 = length_squared(map2(x_new, load3(p.x_ref, i), |a, b| _mm256_sub_pd(a, b)));
    let (lo, hi) = (pattern(c.lo), pattern(c.hi));
    let inside = (0..6).all(|k| {
        let ok =
            _mm256_and_pd(_mm256_cmp_pd::<_CMP_GE_OQ>(x_new[k], lo[k]), _mm256_cmp_pd::<_CMP_LE_OQ>(x_new[k], hi[k]));
        _mm256_movemask_pd(ok) == 0b1111
    });
    if !inside || !moderate(v_new) || !moderate(w_new) {
        return false;
    }
    store3(nb.x, local, x_new);
    store3(nb.v, local, v_new);
    store3(nb.w, local, w_new);
    rest_measures(p, c, i, speed2, w_now, inv_i, out);
    // Every lane passed the box test, so no d² is NaN: the largest in any order.
    let mut d = [0.0; W];
    _mm256_storeu_pd(d.as_mut_ptr(), d2[0]);
    _mm256_storeu_pd(d.as_mut_ptr().add(4), d2[1]);
    out.max_d2 = d.into_iter().fold(out.max_d2, f64::max);
    true
}

/// integrate::kinetic_energy and the speed of slots `i..i + W` (when asked for):
/// (0.5·m)·|v|² + (0.5·|ω|²)/(1/I), added to `out` lane by lane in slot order.
#[inline(always)]
unsafe fn rest_measures(
    p: &ParticleData,
    c: &FinishConsts,
    i: usize,
    speed2: Per,
    w: Flat,
    inv_i: Per,
    out: &mut Finished,
) {
    if !c.rest {
        return;
    }
    let half = [_mm256_set1_pd(0.5); 2];
    let (mul, add) = (|a, b| _mm256_mul_pd(a, b), |a, b| _mm256_add_pd(a, b));
    let ke = per2(
        per2(per2(half, load(p.mass, i), mul), speed2, mul),
        per2(per2(half, length_squared(w), mul), inv_i, |a, b| _mm256_div_pd(a, b)),
        add,
    );
    let (mut e, mut s) = ([0.0; W], [0.0; W]);
    for h in 0..2 {
        _mm256_storeu_pd(e.as_mut_ptr().add(4 * h), ke[h]);
        _mm256_storeu_pd(s.as_mut_ptr().add(4 * h), _mm256_sqrt_pd(speed2[h]));
    }
    out.add_rest(&e, &s);
}
