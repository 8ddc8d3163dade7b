//! The frames: what the view shows. It asks the render worker for a frame whenever what the
//! editor shows changed (the scene with its live preview, the camera, the view options),
//! takes the finished frames into an egui texture, and exports PNGs.

use std::path::PathBuf;
use std::sync::Arc;

use geosketch_core::Scene;
use geosketch_core::merge::ItemId;
use geosketch_platform::Gpu;

use crate::editor::{Editor, Note, TimeMode};
use crate::render::RenderSettings;
use crate::worker::{Drawn, FrameRequest, RenderWorker, Reply};

/// A wake-up for one more worker.
fn wake(notify: &Notify) -> Box<dyn Fn() + Send> {
    let notify = Arc::clone(notify);
    Box::new(move || {
        if let Ok(f) = notify.lock() {
            f();
        }
    })
}

/// The longest side of a frame drawn for the view, pixels.
const MAX_FRAME_SIDE: f64 = 2048.0;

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

/// A second view beside the first: another alternative of the scene, drawn by a worker of
/// its own with the same camera and view options.
pub struct Beside {
    /// Which alternative.
    pub alternative: ItemId,
    /// Its name, for the caption.
    pub name: String,
    /// Its scene.
    scene: Arc<Scene>,
    worker: Option<RenderWorker>,
    last_request: Option<(Arc<Scene>, RenderSettings)>,
    /// The last request and the last one answered.
    requested: u64,
    answered: u64,
    /// The image on screen, if one was drawn.
    pub texture: Option<egui::TextureHandle>,
}

impl std::fmt::Debug for Beside {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Beside")
            .field("alternative", &self.alternative)
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

/// What wakes the UI when a frame is ready, shared by the workers.
type Notify = Arc<std::sync::Mutex<Box<dyn Fn() + Send>>>;

/// The share of the screen's resolution the first frame is drawn at. In a browser on a slow
/// GPU (a software adapter draws a whole frame in seconds) the model shows in a fraction of
/// that time, and the whole frame follows. The desktop draws its first frame whole: its
/// GPU is quick, and its tests take the first frame they wait for.
pub const FIRST_FRAME_SCALE: f64 = if cfg!(target_arch = "wasm32") {
    0.25
} else {
    1.0
};

/// The owner of the view's frames.
pub struct Frames {
    worker: Option<RenderWorker>,
    /// The GPU and the wake-up of the workers, for the view beside when it opens.
    started: Option<(Arc<Gpu>, Notify)>,
    beside: Option<Beside>,
    adapter: Option<String>,
    next_id: u64,
    /// The latest request's scene, settings and whether it was a preview.
    last_request: Option<(Arc<Scene>, RenderSettings, bool)>,
    shown: Option<Shown>,
    exporting: usize,
    /// The tiles the export in progress has drawn, and its tiles in all.
    export_progress: Option<(usize, usize)>,
    /// The film being made, if any (*Export film*).
    film: Option<crate::film::FilmExport>,
    notes: Vec<Note>,
    /// The request that will show the pen samples not yet on screen: its number, when the
    /// oldest of them came and the time spent handling them.
    pen_request: Option<(u64, web_time::Instant, std::time::Duration)>,
    /// The last pen sample's way to the screen, when [`crate::worker::timing_stages`].
    last_pen_latency: Option<PenLatency>,
    /// Pixels per point of the screen.
    pub pixels_per_point: f32,
}

/// A pen sample's way to the screen: from its arrival to the view's texture holding the
/// frame that shows it (the display shows that texture at its next refresh).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PenLatency {
    /// From the sample to the texture.
    pub total: std::time::Duration,
    /// Handling the samples (routing, inference, the preview scene).
    pub input: std::time::Duration,
    /// The worker's stages.
    pub stages: crate::worker::FrameStages,
    /// Putting the image in the view's texture.
    pub texture: std::time::Duration,
    /// The engine, `gpu` or `cpu`.
    pub engine: &'static str,
}

impl PenLatency {
    /// What is left: waiting for the worker (a frame before it still being made) and for the
    /// UI to take the reply.
    pub fn waiting(&self) -> std::time::Duration {
        self.total
            .saturating_sub(self.input + self.stages.total() + self.texture)
    }

