//! The render worker: a thread that evaluates and ray casts the scene the UI asks for, so the
//! UI (and the ink under the pen) never waits for the GPU. Newer requests replace older ones
//! that have not started; each evaluation updates only the tiles the change dirtied.
//!
//! In the browser there is no thread to give it and no way to wait for the GPU: the same
//! worker runs on the UI thread instead, one frame at a time, and [`RenderWorker::poll`]
//! takes a frame once the browser has copied it back (see `inline`, the browser's worker).

use std::path::PathBuf;
use std::sync::Arc;
#[cfg(not(target_arch = "wasm32"))]
use std::sync::Mutex;
#[cfg(not(target_arch = "wasm32"))]
use std::sync::mpsc::{Receiver, Sender, channel};
#[cfg(not(target_arch = "wasm32"))]
use std::thread::JoinHandle;

use anyhow::Context as _;
use geosketch_core::Scene;
use geosketch_platform::Gpu;

use crate::engine::{Engine, EngineChoice};
#[cfg(not(target_arch = "wasm32"))]
use crate::render::Traversal;
use crate::render::legend::Legend;
use crate::render::overlay::Overlay;
use crate::render::{Frame, RenderSettings, Renderer};

/// What to draw.
#[derive(Clone, Debug)]
pub struct FrameRequest {
    /// The scene (with a provisional event while a stroke is drawn).
    pub scene: Arc<Scene>,
    /// How.
    pub settings: RenderSettings,
    /// The caller's number for this request.
    pub id: u64,
    /// A drag is changing the scene (a slider, a pad): while it does, the scene may be
    /// evaluated and drawn on a coarser grid ([`geosketch_core::Grid::for_preview`]); a
    /// request without it is evaluated on the scene's own grid.
    pub preview: bool,
}

/// What came back.
#[derive(Debug)]
pub enum Reply {
    /// A drawn frame.
    Frame(Box<Drawn>),
    /// An export drew `done` of its `total` tiles.
    Progress {
        /// The file.
        path: PathBuf,
        /// Tiles drawn.
        done: usize,
        /// Tiles in all.
        total: usize,
    },
    /// An export finished.
    Exported {
        /// The file.
        path: PathBuf,
        /// `Err` with the reason when it failed.
        result: Result<(), String>,
    },
    /// The request failed.
    Failed {
        /// The request.
        id: u64,
        /// Why.
        message: String,
    },
}

/// An export waiting.
#[derive(Clone, Debug)]
pub struct Export {
    /// The frame.
    pub job: FrameRequest,
    /// The PNG file.
    pub path: PathBuf,
    /// The legend to put beside the block.
    pub legend: Option<Legend>,
    /// The annotations to draw over the block.
    pub overlay: Option<Overlay>,
}

/// A drawn frame.
#[derive(Debug)]
pub struct Drawn {
    /// The request.
    pub id: u64,
    /// The image.
    pub frame: Frame,
    /// The camera used (a preset is framed on the model).
    pub settings: RenderSettings,
    /// World to clip space of the frame (to place handles on it).
    pub world_to_clip: glam::DMat4,
    /// How long each stage of making it took (zero where not measured).
    pub stages: FrameStages,
}

/// How long the stages of making a frame took on the worker.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameStages {
    /// Evaluating the columns (for the CPU engine, with uploading what changed of them).
    pub evaluate: std::time::Duration,
    /// Uploading the scene's tables and the view for the ray caster.
    pub upload: std::time::Duration,
    /// Ray casting, to the GPU's end of it.
    pub ray_cast: std::time::Duration,
    /// Copying the image back from the GPU.
    pub read_back: std::time::Duration,
}

impl FrameStages {
    /// All of it.
    pub fn total(&self) -> std::time::Duration {
        self.evaluate + self.upload + self.ray_cast + self.read_back
    }
}

/// Whether the worker times each stage of a frame (`GEOSKETCH_LATENCY=1`): it then waits
/// for the GPU between stages, so that each stage's time is its own, and the UI logs the time
/// from a pen sample to the frame that shows it.
#[cfg(not(target_arch = "wasm32"))]
pub fn timing_stages() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ON.get_or_init(|| std::env::var_os("GEOSKETCH_LATENCY").is_some_and(|v| v != "0"))
}

