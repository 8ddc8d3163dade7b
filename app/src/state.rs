//! The app's state and everything it does, apart from drawing widgets: the document, the
//! tools, the camera and the view, the render worker's frames, picking, autosave, files.
//! The egui screens ([`crate::ui`]) read and change it; the window ([`crate::window`]) feeds
//! it events. Tests drive it through the same screens.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use geosketch_core::file::load_scene;
use geosketch_core::{EventKind, EventUid, Model, Scene};
use geosketch_input::{
    Candidate, KindOverride, Operator, PenPoint, PointerKind, Recording, RouterEvent, Sample,
    Surface, Tool,
};
use geosketch_platform::Gpu;

use crate::camera::{Camera, Preset, Projection};
use crate::document::Document;
use crate::navigate::navigate;
use crate::pick::CameraSurface;
use crate::render::RenderSettings;
use crate::session::{Left, Session};
use crate::tools::{Outcome, Sketcher, ToolEvent};
use crate::worker::{Job, Reply, Worker};

/// The example scene a first start opens.
pub const EXAMPLE_SCENE: &str = include_str!("../../assets/scenes/river-evolution.json");

/// How far a finger may miss a stroke and still pick it, points.
pub const PICK_MARGIN_PT: f64 = 16.0;

/// Seconds after the last navigation or stroke sample during which frames are drawn at half
/// resolution (they come twice as fast).
const INTERACTIVE_S: f64 = 0.35;

/// Seconds between autosaves while changes keep coming (a slider being dragged).
const AUTOSAVE_INTERVAL_S: f64 = 0.3;

/// Seconds per event when the time slider plays.
pub const PLAY_STEP_S: f64 = 0.8;

/// The longest side of a frame drawn for the view, pixels.
const MAX_FRAME_SIDE: f64 = 2048.0;

/// What the time slider shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeMode {
    /// The layers of the first events as they are at the end (the later events hidden).
    Final,
    /// The model as it was right after an event (the later events not yet happened).
    State,
}

/// The view's options besides the camera.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewOptions {
    /// A vertical cut at this x (the block east of it removed).
    pub cut_x: Option<f64>,
    /// A vertical cut at this y (the block south of it removed).
    pub cut_y: Option<f64>,
    /// Exploded view gap, metres (0: off).
    pub exploded_gap_m: f64,
    /// Staircase view.
    pub staircase: bool,
    /// The time slider: show up to this many events (`None`: all).
    pub time: Option<usize>,
    /// What the time slider shows.
    pub time_mode: TimeMode,
    /// The time slider is playing: it last stepped at this time, seconds.
    pub playing: Option<f64>,
}

impl Default for ViewOptions {
    fn default() -> Self {
        Self {
            cut_x: None,
            cut_y: None,
            exploded_gap_m: 0.0,
            staircase: false,
            time: None,
            time_mode: TimeMode::Final,
            playing: None,
        }
    }
}

/// The inferred operator of the last stroke and its runners-up, offered as one-tap choices.
#[derive(Clone, Debug)]
pub struct Alternatives {
    /// The candidates, best first.
    pub candidates: Vec<Candidate>,
    /// The one in effect.
    pub chosen: usize,
    /// Whether the one in effect changed the scene (one undo step).
    changed: bool,
    /// When they were offered, seconds.
    pub since: f64,
}

/// A dialog on top of everything.
#[derive(Debug)]
pub enum Dialog {
    /// Sessions that a crash left: recover the newest, or discard them.
    Recover(Vec<Left>),
    /// Choosing a file.
    File(FileDialog),
    /// Closing (or starting anew) with changes not saved to a file.
    Unsaved(AfterUnsaved),
}

/// What to do once unsaved changes are dealt with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AfterUnsaved {
    /// Quit the app.
    Quit,
    /// Start a new sketch.
    New,
}

/// What a file dialog is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilePurpose {
    /// Open a scene.
    Open,
    /// Save the scene as.
    SaveAs,
    /// Export a PNG of the view.
    Export,
}

/// The in-app file dialog: a folder listing and a name.
#[derive(Clone, Debug)]
pub struct FileDialog {
    /// What for.
    pub purpose: FilePurpose,
    /// The folder shown.
    pub dir: PathBuf,
    /// The file name typed or picked.
    pub name: String,
    /// The folder's entries: sub-folders (true) and scene or image files.
    pub entries: Vec<(String, bool)>,
    /// Export size, pixels.
    pub size: [u32; 2],
    /// What went wrong last, if anything.
    pub error: Option<String>,
    /// After a save: quit or start anew.
    pub then: Option<AfterUnsaved>,
}

