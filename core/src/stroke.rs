//! Strokes: the polylines a user sketches on the map, with their pressure. The plane geometry
//! they are measured with lives in [`crate::geometry`].
//!
//! All coordinates are map coordinates in metres (x east, y north), `f64` throughout.

use serde::{Deserialize, Serialize};

use crate::geometry::{Lerp, Rect, chaikin, crossing_x, point_segment};

/// One sampled point of a stroke: a map position and, where the device gave one, pressure.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StrokePoint {
    /// East coordinate in metres.
    pub x: f64,
    /// North coordinate in metres.
    pub y: f64,
    /// Pen pressure in `0..=1`, or `None` when the point carries none.
    pub pressure: Option<f64>,
}

impl StrokePoint {
    /// A point without pressure.
    pub const fn new(x: f64, y: f64) -> Self {
        Self {
            x,
            y,
            pressure: None,
        }
    }

    /// A point with pressure.
    pub const fn with_pressure(x: f64, y: f64, pressure: f64) -> Self {
        Self {
            x,
            y,
            pressure: Some(pressure),
        }
    }

    /// The position as `[x, y]`.
    pub const fn pos(&self) -> [f64; 2] {
        [self.x, self.y]
    }
}

impl Lerp for StrokePoint {
    /// Pressure is interpolated where either end has one, a missing one standing for
    /// [`NEUTRAL_PRESSURE`].
    fn lerp(a: &StrokePoint, b: &StrokePoint, t: f64) -> StrokePoint {
        let pressure = match (a.pressure, b.pressure) {
            (None, None) => None,
            (pa, pb) => {
                let pa = pa.unwrap_or(NEUTRAL_PRESSURE);
                let pb = pb.unwrap_or(NEUTRAL_PRESSURE);
                Some(pa + (pb - pa) * t)
            }
        };
        StrokePoint {
            x: a.x + (b.x - a.x) * t,
            y: a.y + (b.y - a.y) * t,
            pressure,
        }
    }
}

/// The pressure a point without pressure stands for: the middle of the range, which maps to
/// an event's nominal depth or height.
pub const NEUTRAL_PRESSURE: f64 = 0.5;

/// The default largest end gap, as a fraction of the stroke's length, for a stroke to count
/// as closed. A hand-drawn loop rarely meets itself; 15 % keeps a loop with a visible gap closed
/// while a gently curved open river (whose ends are far apart) stays open.
pub const DEFAULT_CLOSED_GAP_RATIO: f64 = 0.15;

/// The nearest point of a polyline to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NearestPoint {
    /// Distance from the query point, in metres.
    pub distance_m: f64,
    /// Index of the segment (from point `segment` to point `segment + 1`, wrapping when closed).
    pub segment: usize,
    /// Position along that segment, `0..=1`.
    pub t: f64,
}

/// A polyline sketched on the map. Whether it is read as open (a river) or closed (an area
/// contour, where the last point joins the first) is up to the caller.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Stroke {
    /// The points, in drawing order.
    pub points: Vec<StrokePoint>,
}

impl Stroke {
    /// A stroke through `points`.
    pub fn new(points: Vec<StrokePoint>) -> Self {
        Self { points }
    }

