//! The side panels: the tool rail, the parameter strip, the layers panel and the view panel.

use egui::{Color32, RichText, Ui, Vec2};
use geosketch_core::event::SequenceTemplate;
use geosketch_core::fault::FaultSurface;
use geosketch_core::{Event, EventKind, EventUid, MaterialId, Scene};
use geosketch_input::{AreaMode, KindOverride, Tool};

use crate::camera::Preset;
use crate::state::{App, TimeMode};

/// The smallest side of anything a finger must hit, points (Apple and Material guidelines).
pub const TARGET_PT: f32 = 44.0;

/// A button at least [`TARGET_PT`] high.
pub fn big_button(
    ui: &mut Ui,
    text: impl Into<egui::WidgetText>,
    selected: bool,
) -> egui::Response {
    ui.add(
        egui::Button::new(text)
            .selected(selected)
            .min_size(Vec2::new(TARGET_PT, TARGET_PT)),
    )
}

fn color32(c: geosketch_core::Rgb) -> Color32 {
    Color32::from_rgb(c.0[0], c.0[1], c.0[2])
}

/// An event's title: its name, or its kind and number.
pub fn event_title(event: &Event) -> String {
    match &event.name {
        Some(n) => n.clone(),
        None => format!("{} {}", event.kind.description(), event.uid.0),
    }
}

/// The tool rail.
pub fn tool_rail(ui: &mut Ui, app: &mut App) {
    ui.vertical_centered_justified(|ui| {
        ui.spacing_mut().item_spacing.y = 6.0;
        let tool = app.sketcher.context.tool;
        let mode = app.sketcher.context.area_mode;
        let entries: [(&str, Tool, Option<AreaMode>); 8] = [
            ("Auto", Tool::Auto, None),
            ("Layer", Tool::Layer, None),
            ("River", Tool::River, None),
            ("Deposit", Tool::Area, Some(AreaMode::Deposit)),
            ("Erode", Tool::Area, Some(AreaMode::Erode)),
            ("Sequence", Tool::Sequence, None),
            ("Fault", Tool::Fault, None),
            ("Navigate", Tool::Navigate, None),
        ];
        for (label, t, m) in entries {
            let selected = tool == t && m.is_none_or(|m| m == mode);
            let r = big_button(ui, RichText::new(label).size(15.0), selected)
                .on_hover_text(tool_help(t, m));
            if r.clicked() {
                app.set_tool(t);
                if let Some(m) = m {
                    app.sketcher.set_area_mode(m);
                }
            }
        }
    });
}

fn tool_help(tool: Tool, mode: Option<AreaMode>) -> &'static str {
    match (tool, mode) {
        (Tool::Auto, _) => {
            "Infer from the stroke: tap = layer, line = river, loop = area, scribble = delete"
        }
        (Tool::Layer, _) => "Every stroke lays a layer over the whole block",
        (Tool::River, _) => "Every stroke cuts a river",
        (Tool::Area, Some(AreaMode::Erode)) => "A loop erodes a lake or basin",
        (Tool::Area, _) => "A loop deposits a delta or mound",
        (Tool::Sequence, _) => "Draw key curves; a tap makes the sequence",
        (Tool::Navigate, _) => "Every stroke orbits the view",
        (Tool::Fault, _) => "Draw the fault's profile on a side face, then its trace on top",
    }
}

/// A number in metres, as a wide slider.
fn metres(
    ui: &mut Ui,
    label: &str,
    value: &mut f64,
    range: std::ops::RangeInclusive<f64>,
) -> egui::Response {
    let name = ui.label(label);
    ui.add(
        egui::Slider::new(value, range)
            .suffix(" m")
            .max_decimals(1)
            .clamping(egui::SliderClamping::Never),
    )
    .labelled_by(name.id)
}

