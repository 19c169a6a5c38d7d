//! Uniform cell grid over the domain box. Cells are at least as wide as the largest
//! interaction cutoff, so all partners of a particle lie in its 27 neighbouring cells.

use crate::math::Vec3;

/// Cell grid with particles bucketed by cell (counting sort, CSR layout).
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    lo: Vec3,
    inv_cell: f64,
    dims: [usize; 3],
    /// `start[c]..start[c+1]` indexes `items` for cell c.
    start: Vec<u32>,
    /// Particle slots, grouped by cell.
    items: Vec<u32>,
}

impl CellGrid {
    /// Grid over `[lo, hi]` with cells of at least `min_cell` [m], at most about
    /// `max_cells` cells in all (cells grow if the box is large).
    pub fn new(lo: Vec3, hi: Vec3, min_cell: f64, max_cells: usize) -> Self {
        let ext = hi - lo;
        let mut cell = min_cell;
        loop {
            let dims = [
                ((ext.x / cell).floor() as usize).max(1),
                ((ext.y / cell).floor() as usize).max(1),
                ((ext.z / cell).floor() as usize).max(1),
            ];
            if dims[0] * dims[1] * dims[2] <= max_cells.max(1) {
                // Stretch cells to fill the box exactly (each cell ≥ min_cell).
                let size = (ext.x / dims[0] as f64).min(ext.y / dims[1] as f64).min(ext.z / dims[2] as f64);
                return CellGrid { lo, inv_cell: 1.0 / size.max(min_cell), dims, start: Vec::new(), items: Vec::new() };
            }
            cell *= 1.25;
        }
    }

    /// Cell coordinates of `x` (clamped into the grid).
    #[inline]
    pub fn coords(&self, x: Vec3) -> [usize; 3] {
        let r = (x - self.lo) * self.inv_cell;
        let c = |v: f64, d: usize| (v.max(0.0) as usize).min(d - 1);
        [c(r.x, self.dims[0]), c(r.y, self.dims[1]), c(r.z, self.dims[2])]
    }

    /// Linear index of a cell (x fastest).
    #[inline]
    pub fn linear(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Key of `x` on a Morton (Z-order) curve through sub-cells of half the cell size, so
    /// that particles close in space get close keys (used for spatial sorting).
    #[inline]
    pub fn morton_key(&self, x: Vec3) -> u64 {
        let r = (x - self.lo) * (2.0 * self.inv_cell);
        let c = |v: f64| (v.max(0.0) as u64).min((1 << 21) - 1);
        spread(c(r.x)) | (spread(c(r.y)) << 1) | (spread(c(r.z)) << 2)
    }

    /// Bucket the particles at positions `x` by cell.
    pub fn build(&mut self, x: &[Vec3]) {
        let ncell = self.dims[0] * self.dims[1] * self.dims[2];
        let cell_of: Vec<u32> = x.iter().map(|&p| self.linear(self.coords(p)) as u32).collect();
        self.start.clear();
        self.start.resize(ncell + 1, 0);
        for &c in &cell_of {
            self.start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.start[c + 1] += self.start[c];
        }
        let mut fill = self.start.clone();
        self.items.clear();
        self.items.resize(x.len(), 0);
        for (slot, &c) in cell_of.iter().enumerate() {
            self.items[fill[c as usize] as usize] = slot as u32;
            fill[c as usize] += 1;
        }
    }

    /// Call `f(slot)` for every particle in the 27 cells around `x` (after [`CellGrid::build`]).
    #[inline]
    pub fn for_each_near(&self, x: Vec3, mut f: impl FnMut(u32)) {
        let c = self.coords(x);
        let range = |v: usize, d: usize| v.saturating_sub(1)..(v + 2).min(d);
        for cz in range(c[2], self.dims[2]) {
            for cy in range(c[1], self.dims[1]) {
                for cx in range(c[0], self.dims[0]) {
                    let l = self.linear([cx, cy, cz]);
                    for &s in &self.items[self.start[l] as usize..self.start[l + 1] as usize] {
                        f(s);
                    }
                }
            }
        }
    }
}

/// Spread the low 21 bits of `v` so that bit k moves to bit 3k.
fn spread(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | (x << 32)) & 0x1f_0000_0000_ffff;
    x = (x | (x << 16)) & 0x1f_0000_ff00_00ff;
    x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
    x = (x | (x << 2)) & 0x1249_2492_4924_9249;
    x
}

#[cfg(test)]
mod tests {
    use super::spread;

    #[test]
    fn spread_interleaves_bits() {
        assert_eq!(spread(0b1), 0b1);
        assert_eq!(spread(0b11), 0b1001);
        assert_eq!(spread(0b101), 0b1_000_001);
        assert_eq!(spread((1 << 21) - 1).count_ones(), 21);
    }
}
