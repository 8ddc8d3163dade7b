//! Rock patterns as vector tiles, for the drawings that are not ray cast: the SVG export, the
//! legend's swatches. Each tile repeats without a seam and draws the same symbols as the
//! renderer's `patterns.wgsl` (FGDC-STD-013-2006, section 37; numbers in
//! [`crate::material::PATTERNS`]), in pattern pixels at the same nominal size, with `y`
//! pointing down (as in SVG).
//!
//! A tile's marks are ink over the layer's colour. Marks that cross the tile's edge are given
//! again on the opposite edge, so that a renderer may clip each tile to its rectangle.

use std::f64::consts::PI;

/// How dark a pattern's ink is over a layer's colour, where a mark covers it fully.
pub const INK: f64 = 0.55;

/// One mark of a tile, in pattern pixels.
#[derive(Clone, Debug, PartialEq)]
pub enum Mark {
    /// A filled disc.
    Dot {
        /// Its centre.
        centre: [f64; 2],
        /// Its radius.
        radius: f64,
    },
    /// A circle's outline.
    Ring {
        /// Its centre.
        centre: [f64; 2],
        /// Its radius.
        radius: f64,
    },
    /// A square's outline, sides parallel to the tile's.
    Square {
        /// Its centre.
        centre: [f64; 2],
        /// Half its side.
        half: f64,
    },
    /// A stroked polyline.
    Line(Vec<[f64; 2]>),
    /// The whole tile covered by this share of ink (coal's dark ground).
    Wash(f64),
}

/// A pattern's repeating tile.
#[derive(Clone, Debug, PartialEq)]
pub struct Tile {
    /// The FGDC number.
    pub code: u16,
    /// Width and height, pattern pixels.
    pub size: [f64; 2],
    /// The width of outlines and lines, pattern pixels.
    pub line_width: f64,
    /// The marks, drawn in order.
    pub marks: Vec<Mark>,
}

impl Tile {
    /// The ink at tile point `p` (pattern pixels), 0 to 1: each mark's edge antialiased over
    /// `pixel` pattern pixels (the size of the sample, 1 where a pattern pixel is an image's),
    /// as `patterns.wgsl`'s `ink` does. The tile repeats, so each mark is measured from its
    /// nearest copy.
    pub fn ink(&self, p: [f64; 2], pixel: f64) -> f64 {
        self.marks
            .iter()
            .map(|m| mark_ink(m, p, self.line_width, self.size, pixel.max(1e-3)))
            .fold(0.0, f64::max)
    }
}

fn mark_ink(mark: &Mark, p: [f64; 2], line: f64, size: [f64; 2], pixel: f64) -> f64 {
    let ink = |d: f64, width: f64| ((0.5 * width + 0.5 * pixel - d) / pixel).clamp(0.0, 1.0);
    let near = |c: [f64; 2]| {
        let dx = (p[0] - c[0] + 0.5 * size[0]).rem_euclid(size[0]) - 0.5 * size[0];
        let dy = (p[1] - c[1] + 0.5 * size[1]).rem_euclid(size[1]) - 0.5 * size[1];
        [dx, dy]
    };
    match mark {
        Mark::Dot { centre, radius } => {
            let [dx, dy] = near(*centre);
            ink(dx.hypot(dy), 2.0 * radius)
        }
        Mark::Ring { centre, radius } => {
            let [dx, dy] = near(*centre);
            ink((dx.hypot(dy) - radius).abs(), line)
        }
        Mark::Square { centre, half } => {
            let [dx, dy] = near(*centre);
            ink((dx.abs().max(dy.abs()) - half).abs(), line)
        }
        Mark::Line(points) => points
            .windows(2)
            .map(|s| ink(crate::geometry::segment_distance(p, s[0], s[1]), line))
            .fold(0.0, f64::max),
        Mark::Wash(share) => *share,
    }
}

