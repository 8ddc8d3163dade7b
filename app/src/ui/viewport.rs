//! The 3D view: the rendered frame, pen, touch and mouse input turned into samples, the ink
//! under the pen, the cut handles and the inferred-operator choices.

use std::collections::VecDeque;
use std::sync::Arc;

use egui::{Color32, Pos2, Rect, Sense, Stroke, Ui, Vec2};
use geosketch_input::{KindOverride, Phase, PointerKind, RouterEvent, Sample};
use geosketch_platform::PenAxes;

use crate::shell::App;
use crate::ui::panels::big_button_ui;

/// The mouse's pointer id (touch ids are offset past it).
const MOUSE: u64 = 0;

/// Wheel zoom per point of scroll.
const WHEEL_ZOOM_PER_PT: f64 = 0.0025;

/// Ink width at full pressure, points.
const INK_WIDTH_PT: f32 = 5.0;

/// The width of ink drawn at `pressure` (`0..=1`; none: halfway), points.
pub(crate) fn ink_width(pressure: Option<f32>) -> f32 {
    INK_WIDTH_PT * (0.35 + 0.65 * pressure.unwrap_or(0.5).clamp(0.0, 1.0))
}

/// The backdrop photos decoded into textures, each by the bytes it was decoded from (the
/// bytes are shared with the scene, so a photo is decoded once however often it is drawn).
#[derive(Default)]
pub struct PhotoTextures(Vec<(Arc<[u8]>, Option<egui::TextureHandle>)>);

impl std::fmt::Debug for PhotoTextures {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PhotoTextures({} photos)", self.0.len())
    }
}

impl PhotoTextures {
    /// The texture of a photo (`None` when it does not decode), decoded on first use; photos
    /// the scene no longer holds are forgotten.
    fn get(
        &mut self,
        ctx: &egui::Context,
        bytes: &Arc<[u8]>,
        keep: &[Arc<[u8]>],
    ) -> Option<egui::TextureHandle> {
        self.0
            .retain(|(b, _)| keep.iter().any(|k| Arc::ptr_eq(k, b)));
        if let Some((_, t)) = self.0.iter().find(|(b, _)| Arc::ptr_eq(b, bytes)) {
            return t.clone();
        }
        let texture = crate::backdrop::decode(bytes).ok().map(|img| {
            let size = [img.width() as usize, img.height() as usize];
            let color = egui::ColorImage::from_rgba_unmultiplied(size, img.as_raw());
            ctx.load_texture("backdrop", color, egui::TextureOptions::LINEAR)
        });
        self.0.push((Arc::clone(bytes), texture.clone()));
        texture
    }
}

/// What the view remembers between frames.
#[derive(Clone, Debug, Default)]
struct Input {
    /// Pointers that went down in the view (they keep drawing outside it).
    captured: Vec<u64>,
    /// Touches currently down anywhere (the pointer events egui makes from them are skipped).
    touches: Vec<u64>,
    /// The mouse button that navigates (secondary: orbit, middle: pan) and its last position.
    mouse_nav: Option<(egui::PointerButton, Pos2)>,
    /// A cut handle being dragged.
    handle: Option<Handle>,
    /// Time of the last sample, milliseconds.
    last_t_ms: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Handle {
    X,
    Y,
    /// A corner of backdrop `.0`: the top right one when `.1`, else the bottom left.
    Photo(usize, bool),
}

fn touch_kind(app: &App, id: u64) -> PointerKind {
    match app.kind_override {
        KindOverride::TouchIsPen => PointerKind::Pen,
        KindOverride::TouchIsFinger => PointerKind::Touch,
        KindOverride::Auto => app
            .touch_kinds
            .get(&id)
            .copied()
            .unwrap_or(PointerKind::Touch),
    }
}

/// Draws the view and feeds it its input.
pub fn viewport_ui(ui: &mut Ui, app: &mut App) {
    let (rect, _response) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
    app.editor.viewport_pt = [
        f64::from(rect.width()).max(1.0),
        f64::from(rect.height()).max(1.0),
    ];
    app.view_rect = Some(rect);
    app.frames.pixels_per_point = ui.ctx().pixels_per_point();
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 0.0, Color32::from_rgb(0xee, 0xf0, 0xf3));
    match &app.frames.shown() {
        Some(shown) => {
            painter.image(
                shown.texture.id(),
                rect,
                Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
                Color32::WHITE,
            );
        }
        None => {
            let text = if app.frames.adapter().is_none() {
                "No GPU adapter was found, so the 3D view cannot be drawn.\nInstall a Vulkan, Metal or DirectX 12 driver (Mesa's software Vulkan will do)."
            } else {
                "Drawing the block..."
            };
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                text,
                egui::FontId::proportional(18.0),
                Color32::DARK_GRAY,
            );
        }
    }
    let id = ui.scope_id().with("view-input");
    let mut input: Input = ui.data(|d| d.get_temp(id)).unwrap_or_default();
    let mut handles = cut_handles_ui(ui, app, rect, &mut input);
    handles.extend(photos_ui(ui, app, rect, &mut input));
    feed_ui(ui, app, rect, &handles, &mut input);
    ui.data_mut(|d| d.insert_temp(id, input));
    section_overlay(&painter, app, rect);
    selected_curves_overlay(&painter, app, rect);
    super::annotations::draw_annotations(&painter, app, rect);
    draw_ink(&painter, app, rect);
    alternatives_ui(ui, app, rect);
    selection_note(&painter, app, rect);
    super::map::map_inset_ui(ui, app, rect);
}

