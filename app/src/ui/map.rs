//! The map inset in the view's corner: the model from above with the strokes of its events
//! over it, the selected one marked; a tap on a stroke selects its event, a tap beside
//! every stroke clears the selection.

use egui::{Color32, Pos2, Rect, Sense, Stroke, Ui, Vec2};

use crate::editor::map::{CurveKind, map_curves};
use crate::shell::App;

/// The inset's longer side, points.
const SIDE_PT: f32 = 150.0;
/// How near a tap must come to a stroke on the inset, points.
const TAP_PT: f64 = 8.0;
/// The label the inset answers to (screen readers, UI tests).
pub const LABEL: &str = "Map of the strokes";

/// The picture of the model, kept until the scene changes.
#[derive(Clone)]
struct Cached {
    revision: u64,
    texture: egui::TextureHandle,
}

/// Draws the inset in the top right corner of the view (`rect`), when the view option is on
/// and the block (not a section) is shown.
pub fn map_inset_ui(ui: &mut Ui, app: &mut App, rect: Rect) {
    if !app.editor.view.map_inset || app.editor.section.is_some() {
        return;
    }
    let [lx, ly, _] = app.editor.scene().grid.size_m;
    let scale = SIDE_PT / lx.max(ly) as f32;
    let size = Vec2::new(lx as f32 * scale, ly as f32 * scale);
    if rect.width() < 3.0 * size.x || rect.height() < 2.0 * size.y {
        return;
    }
    let Some(texture) = texture(ui, app) else {
        return;
    };
    let at = Pos2::new(rect.max.x - size.x - 16.0, rect.min.y + 12.0);
    egui::Area::new(ui.scope_id().with("map-inset"))
        .fixed_pos(at)
        .order(egui::Order::Middle)
        .show(ui.ctx(), |ui| {
            egui::Frame::popup(ui.style())
                .inner_margin(4.0)
                .show(ui, |ui| inset_ui(ui, app, &texture, size));
        });
}

/// The picture, drawn again when the scene has changed and no pointer is held down (a
/// slider being dragged keeps the last one until it is let go).
fn texture(ui: &mut Ui, app: &mut App) -> Option<egui::TextureHandle> {
    let id = ui.scope_id().with("map-inset-texture");
    let cached: Option<Cached> = ui.data(|d| d.get_temp(id));
    let revision = app.editor.doc().revision();
    let busy = ui.input(|i| i.pointer.any_down()) || app.editor.interacting();
    match cached {
        Some(c) if c.revision == revision || busy => Some(c.texture),
        _ => {
            let px = (SIDE_PT * ui.ctx().pixels_per_point()).round() as usize;
            let image = app.editor.map_image(px)?;
            let colour = egui::ColorImage::from_rgba_unmultiplied(image.size, &image.rgba);
            let texture = ui
                .ctx()
                .load_texture("map-inset", colour, egui::TextureOptions::LINEAR);
            ui.data_mut(|d| {
                d.insert_temp(
                    id,
                    Cached {
                        revision,
                        texture: texture.clone(),
                    },
                )
            });
            Some(texture)
        }
    }
}

fn inset_ui(ui: &mut Ui, app: &mut App, texture: &egui::TextureHandle, size: Vec2) {
    let (rect, response) = ui.allocate_exact_size(size, Sense::click());
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Image, true, LABEL));
    let scene = app.editor.scene();
    let [lx, ly, _] = scene.grid.size_m;
    let to_screen = |p: [f64; 2]| {
        Pos2::new(
            rect.min.x + (p[0] / lx) as f32 * rect.width(),
            rect.max.y - (p[1] / ly) as f32 * rect.height(),
        )
    };
    let painter = ui.painter_at(rect.expand(2.0));
    painter.image(
        texture.id(),
        rect,
        Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
        Color32::WHITE,
    );
    let selected = app.editor.selected();
    let curves = map_curves(scene);
    let halo = Stroke::new(4.0, Color32::from_rgba_unmultiplied(255, 255, 255, 200));
    for c in curves.iter().filter(|c| Some(c.uid) != selected) {
        let line: Vec<Pos2> = c.points.iter().map(|&p| to_screen(p)).collect();
        let [r, g, b] = c.color;
        let width = if c.kind == CurveKind::Key { 1.5 } else { 2.0 };
        painter.add(egui::Shape::line(line.clone(), halo));
        painter.add(egui::Shape::line(
            line,
            Stroke::new(width, darker(Color32::from_rgb(r, g, b))),
        ));
    }
    for c in curves.iter().filter(|c| Some(c.uid) == selected) {
        let line: Vec<Pos2> = c.points.iter().map(|&p| to_screen(p)).collect();
        painter.add(egui::Shape::line(
            line.clone(),
            Stroke::new(5.0, Color32::WHITE),
        ));
        painter.extend(egui::Shape::dashed_line(
            &line,
            Stroke::new(2.5, Color32::from_rgb(0xe0, 0x50, 0x10)),
            6.0,
            3.0,
        ));
    }
    viewer_mark(&painter, rect, app.editor.camera.azimuth_deg);
    painter.text(
        rect.left_top() + Vec2::new(5.0, 3.0),
        egui::Align2::LEFT_TOP,
        "N",
        egui::FontId::proportional(12.0),
        Color32::from_rgb(0x20, 0x20, 0x20),
    );
    if response.clicked()
        && let Some(p) = response.interact_pointer_pos()
    {
        let at = [
            f64::from((p.x - rect.min.x) / rect.width()) * lx,
            f64::from((rect.max.y - p.y) / rect.height()) * ly,
        ];
        let margin = TAP_PT * lx / f64::from(rect.width());
        let uid = crate::editor::tools::event_at(scene, at, margin).map(|i| scene.events[i].uid);
        app.editor.select(uid);
    }
}

/// Where the view is seen from: a wedge on the inset's edge, pointing at the middle.
fn viewer_mark(painter: &egui::Painter, rect: Rect, azimuth_deg: f64) {
    let a = azimuth_deg.to_radians() as f32;
    // Compass bearing: north is up the screen, east to the right.
    let dir = Vec2::new(a.sin(), -a.cos());
    let c = rect.center();
    // Out to the edge of the rectangle along `dir`.
    let reach = (rect.width() / 2.0 / dir.x.abs().max(1e-6))
        .min(rect.height() / 2.0 / dir.y.abs().max(1e-6));
    let tip = c + dir * (reach - 12.0);
    let back = c + dir * (reach - 2.0);
    let side = Vec2::new(-dir.y, dir.x) * 6.0;
    painter.add(egui::Shape::convex_polygon(
        vec![tip, back + side, back - side],
        Color32::from_rgb(0x20, 0x40, 0x80),
        Stroke::new(1.0, Color32::WHITE),
    ));
}

/// A colour a quarter darker, so that a stroke shows over ground of its own colour.
fn darker(c: Color32) -> Color32 {
    let f = |v: u8| (f32::from(v) * 0.7) as u8;
    Color32::from_rgb(f(c.r()), f(c.g()), f(c.b()))
}
