//! A regular grid of values over the map: what an ESRI ASCII grid or a GeoTIFF holds, a
//! terrain's elevations, a grid of the evaluated model.

use serde::{Deserialize, Serialize};

/// A grid of values, cells `cell[0]` by `cell[1]` metres from the lower-left corner `corner`.
/// `values` runs row by row from the north, `NaN` where there is no data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Raster {
    /// Columns, west to east.
    pub ncols: usize,
    /// Rows, north to south.
    pub nrows: usize,
    /// The lower-left corner of the grid (not of a cell's centre), in the grid's coordinates:
    /// a DEM's projected coordinates, or map metres.
    pub corner: [f64; 2],
    /// The cell size along x and y, metres.
    pub cell: [f64; 2],
    /// The values, `ncols * nrows` of them, the first row the northernmost; `NaN` for none.
    pub values: Vec<f64>,
}

impl Raster {
    /// A grid of `ncols` by `nrows` cells whose value at column `i` from the west and row `r`
    /// from the north is `value(i, r)`.
    pub fn from_fn(
        [ncols, nrows]: [usize; 2],
        corner: [f64; 2],
        cell: [f64; 2],
        value: impl Fn(usize, usize) -> f64,
    ) -> Raster {
        Raster {
            ncols,
            nrows,
            corner,
            cell,
            values: (0..nrows)
                .flat_map(|r| (0..ncols).map(move |i| (i, r)))
                .map(|(i, r)| value(i, r))
                .collect(),
        }
    }

    /// The value at column `i` from the west and row `r` from the north.
    pub fn at(&self, i: usize, r: usize) -> f64 {
        self.values[r * self.ncols + i]
    }

    /// The grid's width and height, metres.
    pub fn extent_m(&self) -> [f64; 2] {
        [
            self.ncols as f64 * self.cell[0],
            self.nrows as f64 * self.cell[1],
        ]
    }

    /// The smallest and largest value with data (`None` when no cell has any).
    pub fn range(&self) -> Option<[f64; 2]> {
        self.values
            .iter()
            .filter(|v| v.is_finite())
            .fold(None, |r, &v| match r {
                None => Some([v, v]),
                Some([lo, hi]) => Some([lo.min(v), hi.max(v)]),
            })
    }

    /// Checks the shape: at least one cell, as many values as cells, positive finite cell
    /// sizes and a finite corner.
    pub fn check(&self) -> Result<(), String> {
        if self.ncols == 0 || self.nrows == 0 {
            return Err("a grid needs at least one cell".into());
        }
        if self.ncols.checked_mul(self.nrows) != Some(self.values.len()) {
            return Err(format!(
                "a grid of {} x {} cells has {} values",
                self.ncols,
                self.nrows,
                self.values.len()
            ));
        }
        if !self.cell.iter().all(|c| c.is_finite() && *c > 0.0) {
            return Err("a grid's cell size must be positive".into());
        }
        if !self.corner.iter().all(|c| c.is_finite()) {
            return Err("a grid's corner must be finite".into());
        }
        Ok(())
    }

    /// The value at `p`, metres east and north of the lower-left corner: bilinear between the
    /// centres of the four nearest cells, each edge's values held beyond the outer centres.
    /// The grid must have no gaps ([`Raster::fill_gaps`]).
    pub fn sample(&self, p: [f64; 2]) -> f64 {
        // Fractional cell indices of `p`, cell centres at whole numbers; rows from the south.
        let at = |x: f64, cell: f64, n: usize| -> (usize, usize, f64) {
            let u = (x / cell - 0.5).clamp(0.0, (n - 1) as f64);
            if u.is_nan() {
                return (0, 0, 0.0);
            }
            let k = (u.floor() as usize).min(n - 1);
            (k, (k + 1).min(n - 1), u - k as f64)
        };
        let (i0, i1, tx) = at(p[0], self.cell[0], self.ncols);
        let (s0, s1, ty) = at(p[1], self.cell[1], self.nrows);
        let row = |s: usize| self.nrows - 1 - s;
        let south = self.at(i0, row(s0)) * (1.0 - tx) + self.at(i1, row(s0)) * tx;
        let north = self.at(i0, row(s1)) * (1.0 - tx) + self.at(i1, row(s1)) * tx;
        south * (1.0 - ty) + north * ty
    }

