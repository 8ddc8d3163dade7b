//! Annotations drawn into exported images as the view draws them over the block: the same
//! widths, heads, dots and text boxes, scaled with the image (see
//! [`super::RenderSettings::ink_scale`]), and only the points the view sees.

use geosketch_core::Rgb;
use geosketch_core::annotation::{Annotation, AnnotationKind, arrow_head};

use super::Frame;
use super::canvas::{Canvas, TextPainter};
use crate::camera::frame_position;

/// The width of an annotation's line, points of the view.
pub const LINE_PT: f32 = 2.5;

/// The halo around a line, points on each side.
pub const HALO_PT: f32 = 1.5;

/// The size of an annotation's text, points.
pub const TEXT_PT: f32 = 15.0;

/// An arrow head's length in line widths.
pub const HEAD_WIDTHS: f32 = 5.0;

/// The halo that sets an annotation's colour off from the model: dark under light colours,
/// light under dark ones; with its opacity.
pub fn halo(c: Rgb) -> ([u8; 3], f32) {
    let light =
        0.2126 * f32::from(c.0[0]) + 0.7152 * f32::from(c.0[1]) + 0.0722 * f32::from(c.0[2]);
    if light > 140.0 {
        ([0, 0, 0], 0.6)
    } else {
        ([255, 255, 255], 0.75)
    }
}

/// Where an annotation's text stands: centred on a label's only point, else beside the point
/// [`Annotation::text_anchor`] names; returns the text box's top left for a text `size`.
pub fn text_position(a: &Annotation, anchor: [f32; 2], size: [f32; 2], scale: f32) -> [f32; 2] {
    if a.kind == AnnotationKind::Label && a.points.len() == 1 {
        [anchor[0] - size[0] / 2.0, anchor[1] - size[1] / 2.0]
    } else {
        [anchor[0] + 8.0 * scale, anchor[1] - 8.0 * scale - size[1]]
    }
}

/// The annotations of an export and which of their points the view sees.
#[derive(Clone, Debug, PartialEq)]
pub struct Overlay {
    /// The annotations.
    pub annotations: Vec<Annotation>,
    /// Per annotation, per point: seen in the view.
    pub visible: Vec<Vec<bool>>,
}

