//! Pattern guides (Paper A, guided texturing, figures A.9, A.12 and A.13): strokes drawn on a
//! layer in a section that tell its rock pattern which way to run, where the layer's base would
//! tell it wrong — a layer whose top a glacier planed off keeps its horizontal bedding,
//! cross-bedding leans, a wedge squeezed between two converging surfaces closes up its courses.
//!
//! A guide belongs to one event (all the layers it makes) and lies on one section, drawn as
//! `[s, z]` curves like a horizon's ([`crate::section`]). Each curve is extruded perpendicular
//! to its section across the map; beyond its first and last points it goes on straight along
//! its chord (the line through those two points), so that a short stroke drawn across a
//! cross-bedded layer leans the whole layer.
//! - One curve, the direction guide: the pattern's bedding runs parallel to it. The pattern is
//!   painted at height `z - g(s)` above the curve `g` instead of above the layer's base, and
//!   compaction still squeezes it.
//! - Two curves, the top and bottom guides: the bedding is spread between them. Heights are
//!   measured from the bottom guide and divided by the squeeze `(T(s) - B(s)) / H`, `H` the
//!   widest gap between the two where both were drawn: where the guides converge, the courses
//!   close up. Beyond the stretch where both were drawn the squeeze holds its value at the
//!   stretch's nearer end (two converging strokes do not squeeze the pattern to nothing past
//!   their ends), and the bedding runs parallel to the bottom guide. The guides set the
//!   squeeze; compaction's is not applied on top.

use serde::{Deserialize, Serialize};

use crate::event::EventUid;
use crate::section::Section;

/// The most points a guide's curve keeps.
pub const MAX_GUIDE_POINTS: usize = 64;

/// Two guides squeeze the pattern to no less than this share of its size, even where they
/// meet or cross.
pub const MIN_SQUEEZE: f64 = 0.05;

/// The guide of one event's pattern.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PatternGuide {
    /// The event whose layers it guides.
    pub event: EventUid,
    /// The section its curves are drawn on.
    pub section: Section,
    /// One curve (the direction) or two (the top, then the bottom): `[s, z]` points, `s`
    /// strictly increasing.
    pub curves: Vec<Vec<[f64; 2]>>,
}

/// A guide's frame at a map point: a point at height `z` lies `(z - base) / squeeze` metres
/// of the material's own height above the pattern's origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuideFrame {
    /// The height the pattern is measured from, metres.
    pub base: f64,
    /// How much the pattern is squeezed in height (1: not at all).
    pub squeeze: f64,
}

impl PatternGuide {
    /// A guide of `event`'s pattern from curves on `section`: two curves are put top first
    /// (the higher on average where both are drawn).
    pub fn new(event: EventUid, section: Section, mut curves: Vec<Vec<[f64; 2]>>) -> Self {
        if let [a, b] = curves.as_slice()
            && mean_height(b, a) > mean_height(a, b)
        {
            curves.swap(0, 1);
        }
        PatternGuide {
            event,
            section,
            curves,
        }
    }

    /// Checks the section and the curves: one or two, each of 2 to [`MAX_GUIDE_POINTS`]
    /// finite points with `s` strictly increasing.
    pub fn check(&self) -> Result<(), String> {
        self.section.check()?;
        if !(1..=2).contains(&self.curves.len()) {
            return Err(format!(
                "a pattern guide has one curve (the direction) or two (the top and the bottom), not {}",
                self.curves.len()
            ));
        }
        for c in &self.curves {
            if !(2..=MAX_GUIDE_POINTS).contains(&c.len()) {
                return Err(format!(
                    "a guide's curve has 2 to {MAX_GUIDE_POINTS} points, not {}",
                    c.len()
                ));
            }
            if !c.iter().flatten().all(|v| v.is_finite()) {
                return Err("a guide's points must be finite numbers".into());
            }
            if c.windows(2).any(|w| w[1][0] <= w[0][0]) {
                return Err("a guide's distances along its section must increase".into());
            }
        }
        Ok(())
    }

    /// True for a pair of top and bottom guides.
    pub fn is_pair(&self) -> bool {
        self.curves.len() == 2
    }

    /// The stretch of the section where both guides of a pair were drawn (between their
    /// nearer ends where they do not overlap); `None` for a direction guide.
    pub fn both_drawn(&self) -> Option<(f64, f64)> {
        let [top, bottom] = self.curves.as_slice() else {
            return None;
        };
        Some(both_drawn(top, bottom))
    }

