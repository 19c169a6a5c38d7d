//! Tangential force: linear spring with history and a sliding limit (SPEC §2.2,
//! paper Eq 7, after Thornton & Yin and Savkoor & Briggs).
//!
//! The spring δ_t is the accumulated tangential displacement at the contact point.
//! Each step it is first rotated into the current tangent plane (keeping its length),
//! then incremented by v_t·Δt. The force on particle i is f_t = −k_t·δ_t − c_t·v_t.
//! When |f_t| exceeds the limit μ(|f_n| + 2|f_cp|) the contact slides: δ_t is rescaled
//! so that k_t·|δ_t| equals the limit and the force is −k_t·δ_t, with no damping.
//! (Choice: the limit is tested on the damped total, so |f_t| never exceeds it.)

use crate::math::Vec3;

/// Update the spring `spring` [m] of a contact with unit normal `n`, tangential relative
/// velocity `v_t` [m/s] over `dt` [s]; returns the tangential force on particle i [N].
#[inline]
pub fn spring_force(spring: &mut Vec3, n: Vec3, v_t: Vec3, dt: f64, k_t: f64, c_t: f64, limit: f64) -> Vec3 {
    // Rotate the stored spring into the current tangent plane, keeping its length.
    let len2 = spring.length_squared();
    if len2 > 0.0 {
        let projected = *spring - n * n.dot(*spring);
        let plen2 = projected.length_squared();
        *spring = if plen2 > 0.0 { projected * (len2 / plen2).sqrt() } else { Vec3::ZERO };
    }
    *spring += v_t * dt;
    let trial = -k_t * *spring - c_t * v_t;
    let trial2 = trial.length_squared();
    if trial2 <= limit * limit {
        return trial;
    }
    // Sliding (Coulomb-type cap): rescale the spring so that its force equals the limit.
    let s_len = spring.length();
    if s_len > 0.0 {
        *spring *= limit / (k_t * s_len);
        -k_t * *spring
    } else {
        trial * (limit / trial2.sqrt())
    }
}
