//! Faults (Paper C, section C.4.2; `docs/design.md`, "Faults"): the fault surface as a height field
//! swept from a side-face profile along a top-face trace, and the vertical simple shear that
//! slides the hanging wall along it, evaluated backwards per destination column.
//!
//! At a destination column `p` with slip `V` (tapered along the trace if asked), the source is
//! the column nearest to `q = p - V`. The destination keeps its own material below the fault
//! surface `f(p)` (the foot wall) and receives the source's material above `f(q)`, raised or
//! lowered by `f(p) - f(q)` so that it stays on the fault. Where the surface at `p` lies above
//! the column's top (ahead of a thrust), the arriving hanging wall rests on the top instead of
//! floating above it. Material below the floor counts as the lowest layer extended downwards.

use crate::column::{Column, ColumnLayer, FLAG_WATER, Interval};
use crate::event::Fault;
use crate::grid::{Grid, TILE_SIZE};
use std::ops::Range;

/// A segment of the trace with where it starts along the trace.
#[derive(Clone, Debug, PartialEq)]
struct TraceSegment {
    a: [f64; 2],
    b: [f64; 2],
    length: f64,
    start: f64,
    /// The unit vector from `a` to `b`.
    unit: [f64; 2],
}

/// A fault's surface and slip, ready to evaluate anywhere on the map.
#[derive(Clone, Debug, PartialEq)]
pub struct FaultSurface {
    segments: Vec<TraceSegment>,
    length: f64,
    profile: Vec<[f64; 2]>,
    slip: [f64; 2],
    taper: bool,
}

/// What kind of fault the slip makes of the surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultKind {
    /// The hanging wall moves down the dip (extension).
    Normal,
    /// The hanging wall moves up the dip on a surface dipping 45 degrees or more.
    Reverse,
    /// The hanging wall moves up the dip on a surface dipping less than 45 degrees.
    Thrust,
    /// The slip runs along the strike.
    StrikeSlip,
    /// No slip.
    Inactive,
}

impl FaultKind {
    /// The name as geologists say it.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::Normal => "normal",
            FaultKind::Reverse => "reverse",
            FaultKind::Thrust => "thrust",
            FaultKind::StrikeSlip => "strike-slip",
            FaultKind::Inactive => "inactive",
        }
    }
}

/// A fault's kind and offsets at the middle of its trace.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultSummary {
    /// The kind.
    pub kind: FaultKind,
    /// Dip of the surface at the trace, degrees from horizontal.
    pub dip_deg: f64,
    /// Vertical offset of a horizon across the fault, metres (positive: the hanging wall
    /// went up).
    pub throw_m: f64,
    /// Horizontal offset, metres (the length of the slip).
    pub heave_m: f64,
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

impl FaultSurface {
    /// The surface of a validated fault event.
    pub fn new(fault: &Fault) -> FaultSurface {
        let mut segments = Vec::new();
        let mut start = 0.0;
        for (a, b) in fault.trace.segments(false) {
            let (a, b) = (a.pos(), b.pos());
            let length = (b[0] - a[0]).hypot(b[1] - a[1]);
            if length > 1e-9 {
                segments.push(TraceSegment {
                    a,
                    b,
                    length,
                    start,
                    unit: [(b[0] - a[0]) / length, (b[1] - a[1]) / length],
                });
                start += length;
            }
        }
        FaultSurface {
            segments,
            length: start,
            profile: fault.profile.clone(),
            slip: fault.slip_m,
            taper: fault.taper,
        }
    }

    /// True when `other` is the same surface (trace, profile and taper), whatever its slip.
    pub(crate) fn same_surface(&self, other: &FaultSurface) -> bool {
        self.segments == other.segments
            && self.profile == other.profile
            && self.taper == other.taper
    }

    /// The steepest slope of the profile (metres of height per metre of distance).
    pub fn max_slope(&self) -> f64 {
        self.profile
            .windows(2)
            .map(|w| ((w[1][1] - w[0][1]) / (w[1][0] - w[0][0])).abs())
            .fold(0.0, f64::max)
    }

    /// The slip at full strength.
    pub fn slip(&self) -> [f64; 2] {
        self.slip
    }

    /// True when the fault moves nothing.
    pub fn is_inactive(&self) -> bool {
        self.slip == [0.0, 0.0] || self.segments.is_empty()
    }

