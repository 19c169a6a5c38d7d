//! Analytic walls: plane, inner surface of a vertical cylinder, sphere (SPEC §2.5).
//!
//! A wall translates with a velocity that can change between steps, can be switched
//! on and off, and reports each step the total force and torque the particles exert
//! on it. Its contacts with particles keep the same history as particle contacts.

use crate::contact::{ContactHistory, PairConst};
use crate::error::{require_finite_vec, require_positive, Error, Result};
use crate::materials::{ContactParams, WallMaterial};
use crate::math::Vec3;
use serde::{Deserialize, Serialize};

pub mod servo;
pub use servo::{PistonServo, ServoPhase};

/// Geometry of a wall.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum WallShape {
    /// Infinite plane through `point` with unit `normal`; particles live on the +normal side.
    Plane {
        /// A point of the plane [m].
        point: Vec3,
        /// Unit normal pointing into the particles' side.
        normal: Vec3,
    },
    /// Inner surface of a vertical (z-axis) cylinder through `center`; particles inside.
    CylinderInside {
        /// A point on the axis [m] (its z is the reference height for torques).
        center: Vec3,
        /// Inner radius [m].
        radius: f64,
    },
    /// Sphere; particles outside it (the indenter).
    Sphere {
        /// Centre [m].
        center: Vec3,
        /// Radius [m].
        radius: f64,
    },
}

impl WallShape {
    /// Distance from the wall surface to point `x` [m] (positive on the particles' side)
    /// and the unit normal at the nearest surface point, pointing towards `x`.
    #[inline]
    pub fn distance(&self, x: Vec3) -> (f64, Vec3) {
        match *self {
            WallShape::Plane { point, normal } => ((x - point).dot(normal), normal),
            WallShape::CylinderInside { center, radius } => {
                let d = Vec3::new(x.x - center.x, x.y - center.y, 0.0);
                let rho = d.length();
                let n = if rho > 0.0 { -d / rho } else { Vec3::X };
                (radius - rho, n)
            }
            WallShape::Sphere { center, radius } => {
                let d = x - center;
                let len = d.length();
                let n = if len > 0.0 { d / len } else { Vec3::Z };
                (len - radius, n)
            }
        }
    }

    /// Move the wall by `dx` [m].
    pub fn translate(&mut self, dx: Vec3) {
        match self {
            WallShape::Plane { point, .. } => *point += dx,
            WallShape::CylinderInside { center, .. } | WallShape::Sphere { center, .. } => *center += dx,
        }
    }

    /// The point about which the wall's torque is reported [m].
    pub fn reference_point(&self) -> Vec3 {
        match *self {
            WallShape::Plane { point, .. } => point,
            WallShape::CylinderInside { center, .. } | WallShape::Sphere { center, .. } => center,
        }
    }

    /// Check the geometry; unit normals are normalised.
    pub fn validated(self, what: &str) -> Result<Self> {
        match self {
            WallShape::Plane { point, normal } => {
                require_finite_vec(&format!("{what}.point"), point)?;
                require_finite_vec(&format!("{what}.normal"), normal)?;
                let len = normal.length();
                if len == 0.0 {
                    return Err(Error::invalid(
                        format!("{what}.normal"),
                        format!("{normal:?}"),
                        "must be a non-zero vector",
                    ));
                }
                Ok(WallShape::Plane { point, normal: normal / len })
            }
            WallShape::CylinderInside { center, radius } | WallShape::Sphere { center, radius } => {
                require_finite_vec(&format!("{what}.center"), center)?;
                require_positive(&format!("{what}.radius"), radius, "m")?;
                Ok(self)
            }
        }
    }
}

/// Total load the particles exert on a wall in the last step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WallLoad {
    /// Force on the wall [N].
    pub force: Vec3,
    /// Torque on the wall about its reference point [N·m].
    pub torque: Vec3,
    /// Number of particles touching it.
    pub contacts: u32,
}

/// One particle–wall contact candidate (a row of the wall's contact list).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallContact {
    /// Storage slot of the particle.
    pub slot: u32,
    /// Whether a contact record exists.
    pub active: bool,
    /// Contact history.
    pub hist: ContactHistory,
    /// Constants of the particle–wall pair.
    pub konst: PairConst,
    /// Force on the particle [N] (valid while active).
    pub force: Vec3,
    /// Torque on the particle [N·m] (valid while active).
    pub torque: Vec3,
    /// Contact point [m] (valid while active).
    pub point: Vec3,
}

/// A wall with its drive, its load and its contact list.
#[derive(Clone, Debug)]
pub struct Wall {
    /// Name used in messages and outputs.
    pub name: String,
    /// Current geometry.
    pub shape: WallShape,
    /// Material.
    pub material: WallMaterial,
    /// Translational velocity [m/s], applied every step.
    pub velocity: Vec3,
    /// Whether the wall interacts with particles.
    pub enabled: bool,
    /// Force-controlled drive; when present it sets `velocity` every step.
    pub servo: Option<PistonServo>,
    /// Load of the last step.
    pub load: WallLoad,
    /// Resolved contact parameters, one per particle material.
    pub(crate) params: Vec<ContactParams>,
    /// Geometry at the last neighbour-list build.
    pub(crate) shape_at_rebuild: WallShape,
    /// Displacement since the last neighbour-list build [m].
    pub(crate) travel: Vec3,
    /// Candidate contacts, sorted by slot.
    pub(crate) contacts: Vec<WallContact>,
}

impl Wall {
    /// Contact candidates of the current neighbour list.
    pub fn contacts(&self) -> &[WallContact] {
        &self.contacts
    }

    /// Compressive force on the wall [N]: the component of its load against its normal
    /// (positive when particles push on it; planes only, zero for other shapes).
    pub fn normal_force(&self) -> f64 {
        match self.shape {
            WallShape::Plane { normal, .. } => -self.load.force.dot(normal),
            _ => 0.0,
        }
    }
}