impl FileDialog {
    /// A dialog in `dir`.
    pub fn new(purpose: FilePurpose, dir: PathBuf, name: String) -> Self {
        let mut d = Self {
            purpose,
            dir,
            name,
            entries: Vec::new(),
            size: [1920, 1080],
            error: None,
            then: None,
        };
        d.refresh();
        d
    }

    /// Lists the folder again.
    pub fn refresh(&mut self) {
        let wanted: &[&str] = match self.purpose {
            FilePurpose::Export => &["png"],
            _ => &["gsk", "json"],
        };
        let mut entries = Vec::new();
        if let Ok(list) = std::fs::read_dir(&self.dir) {
            for e in list.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if name.starts_with('.') {
                    continue;
                }
                let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
                let ext = Path::new(&name)
                    .extension()
                    .and_then(|x| x.to_str())
                    .map(str::to_ascii_lowercase);
                if is_dir || ext.is_some_and(|x| wanted.contains(&x.as_str())) {
                    entries.push((name, is_dir));
                }
            }
        }
        entries.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
        self.entries = entries;
    }

    /// Enters a sub-folder (or the parent for `..`).
    pub fn enter(&mut self, name: &str) {
        if name == ".." {
            if let Some(parent) = self.dir.parent() {
                self.dir = parent.to_path_buf();
            }
        } else {
            self.dir = self.dir.join(name);
        }
        self.refresh();
    }

    /// The chosen path.
    pub fn path(&self) -> PathBuf {
        let typed = PathBuf::from(self.name.trim());
        if typed.is_absolute() {
            typed
        } else {
            self.dir.join(typed)
        }
    }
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

/// The frame on screen.
pub struct Shown {
    /// The image, as an egui texture.
    pub texture: egui::TextureHandle,
    /// The settings it was drawn with.
    pub settings: RenderSettings,
    /// World to clip space of the frame.
    pub world_to_clip: glam::DMat4,
    /// The request it answers.
    pub id: u64,
}

impl std::fmt::Debug for Shown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Shown")
            .field("id", &self.id)
            .field("size", &self.texture.size())
            .finish_non_exhaustive()
    }
}

impl Shown {
    /// Where a world point is in the frame, as fractions of its width and height.
    pub fn project(&self, world: [f64; 3]) -> Option<[f64; 2]> {
        crate::camera::frame_position(&self.world_to_clip, world).map(|(p, _)| p)
    }
}

/// Picking on the CPU: the committed scene's surface as the camera sees it.
#[derive(Debug)]
struct Picking {
    model: Model,
    revision: u64,
    surface: Option<CameraSurface>,
}

/// A recording played into the app (for demonstrations and the end-to-end test).
#[derive(Debug)]
struct Player {
    recording: Recording,
    next: usize,
    started: f64,
}

