//! The screens, in egui: a top bar (files, undo, redo), the tool rail on the left, the
//! parameter strip at the bottom, the layers and view panels on the right, the 3D view in the
//! middle, and the dialogs. Everything is a tap target of 44 points or more; nothing needs
//! hover or a right click.

pub mod annotations;
pub mod interpretations;
pub mod legend;
pub mod map;
pub mod materials;
pub mod panels;
pub mod pen;
pub mod share;
pub mod story;
pub mod viewport;

use egui::{Key, KeyboardShortcut, Modifiers, RichText, Ui};

use crate::shell::{AfterUnsaved, App, Dialog, FileDialog, FilePurpose};
use panels::big_button_ui;

/// Which side panel is open.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Side {
    /// The layers panel.
    #[default]
    Layers,
    /// The view panel.
    View,
    /// The legend.
    Legend,
    /// The stories.
    Story,
    /// How the pen's pressure is taken.
    Pen,
}

/// Sets egui up for the app: fonts, a light theme, large text and spacing.
pub fn setup(ctx: &egui::Context) {
    ctx.set_theme(egui::Theme::Light);
    ctx.global_style_mut(|style| {
        style.spacing.item_spacing = egui::vec2(8.0, 6.0);
        style.spacing.button_padding = egui::vec2(10.0, 6.0);
        style.spacing.interact_size.y = 32.0;
        style.spacing.slider_width = 180.0;
        for (text_style, size) in [
            (egui::TextStyle::Body, 15.0),
            (egui::TextStyle::Button, 15.0),
            (egui::TextStyle::Heading, 19.0),
            (egui::TextStyle::Small, 12.0),
        ] {
            if let Some(font) = style.text_styles.get_mut(&text_style) {
                font.size = size;
            }
        }
    });
}

/// One frame of the app's screens.
pub fn app_ui(ui: &mut Ui, app: &mut App) {
    let ctx = ui.ctx().clone();
    let now = ctx.input(|i| i.time);
    app.editor.now = now;
    app.editor.pointer_down = ctx.input(|i| i.pointer.any_down());
    if (ctx.zoom_factor() - app.ui_scale).abs() > 1e-3 {
        ctx.set_zoom_factor(app.ui_scale);
    }
    shortcuts(&ctx, app);
    // A slider let go ends its undo step.
    if !ctx.input(|i| i.pointer.any_down()) && ctx.memory(|m| m.focused().is_none()) {
        app.editor.end_merge();
    }
    egui::Panel::top("files").show(ui, |ui| top_bar_ui(ui, app));
    egui::Panel::left("tools")
        .resizable(false)
        .exact_size(104.0)
        .show(ui, |ui| {
            ui.add_space(6.0);
            panels::tool_rail_ui(ui, app);
        });
    egui::Panel::bottom("parameters").show(ui, |ui| {
        ui.add_space(4.0);
        panels::parameter_strip_ui(ui, app);
        ui.add_space(4.0);
    });
    egui::Panel::right("side")
        .resizable(true)
        .default_size(330.0)
        .show(ui, |ui| {
            let id = egui::Id::unique("side-panel");
            let mut side: Side = ui.data(|d| d.get_temp(id)).unwrap_or_default();
            ui.add_space(6.0);
            ui.horizontal(|ui| {
                if big_button_ui(ui, "Layers", side == Side::Layers).clicked() {
                    side = Side::Layers;
                }
                if big_button_ui(ui, "View", side == Side::View).clicked() {
                    side = Side::View;
                }
                if big_button_ui(ui, "Legend", side == Side::Legend).clicked() {
                    side = Side::Legend;
                }
                if big_button_ui(ui, "Story", side == Side::Story).clicked() {
                    side = Side::Story;
                }
                if big_button_ui(ui, "Pen", side == Side::Pen)
                    .on_hover_text("How the pen's pressure is taken, and a strip to try it")
                    .clicked()
                {
                    side = Side::Pen;
                }
            });
            ui.separator();
            ui.data_mut(|d| d.insert_temp(id, side));
            match side {
                Side::Layers => panels::layers_panel_ui(ui, app),
                Side::View => {
                    egui::ScrollArea::vertical().show(ui, |ui| panels::view_panel_ui(ui, app));
                }
                Side::Legend => {
                    egui::ScrollArea::vertical().show(ui, |ui| {
                        legend::legend_panel_ui(ui, app);
                        ui.separator();
                        materials::materials_ui(ui, app);
                    });
                }
                Side::Story => {
                    egui::ScrollArea::vertical().show(ui, |ui| story::story_panel_ui(ui, app));
                }
                Side::Pen => {
                    egui::ScrollArea::vertical().show(ui, |ui| pen::pen_panel_ui(ui, app));
                }
            }
        });
    egui::CentralPanel::no_frame().show(ui, |ui| {
        let rect = ui.max_rect();
        if app.editor.beside.is_some() {
            // The open interpretation on the left, where the pen works; the other beside it.
            let (left, right) = rect.split_left_right_at_fraction(0.5);
            ui.scope_builder(egui::UiBuilder::new().max_rect(left), |ui| {
                viewport::viewport_ui(ui, app);
            });
            viewport::beside_ui(ui, app, right);
        } else {
            viewport::viewport_ui(ui, app);
        }
        story::caption_ui(ui, app, rect);
        messages_ui(ui, app, rect);
        film_progress_ui(ui, app, rect);
    });
    share::share_window(&ctx, app);
    dialogs(&ctx, app);
    if let Some(after) = app.update(&ctx, now) {
        ctx.request_repaint_after(std::time::Duration::from_secs_f64(after.max(0.0)));
    }
}