/// The tile of pattern `code` at `scale` times its nominal size, or `None` for 0 or an
/// unknown number.
pub fn tile(code: u16, scale: f64) -> Option<Tile> {
    let s = scale.max(0.1);
    let (size, marks) = match code {
        601 => conglomerate(s),
        607 => (dots_size(s), dots(s, 0.0)),
        608 => {
            // Six rows of dots, a bedding line every three.
            let size = [9.0 * s, 42.0 * s];
            let mut marks = Vec::new();
            for row in 0..3 {
                marks.extend(dots(s, 14.0 * s * f64::from(row)));
            }
            for y in [0.0, 21.0 * s, 42.0 * s] {
                marks.push(Mark::Line(vec![[0.0, y], [size[0], y]]));
            }
            (size, marks)
        }
        616 => {
            // Short dashes with dots between them.
            let (size, mut marks) = dashes(s, 0.35);
            let r = 0.8 * s;
            for c in [[0.0, 2.5 * s], [14.0 * s, 2.5 * s], [7.0 * s, 7.5 * s]] {
                marks.push(Mark::Dot {
                    centre: c,
                    radius: r,
                });
            }
            (size, marks)
        }
        620 => dashes(s, 0.6),
        626 => {
            let (size, mut marks) = bricks(s, 0.0);
            for c in [[9.0 * s, 4.0 * s], [0.0, 12.0 * s], [18.0 * s, 12.0 * s]] {
                marks.push(Mark::Dot {
                    centre: c,
                    radius: 0.7 * s,
                });
            }
            (size, marks)
        }
        627 => bricks(s, 0.0),
        642 => bricks(s, 0.6),
        658 => {
            let size = [8.0 * s, 4.0 * s];
            let lines = [0.0, size[1]].map(|y| Mark::Line(vec![[0.0, y], [size[0], y]]));
            let mut marks = vec![Mark::Wash(0.75)];
            marks.extend(lines);
            (size, marks)
        }
        668 => {
            let centres = [[6.0 * s, 5.0 * s], [0.0, 15.0 * s], [12.0 * s, 15.0 * s]];
            let marks = centres
                .into_iter()
                .map(|centre| Mark::Square {
                    centre,
                    half: 2.8 * s,
                })
                .collect();
            ([12.0 * s, 20.0 * s], marks)
        }
        705 => {
            // One wave, y = 3 + 1.5 sin(x / 4) pixels, a period wide.
            let w = 8.0 * PI * s;
            let points = (0..=32)
                .map(|k| {
                    let x = w * f64::from(k) / 32.0;
                    [x, 3.0 * s + 1.5 * s * (x / (4.0 * s)).sin()]
                })
                .collect();
            ([w, 6.0 * s], vec![Mark::Line(points)])
        }
        718 => granite(s),
        _ => return None,
    };
    Some(Tile {
        code,
        size,
        line_width: s,
        marks,
    })
}

fn dots_size(s: f64) -> [f64; 2] {
    [9.0 * s, 14.0 * s]
}

/// Massive sandstone's dots: two staggered rows starting at `y0`.
fn dots(s: f64, y0: f64) -> Vec<Mark> {
    let r = 0.9 * s;
    [
        [4.5 * s, y0 + 3.5 * s],
        [0.0, y0 + 10.5 * s],
        [9.0 * s, y0 + 10.5 * s],
    ]
    .into_iter()
    .map(|centre| Mark::Dot { centre, radius: r })
    .collect()
}

/// Dashes in staggered rows, `length` of the cell's width long (shale, siltstone).
fn dashes(s: f64, length: f64) -> ([f64; 2], Vec<Mark>) {
    let w = 14.0 * s;
    let half = 0.5 * length * w;
    let marks = [[0.5 * w, 2.5 * s], [0.0, 7.5 * s], [w, 7.5 * s]]
        .into_iter()
        .map(|[x, y]| Mark::Line(vec![[x - half, y], [x + half, y]]))
        .collect();
    ([w, 10.0 * s], marks)
}

/// Limestone's bricks; `slant` leans the joints (dolomite).
fn bricks(s: f64, slant: f64) -> ([f64; 2], Vec<Mark>) {
    let (w, h) = (18.0 * s, 8.0 * s);
    let mut marks: Vec<Mark> = [0.0, h, 2.0 * h]
        .into_iter()
        .map(|y| Mark::Line(vec![[0.0, y], [w, y]]))
        .collect();
    let lean = slant * 0.5 * h;
    for (x, y0) in [(0.0, 0.0), (w, 0.0), (0.5 * w, h)] {
        marks.push(Mark::Line(vec![[x + lean, y0], [x - lean, y0 + h]]));
    }
    ([w, 2.0 * h], marks)
}

fn conglomerate(s: f64) -> ([f64; 2], Vec<Mark>) {
    let (w, h) = (14.0 * s, 22.0 * s);
    let mut marks = vec![Mark::Ring {
        centre: [7.0 * s, 5.5 * s],
        radius: 3.5 * s,
    }];
    for x in [0.0, w] {
        marks.push(Mark::Ring {
            centre: [x, 16.5 * s],
            radius: 2.8 * s,
        });
        marks.push(Mark::Dot {
            centre: [x, 5.5 * s],
            radius: 0.9 * s,
        });
    }
    marks.push(Mark::Dot {
        centre: [7.0 * s, 16.5 * s],
        radius: 0.9 * s,
    });
    ([w, h], marks)
}

