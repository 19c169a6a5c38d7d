//! Step 7 of a step for one block of particles, once its force and torque sums are
//! complete: the second half kick with its guard, what the at-rest condition reads, and,
//! when the step runs ahead, the next step's first half kick and drift with its guard
//! (see `World::finish`).
//!
//! Particles go eight at a time through lanes ([`crate::contact::lanes`]), which perform
//! lane by lane exactly the scalar operations of [`crate::integrate`], so the bits are the
//! scalar path's. A group of eight in which the guard finds anything is done again by the
//! scalar path, which then reports the first problem; so is the tail of a block. Sums and
//! maxima over the particles are taken in slot order either way.
//!
//! The same code is compiled for AVX-512, for AVX2 and portably, chosen by the world's
//! [`PairKernel`], as for the pair pass. The AVX-512 and AVX2 compilations do their
//! eight with [`avx512::lanes`] and [`avx2::lanes`] instead, on the vector arrays as they
//! lie in memory (no transposes into lanes); the same bits. Side by side on the 29 000
//! bed (`benches/ab_steps.sh`, 8 rounds each) that made step 7 0.655x as long with
//! AVX-512 and 0.684x with AVX2. In the first 20 000 steps of the quick preset's settle
//! (3 000 particles falling, few contacts) step 7 took 0.75 s against 2.23 s (one run
//! each, AVX-512), when it had been 57 % of the step.

use crate::contact::lanes::{L, M, V3, W};
use crate::integrate::{self, Found};
use crate::math::Vec3;
use crate::neighbor::PairKernel;
use std::array::from_fn;

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;

/// The settings step 7 reads (SI units).
#[derive(Clone, Copy)]
pub(crate) struct FinishConsts {
    /// Time step [s].
    pub dt: f64,
    /// Gravity [m/s²].
    pub g: Vec3,
    /// Domain box, lower corner [m].
    pub lo: Vec3,
    /// Domain box, upper corner [m].
    pub hi: Vec3,
    /// Whether to measure the kinetic energy and the largest speed.
    pub rest: bool,
}

/// The per-particle arrays step 7 reads (slot order, whole arrays).
#[derive(Clone, Copy)]
pub(crate) struct ParticleData<'a> {
    /// Positions [m].
    pub x: &'a [Vec3],
    /// Positions at the last neighbour-list build [m].
    pub x_ref: &'a [Vec3],
    /// Masses [kg].
    pub mass: &'a [f64],
    /// 1 / mass [1/kg].
    pub inv_mass: &'a [f64],
    /// 1 / moment of inertia [1/(kg·m²)].
    pub inv_inertia: &'a [f64],
    /// Radii [m].
    pub radius: &'a [f64],
}

/// One block of the next step's state, written by step 7 when it runs ahead.
pub(crate) struct NextBlock<'a> {
    /// Positions after the drift [m].
    pub x: &'a mut [Vec3],
    /// Velocities after the first half kick [m/s].
    pub v: &'a mut [Vec3],
    /// Angular velocities after the first half kick [rad/s].
    pub w: &'a mut [Vec3],
}

/// A block's velocities: kicked in place, or only read when the step runs ahead and the
/// next step's state goes to `next` (so a pass that reads every particle's velocity, the
/// pair pass, can run beside it: see `World::pairs_then_finish`).
pub(crate) enum Velocities<'a> {
    /// Velocities [m/s] and angular velocities [rad/s], updated by the kick.
    Kick { v: &'a mut [Vec3], w: &'a mut [Vec3] },
    /// Velocities [m/s] and angular velocities [rad/s], read, and the next step's state.
    Ahead { v: &'a [Vec3], w: &'a [Vec3], next: NextBlock<'a> },
}

impl Velocities<'_> {
    /// Velocities [m/s].
    pub fn v(&self) -> &[Vec3] {
        match self {
            Velocities::Kick { v, .. } => v,
            Velocities::Ahead { v, .. } => v,
        }
    }

    /// Angular velocities [rad/s].
    pub fn w(&self) -> &[Vec3] {
        match self {
            Velocities::Kick { w, .. } => w,
            Velocities::Ahead { w, .. } => w,
        }
    }
}