fn shortcuts(ctx: &egui::Context, app: &mut App) {
    let redo = [
        KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z),
        KeyboardShortcut::new(Modifiers::COMMAND, Key::Y),
    ];
    let typing = ctx.memory(|m| m.focused().is_some()) && ctx.egui_wants_keyboard_input();
    if typing || app.dialog.is_some() {
        return;
    }
    if redo
        .iter()
        .any(|s| ctx.input_mut(|i| i.consume_shortcut(s)))
    {
        app.editor.redo();
    } else if ctx
        .input_mut(|i| i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::Z)))
    {
        app.editor.undo();
    }
    if !crate::shell::FILES {
        // The browser: no files to save to or open from yet.
    } else if ctx.input_mut(|i| {
        i.consume_shortcut(&KeyboardShortcut::new(
            Modifiers::COMMAND | Modifiers::SHIFT,
            Key::S,
        ))
    }) {
        app.file_dialog(FilePurpose::SaveAs);
    } else if ctx
        .input_mut(|i| i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::S)))
    {
        app.save();
    } else if ctx
        .input_mut(|i| i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::O)))
    {
        app.file_dialog(FilePurpose::Open);
    }
    if ctx.input_mut(|i| i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::N))) {
        app.new_sketch(true);
    }
    if ctx.input_mut(|i| i.consume_key(Modifiers::NONE, Key::Escape)) {
        app.editor.select(None);
        app.editor.select_annotation(None);
        app.editor.alternatives = None;
    }
    if let Some(k) = app.editor.selected_annotation()
        && ctx.input_mut(|i| {
            i.consume_key(Modifiers::NONE, Key::Delete)
                || i.consume_key(Modifiers::NONE, Key::Backspace)
        })
    {
        app.editor.delete_annotation(k);
    }
}

