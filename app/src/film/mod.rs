//! Films of a scene's history (`geosketch animate`): each event appears in turn, grown over its
//! own share of the film ([`geosketch_core::story`]), drawn headless by the app's renderer with
//! the camera held still, and written as an animated GIF (one palette for the whole film,
//! [`palette`]), an animated PNG, or a folder of numbered PNG frames for a video editor.
//!
//! The frames are deterministic: the same scene, look and timing give the same frames. Nothing
//! appears where the film goes until its last frame is written: the film is made beside it
//! (`NAME.part`) and put in place at the end, and a film that fails or is dropped unfinished
//! takes its part away.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context as _, bail, ensure};
use geosketch_core::Scene;
use geosketch_core::story::{Ease, Story, history_at};
use geosketch_platform::Gpu;

use crate::engine::EngineChoice;
use crate::render::legend::Legend;
use crate::render::{Frame, RenderSettings, Renderer, Traversal};
use crate::worker::{Engines, FrameRequest};

#[cfg(target_arch = "wasm32")]
pub mod browser;
mod caption;
mod gif;
pub mod palette;

#[cfg(target_arch = "wasm32")]
pub use browser::FilmExport;

/// The most frames a film may have (ten minutes at 24 frames a second).
pub const MAX_FRAMES: usize = 14_400;

/// What a film is written as.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilmFormat {
    /// One animated GIF: plays everywhere, in 256 colours chosen for the film, dithered.
    Gif,
    /// One animated PNG (APNG): browsers, slides and chat apps play it, and it loses nothing.
    Apng,
    /// A folder of numbered PNG frames (`frame-00001.png`...), for a video editor.
    Frames,
}

impl FilmFormat {
    /// The format a film's path asks for: `.gif` an animated GIF, `.png` or `.apng` an
    /// animated PNG, a name without an extension a folder of frames.
    pub fn of_path(path: &Path) -> anyhow::Result<FilmFormat> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("gif") => Ok(FilmFormat::Gif),
            Some("png" | "apng") => Ok(FilmFormat::Apng),
            None => Ok(FilmFormat::Frames),
            Some(other) => bail!(
                "a film is an animated GIF (.gif), an animated PNG (.png or .apng) or a folder \
                 of PNG frames (a name without an extension); got .{other}"
            ),
        }
    }

    /// Whether a film of this format can play at `fps` frames a second.
    pub fn check_fps(self, fps: u32) -> anyhow::Result<()> {
        ensure!(
            (1..=60).contains(&fps),
            "the frame rate must be 1 to 60 frames a second, got {fps}"
        );
        ensure!(
            self != FilmFormat::Gif || fps <= gif::MAX_FPS,
            "a GIF plays at most {} frames a second (it counts time in hundredths, and players \
             slow shorter frames down); got {fps}: lower the frame rate or make an animated PNG",
            gif::MAX_FPS
        );
        Ok(())
    }
}

/// How a history film is timed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Frames per second, 1 to 60.
    pub fps: u32,
    /// Seconds each event takes to appear.
    pub per_event_s: f64,
    /// Seconds the whole scene is held at the end.
    pub hold_s: f64,
}

impl Timing {
    /// The frames each event takes (at least one).
    fn frames_per_event(&self) -> usize {
        ((self.per_event_s * f64::from(self.fps)).round() as usize).max(1)
    }

    /// The time in the history (in events, see [`history_at`]) of each frame of the film of
    /// a scene with `events` events: from nothing to the whole scene, then the whole held.
    pub fn times(&self, events: usize) -> anyhow::Result<Vec<f64>> {
        ensure!(
            (1..=60).contains(&self.fps),
            "the frame rate must be 1 to 60 frames a second, got {}",
            self.fps
        );
        ensure!(
            self.per_event_s.is_finite() && (0.05..=600.0).contains(&self.per_event_s),
            "each event must take 0.05 to 600 seconds, got {}",
            self.per_event_s
        );
        ensure!(
            self.hold_s.is_finite() && (0.0..=600.0).contains(&self.hold_s),
            "the end must be held 0 to 600 seconds, got {}",
            self.hold_s
        );
        let per = self.frames_per_event();
        let hold = (self.hold_s * f64::from(self.fps)).round() as usize;
        let count = events * per + 1 + hold;
        ensure!(
            count <= MAX_FRAMES,
            "the film would have {count} frames, more than the {MAX_FRAMES} a film may have: \
             give each event less time or lower the frame rate"
        );
        let mut times: Vec<f64> = (0..=events * per).map(|k| k as f64 / per as f64).collect();
        times.extend(std::iter::repeat_n(events as f64, hold));
        Ok(times)
    }

