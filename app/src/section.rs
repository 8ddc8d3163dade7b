//! The section view (Paper A): a vertical section through the block seen face-on and
//! orthographic, with the distance `s` along it running left to right from `from` to `to` and
//! the elevation `z` bottom to top, stretched by a vertical exaggeration.
//!
//! The section fills the largest centred rectangle of the viewport that has its aspect ratio
//! (length by box height times the exaggeration); [`SectionView::to_section`] and
//! [`SectionView::to_screen`] map between that rectangle and `[s, z]`, and
//! [`SectionView::clip_to_world`] gives the renderer the same mapping as a matrix, so that a
//! stroke lands exactly where the layers it is drawn over are shown. The block on the viewer's
//! side of the section is cut away.

use geosketch_core::geometry::Face;
use geosketch_core::section::Section;
use glam::{DMat4, DVec4};

/// The smallest and largest vertical exaggeration the view offers.
pub const EXAGGERATION_RANGE: std::ops::RangeInclusive<f64> = 0.1..=20.0;

/// A section seen face-on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SectionView {
    /// The section: the viewer stands on its right, walking from `from` to `to`.
    pub section: Section,
    /// Vertical exaggeration (1: true scale).
    pub exaggeration: f64,
}

/// The viewport rectangle a section fills, points from the view's top left.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SectionRect {
    /// Left edge.
    pub x0: f64,
    /// Top edge.
    pub y0: f64,
    /// Width.
    pub w: f64,
    /// Height.
    pub h: f64,
}

impl SectionView {
    /// A section at true scale.
    pub fn new(section: Section) -> SectionView {
        SectionView {
            section,
            exaggeration: 1.0,
        }
    }

    /// A side face of a box of `size_m`, seen from outside: `s` runs from the face's left end
    /// as seen from outside, as the face's own coordinate does. `None` for the top.
    pub fn face(face: Face, size_m: [f64; 3]) -> Option<SectionView> {
        let [lx, ly, _] = size_m;
        let (from, to) = match face {
            Face::Top => return None,
            Face::South => ([0.0, 0.0], [lx, 0.0]),
            Face::East => ([lx, 0.0], [lx, ly]),
            Face::North => ([lx, ly], [0.0, ly]),
            Face::West => ([0.0, ly], [0.0, 0.0]),
        };
        Some(SectionView::new(Section { from, to }))
    }

    /// The face a cut at `x` exposes (the block east of it removed), seen from the east.
    pub fn cut_x(x: f64, size_m: [f64; 3]) -> SectionView {
        SectionView::new(Section {
            from: [x, 0.0],
            to: [x, size_m[1]],
        })
    }

    /// The face a cut at `y` exposes (the block south of it removed), seen from the south.
    pub fn cut_y(y: f64, size_m: [f64; 3]) -> SectionView {
        SectionView::new(Section {
            from: [0.0, y],
            to: [size_m[0], y],
        })
    }

    /// The section along a line drawn on the map from `a` to `b`, extended across the whole
    /// box of `size_m` (`None` when the line is shorter than a metre or misses the box).
    pub fn across(a: [f64; 2], b: [f64; 2], size_m: [f64; 3]) -> Option<SectionView> {
        let d = [b[0] - a[0], b[1] - a[1]];
        let len = d[0].hypot(d[1]);
        if !a.iter().chain(&b).all(|v| v.is_finite()) || len < 1.0 {
            return None;
        }
        // Where the line enters and leaves the box (Liang-Barsky on the infinite line).
        let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
        for axis in 0..2 {
            let hi = size_m[axis];
            if d[axis].abs() < 1e-12 {
                if a[axis] < 0.0 || a[axis] > hi {
                    return None;
                }
                continue;
            }
            let (u, v) = (-a[axis] / d[axis], (hi - a[axis]) / d[axis]);
            t0 = t0.max(u.min(v));
            t1 = t1.min(u.max(v));
        }
        if t1 - t0 < 1.0 / len || t1.is_nan() || t0.is_nan() {
            return None;
        }
        let at = |t: f64| [a[0] + d[0] * t, a[1] + d[1] * t];
        Some(SectionView::new(Section {
            from: at(t0),
            to: at(t1),
        }))
    }

