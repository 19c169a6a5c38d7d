//! The full particle–particle law for eight contacts at once, branch-free: every branch
//! of [`super::pasha2014`], [`super::tangential`] and [`super::rolling`] is computed in
//! every lane and the lane's own branch is selected, so lanes hold different contacts on
//! different branches. Lane by lane it performs exactly the operations of
//! [`super::kinematics::particle_pair`] followed by [`super::evaluate_with`], in the same
//! order, so its results are the scalar law's bits (`tests/batched_law_is_the_scalar_law.rs`).
//!
//! Only particle–particle contacts come here: their normal force may be tensile (walls,
//! whose damped force is clipped at zero, keep the scalar path).

use super::lanes::{L, M, V3};

/// Eight pairs as the law reads them (SI units; one pair per lane).
#[derive(Clone, Copy, Debug)]
pub struct PairLanes {
    /// Centre of i [m].
    pub xi: V3,
    /// Centre of j [m].
    pub xj: V3,
    /// Velocity of i [m/s].
    pub vi: V3,
    /// Velocity of j [m/s].
    pub vj: V3,
    /// Angular velocity of i [rad/s].
    pub wi: V3,
    /// Angular velocity of j [rad/s].
    pub wj: V3,
    /// Radius of i [m].
    pub ri: L,
    /// Radius of j [m].
    pub rj: L,
    /// Plastic loading stiffness k_p [N/m].
    pub k_p: L,
    /// Elastic stiffness k_e [N/m].
    pub k_e: L,
    /// 1/k_e [m/N] (the scalar law divides 1 by k_e; the same quotient).
    pub inv_k_e: L,
    /// Plastic-adhesive stiffness k_cp [N/m].
    pub k_cp: L,
    /// Tangential stiffness k_t [N/m].
    pub k_t: L,
    /// Sliding friction coefficient μ.
    pub mu: L,
    /// Rolling friction coefficient μ_r.
    pub mu_r: L,
    /// Pull-off force f_ce [N] (paper Eq 4).
    pub f_ce: L,
    /// Normal dashpot coefficient [N·s/m].
    pub c_n: L,
    /// Tangential dashpot coefficient [N·s/m].
    pub c_t: L,
    /// Rolling lever R_i/I_i + R_j/I_j [1/(kg·m)].
    pub lever: L,
    /// Whether a contact record exists.
    pub active: M,
    /// δ_max of the record [m].
    pub delta_max: L,
    /// Tangential spring of the record, seen from i [m].
    pub spring: V3,
}

/// What the law gives for eight pairs.
#[derive(Clone, Copy, Debug)]
pub struct PairLanesOut {
    /// Lanes that had or made a contact this step (the others are untouched: no record
    /// before or after, outputs stay zero, nothing is written).
    pub touching: M,
    /// Whether the record exists after the step.
    pub active: M,
    /// δ_max after the step [m].
    pub delta_max: L,
    /// Spring after the step [m].
    pub spring: V3,
    /// Force on i [N] (on j it is the negative).
    pub force_i: V3,
    /// Torque on i [N·m].
    pub torque_i: V3,
    /// Torque on j [N·m].
    pub torque_j: V3,
}