    /// One line for the log.
    pub fn line(&self) -> String {
        let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
        format!(
            "pen to screen {:.1} ms ({} engine): input {:.1}, waiting {:.1}, evaluation {:.1}, upload {:.1}, ray casting {:.1}, read back {:.1}, texture {:.1}",
            ms(self.total),
            self.engine,
            ms(self.input),
            ms(self.waiting()),
            ms(self.stages.evaluate),
            ms(self.stages.upload),
            ms(self.stages.ray_cast),
            ms(self.stages.read_back),
            ms(self.texture)
        )
    }
}

impl std::fmt::Debug for Frames {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Frames")
            .field("adapter", &self.adapter)
            .field("shown", &self.shown)
            .field("beside", &self.beside)
            .finish_non_exhaustive()
    }
}

impl Default for Frames {
    fn default() -> Self {
        Self::new()
    }
}

impl Frames {
    /// The view's settings for an image of `size` pixels, the legend (if `legend`) taking
    /// the right of it.
    fn block_settings(
        &self,
        editor: &Editor,
        size: [u32; 2],
        legend: bool,
    ) -> anyhow::Result<RenderSettings> {
        let panel = if legend {
            crate::render::legend::panel_width(size[1].max(1))
        } else {
            0
        };
        anyhow::ensure!(
            size[0] >= 2 * panel,
            "An image {} pixels wide is too narrow for the legend; make it at least {} wide or leave the legend out.",
            size[0],
            2 * panel
        );
        let mut settings = self.render_settings(editor, 1.0);
        // Lines and patterns as large against the image as they are against the view.
        settings.ink_scale = f64::from(size[1].max(1)) / f64::from(settings.height.max(1));
        settings.width = (size[0] - panel).max(1);
        settings.height = size[1].max(1);
        Ok(settings)
    }

    /// No renderer yet: nothing is drawn until [`Frames::start`].
    pub fn new() -> Frames {
        Frames {
            worker: None,
            started: None,
            beside: None,
            adapter: None,
            next_id: 0,
            last_request: None,
            shown: None,
            exporting: 0,
            export_progress: None,
            film: None,
            notes: Vec::new(),
            pen_request: None,
            last_pen_latency: None,
            pixels_per_point: 1.0,
        }
    }

    /// Starts the render worker on `gpu`; `notify` wakes the UI when a frame is ready.
    pub fn start(&mut self, gpu: Arc<Gpu>, notify: Box<dyn Fn() + Send>) -> anyhow::Result<()> {
        self.adapter = Some(gpu.describe());
        let notify: Notify = Arc::new(std::sync::Mutex::new(notify));
        self.worker = Some(RenderWorker::start(Arc::clone(&gpu), wake(&notify))?);
        self.started = Some((gpu, notify));
        Ok(())
    }

    /// Stops the render workers (and a film being made, which leaves nothing).
    pub fn stop(&mut self) {
        self.film = None;
        self.worker = None;
        self.beside = None;
    }

    /// The view beside the first, if one is open.
    pub fn beside(&self) -> Option<&Beside> {
        self.beside.as_ref()
    }

    /// Shows `scene`, the alternative `alternative` named `name`, beside the view (its worker
    /// starts with the first one).
    pub fn show_beside(&mut self, alternative: ItemId, name: &str, scene: Arc<Scene>) {
        match &mut self.beside {
            Some(b) if b.alternative == alternative => {
                b.name = name.to_string();
                b.scene = scene;
            }
            _ => {
                let worker = self.started.as_ref().and_then(|(gpu, notify)| {
                    match RenderWorker::start(Arc::clone(gpu), wake(notify)) {
                        Ok(w) => Some(w),
                        Err(e) => {
                            self.notes.push(Note::Error(format!(
                                "The view beside cannot be drawn: {e:#}"
                            )));
                            None
                        }
                    }
                });
                self.beside = Some(Beside {
                    alternative,
                    name: name.to_string(),
                    scene,
                    worker,
                    last_request: None,
                    requested: 0,
                    answered: 0,
                    texture: None,
                });
            }
        }
    }

    /// Closes the view beside.
    pub fn hide_beside(&mut self) {
        self.beside = None;
    }

    /// The adapter the view is drawn on, in words.
    pub fn adapter(&self) -> Option<&str> {
        self.adapter.as_deref()
    }

    /// The frame on screen, if any.
    pub fn shown(&self) -> Option<&Shown> {
        self.shown.as_ref()
    }

    /// PNG exports not finished yet.
    pub fn exporting(&self) -> usize {
        self.exporting
    }