    /// The section's aspect ratio on the screen: length by height, the height exaggerated.
    pub fn aspect(&self, box_height_m: f64) -> f64 {
        self.section.length_m() / (box_height_m * self.exaggeration).max(1e-9)
    }

    /// The largest centred rectangle of a viewport of `viewport` points with the section's
    /// aspect ratio.
    pub fn rect(&self, viewport: [f64; 2], box_height_m: f64) -> SectionRect {
        let [vw, vh] = [viewport[0].max(1.0), viewport[1].max(1.0)];
        let aspect = self.aspect(box_height_m);
        let (w, h) = if vw / vh > aspect {
            (vh * aspect, vh)
        } else {
            (vw, vw / aspect)
        };
        SectionRect {
            x0: (vw - w) / 2.0,
            y0: (vh - h) / 2.0,
            w,
            h,
        }
    }

    /// The section point `[s, z]` under a viewport point (points from the top left); it may lie
    /// beyond the section's ends or above the box.
    pub fn to_section(&self, pos: [f64; 2], viewport: [f64; 2], box_height_m: f64) -> [f64; 2] {
        let r = self.rect(viewport, box_height_m);
        [
            (pos[0] - r.x0) / r.w * self.section.length_m(),
            (1.0 - (pos[1] - r.y0) / r.h) * box_height_m,
        ]
    }

    /// The viewport point of a section point (the inverse of [`SectionView::to_section`]).
    pub fn to_screen(&self, sz: [f64; 2], viewport: [f64; 2], box_height_m: f64) -> [f64; 2] {
        let r = self.rect(viewport, box_height_m);
        [
            r.x0 + sz[0] / self.section.length_m() * r.w,
            r.y0 + (1.0 - sz[1] / box_height_m) * r.h,
        ]
    }

    /// The unit normal on the viewer's side of the section (to the right walking from `from`
    /// to `to`); the block on that side is cut away.
    pub fn viewer_side(&self) -> [f64; 2] {
        let [dx, dy] = self.section.direction();
        [dy, -dx]
    }

    /// Towards the light of the section view: from over the viewer's shoulder, so that the
    /// section face is lit evenly whichever way it faces.
    pub fn light(&self) -> [f64; 3] {
        let [nx, ny] = self.viewer_side();
        let len = (nx * nx + ny * ny + 0.36).sqrt();
        [nx / len, ny / len, 0.6 / len]
    }

    /// The renderer's matrix from clip space (depth 0..1) to world coordinates for an image
    /// of `aspect` (width / height) over a box of `size_m`: orthographic along the viewer's
    /// side, the section's rectangle placed as [`SectionView::rect`] places it.
    pub fn clip_to_world(&self, aspect: f64, size_m: [f64; 3]) -> DMat4 {
        let lz = size_m[2];
        let len = self.section.length_m();
        // Half the image's extent, in metres along the section and in exaggerated metres.
        let (hw, hh) = if aspect > self.aspect(lz) {
            let hh = lz * self.exaggeration / 2.0;
            (hh * aspect, hh)
        } else {
            (len / 2.0, len / 2.0 / aspect)
        };
        let [dx, dy] = self.section.direction();
        let [cx, cy] = self.viewer_side();
        let [fx, fy] = self.section.from;
        let e = self.exaggeration;
        // The depth range: from well in front of the section to well behind it.
        let depth = 2.0 * (size_m[0] + size_m[1]).max(1.0);
        let world_to_clip = DMat4::from_cols(
            DVec4::new(dx / hw, 0.0, -cx / (2.0 * depth), 0.0),
            DVec4::new(dy / hw, 0.0, -cy / (2.0 * depth), 0.0),
            DVec4::new(0.0, e / hh, 0.0, 0.0),
            DVec4::new(
                (-(fx * dx + fy * dy) - len / 2.0) / hw,
                -(lz / 2.0) * e / hh,
                0.5 + (fx * cx + fy * cy) / (2.0 * depth),
                1.0,
            ),
        );
        world_to_clip.inverse()
    }

