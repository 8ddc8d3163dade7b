//! Imprints: events turned into what each column needs, the relative value `r` of Paper B's
//! relative layers, one imprint per step of the event.
//!
//! Relative values are computed a tile at a time, with the stroke segments culled to those
//! that can matter inside the tile.

use crate::event::HorizonRule;
use crate::section::SectionSurface;
use std::f64::consts::PI;
use std::ops::Range;
use std::sync::Arc;

use crate::column::{Column, ColumnLayer, LayerId, MIN_EFFECT_M};
use crate::event::{AreaParams, Event, EventKind, RiverParams, SequenceTemplate, pressure_scale};
use crate::fault::{FaultField, FaultSurface};
use crate::geometry::{
    Rect, SegmentFrame, crossing_x, point_segment_sq, rect_segment_max_distance,
    rect_segment_max_distance_sq,
};
use crate::grid::{Grid, TileColumns, TileSet};
use crate::material::{Material, MaterialId};
use crate::stroke::{Stroke, inscribed_radius};

/// The rectangle that contains every point.
const EVERYWHERE: Rect = Rect::new([f64::NEG_INFINITY; 2], [f64::INFINITY; 2]);

/// The number of points key curves of a sequence are resampled to: enough to follow a
/// hand-drawn curve (four per sketched point), within bounds that keep evaluation cheap.
fn sequence_resolution(keys: &[Stroke]) -> usize {
    let most = keys.iter().map(Stroke::len).max().unwrap_or(0);
    (most * 4).clamp(64, 1024)
}

/// An event, prepared for evaluation.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Prepared {
    pub(crate) imprints: Vec<Imprint>,
    /// A fault event's surface and slip.
    pub(crate) fault: Option<PreparedFault>,
}

/// A fault, prepared: its surface, and the surface and slip share at every column.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PreparedFault {
    pub(crate) surface: FaultSurface,
    pub(crate) field: Arc<FaultField>,
}

/// One step of an event: a relative value per column and the layer it deposits or fills.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Imprint {
    /// The layer deposited (`r > 0`) or filled (`r < 0`), if any.
    pub(crate) layer: Option<ColumnLayer>,
    /// Outside this rectangle the relative value is zero.
    pub(crate) rect: Rect,
    /// The tiles with a column where the relative value can be non-zero.
    pub(crate) tiles: TileSet,
    pub(crate) shape: Shape,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Shape {
    /// The same value everywhere.
    Constant(f64),
    /// A channel along segments: `h = -alpha (1 + cos(pi d / r)) / 2` for `d < r`.
    River(RiverShape),
    /// A closed contour: `h = alpha (1 - cos(pi d / d_max)) / 2` inside.
    Area(AreaShape),
    /// A surface drawn on sections: its height `H` at each column, which the rule turns into
    /// the column's relative value from the column itself ([`HorizonRule::relative_value`]).
    Surface(SurfaceShape),
    /// A fold: the displacement at each column, by which the whole column moves
    /// ([`Column::shift`]).
    Shift(Arc<SectionSurface>),
}

/// A horizon's surface and rule, ready to evaluate.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct SurfaceShape {
    pub(crate) surface: Arc<SectionSurface>,
    pub(crate) rule: HorizonRule,
}

impl SurfaceShape {
    /// The relative value for `column` where the surface stands at `h_m`.
    #[inline]
    pub(crate) fn relative_value(&self, h_m: f64, column: &Column) -> f64 {
        self.rule
            .relative_value(h_m, column.sediment_top(), column.top())
    }
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct RiverShape {
    pub(crate) segments: Vec<RiverSegment>,
    /// Half the channel width, Paper B's `r`.
    pub(crate) half_width: f64,
}

/// A centreline segment with the channel depth at both ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RiverSegment {
    /// Which of the river's paths the segment belongs to; segments are stored path by path.
    pub(crate) path: u32,
    pub(crate) a: [f64; 2],
    pub(crate) b: [f64; 2],
    pub(crate) depth_a: f64,
    pub(crate) depth_b: f64,
}

impl RiverSegment {
    /// The channel depth at parameter `t` along the segment.
    #[inline]
    fn depth_at(&self, t: f64) -> f64 {
        self.depth_a + (self.depth_b - self.depth_a) * t
    }

    fn key(&self) -> [u64; 7] {
        [
            u64::from(self.path),
            self.a[0].to_bits(),
            self.a[1].to_bits(),
            self.b[0].to_bits(),
            self.b[1].to_bits(),
            self.depth_a.to_bits(),
            self.depth_b.to_bits(),
        ]
    }

