//! The side panels: the tool rail, the parameter strip, the layers panel and the view panel.

use egui::{Color32, RichText, Ui, Vec2};
use geosketch_core::event::{
    AreaParams, Fault, HorizonRule, Layer, RiverParams, Sequence, SequenceTemplate,
};
use geosketch_core::fault::FaultSurface;
use geosketch_core::{Event, EventKind, EventUid, MaterialId, Scene};
use geosketch_input::{AreaMode, KindOverride, Tool};

use crate::camera::Preset;
use crate::editor::TimeMode;
use crate::shell::App;

/// The smallest side of anything a finger must hit, points (Apple and Material guidelines).
pub const TARGET_PT: f32 = 44.0;

/// A button at least [`TARGET_PT`] high.
pub fn big_button_ui(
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
pub fn tool_rail_ui(ui: &mut Ui, app: &mut App) {
    ui.vertical_centered_justified(|ui| {
        ui.spacing_mut().item_spacing.y = 6.0;
        let tool = app.editor.sketcher.context.tool;
        let mode = app.editor.sketcher.context.area_mode;
        let block: &[(&str, Tool, Option<AreaMode>)] = &[
            ("Auto", Tool::Auto, None),
            ("Layer", Tool::Layer, None),
            ("River", Tool::River, None),
            ("Deposit", Tool::Area, Some(AreaMode::Deposit)),
            ("Erode", Tool::Area, Some(AreaMode::Erode)),
            ("Sequence", Tool::Sequence, None),
            ("Fault", Tool::Fault, None),
            ("Navigate", Tool::Navigate, None),
        ];
        let on_section: &[(&str, Tool, Option<AreaMode>)] =
            &[("Auto", Tool::Auto, None), ("Fold", Tool::Fold, None)];
        let in_section = app.editor.section.is_some();
        let entries = if in_section { on_section } else { block };
        let annotating = app.editor.annotating().is_some();
        let guiding = app.editor.guiding().is_some();
        for &(label, t, m) in entries {
            let selected = !annotating && !guiding && tool == t && m.is_none_or(|m| m == mode);
            let r = big_button_ui(ui, RichText::new(label).size(15.0), selected)
                .on_hover_text(tool_help(t, m));
            if r.clicked() {
                app.editor.set_tool(t);
                if let Some(m) = m {
                    app.editor.sketcher.set_area_mode(m);
                }
            }
        }
        if in_section
            && big_button_ui(ui, RichText::new("Guide").size(15.0), guiding)
                .on_hover_text(
                    "Draw on a layer the way its pattern runs; a second stroke sets its top and bottom guides",
                )
                .clicked()
        {
            app.editor.set_guiding(true);
        }
        if big_button_ui(ui, RichText::new("Annotate").size(15.0), annotating)
            .on_hover_text("Draw arrows, lines and labels on the model")
            .clicked()
            && !annotating
        {
            app.editor
                .annotate(geosketch_core::annotation::AnnotationKind::Arrow);
        }
        ui.separator();
        if in_section {
            if big_button_ui(ui, RichText::new("Block").size(15.0), false)
                .on_hover_text("Back to the block in 3D")
                .clicked()
            {
                app.editor.back_to_block();
            }
        } else if big_button_ui(
            ui,
            RichText::new("Section").size(15.0),
            app.editor.drawing_section_line(),
        )
        .on_hover_text("Draw a line on the map to open the section along it")
        .clicked()
        {
            app.editor.draw_section_line();
        }
    });
}

fn tool_help(tool: Tool, mode: Option<AreaMode>) -> &'static str {
    match (tool, mode) {
        (Tool::Auto, _) => {
            "Infer from the stroke: tap = layer, line = river, loop = area, scribble = delete; on a section: line = boundary, steep line then arrow = fault, tap = sea level"
        }
        (Tool::Layer, _) => "Every stroke lays a layer over the whole block",
        (Tool::River, _) => "Every stroke cuts a river",
        (Tool::Area, Some(AreaMode::Erode)) => "A loop erodes a lake or basin",
        (Tool::Area, _) => "A loop deposits a delta or mound",
        (Tool::Sequence, _) => "Draw key curves; a tap makes the sequence",
        (Tool::Navigate, _) => "Every stroke orbits the view",
        (Tool::Fault, _) => "Draw the fault's profile on a side face, then its trace on top",
        (Tool::Fold, _) => "Draw over a boundary the shape it takes: the layers fold to it",
    }
}

/// The Guide tool's strip: what the last stroke did, and how to take it back.
fn guide_strip_ui(ui: &mut Ui, app: &mut App) {
    let last = app.editor.guiding().and_then(|g| g.last);
    let scene = app.editor.shared_scene();
    let name = |uid| {
        scene
            .index_of(uid)
            .map(|i| event_title(&scene.events[i]))
            .unwrap_or_default()
    };
    let text = match last {
        None => "Draw on a layer the way its pattern should run (bedding a glacier planed off, cross-bedding).".to_string(),
        Some((uid, false)) => format!(
            "{}: its pattern runs along the stroke. A second stroke on it sets top and bottom guides.",
            name(uid)
        ),
        Some((uid, true)) => format!(
            "{}: its pattern is spread between the two guides. Another stroke starts again.",
            name(uid)
        ),
    };
    ui.label(RichText::new(text).strong());
    if let Some((uid, _)) = last
        && scene.guide_of(uid).is_some()
        && big_button_ui(ui, "Remove guide", false).clicked()
    {
        app.editor.remove_guide(uid);
    }
    if big_button_ui(ui, "Done", false).clicked() {
        app.editor.set_guiding(false);
    }
}