/// The handle the UI keeps.
#[cfg(not(target_arch = "wasm32"))]
#[derive(Debug)]
pub struct RenderWorker {
    pending: Arc<Mutex<Option<FrameRequest>>>,
    exports: Arc<Mutex<Vec<Export>>>,
    wake: Sender<()>,
    replies: Receiver<Reply>,
    thread: Option<JoinHandle<()>>,
    /// The engine in use (`gpu` or `cpu`), once known.
    pub engine_name: Arc<Mutex<&'static str>>,
}

#[cfg(target_arch = "wasm32")]
pub use inline::RenderWorker;

#[cfg(not(target_arch = "wasm32"))]
impl RenderWorker {
    /// Starts the worker on `gpu`; `notify` is called (from the worker thread) whenever a reply
    /// is ready, to wake the UI.
    pub fn start(gpu: Arc<Gpu>, notify: Box<dyn Fn() + Send>) -> anyhow::Result<RenderWorker> {
        let renderer = Renderer::new(&gpu.device, &gpu.queue)?;
        let pending: Arc<Mutex<Option<FrameRequest>>> = Arc::new(Mutex::new(None));
        let exports: Arc<Mutex<Vec<Export>>> = Arc::new(Mutex::new(Vec::new()));
        let (wake, woken) = channel::<()>();
        let (send, replies) = channel();
        let engine_name = Arc::new(Mutex::new("none"));
        let (pending_w, name_w) = (Arc::clone(&pending), Arc::clone(&engine_name));
        let exports_w = Arc::clone(&exports);
        let thread = std::thread::Builder::new()
            .name("geosketch render".into())
            .spawn(move || {
                let mut engine = Engines::default();
                while woken.recv().is_ok() {
                    let export = exports_w.lock().ok().and_then(|mut e| e.pop());
                    let reply = if let Some(Export {
                        job,
                        path,
                        legend,
                        overlay,
                    }) = export
                    {
                        let mut progress = |done, total| {
                            let path = path.clone();
                            if send.send(Reply::Progress { path, done, total }).is_ok() {
                                notify();
                            }
                        };
                        let result = export_png(&gpu, &renderer, &mut engine, &job, &mut progress)
                            .and_then(|(frame, world_to_clip)| {
                                let frame = finished(
                                    frame,
                                    &world_to_clip,
                                    &job,
                                    overlay.as_ref(),
                                    legend.as_ref(),
                                );
                                frame.save_png(&path)
                            })
                            .map_err(|e| format!("{e:#}"));
                        Reply::Exported { path, result }
                    } else {
                        let job = pending_w.lock().ok().and_then(|mut p| p.take());
                        let Some(job) = job else { continue };
                        draw(&gpu, &renderer, &mut engine, &job, timing_stages())
                    };
                    if let (Some(e), Ok(mut name)) = (engine.name(), name_w.lock()) {
                        *name = e;
                    }
                    if send.send(reply).is_err() {
                        break;
                    }
                    notify();
                }
            })?;
        Ok(RenderWorker {
            pending,
            exports,
            wake,
            replies,
            thread: Some(thread),
            engine_name,
        })
    }

    /// Asks for a frame, replacing a request that has not started yet.
    pub fn request(&self, job: FrameRequest) {
        if let Ok(mut p) = self.pending.lock() {
            *p = Some(job);
        }
        let _ = self.wake.send(());
    }

    /// Asks for an image written as PNG (done before pending frames).
    pub fn export(&self, export: Export) {
        if let Ok(mut e) = self.exports.lock() {
            e.insert(0, export);
        }
        let _ = self.wake.send(());
    }

    /// A reply, if one is ready.
    pub fn poll(&self) -> Option<Reply> {
        self.replies.try_recv().ok()
    }

    /// Waits for the next reply (for tests and exports).
    pub fn wait(&self, timeout: std::time::Duration) -> Option<Reply> {
        self.replies.recv_timeout(timeout).ok()
    }
}