/// Brings the picking model up to the document and the surface up to the camera.
fn picking_surface<'a>(
    picking: &'a mut Option<Picking>,
    doc: &Document,
    camera: Camera,
    viewport: [f64; 2],
) -> Option<&'a CameraSurface> {
    let revision = doc.revision();
    if picking.as_ref().is_none_or(|p| p.revision != revision) {
        let scene = doc.scene().clone();
        let model = match picking.take() {
            Some(mut p) if p.model.grid() == &scene.grid => {
                p.model.update(scene).ok().map(|_| p.model)
            }
            _ => Model::new(scene).ok(),
        };
        *picking = model.map(|model| Picking {
            model,
            revision,
            surface: None,
        });
    }
    let p = picking.as_mut()?;
    let fresh = p
        .surface
        .as_ref()
        .is_some_and(|s| *s.camera() == camera && s.viewport_pt() == viewport);
    if !fresh {
        p.surface = Some(CameraSurface::new(camera, viewport, &p.model));
    }
    p.surface.as_ref()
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
    /// The document.
    pub doc: Document,
    /// The tools.
    pub sketcher: Sketcher,
    /// The camera.
    pub camera: Camera,
    /// Cuts, exploded, staircase, time.
    pub view: ViewOptions,
    /// The UI scale (1: normal; up to 2.5 for a classroom).
    pub ui_scale: f32,
    /// How touches are taken.
    pub kind_override: KindOverride,
    /// What the window knows of each touch id (pen or finger).
    pub touch_kinds: HashMap<u64, PointerKind>,
    /// What the mouse pointer is (a pen on an X11 tablet).
    pub mouse_kind: PointerKind,
    /// The last stroke's operator and its alternatives.
    pub alternatives: Option<Alternatives>,
    /// The dialog shown, if any.
    pub dialog: Option<Dialog>,
    /// Messages for the user.
    pub messages: Vec<Message>,
    /// The view's size, points.
    pub viewport_pt: [f64; 2],
    /// Where the view is in the window, points.
    pub view_rect: Option<egui::Rect>,
    /// Pixels per point of the screen.
    pub pixels_per_point: f32,
    /// The frame on screen.
    pub shown: Option<Shown>,
    /// Set when the app may close.
    pub quit: bool,
    /// Set when the user chose not to keep the sketch on quitting.
    pub discard_on_quit: bool,
    /// The time, seconds (from the UI's clock).
    pub now: f64,
    /// The adapter the view is drawn on, in words.
    pub adapter: Option<String>,
    worker: Option<Worker>,
    next_id: u64,
    last_job: Option<(Scene, RenderSettings)>,
    ink: Option<(u64, Vec<PenPoint>)>,
    picking: Option<Picking>,
    session: Option<Session>,
    autosaved_at: f64,
    autosave_error: bool,
    gesture_camera: Camera,
    interacting_until: f64,
    player: Option<Player>,
    pending_save_as: Option<PathBuf>,
    quit_when_done: bool,
    exporting: usize,
}

fn camera_for(scene: &Scene, viewport_pt: [f64; 2]) -> Camera {
    Camera::preset(
        Preset::Oblique,
        scene.grid.size_m,
        viewport_pt[0] / viewport_pt[1].max(1.0),
    )
}

/// The example scene (a test holds it valid; were it not, an empty box).
pub fn example_scene() -> Scene {
    geosketch_core::json::scene_from_json(EXAMPLE_SCENE).unwrap_or_else(|_| Scene::blank())
}

impl App {
    /// An app on `doc`, without a renderer or a session yet.
    pub fn new(doc: Document) -> App {
        let viewport_pt = [1000.0, 700.0];
        let camera = camera_for(doc.scene(), viewport_pt);
        App {
            doc,
            sketcher: Sketcher::new(),
            camera,
            view: ViewOptions::default(),
            ui_scale: 1.0,
            kind_override: KindOverride::Auto,
            touch_kinds: HashMap::new(),
            mouse_kind: PointerKind::Mouse,
            alternatives: None,
            dialog: None,
            messages: Vec::new(),
            viewport_pt,
            view_rect: None,
            pixels_per_point: 1.0,
            shown: None,
            quit: false,
            discard_on_quit: false,
            now: 0.0,
            adapter: None,
            worker: None,
            next_id: 0,
            last_job: None,
            ink: None,
            picking: None,
            session: None,
            autosaved_at: f64::NEG_INFINITY,
            autosave_error: false,
            gesture_camera: camera,
            interacting_until: f64::NEG_INFINITY,
            player: None,
            pending_save_as: None,
            quit_when_done: false,
            exporting: 0,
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
            match load_scene(path) {
                Ok(scene) => doc = Some(Document::new(scene, Some(path.clone()))),
                Err(e) => messages.push((format!("{e}"), true)),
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
                Ok(recording) => app.play(recording),
                Err(e) => app.error(format!("{}: {e:#}", path.display())),
            }
        }
        app.pending_save_as = options.save_as;
        app.quit_when_done = options.quit;
        app
    }

    /// Starts the render worker on `gpu`; `notify` wakes the UI when a frame is ready.
    pub fn start_renderer(&mut self, gpu: Arc<Gpu>, notify: Box<dyn Fn() + Send>) {
        self.adapter = Some(gpu.describe());
        match Worker::start(gpu, notify) {
            Ok(w) => self.worker = Some(w),
            Err(e) => self.error(format!("The 3D view cannot be drawn on this GPU: {e:#}")),
        }
    }

    /// Posts a message.
    pub fn info(&mut self, text: impl Into<String>) {
        self.messages.push(Message {
            text: text.into(),
            error: false,
            since: self.now,
        });
    }

    /// Posts an error (shown until dismissed).
    pub fn error(&mut self, text: impl Into<String>) {
        self.messages.push(Message {
            text: text.into(),
            error: true,
            since: self.now,
        });
    }