/// A number in metres, as a wide slider.
fn metres_ui(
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

fn material_combo_ui(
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

/// A new river's fill: the channel's sand (by default), none (an open channel), or a material.
/// `channel` is what the channel fills with by default ([`crate::editor::tools::Sketcher::channel_fill`]).
fn river_fill_ui(
    ui: &mut Ui,
    scene: &Scene,
    p: &mut crate::editor::tools::ToolParams,
    channel: MaterialId,
) {
    let sand = scene
        .materials
        .get(channel.0 as usize)
        .map_or("sediment", |m| m.name.as_str());
    let auto = format!("{sand} (the channel's)");
    let name = match (
        p.fill.and_then(|m| scene.materials.get(m.0 as usize)),
        p.river_open,
    ) {
        (Some(m), _) => m.name.clone(),
        (None, false) => auto.clone(),
        (None, true) => "none (open channel)".to_string(),
    };
    // (fill, open)
    let mut choice = (p.fill, p.river_open);
    egui::ComboBox::from_label("Fill")
        .selected_text(name)
        .height(400.0)
        .show_ui(ui, |ui| {
            ui.selectable_value(&mut choice, (None, false), auto.as_str());
            ui.selectable_value(&mut choice, (None, true), "none (open channel)");
            for (k, m) in scene.materials.iter().enumerate() {
                let text = RichText::new(m.name.as_str())
                    .color(color32(m.color))
                    .strong();
                ui.selectable_value(&mut choice, (Some(MaterialId(k as u32)), false), text);
            }
        });
    (p.fill, p.river_open) = choice;
}

/// The parameter strip: the selected event's parameters, else those of new events.
pub fn parameter_strip_ui(ui: &mut Ui, app: &mut App) {
    ui.horizontal_wrapped(|ui| {
        ui.spacing_mut().slider_width = 120.0;
        if app.editor.annotating().is_some() {
            super::annotations::annotation_strip_ui(ui, app);
            return;
        }
        if app.editor.guiding().is_some() {
            guide_strip_ui(ui, app);
            return;
        }
        if let Some(uid) = app.editor.selected()
            && let Some(event) = app
                .editor
                .scene()
                .events
                .iter()
                .find(|e| e.uid == uid)
                .cloned()
        {
            ui.label(RichText::new(event_title(&event)).strong());
            selected_parameters_ui(ui, app, &event);
            if let Some(g) = app.editor.scene().guide_of(uid) {
                let what = if g.is_pair() {
                    "Remove top and bottom guides"
                } else {
                    "Remove pattern guide"
                };
                if big_button_ui(ui, what, false)
                    .on_hover_text("The pattern follows the layer's base again")
                    .clicked()
                {
                    app.editor.remove_guide(uid);
                }
            }
            if big_button_ui(ui, "Delete event", false).clicked() {
                app.editor.delete(uid);
            }
            if big_button_ui(ui, "Done", false).clicked() {
                app.editor.select(None);
            }
            return;
        }
        let scene = app.editor.shared_scene();
        let keys = app.editor.sketcher.sequence_keys();
        let waiting = app.editor.sketcher.context.fault_profile.is_some();
        let in_section = app.editor.section.is_some();
        let channel = app.editor.sketcher.channel_fill(&scene);
        let p = &mut app.editor.sketcher.params;
        match (
            app.editor.sketcher.context.tool,
            app.editor.sketcher.context.area_mode,
        ) {
            (Tool::Fold, _) => {
                ui.label(
                    RichText::new("Draw over a boundary the shape it takes: the layers fold to it.")
                        .strong(),
                );
            }
            (Tool::Auto, _) if in_section => {
                ui.label(
                    RichText::new(
                        "Draw each boundary across the section, bottom to top. A steep line, then a short arrow, makes a fault; a tap sets the sea level.",
                    )
                    .strong(),
                );
                material_combo_ui(ui, "Material", &scene, &mut p.material, "next in turn");
            }
            (Tool::Layer, _) => {
                metres_ui(ui, "Thickness", &mut p.layer_thickness_m, 1.0..=200.0);
                material_combo_ui(ui, "Material", &scene, &mut p.material, "next in turn");
            }
            (Tool::River, _) => {
                metres_ui(ui, "Width", &mut p.river_width_m, 5.0..=400.0);
                metres_ui(ui, "Depth", &mut p.river_depth_m, 1.0..=100.0);
                river_fill_ui(ui, &scene, p, channel);
            }
            (Tool::Area, mode) => {
                let label = if mode == AreaMode::Deposit {
                    "Height"
                } else {
                    "Depth"
                };
                metres_ui(ui, label, &mut p.area_height_m, 1.0..=200.0);
                if mode == AreaMode::Deposit {
                    material_combo_ui(ui, "Material", &scene, &mut p.material, "next in turn");
                } else {
                    material_combo_ui(ui, "Fill", &scene, &mut p.fill, "none (open)");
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
                metres_ui(ui, "Width", &mut p.river_width_m, 5.0..=400.0);
                metres_ui(ui, "Depth", &mut p.river_depth_m, 1.0..=100.0);
            }
            (Tool::Auto, _) => {
                metres_ui(ui, "Layer thickness", &mut p.layer_thickness_m, 1.0..=200.0);
                metres_ui(ui, "River width", &mut p.river_width_m, 5.0..=400.0);
                metres_ui(ui, "River depth", &mut p.river_depth_m, 1.0..=100.0);
                metres_ui(ui, "Area height", &mut p.area_height_m, 1.0..=200.0);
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

fn selected_parameters_ui(ui: &mut Ui, app: &mut App, event: &Event) {
    let scene = app.editor.shared_scene();
    let mut kind = event.kind.clone();
    let label = match &mut kind {
        EventKind::Layer(l) => layer_parameters_ui(ui, &scene, l),
        EventKind::River(r) => river_parameters_ui(ui, &mut r.params, Some(&scene)),
        EventKind::Area(a) => area_parameters_ui(ui, &scene, &mut a.params),
        EventKind::Sequence(s) => sequence_parameters_ui(ui, s),
        EventKind::Sea(s) => {
            let top = scene.grid.size_m[2];
            metres_ui(ui, "Sea level", &mut s.level_m, 0.0..=top)
                .changed()
                .then_some("sea level")
        }
        EventKind::Fault(f) => fault_parameters_ui(ui, &scene, f),
        EventKind::Fold(_) => None,
        EventKind::Terrain(t) => terrain_parameters_ui(ui, &scene, t),
        EventKind::Horizon(h) => {
            ui.label(format!("rule: {}", h.rule.name()));
            match h.rule {
                HorizonRule::Erode => None,
                HorizonRule::Deposit | HorizonRule::Both => {
                    let mut m = h.material;
                    let changed = material_combo_ui(ui, "Material", &scene, &mut m, "first");
                    h.material = Some(m.unwrap_or(MaterialId(0)));
                    changed.then_some("material")
                }
            }
        }
    };
    if let Some(label) = label {
        // Named by what does not change while a slider is dragged (a fault's kind does), so
        // that one drag stays one undo step.
        let what = event
            .name
            .clone()
            .unwrap_or_else(|| format!("{} {}", event.kind.name(), event.uid.0));
        let label = format!("{label} of {what}");
        app.editor.edit_event(event.uid, &label, |k| *k = kind);
    }
    let drawn = !matches!(
        event.kind,
        EventKind::Layer(_) | EventKind::Sea(_) | EventKind::Terrain(_)
    );
    if drawn {
        ui.label(RichText::new("Draw over part of its curve to redraw that part.").weak());
    }
}

/// A terrain's floor elevation (the datum) and material; returns what changed, if anything.
fn terrain_parameters_ui(
    ui: &mut Ui,
    scene: &Scene,
    t: &mut geosketch_core::event::Terrain,
) -> Option<&'static str> {
    let mut label = None;
    let [lo, hi] = t.elevations.range().unwrap_or([0.0, 0.0]);
    ui.label(format!(
        "{}: {} x {} cells of {:.0} m, elevations {lo:.0} to {hi:.0} m",
        t.dem, t.elevations.ncols, t.elevations.nrows, t.elevations.cell[0]
    ));
    let relief = (hi - lo).max(1.0);
    if metres_ui(
        ui,
        "Floor elevation",
        &mut t.datum_m,
        lo - 2.0 * relief..=lo,
    )
    .changed()
    {
        label = Some("floor elevation");
    }
    let mut m = Some(t.material);
    if material_combo_ui(ui, "Material", scene, &mut m, "first") {
        t.material = m.unwrap_or(MaterialId(0));
        label = Some("material");
    }
    label
}

/// A constant layer's thickness and material; returns what changed, if anything.
fn layer_parameters_ui(ui: &mut Ui, scene: &Scene, l: &mut Layer) -> Option<&'static str> {
    let mut label = None;
    if metres_ui(ui, "Thickness", &mut l.thickness_m, 0.5..=200.0).changed() {
        label = Some("thickness");
    }
    let mut m = Some(l.material);
    if material_combo_ui(ui, "Material", scene, &mut m, "first") {
        l.material = m.unwrap_or(MaterialId(0));
        label = Some("material");
    }
    label
}

/// A river's width and depth, and (given the scene's materials) its fill.
fn river_parameters_ui(
    ui: &mut Ui,
    p: &mut RiverParams,
    fill_from: Option<&Scene>,
) -> Option<&'static str> {
    let mut label = None;
    if metres_ui(ui, "Width", &mut p.width_m, 1.0..=400.0).changed() {
        label = Some("width");
    }
    if metres_ui(ui, "Depth", &mut p.depth_m, 0.5..=100.0).changed() {
        label = Some("depth");
    }
    if let Some(scene) = fill_from
        && material_combo_ui(ui, "Fill", scene, &mut p.fill, "none")
    {
        label = Some("fill");
    }
    label
}

/// An area's height (below 0 it erodes) and its material or fill.
fn area_parameters_ui(ui: &mut Ui, scene: &Scene, p: &mut AreaParams) -> Option<&'static str> {
    let mut label = None;
    let mut h = p.height_m;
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
        p.height_m = h;
        label = Some("height");
    }
    let (what, target) = if p.height_m >= 0.0 {
        ("Material", &mut p.material)
    } else {
        ("Fill", &mut p.fill)
    };
    if material_combo_ui(ui, what, scene, target, "none") {
        label = Some("material");
    }
    label
}

/// A sequence's steps between keys, and a river sequence's width and depth.
fn sequence_parameters_ui(ui: &mut Ui, s: &mut Sequence) -> Option<&'static str> {
    let mut label = ui
        .add(
            egui::Slider::new(&mut s.steps, 0..=20)
                .text("steps between keys")
                .clamping(egui::SliderClamping::Edits),
        )
        .changed()
        .then_some("steps");
    if let SequenceTemplate::River(p) = &mut s.template
        && let Some(l) = river_parameters_ui(ui, p, None)
    {
        label = Some(l);
    }
    if ramp_ui(ui, &mut s.ramp) {
        label = Some("colours");
    }
    label
}

/// The most colours a sequence's ramp is given here.
const RAMP_STOPS: usize = 6;

/// A sequence's colour ramp, the steps graded from the first colour to the last (grain size:
/// coarse sand to fine mud by default), each colour a swatch that opens a picker; a colour
/// more or fewer. True when it changed.
fn ramp_ui(ui: &mut Ui, ramp: &mut Vec<geosketch_core::Rgb>) -> bool {
    let mut changed = false;
    let mut graded = !ramp.is_empty();
    if ui
        .checkbox(&mut graded, "Graded colours")
        .on_hover_text("The steps' colours run from the first to the last, as grain size fines")
        .changed()
    {
        *ramp = if graded {
            vec![
                geosketch_core::Rgb([0xe8, 0xd0, 0x8a]),
                geosketch_core::Rgb([0x8a, 0x7a, 0x62]),
            ]
        } else {
            Vec::new()
        };
        changed = true;
    }
    if ramp.is_empty() {
        return changed;
    }
    // Swatches a fingertip wide.
    ui.spacing_mut().interact_size = Vec2::new(36.0, 28.0);
    for (k, c) in ramp.iter_mut().enumerate() {
        let mut rgb = c.0;
        let r = egui::color_picker::color_edit_button_srgb(ui, &mut rgb);
        r.widget_info(|| {
            egui::WidgetInfo::labeled(egui::Role::Button, true, format!("Ramp colour {}", k + 1))
        });
        if r.changed() {
            *c = geosketch_core::Rgb(rgb);
            changed = true;
        }
    }
    if ramp.len() < RAMP_STOPS
        && big_button_ui(ui, "+", false)
            .on_hover_text("A colour more")
            .clicked()
    {
        let last = ramp[ramp.len() - 1];
        ramp.push(last);
        changed = true;
    }
    if ramp.len() > 2
        && big_button_ui(ui, "-", false)
            .on_hover_text("The last colour less")
            .clicked()
    {
        ramp.pop();
        changed = true;
    }
    changed
}

/// A fault's slip, on one slider along its direction (down the dip when there is none):
/// positive is the sketched sense, negative the opposite; dragging it plays the fault.
fn fault_parameters_ui(ui: &mut Ui, scene: &Scene, f: &mut Fault) -> Option<&'static str> {
    let mut label = None;
    let length = f.slip_m[0].hypot(f.slip_m[1]);
    let dir = if length > 1e-9 {
        [f.slip_m[0] / length, f.slip_m[1] / length]
    } else {
        FaultSurface::new(f).dip_direction()
    };
    let reach = 0.3 * scene.grid.size_m[0].max(scene.grid.size_m[1]);
    // The pad first: what follows it changes width as the slip changes.
    if slip_pad_ui(ui, f, reach) {
        label = Some("slip");
    }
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
    label
}

/// A fault's slip in map view, as an arrow dragged on a pad (north up, the trace drawn
/// across it): along the trace it is strike-slip, across it dip-slip, between them oblique.
/// `reach` is the longest slip, metres, at the pad's edge. True when the slip changed.
fn slip_pad_ui(ui: &mut Ui, f: &mut Fault, reach: f64) -> bool {
    let side = 84.0;
    let (rect, response) = ui.allocate_exact_size(Vec2::splat(side), egui::Sense::drag());
    response
        .widget_info(|| egui::WidgetInfo::labeled(egui::Role::Slider, true, "Slip in map view"));
    let centre = rect.center();
    let scale = (side / 2.0 - 8.0) / reach.max(1e-6) as f32;
    // Map x east, y north: the screen's y runs down.
    let to_screen = |v: [f64; 2]| centre + Vec2::new(v[0] as f32, -(v[1] as f32)) * scale;
    let mut changed = false;
    if let Some(p) = response.interact_pointer_pos()
        && (response.dragged() || response.clicked())
    {
        let d = (p - centre) / scale;
        let v = [f64::from(d.x), -f64::from(d.y)];
        let length = v[0].hypot(v[1]);
        let v = if length > reach {
            [v[0] * reach / length, v[1] * reach / length]
        } else {
            v
        };
        if v != f.slip_m {
            f.slip_m = v;
            changed = true;
        }
    }
    let painter = ui.painter_at(rect);
    painter.rect(
        rect,
        4.0,
        Color32::from_gray(0xf6),
        egui::Stroke::new(1.0, Color32::from_gray(0xb0)),
        egui::StrokeKind::Inside,
    );
    // The trace's direction through the middle, for reference.
    if let (Some(a), Some(b)) = (f.trace.points.first(), f.trace.points.last()) {
        let d = [b.x - a.x, b.y - a.y];
        let n = d[0].hypot(d[1]);
        if n > 1e-9 {
            let u = [d[0] / n * reach, d[1] / n * reach];
            painter.line_segment(
                [to_screen([-u[0], -u[1]]), to_screen(u)],
                egui::Stroke::new(2.0, Color32::from_rgb(0xc0, 0x30, 0x20)),
            );
        }
    }
    let tip = to_screen(f.slip_m);
    painter.arrow(
        centre,
        tip - centre,
        egui::Stroke::new(2.5, Color32::from_rgb(0x20, 0x40, 0x80)),
    );
    painter.text(
        rect.center_top() + Vec2::new(0.0, 2.0),
        egui::Align2::CENTER_TOP,
        "N",
        egui::FontId::proportional(11.0),
        Color32::from_gray(0x70),
    );
    ui.label(
        RichText::new("Drag the arrow: along the red trace strike-slip, across it dip-slip").weak(),
    );
    changed
}

/// The layers panel: every event, youngest at the top.
pub fn layers_panel_ui(ui: &mut Ui, app: &mut App) {
    super::interpretations::interpretations_ui(ui, app);
    ui.separator();
    let scene = app.editor.shared_scene();
    let n = scene.events.len();
    ui.label(RichText::new("Youngest at the top; drag a row to change the order in time.").weak());
    if n == 0 {
        ui.label("No events yet: tap the block to lay a layer.");
        return;
    }
    let renaming_id = egui::Id::unique("renaming");
    let mut rows = Rows {
        moved: None,
        renaming: ui.data(|d| d.get_temp::<(EventUid, String)>(renaming_id)),
        renamed: false,
    };
    egui::ScrollArea::vertical()
        .auto_shrink([false, false])
        .show(ui, |ui| {
            for index in (0..n).rev() {
                let selected = app.editor.selected() == Some(scene.events[index].uid);
                let frame = egui::Frame::group(ui.style()).fill(if selected {
                    ui.visuals().selection.bg_fill.gamma_multiply(0.35)
                } else {
                    ui.visuals().faint_bg_color
                });
                let (_, dropped) = ui.dnd_drop_zone::<usize, _>(frame, |ui| {
                    ui.set_width(ui.available_width());
                    layer_row_ui(ui, app, &scene, index, &mut rows);
                });
                if let Some(from) = dropped {
                    rows.moved = Some((*from, index));
                }
            }
        });
    if rows.renamed {
        rows.renaming = None;
    }
    ui.data_mut(|d| match rows.renaming {
        Some(r) => {
            d.insert_temp(renaming_id, r);
        }
        None => d.remove::<(EventUid, String)>(renaming_id),
    });
    if let Some((from, to)) = rows.moved {
        app.editor.reorder(from, to);
    }
}

/// What the rows of the layers panel decided this frame.
struct Rows {
    /// An event to move in time order: from, to.
    moved: Option<(usize, usize)>,
    /// The event being renamed, with the name typed so far.
    renaming: Option<(EventUid, String)>,
    /// The renaming was confirmed.
    renamed: bool,
}

/// One row: the title line, and for the selected event its actions and how it looks.
fn layer_row_ui(ui: &mut Ui, app: &mut App, scene: &Scene, index: usize, rows: &mut Rows) {
    let event = &scene.events[index];
    let uid = event.uid;
    let selected = app.editor.selected() == Some(uid);
    title_line_ui(ui, app, scene, index);
    if selected {
        row_actions_ui(ui, app, scene, index, rows);
    }
    if let Some((r_uid, text)) = &mut rows.renaming
        && *r_uid == uid
    {
        ui.horizontal(|ui| {
            let edit = ui.add(
                egui::TextEdit::singleline(text)
                    .hint_text("name")
                    .desired_width(160.0),
            );
            let enter = edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            if big_button_ui(ui, "OK", false).clicked() || enter {
                app.editor.rename(uid, text);
                rows.renamed = true;
            }
        });
    }
    if selected && let Some(m) = event.kind.material_shown() {
        layer_look_ui(ui, app, scene, uid, m);
    }
}

/// The row's title line: the material's swatch, the title (tap: select; drag: move in time)
/// with what the event is made of, and the show or hide button.
fn title_line_ui(ui: &mut Ui, app: &mut App, scene: &Scene, index: usize) {
    let event = &scene.events[index];
    let uid = event.uid;
    let selected = app.editor.selected() == Some(uid);
    ui.horizontal(|ui| {
        let material = event
            .kind
            .material_shown()
            .and_then(|m| scene.materials.get(m.0 as usize));
        let swatch = material.map_or(Color32::from_rgb(0x3d, 0x7f, 0xd9), |m| color32(m.color));
        let (r, painter) = ui.allocate_painter(Vec2::new(22.0, TARGET_PT), egui::Sense::hover());
        painter.rect_filled(r.rect.shrink2(Vec2::new(2.0, 6.0)), 3.0, swatch);
        let width = (ui.available_width() - 70.0).max(80.0);
        let (rect, title) =
            ui.allocate_exact_size(Vec2::new(width, TARGET_PT), egui::Sense::click_and_drag());
        let name = event_title(event);
        title.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Button, true, &name));
        if title.drag_started() {
            title.dnd_set_drag_payload(index);
        }
        let painter = ui.painter();
        painter.text(
            rect.left_top() + Vec2::new(4.0, 4.0),
            egui::Align2::LEFT_TOP,
            &name,
            egui::FontId::proportional(15.0),
            ui.visuals().text_color(),
        );
        painter.text(
            rect.left_bottom() + Vec2::new(4.0, -4.0),
            egui::Align2::LEFT_BOTTOM,
            event_detail(scene, event),
            egui::FontId::proportional(12.0),
            ui.visuals().weak_text_color(),
        );
        if title.clicked() {
            app.editor.select(if selected { None } else { Some(uid) });
        }
        let mut visible = app.editor.doc().layer_view().visible(uid);
        if big_button_ui(ui, if visible { "Hide" } else { "Show" }, !visible).clicked() {
            visible = !visible;
            app.editor.edit_layer_view(|v| v.set_visible(uid, visible));
        }
    });
}

