//! Plane geometry, once for the whole workspace: rectangles, point-to-segment distances (the
//! one distance function of the model, shared by the tile evaluator, the baseline, the GPU
//! reference and the pen pipeline), Chaikin smoothing of polylines, and the coordinates of the
//! block's side faces.
//!
//! All coordinates are map coordinates in metres (x east, y north), `f64` throughout, unless a
//! function says otherwise.

use serde::{Deserialize, Serialize};

/// An axis-aligned rectangle in map coordinates. An empty rectangle has `min > max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// South-west corner.
    pub min: [f64; 2],
    /// North-east corner.
    pub max: [f64; 2],
}

impl Rect {
    /// The rectangle that contains nothing; the identity of [`Rect::union`].
    pub const EMPTY: Rect = Rect {
        min: [f64::INFINITY; 2],
        max: [f64::NEG_INFINITY; 2],
    };

    /// The rectangle from `min` to `max`.
    pub const fn new(min: [f64; 2], max: [f64; 2]) -> Self {
        Self { min, max }
    }

    /// True when the rectangle contains no point.
    pub fn is_empty(&self) -> bool {
        !(self.min[0] <= self.max[0] && self.min[1] <= self.max[1])
    }

    /// The smallest rectangle containing both.
    pub fn union(&self, other: &Rect) -> Rect {
        Rect {
            min: [self.min[0].min(other.min[0]), self.min[1].min(other.min[1])],
            max: [self.max[0].max(other.max[0]), self.max[1].max(other.max[1])],
        }
    }

    /// The smallest rectangle containing `self` and the point `p`.
    pub fn including(&self, p: [f64; 2]) -> Rect {
        self.union(&Rect { min: p, max: p })
    }

    /// The rectangle grown by `margin_m` on every side (an empty one stays empty).
    pub fn grown(&self, margin_m: f64) -> Rect {
        if self.is_empty() {
            return *self;
        }
        Rect {
            min: [self.min[0] - margin_m, self.min[1] - margin_m],
            max: [self.max[0] + margin_m, self.max[1] + margin_m],
        }
    }

    /// True when the rectangles share at least one point (closed intervals).
    pub fn intersects(&self, other: &Rect) -> bool {
        !self.is_empty()
            && !other.is_empty()
            && self.min[0] <= other.max[0]
            && other.min[0] <= self.max[0]
            && self.min[1] <= other.max[1]
            && other.min[1] <= self.max[1]
    }

    /// The four corners, counter-clockwise from the south-west one.
    pub fn corners(&self) -> [[f64; 2]; 4] {
        [
            self.min,
            [self.max[0], self.min[1]],
            self.max,
            [self.min[0], self.max[1]],
        ]
    }

    /// Distance from `p` to the nearest point of the rectangle (0 inside).
    pub fn distance_to(&self, p: [f64; 2]) -> f64 {
        let dx = (self.min[0] - p[0]).max(p[0] - self.max[0]).max(0.0);
        let dy = (self.min[1] - p[1]).max(p[1] - self.max[1]).max(0.0);
        (dx * dx + dy * dy).sqrt()
    }
}

