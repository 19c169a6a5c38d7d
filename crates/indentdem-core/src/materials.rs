//! Interaction parameters. Users give an [`Interaction`] per pair of particle materials
//! and a [`WallMaterial`] per wall; both are resolved once, before the run, into the
//! [`ContactParams`] the contact loop reads (no mixing rules inside the loop).

use crate::contact::damping::damping_ratio;
use crate::error::{require_non_negative, require_positive, Error, Result};
use serde::{Deserialize, Serialize};

/// Interaction between two particle materials (SPEC §1–2; the paper's Table 3).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interaction {
    /// Elastic unloading/reloading stiffness k_e [N/m].
    pub k_e: f64,
    /// Plastic loading stiffness k_p [N/m], 0 < k_p ≤ k_e.
    pub k_p: f64,
    /// Plastic-adhesive stiffness k_cp [N/m], ≥ 0.
    pub k_cp: f64,
    /// Interface energy Γ [J/m²], ≥ 0.
    pub surface_energy: f64,
    /// Sliding friction coefficient μ, ≥ 0.
    pub mu: f64,
    /// Rolling friction coefficient μ_r, ≥ 0.
    pub mu_r: f64,
    /// Coefficient of restitution e ∈ (0, 1] (1 switches the dashpot off).
    pub restitution: f64,
    /// Tangential stiffness k_t [N/m] (the paper uses k_t = k_e).
    pub k_t: f64,
}

/// A perfectly elastic, non-adhesive wall (SPEC §2.5).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WallMaterial {
    /// Wall stiffness k_wall [N/m], in series with the particle's stiffnesses.
    pub stiffness: f64,
    /// Coefficient of restitution of particle–wall impacts e ∈ (0, 1].
    pub restitution: f64,
    /// Sliding friction coefficient μ, ≥ 0.
    pub mu: f64,
    /// Rolling friction coefficient μ_r, ≥ 0.
    pub mu_r: f64,
}

/// Parameters of one contact type as the loop reads them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactParams {
    /// Plastic loading stiffness [N/m].
    pub k_p: f64,
    /// Elastic stiffness [N/m].
    pub k_e: f64,
    /// Plastic-adhesive stiffness [N/m].
    pub k_cp: f64,
    /// f_ce / R* = (3/2)·π·Γ [N/m] (paper Eq 4).
    pub f_ce_per_r: f64,
    /// Tangential stiffness [N/m].
    pub k_t: f64,
    /// Sliding friction coefficient.
    pub mu: f64,
    /// Rolling friction coefficient.
    pub mu_r: f64,
    /// Damping ratio β from the restitution coefficient.
    pub beta: f64,
    /// Whether the damped normal force may be tensile (false for walls).
    pub tensile: bool,
}

fn check_restitution(name: &str, e: f64) -> Result<()> {
    if e.is_finite() && e > 0.0 && e <= 1.0 {
        Ok(())
    } else {
        Err(Error::invalid(name, e, "must be in (0, 1] (1 = no damping)"))
    }
}

impl Interaction {
    /// Check every parameter; `what` names the interaction in error messages.
    pub fn validate(&self, what: &str) -> Result<()> {
        require_positive(&format!("{what}.k_e"), self.k_e, "N/m")?;
        require_positive(&format!("{what}.k_p"), self.k_p, "N/m")?;
        if self.k_p > self.k_e {
            return Err(Error::invalid(
                format!("{what}.k_p"),
                self.k_p,
                format!("must satisfy 0 < k_p <= k_e (k_e = {} N/m)", self.k_e),
            ));
        }
        require_non_negative(&format!("{what}.k_cp"), self.k_cp, "N/m")?;
        require_non_negative(&format!("{what}.surface_energy"), self.surface_energy, "J/m^2")?;
        require_non_negative(&format!("{what}.mu"), self.mu, "")?;
        require_non_negative(&format!("{what}.mu_r"), self.mu_r, "")?;
        check_restitution(&format!("{what}.restitution"), self.restitution)?;
        require_positive(&format!("{what}.k_t"), self.k_t, "N/m")
    }

    /// Resolved parameters of a particle–particle contact.
    pub fn params(&self) -> ContactParams {
        ContactParams {
            k_p: self.k_p,
            k_e: self.k_e,
            k_cp: self.k_cp,
            f_ce_per_r: 1.5 * std::f64::consts::PI * self.surface_energy,
            k_t: self.k_t,
            mu: self.mu,
            mu_r: self.mu_r,
            beta: damping_ratio(self.restitution),
            tensile: true,
        }
    }
}

impl WallMaterial {
    /// Check every parameter; `what` names the wall in error messages.
    pub fn validate(&self, what: &str) -> Result<()> {
        require_positive(&format!("{what}.stiffness"), self.stiffness, "N/m")?;
        check_restitution(&format!("{what}.restitution"), self.restitution)?;
        require_non_negative(&format!("{what}.mu"), self.mu, "")?;
        require_non_negative(&format!("{what}.mu_r"), self.mu_r, "")
    }

    /// Parameters of a contact between this wall and a particle whose own (like–like)
    /// interaction is `particle`: the particle deforms against the elastic wall, so the
    /// stiffnesses are in series, k_w = (1/k + 1/k_wall)⁻¹ (SPEC §2.5), with f_ce = k_cp = 0.
    /// (Choice: the tangential stiffness is k_t in series with k_wall too.)
    pub fn params_against(&self, particle: &Interaction) -> ContactParams {
        let series = |k: f64| 1.0 / (1.0 / k + 1.0 / self.stiffness);
        ContactParams {
            k_p: series(particle.k_p),
            k_e: series(particle.k_e),
            k_cp: 0.0,
            f_ce_per_r: 0.0,
            k_t: series(particle.k_t),
            mu: self.mu,
            mu_r: self.mu_r,
            beta: damping_ratio(self.restitution),
            tensile: false,
        }
    }
}

