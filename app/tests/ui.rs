//! The app's screens driven as a user drives them, with egui_kittest: tools picked by tapping
//! their buttons, pen strokes injected as touch events with pressure, layers reordered and
//! deleted, undo and redo, the inferred-operator alternatives; and snapshot images of the main
//! screens (rendered through wgpu on whatever adapter there is, the software one in CI).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use std::sync::{Arc, OnceLock};
use std::time::Duration;

use egui::{Event, Pos2, TouchDeviceId, TouchId, TouchPhase};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use geosketch::document::Document;
use geosketch::shell::{App, Dialog};
use geosketch_core::{EventKind, Scene};
use geosketch_input::KindOverride;
use geosketch_platform::Gpu;

const SIZE: [f32; 2] = [1280.0, 800.0];

fn gpu() -> Arc<Gpu> {
    static GPU: OnceLock<Arc<Gpu>> = OnceLock::new();
    Arc::clone(GPU.get_or_init(|| {
        Arc::new(Gpu::headless().unwrap_or_else(|e| {
            panic!("UI tests draw the view on a GPU adapter (Mesa's software Vulkan will do): {e}")
        }))
    }))
}

fn app(scene: Scene, with_view: bool) -> App {
    let mut app = App::new(Document::new(scene, None));
    app.kind_override = KindOverride::TouchIsPen;
    if with_view {
        app.start_renderer(gpu(), Box::new(|| {}));
    }
    app
}

fn harness(app: App) -> Harness<'static, App> {
    Harness::builder()
        .with_size(SIZE)
        .with_theme(egui::Theme::Light)
        .with_step_dt(1.0 / 120.0)
        .with_max_steps(64)
        .with_context_setup(geosketch::ui::setup)
        .wgpu()
        .build_ui_state(|ui, app: &mut App| geosketch::ui::app_ui(ui, app), app)
}

/// Runs frames until the view shows the latest request's frame.
fn settle(h: &mut Harness<'static, App>) {
    // Past the interaction window, so that the full-resolution frame is asked for.
    h.run_steps(60);
    for _ in 0..4 {
        h.run_steps(2);
        let ctx = h.ctx.clone();
        let app = h.state_mut();
        app.wait_for_frame(&ctx, Duration::from_secs(120));
    }
    h.run_steps(2);
}

/// A pen stroke through `points` (fractions of the view), one touch event per frame.
fn pen_stroke(h: &mut Harness<'static, App>, origin: Pos2, size: egui::Vec2, points: &[[f32; 2]]) {
    pen_part(h, origin, size, points, true, true);
}

/// Part of a pen stroke: it starts (the pen comes down) or ends (it lifts) with `points` if
/// told.
fn pen_part(
    h: &mut Harness<'static, App>,
    origin: Pos2,
    size: egui::Vec2,
    points: &[[f32; 2]],
    starts: bool,
    ends: bool,
) {
    let at = |p: [f32; 2]| origin + egui::vec2(p[0] * size.x, p[1] * size.y);
    let n = points.len();
    for (k, p) in points.iter().enumerate() {
        let phase = if k == 0 && starts {
            TouchPhase::Start
        } else if k + 1 == n && ends {
            TouchPhase::End
        } else {
            TouchPhase::Move
        };
        h.event(Event::Touch {
            device_id: TouchDeviceId(1),
            id: TouchId(7),
            phase,
            pos: at(*p),
            force: Some(0.6),
        });
        h.step();
    }
    h.run_steps(2);
}

/// Where the view is on the screen, learnt from a frame.
fn view_origin(h: &mut Harness<'static, App>) -> (Pos2, egui::Vec2) {
    h.run_steps(2);
    let rect = h.state().view_rect.expect("the view was laid out");
    (rect.min, rect.size())
}

fn wavy_line() -> Vec<[f32; 2]> {
    (0..60)
        .map(|k| {
            let t = k as f32 / 59.0;
            [0.2 + 0.6 * t, 0.5 + 0.08 * (t * 9.0).sin()]
        })
        .collect()
}

fn circle(cx: f32, cy: f32, r: f32) -> Vec<[f32; 2]> {
    (0..=72)
        .map(|k| {
            let a = k as f32 / 72.0 * std::f32::consts::TAU;
            [cx + r * a.cos(), cy + r * 0.8 * a.sin()]
        })
        .collect()
}

/// The event `uid` of the scene being edited, as it stands.
fn kind_of(h: &Harness<'static, App>, uid: geosketch_core::EventUid) -> EventKind {
    let scene = h.state().editor.scene();
    scene
        .events
        .iter()
        .find(|e| e.uid == uid)
        .unwrap()
        .kind
        .clone()
}

/// The blank scene with layers of `(thickness, material index)`, oldest first.
fn layered(layers: &[(f64, u32)]) -> Scene {
    let mut scene = empty_scene();
    for &(t, m) in layers {
        scene.push(
            None,
            EventKind::Layer(geosketch_core::event::Layer {
                thickness_m: t,
                material: geosketch_core::MaterialId(m),
            }),
        );
    }
    scene
}

fn empty_scene() -> Scene {
    geosketch_core::Scene::blank()
}

#[test]
fn a_pen_stroke_with_the_river_tool_adds_a_river_and_undo_redo_walk_it() {
    let mut h = harness(app(empty_scene(), false));
    h.get_by_label("River").click();
    h.run_steps(2);
    let (origin, size) = view_origin(&mut h);
    pen_stroke(&mut h, origin, size, &wavy_line());
    let scene = h.state().editor.scene().clone();
    assert_eq!(scene.events.len(), 1, "{:?}", h.state().messages);
    let EventKind::River(river) = &scene.events[0].kind else {
        panic!("not a river: {:?}", scene.events[0].kind);
    };
    // The path lies on the block, with the pen's pressure.
    let [lx, ly, _] = scene.grid.size_m;
    assert!(river.paths[0].points.len() > 5);
    for p in &river.paths[0].points {
        assert!(
            (0.0..=lx).contains(&p.x) && (0.0..=ly).contains(&p.y),
            "{p:?}"
        );
        assert!(p.pressure.is_some_and(|q| (q - 0.6).abs() < 0.2), "{p:?}");
    }
    // Ctrl+Z undoes, Ctrl+Shift+Z redoes, the buttons too.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(2);
    assert!(h.state().editor.scene().events.is_empty());
    h.key_press_modifiers(
        egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
        egui::Key::Z,
    );
    h.run_steps(2);
    assert_eq!(h.state().editor.scene().events.len(), 1);
    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert!(h.state().editor.scene().events.is_empty());
    h.get_by_label("Redo").click();
    h.run_steps(2);
    assert_eq!(h.state().editor.scene(), &scene);
}

#[test]
fn an_alternative_replaces_the_inferred_operator_in_one_step() {
    let mut h = harness(app(empty_scene(), false));
    let (origin, size) = view_origin(&mut h);
    pen_stroke(&mut h, origin, size, &circle(0.5, 0.5, 0.2));
    let first = h.state().editor.scene().events[0].kind.clone();
    assert!(
        matches!(&first, EventKind::Area(a) if a.params.height_m > 0.0),
        "{first:?}"
    );
    let alternatives = h
        .state()
        .editor
        .alternatives
        .clone()
        .expect("alternatives are offered after a stroke");
    let other = alternatives.candidates[1].operator.name().to_string();
    assert_eq!(h.state().editor.doc().undo_depth(), 1);
    h.get_by_label(other.as_str()).click();
    h.run_steps(2);
    let scene = h.state().editor.scene();
    assert_eq!(scene.events.len(), 1, "the alternative replaces the event");
    assert_ne!(scene.events[0].kind, first);
    assert_eq!(
        h.state().editor.doc().undo_depth(),
        1,
        "{:?}",
        h.state().editor.doc().undo_label()
    );
    assert_eq!(
        h.state().editor.alternatives.as_ref().map(|a| a.chosen),
        Some(1)
    );
}

#[test]
fn a_scribble_deletes_and_two_finger_taps_undo() {
    let mut h = harness(app(empty_scene(), false));
    h.get_by_label("River").click();
    let (origin, size) = view_origin(&mut h);
    pen_stroke(&mut h, origin, size, &wavy_line());
    assert_eq!(h.state().editor.scene().events.len(), 1);
    h.get_by_label("Auto").click();
    h.run_steps(2);
    // Back and forth over the river, six times.
    let scribble: Vec<[f32; 2]> = (0..72)
        .map(|k| {
            let t = k as f32 / 71.0;
            [
                0.5 + 0.05 * (t * 6.0 * std::f32::consts::TAU).sin(),
                0.38 + 0.08 * t,
            ]
        })
        .collect();
    pen_stroke(&mut h, origin, size, &scribble);
    assert!(
        h.state().editor.scene().events.is_empty(),
        "{:?} {:?}",
        h.state().editor.alternatives.as_ref().map(|a| a
            .candidates
            .iter()
            .map(|c| c.operator.name())
            .collect::<Vec<_>>()),
        h.state().editor.doc().undo_label()
    );
    // Two fingers tap: undo the deletion (after a pause: touches right after the pen are
    // taken for the palm).
    h.run_steps(90);
    h.state_mut().kind_override = KindOverride::TouchIsFinger;
    let at = origin + egui::vec2(size.x * 0.5, size.y * 0.5);
    for (id, dx) in [(21, 0.0), (22, 60.0)] {
        h.event(Event::Touch {
            device_id: TouchDeviceId(1),
            id: TouchId(id),
            phase: TouchPhase::Start,
            pos: at + egui::vec2(dx, 0.0),
            force: None,
        });
    }
    h.step();
    for (id, dx) in [(21, 0.0), (22, 60.0)] {
        h.event(Event::Touch {
            device_id: TouchDeviceId(1),
            id: TouchId(id),
            phase: TouchPhase::End,
            pos: at + egui::vec2(dx, 0.0),
            force: None,
        });
    }
    h.step();
    h.run_steps(2);
    assert_eq!(h.state().editor.scene().events.len(), 1);
}

#[test]
fn layers_reorder_and_delete_from_the_panel() {
    let scene = geosketch::shell::example_scene();
    let names = event_names(&scene);
    assert!(names.len() >= 3);
    let mut h = harness(app(scene, false));
    h.run_steps(2);
    // Select the oldest event's row and move it one later.
    h.get_by_label(names[0].as_str()).click();
    h.run_steps(2);
    assert_eq!(
        h.state().editor.selected(),
        Some(h.state().editor.scene().events[0].uid),
        "tapping a row selects its event"
    );
    h.get_by_label("Later").click();
    h.run_steps(2);
    let order = event_names(h.state().editor.scene());
    assert_eq!(order[0], names[1]);
    assert_eq!(order[1], names[0]);
    // Delete it from its row.
    h.get_by_label("Delete").click();
    h.run_steps(2);
    let left = event_names(h.state().editor.scene());
    assert_eq!(left.len(), names.len() - 1);
    assert!(!left.contains(&names[0]));
    // Undo brings it back where it was (one later than at first).
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run_steps(2);
    assert_eq!(
        h.state().editor.scene().events[1].name.as_deref(),
        Some(names[0].as_str())
    );
}