    /// True while the user is drawing or moving the camera.
    pub fn interacting(&self) -> bool {
        self.now < self.interacting_until || !self.sketcher.router().live_points().is_empty()
    }

    /// Metres per point at the camera's target.
    pub fn metres_per_point(&self) -> f64 {
        match self.camera.projection {
            Projection::Perspective { fov_y_deg } => {
                2.0 * self.camera.distance_m * (fov_y_deg.to_radians() / 2.0).tan()
                    / self.viewport_pt[1].max(1.0)
            }
            Projection::Orthographic { height_m } => height_m / self.viewport_pt[1].max(1.0),
        }
    }

    /// One pointer sample in the view (positions in points from the view's top left).
    pub fn pointer(&mut self, sample: &Sample) {
        if self.dialog.is_some() {
            return;
        }
        if sample.phase == geosketch_input::Phase::Down {
            self.gesture_camera = self.camera;
        }
        self.sketcher.pick_margin_m = self.metres_per_point() * PICK_MARGIN_PT;
        let ink = if matches!(sample.phase, geosketch_input::Phase::Up) {
            self.sketcher.router().live_points().to_vec()
        } else {
            Vec::new()
        };
        let mut scene = self.doc.scene().clone();
        let surface = picking_surface(&mut self.picking, &self.doc, self.camera, self.viewport_pt);
        let events = self
            .sketcher
            .handle(sample, surface.map(|s| s as &dyn Surface), &mut scene);
        if !self.sketcher.router().live_points().is_empty() {
            self.interacting_until = self.now + INTERACTIVE_S;
        }
        let mut ink = Some(ink);
        for event in events {
            match event {
                ToolEvent::Stroke(outcome) => {
                    let ink = ink.take().unwrap_or_default();
                    self.stroke_done(*outcome, scene.clone(), ink);
                }
                ToolEvent::Navigation(RouterEvent::Undo) => self.undo(),
                ToolEvent::Navigation(RouterEvent::Redo) => self.redo(),
                ToolEvent::Navigation(RouterEvent::NavigationCancelled) => {
                    self.camera = self.gesture_camera;
                }
                ToolEvent::Navigation(nav) => self.navigate(&nav),
            }
        }
    }

    /// Moves the camera by a navigation gesture.
    pub fn navigate(&mut self, event: &RouterEvent) {
        let frame = camera_for(self.doc.scene(), self.viewport_pt).distance_m;
        if navigate(&mut self.camera, event, self.viewport_pt, frame) {
            self.interacting_until = self.now + INTERACTIVE_S;
        }
    }

    fn stroke_done(&mut self, outcome: Outcome, scene: Scene, ink: Vec<PenPoint>) {
        let label = match (&outcome.applied, outcome.edited) {
            (_, Some(_)) => "redraw",
            (Some(o), None) => o.name(),
            (None, None) => "stroke",
        };
        let changed = self.change(label, scene);
        if matches!(outcome.applied, Some(Operator::Select { .. })) {
            self.select(outcome.selected);
        } else if outcome.deleted.is_some() {
            self.select(None);
        }
        self.alternatives = (outcome.edited.is_none() && outcome.inference.candidates.len() > 1)
            .then(|| Alternatives {
                candidates: outcome.inference.candidates.clone(),
                chosen: 0,
                changed,
                since: self.now,
            });
        // The ink stays until a frame with the result is on screen.
        self.ink = Some((u64::MAX, ink));
    }

    /// The ink to draw: the stroke being drawn, or the last one until its result is on screen.
    pub fn ink_points(&self) -> &[PenPoint] {
        let live = self.sketcher.router().live_points();
        if !live.is_empty() {
            return live;
        }
        match &self.ink {
            Some((_, points)) => points,
            None => &[],
        }
    }

    /// Applies a changed scene as one undoable step; reports a refusal.
    pub fn change(&mut self, label: &str, scene: Scene) -> bool {
        let result = self.doc.change(label, scene);
        self.changed(result)
    }

    /// Like [`App::change`], merged with the previous change of the same label (a slider
    /// being dragged makes one undo step).
    pub fn change_merged(&mut self, label: &str, scene: Scene) -> bool {
        let result = self.doc.change_merged(label, scene);
        self.changed(result)
    }

