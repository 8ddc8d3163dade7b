//! The legend tab: the scene's materials with their colours and rock patterns, oldest at the
//! bottom, and the height colours' bar when the top is coloured by height. It sits in the
//! side panel, so it never covers the block, above the materials' editor
//! ([`super::materials`]).

use egui::{Color32, Pos2, Rect, RichText, Sense, Stroke, Ui, vec2};
use geosketch_core::legend::{self, Entry};
use geosketch_core::pattern::{self, Mark};

use crate::shell::App;

/// A swatch's size, points.
const SWATCH: [f32; 2] = [44.0, 24.0];

/// The hypsometric tints of the renderer's `height_tint` (linear RGB), low to high.
pub const HEIGHT_TINTS: [[f32; 3]; 5] = [
    [0.05, 0.25, 0.08],
    [0.35, 0.50, 0.10],
    [0.70, 0.55, 0.18],
    [0.40, 0.22, 0.08],
    [0.85, 0.85, 0.85],
];

/// The legend of the scene being edited.
pub fn legend_panel_ui(ui: &mut Ui, app: &mut App) {
    let scene = app.editor.shared_scene();
    let entries = legend::entries(&scene);
    ui.label(RichText::new("The materials of the layers, oldest at the bottom.").weak());
    if entries.is_empty() {
        ui.label("No layers yet.");
    }
    let patterns = app.editor.view.patterns;
    for e in &entries {
        ui.horizontal(|ui| {
            swatch_ui(ui, e, patterns);
            ui.vertical(|ui| {
                ui.label(RichText::new(&e.name).strong());
                ui.label(RichText::new(describe(e)).weak());
            });
        });
    }
    if app.editor.view.height_colours {
        ui.separator();
        ui.label(RichText::new("Height of the top").strong());
        height_bar_ui(ui, scene.grid.size_m[2]);
    }
}

/// A lithology and its pattern's number, as a legend says them.
fn describe(e: &Entry) -> String {
    match geosketch_core::material::PATTERNS
        .iter()
        .find(|(c, _)| *c == e.pattern.0)
    {
        Some((code, _)) => format!("{}, FGDC {code}", e.lithology.name()),
        None => e.lithology.name().to_string(),
    }
}

fn color32(c: geosketch_core::Rgb, opacity: f64) -> Color32 {
    let [r, g, b] = c.0;
    Color32::from_rgba_unmultiplied(r, g, b, (opacity.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// The material's colour with its pattern over it, as the renderer draws them (the pattern's
/// ink at 55 %, one pattern pixel a point).
fn swatch_ui(ui: &mut Ui, e: &Entry, patterns: bool) {
    let (rect, _) = ui.allocate_exact_size(vec2(SWATCH[0], SWATCH[1]), Sense::hover());
    let painter = ui.painter().with_clip_rect(rect);
    painter.rect_filled(rect, 0.0, color32(e.color, e.opacity));
    if patterns && let Some(tile) = pattern::tile(e.pattern.0, e.pattern.1) {
        let ink = Color32::from_black_alpha(140);
        let stroke = Stroke::new(tile.line_width as f32, ink);
        let [w, h] = tile.size.map(|v| v as f32);
        let mut y = rect.top();
        while y < rect.bottom() {
            let mut x = rect.left();
            while x < rect.right() {
                let at = |p: [f64; 2]| Pos2::new(x + p[0] as f32, y + p[1] as f32);
                for mark in &tile.marks {
                    match mark {
                        Mark::Dot { centre, radius } => {
                            painter.circle_filled(at(*centre), *radius as f32, ink);
                        }
                        Mark::Ring { centre, radius } => {
                            painter.circle_stroke(at(*centre), *radius as f32, stroke);
                        }
                        Mark::Square { centre, half } => {
                            let r =
                                Rect::from_center_size(at(*centre), vec2(2.0, 2.0) * *half as f32);
                            painter.rect_stroke(r, 0.0, stroke, egui::StrokeKind::Middle);
                        }
                        Mark::Line(points) => {
                            painter.line(points.iter().map(|p| at(*p)).collect(), stroke);
                        }
                        Mark::Wash(share) => {
                            let r = Rect::from_min_size(Pos2::new(x, y), vec2(w, h));
                            painter.rect_filled(
                                r,
                                0.0,
                                Color32::from_black_alpha((*share * 140.0) as u8),
                            );
                        }
                    }
                }
                x += w;
            }
            y += h;
        }
    }
    ui.painter().rect_stroke(
        rect,
        0.0,
        Stroke::new(1.0, ui.visuals().text_color()),
        egui::StrokeKind::Inside,
    );
}

/// The bar of height colours from the floor to the box's height.
fn height_bar_ui(ui: &mut Ui, box_height_m: f64) {
    let (rect, _) =
        ui.allocate_exact_size(vec2(ui.available_width().min(240.0), 18.0), Sense::hover());
    let steps = 48;
    let dx = rect.width() / steps as f32;
    for k in 0..steps {
        let t = (k as f32 + 0.5) / steps as f32;
        let r = Rect::from_min_size(
            rect.left_top() + vec2(dx * k as f32, 0.0),
            vec2(dx + 0.5, rect.height()),
        );
        ui.painter().rect_filled(r, 0.0, tint(t));
    }
    ui.painter().rect_stroke(
        rect,
        0.0,
        Stroke::new(1.0, ui.visuals().text_color()),
        egui::StrokeKind::Inside,
    );
    ui.horizontal(|ui| {
        ui.label("0 m");
        ui.add_space((rect.width() - 90.0).max(0.0));
        ui.label(format!("{box_height_m:.0} m"));
    });
}

/// The height colour at `t` (0 the floor, 1 the box's height), as the renderer mixes it.
pub fn tint(t: f32) -> Color32 {
    let x = t.clamp(0.0, 1.0) * 4.0;
    let i = (x.floor() as usize).min(3);
    let f = x - i as f32;
    let (a, b) = (HEIGHT_TINTS[i], HEIGHT_TINTS[i + 1]);
    let c = [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * f);
    let srgb = |v: f32| {
        let s = if v <= 0.003_130_8 {
            v * 12.92
        } else {
            1.055 * v.powf(1.0 / 2.4) - 0.055
        };
        (s.clamp(0.0, 1.0) * 255.0).round() as u8
    };
    Color32::from_rgb(srgb(c[0]), srgb(c[1]), srgb(c[2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_height_tints_are_the_renderers() {
        // The stops as raycast.wgsl writes them.
        let source = geosketch_shaders::RAYCAST;
        let body = &source[source.find("fn height_tint").unwrap()..];
        let body = &body[..body.find("return").unwrap()];
        let stops: Vec<[f32; 3]> = body
            .split("vec3f(")
            .skip(1)
            .map(|s| {
                let v: Vec<f32> = s[..s.find(')').unwrap()]
                    .split(',')
                    .map(|x| x.trim().parse().unwrap())
                    .collect();
                [v[0], v[1], v[2]]
            })
            .collect();
        assert_eq!(stops, HEIGHT_TINTS);
    }
}
