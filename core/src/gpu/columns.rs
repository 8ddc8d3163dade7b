//! Evaluated columns in GPU buffers.

use wgpu::util::DeviceExt as _;

use crate::error::Error;
use crate::gpu::layout::{GpuInterval, column_slot, layer_key};
use crate::grid::{Grid, TileId, TileSet};
use crate::model::Model;
use crate::plan::Plan;

/// Interval slots kept free per column beyond what a tile needs now, so that most edits fit
/// without a new layout.
const HEADROOM: u32 = 4;

/// The columns of a grid in GPU buffers: each tile has a fixed number of interval slots per
/// column (its capacity); a column's intervals start at its slot base.
#[derive(Debug)]
pub struct GpuColumns {
    grid: Grid,
    capacity: Vec<u32>,
    base: Vec<u32>,
    starts: wgpu::Buffer,
    counts: wgpu::Buffer,
    intervals: wgpu::Buffer,
}

/// Per tile, how many intervals the imprints with a layer of `events` add at most to a column
/// (an imprint adds at most one interval to a column).
pub(crate) fn imprint_needs(plan: &Plan, events: std::ops::Range<usize>) -> Vec<u32> {
    let mut needs = vec![0u32; plan.scene.grid.tile_count()];
    for event in &plan.prepared[events] {
        for imprint in event.imprints.iter().filter(|i| i.layer.is_some()) {
            for tile in imprint.tiles.iter() {
                needs[tile.0 as usize] += 1;
            }
        }
    }
    needs
}

impl GpuColumns {
    /// Allocates buffers with room for `needs[t]` intervals per column of tile `t`.
    pub(crate) fn new(device: &wgpu::Device, grid: Grid, needs: &[u32]) -> Result<Self, Error> {
        let mut capacity = Vec::with_capacity(needs.len());
        let mut base = Vec::with_capacity(needs.len());
        let mut slots: u64 = 0;
        let mut starts = vec![0u32; grid.column_count()];
        for (t, &need) in needs.iter().enumerate() {
            let cap = (need + HEADROOM).next_multiple_of(4);
            let cols = grid.tile_columns(TileId(t as u32));
            base.push(u32::try_from(slots).map_err(|_| too_big(slots))?);
            capacity.push(cap);
            for j in cols.j0..cols.j1 {
                for i in cols.i0..cols.i1 {
                    let (_, local) = grid.tile_of(i, j);
                    starts[column_slot(&grid, i, j) as usize] =
                        u32::try_from(slots + local as u64 * u64::from(cap))
                            .map_err(|_| too_big(slots))?;
                }
            }
            slots += cols.count() as u64 * u64::from(cap);
        }
        let bytes = slots.max(1) * size_of::<GpuInterval>() as u64;
        let limit = device.limits().max_storage_buffer_binding_size;
        if bytes > limit {
            return Err(Error::Gpu(format!(
                "the columns need {} MB of GPU memory in one buffer, the device allows {} MB",
                bytes / 1_000_000,
                limit / 1_000_000
            )));
        }
        let starts = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("column starts"),
            contents: bytemuck::cast_slice(&starts),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let counts = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("column counts"),
            size: (grid.column_count() * 4) as u64,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_DST
                | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let intervals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("column intervals"),
            size: bytes,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_DST
                | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        Ok(Self {
            grid,
            capacity,
            base,
            starts,
            counts,
            intervals,
        })
    }

    /// Columns for a CPU model, all tiles uploaded.
    pub fn from_model(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        model: &Model,
    ) -> Result<Self, Error> {
        let needs = model_needs(model);
        let columns = Self::new(device, *model.grid(), &needs)?;
        columns.upload(queue, model, &TileSet::all(model.grid()))?;
        Ok(columns)
    }

    /// Brings the buffers up to date with `model` after its last update changed `dirty` (the
    /// CPU engine's path). Returns true when the buffers had to be made anew (the grid
    /// changed or a tile outgrew its room); the renderer must then bind them again.
    pub fn update_from_model(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        model: &Model,
        dirty: &TileSet,
    ) -> Result<bool, Error> {
        let needs = model_needs(model);
        if *model.grid() != self.grid || self.outgrown(&needs, dirty) {
            *self = Self::from_model(device, queue, model)?;
            return Ok(true);
        }
        self.upload(queue, model, dirty)?;
        Ok(false)
    }

    /// True when a tile of `dirty` needs more room than it has.
    pub(crate) fn outgrown(&self, needs: &[u32], dirty: &TileSet) -> bool {
        dirty
            .iter()
            .any(|t| needs[t.0 as usize] > self.capacity[t.0 as usize])
    }