    fn rect(&self, margin: f64) -> Rect {
        Rect::EMPTY
            .including(self.a)
            .including(self.b)
            .grown(margin)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct AreaShape {
    /// The edges of the contour, from each point to the next and from the last to the first.
    pub(crate) edges: Vec<([f64; 2], [f64; 2])>,
    /// Signed amplitude: positive deposits, negative erodes.
    pub(crate) alpha: f64,
    /// Largest distance from an inside point to the contour.
    pub(crate) d_max: f64,
}

/// The smaller of two numbers that are not NaN. `f64::min` also handles NaN, which costs a
/// few instructions more in the innermost loops; validated scenes hold no NaN.
#[inline]
fn fmin(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// The larger of two numbers that are not NaN; see [`fmin`].
#[inline]
fn fmax(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// Relative slack when ruling a segment out by its bounding box: the squared gap is computed
/// with different roundings than the squared distance, so a segment is skipped only when its
/// box is clearly (by far more than rounding) beyond the distance that could matter. This keeps
/// the result bit-identical to testing every segment.
const CULL_MARGIN: f64 = 1e-9;

/// `cos(pi z)` for `0 <= z <= 1`, within 4e-15 of the exact value, exactly 1 at 0 and -1 at 1.
///
/// The profiles are evaluated for every column an event reaches; this costs a fraction of a
/// general `cos`, which must reduce any argument first. `cos(pi z) = -cos(pi (1 - z))` brings
/// the argument into `[0, pi/2]`, where the Taylor series up to `x^18` is enough (the first
/// term left out is below 3.4e-15 there).
#[inline]
pub(crate) fn cos_pi(z: f64) -> f64 {
    let far = z > 0.5;
    let x = PI * if far { 1.0 - z } else { z };
    let x2 = x * x;
    // 1/(2n)! with alternating signs, n = 9 down to 1.
    const C: [f64; 9] = [
        1.0 / 6_402_373_705_728_000.0,
        -1.0 / 20_922_789_888_000.0,
        1.0 / 87_178_291_200.0,
        -1.0 / 479_001_600.0,
        1.0 / 3_628_800.0,
        -1.0 / 40_320.0,
        1.0 / 720.0,
        -1.0 / 24.0,
        1.0 / 2.0,
    ];
    let mut p = C[0];
    for c in &C[1..] {
        p = p * x2 + c;
    }
    // The last coefficient is +1/2: cos x = 1 - x^2 (1/2 - x^2 (1/24 - ...)).
    let c = 1.0 - x2 * p;
    if far { -c } else { c }
}

/// The relative value of a river at distance `d` (below `half_width`) from a segment where
/// the depth is `depth`.
#[inline]
pub(crate) fn river_profile(depth: f64, d: f64, half_width: f64) -> f64 {
    -depth * (1.0 + cos_pi(d / half_width)) * 0.5
}

/// The relative value of an area at distance `d` inside its contour.
#[inline]
pub(crate) fn area_profile(alpha: f64, d: f64, d_max: f64) -> f64 {
    let z = fmin(d / d_max, 1.0);
    alpha * (1.0 - cos_pi(z)) * 0.5
}

impl RiverShape {
    /// Number of paths (the river and its branches).
    pub(crate) fn path_count(&self) -> usize {
        self.segments.last().map_or(0, |s| s.path as usize + 1)
    }

    /// The relative value at `p` from every segment: for each path, the profile at the
    /// distance to its nearest segment (the earliest of equally near ones), with the depth
    /// interpolated at the nearest point (Paper B); where paths overlap, the deepest. The
    /// reference the block evaluation is held to.
    pub(crate) fn value_at(&self, p: [f64; 2]) -> f64 {
        let mut v = 0.0f64;
        let mut nearest = NearestSegment::NONE;
        for (k, s) in self.segments.iter().enumerate() {
            if s.path != nearest.path {
                v = self.deepest(v, &nearest);
                nearest = NearestSegment {
                    path: s.path,
                    ..NearestSegment::NONE
                };
            }
            let (d2, t) = point_segment_sq(p, s.a, s.b);
            if d2 < nearest.d2 {
                nearest.d2 = d2;
                nearest.segment = k;
                nearest.t = t;
            }
        }
        self.deepest(v, &nearest)
    }

    /// `v`, or the profile of the nearest segment of one path where that is deeper.
    #[inline]
    pub(crate) fn deepest(&self, v: f64, nearest: &NearestSegment) -> f64 {
        let d = nearest.d2.sqrt();
        if d < self.half_width {
            let depth = self.segments[nearest.segment].depth_at(nearest.t);
            let h = river_profile(depth, d, self.half_width);
            if h < v {
                return h;
            }
        }
        v
    }
}

/// The nearest segment of one path found so far.
#[derive(Clone, Copy, Debug)]
pub(crate) struct NearestSegment {
    pub(crate) path: u32,
    pub(crate) d2: f64,
    pub(crate) segment: usize,
    pub(crate) t: f64,
}

impl NearestSegment {
    pub(crate) const NONE: NearestSegment = NearestSegment {
        path: u32::MAX,
        d2: f64::INFINITY,
        segment: 0,
        t: 0.0,
    };
}

impl AreaShape {
    #[inline]
    pub(crate) fn segment(&self, k: usize) -> ([f64; 2], [f64; 2]) {
        self.edges[k]
    }

    /// Even-odd inside test, the same arithmetic as [`Stroke::contains`].
    pub(crate) fn contains(&self, p: [f64; 2]) -> bool {
        let mut inside = false;
        for k in 0..self.edges.len() {
            let (a, b) = self.segment(k);
            if let Some(x) = crossing_x(a, b, p[1])
                && p[0] < x
            {
                inside = !inside;
            }
        }
        inside
    }

    /// The relative value at an inside point `p`, from the nearest of every edge. The
    /// reference the block evaluation is held to.
    pub(crate) fn value_inside(&self, p: [f64; 2]) -> f64 {
        let d2 = self
            .edges
            .iter()
            .map(|&(a, b)| point_segment_sq(p, a, b).0)
            .fold(f64::INFINITY, fmin);
        area_profile(self.alpha, d2.sqrt(), self.d_max)
    }
}

impl RiverShape {
    /// The relative values of the block the scratch is set to (spanning `rect`), from the
    /// tile's candidate segments: the same nearest segment per path as
    /// [`RiverShape::value_at`] over every segment, found for the whole block at once.
    fn block_values(
        &self,
        rect: &Rect,
        candidates: &[usize],
        s: &mut BlockScratch,
        out: &mut [f64],
    ) -> bool {
        out.fill(0.0);
        // Segments farther than the half width from the block cannot reach its columns.
        let r = self.half_width;
        s.block.clear();
        for &k in candidates {
            let seg = &self.segments[k];
            let g2 = gap_sq(rect, seg.a, seg.b);
            if g2 < r * r * (1.0 + CULL_MARGIN) {
                s.block.push((k, g2));
            }
        }
        if s.block.is_empty() {
            return false;
        }
        // Per path, every column of the block is within `reach` of some segment, so a
        // segment farther than that from the whole block is never the nearest.
        s.reaches.clear();
        s.reaches.resize(self.path_count(), f64::INFINITY);
        for &(k, _) in &s.block {
            let seg = &self.segments[k];
            let m2 = rect_segment_max_distance_sq(rect, seg.a, seg.b);
            let best = &mut s.reaches[seg.path as usize];
            *best = fmin(*best, m2);
        }
        let reaches = &s.reaches;
        s.block.retain(|&(k, g2)| {
            let reach2 = reaches[self.segments[k].path as usize];
            g2 <= reach2 * (1.0 + CULL_MARGIN)
        });
        s.lanes.v.fill(0.0);
        s.lanes.segment.fill(0);
        // The candidates ascend, and segments are stored path by path, so the block's
        // segments come path by path in ascending order. Keeping the first of equally near
        // segments then picks the earliest, as `value_at` does.
        let mut start = 0;
        while start < s.block.len() {
            let path = self.segments[s.block[start].0].path;
            let end = start
                + s.block[start..]
                    .iter()
                    .take_while(|(k, _)| self.segments[*k].path == path)
                    .count();
            s.lanes.d2.fill(f64::INFINITY);
            for &(k, _) in &s.block[start..end] {
                let seg = &self.segments[k];
                s.lanes.nearer(seg.a, seg.b, k as u64);
            }
            // What `deepest` does, a lane at a time.
            let lanes = &mut *s.lanes;
            for m in 0..LANES {
                let segment = &self.segments[lanes.segment[m] as usize];
                lanes.depth[m] = segment.depth_at(lanes.t[m]);
            }
            for m in 0..LANES {
                let d = lanes.d2[m].sqrt();
                let h = river_profile(lanes.depth[m], d, r);
                let h = if d < r { h } else { f64::INFINITY };
                let v = lanes.v[m];
                lanes.v[m] = if h < v { h } else { v };
            }
            start = end;
        }
        out.copy_from_slice(&s.lanes.v[..out.len()]);
        out.iter().any(|&v| v != 0.0)
    }
}

impl AreaShape {
    /// The relative values of the block `b` (spanning `rect`) of the tile `cols`, from the
    /// tile's candidate edges and which of its columns are inside.
    #[allow(
        clippy::too_many_arguments,
        reason = "the block, its tile and their buffers"
    )]
    fn block_values(
        &self,
        cols: TileColumns,
        b: TileColumns,
        rect: &Rect,
        candidates: &[usize],
        inside: &[bool],
        s: &mut BlockScratch,
        out: &mut [f64],
    ) -> bool {
        out.fill(0.0);
        let width = cols.width() as usize;
        let tile_index = |i: u32, j: u32| (j - cols.j0) as usize * width + (i - cols.i0) as usize;
        let any_inside =
            (b.j0..b.j1).any(|j| inside[tile_index(b.i0, j)..tile_index(b.i1, j)].contains(&true));
        if !any_inside {
            return false;
        }
        // Distance culling: every point of the block is within `limit` of some edge, so edges
        // farther than that from the whole block are never the nearest; beyond d_max the
        // profile is flat, so they do not matter either.
        let limit = candidates
            .iter()
            .map(|&k| reach(rect, self.edges[k].0))
            .fold(f64::INFINITY, f64::min)
            .min(self.d_max);
        // The nearest edge for the whole block at once, then the profile a lane at a time;
        // NaN marks the columns outside.
        let lanes = &mut *s.lanes;
        lanes.d2.fill(f64::INFINITY);
        for &k in candidates {
            let (a, e) = self.segment(k);
            if gap_sq(rect, a, e) <= limit * limit * (1.0 + CULL_MARGIN) {
                lanes.nearer_sq(a, e);
            }
        }
        let mut m = 0;
        for j in b.j0..b.j1 {
            for i in b.i0..b.i1 {
                if !inside[tile_index(i, j)] {
                    lanes.d2[m] = f64::NAN;
                }
                m += 1;
            }
        }
        for m in 0..LANES {
            let d2 = lanes.d2[m];
            let v = area_profile(self.alpha, d2.sqrt(), self.d_max);
            lanes.v[m] = if d2.is_nan() { 0.0 } else { v };
        }
        out.copy_from_slice(&lanes.v[..out.len()]);
        out.iter().any(|&v| v != 0.0)
    }
}

/// The columns of one block, at most [`BLOCK`]², and the nearest segment of one path found
/// for each so far. Positions past the block's columns are NaN, which is never nearer.
struct Lanes {
    px: [f64; LANES],
    py: [f64; LANES],
    d2: [f64; LANES],
    t: [f64; LANES],
    segment: [u64; LANES],
    /// The channel depth at the nearest point, and the value so far.
    depth: [f64; LANES],
    v: [f64; LANES],
    /// The block whose columns these are.
    block: Option<TileColumns>,
}

const LANES: usize = (BLOCK * BLOCK) as usize;

impl Default for Lanes {
    fn default() -> Self {
        Lanes {
            px: [f64::NAN; LANES],
            py: [f64::NAN; LANES],
            d2: [f64::INFINITY; LANES],
            t: [0.0; LANES],
            segment: [0; LANES],
            depth: [0.0; LANES],
            v: [0.0; LANES],
            block: None,
        }
    }
}

impl Lanes {
    /// Sets the column centres of the block `b`, row-major.
    fn set_block(&mut self, grid: &Grid, b: TileColumns) {
        let centers = grid.centers();
        self.block = Some(b);
        self.px.fill(f64::NAN);
        self.py.fill(f64::NAN);
        let mut m = 0;
        for j in b.j0..b.j1 {
            for i in b.i0..b.i1 {
                [self.px[m], self.py[m]] = centers.at(i, j);
                m += 1;
            }
        }
    }

    /// Where the segment `a`-`b` is nearer to a column than the nearest so far, records its
    /// squared distance.
    #[inline]
    fn nearer_sq(&mut self, a: [f64; 2], b: [f64; 2]) {
        let segment = SegmentFrame::new(a, b);
        for m in 0..LANES {
            let (e2, _) = segment.distance_sq([self.px[m], self.py[m]]);
            self.d2[m] = if e2 < self.d2[m] { e2 } else { self.d2[m] };
        }
    }

    /// Where the segment `a`-`b` (number `k`) is nearer to a column than the nearest so far,
    /// records its squared distance, the parameter of the nearest point and `k`.
    #[inline]
    fn nearer(&mut self, a: [f64; 2], b: [f64; 2], k: u64) {
        let segment = SegmentFrame::new(a, b);
        for m in 0..LANES {
            let (e2, u) = segment.distance_sq([self.px[m], self.py[m]]);
            // A select by bit mask, which the compiler vectorizes where it would not an `if`.
            let mask = u64::from(e2 < self.d2[m]).wrapping_neg();
            let pick = |new: u64, old: u64| (new & mask) | (old & !mask);
            self.d2[m] = f64::from_bits(pick(e2.to_bits(), self.d2[m].to_bits()));
            self.t[m] = f64::from_bits(pick(u.to_bits(), self.t[m].to_bits()));
            self.segment[m] = pick(k, self.segment[m]);
        }
    }
}

/// What an imprint needs over one tile, worked out once before the tile's blocks are
/// evaluated: the segments or edges that can matter there, and for an area which columns are
/// inside. Indexes into [`TileTables`].
#[derive(Clone, Debug)]
pub(crate) struct TileImprint {
    candidates: Range<usize>,
    inside: Range<usize>,
}

/// The tile-level tables of every imprint of the tile being evaluated, one after another.
#[derive(Default)]
pub(crate) struct TileTables {
    candidates: Vec<usize>,
    /// Per column of the tile, row-major: inside the area's contour.
    inside: Vec<bool>,
    crossings: Vec<f64>,
}

impl TileTables {
    /// Forgets the previous tile's tables, keeping the allocations.
    pub(crate) fn clear(&mut self) {
        self.candidates.clear();
        self.inside.clear();
    }
}

/// Reusable buffers for the relative values of one block.
#[derive(Default)]
pub(crate) struct BlockScratch {
    /// A river's segments near the block, with a lower bound of their squared distance to it.
    block: Vec<(usize, f64)>,
    reaches: Vec<f64>,
    lanes: Box<Lanes>,
}

impl BlockScratch {
    /// Prepares for the block `b`: every imprint's values for the block are then computed
    /// with this scratch.
    pub(crate) fn set_block(&mut self, grid: &Grid, b: TileColumns) {
        self.lanes.set_block(grid, b);
    }
}

/// A lower bound of the squared distance between a point of `rect` and the segment `a`-`b`:
/// the gap between the rectangle and the segment's bounding box, squared. Cheap, and never
/// more than the true value, so culling by it keeps every segment that matters.
#[inline]
fn gap_sq(rect: &Rect, a: [f64; 2], b: [f64; 2]) -> f64 {
    let dx = fmax(
        fmax(
            rect.min[0] - fmax(a[0], b[0]),
            fmin(a[0], b[0]) - rect.max[0],
        ),
        0.0,
    );
    let dy = fmax(
        fmax(
            rect.min[1] - fmax(a[1], b[1]),
            fmin(a[1], b[1]) - rect.max[1],
        ),
        0.0,
    );
    dx * dx + dy * dy
}

/// An upper bound of the largest distance from a point of `rect` to the segment `a`-`b`: the
/// distance from the farthest corner to the segment's start.
#[inline]
fn reach(rect: &Rect, a: [f64; 2]) -> f64 {
    let dx = fmax((a[0] - rect.min[0]).abs(), (a[0] - rect.max[0]).abs());
    let dy = fmax((a[1] - rect.min[1]).abs(), (a[1] - rect.max[1]).abs());
    (dx * dx + dy * dy).sqrt()
}

/// Columns per side of the blocks a tile is evaluated in: small enough that the tops of a
/// block's columns stay in the nearest cache while every event is applied to them, and that
/// segments can be culled finely.
const BLOCK: u32 = 8;

/// The blocks of a tile, with the rectangle spanned by each block's column centres.
pub(crate) fn blocks(
    grid: &Grid,
    cols: TileColumns,
) -> impl Iterator<Item = (TileColumns, Rect)> + '_ {
    (cols.j0..cols.j1)
        .step_by(BLOCK as usize)
        .flat_map(move |j0| {
            (cols.i0..cols.i1).step_by(BLOCK as usize).map(move |i0| {
                let b = TileColumns {
                    i0,
                    i1: (i0 + BLOCK).min(cols.i1),
                    j0,
                    j1: (j0 + BLOCK).min(cols.j1),
                };
                let rect = Rect::new(
                    grid.column_center(b.i0, b.j0),
                    grid.column_center(b.i1 - 1, b.j1 - 1),
                );
                (b, rect)
            })
        })
}

impl Imprint {
    /// Works out what the imprint needs over the tile `cols` (spanning `tile_rect`), or `None`
    /// when its relative value is zero on every column of the tile. A constant needs nothing.
    pub(crate) fn prepare_tile(
        &self,
        grid: &Grid,
        cols: TileColumns,
        tile_rect: &Rect,
        tables: &mut TileTables,
    ) -> Option<TileImprint> {
        let first = tables.candidates.len();
        let inside_first = tables.inside.len();
        match &self.shape {
            Shape::Constant(v) => {
                if *v == 0.0 {
                    return None;
                }
            }
            Shape::Surface(_) | Shape::Shift(_) => {}
            Shape::River(_) => {
                self.tile_candidates(tile_rect, &mut tables.candidates);
                if tables.candidates.len() == first {
                    return None;
                }
            }
            Shape::Area(area) => {
                // The even-odd test a row at a time: the crossings of the row's line with the
                // contour, then the parity of those east of each column.
                let centers = grid.centers();
                let mut any_inside = false;
                for j in cols.j0..cols.j1 {
                    let y = centers.at(cols.i0, j)[1];
                    let crossings = &mut tables.crossings;
                    crossings.clear();
                    for &(a, b) in &area.edges {
                        if let Some(x) = crossing_x(a, b, y) {
                            crossings.push(x);
                        }
                    }
                    crossings.sort_by(f64::total_cmp);
                    let mut west = 0; // crossings with x <= the column's x
                    for i in cols.i0..cols.i1 {
                        let x = centers.at(i, j)[0];
                        while west < crossings.len() && crossings[west] <= x {
                            west += 1;
                        }
                        let is_inside = (crossings.len() - west) % 2 == 1;
                        any_inside |= is_inside;
                        tables.inside.push(is_inside);
                    }
                }
                if !any_inside {
                    tables.inside.truncate(inside_first);
                    return None;
                }
                self.tile_candidates(tile_rect, &mut tables.candidates);
            }
        }
        Some(TileImprint {
            candidates: first..tables.candidates.len(),
            inside: inside_first..tables.inside.len(),
        })
    }

