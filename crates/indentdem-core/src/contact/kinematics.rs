//! The one place that computes the geometry and relative motion of a contact.
//! Contact laws read [`ContactKinematics`] and never recompute it.

use crate::math::Vec3;

/// Geometry and relative motion of one contact, seen from particle i (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactKinematics {
    /// Unit normal pointing from the partner (particle j or the wall) to particle i.
    pub normal: Vec3,
    /// Overlap δ [m], > 0 when the surfaces interpenetrate, < 0 for a gap.
    pub overlap: f64,
    /// Normal approach speed v_n [m/s], > 0 while the surfaces approach.
    pub v_n: f64,
    /// Tangential relative velocity of i's contact point with respect to the partner's [m/s].
    pub v_t: Vec3,
    /// Relative angular velocity ω_i − ω_j (ω_i for a wall) [rad/s].
    pub omega_rel: Vec3,
    /// Contact point (mid-overlap) minus the centre of i [m].
    pub branch_i: Vec3,
    /// Contact point minus the centre of j [m] (for a wall: contact point minus the wall's
    /// reference point is computed by the caller).
    pub branch_j: Vec3,
}

/// Geometry of the contact between spheres i and j: unit normal from j to i, overlap δ [m],
/// and the branch vectors from each centre to the mid-overlap contact point [m].
#[inline]
pub fn pair_geometry(xi: Vec3, xj: Vec3, ri: f64, rj: f64) -> (Vec3, f64, Vec3, Vec3) {
    let d = xi - xj;
    let dist = d.length();
    let normal = if dist > 0.0 { d * (1.0 / dist) } else { Vec3::Z };
    let overlap = ri + rj - dist;
    (normal, overlap, -normal * (ri - 0.5 * overlap), normal * (rj - 0.5 * overlap))
}

/// Kinematics of the contact between particles i and j.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn particle_pair(
    xi: Vec3,
    xj: Vec3,
    ri: f64,
    rj: f64,
    vi: Vec3,
    vj: Vec3,
    wi: Vec3,
    wj: Vec3,
) -> ContactKinematics {
    let (normal, overlap, branch_i, branch_j) = pair_geometry(xi, xj, ri, rj);
    let v_rel = (vi + wi.cross(branch_i)) - (vj + wj.cross(branch_j));
    let vn_signed = v_rel.dot(normal);
    ContactKinematics {
        normal,
        overlap,
        v_n: -vn_signed,
        v_t: v_rel - normal * vn_signed,
        omega_rel: wi - wj,
        branch_i,
        branch_j,
    }
}

/// Kinematics of the contact between a particle (centre `x`, radius `r`, velocity `v`,
/// angular velocity `w`) and a wall at distance `dist` from the centre along `normal`
/// (unit, pointing from the wall to the particle), the wall moving at `v_wall`.
#[inline]
pub fn particle_wall(x: Vec3, r: f64, v: Vec3, w: Vec3, dist: f64, normal: Vec3, v_wall: Vec3) -> ContactKinematics {
    let overlap = r - dist;
    let branch_i = -normal * (r - 0.5 * overlap);
    let v_rel = v + w.cross(branch_i) - v_wall;
    let vn_signed = v_rel.dot(normal);
    ContactKinematics {
        normal,
        overlap,
        v_n: -vn_signed,
        v_t: v_rel - normal * vn_signed,
        omega_rel: w,
        branch_i,
        branch_j: x + branch_i,
    }
}
