//! Every struct the GPU sees, `#[repr(C)]` and padded to WGSL's layout (a test compares the
//! sizes with the shaders'), and the one place `f64` model values become `f32`.

use bytemuck::{Pod, Zeroable};

use crate::column::LayerId;
use crate::event::EventUid;
use crate::grid::{Grid, TILE_SIZE};

/// Bit 31 of a layer key: the layer is water.
pub const WATER_BIT: u32 = 0x8000_0000;
/// A key that names no layer.
pub const NO_LAYER: u32 = 0xffff_ffff;
/// Steps a sequence may have in a key (see [`crate::scene::MAX_SEQUENCE_STEPS`]).
const STEPS_PER_UID: u32 = 4096;
/// The largest event uid a key can hold.
pub const MAX_KEY_UID: u32 = (WATER_BIT / STEPS_PER_UID) - 1;

/// The key of a layer on the GPU: `uid * 4096 + step`, bit 31 for water. `None` when the uid
/// is too large to pack.
pub fn layer_key(id: LayerId, water: bool) -> Option<u32> {
    (id.event.0 <= MAX_KEY_UID).then(|| {
        (id.event.0 * STEPS_PER_UID + u32::from(id.step)) | if water { WATER_BIT } else { 0 }
    })
}

/// The layer and water flag of a key.
pub fn key_layer(key: u32) -> (LayerId, bool) {
    let k = key & !WATER_BIT;
    (
        LayerId {
            event: EventUid(k / STEPS_PER_UID),
            step: (k % STEPS_PER_UID) as u16,
        },
        key & WATER_BIT != 0,
    )
}

/// The tile-major index of column `(i, j)`: columns of a tile are contiguous, tiles in
/// row-major order (the same arithmetic as `column_slot` in `common.wgsl`).
pub fn column_slot(grid: &Grid, i: u32, j: u32) -> u32 {
    let [nx, ny] = grid.columns;
    let (ti, tj) = (i / TILE_SIZE, j / TILE_SIZE);
    let h = TILE_SIZE.min(ny - tj * TILE_SIZE);
    let w = TILE_SIZE.min(nx - ti * TILE_SIZE);
    tj * TILE_SIZE * nx + ti * TILE_SIZE * h + (j - tj * TILE_SIZE) * w + (i - ti * TILE_SIZE)
}

/// Uniform of `evaluate.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct EvalParams {
    /// Columns along x and y.
    pub columns: [u32; 2],
    /// Tiles along x.
    pub tiles_x: u32,
    /// [`EVAL_DISPLACED`], [`EVAL_BURIAL`], [`EVAL_COMPACT`], [`EVAL_ELASTIC`].
    pub flags: u32,
    /// Cell size in metres.
    pub cell: [f32; 2],
    /// Compaction strength (0 off, 1 physical).
    pub strength: f32,
    /// Entries of the Athy table.
    pub athy_count: u32,
}

/// [`EvalParams::flags`]: the stage starts from the columns before a fault, displaced by it.
pub const EVAL_DISPLACED: u32 = 1;
/// [`EvalParams::flags`]: record each column's burial before erosions (irreversible
/// compaction).
pub const EVAL_BURIAL: u32 = 2;
/// [`EvalParams::flags`]: compact the columns after the stage's events.
pub const EVAL_COMPACT: u32 = 4;
/// [`EvalParams::flags`]: compaction follows the current burial, not the deepest.
pub const EVAL_ELASTIC: u32 = 8;

/// Where a faulted column takes its hanging wall from (one per column of a dispatched tile,
/// 32 x 32 per tile job).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuSource {
    /// Column slot of the source in the buffers before the fault.
    pub source: u32,
    /// The fault surface at the column.
    pub f_p: f32,
    /// The fault surface at the source point.
    pub f_q: f32,
    /// Padding.
    pub _pad: u32,
}

/// How a layer compacts, sorted by key.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuAthy {
    /// Layer key (without the water bit: water does not compact).
    pub key: u32,
    /// Surface porosity.
    pub phi0: f32,
    /// Athy coefficient per metre.
    pub c: f32,
    /// Padding.
    pub _pad: u32,
}

/// One imprint of `evaluate.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuImprint {
    /// [`IMPRINT_CONSTANT`], [`IMPRINT_RIVER`], [`IMPRINT_AREA`], [`IMPRINT_SURFACE`] or
    /// [`IMPRINT_SHIFT`].
    pub kind: u32,
    /// Layer key or [`NO_LAYER`].
    pub key: u32,
    /// Constant thickness, or an area's signed amplitude.
    pub value: f32,
    /// A river's half width, or an area's d_max.
    pub radius: f32,
    /// First segment or edge.
    pub first: u32,
    /// Number of segments or edges.
    pub count: u32,
    /// A surface's rule: [`RULE_DEPOSIT`], [`RULE_ERODE`] or [`RULE_BOTH`].
    pub rule: u32,
    /// Padding.
    pub _pad: u32,
}