fn material_combo(
    ui: &mut Ui,
    label: &str,
    scene: &Scene,
    value: &mut Option<MaterialId>,
    none: &str,
) -> bool {
    let name = |m: Option<MaterialId>| match m.and_then(|m| scene.materials.get(m.0 as usize)) {
        Some(mat) => mat.name.clone(),
        None => none.to_string(),
    };
    let mut changed = false;
    egui::ComboBox::from_label(label)
        .selected_text(name(*value))
        .height(400.0)
        .show_ui(ui, |ui| {
            changed |= ui.selectable_value(value, None, none).changed();
            for (k, m) in scene.materials.iter().enumerate() {
                let id = Some(MaterialId(k as u32));
                let text = RichText::new(m.name.as_str())
                    .color(color32(m.color))
                    .strong();
                changed |= ui.selectable_value(value, id, text).changed();
            }
        });
    changed
}

/// The parameter strip: the selected event's parameters, else those of new events.
pub fn parameter_strip(ui: &mut Ui, app: &mut App) {
    ui.horizontal_wrapped(|ui| {
        ui.spacing_mut().slider_width = 120.0;
        if let Some(uid) = app.selected()
            && let Some(event) = app
                .doc
                .scene()
                .events
                .iter()
                .find(|e| e.uid == uid)
                .cloned()
        {
            ui.label(RichText::new(event_title(&event)).strong());
            selected_parameters(ui, app, &event);
            if big_button(ui, "Delete event", false).clicked() {
                app.delete(uid);
            }
            if big_button(ui, "Done", false).clicked() {
                app.select(None);
            }
            return;
        }
        let scene = app.doc.scene().clone();
        let keys = app.sketcher.sequence_keys();
        let waiting = app.sketcher.context.fault_profile.is_some();
        let p = &mut app.sketcher.params;
        match (app.sketcher.context.tool, app.sketcher.context.area_mode) {
            (Tool::Layer, _) => {
                metres(ui, "Thickness", &mut p.layer_thickness_m, 1.0..=200.0);
                material_combo(ui, "Material", &scene, &mut p.material, "next in turn");
            }
            (Tool::River, _) => {
                metres(ui, "Width", &mut p.river_width_m, 5.0..=400.0);
                metres(ui, "Depth", &mut p.river_depth_m, 1.0..=100.0);
                material_combo(ui, "Fill", &scene, &mut p.fill, "none (open channel)");
            }
            (Tool::Area, mode) => {
                let label = if mode == AreaMode::Deposit {
                    "Height"
                } else {
                    "Depth"
                };
                metres(ui, label, &mut p.area_height_m, 1.0..=200.0);
                if mode == AreaMode::Deposit {
                    material_combo(ui, "Material", &scene, &mut p.material, "next in turn");
                } else {
                    material_combo(ui, "Fill", &scene, &mut p.fill, "none (open)");
                }
            }
            (Tool::Sequence, _) => {
                ui.label(
                    RichText::new(format!(
                        "{keys} key curve{} drawn; tap to make the sequence.",
                        if keys == 1 { "" } else { "s" }
                    ))
                    .strong(),
                );
                ui.add(
                    egui::Slider::new(&mut p.sequence_steps, 0..=20)
                        .text("steps between keys")
                        .clamping(egui::SliderClamping::Edits),
                );
                metres(ui, "Width", &mut p.river_width_m, 5.0..=400.0);
                metres(ui, "Depth", &mut p.river_depth_m, 1.0..=100.0);
            }
            (Tool::Auto, _) => {
                metres(ui, "Layer thickness", &mut p.layer_thickness_m, 1.0..=200.0);
                metres(ui, "River width", &mut p.river_width_m, 5.0..=400.0);
                metres(ui, "River depth", &mut p.river_depth_m, 1.0..=100.0);
                metres(ui, "Area height", &mut p.area_height_m, 1.0..=200.0);
            }
            (Tool::Fault, _) => {
                ui.label(
                    RichText::new(if waiting {
                        "Now draw the fault's trace on the top."
                    } else {
                        "Draw the fault's profile on a side face, then its trace on the top."
                    })
                    .strong(),
                );
                let reach = 0.3 * scene.grid.size_m[0].max(scene.grid.size_m[1]);
                let name = ui.label("Slip (down the dip; negative: up)");
                ui.add(
                    egui::Slider::new(&mut p.fault_slip_m, -reach..=reach)
                        .suffix(" m")
                        .max_decimals(1)
                        .clamping(egui::SliderClamping::Edits),
                )
                .labelled_by(name.id);
                ui.checkbox(&mut p.fault_taper, "Dies out at the ends");
            }
            _ => {
                ui.label("Drag to orbit; two fingers pan and zoom; the wheel zooms.");
            }
        }
        ui.label(RichText::new("Pressure: 0.25x to 1.75x").weak());
    });
}