    /// `(d, s)` of a map point: signed horizontal distance from the trace (positive to the
    /// right walking along it) and position along the trace, metres. The trace's end
    /// segments are extended without end.
    pub fn coordinates(&self, p: [f64; 2]) -> (f64, f64) {
        let n = self.segments.len();
        let mut best = (f64::INFINITY, 0.0, 0.0);
        for (k, seg) in self.segments.iter().enumerate() {
            let u = seg.unit;
            let rel = [p[0] - seg.a[0], p[1] - seg.a[1]];
            let mut t = dot(rel, u);
            let lo = if k == 0 { f64::NEG_INFINITY } else { 0.0 };
            let hi = if k + 1 == n {
                f64::INFINITY
            } else {
                seg.length
            };
            t = t.clamp(lo, hi);
            let q = [seg.a[0] + u[0] * t, seg.a[1] + u[1] * t];
            let off = [p[0] - q[0], p[1] - q[1]];
            let dist = off[0].hypot(off[1]);
            if dist < best.0 {
                // Right of the direction of travel is (u.y, -u.x).
                let side = dot(off, [u[1], -u[0]]);
                let signed = if side < 0.0 { -dist } else { dist };
                best = (dist, signed, seg.start + t);
            }
        }
        (best.1, best.2)
    }

    /// The profile's elevation at horizontal distance `d`, extended linearly past its ends.
    pub fn profile_at(&self, d: f64) -> f64 {
        let p = &self.profile;
        match p.len() {
            0 => 0.0,
            1 => p[0][1],
            n => {
                // A plane has one piece: the search would find it.
                let k = if n == 2 {
                    1
                } else {
                    p.partition_point(|q| q[0] < d).clamp(1, n - 1)
                };
                let (a, b) = (p[k - 1], p[k]);
                a[1] + (b[1] - a[1]) * (d - a[0]) / (b[0] - a[0])
            }
        }
    }

    /// Elevation of the fault surface at a map point.
    pub fn elevation(&self, p: [f64; 2]) -> f64 {
        self.profile_at(self.coordinates(p).0)
    }

    /// The share of the slip at position `s` along the trace: 1 everywhere, or with the taper
    /// `(1 - r^2)^2`, `r` from the trace's middle (0) to its ends (1), and 0 beyond them.
    pub fn taper_at(&self, s: f64) -> f64 {
        if !self.taper {
            return 1.0;
        }
        if self.length <= 0.0 {
            return 0.0;
        }
        let r = (2.0 * s / self.length - 1.0).abs();
        if r >= 1.0 {
            0.0
        } else {
            let w = 1.0 - r * r;
            w * w
        }
    }

    /// A point on the trace at position `s` along it.
    fn trace_point(&self, s: f64) -> [f64; 2] {
        let seg = self
            .segments
            .iter()
            .find(|g| s <= g.start + g.length)
            .or(self.segments.last());
        match seg {
            Some(g) => {
                let t = ((s - g.start) / g.length).clamp(0.0, 1.0);
                [
                    g.a[0] + (g.b[0] - g.a[0]) * t,
                    g.a[1] + (g.b[1] - g.a[1]) * t,
                ]
            }
            None => [0.0, 0.0],
        }
    }

    /// The map direction (unit) the surface dips towards at the middle of its trace: where it
    /// goes down (right of the trace when the profile falls with distance).
    pub fn dip_direction(&self) -> [f64; 2] {
        let slope = (self.profile_at(1.0) - self.profile_at(-1.0)) / 2.0;
        let seg = self
            .segments
            .iter()
            .find(|g| self.length / 2.0 <= g.start + g.length)
            .or(self.segments.last());
        let normal = seg.map_or([0.0, 0.0], |g| {
            [(g.b[1] - g.a[1]) / g.length, -(g.b[0] - g.a[0]) / g.length]
        });
        if slope <= 0.0 {
            normal
        } else {
            [-normal[0], -normal[1]]
        }
    }