#[cfg(not(target_arch = "wasm32"))]
impl Drop for RenderWorker {
    fn drop(&mut self) {
        // Closing the channel ends the thread's loop.
        let (dead, _) = channel();
        self.wake = dead;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// An export's image as it is written: the annotations drawn over the block, the legend put
/// beside it.
fn finished(
    frame: Frame,
    world_to_clip: &glam::DMat4,
    job: &FrameRequest,
    overlay: Option<&Overlay>,
    legend: Option<&Legend>,
) -> Frame {
    let frame = match overlay {
        Some(o) => {
            crate::render::overlay::draw(frame, o, world_to_clip, job.settings.ink_scale as f32)
        }
        None => frame,
    };
    match legend {
        Some(l) => crate::render::legend::compose(&frame, l),
        None => frame,
    }
}

/// The engines of the worker: the scene's, and for a compacted scene with patterns its
/// sketched twin's (see [`crate::render::Renderer::prepare_compacted`]).
pub struct Engines {
    scene: Option<Engine>,
    sketched: Option<Engine>,
    /// The engines of a drag's preview, on the coarser grid. Kept once the drag is over, so
    /// that the next drag starts from where this one ended (an update of what changed since,
    /// not a whole evaluation), at a quarter of the full grid's memory.
    preview: Option<Box<Engines>>,
    choice: EngineChoice,
    /// Wait for the GPU after evaluating, so that the evaluation can be timed alone.
    timed: bool,
    /// How long the last [`Engines::prepare`] took to evaluate.
    evaluated_in: std::time::Duration,
}

impl Default for Engines {
    fn default() -> Self {
        Engines::on(ENGINE)
    }
}

impl Engines {
    /// Engines of the kind `choice`, none made yet.
    pub fn on(choice: EngineChoice) -> Self {
        Engines {
            scene: None,
            sketched: None,
            preview: None,
            choice,
            timed: false,
            evaluated_in: std::time::Duration::ZERO,
        }
    }

    /// `job` evaluated and prepared for drawing in tiles of `tile` pixels.
    pub(crate) fn prepare(
        &mut self,
        gpu: &Gpu,
        renderer: &Renderer,
        job: &FrameRequest,
        tile: u32,
    ) -> anyhow::Result<crate::render::Drawing> {
        if let Some(coarse) = self.previewed(job) {
            let engines = self
                .preview
                .get_or_insert_with(|| Box::new(Engines::on(self.choice)));
            engines.timed = self.timed;
            // A preview that cannot be made gives way to the scene's own grid.
            if let Ok(drawing) = engines.prepare(gpu, renderer, &coarse, tile) {
                self.evaluated_in = engines.evaluated_in;
                return Ok(drawing);
            }
        }
        // The drag is over: the scene's own grid from here on, updated once from where it
        // was when the drag began. The preview of another grid (a scene since closed) goes.
        let coarse = job.scene.grid.for_preview();
        if self
            .preview
            .as_ref()
            .and_then(|p| p.scene.as_ref())
            .is_some_and(|e| Some(e.scene().grid) != coarse)
        {
            self.preview = None;
        }
        let sketched =
            crate::engine::sketched_scene(&job.scene).filter(|_| job.settings.style.patterns);
        if sketched.is_none() {
            self.sketched = None;
        }
        let since = web_time::Instant::now();
        evaluated(gpu, &mut self.scene, &job.scene, self.choice)?;
        if let Some(s) = &sketched {
            evaluated(gpu, &mut self.sketched, s, self.choice)?;
        }
        if self.timed {
            let _ = gpu.device.poll(wgpu::PollType::Wait {
                submission_index: None,
                timeout: Some(geosketch_platform::GPU_TIMEOUT),
            });
        }
        self.evaluated_in = since.elapsed();
        let e = self.scene.as_ref().context("no engine")?;
        match sketched {
            Some(_) => {
                let twin = self.sketched.as_ref().context("no engine")?;
                renderer.prepare_compacted(
                    e.scene(),
                    e.columns(),
                    twin.columns(),
                    &job.settings,
                    tile,
                )
            }
            None => renderer.prepare_in_tiles(e.scene(), e.columns(), &job.settings, tile),
        }
    }

    /// `job` on the coarser grid, when it asks for a preview of a scene whose columns the
    /// engine of the full grid does not hold already (what evaluates like its scene, a
    /// colour or a photo changed, is drawn from the full grid).
    fn previewed(&self, job: &FrameRequest) -> Option<FrameRequest> {
        let held = self.scene.as_ref()?;
        let grid = job.scene.grid.for_preview()?;
        if !job.preview
            || held.scene().grid != job.scene.grid
            || held.scene().evaluates_like(&job.scene)
        {
            return None;
        }
        Some(FrameRequest {
            scene: Arc::new(Scene {
                grid,
                ..(*job.scene).clone()
            }),
            preview: false,
            ..job.clone()
        })
    }

    /// The engine in use (`gpu` or `cpu`), once one is made.
    pub(crate) fn name(&self) -> Option<&'static str> {
        self.scene.as_ref().map(Engine::name)
    }
}

/// The engine the worker evaluates on. In the browser the GPU engine cannot read its counts
/// back while the UI waits, so the CPU engine evaluates there and the GPU only draws.
const ENGINE: EngineChoice = if cfg!(target_arch = "wasm32") {
    EngineChoice::Cpu
} else {
    EngineChoice::Auto
};

/// The engine with `scene` evaluated: updated where it changed, or made for a new grid.
fn evaluated<'a>(
    gpu: &Gpu,
    engine: &'a mut Option<Engine>,
    scene: &Scene,
    choice: EngineChoice,
) -> anyhow::Result<&'a Engine> {
    match engine {
        Some(e) if e.scene().grid == scene.grid => {
            e.update(gpu, scene.clone())?;
        }
        _ => *engine = Some(Engine::new(gpu, scene.clone(), choice)?),
    }
    engine.as_ref().context("no engine")
}

