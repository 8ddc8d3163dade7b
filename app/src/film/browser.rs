//! Films in the browser, which has no threads to give a film and cannot wait for the GPU: the
//! film is made a frame at a time on the page's thread, between the frames of the page
//! ([`FilmExport::step`], called as the UI takes its frames). Each frame is evaluated by the
//! CPU engine (only the tiles the story changed), drawn by the GPU, and written to a film in
//! memory once the browser has copied it back; the last frame offers the film as a download.
//! Cancelled, the film goes with its memory and nothing is offered.

use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::Context as _;
use geosketch_platform::Gpu;

use super::{FilmFormat, FilmOrder, FilmProgress, FilmWriter, Stopped, Tale, dressed, shot};
use crate::render::canvas::TextPainter;
use crate::render::{Reading, RenderSettings, Renderer, Traversal};
use crate::worker::Engines;

/// A film being made between the page's frames (the browser's *Export film*).
pub struct FilmExport {
    path: PathBuf,
    progress: FilmProgress,
    started: web_time::Instant,
    stop: Cell<bool>,
    /// The film's state until it ends.
    run: Option<Run>,
    notify: Box<dyn Fn() + Send>,
}

/// What a film being made holds.
struct Run {
    gpu: Arc<Gpu>,
    renderer: Renderer,
    engines: Engines,
    order: FilmOrder,
    /// How each frame is seen before its story moves it.
    settings: RenderSettings,
    times: Vec<f64>,
    film: FilmWriter,
    painter: Option<TextPainter>,
    /// The frame on its way back from the GPU, and its caption.
    reading: Option<(Reading, Option<String>)>,
    /// The next frame to draw.
    next: usize,
}

impl std::fmt::Debug for FilmExport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FilmExport")
            .field("path", &self.path)
            .field("progress", &self.progress)
            .finish_non_exhaustive()
    }
}

impl FilmExport {
    /// Starts the film `order` on `gpu` (an animated GIF or PNG, offered as a download named
    /// after its path); `notify` asks the page for another frame. The timing is checked here.
    pub fn start(
        gpu: Arc<Gpu>,
        order: FilmOrder,
        notify: Box<dyn Fn() + Send>,
    ) -> anyhow::Result<FilmExport> {
        let format = FilmFormat::of_path(&order.path)?;
        let times = Tale::nth(&order.scene, order.story)?.times(&order.scene, &order.timing)?;
        let film =
            FilmWriter::in_memory(format, order.frame_size(), times.len(), order.timing.fps)?;
        let renderer = Renderer::new(&gpu.device, &gpu.queue)?;
        let mut settings = order.settings.clone();
        // A preset framing needs the model's height read back, which the page cannot wait
        // for: the film is seen from the view's camera.
        settings.frame = None;
        notify();
        Ok(FilmExport {
            path: order.path.clone(),
            progress: FilmProgress {
                total: times.len(),
                ..FilmProgress::default()
            },
            started: web_time::Instant::now(),
            stop: Cell::new(false),
            run: Some(Run {
                gpu,
                renderer,
                engines: Engines::default(),
                order,
                settings,
                times,
                film,
                painter: None,
                reading: None,
                next: 0,
            }),
            notify,
        })
    }

    /// Takes the film a step on: a frame that came back is written, the next is drawn, and
    /// after the last the film is offered. Asks the page to look again while it is not done.
    pub fn step(&mut self) {
        let Some(mut run) = self.run.take() else {
            return;
        };
        let outcome = if self.stop.get() {
            Some(Err(Stopped.into()))
        } else {
            run.step(&mut self.progress.done).transpose()
        };
        self.progress.elapsed_s = self.started.elapsed().as_secs_f64();
        match outcome {
            None => {
                self.run = Some(run);
                (self.notify)();
            }
            Some(result) => {
                let result = result.and_then(|()| run.offer(&self.path));
                self.progress.result = Some(result.map_err(|e| format!("{e:#}")));
            }
        }
    }

    /// Where the film goes: the name of its download.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// How far it is.
    pub fn progress(&self) -> FilmProgress {
        self.progress.clone()
    }

    /// Asks the film to stop before the next frame; its memory goes with it.
    pub fn cancel(&self) {
        self.stop.set(true);
    }

    /// Ends the film: stopped unless it had ended.
    pub fn join(mut self) -> FilmProgress {
        if self.run.take().is_some() {
            self.progress.result = Some(Err(Stopped.to_string()));
        }
        self.progress()
    }
}

impl Run {
    /// One step; `Some` once every frame is written (or when one failed).
    fn step(&mut self, done: &mut usize) -> anyhow::Result<Option<()>> {
        if let Some((reading, caption)) = self.reading.take_if(|(r, _)| r.ready()) {
            let frame = reading.finish()?;
            let frame = dressed(
                frame,
                caption.as_deref(),
                self.order.legend.as_ref(),
                &mut self.painter,
            );
            self.film.add(&frame)?;
            *done += 1;
        }
        if self.reading.is_some() {
            return Ok(None);
        }
        let Some(&t) = self.times.get(self.next) else {
            return Ok(Some(()));
        };
        let tale = Tale::nth(&self.order.scene, self.order.story)?;
        let (job, caption) = shot(&self.order.scene, tale, &self.settings, self.next, t);
        let drawing = self
            .engines
            .prepare(&self.gpu, &self.renderer, &job, u32::MAX)
            .with_context(|| format!("drawing frame {}", self.next + 1))?;
        self.renderer.draw(&drawing, Traversal::MaxMip);
        self.reading = Some((self.renderer.start_read(&drawing), caption));
        self.next += 1;
        Ok(None)
    }

    /// Offers the finished film as a download named after `path`.
    fn offer(self, path: &Path) -> anyhow::Result<()> {
        let bytes = self.film.finish_in_memory()?;
        let name = path
            .file_name()
            .map_or("film.gif".into(), |n| n.to_string_lossy().into_owned());
        let kind = match FilmFormat::of_path(path)? {
            FilmFormat::Gif => "image/gif",
            _ => "image/apng",
        };
        crate::web::offer(&name, &bytes, kind)
            .map_err(|e| anyhow::anyhow!("the browser took no download: {e:?}"))
    }
}