    /// Writes the relative value of every column of the block `b` (spanning `rect`) of the
    /// tile `cols` into `out` (row-major over the block) and returns false when all of them are
    /// zero. `prepared` is what [`Imprint::prepare_tile`] gave for the tile; `scratch` is set
    /// to the block ([`BlockScratch::set_block`]).
    #[allow(
        clippy::too_many_arguments,
        reason = "the block, its tile and their buffers"
    )]
    pub(crate) fn block_values(
        &self,
        cols: TileColumns,
        b: TileColumns,
        rect: &Rect,
        prepared: &TileImprint,
        tables: &TileTables,
        scratch: &mut BlockScratch,
        out: &mut [f64],
    ) -> bool {
        debug_assert_eq!(out.len(), b.count());
        debug_assert_eq!(
            scratch.lanes.block,
            Some(b),
            "the scratch is set to the block"
        );
        let candidates = &tables.candidates[prepared.candidates.clone()];
        match &self.shape {
            Shape::Constant(v) => {
                out.fill(*v);
                *v != 0.0
            }
            Shape::River(river) => river.block_values(rect, candidates, scratch, out),
            Shape::Area(area) => {
                let inside = &tables.inside[prepared.inside.clone()];
                area.block_values(cols, b, rect, candidates, inside, scratch, out)
            }
            Shape::Surface(SurfaceShape { surface, .. }) | Shape::Shift(surface) => {
                let lanes = &scratch.lanes;
                for (m, v) in out.iter_mut().enumerate() {
                    *v = surface.height_at([lanes.px[m], lanes.py[m]]);
                }
                true
            }
        }
    }

    /// The segments (of a river) or edges (of an area) that can matter for the columns inside
    /// `tile_rect`, in ascending order: for a river those nearer than the half width; for an
    /// area those that can be the nearest edge of some point within d_max. Appended to `out`.
    pub(crate) fn tile_candidates(&self, tile_rect: &Rect, out: &mut Vec<usize>) {
        match &self.shape {
            Shape::Constant(_) | Shape::Surface(_) | Shape::Shift(_) => {}
            Shape::River(river) => {
                let r = river.half_width;
                out.extend((0..river.segments.len()).filter(|&k| {
                    let s = &river.segments[k];
                    gap_sq(tile_rect, s.a, s.b) < r * r * (1.0 + CULL_MARGIN)
                }));
            }
            Shape::Area(area) => {
                // Every point of the tile is within `limit` of some edge, so edges farther
                // than that from the whole tile are never the nearest; beyond d_max the
                // profile is flat, so they do not matter either.
                let count = area.edges.len();
                let limit = (0..count)
                    .map(|k| {
                        let (a, b) = area.segment(k);
                        rect_segment_max_distance(tile_rect, a, b)
                    })
                    .fold(f64::INFINITY, f64::min)
                    .min(area.d_max);
                out.extend((0..count).filter(|&k| {
                    let (a, b) = area.segment(k);
                    gap_sq(tile_rect, a, b) <= limit * limit * (1.0 + CULL_MARGIN)
                }));
            }
        }
    }

    /// Applies the imprint's value `v` at a column (what [`Imprint::block_values`] or
    /// [`Imprint::value_at`] gave there): a relative value through the column semantics, a
    /// surface's height through its rule, a fold's displacement as a shift of the column.
    /// `before_erosion` runs just before the column is eroded (compaction records burial
    /// there). Values within [`MIN_EFFECT_M`] of zero do nothing.
    #[inline]
    pub(crate) fn apply_to(
        &self,
        v: f64,
        column: &mut Column,
        before_erosion: impl FnOnce(&mut Column),
    ) {
        let (r, layer) = match &self.shape {
            Shape::Shift(_) => {
                if v.abs() >= MIN_EFFECT_M {
                    column.shift(v);
                }
                return;
            }
            // A surface's layer is what it deposits: its erosion has no fill.
            Shape::Surface(s) => {
                let r = s.relative_value(v, column);
                (r, if r < 0.0 { None } else { self.layer })
            }
            _ => (v, self.layer),
        };
        if r.abs() >= MIN_EFFECT_M {
            if r < 0.0 {
                before_erosion(column);
            }
            column.apply(r, layer);
        }
    }

    /// The relative value at a single map point, from every segment (no culling). The
    /// reference the tiled evaluation is held to. For a surface, its height there (the
    /// relative value depends on the column too).
    pub(crate) fn value_at(&self, p: [f64; 2]) -> f64 {
        match &self.shape {
            Shape::Constant(v) => *v,
            Shape::Surface(s) => s.surface.height_at(p),
            Shape::Shift(surface) => surface.height_at(p),
            Shape::River(river) => river.value_at(p),
            Shape::Area(area) => {
                if area.contains(p) {
                    area.value_inside(p)
                } else {
                    0.0
                }
            }
        }
    }
}

