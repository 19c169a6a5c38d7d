//! One contact of the full law: Pasha 2014 normal force + dashpot + tangential spring
//! with sliding limit + rolling torque, composed with explicit data flow.

use super::damping::dashpot;
use super::kinematics::ContactKinematics;
use super::pasha2014::{Branch, PashaNormal};
use super::rolling::rolling_resistance;
use super::tangential::spring_force;
use crate::materials::ContactParams;
use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// Per-contact history: created on first touch, deleted on detachment, checkpointed.
/// `repr(C)`: the pair pass reads δ_max and the spring's x, y, z as one 256-bit row
/// (`neighbor::pair_kernel`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[repr(C)]
pub struct ContactHistory {
    /// Largest overlap reached, δ_max [m].
    pub delta_max: f64,
    /// Tangential spring δ_t [m], seen from particle i (the lower storage slot).
    pub spring: Vec3,
}

/// What one contact exerts on particle i this step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactOutput {
    /// Total force on i (normal incl. damping + tangential) [N].
    pub force: Vec3,
    /// Tangential part of `force` [N] (the only part with a lever arm).
    pub tangential: Vec3,
    /// Elasto-plastic normal force without damping [N] (> 0 repulsive).
    pub normal: f64,
    /// Rolling resistance magnitude m [N]: torque −m·R_i·axis on i, +m·R_j·axis on j.
    pub roll: f64,
    /// Unit axis of the relative rotation (zero if none).
    pub roll_axis: Vec3,
    /// False when the contact record must be deleted.
    pub alive: bool,
}

/// Constants of one pair, computed once per neighbour-list build (they depend only on the
/// two particles and their materials). `repr(C)`: the pair pass reads the four as one
/// 256-bit row, in this order (`neighbor::pair_kernel`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct PairConst {
    /// JKR pull-off force f_ce = (3/2)·π·R*·Γ [N] (paper Eq 4).
    pub f_ce: f64,
    /// Normal dashpot coefficient c_n = 2β·sqrt(k_e·m*) [N·s/m] (SPEC §2.3).
    pub c_n: f64,
    /// Tangential dashpot coefficient c_t = 2β·sqrt(k_t·m*) [N·s/m].
    pub c_t: f64,
    /// R_i/I_i + R_j/I_j [1/(kg·m)]: how fast a rolling resistance changes ω_rel.
    pub lever: f64,
}

impl PairConst {
    /// Constants for reduced radius `r_eff` R* [m], effective mass `m_eff` m* [kg] and
    /// `lever` [1/(kg·m)].
    #[inline]
    pub fn new(p: &ContactParams, r_eff: f64, m_eff: f64, lever: f64) -> Self {
        PairConst {
            f_ce: p.f_ce_per_r * r_eff,
            c_n: dashpot(p.beta, p.k_e, m_eff),
            c_t: dashpot(p.beta, p.k_t, m_eff),
            lever,
        }
    }

    /// Constants of a particle pair from the two radii [m], masses [kg] and inverse moments
    /// of inertia [1/(kg·m²)]: R* = r_i·r_j/(r_i + r_j) (paper Eq 5), m* = m_i·m_j/(m_i + m_j)
    /// and the lever r_i/I_i + r_j/I_j.
    #[inline]
    pub fn of_pair(
        p: &ContactParams,
        (r_i, r_j): (f64, f64),
        (m_i, m_j): (f64, f64),
        (inv_inertia_i, inv_inertia_j): (f64, f64),
    ) -> Self {
        let lever = r_i * inv_inertia_i + r_j * inv_inertia_j;
        PairConst::new(p, r_i * r_j / (r_i + r_j), m_i * m_j / (m_i + m_j), lever)
    }
}

/// Evaluate one existing contact. `r_eff` R* [m], `m_eff` m* [kg], `lever` R_i/I_i + R_j/I_j
/// [1/(kg·m)], `dt` [s]. Updates `h` (δ_max and the tangential spring).
#[inline]
pub fn evaluate(
    p: &ContactParams,
    k: &ContactKinematics,
    r_eff: f64,
    m_eff: f64,
    lever: f64,
    dt: f64,
    h: &mut ContactHistory,
) -> ContactOutput {
    evaluate_with(p, k, &PairConst::new(p, r_eff, m_eff, lever), dt, h)
}

/// [`evaluate`] with the pair's constants precomputed (the form the step loop uses).
#[inline]
pub fn evaluate_with(
    p: &ContactParams,
    k: &ContactKinematics,
    c: &PairConst,
    dt: f64,
    h: &mut ContactHistory,
) -> ContactOutput {
    let law = PashaNormal { k_p: p.k_p, k_e: p.k_e, k_cp: p.k_cp, f_ce: c.f_ce };
    let n = law.force(k.overlap, &mut h.delta_max);
    if n.branch == Branch::Detached {
        // Branch 4: no force, friction, damping or rolling; the spring is reset.
        h.spring = Vec3::ZERO;
        return ContactOutput { alive: !n.delete, ..Default::default() };
    }
    // SPEC §2.3 dashpot, added to the elasto-plastic force while attached.
    let mut f_normal = n.force + c.c_n * k.v_n;
    if !p.tensile {
        f_normal = f_normal.max(0.0); // walls: the normal force never becomes tensile
    }
    // SPEC §2.2 / paper Eq 7: sliding limit μ(|f_n| + 2|f_cp|), elasto-plastic force only.
    let limit = p.mu * (n.force.abs() + 2.0 * n.pull_off.abs());
    let tangential = spring_force(&mut h.spring, k.normal, k.v_t, dt, p.k_t, c.c_t, limit);
    // SPEC §2.4 rolling torque.
    let (roll, roll_axis) = rolling_resistance(p.mu_r, n.force.abs(), k.omega_rel, dt, c.lever);
    ContactOutput { force: k.normal * f_normal + tangential, tangential, normal: n.force, roll, roll_axis, alive: true }
}
