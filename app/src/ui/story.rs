//! The Story panel: quick stories in one tap, the story's timeline to scrub and play, and
//! its shots and key-frames to edit (every edit undoable, as any other), with the caption
//! over the view while a story shows.

use egui::{RichText, Ui};
use geosketch_core::EventKind;
use geosketch_core::story::{Ease, MAX_SHOT_S, MAX_SHOTS, Shot, Story, quick};

use super::panels::big_button_ui;
use crate::shell::App;

/// Seconds a quick story of a fault or an orbit takes.
const OPEN_FAULT_S: f64 = 4.0;
const ORBIT_S: f64 = 12.0;

/// Adds `story` to the scene (one undo step) and shows it from its start.
fn add_story(app: &mut App, story: Story) {
    let name = story.name.clone();
    app.editor
        .edit_scene(&format!("story {name}"), |s| s.stories.push(story));
    if let Some(k) = app
        .editor
        .scene()
        .stories
        .iter()
        .position(|s| s.name == name)
    {
        app.editor.show_story(k, 0.0);
    }
}

/// The quick stories: the history, an orbit, the selected fault opening.
fn quick_ui(ui: &mut Ui, app: &mut App) {
    ui.horizontal_wrapped(|ui| {
        if big_button_ui(ui, "Animate the history", false)
            .on_hover_text("Each event appears in turn, a second each")
            .clicked()
        {
            let story = quick::history(app.editor.scene(), 1.0);
            add_story(app, story);
        }
        if big_button_ui(ui, "Orbit", false)
            .on_hover_text("One turn around the block from where the view is")
            .clicked()
        {
            let story = quick::orbit(app.editor.scene(), app.editor.camera_key(), ORBIT_S);
            add_story(app, story);
        }
        let fault = app.editor.selected().filter(|uid| {
            app.editor
                .scene()
                .events
                .iter()
                .any(|e| e.uid == *uid && matches!(e.kind, EventKind::Fault(_)))
        });
        let open = ui.add_enabled_ui(fault.is_some(), |ui| {
            big_button_ui(ui, "Open this fault", false)
                .on_hover_text("The selected fault's slip from nothing to as drawn")
                .on_disabled_hover_text("Select a fault first (tap it in the layers list)")
        });
        if open.inner.clicked()
            && let Some(uid) = fault
            && let Some(story) = quick::open_fault(app.editor.scene(), uid, OPEN_FAULT_S)
        {
            add_story(app, story);
        }
    });
}

/// The Story panel.
pub fn story_panel_ui(ui: &mut Ui, app: &mut App) {
    ui.label(
        RichText::new(
            "A story plays the model through time: the camera, cuts, faults opening, captions. \
             Export film makes a film of the story shown.",
        )
        .weak(),
    );
    quick_ui(ui, app);
    ui.separator();
    let stories = &app.editor.scene().stories;
    if stories.is_empty() {
        ui.label("This scene has no story yet.");
        return;
    }
    let names: Vec<String> = stories.iter().map(|s| s.name.clone()).collect();
    let shown = app
        .editor
        .story
        .as_ref()
        .map(|v| v.story)
        .filter(|k| *k < names.len());
    let mut pick = shown;
    egui::ComboBox::from_label("Story")
        .selected_text(shown.map_or("(the scene as it is)", |k| names[k].as_str()))
        .show_ui(ui, |ui| {
            ui.selectable_value(&mut pick, None, "(the scene as it is)");
            for (k, n) in names.iter().enumerate() {
                ui.selectable_value(&mut pick, Some(k), n);
            }
        });
    if pick != shown {
        match pick {
            Some(k) => app.editor.show_story(k, 0.0),
            None => app.editor.close_story(),
        }
    }
    let Some(k) = pick else { return };
    let story = app.editor.scene().stories[k].clone();
    let mut edit = None;
    name_ui(ui, &names, k, &story, &mut edit);
    timeline_ui(ui, app, k, &story, &mut edit);
    if app.editor.story.is_some() {
        ui.separator();
        shots_ui(ui, app, &story, &mut edit);
    }
    if let Some(edit) = edit {
        let mut scene = app.editor.scene().clone();
        scene.stories[k] = edit.story;
        if edit.merged {
            app.editor.change_merged(&edit.label, scene);
        } else {
            app.editor.change(&edit.label, scene);
        }
    }
}

