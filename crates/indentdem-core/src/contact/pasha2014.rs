//! Normal force of the linear elasto-plastic adhesive model of Pasha et al. (2014),
//! the special case used by the paper (its section 2, Fig 1, Eqs 4–6).
//!
//! Reference: M. Pasha, S. Dogru, A. Hassanpour, M. Ghadiri, "A linear model of
//! elasto-plastic and adhesive contact deformation", Granular Matter 16 (2014)
//! 151–162; the branch-by-branch definition is restated in
//! `docs/theory/contact-model.md`.
//!
//! Sign conventions: overlap δ > 0 when the surfaces interpenetrate, δ < 0 for a
//! gap (an adhesive neck); force f > 0 is repulsive. The only state is δ_max,
//! the largest overlap the contact has reached (0 when it is created).

/// Parameters of the normal law for one contact (stiffnesses in N/m, force in N).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PashaNormal {
    /// Plastic loading stiffness k_p [N/m].
    pub k_p: f64,
    /// Elastic unloading/reloading stiffness k_e [N/m].
    pub k_e: f64,
    /// Plastic-adhesive stiffness k_cp [N/m].
    pub k_cp: f64,
    /// JKR pull-off force f_ce = (3/2)·π·R*·Γ [N] (paper Eq 4).
    pub f_ce: f64,
}

/// The lines of the force–overlap diagram for a given δ_max (all in m and N).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PashaLines {
    /// Force at the end of the plastic loading line, k_p·δ_max − (8/9)·f_ce [N].
    pub f_max: f64,
    /// Overlap where the elastic line through (δ_max, f_max) has zero force (α_p) [m].
    pub delta_p: f64,
    /// Pull-off force f_cp = f_ce + k_cp·δ_p (paper Eq 6) [N].
    pub f_cp: f64,
    /// Overlap where the elastic line reaches −f_cp (α_cp) [m].
    pub delta_cp: f64,
    /// Detachment overlap, where the force is −(5/9)·f_cp (α_fp) [m].
    pub delta_fp: f64,
}

/// Which branch of the law a contact is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Branch {
    /// 1: plastic loading, δ ≥ δ_max.
    Loading,
    /// 2: elastic unloading or reloading, δ_cp ≤ δ < δ_max.
    Elastic,
    /// 3: adhesive branch of slope −k_e, δ_fp ≤ δ < δ_cp.
    Adhesive,
    /// 4: detached, δ < δ_fp: no force of any kind.
    Detached,
}

/// Result of evaluating the normal law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalForce {
    /// Elasto-plastic normal force, no damping [N] (> 0 repulsive).
    pub force: f64,
    /// Current pull-off force f_cp [N] (0 for walls).
    pub pull_off: f64,
    /// Branch the contact is on.
    pub branch: Branch,
    /// Whether the contact record must be deleted (δ < min(δ_fp, 0)).
    pub delete: bool,
}

impl PashaNormal {
    /// The lines of Fig 1 for a contact that has reached `delta_max` [m].
    #[inline]
    pub fn lines(&self, delta_max: f64) -> PashaLines {
        let f_max = self.k_p * delta_max - (8.0 / 9.0) * self.f_ce; // plastic line at δ_max
        let inv_k_e = 1.0 / self.k_e;
        let delta_p = delta_max - f_max * inv_k_e; // α_p
        let f_cp = self.f_ce + self.k_cp * delta_p; // paper Eq 6, with δ_p as α_p (choice)
        let delta_cp = delta_p - f_cp * inv_k_e; // α_cp
        let delta_fp = delta_cp - (4.0 / 9.0) * f_cp * inv_k_e; // α_fp: force −(5/9)·f_cp
        PashaLines { f_max, delta_p, f_cp, delta_cp, delta_fp }
    }