/// The interpretation shown beside the open one: its image, drawn with the same camera, and
/// its name; it takes no pen (open it to edit it).
pub fn beside_ui(ui: &mut Ui, app: &mut App, rect: Rect) {
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 0.0, Color32::from_rgb(0xe6, 0xe8, 0xec));
    let Some(beside) = app.frames.beside() else {
        return;
    };
    match &beside.texture {
        Some(t) => {
            painter.image(
                t.id(),
                rect,
                Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
                Color32::WHITE,
            );
        }
        None => {
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "Drawing...",
                egui::FontId::proportional(18.0),
                Color32::DARK_GRAY,
            );
        }
    }
    painter.line_segment(
        [rect.left_top(), rect.left_bottom()],
        egui::Stroke::new(2.0, Color32::from_gray(0x90)),
    );
    let name = beside.name.clone();
    let open = app
        .editor
        .doc()
        .alternatives()
        .into_iter()
        .find(|a| a.open)
        .map(|a| a.name)
        .unwrap_or_default();
    painter.text(
        rect.left_top() + Vec2::new(12.0, 10.0),
        egui::Align2::LEFT_TOP,
        format!("{name} (view only)"),
        egui::FontId::proportional(16.0),
        Color32::from_rgb(0x20, 0x40, 0x80),
    );
    // The open one's name, at the top right of the view on the left.
    ui.painter().text(
        rect.left_top() + Vec2::new(-12.0, 10.0),
        egui::Align2::RIGHT_TOP,
        format!("{open} (open)"),
        egui::FontId::proportional(16.0),
        Color32::from_rgb(0x20, 0x40, 0x80),
    );
    let close = Rect::from_min_size(
        rect.right_top() + Vec2::new(-12.0 - 110.0, 8.0),
        Vec2::new(110.0, crate::ui::panels::TARGET_PT),
    );
    if ui.put(close, egui::Button::new("Close beside")).clicked() {
        app.editor.set_beside(None);
    }
}

fn selection_note(painter: &egui::Painter, app: &App, rect: Rect) {
    if app.editor.interacting() {
        return;
    }
    if let Some(uid) = app.editor.selected()
        && let Some(e) = app.editor.scene().events.iter().find(|e| e.uid == uid)
    {
        painter.text(
            rect.left_top() + Vec2::new(12.0, 10.0),
            egui::Align2::LEFT_TOP,
            format!("Selected: {}", crate::ui::panels::event_title(e)),
            egui::FontId::proportional(16.0),
            Color32::from_rgb(0x20, 0x40, 0x80),
        );
    }
}