    /// The time in a story (seconds) of each frame of a film of `duration_s` seconds: from
    /// its start to its end, a frame each `1/fps` s, then the end held (`per_event_s` is not
    /// used).
    pub fn story_times(&self, duration_s: f64) -> anyhow::Result<Vec<f64>> {
        self.times(0)?;
        ensure!(
            duration_s.is_finite() && duration_s > 0.0,
            "the story has no shots to play"
        );
        let fps = f64::from(self.fps);
        let frames = (duration_s * fps).round() as usize;
        let hold = (self.hold_s * fps).round() as usize;
        let count = frames + 1 + hold;
        ensure!(
            count <= MAX_FRAMES,
            "the film would have {count} frames, more than the {MAX_FRAMES} a film may have: \
             lower the frame rate"
        );
        let mut times: Vec<f64> = (0..=frames)
            .map(|k| (k as f64 / fps).min(duration_s))
            .collect();
        times.extend(std::iter::repeat_n(duration_s, hold));
        Ok(times)
    }
}

/// A film being written: the frames go to its part beside where it goes, which
/// [`FilmWriter::finish`] puts in place (dropped unfinished, the part is removed), or to
/// memory ([`FilmWriter::in_memory`], for the browser, which offers the film as a download).
pub struct FilmWriter {
    /// Where the film goes and its part; `None` in memory.
    place: Option<(PathBuf, PathBuf)>,
    size: [u32; 2],
    frames: usize,
    written: usize,
    /// Where the frames go (none once finished).
    sink: Option<Sink>,
    format: FilmFormat,
    finished: bool,
}

/// Where a film's frames go as they come.
enum Sink {
    /// The animated PNG's encoder, and the memory it writes to, if it does.
    Apng(png::Writer<Out>, Option<Memory>),
    /// The GIF's frames until its palette is known.
    Gif(gif::GifSpool),
    /// Numbered PNG files in the part folder.
    Frames,
}

/// A film's bytes in memory, shared with the encoder (which keeps its writer).
type Memory = Arc<std::sync::Mutex<Vec<u8>>>;

/// Where a film's bytes go: its part (synced to the disk when the encoder flushes at its end),
/// or memory.
enum Out {
    File(BufWriter<File>),
    Memory(Memory),
}

impl Write for Out {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            Out::File(f) => f.write(buf),
            Out::Memory(m) => {
                m.lock()
                    .map_err(|_| std::io::Error::other("the film's memory is lost"))?
                    .extend_from_slice(buf);
                Ok(buf.len())
            }
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Out::File(f) => f.flush().and_then(|()| f.get_ref().sync_all()),
            Out::Memory(_) => Ok(()),
        }
    }
}

impl std::fmt::Debug for FilmWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FilmWriter")
            .field("place", &self.place)
            .field("written", &self.written)
            .field("frames", &self.frames)
            .finish_non_exhaustive()
    }
}

impl FilmWriter {
    /// Starts the film `path` of `frames` frames of `size` pixels at `fps` frames a second.
    /// A folder of frames must be new or empty.
    pub fn create(path: &Path, size: [u32; 2], frames: usize, fps: u32) -> anyhow::Result<Self> {
        let format = FilmFormat::of_path(path)?;
        let name = path
            .file_name()
            .with_context(|| format!("{} names no file", path.display()))?;
        let part = path.with_file_name(format!("{}.part", name.to_string_lossy()));
        if format == FilmFormat::Frames
            && path.exists()
            && std::fs::read_dir(path).map_or(true, |mut d| d.next().is_some())
        {
            bail!(
                "{} exists and is not an empty folder: name a new folder for the frames",
                path.display()
            );
        }
        // What an earlier film that was stopped left.
        remove_part(&part);
        Self::start(format, Some((path.to_path_buf(), part)), size, frames, fps)
    }