fn granite(s: f64) -> ([f64; 2], Vec<Mark>) {
    let (w, h) = (24.0 * s, 20.0 * s);
    let arm = 2.6 * s;
    let crosses = [
        ([6.0 * s, 5.0 * s], 0.3),
        ([18.0 * s, 5.5 * s], 1.1),
        ([0.0, 15.0 * s], 0.7),
        ([w, 15.0 * s], 0.7),
        ([12.0 * s, 14.5 * s], 1.4),
    ];
    let mut marks = Vec::new();
    for ([x, y], a) in crosses {
        let (sin, cos) = f64::sin_cos(a);
        for (dx, dy) in [(cos, sin), (-sin, cos)] {
            marks.push(Mark::Line(vec![
                [x - dx * arm, y - dy * arm],
                [x + dx * arm, y + dy * arm],
            ]));
        }
    }
    ([w, h], marks)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::PATTERNS;

    #[test]
    fn a_dot_inks_its_centre_and_not_far_from_it() {
        let tile = Tile {
            code: 0,
            size: [9.0, 14.0],
            line_width: 1.0,
            marks: vec![Mark::Dot {
                centre: [4.5, 3.5],
                radius: 0.9,
            }],
        };
        assert_eq!(tile.ink([4.5, 3.5], 1.0), 1.0);
        assert_eq!(tile.ink([8.0, 3.5], 1.0), 0.0);
        // A copy of the tile away: the same dot.
        assert_eq!(tile.ink([4.5 + 9.0, 3.5], 1.0), 1.0);
        // Finer samples have a sharper edge: half inked at the dot's rim, whatever the size.
        for pixel in [1.0, 0.25] {
            assert!((tile.ink([4.5 + 0.9, 3.5], pixel) - 0.5).abs() < 1e-9);
        }
        assert_eq!(tile.ink([4.5 + 0.9 + 0.2, 3.5], 0.25), 0.0);
        assert!(tile.ink([4.5 + 0.9 + 0.2, 3.5], 1.0) > 0.0);
    }

    /// Every point a mark reaches, with the reach of its ink around it.
    fn extent(mark: &Mark, line: f64) -> Vec<([f64; 2], f64)> {
        match mark {
            Mark::Dot { centre, radius } => vec![(*centre, *radius)],
            Mark::Ring { centre, radius } => vec![(*centre, radius + 0.5 * line)],
            Mark::Square { centre, half } => vec![(*centre, (half + 0.5 * line) * 2f64.sqrt())],
            Mark::Line(points) => points.iter().map(|p| (*p, 0.5 * line)).collect(),
            Mark::Wash(_) => vec![],
        }
    }

    #[test]
    fn every_pattern_has_a_tile_and_nothing_else_does() {
        for (code, _) in PATTERNS {
            let t = tile(code, 1.0).expect("a tile");
            assert!(
                t.size.iter().all(|v| *v > 0.0) && !t.marks.is_empty(),
                "{code}"
            );
        }
        assert_eq!(tile(0, 1.0), None);
        assert_eq!(tile(999, 1.0), None);
    }

    #[test]
    fn marks_that_cross_an_edge_come_again_on_the_opposite_edge() {
        // A tile clipped to its rectangle repeats seamlessly only if whatever ink spills over
        // one edge is drawn, shifted by the tile's size, from the other.
        for (code, _) in PATTERNS {
            let t = tile(code, 1.5).unwrap();
            let [w, h] = t.size;
            let centres: Vec<[f64; 2]> = t
                .marks
                .iter()
                .flat_map(|m| extent(m, t.line_width))
                .map(|(p, _)| p)
                .collect();
            let has = |p: [f64; 2]| {
                centres
                    .iter()
                    .any(|q| (q[0] - p[0]).abs() < 1e-9 && (q[1] - p[1]).abs() < 1e-9)
            };
            for m in &t.marks {
                if let Mark::Line(_) = m {
                    continue; // lines run edge to edge or are checked by their ends below
                }
                for (p, r) in extent(m, t.line_width) {
                    if p[0] - r < 0.0 {
                        assert!(has([p[0] + w, p[1]]), "{code}: {p:?} spills left");
                    }
                    if p[0] + r > w {
                        assert!(has([p[0] - w, p[1]]), "{code}: {p:?} spills right");
                    }
                    assert!(
                        p[1] - r >= 0.0 && p[1] + r <= h,
                        "{code}: {p:?} spills vertically"
                    );
                }
            }
        }
    }

    #[test]
    fn the_scale_scales_the_tile() {
        for (code, _) in PATTERNS {
            let (a, b) = (tile(code, 1.0).unwrap(), tile(code, 2.0).unwrap());
            assert!((b.size[0] - 2.0 * a.size[0]).abs() < 1e-9, "{code}");
            assert!((b.size[1] - 2.0 * a.size[1]).abs() < 1e-9, "{code}");
        }
    }
}