/// The second line of a row: what the event's layer is made of, or what the event is.
fn event_detail(scene: &Scene, event: &Event) -> String {
    let material = event
        .kind
        .material_shown()
        .and_then(|m| scene.materials.get(m.0 as usize));
    match material {
        Some(m) => match &m.group {
            Some(g) => format!("{} · {} · group {g}", m.name, m.lithology.name()),
            None => format!("{} · {}", m.name, m.lithology.name()),
        },
        None => match &event.kind {
            EventKind::River(_) => "river · open channel".to_string(),
            EventKind::Sea(s) => format!("sea level at {:.0} m", s.level_m),
            EventKind::Fault(f) => {
                let sum = FaultSurface::new(f).summary();
                format!("dip {:.0} deg · throw {:+.0} m", sum.dip_deg, sum.throw_m)
            }
            other => format!("{} · open", other.description()),
        },
    }
}

/// The selected row's actions: earlier, later, rename, delete.
fn row_actions_ui(ui: &mut Ui, app: &mut App, scene: &Scene, index: usize, rows: &mut Rows) {
    let event = &scene.events[index];
    let n = scene.events.len();
    ui.horizontal_wrapped(|ui| {
        if big_button_ui(ui, "Earlier", false).clicked() && index > 0 {
            rows.moved = Some((index, index - 1));
        }
        if big_button_ui(ui, "Later", false).clicked() && index + 1 < n {
            rows.moved = Some((index, index + 1));
        }
        if big_button_ui(ui, "Rename", false).clicked() {
            rows.renaming = Some((event.uid, event.name.clone().unwrap_or_default()));
        }
        if big_button_ui(ui, "Delete", false).clicked() {
            app.editor.delete(event.uid);
        }
    });
}