/// [`GpuImprint::kind`]: the same value everywhere.
pub const IMPRINT_CONSTANT: u32 = 0;
/// [`GpuImprint::kind`]: a river's channels along its segments.
pub const IMPRINT_RIVER: u32 = 1;
/// [`GpuImprint::kind`]: an area's contour edges.
pub const IMPRINT_AREA: u32 = 2;
/// [`GpuImprint::kind`]: a horizon's surface, its heights at a tile's columns in the job's
/// data, turned into relative values by the imprint's rule.
pub const IMPRINT_SURFACE: u32 = 3;
/// [`GpuImprint::kind`]: a fold, its displacement at a tile's columns in the job's data.
pub const IMPRINT_SHIFT: u32 = 4;

/// [`GpuImprint::rule`] ([`crate::event::HorizonRule`]): fill up to the surface.
pub const RULE_DEPOSIT: u32 = 0;
/// [`GpuImprint::rule`]: remove everything above the surface.
pub const RULE_ERODE: u32 = 1;
/// [`GpuImprint::rule`]: the column's top becomes the surface.
pub const RULE_BOTH: u32 = 2;

/// A river centreline segment.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuSegment {
    /// Start.
    pub a: [f32; 2],
    /// End.
    pub b: [f32; 2],
    /// Depth at the start and at the end.
    pub depth: [f32; 2],
    /// Which path of the river.
    pub path: u32,
    /// Padding.
    pub _pad: u32,
}

/// One dispatched tile.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct TileJob {
    /// The tile.
    pub tile: u32,
    /// Its first job.
    pub first_job: u32,
    /// Number of jobs.
    pub job_count: u32,
    /// Interval slots per column of the tile.
    pub capacity: u32,
}

/// One imprint reaching a tile, with what the CPU prepared for it: the segments or edges
/// culled for the tile, or a surface's values at the tile's 32 x 32 columns (as `f32` bits).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuJob {
    /// The imprint.
    pub imprint: u32,
    /// First word of its data.
    pub first: u32,
    /// Number of words.
    pub count: u32,
    /// Padding.
    pub _pad: u32,
}

/// A stored interval.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct GpuInterval {
    /// Top of the interval, metres above the floor.
    pub top: f32,
    /// Layer key.
    pub key: u32,
}

/// Converts a model coordinate or height to the GPU's `f32` (the one place this happens).
#[inline]
pub fn to_gpu(v: f64) -> f32 {
    v as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_round_trip() {
        let id = LayerId {
            event: EventUid(12345),
            step: 4095,
        };
        for water in [false, true] {
            let key = layer_key(id, water).unwrap();
            assert_ne!(key, NO_LAYER);
            assert_eq!(key_layer(key), (id, water));
        }
        assert!(
            layer_key(
                LayerId {
                    event: EventUid(MAX_KEY_UID + 1),
                    step: 0
                },
                false
            )
            .is_none()
        );
    }

    #[test]
    fn column_slots_are_a_tile_major_permutation() {
        let grid = Grid {
            columns: [70, 45],
            size_m: [1.0, 1.0, 1.0],
        };
        let mut seen = vec![false; grid.column_count()];
        for j in 0..45 {
            for i in 0..70 {
                let s = column_slot(&grid, i, j) as usize;
                assert!(!seen[s]);
                seen[s] = true;
                // Columns of one tile are contiguous from the tile's first slot.
                let (tile, local) = grid.tile_of(i, j);
                let c = grid.tile_columns(tile);
                assert_eq!(s, column_slot(&grid, c.i0, c.j0) as usize + local);
            }
        }
    }

    /// The sizes of the structs the shaders declare, read from the WGSL itself.
    #[test]
    fn sizes_match_the_shaders() {
        let size = |name: &str| {
            geosketch_shaders::struct_size(geosketch_shaders::EVALUATE, name)
                .unwrap_or_else(|e| panic!("evaluate.wgsl: {e}"))
        };
        assert_eq!(size("EvalParams"), size_of::<EvalParams>());
        assert_eq!(size("GpuImprint"), size_of::<GpuImprint>());
        assert_eq!(size("GpuSegment"), size_of::<GpuSegment>());
        assert_eq!(size("TileJob"), size_of::<TileJob>());
        assert_eq!(size("GpuJob"), size_of::<GpuJob>());
        assert_eq!(size("Interval"), size_of::<GpuInterval>());
        assert_eq!(size("GpuSource"), size_of::<GpuSource>());
        assert_eq!(size("GpuAthy"), size_of::<GpuAthy>());
        let min_effect = format!(
            "const MIN_EFFECT_M: f32 = {:e};",
            crate::column::MIN_EFFECT_M
        );
        assert!(
            geosketch_shaders::EVALUATE.contains(&min_effect),
            "{min_effect}"
        );
        for (name, value) in [
            ("IMPRINT_CONSTANT", IMPRINT_CONSTANT),
            ("IMPRINT_RIVER", IMPRINT_RIVER),
            ("IMPRINT_AREA", IMPRINT_AREA),
            ("IMPRINT_SURFACE", IMPRINT_SURFACE),
            ("IMPRINT_SHIFT", IMPRINT_SHIFT),
            ("RULE_DEPOSIT", RULE_DEPOSIT),
            ("RULE_ERODE", RULE_ERODE),
        ] {
            let line = format!("const {name}: u32 = {value}u;");
            assert!(geosketch_shaders::EVALUATE.contains(&line), "{line}");
        }
    }
}