impl Prepared {
    /// Prepares an event of a validated scene on `grid`.
    pub(crate) fn new(event: &Event, materials: &[Material], grid: &Grid) -> Prepared {
        Prepared::reusing(event, materials, grid, None)
    }

    /// Prepares an event, reusing what the same event prepared before (`old`) can give: a
    /// fault whose trace and profile did not change keeps its surface field (moving the slip
    /// slider costs no surface evaluation).
    pub(crate) fn reusing(
        event: &Event,
        materials: &[Material],
        grid: &Grid,
        old: Option<&Prepared>,
    ) -> Prepared {
        if let EventKind::Fault(f) = &event.kind {
            let surface = FaultSurface::new(f);
            let field = match old.and_then(|o| o.fault.as_ref()) {
                Some(o) if o.surface.same_surface(&surface) => Arc::clone(&o.field),
                _ => Arc::new(FaultField::new(&surface, grid)),
            };
            return Prepared {
                imprints: Vec::new(),
                fault: Some(PreparedFault { surface, field }),
            };
        }
        let layer = |step: usize, material: Option<MaterialId>| {
            material.map(|m| ColumnLayer {
                id: LayerId {
                    event: event.uid,
                    step: step as u16,
                },
                water: materials[m.0 as usize].is_water(),
            })
        };
        let imprints = match &event.kind {
            EventKind::Layer(l) => vec![Imprint {
                layer: layer(0, Some(l.material)),
                rect: EVERYWHERE,
                tiles: TileSet::all(grid),
                shape: Shape::Constant(l.thickness_m),
            }],
            EventKind::River(r) => vec![river_imprint(
                grid,
                &r.paths,
                &r.params,
                layer(0, r.params.fill),
            )],
            EventKind::Area(a) => area_imprint(grid, &a.contour, &a.params, |m| layer(0, m))
                .into_iter()
                .collect(),
            EventKind::Sequence(s) => {
                let closed = matches!(s.template, SequenceTemplate::Area(_));
                sequence_curves(&s.keys, s.steps, closed)
                    .iter()
                    .enumerate()
                    .filter_map(|(step, curve)| match &s.template {
                        SequenceTemplate::River(p) => Some(river_imprint(
                            grid,
                            std::slice::from_ref(curve),
                            p,
                            layer(step, p.fill),
                        )),
                        SequenceTemplate::Area(p) => {
                            area_imprint(grid, curve, p, |m| layer(step, m))
                        }
                    })
                    .collect()
            }
            EventKind::Horizon(h) => match SectionSurface::new(&h.sections) {
                Ok(surface) => vec![Imprint {
                    layer: layer(0, h.layer().map(|(_, m)| m)),
                    rect: EVERYWHERE,
                    tiles: TileSet::all(grid),
                    shape: Shape::Surface(SurfaceShape {
                        surface: Arc::new(surface),
                        rule: h.rule,
                    }),
                }],
                // A validated scene's sections make a surface.
                Err(_) => Vec::new(),
            },
            EventKind::Fold(f) => match SectionSurface::new(&f.sections) {
                Ok(surface) => vec![Imprint {
                    layer: None,
                    rect: EVERYWHERE,
                    tiles: TileSet::all(grid),
                    shape: Shape::Shift(Arc::new(surface)),
                }],
                Err(_) => Vec::new(),
            },
            EventKind::Terrain(t) => vec![Imprint {
                layer: layer(0, Some(t.material)),
                rect: EVERYWHERE,
                tiles: TileSet::all(grid),
                shape: Shape::Surface(SurfaceShape {
                    surface: Arc::new(SectionSurface::Terrain(Arc::new(t.clone()))),
                    rule: crate::event::HorizonRule::Both,
                }),
            }],
            EventKind::Sea(_) | EventKind::Fault(_) => Vec::new(),
        };
        Prepared {
            imprints,
            fault: None,
        }
    }

