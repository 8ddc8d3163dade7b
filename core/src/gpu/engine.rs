//! The GPU engine: the CPU plans (which tiles an edit dirties, which segments matter for each
//! tile), the GPU evaluates the columns of exactly those tiles.

use wgpu::util::DeviceExt as _;

use crate::error::Error;
use crate::gpu::columns::{GpuColumns, read_buffer, tile_needs};
use crate::gpu::layout::{
    EvalParams, GpuImprint, GpuInterval, GpuSegment, Job, NO_LAYER, TileJob, layer_key, to_gpu,
};
use crate::grid::{TileId, TileSet};
use crate::imprint::Shape;
use crate::model::{Plan, UpdateStats};
use crate::scene::Scene;

/// Evaluates a scene's columns with compute shaders, tile by tile, incrementally.
#[derive(Debug)]
pub struct GpuEngine {
    device: wgpu::Device,
    queue: wgpu::Queue,
    plan: Plan,
    columns: GpuColumns,
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    last: UpdateStats,
    relaid: bool,
}

/// The GPU engine does not evaluate faults or compaction yet: such scenes are an error
/// ([`Error::Gpu`]), and the caller evaluates them on the CPU.
fn unsupported(scene: &Scene) -> Result<(), Error> {
    let faults = scene
        .events
        .iter()
        .any(|e| matches!(e.kind, crate::event::EventKind::Fault(_)));
    let compaction = scene.compaction.is_some_and(|c| c.strength > 0.0);
    if faults || compaction {
        return Err(Error::Gpu(format!(
            "the GPU engine does not evaluate {} yet",
            match (faults, compaction) {
                (true, true) => "faults and compaction",
                (true, false) => "faults",
                _ => "compaction",
            }
        )));
    }
    Ok(())
}