/// How the selected event's layer looks: its opacity in this view, and the group of its
/// material (no separator lines inside a group).
fn layer_look_ui(ui: &mut Ui, app: &mut App, scene: &Scene, uid: EventUid, m: MaterialId) {
    let Some(material) = scene.materials.get(m.0 as usize) else {
        return;
    };
    ui.horizontal(|ui| {
        let mut o = app
            .editor
            .doc()
            .layer_view()
            .opacity(uid)
            .unwrap_or(material.opacity);
        if ui
            .add(
                egui::Slider::new(&mut o, 0.0..=1.0)
                    .text("opacity")
                    .fixed_decimals(2)
                    .clamping(egui::SliderClamping::Edits),
            )
            .changed()
        {
            app.editor.edit_layer_view(|v| v.set_opacity(uid, o));
        }
    });
    ui.horizontal(|ui| {
        ui.label("Group");
        let mut g = material.group.clone().unwrap_or_default();
        let edit = ui.add(
            egui::TextEdit::singleline(&mut g)
                .hint_text("none: lines between layers")
                .desired_width(160.0),
        );
        if edit.lost_focus() {
            let g = g.trim();
            app.editor.edit_scene("group", |s| {
                s.materials[m.0 as usize].group = (!g.is_empty()).then(|| g.to_string());
            });
        }
    });
}

