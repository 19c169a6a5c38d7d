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
            *v += half * (f[s] * inv_m[s] + g);
            *w += half * torque[s] * inv_i[s];
            *x += dt * *v;
            // One comparison chain catches both: NaN fails every comparison.
            let inside = x.cmpge(lo).all() && x.cmple(hi).all();
            let bad = if inside && (v.element_sum() + w.element_sum()).is_finite() {
                None
            } else if !(is_finite(*x) && is_finite(*v) && is_finite(*w)) {
                Some((s as u32, Problem::NonFinite))
            } else {
                Some((s as u32, Problem::LeftDomain))
            };
            (x.distance_squared(x_ref[s]), bad)
        })
        .reduce(|| (0.0, None), |a, b| (a.0.max(b.0), first(a.1, b.1)))
}

/// Second half kick of one particle with its new force `f` [N] and torque `t` [N·m];
/// returns a problem if its velocities are non-finite or it would move more than half its
/// radius in one step.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn kick_one(
    v: &mut Vec3,
    w: &mut Vec3,
    f: Vec3,
    t: Vec3,
    inv_m: f64,
    inv_i: f64,
    radius: f64,
    dt: f64,
    g: Vec3,
) -> Option<Problem> {
    let half = 0.5 * dt;
    *v += half * (f * inv_m + g);
    *w += half * t * inv_i;
    let speed2 = v.length_squared();
    if speed2 * dt * dt <= 0.25 * radius * radius && w.element_sum().is_finite() {
        None
    } else if !(is_finite(*v) && is_finite(*w)) {
        Some(Problem::NonFinite)
    } else {
        Some(Problem::Runaway)
    }
}

/// Combine two findings, keeping the lowest slot (an exact, order-free reduction).
pub fn first_found(a: Found, b: Found) -> Found {
    first(a, b)
}
