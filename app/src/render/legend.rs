//! The legend drawn into exported images, beside the block so that it never covers it: each
//! material's swatch (its colour with its rock pattern, inked as the renderer inks it), its
//! name and lithology, oldest at the bottom; and the height colours' bar when the top is
//! coloured by height. Text is laid out by egui's fonts and copied from their glyph atlas.

use geosketch_core::Scene;
use geosketch_core::legend::Entry;
use geosketch_core::pattern;

use super::Frame;
use super::canvas::{Canvas, TextPainter};

/// What the legend shows.
#[derive(Clone, Debug, PartialEq)]
pub struct Legend {
    /// The materials, youngest first.
    pub entries: Vec<Entry>,
    /// Swatches with their rock patterns.
    pub patterns: bool,
    /// The bar of height colours, from the floor to this height (metres), when the top is
    /// coloured by height.
    pub height_bar_m: Option<f64>,
}

impl Legend {
    /// The legend of `scene` as the view shows it.
    pub fn of(scene: &Scene, patterns: bool, height_colours: bool) -> Legend {
        Legend {
            entries: geosketch_core::legend::entries(scene),
            patterns,
            height_bar_m: height_colours.then_some(scene.grid.size_m[2]),
        }
    }
}

/// The scale of the legend in an image `height_px` tall: 1 at 1080 pixels.
fn scale(height_px: u32) -> f32 {
    (height_px as f32 / 1080.0).clamp(0.5, 8.0)
}

/// The width of the legend's panel in an image `height_px` tall.
pub fn panel_width(height_px: u32) -> u32 {
    (300.0 * scale(height_px)).round() as u32
}

const TEXT: [u8; 3] = [0x22, 0x22, 0x22];
const WEAK: [u8; 3] = [0x70, 0x70, 0x70];
const PANEL: [u8; 3] = [0xff, 0xff, 0xff];

/// `block` with the legend's panel to its right.
pub fn compose(block: &Frame, legend: &Legend) -> Frame {
    let panel = panel_width(block.height);
    let mut canvas = Canvas {
        width: block.width + panel,
        height: block.height,
        rgba: vec![255; ((block.width + panel) * block.height * 4) as usize],
    };
    for y in 0..block.height {
        let from = (y * block.width * 4) as usize;
        let to = (y * canvas.width * 4) as usize;
        canvas.rgba[to..to + (block.width * 4) as usize]
            .copy_from_slice(&block.rgba[from..from + (block.width * 4) as usize]);
    }
    let s = scale(block.height);
    let x0 = block.width as f32;
    canvas.fill(
        [x0, 0.0, canvas.width as f32, canvas.height as f32],
        PANEL,
        1.0,
    );
    let mut text = TextPainter::new();
    let left = x0 + 16.0 * s;
    let mut y = 16.0 * s;
    y += text.draw(&mut canvas, "Legend", [left, y], 22.0 * s, TEXT) + 10.0 * s;
    let row = 44.0 * s;
    let swatch = [52.0 * s, 28.0 * s];
    let bottom = canvas.height as f32 - 8.0 * s;
    let reserved = if legend.height_bar_m.is_some() {
        80.0 * s
    } else {
        0.0
    };
    for (k, e) in legend.entries.iter().enumerate() {
        if y + row > bottom - reserved {
            let more = legend.entries.len() - k;
            text.draw(
                &mut canvas,
                &format!("and {more} more"),
                [left, y],
                15.0 * s,
                WEAK,
            );
            y += row;
            break;
        }
        let rect = [left, y, left + swatch[0], y + swatch[1]];
        canvas.fill(rect, e.color.0, e.opacity as f32);
        if legend.patterns {
            ink_pattern(&mut canvas, rect, e.pattern);
        }
        canvas.frame(rect, TEXT, s.max(1.0));
        let tx = left + swatch[0] + 12.0 * s;
        text.draw(&mut canvas, &e.name, [tx, y - 2.0 * s], 18.0 * s, TEXT);
        let detail = match e.pattern.0 {
            0 => e.lithology.name().to_string(),
            code => format!("{}, FGDC {code}", e.lithology.name()),
        };
        text.draw(&mut canvas, &detail, [tx, y + 19.0 * s], 14.0 * s, WEAK);
        y += row;
    }
    if let Some(top_m) = legend.height_bar_m {
        y += 6.0 * s;
        y += text.draw(&mut canvas, "Height of the top", [left, y], 16.0 * s, TEXT) + 4.0 * s;
        let w = (panel as f32 - 32.0 * s).max(1.0);
        let steps = (w.ceil() as u32).max(1);
        for k in 0..steps {
            let t = (k as f32 + 0.5) / steps as f32;
            let x = left + w * k as f32 / steps as f32;
            let c = crate::ui::legend::tint(t);
            let next = left + w * (k + 1) as f32 / steps as f32;
            canvas.fill([x, y, next, y + 16.0 * s], [c.r(), c.g(), c.b()], 1.0);
        }
        canvas.frame([left, y, left + w, y + 16.0 * s], TEXT, s.max(1.0));
        y += 20.0 * s;
        text.draw(&mut canvas, "0 m", [left, y], 14.0 * s, WEAK);
        let label = format!("{top_m:.0} m");
        let width = text.width(&label, 14.0 * s);
        text.draw(&mut canvas, &label, [left + w - width, y], 14.0 * s, WEAK);
    }
    Frame {
        width: canvas.width,
        height: canvas.height,
        rgba: canvas.rgba,
        stats: block.stats,
    }
}