    /// Starts a film of `format` (an animated GIF or PNG) in memory, taken back by
    /// [`FilmWriter::finish_in_memory`].
    pub fn in_memory(
        format: FilmFormat,
        size: [u32; 2],
        frames: usize,
        fps: u32,
    ) -> anyhow::Result<Self> {
        ensure!(
            format != FilmFormat::Frames,
            "a folder of frames is written to files: make an animated GIF or PNG"
        );
        Self::start(format, None, size, frames, fps)
    }

    fn start(
        format: FilmFormat,
        place: Option<(PathBuf, PathBuf)>,
        size: [u32; 2],
        frames: usize,
        fps: u32,
    ) -> anyhow::Result<Self> {
        ensure!(frames > 0, "a film needs at least one frame");
        format.check_fps(fps)?;
        let part = place.as_ref().map(|(_, part)| part.as_path());
        let sink = match format {
            FilmFormat::Gif => Sink::Gif(gif::GifSpool::create(part, size, fps)?),
            FilmFormat::Apng => {
                let (out, memory) = match part {
                    Some(part) => {
                        let file = File::create(part)
                            .with_context(|| format!("creating {}", part.display()))?;
                        (Out::File(BufWriter::new(file)), None)
                    }
                    None => {
                        let memory = Memory::default();
                        (Out::Memory(Arc::clone(&memory)), Some(memory))
                    }
                };
                let mut encoder = png::Encoder::new(out, size[0], size[1]);
                encoder.set_color(png::ColorType::Rgba);
                encoder.set_depth(png::BitDepth::Eight);
                let frame_count = u32::try_from(frames).context("too many frames")?;
                encoder.set_animated(frame_count, 0)?;
                encoder.set_frame_delay(1, fps as u16)?;
                let writer = encoder
                    .write_header()
                    .context("writing the film's header")?;
                Sink::Apng(writer, memory)
            }
            FilmFormat::Frames => {
                let part = part.context("a folder of frames is written to files")?;
                std::fs::create_dir_all(part)
                    .with_context(|| format!("creating {}", part.display()))?;
                Sink::Frames
            }
        };
        Ok(FilmWriter {
            place,
            size,
            frames,
            written: 0,
            sink: Some(sink),
            format,
            finished: false,
        })
    }

    /// What the film is called in messages: its part, or "the film" in memory.
    fn what(&self) -> String {
        self.place
            .as_ref()
            .map_or("the film".into(), |(_, part)| part.display().to_string())
    }

    /// Adds the next frame, of the film's size.
    pub fn add(&mut self, frame: &Frame) -> anyhow::Result<()> {
        ensure!(
            [frame.width, frame.height] == self.size,
            "a frame of {} x {} in a film of {} x {}",
            frame.width,
            frame.height,
            self.size[0],
            self.size[1]
        );
        ensure!(
            self.written < self.frames,
            "the film has its {} frames already",
            self.frames
        );
        self.written += 1;
        let what = self.what();
        match self.sink.as_mut().context("the film is finished")? {
            Sink::Apng(writer, _) => writer
                .write_image_data(&frame.rgba)
                .with_context(|| format!("writing frame {} to {what}", self.written)),
            Sink::Gif(spool) => spool.add(&frame.rgba),
            Sink::Frames => {
                let (_, part) = self.place.as_ref().context("the film has no folder")?;
                frame.save_png(&part.join(format!("frame-{:05}.png", self.written)))
            }
        }
    }

    /// Ends the film's encoding: its bytes when it is in memory.
    fn end(&mut self) -> anyhow::Result<Option<Vec<u8>>> {
        ensure!(
            self.written == self.frames,
            "{} of the film's {} frames were written",
            self.written,
            self.frames
        );
        let what = self.what();
        match self.sink.take() {
            Some(Sink::Apng(writer, memory)) => {
                writer.finish().with_context(|| format!("ending {what}"))?;
                memory.map(take_memory).transpose()
            }
            Some(Sink::Gif(spool)) => match &self.place {
                Some((_, part)) => {
                    let file = File::create(part)
                        .with_context(|| format!("creating {}", part.display()))?;
                    spool
                        .finish(BufWriter::new(file), &what, self.frames)?
                        .into_inner()
                        .map_err(|e| e.into_error())
                        .and_then(|f| f.sync_all())
                        .with_context(|| format!("writing {what}"))?;
                    Ok(None)
                }
                None => spool.finish(Vec::new(), &what, self.frames).map(Some),
            },
            Some(Sink::Frames) | None => Ok(None),
        }
    }