#[cfg(not(target_arch = "wasm32"))]
/// Draws an export, in tiles when it is large (`progress(done, total)` after each).
fn export_png(
    gpu: &Gpu,
    renderer: &Renderer,
    engine: &mut Engines,
    job: &FrameRequest,
    progress: &mut dyn FnMut(usize, usize),
) -> anyhow::Result<(Frame, glam::DMat4)> {
    let mut drawing = engine.prepare(gpu, renderer, job, crate::render::TILE_PX)?;
    renderer.frame_model(&mut drawing)?;
    let frame = renderer.render_in_tiles(&mut drawing, Traversal::MaxMip, progress)?;
    Ok((frame, drawing.world_to_clip()))
}

/// Evaluates, uploads, ray casts and reads back one frame, as the worker does. With `timed`,
/// it waits for the GPU after each stage so that [`Drawn::stages`] gives each its own time
/// (the app's latency log and the pen benchmark); without, only the total is meaningful.
#[cfg(not(target_arch = "wasm32"))]
pub fn draw(
    gpu: &Gpu,
    renderer: &Renderer,
    engine: &mut Engines,
    job: &FrameRequest,
    timed: bool,
) -> Reply {
    let result = (|| -> anyhow::Result<(Frame, RenderSettings, glam::DMat4, FrameStages)> {
        engine.timed = timed;
        let since = std::time::Instant::now();
        let view = engine.prepare(gpu, renderer, job, u32::MAX)?;
        let mut stages = FrameStages {
            evaluate: engine.evaluated_in,
            upload: since.elapsed().saturating_sub(engine.evaluated_in),
            ..FrameStages::default()
        };
        let since = std::time::Instant::now();
        renderer.draw(&view, Traversal::MaxMip);
        if timed {
            renderer.wait()?;
        }
        stages.ray_cast = since.elapsed();
        let since = std::time::Instant::now();
        let frame = renderer.read(&view)?;
        stages.read_back = since.elapsed();
        Ok((frame, view.settings().clone(), view.world_to_clip(), stages))
    })();
    match result {
        Ok((frame, settings, world_to_clip, stages)) => Reply::Frame(Box::new(Drawn {
            id: job.id,
            frame,
            settings,
            world_to_clip,
            stages,
        })),
        Err(e) => Reply::Failed {
            id: job.id,
            message: format!("{e:#}"),
        },
    }
}

#[cfg(target_arch = "wasm32")]
pub mod inline {
    //! The worker on the UI thread, for the browser: a request is evaluated and drawn when the
    //! UI next polls, and its image is taken once the GPU has copied it back; newer requests
    //! replace older ones meanwhile, as on the thread.

    use std::cell::RefCell;
    use std::collections::VecDeque;
    use std::sync::{Arc, Mutex};

    use geosketch_platform::Gpu;

    use super::{Drawn, Engines, Export, FrameRequest, Reply};
    use crate::render::{Drawing, Reading, RenderSettings, Renderer, Tiles, Traversal};