    /// How far the export being drawn is, 0 to 1 (0 until its first tile is drawn), while
    /// one is under way.
    pub fn export_progress(&self) -> Option<f32> {
        (self.exporting > 0).then(|| match self.export_progress {
            Some((done, total)) if total > 0 => done as f32 / total as f32,
            _ => 0.0,
        })
    }

    /// The render settings for the editor's view at `scale` of the screen's resolution.
    pub fn render_settings(&self, editor: &Editor, scale: f64) -> RenderSettings {
        let px = |pt: f64| pt * f64::from(self.pixels_per_point) * scale;
        let viewport = editor.viewport_pt;
        let (mut w, mut h) = (px(viewport[0]), px(viewport[1]));
        let longest = w.max(h);
        if longest > MAX_FRAME_SIDE {
            w *= MAX_FRAME_SIDE / longest;
            h *= MAX_FRAME_SIDE / longest;
        }
        let mut settings = RenderSettings::new(
            w.round().max(16.0) as u32,
            h.round().max(16.0) as u32,
            editor.camera,
        );
        let view = &editor.view;
        settings.supersample = 1;
        settings.cut_x = view.cut_x;
        settings.cut_y = view.cut_y;
        settings.section = editor.section;
        settings.style.exploded_gap_m = view.exploded_gap_m;
        settings.style.staircase = view.staircase;
        settings.style.patterns = view.patterns;
        settings.style.patterns_on_top = view.patterns_on_top;
        settings.style.patterns_turn = view.patterns_turn;
        settings.style.height_colours = view.height_colours;
        if view.time_mode == TimeMode::Final {
            settings.style.visible_events = view.time;
        }
        let layers = editor.doc().layer_view();
        settings.style.hidden_events = layers.hidden.clone();
        settings.style.opacity = layers.opacity.clone();
        if let Some(at) = editor.story_frame() {
            // A story shows every event it has; its camera, cuts and gap over the view's.
            settings.style.visible_events = None;
            settings.apply_story(&at);
        }
        settings
    }

    /// What the user should hear of failed frames and exports since the last call.
    pub fn take_notes(&mut self) -> Vec<Note> {
        std::mem::take(&mut self.notes)
    }

    /// Takes the workers' finished frames into the views.
    pub fn take(&mut self, ctx: &egui::Context, editor: &mut Editor) {
        self.take_beside(ctx);
        self.take_film();
        let Some(worker) = &self.worker else {
            return;
        };
        let mut replies = Vec::new();
        while let Some(r) = worker.poll() {
            replies.push(r);
        }
        let engine: &'static str = worker.engine_name.lock().map_or("none", |n| *n);
        for reply in replies {
            match reply {
                Reply::Frame(drawn) => {
                    let (id, stages) = (drawn.id, drawn.stages);
                    let since = web_time::Instant::now();
                    self.show(ctx, *drawn);
                    if let Some((pen_id, at, input)) = self.pen_request
                        && pen_id <= id
                    {
                        self.pen_request = None;
                        self.pen_shown(PenLatency {
                            total: at.elapsed(),
                            input,
                            stages,
                            texture: since.elapsed(),
                            engine,
                        });
                    }
                    if let Some(id) = self.shown.as_ref().map(|s| s.id) {
                        editor.frame_shown(id);
                    }
                }
                Reply::Failed { message, .. } => self.notes.push(Note::Error(format!(
                    "The view could not be drawn: {message}"
                ))),
                Reply::Progress { done, total, .. } => {
                    self.export_progress = Some((done, total));
                    ctx.request_repaint();
                }
                Reply::Exported { path, result } => {
                    self.exporting = self.exporting.saturating_sub(1);
                    self.export_progress = None;
                    self.notes.push(match result {
                        Ok(()) if !crate::shell::FILES => Note::Info(format!(
                            "Saved {} to the browser's downloads.",
                            path.display()
                        )),
                        Ok(()) => Note::Info(format!("Exported {}", path.display())),
                        Err(e) => Note::Error(format!("Export to {} failed: {e}", path.display())),
                    });
                }
            }
        }
    }

    /// A pen sample reached the screen: logged when the stages are timed.
    fn pen_shown(&mut self, latency: PenLatency) {
        #[cfg(not(target_arch = "wasm32"))]
        if crate::worker::timing_stages() {
            eprintln!("{}", latency.line());
            self.last_pen_latency = Some(latency);
        }
        #[cfg(target_arch = "wasm32")]
        {
            self.last_pen_latency = Some(latency);
        }
    }