/// An edit of the story shown, made once the panel is drawn.
struct Edit {
    /// What the undo step is called.
    label: String,
    /// The story as edited.
    story: Story,
    /// One step of a drag or of typing: merged with the steps before of the same label.
    merged: bool,
}

impl Edit {
    fn new(label: impl Into<String>, story: Story) -> Option<Edit> {
        Some(Edit {
            label: label.into(),
            story,
            merged: false,
        })
    }

    fn merged(label: impl Into<String>, story: Story) -> Option<Edit> {
        Some(Edit {
            label: label.into(),
            story,
            merged: true,
        })
    }
}

/// The story's name, to rename it (a name no other story has).
fn name_ui(ui: &mut Ui, names: &[String], k: usize, story: &Story, edit: &mut Option<Edit>) {
    // While it is being typed, the name as typed (it may be empty or taken for a moment).
    let id = egui::Id::unique(("story name", k));
    let typing = ui.memory(|m| m.has_focus(id));
    let mut name = typing
        .then(|| ui.data(|d| d.get_temp::<String>(id.with("draft"))))
        .flatten()
        .unwrap_or_else(|| story.name.clone());
    ui.horizontal(|ui| {
        let l = ui.label("Name");
        let r = ui
            .add(
                egui::TextEdit::singleline(&mut name)
                    .id(id)
                    .desired_width(220.0),
            )
            .labelled_by(l.id);
        ui.data_mut(|d| d.insert_temp(id.with("draft"), name.clone()));
        let taken = names
            .iter()
            .enumerate()
            .any(|(o, n)| o != k && *n == name.trim());
        if taken {
            ui.label(RichText::new("another story has that name").weak());
        } else if name.trim().is_empty() {
            ui.label(RichText::new("a story needs a name").weak());
        } else if r.changed() {
            let mut s = story.clone();
            s.name = name.trim().to_string();
            *edit = Edit::merged("rename story", s);
        }
    });
}

/// Where the shots of `story` start, seconds.
fn shot_starts(story: &Story) -> Vec<f64> {
    story
        .shots
        .iter()
        .scan(0.0, |t, s| {
            let start = *t;
            *t += s.duration_s;
            Some(start)
        })
        .collect()
}

/// The earliest and latest times key-frame `j` of `shot` may move to: between its
/// neighbours, within the shot.
fn key_range(shot: &Shot, j: usize) -> (f64, f64) {
    let lo = if j == 0 {
        0.0
    } else {
        shot.keys[j - 1].at_s + KEY_GAP_S
    };
    let hi = shot
        .keys
        .get(j + 1)
        .map_or(shot.duration_s, |q| q.at_s - KEY_GAP_S);
    (lo, hi.max(lo))
}

/// The least time between two key-frames of a shot the panel makes, seconds.
const KEY_GAP_S: f64 = 0.05;

/// How close to a key-frame's mark the pen must come to take it, points.
const KEY_REACH: f32 = 12.0;