    /// Puts the film in place once every frame is written.
    pub fn finish(mut self) -> anyhow::Result<()> {
        let (path, part) = self
            .place
            .clone()
            .context("the film is in memory: take it with finish_in_memory")?;
        self.end()?;
        if self.format == FilmFormat::Frames && path.exists() {
            // An empty folder, checked at the start.
            std::fs::remove_dir(&path)
                .with_context(|| format!("replacing the empty folder {}", path.display()))?;
        }
        std::fs::rename(&part, &path).with_context(|| {
            format!("putting {} in place as {}", part.display(), path.display())
        })?;
        self.finished = true;
        Ok(())
    }

    /// The film's bytes, once every frame is written (a film begun with
    /// [`FilmWriter::in_memory`]).
    pub fn finish_in_memory(mut self) -> anyhow::Result<Vec<u8>> {
        ensure!(self.place.is_none(), "the film is written to a file");
        let bytes = self.end()?.context("the film has no bytes")?;
        self.finished = true;
        Ok(bytes)
    }
}

impl Drop for FilmWriter {
    fn drop(&mut self) {
        if !self.finished {
            self.sink = None;
            if let Some((_, part)) = &self.place {
                remove_part(part);
            }
        }
    }
}

/// The bytes written to `memory`.
fn take_memory(memory: Memory) -> anyhow::Result<Vec<u8>> {
    let mut bytes = memory
        .lock()
        .map_err(|_| anyhow::anyhow!("the film's memory is lost"))?;
    Ok(std::mem::take(&mut *bytes))
}

/// Removes a film's part, a file or a folder of frames, if there is one.
fn remove_part(part: &Path) {
    if part.is_dir() {
        let _ = std::fs::remove_dir_all(part);
    } else if part.exists() {
        let _ = std::fs::remove_file(part);
    }
    let spool = gif::spool_of(part);
    if spool.exists() {
        let _ = std::fs::remove_file(spool);
    }
}

/// What a film tells: the scene's history, or one of its stories.
#[derive(Clone, Copy, Debug)]
pub enum Tale<'a> {
    /// Each event in turn ([`history_at`]); times in events ([`Timing::times`]).
    History,
    /// A story told with key-frames ([`Story::at`]); times in seconds
    /// ([`Timing::story_times`]).
    Story(&'a Story),
}