    /// Metres of elevation per image pixel for an image `height_px` tall (for the width of
    /// the separator lines).
    pub fn metres_per_pixel(&self, aspect: f64, size_m: [f64; 3], height_px: u32) -> f64 {
        let lz = size_m[2];
        let visible_m = if aspect > self.aspect(lz) {
            lz
        } else {
            self.section.length_m() / aspect / self.exaggeration
        };
        visible_m / f64::from(height_px.max(1))
    }

    /// The view's name in recordings and on the command line:
    /// `section:X0,Y0,X1,Y1` (with `,E` for an exaggeration other than 1).
    pub fn name(&self) -> String {
        let [x0, y0] = self.section.from;
        let [x1, y1] = self.section.to;
        if self.exaggeration == 1.0 {
            format!("section:{x0},{y0},{x1},{y1}")
        } else {
            format!("section:{x0},{y0},{x1},{y1},{}", self.exaggeration)
        }
    }

    /// Reads [`SectionView::name`]'s form: `section:X0,Y0,X1,Y1[,EXAGGERATION]`. `None` when
    /// `view` is not a section; an error when it is one that does not parse.
    pub fn parse(view: &str) -> Option<Result<SectionView, String>> {
        let rest = view.strip_prefix("section:")?;
        let numbers: Result<Vec<f64>, _> = rest.split(',').map(|p| p.trim().parse()).collect();
        let bad = || format!("the section view {view:?} is not section:X0,Y0,X1,Y1[,EXAGGERATION]");
        Some(
            match numbers.as_deref() {
                Ok([x0, y0, x1, y1]) => Ok(SectionView::new(Section {
                    from: [*x0, *y0],
                    to: [*x1, *y1],
                })),
                Ok([x0, y0, x1, y1, e]) => Ok(SectionView {
                    section: Section {
                        from: [*x0, *y0],
                        to: [*x1, *y1],
                    },
                    exaggeration: *e,
                }),
                _ => Err(bad()),
            }
            .and_then(|v| v.check().map(|()| v)),
        )
    }

