//! Drawing on exported images on the CPU: blending, rectangles, antialiased lines,
//! triangles and discs, and text in egui's default font copied from its glyph atlas (the
//! legend beside the block, the annotations over it).

use std::collections::HashMap;

use egui::epaint::text::{FontDefinitions, Fonts, TextOptions};
use egui::{Color32, FontId};

use geosketch_core::geometry::segment_distance;

use super::Frame;

/// An sRGB RGBA image being drawn on.
pub struct Canvas {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// The pixels, rows from the top.
    pub rgba: Vec<u8>,
}

impl Canvas {
    /// Blends `color` over the pixel with `alpha` (0 to 1).
    pub fn blend(&mut self, x: i64, y: i64, color: [u8; 3], alpha: f32) {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return;
        }
        let a = alpha.clamp(0.0, 1.0);
        let k = ((y as u64 * u64::from(self.width) + x as u64) * 4) as usize;
        for (px, c) in self.rgba[k..k + 3].iter_mut().zip(color) {
            let old = f32::from(*px);
            *px = (old + (f32::from(c) - old) * a).round() as u8;
        }
    }

    /// The pixels a rectangle `[x0, y0, x1, y1]` covers.
    pub fn pixels(r: [f32; 4]) -> impl Iterator<Item = (i64, i64)> {
        let (x0, y0) = (r[0].round() as i64, r[1].round() as i64);
        let (x1, y1) = (r[2].round() as i64, r[3].round() as i64);
        (y0..y1).flat_map(move |y| (x0..x1).map(move |x| (x, y)))
    }

    /// Fills a rectangle `[x0, y0, x1, y1]` with `color` at `alpha`.
    pub fn fill(&mut self, r: [f32; 4], color: [u8; 3], alpha: f32) {
        for (x, y) in Self::pixels(r) {
            self.blend(x, y, color, alpha);
        }
    }

    /// A rectangle's outline, `width` pixels wide inside it.
    pub fn frame(&mut self, r: [f32; 4], color: [u8; 3], width: f32) {
        let w = width.round().max(1.0);
        self.fill([r[0], r[1], r[2], r[1] + w], color, 1.0);
        self.fill([r[0], r[3] - w, r[2], r[3]], color, 1.0);
        self.fill([r[0], r[1], r[0] + w, r[3]], color, 1.0);
        self.fill([r[2] - w, r[1], r[2], r[3]], color, 1.0);
    }

    /// The canvas of a frame's pixels.
    pub fn of(frame: Frame) -> Canvas {
        Canvas {
            width: frame.width,
            height: frame.height,
            rgba: frame.rgba,
        }
    }

    /// The canvas as a frame with `stats`.
    pub fn into_frame(self, stats: super::RayStats) -> Frame {
        Frame {
            width: self.width,
            height: self.height,
            rgba: self.rgba,
            stats,
        }
    }

    /// A polyline `width` pixels wide with round joins and ends, antialiased; each pixel
    /// is blended once, with the most any segment covers it.
    pub fn polyline(&mut self, points: &[[f32; 2]], width: f32, color: [u8; 3]) {
        self.polyline_alpha(points, width, color, 1.0);
    }

    /// [`Canvas::polyline`] at an opacity.
    pub fn polyline_alpha(&mut self, points: &[[f32; 2]], width: f32, color: [u8; 3], alpha: f32) {
        let half = 0.5 * width.max(0.5);
        let mut cover: HashMap<(i64, i64), f32> = HashMap::new();
        let mut dab = |a: [f32; 2], b: [f32; 2]| {
            let r = half + 1.0;
            let (x0, x1) = (
                (a[0].min(b[0]) - r).floor() as i64,
                (a[0].max(b[0]) + r).ceil() as i64,
            );
            let (y0, y1) = (
                (a[1].min(b[1]) - r).floor() as i64,
                (a[1].max(b[1]) + r).ceil() as i64,
            );
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let d = segment_distance(
                        [x as f64 + 0.5, y as f64 + 0.5],
                        a.map(f64::from),
                        b.map(f64::from),
                    ) as f32;
                    let c = (half + 0.5 - d).clamp(0.0, 1.0);
                    if c > 0.0 {
                        let e = cover.entry((x, y)).or_insert(0.0);
                        *e = e.max(c);
                    }
                }
            }
        };
        let points = if points.len() == 1 {
            vec![points[0], points[0]]
        } else {
            points.to_vec()
        };
        for s in points.windows(2) {
            // Short pieces keep each bounding box near the line.
            let length = (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]);
            let pieces = (length / (4.0 * half + 4.0)).ceil().clamp(1.0, 1e5) as usize;
            for k in 0..pieces {
                let t0 = k as f32 / pieces as f32;
                let t1 = (k + 1) as f32 / pieces as f32;
                let at = |t: f32| {
                    [
                        s[0][0] + (s[1][0] - s[0][0]) * t,
                        s[0][1] + (s[1][1] - s[0][1]) * t,
                    ]
                };
                dab(at(t0), at(t1));
            }
        }
        for ((x, y), c) in cover {
            self.blend(x, y, color, c * alpha);
        }
    }

    /// A filled triangle, antialiased over a pixel at its edges.
    pub fn triangle(&mut self, corners: [[f32; 2]; 3], color: [u8; 3]) {
        let [a, b, c] = corners;
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if area.abs() < 1e-6 {
            return;
        }
        let sign = area.signum();
        // The signed distance inside the edge from p to q (positive inside).
        let edge = |p: [f32; 2], q: [f32; 2], x: f32, y: f32| {
            let (ex, ey) = (q[0] - p[0], q[1] - p[1]);
            sign * (ex * (y - p[1]) - ey * (x - p[0])) / ex.hypot(ey).max(1e-6)
        };
        let xs = [a[0], b[0], c[0]];
        let ys = [a[1], b[1], c[1]];
        let x0 = xs.iter().copied().fold(f32::INFINITY, f32::min).floor() as i64 - 1;
        let x1 = xs.iter().copied().fold(f32::NEG_INFINITY, f32::max).ceil() as i64 + 1;
        let y0 = ys.iter().copied().fold(f32::INFINITY, f32::min).floor() as i64 - 1;
        let y1 = ys.iter().copied().fold(f32::NEG_INFINITY, f32::max).ceil() as i64 + 1;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
                let d = edge(a, b, px, py)
                    .min(edge(b, c, px, py))
                    .min(edge(c, a, px, py));
                let cover = (d + 0.5).clamp(0.0, 1.0);
                if cover > 0.0 {
                    self.blend(x, y, color, cover);
                }
            }
        }
    }
}