/// Snapshot comparison that forgives a GPU's rounding in the 3D view (a few thousand pixels
/// of 1 million, by a little), not a changed screen.
fn tolerant() -> egui_kittest::SnapshotOptions {
    egui_kittest::SnapshotOptions::new()
        .threshold(2.0)
        .max_failed_pixels(3000)
}

#[test]
fn snapshots_of_the_main_screens() {
    let mut h = harness(app(geosketch::shell::example_scene(), true));
    settle(&mut h);
    h.snapshot_options("main", &tolerant());
    h.get_by_label("View").click();
    h.run_steps(2);
    h.get_by_label("Cut away the east").click();
    h.run_steps(2);
    h.get_by_label("Cut away the south").click();
    settle(&mut h);
    h.snapshot_options("view-cuts", &tolerant());
    // A deposit drawn with the pen; the alternatives toast offers the runners-up.
    h.get_by_label("Layers").click();
    h.run_steps(2);
    h.get_by_label("Deposit").click();
    h.run_steps(2);
    let (origin, size) = view_origin(&mut h);
    let before = h.state().editor.scene().events.len();
    pen_stroke(&mut h, origin, size, &circle(0.3, 0.5, 0.1));
    assert_eq!(h.state().editor.scene().events.len(), before + 1);
    settle(&mut h);
    h.snapshot_options("after-stroke", &tolerant());
}