    /// Kind, dip, throw and heave at the middle of the trace.
    pub fn summary(&self) -> FaultSummary {
        let heave = self.slip[0].hypot(self.slip[1]);
        let slope = (self.profile_at(1.0) - self.profile_at(-1.0)) / 2.0;
        let dip_deg = slope.abs().atan().to_degrees();
        let mid = self.trace_point(self.length / 2.0);
        let throw =
            self.elevation([mid[0] + self.slip[0], mid[1] + self.slip[1]]) - self.elevation(mid);
        if self.is_inactive() {
            return FaultSummary {
                kind: FaultKind::Inactive,
                dip_deg,
                throw_m: 0.0,
                heave_m: 0.0,
            };
        }
        let dip_dir = self.dip_direction();
        let along_dip = dot(self.slip, dip_dir);
        let kind = if slope.abs() < 1e-6 || along_dip.abs() < 0.1 * heave {
            FaultKind::StrikeSlip
        } else if along_dip > 0.0 {
            FaultKind::Normal
        } else if dip_deg < 45.0 {
            FaultKind::Thrust
        } else {
            FaultKind::Reverse
        };
        FaultSummary {
            kind,
            dip_deg,
            throw_m: throw,
            heave_m: heave,
        }
    }
}

/// The fault surface and the share of the slip at every column centre (they do not depend
/// on the slip, so moving the slip slider reuses them).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct FaultField {
    pub(crate) elevation: Vec<f32>,
    pub(crate) taper: Vec<f32>,
    /// Per tile, the lowest `elevation` of its columns (minus infinity where one is NaN).
    tile_lowest: Vec<f32>,
}

impl FaultField {
    /// The surface at a map point, bilinear between column centres; `None` outside them.
    pub(crate) fn elevation_at(&self, grid: &Grid, p: [f64; 2]) -> Option<f64> {
        grid.bilinear(&self.elevation, p)
    }

    pub(crate) fn new(surface: &FaultSurface, grid: &Grid) -> FaultField {
        use rayon::prelude::*;
        let [nx, ny] = grid.columns;
        let count = nx as usize * ny as usize;
        let mut elevation = vec![0.0; count];
        let mut taper = vec![0.0; count];
        // Row by row, in parallel.
        elevation
            .par_chunks_mut(nx as usize)
            .zip(taper.par_chunks_mut(nx as usize))
            .zip(0..ny)
            .for_each(|((elevation, taper), j)| {
                for (i, (e, t)) in (0..nx).zip(elevation.iter_mut().zip(taper)) {
                    let (d, s) = surface.coordinates(grid.column_center(i, j));
                    *e = surface.profile_at(d) as f32;
                    *t = surface.taper_at(s) as f32;
                }
            });
        let tile_lowest = (0..grid.tile_count() as u32)
            .map(|t| {
                let c = grid.tile_columns(crate::grid::TileId(t));
                (c.j0..c.j1)
                    .flat_map(|j| &elevation[(j * nx + c.i0) as usize..(j * nx + c.i1) as usize])
                    .fold(f32::INFINITY, |low, &e| {
                        if e.is_nan() {
                            f32::NEG_INFINITY
                        } else {
                            low.min(e)
                        }
                    })
            })
            .collect();
        FaultField {
            elevation,
            taper,
            tile_lowest,
        }
    }

    /// The lowest surface of the tiles that hold the columns `i` x `j` (minus infinity where
    /// a value is NaN; infinity for no columns): no higher than the surface at any of them.
    pub(crate) fn lowest_over(&self, grid: &Grid, i: Range<u32>, j: Range<u32>) -> f32 {
        tiles_over(grid, i, j)
            .map(|t| self.tile_lowest[t.0 as usize])
            .fold(f32::INFINITY, f32::min)
    }