/// Play, pause, and the timeline: the shots one after the other, their key-frames as marks to
/// drag, and the time shown, to scrub (the frame shows at once; scrubbing stops the playing).
fn timeline_ui(ui: &mut Ui, app: &mut App, k: usize, story: &Story, edit: &mut Option<Edit>) {
    let view = app.editor.story.clone();
    ui.horizontal(|ui| {
        let playing = view.as_ref().is_some_and(|v| v.playing.is_some());
        let label = if playing { "Pause" } else { "Play" };
        if big_button_ui(ui, label, playing).clicked() {
            if view.is_none() {
                app.editor.show_story(k, 0.0);
            }
            app.editor.play_story();
        }
        if big_button_ui(ui, "Close", false)
            .on_hover_text("Back to the scene as it is")
            .clicked()
        {
            app.editor.close_story();
        }
        if big_button_ui(ui, "Delete story", false).clicked() {
            app.editor.close_story();
            app.editor
                .edit_scene("delete story", |s| drop(s.stories.remove(k)));
        }
    });
    let Some(view) = view else { return };
    let duration = story.duration_s().max(0.01);
    let starts = shot_starts(story);
    let (rect, response) = ui.allocate_exact_size(
        egui::vec2(ui.available_width().max(120.0), 56.0),
        egui::Sense::click_and_drag(),
    );
    response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Slider, true, "Story timeline"));
    // The time runs inside a margin, so that the marks at the ends are whole and clear of the
    // panel's scroll bar.
    let axis = rect.shrink2(egui::vec2(KEY_REACH + 4.0, 0.0));
    let x_of = |t: f64| axis.left() + (t / duration) as f32 * axis.width();
    let t_of = |x: f32| f64::from(((x - axis.left()) / axis.width()).clamp(0.0, 1.0)) * duration;
    let marks_y = rect.bottom() - 16.0;
    // The key-frame nearest to `x`, if within reach: (shot, key).
    let key_near = |x: f32| -> Option<(usize, usize)> {
        let mut best: Option<(f32, usize, usize)> = None;
        for (i, shot) in story.shots.iter().enumerate() {
            for (j, key) in shot.keys.iter().enumerate() {
                let d = (x_of(starts[i] + key.at_s) - x).abs();
                if d <= KEY_REACH && best.is_none_or(|b| d < b.0) {
                    best = Some((d, i, j));
                }
            }
        }
        best.map(|(_, i, j)| (i, j))
    };
    let held_id = response.id.with("key held");
    let pointer = response.interact_pointer_pos();
    // A drag takes the key-frame where it was pressed, not where it has got to.
    if response.drag_started()
        && let Some(p) = ui.input(|i| i.pointer.press_origin()).or(pointer)
        && p.y > rect.center().y
    {
        let held = key_near(p.x);
        ui.data_mut(|d| d.insert_temp(held_id, held));
    }
    let held: Option<(usize, usize)> = ui.data(|d| d.get_temp(held_id)).flatten();
    let mut shown_t = view.t_s;
    if let Some(p) = pointer
        && (response.dragged() || response.clicked())
    {
        match held.filter(|_| response.dragged()) {
            Some((i, j)) if i < story.shots.len() && j < story.shots[i].keys.len() => {
                let shot = &story.shots[i];
                let (lo, hi) = key_range(shot, j);
                let at = (t_of(p.x) - starts[i]).clamp(lo, hi);
                if (at - shot.keys[j].at_s).abs() > 1e-9 {
                    let mut s = story.clone();
                    s.shots[i].keys[j].at_s = at;
                    *edit = Edit::merged(format!("move key-frame {} of shot {}", j + 1, i + 1), s);
                }
                shown_t = starts[i] + at;
            }
            _ => {
                // A tap on a key-frame's mark goes to it; anywhere else, to where it is.
                shown_t = match key_near(p.x).filter(|_| response.clicked()) {
                    Some((i, j)) => starts[i] + story.shots[i].keys[j].at_s,
                    None => t_of(p.x),
                };
            }
        }
        app.editor.show_story(k, shown_t);
    }
    if response.drag_stopped() {
        ui.data_mut(|d| d.remove::<Option<(usize, usize)>>(held_id));
    }
    let painter = ui.painter_at(rect);
    let visuals = ui.visuals();
    painter.rect_filled(rect, 4.0, visuals.extreme_bg_color);
    for (i, shot) in story.shots.iter().enumerate() {
        let band = egui::Rect::from_x_y_ranges(
            x_of(starts[i])..=x_of(starts[i] + shot.duration_s),
            rect.y_range(),
        );
        let fill = if i % 2 == 0 {
            visuals.faint_bg_color
        } else {
            visuals.widgets.inactive.bg_fill
        };
        painter.rect_filled(band.shrink2(egui::vec2(1.0, 2.0)), 3.0, fill);
        let title = if shot.name.is_empty() {
            format!("{}", i + 1)
        } else {
            format!("{} {}", i + 1, shot.name)
        };
        painter.with_clip_rect(band).text(
            band.left_top() + egui::vec2(5.0, 4.0),
            egui::Align2::LEFT_TOP,
            title,
            egui::FontId::proportional(12.0),
            visuals.text_color(),
        );
        for (j, key) in shot.keys.iter().enumerate() {
            let c = egui::pos2(x_of(starts[i] + key.at_s), marks_y);
            let r = if held == Some((i, j)) { 8.0 } else { 6.0 };
            let diamond = vec![
                c + egui::vec2(0.0, -r),
                c + egui::vec2(r, 0.0),
                c + egui::vec2(0.0, r),
                c + egui::vec2(-r, 0.0),
            ];
            painter.add(egui::Shape::convex_polygon(
                diamond,
                visuals.selection.bg_fill,
                visuals.widgets.active.fg_stroke,
            ));
        }
    }
    let x = x_of(shown_t);
    painter.line_segment(
        [egui::pos2(x, rect.top()), egui::pos2(x, rect.bottom())],
        egui::Stroke::new(2.0, egui::Color32::from_rgb(0xd0, 0x30, 0x20)),
    );
    ui.label(format!(
        "{shown_t:.1} s of {:.1} s. Tap or drag to go to a moment; drag a key-frame's mark to \
         move it.",
        story.duration_s()
    ));
}

