//! The annotations over the view (arrows, curves, labels, at a constant width on the screen,
//! where the model does not hide them) and the *Annotate* tool's strip.

use egui::{Color32, Pos2, Rect, RichText, Stroke, Ui};
use geosketch_core::Rgb;
use geosketch_core::annotation::{Annotation, AnnotationKind, arrow_head};

use super::panels::big_button_ui;
use crate::render::overlay::{self, HALO_PT, HEAD_WIDTHS, LINE_PT, TEXT_PT};
use crate::shell::App;

/// The colours offered for annotations.
const PALETTE: [(&str, Rgb); 4] = [
    ("red", geosketch_core::annotation::DEFAULT_COLOR),
    ("black", Rgb([0x20, 0x20, 0x20])),
    ("blue", Rgb([0x1c, 0x4e, 0xb0])),
    ("white", Rgb([0xff, 0xff, 0xff])),
];

fn color32(c: Rgb) -> Color32 {
    Color32::from_rgb(c.0[0], c.0[1], c.0[2])
}

/// The halo of a colour, as the exports draw it.
fn halo(c: Rgb) -> Color32 {
    let (rgb, alpha) = overlay::halo(c);
    Color32::from_rgba_unmultiplied(rgb[0], rgb[1], rgb[2], (alpha * 255.0) as u8)
}

/// Draws the scene's annotations over the view.
pub fn draw_annotations(painter: &egui::Painter, app: &mut App, rect: Rect) {
    let view = &app.editor.view;
    if view.exploded_gap_m > 0.0 || view.staircase {
        // Their points are where the layers are unexploded.
        return;
    }
    let placed = app.editor.placed_annotations();
    let selected = app.editor.selected_annotation();
    let annotations = app.editor.scene().annotations.clone();
    let at: Vec<Vec<Option<Pos2>>> = placed
        .iter()
        .map(|points| {
            points
                .iter()
                .map(|p| p.map(|[x, y]| Pos2::new(rect.min.x + x as f32, rect.min.y + y as f32)))
                .collect()
        })
        .collect();
    // The lines first, so that every text box stands over every line.
    for (k, (a, at)) in annotations.iter().zip(&at).enumerate() {
        draw_lines(painter, a, at, selected == Some(k));
    }
    for (k, (a, at)) in annotations.iter().zip(&at).enumerate() {
        draw_text(painter, a, at, selected == Some(k));
    }
}

/// The colour of an annotation's halo: a highlight when it is selected.
fn under(a: &Annotation, selected: bool) -> Color32 {
    if selected {
        Color32::from_rgba_unmultiplied(255, 200, 0, 200)
    } else {
        halo(a.color)
    }
}

fn draw_lines(painter: &egui::Painter, a: &Annotation, at: &[Option<Pos2>], selected: bool) {
    let color = color32(a.color);
    let under = under(a, selected);
    let width = if selected { LINE_PT + 1.0 } else { LINE_PT };
    for run in at.split(Option::is_none).filter(|r| r.len() >= 2) {
        let line: Vec<Pos2> = run.iter().flatten().copied().collect();
        painter.add(egui::Shape::line(
            line.clone(),
            Stroke::new(width + 2.0 * HALO_PT, under),
        ));
        painter.add(egui::Shape::line(line, Stroke::new(width, color)));
    }
    let n = at.len();
    if a.kind == AnnotationKind::Arrow
        && n >= 2
        && let (Some(tip), Some(from)) = (at[n - 1], at[n - 2])
    {
        let corners = arrow_head(
            [f64::from(from.x), f64::from(from.y)],
            [f64::from(tip.x), f64::from(tip.y)],
            f64::from(HEAD_WIDTHS * width),
        );
        let points: Vec<Pos2> = corners
            .iter()
            .map(|[x, y]| Pos2::new(*x as f32, *y as f32))
            .collect();
        painter.add(egui::Shape::convex_polygon(
            points,
            color,
            Stroke::new(1.5, under),
        ));
    }
    if a.kind == AnnotationKind::Label
        && (n > 1 || a.text.trim().is_empty())
        && let Some(Some(dot)) = at.first()
    {
        painter.circle(*dot, width + 1.5, color, Stroke::new(1.5, under));
    }
}

