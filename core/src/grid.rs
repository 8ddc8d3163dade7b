//! The grid of columns over the box, and its tiles: the unit of incremental work.

use serde::{Deserialize, Serialize};

use crate::geometry::Rect;

/// Columns per tile side. A tile is `TILE_SIZE x TILE_SIZE` columns (smaller at the east and
/// north edges when the grid is not a multiple of it).
pub const TILE_SIZE: u32 = 32;

/// The most columns a drag's preview evaluates ([`Grid::for_preview`]): 256 x 256.
pub const PREVIEW_COLUMNS: usize = 256 * 256;

/// The most columns a grid may have along one side.
pub const MAX_COLUMNS: u32 = 2048;

/// The model's box and its columns. The box is `[0, Lx] x [0, Ly] x [0, Lz]` metres with the
/// origin at the south-west floor corner; column `(i, j)` stands at the centre of cell
/// `[i dx, (i+1) dx] x [j dy, (j+1) dy]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// Columns along x (east) and y (north).
    pub columns: [u32; 2],
    /// Box size `[Lx, Ly, Lz]` in metres.
    pub size_m: [f64; 3],
}

/// Computes column centres; the same values as [`Grid::column_center`].
#[derive(Clone, Copy, Debug)]
pub struct Centers {
    dx: f64,
    dy: f64,
}

impl Centers {
    /// Map position of the centre of column `(i, j)`.
    #[inline]
    pub fn at(&self, i: u32, j: u32) -> [f64; 2] {
        [
            (f64::from(i) + 0.5) * self.dx,
            (f64::from(j) + 0.5) * self.dy,
        ]
    }
}

/// A tile index, row-major over the tile grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TileId(pub u32);

/// The columns of one tile: `i0..i1` along x and `j0..j1` along y.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileColumns {
    /// First column along x.
    pub i0: u32,
    /// One past the last column along x.
    pub i1: u32,
    /// First column along y.
    pub j0: u32,
    /// One past the last column along y.
    pub j1: u32,
}

impl TileColumns {
    /// Columns along x.
    pub fn width(&self) -> u32 {
        self.i1 - self.i0
    }

    /// Columns along y.
    pub fn height(&self) -> u32 {
        self.j1 - self.j0
    }

    /// Number of columns.
    pub fn count(&self) -> usize {
        (self.width() * self.height()) as usize
    }
}

impl Grid {
    /// Width and depth of one cell, in metres.
    pub fn cell_size_m(&self) -> [f64; 2] {
        [
            self.size_m[0] / f64::from(self.columns[0]),
            self.size_m[1] / f64::from(self.columns[1]),
        ]
    }

    /// Area of one cell in square metres.
    pub fn cell_area_m2(&self) -> f64 {
        let [dx, dy] = self.cell_size_m();
        dx * dy
    }

    /// The same box with `factor` times fewer columns along each side (rounded up, at least
    /// one): what a drag previews on before the full grid is evaluated again.
    pub fn coarser(&self, factor: u32) -> Grid {
        let factor = factor.max(1);
        Grid {
            columns: self.columns.map(|n| n.div_ceil(factor).max(1)),
            size_m: self.size_m,
        }
    }

    /// The grid a drag previews on (a slider or a pad moved, the model shown as it moves):
    /// the same box, halved along each side until it has at most [`PREVIEW_COLUMNS`] columns;
    /// `None` when it has that few already. The full grid is evaluated once the drag stops.
    pub fn for_preview(&self) -> Option<Grid> {
        let mut factor = 1;
        while self.coarser(factor).column_count() > PREVIEW_COLUMNS {
            factor *= 2;
        }
        (factor > 1).then(|| self.coarser(factor))
    }

    /// Number of columns.
    pub fn column_count(&self) -> usize {
        self.columns[0] as usize * self.columns[1] as usize
    }

    /// A value given at every column centre (row-major, `values[j * nx + i]`) at map point
    /// `p`, bilinear between the centres; `None` outside them.
    pub fn bilinear(&self, values: &[f32], p: [f64; 2]) -> Option<f64> {
        let [nx, ny] = self.columns;
        let [dx, dy] = self.cell_size_m();
        let (u, v) = (p[0] / dx - 0.5, p[1] / dy - 0.5);
        let inside =
            (0.0..=f64::from(nx - 1)).contains(&u) && (0.0..=f64::from(ny - 1)).contains(&v);
        inside.then(|| self.bilinear_uv(values, u, v))
    }

    /// [`Grid::bilinear`] with `p` moved onto the nearest point the column centres span (the
    /// value beyond the outermost centres is theirs).
    pub fn bilinear_clamped(&self, values: &[f32], p: [f64; 2]) -> f64 {
        let [nx, ny] = self.columns;
        let [dx, dy] = self.cell_size_m();
        let u = (p[0] / dx - 0.5).clamp(0.0, f64::from(nx - 1));
        let v = (p[1] / dy - 0.5).clamp(0.0, f64::from(ny - 1));
        self.bilinear_uv(values, u, v)
    }