    /// The handle the UI keeps.
    pub struct RenderWorker {
        state: RefCell<State>,
        /// The engine in use (`cpu` in the browser), once known.
        pub engine_name: Arc<Mutex<&'static str>>,
    }

    struct State {
        gpu: Arc<Gpu>,
        renderer: Renderer,
        engines: Engines,
        pending: Option<FrameRequest>,
        /// The frame on its way back: its request, how it was drawn, and when it started.
        reading: Option<(u64, RenderSettings, glam::DMat4, Reading, web_time::Instant)>,
        replies: VecDeque<Reply>,
        notify: Box<dyn Fn() + Send>,
        /// Set once a frame has been evaluated.
        evaluated_once: bool,
        /// Exports waiting, the first next.
        exports: VecDeque<Export>,
        /// The export being drawn, a tile per frame of the browser.
        exporting: Option<Exporting>,
    }

    /// An export under way: its drawing, the tiles drawn so far, the tile on its way back.
    struct Exporting {
        export: Export,
        drawing: Drawing,
        tiles: Tiles,
        reading: Option<Reading>,
        since: web_time::Instant,
    }

    impl std::fmt::Debug for RenderWorker {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.debug_struct("RenderWorker").finish_non_exhaustive()
        }
    }

    impl RenderWorker {
        /// The worker on `gpu`; `notify` asks the UI to poll again.
        pub fn start(gpu: Arc<Gpu>, notify: Box<dyn Fn() + Send>) -> anyhow::Result<RenderWorker> {
            let renderer = Renderer::new(&gpu.device, &gpu.queue)?;
            Ok(RenderWorker {
                state: RefCell::new(State {
                    gpu,
                    renderer,
                    engines: Engines::default(),
                    pending: None,
                    reading: None,
                    replies: VecDeque::new(),
                    notify,
                    evaluated_once: false,
                    exports: VecDeque::new(),
                    exporting: None,
                }),
                engine_name: Arc::new(Mutex::new("none")),
            })
        }

        /// Asks for a frame, replacing a request that has not started yet.
        pub fn request(&self, job: FrameRequest) {
            let mut state = self.state.borrow_mut();
            state.pending = Some(job);
            (state.notify)();
        }

        /// Asks for an image, drawn in tiles between the browser's frames (before pending
        /// frames, as on the thread) and offered as a PNG download named after the path.
        pub fn export(&self, export: Export) {
            let mut state = self.state.borrow_mut();
            state.exports.push_back(export);
            (state.notify)();
        }

        /// Takes the export one step on: starts it, takes a tile that came back, draws the
        /// next one, or, with all drawn, offers the image. True while it holds the GPU.
        fn export_step(state: &mut State) -> bool {
            if state.exporting.is_none() {
                // The frame on its way back is taken first.
                if state.reading.is_some() {
                    return false;
                }
                let Some(export) = state.exports.pop_front() else {
                    return false;
                };
                match state.engines.prepare(
                    &state.gpu,
                    &state.renderer,
                    &export.job,
                    crate::render::TILE_PX,
                ) {
                    Ok(drawing) => {
                        let tiles = Tiles::of(&drawing);
                        state.exporting = Some(Exporting {
                            export,
                            drawing,
                            tiles,
                            reading: None,
                            since: web_time::Instant::now(),
                        });
                    }
                    Err(e) => {
                        state.replies.push_back(Reply::Exported {
                            path: export.path,
                            result: Err(format!("{e:#}")),
                        });
                        return false;
                    }
                }
            }
            let Some(mut run) = state.exporting.take() else {
                return false;
            };
            if let Some(reading) = run.reading.take_if(|r| r.ready()) {
                match reading.finish() {
                    Ok(part) => {
                        run.tiles.place(part);
                        let (done, total) = run.tiles.progress();
                        state.replies.push_back(Reply::Progress {
                            path: run.export.path.clone(),
                            done,
                            total,
                        });
                    }
                    Err(e) => {
                        state.replies.push_back(Reply::Exported {
                            path: run.export.path,
                            result: Err(format!("{e:#}")),
                        });
                        return false;
                    }
                }
            }
            if run.reading.is_none()
                && let Some(tile) = run.tiles.next()
            {
                state
                    .renderer
                    .draw_tile(&run.drawing, tile, Traversal::MaxMip);
                run.reading = Some(state.renderer.start_read(&run.drawing));
            }
            if run.reading.is_some() {
                state.exporting = Some(run);
                return true;
            }
            let Exporting {
                export,
                drawing,
                tiles,
                since,
                ..
            } = run;
            // For the page: how long the export took to evaluate and draw.
            crate::web::page_note("exportMs", since.elapsed().as_secs_f64() * 1e3);
            let result = tiles
                .finish()
                .and_then(|frame| {
                    super::finished(
                        frame,
                        &drawing.world_to_clip(),
                        &export.job,
                        export.overlay.as_ref(),
                        export.legend.as_ref(),
                    )
                    .png()
                })
                .and_then(|png| {
                    let name = export
                        .path
                        .file_name()
                        .map_or("view.png".into(), |n| n.to_string_lossy().into_owned());
                    crate::web::offer(&name, &png, "image/png")
                        .map_err(|e| anyhow::anyhow!("the browser took no download: {e:?}"))
                })
                .map_err(|e| format!("{e:#}"));
            state.replies.push_back(Reply::Exported {
                path: export.path,
                result,
            });
            false
        }

        /// A reply, if one is ready; starts the next frame when none is on its way.
        pub fn poll(&self) -> Option<Reply> {
            let mut state = self.state.borrow_mut();
            let state = &mut *state;
            if Self::export_step(state) {
                // A tile lands between two of the browser's frames: look again then.
                (state.notify)();
                return state.replies.pop_front();
            }
            if state.reading.as_ref().is_some_and(|(.., r, _)| r.ready())
                && let Some((id, settings, world_to_clip, reading, since)) = state.reading.take()
            {
                // For the page: how long the GPU took to draw and copy back the last frame.
                crate::web::page_note("drawMs", since.elapsed().as_secs_f64() * 1e3);
                state.replies.push_back(match reading.finish() {
                    Ok(frame) => Reply::Frame(Box::new(Drawn {
                        id,
                        frame,
                        settings,
                        world_to_clip,
                        stages: super::FrameStages::default(),
                    })),
                    Err(e) => Reply::Failed {
                        id,
                        message: format!("{e:#}"),
                    },
                });
            }
            if state.reading.is_none()
                && state.exports.is_empty()
                && let Some(job) = state.pending.take()
            {
                let since = web_time::Instant::now();
                let started = state
                    .engines
                    .prepare(&state.gpu, &state.renderer, &job, u32::MAX)
                    .map(|view| {
                        // For the page: the evaluation (on the page's one thread) and the
                        // upload of what changed.
                        let ms = since.elapsed().as_secs_f64() * 1e3;
                        crate::web::page_note("evaluateMs", ms);
                        if !state.evaluated_once {
                            // The first frame evaluates the whole scene.
                            state.evaluated_once = true;
                            crate::web::page_note("firstEvaluateMs", ms);
                        }
                        let since = web_time::Instant::now();
                        state.renderer.draw(&view, Traversal::MaxMip);
                        let reading = state.renderer.start_read(&view);
                        (
                            view.settings().clone(),
                            view.world_to_clip(),
                            reading,
                            since,
                        )
                    });
                match started {
                    Ok((settings, world_to_clip, reading, since)) => {
                        state.reading = Some((job.id, settings, world_to_clip, reading, since));
                    }
                    Err(e) => state.replies.push_back(Reply::Failed {
                        id: job.id,
                        message: format!("{e:#}"),
                    }),
                }
                if let (Some(e), Ok(mut name)) = (state.engines.name(), self.engine_name.lock()) {
                    *name = e;
                }
            }
            if state.reading.is_some() {
                // The copy lands between two of the browser's frames: look again then.
                (state.notify)();
            }
            state.replies.pop_front()
        }

        /// The reply ready now, if any (the browser cannot block to wait).
        pub fn wait(&self, _timeout: std::time::Duration) -> Option<Reply> {
            self.poll()
        }
    }
}