/// Squared distance from `p` to the segment `a`-`b` and the parameter `t` of the nearest point.
///
/// This is the one distance function of the model: the baseline and the GPU reference use it,
/// and the tile evaluator measures a block of columns against one [`SegmentFrame`] at once, so
/// their distances agree bit for bit. Comparing squared distances saves a square root per
/// segment; `sqrt` of the smallest is the smallest distance.
#[inline]
pub fn point_segment_sq(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> (f64, f64) {
    SegmentFrame::new(a, b).distance_sq(p)
}

/// A segment prepared for measuring many points against it: its start, its direction and the
/// reciprocal of its squared length (0 for a segment that is a point).
#[derive(Clone, Copy, Debug)]
pub struct SegmentFrame {
    a: [f64; 2],
    ab: [f64; 2],
    inv_len2: f64,
}

impl SegmentFrame {
    /// The segment from `a` to `b`.
    #[inline]
    pub fn new(a: [f64; 2], b: [f64; 2]) -> Self {
        let ab = [b[0] - a[0], b[1] - a[1]];
        let len2 = ab[0] * ab[0] + ab[1] * ab[1];
        SegmentFrame {
            a,
            ab,
            inv_len2: if len2 > 0.0 { 1.0 / len2 } else { 0.0 },
        }
    }

    /// Squared distance from `p` and the parameter `t` of the nearest point. Branch-free, so
    /// that a loop over points runs on several at once.
    #[inline(always)]
    pub fn distance_sq(&self, p: [f64; 2]) -> (f64, f64) {
        let [abx, aby] = self.ab;
        let apx = p[0] - self.a[0];
        let apy = p[1] - self.a[1];
        let t = (apx * abx + apy * aby) * self.inv_len2;
        // `clamp(0.0, 1.0)` of a number that is not NaN.
        let t = if t < 0.0 { 0.0 } else { t };
        let t = if t > 1.0 { 1.0 } else { t };
        let dx = apx - abx * t;
        let dy = apy - aby * t;
        (dx * dx + dy * dy, t)
    }
}

/// Distance from `p` to the segment `a`-`b` and the parameter `t` of the nearest point.
#[inline]
pub fn point_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> (f64, f64) {
    let (d2, t) = point_segment_sq(p, a, b);
    (d2.sqrt(), t)
}

/// Where the segment `a`-`b` crosses the horizontal line at `y`, for even-odd inside tests.
///
/// A segment counts when exactly one end lies strictly above the line, so a vertex on the line
/// is counted once. The tile evaluator and the baseline share this function.
#[inline]
pub fn crossing_x(a: [f64; 2], b: [f64; 2], y: f64) -> Option<f64> {
    if (a[1] > y) != (b[1] > y) {
        Some(a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]))
    } else {
        None
    }
}

/// The smallest distance between a point of `rect` and a point of the segment `a`-`b`.
pub fn rect_segment_min_distance(rect: &Rect, a: [f64; 2], b: [f64; 2]) -> f64 {
    // If the segment touches the rectangle the distance is 0.
    if segment_intersects_rect(rect, a, b) {
        return 0.0;
    }
    // Otherwise the minimum is reached at a segment end or a rectangle corner.
    let mut best = rect.distance_to(a).min(rect.distance_to(b));
    for c in rect.corners() {
        best = best.min(point_segment(c, a, b).0);
    }
    best
}

/// The largest distance from any point of `rect` to the segment `a`-`b`. Distance to a convex
/// set is a convex function, so the maximum over the rectangle is at one of its corners.
pub fn rect_segment_max_distance(rect: &Rect, a: [f64; 2], b: [f64; 2]) -> f64 {
    rect_segment_max_distance_sq(rect, a, b).sqrt()
}

/// The square of [`rect_segment_max_distance`], without its square roots.
pub fn rect_segment_max_distance_sq(rect: &Rect, a: [f64; 2], b: [f64; 2]) -> f64 {
    let segment = SegmentFrame::new(a, b);
    rect.corners()
        .iter()
        .map(|&c| segment.distance_sq(c).0)
        .fold(0.0, f64::max)
}