/// Text in egui's default font, copied glyph by glyph from the font atlas.
pub struct TextPainter {
    fonts: Fonts,
}

impl Default for TextPainter {
    fn default() -> Self {
        Self::new()
    }
}

impl TextPainter {
    /// A painter with egui's default fonts.
    pub fn new() -> TextPainter {
        TextPainter {
            fonts: Fonts::new(TextOptions::default(), FontDefinitions::default()),
        }
    }

    /// The width of `text` at `size` pixels.
    pub fn width(&mut self, text: &str, size: f32) -> f32 {
        let galley = self.fonts.with_pixels_per_point(1.0).layout_no_wrap(
            text.to_string(),
            FontId::proportional(size),
            Color32::WHITE,
        );
        galley.size().x
    }

    /// Draws `text` with its top left at `at`; returns its height.
    pub fn draw(
        &mut self,
        canvas: &mut Canvas,
        text: &str,
        at: [f32; 2],
        size: f32,
        color: [u8; 3],
    ) -> f32 {
        let galley = self.fonts.with_pixels_per_point(1.0).layout_no_wrap(
            text.to_string(),
            FontId::proportional(size),
            Color32::WHITE,
        );
        let atlas = self.fonts.image();
        let [aw, _] = atlas.size;
        for row in &galley.rows {
            for glyph in &row.row.glyphs {
                let uv = glyph.uv_rect;
                if uv.is_nothing() {
                    continue;
                }
                let left = (at[0] + row.pos.x + glyph.pos.x + uv.offset.x).round() as i64;
                let top = (at[1] + row.pos.y + glyph.pos.y + uv.offset.y).round() as i64;
                for ty in uv.min[1]..uv.max[1] {
                    for tx in uv.min[0]..uv.max[0] {
                        let texel = atlas.pixels[usize::from(ty) * aw + usize::from(tx)];
                        let alpha = f32::from(texel.a()) / 255.0;
                        if alpha > 0.0 {
                            let x = left + i64::from(tx - uv.min[0]);
                            let y = top + i64::from(ty - uv.min[1]);
                            canvas.blend(x, y, color, alpha);
                        }
                    }
                }
            }
        }
        galley.size().y
    }
}
