//! Particle store: structure of arrays indexed by storage slot. Slots are reordered
//! for memory locality (spatial sorting); `tag` is the stable id of each particle,
//! its row in every array the user sees.

use crate::error::{require_finite_vec, require_positive, Error, Result};
use crate::integrate::kinetic_energy;
use crate::math::Vec3;
use crate::neighbor::pairs::block_size;
use serde::{Deserialize, Serialize};

/// All per-particle state, one entry per storage slot (SI units).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Particles {
    /// Stable id (0..N), survives reordering.
    pub tag: Vec<u32>,
    /// Centre position [m].
    pub x: Vec<Vec3>,
    /// Velocity [m/s].
    pub v: Vec<Vec3>,
    /// Angular velocity [rad/s].
    pub omega: Vec<Vec3>,
    /// Contact force of the last step [N] (gravity is added in the integrator).
    pub f: Vec<Vec3>,
    /// Contact torque of the last step [N·m].
    pub torque: Vec<Vec3>,
    /// Radius [m].
    pub radius: Vec<f64>,
    /// Mass [kg].
    pub mass: Vec<f64>,
    /// 1 / mass [1/kg].
    pub inv_mass: Vec<f64>,
    /// 1 / moment of inertia [1/(kg·m²)].
    pub inv_inertia: Vec<f64>,
    /// Material id (index into the material table).
    pub material: Vec<u32>,
}

/// What the user gives to build particles; rows are in tag order (row k gets tag k).
#[derive(Clone, Debug, Default)]
pub struct ParticleInit {
    /// Centre positions [m].
    pub positions: Vec<Vec3>,
    /// Radii [m].
    pub radii: Vec<f64>,
    /// Masses [kg].
    pub masses: Vec<f64>,
    /// Moments of inertia [kg·m²]; empty means solid spheres, (2/5)·m·r².
    pub inertias: Vec<f64>,
    /// Material ids.
    pub materials: Vec<u32>,
    /// Initial velocities [m/s]; empty means zero.
    pub velocities: Vec<Vec3>,
    /// Initial angular velocities [rad/s]; empty means zero.
    pub angular_velocities: Vec<Vec3>,
    /// Accept overlapping particles (e.g. a bed imported from another code); their
    /// contacts start at the first step as new contacts (δ_max = 0). Default: rejected.
    pub allow_overlap: bool,
}

fn check_len(name: &str, len: usize, n: usize, optional: bool) -> Result<()> {
    if len == n || (optional && len == 0) {
        Ok(())
    } else {
        let allowed = if optional {
            format!("must have {n} rows (one per particle) or none")
        } else {
            format!("must have {n} rows (one per particle)")
        };
        Err(Error::invalid(format!("{name} (length)"), len, allowed))
    }
}

impl Particles {
    /// Build and validate from user input; `n_materials` bounds the material ids.
    pub fn from_init(init: &ParticleInit, n_materials: usize) -> Result<Self> {
        let n = init.positions.len();
        if n == 0 {
            return Err(Error::invalid("positions (length)", 0, "at least one particle is needed"));
        }
        if n > u32::MAX as usize / 2 {
            return Err(Error::invalid("positions (length)", n, "at most 2^31 particles"));
        }
        check_len("radii", init.radii.len(), n, false)?;
        check_len("masses", init.masses.len(), n, false)?;
        check_len("inertias", init.inertias.len(), n, true)?;
        check_len("materials", init.materials.len(), n, false)?;
        check_len("velocities", init.velocities.len(), n, true)?;
        check_len("angular_velocities", init.angular_velocities.len(), n, true)?;
        let mut p = Particles::default();
        for k in 0..n {
            let (r, m) = (init.radii[k], init.masses[k]);
            require_finite_vec(&format!("positions[{k}]"), init.positions[k])?;
            require_positive(&format!("radii[{k}]"), r, "m")?;
            require_positive(&format!("masses[{k}]"), m, "kg")?;
            let inertia = if init.inertias.is_empty() { 0.4 * m * r * r } else { init.inertias[k] };
            require_positive(&format!("inertias[{k}]"), inertia, "kg m^2")?;
            let mat = init.materials[k];
            if mat as usize >= n_materials {
                return Err(Error::invalid(
                    format!("materials[{k}]"),
                    mat,
                    format!("must be a material id < {n_materials}"),
                ));
            }
            let v = if init.velocities.is_empty() { Vec3::ZERO } else { init.velocities[k] };
            let w = if init.angular_velocities.is_empty() { Vec3::ZERO } else { init.angular_velocities[k] };
            require_finite_vec(&format!("velocities[{k}]"), v)?;
            require_finite_vec(&format!("angular_velocities[{k}]"), w)?;
            p.tag.push(k as u32);
            p.x.push(init.positions[k]);
            p.v.push(v);
            p.omega.push(w);
            p.f.push(Vec3::ZERO);
            p.torque.push(Vec3::ZERO);
            p.radius.push(r);
            p.mass.push(m);
            p.inv_mass.push(1.0 / m);
            p.inv_inertia.push(1.0 / inertia);
            p.material.push(mat);
        }
        Ok(p)
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Reorder slots: new slot `s` takes the particle of old slot `perm[s]`.
    pub fn permute(&mut self, perm: &[u32]) {
        fn apply<T: Copy>(v: &mut Vec<T>, perm: &[u32]) {
            let old = std::mem::take(v);
            *v = perm.iter().map(|&s| old[s as usize]).collect();
        }
        apply(&mut self.tag, perm);
        apply(&mut self.x, perm);
        apply(&mut self.v, perm);
        apply(&mut self.omega, perm);
        apply(&mut self.f, perm);
        apply(&mut self.torque, perm);
        apply(&mut self.radius, perm);
        apply(&mut self.mass, perm);
        apply(&mut self.inv_mass, perm);
        apply(&mut self.inv_inertia, perm);
        apply(&mut self.material, perm);
    }

    /// `slot_of[tag]` for every tag.
    pub fn slot_of_tag(&self) -> Vec<u32> {
        let mut s = vec![0u32; self.len()];
        for (slot, &t) in self.tag.iter().enumerate() {
            s[t as usize] = slot as u32;
        }
        s
    }

    /// Copy a per-slot array into tag order (row k = particle with tag k).
    pub fn in_tag_order<T: Copy + Default>(&self, per_slot: &[T]) -> Vec<T> {
        let mut out = vec![T::default(); per_slot.len()];
        for (slot, &t) in self.tag.iter().enumerate() {
            out[t as usize] = per_slot[slot];
        }
        out
    }

    /// Total kinetic energy, translational + rotational [J]: summed in slot order within
    /// blocks of [`block_size`] slots, then over the blocks in order (the order in which the
    /// step's last pass sums it for [`crate::stop::StopCondition::AtRest`], so both agree
    /// to the bit).
    pub fn kinetic_energy(&self) -> f64 {
        let block = block_size(self.len());
        let mut e = 0.0;
        for lo in (0..self.len()).step_by(block) {
            let mut e_block = 0.0;
            for s in lo..(lo + block).min(self.len()) {
                e_block += kinetic_energy(self.mass[s], self.inv_inertia[s], self.v[s], self.omega[s]);
            }
            e += e_block;
        }
        e
    }

    /// Largest speed of any particle [m/s].
    pub fn max_speed(&self) -> f64 {
        self.v.iter().map(|v| v.length()).fold(0.0, f64::max)
    }
}