    /// A stroke through plain `[x, y]` positions, without pressure.
    pub fn from_xy(points: &[[f64; 2]]) -> Self {
        Self {
            points: points
                .iter()
                .map(|p| StrokePoint::new(p[0], p[1]))
                .collect(),
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when the stroke has no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The segments as pairs of points; a closed stroke adds the segment from last to first.
    pub fn segments(&self, closed: bool) -> impl Iterator<Item = (&StrokePoint, &StrokePoint)> {
        let n = self.points.len();
        let count = match (closed, n) {
            (_, 0 | 1) => 0,
            (true, _) => n,
            (false, _) => n - 1,
        };
        (0..count).map(move |i| (&self.points[i], &self.points[(i + 1) % n]))
    }

    /// Arc length in metres.
    pub fn length_m(&self, closed: bool) -> f64 {
        self.segments(closed)
            .map(|(a, b)| (b.x - a.x).hypot(b.y - a.y))
            .sum()
    }

    /// The bounding box of the points (empty for an empty stroke).
    pub fn bbox(&self) -> Rect {
        self.points
            .iter()
            .fold(Rect::EMPTY, |r, p| r.including(p.pos()))
    }

    /// Distance from the end point back to the first, as a fraction of the open length.
    /// Infinite for a stroke of zero length.
    pub fn end_gap_ratio(&self) -> f64 {
        let len = self.length_m(false);
        match (self.points.first(), self.points.last()) {
            (Some(a), Some(b)) if len > 0.0 => (b.x - a.x).hypot(b.y - a.y) / len,
            _ => f64::INFINITY,
        }
    }

    /// The closedness test: at least three points, and the gap between the ends is at most
    /// `max_gap_ratio` of the length. See [`DEFAULT_CLOSED_GAP_RATIO`].
    pub fn is_closed(&self, max_gap_ratio: f64) -> bool {
        self.points.len() >= 3 && self.end_gap_ratio() <= max_gap_ratio
    }

    /// The nearest point of the polyline to `p`; `None` for an empty stroke.
    pub fn nearest(&self, p: [f64; 2], closed: bool) -> Option<NearestPoint> {
        if self.points.len() == 1 {
            let q = self.points[0].pos();
            return Some(NearestPoint {
                distance_m: (p[0] - q[0]).hypot(p[1] - q[1]),
                segment: 0,
                t: 0.0,
            });
        }
        let mut best: Option<NearestPoint> = None;
        for (i, (a, b)) in self.segments(closed).enumerate() {
            let (d, t) = point_segment(p, a.pos(), b.pos());
            if best.is_none_or(|n| d < n.distance_m) {
                best = Some(NearestPoint {
                    distance_m: d,
                    segment: i,
                    t,
                });
            }
        }
        best
    }

    /// Distance from `p` to the polyline (infinite for an empty stroke).
    pub fn distance_to(&self, p: [f64; 2], closed: bool) -> f64 {
        self.nearest(p, closed)
            .map_or(f64::INFINITY, |n| n.distance_m)
    }

    /// Signed area of the closed polygon (positive when counter-clockwise).
    pub fn signed_area(&self) -> f64 {
        0.5 * self
            .segments(true)
            .map(|(a, b)| a.x * b.y - b.x * a.y)
            .sum::<f64>()
    }

    /// Even-odd inside test of the closed polygon.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        let mut inside = false;
        for (a, b) in self.segments(true) {
            if let Some(x) = crossing_x(a.pos(), b.pos(), p[1])
                && p[0] < x
            {
                inside = !inside;
            }
        }
        inside
    }

    /// Resampled to `n` points evenly spaced by arc length. An open stroke keeps both ends;
    /// a closed one starts at its first point and spaces the points around the whole loop
    /// (without repeating the first). Pressure is interpolated along with position.
    pub fn resample(&self, n: usize, closed: bool) -> Stroke {
        if self.points.is_empty() || n == 0 {
            return Stroke::default();
        }
        let segments: Vec<_> = self.segments(closed).collect();
        let lengths: Vec<f64> = segments
            .iter()
            .map(|(a, b)| (b.x - a.x).hypot(b.y - a.y))
            .collect();
        let total: f64 = lengths.iter().sum();
        if n == 1 || total == 0.0 {
            return Stroke::new(vec![self.points[0]; n]);
        }
        let spacing = total / if closed { n } else { n - 1 } as f64;
        let mut out = Vec::with_capacity(n);
        let (mut i, mut start) = (0, 0.0);
        for k in 0..n {
            if !closed && k == n - 1 {
                out.extend(self.points.last().copied());
                break;
            }
            let s = spacing * k as f64;
            while i + 1 < segments.len() && start + lengths[i] < s {
                start += lengths[i];
                i += 1;
            }
            let t = if lengths[i] > 0.0 {
                ((s - start) / lengths[i]).clamp(0.0, 1.0)
            } else {
                0.0
            };
            out.push(StrokePoint::lerp(segments[i].0, segments[i].1, t));
        }
        Stroke::new(out)
    }

    /// Resampled with points about `spacing_m` apart (at least two points).
    pub fn resample_spacing(&self, spacing_m: f64, closed: bool) -> Stroke {
        let len = self.length_m(closed);
        let n = if spacing_m > 0.0 && len.is_finite() {
            ((len / spacing_m).ceil() as usize).clamp(1, 1 << 20)
        } else {
            1
        };
        self.resample(if closed { n.max(3) } else { n + 1 }, closed)
    }

    /// Chaikin corner cutting, `iterations` times ([`chaikin`]).
    pub fn chaikin(&self, iterations: u32, closed: bool) -> Stroke {
        Stroke::new(chaikin(&self.points, closed, iterations))
    }

    /// The stroke walked the other way.
    pub fn reversed(&self) -> Stroke {
        let mut points = self.points.clone();
        points.reverse();
        Stroke::new(points)
    }

    /// The closed stroke started at point `start` instead of point 0.
    pub fn rotated(&self, start: usize) -> Stroke {
        let mut points = self.points.clone();
        if !points.is_empty() {
            let n = points.len();
            points.rotate_left(start % n);
        }
        Stroke::new(points)
    }

    /// The point-by-point blend `(1 - t) a + t b` of two strokes with the same number of
    /// points (Paper B's interpolation of resampled key curves).
    pub fn blend(a: &Stroke, b: &Stroke, t: f64) -> Stroke {
        debug_assert_eq!(a.len(), b.len());
        Stroke::new(
            a.points
                .iter()
                .zip(&b.points)
                .map(|(p, q)| StrokePoint::lerp(p, q, t))
                .collect(),
        )
    }
}

/// The radius of the largest circle inside the closed polygon (its pole of inaccessibility),
/// found to within `precision_m` by the quadtree search of Agafonkin's polylabel.
///
/// This is an area event's `d_max`: the largest distance from a point inside the contour to
/// the contour. Computing it from the polygon instead of from grid points (as the thesis does)
/// makes it independent of the grid, and lets each tile be evaluated on its own.
pub fn inscribed_radius(polygon: &Stroke, precision_m: f64) -> f64 {
    use std::cmp::Ordering;
    use std::collections::BinaryHeap;

    struct Cell {
        center: [f64; 2],
        half: f64,
        distance: f64,
        potential: f64,
    }
    impl PartialEq for Cell {
        fn eq(&self, other: &Self) -> bool {
            self.potential.total_cmp(&other.potential) == Ordering::Equal
        }
    }
    impl Eq for Cell {}
    impl PartialOrd for Cell {
        fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
            Some(self.cmp(other))
        }
    }
    impl Ord for Cell {
        fn cmp(&self, other: &Self) -> Ordering {
            self.potential.total_cmp(&other.potential)
        }
    }