/// Evaluate the law on eight pairs over the step `dt` [s].
#[inline(always)]
pub fn evaluate_lanes(p: &PairLanes, dt: f64) -> PairLanesOut {
    let (zero, dt) = (L::zero(), L::splat(dt));
    // Creation rule: a pair without a record touches when |x_i − x_j|² ≤ (r_i + r_j)².
    let d = p.xi - p.xj;
    let d2 = d.length_squared();
    let sum = p.ri + p.rj;
    let touching = p.active | !d2.gt(sum * sum);
    let delta_max0 = p.active.select(p.delta_max, zero);
    let spring0 = p.active.select3(p.spring, V3::zero());

    // Kinematics (kinematics::pair_geometry and particle_pair).
    let dist = d2.sqrt();
    let inv = L::splat(1.0) / dist;
    let n = dist.gt(zero).select3(d.scale(inv), V3::splat(0.0, 0.0, 1.0));
    let overlap = sum - dist;
    let half = L::splat(0.5) * overlap;
    let b_i = (-n).scale(p.ri - half);
    let b_j = n.scale(p.rj - half);
    let v_rel = (p.vi + p.wi.cross(b_i)) - (p.vj + p.wj.cross(b_j));
    let vn_signed = v_rel.dot(n);
    let v_n = -vn_signed;
    let v_t = v_rel - n.scale(vn_signed);
    let w_rel = p.wi - p.wj;

    // Normal force, paper Fig 1 / Eqs 4–6 (pasha2014::PashaNormal::force and ::lines).
    let loading = overlap.ge(delta_max0);
    let dm = loading.select(overlap, delta_max0);
    let f_max = p.k_p * dm - L::splat(8.0 / 9.0) * p.f_ce;
    let delta_p = dm - f_max * p.inv_k_e;
    let f_cp = p.f_ce + p.k_cp * delta_p;
    let delta_cp = delta_p - f_cp * p.inv_k_e;
    let delta_fp = delta_cp - L::splat(4.0 / 9.0) * f_cp * p.inv_k_e;
    let elastic = overlap.ge(delta_cp);
    let adhesive = overlap.ge(delta_fp);
    let f_elastic = p.k_e * (overlap - delta_p);
    let f_adhesive = -f_cp - p.k_e * (overlap - delta_cp);
    let force = loading.select(f_max, elastic.select(f_elastic, adhesive.select(f_adhesive, zero)));
    let detached = !loading & !elastic & !adhesive;
    let delete_below = delta_fp.lt(zero).select(delta_fp, zero); // min(δ_fp, 0)
    let delete = detached & overlap.lt(delete_below);

    // Dashpot (SPEC §2.3) and the sliding limit μ(|f_n| + 2|f_cp|) (paper Eq 7).
    let f_normal = force + p.c_n * v_n;
    let limit = p.mu * (force.abs() + L::splat(2.0) * f_cp.abs());

    // Tangential spring (tangential::spring_force): rotate into the tangent plane keeping
    // the length, add v_t·Δt, cap at the limit.
    let len2 = spring0.length_squared();
    let projected = spring0 - n.scale(n.dot(spring0));
    let plen2 = projected.length_squared();
    let rotated =
        len2.gt(zero).select3(plen2.gt(zero).select3(projected.scale((len2 / plen2).sqrt()), V3::zero()), spring0);
    let spring = rotated + v_t.scale(dt);
    let trial = spring.scale(-p.k_t) - v_t.scale(p.c_t);
    let trial2 = trial.length_squared();
    let slide = !trial2.le(limit * limit);
    let (tangential, spring) = if (slide & touching & !detached).any() {
        let s_len = spring.length_squared().sqrt();
        let slid = spring.scale(limit / (p.k_t * s_len));
        let has_len = s_len.gt(zero);
        let capped = has_len.select3(slid.scale(-p.k_t), trial.scale(limit / trial2.sqrt()));
        (slide.select3(capped, trial), (slide & has_len).select3(slid, spring))
    } else {
        (trial, spring)
    };

    // Rolling torque (rolling::rolling_resistance), capped so ω_rel cannot reverse.
    let w = w_rel.length_squared().sqrt();
    let full = p.mu_r * force.abs();
    let dl = dt * p.lever;
    let none = w.eq(zero) | p.mu_r.eq(zero);
    let roll = none.select(zero, (full * dl).le(w).select(full, w / dl));
    let axis = none.select3(V3::zero(), w_rel.scale(L::splat(1.0) / w));

    let force_i = n.scale(f_normal) + tangential;
    let torque_i = b_i.cross(tangential) - axis.scale(roll * p.ri);
    let torque_j = b_j.cross(-tangential) + axis.scale(roll * p.rj);
    PairLanesOut {
        touching,
        active: touching & !delete,
        delta_max: delete.select(zero, dm),
        spring: detached.select3(V3::zero(), spring),
        force_i: detached.select3(V3::zero(), force_i),
        torque_i: detached.select3(V3::zero(), torque_i),
        torque_j: detached.select3(V3::zero(), torque_j),
    }
}

/// The constants of one particle–particle parameter set as the batched law reads them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawConsts {
    /// k_p [N/m].
    pub k_p: f64,
    /// k_e [N/m].
    pub k_e: f64,
    /// 1/k_e [m/N].
    pub inv_k_e: f64,
    /// k_cp [N/m].
    pub k_cp: f64,
    /// k_t [N/m].
    pub k_t: f64,
    /// μ.
    pub mu: f64,
    /// μ_r.
    pub mu_r: f64,
}

impl LawConsts {
    /// From resolved parameters; `None` for a non-tensile (wall) parameter set, which this
    /// law does not implement.
    pub fn new(p: &crate::materials::ContactParams) -> Option<Self> {
        p.tensile.then_some(LawConsts {
            k_p: p.k_p,
            k_e: p.k_e,
            inv_k_e: 1.0 / p.k_e,
            k_cp: p.k_cp,
            k_t: p.k_t,
            mu: p.mu,
            mu_r: p.mu_r,
        })
    }
}