#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;
    use crate::camera::{Camera, Preset};
    use crate::render::RenderSettings;
    use geosketch_core::event::{Fault, Layer};
    use geosketch_core::stroke::Stroke;
    use geosketch_core::{EventKind, Grid, MaterialId, Model};

    /// Three layers and a fault across them, on a grid with more columns than a preview
    /// evaluates.
    fn faulted(slip_y: f64) -> Scene {
        let mut s = Scene::new(
            Grid {
                columns: [288, 288],
                size_m: [576.0, 576.0, 100.0],
            },
            geosketch_core::material::palette_of(&["sandstone", "shale", "limestone"]),
        );
        for k in 0..3 {
            s.push(
                None,
                EventKind::Layer(Layer {
                    thickness_m: 10.0,
                    material: MaterialId(k),
                }),
            );
        }
        s.push(
            None,
            EventKind::Fault(Fault {
                trace: Stroke::from_xy(&[[0.0, 288.0], [576.0, 288.0]]),
                profile: vec![[-300.0, -20.0], [300.0, 60.0]],
                slip_m: [0.0, slip_y],
                taper: false,
            }),
        );
        s
    }

    fn model_of(engines: &Engines) -> &Model {
        match engines.scene.as_ref() {
            Some(Engine::Cpu { model, .. }) => model,
            _ => panic!("no CPU engine"),
        }
    }

    /// A drag draws on the coarser grid and leaves the full grid as it was; the frame after
    /// it evaluates the full grid once, to what a full evaluation gives; the next drag
    /// updates the preview from where the last one left it.
    #[test]
    fn a_drag_is_previewed_on_fewer_columns_and_evaluated_in_full_when_let_go() {
        let gpu = Gpu::headless().unwrap_or_else(|e| panic!("GPU tests need an adapter: {e}"));
        let renderer = Renderer::new(&gpu.device, &gpu.queue).unwrap();
        let mut settings =
            RenderSettings::new(48, 32, Camera::preset(Preset::Oblique, [576.0; 3], 1.5));
        settings.supersample = 1;
        let mut engines = Engines::on(EngineChoice::Cpu);
        let mut id = 0;
        let mut frame = |engines: &mut Engines, scene: &Scene, preview: bool| {
            id += 1;
            let job = FrameRequest {
                scene: Arc::new(scene.clone()),
                settings: settings.clone(),
                id,
                preview,
            };
            match draw(&gpu, &renderer, engines, &job, false) {
                Reply::Frame(drawn) => assert_eq!(drawn.frame.width, 48),
                other => panic!("no frame: {other:?}"),
            }
        };
        let (before, during, after) = (faulted(-20.0), faulted(-25.0), faulted(-30.0));
        frame(&mut engines, &before, false);
        // A preview of what is evaluated already evaluates nothing anew.
        frame(&mut engines, &before, true);
        assert!(engines.preview.is_none());
        for scene in [&during, &after] {
            frame(&mut engines, scene, true);
            assert_eq!(model_of(&engines).scene(), &before);
            let preview = engines.preview.as_deref().map(model_of);
            assert_eq!(preview.map(|m| m.scene().grid), before.grid.for_preview());
            assert_eq!(preview.map(|m| &m.scene().events), Some(&scene.events));
        }
        frame(&mut engines, &after, false);
        let model = model_of(&engines);
        let full = Model::new(after.clone()).unwrap();
        assert_eq!(model.scene(), &after);
        assert!((0..288).all(|j| (0..288).all(|i| model.column(i, j) == full.column(i, j))));
        // A drag that changes only how the columns are drawn draws the full grid.
        let mut recoloured = after.clone();
        recoloured.materials[0].color = geosketch_core::material::Rgb([20, 40, 60]);
        frame(&mut engines, &recoloured, true);
        assert_eq!(model_of(&engines).scene(), &recoloured);
        let kept = engines.preview.as_deref().map(model_of);
        assert_eq!(kept.map(|m| &m.scene().events), Some(&after.events));
        // The next drag starts from where the last one ended: the preview is updated where
        // the slip moves it, to what evaluating the coarser scene whole gives.
        let next = faulted(-35.0);
        frame(&mut engines, &next, true);
        let preview = engines.preview.as_deref().map(model_of).unwrap();
        let stats = preview.last_update();
        assert!(stats.evaluated_tiles < stats.total_tiles, "{stats:?}");
        let coarse = Model::new(Scene {
            grid: next.grid.for_preview().unwrap(),
            ..next.clone()
        })
        .unwrap();
        assert!((0..144).all(|j| (0..144).all(|i| preview.column(i, j) == coarse.column(i, j))));
    }
}