    /// What the document said of a change: follow it up, or report why it was refused.
    fn changed(&mut self, result: anyhow::Result<bool>) -> bool {
        match result {
            Ok(changed) => {
                if changed {
                    self.after_change();
                }
                changed
            }
            Err(e) => {
                self.error(format!("That change was not made: {e:#}"));
                false
            }
        }
    }

    fn after_change(&mut self) {
        // The selection and the time slider follow the scene.
        if let Some(uid) = self.sketcher.selected
            && !self.doc.scene().events.iter().any(|e| e.uid == uid)
        {
            self.sketcher.selected = None;
        }
        let n = self.doc.scene().events.len();
        if let Some(t) = self.view.time
            && t > n
        {
            self.view.time = Some(n);
        }
    }

    /// Undoes the last change.
    pub fn undo(&mut self) {
        if self.doc.undo() {
            self.alternatives = None;
            self.after_change();
        } else {
            self.info("Nothing to undo.");
        }
    }

    /// Redoes the last undone change.
    pub fn redo(&mut self) {
        if self.doc.redo() {
            self.alternatives = None;
            self.after_change();
        } else {
            self.info("Nothing to redo.");
        }
    }

    /// Takes the `k`-th alternative instead of the operator the stroke was taken for.
    pub fn choose_alternative(&mut self, k: usize) {
        let Some(mut alt) = self.alternatives.take() else {
            return;
        };
        if k >= alt.candidates.len() || k == alt.chosen {
            self.alternatives = Some(alt);
            return;
        }
        if alt.changed {
            self.doc.undo();
        }
        let operator = alt.candidates[k].operator.clone();
        let mut scene = self.doc.scene().clone();
        let applied = self.sketcher.operate(&operator, &mut scene);
        alt.changed = self.change(operator.name(), scene);
        alt.chosen = k;
        match applied {
            crate::tools::Applied::Added(uid) => self.select(Some(uid)),
            crate::tools::Applied::Selected(uid) => self.select(uid),
            _ => self.select(None),
        }
        self.after_change();
        self.alternatives = Some(alt);
    }

    /// The selected event.
    pub fn selected(&self) -> Option<EventUid> {
        self.sketcher.selected
    }

    /// Selects an event (or nothing).
    pub fn select(&mut self, uid: Option<EventUid>) {
        self.sketcher.selected = uid;
    }

    /// Chooses a tool.
    pub fn set_tool(&mut self, tool: Tool) {
        self.sketcher.set_tool(tool);
        self.alternatives = None;
    }

    /// Moves the event at `from` (index in time order) to `to`: a change of geological
    /// time order.
    pub fn reorder(&mut self, from: usize, to: usize) {
        let n = self.doc.scene().events.len();
        if from >= n || to >= n || from == to {
            return;
        }
        let mut scene = self.doc.scene().clone();
        let e = scene.events.remove(from);
        scene.events.insert(to, e);
        let label = if to > from {
            "move later"
        } else {
            "move earlier"
        };
        self.change(label, scene);
    }

    /// Deletes an event.
    pub fn delete(&mut self, uid: EventUid) {
        let mut scene = self.doc.scene().clone();
        scene.events.retain(|e| e.uid != uid);
        if self.change("delete", scene) && self.selected() == Some(uid) {
            self.select(None);
        }
    }

    /// Renames an event (an empty name clears it).
    pub fn rename(&mut self, uid: EventUid, name: &str) {
        let mut scene = self.doc.scene().clone();
        if let Some(e) = scene.events.iter_mut().find(|e| e.uid == uid) {
            let name = name.trim();
            e.name = (!name.is_empty()).then(|| name.to_string());
        }
        self.change("rename", scene);
    }

    /// Edits the selected event's parameters (merged while a slider is dragged).
    pub fn edit_event(&mut self, uid: EventUid, label: &str, f: impl FnOnce(&mut EventKind)) {
        let mut scene = self.doc.scene().clone();
        if let Some(e) = scene.events.iter_mut().find(|e| e.uid == uid) {
            f(&mut e.kind);
        }
        self.change_merged(label, scene);
    }

    /// Puts the camera at a preset.
    pub fn set_preset(&mut self, preset: Preset) {
        self.camera = Camera::preset(
            preset,
            self.doc.scene().grid.size_m,
            self.viewport_pt[0] / self.viewport_pt[1].max(1.0),
        );
    }