#[test]
fn annotations_drawn_with_the_pen_stick_to_the_model() {
    use geosketch_core::annotation::AnnotationKind;
    let scene = geosketch::shell::example_scene();
    let mut h = harness(app(scene.clone(), true));
    settle(&mut h);
    h.get_by_label("Annotate").click();
    h.run_steps(2);
    let (origin, size) = view_origin(&mut h);
    // An arrow across the top of the block: every point on the model's surface.
    let line: Vec<[f32; 2]> = (0..30)
        .map(|k| [0.35 + 0.25 * k as f32 / 29.0, 0.45 - 0.05 * k as f32 / 29.0])
        .collect();
    pen_stroke(&mut h, origin, size, &line);
    let drawn = h.state().editor.scene().annotations.clone();
    assert_eq!(drawn.len(), 1, "one arrow");
    assert_eq!(drawn[0].kind, AnnotationKind::Arrow);
    assert!(drawn[0].points.len() >= 2);
    assert_eq!(
        h.state().editor.scene().events,
        scene.events,
        "no geology changed"
    );
    let model = geosketch_core::Model::new(scene.clone()).unwrap();
    let heights = model.surface_heights();
    for p in &drawn[0].points {
        let ground = scene.grid.bilinear_clamped(&heights, [p[0], p[1]]);
        assert!(
            (p[2] - ground).abs() < 0.5,
            "{p:?} on the ground at {ground}"
        );
    }
    assert_eq!(h.state_mut().editor.selected_annotation(), Some(0));
    // A label: a tap on the model, then its text from the keyboard.
    h.get_by_label("Label").click();
    h.run_steps(2);
    pen_stroke(&mut h, origin, size, &[[0.45, 0.6], [0.45, 0.6]]);
    assert_eq!(h.state().editor.scene().annotations.len(), 2);
    h.run_steps(2);
    h.event(Event::Text("Fan delta".into()));
    h.run_steps(3);
    assert_eq!(h.state().editor.scene().annotations[1].text, "Fan delta");
    settle(&mut h);
    h.snapshot_options("annotations", &tolerant());
    // An export, wider than the view, draws them too.
    let png = std::env::temp_dir().join(format!("geosketch-annotated-{}.png", std::process::id()));
    let _ = std::fs::remove_file(&png);
    h.state_mut().export(png.clone(), [640, 240], false);
    for _ in 0..600 {
        if png.exists() {
            break;
        }
        h.run_steps(1);
        std::thread::sleep(Duration::from_millis(50));
    }
    let image = image::open(&png).unwrap().to_rgb8();
    let red = geosketch_core::annotation::DEFAULT_COLOR.0;
    let inked = image.pixels().filter(|p| p.0 == red).count();
    assert!(
        inked > 50,
        "{inked} pixels of the annotations' red in the export"
    );
    let _ = std::fs::remove_file(&png);
    // A tap on the arrow selects it again; undo takes the text, then the label.
    let middle = line[15];
    pen_stroke(&mut h, origin, size, &[middle, middle]);
    assert_eq!(h.state_mut().editor.selected_annotation(), Some(0));
    h.state_mut().editor.undo();
    assert_eq!(h.state().editor.scene().annotations[1].text, "");
    h.state_mut().editor.undo();
    assert_eq!(h.state().editor.scene().annotations.len(), 1);
    // A stroke that starts on the selected arrow moves it down the view, across the top;
    // its points stay on the ground; undo puts it back.
    let before = h.state().editor.scene().annotations[0].points.clone();
    let drag: Vec<[f32; 2]> = (0..10)
        .map(|k| [middle[0], middle[1] + 0.1 * k as f32 / 9.0])
        .collect();
    pen_stroke(&mut h, origin, size, &drag);
    let moved = h.state().editor.scene().annotations.clone();
    assert_eq!(moved.len(), 1, "moved, not drawn anew");
    assert_ne!(moved[0].points, before);
    for p in &moved[0].points {
        let ground = scene.grid.bilinear_clamped(&heights, [p[0], p[1]]);
        assert!(
            (p[2] - ground).abs() < 0.5,
            "{p:?} on the ground at {ground}"
        );
    }
    assert_eq!(h.state().editor.doc().undo_label(), Some("move annotation"));
    h.state_mut().editor.undo();
    assert_eq!(h.state().editor.scene().annotations[0].points, before);
    // Seen from the other side the arrow is hidden behind the block, not drawn through it.
    let placed = h.state_mut().editor.placed_annotations();
    assert!(placed[0].iter().all(Option::is_some), "{placed:?}");
    let mut camera = h.state().editor.camera;
    camera.elevation_deg = -30.0;
    h.state_mut().editor.camera = camera;
    let placed = h.state_mut().editor.placed_annotations();
    assert!(placed[0].iter().all(Option::is_none), "{placed:?}");
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("geosketch-ui-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Opens the file dialog with `button`, points it at `dir` and `name`, and confirms.
fn through_dialog(
    h: &mut Harness<'static, App>,
    button: &str,
    dir: &std::path::Path,
    name: &str,
    confirm: &str,
) {
    h.get_by_label(button).click();
    h.run_steps(2);
    match &mut h.state_mut().dialog {
        Some(Dialog::File(d)) => {
            d.dir = dir.to_path_buf();
            d.name = name.to_string();
            d.size = [320, 200];
            d.refresh();
        }
        other => panic!("no file dialog: {other:?}"),
    }
    h.run_steps(2);
    h.get_by_label(confirm).click();
    h.run_steps(2);
}

#[test]
fn save_as_open_and_export_through_the_dialogs() {
    let dir = temp_dir("files");
    let scene = geosketch::shell::example_scene();
    let mut h = harness(app(scene.clone(), true));
    settle(&mut h);
    for name in ["sketch.json", "sketch.gsk"] {
        through_dialog(&mut h, "Save as", &dir, name, "Save file");
        assert!(h.state().dialog.is_none(), "{:?}", h.state().dialog);
        assert_eq!(
            geosketch_core::file::load_scene(&dir.join(name)).unwrap(),
            scene
        );
        assert!(!h.state().editor.doc().is_unsaved());
    }
    // A damaged file gives a clear error in the dialog and changes nothing.
    std::fs::write(dir.join("damaged.gsk"), b"\x89GSK\r\n\x1a\nnot really").unwrap();
    h.state_mut().editor.edit_scene("layer", |s| {
        s.events.remove(0);
    });
    let edited = h.state().editor.scene().clone();
    through_dialog(&mut h, "Open", &dir, "damaged.gsk", "Open file");
    match &h.state().dialog {
        Some(Dialog::File(d)) => assert!(
            d.error
                .as_deref()
                .is_some_and(|e| e.contains("damaged.gsk")),
            "{:?}",
            d.error
        ),
        other => panic!("the dialog should stay open with the error: {other:?}"),
    }
    assert_eq!(h.state().editor.scene(), &edited);
    h.get_by_label("Cancel").click();
    h.run_steps(2);
    // Opening a good file replaces the scene.
    through_dialog(&mut h, "Open", &dir, "sketch.json", "Open file");
    assert_eq!(h.state().editor.scene(), &scene);
    // Export at a chosen size.
    through_dialog(&mut h, "Export PNG", &dir, "view.png", "Export image");
    let png = dir.join("view.png");
    for _ in 0..600 {
        if png.exists() {
            break;
        }
        h.run_steps(1);
        std::thread::sleep(Duration::from_millis(50));
    }
    let image = image::open(&png).unwrap();
    assert_eq!((image.width(), image.height()), (320, 200));
    // The view still shows the frame it last asked for: an export is not the view's request.
    settle(&mut h);
    assert!(h.state().frames.up_to_date());
    // In the block view an SVG export draws a side face, the south one unless chosen.
    through_dialog(&mut h, "Export SVG", &dir, "face.svg", "Export figure");
    assert!(h.state().dialog.is_none(), "{:?}", h.state().dialog);
    let svg = std::fs::read_to_string(dir.join("face.svg")).unwrap();
    let lx = scene.grid.size_m[0];
    assert!(
        svg.contains(&format!("(0, 0) to ({lx}, 0) m")),
        "the south face"
    );
    assert!(svg.contains("id=\"legend\""));
    // A name that is not an SVG stays in the dialog with the reason.
    through_dialog(&mut h, "Export SVG", &dir, "face.png", "Export figure");
    match &h.state().dialog {
        Some(Dialog::File(d)) => assert!(d.error.as_deref().is_some_and(|e| e.contains(".svg"))),
        other => panic!("the dialog should stay open with the error: {other:?}"),
    }
    h.get_by_label("Cancel").click();
    h.run_steps(2);
    // The model for other 3D tools, cut as the view shows it: a glTF binary whose positions
    // (x east from the middle of the box) stop at the cut, and an OBJ with its materials.
    let lx = scene.grid.size_m[0];
    h.state_mut().editor.view.cut_x = Some(0.25 * lx);
    h.get_by_label("View").click();
    h.run_steps(2);
    through_dialog(&mut h, "Export model", &dir, "model.glb", "Save model");
    assert!(h.state().dialog.is_none(), "{:?}", h.state().dialog);
    let glb = std::fs::read(dir.join("model.glb")).unwrap();
    assert_eq!(&glb[..4], b"glTF");
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let doc: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let east = doc["accessors"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|a| a["max"][0].as_f64().filter(|_| a["type"] == "VEC3"))
        .fold(f64::NEG_INFINITY, f64::max);
    assert!((east - (0.25 * lx - 0.5 * lx)).abs() < 1e-3, "{east}");
    through_dialog(&mut h, "Export model", &dir, "model.obj", "Save model");
    let obj = std::fs::read_to_string(dir.join("model.obj")).unwrap();
    assert!(obj.contains("mtllib model.mtl") && dir.join("model.mtl").exists());
    // A name of another kind stays in the dialog with the reason.
    through_dialog(&mut h, "Export model", &dir, "model.stl", "Save model");
    match &h.state().dialog {
        Some(Dialog::File(d)) => assert!(d.error.as_deref().is_some_and(|e| e.contains(".glb"))),
        other => panic!("the dialog should stay open with the error: {other:?}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Opens *Export film*, asks for a small film named `name` in `dir`, and starts it.
fn film_through_dialog(
    h: &mut Harness<'static, App>,
    dir: &std::path::Path,
    name: &str,
    per_event_s: f64,
) {
    h.get_by_label("Export film").click();
    h.run_steps(2);
    match &mut h.state_mut().dialog {
        Some(Dialog::File(d)) => {
            assert_eq!(
                d.name, "sketch.gif",
                "a film is a GIF unless asked otherwise"
            );
            d.dir = dir.to_path_buf();
            d.name = name.to_string();
            d.size = [96, 60];
            d.legend = false;
            d.fps = 4;
            d.per_event_s = per_event_s;
        }
        other => panic!("no film dialog: {other:?}"),
    }
    h.run_steps(2);
    // The dialog's own button (the top bar's shares its name).
    h.get_all_by_label("Export film").last().unwrap().click();
    h.run_steps(2);
    assert!(h.state().dialog.is_none(), "{:?}", h.state().dialog);
}

#[test]
fn a_film_of_the_history_is_exported_and_one_can_be_cancelled() {
    let dir = temp_dir("film");
    let scene = geosketch::shell::example_scene();
    let events = scene.events.len();
    let mut h = harness(app(scene, true));
    settle(&mut h);
    // One frame an event, the whole scene, then two seconds held.
    film_through_dialog(&mut h, &dir, "history.gif", 0.25);
    assert!(h.state().frames.film_progress().is_some());
    let gif = dir.join("history.gif");
    for _ in 0..2400 {
        if h.state().frames.film_progress().is_none() {
            break;
        }
        h.run_steps(1);
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(h.state().frames.film_progress().is_none(), "the film ended");
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options
        .read_info(std::fs::File::open(&gif).unwrap())
        .unwrap();
    assert_eq!((decoder.width(), decoder.height()), (96, 60));
    let mut frames = 0;
    while decoder.read_next_frame().unwrap().is_some() {
        frames += 1;
    }
    assert_eq!(frames, events + 1 + 8);
    assert!(
        h.state()
            .messages
            .iter()
            .any(|m| m.text.starts_with("Exported") && m.text.contains("history.gif")),
        "the app says the film is made"
    );
    // A long film cancelled at once leaves nothing where it was going.
    film_through_dialog(&mut h, &dir, "long.gif", 20.0);
    h.run_steps(2);
    h.get_by_label("Cancel film").click();
    h.run_steps(2);
    assert!(h.state().frames.film_progress().is_none());
    let left: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        left,
        ["history.gif"],
        "nothing of the cancelled film is left"
    );
    assert!(
        h.state()
            .messages
            .iter()
            .any(|m| m.text.contains("Stopped the film"))
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn stories_are_made_played_and_edited_from_the_story_panel() {
    let mut scene =
        geosketch_core::json::scene_from_json(include_str!("../../assets/scenes/graben.json"))
            .unwrap();
    scene.grid.columns = [64, 64];
    scene.stories.clear();
    let west = scene.events[4].uid;
    let mut h = harness(app(scene, true));
    settle(&mut h);
    h.get_by_label("Story").click();
    h.run_steps(2);
    // An orbit from where the view is: halfway through, the camera looks from the far side.
    let from = h.state().editor.camera.azimuth_deg;
    h.get_by_label("Orbit").click();
    h.run_steps(2);
    assert_eq!(h.state().editor.scene().stories.len(), 1);
    h.state_mut().editor.show_story(0, 6.0);
    settle(&mut h);
    let shown = h
        .state()
        .frames
        .shown()
        .unwrap()
        .settings
        .camera
        .azimuth_deg;
    assert!((shown - (from + 180.0)).abs() < 1e-6, "{shown} from {from}");
    // The selected fault opening: at its start the fault has not slipped.
    h.state_mut().editor.select(Some(west));
    h.run_steps(2);
    h.get_by_label("Open this fault").click();
    h.run_steps(2);
    let stories = &h.state().editor.scene().stories;
    assert_eq!(stories.len(), 2);
    assert_eq!(stories[1].name, "west fault opening");
    let slip = |h: &Harness<'static, App>| {
        let scene = h.state().editor.shown_scene();
        match &scene.events[4].kind {
            EventKind::Fault(f) => f.slip_m[0],
            _ => unreachable!(),
        }
    };
    assert_eq!(slip(&h), 0.0);
    assert!(
        !h.query_all_by_label("The west fault slips")
            .collect::<Vec<_>>()
            .is_empty(),
        "its caption shows"
    );
    // Played, the slip grows with the clock; paused, it stays.
    h.get_by_label("Play").click();
    h.run_steps(60);
    h.get_by_label("Pause").click();
    h.run_steps(2);
    let mid = slip(&h);
    assert!(mid > 0.0 && mid < 40.0, "{mid}");
    h.run_steps(30);
    assert_eq!(slip(&h), mid);
    // A key-frame from the view, then undone.
    let keys = |h: &Harness<'static, App>| h.state().editor.scene().stories[1].shots[0].keys.len();
    h.get_by_label("Add key-frame here").click();
    h.run_steps(2);
    assert_eq!(keys(&h), 3);
    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert_eq!(keys(&h), 2);
    // The second key-frame's mark dragged to the middle of the timeline: the key moves
    // there, and one undo puts it back however many frames the drag took.
    let at = |h: &Harness<'static, App>| h.state().editor.scene().stories[1].shots[0].keys[1].at_s;
    let end = at(&h);
    let strip = h.get_by_label("Story timeline").rect();
    // The time runs 16 points in from each side; the marks lie 16 points over the foot.
    let y = strip.bottom() - 16.0;
    mouse_drag_slowly(
        &mut h,
        egui::pos2(strip.right() - 16.0, y),
        egui::pos2(strip.center().x, y),
    );
    h.run_steps(2);
    let moved = at(&h);
    assert!((moved - end / 2.0).abs() < 0.2, "{moved} of {end}");
    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert_eq!(at(&h), end);
    // A caption typed in two goes is one undo step.
    let caption = |h: &Harness<'static, App>| {
        h.state().editor.scene().stories[1].shots[0].keys[1]
            .caption
            .clone()
    };
    h.get_all_by_label("Caption").nth(1).unwrap().focus();
    h.run_steps(2);
    h.event(Event::Text("Wide".into()));
    h.run_steps(2);
    h.event(Event::Text(" open".into()));
    h.run_steps(2);
    assert_eq!(caption(&h).as_deref(), Some("Wide open"));
    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert_eq!(caption(&h), None);
    // A shot added from the view, then deleted.
    let shots = |h: &Harness<'static, App>| h.state().editor.scene().stories[1].shots.len();
    h.get_by_label("Add shot").click();
    h.run_steps(2);
    assert_eq!(shots(&h), 2);
    h.get_all_by_label("Delete shot")
        .next()
        .unwrap()
        .click_accesskit();
    h.run_steps(2);
    assert_eq!(shots(&h), 1);
    h.get_by_label("Delete story").click();
    h.run_steps(2);
    assert_eq!(h.state().editor.scene().stories.len(), 1);
    assert!(h.state().editor.story.is_none());
}

#[test]
fn closing_with_unsaved_changes_asks() {
    let mut h = harness(app(empty_scene(), false));
    h.run_steps(2);
    h.state_mut().request_close();
    assert!(h.state().quit, "nothing to save: it closes");
    h.state_mut().quit = false;
    h.get_by_label("Layer").click();
    let (origin, size) = view_origin(&mut h);
    pen_stroke(&mut h, origin, size, &[[0.5, 0.5], [0.5, 0.5]]);
    assert_eq!(h.state().editor.scene().events.len(), 1);
    h.state_mut().request_close();
    h.run_steps(2);
    assert!(!h.state().quit);
    assert!(matches!(h.state().dialog, Some(Dialog::Unsaved(_))));
    h.get_by_label("Cancel").click();
    h.run_steps(2);
    assert!(!h.state().quit && h.state().dialog.is_none());
    h.state_mut().request_close();
    h.run_steps(2);
    h.get_by_label("Don't save").click();
    h.run_steps(2);
    assert!(h.state().quit && h.state().discard_on_quit);
}

/// The names of the scene's events, oldest first.
fn event_names(scene: &Scene) -> Vec<String> {
    scene
        .events
        .iter()
        .map(|e| e.name.clone().unwrap_or_default())
        .collect()
}

/// The primary mouse button pressed or let go at `pos`.
fn button(pos: Pos2, pressed: bool) -> Event {
    Event::PointerButton {
        pos,
        button: egui::PointerButton::Primary,
        pressed,
        modifiers: egui::Modifiers::NONE,
    }
}

/// A mouse drag from `a` to `b`, a frame for each of its steps.
fn mouse_drag_slowly(h: &mut Harness<'static, App>, a: Pos2, b: Pos2) {
    mouse_drag_watched(h, a, b, |_| {});
}

/// [`mouse_drag_slowly`], `watch` looking at the app after each move.
fn mouse_drag_watched(
    h: &mut Harness<'static, App>,
    a: Pos2,
    b: Pos2,
    mut watch: impl FnMut(&Harness<'static, App>),
) {
    h.event(Event::PointerMoved(a));
    h.step();
    h.event(button(a, true));
    h.step();
    for k in 1..=12 {
        h.event(Event::PointerMoved(a + (b - a) * (k as f32 / 12.0)));
        h.step();
        watch(h);
    }
    h.event(button(b, false));
    h.step();
}

/// A mouse drag from `a` to `b`, one event per frame.
fn mouse_drag(h: &mut Harness<'static, App>, a: Pos2, b: Pos2) {
    h.event(Event::PointerMoved(a));
    h.event(button(a, true));
    for k in 1..=12 {
        h.event(Event::PointerMoved(a + (b - a) * (k as f32 / 12.0)));
    }
    h.event(button(b, false));
    h.step();
    h.run_steps(2);
}

#[test]
fn dragging_a_row_changes_the_time_order_and_a_handle_moves_a_cut() {
    let scene = geosketch::shell::example_scene();
    let names = event_names(&scene);
    let mut h = harness(app(scene, true));
    settle(&mut h);
    // Drag the youngest row (at the top) onto the oldest one (at the bottom).
    let youngest = h
        .get_by_label(names[names.len() - 1].as_str())
        .rect()
        .center();
    let oldest = h.get_by_label(names[0].as_str()).rect().center();
    mouse_drag(&mut h, youngest, oldest);
    let order = event_names(h.state().editor.scene());
    assert_eq!(order[0], names[names.len() - 1], "{order:?}");
    assert_eq!(h.state().editor.doc().undo_label(), Some("move earlier"));
    // Turn on the east cut and drag its handle on the block towards the west.
    h.get_by_label("View").click();
    h.run_steps(2);
    h.get_by_label("Cut away the east").click();
    settle(&mut h);
    let before = h.state().editor.view.cut_x.unwrap();
    let shown = h.state().frames.shown().unwrap();
    let rect = h.state().view_rect.unwrap();
    let [lx, ly, lz] = h.state().editor.scene().grid.size_m;
    let at = |p: [f64; 3]| {
        let f = shown.project(p).unwrap();
        rect.min + egui::vec2(f[0] as f32 * rect.width(), f[1] as f32 * rect.height())
    };
    let handle = at([before, ly * 0.5, lz * 0.5]);
    let west = at([before - 200.0, ly * 0.5, lz * 0.5]);
    let _ = lx;
    mouse_drag(&mut h, handle, west);
    let after = h.state().editor.view.cut_x.unwrap();
    assert!(
        (after - (before - 200.0)).abs() < 30.0,
        "{before} -> {after}"
    );
    // The handle moves the view, not the scene: nothing to undo.
    assert_eq!(h.state().editor.doc().undo_label(), Some("move earlier"));
}

/// Where a world point is in the view, as fractions of its width and height.
fn on_screen(h: &Harness<'static, App>, world: [f64; 3]) -> [f32; 2] {
    let f = h.state().frames.shown().unwrap().project(world).unwrap();
    [f[0] as f32, f[1] as f32]
}

#[test]
fn the_fault_tool_makes_a_fault_from_a_profile_and_a_trace_and_its_slip_plays() {
    let scene = layered(&[(60.0, 0), (40.0, 1), (40.0, 2)]);
    let mut h = harness(app(scene, true));
    settle(&mut h);
    h.get_by_label("Fault").click();
    h.run_steps(2);
    let (origin, size) = view_origin(&mut h);
    // The profile on the south face: from the top (140 m) at x = 420 down to 10 m at x = 560.
    let profile: Vec<[f32; 2]> = (0..=30)
        .map(|k| {
            let t = f64::from(k) / 30.0;
            on_screen(&h, [420.0 + 140.0 * t, 0.0, 136.0 - 126.0 * t])
        })
        .collect();
    pen_stroke(&mut h, origin, size, &profile);
    assert!(
        h.state().editor.sketcher.context.fault_profile.is_some(),
        "the profile waits for its trace"
    );
    h.run_steps(60);
    // The trace on top, south to north through the middle.
    let trace: Vec<[f32; 2]> = (0..=30)
        .map(|k| on_screen(&h, [500.0, 150.0 + 700.0 * f64::from(k) / 30.0, 140.0]))
        .collect();
    pen_stroke(&mut h, origin, size, &trace);
    let scene = h.state().editor.scene().clone();
    let Some(EventKind::Fault(fault)) = scene.events.last().map(|e| &e.kind) else {
        panic!("no fault: {:?}", scene.events.last());
    };
    assert!(fault.profile.len() >= 2);
    assert!(fault.profile.windows(2).all(|w| w[1][0] > w[0][0]));
    let summary = geosketch_core::fault::FaultSurface::new(fault).summary();
    assert_eq!(summary.kind.name(), "normal", "{summary:?}");
    assert!((summary.heave_m - 40.0).abs() < 1e-6);
    // Its row selects it; the strip names it and offers the slip.
    let uid = scene.events.last().unwrap().uid;
    h.state_mut().editor.select(Some(uid));
    h.run_steps(2);
    h.get_by_label_contains("normal, dip");
    // Playing the slip as the slider does, through zero to up the dip: each step
    // re-evaluates and redraws.
    let n = fault.slip_m[0].hypot(fault.slip_m[1]);
    let dir = [fault.slip_m[0] / n, fault.slip_m[1] / n];
    for slip in [20.0, 0.0, -20.0, -60.0] {
        h.state_mut().editor.edit_event(uid, "slip", |k| {
            if let EventKind::Fault(f) = k {
                f.slip_m = [dir[0] * slip, dir[1] * slip];
            }
        });
        settle(&mut h);
    }
    let scene = h.state().editor.scene();
    let Some(EventKind::Fault(fault)) = scene.events.last().map(|e| &e.kind) else {
        panic!();
    };
    let summary = geosketch_core::fault::FaultSurface::new(fault).summary();
    // Up a 43-degree dip: a thrust, the hanging wall raised.
    assert_eq!(summary.kind.name(), "thrust", "{summary:?}");
    assert!(summary.throw_m > 0.0);
    assert_eq!(h.state().editor.doc().undo_label(), Some("slip"));
    // The pad sets the slip as a map-view vector: dragged along the trace, strike-slip.
    let (a, b) = (fault.trace.points[0], *fault.trace.points.last().unwrap());
    let along = egui::vec2((b.x - a.x) as f32, -(b.y - a.y) as f32).normalized();
    let pad = h.get_by_label("Slip in map view").rect().center();
    let undo_steps = h.state().editor.doc().undo_depth();
    // While the pad is dragged its frames may be previews; let go, they are not.
    let mut previewing = Vec::new();
    mouse_drag_watched(&mut h, pad, pad + along * 30.0, |h| {
        previewing.push(h.state().editor.previewing());
    });
    assert!(previewing.iter().any(|&p| p), "{previewing:?}");
    assert!(!h.state().editor.previewing());
    let scene = h.state().editor.scene();
    let Some(EventKind::Fault(fault)) = scene.events.last().map(|e| &e.kind) else {
        panic!();
    };
    let summary = geosketch_core::fault::FaultSurface::new(fault).summary();
    assert_eq!(summary.kind.name(), "strike-slip", "{fault:?}");
    assert_eq!(
        h.state().editor.doc().undo_depth(),
        undo_steps + 1,
        "one drag, one step"
    );
    let heave = fault.slip_m[0].hypot(fault.slip_m[1]);
    // The frame of the dragged slip on screen before the picture is taken.
    settle(&mut h);
    h.snapshot_options("fault", &tolerant());
    // Drawn over with the pen from one point of the selected trace to another, the trace
    // takes the new line between them; the slip keeps its heading relative to the fault.
    let (origin, size) = view_origin(&mut h);
    let bend: Vec<[f32; 2]> = (0..=30)
        .map(|k| {
            let t = f64::from(k) / 30.0;
            let u = 0.3 + 0.4 * t;
            let bulge = 150.0 * (std::f64::consts::PI * t).sin();
            on_screen(
                &h,
                [a.x + (b.x - a.x) * u + bulge, a.y + (b.y - a.y) * u, 140.0],
            )
        })
        .collect();
    pen_stroke(&mut h, origin, size, &bend);
    let scene = h.state().editor.scene();
    let Some(EventKind::Fault(fault)) = scene.events.last().map(|e| &e.kind) else {
        panic!();
    };
    assert!(
        fault.trace.points.iter().any(|p| p.x > 600.0),
        "{:?}",
        fault.trace
    );
    assert!(fault.trace.points[0].y < 200.0 && fault.trace.points.last().unwrap().y > 800.0);
    assert!((fault.slip_m[0].hypot(fault.slip_m[1]) - heave).abs() < 1e-6);
    assert_eq!(h.state().editor.doc().undo_label(), Some("redraw"));
}

/// The app on `scene` with the section view open on the south face, as a user opens it.
fn on_the_south_face(scene: Scene) -> Harness<'static, App> {
    let mut h = harness(app(scene, true));
    settle(&mut h);
    h.get_by_label("View").click();
    h.run_steps(2);
    h.get_by_label("South face").click();
    settle(&mut h);
    h
}

/// Where a section point `[s, z]` is in the section view, as fractions of the view.
fn on_section(h: &Harness<'static, App>, sz: [f64; 2]) -> [f32; 2] {
    let editor = &h.state().editor;
    let view = editor.section.expect("the section view is open");
    let viewport = editor.viewport_pt;
    let p = view.to_screen(sz, viewport, editor.scene().grid.size_m[2]);
    [(p[0] / viewport[0]) as f32, (p[1] / viewport[1]) as f32]
}

#[test]
fn an_arrow_drawn_on_the_south_face_lies_on_it_and_shows_in_the_block_too() {
    let scene = geosketch::shell::example_scene();
    let mut h = on_the_south_face(scene.clone());
    h.get_by_label("Annotate").click();
    h.run_steps(2);
    let (origin, size) = view_origin(&mut h);
    let [lx, _, _] = scene.grid.size_m;
    let line: Vec<[f32; 2]> = (0..20)
        .map(|k| on_section(&h, [lx * (0.2 + 0.5 * f64::from(k) / 19.0), 15.0]))
        .collect();
    pen_stroke(&mut h, origin, size, &line);
    let drawn = &h.state().editor.scene().annotations;
    assert_eq!(drawn.len(), 1);
    for p in &drawn[0].points {
        assert!(
            p[1].abs() < 1e-6 && (p[2] - 15.0).abs() < 1.0,
            "on the south face: {p:?}"
        );
    }
    let placed = h.state_mut().editor.placed_annotations();
    assert!(placed[0].iter().all(Option::is_some), "seen in the section");
    // Back in the block, seen from the south-east: on the south face, in view.
    h.get_by_label("Block").click();
    h.run_steps(2);
    let placed = h.state_mut().editor.placed_annotations();
    assert!(
        placed[0].iter().all(Option::is_some),
        "seen on the block: {placed:?}"
    );
}

/// Guided texturing in the app: on the south face, a stroke with the Guide tool on the
/// limestone leans its pattern; a second one makes top and bottom guides; undo takes the pair
/// back to the direction, and *Remove guide* takes the guide away.
#[test]
fn guides_drawn_on_a_layer_in_the_section_steer_its_pattern() {
    let scene = geosketch_core::json::scene_from_json(
        r##"{"geosketch": 1, "grid": {"columns": [64, 64], "size": [1000.0, 1000.0, 200.0]},
          "materials": [{"name": "sand", "color": "#d9b45e", "lithology": "sandstone"},
                        {"name": "lime", "color": "#d9d4c0", "lithology": "limestone", "pattern_scale": 1.5}],
          "events": [{"kind": "layer", "thickness": 60, "material": "sand"},
                     {"kind": "layer", "thickness": 90, "material": "lime"}]}"##,
    )
    .unwrap();
    let mut h = on_the_south_face(scene);
    h.get_by_label("Guide").click();
    h.run_steps(2);
    let (origin, size) = view_origin(&mut h);
    let line = |h: &Harness<'static, App>, a: [f64; 2], b: [f64; 2]| -> Vec<[f32; 2]> {
        (0..=20)
            .map(|k| {
                let t = f64::from(k) / 20.0;
                on_section(h, [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t])
            })
            .collect()
    };
    let stroke = line(&h, [200.0, 70.0], [800.0, 110.0]);
    pen_stroke(&mut h, origin, size, &stroke);
    let lime = h.state().editor.scene().events[1].uid;
    let guides = h.state().editor.scene().guides.clone();
    assert_eq!(guides.len(), 1, "{:?}", h.state().messages);
    assert_eq!(guides[0].event, lime);
    assert_eq!(guides[0].curves.len(), 1);
    let c = &guides[0].curves[0];
    assert!(
        (c[0][0] - 200.0).abs() < 5.0 && (c[c.len() - 1][1] - 110.0).abs() < 3.0,
        "{c:?}"
    );
    h.run_steps(2);
    h.get_by_label_contains("runs along the stroke");
    // The second stroke, near the layer's top: the pair.
    let stroke = line(&h, [150.0, 140.0], [850.0, 135.0]);
    pen_stroke(&mut h, origin, size, &stroke);
    let guides = h.state().editor.scene().guides.clone();
    assert_eq!(guides.len(), 1);
    assert!(guides[0].is_pair());
    assert!(
        guides[0].curves[0][0][1] > 130.0,
        "the top first: {:?}",
        guides[0].curves
    );
    assert_eq!(
        h.state().editor.doc().undo_label(),
        Some("pattern top and bottom guides")
    );
    settle(&mut h);
    h.snapshot_options("guides", &tolerant());
    h.state_mut().editor.undo();
    assert_eq!(h.state().editor.scene().guides[0].curves.len(), 1);
    h.state_mut().editor.redo();
    assert!(h.state().editor.scene().guides[0].is_pair());
    h.run_steps(2);
    h.get_by_label("Remove guide").click();
    h.run_steps(2);
    assert!(h.state().editor.scene().guides.is_empty());
    // A stroke in the air above the ground guides nothing and says why.
    let stroke = line(&h, [200.0, 180.0], [800.0, 190.0]);
    pen_stroke(&mut h, origin, size, &stroke);
    assert!(h.state().editor.scene().guides.is_empty());
}

/// Paper A in the app: open the south face, draw three boundaries bottom to top and a fold
/// over the top one, go back to the block, and find the layers there.
#[test]
fn boundaries_and_a_fold_drawn_on_the_south_face_make_the_layers_of_the_block() {
    let mut h = on_the_south_face(empty_scene());
    let (origin, size) = view_origin(&mut h);
    let len = h.state().editor.section.unwrap().section.length_m();
    let boundary = |z0: f64, amplitude: f64| -> Vec<[f64; 2]> {
        (0..=50)
            .map(|k| {
                let s = len * (0.02 + 0.96 * f64::from(k) / 50.0);
                [s, z0 + amplitude * (s / len * std::f64::consts::TAU).sin()]
            })
            .collect()
    };
    for (k, (z0, amplitude)) in [(60.0, 10.0), (110.0, -15.0), (150.0, 8.0)]
        .into_iter()
        .enumerate()
    {
        let points: Vec<[f32; 2]> = boundary(z0, amplitude)
            .iter()
            .map(|p| on_section(&h, *p))
            .collect();
        pen_stroke(&mut h, origin, size, &points);
        h.run_steps(40);
        let scene = h.state().editor.scene();
        assert_eq!(scene.events.len(), k + 1, "{:?}", h.state().messages);
        assert!(
            matches!(&scene.events[k].kind, EventKind::Horizon(x) if x.rule == geosketch_core::event::HorizonRule::Deposit),
            "{:?}",
            scene.events[k].kind
        );
    }
    settle(&mut h);
    // The fold over the top boundary: up 40 m in the middle of s = 300..700.
    h.get_by_label("Fold").click();
    h.run_steps(2);
    let (origin, size) = view_origin(&mut h);
    let top = |s: f64| 150.0 + 8.0 * (s / len * std::f64::consts::TAU).sin();
    let fold: Vec<[f32; 2]> = (0..=40)
        .map(|k| {
            let t = f64::from(k) / 40.0;
            let s = 300.0 + 400.0 * t;
            on_section(&h, [s, top(s) + 40.0 * (std::f64::consts::PI * t).sin()])
        })
        .collect();
    pen_stroke(&mut h, origin, size, &fold);
    let scene = h.state().editor.scene().clone();
    assert!(
        matches!(
            scene.events.last().map(|e| &e.kind),
            Some(EventKind::Fold(_))
        ),
        "{:?}",
        scene.events.last()
    );
    settle(&mut h);
    h.snapshot_options("section", &tolerant());
    // The top boundary took the stroke's shape; the layers below moved with it.
    let model = geosketch_core::Model::new(scene.clone()).unwrap();
    let column = model.column_at(500.0, 10.0).unwrap();
    let tops: Vec<f64> = column.iter().map(|iv| f64::from(iv.top)).collect();
    assert_eq!(tops.len(), 3, "{tops:?}");
    assert!((tops[2] - (top(500.0) + 40.0)).abs() < 4.0, "{tops:?}");
    // Back to the block: the layers run through it.
    h.get_by_label("Block").click();
    settle(&mut h);
    assert!(h.state().editor.section.is_none());
    let far = model.column_at(500.0, 990.0).unwrap();
    assert_eq!(
        far.len(),
        3,
        "the section's layers are extruded across the block"
    );
    h.snapshot_options("section-block", &tolerant());
}

/// A photo of an outcrop behind the south face: imported through the dialog (a damaged one
/// refused with the reason, the scene unchanged), drawn in the section, saved in `.gsk` and
/// beside scene JSON, and placed by typing its extent.
#[test]
fn a_photo_behind_the_section_is_imported_placed_and_saved() {
    let dir = temp_dir("photo");
    // A "photo": bands of colour like beds, 300 x 90 pixels.
    let photo = image::RgbImage::from_fn(300, 90, |_, y| {
        let band = [[200, 170, 90], [120, 130, 100], [150, 180, 200]][(y / 30) as usize];
        image::Rgb(band)
    });
    photo.save(dir.join("outcrop.jpg")).unwrap();
    std::fs::write(
        dir.join("broken.jpg"),
        [0xFF, 0xD8, 0xFF, 0xE0, 0, 16, b'J'],
    )
    .unwrap();
    let mut h = on_the_south_face(empty_scene());
    through_dialog(&mut h, "Photo...", &dir, "broken.jpg", "Import photo");
    match &h.state().dialog {
        Some(Dialog::File(d)) => assert!(
            d.error.as_deref().is_some_and(|e| e.contains("broken.jpg")),
            "{:?}",
            d.error
        ),
        other => panic!("the dialog should stay open with the error: {other:?}"),
    }
    assert!(h.state().editor.scene().backdrops.is_empty());
    h.get_by_label("Cancel").click();
    h.run_steps(2);
    through_dialog(&mut h, "Photo...", &dir, "outcrop.jpg", "Import photo");
    assert!(h.state().dialog.is_none(), "{:?}", h.state().dialog);
    let scene = h.state().editor.scene().clone();
    assert_eq!(scene.backdrops.len(), 1);
    // As wide as the section at the photo's aspect: 1000 m by 300 m.
    assert_eq!(scene.backdrops[0].rect, [0.0, 0.0, 1000.0, 300.0]);
    settle(&mut h);
    h.snapshot_options("section-photo", &tolerant());
    for name in ["traced.gsk", "traced.json"] {
        h.state_mut().editor.save_as(&dir.join(name)).unwrap();
        assert_eq!(
            geosketch_core::file::load_scene(&dir.join(name)).unwrap(),
            scene
        );
    }
    // Placing it by its extent is one undo step.
    h.state_mut()
        .editor
        .edit_backdrop(0, "place photo", |b| b.rect = [100.0, 20.0, 900.0, 260.0]);
    h.state_mut().editor.end_merge();
    assert_eq!(
        h.state().editor.scene().backdrops[0].rect,
        [100.0, 20.0, 900.0, 260.0]
    );
    h.state_mut().editor.undo();
    assert_eq!(h.state().editor.scene(), &scene);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The legend tab: every material the layers use, youngest at the top, with its lithology and
/// pattern; the bar of height colours when the top is coloured by height.
#[test]
fn the_legend_lists_the_materials_oldest_at_the_bottom() {
    let scene = geosketch::shell::example_scene();
    let mut h = harness(app(scene.clone(), true));
    settle(&mut h);
    h.get_by_label("Legend").click();
    h.run_steps(2);
    let entries = geosketch_core::legend::entries(&scene);
    assert!(entries.len() >= 2);
    // Each entry's name, in the legend's order from the top down (the legend is the
    // rightmost place a material's name is shown).
    let tops: Vec<f32> = entries
        .iter()
        .map(|e| {
            let rows: Vec<egui::Rect> = h.get_all_by_label(&e.name).map(|n| n.rect()).collect();
            let rightmost = rows
                .iter()
                .max_by(|a, b| a.left().total_cmp(&b.left()))
                .unwrap();
            rightmost.top()
        })
        .collect();
    assert!(tops.windows(2).all(|w| w[0] < w[1]), "{tops:?}");
    assert!(h.query_by_label("Height of the top").is_none());
    h.state_mut().editor.view.height_colours = true;
    settle(&mut h);
    assert!(h.query_by_label("Height of the top").is_some());
    h.snapshot_options("legend", &tolerant());
}

#[test]
fn a_copy_edited_elsewhere_merges_through_open_or_import_and_merge() {
    use geosketch_core::file::{load_mergeable, save_mergeable};
    use geosketch_core::merge::ReplicaId;
    let dir = temp_dir("merge");
    let mut h = harness(app(geosketch::shell::example_scene(), false));
    h.run_steps(2);
    through_dialog(&mut h, "Save as", &dir, "sketch.gsk", "Save file");
    // The tablet takes a copy to the outcrop and adds a layer there.
    let mut tablet = load_mergeable(&dir.join("sketch.gsk"), ReplicaId(77)).unwrap();
    let mut s = tablet.scene().clone();
    let top = s.events.len();
    s.insert(
        top,
        Some("seen at the outcrop".into()),
        s.events[0].kind.clone(),
    );
    tablet.commit(&s);
    save_mergeable(&dir.join("tablet.gsk"), &tablet).unwrap();
    // Meanwhile the laptop renames the oldest event.
    h.state_mut().editor.edit_scene("rename", |s| {
        s.events[0].name = Some("basement".into());
    });
    // Opening the tablet's file asks; merging keeps both edits.
    through_dialog(&mut h, "Open", &dir, "tablet.gsk", "Open file");
    assert!(
        matches!(h.state().dialog, Some(Dialog::OpenCopy(..))),
        "{:?}",
        h.state().dialog
    );
    h.run_steps(2);
    h.get_by_label("Merge into this scene").click();
    h.run_steps(2);
    let names = event_names(h.state().editor.scene());
    assert!(
        names.contains(&"seen at the outcrop".to_string()),
        "{names:?}"
    );
    assert_eq!(
        h.state().editor.scene().events[0].name.as_deref(),
        Some("basement")
    );
    assert!(h.state().editor.doc().is_unsaved());
    let said = h.state().messages.last().map(|m| m.text.clone());
    assert!(
        said.as_deref().is_some_and(|t| t.contains("Merged")),
        "{said:?}"
    );
    // Undo takes back the laptop's own rename, not the tablet's layer.
    h.get_by_label("Undo").click();
    h.run_steps(2);
    let scene = h.state().editor.scene().clone();
    assert_ne!(scene.events[0].name.as_deref(), Some("basement"));
    assert!(event_names(&scene).contains(&"seen at the outcrop".to_string()));
    // Import and merge of the same copy again brings nothing new.
    through_dialog(&mut h, "Import and merge", &dir, "tablet.gsk", "Merge file");
    assert!(h.state().dialog.is_none(), "{:?}", h.state().dialog);
    assert_eq!(h.state().editor.scene(), &scene);
    let said = h.state().messages.last().map(|m| m.text.clone());
    assert!(
        said.as_deref()
            .is_some_and(|t| t.contains("nothing to merge")),
        "{said:?}"
    );
    // The file as saved before brings nothing new: it just opens.
    through_dialog(&mut h, "Open", &dir, "sketch.gsk", "Open file");
    assert!(h.state().dialog.is_none(), "{:?}", h.state().dialog);
    assert!(!event_names(h.state().editor.scene()).contains(&"seen at the outcrop".to_string()));
    // A copy with new edits may also open on its own.
    through_dialog(&mut h, "Open", &dir, "tablet.gsk", "Open file");
    h.run_steps(2);
    h.get_by_label("Open on its own").click();
    h.run_steps(2);
    assert_eq!(
        h.state().editor.doc().path(),
        Some(dir.join("tablet.gsk").as_path())
    );
    assert_eq!(h.state().editor.scene(), tablet.scene());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs frames of both apps until `done` holds for them (or 20 s pass).
fn run_both_until(
    a: &mut Harness<'static, App>,
    b: &mut Harness<'static, App>,
    what: &str,
    done: impl Fn(&App, &App) -> bool,
) {
    let start = std::time::Instant::now();
    while !done(a.state(), b.state()) {
        assert!(
            start.elapsed() < std::time::Duration::from_secs(20),
            "never: {what}; {:?} / {:?}",
            a.state().live.as_ref().map(|l| l.log()),
            b.state().live.as_ref().map(|l| l.log())
        );
        a.run_steps(1);
        b.run_steps(1);
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

#[test]
fn a_scene_shared_from_one_app_is_joined_by_another_and_edits_go_both_ways() {
    use geosketch::sync::live::Role;
    let mut teacher = harness(app(geosketch::shell::example_scene(), false));
    let mut student = harness(app(empty_scene(), false));
    teacher.state_mut().share.listen = Some("127.0.0.1:0".into());
    teacher.run_steps(2);
    teacher.get_by_label("Share").click();
    teacher.run_steps(2);
    teacher.get_by_label("Start sharing").click();
    teacher.run_steps(2);
    let Some(Role::Host { address, code, .. }) =
        teacher.state().live.as_ref().map(|l| l.role.clone())
    else {
        panic!("not sharing: {:?}", teacher.state().share.error)
    };
    assert!(address.starts_with("ws://127.0.0.1:"), "{address}");
    assert!(teacher.query_by_label(&code).is_some(), "the code is shown");
    // A wrong code is refused, and the student's scene stays.
    student.get_by_label("Share").click();
    student.run_steps(2);
    student.state_mut().share.address = address.trim_start_matches("ws://").into();
    student.state_mut().share.code = "0000-0000".into();
    student.get_by_label("Join").click();
    run_both_until(&mut teacher, &mut student, "the refusal", |_, s| {
        s.share.error.is_some()
    });
    let refused = student.state().share.error.clone().unwrap();
    assert!(refused.contains("pairing code"), "{refused}");
    assert!(student.state().live.is_none());
    assert_eq!(student.state().editor.scene(), &empty_scene());
    // The right code: the student gets the teacher's scene.
    student.state_mut().share.code = code.clone();
    student.run_steps(2);
    student.get_by_label("Join").click();
    run_both_until(&mut teacher, &mut student, "the joined scene", |t, s| {
        !s.share.waiting && s.editor.scene() == t.editor.scene()
    });
    run_both_until(&mut teacher, &mut student, "two devices listed", |t, s| {
        t.live.as_ref().is_some_and(|l| l.devices().len() == 2)
            && s.live.as_ref().is_some_and(|l| l.devices().len() == 2)
    });
    // The teacher renames a layer; the student adds one: both see both.
    teacher.state_mut().editor.edit_scene("rename", |s| {
        s.events[0].name = Some("basement".into());
    });
    student.state_mut().editor.edit_scene("add", |s| {
        let kind = s.events[0].kind.clone();
        s.insert(s.events.len(), Some("student's layer".into()), kind);
    });
    run_both_until(
        &mut teacher,
        &mut student,
        "both edits everywhere",
        |t, s| {
            let names = event_names(t.editor.scene());
            names.contains(&"basement".to_string())
                && names.contains(&"student's layer".to_string())
                && s.editor.scene() == t.editor.scene()
        },
    );
    // Undo on the student takes back the student's own layer only, everywhere.
    student.get_by_label("Undo").click();
    run_both_until(&mut teacher, &mut student, "the undo everywhere", |t, s| {
        let names = event_names(t.editor.scene());
        !names.contains(&"student's layer".to_string())
            && names.contains(&"basement".to_string())
            && s.editor.scene() == t.editor.scene()
    });
    // A river the student is drawing shows on the teacher's screen before the pen lifts;
    // once it lifts, the river is in both scenes and the drawing is gone.
    student.state_mut().share.open = false;
    student.get_by_label("River").click();
    student.run_steps(2);
    let (origin, size) = view_origin(&mut student);
    let line = wavy_line();
    let n = teacher.state().editor.scene().events.len();
    pen_part(&mut student, origin, size, &line[..40], true, false);
    run_both_until(
        &mut teacher,
        &mut student,
        "the stroke in progress shown",
        |t, _| {
            let shown = t.editor.shown_scene();
            shown.events.len() == n + 1 && matches!(shown.events[n].kind, EventKind::River(_))
        },
    );
    assert_eq!(
        teacher.state().editor.scene().events.len(),
        n,
        "not committed yet"
    );
    pen_part(&mut student, origin, size, &line[40..], false, true);
    run_both_until(&mut teacher, &mut student, "the river committed", |t, s| {
        t.editor.scene().events.len() == n + 1
            && t.editor.remote_drawings.is_empty()
            && s.editor.scene() == t.editor.scene()
    });
    // The teacher puts a photo behind the south face and forks a second interpretation: the
    // student gets both, and stays on the first; an edit in the fork stays in the fork.
    teacher.state_mut().editor.edit_scene("photo", |s| {
        let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
        png.resize(100_000, 3);
        s.backdrops.push(geosketch_core::backdrop::Backdrop {
            section: geosketch_core::section::Section {
                from: [0.0, 0.0],
                to: [s.grid.size_m[0], 0.0],
            },
            name: "outcrop.png".into(),
            bytes: png.into(),
            rect: [0.0, 0.0, 500.0, 100.0],
            opacity: 0.8,
        });
    });
    teacher.state_mut().editor.fork("Channel");
    teacher.state_mut().editor.edit_scene("fork rename", |s| {
        s.events[0].name = Some("channel floor".into());
    });
    run_both_until(
        &mut teacher,
        &mut student,
        "the photo and the fork",
        |t, s| {
            let fork = t.editor.doc().copy().open_alternative();
            let theirs = s.editor.doc().alternative_scene(fork);
            s.editor.scene().backdrops.len() == 1 && theirs.as_ref() == Some(t.editor.scene())
        },
    );
    let list = student.state().editor.doc().alternatives();
    assert_eq!(list.len(), 2);
    assert!(list[0].open, "the student stays on the main line");
    assert_eq!(
        student.state().editor.scene().events[0].name.as_deref(),
        Some("basement")
    );
    // Leaving keeps the scene open on the student's side.
    student.get_by_label("Sharing").click();
    student.run_steps(2);
    student.get_by_label("Leave").click();
    student.run_steps(2);
    assert!(student.state().live.is_none());
    assert!(event_names(student.state().editor.scene()).contains(&"basement".to_string()));
    teacher.get_by_label("Stop sharing").click();
    teacher.run_steps(2);
    assert!(teacher.state().live.is_none());
}

/// A teacher forks the example into a second interpretation, changes it, shows the two side
/// by side, goes back to the first (whose undo history is its own), and saves both in one
/// file.
#[test]
fn interpretations_fork_switch_and_show_side_by_side() {
    let dir = temp_dir("interpretations");
    let scene = geosketch::shell::example_scene();
    let n = scene.events.len();
    let mut h = harness(app(scene, true));
    settle(&mut h);
    h.get_by_label("Interpretation: Main").click();
    h.run_steps(2);
    h.get_by_label("Fork...").click();
    h.run_steps(2);
    h.get_by_label("Fork").click();
    h.run_steps(2);
    let names = |h: &Harness<'static, App>| -> Vec<(String, bool)> {
        let list = h.state().editor.doc().alternatives();
        list.into_iter().map(|a| (a.name, a.open)).collect()
    };
    assert_eq!(
        names(&h),
        [
            ("Main".to_string(), false),
            ("Alternative 2".to_string(), true)
        ]
    );
    // The fork loses its youngest event; the main line keeps it.
    h.state_mut().editor.edit_scene("remove", |s| {
        s.remove_event(s.events.len() - 1);
    });
    assert_eq!(h.state().editor.scene().events.len(), n - 1);
    h.get_by_label("Beside").click();
    settle(&mut h);
    let beside = h.state().frames.beside().expect("a view beside");
    assert_eq!(beside.name, "Main");
    assert!(beside.texture.is_some(), "the view beside was drawn");
    h.snapshot_options("interpretations-beside", &tolerant());
    // Opening the main line: the two swap sides, and its history is its own.
    h.get_by_label("Main").click();
    h.run_steps(2);
    assert_eq!(names(&h)[0], ("Main".to_string(), true));
    assert_eq!(h.state().editor.scene().events.len(), n);
    settle(&mut h);
    assert_eq!(
        h.state().frames.beside().map(|b| b.name.clone()).as_deref(),
        Some("Alternative 2")
    );
    assert_eq!(h.state().editor.doc().undo_label(), None);
    h.get_by_label("Alternative 2").click();
    h.run_steps(2);
    assert_eq!(h.state().editor.doc().undo_label(), Some("remove"));
    // One file keeps both; it opens on the one saved open.
    through_dialog(&mut h, "Save as", &dir, "two.gsk", "Save file");
    let back = Document::open(&dir.join("two.gsk")).unwrap();
    let list: Vec<String> = back.alternatives().into_iter().map(|a| a.name).collect();
    assert_eq!(list, ["Main", "Alternative 2"]);
    assert_eq!(back.scene().events.len(), n - 1);
    let main = back.alternatives()[0].id;
    assert_eq!(back.alternative_scene(main).unwrap().events.len(), n);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A mouse drag from `a` to `b`, swinging across once, a frame for each step, each move with
/// the pen axes `axes` beside it as an X11 tablet gives them (none: a mouse).
fn tablet_drag(h: &mut Harness<'static, App>, a: Pos2, b: Pos2, axes: geosketch_platform::PenAxes) {
    let at = |h: &mut Harness<'static, App>, p: Pos2| {
        let app = h.state_mut();
        app.pen_moves = vec![(p, axes)];
        app.pen_now = axes;
        h.event(Event::PointerMoved(p));
    };
    at(h, a);
    h.step();
    h.event(button(a, true));
    h.step();
    for k in 1..=16 {
        let t = k as f32 / 16.0;
        at(
            h,
            a + (b - a) * t + egui::vec2(0.0, 25.0 * (std::f32::consts::TAU * t).sin()),
        );
        h.step();
    }
    h.event(button(b, false));
    h.step();
    let app = h.state_mut();
    app.pen_moves.clear();
    app.pen_now = Default::default();
    h.run_steps(2);
}

/// The pressures along the youngest river's first path.
fn river_pressures(app: &App) -> Vec<Option<f64>> {
    let events = &app.editor.scene().events;
    let Some(EventKind::River(river)) = events.last().map(|e| &e.kind) else {
        panic!("no river: {:?}", app.messages);
    };
    river.paths[0].points.iter().map(|p| p.pressure).collect()
}

#[test]
fn an_x11_tablets_pressure_reaches_the_stroke_and_the_pen_page_shapes_it() {
    let dir = temp_dir("pen-settings");
    std::fs::write(dir.join("pen.json"), r#"{"curve": "Soft"}"#).unwrap();
    let mut started = App::start(geosketch::shell::Options {
        data_dir: Some(dir.clone()),
        ..Default::default()
    });
    // The settings kept by the last start apply, and a change is kept for the next.
    assert_eq!(started.pen.curve, geosketch_input::PressureCurve::Soft);
    let mut pen = started.pen;
    pen.from_speed = false;
    started.set_pen(pen);
    let kept = std::fs::read_to_string(dir.join("pen.json")).unwrap();
    assert_eq!(
        geosketch::shell::pen::PenSettings::from_json(&kept).unwrap(),
        pen
    );
    drop(started);
    let mut h = harness(app(empty_scene(), false));
    h.get_by_label("River").click();
    h.run_steps(2);
    let (origin, size) = view_origin(&mut h);
    let (a, b) = (
        origin + size * egui::vec2(0.2, 0.45),
        origin + size * egui::vec2(0.8, 0.55),
    );
    let pen = |p: f32| geosketch_platform::PenAxes {
        pressure: Some(p),
        tilt: Some([0.3, -0.2]),
    };
    // The pen's pressure, as the tablet's axes give it, along the whole river.
    tablet_drag(&mut h, a, b, pen(0.8));
    let linear = river_pressures(h.state());
    // Each river is taken away again, so that the next is not drawn from it (a branch).
    h.state_mut().editor.undo();
    assert!(linear.len() > 3);
    assert!(
        linear
            .iter()
            .all(|p| p.is_some_and(|p| (p - 0.8).abs() < 0.02)),
        "{linear:?}"
    );
    // The Pen page: a firmer curve gives less for the same press.
    h.get_by_label("Pen").click();
    h.run_steps(2);
    h.get_by_label("Firm").click();
    h.run_steps(2);
    assert_eq!(h.state().pen.curve, geosketch_input::PressureCurve::Firm);
    tablet_drag(&mut h, a, b, pen(0.8));
    let firm = river_pressures(h.state());
    h.state_mut().editor.undo();
    let want = 0.8f64.powf(f64::from(geosketch_input::PressureCurve::Firm.gamma()));
    assert!(
        firm.iter()
            .all(|p| p.is_some_and(|p| (p - want).abs() < 0.02)),
        "{firm:?}"
    );
    // A mouse gives none: with pressure from speed off the river has none.
    h.get_by_label("Pressure from speed").click();
    h.run_steps(2);
    assert!(!h.state().pen.from_speed);
    assert!(
        !h.state()
            .editor
            .sketcher
            .router()
            .stroke_settings()
            .pressure
            .simulate
    );
    tablet_drag(&mut h, a, b, Default::default());
    assert!(river_pressures(h.state()).iter().all(Option::is_none));
    assert_eq!(h.state().editor.scene().events.len(), 1);

    // The strip: a pen's touch with force, an X11 pen, a mouse, each read as it comes.
    let strip = h.get_by_label("Pen test strip").rect();
    let (s0, s1) = (
        strip.left_center() + egui::vec2(30.0, -20.0),
        strip.right_center() - egui::vec2(30.0, -20.0),
    );
    for k in 0..=8 {
        let phase = match k {
            0 => TouchPhase::Start,
            8 => TouchPhase::End,
            _ => TouchPhase::Move,
        };
        h.event(Event::Touch {
            device_id: TouchDeviceId(1),
            id: TouchId(7),
            phase,
            pos: s0 + (s1 - s0) * (k as f32 / 8.0),
            force: Some(0.7),
        });
        h.step();
    }
    h.run_steps(2);
    let read = |raw: f32| {
        let p = h.state().pen.pressure().shape(raw);
        format!("Pressure {p:.2}, from the pen's {raw:.2}")
    };
    let touched = read(0.7);
    assert!(
        h.query_by_label_contains(&touched).is_some(),
        "the strip does not read the touch's force as {touched}"
    );
    let pressed = read(0.5);
    tablet_drag(&mut h, s0, s1, pen(0.5));
    assert!(h.query_by_label_contains(&pressed).is_some(), "{pressed}");
    tablet_drag(&mut h, s0, s1, Default::default());
    assert!(
        h.query_by_label_contains("gives no pressure, and pressure from speed is off")
            .is_some()
    );
    // The strip took those strokes: the view did not.
    assert_eq!(h.state().editor.scene().events.len(), 1);
    h.snapshot_options("pen", &tolerant());
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn materials_and_compaction_are_edited_with_the_pen() {
    let mut h = harness(app(geosketch::shell::example_scene(), false));
    let before = h.state().editor.scene().clone();
    let mud = before
        .materials
        .iter()
        .position(|m| m.name == "mudstone")
        .unwrap();
    h.get_by_label("Legend").click();
    h.run_steps(2);
    h.get_all_by_label("mudstone")
        .last()
        .unwrap()
        .click_accesskit();
    h.run_steps(2);
    // A colour swatch, the lithology, its own compaction.
    h.get_by_label("Colour #6a7a52").click_accesskit();
    h.run_steps(2);
    let m = |h: &Harness<'static, App>| h.state().editor.scene().materials[mud].clone();
    assert_eq!(m(&h).color.0, [0x6a, 0x7a, 0x52]);
    h.get_by_label("Its own compaction").click_accesskit();
    h.run_steps(2);
    let shale = geosketch_core::compaction::default_athy(m(&h).lithology);
    assert_eq!(m(&h).athy, shale.or(Some([0.5, 0.3])));
    // Renamed by typing; a name another material has is refused and said.
    let name = h.get_all_by_label("Name").next().unwrap();
    name.focus();
    h.run_steps(2);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.event(Event::Text("overbank mud".into()));
    h.run_steps(2);
    h.key_press(egui::Key::Enter);
    h.run_steps(2);
    let named: Vec<String> = h
        .state()
        .editor
        .scene()
        .materials
        .iter()
        .map(|m| m.name.clone())
        .collect();
    assert!(named.iter().any(|n| n == "overbank mud"), "{named:?}");
    // A new material, then compaction switched on and made elastic.
    let count = h.state().editor.scene().materials.len();
    h.get_by_label("Add material").click_accesskit();
    h.run_steps(2);
    assert_eq!(h.state().editor.scene().materials.len(), count + 1);
    h.get_by_label("Layers compact under burial")
        .click_accesskit();
    h.run_steps(2);
    h.get_by_label("Elastic").click_accesskit();
    h.run_steps(2);
    let c = h.state().editor.scene().compaction.unwrap();
    assert_eq!(c.mode, geosketch_core::compaction::CompactionMode::Elastic);
    h.snapshot_options("materials", &tolerant());
    assert_eq!(c.strength, 1.0);
    // Each was an undo step: undoing them all gives the scene back.
    for _ in 0..6 {
        h.get_by_label("Undo").click_accesskit();
        h.run_steps(2);
    }
    assert_eq!(h.state().editor.scene(), &before);
}

#[test]
fn a_first_river_reads_as_a_river_and_an_open_channel_is_one_tap_away() {
    let mut h = harness(app(geosketch::shell::example_scene(), true));
    settle(&mut h);
    h.get_by_label("River").click();
    h.run_steps(2);
    let (origin, size) = view_origin(&mut h);
    let path: Vec<[f32; 2]> = (0..60)
        .map(|k| {
            let t = k as f32 / 59.0;
            [0.3 + 0.4 * t, 0.35 + 0.05 * (t * 7.0).sin()]
        })
        .collect();
    pen_stroke(&mut h, origin, size, &path);
    let fill =
        |h: &Harness<'static, App>| match h.state().editor.scene().events.last().map(|e| &e.kind) {
            Some(EventKind::River(r)) => r.params.fill,
            other => panic!("not a river: {other:?}"),
        };
    let sand = fill(&h).expect("filled with the channel's sand");
    let scene = h.state().editor.scene().clone();
    assert_eq!(
        scene.material(sand).lithology,
        geosketch_core::Lithology::Sandstone
    );
    settle(&mut h);
    h.snapshot_options("first-river", &tolerant());
    // Selected, its path is drawn on the block, on the surface, as a target to over-sketch.
    let uid = scene.events.last().unwrap().uid;
    h.state_mut().editor.select(Some(uid));
    let curves = h.state_mut().editor.selected_curves();
    let Some(EventKind::River(river)) = scene.events.last().map(|e| &e.kind) else {
        unreachable!()
    };
    assert_eq!(curves.len(), 1);
    assert_eq!(curves[0].len(), river.paths[0].points.len());
    let top = scene.grid.size_m[2];
    for (c, p) in curves[0].iter().zip(&river.paths[0].points) {
        assert_eq!([c[0], c[1]], [p.x, p.y]);
        assert!(c[2] > 0.0 && c[2] <= top, "{c:?}");
    }
    settle(&mut h);
    h.snapshot_options("selected-river", &tolerant());
    h.state_mut().editor.select(None);
    // The fill's menu offers the open channel.
    h.get_by_label("Fill").click_accesskit();
    h.run_steps(2);
    h.get_by_label("none (open channel)").click_accesskit();
    h.run_steps(2);
    assert!(h.state().editor.sketcher.params.river_open);
    // Away from the first river (one drawn from it would be its branch).
    let apart: Vec<[f32; 2]> = path.iter().map(|p| [p[0], p[1] + 0.3]).collect();
    pen_stroke(&mut h, origin, size, &apart);
    assert_eq!(fill(&h), None);
}

#[test]
fn a_sequences_colour_ramp_is_set_with_the_pen() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/scenes/river-evolution.json"
    );
    let scene = geosketch_core::file::load_scene(std::path::Path::new(path)).unwrap();
    let uid = scene
        .events
        .iter()
        .find(|e| matches!(e.kind, EventKind::Sequence(_)))
        .unwrap()
        .uid;
    let mut h = harness(app(scene, false));
    h.state_mut().editor.select(Some(uid));
    h.run_steps(2);
    let ramp = |h: &Harness<'static, App>| match kind_of(h, uid) {
        EventKind::Sequence(s) => s.ramp.clone(),
        _ => unreachable!(),
    };
    assert_eq!(ramp(&h).len(), 2);
    h.get_by_label("Graded colours").click_accesskit();
    h.run_steps(2);
    assert!(ramp(&h).is_empty(), "each step its material's colour");
    h.get_by_label("Graded colours").click_accesskit();
    h.run_steps(2);
    h.get_by_label("+").click_accesskit();
    h.run_steps(2);
    let graded = ramp(&h);
    assert_eq!(graded.len(), 3);
    // The steps' layers take the ramp's colours, the first step the first colour.
    let scene = h.state().editor.scene();
    let index = scene.events.iter().position(|e| e.uid == uid).unwrap();
    let colours: Vec<_> = scene
        .layers()
        .iter()
        .filter(|l| l.event == index)
        .map(|l| l.color)
        .collect();
    assert!(colours.len() >= 3, "{colours:?}");
    assert_eq!(colours[0], graded[0]);
    assert_eq!(*colours.last().unwrap(), graded[2]);
    h.snapshot_options("sequence-ramp", &tolerant());
}

#[test]
fn the_map_inset_selects_by_tap_and_a_river_drawn_from_a_river_is_its_branch() {
    let mut scene = layered(&[(60.0, 3), (40.0, 0), (40.0, 1)]);
    let meander: Vec<geosketch_core::stroke::StrokePoint> = (0..=60)
        .map(|k| {
            let x = 50.0 + 900.0 * f64::from(k) / 60.0;
            geosketch_core::stroke::StrokePoint::new(x, 620.0 + 120.0 * (x / 160.0).sin())
        })
        .collect();
    scene.push(
        None,
        EventKind::River(geosketch_core::event::River {
            paths: vec![geosketch_core::stroke::Stroke::new(meander)],
            params: geosketch_core::event::RiverParams {
                width_m: 60.0,
                depth_m: 15.0,
                fill: Some(geosketch_core::MaterialId(0)),
            },
        }),
    );
    let mut h = harness(app(scene, true));
    settle(&mut h);
    let scene = h.state().editor.scene().clone();
    let (uid, path) = scene
        .events
        .iter()
        .find_map(|e| match &e.kind {
            EventKind::River(r) => Some((e.uid, r.paths[0].clone())),
            _ => None,
        })
        .expect("the example has a river");
    let [lx, ly, _] = scene.grid.size_m;
    let inset = h.get_by_label(geosketch::ui::map::LABEL).rect();
    let on_inset = |p: [f64; 2]| {
        egui::pos2(
            inset.min.x + (p[0] / lx) as f32 * inset.width(),
            inset.max.y - (p[1] / ly) as f32 * inset.height(),
        )
    };
    let tap = |h: &mut Harness<'static, App>, at: Pos2| {
        h.event(Event::PointerMoved(at));
        h.event(button(at, true));
        h.step();
        h.event(button(at, false));
        h.run_steps(2);
    };
    // A tap on the river's stroke in the inset selects the river.
    let middle = path.points[path.points.len() / 2].pos();
    tap(&mut h, on_inset(middle));
    assert_eq!(h.state().editor.selected(), Some(uid));
    assert_eq!(h.state().editor.scene().events.len(), scene.events.len());
    // A tap beside every stroke clears it.
    let clear = [[0.05, 0.05], [0.95, 0.05], [0.05, 0.95], [0.95, 0.95]]
        .map(|f| [f[0] * lx, f[1] * ly])
        .into_iter()
        .find(|&p| geosketch::editor::tools::event_at(&scene, p, 60.0).is_none())
        .expect("a corner away from the river");
    tap(&mut h, on_inset(clear));
    assert_eq!(h.state().editor.selected(), None);
    // A stroke begun on the river and drawn away from it joins the river as a branch.
    let k = path.points.len() / 2;
    let (a, b) = (path.points[k - 1].pos(), path.points[k + 1].pos());
    let along = [b[0] - a[0], b[1] - a[1]];
    let n = along[0].hypot(along[1]);
    let mut normal = [-along[1] / n, along[0] / n];
    let to_centre = [lx / 2.0 - middle[0], ly / 2.0 - middle[1]];
    if normal[0] * to_centre[0] + normal[1] * to_centre[1] < 0.0 {
        normal = [-normal[0], -normal[1]];
    }
    h.state_mut().editor.select(Some(uid));
    let heights = h.state_mut().editor.selected_curves();
    h.state_mut().editor.select(None);
    let z = heights[0][k][2];
    let (origin, size) = view_origin(&mut h);
    let branch: Vec<[f32; 2]> = (0..=40)
        .map(|i| {
            let s = f64::from(i) / 40.0;
            let wiggle = 40.0 * (s * 6.0).sin();
            let p = [
                middle[0] + normal[0] * 300.0 * s - normal[1] * wiggle,
                middle[1] + normal[1] * 300.0 * s + normal[0] * wiggle,
            ];
            on_screen(&h, [p[0], p[1], z])
        })
        .collect();
    pen_stroke(&mut h, origin, size, &branch);
    let after = h.state().editor.scene().clone();
    assert_eq!(after.events.len(), scene.events.len(), "no new event");
    let river = after.events.iter().find(|e| e.uid == uid).unwrap();
    let EventKind::River(r) = &river.kind else {
        panic!("{:?}", river.kind)
    };
    assert_eq!(r.paths.len(), 2, "the branch is a path of the river");
    let start = r.paths[1].points[0].pos();
    let on_path = path.nearest(start, false).unwrap().distance_m;
    assert!(
        on_path < 0.01,
        "the branch starts on the river's centreline: {on_path}"
    );
    assert_eq!(h.state().editor.doc().undo_label(), Some("river branch"));
    // Selected from the inset, the river and its branch are marked there.
    tap(&mut h, on_inset(middle));
    assert_eq!(h.state().editor.selected(), Some(uid));
    settle(&mut h);
    h.snapshot_options("map-inset", &tolerant());
    // Undo takes the branch away in one step.
    h.state_mut().editor.undo();
    let EventKind::River(r) = kind_of(&h, uid) else {
        unreachable!()
    };
    assert_eq!(r.paths.len(), 1);
}

/// *Import terrain*: an elevation model becomes the ground of an empty scene, the box its
/// extent, in one undo step; a damaged one keeps the dialog open with the reason; a scene
/// saved as JSON writes the model beside it, and opens again as it was.
#[test]
fn an_elevation_model_imported_is_the_ground() {
    let dir = temp_dir("terrain");
    let assets = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenes");
    std::fs::write(dir.join("cut.asc"), "ncols 4\nnrows 4\nxllcorner 0\n").unwrap();
    let mut h = harness(app(empty_scene(), true));
    settle(&mut h);
    let before = h.state().editor.scene().clone();
    through_dialog(&mut h, "Import terrain", &dir, "cut.asc", "Import DEM");
    match &h.state().dialog {
        Some(Dialog::File(d)) => assert!(
            d.error.as_deref().is_some_and(|e| e.contains("cut.asc")),
            "{:?}",
            d.error
        ),
        other => panic!("the dialog should stay open with the error: {other:?}"),
    }
    h.get_by_label("Cancel").click();
    h.run_steps(2);
    through_dialog(
        &mut h,
        "Import terrain",
        &assets,
        "valley.asc",
        "Import DEM",
    );
    assert!(h.state().dialog.is_none(), "{:?}", h.state().dialog);
    let scene = h.state().editor.scene().clone();
    assert_eq!(&scene.grid.size_m[..2], &[4800.0, 3600.0]);
    assert!(matches!(scene.events[0].kind, EventKind::Terrain(_)));
    let said = h.state().messages.last().map(|m| m.text.clone());
    assert!(
        said.as_deref()
            .is_some_and(|t| t.contains("valley.asc is the ground")),
        "{said:?}"
    );
    settle(&mut h);
    h.snapshot_options("terrain", &tolerant());
    h.state_mut()
        .editor
        .save_as(&dir.join("valley.json"))
        .unwrap();
    assert!(dir.join("valley.asc").exists());
    assert_eq!(
        geosketch_core::file::load_scene(&dir.join("valley.json")).unwrap(),
        scene
    );
    h.state_mut().editor.undo();
    assert_eq!(h.state().editor.scene(), &before);
    let _ = std::fs::remove_dir_all(&dir);
}
