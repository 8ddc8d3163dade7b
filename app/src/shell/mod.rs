//! The shell: what holds the app together around the [`Editor`] and the [`Frames`]: startup
//! and crash recovery, autosave, dialogs, files, messages for the user, and the settings of
//! the screen (UI scale, how touches are taken). The egui screens ([`crate::ui`]) read it and
//! send intents to the editor through it; the window ([`crate::window`]) feeds it events.
//! Tests drive it through the same screens.

pub mod dialog;
mod live;
pub mod pen;

pub use live::ShareWindow;

use std::collections::{HashMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use geosketch_core::Scene;
use geosketch_core::file::SceneFormat;
use geosketch_core::merge::{ItemId, Versions};
use geosketch_input::{KindOverride, PointerKind, Recording, Sample};
use geosketch_platform::Gpu;

pub use dialog::{AfterUnsaved, Dialog, FileDialog, FilePurpose};

use crate::document::Document;
use crate::editor::{Editor, Note};
use crate::frames::Frames;
use crate::session::{Left, Session};

/// The example scene a first start opens.
pub const EXAMPLE_SCENE: &str = include_str!("../../../assets/scenes/river-evolution.json");

/// True where the app opens and saves files itself (the desktop). In the browser the sketch is
/// kept in the page's storage, and files are opened with the browser's pickers and saved
/// through them or as downloads ([`BrowserFiles`]); a PNG export is drawn as on the desktop and
/// downloaded.
pub const FILES: bool = !cfg!(target_arch = "wasm32");

/// What the screens ask of the browser's files (the page does it; see `crate::web`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BrowserFiles {
    /// Pick a scene file on the device and open it.
    Open,
    /// Pick a photo (or take one) and put it behind the open section.
    Photo,
    /// Pick a digital elevation model and make it the ground.
    Terrain,
    /// Save the scene in this format (to its file, to one the browser asks for, or as a
    /// download).
    Save(SceneFormat),
    /// Download the open section, or the south face, as an SVG figure.
    Figure,
    /// Download the model, as the view shows it, as a glTF binary.
    Model,
}

/// Seconds between autosaves while changes keep coming (a slider being dragged).
const AUTOSAVE_INTERVAL_S: f64 = 0.3;

/// Seconds between autosave attempts while they fail.
const AUTOSAVE_RETRY_S: f64 = 5.0;

/// Seconds a message that is not an error stays.
const MESSAGE_S: f64 = 4.0;

/// What [`App::save`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Saved {
    /// Saved to the document's file.
    Done,
    /// The document has no file yet: the file dialog asks for one.
    Asking,
    /// Saving failed (the message says why).
    Failed,
}

/// A message shown for a while at the bottom of the view.
#[derive(Clone, Debug, PartialEq)]
pub struct Message {
    /// The text.
    pub text: String,
    /// True for an error (shown until dismissed).
    pub error: bool,
    /// When it was posted, seconds.
    pub since: f64,
}

/// Startup options.
#[derive(Debug, Default)]
pub struct Options {
    /// The folder for the session files (default: the platform's application-data folder).
    pub data_dir: Option<PathBuf>,
    /// A scene file to open.
    pub open: Option<PathBuf>,
    /// Recover a crashed session without asking.
    pub recover: bool,
    /// A recording to play once started.
    pub play: Option<PathBuf>,
    /// Save as this file once the recording has played (or at once).
    pub save_as: Option<PathBuf>,
    /// Quit once the recording has played and the file is saved.
    pub quit: bool,
}