    /// Every tile whose columns the event can change.
    pub(crate) fn influence(&self, grid: &Grid) -> TileSet {
        if let Some(f) = &self.fault {
            // The surface spans the map; the slip moves every column that has hanging wall.
            return if f.surface.is_inactive() {
                TileSet::empty(grid)
            } else {
                TileSet::all(grid)
            };
        }
        let mut set = TileSet::empty(grid);
        for imprint in &self.imprints {
            set.union_with(&imprint.tiles);
        }
        set
    }

    /// The tiles whose columns can differ between the event prepared as `old` and as `new`.
    /// The union of both influences in general; for a river whose width, fill and layers stay,
    /// only the tiles near segments that were added or removed (the live preview of a river
    /// being drawn touches the tiles around its newest segment only).
    pub(crate) fn changed_tiles(grid: &Grid, old: &Prepared, new: &Prepared) -> TileSet {
        let mut set = TileSet::empty(grid);
        if old.fault.is_some() || new.fault.is_some() {
            set.union_with(&old.influence(grid));
            set.union_with(&new.influence(grid));
            return set;
        }
        if old.imprints.len() == new.imprints.len() {
            for (o, n) in old.imprints.iter().zip(&new.imprints) {
                match (&o.shape, &n.shape) {
                    _ if o == n => {}
                    (Shape::River(ro), Shape::River(rn))
                        if o.layer == n.layer && ro.half_width == rn.half_width =>
                    {
                        for s in segment_difference(&ro.segments, &rn.segments) {
                            set.union_with(&grid.tiles_touching(&s.rect(ro.half_width)));
                        }
                    }
                    _ => {
                        set.union_with(&o.tiles);
                        set.union_with(&n.tiles);
                    }
                }
            }
        } else {
            set.union_with(&old.influence(grid));
            set.union_with(&new.influence(grid));
        }
        set
    }
}

