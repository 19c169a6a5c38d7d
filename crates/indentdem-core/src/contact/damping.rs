//! Viscous dashpot set from the restitution coefficient (SPEC §2.3).
//!
//! β = −ln e / sqrt(ln²e + π²); c = 2β·sqrt(k·m*). For a linear spring–dashpot this
//! gives a normal restitution of exactly e.

/// Damping ratio β from restitution `e` ∈ (0, 1] (dimensionless; e = 1 gives 0).
#[inline]
pub fn damping_ratio(e: f64) -> f64 {
    let l = e.ln();
    -l / (l * l + std::f64::consts::PI * std::f64::consts::PI).sqrt()
}

/// Dashpot coefficient c = 2β·sqrt(k·m*) [N·s/m] for stiffness `k` [N/m] and
/// effective mass `m_eff` [kg].
#[inline]
pub fn dashpot(beta: f64, k: f64, m_eff: f64) -> f64 {
    2.0 * beta * (k * m_eff).sqrt()
}