/// Inks a rock pattern over a rectangle, one pattern pixel an image pixel (as the
/// renderer draws the block in an export), antialiased over a pixel like the renderer's.
fn ink_pattern(canvas: &mut Canvas, r: [f32; 4], (code, scale): (u16, f64)) {
    let Some(tile) = pattern::tile(code, scale) else {
        return;
    };
    let [w, h] = tile.size;
    for (x, y) in Canvas::pixels(r) {
        // The pixel's centre in the tile.
        let u = (f64::from(x as i32) + 0.5 - f64::from(r[0])).rem_euclid(w);
        let v = (f64::from(y as i32) + 0.5 - f64::from(r[1])).rem_euclid(h);
        let ink = tile.ink([u, v], 1.0);
        if ink > 0.0 {
            canvas.blend(x, y, [0, 0, 0], (pattern::INK * ink) as f32);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geosketch_core::material::MaterialId;
    use geosketch_core::{Lithology, Rgb};

    fn block(width: u32, height: u32) -> Frame {
        Frame {
            width,
            height,
            rgba: [10u8, 20, 30, 255].repeat((width * height) as usize),
            stats: Default::default(),
        }
    }

    fn entry(name: &str, color: [u8; 3], lithology: Lithology) -> Entry {
        Entry {
            material: MaterialId(0),
            name: name.into(),
            lithology,
            color: Rgb(color),
            opacity: 1.0,
            pattern: (lithology.pattern(), 1.0),
        }
    }

    #[test]
    fn the_legend_sits_beside_the_block_with_swatches_and_text() {
        let frame = block(400, 540);
        let legend = Legend {
            entries: vec![
                entry("sand", [0xd9, 0xb4, 0x5e], Lithology::Sandstone),
                entry("lime", [0x9d, 0xb8, 0xc8], Lithology::Limestone),
            ],
            patterns: true,
            height_bar_m: Some(300.0),
        };
        let out = compose(&frame, &legend);
        let panel = panel_width(540);
        assert_eq!((out.width, out.height), (400 + panel, 540));
        // The block is untouched.
        for (x, y) in [(0, 0), (399, 539), (200, 270)] {
            assert_eq!(out.pixel(x, y), [10, 20, 30, 255]);
        }
        // The swatches carry the colours, with pattern ink over them: some pixels of the
        // colour, some darker.
        let s = scale(540);
        let count = |rgb: [u8; 3], x0: u32, y0: u32| {
            let (w, h) = ((52.0 * s) as u32, (28.0 * s) as u32);
            let mut exact = 0;
            let mut darker = 0;
            for y in y0 + 2..y0 + h - 2 {
                for x in x0 + 2..x0 + w - 2 {
                    let p = out.pixel(x, y);
                    if [p[0], p[1], p[2]] == rgb {
                        exact += 1;
                    } else if p[0] < rgb[0] && p[1] < rgb[1] {
                        darker += 1;
                    }
                }
            }
            (exact, darker)
        };
        let left = 400 + (16.0 * s).round() as u32;
        // The first swatch's top, below the title: its frame's top line.
        let frame_line = |x: u32, y: u32| out.pixel(x, y)[..3] == [0x22, 0x22, 0x22];
        let first_top = (0..out.height)
            .find(|&y| (left..left + (52.0 * s) as u32).all(|x| frame_line(x, y)))
            .expect("a swatch's frame");
        let (exact, darker) = count([0xd9, 0xb4, 0x5e], left, first_top);
        assert!(exact > 50 && darker > 10, "{exact} {darker}");
        // Text: dark pixels right of the swatches.
        let text_x = left + (64.0 * s) as u32;
        let dark = (first_top..first_top + (40.0 * s) as u32)
            .flat_map(|y| (text_x..out.width).map(move |x| (x, y)))
            .filter(|&(x, y)| out.pixel(x, y)[0] < 0x80)
            .count();
        assert!(
            dark > 30,
            "the material's name is written: {dark} dark pixels"
        );
    }
}