/// Where the cut handles are on the screen: on the top edge of each cutting plane.
fn handle_positions(app: &App, rect: Rect) -> Vec<(Handle, Pos2, Vec2)> {
    let Some(shown) = &app.frames.shown() else {
        return Vec::new();
    };
    if app.editor.section.is_some() {
        return Vec::new();
    }
    let [lx, ly, lz] = app.editor.scene().grid.size_m;
    let top = lz * 0.5;
    let to_screen = |p: [f64; 3]| -> Option<Pos2> {
        let f = shown.project(p)?;
        Some(Pos2::new(
            rect.min.x + (f[0] as f32) * rect.width(),
            rect.min.y + (f[1] as f32) * rect.height(),
        ))
    };
    let mut out = Vec::new();
    if let Some(x) = app.editor.view.cut_x {
        let y = app.editor.view.cut_y.map_or(ly * 0.5, |y| (y + ly) * 0.5);
        if let (Some(a), Some(b)) = (to_screen([x, y, top]), to_screen([x + lx * 0.01, y, top])) {
            out.push((Handle::X, a, (b - a) / (lx as f32 * 0.01)));
        }
    }
    if let Some(y) = app.editor.view.cut_y {
        let x = app.editor.view.cut_x.map_or(lx * 0.5, |x| x * 0.5);
        if let (Some(a), Some(b)) = (to_screen([x, y, top]), to_screen([x, y + ly * 0.01, top])) {
            out.push((Handle::Y, a, (b - a) / (ly as f32 * 0.01)));
        }
    }
    out
}

/// The cut handles: round targets the size of a fingertip, dragged along their axis.
fn cut_handles_ui(ui: &mut Ui, app: &mut App, rect: Rect, input: &mut Input) -> Vec<Rect> {
    let mut rects = Vec::new();
    let [lx, ly, _] = app.editor.scene().grid.size_m;
    for (handle, pos, per_metre) in handle_positions(app, rect) {
        if !rect.contains(pos) {
            continue;
        }
        let r = Rect::from_center_size(pos, Vec2::splat(crate::ui::panels::TARGET_PT));
        rects.push(r);
        let id = ui.scope_id().with(("cut-handle", handle == Handle::X));
        let response = ui.interact(r, id, Sense::drag());
        if response.drag_started() {
            input.handle = Some(handle);
        }
        if response.dragged() {
            // Metres moved: the drag projected on the axis's screen direction.
            let d = response.drag_delta();
            let len2 = per_metre.length_sq();
            if len2 > 1e-9 {
                let metres = f64::from(d.dot(per_metre) / len2);
                match handle {
                    Handle::X => {
                        if let Some(x) = &mut app.editor.view.cut_x {
                            *x = (*x + metres).clamp(0.0, lx);
                        }
                    }
                    Handle::Y => {
                        if let Some(y) = &mut app.editor.view.cut_y {
                            *y = (*y + metres).clamp(0.0, ly);
                        }
                    }
                    Handle::Photo(..) => {}
                }
            }
        }
        if response.drag_stopped() {
            input.handle = None;
        }
        let painter = ui.painter();
        let active = response.dragged() || response.hovered();
        painter.circle_filled(
            pos,
            14.0,
            if active {
                Color32::from_rgb(0xff, 0xa5, 0x30)
            } else {
                Color32::WHITE
            },
        );
        painter.circle_stroke(
            pos,
            14.0,
            Stroke::new(2.5, Color32::from_rgb(0x20, 0x40, 0x80)),
        );
        let label = match handle {
            Handle::X => "x",
            Handle::Y => "y",
            Handle::Photo(..) => "",
        };
        painter.text(
            pos,
            egui::Align2::CENTER_CENTER,
            label,
            egui::FontId::proportional(14.0),
            Color32::BLACK,
        );
    }
    rects
}