/// The most materials a [`MaterialTable`] holds (a neighbour pair stores the index of its
/// parameters, one of n², in 16 bits).
pub const MAX_MATERIALS: usize = 256;

/// Resolved particle–particle parameters for every pair of materials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MaterialTable {
    n: usize,
    interactions: Vec<Interaction>,
    params: Vec<ContactParams>,
}

impl MaterialTable {
    /// Build from `(a, b, interaction)` entries for materials `0..n`. Every unordered pair
    /// must be given exactly once (either order).
    pub fn new(n: usize, entries: &[(u32, u32, Interaction)]) -> Result<Self> {
        if n == 0 {
            return Err(Error::invalid("materials", 0, "at least one material is needed"));
        }
        if n > MAX_MATERIALS {
            return Err(Error::invalid("materials", n, format!("at most {MAX_MATERIALS} materials are supported")));
        }
        let mut slots: Vec<Option<Interaction>> = vec![None; n * n];
        for &(a, b, inter) in entries {
            let what = format!("interaction[{a},{b}]");
            if a as usize >= n || b as usize >= n {
                return Err(Error::invalid(&what, format!("({a},{b})"), format!("material ids must be < {n}")));
            }
            inter.validate(&what)?;
            let (a, b) = (a as usize, b as usize);
            if slots[a * n + b].is_some() {
                return Err(Error::invalid(&what, "duplicate", "each pair of materials is given once"));
            }
            slots[a * n + b] = Some(inter);
            slots[b * n + a] = Some(inter);
        }
        let mut interactions = Vec::with_capacity(n * n);
        for a in 0..n {
            for b in 0..n {
                match slots[a * n + b] {
                    Some(i) => interactions.push(i),
                    None => {
                        return Err(Error::invalid(
                            format!("interaction[{a},{b}]"),
                            "missing",
                            "every pair of materials needs an interaction",
                        ))
                    }
                }
            }
        }
        let params = interactions.iter().map(Interaction::params).collect();
        Ok(MaterialTable { n, interactions, params })
    }

    /// Number of particle materials.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false: a table has at least one material.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Resolved parameters for materials `a` and `b`.
    #[inline]
    pub fn pair(&self, a: u32, b: u32) -> &ContactParams {
        &self.params[self.pair_index(a, b) as usize]
    }

    /// Index of the parameters of materials `a` and `b`, for [`MaterialTable::by_index`].
    #[inline]
    pub fn pair_index(&self, a: u32, b: u32) -> u32 {
        a * self.n as u32 + b
    }

    /// Every parameter set, by the index of [`MaterialTable::pair_index`].
    pub fn all_params(&self) -> &[ContactParams] {
        &self.params
    }

    /// Parameters by the index of [`MaterialTable::pair_index`].
    #[inline]
    pub fn by_index(&self, k: u32) -> &ContactParams {
        &self.params[k as usize]
    }

    /// The interaction as given for materials `a` and `b`.
    pub fn interaction(&self, a: u32, b: u32) -> &Interaction {
        &self.interactions[a as usize * self.n + b as usize]
    }

    /// Entries `(a, b, interaction)` with a ≤ b, as accepted by [`MaterialTable::new`].
    pub fn entries(&self) -> Vec<(u32, u32, Interaction)> {
        let mut out = Vec::new();
        for a in 0..self.n {
            for b in a..self.n {
                out.push((a as u32, b as u32, self.interactions[a * self.n + b]));
            }
        }
        out
    }

    /// Largest stiffness of all particle–particle interactions [N/m].
    pub fn max_stiffness(&self) -> f64 {
        self.interactions.iter().map(|i| i.k_e.max(i.k_p).max(i.k_t)).fold(0.0, f64::max)
    }
}

/// Build an [`Interaction`] with the paper's particle–particle values (SPEC §1).
pub fn paper_interaction() -> Interaction {
    Interaction {
        k_e: 1.0e6,
        k_p: 1.0e5,
        k_cp: 1.0e4,
        surface_energy: 2.0,
        mu: 0.15,
        mu_r: 0.01,
        restitution: 0.5,
        k_t: 1.0e6,
    }
}

/// The paper's wall material (SPEC §1): elastic, 8 MN/m, e = 0.3, frictionless.
pub fn paper_wall_material() -> WallMaterial {
    WallMaterial { stiffness: 8.0e6, restitution: 0.3, mu: 0.0, mu_r: 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A table of 256 materials builds; one of 257 is refused with a message naming the limit.
    #[test]
    fn at_most_max_materials() {
        let entries = |n: u32| -> Vec<(u32, u32, Interaction)> {
            (0..n).flat_map(|a| (a..n).map(move |b| (a, b, paper_interaction()))).collect()
        };
        let table = MaterialTable::new(MAX_MATERIALS, &entries(MAX_MATERIALS as u32)).expect("256 materials");
        assert_eq!(table.pair_index(255, 255), u16::MAX as u32, "the last index fits a pair's 16 bits");
        let err = MaterialTable::new(MAX_MATERIALS + 1, &entries(MAX_MATERIALS as u32 + 1)).unwrap_err();
        assert!(err.to_string().contains("at most 256 materials"), "{err}");
    }
}