/// The section view: which section to open, its vertical exaggeration, and the way back.
fn section_panel_ui(ui: &mut Ui, app: &mut App) {
    use crate::section::SectionView;
    use geosketch_core::geometry::Face;
    let size = app.editor.scene().grid.size_m;
    ui.heading("Section");
    ui.horizontal_wrapped(|ui| {
        for (name, face) in [
            ("South face", Face::South),
            ("East face", Face::East),
            ("North face", Face::North),
            ("West face", Face::West),
        ] {
            let view = SectionView::face(face, size);
            let open =
                view.is_some_and(|v| app.editor.section.map(|s| s.section) == Some(v.section));
            if big_button_ui(ui, name, open).clicked()
                && let Some(v) = view
            {
                app.editor.open_section(v);
            }
        }
        if let Some(x) = app.editor.view.cut_x
            && big_button_ui(ui, "The x cut", false).clicked()
        {
            app.editor.open_section(SectionView::cut_x(x, size));
        }
        if let Some(y) = app.editor.view.cut_y
            && big_button_ui(ui, "The y cut", false).clicked()
        {
            app.editor.open_section(SectionView::cut_y(y, size));
        }
        if big_button_ui(ui, "Draw a line", app.editor.drawing_section_line())
            .on_hover_text("Draw a line on the map: the section along it opens")
            .clicked()
        {
            app.editor.draw_section_line();
        }
    });
    if let Some(view) = &mut app.editor.section {
        let range = crate::section::EXAGGERATION_RANGE;
        ui.add(
            egui::Slider::new(&mut view.exaggeration, range)
                .logarithmic(true)
                .text("vertical exaggeration")
                .max_decimals(1),
        );
        let [x0, y0] = view.section.from;
        let [x1, y1] = view.section.to;
        ui.label(RichText::new(format!("From ({x0:.0}, {y0:.0}) to ({x1:.0}, {y1:.0}) m")).weak());
    }
    if let Some(view) = app.editor.section {
        photos_panel_ui(ui, app, &view);
        if big_button_ui(ui, "Back to the block", false).clicked() {
            app.editor.back_to_block();
        }
    }
    ui.checkbox(
        &mut app.editor.view.photos_in_3d,
        "Show photos in the 3D view",
    );
}

