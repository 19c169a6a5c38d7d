//! Seeded, non-overlapping placement of particles in a column inside the die
//! (SPEC §3, stage 1): sizes drawn from a discrete number distribution, centres on a
//! jittered simple-cubic lattice whose spacing gives the requested packing fraction.
//! The lattice guarantees no overlap (each particle moves at most half the clearance of
//! the largest size), so the column's packing fraction is at most
//! (π/6)·⟨d³⟩/d_max³ ≈ 0.25 for the paper's sizes.

use crate::error::{require_positive, Error, Result};
use crate::math::Vec3;
use rand_chacha::rand_core::Rng;
use serde::{Deserialize, Serialize};

/// A discrete size distribution by number (the paper's Table 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SizeDistribution {
    /// Diameters [m].
    pub diameters: Vec<f64>,
    /// Number fractions, normalised to sum to 1.
    pub fractions: Vec<f64>,
}

/// The project's random generator (ChaCha8, reproducible across platforms and versions).
pub fn seeded_rng(seed: u64) -> rand_chacha::ChaCha8Rng {
    use rand_chacha::rand_core::SeedableRng;
    rand_chacha::ChaCha8Rng::seed_from_u64(seed)
}

/// A uniform number in [0, 1) from 53 random bits.
pub fn uniform(rng: &mut impl Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

impl SizeDistribution {
    /// Build from diameters [m] and frequencies (any positive scale; normalised here).
    pub fn new(diameters: Vec<f64>, frequencies: Vec<f64>) -> Result<Self> {
        if diameters.is_empty() || diameters.len() != frequencies.len() {
            return Err(Error::invalid(
                "size_distribution",
                format!("{} diameters, {} frequencies", diameters.len(), frequencies.len()),
                "needs at least one diameter and one frequency per diameter",
            ));
        }
        for (k, &d) in diameters.iter().enumerate() {
            require_positive(&format!("size_distribution.diameters[{k}]"), d, "m")?;
        }
        for (k, &f) in frequencies.iter().enumerate() {
            if !(f.is_finite() && f >= 0.0) {
                return Err(Error::invalid(
                    format!("size_distribution.frequencies[{k}]"),
                    f,
                    "must be finite and >= 0",
                ));
            }
        }
        let total: f64 = frequencies.iter().sum();
        if total <= 0.0 {
            return Err(Error::invalid("size_distribution.frequencies", total, "must not all be zero"));
        }
        Ok(SizeDistribution { diameters, fractions: frequencies.iter().map(|f| f / total).collect() })
    }

    /// The paper's Table 1 (SPEC §1): 0.724–1.278 mm, frequencies normalised.
    pub fn paper() -> Self {
        let d = [0.724, 0.814, 0.896, 1.000, 1.104, 1.188, 1.278].iter().map(|d| d * 1e-3).collect();
        let f = vec![3.87, 11.31, 21.14, 27.92, 20.99, 11.02, 3.76];
        SizeDistribution::new(d, f).expect("valid table")
    }

    /// Draw one diameter [m].
    pub fn sample(&self, rng: &mut impl Rng) -> f64 {
        let u = uniform(rng);
        let mut acc = 0.0;
        for (d, f) in self.diameters.iter().zip(&self.fractions) {
            acc += f;
            if u < acc {
                return *d;
            }
        }
        *self.diameters.last().expect("non-empty")
    }

    /// Largest diameter [m].
    pub fn d_max(&self) -> f64 {
        self.diameters.iter().cloned().fold(0.0, f64::max)
    }

    /// Number-mean of d³ [m³].
    pub fn mean_d3(&self) -> f64 {
        self.diameters.iter().zip(&self.fractions).map(|(d, f)| f * d * d * d).sum()
    }
}

/// A generated column: centres [m], radii [m], and the height of its top [m].
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    /// Particle centres [m].
    pub positions: Vec<Vec3>,
    /// Particle radii [m].
    pub radii: Vec<f64>,
    /// Highest particle top, z + r [m].
    pub top: f64,
    /// Packing fraction of the column (particle volume over the die volume up to `top`).
    pub packing_fraction: f64,
}

/// Place `n` particles in the die (vertical axis through `center`, inner radius
/// `die_radius` [m]) above the base at `base_z` [m], at a packing fraction of at most
/// `packing` (lower if the largest size does not allow it).
pub fn column_in_cylinder(
    rng: &mut impl Rng,
    n: usize,
    sizes: &SizeDistribution,
    center: Vec3,
    die_radius: f64,
    base_z: f64,
    packing: f64,
) -> Result<Column> {
    require_positive("die_radius", die_radius, "m")?;
    if !(packing.is_finite() && packing > 0.0 && packing <= 0.3) {
        return Err(Error::invalid("packing_fraction", packing, "must be in (0, 0.3]"));
    }
    let d_max = sizes.d_max();
    let mean_vol = std::f64::consts::PI / 6.0 * sizes.mean_d3();
    let spacing = (d_max * 1.02).max((mean_vol / packing).cbrt());
    let jitter = (spacing - d_max) / (2.0 * 3f64.sqrt());
    let rho_max = die_radius - 0.5 * spacing - 1e-9 * die_radius;
    let m = (rho_max / spacing).floor() as i64;
    let mut sites = Vec::new();
    for iy in -m..=m {
        for ix in -m..=m {
            let (x, y) = (ix as f64 * spacing, iy as f64 * spacing);
            if (x * x + y * y).sqrt() <= rho_max {
                sites.push((x, y));
            }
        }
    }
    if sites.is_empty() {
        return Err(Error::invalid(
            "die_radius",
            die_radius,
            format!("too small for particles of diameter {d_max:.4e} m"),
        ));
    }
    let mut positions = Vec::with_capacity(n);
    let mut radii = Vec::with_capacity(n);
    let mut top = base_z;
    let mut volume = 0.0;
    'fill: for layer in 0.. {
        let z = base_z + 0.5 * spacing + layer as f64 * spacing;
        for &(x, y) in &sites {
            if positions.len() == n {
                break 'fill;
            }
            let mut j = || (2.0 * uniform(rng) - 1.0) * jitter;
            let p = Vec3::new(center.x + x + j(), center.y + y + j(), z + j());
            let r = 0.5 * sizes.sample(rng);
            top = top.max(p.z + r);
            volume += 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
            positions.push(p);
            radii.push(r);
        }
        if n == 0 {
            break;
        }
    }
    let die_volume = std::f64::consts::PI * die_radius * die_radius * (top - base_z);
    Ok(Column { positions, radii, top, packing_fraction: if die_volume > 0.0 { volume / die_volume } else { 0.0 } })
}
