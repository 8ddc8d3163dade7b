//! The GPU engine: the CPU plans (which tiles an edit dirties, which segments matter for each
//! tile), the GPU evaluates the columns of exactly those tiles.

use rayon::prelude::*;
use wgpu::util::DeviceExt as _;

use crate::compaction::CompactionMode;
use crate::error::Error;
use crate::event::EventUid;
use crate::event::HorizonRule;
use crate::gpu::columns::{GpuColumns, imprint_needs, read_buffer};
use crate::gpu::layout::{
    EVAL_BURIAL, EVAL_COMPACT, EVAL_DISPLACED, EVAL_ELASTIC, EvalParams, GpuAthy, GpuImprint,
    GpuInterval, GpuJob, GpuSegment, GpuSource, IMPRINT_AREA, IMPRINT_CONSTANT, IMPRINT_RIVER,
    IMPRINT_SHIFT, IMPRINT_SURFACE, NO_LAYER, RULE_BOTH, RULE_DEPOSIT, RULE_ERODE, TileJob,
    column_slot, layer_key, to_gpu,
};
use crate::grid::{TILE_SIZE, TileId, TileSet};
use crate::imprint::{PreparedFault, Shape, SurfaceShape};
use crate::model::UpdateStats;
use crate::plan::{Plan, Stage};
use crate::scene::Scene;
use crate::section::SectionSurface;

/// Evaluates a scene's columns with compute shaders, tile by tile, incrementally.
///
/// Faults split the events into stages, as in the CPU [`crate::Model`]: the engine keeps, per
/// fault, every column just before it in GPU buffers of its own, and a stage starts from the
/// columns before its fault, displaced on the GPU.
#[derive(Debug)]
pub struct GpuEngine {
    device: wgpu::Device,
    queue: wgpu::Queue,
    plan: Plan,
    columns: GpuColumns,
    /// Per fault (in time order, by uid), the columns just before it.
    stages: Vec<(EventUid, GpuColumns)>,
    /// Per interval slot of `columns`, the deepest burial (irreversible compaction) and
    /// scratch space for compaction; present when the scene compacts.
    burial: Option<wgpu::Buffer>,
    /// Bound where a stage reads nothing (before the first fault) or writes no burial.
    empty_read: wgpu::Buffer,
    empty_write: wgpu::Buffer,
    pipeline: wgpu::ComputePipeline,
    highest: wgpu::ComputePipeline,
    counts: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    last: UpdateStats,
    last_dirty: TileSet,
    relaid: bool,
    /// The last evaluation made the last stage's buffers anew.
    grew: bool,
    /// An update failed part way: the buffers may hold a mix of two scenes, so the next
    /// update lays them out and evaluates everything.
    stale: bool,
}