    /// Bilinear at grid coordinates `u`, `v` (column indices, fractional) within the grid.
    fn bilinear_uv(&self, values: &[f32], u: f64, v: f64) -> f64 {
        let [nx, ny] = self.columns;
        // Both are at least 0, where truncating is flooring (and needs no call to `floor`,
        // which is not an instruction of baseline x86-64).
        debug_assert!(u >= 0.0 && v >= 0.0);
        let (i0, j0) = (u as u32, v as u32);
        let (i1, j1) = ((i0 + 1).min(nx - 1), (j0 + 1).min(ny - 1));
        let (fu, fv) = (u - f64::from(i0), v - f64::from(j0));
        let e = |i: u32, j: u32| f64::from(values[(j * nx + i) as usize]);
        let a = e(i0, j0) + (e(i1, j0) - e(i0, j0)) * fu;
        let b = e(i0, j1) + (e(i1, j1) - e(i0, j1)) * fu;
        a + (b - a) * fv
    }

    /// Map position of the centre of column `(i, j)`.
    #[inline]
    pub fn column_center(&self, i: u32, j: u32) -> [f64; 2] {
        self.centers().at(i, j)
    }

    /// Column centres without dividing for each one, for loops over many columns.
    pub fn centers(&self) -> Centers {
        let [dx, dy] = self.cell_size_m();
        Centers { dx, dy }
    }

    /// The column whose cell contains the map point, or `None` outside the box. A point on
    /// the east or north edge belongs to the last column.
    pub fn column_containing(&self, x: f64, y: f64) -> Option<(u32, u32)> {
        if !(0.0..=self.size_m[0]).contains(&x) || !(0.0..=self.size_m[1]).contains(&y) {
            return None;
        }
        let [dx, dy] = self.cell_size_m();
        let i = ((x / dx) as u32).min(self.columns[0] - 1);
        let j = ((y / dy) as u32).min(self.columns[1] - 1);
        Some((i, j))
    }

    /// Tiles along x and y.
    pub fn tiles(&self) -> [u32; 2] {
        [
            self.columns[0].div_ceil(TILE_SIZE),
            self.columns[1].div_ceil(TILE_SIZE),
        ]
    }

    /// Number of tiles.
    pub fn tile_count(&self) -> usize {
        let [tx, ty] = self.tiles();
        tx as usize * ty as usize
    }

    /// The columns of a tile.
    pub fn tile_columns(&self, tile: TileId) -> TileColumns {
        let tx = self.tiles()[0];
        let (ti, tj) = (tile.0 % tx, tile.0 / tx);
        TileColumns {
            i0: ti * TILE_SIZE,
            i1: ((ti + 1) * TILE_SIZE).min(self.columns[0]),
            j0: tj * TILE_SIZE,
            j1: ((tj + 1) * TILE_SIZE).min(self.columns[1]),
        }
    }

    /// The tile holding column `(i, j)` and the column's index inside the tile (row-major).
    #[inline]
    pub fn tile_of(&self, i: u32, j: u32) -> (TileId, usize) {
        let tx = self.tiles()[0];
        let tile = TileId((j / TILE_SIZE) * tx + i / TILE_SIZE);
        let cols = self.tile_columns(tile);
        let local = (j - cols.j0) * cols.width() + (i - cols.i0);
        (tile, local as usize)
    }

    /// The rectangle spanned by the column centres of a tile. Anything that changes no column
    /// centre in it leaves the tile alone.
    pub fn tile_rect(&self, tile: TileId) -> Rect {
        let c = self.tile_columns(tile);
        Rect::new(
            self.column_center(c.i0, c.j0),
            self.column_center(c.i1 - 1, c.j1 - 1),
        )
    }

    /// The range of column indices along `axis` whose centres lie in `[lo, hi]`, clamped to the
    /// grid; empty (`start >= end`) when there are none.
    fn column_range(&self, axis: usize, lo: f64, hi: f64) -> std::ops::Range<u32> {
        let d = self.cell_size_m()[axis];
        let n = self.columns[axis];
        // Centre k is at (k + 0.5) d, so it lies in [lo, hi] for k in [lo/d - 0.5, hi/d - 0.5].
        let first = (lo / d - 0.5).ceil().max(0.0);
        let last = (hi / d - 0.5).floor();
        if first.is_nan() || last.is_nan() || first > last || last < 0.0 || first >= f64::from(n) {
            return 0..0;
        }
        (first as u32)..((last as u32).min(n - 1) + 1)
    }

    /// Every tile with at least one column centre inside `rect`.
    pub fn tiles_touching(&self, rect: &Rect) -> TileSet {
        let mut set = TileSet::empty(self);
        if rect.is_empty() {
            return set;
        }
        let xs = self.column_range(0, rect.min[0], rect.max[0]);
        let ys = self.column_range(1, rect.min[1], rect.max[1]);
        if xs.is_empty() || ys.is_empty() {
            return set;
        }
        let tx = self.tiles()[0];
        for tj in ys.start / TILE_SIZE..=(ys.end - 1) / TILE_SIZE {
            for ti in xs.start / TILE_SIZE..=(xs.end - 1) / TILE_SIZE {
                set.insert(TileId(tj * tx + ti));
            }
        }
        set
    }
}