fn draw_text(painter: &egui::Painter, a: &Annotation, at: &[Option<Pos2>], selected: bool) {
    let color = color32(a.color);
    let under = under(a, selected);
    let anchor = match a.kind {
        AnnotationKind::Arrow => at.first(),
        AnnotationKind::Curve | AnnotationKind::Label => at.last(),
    };
    if let Some(Some(p)) = anchor
        && !a.text.trim().is_empty()
    {
        let galley = painter.layout_no_wrap(
            a.text.trim().to_string(),
            egui::FontId::proportional(TEXT_PT),
            Color32::from_rgb(0x10, 0x10, 0x10),
        );
        let [x, y] = overlay::text_position(a, [p.x, p.y], galley.size().into(), 1.0);
        let pos = Pos2::new(x, y);
        let frame = Rect::from_min_size(pos, galley.size()).expand(4.0);
        painter.rect(
            frame,
            4.0,
            Color32::from_rgba_unmultiplied(255, 255, 255, 225),
            Stroke::new(
                if selected { 2.0 } else { 1.0 },
                if selected { under } else { color },
            ),
            egui::StrokeKind::Outside,
        );
        painter.galley(pos, galley, Color32::BLACK);
    }
}

/// The *Annotate* tool's strip: what a stroke draws, its colour, and the selected drawing's
/// text and deletion.
pub fn annotation_strip_ui(ui: &mut Ui, app: &mut App) {
    let Some(tool) = app.editor.annotating().cloned() else {
        return;
    };
    for (label, kind, help) in [
        (
            "Arrow",
            AnnotationKind::Arrow,
            "A stroke draws an arrow, its head where the pen lifts",
        ),
        (
            "Curve",
            AnnotationKind::Curve,
            "A stroke draws a line on the model",
        ),
        (
            "Label",
            AnnotationKind::Label,
            "A tap places a text; a stroke draws a leader from the thing labelled to the text",
        ),
    ] {
        if big_button_ui(ui, label, tool.kind == kind)
            .on_hover_text(help)
            .clicked()
        {
            app.editor.annotate(kind);
        }
    }
    ui.separator();
    for (name, c) in PALETTE {
        let (r, painter) = ui.allocate_painter(egui::vec2(32.0, 32.0), egui::Sense::click());
        let chosen = tool.color == c;
        painter.circle(
            r.rect.center(),
            12.0,
            color32(c),
            Stroke::new(if chosen { 3.0 } else { 1.0 }, Color32::DARK_GRAY),
        );
        if r.on_hover_text(format!("Draw in {name}")).clicked() {
            app.editor.set_annotation_color(c);
        }
    }
    ui.separator();
    let Some(k) = app.editor.selected_annotation() else {
        ui.label("Draw on the model; tap a drawing to select it.");
        return;
    };
    let Some(a) = app.editor.scene().annotations.get(k).cloned() else {
        return;
    };
    let title = ui.label(RichText::new(format!("{} {}", capital(a.kind.name()), k + 1)).strong());
    let mut text = a.text.clone();
    let edit = ui.add(
        egui::TextEdit::singleline(&mut text)
            .hint_text("Text")
            .desired_width(220.0),
    );
    let edit = edit.labelled_by(title.id);
    if app.editor.take_text_request() {
        // A new label asks for its text (on a tablet the on-screen keyboard opens).
        edit.request_focus();
    }
    if edit.changed() {
        app.editor.set_annotation_text(k, &text);
    }
    if edit.lost_focus() {
        app.editor.end_merge();
    }
    if big_button_ui(ui, "Delete", false).clicked() {
        app.editor.delete_annotation(k);
    }
    if big_button_ui(ui, "Done", false).clicked() {
        app.editor.select_annotation(None);
    }
}

fn capital(name: &str) -> String {
    let mut c = name.chars();
    c.next()
        .map(|f| f.to_uppercase().chain(c).collect())
        .unwrap_or_default()
}