    fn upload(&self, queue: &wgpu::Queue, model: &Model, tiles: &TileSet) -> Result<(), Error> {
        let grid = self.grid;
        for tile in tiles.iter() {
            let cols = grid.tile_columns(tile);
            let cap = self.capacity[tile.0 as usize] as usize;
            let mut intervals = vec![GpuInterval { top: 0.0, key: 0 }; cols.count() * cap];
            let mut counts = vec![0u32; cols.count()];
            for j in cols.j0..cols.j1 {
                for i in cols.i0..cols.i1 {
                    let (_, local) = grid.tile_of(i, j);
                    let column = model.column(i, j);
                    counts[local] = column.len() as u32;
                    for (k, iv) in column.iter().enumerate() {
                        let key = layer_key(iv.layer(), iv.is_water()).ok_or_else(|| {
                            Error::Gpu(format!("event uid {} is too large for the GPU", iv.event))
                        })?;
                        intervals[local * cap + k] = GpuInterval { top: iv.top, key };
                    }
                }
            }
            let first = column_slot(&grid, cols.i0, cols.j0) as u64;
            queue.write_buffer(&self.counts, first * 4, bytemuck::cast_slice(&counts));
            queue.write_buffer(
                &self.intervals,
                u64::from(self.base[tile.0 as usize]) * size_of::<GpuInterval>() as u64,
                bytemuck::cast_slice(&intervals),
            );
        }
        Ok(())
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Interval slots in the buffer.
    pub(crate) fn slot_count(&self) -> u64 {
        self.intervals.size() / size_of::<GpuInterval>() as u64
    }

    /// Interval slots per column of each tile.
    pub fn capacity(&self, tile: TileId) -> u32 {
        self.capacity[tile.0 as usize]
    }

    /// The buffer of each column's first interval slot (`u32` per column, tile-major).
    pub fn starts(&self) -> &wgpu::Buffer {
        &self.starts
    }

    /// The buffer of each column's interval count (`u32` per column, tile-major).
    pub fn counts(&self) -> &wgpu::Buffer {
        &self.counts
    }

    /// The buffer of intervals ([`GpuInterval`]).
    pub fn intervals(&self) -> &wgpu::Buffer {
        &self.intervals
    }

    /// Reads every column back, row-major from the south-west corner (for tests and tools).
    pub fn read(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<Vec<Vec<GpuInterval>>, Error> {
        let counts: Vec<u32> = read_buffer(device, queue, &self.counts)?;
        let intervals: Vec<GpuInterval> = read_buffer(device, queue, &self.intervals)?;
        let starts_host = self.host_starts();
        let [nx, ny] = self.grid.columns;
        let mut out = Vec::with_capacity(self.grid.column_count());
        for j in 0..ny {
            for i in 0..nx {
                let slot = column_slot(&self.grid, i, j) as usize;
                let start = starts_host[slot] as usize;
                out.push(intervals[start..start + counts[slot] as usize].to_vec());
            }
        }
        Ok(out)
    }

    fn host_starts(&self) -> Vec<u32> {
        let grid = self.grid;
        let mut starts = vec![0u32; grid.column_count()];
        for t in 0..grid.tile_count() {
            let cols = grid.tile_columns(TileId(t as u32));
            for j in cols.j0..cols.j1 {
                for i in cols.i0..cols.i1 {
                    let (_, local) = grid.tile_of(i, j);
                    starts[column_slot(&grid, i, j) as usize] =
                        self.base[t] + local as u32 * self.capacity[t];
                }
            }
        }
        starts
    }
}

/// The largest column of each tile of a CPU model.
fn model_needs(model: &Model) -> Vec<u32> {
    let grid = model.grid();
    (0..grid.tile_count())
        .map(|t| {
            let cols = grid.tile_columns(TileId(t as u32));
            let mut most = 0;
            for j in cols.j0..cols.j1 {
                for i in cols.i0..cols.i1 {
                    most = most.max(model.column(i, j).len() as u32);
                }
            }
            most
        })
        .collect()
}

fn too_big(slots: u64) -> Error {
    Error::Gpu(format!("{slots} interval slots do not fit 32-bit offsets"))
}

/// Copies a buffer back to the host and waits for it.
pub(crate) fn read_buffer<T: bytemuck::Pod>(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    buffer: &wgpu::Buffer,
) -> Result<Vec<T>, Error> {
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: buffer.size(),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
    encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, buffer.size());
    let index = queue.submit([encoder.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    staging.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::Wait {
            submission_index: Some(index),
            timeout: Some(std::time::Duration::from_secs(120)),
        })
        .map_err(|e| Error::Gpu(format!("waiting for a read-back: {e}")))?;
    rx.recv()
        .map_err(|_| Error::Gpu("the read-back was dropped".into()))?
        .map_err(|e| Error::Gpu(format!("mapping a read-back: {e}")))?;
    let view = staging
        .slice(..)
        .get_mapped_range()
        .map_err(|e| Error::Gpu(format!("reading a read-back: {e}")))?;
    let out = bytemuck::cast_slice(&view).to_vec();
    drop(view);
    staging.unmap();
    Ok(out)
}