    /// The widest gap between the top and the bottom guide where both were drawn, metres; 0
    /// for a direction guide.
    pub fn widest_gap(&self) -> f64 {
        let ([top, bottom], Some((lo, hi))) = (self.curves.as_slice(), self.both_drawn()) else {
            return 0.0;
        };
        let gap = |s: f64| curve_at(top, s).0 - curve_at(bottom, s).0;
        // Both are linear between their points: the widest gap is at one of them.
        top.iter()
            .chain(bottom)
            .map(|p| p[0])
            .filter(|s| (lo..=hi).contains(s))
            .chain([lo, hi])
            .map(gap)
            .fold(0.0, f64::max)
    }

    /// The frame at map point `p`; `gap` is [`Self::widest_gap`] (asked once by a caller
    /// that takes many frames).
    pub fn frame_at(&self, p: [f64; 2], gap: f64) -> GuideFrame {
        let s = self.section.coordinates(p).0;
        match self.curves.as_slice() {
            [top, bottom] if gap > 0.0 => {
                let (lo, hi) = both_drawn(top, bottom);
                let at = s.clamp(lo, hi);
                let squeeze = (curve_at(top, at).0 - curve_at(bottom, at).0) / gap;
                GuideFrame {
                    base: curve_at(bottom, s).0,
                    squeeze: squeeze.max(MIN_SQUEEZE),
                }
            }
            [first, ..] => GuideFrame {
                base: curve_at(first, s).0,
                squeeze: 1.0,
            },
            [] => GuideFrame {
                base: 0.0,
                squeeze: 1.0,
            },
        }
    }

    /// The slope `dz/ds` along the guide's section of the bedding line through height `z` at
    /// map point `p` (`gap` as for [`Self::frame_at`]).
    pub fn bedding_slope(&self, p: [f64; 2], z: f64, gap: f64) -> f64 {
        let s = self.section.coordinates(p).0;
        match self.curves.as_slice() {
            [top, bottom] if gap > 0.0 => {
                let (lo, hi) = both_drawn(top, bottom);
                let (b, mb) = curve_at(bottom, s);
                if s < lo || s > hi {
                    // The squeeze holds: parallel to the bottom guide.
                    return mb;
                }
                let (t, mt) = curve_at(top, s);
                let f = ((z - b) / (t - b).max(MIN_SQUEEZE * gap)).clamp(0.0, 1.0);
                mb + (mt - mb) * f
            }
            [first, ..] => curve_at(first, s).1,
            [] => 0.0,
        }
    }
}

/// A curve's height and slope at `s`: linear between its points, along its chord beyond its
/// ends. The curve has at least one point and `s` increasing.
pub fn curve_at(c: &[[f64; 2]], s: f64) -> (f64, f64) {
    let (Some(&first), Some(&last)) = (c.first(), c.last()) else {
        return (0.0, 0.0);
    };
    let chord = if last[0] > first[0] {
        (last[1] - first[1]) / (last[0] - first[0])
    } else {
        0.0
    };
    if s <= first[0] {
        return (first[1] + chord * (s - first[0]), chord);
    }
    if s >= last[0] {
        return (last[1] + chord * (s - last[0]), chord);
    }
    let k = c.partition_point(|p| p[0] < s).clamp(1, c.len() - 1);
    let (a, b) = (c[k - 1], c[k]);
    let m = (b[1] - a[1]) / (b[0] - a[0]);
    (a[1] + m * (s - a[0]), m)
}

/// Where both of two curves were drawn: from the later start to the earlier end (the other
/// way round where they do not overlap, between their nearer ends).
fn both_drawn(a: &[[f64; 2]], b: &[[f64; 2]]) -> (f64, f64) {
    let (Some(af), Some(al), Some(bf), Some(bl)) = (a.first(), a.last(), b.first(), b.last())
    else {
        return (0.0, 0.0);
    };
    let (lo, hi) = (af[0].max(bf[0]), al[0].min(bl[0]));
    (lo.min(hi), lo.max(hi))
}

/// The mean height of `a` at the points of `a` and `b` where both are drawn (all of `a`'s
/// where they do not overlap).
fn mean_height(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let (Some(bf), Some(bl)) = (b.first(), b.last()) else {
        return 0.0;
    };
    let inside: Vec<f64> = a
        .iter()
        .filter(|p| p[0] >= bf[0] && p[0] <= bl[0])
        .map(|p| p[1])
        .collect();
    let heights = if inside.is_empty() {
        a.iter().map(|p| p[1]).collect()
    } else {
        inside
    };
    heights.iter().sum::<f64>() / heights.len().max(1) as f64
}

