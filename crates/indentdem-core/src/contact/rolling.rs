//! Rolling friction as a constant directional torque (SPEC §2.4):
//! τ_i = −μ_r·|f_n|·R_i·ω̂_rel, with ω̂_rel the unit vector of ω_i − ω_j.
//!
//! The torque may never reverse the relative rotation within one step: its magnitude
//! is capped so that the change of ω_rel it causes over Δt is at most |ω_rel|.

use crate::math::Vec3;

/// Rolling resistance of one contact. Returns `(m, w_hat)`: the torque on particle i is
/// `−m·R_i·w_hat` and on the partner `+m·R_j·w_hat` (m in N).
///
/// `lever` = R_i/I_i + R_j/I_j [1/(kg·m)] (only R_i/I_i for a wall): how fast a unit of `m`
/// changes ω_rel.
#[inline]
pub fn rolling_resistance(mu_r: f64, f_n_abs: f64, omega_rel: Vec3, dt: f64, lever: f64) -> (f64, Vec3) {
    let w = omega_rel.length();
    if w == 0.0 || mu_r == 0.0 {
        return (0.0, Vec3::ZERO);
    }
    let full = mu_r * f_n_abs;
    // Cap: dt·m·lever ≤ |ω_rel|, so one step cannot reverse the relative rotation.
    let m = if full * (dt * lever) <= w { full } else { w / (dt * lever) };
    (m, omega_rel * (1.0 / w))
}