/// The photos behind the open section: import one, and each one's extent and opacity.
fn photos_panel_ui(ui: &mut Ui, app: &mut App, view: &crate::section::SectionView) {
    if big_button_ui(ui, "Photo...", false)
        .on_hover_text("Import a photo of the outcrop (JPEG or PNG) to trace over")
        .clicked()
    {
        if crate::shell::FILES {
            app.file_dialog(crate::shell::FilePurpose::Photo);
        } else {
            app.browser_files = Some(crate::shell::BrowserFiles::Photo);
        }
    }
    let backdrops = app.editor.scene().backdrops.clone();
    for (k, b) in backdrops.iter().enumerate() {
        if !crate::backdrop::on_section(b, view) {
            continue;
        }
        ui.group(|ui| {
            ui.label(RichText::new(&b.name).strong());
            let mut opacity = b.opacity;
            let r = ui.add(egui::Slider::new(&mut opacity, 0.0..=1.0).text("opacity"));
            if r.changed() {
                app.editor
                    .edit_backdrop(k, "photo opacity", |b| b.opacity = opacity);
            }
            if r.drag_stopped() {
                app.editor.end_merge();
            }
            ui.label("Extent, metres along and up:");
            let mut rect = b.rect;
            let mut changed = false;
            ui.horizontal(|ui| {
                for (v, name) in rect.iter_mut().zip(["from s", "z", "to s", "z"]) {
                    let label = ui.label(name);
                    changed |= ui
                        .add(egui::DragValue::new(v).speed(1.0).max_decimals(0))
                        .labelled_by(label.id)
                        .changed();
                }
            });
            if changed && rect[0] < rect[2] && rect[1] < rect[3] {
                app.editor
                    .edit_backdrop(k, "place photo", |b| b.rect = rect);
            }
            if big_button_ui(ui, "Remove photo", false).clicked() {
                app.editor.remove_backdrop(k);
            }
        });
    }
}