    /// Plays a recording into the view, as fast as it was recorded.
    pub fn play(&mut self, recording: Recording) {
        if let Some(tool) = recording.header.tool {
            self.set_tool(tool);
        }
        if let Some(mode) = recording.header.mode {
            self.sketcher.set_area_mode(mode);
        }
        if recording.header.view != "map"
            && let Ok(c) = crate::replay::view_camera(
                &recording.header.view,
                self.doc.scene(),
                self.viewport_pt,
            )
        {
            self.camera = c;
        } else {
            self.set_preset(Preset::Map);
        }
        self.player = Some(Player {
            recording,
            next: 0,
            started: self.now,
        });
    }

    /// True while a recording plays.
    pub fn playing_recording(&self) -> bool {
        self.player.is_some()
    }

    fn play_samples(&mut self) {
        let Some(mut player) = self.player.take() else {
            return;
        };
        let t0 = player.recording.samples.first().map_or(0.0, |s| s.t_ms);
        let elapsed_ms = (self.now - player.started) * 1000.0;
        let rec_view = player.recording.header.viewport;
        while let Some(s) = player.recording.samples.get(player.next) {
            if s.t_ms - t0 > elapsed_ms {
                break;
            }
            let mut sample = *s;
            sample.pos = [
                s.pos[0] / rec_view[0] * self.viewport_pt[0],
                s.pos[1] / rec_view[1] * self.viewport_pt[1],
            ];
            sample.t_ms = self.now * 1000.0;
            sample.hit = None;
            self.pointer(&sample);
            player.next += 1;
        }
        if player.next < player.recording.samples.len() {
            self.player = Some(player);
        }
    }

    /// The scene the view shows: the document's, with the stroke being drawn previewed, cut
    /// to the time slider's moment in the true-state mode.
    pub fn shown_scene(&self) -> Scene {
        let mut scene = self
            .sketcher
            .preview(self.doc.scene())
            .unwrap_or_else(|| self.doc.scene().clone());
        if self.view.time_mode == TimeMode::State
            && let Some(t) = self.view.time
        {
            scene.events.truncate(t);
        }
        scene
    }

    /// The render settings for the view (half resolution while interacting).
    pub fn render_settings(&self, scale: f64) -> RenderSettings {
        let px = |pt: f64| pt * f64::from(self.pixels_per_point) * scale;
        let (mut w, mut h) = (px(self.viewport_pt[0]), px(self.viewport_pt[1]));
        let longest = w.max(h);
        if longest > MAX_FRAME_SIDE {
            w *= MAX_FRAME_SIDE / longest;
            h *= MAX_FRAME_SIDE / longest;
        }
        let mut settings = RenderSettings::new(
            w.round().max(16.0) as u32,
            h.round().max(16.0) as u32,
            self.camera,
        );
        settings.supersample = 1;
        settings.cut_x = self.view.cut_x;
        settings.cut_y = self.view.cut_y;
        settings.style.exploded_gap_m = self.view.exploded_gap_m;
        settings.style.staircase = self.view.staircase;
        if self.view.time_mode == TimeMode::Final {
            settings.style.visible_events = self.view.time;
        }
        settings.style.hidden_events = self.doc.view.hidden.clone();
        settings.style.opacity = self.doc.view.opacity.clone();
        settings
    }