/// Draws `overlay` over `frame`, drawn through `world_to_clip`, at `scale` pixels per point.
pub fn draw(frame: Frame, overlay: &Overlay, world_to_clip: &glam::DMat4, scale: f32) -> Frame {
    let stats = frame.stats;
    let (w, h) = (frame.width as f32, frame.height as f32);
    let mut canvas = Canvas::of(frame);
    let mut text = TextPainter::new();
    let width = LINE_PT * scale;
    // Each annotation's points in the image, those the view does not see `None`.
    let placed: Vec<Vec<Option<[f32; 2]>>> = overlay
        .annotations
        .iter()
        .zip(&overlay.visible)
        .map(|(a, seen)| {
            a.points
                .iter()
                .zip(seen)
                .map(|(p, seen)| {
                    let ([u, v], _) = frame_position(world_to_clip, *p)?;
                    seen.then_some([u as f32 * w, v as f32 * h])
                })
                .collect()
        })
        .collect();
    // The lines first, so that every text box stands over every line.
    for (a, at) in overlay.annotations.iter().zip(&placed) {
        let (under, under_alpha) = halo(a.color);
        let runs: Vec<Vec<[f32; 2]>> = at
            .split(Option::is_none)
            .filter(|r| r.len() >= 2)
            .map(|r| r.iter().flatten().copied().collect())
            .collect();
        for run in &runs {
            canvas.polyline_alpha(run, width + 2.0 * HALO_PT * scale, under, under_alpha);
        }
        for run in &runs {
            canvas.polyline(run, width, a.color.0);
        }
        let n = at.len();
        if a.kind == AnnotationKind::Arrow
            && n >= 2
            && let (Some(tip), Some(from)) = (at[n - 1], at[n - 2])
        {
            let head = arrow_head(
                [f64::from(from[0]), f64::from(from[1])],
                [f64::from(tip[0]), f64::from(tip[1])],
                f64::from(HEAD_WIDTHS * width),
            );
            canvas.triangle(head.map(|[x, y]| [x as f32, y as f32]), a.color.0);
        }
        if a.kind == AnnotationKind::Label
            && (n > 1 || a.text.trim().is_empty())
            && let Some(Some(dot)) = at.first()
        {
            canvas.polyline(&[*dot], 2.0 * width + 3.0 * scale, a.color.0);
        }
    }
    for (a, at) in overlay.annotations.iter().zip(&placed) {
        let anchor = match a.kind {
            AnnotationKind::Arrow => at.first(),
            AnnotationKind::Curve | AnnotationKind::Label => at.last(),
        };
        if let Some(Some(p)) = anchor
            && !a.text.trim().is_empty()
        {
            let label = a.text.trim();
            let size = [text.width(label, TEXT_PT * scale), TEXT_PT * 1.25 * scale];
            let [x, y] = text_position(a, *p, size, scale);
            let pad = 4.0 * scale;
            let frame_rect = [x - pad, y - pad, x + size[0] + pad, y + size[1] + pad];
            canvas.fill(frame_rect, [255, 255, 255], 0.88);
            canvas.frame(frame_rect, a.color.0, scale.max(1.0));
            text.draw(
                &mut canvas,
                label,
                [x, y],
                TEXT_PT * scale,
                [0x10, 0x10, 0x10],
            );
        }
    }
    canvas.into_frame(stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 200 x 100 white frame whose pixels are world x and y (z ignored).
    fn page() -> (Frame, glam::DMat4) {
        let frame = Frame {
            width: 200,
            height: 100,
            rgba: [255u8; 4].repeat(200 * 100),
            stats: Default::default(),
        };
        let world_to_clip = glam::DMat4::from_cols(
            glam::DVec4::new(1.0 / 100.0, 0.0, 0.0, 0.0),
            glam::DVec4::new(0.0, -1.0 / 50.0, 0.0, 0.0),
            glam::DVec4::ZERO,
            glam::DVec4::new(-1.0, 1.0, 0.5, 1.0),
        );
        (frame, world_to_clip)
    }

    fn rgb(f: &Frame, x: u32, y: u32) -> [u8; 3] {
        let p = f.pixel(x, y);
        [p[0], p[1], p[2]]
    }

    fn arrow(visible: Vec<bool>) -> Overlay {
        Overlay {
            annotations: vec![Annotation::new(
                AnnotationKind::Arrow,
                vec![[20.0, 50.0, 0.0], [180.0, 50.0, 0.0]],
            )],
            visible: vec![visible],
        }
    }

    #[test]
    fn an_arrow_is_a_line_with_a_head_where_it_ends() {
        let (frame, m) = page();
        let drawn = draw(frame, &arrow(vec![true, true]), &m, 1.0);
        let red = geosketch_core::annotation::DEFAULT_COLOR.0;
        assert_eq!(rgb(&drawn, 100, 50), red, "on the line");
        assert_eq!(rgb(&drawn, 100, 40), [255; 3], "off the line");
        assert_eq!(rgb(&drawn, 10, 50), [255; 3], "before the tail");
        // The head is wider than the line, near the tip only.
        assert_eq!(rgb(&drawn, 170, 52), red);
        assert_eq!(rgb(&drawn, 170, 47), red);
        assert_eq!(rgb(&drawn, 100, 52), [255; 3]);
        // Twice the scale: twice the width.
        let (frame, m) = page();
        let wide = draw(frame, &arrow(vec![true, true]), &m, 2.0);
        assert_eq!(rgb(&wide, 100, 51), red);
        assert_ne!(rgb(&drawn, 100, 51), red);
    }

    #[test]
    fn hidden_points_draw_nothing_and_labels_get_a_box_of_text() {
        let (frame, m) = page();
        let blank = frame.rgba.clone();
        let drawn = draw(frame, &arrow(vec![true, false]), &m, 1.0);
        assert_eq!(drawn.rgba, blank, "one visible point draws no line");
        let mut label = Annotation::new(AnnotationKind::Label, vec![[100.0, 50.0, 0.0]]);
        label.text = "Sandstone".into();
        let overlay = Overlay {
            annotations: vec![label],
            visible: vec![vec![true]],
        };
        let (frame, m) = page();
        let drawn = draw(frame, &overlay, &m, 1.0);
        let dark = drawn.rgba.chunks(4).filter(|p| p[0] < 100).count();
        assert!(dark > 40, "text inked: {dark} dark pixels");
        // Centred on its point.
        let xs: Vec<u32> = (0..200u32)
            .filter(|x| (0..100).any(|y| drawn.pixel(*x, y)[0] < 100))
            .collect();
        let middle = (xs[0] + xs[xs.len() - 1]) as f64 / 2.0;
        assert!((middle - 100.0).abs() < 6.0, "{middle}");
    }
}