/// One block: slot of its first particle, its finished sums [N, N·m], and its velocities
/// (updated by the kick unless the step runs ahead, see [`Velocities`]).
pub(crate) struct Block<'a> {
    /// Slot of the block's first particle.
    pub first: usize,
    /// Force sums [N].
    pub f: &'a [Vec3],
    /// Torque sums [N·m].
    pub t: &'a [Vec3],
    /// Velocities, and where the next step's state goes when the step runs ahead.
    pub vel: Velocities<'a>,
}

/// What step 7 found: the guard's first problem after the second half kick and after the
/// next step's drift (when run ahead), that drift's largest squared displacement since the
/// last build [m²], and the kinetic energy [J] and largest speed [m/s] after the kick (when
/// asked for).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Finished {
    pub kick: Found,
    pub drift: Found,
    pub max_d2: f64,
    pub kinetic_energy: f64,
    pub max_speed: f64,
}

impl Finished {
    /// Add eight particles' kinetic energies [J] and speeds [m/s] (slots in lane order),
    /// one at a time in slot order, so the energy has the bits of the scalar path's sum.
    #[inline(always)]
    fn add_rest(&mut self, kinetic_energy: &[f64; W], speed: &[f64; W]) {
        for l in 0..W {
            self.kinetic_energy += kinetic_energy[l];
            self.max_speed = self.max_speed.max(speed[l]);
        }
    }

    /// Two blocks' findings, `self` the earlier (the energy is summed in block order).
    pub fn then(self, b: Finished) -> Finished {
        Finished {
            kick: integrate::first_found(self.kick, b.kick),
            drift: integrate::first_found(self.drift, b.drift),
            max_d2: self.max_d2.max(b.max_d2),
            kinetic_energy: self.kinetic_energy + b.kinetic_energy,
            max_speed: self.max_speed.max(b.max_speed),
        }
    }
}