/// Turns this frame's pointer events into samples for the tools.
fn feed_ui(ui: &mut Ui, app: &mut App, rect: Rect, handles: &[Rect], input: &mut Input) {
    let (events, time_s, hover, latest) = ui.input(|i| {
        (
            i.events.clone(),
            i.time,
            i.pointer.hover_pos(),
            i.pointer.latest_pos(),
        )
    });
    let has_touch = events
        .iter()
        .any(|e| matches!(e, egui::Event::Touch { .. }));
    let feed = Feed {
        rect,
        handles,
        layer: ui.layer_id(),
        ctx: ui.ctx().clone(),
        blocked: app.dialog.is_some() || input.handle.is_some(),
        time_s,
        hover: hover.filter(|p| rect.contains(*p)),
    };
    let mut samples: Vec<Sample> = Vec::new();
    for event in &events {
        match event {
            egui::Event::Touch {
                id,
                phase,
                pos,
                force,
                ..
            } => {
                let tilt = app.pen_tilts.get_mut(&id.0).and_then(VecDeque::pop_front);
                feed.touch(app, input, id.0, *phase, *pos, (*force, tilt), &mut samples);
            }
            // Pointer events that egui makes from touches are not a mouse.
            egui::Event::PointerButton { .. } | egui::Event::PointerMoved(_)
                if has_touch || !input.touches.is_empty() => {}
            egui::Event::PointerButton {
                pos,
                button,
                pressed,
                ..
            } => feed.button(app, input, *pos, *button, *pressed, &mut samples),
            egui::Event::PointerMoved(pos) => feed.moved(app, input, *pos, &mut samples),
            egui::Event::MouseWheel { delta, unit, .. } => feed.wheel(app, *delta, *unit),
            egui::Event::Zoom(factor) if feed.hover.is_some() => {
                app.editor.navigate(&RouterEvent::Zoom {
                    factor: f64::from(*factor),
                    center_pt: [
                        f64::from(rect.width()) / 2.0,
                        f64::from(rect.height()) / 2.0,
                    ],
                });
            }
            egui::Event::PointerGone if input.captured.contains(&MOUSE) => {
                input.captured.retain(|p| *p != MOUSE);
                let pos = feed.view(latest.unwrap_or(rect.center()));
                samples.push(mouse(
                    app,
                    Phase::Cancel,
                    pos,
                    feed.clock(input),
                    PenAxes::default(),
                ));
            }
            _ => {}
        }
    }
    for s in &samples {
        app.pointer(s);
    }
}

/// What the pointer events of one frame are read against.
struct Feed<'a> {
    /// The view, in window points.
    rect: Rect,
    /// The cut handles drawn over the view.
    handles: &'a [Rect],
    /// The view's layer: a press on another layer (the alternatives, messages, dialogs) is
    /// not a stroke.
    layer: egui::LayerId,
    ctx: egui::Context,
    /// A dialog is open or a handle is held: no new strokes.
    blocked: bool,
    /// The frame's time, seconds.
    time_s: f64,
    /// Where the pointer hovers over the view, if it does.
    hover: Option<Pos2>,
}

