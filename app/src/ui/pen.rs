//! The *Pen* page: how the pen's pressure is taken (its curve, with a preview line of a press
//! that rises and eases off; pressure from speed), and a strip to try the pen on, which shows
//! the pressure the app reads as it reads it.

use egui::{Color32, Pos2, RichText, Sense, Stroke, Ui, Vec2};
use geosketch_input::{Platform, PressureCurve, PressureFilter, PressureSettings};

use crate::shell::App;
use crate::ui::panels::big_button_ui;
use crate::ui::viewport::ink_width;

const INK: Color32 = Color32::from_rgb(0x1a, 0x2a, 0x6c);

/// The Pen page of the side panel.
pub fn pen_panel_ui(ui: &mut Ui, app: &mut App) {
    ui.heading("Pen");
    ui.label("Pressure curve");
    let mut pen = app.pen;
    ui.horizontal(|ui| {
        for curve in PressureCurve::ALL {
            let hover = match curve {
                PressureCurve::Soft => "A light touch goes far: for a firm pen or a light hand",
                PressureCurve::Linear => "The pressure as the pen measures it",
                PressureCurve::Firm => {
                    "Only a firm press gives much: for a soft pen or a heavy hand"
                }
            };
            if big_button_ui(ui, curve.name(), pen.curve == curve)
                .on_hover_text(hover)
                .clicked()
            {
                pen.curve = curve;
            }
        }
    });
    preview_ui(ui, &pen.pressure());
    ui.checkbox(&mut pen.from_speed, "Pressure from speed");
    ui.label(
        RichText::new(
            "Where the pen or mouse gives no pressure, a slow stroke presses harder than a fast \
             one.",
        )
        .weak(),
    );
    if pen != app.pen {
        app.set_pen(pen);
    }
    ui.separator();
    ui.label("Try the pen here");
    strip_ui(ui, app);
    ui.label(RichText::new(what_arrives(geosketch_platform::platform())).weak());
}

/// What carries a pen's pressure on `platform`.
fn what_arrives(platform: Platform) -> &'static str {
    match platform {
        Platform::X11 => {
            "On X11 a tablet's pen moves the mouse, and its pressure and tilt come with each \
             move from the tablet's axes."
        }
        Platform::Wayland => {
            "On Wayland pens arrive as the mouse, without pressure: it comes from speed when \
             that is on. (Under XWayland or X11 the tablet's pressure arrives.)"
        }
        Platform::MacOs => {
            "On macOS pens arrive as the mouse, without pressure: it comes from speed when that \
             is on."
        }
        Platform::Windows => "On Windows a pen's pressure comes with each of its touches.",
        Platform::Ios => "On iPad the Apple Pencil's pressure and tilt come with each touch.",
        Platform::Android => "On Android a stylus's pressure comes with each of its touches.",
        Platform::Web => {
            "In the browser a pen's pressure and tilt come with its pointer events (where the \
             browser and the device give them)."
        }
    }
}

/// The preview line: a press that rises and eases off, drawn through the curve, beside the
/// curve itself (the pen's pressure across, the model's up).
fn preview_ui(ui: &mut Ui, settings: &PressureSettings) {
    let width = ui.available_width().clamp(160.0, 320.0);
    let (rect, _) = ui.allocate_exact_size(Vec2::new(width, 56.0), Sense::hover());
    let painter = ui.painter_at(rect);
    let plot = egui::Rect::from_min_size(rect.min + Vec2::new(2.0, 4.0), Vec2::splat(48.0));
    painter.rect_stroke(
        plot,
        2.0,
        Stroke::new(1.0, Color32::from_gray(0xb0)),
        egui::StrokeKind::Inside,
    );
    let at = |x: f32, y: f32| {
        Pos2::new(
            plot.left() + x * plot.width(),
            plot.bottom() - y * plot.height(),
        )
    };
    painter.line_segment(
        [at(0.0, 0.0), at(1.0, 1.0)],
        Stroke::new(1.0, Color32::from_gray(0xd0)),
    );
    let curve: Vec<Pos2> = (0..=24)
        .map(|k| {
            let p = k as f32 / 24.0;
            at(p, settings.shape(p))
        })
        .collect();
    painter.add(egui::Shape::line(curve, Stroke::new(2.0, INK)));
    let line = egui::Rect::from_min_max(Pos2::new(plot.right() + 12.0, rect.top()), rect.max);
    let n = 48;
    let point = |k: usize| {
        let t = k as f32 / n as f32;
        let press = (std::f32::consts::PI * t).sin();
        let pos = Pos2::new(
            line.left() + 4.0 + t * (line.width() - 8.0),
            line.center().y + 8.0 * (2.0 * std::f32::consts::PI * t).sin(),
        );
        (pos, settings.shape(press))
    };
    for k in 1..=n {
        let ((a, _), (b, p)) = (point(k - 1), point(k));
        let w = ink_width(Some(p));
        painter.line_segment([a, b], Stroke::new(w, INK));
        painter.circle_filled(b, w / 2.0, INK);
    }
}