/// The buttons that open, save, export and share files (the desktop's).
fn file_buttons_ui(ui: &mut Ui, app: &mut App) {
    if big_button_ui(ui, "Open", false).clicked() {
        app.file_dialog(FilePurpose::Open);
    }
    if big_button_ui(ui, "Import and merge", false)
        .on_hover_text(
            "Bring in the edits of another copy of this scene (from a tablet, a colleague), keeping every edit of both",
        )
        .clicked()
    {
        app.file_dialog(FilePurpose::Merge);
    }
    if big_button_ui(ui, "Import terrain", false)
        .on_hover_text(TERRAIN_HOVER)
        .clicked()
    {
        app.file_dialog(FilePurpose::Terrain);
    }
    share_button_ui(ui, app);
    if big_button_ui(ui, "Save", false).clicked() {
        app.save();
    }
    if big_button_ui(ui, "Save as", false).clicked() {
        app.file_dialog(FilePurpose::SaveAs);
    }
    if big_button_ui(ui, "Export PNG", false).clicked() {
        app.file_dialog(FilePurpose::Export);
    }
    film_button_ui(ui, app);
    if big_button_ui(ui, "Export SVG", false)
        .on_hover_text("The open section, or a side face of the block, as a vector figure")
        .clicked()
    {
        app.file_dialog(FilePurpose::ExportSvg);
    }
}

/// *Export film*: opens the film dialog.
fn film_button_ui(ui: &mut Ui, app: &mut App) {
    let hover = if crate::shell::FILES {
        "A film of a story, or of the scene's history (each event appears in turn), as the view shows it: an animated GIF or PNG, or a folder of frames"
    } else {
        "Download a film of a story, or of the scene's history (each event appears in turn), as the view shows it: an animated GIF or PNG"
    };
    if big_button_ui(ui, "Export film", false)
        .on_hover_text(hover)
        .clicked()
    {
        app.file_dialog(FilePurpose::Film);
    }
}

/// *Share*: opens the window that shares the scene or joins one.
fn share_button_ui(ui: &mut Ui, app: &mut App) {
    let sharing = app.live.is_some();
    let hover = if crate::shell::FILES {
        "Share this scene with devices on this network, or join one they share: every edit reaches all"
    } else {
        "Join a scene a desktop shares on this network: every edit reaches all"
    };
    if big_button_ui(ui, if sharing { "Sharing" } else { "Share" }, sharing)
        .on_hover_text(hover)
        .clicked()
    {
        app.share.open = !app.share.open;
    }
}

/// What *Import terrain* does, in its hover text.
const TERRAIN_HOVER: &str = "Start from real ground: a digital elevation model (ESRI ASCII grid or GeoTIFF) becomes the first event, and everything drawn later deposits on it and erodes it";

/// The buttons that open and save files in the browser: its file picker, its downloads.
fn browser_file_buttons_ui(ui: &mut Ui, app: &mut App) {
    use crate::shell::BrowserFiles;
    use geosketch_core::file::SceneFormat;
    if big_button_ui(ui, "Open", false)
        .on_hover_text("Open a scene file (.gsk or .json) from this device")
        .clicked()
    {
        app.browser_files = Some(BrowserFiles::Open);
    }
    if big_button_ui(ui, "Save .gsk", false)
        .on_hover_text(
            "Save the scene with its history and photos (opens on every device): to its file \
             where the browser can write one, else as a download",
        )
        .clicked()
    {
        app.browser_files = Some(BrowserFiles::Save(SceneFormat::Gsk));
    }
    if big_button_ui(ui, "Save JSON", false)
        .on_hover_text("Save the scene as text (one interpretation, photos by name only)")
        .clicked()
    {
        app.browser_files = Some(BrowserFiles::Save(SceneFormat::Json));
    }
    if big_button_ui(ui, "Export SVG", false)
        .on_hover_text("Download the open section, or the block's south face, as a vector figure")
        .clicked()
    {
        app.browser_files = Some(BrowserFiles::Figure);
    }
    if big_button_ui(ui, "Export PNG", false)
        .on_hover_text("Download a picture of the view, with the legend")
        .clicked()
    {
        app.file_dialog(FilePurpose::Export);
    }
    film_button_ui(ui, app);
    share_button_ui(ui, app);
    if big_button_ui(ui, "Import terrain", false)
        .on_hover_text(TERRAIN_HOVER)
        .clicked()
    {
        app.browser_files = Some(BrowserFiles::Terrain);
    }
}