/// Makes a stroke drawn on a section into a guide's curve: `[s, z]` points in the order drawn,
/// either way along the section. They are put in increasing `s`, points that do not move on
/// along the section are dropped, and the curve is thinned to at most [`MAX_GUIDE_POINTS`]
/// points ([`crate::geometry::simplify_polyline`] at `tolerance` metres). `None` when fewer
/// than two points remain or the curve spans less than `tolerance` along the section.
pub fn curve_from_stroke(points: &[[f64; 2]], tolerance: f64) -> Option<Vec<[f64; 2]>> {
    let mut pts: Vec<[f64; 2]> = points
        .iter()
        .copied()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    if pts.len() >= 2 && pts[pts.len() - 1][0] < pts[0][0] {
        pts.reverse();
    }
    let mut curve: Vec<[f64; 2]> = Vec::with_capacity(pts.len());
    for p in pts {
        if curve.last().is_none_or(|q| p[0] > q[0]) {
            curve.push(p);
        }
    }
    let span = curve.last()?[0] - curve.first()?[0];
    if curve.len() < 2 || span < tolerance.max(1e-9) {
        return None;
    }
    Some(crate::geometry::simplify_polyline(
        &curve,
        tolerance,
        MAX_GUIDE_POINTS,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn across() -> Section {
        Section {
            from: [0.0, 500.0],
            to: [1000.0, 500.0],
        }
    }

    #[test]
    fn a_direction_guide_measures_heights_from_its_curve_and_leans_beyond_its_ends() {
        // A 30 m rise over 100 m: the chord goes on beyond both ends.
        let g = PatternGuide::new(
            EventUid(3),
            across(),
            vec![vec![[400.0, 100.0], [500.0, 130.0]]],
        );
        assert!(g.check().is_ok());
        let gap = g.widest_gap();
        assert_eq!(gap, 0.0);
        for (x, base) in [(450.0, 115.0), (300.0, 70.0), (800.0, 220.0)] {
            // Extruded: the same anywhere across the section.
            for y in [0.0, 500.0, 1000.0] {
                let f = g.frame_at([x, y], gap);
                assert!((f.base - base).abs() < 1e-9, "{x}: {f:?}");
                assert_eq!(f.squeeze, 1.0);
                assert!((g.bedding_slope([x, y], 0.0, gap) - 0.3).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn two_guides_spread_the_bedding_between_them() {
        // Top 100 m above the bottom at s = 0, 25 m at s = 1000: the courses close up by 4.
        let bottom = vec![[0.0, 50.0], [1000.0, 50.0]];
        let top = vec![[0.0, 150.0], [1000.0, 75.0]];
        let g = PatternGuide::new(EventUid(1), across(), vec![bottom, top]);
        assert!(g.is_pair());
        assert_eq!(g.curves[0][0][1], 150.0, "the top comes first");
        let gap = g.widest_gap();
        assert!((gap - 100.0).abs() < 1e-9);
        let f = g.frame_at([1000.0, 0.0], gap);
        assert!(
            (f.base - 50.0).abs() < 1e-9 && (f.squeeze - 0.25).abs() < 1e-9,
            "{f:?}"
        );
        // The top guide is a bedding line: v = gap everywhere along it.
        for s in [0.0, 250.0, 700.0, 1000.0] {
            let f = g.frame_at([s, 500.0], gap);
            let t = curve_at(&g.curves[0], s).0;
            assert!(((t - f.base) / f.squeeze - gap).abs() < 1e-9);
        }
        // The slope goes from the bottom's (0) to the top's (-0.075).
        assert!(g.bedding_slope([500.0, 0.0], 50.0, gap).abs() < 1e-12);
        let top_at = curve_at(&g.curves[0], 500.0).0;
        assert!((g.bedding_slope([500.0, 0.0], top_at, gap) + 0.075).abs() < 1e-12);
        // Beyond their ends the squeeze holds and the bedding runs with the bottom guide.
        let f = g.frame_at([3000.0, 0.0], gap);
        assert!(
            (f.base - 50.0).abs() < 1e-9 && (f.squeeze - 0.25).abs() < 1e-9,
            "{f:?}"
        );
        assert!(g.bedding_slope([3000.0, 0.0], 60.0, gap).abs() < 1e-12);
        // Crossing guides squeeze no further than the floor.
        let crossing = PatternGuide::new(
            EventUid(1),
            across(),
            vec![
                vec![[0.0, 150.0], [1000.0, 0.0]],
                vec![[0.0, 50.0], [1000.0, 50.0]],
            ],
        );
        let f = crossing.frame_at([900.0, 0.0], crossing.widest_gap());
        assert_eq!(f.squeeze, MIN_SQUEEZE);
    }

    #[test]
    fn bad_guides_are_refused() {
        let bad =
            |curves: Vec<Vec<[f64; 2]>>| PatternGuide::new(EventUid(0), across(), curves).check();
        assert!(bad(vec![]).is_err());
        assert!(bad(vec![vec![[0.0, 1.0]]]).is_err());
        assert!(bad(vec![vec![[0.0, 1.0], [0.0, 2.0]]]).is_err());
        assert!(bad(vec![vec![[0.0, f64::NAN], [1.0, 2.0]]]).is_err());
        let line = vec![[0.0, 1.0], [1.0, 2.0]];
        assert!(bad(vec![line.clone(); 3]).is_err());
        assert!(bad(vec![line.clone(); 2]).is_ok());
        let long: Vec<[f64; 2]> = (0..=MAX_GUIDE_POINTS).map(|k| [k as f64, 0.0]).collect();
        assert!(bad(vec![long]).is_err());
    }

    #[test]
    fn degenerate_strokes_make_no_curve() {
        assert_eq!(curve_from_stroke(&[], 1.0), None);
        assert_eq!(curve_from_stroke(&[[5.0, 5.0]], 1.0), None);
        // Straight up: it does not move along the section.
        assert_eq!(curve_from_stroke(&[[5.0, 0.0], [5.0, 50.0]], 1.0), None);
        assert_eq!(curve_from_stroke(&[[5.0, f64::NAN], [6.0, 1.0]], 0.5), None);
        // Drawn right to left, it is turned round.
        let c = curve_from_stroke(&[[100.0, 10.0], [50.0, 20.0], [0.0, 30.0]], 1.0).unwrap();
        assert_eq!(c, vec![[0.0, 30.0], [100.0, 10.0]]);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Whatever a pen draws, the curve it makes is a valid guide's, within the stroke's
        /// range along the section.
        #[test]
        fn any_stroke_makes_a_valid_curve_or_none(
            points in prop::collection::vec((-100.0f64..1100.0, -50.0f64..400.0), 0..400),
            tolerance in 0.01f64..20.0,
        ) {
            let points: Vec<[f64; 2]> = points.into_iter().map(|(s, z)| [s, z]).collect();
            if let Some(c) = curve_from_stroke(&points, tolerance) {
                let g = PatternGuide::new(EventUid(0), across(), vec![c.clone()]);
                prop_assert!(g.check().is_ok(), "{:?}", g.check());
                let lo = points.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
                let hi = points.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
                prop_assert!(c.iter().all(|p| p[0] >= lo && p[0] <= hi));
            }
        }

        /// Two guides: both guides are bedding lines, the bottom at 0 and the top at the widest
        /// gap wherever they are apart by at least the floor's share.
        #[test]
        fn both_guides_are_bedding_lines(
            b in prop::collection::vec(0.0f64..100.0, 2..6),
            gaps in prop::collection::vec(5.0f64..100.0, 2..6),
            s in 0.0f64..1000.0,
        ) {
            let n = b.len().min(gaps.len());
            let xs = |k: usize| 1000.0 * k as f64 / (n - 1) as f64;
            let bottom: Vec<[f64; 2]> = (0..n).map(|k| [xs(k), b[k]]).collect();
            let top: Vec<[f64; 2]> = (0..n).map(|k| [xs(k), b[k] + gaps[k]]).collect();
            let g = PatternGuide::new(EventUid(0), across(), vec![bottom.clone(), top.clone()]);
            let gap = g.widest_gap();
            let f = g.frame_at([s, 0.0], gap);
            let v = |z: f64| (z - f.base) / f.squeeze;
            prop_assert!(v(curve_at(&bottom, s).0).abs() < 1e-9);
            prop_assert!((v(curve_at(&top, s).0) - gap).abs() < 1e-6 * gap.max(1.0));
        }
    }
}