    /// True when the surface surely lies at or above the top of every column the tile's
    /// columns are built from, told from what the tiles hold at most (`highest`, the highest
    /// column top of a tile before the fault): then [`source`] gives a surface at or above
    /// the top of each column of the tile and of its source, and the fault leaves the tile's
    /// columns as they are. `false` says nothing: the columns are to be asked one by one.
    ///
    /// The sources of the tile's columns lie between them and them moved back by the whole
    /// slip, and the surface there is interpolated between column centres next to them: no
    /// lower than the lowest of the tiles that hold those, within a rounding left as a
    /// margin. Sources that may lie beyond the outermost centres, where the surface is
    /// computed instead, are not bounded: then `false`.
    pub(crate) fn surely_above(
        &self,
        grid: &Grid,
        surface: &FaultSurface,
        tile: crate::grid::TileId,
        highest: impl Fn(crate::grid::TileId) -> f32,
    ) -> bool {
        let cols = grid.tile_columns(tile);
        let lo = grid.column_center(cols.i0, cols.j0);
        let hi = grid.column_center(cols.i1 - 1, cols.j1 - 1);
        // Along each axis, the tiles holding the columns the sources and their interpolation
        // read, where every source lies within the centres.
        let axis = |k: usize| {
            let (d, v, n) = (grid.cell_size_m()[k], surface.slip()[k], grid.columns[k]);
            // In column units, as `bilinear` has them. On the side the slip takes the
            // sources from, widened far past what rounding them can move them by; on the
            // other, no source lies beyond its own column (rounding keeps the order).
            let reach = 1e-6;
            let a = if v > 0.0 {
                (lo[k] - v) / d - 0.5 - reach
            } else {
                lo[k] / d - 0.5
            };
            let b = if v < 0.0 {
                (hi[k] - v) / d - 0.5 + reach
            } else {
                hi[k] / d - 0.5
            };
            let inside = a >= 0.0 && b <= f64::from(n - 1);
            // Truncating is flooring: both are at least 0.
            inside.then(|| a as u32..(b as u32 + 2).min(n))
        };
        let (Some(i), Some(j)) = (axis(0), axis(1)) else {
            return false;
        };
        let lowest = f64::from(self.lowest_over(grid, i.clone(), j.clone()));
        let top = tiles_over(grid, i, j).fold(0.0f64, |h, t| h.max(f64::from(highest(t))));
        lowest - 1e-9 * (1.0 + lowest.abs()) >= top
    }
}

/// The tiles that hold the columns `i` x `j`.
fn tiles_over(
    grid: &Grid,
    i: Range<u32>,
    j: Range<u32>,
) -> impl Iterator<Item = crate::grid::TileId> {
    let tx = grid.tiles()[0];
    let tiles = |r: Range<u32>| {
        let last = r.end.saturating_sub(1) / TILE_SIZE;
        (r.start / TILE_SIZE..=last).filter(move |_| !r.is_empty())
    };
    tiles(j).flat_map(move |tj| tiles(i.clone()).map(move |ti| crate::grid::TileId(tj * tx + ti)))
}

/// Where the faulted column `(i, j)` takes its hanging wall from: the column nearest to
/// `p - V` (with the taper's share of the slip), and the surface at `p` and at that source
/// point itself (between column centres, or computed where it lies beyond them, so that the
/// throw is exact).
pub(crate) fn source(
    grid: &Grid,
    surface: &FaultSurface,
    field: &FaultField,
    i: u32,
    j: u32,
) -> ([u32; 2], f64, f64) {
    let [nx, ny] = grid.columns;
    let [dx, dy] = grid.cell_size_m();
    let [vx, vy] = surface.slip();
    let idx = (j * nx + i) as usize;
    let share = f64::from(field.taper[idx]);
    let p = grid.column_center(i, j);
    let q = [p[0] - vx * share, p[1] - vy * share];
    // Flooring, then clamping at 0, is truncating what is clamped at 0 (without a call to
    // `floor`).
    let qi = ((q[0] / dx).max(0.0) as u32).min(nx - 1);
    let qj = ((q[1] / dy).max(0.0) as u32).min(ny - 1);
    let f_p = f64::from(field.elevation[idx]);
    let f_q = field
        .elevation_at(grid, q)
        .unwrap_or_else(|| surface.elevation(q));
    ([qi, qj], f_p, f_q)
}

/// A column built straight into its stored intervals: what building a [`Column`] with
/// [`Column::push_top`] and writing it with [`Column::write_to`] gives, bit for bit, without
/// the column in between (a stage that only displaces, the fault last before the next).
struct StoredStack<'a> {
    out: &'a mut Vec<Interval>,
    /// The slab being built (its top is the column's, `open_top`): its layer as stored, or
    /// `None` before the first.
    open: Option<(u32, u16, u16)>,
    open_top: f64,
    /// The last stored top.
    written: f32,
}

impl StoredStack<'_> {
    /// Puts the layer of `iv` on top up to `top`, as [`Column::push_top`] does.
    #[inline]
    fn push_top(&mut self, top: f64, iv: &Interval) {
        if top.is_nan() || top <= self.open_top {
            return;
        }
        let layer = iv.layer_key();
        if self.open != Some(layer) {
            self.flush();
            self.open = Some(layer);
        }
        self.open_top = top;
    }

    /// Stores the slab being built, as [`Column::write_to`] would.
    #[inline]
    fn flush(&mut self) {
        if let Some((event, step, flags)) = self.open {
            let top = self.open_top as f32;
            if top > self.written {
                self.out.push(Interval {
                    top,
                    event,
                    step,
                    flags,
                });
                self.written = top;
            }
        }
    }
}