fn top_bar_ui(ui: &mut Ui, app: &mut App) {
    ui.add_space(4.0);
    ui.horizontal(|ui| {
        if big_button_ui(ui, "New", false).clicked() {
            app.new_sketch(true);
        }
        if crate::shell::FILES {
            file_buttons_ui(ui, app);
        } else {
            browser_file_buttons_ui(ui, app);
        }
        ui.separator();
        let undo = app.editor.doc().undo_label().map(|l| format!("Undo {l}"));
        let redo = app.editor.doc().redo_label().map(|l| format!("Redo {l}"));
        if ui
            .add_enabled(
                undo.is_some(),
                egui::Button::new("Undo").min_size(egui::vec2(64.0, 44.0)),
            )
            .on_hover_text(undo.unwrap_or_default())
            .clicked()
        {
            app.editor.undo();
        }
        if ui
            .add_enabled(
                redo.is_some(),
                egui::Button::new("Redo").min_size(egui::vec2(64.0, 44.0)),
            )
            .on_hover_text(redo.unwrap_or_default())
            .clicked()
        {
            app.editor.redo();
        }
        ui.separator();
        let name =
            app.editor
                .doc()
                .path()
                .and_then(|p| p.file_name())
                .map_or_else(
                    || {
                        let joined = app.live.as_ref().is_some_and(|l| {
                            matches!(l.role, crate::sync::live::Role::Guest { .. })
                        });
                        if joined {
                            "Shared scene"
                        } else {
                            "Untitled sketch"
                        }
                        .to_string()
                    },
                    |n| n.to_string_lossy().into_owned(),
                );
        let mark = if !crate::shell::FILES {
            // Every change is kept in the browser's storage.
            " (kept in this browser)"
        } else if app.editor.doc().is_unsaved() {
            " (not saved)"
        } else {
            ""
        };
        // Cut short with an ellipsis where the window is narrow (the full name on hover).
        let title = format!("{name}{mark}");
        ui.add(egui::Label::new(RichText::new(&title).strong()).truncate())
            .on_hover_text(title);
        if let Some(done) = app.frames.export_progress() {
            ui.separator();
            ui.add(
                egui::ProgressBar::new(done)
                    .desired_width(160.0)
                    .text(format!("Exporting PNG {:.0} %", done * 100.0)),
            );
        }
    });
    ui.add_space(4.0);
}