/// The view panel: camera presets, cuts, exploded, staircase, time, presentation.
pub fn view_panel_ui(ui: &mut Ui, app: &mut App) {
    let [lx, ly, _] = app.editor.scene().grid.size_m;
    ui.heading("Camera");
    ui.horizontal_wrapped(|ui| {
        for (name, preset) in [
            ("Map", Preset::Map),
            ("Oblique", Preset::Oblique),
            ("South", Preset::South),
            ("East", Preset::East),
        ] {
            if big_button_ui(ui, name, false).clicked() {
                app.editor.set_preset(preset);
            }
        }
    });
    ui.separator();
    section_panel_ui(ui, app);
    ui.separator();
    ui.heading("Cuts");
    let mut cut_x = app.editor.view.cut_x.is_some();
    if ui.checkbox(&mut cut_x, "Cut away the east").changed() {
        app.editor.view.cut_x = cut_x.then_some(lx * 0.6);
    }
    if let Some(x) = &mut app.editor.view.cut_x {
        ui.add(
            egui::Slider::new(x, 0.0..=lx)
                .text("x")
                .suffix(" m")
                .max_decimals(0),
        );
    }
    let mut cut_y = app.editor.view.cut_y.is_some();
    if ui.checkbox(&mut cut_y, "Cut away the south").changed() {
        app.editor.view.cut_y = cut_y.then_some(ly * 0.4);
    }
    if let Some(y) = &mut app.editor.view.cut_y {
        ui.add(
            egui::Slider::new(y, 0.0..=ly)
                .text("y")
                .suffix(" m")
                .max_decimals(0),
        );
    }
    ui.label(RichText::new("Drag the round handles on the block to move a cut.").weak());
    look_panel_ui(ui, app);
    time_panel_ui(ui, app);
    presentation_panel_ui(ui, app);
}

