//! Drawings on the model (Paper A, section A.4.4 and figure A.15): arrows, curves and text
//! labels drawn on the model's surfaces (the top, the side faces, the cuts, a section). Each
//! point is a point of the model in world metres, so a drawing stays where it was drawn while
//! the camera moves; the viewer hides the parts whose points the model hides. Annotations
//! explain the model and change none of its geology.

use serde::{Deserialize, Serialize};

use crate::grid::Grid;
use crate::material::Rgb;
use crate::section::Section;

/// The most points an annotation keeps (a drawn stroke is simplified to fit).
pub const MAX_POINTS: usize = 256;

/// The longest text of an annotation, characters.
pub const MAX_TEXT_CHARS: usize = 500;

/// The colour of a new annotation: a dark red that reads on every layer colour.
pub const DEFAULT_COLOR: Rgb = Rgb([0xb0, 0x1c, 0x1c]);

/// What an annotation draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum AnnotationKind {
    /// A line from its first point to a head at its last (a flow direction, a movement).
    /// Its text stands at the tail.
    Arrow,
    /// A line through its points (a contact, an outline). Its text stands at its end.
    Curve,
    /// A text at its last point; with more than one point, a leader line from the text to a
    /// dot at the first point (the thing labelled).
    Label,
}

impl AnnotationKind {
    /// Its name in files and on buttons.
    pub fn name(self) -> &'static str {
        match self {
            AnnotationKind::Arrow => "arrow",
            AnnotationKind::Curve => "curve",
            AnnotationKind::Label => "label",
        }
    }

    /// The kind of a name ([`AnnotationKind::name`]).
    pub fn from_name(name: &str) -> Option<AnnotationKind> {
        [
            AnnotationKind::Arrow,
            AnnotationKind::Curve,
            AnnotationKind::Label,
        ]
        .into_iter()
        .find(|k| k.name() == name)
    }

    /// The fewest points an annotation of this kind has.
    pub fn min_points(self) -> usize {
        match self {
            AnnotationKind::Label => 1,
            AnnotationKind::Arrow | AnnotationKind::Curve => 2,
        }
    }
}

/// An arrow, a curve or a label on the model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Annotation {
    /// What it draws.
    pub kind: AnnotationKind,
    /// Points of the model, world metres `[x, y, z]` (z is the model's height, not
    /// exaggerated), in the order drawn.
    pub points: Vec<[f64; 3]>,
    /// Its text (may be empty for arrows and curves).
    pub text: String,
    /// Its colour.
    pub color: Rgb,
}

impl Annotation {
    /// An annotation of `kind` through `points` with no text, in the default colour.
    pub fn new(kind: AnnotationKind, points: Vec<[f64; 3]>) -> Annotation {
        Annotation {
            kind,
            points,
            text: String::new(),
            color: DEFAULT_COLOR,
        }
    }

    /// Where its text stands (see [`AnnotationKind`]).
    pub fn text_anchor(&self) -> Option<[f64; 3]> {
        match self.kind {
            AnnotationKind::Arrow => self.points.first().copied(),
            AnnotationKind::Curve | AnnotationKind::Label => self.points.last().copied(),
        }
    }

    /// Why the annotation cannot be in a scene on `grid`, if it cannot: too few or too many
    /// points, a point that is not a number or lies outside the box (with a margin of a
    /// tenth of the box for drawings on raised ground), or too long a text.
    pub fn check(&self, grid: &Grid) -> Result<(), String> {
        let min = self.kind.min_points();
        if self.points.len() < min || self.points.len() > MAX_POINTS {
            return Err(format!(
                "a {} has {min} to {MAX_POINTS} points, got {}",
                self.kind.name(),
                self.points.len()
            ));
        }
        let [lx, ly, lz] = grid.size_m;
        let margin = 0.1 * lx.max(ly).max(lz);
        let (lo, hi) = ([-margin; 3], [lx + margin, ly + margin, 4.0 * lz + margin]);
        for (k, p) in self.points.iter().enumerate() {
            let inside = (0..3).all(|i| p[i].is_finite() && p[i] >= lo[i] && p[i] <= hi[i]);
            if !inside {
                return Err(format!("points[{k}] {p:?} is not in the box"));
            }
        }
        let chars = self.text.chars().count();
        if chars > MAX_TEXT_CHARS {
            return Err(format!(
                "the text has {chars} characters; at most {MAX_TEXT_CHARS}"
            ));
        }
        Ok(())
    }
}

/// Points within this many cells of a section's plane lie on the section.
pub const ON_SECTION_CELLS: f64 = 1.5;