impl Feed<'_> {
    /// A window position in view points from the view's top left.
    fn view(&self, p: Pos2) -> [f64; 2] {
        [
            f64::from(p.x - self.rect.min.x),
            f64::from(p.y - self.rect.min.y),
        ]
    }

    /// True over a handle or anything drawn over the view.
    fn on_handle(&self, p: Pos2) -> bool {
        self.handles.iter().any(|h| h.contains(p))
            || self.ctx.layer_id_at(p).is_some_and(|l| l != self.layer)
    }

    /// The sample time: several events in one frame get distinct, increasing times.
    fn clock(&self, input: &mut Input) -> f64 {
        let t = (self.time_s * 1000.0).max(input.last_t_ms + 1.0);
        input.last_t_ms = t;
        t
    }

    /// A touch (finger or pen): captured when it starts on the view, followed until it ends.
    #[expect(
        clippy::too_many_arguments,
        reason = "the touch event's fields, unpacked"
    )]
    fn touch(
        &self,
        app: &App,
        input: &mut Input,
        id: u64,
        phase: egui::TouchPhase,
        pos: Pos2,
        (force, tilt): (Option<f32>, Option<[f32; 2]>),
        samples: &mut Vec<Sample>,
    ) {
        let pointer = id + 1;
        let phase = match phase {
            egui::TouchPhase::Start => Phase::Down,
            egui::TouchPhase::Move => Phase::Move,
            egui::TouchPhase::End => Phase::Up,
            egui::TouchPhase::Cancel => Phase::Cancel,
        };
        match phase {
            Phase::Down => {
                input.touches.push(pointer);
                if !self.rect.contains(pos) || self.on_handle(pos) || self.blocked {
                    return;
                }
                input.captured.push(pointer);
            }
            Phase::Up | Phase::Cancel => input.touches.retain(|t| *t != pointer),
            _ => {}
        }
        if !input.captured.contains(&pointer) {
            return;
        }
        if matches!(phase, Phase::Up | Phase::Cancel) {
            input.captured.retain(|t| *t != pointer);
        }
        samples.push(Sample {
            pos: self.view(pos),
            hit: None,
            pressure: force.filter(|f| f.is_finite() && *f > 0.0),
            tilt: tilt.filter(|t| t.iter().all(|a| a.is_finite())),
            t_ms: self.clock(input),
            pointer,
            kind: touch_kind(app, id),
            phase,
        });
    }

    /// A mouse button: the primary draws, the secondary orbits, the middle pans.
    fn button(
        &self,
        app: &App,
        input: &mut Input,
        pos: Pos2,
        button: egui::PointerButton,
        pressed: bool,
        samples: &mut Vec<Sample>,
    ) {
        let inside = self.rect.contains(pos) && !self.blocked;
        match (button, pressed) {
            (egui::PointerButton::Primary, true) if inside && !self.on_handle(pos) => {
                input.captured.push(MOUSE);
                let (view, t) = (self.view(pos), self.clock(input));
                samples.push(mouse(app, Phase::Down, view, t, app.pen_now));
            }
            (egui::PointerButton::Primary, false) if input.captured.contains(&MOUSE) => {
                input.captured.retain(|p| *p != MOUSE);
                let (view, t) = (self.view(pos), self.clock(input));
                samples.push(mouse(app, Phase::Up, view, t, app.pen_now));
            }
            (b @ (egui::PointerButton::Secondary | egui::PointerButton::Middle), true)
                if inside =>
            {
                input.mouse_nav = Some((b, pos));
            }
            (_, false) => input.mouse_nav = None,
            _ => {}
        }
    }

    /// The mouse moved: navigating with a held button, drawing, or hovering.
    fn moved(&self, app: &mut App, input: &mut Input, pos: Pos2, samples: &mut Vec<Sample>) {
        if let Some((button, last)) = input.mouse_nav {
            let d = pos - last;
            let delta_pt = [f64::from(d.x), f64::from(d.y)];
            let nav = if button == egui::PointerButton::Middle {
                RouterEvent::Pan { delta_pt }
            } else {
                RouterEvent::Orbit { delta_pt }
            };
            app.editor.navigate(&nav);
            input.mouse_nav = Some((button, pos));
        } else if input.captured.contains(&MOUSE) {
            let axes = app.pen_axes_at(pos);
            samples.push(mouse(
                app,
                Phase::Move,
                self.view(pos),
                self.clock(input),
                axes,
            ));
        } else if self.rect.contains(pos) {
            let axes = app.pen_axes_at(pos);
            samples.push(mouse(
                app,
                Phase::Hover,
                self.view(pos),
                self.clock(input),
                axes,
            ));
        }
    }

    /// The mouse wheel zooms about the pointer.
    fn wheel(&self, app: &mut App, delta: egui::Vec2, unit: egui::MouseWheelUnit) {
        let Some(p) = self.hover.filter(|_| !self.blocked) else {
            return;
        };
        let per = match unit {
            egui::MouseWheelUnit::Point => 1.0,
            egui::MouseWheelUnit::Line => 40.0,
            egui::MouseWheelUnit::Page => 400.0,
        };
        let factor = (f64::from(delta.y) * per * WHEEL_ZOOM_PER_PT).exp();
        app.editor.navigate(&RouterEvent::Zoom {
            factor,
            center_pt: self.view(p),
        });
    }
}

/// A sample of the mouse pointer, with the pen axes that came with it (an X11 tablet's).
fn mouse(app: &App, phase: Phase, view: [f64; 2], t_ms: f64, axes: PenAxes) -> Sample {
    Sample {
        pos: view,
        hit: None,
        pressure: axes.pressure.filter(|p| p.is_finite()),
        tilt: axes.tilt.filter(|t| t.iter().all(|a| a.is_finite())),
        t_ms,
        pointer: MOUSE,
        kind: app.mouse_kind,
        phase,
    }
}