impl GpuEngine {
    /// Creates the pipelines (inside a validation error scope, so an unsuitable device is an
    /// error here rather than later) and evaluates every tile of `scene`.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, scene: Scene) -> Result<Self, Error> {
        let plan = Plan::new(scene)?;
        let needed = 14;
        let offered = device.limits().max_storage_buffers_per_shader_stage;
        if offered < needed {
            return Err(Error::Gpu(format!(
                "the GPU engine binds {needed} storage buffers, the device allows {offered}"
            )));
        }
        let (layout, pipeline, highest, counts) =
            super::validated(device, "the evaluation pipelines", || {
                let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some("evaluate.wgsl"),
                    source: wgpu::ShaderSource::Wgsl(geosketch_shaders::EVALUATE.into()),
                });
                let storage = |binding: u32, read_only: bool| wgpu::BindGroupLayoutEntry {
                    binding,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                };
                let mut entries = vec![wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                }];
                entries.extend((1..=7).map(|b| storage(b, true)));
                entries.extend([storage(8, false), storage(9, false)]);
                entries.extend((10..=14).map(|b| storage(b, true)));
                entries.push(storage(15, false));
                let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some("evaluate"),
                    entries: &entries,
                });
                let pipeline_layout =
                    device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                        label: Some("evaluate"),
                        bind_group_layouts: &[Some(&layout)],
                        immediate_size: 0,
                    });
                let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some("evaluate"),
                    layout: Some(&pipeline_layout),
                    module: &module,
                    entry_point: Some("evaluate_tiles"),
                    compilation_options: Default::default(),
                    cache: None,
                });
                let highest = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some("highest top"),
                    layout: None,
                    module: &module,
                    entry_point: Some("highest_top"),
                    compilation_options: Default::default(),
                    cache: None,
                });
                let counts = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some("displaced counts"),
                    layout: None,
                    module: &module,
                    entry_point: Some("displaced_counts"),
                    compilation_options: Default::default(),
                    cache: None,
                });
                (layout, pipeline, highest, counts)
            })?;
        let empty = |label: &str, usage: wgpu::BufferUsages| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: 64,
                usage,
                mapped_at_creation: false,
            })
        };
        let grid = plan.scene.grid;
        let mut engine = Self {
            device: device.clone(),
            queue: queue.clone(),
            columns: GpuColumns::new(device, grid, &vec![0; grid.tile_count()])?,
            stages: Vec::new(),
            burial: None,
            empty_read: empty("nothing to read", wgpu::BufferUsages::STORAGE),
            empty_write: empty("nothing to write", wgpu::BufferUsages::STORAGE),
            last: UpdateStats {
                evaluated_tiles: 0,
                total_tiles: grid.tile_count(),
            },
            last_dirty: TileSet::all(&grid),
            plan,
            pipeline,
            highest,
            counts,
            layout,
            relaid: true,
            grew: false,
            stale: false,
        };
        engine.lay_out()?;
        let all = TileSet::all(&grid);
        engine.evaluate(&all, &[])?;
        Ok(engine)
    }

    /// Makes every buffer anew for the plan: the first stage's with room for what its
    /// imprints may add; those after a fault with no room yet, sized when the stage is
    /// evaluated (from what the fault displaces).
    fn lay_out(&mut self) -> Result<(), Error> {
        let grid = self.plan.scene.grid;
        let uids = self.plan.fault_uids();
        let first = imprint_needs(&self.plan, 0..self.first_fault());
        let none = vec![0; grid.tile_count()];
        let mut buffers = (0..=uids.len())
            .map(|k| GpuColumns::new(&self.device, grid, if k == 0 { &first } else { &none }))
            .collect::<Result<Vec<_>, Error>>()?;
        let columns = buffers
            .pop()
            .ok_or_else(|| Error::Gpu("no buffers".into()))?;
        self.burial = self.burial_for(&columns);
        self.stages = uids.into_iter().zip(buffers).collect();
        self.columns = columns;
        Ok(())
    }

    /// The burial buffer for `columns`, when the scene compacts.
    fn burial_for(&self, columns: &GpuColumns) -> Option<wgpu::Buffer> {
        self.plan.compaction.as_ref().map(|_| {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("burial"),
                size: columns.slot_count().max(1) * 4,
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            })
        })
    }

    /// The index of the first fault event (the event count when there is none).
    fn first_fault(&self) -> usize {
        self.plan.stages()[0].events.end
    }

    /// True when the first stage's buffers have less room than its imprints may need, or
    /// compaction was turned on or off (the stages after a fault are sized as they are
    /// evaluated).
    fn outgrown(&self) -> bool {
        let needs = imprint_needs(&self.plan, 0..self.first_fault());
        let first = self.stages.first().map_or(&self.columns, |(_, c)| c);
        first.outgrown(&needs, &TileSet::all(&self.plan.scene.grid))
            || self.plan.compaction.is_some() != self.burial.is_some()
    }

    /// The scene the engine evaluates.
    pub fn scene(&self) -> &Scene {
        &self.plan.scene
    }

    /// The evaluated columns.
    pub fn columns(&self) -> &GpuColumns {
        &self.columns
    }

    /// What the last evaluation dispatched: `evaluated_tiles` counts the tiles sent to the GPU
    /// (in the last stage; earlier stages evaluate a subset of them).
    pub fn last_update(&self) -> UpdateStats {
        self.last
    }

    /// The tiles the last evaluation dispatched in its last stage.
    pub fn last_dirty(&self) -> &TileSet {
        &self.last_dirty
    }

    /// True when the last update made the column buffers anew (so that bind groups holding
    /// them must be made again).
    pub fn buffers_replaced(&self) -> bool {
        self.relaid
    }

    /// Replaces the scene by an edited one and evaluates only the dirty tiles on the GPU (all
    /// of them when the grid or the faults changed or a tile outgrew its room). On error the
    /// engine keeps its scene.
    pub fn update(&mut self, scene: Scene) -> Result<UpdateStats, Error> {
        let previous = self.plan.clone();
        let change = self.plan.update(scene)?;
        let same_faults = self
            .stages
            .iter()
            .map(|(u, _)| *u)
            .eq(self.plan.fault_uids());
        let relayout = self.stale || change.regrid || !same_faults || self.outgrown();
        let result = if relayout {
            self.lay_out()
                .and_then(|()| self.evaluate(&TileSet::all(&self.plan.scene.grid), &[]))
        } else {
            self.evaluate(&change.dirty, &change.moved_faults)
        };
        if let Err(e) = result {
            self.plan = previous;
            self.stale = true;
            return Err(e);
        }
        self.stale = false;
        self.relaid = relayout || self.grew;
        Ok(self.last)
    }

    /// Waits until the GPU has finished the last evaluation (for timing).
    pub fn wait(&self) -> Result<(), Error> {
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: None,
                timeout: Some(std::time::Duration::from_secs(120)),
            })
            .map(|_| ())
            .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))
    }

    /// Reads every column back, row-major from the south-west corner.
    pub fn read_columns(&self) -> Result<Vec<Vec<GpuInterval>>, Error> {
        self.columns.read(&self.device, &self.queue)
    }

    /// The device-side counts of the last evaluation, read back (for tests).
    pub fn read_counts(&self) -> Result<Vec<u32>, Error> {
        read_buffer(&self.device, &self.queue, self.columns.counts())
    }

    /// Evaluates `dirty` stage by stage; the tiles a fault's output depends on join the dirty
    /// set as in [`crate::Model`], so both evaluate the same tiles.
    fn evaluate(
        &mut self,
        dirty: &TileSet,
        moved_faults: &[(EventUid, [f64; 2])],
    ) -> Result<(), Error> {
        let grid = self.plan.scene.grid;
        let scene = SceneImprints::new(&self.plan)?;
        let shared = self.upload(&scene);
        let mut dirty = dirty.clone();
        self.grew = false;
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("evaluate"),
            });
        for stage in self.plan.stages() {
            self.grow_dirty(&stage, &mut dirty, moved_faults, &mut encoder)?;
            let mut tiles: Vec<TileId> = dirty.iter().collect();
            let displaced = if stage.after_fault.is_some() && !tiles.is_empty() {
                // What the stage before holds decides the room the fault needs.
                self.submit(&mut encoder);
                self.make_room(&stage, &mut tiles, &mut dirty)?
            } else {
                Vec::new()
            };
            let jobs = self.tile_jobs(&scene, &stage, &tiles);
            if jobs.tiles.is_empty() {
                continue;
            }
            self.dispatch(&mut encoder, &stage, &shared, &jobs, &displaced);
        }
        self.queue.submit([encoder.finish()]);
        self.last = UpdateStats {
            evaluated_tiles: dirty.count(),
            total_tiles: grid.tile_count(),
        };
        self.last_dirty = dirty;
        Ok(())
    }

    /// Submits the work recorded so far and starts a new encoder.
    fn submit(&self, encoder: &mut wgpu::CommandEncoder) {
        let done = std::mem::replace(
            encoder,
            self.device.create_command_encoder(&Default::default()),
        );
        self.queue.submit([done.finish()]);
    }

    /// Grows `dirty` by what the fault that starts `stage` carries (see
    /// [`Stage::grow_dirty`]); a moved slip needs the highest top before the fault, read back
    /// once the work so far is done.
    fn grow_dirty(
        &self,
        stage: &Stage,
        dirty: &mut TileSet,
        moved_faults: &[(EventUid, [f64; 2])],
        encoder: &mut wgpu::CommandEncoder,
    ) -> Result<(), Error> {
        let (Some(k), Some(s)) = (stage.after_fault, stage.before()) else {
            return Ok(());
        };
        let fault = self
            .plan
            .fault(k)
            .ok_or_else(|| Error::Gpu("a fault stage lost its fault".into()))?;
        let grid = self.plan.scene.grid;
        let highest = || {
            self.submit(encoder);
            self.highest_top(&self.stages[s].1)
        };
        Stage::grow_dirty(&grid, fault, self.stages[s].0, dirty, moved_faults, highest)
    }

    /// For a stage after a fault: where each column of `tiles` takes its hanging wall from
    /// (32 x 32 per tile), with room made for what the fault gives it. With too little room
    /// the stage's buffers are made anew and every tile is evaluated from here on (`tiles`
    /// and `dirty` become all tiles).
    fn make_room(
        &mut self,
        stage: &Stage,
        tiles: &mut Vec<TileId>,
        dirty: &mut TileSet,
    ) -> Result<Vec<GpuSource>, Error> {
        let (Some(k), Some(s)) = (stage.after_fault, stage.before()) else {
            return Ok(Vec::new());
        };
        let grid = self.plan.scene.grid;
        let fault = self
            .plan
            .fault(k)
            .ok_or_else(|| Error::Gpu("a fault stage lost its fault".into()))?;
        let pre = &self.stages[s].1;
        let adds = imprint_needs(&self.plan, stage.events.clone());
        let target = self.target(stage);
        let mut displaced = fault_sources(fault, &grid, tiles);
        let mut most = self.displaced_counts(pre, tiles, &displaced)?;
        let fits = tiles
            .iter()
            .zip(&most)
            .all(|(t, m)| m + adds[t.0 as usize] <= target.capacity(*t));
        if fits {
            return Ok(displaced);
        }
        if tiles.len() < grid.tile_count() {
            *tiles = TileSet::all(&grid).iter().collect();
            displaced = fault_sources(fault, &grid, tiles);
            most = self.displaced_counts(pre, tiles, &displaced)?;
        }
        let needs: Vec<u32> = most.iter().zip(&adds).map(|(m, a)| m + a).collect();
        let columns = GpuColumns::new(&self.device, grid, &needs)?;
        if stage.last {
            self.burial = self.burial_for(&columns);
            self.columns = columns;
            self.grew = true;
        } else {
            self.stages[stage.index].1 = columns;
        }
        *dirty = TileSet::all(&grid);
        Ok(displaced)
    }

    /// The columns a stage writes: the engine's own for the last, a stored stage otherwise.
    fn target(&self, stage: &Stage) -> &GpuColumns {
        if stage.last {
            &self.columns
        } else {
            &self.stages[stage.index].1
        }
    }

    /// The jobs of each of `tiles` over the stage's events, with what the CPU prepares for
    /// each (the segments culled for the tile, a surface's values at its columns), tiles in
    /// parallel.
    fn tile_jobs(&self, scene: &SceneImprints, stage: &Stage, tiles: &[TileId]) -> StageJobs {
        let target = self.target(stage);
        let per_tile: Vec<StageJobs> = tiles
            .par_iter()
            .map(|&tile| self.jobs_of_tile(scene, stage, tile, target.capacity(tile)))
            .collect();
        let mut out = StageJobs::default();
        for mut t in per_tile {
            let (first_job, first_word) = (out.jobs.len() as u32, out.candidates.len() as u32);
            for job in &mut t.jobs {
                job.first += first_word;
            }
            for tile in &mut t.tiles {
                tile.first_job += first_job;
            }
            out.tiles.append(&mut t.tiles);
            out.jobs.append(&mut t.jobs);
            out.candidates.append(&mut t.candidates);
        }
        out
    }

    /// One tile's jobs (see [`GpuEngine::tile_jobs`]), numbered from zero.
    fn jobs_of_tile(
        &self,
        scene: &SceneImprints,
        stage: &Stage,
        tile: TileId,
        capacity: u32,
    ) -> StageJobs {
        let grid = self.plan.scene.grid;
        let rect = grid.tile_rect(tile);
        let mut out = StageJobs::default();
        let mut scratch = Vec::new();
        for (index, &(event, k)) in scene.sources.iter().enumerate() {
            let imprint = &self.plan.prepared[event].imprints[k];
            if !stage.events.contains(&event) || !imprint.tiles.contains(tile) {
                continue;
            }
            let first = out.candidates.len() as u32;
            match &imprint.shape {
                Shape::Surface(SurfaceShape { surface, .. }) | Shape::Shift(surface) => {
                    surface_words(&grid, tile, surface, &mut out.candidates);
                }
                Shape::Constant(_) => {}
                Shape::River(_) | Shape::Area(_) => {
                    scratch.clear();
                    imprint.tile_candidates(&rect, &mut scratch);
                    if scratch.is_empty() {
                        continue;
                    }
                    out.candidates.extend(scratch.iter().map(|&k| k as u32));
                }
            }
            out.jobs.push(GpuJob {
                imprint: index as u32,
                first,
                count: out.candidates.len() as u32 - first,
                _pad: 0,
            });
        }
        out.tiles.push(TileJob {
            tile: tile.0,
            first_job: 0,
            job_count: out.jobs.len() as u32,
            capacity,
        });
        out
    }

    /// The stage's uniform: what the shader does to its columns (displace them, compact them
    /// at the end of the last stage).
    fn eval_params(&self, stage: &Stage, athy_count: usize) -> EvalParams {
        let grid = self.plan.scene.grid;
        let mut flags = if stage.after_fault.is_some() {
            EVAL_DISPLACED
        } else {
            0
        };
        let mut strength = 0.0;
        if stage.last
            && let Some((setting, _)) = &self.plan.compaction
        {
            strength = to_gpu(setting.strength);
            flags |= EVAL_COMPACT
                | match setting.mode {
                    CompactionMode::Irreversible => EVAL_BURIAL,
                    CompactionMode::Elastic => EVAL_ELASTIC,
                };
        }
        let [dx, dy] = grid.cell_size_m();
        EvalParams {
            columns: grid.columns,
            tiles_x: grid.tiles()[0],
            flags,
            cell: [to_gpu(dx), to_gpu(dy)],
            strength,
            athy_count: athy_count as u32,
        }
    }

    /// The scene's imprints, segments, edges and compaction laws in GPU buffers.
    fn upload(&self, scene: &SceneImprints) -> SharedBuffers {
        let storage = wgpu::BufferUsages::STORAGE;
        SharedBuffers {
            imprints: self.buffer("imprints", bytemuck::cast_slice(&scene.imprints), storage),
            segments: self.buffer("segments", bytemuck::cast_slice(&scene.segments), storage),
            edges: self.buffer("edges", bytemuck::cast_slice(&scene.edges), storage),
            athy: self.buffer("athy", bytemuck::cast_slice(&scene.athy), storage),
            athy_count: scene.athy.len(),
        }
    }

    /// Records the stage's dispatch: its buffers bound, 16 workgroups of 8 x 8 columns per
    /// tile.
    fn dispatch(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        stage: &Stage,
        shared: &SharedBuffers,
        jobs: &StageJobs,
        displaced: &[GpuSource],
    ) {
        let storage = wgpu::BufferUsages::STORAGE;
        let params = self.eval_params(stage, shared.athy_count);
        let uniform = self.buffer(
            "evaluate params",
            bytemuck::bytes_of(&params),
            wgpu::BufferUsages::UNIFORM,
        );
        let b_tiles = self.buffer("tile jobs", bytemuck::cast_slice(&jobs.tiles), storage);
        let b_jobs = self.buffer("jobs", bytemuck::cast_slice(&jobs.jobs), storage);
        let b_candidates = self.buffer(
            "candidates",
            bytemuck::cast_slice(&jobs.candidates),
            storage,
        );
        let b_sources = self.buffer("fault sources", bytemuck::cast_slice(displaced), storage);
        let target = self.target(stage);
        let pre = stage.before().map(|s| &self.stages[s].1);
        let burial = match (&self.burial, stage.last) {
            (Some(b), true) => b,
            _ => &self.empty_write,
        };
        let buffers = [
            &uniform,
            &shared.imprints,
            &shared.segments,
            &shared.edges,
            &b_tiles,
            &b_jobs,
            &b_candidates,
            target.starts(),
            target.counts(),
            target.intervals(),
            pre.map_or(&self.empty_read, |p| p.starts()),
            pre.map_or(&self.empty_read, |p| p.counts()),
            pre.map_or(&self.empty_read, |p| p.intervals()),
            &b_sources,
            &shared.athy,
            burial,
        ];
        let entries = super::buffer_entries(&buffers);
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("evaluate"),
            layout: &self.layout,
            entries: &entries,
        });
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("evaluate"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        // 16 workgroups of 8 x 8 columns cover a 32 x 32 tile.
        pass.dispatch_workgroups(16, jobs.tiles.len() as u32, 1);
    }

    /// Per tile of `tiles`, the most intervals the fault gives a column (from the columns
    /// before it, `pre`, and the columns' sources), computed on the GPU and read back.
    fn displaced_counts(
        &self,
        pre: &GpuColumns,
        tiles: &[TileId],
        sources: &[GpuSource],
    ) -> Result<Vec<u32>, Error> {
        let jobs: Vec<TileJob> = tiles
            .iter()
            .map(|t| TileJob {
                tile: t.0,
                first_job: 0,
                job_count: 0,
                capacity: 0,
            })
            .collect();
        let storage = wgpu::BufferUsages::STORAGE;
        let jobs = self.buffer("displaced tiles", bytemuck::cast_slice(&jobs), storage);
        let sources = self.buffer("displaced sources", bytemuck::cast_slice(sources), storage);
        self.reduce(
            &self.counts,
            pre.grid(),
            &[
                (4, &jobs),
                (10, pre.starts()),
                (11, pre.counts()),
                (12, pre.intervals()),
                (13, &sources),
            ],
            (17, tiles.len()),
            [16, tiles.len() as u32],
        )
    }

    /// The highest column top in `columns`, computed on the GPU and read back.
    fn highest_top(&self, columns: &GpuColumns) -> Result<f32, Error> {
        let grid = columns.grid();
        let bits = self.reduce(
            &self.highest,
            grid,
            &[
                (7, columns.starts()),
                (8, columns.counts()),
                (9, columns.intervals()),
            ],
            (16, 1),
            [grid.column_count().div_ceil(64) as u32, 1],
        )?;
        Ok(f32::from_bits(bits.first().copied().unwrap_or(0)))
    }

    /// A buffer holding `bytes` (64 zero bytes when there are none: bindings may not be
    /// empty).
    fn buffer(&self, label: &str, bytes: &[u8], usage: wgpu::BufferUsages) -> wgpu::Buffer {
        let contents: &[u8] = if bytes.is_empty() { &[0; 64] } else { bytes };
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
    }

    /// Runs one of the small passes that answer the CPU (its uniform at binding 0 says only
    /// the grid), with `inputs` bound and `words` zeroed `u32` at binding `result`, and reads
    /// those back.
    fn reduce(
        &self,
        pipeline: &wgpu::ComputePipeline,
        grid: &crate::grid::Grid,
        inputs: &[(u32, &wgpu::Buffer)],
        (result, words): (u32, usize),
        workgroups: [u32; 2],
    ) -> Result<Vec<u32>, Error> {
        let params = EvalParams {
            columns: grid.columns,
            tiles_x: grid.tiles()[0],
            flags: 0,
            cell: [0.0; 2],
            strength: 0.0,
            athy_count: 0,
        };
        let uniform = self.buffer(
            "params",
            bytemuck::bytes_of(&params),
            wgpu::BufferUsages::UNIFORM,
        );
        let out = self.buffer(
            "read back",
            &vec![0u8; words.max(1) * 4],
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        );
        let entries: Vec<wgpu::BindGroupEntry<'_>> = [(0, &uniform)]
            .into_iter()
            .chain(inputs.iter().copied())
            .chain([(result, &out)])
            .map(|(binding, b)| wgpu::BindGroupEntry {
                binding,
                resource: b.as_entire_binding(),
            })
            .collect();
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &pipeline.get_bind_group_layout(0),
            entries: &entries,
        });
        let mut encoder = self.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.dispatch_workgroups(workgroups[0], workgroups[1], 1);
        }
        self.queue.submit([encoder.finish()]);
        let mut words_read: Vec<u32> = read_buffer(&self.device, &self.queue, &out)?;
        words_read.truncate(words);
        Ok(words_read)
    }
}