impl<'a> Tale<'a> {
    /// Story `k` of `scene`, or its history for `None`.
    pub fn nth(scene: &'a Scene, k: Option<usize>) -> anyhow::Result<Tale<'a>> {
        match k {
            None => Ok(Tale::History),
            Some(k) => scene
                .stories
                .get(k)
                .map(Tale::Story)
                .ok_or_else(|| anyhow::anyhow!("the scene has no story {}", k + 1)),
        }
    }

    /// The tale `name` asks for in `scene`: its story of that name, the history for
    /// `history` (unless a story has that name), and without a name the scene's first story
    /// or, if it has none, its history.
    pub fn of(scene: &'a Scene, name: Option<&str>) -> anyhow::Result<Tale<'a>> {
        let named = |n: &str| scene.stories.iter().find(|s| s.name == n);
        match name {
            None => Ok(scene.stories.first().map_or(Tale::History, Tale::Story)),
            Some(n) => match named(n) {
                Some(s) => Ok(Tale::Story(s)),
                None if n == "history" => Ok(Tale::History),
                None => {
                    let known: Vec<String> = scene
                        .stories
                        .iter()
                        .map(|s| format!("{:?}", s.name))
                        .collect();
                    bail!(
                        "the scene has no story named {n:?}; it has {} (and \"history\", each \
                         event in turn)",
                        if known.is_empty() {
                            "none".to_string()
                        } else {
                            known.join(", ")
                        }
                    )
                }
            },
        }
    }

    /// The time of each frame of its film.
    pub fn times(&self, scene: &Scene, timing: &Timing) -> anyhow::Result<Vec<f64>> {
        match self {
            Tale::History => timing.times(scene.events.len()),
            Tale::Story(s) => timing.story_times(s.duration_s()),
        }
    }
}

/// What a film shows: the scene, drawn with `settings` (and `legend` beside the block) by
/// `engine`'s evaluation, told by `tale` at the times `times`.
#[derive(Debug)]
pub struct Film<'a> {
    /// The whole scene.
    pub scene: &'a Scene,
    /// How each frame is drawn; a preset framing (`frame`) is applied once, to the whole
    /// scene, and the camera then held still where the story does not move it.
    pub settings: &'a RenderSettings,
    /// The legend beside the block, if any (`settings` leaves its width free).
    pub legend: Option<&'a Legend>,
    /// Who evaluates the columns.
    pub engine: EngineChoice,
    /// What it tells.
    pub tale: Tale<'a>,
    /// The time in the tale of each frame.
    pub times: &'a [f64],
}

/// Why a film was not finished: it was asked to stop ([`FilmExport::cancel`]).
#[derive(Debug, thiserror::Error)]
#[error("the film was stopped; nothing was written")]
pub struct Stopped;

impl Film<'_> {
    /// Draws the frames into `film`, `progress(done, total)` after each, which says whether
    /// to go on (else the drawing ends with [`Stopped`]); returns the engine that evaluated
    /// (`gpu` or `cpu`).
    pub fn draw(
        &self,
        gpu: &Gpu,
        film: &mut FilmWriter,
        progress: &mut dyn FnMut(usize, usize) -> bool,
    ) -> anyhow::Result<&'static str> {
        let renderer = Renderer::new(&gpu.device, &gpu.queue)?;
        let mut engines = Engines::on(self.engine);
        let mut settings = self.settings.clone();
        let whole = FrameRequest {
            scene: Arc::new(self.scene.clone()),
            settings: settings.clone(),
            id: 0,
            preview: false,
        };
        let mut drawing = engines.prepare(gpu, &renderer, &whole, crate::render::TILE_PX)?;
        renderer.frame_model(&mut drawing)?;
        settings.camera = drawing.settings().camera;
        settings.frame = None;
        let mut painter = None;
        for (k, &t) in self.times.iter().enumerate() {
            let (job, caption) = shot(self.scene, self.tale, &settings, k, t);
            let mut drawing = engines.prepare(gpu, &renderer, &job, crate::render::TILE_PX)?;
            let frame =
                renderer.render_in_tiles(&mut drawing, Traversal::MaxMip, &mut |_, _| {})?;
            let frame = dressed(frame, caption.as_deref(), self.legend, &mut painter);
            film.add(&frame)?;
            if !progress(k + 1, self.times.len()) {
                return Err(Stopped.into());
            }
        }
        Ok(engines.name().unwrap_or("none"))
    }
}

/// Frame `k` of a film told by `tale` in `scene`, at time `t`, seen as `settings` (framed
/// already) and the story say, and its caption.
fn shot(
    scene: &Scene,
    tale: Tale<'_>,
    settings: &RenderSettings,
    k: usize,
    t: f64,
) -> (FrameRequest, Option<String>) {
    let mut shot = settings.clone();
    let (scene, caption) = match tale {
        Tale::History => (history_at(scene, t, Ease::InOut), None),
        Tale::Story(story) => {
            let at = story.at(scene, t);
            shot.apply_story(&at);
            (at.scene, at.caption)
        }
    };
    let job = FrameRequest {
        scene: Arc::new(scene),
        settings: shot,
        id: k as u64 + 1,
        preview: false,
    };
    (job, caption)
}

/// A film's frame as it is written: its caption over it, the legend beside it.
fn dressed(
    frame: Frame,
    caption: Option<&str>,
    legend: Option<&Legend>,
    painter: &mut Option<crate::render::canvas::TextPainter>,
) -> Frame {
    let frame = match caption {
        Some(text) => caption::draw(
            painter.get_or_insert_with(crate::render::canvas::TextPainter::new),
            frame,
            text,
        ),
        None => frame,
    };
    match legend {
        Some(l) => crate::render::legend::compose(&frame, l),
        None => frame,
    }
}

/// What a film the app makes shows and how it is timed.
#[derive(Clone, Debug)]
pub struct FilmOrder {
    /// The whole scene.
    pub scene: Scene,
    /// How each frame is drawn.
    pub settings: RenderSettings,
    /// The legend beside the block, if any.
    pub legend: Option<Legend>,
    /// The film's timing.
    pub timing: Timing,
    /// Where it goes.
    pub path: PathBuf,
    /// The story it tells, by its place in the scene's stories; `None`: the history.
    pub story: Option<usize>,
}