/// What the strip holds: the ink drawn on it and how its last sample was read.
#[derive(Clone, Default)]
struct Strip {
    /// Each stroke's points and the pressure each was drawn at.
    strokes: Vec<Vec<(Pos2, f32)>>,
    filter: Option<PressureFilter>,
    /// The last sample: where and when (seconds).
    last: Option<(Pos2, f64)>,
    /// What the last sample read: the device's pressure, if any, and the model's.
    read: Option<(Option<f32>, Option<f32>)>,
    /// The touch drawing on it, if a touch is.
    touch: Option<u64>,
}

/// The strip to try the pen on: a stroke drawn there shows as ink as wide as the pressure the
/// app reads, and the readout says where the pressure came from.
fn strip_ui(ui: &mut Ui, app: &App) {
    let id = egui::Id::unique("pen strip");
    let mut strip: Strip = ui.data(|d| d.get_temp(id)).unwrap_or_default();
    let width = ui.available_width().clamp(160.0, 320.0);
    let (rect, response) = ui.allocate_exact_size(Vec2::new(width, 96.0), Sense::drag());
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Canvas, true, "Pen test strip"));
    let (events, time) = ui.input(|i| (i.events.clone(), i.time));
    let settings = app.pen.pressure();
    let has_touch = events
        .iter()
        .any(|e| matches!(e, egui::Event::Touch { .. }));
    for event in &events {
        // A sample: where, the device's pressure, whether it starts or ends a stroke.
        let sample = match event {
            egui::Event::Touch {
                id: touch,
                phase,
                pos,
                force,
                ..
            } => {
                let starts = *phase == egui::TouchPhase::Start && rect.contains(*pos);
                if starts {
                    strip.touch = Some(touch.0);
                }
                if strip.touch != Some(touch.0) {
                    continue;
                }
                let ends = matches!(phase, egui::TouchPhase::End | egui::TouchPhase::Cancel);
                if ends {
                    strip.touch = None;
                }
                let force = force.filter(|f| f.is_finite() && *f > 0.0);
                Some((*pos, force, starts, ends))
            }
            // The mouse pointer (an X11 tablet's pen among them), unless egui made it from a
            // touch.
            egui::Event::PointerButton {
                pos,
                button: egui::PointerButton::Primary,
                pressed,
                ..
            } if !has_touch && strip.touch.is_none() => {
                let starts = *pressed && rect.contains(*pos);
                (starts || (!pressed && strip.last.is_some())).then_some((
                    *pos,
                    app.pen_now.pressure,
                    starts,
                    !pressed,
                ))
            }
            egui::Event::PointerMoved(pos)
                if !has_touch && strip.touch.is_none() && strip.last.is_some() =>
            {
                Some((*pos, app.pen_axes_at(*pos).pressure, false, false))
            }
            _ => None,
        };
        let Some((pos, raw, starts, ends)) = sample else {
            continue;
        };
        if starts {
            strip.filter = Some(PressureFilter::new(settings));
            strip.strokes.push(Vec::new());
            strip.last = None;
            // At most a few strokes are kept: the strip shows the latest.
            if strip.strokes.len() > 6 {
                strip.strokes.remove(0);
            }
        }
        let Some(filter) = strip.filter.as_mut() else {
            continue;
        };
        let speed = strip.last.map_or(0.0, |(p, t)| {
            f64::from(p.distance(pos)) / (time - t).max(1e-3)
        });
        let read = filter.filter(raw, speed);
        strip.read = Some((raw, read));
        if let Some(stroke) = strip.strokes.last_mut() {
            stroke.push((pos, read.unwrap_or(0.5)));
        }
        strip.last = (!ends).then_some((pos, time));
        if ends {
            strip.filter = None;
        }
    }
    let painter = ui.painter_at(rect);
    painter.rect(
        rect,
        4.0,
        Color32::from_gray(0xfa),
        Stroke::new(1.0, Color32::from_gray(0xb0)),
        egui::StrokeKind::Inside,
    );
    for stroke in &strip.strokes {
        for w in stroke.windows(2) {
            let width = ink_width(Some(w[1].1));
            painter.line_segment([w[0].0, w[1].0], Stroke::new(width, INK));
            painter.circle_filled(w[1].0, width / 2.0, INK);
        }
    }
    let readout = match strip.read {
        None => "Draw here to see the pressure the app reads.".to_string(),
        Some((Some(raw), Some(p))) => {
            format!("Pressure {p:.2}, from the pen's {raw:.2} through the curve")
        }
        Some((None, Some(p))) => {
            format!("This pointer gives no pressure: {p:.2}, from its speed")
        }
        Some((_, None)) => {
            "This pointer gives no pressure, and pressure from speed is off".to_string()
        }
    };
    ui.add(egui::Label::new(readout).wrap());
    if !strip.strokes.is_empty() && big_button_ui(ui, "Clear the strip", false).clicked() {
        strip = Strip::default();
    }
    if response.dragged() || strip.last.is_some() {
        ui.ctx().request_repaint();
    }
    ui.data_mut(|d| d.insert_temp(id, strip));
}