fn selected_parameters(ui: &mut Ui, app: &mut App, event: &Event) {
    let uid = event.uid;
    let scene = app.doc.scene().clone();
    let mut kind = event.kind.clone();
    let mut label = None;
    match &mut kind {
        EventKind::Layer(l) => {
            if metres(ui, "Thickness", &mut l.thickness_m, 0.5..=200.0).changed() {
                label = Some("thickness");
            }
            let mut m = Some(l.material);
            if material_combo(ui, "Material", &scene, &mut m, "first") {
                l.material = m.unwrap_or(MaterialId(0));
                label = Some("material");
            }
        }
        EventKind::River(r) => {
            if metres(ui, "Width", &mut r.params.width_m, 1.0..=400.0).changed() {
                label = Some("width");
            }
            if metres(ui, "Depth", &mut r.params.depth_m, 0.5..=100.0).changed() {
                label = Some("depth");
            }
            if material_combo(ui, "Fill", &scene, &mut r.params.fill, "none") {
                label = Some("fill");
            }
        }
        EventKind::Area(a) => {
            let mut h = a.params.height_m;
            if ui
                .add(
                    egui::Slider::new(&mut h, -200.0..=200.0)
                        .clamping(egui::SliderClamping::Edits)
                        .text("height (below 0 erodes)")
                        .suffix(" m")
                        .max_decimals(1),
                )
                .changed()
                && h != 0.0
            {
                a.params.height_m = h;
                label = Some("height");
            }
            let what = if a.params.height_m >= 0.0 {
                "Material"
            } else {
                "Fill"
            };
            let target = if a.params.height_m >= 0.0 {
                &mut a.params.material
            } else {
                &mut a.params.fill
            };
            if material_combo(ui, what, &scene, target, "none") {
                label = Some("material");
            }
        }
        EventKind::Sequence(s) => {
            if ui
                .add(
                    egui::Slider::new(&mut s.steps, 0..=20)
                        .text("steps between keys")
                        .clamping(egui::SliderClamping::Edits),
                )
                .changed()
            {
                label = Some("steps");
            }
            if let SequenceTemplate::River(p) = &mut s.template {
                if metres(ui, "Width", &mut p.width_m, 1.0..=400.0).changed() {
                    label = Some("width");
                }
                if metres(ui, "Depth", &mut p.depth_m, 0.5..=100.0).changed() {
                    label = Some("depth");
                }
            }
        }
        EventKind::Sea(s) => {
            let top = scene.grid.size_m[2];
            if metres(ui, "Sea level", &mut s.level_m, 0.0..=top).changed() {
                label = Some("sea level");
            }
        }
        EventKind::Fault(f) => {
            // One slider for the slip along its direction (down the dip when there is none):
            // positive is the sketched sense, negative the opposite; dragging it plays the
            // fault.
            let length = f.slip_m[0].hypot(f.slip_m[1]);
            let dir = if length > 1e-9 {
                [f.slip_m[0] / length, f.slip_m[1] / length]
            } else {
                FaultSurface::new(f).dip_direction()
            };
            let reach = 0.3 * scene.grid.size_m[0].max(scene.grid.size_m[1]);
            let mut amount = length;
            let name = ui.label("Slip");
            if ui
                .add(
                    egui::Slider::new(&mut amount, -reach..=reach)
                        .suffix(" m")
                        .max_decimals(1)
                        .clamping(egui::SliderClamping::Edits),
                )
                .labelled_by(name.id)
                .changed()
            {
                f.slip_m = [dir[0] * amount, dir[1] * amount];
                label = Some("slip");
            }
            if ui.checkbox(&mut f.taper, "Dies out at the ends").changed() {
                label = Some("taper");
            }
            let sum = FaultSurface::new(f).summary();
            ui.label(format!(
                "{}, dip {:.0} deg, throw {:+.1} m, heave {:.1} m",
                sum.kind.name(),
                sum.dip_deg,
                sum.throw_m,
                sum.heave_m
            ));
        }
    }
    if let Some(label) = label {
        let label = format!("{label} of {}", event_title(event));
        app.edit_event(uid, &label, |k| *k = kind);
    }
    ui.label(RichText::new("Draw over part of its curve to redraw that part.").weak());
}