/// Where the faulted column `(i, j)` is built from: the columns before the fault
/// (`stored`) at it and at its source, and the surface at both.
pub(crate) fn displace_inputs<'a>(
    grid: &Grid,
    surface: &FaultSurface,
    field: &FaultField,
    i: u32,
    j: u32,
    stored: impl Fn(u32, u32) -> &'a [Interval],
) -> (&'a [Interval], &'a [Interval], f64, f64) {
    let ([qi, qj], f_p, f_q) = source(grid, surface, field, i, j);
    (stored(i, j), stored(qi, qj), f_p, f_q)
}

/// Builds the faulted column at a destination from the pre-fault `dest` column there and
/// the pre-fault `src` column at the source, with the surface at `f_p` and `f_q`.
pub(crate) fn displace(dest: &[Interval], src: &[Interval], f_p: f64, f_q: f64, out: &mut Column) {
    out.clear();
    let layer = |iv: &Interval| ColumnLayer {
        id: iv.layer(),
        water: iv.is_water(),
    };
    let dest_top = dest.last().map_or(0.0, |iv| f64::from(iv.top));
    let f_p = f_p.min(dest_top);
    // The foot wall: the destination below the surface.
    for iv in dest {
        let top = f64::from(iv.top).min(f_p);
        out.push_top(top, layer(iv));
        if f64::from(iv.top) >= f_p {
            break;
        }
    }
    // The hanging wall: the source above the surface, moved along it.
    let dz = f_p - f_q;
    if let Some(lowest) = src.first()
        && f_q < 0.0
    {
        out.push_top(dz, layer(lowest));
    }
    for iv in src {
        if f64::from(iv.top) > f_q {
            out.push_top(f64::from(iv.top) + dz, layer(iv));
        }
    }
}

/// [`displace`] written straight in stored form, appended to `out`: what [`displace`] and
/// [`Column::write_to`] give, bit for bit, for stored columns `dest` and `src` (tops
/// increasing from above zero). The foot wall below the surface is copied as it is stored
/// when no two of its intervals in a row are of one layer, as they almost never are.
pub(crate) fn displace_stored(
    dest: &[Interval],
    src: &[Interval],
    f_p: f64,
    f_q: f64,
    out: &mut Vec<Interval>,
) {
    debug_assert!(is_stored(dest) && is_stored(src));
    let dest_top = dest.last().map_or(0.0, |iv| f64::from(iv.top));
    let f_p = f_p.min(dest_top);
    // The foot wall: the destination's intervals wholly below the surface, then the one the
    // surface cuts, up to it.
    // Scanned from the floor, not halved: the columns stream from memory in this order.
    let below = dest
        .iter()
        .position(|iv| f64::from(iv.top) >= f_p)
        .unwrap_or(dest.len());
    let mut stack = if below > 1
        && !dest[..below]
            .windows(2)
            .any(|w| w[0].layer_key() == w[1].layer_key())
    {
        // Stored as they are, but the last: it stays open, as the column's top slab.
        out.extend(dest[..below - 1].iter().map(|iv| Interval {
            flags: iv.flags & FLAG_WATER,
            ..*iv
        }));
        let open = &dest[below - 1];
        StoredStack {
            out,
            open: Some(open.layer_key()),
            open_top: f64::from(open.top),
            written: dest[below - 2].top,
        }
    } else {
        let mut stack = StoredStack {
            out,
            open: None,
            open_top: 0.0,
            written: 0.0,
        };
        for iv in &dest[..below] {
            stack.push_top(f64::from(iv.top), iv);
        }
        stack
    };
    if let Some(cut) = dest.get(below) {
        stack.push_top(f_p, cut);
    }
    // The hanging wall: the source above the surface, moved along it.
    let dz = f_p - f_q;
    if let Some(lowest) = src.first()
        && f_q < 0.0
    {
        stack.push_top(dz, lowest);
    }
    let above = src
        .iter()
        .position(|iv| f64::from(iv.top) > f_q)
        .unwrap_or(src.len());
    for iv in &src[above..] {
        stack.push_top(f64::from(iv.top) + dz, iv);
    }
    stack.flush();
}