impl GpuEngine {
    /// Creates the pipeline (inside a validation error scope, so an unsuitable device is an
    /// error here rather than later) and evaluates every tile of `scene`.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, scene: Scene) -> Result<Self, Error> {
        unsupported(&scene)?;
        let plan = Plan::new(scene)?;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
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
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("evaluate"),
            entries: &entries,
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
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
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!(
                "the evaluation pipeline is invalid: {e}"
            )));
        }
        let columns = GpuColumns::new(device, plan.scene.grid, &tile_needs(&plan))?;
        let mut engine = Self {
            device: device.clone(),
            queue: queue.clone(),
            last: UpdateStats {
                evaluated_tiles: 0,
                total_tiles: plan.scene.grid.tile_count(),
            },
            plan,
            columns,
            pipeline,
            layout,
            relaid: true,
        };
        let all = TileSet::all(&engine.plan.scene.grid);
        engine.evaluate(&all)?;
        Ok(engine)
    }

    /// The scene the engine evaluates.
    pub fn scene(&self) -> &Scene {
        &self.plan.scene
    }

    /// The evaluated columns.
    pub fn columns(&self) -> &GpuColumns {
        &self.columns
    }

    /// What the last evaluation dispatched: `evaluated_tiles` counts the tiles sent to the GPU.
    pub fn last_update(&self) -> UpdateStats {
        self.last
    }

    /// True when the last update made the column buffers anew (so that bind groups holding
    /// them must be made again).
    pub fn buffers_replaced(&self) -> bool {
        self.relaid
    }

    /// Replaces the scene by an edited one and evaluates only the dirty tiles on the GPU (all
    /// of them when the grid changed or a tile outgrew its room). On error the engine keeps
    /// its scene.
    pub fn update(&mut self, scene: Scene) -> Result<UpdateStats, Error> {
        unsupported(&scene)?;
        let mut plan = self.plan.clone();
        let change = plan.update(scene)?;
        let needs = tile_needs(&plan);
        let mut dirty = change.dirty;
        let relayout = change.regrid || self.columns.outgrown(&needs, &dirty);
        if relayout {
            self.columns = GpuColumns::new(&self.device, plan.scene.grid, &needs)?;
            dirty = TileSet::all(&plan.scene.grid);
        }
        self.plan = plan;
        self.relaid = relayout;
        self.evaluate(&dirty)?;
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

    fn evaluate(&mut self, dirty: &TileSet) -> Result<(), Error> {
        let grid = self.plan.scene.grid;
        // Every imprint of the scene, in time order.
        let mut imprints: Vec<GpuImprint> = Vec::new();
        let mut segments: Vec<GpuSegment> = Vec::new();
        let mut edges: Vec<[f32; 4]> = Vec::new();
        let mut sources = Vec::new();
        for event in &self.plan.prepared {
            for imprint in &event.imprints {
                let key = match imprint.layer {
                    Some(l) => layer_key(l.id, l.water).ok_or_else(|| {
                        Error::Gpu(format!(
                            "event uid {} is too large for the GPU",
                            l.id.event.0
                        ))
                    })?,
                    None => NO_LAYER,
                };
                let gpu = match &imprint.shape {
                    Shape::Constant(v) => GpuImprint {
                        kind: 0,
                        key,
                        value: to_gpu(*v),
                        radius: 0.0,
                        first: 0,
                        count: 0,
                        _pad: [0; 2],
                    },
                    Shape::River(river) => {
                        let first = segments.len() as u32;
                        segments.extend(river.segments.iter().map(|s| GpuSegment {
                            a: [to_gpu(s.a[0]), to_gpu(s.a[1])],
                            b: [to_gpu(s.b[0]), to_gpu(s.b[1])],
                            depth: [to_gpu(s.depth_a), to_gpu(s.depth_b)],
                            path: s.path,
                            _pad: 0,
                        }));
                        GpuImprint {
                            kind: 1,
                            key,
                            value: 0.0,
                            radius: to_gpu(river.half_width),
                            first,
                            count: river.segments.len() as u32,
                            _pad: [0; 2],
                        }
                    }
                    Shape::Area(area) => {
                        let first = edges.len() as u32;
                        edges.extend(area.edges.iter().map(|(a, b)| {
                            [to_gpu(a[0]), to_gpu(a[1]), to_gpu(b[0]), to_gpu(b[1])]
                        }));
                        GpuImprint {
                            kind: 2,
                            key,
                            value: to_gpu(area.alpha),
                            radius: to_gpu(area.d_max),
                            first,
                            count: area.edges.len() as u32,
                            _pad: [0; 2],
                        }
                    }
                };
                sources.push(imprint);
                imprints.push(gpu);
            }
        }
        // The jobs of each dirty tile, with the segments culled for it on the CPU.
        let mut tile_jobs: Vec<TileJob> = Vec::new();
        let mut jobs: Vec<Job> = Vec::new();
        let mut candidates: Vec<u32> = Vec::new();
        let mut scratch = Vec::new();
        for tile in dirty.iter() {
            let rect = grid.tile_rect(tile);
            let first_job = jobs.len() as u32;
            for (index, imprint) in sources.iter().enumerate() {
                if !imprint.tiles.contains(tile) {
                    continue;
                }
                imprint.tile_candidates(&rect, &mut scratch);
                if !matches!(imprint.shape, Shape::Constant(_)) && scratch.is_empty() {
                    continue;
                }
                jobs.push(Job {
                    imprint: index as u32,
                    first: candidates.len() as u32,
                    count: scratch.len() as u32,
                    _pad: 0,
                });
                candidates.extend(scratch.iter().map(|&k| k as u32));
            }
            tile_jobs.push(TileJob {
                tile: tile.0,
                first_job,
                job_count: jobs.len() as u32 - first_job,
                capacity: self.columns.capacity(TileId(tile.0)),
            });
        }
        self.last = UpdateStats {
            evaluated_tiles: tile_jobs.len(),
            total_tiles: grid.tile_count(),
        };
        if tile_jobs.is_empty() {
            return Ok(());
        }

        let [dx, dy] = grid.cell_size_m();
        let params = EvalParams {
            columns: grid.columns,
            tiles_x: grid.tiles()[0],
            _pad: 0,
            cell: [to_gpu(dx), to_gpu(dy)],
            _pad2: [0.0; 2],
        };
        let device = &self.device;
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("evaluate params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let storage = |label: &str, bytes: &[u8]| {
            // Bindings may not be empty.
            let contents: &[u8] = if bytes.is_empty() { &[0; 64] } else { bytes };
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        let b_imprints = storage("imprints", bytemuck::cast_slice(&imprints));
        let b_segments = storage("segments", bytemuck::cast_slice(&segments));
        let b_edges = storage("edges", bytemuck::cast_slice(&edges));
        let b_tiles = storage("tile jobs", bytemuck::cast_slice(&tile_jobs));
        let b_jobs = storage("jobs", bytemuck::cast_slice(&jobs));
        let b_candidates = storage("candidates", bytemuck::cast_slice(&candidates));
        let buffers = [
            &uniform,
            &b_imprints,
            &b_segments,
            &b_edges,
            &b_tiles,
            &b_jobs,
            &b_candidates,
            self.columns.starts(),
            self.columns.counts(),
            self.columns.intervals(),
        ];
        let entries: Vec<wgpu::BindGroupEntry<'_>> = buffers
            .iter()
            .enumerate()
            .map(|(k, b)| wgpu::BindGroupEntry {
                binding: k as u32,
                resource: b.as_entire_binding(),
            })
            .collect();
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("evaluate"),
            layout: &self.layout,
            entries: &entries,
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("evaluate"),
        });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("evaluate"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            // 16 workgroups of 8 x 8 columns cover a 32 x 32 tile.
            pass.dispatch_workgroups(16, tile_jobs.len() as u32, 1);
        }
        self.queue.submit([encoder.finish()]);
        Ok(())
    }

    /// The device-side counts of the last evaluation, read back (for tests).
    pub fn read_counts(&self) -> Result<Vec<u32>, Error> {
        read_buffer(&self.device, &self.queue, self.columns.counts())
    }
}