    let signed = |p: [f64; 2]| {
        let d = polygon.distance_to(p, true);
        if polygon.contains(p) { d } else { -d }
    };
    let cell = |center: [f64; 2], half: f64| {
        let distance = signed(center);
        Cell {
            center,
            half,
            distance,
            potential: distance + half * std::f64::consts::SQRT_2,
        }
    };

    let bbox = polygon.bbox();
    if bbox.is_empty() || polygon.len() < 3 {
        return 0.0;
    }
    let size = (bbox.max[0] - bbox.min[0]).min(bbox.max[1] - bbox.min[1]);
    let extent = (bbox.max[0] - bbox.min[0]).max(bbox.max[1] - bbox.min[1]);
    if extent <= 0.0 {
        return 0.0;
    }
    let half = if size > 0.0 { size / 2.0 } else { extent / 2.0 };
    let mut heap = BinaryHeap::new();
    let mut y = bbox.min[1];
    while y < bbox.max[1] {
        let mut x = bbox.min[0];
        while x < bbox.max[0] {
            heap.push(cell([x + half, y + half], half));
            x += 2.0 * half;
        }
        y += 2.0 * half;
    }
    let mut best = cell(
        [
            (bbox.min[0] + bbox.max[0]) / 2.0,
            (bbox.min[1] + bbox.max[1]) / 2.0,
        ],
        0.0,
    );
    // The vertex mean is often a better first guess for convex shapes.
    let n = polygon.len() as f64;
    let mean = polygon
        .points
        .iter()
        .fold([0.0, 0.0], |m, p| [m[0] + p.x / n, m[1] + p.y / n]);
    let mean_cell = cell(mean, 0.0);
    if mean_cell.distance > best.distance {
        best = mean_cell;
    }
    // A bound on work: even a pathological contour ends with a good estimate.
    let mut budget = 200_000usize;
    while let Some(c) = heap.pop() {
        if c.distance > best.distance {
            best = Cell { ..c };
        }
        if c.potential - best.distance <= precision_m || budget == 0 {
            continue;
        }
        budget -= 1;
        let h = c.half / 2.0;
        for (dx, dy) in [(-h, -h), (h, -h), (-h, h), (h, h)] {
            heap.push(cell([c.center[0] + dx, c.center[1] + dy], h));
        }
    }
    best.distance.max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Stroke {
        Stroke::from_xy(&[[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    }

    #[test]
    fn lengths_and_closedness() {
        let s = square();
        assert_eq!(s.length_m(false), 30.0);
        assert_eq!(s.length_m(true), 40.0);
        assert!(s.is_closed(0.5));
        assert!(!s.is_closed(0.2));
        let line = Stroke::from_xy(&[[0.0, 0.0], [100.0, 0.0]]);
        assert!(!line.is_closed(DEFAULT_CLOSED_GAP_RATIO));
        // A loop with a small gap is closed.
        let near = Stroke::from_xy(&[
            [0.0, 0.0],
            [10.0, 0.0],
            [10.0, 10.0],
            [0.0, 10.0],
            [0.0, 1.0],
        ]);
        assert!(near.is_closed(DEFAULT_CLOSED_GAP_RATIO));
        // Degenerate strokes are never closed.
        assert!(!Stroke::from_xy(&[[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]]).is_closed(1.0));
    }

    #[test]
    fn inside_and_area() {
        let s = square();
        assert!(s.contains([5.0, 5.0]));
        assert!(!s.contains([15.0, 5.0]));
        assert_eq!(s.signed_area(), 100.0);
        assert_eq!(s.reversed().signed_area(), -100.0);
    }

    #[test]
    fn resample_keeps_ends_and_spacing() {
        let line = Stroke::from_xy(&[[0.0, 0.0], [3.0, 0.0], [10.0, 0.0]]);
        let r = line.resample(11, false);
        assert_eq!(r.len(), 11);
        for (k, p) in r.points.iter().enumerate() {
            assert!((p.x - k as f64).abs() < 1e-12, "{k}: {}", p.x);
        }
        let loop_ = square().resample(8, true);
        assert_eq!(loop_.len(), 8);
        assert_eq!(loop_.points[0].pos(), [0.0, 0.0]);
        assert!((loop_.points[2].x - 10.0).abs() < 1e-12);
        assert!((loop_.points[4].y - 10.0).abs() < 1e-12);
    }

    #[test]
    fn resample_interpolates_pressure() {
        let s = Stroke::new(vec![
            StrokePoint::with_pressure(0.0, 0.0, 0.0),
            StrokePoint::with_pressure(10.0, 0.0, 1.0),
        ]);
        let r = s.resample(3, false);
        assert_eq!(r.points[1].pressure, Some(0.5));
    }

    #[test]
    fn chaikin_keeps_open_ends_and_rounds_corners() {
        let s = Stroke::from_xy(&[[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]);
        let c = s.chaikin(2, false);
        assert_eq!(c.points.first().map(|p| p.pos()), Some([0.0, 0.0]));
        assert_eq!(c.points.last().map(|p| p.pos()), Some([10.0, 10.0]));
        // The corner is cut: no point of the result is the corner.
        assert!(c.points.iter().all(|p| p.pos() != [10.0, 0.0]));
        assert!(c.len() > s.len());
    }

    #[test]
    fn inscribed_radius_of_simple_shapes() {
        let r = inscribed_radius(&square(), 1e-4);
        assert!((r - 5.0).abs() < 1e-3, "{r}");
        let rect = Stroke::from_xy(&[[0.0, 0.0], [100.0, 0.0], [100.0, 20.0], [0.0, 20.0]]);
        let r = inscribed_radius(&rect, 1e-4);
        assert!((r - 10.0).abs() < 1e-3, "{r}");
        let flat = Stroke::from_xy(&[[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]]);
        assert_eq!(inscribed_radius(&flat, 1e-4), 0.0);
    }
}