fn segment_intersects_rect(rect: &Rect, a: [f64; 2], b: [f64; 2]) -> bool {
    // Liang-Barsky clipping of the segment against the rectangle.
    let d = [b[0] - a[0], b[1] - a[1]];
    let mut t0 = 0.0f64;
    let mut t1 = 1.0f64;
    for axis in 0..2 {
        if d[axis] == 0.0 {
            if a[axis] < rect.min[axis] || a[axis] > rect.max[axis] {
                return false;
            }
        } else {
            let inv = 1.0 / d[axis];
            let mut ta = (rect.min[axis] - a[axis]) * inv;
            let mut tb = (rect.max[axis] - a[axis]) * inv;
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// Distance from `p` to the segment `a`-`b`.
#[inline]
pub fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    point_segment_sq(p, a, b).0.sqrt()
}

/// Distance from `p` to the segment `a`-`b`, in any number of dimensions.
pub fn segment_distance_n<const N: usize>(p: [f64; N], a: [f64; N], b: [f64; N]) -> f64 {
    let ab: [f64; N] = std::array::from_fn(|i| b[i] - a[i]);
    let ap: [f64; N] = std::array::from_fn(|i| p[i] - a[i]);
    let len2: f64 = ab.iter().map(|v| v * v).sum();
    let t = if len2 > 0.0 {
        (ab.iter().zip(&ap).map(|(u, v)| u * v).sum::<f64>() / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (0..N)
        .map(|i| (ap[i] - t * ab[i]).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// `points` thinned to at most `max_points` (at least 2), keeping both ends and every point
/// more than `tolerance` off the line the kept points make (Douglas and Peucker's
/// simplification); the tolerance doubles until the result fits.
pub fn simplify_polyline<const N: usize>(
    points: &[[f64; N]],
    tolerance: f64,
    max_points: usize,
) -> Vec<[f64; N]> {
    let n = points.len();
    if n <= 2 {
        return points.to_vec();
    }
    let mut tolerance = tolerance.max(0.0);
    loop {
        let mut keep = vec![false; n];
        keep[0] = true;
        keep[n - 1] = true;
        let mut spans = vec![(0, n - 1)];
        while let Some((a, b)) = spans.pop() {
            let far = (a + 1..b)
                .map(|k| (k, segment_distance_n(points[k], points[a], points[b])))
                .max_by(|x, y| x.1.total_cmp(&y.1));
            if let Some((k, d)) = far
                && d > tolerance
            {
                keep[k] = true;
                spans.push((a, k));
                spans.push((k, b));
            }
        }
        let kept: Vec<[f64; N]> = points
            .iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(p, _)| *p)
            .collect();
        if kept.len() <= max_points.max(2) {
            return kept;
        }
        tolerance = (tolerance * 2.0).max(1e-3);
    }
}

/// A point that can be interpolated along a segment (a map point with its pressure, say).
pub trait Lerp: Copy {
    /// The point at `t` (0 at `a`, 1 at `b`) of the segment from `a` to `b`.
    fn lerp(a: &Self, b: &Self, t: f64) -> Self;
}

impl Lerp for [f64; 2] {
    fn lerp(a: &Self, b: &Self, t: f64) -> Self {
        [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]
    }
}

/// Chaikin corner cutting, `iterations` times: each segment is replaced by its points at 1/4
/// and 3/4, which rounds corners and converges to a quadratic B-spline. An open polyline keeps
/// its two end points; a closed one (its last point joining the first) stays closed. Polylines
/// of fewer than three points are returned as they are.
pub fn chaikin<P: Lerp>(points: &[P], closed: bool, iterations: u32) -> Vec<P> {
    let mut points = points.to_vec();
    for _ in 0..iterations {
        let n = points.len();
        if n < 3 {
            break;
        }
        let segments = if closed { n } else { n - 1 };
        let mut next = Vec::with_capacity(2 * n + 2);
        if !closed {
            next.push(points[0]);
        }
        for k in 0..segments {
            let (a, b) = (&points[k], &points[(k + 1) % n]);
            // The cuts next to an open polyline's ends are left out, so the ends stay.
            if closed || k > 0 {
                next.push(P::lerp(a, b, 0.25));
            }
            if closed || k + 1 < segments {
                next.push(P::lerp(a, b, 0.75));
            }
        }
        if !closed {
            next.push(points[n - 1]);
        }
        points = next;
    }
    points
}

/// A face of the block.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Face {
    /// The top of the block (the model's surface).
    Top,
    /// The side facing south (y = 0).
    South,
    /// The side facing east (x = Lx).
    East,
    /// The side facing north (y = Ly).
    North,
    /// The side facing west (x = 0).
    West,
}

impl Face {
    /// True for the four side faces.
    pub fn is_side(self) -> bool {
        self != Face::Top
    }

    /// The map point of a side face at `along` metres from the face's left end as seen from
    /// outside the block (its side-face coordinate). The top has no such coordinate: it maps
    /// `along` onto the south edge.
    pub fn map_point(self, along: f64, size_m: [f64; 3]) -> [f64; 2] {
        let [lx, ly, _] = size_m;
        match self {
            Face::South | Face::Top => [along, 0.0],
            Face::East => [lx, along],
            Face::North => [lx - along, ly],
            Face::West => [0.0, ly - along],
        }
    }

    /// The side-face coordinate of a map point on this face: the inverse of
    /// [`Face::map_point`] (0 for the top).
    pub fn along(self, map: [f64; 2], size_m: [f64; 3]) -> f64 {
        let [lx, ly, _] = size_m;
        match self {
            Face::South => map[0],
            Face::East => map[1],
            Face::North => lx - map[0],
            Face::West => ly - map[1],
            Face::Top => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_distance_and_parameter() {
        let (d, t) = point_segment([5.0, 3.0], [0.0, 0.0], [10.0, 0.0]);
        assert_eq!((d, t), (3.0, 0.5));
        let (d, t) = point_segment([-4.0, 3.0], [0.0, 0.0], [10.0, 0.0]);
        assert_eq!((d, t), (5.0, 0.0));
        // A degenerate segment is a point.
        let (d, _) = point_segment([3.0, 4.0], [0.0, 0.0], [0.0, 0.0]);
        assert_eq!(d, 5.0);
        assert_eq!(segment_distance([3.0, 4.0], [0.0, 0.0], [0.0, 0.0]), 5.0);
    }

    #[test]
    fn chaikin_keeps_open_ends_and_rounds_corners() {
        let s = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]];
        let c = chaikin(&s, false, 2);
        assert_eq!(c.first(), Some(&[0.0, 0.0]));
        assert_eq!(c.last(), Some(&[10.0, 10.0]));
        // The corner is cut: no point of the result is the corner.
        assert!(c.iter().all(|p| *p != [10.0, 0.0]));
        // One pass on an open polyline of n points gives 2 (n - 1) points.
        assert_eq!(chaikin(&s, false, 1).len(), 4);
        // A closed square: 2 n points a pass, all inside the square, none at a corner.
        let square = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        let c = chaikin(&square, true, 1);
        assert_eq!(c.len(), 8);
        assert_eq!(c[0], [2.5, 0.0]);
        assert_eq!(c[7], [0.0, 2.5]);
        // Too short to cut.
        assert_eq!(chaikin(&s[..2], false, 3), s[..2].to_vec());
    }

    #[test]
    fn side_face_coordinates_invert() {
        let size = [1000.0, 600.0, 200.0];
        for face in [Face::South, Face::East, Face::North, Face::West] {
            for along in [0.0, 130.0, 600.0] {
                let p = face.map_point(along, size);
                assert_eq!(face.along(p, size), along, "{face:?}");
            }
        }
        // Seen from outside, each face runs left to right counter-clockwise round the box.
        assert_eq!(Face::East.map_point(0.0, size), [1000.0, 0.0]);
        assert_eq!(Face::North.map_point(0.0, size), [1000.0, 600.0]);
        assert_eq!(Face::West.map_point(0.0, size), [0.0, 600.0]);
    }

    #[test]
    fn rect_segment_bounds() {
        let r = Rect::new([0.0, 0.0], [1.0, 1.0]);
        assert_eq!(rect_segment_min_distance(&r, [3.0, 0.5], [3.0, 2.0]), 2.0);
        assert_eq!(rect_segment_min_distance(&r, [-1.0, 0.5], [3.0, 0.5]), 0.0);
        assert_eq!(rect_segment_max_distance(&r, [0.0, 0.0], [1.0, 0.0]), 1.0);
    }
}