    /// Checks the section and the exaggeration.
    pub fn check(&self) -> Result<(), String> {
        self.section.check()?;
        if !EXAGGERATION_RANGE.contains(&self.exaggeration) {
            return Err(format!(
                "a section's vertical exaggeration must lie in {}..={}, not {}",
                EXAGGERATION_RANGE.start(),
                EXAGGERATION_RANGE.end(),
                self.exaggeration
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::frame_position;

    const SIZE: [f64; 3] = [1000.0, 800.0, 300.0];

    /// Every way to the screen agrees: the matrix the renderer uses puts a section point where
    /// `to_screen` does, and `to_section` inverts `to_screen`, for faces, cuts and drawn
    /// lines, wide and tall viewports, with and without exaggeration.
    #[test]
    fn the_matrix_and_the_rectangle_agree() {
        let views = [
            SectionView::face(Face::South, SIZE).unwrap(),
            SectionView::face(Face::East, SIZE).unwrap(),
            SectionView::face(Face::North, SIZE).unwrap(),
            SectionView::face(Face::West, SIZE).unwrap(),
            SectionView::cut_x(400.0, SIZE),
            SectionView {
                exaggeration: 3.0,
                ..SectionView::across([100.0, 700.0], [900.0, 100.0], SIZE).unwrap()
            },
        ];
        for view in views {
            for viewport in [[1200.0, 500.0], [400.0, 900.0]] {
                let aspect = viewport[0] / viewport[1];
                let to_clip = view.clip_to_world(aspect, SIZE).inverse();
                for sz in [[0.0, 0.0], [view.section.length_m(), 300.0], [123.0, 77.0]] {
                    let screen = view.to_screen(sz, viewport, SIZE[2]);
                    let back = view.to_section(screen, viewport, SIZE[2]);
                    assert!((back[0] - sz[0]).abs() < 1e-6 && (back[1] - sz[1]).abs() < 1e-6);
                    let p = view.section.point(sz[0]);
                    let ([u, v], depth) = frame_position(&to_clip, [p[0], p[1], sz[1]]).unwrap();
                    assert!(
                        (u * viewport[0] - screen[0]).abs() < 1e-6
                            && (v * viewport[1] - screen[1]).abs() < 1e-6,
                        "{view:?} {viewport:?} {sz:?}: {:?} vs {screen:?}",
                        [u * viewport[0], v * viewport[1]]
                    );
                    assert!((0.0..=1.0).contains(&depth), "{depth}");
                }
                // The viewer's side is nearer.
                let mid = view.section.point(view.section.length_m() / 2.0);
                let n = view.viewer_side();
                let depth = |k: f64| {
                    frame_position(&to_clip, [mid[0] + n[0] * k, mid[1] + n[1] * k, 100.0])
                        .unwrap()
                        .1
                };
                assert!(depth(50.0) < depth(0.0) && depth(0.0) < depth(-50.0));
            }
        }
    }

    #[test]
    fn the_rectangle_is_the_largest_centred_one() {
        let view = SectionView::face(Face::South, SIZE).unwrap();
        let wide = view.rect([2000.0, 300.0], SIZE[2]);
        assert_eq!((wide.h, wide.y0), (300.0, 0.0));
        assert!((wide.w - 1000.0).abs() < 1e-9 && (wide.x0 - 500.0).abs() < 1e-9);
        let tall = view.rect([500.0, 1000.0], SIZE[2]);
        assert_eq!((tall.w, tall.x0), (500.0, 0.0));
        assert!((tall.h - 150.0).abs() < 1e-9 && (tall.y0 - 425.0).abs() < 1e-9);
        let twice = SectionView {
            exaggeration: 2.0,
            ..view
        };
        assert!((twice.rect([500.0, 1000.0], SIZE[2]).h - 300.0).abs() < 1e-9);
    }

    #[test]
    fn a_drawn_line_runs_across_the_box() {
        let v = SectionView::across([200.0, 400.0], [300.0, 400.0], SIZE).unwrap();
        assert_eq!(v.section.from, [0.0, 400.0]);
        assert_eq!(v.section.to, [1000.0, 400.0]);
        let d = SectionView::across([100.0, 100.0], [200.0, 200.0], SIZE).unwrap();
        assert!((d.section.from[0]).abs() < 1e-9 && (d.section.to[1] - 800.0).abs() < 1e-9);
        assert!(SectionView::across([0.0, 900.0], [100.0, 900.0], SIZE).is_none());
        assert!(SectionView::across([5.0, 5.0], [5.2, 5.0], SIZE).is_none());
        assert!(SectionView::across([f64::NAN, 5.0], [5.2, 5.0], SIZE).is_none());
    }

    #[test]
    fn names_round_trip_and_bad_ones_are_refused() {
        let v = SectionView {
            exaggeration: 2.5,
            ..SectionView::across([0.0, 500.0], [1000.0, 500.0], SIZE).unwrap()
        };
        assert_eq!(SectionView::parse(&v.name()), Some(Ok(v)));
        let plain = SectionView::face(Face::South, SIZE).unwrap();
        assert_eq!(plain.name(), "section:0,0,1000,0");
        assert_eq!(SectionView::parse(&plain.name()), Some(Ok(plain)));
        assert_eq!(SectionView::parse("south"), None);
        for bad in [
            "section:1,2,3",
            "section:0,0,0,0",
            "section:0,0,1,x",
            "section:0,0,9,0,0",
        ] {
            assert!(matches!(SectionView::parse(bad), Some(Err(_))), "{bad}");
        }
    }
}
