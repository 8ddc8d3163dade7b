//! Which engine evaluates the columns: the GPU engine where it can run, else the CPU
//! reference, whose columns are then uploaded for the renderer. The fallback is announced
//! once per process.

use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use geosketch_core::gpu::{GpuColumns, GpuEngine};
use geosketch_core::{Model, Scene, UpdateStats};
use geosketch_platform::Gpu;

/// Which engine to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EngineChoice {
    /// The GPU engine, or the CPU when it cannot run.
    Auto,
    /// The GPU engine only.
    Gpu,
    /// The CPU reference.
    Cpu,
}

impl EngineChoice {
    /// The choice with this name (`auto`, `gpu`, `cpu`).
    pub fn from_name(name: &str) -> Option<EngineChoice> {
        match name {
            "auto" => Some(EngineChoice::Auto),
            "gpu" => Some(EngineChoice::Gpu),
            "cpu" => Some(EngineChoice::Cpu),
            _ => None,
        }
    }
}

/// The scene without its compaction, when compaction changes it: the sketched thicknesses,
/// which the rock patterns are drawn in (see [`crate::render::Renderer::prepare_compacted`]).
pub fn sketched_scene(scene: &Scene) -> Option<Scene> {
    scene.compaction.filter(|c| c.strength > 0.0).map(|_| {
        let mut sketched = scene.clone();
        sketched.compaction = None;
        sketched
    })
}

/// An evaluated scene whose columns are in GPU buffers.
#[derive(Debug)]
pub enum Engine {
    /// Evaluated by compute shaders.
    Gpu(Box<GpuEngine>),
    /// Evaluated on the CPU and uploaded.
    Cpu {
        /// The CPU model.
        model: Box<Model>,
        /// Its columns on the GPU.
        columns: GpuColumns,
    },
}

static FALLBACK_ANNOUNCED: AtomicBool = AtomicBool::new(false);

fn announce_fallback(reason: &str) {
    if !FALLBACK_ANNOUNCED.swap(true, Ordering::Relaxed) {
        eprintln!("note: evaluating on the CPU ({reason})");
    }
}

impl Engine {
    /// Evaluates `scene` with the chosen engine.
    pub fn new(gpu: &Gpu, scene: Scene, choice: EngineChoice) -> anyhow::Result<Engine> {
        if choice != EngineChoice::Cpu {
            match GpuEngine::new(&gpu.device, &gpu.queue, scene.clone()) {
                Ok(engine) => return Ok(Engine::Gpu(Box::new(engine))),
                Err(geosketch_core::Error::Gpu(reason)) if choice == EngineChoice::Auto => {
                    announce_fallback(&format!("the GPU engine cannot run: {reason}"));
                }
                Err(e) => return Err(e.into()),
            }
        }
        let mut model = Model::new(scene)?;
        // Live previews redraw the last event: only it is evaluated again.
        model.keep_tail(true);
        let columns = GpuColumns::from_model(&gpu.device, &gpu.queue, &model)
            .context("uploading the columns")?;
        Ok(Engine::Cpu {
            model: Box::new(model),
            columns,
        })
    }

    /// The evaluated columns.
    pub fn columns(&self) -> &GpuColumns {
        match self {
            Engine::Gpu(e) => e.columns(),
            Engine::Cpu { columns, .. } => columns,
        }
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        match self {
            Engine::Gpu(e) => e.scene(),
            Engine::Cpu { model, .. } => model.scene(),
        }
    }

    /// `gpu` or `cpu`.
    pub fn name(&self) -> &'static str {
        match self {
            Engine::Gpu(_) => "gpu",
            Engine::Cpu { .. } => "cpu",
        }
    }

    /// Takes an edited scene and re-evaluates the dirty tiles. Returns the statistics and
    /// whether the column buffers were made anew.
    pub fn update(&mut self, gpu: &Gpu, scene: Scene) -> anyhow::Result<(UpdateStats, bool)> {
        match self {
            Engine::Gpu(e) => match e.update(scene.clone()) {
                Ok(stats) => Ok((stats, e.buffers_replaced())),
                // What the GPU cannot hold (a buffer beyond its limits) goes to the CPU.
                Err(geosketch_core::Error::Gpu(reason)) => {
                    announce_fallback(&format!("the GPU engine cannot run: {reason}"));
                    *self = Engine::new(gpu, scene, EngineChoice::Cpu)?;
                    let stats = match self {
                        Engine::Cpu { model, .. } => model.last_update(),
                        Engine::Gpu(e) => e.last_update(),
                    };
                    Ok((stats, true))
                }
                Err(e) => Err(e.into()),
            },
            Engine::Cpu { model, columns } => {
                let old_grid = *model.grid();
                let stats = model.update(scene)?;
                let dirty = if *model.grid() == old_grid {
                    model.last_dirty().clone()
                } else {
                    geosketch_core::grid::TileSet::all(model.grid())
                };
                let replaced = columns.update_from_model(&gpu.device, &gpu.queue, model, &dirty)?;
                Ok((stats, replaced))
            }
        }
    }
}