/// The shot holding time `t_s` of `story`, and the time in it.
fn shot_at(story: &Story, t_s: f64) -> Option<(usize, f64)> {
    let mut t = t_s;
    for (i, s) in story.shots.iter().enumerate() {
        if t <= s.duration_s || i + 1 == story.shots.len() {
            return Some((i, t.min(s.duration_s)));
        }
        t -= s.duration_s;
    }
    None
}

/// Seconds a new shot lasts.
const NEW_SHOT_S: f64 = 4.0;

/// The shots and their key-frames, to edit.
fn shots_ui(ui: &mut Ui, app: &mut App, story: &Story, edit: &mut Option<Edit>) {
    let t_s = app.editor.story.as_ref().map_or(0.0, |v| v.t_s);
    ui.horizontal_wrapped(|ui| {
        if big_button_ui(ui, "Add key-frame here", false)
            .on_hover_text(
                "The camera, cuts, exploded gap, staircase, hidden layers and time slider as the \
                 view has them, and the selected fault's slip, at this moment",
            )
            .clicked()
            && let Some((i, at)) = shot_at(story, t_s)
        {
            let mut s = story.clone();
            let key = app.editor.key_of_view(at);
            let keys = &mut s.shots[i].keys;
            match keys.iter().position(|q| (q.at_s - at).abs() < KEY_GAP_S) {
                Some(j) => keys[j] = key,
                None => {
                    let j = keys.partition_point(|q| q.at_s < at);
                    keys.insert(j, key);
                }
            }
            *edit = Edit::new("key-frame", s);
        }
        if big_button_ui(ui, "Add shot", false)
            .on_hover_text("A shot after the last, starting from the view as it is")
            .clicked()
            && story.shots.len() < MAX_SHOTS
        {
            let mut s = story.clone();
            s.shots.push(Shot {
                name: String::new(),
                duration_s: NEW_SHOT_S,
                keys: vec![app.editor.key_of_view(0.0)],
            });
            *edit = Edit::new("add shot", s);
        }
    });
    for (i, shot) in story.shots.iter().enumerate() {
        let title = if shot.name.is_empty() {
            format!("Shot {} ({:.1} s)", i + 1, shot.duration_s)
        } else {
            format!("Shot {}: {} ({:.1} s)", i + 1, shot.name, shot.duration_s)
        };
        egui::CollapsingHeader::new(title)
            .id_salt(("shot", i))
            .default_open(true)
            .show(ui, |ui| {
                let last_key = shot.keys.last().map_or(0.1, |q| q.at_s.max(0.1));
                let mut d = shot.duration_s;
                let mut name = shot.name.clone();
                ui.horizontal(|ui| {
                    let l = ui.label("Named");
                    if ui
                        .add(egui::TextEdit::singleline(&mut name).desired_width(140.0))
                        .labelled_by(l.id)
                        .changed()
                    {
                        let mut s = story.clone();
                        s.shots[i].name = name;
                        *edit = Edit::merged(format!("name of shot {}", i + 1), s);
                    }
                });
                ui.horizontal(|ui| {
                    let l = ui.label("Lasts");
                    let r = ui
                        .add(
                            egui::DragValue::new(&mut d)
                                .range(last_key..=MAX_SHOT_S)
                                .speed(0.1)
                                .suffix(" s"),
                        )
                        .labelled_by(l.id);
                    if r.changed() {
                        let mut s = story.clone();
                        s.shots[i].duration_s = d;
                        *edit = Edit::merged(format!("length of shot {}", i + 1), s);
                    }
                    if story.shots.len() > 1 && ui.button("Delete shot").clicked() {
                        let mut s = story.clone();
                        s.shots.remove(i);
                        *edit = Edit::new("delete shot", s);
                    }
                });
                for (j, key) in shot.keys.iter().enumerate() {
                    key_ui(ui, story, i, j, key, edit);
                }
            });
    }
}

