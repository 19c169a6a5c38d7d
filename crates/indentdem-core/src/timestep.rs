//! The time step of the paper (Eqs 12–15): Δt = ζ·sqrt(m*/k*), with m* = m_smallest/2
//! (the equivalent mass of two of the smallest particles, Eq 13) and k* = k_largest/2
//! (the equivalent of two of the largest stiffnesses, Eq 14).

/// Critical time step sqrt(m*/k*) [s] for the smallest particle mass [kg] and the
/// largest stiffness [N/m] in the system (paper Eq 12).
pub fn critical_time_step(m_smallest: f64, k_largest: f64) -> f64 {
    ((0.5 * m_smallest) / (0.5 * k_largest)).sqrt()
}

/// Δt = ζ·sqrt(m*/k*) [s] (paper Eq 15).
pub fn time_step(zeta: f64, m_smallest: f64, k_largest: f64) -> f64 {
    zeta * critical_time_step(m_smallest, k_largest)
}