    /// Once per UI frame: plays, takes finished frames, asks for the next one, autosaves.
    /// Returns how soon (seconds) the UI should run again without input, if at all.
    pub fn update(&mut self, ctx: &egui::Context) -> Option<f64> {
        let mut wake: Option<f64> = None;
        let mut soon = |s: f64| wake = Some(wake.map_or(s, |w: f64| w.min(s)));
        self.play_samples();
        if self.player.is_some() {
            soon(0.008);
        }
        // The time slider playing.
        if let Some(last) = self.view.playing {
            let n = self.doc.scene().events.len();
            if self.now - last >= PLAY_STEP_S {
                let t = self.view.time.unwrap_or(n);
                if t >= n {
                    self.view.playing = None;
                    self.view.time = None;
                } else {
                    self.view.time = Some(t + 1);
                    self.view.playing = Some(self.now);
                }
            }
            if self.view.playing.is_some() {
                soon(PLAY_STEP_S - (self.now - last).min(PLAY_STEP_S));
            }
        }
        self.take_frames(ctx);
        self.request_frame();
        if self.interacting() {
            // A full-resolution frame once the interaction settles.
            soon((self.interacting_until - self.now).max(0.02));
        }
        // Autosave.
        if let Some(session) = &mut self.session
            && session.behind(&self.doc)
        {
            let since = self.now - self.autosaved_at;
            let interval = if self.autosave_error {
                5.0
            } else {
                AUTOSAVE_INTERVAL_S
            };
            if since >= interval {
                self.autosaved_at = self.now;
                match session.write(&self.doc) {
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
            if let Some(session) = &self.session
                && session.behind(&self.doc)
            {
                soon((interval - since).max(0.01));
            }
        }
        // Messages fade after a while.
        let now = self.now;
        let before = self.messages.len();
        self.messages.retain(|m| m.error || now - m.since < 4.0);
        if self.messages.len() != before {
            ctx.request_repaint();
        }
        if let Some(m) = self
            .messages
            .iter()
            .filter(|m| !m.error)
            .map(|m| m.since)
            .reduce(f64::min)
        {
            soon((m + 4.0 - now).max(0.05));
        }
        // Scripted runs: save and quit once the recording has played.
        if self.player.is_none() && !self.interacting() {
            if let Some(path) = self.pending_save_as.take() {
                match self.doc.save_as(&path) {
                    Ok(()) => self.info(format!("Saved {}", path.display())),
                    Err(e) => self.error(format!("{e:#}")),
                }
            }
            if self.quit_when_done && self.exporting == 0 {
                self.quit = true;
            }
        }
        wake
    }

    fn take_frames(&mut self, ctx: &egui::Context) {
        let Some(worker) = &self.worker else {
            return;
        };
        let mut replies = Vec::new();
        while let Some(r) = worker.poll() {
            replies.push(r);
        }
        for reply in replies {
            match reply {
                Reply::Frame(drawn) => {
                    let crate::worker::Drawn {
                        id,
                        frame,
                        settings,
                        world_to_clip,
                    } = *drawn;
                    let image = egui::ColorImage::from_rgba_unmultiplied(
                        [frame.width as usize, frame.height as usize],
                        &frame.rgba,
                    );
                    let texture = match self.shown.take() {
                        Some(mut s) => {
                            s.texture.set(image, egui::TextureOptions::LINEAR);
                            s.texture
                        }
                        None => ctx.load_texture("view", image, egui::TextureOptions::LINEAR),
                    };
                    self.shown = Some(Shown {
                        texture,
                        settings,
                        world_to_clip,
                        id,
                    });
                    if self.ink.as_ref().is_some_and(|(ink_id, _)| *ink_id <= id) {
                        self.ink = None;
                    }
                    ctx.request_repaint();
                }
                Reply::Failed { message, .. } => {
                    self.error(format!("The view could not be drawn: {message}"));
                }
                Reply::Exported { path, result } => {
                    self.exporting = self.exporting.saturating_sub(1);
                    match result {
                        Ok(()) => self.info(format!("Exported {}", path.display())),
                        Err(e) => self.error(format!("Export to {} failed: {e}", path.display())),
                    }
                }
            }
        }
    }

    /// Asks the worker for a frame when what the view shows changed.
    fn request_frame(&mut self) {
        let Some(worker) = &self.worker else {
            return;
        };
        let scale = if self.interacting() { 0.5 } else { 1.0 };
        let settings = self.render_settings(scale);
        let scene = self.shown_scene();
        if self
            .last_job
            .as_ref()
            .is_some_and(|(s, r)| *s == scene && *r == settings)
        {
            return;
        }
        self.next_id += 1;
        worker.request(Job {
            scene: scene.clone(),
            settings: settings.clone(),
            id: self.next_id,
        });
        if let Some((ink_id, _)) = &mut self.ink
            && *ink_id == u64::MAX
            && self.sketcher.router().live_points().is_empty()
        {
            *ink_id = self.next_id;
        }
        self.last_job = Some((scene, settings));
    }

    /// Waits until the frame for the latest request is on screen (tests, exports).
    pub fn wait_for_frame(&mut self, ctx: &egui::Context, timeout: std::time::Duration) -> bool {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            self.take_frames(ctx);
            if self.shown.as_ref().is_some_and(|s| s.id == self.next_id) {
                return true;
            }
            if self.worker.is_none() || std::time::Instant::now() > deadline {
                return false;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
    }

    /// Exports the view as a PNG of `size` pixels.
    pub fn export(&mut self, path: PathBuf, size: [u32; 2]) {
        let Some(worker) = &self.worker else {
            self.error("Export needs a GPU; none was found.");
            return;
        };
        let mut settings = self.render_settings(1.0);
        settings.width = size[0].max(1);
        settings.height = size[1].max(1);
        settings.supersample = 2;
        self.next_id += 1;
        self.exporting += 1;
        worker.export(
            Job {
                scene: self.shown_scene(),
                settings,
                id: self.next_id,
            },
            path,
        );
    }

    /// Starts a new sketch (asks first when there are unsaved changes).
    pub fn new_sketch(&mut self, ask: bool) {
        if ask && self.doc.is_unsaved() {
            self.dialog = Some(Dialog::Unsaved(AfterUnsaved::New));
            return;
        }
        self.replace_document(Document::new(Scene::blank(), None));
    }

    fn replace_document(&mut self, doc: Document) {
        let same_box = doc.scene().grid == self.doc.scene().grid;
        self.doc = doc;
        self.picking = None;
        self.alternatives = None;
        self.select(None);
        self.view = ViewOptions::default();
        if !same_box {
            self.set_preset(Preset::Oblique);
        }
        self.session_rewrite();
    }

    fn session_rewrite(&mut self) {
        if let Some(s) = &mut self.session {
            s.invalidate();
        }
        self.autosaved_at = f64::NEG_INFINITY;
    }

    /// Opens a scene file; a damaged file changes nothing.
    pub fn open(&mut self, path: &Path) -> anyhow::Result<()> {
        let scene = load_scene(path)?;
        self.replace_document(Document::new(scene, Some(path.to_path_buf())));
        self.info(format!("Opened {}", path.display()));
        Ok(())
    }

    /// Saves to the document's file, or asks for one.
    pub fn save(&mut self) {
        match self.doc.save() {
            Ok(true) => {
                let name = self
                    .doc
                    .path()
                    .map(|p| p.display().to_string())
                    .unwrap_or_default();
                self.info(format!("Saved {name}"));
            }
            Ok(false) => self.file_dialog(FilePurpose::SaveAs),
            Err(e) => self.error(format!("Not saved: {e:#}")),
        }
    }

    /// Saves as `path` (.gsk or .json).
    pub fn save_as(&mut self, path: &Path) -> anyhow::Result<()> {
        self.doc.save_as(path)?;
        self.info(format!("Saved {}", path.display()));
        Ok(())
    }

    /// Opens the file dialog for a purpose.
    pub fn file_dialog(&mut self, purpose: FilePurpose) {
        let dir = self
            .doc
            .path()
            .and_then(|p| p.parent())
            .filter(|p| !p.as_os_str().is_empty())
            .map(Path::to_path_buf)
            .or_else(|| std::env::current_dir().ok())
            .unwrap_or_else(|| PathBuf::from("."));
        let stem = self
            .doc
            .path()
            .and_then(|p| p.file_stem())
            .map_or("sketch".to_string(), |s| s.to_string_lossy().into_owned());
        let name = match purpose {
            FilePurpose::Open => String::new(),
            FilePurpose::SaveAs => format!("{stem}.gsk"),
            FilePurpose::Export => format!("{stem}.png"),
        };
        let mut dialog = FileDialog::new(purpose, dir, name);
        if purpose == FilePurpose::Export {
            let s = self.render_settings(1.0);
            dialog.size = [
                s.width.max(1920),
                (f64::from(s.width.max(1920)) * f64::from(s.height) / f64::from(s.width.max(1)))
                    as u32,
            ];
        }
        self.dialog = Some(Dialog::File(dialog));
    }

    /// Carries out a file dialog's choice; on failure the dialog stays with the reason.
    pub fn file_chosen(&mut self, mut dialog: FileDialog) {
        let path = dialog.path();
        let result = match dialog.purpose {
            FilePurpose::Open => self.open(&path),
            FilePurpose::SaveAs => self.save_as(&path),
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
                    self.export(path, dialog.size);
                    Ok(())
                }
            }
        };
        match result {
            Ok(()) => match dialog.then {
                Some(AfterUnsaved::Quit) => self.quit = true,
                Some(AfterUnsaved::New) => self.new_sketch(false),
                None => {}
            },
            Err(e) => {
                dialog.error = Some(format!("{e:#}"));
                self.dialog = Some(Dialog::File(dialog));
            }
        }
    }

    /// The window was asked to close: quits, or asks about unsaved changes first.
    pub fn request_close(&mut self) {
        if self.doc.is_unsaved() {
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
        self.worker = None;
        if let Some(session) = self.session.take()
            && let Err(e) = session.close(&self.doc, keep)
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