/// The segments in one list and not the other, counted as multisets.
fn segment_difference(a: &[RiverSegment], b: &[RiverSegment]) -> Vec<RiverSegment> {
    let mut ka: Vec<_> = a.iter().map(|s| (s.key(), *s)).collect();
    let mut kb: Vec<_> = b.iter().map(|s| (s.key(), *s)).collect();
    ka.sort_by_key(|(k, _)| *k);
    kb.sort_by_key(|(k, _)| *k);
    let (mut i, mut j) = (0, 0);
    let mut out = Vec::new();
    while i < ka.len() || j < kb.len() {
        match (ka.get(i), kb.get(j)) {
            (Some(x), Some(y)) if x.0 == y.0 => {
                i += 1;
                j += 1;
            }
            (Some(x), Some(y)) if x.0 < y.0 => {
                out.push(x.1);
                i += 1;
            }
            (Some(_), Some(y)) => {
                out.push(y.1);
                j += 1;
            }
            (Some(x), None) => {
                out.push(x.1);
                i += 1;
            }
            (None, Some(y)) => {
                out.push(y.1);
                j += 1;
            }
            (None, None) => break,
        }
    }
    out
}

fn river_imprint(
    grid: &Grid,
    paths: &[Stroke],
    params: &RiverParams,
    layer: Option<ColumnLayer>,
) -> Imprint {
    let half_width = params.width_m / 2.0;
    let mut segments = Vec::new();
    let mut bbox = Rect::EMPTY;
    for (k, path) in paths.iter().enumerate() {
        bbox = bbox.union(&path.bbox());
        for (a, b) in path.segments(false) {
            segments.push(RiverSegment {
                path: k as u32,
                a: a.pos(),
                b: b.pos(),
                depth_a: params.depth_m * pressure_scale(a.pressure),
                depth_b: params.depth_m * pressure_scale(b.pressure),
            });
        }
    }
    let mut tiles = TileSet::empty(grid);
    for s in &segments {
        tiles.union_with(&grid.tiles_touching(&s.rect(half_width)));
    }
    Imprint {
        layer,
        rect: bbox.grown(half_width),
        tiles,
        shape: Shape::River(RiverShape {
            segments,
            half_width,
        }),
    }
}