/// Step 7 for block `b`, compiled as `kernel` (which must be [`PairKernel::available`]).
pub(crate) fn finish_block(kernel: PairKernel, b: &mut Block, p: &ParticleData, c: &FinishConsts) -> Finished {
    match kernel {
        // SAFETY: the world only holds a kernel this CPU supports.
        #[cfg(target_arch = "x86_64")]
        PairKernel::Avx512 => unsafe { block_avx512(b, p, c) },
        #[cfg(target_arch = "x86_64")]
        PairKernel::Avx2 => unsafe { block_avx2(b, p, c) },
        _ => block::<LANES>(b, p, c),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
unsafe fn block_avx512(b: &mut Block, p: &ParticleData, c: &FinishConsts) -> Finished {
    block::<AVX512>(b, p, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn block_avx2(b: &mut Block, p: &ParticleData, c: &FinishConsts) -> Finished {
    block::<AVX2>(b, p, c)
}

/// How [`block`] does its groups of eight: [`SCALAR`] one by one (only in the tests, which
/// compare the paths), [`LANES`] through [`lanes`], [`AVX2`] and [`AVX512`] through
/// [`avx2::lanes`] and [`avx512::lanes`] (only in those compilations).
const SCALAR: u8 = 0;
const LANES: u8 = 1;
const AVX2: u8 = 2;
const AVX512: u8 = 3;

/// Step 7 for block `b`, eight at a time where the guard allows, by `PATH` (see [`LANES`]).
#[inline(always)]
fn block<const PATH: u8>(b: &mut Block, p: &ParticleData, c: &FinishConsts) -> Finished {
    let n = b.f.len();
    assert!(b.t.len() == n && b.vel.v().len() == n && b.vel.w().len() == n);
    assert!(b.first + n <= p.x.len().min(p.x_ref.len()).min(p.radius.len()));
    assert!(b.first + n <= p.mass.len().min(p.inv_mass.len()).min(p.inv_inertia.len()));
    if let Velocities::Ahead { next: nb, .. } = &b.vel {
        assert!(nb.x.len() == n && nb.v.len() == n && nb.w.len() == n);
    }
    let mut out = Finished::default();
    let mut local = 0;
    while PATH != SCALAR && local + W <= n {
        let done = match PATH {
            // SAFETY: these paths are taken only in the AVX2 and AVX-512 compilations, which
            // run only where the CPU has them (`PairKernel::available`).
            #[cfg(target_arch = "x86_64")]
            AVX2 => unsafe { avx2::lanes(b, p, c, local, &mut out) },
            #[cfg(target_arch = "x86_64")]
            AVX512 => unsafe { avx512::lanes(b, p, c, local, &mut out) },
            _ => lanes(b, p, c, local, &mut out),
        };
        if !done {
            for l in local..local + W {
                one(b, p, c, l, &mut out);
            }
        }
        local += W;
    }
    for l in local..n {
        one(b, p, c, l, &mut out);
    }
    out
}

/// Particle `local` of the block, scalar (the reference for [`lanes`]).
#[inline(always)]
fn one(b: &mut Block, p: &ParticleData, c: &FinishConsts, local: usize, out: &mut Finished) {
    let i = b.first + local;
    let (dv, dw) = integrate::half_kick(b.f[local], b.t[local], p.inv_mass[i], p.inv_inertia[i], 0.5 * c.dt, c.g);
    let (v_now, w_now) = (b.vel.v()[local] + dv, b.vel.w()[local] + dw);
    let pb = integrate::kick_problem(v_now, w_now, p.radius[i], c.dt);
    out.kick = integrate::first_found(out.kick, pb.map(|pb| (i as u32, pb)));
    if c.rest {
        out.kinetic_energy += integrate::kinetic_energy(p.mass[i], p.inv_inertia[i], v_now, w_now);
        out.max_speed = out.max_speed.max(v_now.length());
    }
    match &mut b.vel {
        Velocities::Kick { v, w } => (v[local], w[local]) = (v_now, w_now),
        Velocities::Ahead { next: nb, .. } => {
            // The next step's first half kick and drift (step 1).
            let (mut x_new, mut v_new, mut w_new) = (p.x[i], v_now, w_now);
            let state = (&mut x_new, &mut v_new, &mut w_new);
            let (d2, pb) = integrate::kick_drift_one(state, (dv, dw), c.dt, p.x_ref[i], (c.lo, c.hi));
            (nb.x[local], nb.v[local], nb.w[local]) = (x_new, v_new, w_new);
            out.max_d2 = out.max_d2.max(d2);
            out.drift = integrate::first_found(out.drift, pb.map(|pb| (i as u32, pb)));
        }
    }
}

/// Particles `local..local + W` of the block in lanes, with the operations of [`one`] in
/// the same order. Returns false, having written nothing, when the guard finds anything
/// in them (the scalar path then does them and names the problem).
#[inline(always)]
fn lanes(b: &mut Block, p: &ParticleData, c: &FinishConsts, local: usize, out: &mut Finished) -> bool {
    let i = b.first + local;
    let (dt, half) = (L::splat(c.dt), L::splat(0.5 * c.dt));
    // integrate::half_kick: ½Δt·(f/m + g) as half * (f * inv_m + g), and (half * t) * inv_i.
    let (inv_m, inv_i) = (load(p.inv_mass, i), load(p.inv_inertia, i));
    let g = V3::splat(c.g.x, c.g.y, c.g.z);
    let dv = (load3(b.f, local).scale(inv_m) + g).scale(half);
    let dw = load3(b.t, local).scale(half).scale(inv_i);
    let (v_now, w_now) = (load3(b.vel.v(), local) + dv, load3(b.vel.w(), local) + dw);
    // integrate::kick_problem: speed²·Δt·Δt ≤ 0.25·r·r, and a finite ω.
    let speed2 = v_now.length_squared();
    let r = load(p.radius, i);
    let kick_ok = (speed2 * dt * dt).le(L::splat(0.25) * r * r) & finite(sum(w_now));
    if !all(kick_ok) {
        return false;
    }
    let nb = match &mut b.vel {
        Velocities::Kick { v, w } => {
            store3(v, local, v_now);
            store3(w, local, w_now);
            rest_measures(p, c, i, (speed2, w_now, inv_i), out);
            return true;
        }
        Velocities::Ahead { next, .. } => next,
    };
    // integrate::kick_drift_one and its guard: inside [lo, hi] and finite v, ω.
    let (v_new, w_new) = (v_now + dv, w_now + dw);
    let x_new = load3(p.x, i) + v_new.scale(dt);
    let d = x_new - load3(p.x_ref, i);
    let d2 = d.length_squared();
    let (lo, hi) = (c.lo, c.hi);
    let inside = x_new.x.ge(L::splat(lo.x))
        & x_new.y.ge(L::splat(lo.y))
        & x_new.z.ge(L::splat(lo.z))
        & x_new.x.le(L::splat(hi.x))
        & x_new.y.le(L::splat(hi.y))
        & x_new.z.le(L::splat(hi.z));
    if !all(inside & finite(sum(v_new) + sum(w_new))) {
        return false;
    }
    store3(nb.x, local, x_new);
    store3(nb.v, local, v_new);
    store3(nb.w, local, w_new);
    rest_measures(p, c, i, (speed2, w_now, inv_i), out);
    for l in 0..W {
        out.max_d2 = out.max_d2.max(d2.0[l]);
    }
    true
}

/// integrate::kinetic_energy and the speed of slots `i..i + W` from the lanes of |v|²
/// (the kick guard's), ω and 1/I, added to `out` lane by lane in slot order (when asked for).
#[inline(always)]
fn rest_measures(p: &ParticleData, c: &FinishConsts, i: usize, (v2, w, inv_i): (L, V3, L), out: &mut Finished) {
    if !c.rest {
        return;
    }
    let half = L::splat(0.5);
    let ke = half * load(p.mass, i) * v2 + half * w.length_squared() / inv_i;
    out.add_rest(&ke.0, &v2.sqrt().0);
}

/// `(x + y) + z` of each lane, as `DVec3::element_sum`.
#[inline(always)]
fn sum(v: V3) -> L {
    v.x + v.y + v.z
}

/// Lanes that are neither infinite nor NaN, as `f64::is_finite`.
#[inline(always)]
fn finite(a: L) -> M {
    a.abs().lt(L::splat(f64::INFINITY))
}

#[inline(always)]
fn all(m: M) -> bool {
    !(!m).any()
}

/// `a[at..at + W]` as lanes.
#[inline(always)]
fn load(a: &[f64], at: usize) -> L {
    L(*a[at..].first_chunk::<W>().expect("W slots from at"))
}

/// `a[at..at + W]` as lanes of vectors.
#[inline(always)]
fn load3(a: &[Vec3], at: usize) -> V3 {
    let a = a[at..].first_chunk::<W>().expect("W slots from at");
    V3 { x: L(from_fn(|l| a[l].x)), y: L(from_fn(|l| a[l].y)), z: L(from_fn(|l| a[l].z)) }
}

/// Lanes `v` into `a[at..at + W]`.
#[inline(always)]
fn store3(a: &mut [Vec3], at: usize, v: V3) {
    let a = a[at..].first_chunk_mut::<W>().expect("W slots from at");
    for (l, a) in a.iter_mut().enumerate() {
        *a = Vec3::new(v.x.0[l], v.y.0[l], v.z.0[l]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{seeded_rng, uniform};
    use crate::integrate::Problem;

    /// 43 particles of random state (so five groups of eight and a tail), with the given
    /// slots made bad, finished by lanes and by the scalar path alone: the same bits.
    fn compare(bad: &[(usize, &str)], ahead: bool, rest: bool) -> Finished {
        let n = 43;
        let mut rng = seeded_rng(5);
        let mut r = |s: f64| (2.0 * uniform(&mut rng) - 1.0) * s;
        let mut v3 = |s: f64| (0..n).map(|_| Vec3::new(r(s), r(s), r(s))).collect::<Vec<_>>();
        // Kicks of the size of the velocities, so that every rounding shows.
        let (mut x, x_ref, f, t, mut v, w) = (v3(1e-2), v3(1e-2), v3(10.0), v3(100.0), v3(0.1), v3(1.0));
        let scalars = |lo: f64, s: f64, rng: &mut rand_chacha::ChaCha8Rng| {
            (0..n).map(|_| lo + s * uniform(rng)).collect::<Vec<_>>()
        };
        let mut rng = seeded_rng(6);
        let (mass, radius) = (scalars(1e-6, 1e-6, &mut rng), scalars(4e-4, 2e-4, &mut rng));
        let inv_inertia = scalars(1e5, 1e6, &mut rng);
        let inv_mass: Vec<f64> = mass.iter().map(|m| 1.0 / m).collect();
        for &(slot, what) in bad {
            match what {
                "nan" => v[slot].y = f64::NAN,
                "fast" => v[slot].x = 1e5,
                "outside" => x[slot].z = 0.05,
                _ => unreachable!(),
            }
        }
        let c = FinishConsts {
            dt: 1e-7,
            g: Vec3::new(0.0, 0.0, -9.81),
            lo: Vec3::splat(-0.02),
            hi: Vec3::splat(0.02),
            rest,
        };
        let p = ParticleData {
            x: &x,
            x_ref: &x_ref,
            mass: &mass,
            inv_mass: &inv_mass,
            inv_inertia: &inv_inertia,
            radius: &radius,
        };
        let bits = |s: &[Vec<Vec3>; 5]| -> Vec<u64> {
            s.iter().flatten().flat_map(|v| v.to_array()).map(f64::to_bits).collect()
        };
        let findings = |o: &Finished| [o.max_d2, o.kinetic_energy, o.max_speed].map(f64::to_bits);
        // The scalar path alone, then the lanes of every compilation this CPU runs.
        let run = |kernel: Option<PairKernel>| {
            let (mut v, mut w) = (v.clone(), w.clone());
            let (mut nx, mut nv, mut nw) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n], vec![Vec3::ZERO; n]);
            let vel = if ahead {
                Velocities::Ahead { v: &v, w: &w, next: NextBlock { x: &mut nx, v: &mut nv, w: &mut nw } }
            } else {
                Velocities::Kick { v: &mut v, w: &mut w }
            };
            let mut b = Block { first: 0, f: &f, t: &t, vel };
            let out = match kernel {
                Some(k) => finish_block(k, &mut b, &p, &c),
                None => block::<SCALAR>(&mut b, &p, &c),
            };
            (out, [v, w, nx, nv, nw])
        };
        let (b, sb) = run(None);
        for k in PairKernel::ALL.into_iter().filter(|k| k.available()) {
            let (a, sa) = run(Some(k));
            assert_eq!(bits(&sa), bits(&sb), "{k:?}: state, ahead {ahead}, rest {rest}, bad {bad:?}");
            assert_eq!((a.kick, a.drift), (b.kick, b.drift), "{k:?}");
            assert_eq!(findings(&a), findings(&b), "{k:?}: findings, ahead {ahead}, rest {rest}, bad {bad:?}");
        }
        b
    }

    #[test]
    fn lanes_give_the_scalar_bits_and_findings() {
        for ahead in [false, true] {
            for rest in [false, true] {
                let out = compare(&[], ahead, rest);
                assert!(out.kick.is_none() && out.drift.is_none());
                assert_eq!(out.kinetic_energy > 0.0, rest);
                // A bad particle in a group of eight, and one in the tail.
                let out = compare(&[(19, "nan"), (41, "fast")], ahead, rest);
                assert_eq!(out.kick, Some((19, Problem::NonFinite)));
                let out = compare(&[(12, "fast")], ahead, rest);
                assert_eq!(out.kick, Some((12, Problem::Runaway)));
            }
        }
        let out = compare(&[(30, "outside"), (33, "outside")], true, false);
        assert_eq!(out.drift, Some((30, Problem::LeftDomain)));
        assert!(out.kick.is_none());
    }
}