    /// Fills the cells without data from their neighbours, in rings from the cells that have
    /// data: each takes the mean of its filled neighbours (of eight). Returns how many were
    /// filled; an error when no cell has data.
    pub fn fill_gaps(&mut self) -> Result<usize, String> {
        let (nc, nr) = (self.ncols, self.nrows);
        let mut front: Vec<usize> = Vec::new();
        let known = |v: &[f64], k: usize| v[k].is_finite();
        let neighbours = move |k: usize| {
            let (i, r) = ((k % nc) as isize, (k / nc) as isize);
            (-1..=1)
                .flat_map(move |dr| (-1..=1).map(move |di| (i + di, r + dr)))
                .filter(move |&(x, y)| {
                    (x, y) != (i, r) && x >= 0 && y >= 0 && (x as usize) < nc && (y as usize) < nr
                })
                .map(move |(x, y)| y as usize * nc + x as usize)
        };
        let gaps = self.values.iter().filter(|v| !v.is_finite()).count();
        if gaps == 0 {
            return Ok(0);
        }
        if gaps == self.values.len() {
            return Err("no cell of the grid has data".into());
        }
        for k in 0..self.values.len() {
            if !known(&self.values, k) && neighbours(k).any(|n| known(&self.values, n)) {
                front.push(k);
            }
        }
        let mut queued = vec![false; self.values.len()];
        for &k in &front {
            queued[k] = true;
        }
        while !front.is_empty() {
            // Every cell of the ring takes its value from the cells filled before the ring.
            let filled: Vec<f64> = front
                .iter()
                .map(|&k| {
                    let (sum, n) = neighbours(k)
                        .filter(|&n| known(&self.values, n))
                        .fold((0.0, 0u32), |(s, c), n| (s + self.values[n], c + 1));
                    sum / f64::from(n)
                })
                .collect();
            for (&k, v) in front.iter().zip(filled) {
                self.values[k] = v;
            }
            let mut next = Vec::new();
            for &k in &front {
                for n in neighbours(k) {
                    if !queued[n] && !known(&self.values, n) {
                        queued[n] = true;
                        next.push(n);
                    }
                }
            }
            front = next;
        }
        Ok(gaps)
    }
}

/// Averages a grid of `ncols` by `nrows` cells down by square blocks, so that at most
/// `max_cells` remain, as its values arrive in any order: memory stays bounded whatever size a
/// file claims. A block's value is the mean of its cells with data.
pub(crate) struct Downsampler {
    /// Cells of the input per block side (1: as read).
    pub(crate) block: usize,
    out_cols: usize,
    out_rows: usize,
    sum: Vec<f64>,
    hits: Vec<u32>,
    /// Cells given as having no data.
    pub(crate) nodata_cells: usize,
}

impl Downsampler {
    pub(crate) fn new(ncols: usize, nrows: usize, max_cells: usize) -> Downsampler {
        let cells = ncols as f64 * nrows as f64;
        let max = max_cells.max(1) as f64;
        let mut block = (cells / max).sqrt().ceil().max(1.0) as usize;
        while block > 1 && cells / ((block - 1) * (block - 1)) as f64 <= max {
            block -= 1;
        }
        while cells / (block * block) as f64 > max {
            block += 1;
        }
        let (out_cols, out_rows) = (ncols.div_ceil(block), nrows.div_ceil(block));
        Downsampler {
            block,
            out_cols,
            out_rows,
            sum: vec![0.0; out_cols * out_rows],
            hits: vec![0; out_cols * out_rows],
            nodata_cells: 0,
        }
    }