/// The film being made, in a card at the foot of the view: how far, the time left, and
/// *Cancel film*.
fn film_progress_ui(ui: &mut Ui, app: &mut App, rect: egui::Rect) {
    let Some(p) = app.frames.film_progress() else {
        return;
    };
    let name = app
        .frames
        .film_path()
        .and_then(|p| p.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let left = p.left_s().map_or_else(
        || "starting".to_string(),
        |s| match s.round() as u64 {
            s if s < 60 => format!("about {s} s left"),
            s => format!("about {} min {} s left", s / 60, s % 60),
        },
    );
    let share = if p.total > 0 {
        p.done as f32 / p.total as f32
    } else {
        0.0
    };
    let mut cancel = false;
    egui::Area::new(egui::Id::unique("film progress"))
        .fixed_pos(rect.left_bottom() + egui::vec2(12.0, -84.0))
        .order(egui::Order::Foreground)
        .show(ui.ctx(), |ui| {
            egui::Frame::popup(ui.style()).show(ui, |ui| {
                ui.horizontal(|ui| {
                    ui.vertical(|ui| {
                        ui.label(RichText::new(format!("Making the film {name}")).strong());
                        ui.add(
                            egui::ProgressBar::new(share)
                                .desired_width(300.0)
                                .text(format!("frame {} of {}, {left}", p.done, p.total)),
                        );
                    });
                    cancel = big_button_ui(ui, "Cancel film", false).clicked();
                });
            });
        });
    if cancel {
        app.frames.cancel_film();
    }
    // The thread wakes the UI after each frame; the time left counts on between them.
    ui.ctx()
        .request_repaint_after(std::time::Duration::from_millis(500));
}

fn messages_ui(ui: &mut Ui, app: &mut App, rect: egui::Rect) {
    if app.messages.is_empty() {
        return;
    }
    let mut dismiss = None;
    egui::Area::new(egui::Id::unique("messages"))
        .fixed_pos(rect.left_top() + egui::vec2(12.0, 40.0))
        .order(egui::Order::Foreground)
        .show(ui.ctx(), |ui| {
            ui.set_max_width(rect.width() * 0.6);
            for (k, m) in app.messages.iter().enumerate().rev().take(4) {
                egui::Frame::popup(ui.style()).show(ui, |ui| {
                    ui.horizontal_wrapped(|ui| {
                        let text = RichText::new(&m.text);
                        ui.label(if m.error {
                            text.color(egui::Color32::from_rgb(0xa0, 0x10, 0x10))
                        } else {
                            text
                        });
                        if m.error && big_button_ui(ui, "Dismiss", false).clicked() {
                            dismiss = Some(k);
                        }
                    });
                });
            }
        });
    if let Some(k) = dismiss {
        app.messages.remove(k);
    }
}

fn dialogs(ctx: &egui::Context, app: &mut App) {
    let Some(dialog) = app.dialog.take() else {
        return;
    };
    let modal = |id: &str, body: &mut dyn FnMut(&mut Ui)| {
        egui::Modal::new(egui::Id::unique(id)).show(ctx, |ui| {
            ui.set_max_width(560.0);
            body(ui);
        });
    };
    match dialog {
        Dialog::Recover(mut left) => {
            let mut choice = None;
            modal("recover", &mut |ui| {
                ui.heading("Recover your sketch?");
                let newest = &left[0];
                let when = newest
                    .modified
                    .and_then(|m| m.elapsed().ok())
                    .map_or("recently".to_string(), |e| {
                        format!("{} minutes ago", e.as_secs() / 60)
                    });
                ui.label(format!(
                    "geosketch did not close properly. A sketch with {} events, last changed {when}, was kept.",
                    newest.document.scene().events.len()
                ));
                ui.horizontal(|ui| {
                    if big_button_ui(ui, "Recover", false).clicked() {
                        choice = Some(true);
                    }
                    if big_button_ui(ui, "Discard it", false).clicked() {
                        choice = Some(false);
                    }
                });
            });
            match choice {
                Some(true) => {
                    let newest = left.remove(0);
                    app.recover(newest);
                    for other in left {
                        let _ = crate::session::remove(&other.path);
                    }
                }
                Some(false) => {
                    for other in left {
                        if let Err(e) = crate::session::remove(&other.path) {
                            app.error(format!("{e:#}"));
                        }
                    }
                }
                None => app.dialog = Some(Dialog::Recover(left)),
            }
        }
        Dialog::Unsaved(after) => {
            let mut choice = None;
            modal("unsaved", &mut |ui| {
                ui.heading(if crate::shell::FILES {
                    "Save your changes?"
                } else {
                    "Start a new sketch?"
                });
                ui.label(match after {
                    AfterUnsaved::Quit => "The sketch has changes that are not saved to a file.",
                    AfterUnsaved::New if !crate::shell::FILES => "Starting a new sketch replaces the one kept in this browser.",
                    AfterUnsaved::New => "Starting a new sketch: the current one has changes that are not saved to a file.",
                });
                ui.horizontal(|ui| {
                    if crate::shell::FILES && big_button_ui(ui, "Save", false).clicked() {
                        choice = Some(0);
                    }
                    let discard = if crate::shell::FILES {
                        "Don't save"
                    } else {
                        "Start anew"
                    };
                    if big_button_ui(ui, discard, false).clicked() {
                        choice = Some(1);
                    }
                    if big_button_ui(ui, "Cancel", false).clicked() {
                        choice = Some(2);
                    }
                });
            });
            match choice {
                Some(0) => app.save_then(after),
                Some(1) => app.discard_then(after),
                Some(_) => {}
                None => app.dialog = Some(Dialog::Unsaved(after)),
            }
        }
        Dialog::OpenCopy(path, doc) => {
            let mut choice = None;
            modal("open-copy", &mut |ui| {
                ui.heading("Merge this copy?");
                let name = path.file_name().map_or_else(
                    || path.display().to_string(),
                    |n| n.to_string_lossy().into_owned(),
                );
                ui.label(format!(
                    "{name} is another copy of the open scene, with edits of its own. Merge it into the open scene, keeping the edits of both, or open it on its own?"
                ));
                ui.horizontal(|ui| {
                    if big_button_ui(ui, "Merge into this scene", false).clicked() {
                        choice = Some(0);
                    }
                    if big_button_ui(ui, "Open on its own", false).clicked() {
                        choice = Some(1);
                    }
                    if big_button_ui(ui, "Cancel", false).clicked() {
                        choice = Some(2);
                    }
                });
            });
            match choice {
                Some(0) => {
                    let copy = doc.copy().clone();
                    app.merge_copy(&path, &copy);
                }
                Some(1) => app.open_document(*doc),
                Some(_) => {}
                None => app.dialog = Some(Dialog::OpenCopy(path, doc)),
            }
        }
        Dialog::File(mut d) => {
            let mut done = None;
            let mut cancel = false;
            let section_open = app.editor.section.is_some();
            let stories: Vec<String> = app
                .editor
                .scene()
                .stories
                .iter()
                .map(|s| s.name.clone())
                .collect();
            modal("file", &mut |ui| {
                file_dialog_ui(ui, &mut d, section_open, &stories, &mut done, &mut cancel)
            });
            if cancel {
                return;
            }
            match done {
                Some(()) => app.file_chosen(d),
                None => app.dialog = Some(Dialog::File(d)),
            }
        }
    }
}

/// What an SVG export draws: the open section, or the side face chosen here.
fn svg_choice_ui(ui: &mut Ui, d: &mut FileDialog, section_open: bool) {
    use geosketch_core::geometry::Face;
    if section_open {
        ui.label(RichText::new("The open section, at its vertical exaggeration.").weak());
        return;
    }
    ui.horizontal(|ui| {
        ui.label("Face");
        for (face, name) in [
            (Face::South, "South"),
            (Face::East, "East"),
            (Face::North, "North"),
            (Face::West, "West"),
        ] {
            ui.selectable_value(&mut d.face, face, name);
        }
    });
}

/// The file dialog's folder and its entries, to enter a folder or pick a file.
fn folder_ui(ui: &mut Ui, d: &mut FileDialog) {
    ui.label(RichText::new(d.dir.display().to_string()).small());
    let mut enter = None;
    egui::ScrollArea::vertical()
        .max_height(260.0)
        .show(ui, |ui| {
            if big_button_ui(ui, "Up one folder", false).clicked() {
                enter = Some("..".to_string());
            }
            for (name, is_dir) in &d.entries {
                let text = if *is_dir {
                    format!("{name}/")
                } else {
                    name.clone()
                };
                if big_button_ui(ui, text, d.name == *name).clicked() {
                    if *is_dir {
                        enter = Some(name.clone());
                    } else {
                        d.name = name.clone();
                    }
                }
            }
        });
    if let Some(name) = enter {
        d.enter(&name);
    }
}

fn file_dialog_ui(
    ui: &mut Ui,
    d: &mut FileDialog,
    section_open: bool,
    stories: &[String],
    done: &mut Option<()>,
    cancel: &mut bool,
) {
    ui.heading(match d.purpose {
        FilePurpose::Open => "Open a scene",
        FilePurpose::SaveAs => "Save the scene as",
        FilePurpose::Export => "Export the view as PNG",
        FilePurpose::Film => "Export a film",
        FilePurpose::ExportSvg => "Export a section as SVG",
        FilePurpose::Photo => "Import a photo of the outcrop (JPEG or PNG)",
        FilePurpose::Merge => "Merge another copy of this scene into it",
        FilePurpose::Terrain => "Import terrain: a digital elevation model (.asc or .tif)",
        FilePurpose::ExportModel => "Export the model for other 3D tools",
    });
    if crate::shell::FILES {
        folder_ui(ui, d);
    }
    ui.horizontal(|ui| {
        let label = ui.label("Name");
        ui.add(egui::TextEdit::singleline(&mut d.name).desired_width(320.0))
            .labelled_by(label.id);
    });
    if d.purpose == FilePurpose::SaveAs {
        ui.label(RichText::new("Ends in .gsk (compact) or .json (readable).").weak());
    }
    if matches!(d.purpose, FilePurpose::Export | FilePurpose::Film) {
        let most = if d.purpose == FilePurpose::Film {
            4096
        } else {
            8192
        };
        ui.horizontal(|ui| {
            let w = ui.label("Width");
            ui.add(
                egui::DragValue::new(&mut d.size[0])
                    .range(16..=most)
                    .suffix(" px"),
            )
            .labelled_by(w.id);
            let h = ui.label("height");
            ui.add(
                egui::DragValue::new(&mut d.size[1])
                    .range(16..=most)
                    .suffix(" px"),
            )
            .labelled_by(h.id);
        });
        ui.checkbox(&mut d.legend, "Legend beside the block");
    }
    if d.purpose == FilePurpose::Film {
        let tale = |k: Option<usize>| match k {
            Some(k) => stories.get(k).map_or("?", String::as_str),
            None => "The history (each event in turn)",
        };
        let l = ui.label("Tells");
        egui::ComboBox::from_id_salt("film story")
            .selected_text(tale(d.film_story))
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut d.film_story, None, tale(None));
                for k in 0..stories.len() {
                    ui.selectable_value(&mut d.film_story, Some(k), tale(Some(k)));
                }
            })
            .response
            .labelled_by(l.id);
        ui.horizontal(|ui| {
            let fps = ui.label("Frames a second");
            ui.add(egui::DragValue::new(&mut d.fps).range(1..=50))
                .labelled_by(fps.id);
            // A story keeps its own time.
            if d.film_story.is_none() {
                let each = ui.label("seconds for each event");
                ui.add(
                    egui::DragValue::new(&mut d.per_event_s)
                        .range(0.1..=60.0)
                        .speed(0.05)
                        .max_decimals(2),
                )
                .labelled_by(each.id);
            }
        });
        ui.label(
            RichText::new(
                "Ends in .gif (plays everywhere, 256 colours) or .png (an animated PNG, every colour). \
                 The last frame is held 2 s at the end.",
            )
            .weak(),
        );
    }
    if d.purpose == FilePurpose::ExportSvg {
        svg_choice_ui(ui, d, section_open);
    }
    if d.purpose == FilePurpose::ExportModel {
        ui.checkbox(
            &mut d.as_shown,
            "As the view shows it: cuts, exploded gap, hidden layers",
        );
        ui.label(
            RichText::new(
                "Ends in .glb (glTF: Blender, web viewers), .obj (older tools), .ts (each layer's \
                 top as a GOCAD surface) or .vtu (the model's cells, for ParaView; always whole).",
            )
            .weak(),
        );
    }
    if let Some(e) = &d.error {
        ui.label(RichText::new(e).color(egui::Color32::from_rgb(0xa0, 0x10, 0x10)));
    }
    ui.horizontal(|ui| {
        let verb = match d.purpose {
            FilePurpose::Open => "Open file",
            FilePurpose::SaveAs => "Save file",
            FilePurpose::Export => "Export image",
            FilePurpose::Film => "Export film",
            FilePurpose::ExportSvg => "Export figure",
            FilePurpose::Photo => "Import photo",
            FilePurpose::Merge => "Merge file",
            FilePurpose::Terrain => "Import DEM",
            FilePurpose::ExportModel => "Save model",
        };
        if big_button_ui(ui, verb, false).clicked() && !d.name.trim().is_empty() {
            *done = Some(());
        }
        if big_button_ui(ui, "Cancel", false).clicked() {
            *cancel = true;
        }
    });
}
