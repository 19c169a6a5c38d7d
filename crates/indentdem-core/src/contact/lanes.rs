//! Eight `f64` lanes, one contact per lane: the value types of the batched contact law
//! ([`super::batch`]).
//!
//! Every operation is an element-wise loop over a fixed-size array, which the compiler
//! turns into vector instructions where the enclosing function enables them (AVX-512: one
//! register; AVX2: two; the portable build: SSE2 pairs or scalars). Only correctly rounded
//! IEEE operations are used (+, −, ×, ÷, √, negation, sign-bit clearing, comparisons and
//! bitwise selects) and Rust never fuses a multiply and an add, so each lane computes the
//! same bits as the scalar law whatever the instruction set.

#![allow(clippy::needless_range_loop)] // lane loops index several arrays at once, on purpose

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Number of lanes (contacts evaluated together).
pub const W: usize = 8;

/// Eight `f64` values.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct L(pub [f64; W]);

/// Eight lane masks (all bits set = true), the result of a comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C, align(64))]
pub struct M(pub [u64; W]);

/// `impl $tr for $ty` lane by lane (`$zero`: the element type's zero).
macro_rules! lanewise {
    ($ty:ident, $zero:expr, $tr:ident, $f:ident, $op:tt) => {
        impl $tr for $ty {
            type Output = $ty;
            #[inline(always)]
            fn $f(self, b: $ty) -> $ty {
                let mut r = [$zero; W];
                for k in 0..W {
                    r[k] = self.0[k] $op b.0[k];
                }
                $ty(r)
            }
        }
    };
}
lanewise!(L, 0.0, Add, add, +);
lanewise!(L, 0.0, Sub, sub, -);
lanewise!(L, 0.0, Mul, mul, *);
lanewise!(L, 0.0, Div, div, /);
lanewise!(M, 0u64, BitAnd, bitand, &);
lanewise!(M, 0u64, BitOr, bitor, |);

impl Neg for L {
    type Output = L;
    #[inline(always)]
    fn neg(self) -> L {
        let mut r = [0.0; W];
        for k in 0..W {
            r[k] = -self.0[k];
        }
        L(r)
    }
}

macro_rules! compare {
    ($name:ident, $op:tt) => {
        /// Lane-wise comparison (false where either side is NaN, as for `f64`).
        #[inline(always)]
        pub fn $name(self, b: L) -> M {
            let mut r = [0u64; W];
            for k in 0..W {
                r[k] = if self.0[k] $op b.0[k] { u64::MAX } else { 0 };
            }
            M(r)
        }
    };
}

impl L {
    /// All lanes `v`.
    #[inline(always)]
    pub fn splat(v: f64) -> L {
        L([v; W])
    }
    /// All lanes zero.
    #[inline(always)]
    pub fn zero() -> L {
        L([0.0; W])
    }
    /// Correctly rounded square root of each lane.
    #[inline(always)]
    pub fn sqrt(self) -> L {
        let mut r = [0.0; W];
        for k in 0..W {
            r[k] = self.0[k].sqrt();
        }
        L(r)
    }
    /// |x| of each lane (clears the sign bit, as `f64::abs`).
    #[inline(always)]
    pub fn abs(self) -> L {
        let mut r = [0.0; W];
        for k in 0..W {
            r[k] = f64::from_bits(self.0[k].to_bits() & !(1u64 << 63));
        }
        L(r)
    }
    compare!(lt, <);
    compare!(le, <=);
    compare!(gt, >);
    compare!(ge, >=);
    compare!(eq, ==);
}

