//! Seeded, non-overlapping placement of particles in a column inside the die
//! (SPEC §3, stage 1): sizes drawn from a discrete number distribution, centres placed
//! uniformly at random in a cylinder whose height gives the requested packing fraction
//! (random sequential addition, largest particles first so that the paper's sizes reach
//! 0.3 in a few tens of tries per particle). A random start has no lattice for the bed to
//! remember: the quick preset's column stacked on a simple-cubic lattice settled to a
//! looser bed (packing 0.44 against 0.47–0.50 at random) that took longer to come to rest.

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
    /// Packing fraction of the column: particle volume over the volume of the cylinder the
    /// particles were placed in (the die up to V/(packing·π·R²)).
    pub packing_fraction: f64,
}

/// Random tries for one particle before the placement is declared jammed.
pub const MAX_TRIES: u32 = 100_000;

/// Place `n` particles in the die (vertical axis through `center`, inner radius
/// `die_radius` [m]) above the base at `base_z` [m]: sizes drawn in index order, then
/// centres drawn uniformly in the cylinder of height V/(packing·π·R²) (V the particles'
/// volume; at least the largest diameter), each redrawn until it overlaps no particle
/// placed before it and lies inside the die. Particles are placed largest first; a
/// particle's index is its draw, so index and size are not correlated.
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
    if d_max >= die_radius {
        return Err(Error::invalid(
            "die_radius",
            die_radius,
            format!("too small for particles of diameter {d_max:.4e} m (needs more than the diameter)"),
        ));
    }
    let radii: Vec<f64> = (0..n).map(|_| 0.5 * sizes.sample(rng)).collect();
    let volume: f64 = radii.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r).sum();
    let area = std::f64::consts::PI * die_radius * die_radius;
    let height = (volume / (packing * area)).max(d_max);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| radii[b].total_cmp(&radii[a]).then(a.cmp(&b)));

    let mut grid = CellGrid::new(die_radius, height, d_max);
    let mut positions = vec![Vec3::ZERO; n];
    for (placed, &i) in order.iter().enumerate() {
        let r = radii[i];
        // Centres at most this far from the axis (a hair inside, so no particle touches the die).
        let rho = die_radius - r - 1e-9 * die_radius;
        let mut tries = 0;
        let p = loop {
            if tries == MAX_TRIES {
                return Err(Error::invalid(
                    "packing_fraction",
                    packing,
                    format!(
                        "the random placement jammed: with {placed} of {n} particles placed, one of diameter \
                         {:.4e} m found no free place in {MAX_TRIES} tries in a die of radius {die_radius:.4e} m; use \
                         a lower packing fraction",
                        2.0 * r
                    ),
                ));
            }
            tries += 1;
            let (x, y) = ((2.0 * uniform(rng) - 1.0) * rho, (2.0 * uniform(rng) - 1.0) * rho);
            let z = r + uniform(rng) * (height - 2.0 * r);
            if x * x + y * y > rho * rho {
                continue; // outside the disc (drawn by rejection: no trigonometry, the same bits everywhere)
            }
            let p = Vec3::new(x, y, z);
            if grid.is_free(p, r, &positions, &radii) {
                break p;
            }
        };
        grid.insert(p, i);
        positions[i] = p;
    }
    for p in &mut positions {
        *p = Vec3::new(center.x + p.x, center.y + p.y, base_z + p.z);
    }
    let top = positions.iter().zip(&radii).map(|(p, r)| p.z + r).fold(base_z, f64::max);
    let packing_fraction = if n > 0 { volume / (area * height) } else { 0.0 };
    Ok(Column { positions, radii, top, packing_fraction })
}

/// Placed particles binned in cubic cells of edge `cell` (the largest diameter) over the
/// column's box, centred on the axis, z from 0: an overlap test looks at 27 cells.
struct CellGrid {
    cell: f64,
    half: f64,
    dims: [usize; 3],
    cells: Vec<Vec<usize>>,
}

impl CellGrid {
    fn new(radius: f64, height: f64, cell: f64) -> Self {
        let nxy = (2.0 * radius / cell).ceil() as usize + 1;
        let nz = (height / cell).ceil() as usize + 1;
        CellGrid { cell, half: radius, dims: [nxy, nxy, nz], cells: vec![Vec::new(); nxy * nxy * nz] }
    }