/// Every imprint of the scene in time order, flattened for the GPU, with how each layer
/// compacts.
struct SceneImprints {
    imprints: Vec<GpuImprint>,
    segments: Vec<GpuSegment>,
    edges: Vec<[f32; 4]>,
    /// Per imprint: its event's index and its index among the event's imprints.
    sources: Vec<(usize, usize)>,
    /// Sorted by key, for the shader's binary search.
    athy: Vec<GpuAthy>,
}

impl SceneImprints {
    fn new(plan: &Plan) -> Result<SceneImprints, Error> {
        let mut out = SceneImprints {
            imprints: Vec::new(),
            segments: Vec::new(),
            edges: Vec::new(),
            sources: Vec::new(),
            athy: Vec::new(),
        };
        for (index, event) in plan.prepared.iter().enumerate() {
            for (k, imprint) in event.imprints.iter().enumerate() {
                let key = match imprint.layer {
                    Some(l) => layer_key(l.id, l.water).ok_or_else(|| too_large(l.id.event))?,
                    None => NO_LAYER,
                };
                let gpu = out.flatten(&imprint.shape, key);
                out.sources.push((index, k));
                out.imprints.push(gpu);
            }
        }
        if let Some((_, layers)) = &plan.compaction {
            for (id, a) in layers {
                out.athy.push(GpuAthy {
                    key: layer_key(*id, false).ok_or_else(|| too_large(id.event))?,
                    phi0: to_gpu(a.phi0),
                    c: to_gpu(a.c_per_m),
                    _pad: 0,
                });
            }
            out.athy.sort_by_key(|a| a.key);
        }
        Ok(out)
    }