/// A set of tiles of one grid, as a bit set.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TileSet {
    words: Vec<u64>,
    len: usize,
}

impl TileSet {
    /// No tile of `grid`.
    pub fn empty(grid: &Grid) -> Self {
        let len = grid.tile_count();
        Self {
            words: vec![0; len.div_ceil(64)],
            len,
        }
    }

    /// Every tile of `grid`.
    pub fn all(grid: &Grid) -> Self {
        let mut set = Self::empty(grid);
        for t in 0..set.len {
            set.words[t / 64] |= 1 << (t % 64);
        }
        set
    }

    /// Adds a tile.
    pub fn insert(&mut self, tile: TileId) {
        let t = tile.0 as usize;
        debug_assert!(t < self.len);
        self.words[t / 64] |= 1 << (t % 64);
    }

    /// True when the tile is in the set.
    #[inline]
    pub fn contains(&self, tile: TileId) -> bool {
        let t = tile.0 as usize;
        t < self.len && self.words[t / 64] & (1 << (t % 64)) != 0
    }

    /// Adds every tile of `other`.
    pub fn union_with(&mut self, other: &TileSet) {
        debug_assert_eq!(self.len, other.len);
        for (w, o) in self.words.iter_mut().zip(&other.words) {
            *w |= o;
        }
    }

    /// Number of tiles in the set.
    pub fn count(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// True when no tile is in the set.
    pub fn is_empty(&self) -> bool {
        self.words.iter().all(|&w| w == 0)
    }

    /// The tiles in ascending order.
    pub fn iter(&self) -> impl Iterator<Item = TileId> + '_ {
        (0..self.len)
            .filter(|&t| self.words[t / 64] & (1 << (t % 64)) != 0)
            .map(|t| TileId(t as u32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid {
            columns: [70, 40],
            size_m: [700.0, 400.0, 100.0],
        }
    }

    #[test]
    fn tiles_cover_the_grid_once() {
        let g = grid();
        assert_eq!(g.tiles(), [3, 2]);
        let mut seen = vec![0u8; g.column_count()];
        for t in 0..g.tile_count() as u32 {
            let c = g.tile_columns(TileId(t));
            for j in c.j0..c.j1 {
                for i in c.i0..c.i1 {
                    seen[(j * 70 + i) as usize] += 1;
                    assert_eq!(g.tile_of(i, j).0, TileId(t));
                }
            }
        }
        assert!(seen.iter().all(|&n| n == 1));
    }

    #[test]
    fn a_coarser_grid_spans_the_same_box() {
        let g = grid();
        let c = g.coarser(2);
        assert_eq!(c.columns, [35, 20]);
        assert_eq!(c.size_m, g.size_m);
        assert_eq!(c.cell_size_m(), [20.0, 20.0]);
        // Rounded up, never empty; a factor of 0 or 1 changes nothing.
        assert_eq!(g.coarser(3).columns, [24, 14]);
        assert_eq!(g.coarser(100).columns, [1, 1]);
        assert_eq!(g.coarser(0), g);
        assert_eq!(g.coarser(1), g);
        // Previews: halved until small enough, and none for a grid small already.
        let big = Grid {
            columns: [1000, 600],
            size_m: [1000.0, 600.0, 100.0],
        };
        assert_eq!(big.for_preview().map(|p| p.columns), Some([250, 150]));
        assert_eq!(g.for_preview(), None);
    }

    #[test]
    fn column_lookup() {
        let g = grid();
        assert_eq!(g.column_containing(0.0, 0.0), Some((0, 0)));
        assert_eq!(g.column_containing(15.0, 25.0), Some((1, 2)));
        assert_eq!(g.column_containing(700.0, 400.0), Some((69, 39)));
        assert_eq!(g.column_containing(-1.0, 0.0), None);
        assert_eq!(g.column_containing(f64::NAN, 0.0), None);
        assert_eq!(g.column_center(0, 0), [5.0, 5.0]);
    }

    #[test]
    fn tiles_touching_uses_column_centres() {
        let g = grid();
        // Column centres are at 5, 15, ...; tile 1 starts at column 32 (centre 325).
        let r = Rect::new([320.0, 0.0], [324.0, 10.0]);
        assert!(g.tiles_touching(&r).is_empty());
        let r = Rect::new([320.0, 0.0], [325.0, 10.0]);
        let s = g.tiles_touching(&r);
        assert_eq!(s.iter().collect::<Vec<_>>(), vec![TileId(1)]);
        let all = g.tiles_touching(&Rect::new([-1e9, -1e9], [1e9, 1e9]));
        assert_eq!(all, TileSet::all(&g));
        assert!(
            g.tiles_touching(&Rect::new([800.0, 0.0], [900.0, 10.0]))
                .is_empty()
        );
    }
}