    /// The last pen sample's way to the screen (with `GEOSKETCH_LATENCY=1`).
    pub fn last_pen_latency(&self) -> Option<PenLatency> {
        self.last_pen_latency
    }

    fn take_beside(&mut self, ctx: &egui::Context) {
        let Some(b) = &mut self.beside else {
            return;
        };
        let Some(worker) = &b.worker else {
            return;
        };
        while let Some(reply) = worker.poll() {
            match reply {
                Reply::Frame(drawn) => {
                    b.answered = drawn.id;
                    let frame = &drawn.frame;
                    let image = egui::ColorImage::from_rgba_unmultiplied(
                        [frame.width as usize, frame.height as usize],
                        &frame.rgba,
                    );
                    match &mut b.texture {
                        Some(t) => t.set(image, egui::TextureOptions::LINEAR),
                        None => {
                            b.texture = Some(ctx.load_texture(
                                "beside",
                                image,
                                egui::TextureOptions::LINEAR,
                            ))
                        }
                    }
                    ctx.request_repaint();
                }
                Reply::Failed { id, message } => {
                    b.answered = id;
                    self.notes.push(Note::Error(format!(
                        "The view beside could not be drawn: {message}"
                    )));
                }
                Reply::Progress { .. } | Reply::Exported { .. } => {}
            }
        }
    }

    fn show(&mut self, ctx: &egui::Context, drawn: Drawn) {
        let Drawn {
            id,
            frame,
            settings,
            world_to_clip,
            ..
        } = drawn;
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
        ctx.request_repaint();
    }

    /// Asks the worker for a frame when what the editor shows changed (half resolution while
    /// the user interacts; the browser's first frame at [`FIRST_FRAME_SCALE`]).
    pub fn request(&mut self, editor: &mut Editor) {
        let Some(worker) = &self.worker else {
            return;
        };
        let scale = if self.shown.is_none() {
            FIRST_FRAME_SCALE
        } else if editor.interacting() {
            0.5
        } else {
            1.0
        };
        let settings = self.render_settings(editor, scale);
        if let Some(b) = &mut self.beside
            && let Some(w) = &b.worker
            && b.last_request
                .as_ref()
                .is_none_or(|(s, r)| !Arc::ptr_eq(s, &b.scene) || *r != settings)
        {
            b.requested += 1;
            w.request(FrameRequest {
                scene: Arc::clone(&b.scene),
                settings: settings.clone(),
                id: b.requested,
                preview: false,
            });
            b.last_request = Some((Arc::clone(&b.scene), settings.clone()));
        }
        let scene = editor.shown_scene();
        let pen = editor.take_pen_timing();
        let preview = editor.previewing();
        if self.last_request.as_ref().is_some_and(|(s, r, p)| {
            (Arc::ptr_eq(s, &scene) || **s == *scene) && *r == settings && *p == preview
        }) {
            // Samples that change nothing on screen: none waits for a frame.
            return;
        }
        self.next_id += 1;
        if let Some((at, input)) = pen {
            // A request replaced before it started still owes its samples a frame: the
            // oldest sample's time carries over to the one that replaces it.
            self.pen_request = Some(match self.pen_request {
                Some((_, first, before)) => (self.next_id, first, before + input),
                None => (self.next_id, at, input),
            });
        }
        worker.request(FrameRequest {
            scene: Arc::clone(&scene),
            settings: settings.clone(),
            id: self.next_id,
            preview,
        });
        editor.frame_requested(self.next_id);
        self.last_request = Some((scene, settings, preview));
    }

    /// True when the frame on screen answers the latest request.
    pub fn up_to_date(&self) -> bool {
        self.shown.as_ref().is_some_and(|s| s.id == self.next_id)
    }