    /// One imprint for the GPU, its river segments or area edges appended.
    fn flatten(&mut self, shape: &Shape, key: u32) -> GpuImprint {
        let imprint = |kind: u32, value: f64, radius: f64, first: usize, count: usize| GpuImprint {
            kind,
            key,
            value: to_gpu(value),
            radius: to_gpu(radius),
            first: first as u32,
            count: count as u32,
            rule: 0,
            _pad: 0,
        };
        match shape {
            Shape::Constant(v) => imprint(IMPRINT_CONSTANT, *v, 0.0, 0, 0),
            // The surface's values come with each job.
            Shape::Surface(s) => GpuImprint {
                rule: match s.rule {
                    HorizonRule::Deposit => RULE_DEPOSIT,
                    HorizonRule::Erode => RULE_ERODE,
                    HorizonRule::Both => RULE_BOTH,
                },
                ..imprint(IMPRINT_SURFACE, 0.0, 0.0, 0, 0)
            },
            Shape::Shift(_) => imprint(IMPRINT_SHIFT, 0.0, 0.0, 0, 0),
            Shape::River(river) => {
                let first = self.segments.len();
                self.segments
                    .extend(river.segments.iter().map(|s| GpuSegment {
                        a: [to_gpu(s.a[0]), to_gpu(s.a[1])],
                        b: [to_gpu(s.b[0]), to_gpu(s.b[1])],
                        depth: [to_gpu(s.depth_a), to_gpu(s.depth_b)],
                        path: s.path,
                        _pad: 0,
                    }));
                imprint(
                    IMPRINT_RIVER,
                    0.0,
                    river.half_width,
                    first,
                    river.segments.len(),
                )
            }
            Shape::Area(area) => {
                let first = self.edges.len();
                self.edges.extend(
                    area.edges
                        .iter()
                        .map(|(a, b)| [to_gpu(a[0]), to_gpu(a[1]), to_gpu(b[0]), to_gpu(b[1])]),
                );
                imprint(
                    IMPRINT_AREA,
                    area.alpha,
                    area.d_max,
                    first,
                    area.edges.len(),
                )
            }
        }
    }
}