    fn coords(&self, p: Vec3) -> [usize; 3] {
        let c = |v: f64, k: usize| ((v / self.cell).floor().max(0.0) as usize).min(self.dims[k] - 1);
        [c(p.x + self.half, 0), c(p.y + self.half, 1), c(p.z, 2)]
    }

    fn index(&self, [x, y, z]: [usize; 3]) -> usize {
        (z * self.dims[1] + y) * self.dims[0] + x
    }

    fn insert(&mut self, p: Vec3, i: usize) {
        let k = self.index(self.coords(p));
        self.cells[k].push(i);
    }

    /// No placed particle overlaps a sphere of radius `r` at `p` (touching is allowed).
    fn is_free(&self, p: Vec3, r: f64, positions: &[Vec3], radii: &[f64]) -> bool {
        let c = self.coords(p);
        let range = |k: usize| c[k].saturating_sub(1)..=(c[k] + 1).min(self.dims[k] - 1);
        for z in range(2) {
            for y in range(1) {
                for x in range(0) {
                    for &j in &self.cells[self.index([x, y, z])] {
                        let reach = r + radii[j];
                        if (positions[j] - p).length_squared() < reach * reach {
                            return false;
                        }
                    }
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn column(seed: u64, n: usize, radius: f64, packing: f64) -> Result<Column> {
        column_in_cylinder(
            &mut seeded_rng(seed),
            n,
            &SizeDistribution::paper(),
            Vec3::new(0.001, -0.002, 0.0),
            radius,
            0.003,
            packing,
        )
    }

    /// Every pair, brute force: no overlap; every particle inside the die and above the base.
    #[test]
    fn columns_do_not_overlap_and_stay_in_the_die() {
        for (n, radius, packing) in [(3000, 0.0105, 0.3), (800, 0.004, 0.25), (5, 0.002, 0.3)] {
            let c = column(7, n, radius, packing).unwrap();
            assert_eq!((c.positions.len(), c.radii.len()), (n, n));
            for i in 0..n {
                let (p, r) = (c.positions[i], c.radii[i]);
                let rho = ((p.x - 0.001).powi(2) + (p.y + 0.002).powi(2)).sqrt();
                assert!(rho + r < radius, "particle {i} outside the die");
                assert!(p.z - r >= 0.003 && p.z + r <= c.top, "particle {i} below the base or above the top");
                for j in 0..i {
                    let d = (c.positions[j] - p).length_squared().sqrt();
                    assert!(d >= r + c.radii[j], "particles {i} and {j} overlap");
                }
            }
            assert!(c.packing_fraction <= packing * (1.0 + 1e-12), "{} > {packing}", c.packing_fraction);
            let volume: f64 = c.radii.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)).sum();
            let upto_top = volume / (std::f64::consts::PI * radius * radius * (c.top - 0.003));
            assert!(upto_top > 0.9 * c.packing_fraction, "the column is not filled up to its height");
        }
    }

    /// Sizes follow the draw order (not the placement order), and a seed gives one column.
    #[test]
    fn columns_are_seeded_and_sizes_are_drawn_in_index_order() {
        let a = column(3, 1000, 0.008, 0.3).unwrap();
        assert_eq!(a, column(3, 1000, 0.008, 0.3).unwrap());
        assert_ne!(a.positions, column(4, 1000, 0.008, 0.3).unwrap().positions);
        let sizes = SizeDistribution::paper();
        let mut rng = seeded_rng(3);
        let drawn: Vec<f64> = (0..1000).map(|_| 0.5 * sizes.sample(&mut rng)).collect();
        assert_eq!(a.radii, drawn);
    }

    #[test]
    fn a_jammed_placement_and_a_narrow_die_are_errors() {
        let error = |c: Result<Column>| c.err().expect("an error").to_string();
        let e = error(column(1, 400, 0.0012, 0.3));
        assert!(e.contains("too small"), "{e}");
        // Equal spheres in a tube 2.2 diameters wide jam below 0.3.
        let one = SizeDistribution::new(vec![1e-3], vec![1.0]).unwrap();
        let e = error(column_in_cylinder(&mut seeded_rng(1), 300, &one, Vec3::ZERO, 1.1e-3, 0.0, 0.3));
        assert!(e.contains("jammed") && e.contains("packing_fraction"), "{e}");
        assert!(column(1, 10, 0.01, 0.31).is_err());
    }
}