/// One key-frame's row: its time, easing, caption, and delete.
fn key_ui(
    ui: &mut Ui,
    story: &Story,
    i: usize,
    j: usize,
    key: &geosketch_core::story::Key,
    edit: &mut Option<Edit>,
) {
    let (lo, hi) = key_range(&story.shots[i], j);
    let mut at = key.at_s;
    let mut caption = key.caption.clone().unwrap_or_default();
    let which = format!("key-frame {} of shot {}", j + 1, i + 1);
    ui.horizontal(|ui| {
        let l = ui.label("at");
        if ui
            .add(
                egui::DragValue::new(&mut at)
                    .range(lo..=hi)
                    .speed(0.05)
                    .suffix(" s"),
            )
            .labelled_by(l.id)
            .changed()
        {
            let mut s = story.clone();
            s.shots[i].keys[j].at_s = at;
            *edit = Edit::merged(format!("move {which}"), s);
        }
        let ease = match key.ease {
            Ease::InOut => "ease in-out",
            Ease::Linear => "linear",
        };
        if ui
            .button(ease)
            .on_hover_text("How values come to this key from the one before")
            .clicked()
        {
            let mut s = story.clone();
            s.shots[i].keys[j].ease = match key.ease {
                Ease::InOut => Ease::Linear,
                Ease::Linear => Ease::InOut,
            };
            *edit = Edit::new("easing", s);
        }
        if ui.button("Delete").clicked() {
            let mut s = story.clone();
            s.shots[i].keys.remove(j);
            *edit = Edit::new("delete key-frame", s);
        }
    });
    let r = ui
        .horizontal(|ui| {
            let l = ui.label("Caption");
            ui.add(
                egui::TextEdit::singleline(&mut caption)
                    .hint_text("text over the picture from here on")
                    .desired_width(f32::INFINITY),
            )
            .labelled_by(l.id)
        })
        .inner;
    if r.changed() {
        let mut s = story.clone();
        s.shots[i].keys[j].caption = (!caption.is_empty()).then_some(caption);
        *edit = Edit::merged(format!("caption of {which}"), s);
    }
}

/// The caption of the story the view shows, over the foot of the view.
pub fn caption_ui(ui: &mut Ui, app: &App, rect: egui::Rect) {
    let Some(text) = app.editor.story_frame().and_then(|f| f.caption) else {
        return;
    };
    egui::Area::new(egui::Id::unique("story caption"))
        .fixed_pos(rect.center_bottom() + egui::vec2(-rect.width() * 0.4, -120.0))
        .order(egui::Order::Foreground)
        .interactable(false)
        .show(ui.ctx(), |ui| {
            ui.set_width(rect.width() * 0.8);
            egui::Frame::new()
                .fill(egui::Color32::from_rgba_unmultiplied(20, 24, 30, 190))
                .inner_margin(10.0)
                .corner_radius(6.0)
                .show(ui, |ui| {
                    ui.vertical_centered(|ui| {
                        ui.label(RichText::new(text).size(20.0).color(egui::Color32::WHITE));
                    });
                });
        });
}
