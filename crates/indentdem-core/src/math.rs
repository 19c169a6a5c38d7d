//! Scalar and vector types: everything is `f64`, vectors are `glam::DVec3`.

/// The floating-point type of every physical quantity.
pub type Real = f64;

/// A 3-vector of `f64` (position [m], velocity [m/s], force [N], …).
pub use glam::DVec3 as Vec3;

/// True when all three components are finite.
#[inline]
pub fn is_finite(v: Vec3) -> bool {
    v.x.is_finite() && v.y.is_finite() && v.z.is_finite()
}