impl M {
    /// Each lane: `a` where the mask is set, else `b` (bitwise, so signed zeros and NaNs
    /// pass unchanged).
    #[inline(always)]
    pub fn select(self, a: L, b: L) -> L {
        let mut r = [0.0; W];
        for k in 0..W {
            r[k] = f64::from_bits((a.0[k].to_bits() & self.0[k]) | (b.0[k].to_bits() & !self.0[k]));
        }
        L(r)
    }
    /// [`M::select`] on each component of two vectors.
    #[inline(always)]
    pub fn select3(self, a: V3, b: V3) -> V3 {
        V3 { x: self.select(a.x, b.x), y: self.select(a.y, b.y), z: self.select(a.z, b.z) }
    }
    /// Whether any lane is set.
    #[inline(always)]
    pub fn any(self) -> bool {
        let mut r = 0;
        for k in 0..W {
            r |= self.0[k];
        }
        r != 0
    }
    /// Lane `k` as a `bool`.
    #[inline(always)]
    pub fn lane(self, k: usize) -> bool {
        self.0[k] != 0
    }
    /// The lanes as bits (bit k = lane k), for reading lanes one by one after the batch
    /// (reading a lane out of the mask's memory right after it was stored whole stalls).
    /// Read from each lane's sign bit: a mask lane is all ones or all zeros (comparisons,
    /// [`M::from_bools`] and the bitwise operations keep it so), and the compiler makes two
    /// `vmovmskpd` of the sign bits where it made a test and a set per lane of `!= 0`
    /// (AVX2, the 29 000 bed: about 5 % fewer instructions per step, callgrind).
    #[inline(always)]
    pub fn bits(self) -> u32 {
        debug_assert!(self.0.iter().all(|&m| m == 0 || m == u64::MAX), "a mask lane is all ones or all zeros");
        let mut r = 0;
        for k in 0..W {
            r |= ((self.0[k] >> 63) as u32) << k;
        }
        r
    }
    /// Mask from eight booleans.
    #[inline(always)]
    pub fn from_bools(b: [bool; W]) -> M {
        let mut r = [0u64; W];
        for k in 0..W {
            r[k] = if b[k] { u64::MAX } else { 0 };
        }
        M(r)
    }
}

impl Not for M {
    type Output = M;
    #[inline(always)]
    fn not(self) -> M {
        let mut r = [0u64; W];
        for k in 0..W {
            r[k] = !self.0[k];
        }
        M(r)
    }
}

/// Eight 3-vectors, one per lane, with the same operation order as `glam::DVec3`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct V3 {
    /// x components.
    pub x: L,
    /// y components.
    pub y: L,
    /// z components.
    pub z: L,
}

impl V3 {
    /// All lanes zero.
    #[inline(always)]
    pub fn zero() -> V3 {
        V3 { x: L::zero(), y: L::zero(), z: L::zero() }
    }
    /// All lanes the vector `(x, y, z)`.
    #[inline(always)]
    pub fn splat(x: f64, y: f64, z: f64) -> V3 {
        V3 { x: L::splat(x), y: L::splat(y), z: L::splat(z) }
    }
    /// Each component times the lane's scalar `s`.
    #[inline(always)]
    pub fn scale(self, s: L) -> V3 {
        V3 { x: self.x * s, y: self.y * s, z: self.z * s }
    }
    /// `(x·x + y·y) + z·z`, as `DVec3::dot`.
    #[inline(always)]
    pub fn dot(self, b: V3) -> L {
        (self.x * b.x) + (self.y * b.y) + (self.z * b.z)
    }
    /// As `DVec3::length_squared`.
    #[inline(always)]
    pub fn length_squared(self) -> L {
        self.dot(self)
    }
    /// As `DVec3::cross`.
    #[inline(always)]
    pub fn cross(self, b: V3) -> V3 {
        V3 { x: self.y * b.z - b.y * self.z, y: self.z * b.x - b.z * self.x, z: self.x * b.y - b.x * self.y }
    }
}

impl Add for V3 {
    type Output = V3;
    #[inline(always)]
    fn add(self, b: V3) -> V3 {
        V3 { x: self.x + b.x, y: self.y + b.y, z: self.z + b.z }
    }
}

impl Sub for V3 {
    type Output = V3;
    #[inline(always)]
    fn sub(self, b: V3) -> V3 {
        V3 { x: self.x - b.x, y: self.y - b.y, z: self.z - b.z }
    }
}

impl Neg for V3 {
    type Output = V3;
    #[inline(always)]
    fn neg(self) -> V3 {
        V3 { x: -self.x, y: -self.y, z: -self.z }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_are_the_lanes() {
        let a = L([0.0, 1.0, -1.0, f64::NAN, 2.0, -0.0, f64::INFINITY, 3.0]);
        let b = L::splat(0.5);
        let masks = [
            a.gt(b),
            a.le(b),
            !a.gt(b),
            a.gt(b) & a.lt(L::splat(2.5)),
            a.eq(L::zero()) | a.ge(b),
            M::from_bools([true, false, false, true, true, false, true, false]),
        ];
        for m in masks {
            let want = (0..W).fold(0u32, |r, k| r | u32::from(m.lane(k)) << k);
            assert_eq!(m.bits(), want, "{m:?}");
        }
        assert_eq!(a.gt(b).bits(), 0b1101_0010, "lanes 1, 4, 6, 7 (1, 2, ∞, 3) exceed 0.5; NaN does not");
    }
}