/// The app.
#[derive(Debug)]
pub struct App {
    /// The scene being edited, the tools, the camera and the view.
    pub editor: Editor,
    /// What the view shows.
    pub frames: Frames,
    /// The UI scale (1: normal; up to 2.5 for a classroom).
    pub ui_scale: f32,
    /// How touches are taken.
    pub kind_override: KindOverride,
    /// What the window knows of each touch id (pen or finger).
    pub touch_kinds: HashMap<u64, PointerKind>,
    /// The tilt (`[x, y]`, radians) of each of this frame's touch events of a pen, in order,
    /// by touch id, where the platform gives it beside egui's touch events, which carry none
    /// (the browser's Pointer Events).
    pub pen_tilts: HashMap<u64, VecDeque<[f32; 2]>>,
    /// What the mouse pointer is (a pen on an X11 tablet).
    pub mouse_kind: PointerKind,
    /// The mouse pointer's moves this frame, where each was (window points) and the pen axes
    /// that came with it (an X11 tablet's pressure and tilt; none from a mouse).
    pub pen_moves: Vec<(egui::Pos2, geosketch_platform::PenAxes)>,
    /// The pen axes now, for a press or a release of the mouse pointer.
    pub pen_now: geosketch_platform::PenAxes,
    /// How the pen's pressure is taken ([`App::set_pen`] changes it).
    pub pen: pen::PenSettings,
    /// The dialog shown, if any.
    pub dialog: Option<Dialog>,
    /// Messages for the user.
    pub messages: Vec<Message>,
    /// Where the view is in the window, points.
    pub view_rect: Option<egui::Rect>,
    /// The backdrop photos decoded for display, by their bytes.
    pub photo_textures: crate::ui::viewport::PhotoTextures,
    /// Set when the app may close.
    pub quit: bool,
    /// Set when the user chose not to keep the sketch on quitting.
    pub discard_on_quit: bool,
    session: Option<Session>,
    autosaved_at: f64,
    autosave_error: bool,
    pending_save_as: Option<PathBuf>,
    quit_when_done: bool,
    /// In the browser: a file to open or save, asked by the screens, for the page to do.
    pub browser_files: Option<BrowserFiles>,
    /// The scene shared with other devices, or joined, if it is.
    pub live: Option<crate::sync::live::Live>,
    /// The *Share* window.
    pub share: ShareWindow,
    /// The interpretation drawn beside the view, as far as its edits went then.
    beside_seen: Option<(ItemId, Versions)>,
}

/// The example scene (a test holds it valid; were it not, an empty box).
pub fn example_scene() -> Scene {
    geosketch_core::json::scene_from_json(EXAMPLE_SCENE).unwrap_or_else(|_| Scene::blank())
}

impl App {
    /// Takes the pen's pressure as `pen` says from the next stroke on, and keeps the settings
    /// for the next start.
    pub fn set_pen(&mut self, pen: pen::PenSettings) {
        self.use_pen(pen);
        #[cfg(not(target_arch = "wasm32"))]
        let kept = match &self.session {
            Some(s) => geosketch_core::file::write_atomic(
                &s.dir().join(pen::FILE),
                pen.to_json().as_bytes(),
            )
            .map_err(|e| format!("{e}")),
            None => Ok(()),
        };
        #[cfg(target_arch = "wasm32")]
        let kept = crate::web::store::keep_setting("pen", &pen.to_json());
        if let Err(e) = kept {
            self.error(format!(
                "The pen settings apply now but could not be kept for the next start: {e}"
            ));
        }
    }

    /// Takes the pen's pressure as `pen` says, from the next stroke on.
    pub(crate) fn use_pen(&mut self, pen: pen::PenSettings) {
        self.pen = pen;
        self.editor.sketcher.set_pressure(pen.pressure());
    }