    /// Force at overlap `delta` [m] for a contact that exists, updating `delta_max` on the
    /// plastic loading branch. Implements the four branches of CONTACT-MODEL.md.
    #[inline]
    pub fn force(&self, delta: f64, delta_max: &mut f64) -> NormalForce {
        if delta >= *delta_max {
            // Branch 1, plastic loading (paper Fig 1, loading line of slope k_p).
            *delta_max = delta;
            let l = self.lines(delta);
            return NormalForce { force: l.f_max, pull_off: l.f_cp, branch: Branch::Loading, delete: false };
        }
        let l = self.lines(*delta_max);
        if delta >= l.delta_cp {
            // Branch 2, elastic unloading / reloading: f = k_e·(δ − δ_p).
            NormalForce {
                force: self.k_e * (delta - l.delta_p),
                pull_off: l.f_cp,
                branch: Branch::Elastic,
                delete: false,
            }
        } else if delta >= l.delta_fp {
            // Branch 3, adhesive: f = −f_cp − k_e·(δ − δ_cp).
            let force = -l.f_cp - self.k_e * (delta - l.delta_cp);
            NormalForce { force, pull_off: l.f_cp, branch: Branch::Adhesive, delete: false }
        } else {
            // Branch 4, detached; the record is deleted below min(δ_fp, 0).
            NormalForce { force: 0.0, pull_off: l.f_cp, branch: Branch::Detached, delete: delta < l.delta_fp.min(0.0) }
        }
    }

    /// Replay a prescribed overlap path [m], starting with no contact record and applying
    /// the creation (δ ≥ 0) and deletion (δ < min(δ_fp, 0)) rules; returns the normal force
    /// at each point [N], without damping. The same code the simulation uses.
    pub fn trace(&self, overlaps: &[f64]) -> Vec<f64> {
        let mut record: Option<f64> = None;
        overlaps
            .iter()
            .map(|&delta| {
                if record.is_none() && delta >= 0.0 {
                    record = Some(0.0); // created at first touch with δ_max = 0
                }
                match record.as_mut() {
                    None => 0.0,
                    Some(delta_max) => {
                        let n = self.force(delta, delta_max);
                        if n.delete {
                            record = None;
                        }
                        n.force
                    }
                }
            })
            .collect()
    }
}

/// JKR pull-off force f_ce = (3/2)·π·R*·Γ [N] (paper Eq 4) for reduced radius `r_eff` [m]
/// and interface energy `surface_energy` Γ [J/m²].
#[inline]
pub fn jkr_pull_off(r_eff: f64, surface_energy: f64) -> f64 {
    1.5 * std::f64::consts::PI * r_eff * surface_energy
}

/// Reduced radius R* = (1/R_1 + 1/R_2)⁻¹ (paper Eq 5) [m]; `r2 = ∞` gives R_1 (a wall).
#[inline]
pub fn reduced_radius(r1: f64, r2: f64) -> f64 {
    if r2.is_infinite() {
        r1
    } else {
        r1 * r2 / (r1 + r2)
    }
}

/// The law for two spheres of radii `radius_1`, `radius_2` [m] (`radius_2 = ∞` for a flat
/// wall), checking every parameter: 0 < k_p ≤ k_e, k_cp ≥ 0, Γ ≥ 0, radii > 0.
pub fn validated_law(
    k_e: f64,
    k_p: f64,
    k_cp: f64,
    surface_energy: f64,
    radius_1: f64,
    radius_2: f64,
) -> crate::Result<PashaNormal> {
    use crate::error::{require_non_negative, require_positive, Error};
    require_positive("PashaNormal.k_e", k_e, "N/m")?;
    require_positive("PashaNormal.k_p", k_p, "N/m")?;
    if k_p > k_e {
        return Err(Error::invalid("PashaNormal.k_p", k_p, format!("must satisfy 0 < k_p <= k_e (k_e = {k_e} N/m)")));
    }
    require_non_negative("PashaNormal.k_cp", k_cp, "N/m")?;
    require_non_negative("PashaNormal.surface_energy", surface_energy, "J/m^2")?;
    require_positive("radius_1", radius_1, "m")?;
    if !(radius_2 > 0.0) || radius_2.is_nan() {
        return Err(Error::invalid("radius_2", radius_2, "must be > 0 m (inf for a flat wall)"));
    }
    let r_eff = reduced_radius(radius_1, radius_2);
    Ok(PashaNormal { k_p, k_e, k_cp, f_ce: jkr_pull_off(r_eff, surface_energy) })
}
