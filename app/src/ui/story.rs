//! The Story panel: quick stories in one tap, the story's timeline to scrub and play, and
//! its shots and key-frames to edit (every edit undoable, as any other), with the caption
//! over the view while a story shows.

use egui::{RichText, Ui};
use geosketch_core::EventKind;
use geosketch_core::story::{Ease, MAX_SHOT_S, Story, quick};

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
             Export film makes a film of the first story.",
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
    timeline_ui(ui, app, k, &story);
    if app.editor.story.is_none() {
        return;
    }
    ui.separator();
    shots_ui(ui, app, k, &story);
}

/// Play, pause and the slider to scrub the story.
fn timeline_ui(ui: &mut Ui, app: &mut App, k: usize, story: &Story) {
    let Some(view) = app.editor.story.clone() else {
        return;
    };
    let duration = story.duration_s();
    ui.horizontal(|ui| {
        let label = if view.playing.is_some() {
            "Pause"
        } else {
            "Play"
        };
        if big_button_ui(ui, label, view.playing.is_some()).clicked() {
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
    let mut t = view.t_s;
    // No number box beside it: its rounding would move a playing story back.
    let slider = ui.add(egui::Slider::new(&mut t, 0.0..=duration.max(0.01)).show_value(false));
    ui.label(format!("{:.1} s of {duration:.1} s", view.t_s));
    if slider.changed() {
        // Scrubbing shows the frame at once, and stops the playing.
        app.editor.show_story(view.story, t);
    }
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

/// The shots and their key-frames, to edit.
fn shots_ui(ui: &mut Ui, app: &mut App, k: usize, story: &Story) {
    let t_s = app.editor.story.as_ref().map_or(0.0, |v| v.t_s);
    let mut edited: Option<(&str, Story)> = None;
    if big_button_ui(ui, "Add key-frame here", false)
        .on_hover_text(
            "The camera, cuts and exploded gap as the view has them, and the selected fault's \
             slip, at this moment",
        )
        .clicked()
        && let Some((i, at)) = shot_at(story, t_s)
    {
        let mut s = story.clone();
        let key = app.editor.key_of_view(at);
        let keys = &mut s.shots[i].keys;
        match keys.iter().position(|q| (q.at_s - at).abs() < 0.05) {
            Some(j) => keys[j] = key,
            None => {
                let j = keys.partition_point(|q| q.at_s < at);
                keys.insert(j, key);
            }
        }
        edited = Some(("key-frame", s));
    }
    for (i, shot) in story.shots.iter().enumerate() {
        let title = if shot.name.is_empty() {
            format!("Shot {} ({:.1} s)", i + 1, shot.duration_s)
        } else {
            format!("Shot {}: {} ({:.1} s)", i + 1, shot.name, shot.duration_s)
        };
        egui::CollapsingHeader::new(title)
            .id_salt(("shot", k, i))
            .default_open(true)
            .show(ui, |ui| {
                let last_key = shot.keys.last().map_or(0.1, |q| q.at_s.max(0.1));
                let mut d = shot.duration_s;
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
                        edited = Some(("shot length", s));
                    }
                });
                for (j, key) in shot.keys.iter().enumerate() {
                    key_ui(ui, story, i, j, key, &mut edited);
                }
            });
    }
    if let Some((label, s)) = edited {
        app.editor.edit_scene(label, |scene| scene.stories[k] = s);
    }
}

/// One key-frame's row: its time, easing, caption, and delete.
fn key_ui(
    ui: &mut Ui,
    story: &Story,
    i: usize,
    j: usize,
    key: &geosketch_core::story::Key,
    edited: &mut Option<(&str, Story)>,
) {
    let shot = &story.shots[i];
    let lo = if j == 0 {
        0.0
    } else {
        shot.keys[j - 1].at_s + 0.05
    };
    let hi = shot
        .keys
        .get(j + 1)
        .map_or(shot.duration_s, |q| q.at_s - 0.05);
    let mut at = key.at_s;
    let mut caption = key.caption.clone().unwrap_or_default();
    ui.horizontal(|ui| {
        let l = ui.label("at");
        if ui
            .add(
                egui::DragValue::new(&mut at)
                    .range(lo..=hi.max(lo))
                    .speed(0.05)
                    .suffix(" s"),
            )
            .labelled_by(l.id)
            .changed()
        {
            let mut s = story.clone();
            s.shots[i].keys[j].at_s = at;
            *edited = Some(("key-frame time", s));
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
            *edited = Some(("easing", s));
        }
        if ui.button("Delete").clicked() {
            let mut s = story.clone();
            s.shots[i].keys.remove(j);
            *edited = Some(("delete key-frame", s));
        }
    });
    let r = ui.add(
        egui::TextEdit::singleline(&mut caption)
            .hint_text("caption")
            .desired_width(f32::INFINITY),
    );
    if r.changed() {
        let mut s = story.clone();
        s.shots[i].keys[j].caption = (!caption.is_empty()).then_some(caption);
        *edited = Some(("caption", s));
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