/// The scene's buffers every stage binds.
struct SharedBuffers {
    imprints: wgpu::Buffer,
    segments: wgpu::Buffer,
    edges: wgpu::Buffer,
    athy: wgpu::Buffer,
    athy_count: usize,
}

/// A stage's work: per tile its jobs, per job an imprint and its culled candidates.
#[derive(Default)]
struct StageJobs {
    tiles: Vec<TileJob>,
    jobs: Vec<GpuJob>,
    candidates: Vec<u32>,
}

/// Where each column of `tiles` takes its hanging wall from, 32 x 32 per tile in order.
fn fault_sources(f: &PreparedFault, grid: &crate::grid::Grid, tiles: &[TileId]) -> Vec<GpuSource> {
    let per_tile = (TILE_SIZE * TILE_SIZE) as usize;
    let mut out = vec![<GpuSource as bytemuck::Zeroable>::zeroed(); tiles.len() * per_tile];
    out.par_chunks_mut(per_tile)
        .zip(tiles)
        .for_each(|(out, &tile)| {
            let cols = grid.tile_columns(tile);
            for j in cols.j0..cols.j1 {
                for i in cols.i0..cols.i1 {
                    let ([qi, qj], f_p, f_q) =
                        crate::fault::source(grid, &f.surface, &f.field, i, j);
                    out[((j - cols.j0) * TILE_SIZE + (i - cols.i0)) as usize] = GpuSource {
                        source: column_slot(grid, qi, qj),
                        f_p: to_gpu(f_p),
                        f_q: to_gpu(f_q),
                        _pad: 0,
                    };
                }
            }
        });
    out
}

/// A surface's values at the columns of `tile` (a height, or a fold's displacement), as the
/// `f32` bits of a 32 x 32 block, appended to `out`; slots outside the grid hold zero.
fn surface_words(
    grid: &crate::grid::Grid,
    tile: TileId,
    surface: &SectionSurface,
    out: &mut Vec<u32>,
) {
    let first = out.len();
    out.resize(first + (TILE_SIZE * TILE_SIZE) as usize, 0);
    let cols = grid.tile_columns(tile);
    let centers = grid.centers();
    for j in cols.j0..cols.j1 {
        for i in cols.i0..cols.i1 {
            let v = to_gpu(surface.height_at(centers.at(i, j)));
            out[first + ((j - cols.j0) * TILE_SIZE + (i - cols.i0)) as usize] = v.to_bits();
        }
    }
}

fn too_large(uid: EventUid) -> Error {
    Error::Gpu(format!("event uid {} is too large for the GPU", uid.0))
}