/// The layers panel: every event, youngest at the top.
pub fn layers_panel(ui: &mut Ui, app: &mut App) {
    let scene = app.doc.scene().clone();
    let n = scene.events.len();
    ui.label(RichText::new("Youngest at the top; drag a row to change the order in time.").weak());
    if n == 0 {
        ui.label("No events yet: tap the block to lay a layer.");
        return;
    }
    let mut moved: Option<(usize, usize)> = None;
    let mut renamed = false;
    let mut renaming = ui.data(|d| d.get_temp::<(EventUid, String)>(egui::Id::unique("renaming")));
    egui::ScrollArea::vertical()
        .auto_shrink([false, false])
        .show(ui, |ui| {
            for index in (0..n).rev() {
                let event = &scene.events[index];
                let uid = event.uid;
                let selected = app.selected() == Some(uid);
                let frame = egui::Frame::group(ui.style()).fill(if selected {
                    ui.visuals().selection.bg_fill.gamma_multiply(0.35)
                } else {
                    ui.visuals().faint_bg_color
                });
                let (row, dropped) = ui.dnd_drop_zone::<usize, _>(frame, |ui| {
                    ui.set_width(ui.available_width());
                    ui.horizontal(|ui| {
                        let material = event
                            .kind
                            .material_shown()
                            .and_then(|m| scene.materials.get(m.0 as usize));
                        let swatch = material
                            .map_or(Color32::from_rgb(0x3d, 0x7f, 0xd9), |m| color32(m.color));
                        let detail = match material {
                            Some(m) => match &m.group {
                                Some(g) => {
                                    format!("{} · {} · group {g}", m.name, m.lithology.name())
                                }
                                None => format!("{} · {}", m.name, m.lithology.name()),
                            },
                            None => match &event.kind {
                                EventKind::River(_) => "river · open channel".to_string(),
                                EventKind::Sea(s) => format!("sea level at {:.0} m", s.level_m),
                                EventKind::Fault(f) => {
                                    let sum = FaultSurface::new(f).summary();
                                    format!(
                                        "dip {:.0} deg · throw {:+.0} m",
                                        sum.dip_deg, sum.throw_m
                                    )
                                }
                                other => format!("{} · open", other.description()),
                            },
                        };
                        // The title selects when tapped and carries the row when dragged.
                        let (r, painter) =
                            ui.allocate_painter(Vec2::new(22.0, TARGET_PT), egui::Sense::hover());
                        painter.rect_filled(r.rect.shrink2(Vec2::new(2.0, 6.0)), 3.0, swatch);
                        let width = (ui.available_width() - 70.0).max(80.0);
                        let (rect, title) = ui.allocate_exact_size(
                            Vec2::new(width, TARGET_PT),
                            egui::Sense::click_and_drag(),
                        );
                        let name = event_title(event);
                        title.widget_info(|| {
                            egui::WidgetInfo::labeled(egui::Role::Button, true, &name)
                        });
                        if title.drag_started() {
                            title.dnd_set_drag_payload(index);
                        }
                        let painter = ui.painter();
                        let color = ui.visuals().text_color();
                        painter.text(
                            rect.left_top() + Vec2::new(4.0, 4.0),
                            egui::Align2::LEFT_TOP,
                            &name,
                            egui::FontId::proportional(15.0),
                            color,
                        );
                        painter.text(
                            rect.left_bottom() + Vec2::new(4.0, -4.0),
                            egui::Align2::LEFT_BOTTOM,
                            &detail,
                            egui::FontId::proportional(12.0),
                            ui.visuals().weak_text_color(),
                        );
                        if title.clicked() {
                            app.select(if selected { None } else { Some(uid) });
                        }
                        let mut visible = app.doc.view.visible(uid);
                        if big_button(ui, if visible { "Hide" } else { "Show" }, !visible).clicked()
                        {
                            visible = !visible;
                            app.doc.view.set_visible(uid, visible);
                            app.doc.view_changed();
                        }
                    });
                    if selected {
                        ui.horizontal_wrapped(|ui| {
                            if big_button(ui, "Earlier", false).clicked() && index > 0 {
                                moved = Some((index, index - 1));
                            }
                            if big_button(ui, "Later", false).clicked() && index + 1 < n {
                                moved = Some((index, index + 1));
                            }
                            if big_button(ui, "Rename", false).clicked() {
                                renaming = Some((uid, event.name.clone().unwrap_or_default()));
                            }
                            if big_button(ui, "Delete", false).clicked() {
                                app.delete(uid);
                            }
                        });
                    }
                    if let Some((r_uid, text)) = &mut renaming
                        && *r_uid == uid
                    {
                        ui.horizontal(|ui| {
                            let edit = ui.add(
                                egui::TextEdit::singleline(text)
                                    .hint_text("name")
                                    .desired_width(160.0),
                            );
                            let enter =
                                edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                            if big_button(ui, "OK", false).clicked() || enter {
                                app.rename(uid, text);
                                renamed = true;
                            }
                        });
                    }
                    if selected && event.kind.material_shown().is_some() {
                        ui.horizontal(|ui| {
                            let material_opacity = event
                                .kind
                                .material_shown()
                                .and_then(|m| scene.materials.get(m.0 as usize))
                                .map_or(1.0, |m| m.opacity);
                            let mut o = app.doc.view.opacity(uid).unwrap_or(material_opacity);
                            if ui
                                .add(
                                    egui::Slider::new(&mut o, 0.0..=1.0)
                                        .text("opacity")
                                        .fixed_decimals(2)
                                        .clamping(egui::SliderClamping::Edits),
                                )
                                .changed()
                            {
                                app.doc.view.set_opacity(uid, o);
                                app.doc.view_changed();
                            }
                        });
                        if let Some(m) = event.kind.material_shown() {
                            ui.horizontal(|ui| {
                                ui.label("Group");
                                let mut g = scene.materials[m.0 as usize]
                                    .group
                                    .clone()
                                    .unwrap_or_default();
                                let edit = ui.add(
                                    egui::TextEdit::singleline(&mut g)
                                        .hint_text("none: lines between layers")
                                        .desired_width(160.0),
                                );
                                if edit.lost_focus() {
                                    let mut s = app.doc.scene().clone();
                                    let g = g.trim();
                                    s.materials[m.0 as usize].group =
                                        (!g.is_empty()).then(|| g.to_string());
                                    app.change("group", s);
                                }
                            });
                        }
                    }
                });
                if let Some(from) = dropped {
                    moved = Some((*from, index));
                }
                let _ = row;
            }
        });
    if renamed {
        renaming = None;
    }
    ui.data_mut(|d| match renaming {
        Some(r) => {
            d.insert_temp(egui::Id::unique("renaming"), r);
        }
        None => d.remove::<(EventUid, String)>(egui::Id::unique("renaming")),
    });
    if let Some((from, to)) = moved {
        app.reorder(from, to);
    }
}