fn area_imprint(
    grid: &Grid,
    contour: &Stroke,
    params: &AreaParams,
    layer: impl Fn(Option<MaterialId>) -> Option<ColumnLayer>,
) -> Option<Imprint> {
    let bbox = contour.bbox();
    let extent = (bbox.max[0] - bbox.min[0]).max(bbox.max[1] - bbox.min[1]);
    // Precision of d_max: a hundred-thousandth of the area's size.
    let d_max = inscribed_radius(contour, extent * 1e-5);
    if d_max.is_nan() || d_max <= 0.0 {
        // A contour that encloses nothing (every edge walked twice) has no effect.
        return None;
    }
    Some(Imprint {
        layer: layer(params.layer().map(|(_, m)| m)),
        rect: bbox,
        tiles: grid.tiles_touching(&bbox),
        shape: Shape::Area(AreaShape {
            edges: contour
                .segments(true)
                .map(|(a, b)| (a.pos(), b.pos()))
                .collect(),
            alpha: params.height_m,
            d_max,
        }),
    })
}

/// The curves of a sequence: the keys resampled to a common number of points and aligned,
/// with `steps` blends between each consecutive pair (Paper B, section B.3.3).
pub(crate) fn sequence_curves(keys: &[Stroke], steps: u32, closed: bool) -> Vec<Stroke> {
    let n = sequence_resolution(keys);
    let mut aligned: Vec<Stroke> = Vec::with_capacity(keys.len());
    for key in keys {
        let mut curve = key.resample(n, closed);
        if let Some(previous) = aligned.last() {
            curve = align(previous, curve, closed);
        }
        aligned.push(curve);
    }
    let mut out = Vec::new();
    for pair in aligned.windows(2) {
        for s in 0..=steps {
            let t = f64::from(s) / f64::from(steps + 1);
            out.push(Stroke::blend(&pair[0], &pair[1], t));
        }
    }
    out.extend(aligned.last().cloned());
    out
}

/// The curve the share `t` of the way from `a` to `b` (a story's shape morphing): both
/// resampled by arc length to a common number of points, `b` oriented like `a`, and blended
/// point by point, as a sequence's keys are. At `t` 0 and 1 the curves themselves.
pub(crate) fn morph(a: &Stroke, b: &Stroke, t: f64, closed: bool) -> Stroke {
    if t <= 0.0 {
        return a.clone();
    }
    if t >= 1.0 {
        return b.clone();
    }
    let n = sequence_resolution(&[a.clone(), b.clone()]);
    let from = a.resample(n, closed);
    let to = align(&from, b.resample(n, closed), closed);
    Stroke::blend(&from, &to, t)
}