/// *Export model*: the model as meshes for other 3D tools, cut and exploded as shown.
fn export_model_button_ui(ui: &mut Ui, app: &mut App) {
    let hover = if crate::shell::FILES {
        "The model for Blender, web viewers, ParaView or GOCAD: each layer a closed solid in its colour, cut and exploded as the view shows it"
    } else {
        "Download the model as glTF (.glb) for Blender and web viewers: each layer a closed solid in its colour, cut and exploded as the view shows it"
    };
    if ui.button("Export model").on_hover_text(hover).clicked() {
        if crate::shell::FILES {
            app.file_dialog(crate::shell::FilePurpose::ExportModel);
        } else {
            app.browser_files = Some(crate::shell::BrowserFiles::Model);
        }
    }
}

/// How the block looks: exploded, staircase, vertical exaggeration, patterns, height colours.
fn look_panel_ui(ui: &mut Ui, app: &mut App) {
    let lz = app.editor.scene().grid.size_m[2];
    ui.separator();
    ui.heading("Exploded and staircase");
    ui.add(
        egui::Slider::new(
            &mut app.editor.view.exploded_gap_m,
            0.0..=(lz / 3.0).max(10.0),
        )
        .text("gap")
        .suffix(" m")
        .max_decimals(0),
    );
    ui.horizontal(|ui| {
        ui.checkbox(&mut app.editor.view.staircase, "Staircase");
        ui.add_space(24.0);
        export_model_button_ui(ui, app);
    });
    ui.checkbox(&mut app.editor.view.map_inset, "Map of the strokes")
        .on_hover_text("The model from above with what was drawn on it; tap a stroke to select it");
    ui.add(
        egui::Slider::new(
            &mut app.editor.camera.exaggeration,
            crate::camera::EXAGGERATION_RANGE,
        )
        .text("vertical exaggeration")
        .suffix(" x")
        .max_decimals(1),
    )
    .on_hover_text("Heights drawn this many times taller, for thin layers in a wide block");
    ui.checkbox(&mut app.editor.view.patterns, "Rock patterns")
        .on_hover_text("Each lithology's FGDC pattern over its colour, on faces and sections");
    if app.editor.view.patterns {
        ui.checkbox(
            &mut app.editor.view.patterns_on_top,
            "Patterns on the top too",
        );
        ui.checkbox(
            &mut app.editor.view.patterns_turn,
            "Turn patterns with the bedding",
        )
        .on_hover_text("On dipping beds, joints square to the bedding; off, they stay vertical");
    }
}

/// The time slider and its playback.
fn time_panel_ui(ui: &mut Ui, app: &mut App) {
    ui.separator();
    ui.heading("Time");
    let n = app.editor.scene().events.len();
    let mut t = app.editor.view.time.unwrap_or(n);
    let slider = ui.add(egui::Slider::new(&mut t, 0..=n).text("events"));
    if slider.changed() {
        app.editor.view.time = (t < n).then_some(t);
        app.editor.view.playing = None;
    }
    ui.horizontal(|ui| {
        let playing = app.editor.view.playing.is_some();
        if big_button_ui(ui, if playing { "Pause" } else { "Play" }, playing).clicked() {
            if playing {
                app.editor.view.playing = None;
            } else {
                if app.editor.view.time.is_none_or(|t| t >= n) {
                    app.editor.view.time = Some(0);
                }
                app.editor.view.playing = Some(app.editor.now);
            }
        }
        if big_button_ui(
            ui,
            "Final layers",
            app.editor.view.time_mode == TimeMode::Final,
        )
        .on_hover_text("The layers of the first events as they are at the end")
        .clicked()
        {
            app.editor.view.time_mode = TimeMode::Final;
        }
        if big_button_ui(
            ui,
            "True state",
            app.editor.view.time_mode == TimeMode::State,
        )
        .on_hover_text("The model as it was right after the event")
        .clicked()
        {
            app.editor.view.time_mode = TimeMode::State;
        }
    });
}

/// The UI scale, how touches are taken, and the adapter.
fn presentation_panel_ui(ui: &mut Ui, app: &mut App) {
    ui.separator();
    ui.heading("Presentation");
    ui.horizontal_wrapped(|ui| {
        for (name, scale) in [("100%", 1.0), ("150%", 1.5), ("200%", 2.0)] {
            if big_button_ui(ui, name, (app.ui_scale - scale).abs() < 0.01).clicked() {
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
            if big_button_ui(ui, name, app.kind_override == choice).clicked() {
                app.kind_override = choice;
            }
        }
    });
    if let Some(adapter) = &app.frames.adapter() {
        ui.label(RichText::new(format!("Drawn on {adapter}")).small().weak());
    }
}