/// Tops increasing from above zero, as stored columns have them.
fn is_stored(column: &[Interval]) -> bool {
    let mut below = 0.0;
    column.iter().all(|iv| {
        let ok = iv.top > below;
        below = iv.top;
        ok
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::column::{FLAG_WATER, LayerId};
    use crate::event::EventUid;
    use crate::stroke::Stroke;

    fn fault(profile: &[[f64; 2]], slip: [f64; 2]) -> FaultSurface {
        FaultSurface::new(&Fault {
            trace: Stroke::from_xy(&[[0.0, 500.0], [1000.0, 500.0]]),
            profile: profile.to_vec(),
            slip_m: slip,
            taper: false,
        })
    }

    fn column(tops: &[(f32, u32)]) -> Vec<Interval> {
        tops.iter()
            .map(|&(top, event)| Interval {
                top,
                event,
                step: 0,
                flags: 0,
            })
            .collect()
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 256, ..Default::default() })]

        /// Displaced straight into stored intervals, a column is what displacing it into a
        /// column and writing that gives: slabs of one layer merged, nothing below the top,
        /// tops a float apart or less kept once, the surface exactly at a top or a float
        /// beside it.
        #[test]
        fn a_column_displaced_into_intervals_is_the_column_written(
            dest in stored_column(),
            src in stored_column(),
            f_p in surface(),
            f_q in surface(),
            before in stored_column(),
        ) {
            let pick = |column: &[Interval], (k, at): (usize, f64)| match column.get(k) {
                Some(iv) if at.is_nan() => f64::from(iv.top),
                Some(iv) => f64::from(iv.top) + at * 1e-7,
                None => at,
            };
            let (f_p, f_q) = (pick(&dest, f_p), pick(&src, f_q));
            let mut column = Column::new();
            displace(&dest, &src, f_p, f_q, &mut column);
            let mut written = before.clone();
            column.write_to(&mut written);
            // Appended after what `out` holds already, as a tile's columns are.
            let mut direct = before;
            displace_stored(&dest, &src, f_p, f_q, &mut direct);
            proptest::prop_assert_eq!(direct, written);
        }
    }

    /// A stored column: tops increasing from above zero, on a coarse ladder with steps far
    /// below a float's resolution mixed in, of few layers (so that neighbours share one).
    fn stored_column() -> impl proptest::strategy::Strategy<Value = Vec<Interval>> {
        use proptest::prelude::*;
        proptest::collection::vec((0u32..4, 0u32..3, proptest::bool::ANY), 0..24).prop_map(
            |steps| {
                let mut top = 0.0f64;
                let mut out: Vec<Interval> = Vec::new();
                for (rise, event, water) in steps {
                    top += [3.0, 1e-7, 0.5, 12.0][rise as usize];
                    let stored = top as f32;
                    if out.last().is_none_or(|iv| stored > iv.top) {
                        out.push(Interval {
                            top: stored,
                            event,
                            step: 0,
                            flags: if water { FLAG_WATER } else { 0 },
                        });
                    }
                }
                out
            },
        )
    }

    /// A surface: at a column's `k`-th top (NaN), or 1e-7 times the other number above it,
    /// or that number itself where the column has no `k`-th top.
    fn surface() -> impl proptest::strategy::Strategy<Value = (usize, f64)> {
        use proptest::prelude::*;
        (
            0usize..30,
            prop_oneof![Just(f64::NAN), -3.0..3.0f64, -60.0..200.0f64],
        )
    }

    fn read(c: &Column) -> Vec<(f64, u32)> {
        c.intervals().map(|(_, t, l)| (t, l.id.event.0)).collect()
    }

    #[test]
    fn coordinates_are_signed_right_of_the_trace_and_extended_past_its_ends() {
        let f = fault(&[[0.0, 100.0], [100.0, 0.0]], [0.0, 0.0]);
        // Walking east, south is to the right.
        assert_eq!(f.coordinates([300.0, 450.0]), (50.0, 300.0));
        assert_eq!(f.coordinates([300.0, 530.0]), (-30.0, 300.0));
        // Past the east end the trace goes on.
        assert_eq!(f.coordinates([1200.0, 400.0]), (100.0, 1200.0));
        // The profile, extended linearly: 100 at the trace, 1 m down per metre to the right.
        assert_eq!(f.elevation([300.0, 450.0]), 50.0);
        assert_eq!(f.elevation([300.0, 200.0]), -200.0);
        assert_eq!(f.elevation([300.0, 600.0]), 200.0);
    }

    #[test]
    fn the_kind_follows_the_slip_against_the_dip() {
        // Dipping south (to the right) at 45 degrees.
        let profile = [[0.0, 100.0], [100.0, 0.0]];
        let normal = fault(&profile, [0.0, -40.0]).summary();
        assert_eq!(normal.kind, FaultKind::Normal);
        assert!((normal.dip_deg - 45.0).abs() < 1e-9);
        assert!((normal.throw_m + 40.0).abs() < 1e-9, "{normal:?}");
        assert_eq!(normal.heave_m, 40.0);
        assert_eq!(
            fault(&profile, [0.0, 40.0]).summary().kind,
            FaultKind::Reverse
        );
        let shallow = [[0.0, 100.0], [300.0, 0.0]];
        assert_eq!(
            fault(&shallow, [0.0, 40.0]).summary().kind,
            FaultKind::Thrust
        );
        assert_eq!(
            fault(&profile, [40.0, 0.0]).summary().kind,
            FaultKind::StrikeSlip
        );
        assert_eq!(
            fault(&profile, [0.0, 0.0]).summary().kind,
            FaultKind::Inactive
        );
    }

    #[test]
    fn the_taper_dies_out_at_the_ends() {
        let mut f = fault(&[[0.0, 0.0], [1.0, -1.0]], [10.0, 0.0]);
        f.taper = true;
        assert_eq!(f.taper_at(500.0), 1.0);
        assert_eq!(f.taper_at(0.0), 0.0);
        assert_eq!(f.taper_at(1100.0), 0.0);
        assert!((f.taper_at(250.0) - 0.5625).abs() < 1e-12);
    }

    #[test]
    fn displacement_keeps_the_foot_wall_and_moves_the_hanging_wall_along_the_surface() {
        // Three layers 0-10, 10-20, 20-30; the fault at 15 here and at 5 at the source.
        let dest = column(&[(10.0, 1), (20.0, 2), (30.0, 3)]);
        let src = column(&[(10.0, 1), (20.0, 2), (30.0, 3)]);
        let mut out = Column::new();
        displace(&dest, &src, 15.0, 5.0, &mut out);
        // Foot wall 0-10 layer 1, 10-15 layer 2; hanging wall from the source above 5, raised
        // by 10: layer 1 15-20, layer 2 20-30, layer 3 30-40. A repeated section.
        assert_eq!(
            read(&out),
            vec![(10.0, 1), (15.0, 2), (20.0, 1), (30.0, 2), (40.0, 3)]
        );
        // Zero slip (same column, same surface) changes nothing.
        displace(&dest, &src, 15.0, 15.0, &mut out);
        assert_eq!(read(&out), vec![(10.0, 1), (20.0, 2), (30.0, 3)]);
        // Above the column's top, the arriving hanging wall rests on the top.
        displace(&dest, &src, 50.0, 25.0, &mut out);
        assert_eq!(read(&out), vec![(10.0, 1), (20.0, 2), (35.0, 3)]);
        // A hanging wall lifted from below the floor brings the lowest layer with it.
        displace(&dest, &src, 10.0, -20.0, &mut out);
        assert_eq!(read(&out), vec![(40.0, 1), (50.0, 2), (60.0, 3)]);
        // Dropped below the floor, the hanging wall loses what went under.
        displace(&dest, &src, -5.0, 15.0, &mut out);
        assert_eq!(read(&out), vec![(10.0, 3)]);
    }

    #[test]
    fn water_keeps_its_flag() {
        let mut src = column(&[(10.0, 1), (12.0, 9)]);
        src[1].flags = FLAG_WATER;
        let mut out = Column::new();
        displace(&column(&[(10.0, 1)]), &src, 5.0, 5.0, &mut out);
        let layers: Vec<ColumnLayer> = out.intervals().map(|(_, _, l)| l).collect();
        assert_eq!(
            layers.last(),
            Some(&ColumnLayer {
                id: LayerId {
                    event: EventUid(9),
                    step: 0
                },
                water: true
            })
        );
    }
}