/// Orients `curve` like `previous` so that blending them does not twist: an open curve drawn
/// the other way is reversed; a closed one is given the same turning sense and starts at the
/// point nearest to where `previous` starts.
fn align(previous: &Stroke, curve: Stroke, closed: bool) -> Stroke {
    let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let (Some(p0), Some(p1), Some(c0), Some(c1)) = (
        previous.points.first().map(|p| p.pos()),
        previous.points.last().map(|p| p.pos()),
        curve.points.first().map(|p| p.pos()),
        curve.points.last().map(|p| p.pos()),
    ) else {
        return curve;
    };
    if closed {
        let curve = if previous.signed_area().signum() == curve.signed_area().signum() {
            curve
        } else {
            curve.reversed()
        };
        let start = curve
            .points
            .iter()
            .enumerate()
            .min_by(|a, b| dist(a.1.pos(), p0).total_cmp(&dist(b.1.pos(), p0)))
            .map_or(0, |(k, _)| k);
        curve.rotated(start)
    } else if dist(c0, p1) + dist(c1, p0) < dist(c0, p0) + dist(c1, p1) {
        curve.reversed()
    } else {
        curve
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_measure_as_point_segment_sq() {
        let grid = Grid {
            columns: [40, 40],
            size_m: [100.0, 100.0, 50.0],
        };
        let b = TileColumns {
            i0: 8,
            i1: 16,
            j0: 3,
            j1: 11,
        };
        let mut lanes = Lanes::default();
        lanes.set_block(&grid, b);
        let mut distances = Lanes::default();
        distances.set_block(&grid, b);
        // A small generator of awkward segments: long, short, degenerate, through the block.
        let mut seed = 7u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 120.0 - 10.0
        };
        for k in 0..200u64 {
            let a = [next(), next()];
            let e = if k % 10 == 0 { a } else { [next(), next()] };
            lanes.d2.fill(f64::INFINITY);
            lanes.nearer(a, e, k);
            distances.d2.fill(f64::INFINITY);
            distances.nearer_sq(a, e);
            for m in 0..b.count() {
                let (d2, t) = point_segment_sq([lanes.px[m], lanes.py[m]], a, e);
                assert_eq!(lanes.d2[m].to_bits(), d2.to_bits(), "segment {k}, lane {m}");
                assert_eq!(
                    distances.d2[m].to_bits(),
                    d2.to_bits(),
                    "segment {k}, lane {m}"
                );
                assert_eq!(lanes.t[m].to_bits(), t.to_bits(), "segment {k}, lane {m}");
                assert_eq!(lanes.segment[m], k);
            }
        }
    }

    #[test]
    fn cos_pi_is_cos() {
        let n = 200_000;
        let mut worst = 0.0f64;
        for k in 0..=n {
            let z = f64::from(k) / f64::from(n);
            worst = worst.max((cos_pi(z) - (PI * z).cos()).abs());
        }
        assert!(worst < 4e-15, "{worst:e}");
        assert_eq!(cos_pi(0.0), 1.0);
        assert_eq!(cos_pi(1.0), -1.0);
        assert!(cos_pi(0.5).abs() < 4e-15);
    }

    #[test]
    fn profiles_match_paper_b() {
        // River: h(z) = alpha (sin(pi z - pi/2) - 1) / 2.
        // Area: h(z) = alpha (sin(pi z - pi/2) + 1) / 2.
        for k in 0..=20 {
            let z = f64::from(k) / 20.0;
            let river = 7.0 * ((PI * z - PI / 2.0).sin() - 1.0) / 2.0;
            let area = 7.0 * ((PI * z - PI / 2.0).sin() + 1.0) / 2.0;
            assert!((river_profile(7.0, z * 30.0, 30.0) - river).abs() < 1e-12);
            assert!((area_profile(7.0, z * 30.0, 30.0) - area).abs() < 1e-12);
        }
        assert_eq!(river_profile(7.0, 0.0, 30.0), -7.0);
        assert_eq!(area_profile(7.0, 30.0, 30.0), 7.0);
        assert_eq!(area_profile(7.0, 0.0, 30.0), 0.0);
    }

    #[test]
    fn sequence_makes_keys_plus_steps() {
        let a = Stroke::from_xy(&[[0.0, 0.0], [100.0, 0.0]]);
        let b = Stroke::from_xy(&[[0.0, 60.0], [100.0, 60.0]]);
        let curves = sequence_curves(&[a, b], 5, false);
        assert_eq!(curves.len(), 7);
        for (k, c) in curves.iter().enumerate() {
            let y = c.points[0].y;
            assert!((y - 10.0 * k as f64).abs() < 1e-9, "{k}: {y}");
        }
    }

    #[test]
    fn reversed_keys_do_not_twist() {
        let a = Stroke::from_xy(&[[0.0, 0.0], [100.0, 0.0]]);
        let b = Stroke::from_xy(&[[100.0, 10.0], [0.0, 10.0]]);
        let curves = sequence_curves(&[a, b], 1, false);
        let mid = &curves[1];
        assert!((mid.points[0].x - 0.0).abs() < 1e-9);
        assert!((mid.points[0].y - 5.0).abs() < 1e-9);
    }

    #[test]
    fn closed_keys_blend_without_collapsing() {
        let square = |s: f64| Stroke::from_xy(&[[0.0, 0.0], [s, 0.0], [s, s], [0.0, s]]);
        // The second key is drawn clockwise from another corner.
        let b = square(20.0).reversed().rotated(2);
        let curves = sequence_curves(&[square(10.0), b], 1, true);
        let mid = &curves[1];
        let area = mid.signed_area().abs();
        assert!((area - 225.0).abs() < 1.0, "{area}");
    }
}