    /// The pen axes that came with the mouse pointer's move to `pos` this frame (none from a
    /// mouse, or when no move was there).
    pub fn pen_axes_at(&self, pos: egui::Pos2) -> geosketch_platform::PenAxes {
        self.pen_moves
            .iter()
            .map(|(p, axes)| (p.distance_sq(pos), *axes))
            .filter(|(d, _)| *d < 1.0)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, axes)| axes)
            .unwrap_or_default()
    }

    /// An app on `doc`, without a renderer or a session yet.
    pub fn new(doc: Document) -> App {
        App {
            editor: Editor::new(doc),
            frames: Frames::new(),
            ui_scale: 1.0,
            kind_override: KindOverride::Auto,
            touch_kinds: HashMap::new(),
            pen_tilts: HashMap::new(),
            mouse_kind: PointerKind::Mouse,
            pen_moves: Vec::new(),
            pen_now: Default::default(),
            pen: pen::PenSettings::default(),
            dialog: None,
            messages: Vec::new(),
            view_rect: None,
            photo_textures: Default::default(),
            quit: false,
            discard_on_quit: false,
            session: None,
            autosaved_at: f64::NEG_INFINITY,
            autosave_error: false,
            pending_save_as: None,
            quit_when_done: false,
            browser_files: None,
            live: None,
            share: ShareWindow::default(),
            beside_seen: None,
        }
    }

    /// Starts the app as a user starts it: the session folder, crash recovery, the last
    /// session or the example scene, the file named on the command line.
    pub fn start(options: Options) -> App {
        // (text, is an error)
        let mut messages: Vec<(String, bool)> = Vec::new();
        let dir = options
            .data_dir
            .clone()
            .unwrap_or_else(geosketch_platform::data_dir);
        let session = match Session::open(&dir) {
            Ok(s) => Some(s),
            Err(e) => {
                messages.push((
                    format!("Autosave is off: {e:#}. Save your work with Save as."),
                    true,
                ));
                None
            }
        };
        let (crashed, problems) = session.as_ref().map(Session::crashed).unwrap_or_default();
        for p in problems {
            messages.push((
                format!("A session file could not be read and was left alone: {p}"),
                true,
            ));
        }
        let mut doc = None;
        let mut dialog = None;
        if let Some(path) = &options.open {
            match Document::open(path) {
                Ok(opened) => doc = Some(opened),
                Err(e) => messages.push((format!("{e:#}"), true)),
            }
        }
        if !crashed.is_empty() {
            if options.recover {
                let mut crashed = crashed;
                let newest = crashed.remove(0);
                if let Err(e) = crate::session::remove(&newest.path) {
                    messages.push((format!("{e:#}"), true));
                }
                messages.push(("Recovered the sketch from the last session.".into(), false));
                doc = Some(newest.document);
                dialog = (!crashed.is_empty()).then_some(Dialog::Recover(crashed));
            } else {
                dialog = Some(Dialog::Recover(crashed));
            }
        }
        if doc.is_none()
            && let Some(last) = session.as_ref().and_then(Session::last)
        {
            match last {
                Ok(left) => doc = Some(left.document),
                Err(e) => messages.push((
                    format!("The last session could not be resumed: {e:#}"),
                    true,
                )),
            }
        }
        let doc = doc.unwrap_or_else(|| Document::new(example_scene(), None));
        let mut app = App::new(doc);
        match std::fs::read_to_string(dir.join(pen::FILE)) {
            Ok(text) => match pen::PenSettings::from_json(&text) {
                Ok(p) => app.use_pen(p),
                Err(e) => messages.push((format!("{e:#}; the defaults are used."), true)),
            },
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => messages.push((format!("The pen settings could not be read: {e}"), true)),
        }
        app.session = session;
        app.dialog = dialog;
        for (text, error) in messages {
            if error {
                app.error(text);
            } else {
                app.info(text);
            }
        }
        if let Some(path) = &options.play {
            match std::fs::read_to_string(path)
                .map_err(anyhow::Error::from)
                .and_then(|t| Ok(Recording::parse(&t)?))
            {
                Ok(recording) => app.editor.play(recording),
                Err(e) => app.error(format!("{}: {e:#}", path.display())),
            }
        }
        app.pending_save_as = options.save_as;
        app.quit_when_done = options.quit;
        app
    }

    /// Keeps the view beside on the interpretation chosen for it, as it is now (it closes
    /// when that one opens or is deleted).
    fn update_beside(&mut self) {
        let copy = self.editor.doc().copy();
        let open = copy.open_alternative();
        let chosen = self
            .editor
            .beside
            .filter(|id| *id != open)
            .and_then(|id| copy.alternatives().into_iter().find(|a| a.id == id));
        let Some(chosen) = chosen else {
            if self.editor.beside.is_some() {
                self.editor.set_beside(None);
            }
            self.beside_seen = None;
            if self.frames.beside().is_some() {
                self.frames.hide_beside();
            }
            return;
        };
        let versions = copy.alternative_versions(chosen.id);
        let seen = self
            .beside_seen
            .as_ref()
            .is_some_and(|(id, v)| *id == chosen.id && *v == versions);
        let named = self
            .frames
            .beside()
            .is_some_and(|b| b.alternative == chosen.id && b.name == chosen.name);
        if seen && named {
            return;
        }
        if let Some(scene) = copy.alternative_scene(chosen.id) {
            self.frames
                .show_beside(chosen.id, &chosen.name, Arc::new(scene));
            self.beside_seen = Some((chosen.id, versions));
        }
    }

    /// Starts the render worker on `gpu`; `notify` wakes the UI when a frame is ready.
    pub fn start_renderer(&mut self, gpu: Arc<Gpu>, notify: Box<dyn Fn() + Send>) {
        if let Err(e) = self.frames.start(gpu, notify) {
            self.error(format!("The 3D view cannot be drawn on this GPU: {e:#}"));
        }
    }

    /// The time, seconds (from the UI's clock).
    pub fn now(&self) -> f64 {
        self.editor.now
    }

    /// Posts a message.
    pub fn info(&mut self, text: impl Into<String>) {
        self.post(text.into(), false);
    }

    /// Posts an error (shown until dismissed).
    pub fn error(&mut self, text: impl Into<String>) {
        self.post(text.into(), true);
    }

    fn post(&mut self, text: String, error: bool) {
        self.messages.push(Message {
            text,
            error,
            since: self.editor.now,
        });
    }

    /// Posts what the editor and the frames have to say.
    fn post_notes(&mut self) {
        let notes: Vec<Note> = self
            .editor
            .take_notes()
            .into_iter()
            .chain(self.frames.take_notes())
            .collect();
        for note in notes {
            match note {
                Note::Info(text) => self.info(text),
                Note::Error(text) => self.error(text),
            }
        }
    }

    /// One pointer sample in the view (positions in points from the view's top left); none
    /// reaches the editor while a dialog is open.
    pub fn pointer(&mut self, sample: &Sample) {
        if self.dialog.is_none() {
            self.editor.pointer(sample);
        }
    }

    /// Once per UI frame at time `now`: plays, takes finished frames, asks for the next one,
    /// autosaves, fades messages. Returns how soon (seconds) the UI should run again without
    /// input, if at all.
    pub fn update(&mut self, ctx: &egui::Context, now: f64) -> Option<f64> {
        let mut wake = self.editor.tick(now);
        let mut soon = |s: f64| wake = Some(wake.map_or(s, |w: f64| w.min(s)));
        self.frames.take(ctx, &mut self.editor);
        self.update_beside();
        self.frames.request(&mut self.editor);
        if self.editor.interacting() {
            // A full-resolution frame once the interaction settles.
            soon(self.editor.settles_in().max(0.02));
        }
        if let Some(s) = self.live_update() {
            soon(s);
        }
        if let Some(s) = self.autosave() {
            soon(s);
        }
        self.post_notes();
        if let Some(s) = self.fade_messages(ctx) {
            soon(s);
        }
        self.scripted_end();
        wake
    }

    /// Writes the session when the document moved on, at most every
    /// [`AUTOSAVE_INTERVAL_S`]; returns when to try again if it is still behind.
    fn autosave(&mut self) -> Option<f64> {
        let now = self.editor.now;
        let session = self.session.as_mut()?;
        if !session.behind(self.editor.doc()) {
            return None;
        }
        let since = now - self.autosaved_at;
        let interval = if self.autosave_error {
            AUTOSAVE_RETRY_S
        } else {
            AUTOSAVE_INTERVAL_S
        };
        if since >= interval {
            self.autosaved_at = now;
            match session.write(self.editor.doc()) {
                Ok(()) => {
                    if self.autosave_error {
                        self.autosave_error = false;
                        self.info("Autosave works again.");
                    }
                }
                Err(e) => {
                    if !self.autosave_error {
                        self.autosave_error = true;
                        self.error(format!(
                            "Autosave failed: {e:#}. Your sketch is still open; save it somewhere else with Save as."
                        ));
                    }
                }
            }
        }
        let behind = self
            .session
            .as_ref()
            .is_some_and(|s| s.behind(self.editor.doc()));
        behind.then(|| (interval - since).max(0.01))
    }

    /// Drops messages that have been shown long enough; returns when the next one goes.
    fn fade_messages(&mut self, ctx: &egui::Context) -> Option<f64> {
        let now = self.editor.now;
        let before = self.messages.len();
        self.messages
            .retain(|m| m.error || now - m.since < MESSAGE_S);
        if self.messages.len() != before {
            ctx.request_repaint();
        }
        self.messages
            .iter()
            .filter(|m| !m.error)
            .map(|m| m.since)
            .reduce(f64::min)
            .map(|m| (m + MESSAGE_S - now).max(0.05))
    }

    /// Scripted runs: save and quit once the recording has played.
    fn scripted_end(&mut self) {
        if self.editor.playing_recording() || self.editor.interacting() {
            return;
        }
        if let Some(path) = self.pending_save_as.take() {
            match self.editor.save_as(&path) {
                Ok(()) => self.info(format!("Saved {}", path.display())),
                Err(e) => self.error(format!("{e:#}")),
            }
        }
        if self.quit_when_done && self.frames.exporting() == 0 {
            self.quit = true;
        }
    }

    /// Waits until the frame for the latest request is on screen (tests, exports).
    pub fn wait_for_frame(&mut self, ctx: &egui::Context, timeout: std::time::Duration) -> bool {
        self.frames.wait_for_frame(ctx, &mut self.editor, timeout)
    }

    /// Exports the view as a PNG of `size` pixels.
    pub fn export(&mut self, path: PathBuf, size: [u32; 2], legend: bool) {
        if let Err(Note::Error(e) | Note::Info(e)) =
            self.frames.export(&mut self.editor, path, size, legend)
        {
            self.error(e);
        }
    }

    /// Starts the film a film dialog asks for.
    fn export_film(&mut self, dialog: &FileDialog) -> anyhow::Result<()> {
        anyhow::ensure!(
            (16..=4096).contains(&dialog.size[0]) && (16..=4096).contains(&dialog.size[1]),
            "a film's frames must be between 16 and 4096 pixels a side"
        );
        let timing = crate::film::Timing {
            fps: dialog.fps,
            per_event_s: dialog.per_event_s,
            hold_s: 2.0,
        };
        self.frames.export_film(
            &self.editor,
            dialog.path(),
            dialog.size,
            timing,
            dialog.legend,
            dialog.film_story,
        )
    }

    /// Starts a new sketch (asks first when there are unsaved changes).
    pub fn new_sketch(&mut self, ask: bool) {
        if ask && self.editor.doc().is_unsaved() {
            self.dialog = Some(Dialog::Unsaved(AfterUnsaved::New));
            return;
        }
        self.replace_document(Document::new(Scene::blank(), None));
    }

    fn replace_document(&mut self, doc: Document) {
        self.editor.replace_document(doc);
        if let Some(s) = &mut self.session {
            s.invalidate();
        }
        self.autosaved_at = f64::NEG_INFINITY;
    }

    /// Opens a scene file; a damaged file changes nothing. A file that is another copy of
    /// the open scene, with edits this one lacks, asks whether to merge it in instead (a
    /// copy with nothing new, such as the file as last saved, just opens).
    pub fn open(&mut self, path: &Path) -> anyhow::Result<()> {
        let doc = Document::open(path)?;
        self.open_read(path, doc);
        Ok(())
    }

    /// Opens `doc`, read from the file `path`, as [`App::open`] does.
    pub fn open_read(&mut self, path: &Path, doc: Document) {
        let open = self.editor.doc();
        let brings_edits = || {
            let mut trial = open.copy().clone();
            trial.merge(doc.copy()) && trial.scene() != open.scene()
        };
        if doc.copy().shares_history(open.copy()) && brings_edits() {
            self.dialog = Some(Dialog::OpenCopy(path.to_path_buf(), Box::new(doc)));
            return;
        }
        self.open_document(doc);
    }

    /// Opens a document read from a file.
    pub fn open_document(&mut self, doc: Document) {
        let name = doc
            .path()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        self.replace_document(doc);
        self.info(format!("Opened {name}"));
    }

    /// Merges a scene file into the open scene (*Import and merge*): afterwards the scene
    /// has the edits of both. A damaged file changes nothing.
    pub fn merge_file(&mut self, path: &Path) -> anyhow::Result<()> {
        let replica = self.editor.doc().copy().replica();
        let copy = geosketch_core::file::load_mergeable(path, replica)?;
        self.merge_copy(path, &copy);
        Ok(())
    }

    /// Merges another copy of the scene into the open one and says what came of it.
    pub fn merge_copy(&mut self, path: &Path, copy: &geosketch_core::merge::Mergeable) {
        let shared = self.editor.doc().copy().shares_history(copy);
        let before = self.editor.scene().events.len();
        if !self.editor.merge_copy(copy) {
            self.info(format!(
                "{} has no edit this scene lacks: nothing to merge",
                path.display()
            ));
            return;
        }
        let after = self.editor.scene().events.len();
        let mut text = format!(
            "Merged {}: {after} events ({:+}).",
            path.display(),
            after as i64 - before as i64
        );
        if !shared {
            text.push_str(" The two shared no history: their events are side by side.");
        }
        self.info(text);
        let hidden = self.editor.doc().copy().hidden().to_vec();
        for h in hidden {
            self.error(format!(
                "Left out of the merged scene until one of its parts is edited again: {h}"
            ));
        }
    }

    /// Saves to the document's file, or asks for one (the file dialog opens).
    pub fn save(&mut self) -> Saved {
        match self.editor.save() {
            Ok(true) => {
                let name = self
                    .editor
                    .doc()
                    .path()
                    .map(|p| p.display().to_string())
                    .unwrap_or_default();
                self.info(format!("Saved {name}{}", self.json_keeps_one()));
                Saved::Done
            }
            Ok(false) => {
                self.file_dialog(FilePurpose::SaveAs);
                Saved::Asking
            }
            Err(e) => {
                self.error(format!("Not saved: {e:#}"));
                Saved::Failed
            }
        }
    }

    /// Saves, then quits or starts anew (once a file is chosen, if there is none yet); when
    /// the save fails the question is asked again.
    pub fn save_then(&mut self, after: AfterUnsaved) {
        match self.save() {
            Saved::Done => self.after_unsaved(after),
            Saved::Asking => {
                if let Some(Dialog::File(d)) = &mut self.dialog {
                    d.then = Some(after);
                }
            }
            Saved::Failed => self.dialog = Some(Dialog::Unsaved(after)),
        }
    }

    /// Quits or starts anew without saving the changes (the session is not kept either).
    pub fn discard_then(&mut self, after: AfterUnsaved) {
        if after == AfterUnsaved::Quit {
            self.discard_on_quit = true;
        }
        self.after_unsaved(after);
    }

    fn after_unsaved(&mut self, after: AfterUnsaved) {
        match after {
            AfterUnsaved::Quit => self.quit = true,
            AfterUnsaved::New => self.new_sketch(false),
        }
    }

    /// Saves as `path` (.gsk or .json).
    pub fn save_as(&mut self, path: &Path) -> anyhow::Result<()> {
        self.editor.save_as(path)?;
        self.info(format!("Saved {}{}", path.display(), self.json_keeps_one()));
        Ok(())
    }

    /// What a save to scene JSON left out of a scene with several interpretations, said.
    fn json_keeps_one(&self) -> String {
        let doc = self.editor.doc();
        let n = doc.alternatives().len();
        let json = doc.path().and_then(|p| SceneFormat::of_path(p).ok()) == Some(SceneFormat::Json);
        if json && n > 1 {
            format!(
                " (scene JSON keeps only the open interpretation; save as .gsk to keep all {n})"
            )
        } else {
            String::new()
        }
    }

    /// Opens the file dialog for a purpose.
    pub fn file_dialog(&mut self, purpose: FilePurpose) {
        let dir = self
            .editor
            .doc()
            .path()
            .and_then(|p| p.parent())
            .filter(|p| !p.as_os_str().is_empty())
            .map(Path::to_path_buf)
            .or_else(|| std::env::current_dir().ok())
            // The browser's files have no folder: the name is the download's.
            .unwrap_or_else(|| PathBuf::from(if FILES { "." } else { "" }));
        let stem = self
            .editor
            .doc()
            .path()
            .and_then(|p| p.file_stem())
            .map_or("sketch".to_string(), |s| s.to_string_lossy().into_owned());
        let name = match purpose {
            FilePurpose::Open | FilePurpose::Photo | FilePurpose::Merge | FilePurpose::Terrain => {
                String::new()
            }
            FilePurpose::SaveAs => format!("{stem}.gsk"),
            FilePurpose::Export => format!("{stem}.png"),
            FilePurpose::Film => format!("{stem}.gif"),
            FilePurpose::ExportSvg => format!("{stem}-section.svg"),
            FilePurpose::ExportModel => format!("{stem}.glb"),
        };
        let mut dialog = FileDialog::new(purpose, dir, name);
        // An image as wide as a screen; a film smaller, to stay quick to make and to send.
        let wide = match purpose {
            FilePurpose::Export => Some(1920),
            FilePurpose::Film => Some(960),
            _ => None,
        };
        if let Some(wide) = wide {
            let s = self.frames.render_settings(&self.editor, 1.0);
            let w = if purpose == FilePurpose::Film {
                wide
            } else {
                s.width.max(wide)
            };
            dialog.size = [
                w,
                (f64::from(w) * f64::from(s.height) / f64::from(s.width.max(1))) as u32,
            ];
        }
        if purpose == FilePurpose::Film {
            // The story the view shows, else the scene's first; the history without one.
            let stories = self.editor.scene().stories.len();
            dialog.film_story = self
                .editor
                .story
                .as_ref()
                .map(|v| v.story)
                .filter(|k| *k < stories)
                .or((stories > 0).then_some(0));
        }
        self.dialog = Some(Dialog::File(dialog));
    }

    /// Carries out a file dialog's choice; on failure the dialog stays with the reason.
    pub fn file_chosen(&mut self, mut dialog: FileDialog) {
        let path = dialog.path();
        let result = match dialog.purpose {
            FilePurpose::Open => self.open(&path),
            FilePurpose::Merge => self.merge_file(&path),
            FilePurpose::SaveAs => self.save_as(&path),
            FilePurpose::Photo => self.editor.import_photo(&path),
            FilePurpose::Terrain => self.editor.import_terrain(&path),
            FilePurpose::ExportSvg => self.editor.export_svg(&path, dialog.face).map(|()| {
                self.info(format!("Exported {}", path.display()));
            }),
            FilePurpose::Film => self.export_film(&dialog),
            FilePurpose::ExportModel => {
                self.editor
                    .export_model(&path, dialog.as_shown)
                    .map(|written| {
                        let names: Vec<String> =
                            written.iter().map(|p| p.display().to_string()).collect();
                        self.info(format!("Exported {}", names.join(" and ")));
                    })
            }
            FilePurpose::Export => {
                if path
                    .extension()
                    .and_then(|e| e.to_str())
                    .map(str::to_ascii_lowercase)
                    .as_deref()
                    != Some("png")
                {
                    Err(anyhow::anyhow!(
                        "an export is a PNG: give the name the .png extension"
                    ))
                } else if !(16..=8192).contains(&dialog.size[0])
                    || !(16..=8192).contains(&dialog.size[1])
                {
                    Err(anyhow::anyhow!(
                        "the size must be between 16 and 8192 pixels a side"
                    ))
                } else {
                    self.export(path, dialog.size, dialog.legend);
                    Ok(())
                }
            }
        };
        match result {
            Ok(()) => {
                if let Some(after) = dialog.then {
                    self.after_unsaved(after);
                }
            }
            Err(e) => {
                dialog.error = Some(format!("{e:#}"));
                self.dialog = Some(Dialog::File(dialog));
            }
        }
    }

    /// The window was asked to close: quits, or asks about unsaved changes first.
    pub fn request_close(&mut self) {
        if self.editor.doc().is_unsaved() {
            self.dialog = Some(Dialog::Unsaved(AfterUnsaved::Quit));
        } else {
            self.quit = true;
        }
    }

    /// Recovers a crashed session's document (its file is then removed).
    pub fn recover(&mut self, left: Left) {
        if let Err(e) = crate::session::remove(&left.path) {
            self.error(format!("{e:#}"));
        }
        self.replace_document(left.document);
        self.info("Recovered the sketch from the last session.");
    }

    /// Ends the app: the session is kept for the next start (or dropped, `keep` false).
    pub fn shut_down(&mut self, keep: bool) {
        self.frames.stop();
        if let Some(session) = self.session.take()
            && let Err(e) = session.close(self.editor.doc(), keep)
        {
            eprintln!("geosketch: {e:#}");
        }
    }

    /// The session's folder, if autosave is on.
    pub fn session_dir(&self) -> Option<&Path> {
        self.session.as_ref().map(Session::dir)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_example_scene_is_valid() {
        let scene = geosketch_core::json::scene_from_json(EXAMPLE_SCENE);
        assert!(scene.is_ok_and(|s| s.validate().is_ok() && !s.events.is_empty()));
    }
}
