//! A story's caption over a frame: lines of text centred on a dark band across the foot of
//! the picture, wrapped to its width, sized to its height; the band never covers more than a
//! third of the picture (the text is made smaller, down to a least size, and then cut).

use crate::render::Frame;
use crate::render::canvas::{Canvas, TextPainter};

/// The band's colour and how much of the picture shows through it.
const BAND: ([u8; 3], f32) = ([20, 24, 30], 0.72);
const TEXT: [u8; 3] = [250, 250, 250];

/// The lines `text` breaks into, at words, to fit `width` pixels at `size`.
fn wrap(painter: &mut TextPainter, text: &str, size: f32, width: f32) -> Vec<String> {
    let mut lines = Vec::new();
    for paragraph in text.lines() {
        let mut line = String::new();
        for word in paragraph.split_whitespace() {
            let longer = if line.is_empty() {
                word.to_string()
            } else {
                format!("{line} {word}")
            };
            if !line.is_empty() && painter.width(&longer, size) > width {
                lines.push(std::mem::replace(&mut line, word.to_string()));
            } else {
                line = longer;
            }
        }
        lines.push(line);
    }
    lines
}

/// `frame` with `text` over its foot.
pub(super) fn draw(painter: &mut TextPainter, frame: Frame, text: &str) -> Frame {
    let stats = frame.stats;
    let (w, h) = (frame.width as f32, frame.height as f32);
    let mut size = (h * 0.045).clamp(11.0, 48.0);
    let (lines, margin, line_h) = loop {
        let margin = size * 0.6;
        let mut lines = wrap(painter, text, size, w - 2.0 * margin);
        let line_h = size * 1.3;
        let room = ((h / 3.0 - margin) / line_h).floor().max(1.0) as usize;
        if lines.len() <= room || size <= 7.0 {
            if lines.len() > room {
                lines.truncate(room);
                if let Some(last) = lines.last_mut() {
                    last.push_str(" ...");
                }
            }
            break (lines, margin, line_h);
        }
        size = (size * 0.85).max(7.0);
    };
    let band = lines.len() as f32 * line_h + margin;
    let mut canvas = Canvas::of(frame);
    canvas.fill([0.0, h - band, w, h], BAND.0, BAND.1);
    for (k, line) in lines.iter().enumerate() {
        let x = ((w - painter.width(line, size)) / 2.0).max(margin);
        let y = h - band + margin / 2.0 + k as f32 * line_h;
        painter.draw(&mut canvas, line, [x, y], size, TEXT);
    }
    canvas.into_frame(stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_caption_darkens_the_foot_and_wraps_to_the_width() {
        let frame = Frame {
            width: 200,
            height: 120,
            rgba: [200, 210, 220, 255].repeat(200 * 120),
            stats: Default::default(),
        };
        let mut painter = TextPainter::new();
        let lines = wrap(
            &mut painter,
            "The graben opens as the two faults slip",
            12.0,
            180.0,
        );
        assert!(lines.len() >= 2, "{lines:?}");
        assert!(lines.iter().all(|l| painter.width(l, 12.0) <= 180.0));
        let out = draw(&mut painter, frame, "The graben opens");
        let px = |x: u32, y: u32| out.rgba[4 * (y * 200 + x) as usize];
        assert_eq!(px(5, 5), 200, "the picture above is untouched");
        assert!(px(5, 118) < 100, "the band is dark");
        // Some of the band is text: light pixels on it.
        let light = (90..120)
            .flat_map(|y| (0..200).map(move |x| (x, y)))
            .filter(|&(x, y)| px(x, y) > 200)
            .count();
        assert!(light > 20, "{light}");
        // A long caption on a small picture keeps to the foot.
        let small = Frame {
            width: 96,
            height: 60,
            rgba: [200, 210, 220, 255].repeat(96 * 60),
            stats: Default::default(),
        };
        let out = draw(&mut painter, small, &"a long caption ".repeat(20));
        let dark_rows = (0..60)
            .filter(|y| out.rgba[4 * (y * 96) as usize] < 150)
            .count();
        assert!((1..=20).contains(&dark_rows), "{dark_rows}");
    }
}