/// The view panel: camera presets, cuts, exploded, staircase, time, presentation.
pub fn view_panel(ui: &mut Ui, app: &mut App) {
    let [lx, ly, lz] = app.doc.scene().grid.size_m;
    ui.heading("Camera");
    ui.horizontal_wrapped(|ui| {
        for (name, preset) in [
            ("Map", Preset::Map),
            ("Oblique", Preset::Oblique),
            ("South", Preset::South),
            ("East", Preset::East),
        ] {
            if big_button(ui, name, false).clicked() {
                app.set_preset(preset);
            }
        }
    });
    ui.separator();
    ui.heading("Cuts");
    let mut cut_x = app.view.cut_x.is_some();
    if ui.checkbox(&mut cut_x, "Cut away the east").changed() {
        app.view.cut_x = cut_x.then_some(lx * 0.6);
    }
    if let Some(x) = &mut app.view.cut_x {
        ui.add(
            egui::Slider::new(x, 0.0..=lx)
                .text("x")
                .suffix(" m")
                .max_decimals(0),
        );
    }
    let mut cut_y = app.view.cut_y.is_some();
    if ui.checkbox(&mut cut_y, "Cut away the south").changed() {
        app.view.cut_y = cut_y.then_some(ly * 0.4);
    }
    if let Some(y) = &mut app.view.cut_y {
        ui.add(
            egui::Slider::new(y, 0.0..=ly)
                .text("y")
                .suffix(" m")
                .max_decimals(0),
        );
    }
    ui.label(RichText::new("Drag the round handles on the block to move a cut.").weak());
    ui.separator();
    ui.heading("Exploded and staircase");
    ui.add(
        egui::Slider::new(&mut app.view.exploded_gap_m, 0.0..=(lz / 3.0).max(10.0))
            .text("gap")
            .suffix(" m")
            .max_decimals(0),
    );
    ui.checkbox(&mut app.view.staircase, "Staircase");
    ui.separator();
    ui.heading("Time");
    let n = app.doc.scene().events.len();
    let mut t = app.view.time.unwrap_or(n);
    let slider = ui.add(egui::Slider::new(&mut t, 0..=n).text("events"));
    if slider.changed() {
        app.view.time = (t < n).then_some(t);
        app.view.playing = None;
    }
    ui.horizontal(|ui| {
        let playing = app.view.playing.is_some();
        if big_button(ui, if playing { "Pause" } else { "Play" }, playing).clicked() {
            if playing {
                app.view.playing = None;
            } else {
                if app.view.time.is_none_or(|t| t >= n) {
                    app.view.time = Some(0);
                }
                app.view.playing = Some(app.now);
            }
        }
        if big_button(ui, "Final layers", app.view.time_mode == TimeMode::Final)
            .on_hover_text("The layers of the first events as they are at the end")
            .clicked()
        {
            app.view.time_mode = TimeMode::Final;
        }
        if big_button(ui, "True state", app.view.time_mode == TimeMode::State)
            .on_hover_text("The model as it was right after the event")
            .clicked()
        {
            app.view.time_mode = TimeMode::State;
        }
    });
    ui.separator();
    ui.heading("Presentation");
    ui.horizontal_wrapped(|ui| {
        for (name, scale) in [("100%", 1.0), ("150%", 1.5), ("200%", 2.0)] {
            if big_button(ui, name, (app.ui_scale - scale).abs() < 0.01).clicked() {
                app.ui_scale = scale;
            }
        }
    });
    ui.label("Touches are");
    ui.horizontal_wrapped(|ui| {
        for (name, choice) in [
            ("Auto", KindOverride::Auto),
            ("Pen", KindOverride::TouchIsPen),
            ("Finger", KindOverride::TouchIsFinger),
        ] {
            if big_button(ui, name, app.kind_override == choice).clicked() {
                app.kind_override = choice;
            }
        }
    });
    if let Some(adapter) = &app.adapter {
        ui.label(RichText::new(format!("Drawn on {adapter}")).small().weak());
    }
}