/// The backdrop photos: in the section view those behind its section, with a handle on two
/// corners to place each; in the 3D view, when asked, every photo on its section's plane.
/// Returns the handles' rectangles (strokes do not start there).
fn photos_ui(ui: &mut Ui, app: &mut App, rect: Rect, input: &mut Input) -> Vec<Rect> {
    let scene = app.editor.shared_scene();
    if scene.backdrops.is_empty() {
        return Vec::new();
    }
    let keep: Vec<Arc<[u8]>> = scene
        .backdrops
        .iter()
        .map(|b| Arc::clone(&b.bytes))
        .collect();
    let ctx = ui.ctx().clone();
    let painter = ui.painter_at(rect);
    let height = scene.grid.size_m[2];
    let viewport = app.editor.viewport_pt;
    let section = app.editor.section;
    let mut rects = Vec::new();
    for (k, b) in scene.backdrops.iter().enumerate() {
        // The photo's corners on the screen: top left, top right, bottom right, bottom left.
        let [s0, z0, s1, z1] = b.rect;
        let corners: Option<Vec<Pos2>> = match &section {
            Some(view) if crate::backdrop::on_section(b, view) => Some(
                [[s0, z1], [s1, z1], [s1, z0], [s0, z0]]
                    .iter()
                    .map(|sz| {
                        let p = view.to_screen(*sz, viewport, height);
                        Pos2::new(rect.min.x + p[0] as f32, rect.min.y + p[1] as f32)
                    })
                    .collect(),
            ),
            Some(_) => None,
            None if app.editor.view.photos_in_3d => app.frames.shown().and_then(|shown| {
                [[s0, z1], [s1, z1], [s1, z0], [s0, z0]]
                    .iter()
                    .map(|sz| {
                        let m = b.section.point(sz[0]);
                        let f = shown.project([m[0], m[1], sz[1]])?;
                        Some(Pos2::new(
                            rect.min.x + f[0] as f32 * rect.width(),
                            rect.min.y + f[1] as f32 * rect.height(),
                        ))
                    })
                    .collect()
            }),
            None => None,
        };
        let Some(corners) = corners else {
            continue;
        };
        if let Some(texture) = app.photo_textures.get(&ctx, &b.bytes, &keep) {
            let tint = Color32::from_white_alpha((b.opacity.clamp(0.0, 1.0) * 255.0) as u8);
            let mut mesh = egui::Mesh::with_texture(texture.id());
            for (p, uv) in corners
                .iter()
                .zip([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
            {
                mesh.vertices.push(egui::epaint::Vertex {
                    pos: *p,
                    uv: Pos2::new(uv[0], uv[1]),
                    color: tint,
                });
            }
            mesh.indices.extend([0, 1, 2, 0, 2, 3]);
            painter.add(egui::Shape::mesh(mesh));
        }
        let Some(view) = section else {
            continue;
        };
        // Handles on the bottom-left and top-right corners.
        for (upper, pos) in [(false, corners[3]), (true, corners[1])] {
            let r = Rect::from_center_size(pos, Vec2::splat(crate::ui::panels::TARGET_PT));
            rects.push(r);
            let handle = Handle::Photo(k, upper);
            let response = ui.interact(
                r,
                ui.scope_id().with(("photo-corner", k, upper)),
                Sense::drag(),
            );
            if response.drag_started() {
                input.handle = Some(handle);
            }
            if response.dragged()
                && let Some(p) = response.interact_pointer_pos()
            {
                let sz = view.to_section(
                    [f64::from(p.x - rect.min.x), f64::from(p.y - rect.min.y)],
                    viewport,
                    height,
                );
                app.editor.edit_backdrop(k, "place photo", |b| {
                    let gap = 1.0;
                    if upper {
                        b.rect[2] = sz[0].max(b.rect[0] + gap);
                        b.rect[3] = sz[1].max(b.rect[1] + gap);
                    } else {
                        b.rect[0] = sz[0].min(b.rect[2] - gap);
                        b.rect[1] = sz[1].min(b.rect[3] - gap);
                    }
                });
            }
            if response.drag_stopped() {
                input.handle = None;
                app.editor.end_merge();
            }
            let active = response.dragged() || response.hovered();
            painter.rect_filled(
                Rect::from_center_size(pos, Vec2::splat(16.0)),
                3.0,
                if active {
                    Color32::from_rgb(0xff, 0xa5, 0x30)
                } else {
                    Color32::WHITE
                },
            );
            painter.rect_stroke(
                Rect::from_center_size(pos, Vec2::splat(16.0)),
                3.0,
                Stroke::new(2.0, Color32::from_rgb(0x20, 0x40, 0x80)),
                egui::StrokeKind::Middle,
            );
        }
    }
    rects
}

/// A step for scale ticks: 1, 2 or 5 times a power of ten, about a fifth of `span`.
fn tick_step(span: f64) -> f64 {
    let raw = (span / 5.0).max(1e-9);
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|k| k * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p)
}

/// Over the section view: its frame with metres along and up, the selected event's
/// boundaries, and a fault curve waiting for its force arrow.
/// The selected event's curves on the block, drawn over the frame so that over-sketching has
/// a target: a dashed line with a light halo, to read on any rock.
fn selected_curves_overlay(painter: &egui::Painter, app: &mut App, rect: Rect) {
    let curves = app.editor.selected_curves();
    let Some(shown) = app.frames.shown() else {
        return;
    };
    for curve in curves {
        let line: Vec<Pos2> = curve
            .iter()
            .filter_map(|p| shown.project(*p))
            .map(|f| {
                Pos2::new(
                    rect.min.x + f[0] as f32 * rect.width(),
                    rect.min.y + f[1] as f32 * rect.height(),
                )
            })
            .collect();
        if line.len() < 2 {
            continue;
        }
        painter.add(egui::Shape::line(
            line.clone(),
            Stroke::new(5.0, Color32::from_rgba_unmultiplied(255, 255, 255, 170)),
        ));
        painter.extend(egui::Shape::dashed_line(
            &line,
            Stroke::new(2.5, Color32::from_rgb(0xe0, 0x50, 0x10)),
            9.0,
            5.0,
        ));
    }
}

fn section_overlay(painter: &egui::Painter, app: &App, rect: Rect) {
    let Some(view) = app.editor.section else {
        return;
    };
    let viewport = app.editor.viewport_pt;
    let height = app.editor.scene().grid.size_m[2];
    let at = |sz: [f64; 2]| {
        let p = view.to_screen(sz, viewport, height);
        Pos2::new(rect.min.x + p[0] as f32, rect.min.y + p[1] as f32)
    };
    let len = view.section.length_m();
    let ink = Color32::from_rgb(0x30, 0x38, 0x48);
    let frame = Rect::from_two_pos(at([0.0, 0.0]), at([len, height]));
    painter.rect_stroke(frame, 0.0, Stroke::new(1.0, ink), egui::StrokeKind::Outside);
    let font = egui::FontId::proportional(12.0);
    // Labels stay inside the view: those at its edges are aligned inwards.
    let step = tick_step(len);
    let mut s = 0.0;
    while s <= len + 1e-6 {
        let p = at([s, 0.0]);
        painter.line_segment([p, p + Vec2::new(0.0, 5.0)], Stroke::new(1.0, ink));
        let align = if p.x < rect.min.x + 20.0 {
            egui::Align2::LEFT_TOP
        } else if p.x > rect.max.x - 20.0 {
            egui::Align2::RIGHT_TOP
        } else {
            egui::Align2::CENTER_TOP
        };
        painter.text(
            p + Vec2::new(0.0, 7.0),
            align,
            format!("{s:.0} m"),
            font.clone(),
            ink,
        );
        s += step;
    }
    let step = tick_step(height);
    let inside = frame.min.x < rect.min.x + 40.0;
    let mut z = step;
    while z <= height + 1e-6 {
        let p = at([0.0, z]);
        let (tick, align, offset) = if inside {
            (
                Vec2::new(5.0, 0.0),
                egui::Align2::LEFT_CENTER,
                Vec2::new(7.0, 0.0),
            )
        } else {
            (
                Vec2::new(-5.0, 0.0),
                egui::Align2::RIGHT_CENTER,
                Vec2::new(-7.0, 0.0),
            )
        };
        painter.line_segment([p, p + tick], Stroke::new(1.0, ink));
        painter.text(p + offset, align, format!("{z:.0} m"), font.clone(), ink);
        z += step;
    }
    painter.text(
        frame.left_bottom() + Vec2::new(0.0, 22.0),
        egui::Align2::LEFT_TOP,
        format!(
            "distance along the section and elevation; vertical exaggeration {:.1} x",
            view.exaggeration
        ),
        font,
        ink,
    );
    let highlight = Color32::from_rgb(0xff, 0x8c, 0x1a);
    if let Some(uid) = app.editor.selected() {
        for b in app
            .editor
            .section_boundaries()
            .iter()
            .filter(|b| b.uid == uid)
        {
            let line: Vec<Pos2> = b.points.iter().map(|p| at(*p)).collect();
            painter.add(egui::Shape::line(line, Stroke::new(3.0, highlight)));
        }
    }
    if app.editor.guiding().is_some() {
        draw_guides(painter, app, &view.section, &at);
    }
    if let Some(curve) = &app.editor.sketcher.context.section_fault {
        let line: Vec<Pos2> = curve.iter().map(|p| at(*p)).collect();
        painter.add(egui::Shape::dashed_line(
            &line,
            Stroke::new(3.0, Color32::from_rgb(0xc0, 0x20, 0x20)),
            10.0,
            6.0,
        ));
        painter.text(
            rect.center_top() + Vec2::new(0.0, 12.0),
            egui::Align2::CENTER_TOP,
            "Now draw the force arrow: towards the fault pushes, away from it pulls",
            egui::FontId::proportional(16.0),
            Color32::from_rgb(0xc0, 0x20, 0x20),
        );
    }
}

/// The pattern guides drawn on this section, dashed, each over a light halo.
fn draw_guides(
    painter: &egui::Painter,
    app: &App,
    section: &geosketch_core::section::Section,
    at: &dyn Fn([f64; 2]) -> Pos2,
) {
    let scene = app.editor.scene();
    let guide = Color32::from_rgb(0x0b, 0x6e, 0x69);
    let halo = Color32::from_rgba_unmultiplied(255, 255, 255, 170);
    for g in scene
        .guides
        .iter()
        .filter(|g| g.section == *section && scene.index_of(g.event).is_some())
    {
        for curve in &g.curves {
            let line: Vec<Pos2> = curve.iter().map(|p| at(*p)).collect();
            painter.add(egui::Shape::line(line.clone(), Stroke::new(5.0, halo)));
            painter.add(egui::Shape::dashed_line(
                &line,
                Stroke::new(2.5, guide),
                9.0,
                5.0,
            ));
        }
    }
}

/// The ink of the stroke being drawn, its width following the pressure.
fn draw_ink(painter: &egui::Painter, app: &App, rect: Rect) {
    let points = app.editor.ink_points();
    let color = Color32::from_rgb(0x1a, 0x2a, 0x6c);
    let at = |p: &geosketch_input::PenPoint| {
        Pos2::new(rect.min.x + p.pos[0] as f32, rect.min.y + p.pos[1] as f32)
    };
    for w in points.windows(2) {
        let width = ink_width(w[1].pressure);
        painter.line_segment([at(&w[0]), at(&w[1])], Stroke::new(width, color));
        painter.circle_filled(at(&w[1]), width / 2.0, color);
    }
    if let [only] = points {
        painter.circle_filled(at(only), INK_WIDTH_PT / 2.0, color);
    }
}

/// The inferred operator of the last stroke, with the runners-up one tap away.
fn alternatives_ui(ui: &mut Ui, app: &mut App, rect: Rect) {
    let Some(alt) = &app.editor.alternatives else {
        return;
    };
    if !app.editor.sketcher.router().live_points().is_empty() {
        return;
    }
    let names: Vec<(String, f32)> = alt
        .candidates
        .iter()
        .map(|c| (c.operator.name().to_string(), c.confidence))
        .collect();
    let chosen = alt.chosen;
    let mut pick = None;
    let mut dismiss = false;
    egui::Area::new(ui.scope_id().with("alternatives"))
        .fixed_pos(Pos2::new(rect.center().x - 220.0, rect.max.y - 76.0))
        .order(egui::Order::Foreground)
        .show(ui.ctx(), |ui| {
            egui::Frame::popup(ui.style()).show(ui, |ui| {
                ui.horizontal(|ui| {
                    ui.label(format!("Taken as {}. Or:", names[chosen].0));
                    for (k, (name, confidence)) in names.iter().enumerate() {
                        if k == chosen {
                            continue;
                        }
                        if big_button_ui(ui, name.as_str(), false)
                            .on_hover_text(format!("confidence {:.0}%", confidence * 100.0))
                            .clicked()
                        {
                            pick = Some(k);
                        }
                    }
                    if big_button_ui(ui, "OK", false).clicked() {
                        dismiss = true;
                    }
                });
            });
        });
    if let Some(k) = pick {
        app.editor.choose_alternative(k);
    }
    if dismiss {
        app.editor.alternatives = None;
    }
}