    /// Waits until the frame for the latest request is on screen, and the view beside's too
    /// (tests, exports).
    pub fn wait_for_frame(
        &mut self,
        ctx: &egui::Context,
        editor: &mut Editor,
        timeout: std::time::Duration,
    ) -> bool {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            self.take(ctx, editor);
            let beside_drawn = self
                .beside
                .as_ref()
                .is_none_or(|b| b.worker.is_none() || b.answered == b.requested);
            if self.up_to_date() && beside_drawn {
                return true;
            }
            if self.worker.is_none() || std::time::Instant::now() > deadline {
                return false;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
    }

    /// Makes a film of the editor's scene (its first story, or its history when it has none),
    /// seen as the view shows it, of `size` pixels (with `legend`, the legend takes the right
    /// of it), timed by `timing`, on a thread of its own (in the browser, a frame at a time
    /// between the page's frames, then offered as a download). One film at a time.
    pub fn export_film(
        &mut self,
        editor: &Editor,
        path: PathBuf,
        size: [u32; 2],
        timing: crate::film::Timing,
        legend: bool,
        story: Option<usize>,
    ) -> anyhow::Result<()> {
        anyhow::ensure!(
            self.film.is_none(),
            "a film is being made: wait for it or cancel it first"
        );
        let Some((gpu, notify)) = &self.started else {
            anyhow::bail!("a film needs a GPU; none was found");
        };
        let mut settings = self.block_settings(editor, size, legend)?;
        // The film shows every event in its turn, whatever the time slider says.
        settings.style.visible_events = None;
        settings.supersample = 1;
        let scene = editor.scene().clone();
        let legend = legend.then(|| {
            crate::render::legend::Legend::of(
                &scene,
                editor.view.patterns,
                editor.view.height_colours,
            )
        });
        let notify = wake(notify);
        self.film = Some(crate::film::FilmExport::start(
            Arc::clone(gpu),
            crate::film::FilmOrder {
                scene,
                settings,
                legend,
                timing,
                path,
                story,
            },
            notify,
        )?);
        Ok(())
    }

    /// How far the film being made is, if one is.
    pub fn film_progress(&self) -> Option<crate::film::FilmProgress> {
        self.film.as_ref().map(crate::film::FilmExport::progress)
    }

    /// Where the film being made goes, if one is.
    pub fn film_path(&self) -> Option<&std::path::Path> {
        self.film.as_ref().map(crate::film::FilmExport::path)
    }

    /// Stops the film being made; it leaves nothing behind.
    pub fn cancel_film(&mut self) {
        if let Some(film) = self.film.take() {
            film.cancel();
            let path = film.path().to_path_buf();
            film.join();
            self.notes.push(Note::Info(format!(
                "Stopped the film; {} was not written.",
                path.display()
            )));
        }
    }

    /// Says how the film ended, once it has.
    fn take_film(&mut self) {
        #[cfg(target_arch = "wasm32")]
        if let Some(film) = self.film.as_mut() {
            // The browser makes the film a frame at a time, as the UI takes its frames.
            film.step();
        }
        let Some(p) = self.film.as_ref().map(crate::film::FilmExport::progress) else {
            return;
        };
        let Some(result) = p.result else { return };
        let path = self
            .film
            .take()
            .map(|f| f.path().to_path_buf())
            .unwrap_or_default();
        self.notes.push(match result {
            Ok(()) => Note::Info(format!(
                "Exported {} ({} frames, made in {:.0} s).",
                path.display(),
                p.total,
                p.elapsed_s
            )),
            Err(e) => Note::Error(format!("The film could not be made: {e}")),
        });
    }

    /// Exports the editor's view as a PNG of `size` pixels; with `legend`, the block takes the
    /// left of the image and the legend the right.
    pub fn export(
        &mut self,
        editor: &mut Editor,
        path: PathBuf,
        size: [u32; 2],
        legend: bool,
    ) -> Result<(), Note> {
        if self.worker.is_none() {
            return Err(Note::Error("Export needs a GPU; none was found.".into()));
        }
        let mut settings = self
            .block_settings(editor, size, legend)
            .map_err(|e| Note::Error(format!("{e:#}")))?;
        settings.supersample = 2;
        let Some(worker) = &self.worker else {
            return Err(Note::Error("Export needs a GPU; none was found.".into()));
        };
        self.exporting += 1;
        let legend = legend.then(|| {
            crate::render::legend::Legend::of(
                &editor.shown_scene(),
                editor.view.patterns,
                editor.view.height_colours,
            )
        });
        let scene = editor.shown_scene();
        let overlay = (!scene.annotations.is_empty()
            && editor.view.exploded_gap_m == 0.0
            && !editor.view.staircase)
            .then(|| crate::render::overlay::Overlay {
                annotations: scene.annotations.clone(),
                visible: editor.annotation_visibility(&settings),
            })
            .filter(|o| o.visible.len() == o.annotations.len());
        worker.export(crate::worker::Export {
            // Not a view's request: it is answered by `Reply::Exported`, and the view stays
            // up to date with the frame it shows.
            job: FrameRequest {
                scene,
                settings,
                id: 0,
                preview: false,
            },
            path,
            legend,
            overlay,
        });
        Ok(())
    }
}