impl FilmOrder {
    /// The size of the film's frames: the block's, and the legend's beside it.
    pub fn frame_size(&self) -> [u32; 2] {
        let size = [self.settings.width, self.settings.height];
        match &self.legend {
            Some(_) => [
                size[0] + crate::render::legend::panel_width(size[1].max(1)),
                size[1],
            ],
            None => size,
        }
    }
}

/// How far a film being made is.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FilmProgress {
    /// Frames drawn.
    pub done: usize,
    /// Frames in all.
    pub total: usize,
    /// Seconds since it started.
    pub elapsed_s: f64,
    /// How it ended (`Err` with the reason, or [`Stopped`]'s), once it has.
    pub result: Option<Result<(), String>>,
}

impl FilmProgress {
    /// Seconds left, from the time the frames so far took (none before the first frame).
    pub fn left_s(&self) -> Option<f64> {
        (self.done > 0 && self.total >= self.done)
            .then(|| self.elapsed_s / self.done as f64 * (self.total - self.done) as f64)
    }
}

/// A film made on a thread of its own (the app's *Export film*), beside the view's frames.
/// Dropping it stops the film, which then leaves nothing behind. (The browser has no threads:
/// there a film is made a frame at a time between the page's frames, see `film/browser.rs`.)
#[cfg(not(target_arch = "wasm32"))]
#[derive(Debug)]
pub struct FilmExport {
    path: PathBuf,
    progress: Arc<std::sync::Mutex<FilmProgress>>,
    stop: Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

#[cfg(not(target_arch = "wasm32"))]
impl FilmExport {
    /// Starts the film `order` on `gpu`; `notify` is called (from the film's thread) after
    /// each frame and at the end. The timing is checked here.
    pub fn start(
        gpu: Arc<Gpu>,
        order: FilmOrder,
        notify: Box<dyn Fn() + Send>,
    ) -> anyhow::Result<FilmExport> {
        FilmFormat::of_path(&order.path)?.check_fps(order.timing.fps)?;
        let times = Tale::nth(&order.scene, order.story)?.times(&order.scene, &order.timing)?;
        let progress = Arc::new(std::sync::Mutex::new(FilmProgress {
            total: times.len(),
            ..FilmProgress::default()
        }));
        let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (progress_t, stop_t) = (Arc::clone(&progress), Arc::clone(&stop));
        let path = order.path.clone();
        let thread = std::thread::Builder::new()
            .name("geosketch film".into())
            .spawn(move || {
                let started = web_time::Instant::now();
                let set = |f: &mut dyn FnMut(&mut FilmProgress)| {
                    if let Ok(mut p) = progress_t.lock() {
                        f(&mut p);
                        p.elapsed_s = started.elapsed().as_secs_f64();
                    }
                    notify();
                };
                let result = FilmWriter::create(
                    &order.path,
                    order.frame_size(),
                    times.len(),
                    order.timing.fps,
                )
                .and_then(|mut film| {
                    Film {
                        scene: &order.scene,
                        settings: &order.settings,
                        legend: order.legend.as_ref(),
                        engine: EngineChoice::Auto,
                        tale: Tale::nth(&order.scene, order.story)?,
                        times: &times,
                    }
                    .draw(&gpu, &mut film, &mut |done, _| {
                        set(&mut |p| p.done = done);
                        !stop_t.load(std::sync::atomic::Ordering::Relaxed)
                    })?;
                    film.finish()
                })
                .map_err(|e| format!("{e:#}"));
                set(&mut |p| p.result = Some(result.clone()));
            })?;
        Ok(FilmExport {
            path,
            progress,
            stop,
            thread: Some(thread),
        })
    }

    /// Where the film goes.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// How far it is.
    pub fn progress(&self) -> FilmProgress {
        self.progress.lock().map(|p| p.clone()).unwrap_or_default()
    }

    /// Asks the film to stop after the frame it is drawing; it then removes what it wrote.
    pub fn cancel(&self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
    }