    /// The value of the input cell at column `i` and row `r` from the north; `None` for no
    /// data.
    #[inline]
    pub(crate) fn add(&mut self, i: usize, r: usize, value: Option<f64>) {
        match value {
            None => self.nodata_cells += 1,
            Some(v) => {
                let k = (r / self.block) * self.out_cols + i / self.block;
                self.sum[k] += v;
                self.hits[k] += 1;
            }
        }
    }

    /// The averaged grid, its lower-left corner at `corner` and input cells `cell` metres.
    pub(crate) fn finish(self, corner: [f64; 2], cell: [f64; 2]) -> Raster {
        let values = self
            .sum
            .iter()
            .zip(&self.hits)
            .map(|(&s, &n)| if n == 0 { f64::NAN } else { s / f64::from(n) })
            .collect();
        let b = self.block as f64;
        Raster {
            ncols: self.out_cols,
            nrows: self.out_rows,
            corner,
            cell: [cell[0] * b, cell[1] * b],
            values,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn raster(ncols: usize, nrows: usize, values: Vec<f64>) -> Raster {
        Raster {
            ncols,
            nrows,
            corner: [0.0, 0.0],
            cell: [10.0, 20.0],
            values,
        }
    }

    #[test]
    fn samples_are_bilinear_between_cell_centres_and_held_beyond() {
        // Rows from the north: the south row is 0, 10; the north row 20, 30.
        let r = raster(2, 2, vec![20.0, 30.0, 0.0, 10.0]);
        // Cell centres: x 5 and 15, y 10 (south) and 30 (north).
        assert_eq!(r.sample([5.0, 10.0]), 0.0);
        assert_eq!(r.sample([15.0, 30.0]), 30.0);
        assert_eq!(r.sample([10.0, 20.0]), 15.0);
        assert_eq!(r.sample([-100.0, -100.0]), 0.0);
        assert_eq!(r.sample([100.0, 20.0]), 20.0);
        assert_eq!(r.sample([f64::NAN, 10.0]), 0.0);
    }

    #[test]
    fn gaps_fill_from_their_neighbours_ring_by_ring() {
        let n = f64::NAN;
        let mut r = raster(4, 1, vec![8.0, n, n, n]);
        assert_eq!(r.fill_gaps(), Ok(3));
        assert_eq!(r.values, vec![8.0; 4]);
        let mut r = raster(3, 1, vec![2.0, n, 4.0]);
        assert_eq!(r.fill_gaps(), Ok(1));
        assert_eq!(r.values, vec![2.0, 3.0, 4.0]);
        let mut r = raster(2, 1, vec![n, n]);
        assert!(r.fill_gaps().is_err());
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

        /// Filling leaves no gap, keeps every value there was, and stays within their range;
        /// a sample lies within the range too.
        #[test]
        fn filled_grids_have_no_gaps_and_keep_their_range(
            cells in prop::collection::vec(prop::option::of(-50.0f64..50.0), 1..60),
            ncols in 1usize..8,
            p in (-20.0f64..200.0, -20.0f64..200.0),
        ) {
            let nrows = cells.len().div_ceil(ncols);
            let mut values: Vec<f64> = cells.iter().map(|c| c.unwrap_or(f64::NAN)).collect();
            values.resize(ncols * nrows, f64::NAN);
            let mut r = raster(ncols, nrows, values.clone());
            match (r.range(), r.fill_gaps()) {
                (None, result) => prop_assert!(result.is_err()),
                (Some([lo, hi]), Ok(filled)) => {
                    prop_assert_eq!(filled, values.iter().filter(|v| v.is_nan()).count());
                    for (before, after) in values.iter().zip(&r.values) {
                        prop_assert!(after.is_finite() && *after >= lo - 1e-9 && *after <= hi + 1e-9);
                        if before.is_finite() {
                            prop_assert_eq!(before, after);
                        }
                    }
                    let s = r.sample([p.0, p.1]);
                    prop_assert!(s >= lo - 1e-9 && s <= hi + 1e-9, "{} not in {}..{}", s, lo, hi);
                }
                (Some(_), Err(e)) => prop_assert!(false, "{}", e),
            }
        }
    }
}
