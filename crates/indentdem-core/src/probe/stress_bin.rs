//! Love–Weber stress in a cuboid bin (SPEC §4, paper Eq 9):
//!
//! σ_ij = −(1/V) Σ_{p in bin} Σ_{c of p} (x_i^c − x_i^p) · F_j^c
//!
//! over the particles p whose centres are in the bin and all their contacts c (with
//! particles and walls), x^c the contact point (mid-overlap), F^c the force the contact
//! exerts on p (normal, damping and tangential), V the bin volume. With this sign,
//! compression is positive. Computed from the contacts of the last step, summed serially
//! in a fixed order (pairs in list order, then walls), so it does not depend on the thread
//! count.

use crate::contact::kinematics::pair_geometry;
use crate::error::{Error, Result};
use crate::math::Vec3;
use crate::world::World;

/// One evaluation of the bin stress.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StressSample {
    /// σ_ij [Pa], row i = position component, column j = force component; compression > 0.
    pub sigma: [[f64; 3]; 3],
    /// Particles whose centres are in the bin.
    pub n_particles: u32,
    /// Bin volume V [m³].
    pub volume: f64,
}

fn add_dyad(s: &mut [[f64; 3]; 3], b: Vec3, f: Vec3) {
    let (b, f) = (b.to_array(), f.to_array());
    for i in 0..3 {
        for j in 0..3 {
            s[i][j] += b[i] * f[j];
        }
    }
}

impl World {
    /// The stress of Eq 9 in the axis-aligned box with centre `center` [m] and edge lengths
    /// `size` [m] (the paper's dynamic bin is 5.2 × 5.2 × 4.2 mm with its top face at the
    /// indenter tip). Fails with [`Error::ForcesNotRecorded`] when the last step's contact
    /// forces are unknown (see [`crate::neighbor::PairList::forces_unknown`]).
    pub fn bin_stress(&self, center: Vec3, size: Vec3) -> Result<StressSample> {
        if self.pairs.forces_unknown {
            return Err(Error::ForcesNotRecorded { step: self.step_count() });
        }
        let p = &self.particles;
        let (lo, hi) = (center - 0.5 * size, center + 0.5 * size);
        let inside = |s: usize| p.x[s].cmpge(lo).all() && p.x[s].cmplt(hi).all();
        let mut sum = [[0.0; 3]; 3];
        for (k, pr) in self.pairs.pairs.iter().enumerate() {
            if !pr.active {
                continue;
            }
            let (i, j) = (pr.i as usize, pr.j as usize);
            let (in_i, in_j) = (inside(i), inside(j));
            if !(in_i || in_j) {
                continue;
            }
            // Branch vectors to the mid-overlap point, as the contact law uses them.
            let (_, _, branch_i, branch_j) = pair_geometry(p.x[i], p.x[j], p.radius[i], p.radius[j]);
            let f_i = self.pairs.force[k];
            if in_i {
                add_dyad(&mut sum, branch_i, f_i);
            }
            if in_j {
                add_dyad(&mut sum, branch_j, -f_i);
            }
        }
        for w in self.walls.iter().filter(|w| w.enabled) {
            for c in w.contacts.iter().filter(|c| c.active && inside(c.slot as usize)) {
                add_dyad(&mut sum, c.point - p.x[c.slot as usize], c.force);
            }
        }
        let volume = size.x * size.y * size.z;
        let mut sigma = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                sigma[i][j] = -sum[i][j] / volume;
            }
        }
        let n_particles = (0..p.len()).filter(|&s| inside(s)).count() as u32;
        Ok(StressSample { sigma, n_particles, volume })
    }
}