    /// Waits for the film's thread to end (after [`FilmExport::cancel`], or at the end).
    pub fn join(mut self) -> FilmProgress {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        self.progress()
    }
}

#[cfg(not(target_arch = "wasm32"))]
impl Drop for FilmExport {
    fn drop(&mut self) {
        self.cancel();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(size: [u32; 2], shade: u8) -> Frame {
        Frame {
            width: size[0],
            height: size[1],
            rgba: [shade, 100, 50, 255].repeat((size[0] * size[1]) as usize),
            stats: Default::default(),
        }
    }

    fn temp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("geosketch-film-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    #[test]
    fn a_path_says_what_film_it_is() {
        assert_eq!(
            FilmFormat::of_path(Path::new("a.png")).unwrap(),
            FilmFormat::Apng
        );
        assert_eq!(
            FilmFormat::of_path(Path::new("A.APNG")).unwrap(),
            FilmFormat::Apng
        );
        assert_eq!(
            FilmFormat::of_path(Path::new("frames")).unwrap(),
            FilmFormat::Frames
        );
        assert_eq!(
            FilmFormat::of_path(Path::new("a.gif")).unwrap(),
            FilmFormat::Gif
        );
        let e = FilmFormat::of_path(Path::new("a.mp4"))
            .unwrap_err()
            .to_string();
        assert!(e.contains(".gif") && e.contains(".mp4"), "{e}");
    }

    #[test]
    fn a_film_runs_from_nothing_to_the_whole_and_holds_it() {
        let timing = Timing {
            fps: 4,
            per_event_s: 0.5,
            hold_s: 1.0,
        };
        let times = timing.times(3).unwrap();
        // Two frames an event, the whole scene once, then held four frames.
        assert_eq!(times.len(), 3 * 2 + 1 + 4);
        assert_eq!(times[0], 0.0);
        assert_eq!(times[2], 1.0);
        assert!(times.windows(2).all(|w| w[0] <= w[1]));
        assert!(times[6..].iter().all(|t| *t == 3.0));
        assert_eq!(timing.times(0).unwrap(), vec![0.0; 5]);
        for bad in [
            Timing { fps: 0, ..timing },
            Timing { fps: 61, ..timing },
            Timing {
                per_event_s: f64::NAN,
                ..timing
            },
            Timing {
                hold_s: -1.0,
                ..timing
            },
            Timing {
                per_event_s: 600.0,
                fps: 60,
                ..timing
            },
        ] {
            assert!(bad.times(3).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn an_animated_png_has_its_frames_size_and_delays() {
        let path = temp("three.png");
        let mut film = FilmWriter::create(&path, [6, 4], 3, 12).unwrap();
        for shade in [0, 120, 240] {
            film.add(&frame([6, 4], shade)).unwrap();
        }
        assert!(!path.exists(), "nothing is in place before the end");
        film.finish().unwrap();
        let mut reader = png::Decoder::new(std::io::BufReader::new(File::open(&path).unwrap()))
            .read_info()
            .unwrap();
        let info = reader.info();
        assert_eq!((info.width, info.height), (6, 4));
        let control = info.animation_control().unwrap();
        assert_eq!((control.num_frames, control.num_plays), (3, 0));
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        for shade in [0, 120, 240] {
            reader.next_frame(&mut buf).unwrap();
            let fc = reader.info().frame_control().unwrap();
            assert_eq!((fc.delay_num, fc.delay_den), (1, 12));
            assert_eq!(buf[0], shade);
        }
    }

    #[test]
    fn a_film_stopped_half_way_leaves_nothing() {
        for name in ["stopped.png", "stopped.gif", "stopped-frames"] {
            let path = temp(name);
            let mut film = FilmWriter::create(&path, [4, 4], 3, 10).unwrap();
            film.add(&frame([4, 4], 9)).unwrap();
            assert!(
                film.add(&frame([5, 4], 9)).is_err(),
                "a frame of another size"
            );
            let e = format!("{:#}", FilmWriter::finish(film).unwrap_err());
            assert!(e.contains("1 of the film's 3 frames"), "{e}");
            assert!(!path.exists());
            assert!(!temp(&format!("{name}.part")).exists());
            assert!(!temp(&format!("{name}.part.frames")).exists());
        }
    }

    #[test]
    fn an_animated_gif_has_its_frames_size_delays_and_one_palette() {
        let path = temp("three.gif");
        // A ramp moving right by one pixel a frame, over a still background.
        let (w, h) = (40u32, 8u32);
        let shot = |k: u32| {
            let mut f = frame([w, h], 30);
            for y in 0..h {
                for x in 0..20 {
                    let n = 4 * (y * w + x + k) as usize;
                    f.rgba[n..n + 3].copy_from_slice(&[(x * 12) as u8, (y * 30) as u8, 200]);
                }
            }
            f
        };
        let mut film = FilmWriter::create(&path, [w, h], 4, 12).unwrap();
        for k in 0..4 {
            film.add(&shot(k)).unwrap();
        }
        assert!(!path.exists(), "nothing is in place before the end");
        film.finish().unwrap();
        assert!(!temp("three.gif.part.frames").exists());
        let mut options = ::gif::DecodeOptions::new();
        options.set_color_output(::gif::ColorOutput::RGBA);
        let mut decoder = options.read_info(File::open(&path).unwrap()).unwrap();
        assert_eq!((decoder.width(), decoder.height()), (40, 8));
        assert_eq!(decoder.repeat(), ::gif::Repeat::Infinite);
        let mut delays = Vec::new();
        let mut areas = Vec::new();
        while let Some(f) = decoder.read_next_frame().unwrap() {
            assert!(f.palette.is_none(), "one palette for the film");
            delays.push(f.delay);
            areas.push(u32::from(f.width) * u32::from(f.height));
        }
        assert_eq!(delays, [8, 9, 8, 8]);
        // The first frame whole, then only the band the ramp moved over (21 columns).
        assert_eq!(areas, [w * h, 21 * h, 21 * h, 21 * h]);
        // The still background comes back as it was (the film has few colours: kept exactly).
        let whole = {
            let mut d = ::gif::DecodeOptions::new();
            d.set_color_output(::gif::ColorOutput::RGBA);
            let mut d = d.read_info(File::open(&path).unwrap()).unwrap();
            let f = d.read_next_frame().unwrap().unwrap();
            f.buffer.to_vec()
        };
        assert_eq!(whole, shot(0).rgba);
        for fps in [0, 51] {
            assert!(FilmWriter::create(&temp("fast.gif"), [4, 4], 2, fps).is_err());
        }
    }

    #[test]
    fn a_film_in_memory_is_the_film_its_file_holds() {
        let frames: Vec<Frame> = (0..3).map(|k| frame([8, 6], 40 * k)).collect();
        for (name, format) in [
            ("same.gif", FilmFormat::Gif),
            ("same.png", FilmFormat::Apng),
        ] {
            let path = temp(name);
            let mut file = FilmWriter::create(&path, [8, 6], 3, 10).unwrap();
            let mut memory = FilmWriter::in_memory(format, [8, 6], 3, 10).unwrap();
            for f in &frames {
                file.add(f).unwrap();
                memory.add(f).unwrap();
            }
            file.finish().unwrap();
            let bytes = memory.finish_in_memory().unwrap();
            assert_eq!(bytes, std::fs::read(&path).unwrap(), "{name}");
        }
        // Unfinished, it says so; and a folder of frames has no place in memory.
        let mut short = FilmWriter::in_memory(FilmFormat::Apng, [8, 6], 3, 10).unwrap();
        short.add(&frames[0]).unwrap();
        let e = format!("{:#}", short.finish_in_memory().unwrap_err());
        assert!(e.contains("1 of the film's 3 frames"), "{e}");
        assert!(FilmWriter::in_memory(FilmFormat::Frames, [8, 6], 3, 10).is_err());
        assert!(FilmWriter::in_memory(FilmFormat::Gif, [8, 6], 3, 60).is_err());
    }

    #[test]
    fn frames_go_to_a_new_folder_numbered() {
        let path = temp("frames");
        let mut film = FilmWriter::create(&path, [4, 2], 2, 10).unwrap();
        film.add(&frame([4, 2], 1)).unwrap();
        film.add(&frame([4, 2], 2)).unwrap();
        film.finish().unwrap();
        let mut names: Vec<String> = std::fs::read_dir(&path)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["frame-00001.png", "frame-00002.png"]);
        // A folder with something in it is not written over.
        let e = FilmWriter::create(&path, [4, 2], 2, 10)
            .unwrap_err()
            .to_string();
        assert!(e.contains("not an empty folder"), "{e}");
    }
}