/// Where a point of the model is on a section, `[s, z]` (distance along it and height),
/// when it lies on the section's plane (within a cell and a half) between its ends.
pub fn on_section(section: &Section, grid: &Grid, p: [f64; 3]) -> Option<[f64; 2]> {
    let [dx, dy] = grid.cell_size_m();
    let near = ON_SECTION_CELLS * dx.max(dy);
    let [ux, uy] = section.direction();
    let [ax, ay] = section.from;
    let length = section.length_m();
    let (rx, ry) = (p[0] - ax, p[1] - ay);
    let s = rx * ux + ry * uy;
    let off = (ry * ux - rx * uy).abs();
    (off <= near && (-near..=length + near).contains(&s)).then_some([s.clamp(0.0, length), p[2]])
}

/// The three corners of an arrow head `size` long at `tip`, pointing from `from`
/// (in any plane coordinates: the screen, a page).
pub fn arrow_head(from: [f64; 2], tip: [f64; 2], size: f64) -> [[f64; 2]; 3] {
    let (vx, vy) = (tip[0] - from[0], tip[1] - from[1]);
    let len = vx.hypot(vy);
    let (ux, uy) = if len > 0.0 {
        (vx / len, vy / len)
    } else {
        (1.0, 0.0)
    };
    let back = [tip[0] - ux * size, tip[1] - uy * size];
    let half = 0.45 * size;
    [
        tip,
        [back[0] - uy * half, back[1] + ux * half],
        [back[0] + uy * half, back[1] - ux * half],
    ]
}

/// `points` thinned to at most [`MAX_POINTS`], keeping every point that is more than
/// `tolerance_m` off the line the kept points make (Douglas and Peucker's simplification)
/// and both ends.
pub fn simplify(points: &[[f64; 3]], tolerance_m: f64) -> Vec<[f64; 3]> {
    crate::geometry::simplify_polyline(points, tolerance_m, MAX_POINTS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn grid() -> Grid {
        Grid {
            columns: [10, 10],
            size_m: [1000.0, 500.0, 200.0],
        }
    }

    #[test]
    fn kinds_round_trip_their_names() {
        for k in [
            AnnotationKind::Arrow,
            AnnotationKind::Curve,
            AnnotationKind::Label,
        ] {
            assert_eq!(AnnotationKind::from_name(k.name()), Some(k));
        }
        assert_eq!(AnnotationKind::from_name("Arrow"), None);
    }

    #[test]
    fn checks_say_what_is_wrong() {
        let ok = Annotation::new(AnnotationKind::Arrow, vec![[0.0; 3], [10.0, 10.0, 5.0]]);
        assert_eq!(ok.check(&grid()), Ok(()));
        let short = Annotation::new(AnnotationKind::Curve, vec![[0.0; 3]]);
        assert!(short.check(&grid()).unwrap_err().contains("2 to"));
        let label = Annotation::new(AnnotationKind::Label, vec![[5.0; 3]]);
        assert_eq!(label.check(&grid()), Ok(()));
        let nan = Annotation::new(AnnotationKind::Label, vec![[f64::NAN, 0.0, 0.0]]);
        assert!(nan.check(&grid()).unwrap_err().contains("points[0]"));
        let far = Annotation::new(AnnotationKind::Label, vec![[5000.0, 0.0, 0.0]]);
        assert!(far.check(&grid()).is_err());
        let mut long = label.clone();
        long.text = "x".repeat(MAX_TEXT_CHARS + 1);
        assert!(long.check(&grid()).unwrap_err().contains("characters"));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// The simplified line keeps both ends, comes from the drawn points in order, holds
        /// at most MAX_POINTS, and no drawn point is further from it than the tolerance
        /// (when the tolerance did not have to grow).
        #[test]
        fn simplification_keeps_the_shape(
            raw in proptest::collection::vec((0.0..1000.0f64, 0.0..1000.0f64, 0.0..100.0f64), 2..600),
            tolerance in 0.0..20.0f64,
        ) {
            let points: Vec<[f64; 3]> = raw.iter().map(|&(x, y, z)| [x, y, z]).collect();
            let kept = simplify(&points, tolerance);
            prop_assert!(kept.len() <= MAX_POINTS && kept.len() >= 2);
            prop_assert_eq!(kept[0], points[0]);
            prop_assert_eq!(*kept.last().unwrap(), *points.last().unwrap());
            let mut from = 0;
            for k in &kept {
                let at = points[from..].iter().position(|p| p == k);
                prop_assert!(at.is_some(), "kept points are drawn points, in order");
                from += at.unwrap();
            }
            if points.len() <= MAX_POINTS {
                for p in &points {
                    let d = kept
                        .windows(2)
                        .map(|w| crate::geometry::segment_distance_n(*p, w[0], w[1]))
                        .fold(f64::INFINITY, f64::min);
                    prop_assert!(d <= tolerance + 1e-9, "{d} > {tolerance}");
                }
            }
        }
    }
}
