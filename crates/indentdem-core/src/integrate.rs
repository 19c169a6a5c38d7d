//! Velocity Verlet for translation and rotation of spheres (SPEC §2.6); gravity acts on
//! particles only. Each pass also checks the state, so a blow-up stops the run at the
//! step it happens (the instability guard).
//!
//! Step: v ← v + ½Δt·(f/m + g), ω ← ω + ½Δt·τ/I, x ← x + Δt·v, new forces, then the
//! second half kick with the new forces.

use crate::math::{is_finite, Vec3};
use crate::particles::Particles;
use rayon::prelude::*;

/// What the guard found wrong with a particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Problem {
    /// Position, velocity or angular velocity is NaN or infinite.
    NonFinite,
    /// The centre left the domain box.
    LeftDomain,
    /// The particle moves more than half its radius in one step.
    Runaway,
}

/// The first (lowest-slot) problem of a pass: `(slot, problem)`.
pub type Found = Option<(u32, Problem)>;

fn first(a: Found, b: Found) -> Found {
    match (a, b) {
        (Some(x), Some(y)) => Some(if x.0 <= y.0 { x } else { y }),
        (x, None) => x,
        (None, y) => y,
    }
}

const MIN_LEN: usize = 1024;

/// The half kick of one particle with force `f` [N] and torque `t` [N·m]: the velocity
/// increment ½Δt·(f/m + g) [m/s] and the angular one ½Δt·τ/I [rad/s] (`half` = ½Δt [s]).
/// Both half kicks of a step add these same values, so a pass that does the second half
/// kick of one step and the first of the next gives the bits of two passes.
#[inline(always)]
pub fn half_kick(f: Vec3, t: Vec3, inv_m: f64, inv_i: f64, half: f64, g: Vec3) -> (Vec3, Vec3) {
    (half * (f * inv_m + g), half * t * inv_i)
}

/// The guard after a drift: a non-finite state, or a centre outside `[lo, hi]`.
#[inline(always)]
fn drift_problem(x: Vec3, v: Vec3, w: Vec3, lo: Vec3, hi: Vec3) -> Option<Problem> {
    // One comparison chain catches both: NaN fails every comparison.
    let inside = x.cmpge(lo).all() && x.cmple(hi).all();
    if inside && (v.element_sum() + w.element_sum()).is_finite() {
        None
    } else if !(is_finite(x) && is_finite(v) && is_finite(w)) {
        Some(Problem::NonFinite)
    } else {
        Some(Problem::LeftDomain)
    }
}

/// The guard after the second half kick: non-finite velocities, or a particle of radius
/// `radius` [m] that would move more than half its radius in one step of `dt` [s].
#[inline(always)]
pub fn kick_problem(v: Vec3, w: Vec3, radius: f64, dt: f64) -> Option<Problem> {
    let speed2 = v.length_squared();
    if speed2 * dt * dt <= 0.25 * radius * radius && w.element_sum().is_finite() {
        None
    } else if !(is_finite(v) && is_finite(w)) {
        Some(Problem::NonFinite)
    } else {
        Some(Problem::Runaway)
    }
}

/// Kinetic energy of one particle, translational + rotational [J].
#[inline(always)]
pub fn kinetic_energy(mass: f64, inv_inertia: f64, v: Vec3, w: Vec3) -> f64 {
    0.5 * mass * v.length_squared() + 0.5 * w.length_squared() / inv_inertia
}

/// The first half kick by `(dv, dw)` (from [`half_kick`]) and the drift over `dt` [s] of
/// one particle, in place. Returns its squared displacement from `x_ref` [m²] and what the
/// guard finds for the box `(lo, hi)`. The one implementation of step 1, for
/// [`kick_drift`] and for a pass that runs ahead.
#[inline(always)]
pub fn kick_drift_one(
    (x, v, w): (&mut Vec3, &mut Vec3, &mut Vec3),
    (dv, dw): (Vec3, Vec3),
    dt: f64,
    x_ref: Vec3,
    (lo, hi): (Vec3, Vec3),
) -> (f64, Option<Problem>) {
    *v += dv;
    *w += dw;
    *x += dt * *v;
    (x.distance_squared(x_ref), drift_problem(*x, *v, *w, lo, hi))
}

/// First half kick and drift. Returns the largest squared displacement since the last
/// neighbour-list build [m²] and the first particle that is non-finite or outside `[lo, hi]`.
pub fn kick_drift(p: &mut Particles, x_ref: &[Vec3], dt: f64, g: Vec3, lo: Vec3, hi: Vec3) -> (f64, Found) {
    let half = 0.5 * dt;
    let (f, torque, inv_m, inv_i) = (&p.f, &p.torque, &p.inv_mass, &p.inv_inertia);
    p.x.par_iter_mut()
        .zip(p.v.par_iter_mut())
        .zip(p.omega.par_iter_mut())
        .enumerate()
        .with_min_len(MIN_LEN)
        .map(|(s, ((x, v), w))| {
            let kick = half_kick(f[s], torque[s], inv_m[s], inv_i[s], half, g);
            let (d2, pb) = kick_drift_one((x, v, w), kick, dt, x_ref[s], (lo, hi));
            (d2, pb.map(|pb| (s as u32, pb)))
        })
        .reduce(|| (0.0, None), |a, b| (a.0.max(b.0), first(a.1, b.1)))
}

/// Combine two findings, keeping the lowest slot (an exact, order-free reduction).
pub fn first_found(a: Found, b: Found) -> Found {
    first(a, b)
}
