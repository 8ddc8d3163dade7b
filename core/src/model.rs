//! The evaluated model: every column of the grid, kept per tile, and updated incrementally
//! when the scene changes.

use std::collections::BTreeMap;
use std::sync::Arc;

use rayon::prelude::*;

use crate::column::{Burials, Column, FullColumns, Interval, LayerId, SlabMemo, with_bottoms};
use crate::compaction::{Compaction, CompactionMode, LayerLaws};
use crate::error::Error;
use crate::event::EventUid;
use crate::geometry::Rect;
use crate::grid::{Grid, TileColumns, TileId, TileSet};
use crate::imprint::{
    BlockScratch, Imprint, Prepared, PreparedFault, TileImprint, TileTables, blocks,
};
use crate::plan::{Plan, Stage};
use crate::scene::Scene;

/// The evaluated columns of one tile, row-major, in compressed form. Shared, not copied,
/// where a stage leaves a tile as the stage before it left it (a fault that cuts none of its
/// columns and moves nothing onto them).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct TileData(Arc<Buffers>);

#[derive(Debug, Default)]
struct Buffers {
    /// `offsets[c]..offsets[c + 1]` are the intervals of column `c` of the tile.
    offsets: Vec<u32>,
    intervals: Vec<Interval>,
    /// What a fault asks of the stage before it: the highest column top (0 when every
    /// column is empty), and whether a column has two intervals in a row of one layer
    /// (displacing it merges them). Noted as the columns are written where a fault will ask
    /// of every tile, else worked out when first asked.
    highest: std::sync::OnceLock<f32>,
    repeats: std::sync::OnceLock<bool>,
}

/// [`Buffers::highest`] and [`Buffers::repeats`] as they are being noted.
#[derive(Clone, Copy, Debug, Default)]
struct Noted {
    highest: f32,
    repeats: bool,
}

impl PartialEq for Buffers {
    fn eq(&self, other: &Buffers) -> bool {
        self.offsets == other.offsets && self.intervals == other.intervals
    }
}

impl Buffers {
    /// Empty storage for a tile of `columns` columns and `intervals` intervals, from the spare
    /// buffers where one is large enough.
    fn with_capacity(columns: usize, intervals: usize) -> Buffers {
        let mut spare = SPARE.lock().unwrap_or_else(|e| e.into_inner());
        // The smallest spare buffer that holds the intervals.
        let fit = spare
            .buffers
            .iter()
            .enumerate()
            .filter(|(_, (o, i))| o.capacity() > columns && i.capacity() >= intervals)
            .min_by_key(|(_, (_, i))| i.capacity())
            .map(|(k, _)| k);
        let (offsets, intervals) = match fit {
            Some(k) => {
                let (mut offsets, mut buffer) = spare.buffers.swap_remove(k);
                spare.bytes -= buffer_bytes(&offsets, &buffer);
                offsets.clear();
                buffer.clear();
                (offsets, buffer)
            }
            None => (
                Vec::with_capacity(columns + 1),
                Vec::with_capacity(intervals),
            ),
        };
        Buffers {
            offsets,
            intervals,
            highest: std::sync::OnceLock::new(),
            repeats: std::sync::OnceLock::new(),
        }
    }

    /// Ends column after column, noting it in `noted`: its intervals are those written
    /// since the last, with two in a row of one layer if `repeats`.
    #[inline]
    fn end_column(&mut self, noted: &mut Noted, repeats: bool) {
        let start = *self.offsets.last().unwrap_or(&0) as usize;
        if let Some(top) = self.intervals[start..].last() {
            noted.highest = noted.highest.max(top.top);
        }
        noted.repeats |= repeats;
        self.offsets.push(self.intervals.len() as u32);
    }

    /// Keeps what was noted.
    fn set_noted(&mut self, noted: Noted) {
        self.highest = noted.highest.into();
        self.repeats = noted.repeats.into();
    }

    fn columns(&self) -> impl Iterator<Item = &[Interval]> {
        (0..self.offsets.len().saturating_sub(1)).map(|c| self.column(c))
    }

    fn column(&self, local: usize) -> &[Interval] {
        &self.intervals[self.offsets[local] as usize..self.offsets[local + 1] as usize]
    }
}

impl TileData {
    /// The columns in storage form; with what a fault asks of them noted when `note` (the
    /// columns of a stage before a fault).
    fn of(columns: &[Column], note: bool) -> TileData {
        let mut data = Buffers::with_capacity(columns.len(), columns.iter().map(Column::len).sum());
        data.offsets.push(0);
        if note {
            let mut noted = Noted::default();
            for c in columns {
                let repeats = c.write_noting_repeats(&mut data.intervals);
                data.end_column(&mut noted, repeats);
            }
            data.set_noted(noted);
        } else {
            for c in columns {
                c.write_to(&mut data.intervals);
                data.offsets.push(data.intervals.len() as u32);
            }
        }
        TileData(Arc::new(data))
    }

    fn column(&self, local: usize) -> &[Interval] {
        self.0.column(local)
    }

    fn column_count(&self) -> usize {
        self.0.offsets.len().saturating_sub(1)
    }

    fn heap_bytes(&self) -> usize {
        buffer_bytes(&self.0.offsets, &self.0.intervals)
    }

    /// The highest column top; 0 when every column is empty (each column's top is read,
    /// once, where it was not noted).
    fn highest_top(&self) -> f32 {
        *self.0.highest.get_or_init(|| {
            self.0
                .columns()
                .filter_map(|c| c.last())
                .fold(0.0, |h, iv| h.max(iv.top))
        })
    }

    /// Whether a column has two intervals in a row of one layer (every interval is read,
    /// once, where it was not noted).
    fn repeats(&self) -> bool {
        *self.0.repeats.get_or_init(|| {
            self.0
                .columns()
                .any(|c| c.windows(2).any(|w| w[0].layer_key() == w[1].layer_key()))
        })
    }
}

impl Drop for Buffers {
    fn drop(&mut self) {
        let (offsets, intervals) = (
            std::mem::take(&mut self.offsets),
            std::mem::take(&mut self.intervals),
        );
        if intervals.capacity() == 0 {
            return;
        }
        let bytes = buffer_bytes(&offsets, &intervals);
        let mut spare = SPARE.lock().unwrap_or_else(|e| e.into_inner());
        if spare.bytes + bytes <= SPARE_LIMIT_BYTES {
            spare.bytes += bytes;
            spare.buffers.push((offsets, intervals));
        }
    }
}

fn buffer_bytes(offsets: &Vec<u32>, intervals: &Vec<Interval>) -> usize {
    offsets.capacity() * size_of::<u32>() + intervals.capacity() * size_of::<Interval>()
}

/// The buffers of tiles that were replaced or dropped, kept for the tiles evaluated next. Tiles
/// are replaced at every edit and whole models are built and dropped (a scene opened, the
/// model at a moment of its history); memory the process holds is filled faster than fresh
/// memory, which the system maps and clears page by page on first use.
struct Spare {
    buffers: Vec<(Vec<u32>, Vec<Interval>)>,
    bytes: usize,
}

static SPARE: std::sync::Mutex<Spare> = std::sync::Mutex::new(Spare {
    buffers: Vec::new(),
    bytes: 0,
});

/// The most memory the spare buffers keep.
const SPARE_LIMIT_BYTES: usize = 256 << 20;

/// Gives the buffers of replaced and dropped tiles, which evaluation keeps for reuse (up to
/// 256 MB), back to the allocator; the next evaluation then starts from fresh memory.
pub fn release_spare_memory() {
    let buffers = {
        let mut spare = SPARE.lock().unwrap_or_else(|e| e.into_inner());
        spare.bytes = 0;
        std::mem::take(&mut spare.buffers)
    };
    drop(buffers);
}

/// What the last evaluation did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UpdateStats {
    /// Tiles evaluated.
    pub evaluated_tiles: usize,
    /// Tiles of the grid.
    pub total_tiles: usize,
}

/// A scene and its evaluated columns.
///
/// [`Model::new`] evaluates every tile; [`Model::update`] takes an edited scene and evaluates
/// only the tiles the edit can change, with a result identical to a full evaluation.
#[derive(Clone, Debug)]
pub struct Model {
    plan: Plan,
    tiles: Vec<TileData>,
    /// Per fault (in time order), every tile's columns just before the fault: what its hanging
    /// wall is taken from.
    stages: Vec<StoredStage>,
    last: UpdateStats,
    last_dirty: TileSet,
    /// Whether to keep the [`Tail`] (see [`Model::keep_tail`]).
    keeps_tail: bool,
    tail: Option<Tail>,
}

/// The columns of every tile just before a fault.
#[derive(Clone, Debug)]
struct StoredStage {
    uid: EventUid,
    tiles: Vec<TileData>,
}

impl StoredStage {
    fn new(uid: EventUid, count: usize) -> StoredStage {
        StoredStage {
            uid,
            tiles: vec![TileData::default(); count],
        }
    }
}

/// Every column just before the scene's last event, in full precision (for the tiles
/// evaluated since the events before it last changed), and those events: redrawing the last
/// event (a live preview) then evaluates only that event.
#[derive(Clone, Debug)]
struct Tail {
    /// The events before the last one, as prepared (compared by pointer: unchanged events
    /// keep theirs).
    prefix: Vec<Arc<Prepared>>,
    /// Per tile, its columns before the last event.
    before: Vec<Option<Arc<FullColumns>>>,
}

impl Tail {
    /// True when `events` are the events this tail was kept before.
    fn is_before(&self, events: &[Arc<Prepared>]) -> bool {
        self.prefix.len() == events.len()
            && self
                .prefix
                .iter()
                .zip(events)
                .all(|(a, b)| Arc::ptr_eq(a, b))
    }
}

thread_local! {
    /// Buffers for tile evaluation, kept per thread so that their allocations are reused
    /// from one update to the next (the live preview evaluates a few tiles per pen sample).
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

/// Per-thread buffers for tile evaluation.
#[derive(Default)]
struct Scratch {
    columns: Vec<Column>,
    values: Vec<f64>,
    tables: TileTables,
    block: BlockScratch,
    /// What recording the burial and compacting worked out for the last column.
    burial_memo: SlabMemo,
    compact_memo: SlabMemo,
}

impl Model {
    /// Validates and evaluates a scene.
    pub fn new(scene: Scene) -> Result<Model, Error> {
        let plan = Plan::new(scene)?;
        let count = plan.scene.grid.tile_count();
        let mut model = Model {
            last_dirty: TileSet::all(&plan.scene.grid),
            plan,
            tiles: vec![TileData::default(); count],
            stages: Vec::new(),
            last: UpdateStats {
                evaluated_tiles: 0,
                total_tiles: count,
            },
            keeps_tail: false,
            tail: None,
        };
        let all = TileSet::all(&model.plan.scene.grid);
        model.evaluate(&all, &[]);
        Ok(model)
    }

    /// The scene the model evaluates.
    pub fn scene(&self) -> &Scene {
        &self.plan.scene
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.plan.scene.grid
    }

    /// What the last evaluation did.
    pub fn last_update(&self) -> UpdateStats {
        self.last
    }

    /// The tiles the last evaluation evaluated.
    pub fn last_dirty(&self) -> &TileSet {
        &self.last_dirty
    }

    /// Replaces the scene by an edited one and re-evaluates only the tiles the difference can
    /// change: the old and new influence of every event that was added, deleted or edited,
    /// and of every event that moved in time order. On error the model is unchanged.
    pub fn update(&mut self, scene: Scene) -> Result<UpdateStats, Error> {
        let change = self.plan.update(scene)?;
        if change.regrid {
            self.tiles = vec![TileData::default(); self.plan.scene.grid.tile_count()];
            self.stages.clear();
            self.tail = None;
        }
        if !self.restore_tail(&change.dirty) {
            self.evaluate(&change.dirty, &change.moved_faults);
        }
        Ok(self.last)
    }

    /// Keeps (or stops keeping) every column just before the scene's last event, so that
    /// an update that only redraws the last event, as a live preview does with each pen
    /// sample, evaluates that event alone, and one that takes it away evaluates nothing. The
    /// result is the same as without; it costs memory (the columns in full precision) and is
    /// skipped while the scene compacts or when its last event is a fault.
    pub fn keep_tail(&mut self, keep: bool) {
        self.keeps_tail = keep;
        if !keep {
            self.tail = None;
        }
    }

    /// When the scene's events are those the tail was kept before (the last event was taken
    /// away) and every dirty tile has its columns there, they become the model's. Returns
    /// whether it did.
    fn restore_tail(&mut self, dirty: &TileSet) -> bool {
        let Some(tail) = &self.tail else {
            return false;
        };
        let usable = self.plan.compaction.is_none()
            && tail.is_before(&self.plan.prepared)
            && dirty.iter().all(|t| tail.before[t.0 as usize].is_some());
        if !usable {
            return false;
        }
        let grid = self.plan.scene.grid;
        let tiles: Vec<TileId> = dirty.iter().collect();
        let results: Vec<(TileId, TileData)> = tiles
            .par_iter()
            .filter_map(|&tile| {
                let full = tail.before[tile.0 as usize].as_deref()?;
                let data = SCRATCH.with_borrow_mut(|w| {
                    let n = grid.tile_columns(tile).count();
                    if w.columns.len() < n {
                        w.columns.resize_with(n, Column::new);
                    }
                    let columns = &mut w.columns[..n];
                    full.restore(columns);
                    TileData::of(columns, false)
                });
                Some((tile, data))
            })
            .collect();
        for (tile, data) in results {
            self.tiles[tile.0 as usize] = data;
        }
        // The columns before the new last event are not kept.
        self.tail = None;
        self.last_dirty = dirty.clone();
        self.last = UpdateStats {
            evaluated_tiles: 0,
            total_tiles: grid.tile_count(),
        };
        true
    }

    /// The tail to use and keep for this evaluation, if any: the kept one when the events
    /// before the last are still those, else a fresh one.
    fn take_tail(&mut self, moved_faults: &[(EventUid, [f64; 2])]) -> Option<Tail> {
        let prepared = &self.plan.prepared;
        let old = self.tail.take();
        let last = prepared.last()?;
        if !self.keeps_tail
            || self.plan.compaction.is_some()
            || !moved_faults.is_empty()
            || last.fault.is_some()
        {
            return None;
        }
        let prefix = &prepared[..prepared.len() - 1];
        Some(old.filter(|t| t.is_before(prefix)).unwrap_or_else(|| Tail {
            prefix: prefix.to_vec(),
            before: vec![None; self.plan.scene.grid.tile_count()],
        }))
    }

    fn evaluate(&mut self, dirty: &TileSet, moved_faults: &[(EventUid, [f64; 2])]) {
        let grid = self.plan.scene.grid;
        let mut dirty = dirty.clone();
        // One stored stage of columns per fault; when the faults change, all are made anew.
        let uids = self.plan.fault_uids();
        let same_faults = self.stages.len() == uids.len()
            && self.stages.iter().zip(&uids).all(|(s, v)| s.uid == *v);
        if !same_faults {
            let count = grid.tile_count();
            self.stages = uids.iter().map(|&u| StoredStage::new(u, count)).collect();
            dirty = TileSet::all(&grid);
        }
        let mut tail = self.take_tail(moved_faults);
        let compaction = self.plan.compaction.as_ref();
        let last_event = self.plan.prepared.len().saturating_sub(1);
        let stages = self.plan.stages();
        for stage in &stages {
            // A fault that only displaces (no event after it in its stage) asks every tile
            // of the stage before it whether it leaves it alone: that is noted as its
            // columns are written.
            let note = stages
                .get(stage.index + 1)
                .is_some_and(|next| next.events.is_empty());
            let before = match (stage.after_fault, stage.before()) {
                (Some(k), Some(s)) => {
                    let fault = self.plan.fault(k);
                    let stored = &self.stages[s];
                    let pre = stored.tiles.as_slice();
                    if let Some(f) = fault {
                        let highest = || {
                            Ok::<_, std::convert::Infallible>(
                                pre.par_iter()
                                    .map(TileData::highest_top)
                                    .reduce(|| 0.0, f32::max),
                            )
                        };
                        let Ok(()) = Stage::grow_dirty(
                            &grid,
                            f,
                            stored.uid,
                            &mut dirty,
                            moved_faults,
                            highest,
                        );
                    }
                    fault.map(|f| (f, pre))
                }
                _ => None,
            };
            let events = &self.plan.prepared[stage.events.clone()];
            let tiles: Vec<TileId> = dirty.iter().collect();
            // In the last stage, the columns before the last event are kept or resumed from.
            let tail_here = tail
                .as_ref()
                .filter(|_| stage.last && stage.events.contains(&last_event));
            let results: Vec<(TileId, TileData, Option<FullColumns>)> = tiles
                .par_iter()
                .map(|&tile| {
                    let at = tail_here.map(|t| {
                        let from = t.before[tile.0 as usize].as_deref();
                        TailAt {
                            split: last_event - stage.events.start,
                            capture: from.is_none(),
                            from,
                        }
                    });
                    let (data, captured) = SCRATCH.with_borrow_mut(|w| {
                        let start = Start { before, tile };
                        evaluate_tile(
                            &grid,
                            events,
                            start,
                            stage.last.then_some(compaction).flatten(),
                            at,
                            note,
                            w,
                        )
                    });
                    (tile, data, captured)
                })
                .collect();
            let target = if stage.last {
                &mut self.tiles
            } else {
                &mut self.stages[stage.index].tiles
            };
            for (tile, data, captured) in results {
                target[tile.0 as usize] = data;
                if let (Some(t), Some(c)) = (tail.as_mut(), captured) {
                    t.before[tile.0 as usize] = Some(Arc::new(c));
                }
            }
        }
        self.tail = tail;
        self.last_dirty = dirty.clone();
        self.last = UpdateStats {
            evaluated_tiles: dirty.count(),
            total_tiles: grid.tile_count(),
        };
    }

    /// The intervals of column `(i, j)`, bottom to top.
    pub fn column(&self, i: u32, j: u32) -> &[Interval] {
        let (tile, local) = self.plan.scene.grid.tile_of(i, j);
        self.tiles[tile.0 as usize].column(local)
    }

    /// The column whose cell contains the map point, or `None` outside the box.
    pub fn column_at(&self, x: f64, y: f64) -> Option<&[Interval]> {
        let (i, j) = self.plan.scene.grid.column_containing(x, y)?;
        Some(self.column(i, j))
    }

    /// Height of the top surface of every column, row-major from the south-west corner.
    pub fn surface_heights(&self) -> Vec<f32> {
        let [nx, ny] = self.plan.scene.grid.columns;
        let mut out = Vec::with_capacity(nx as usize * ny as usize);
        for j in 0..ny {
            for i in 0..nx {
                out.push(self.column(i, j).last().map_or(0.0, |iv| iv.top));
            }
        }
        out
    }

    /// The sea over column `(i, j)` as `(bottom, top)`: from the column's top up to the sea
    /// level of the last sea event, where the top is below it.
    pub fn sea_over(&self, i: u32, j: u32) -> Option<(f64, f64)> {
        let level = self.plan.scene.sea_level_m()?;
        let top = f64::from(self.column(i, j).last().map_or(0.0, |iv| iv.top));
        (top < level).then_some((top, level))
    }

    /// The volume of every layer present in the model, in cubic metres.
    pub fn layer_volumes_m3(&self) -> BTreeMap<LayerId, f64> {
        let area = self.plan.scene.grid.cell_area_m2();
        let mut sums: BTreeMap<LayerId, f64> = BTreeMap::new();
        for tile in &self.tiles {
            for c in 0..tile.column_count() {
                for (bottom, iv) in with_bottoms(tile.column(c)) {
                    *sums.entry(iv.layer()).or_default() += f64::from(iv.top - bottom);
                }
            }
        }
        for v in sums.values_mut() {
            *v *= area;
        }
        sums
    }

    /// The true state of the model after its first `t` events.
    pub fn at_event(&self, t: usize) -> Result<Model, Error> {
        Model::new(self.plan.scene.truncated(t))
    }

    /// Bytes held by the evaluated columns.
    pub fn heap_bytes(&self) -> usize {
        let tail: usize = self.tail.as_ref().map_or(0, |t| {
            t.before.iter().flatten().map(|c| c.heap_bytes()).sum()
        });
        tail + self.heap_bytes_of_columns()
    }

    fn heap_bytes_of_columns(&self) -> usize {
        // A tile a fault leaves alone shares the buffers of the stage before: counted once.
        let mut counted: std::collections::HashSet<*const Buffers> = Default::default();
        self.stages
            .iter()
            .flat_map(|s| &s.tiles)
            .chain(&self.tiles)
            .filter(|t| counted.insert(Arc::as_ptr(&t.0)))
            .map(TileData::heap_bytes)
            .sum()
    }

    /// The relative value event `index` (step `step`) imprints at a map point, computed from
    /// every stroke segment without the per-tile culling: the reference the evaluation is
    /// tested against.
    pub fn relative_value_at(&self, index: usize, step: usize, p: [f64; 2]) -> f64 {
        self.plan
            .prepared
            .get(index)
            .and_then(|e| e.imprints.get(step))
            .map_or(0.0, |imprint| imprint.value_at(p))
    }
}

/// Where a tile's evaluation starts: empty columns, or what a fault made of the columns
/// before it.
#[derive(Clone, Copy)]
struct Start<'a> {
    before: Option<(&'a PreparedFault, &'a [TileData])>,
    tile: TileId,
}

/// The stored column `(i, j)` of a stage.
fn stored<'a>(grid: &Grid, data: &'a [TileData], i: u32, j: u32) -> &'a [Interval] {
    let (tile, local) = grid.tile_of(i, j);
    data[tile.0 as usize].column(local)
}

/// Fills the columns of `part` of the tile (all of it, or a block) from the stage before a
/// fault, displaced by it; `columns` are the tile's, row by row.
fn displaced(
    grid: &Grid,
    fault: &PreparedFault,
    pre: &[TileData],
    tile: TileId,
    part: TileColumns,
    columns: &mut [Column],
) {
    let cols = grid.tile_columns(tile);
    let width = cols.width() as usize;
    let here = &pre[tile.0 as usize];
    let sure = surely_above(grid, fault, pre, tile);
    for j in part.j0..part.j1 {
        let first = (j - cols.j0) as usize * width + (part.i0 - cols.i0) as usize;
        for (k, i) in (first..).zip(part.i0..part.i1) {
            if sure {
                columns[k].restore_stored(here.column(k));
            } else {
                let (dest, src, f_p, f_q) = displace_inputs(grid, fault, pre, i, j);
                crate::fault::displace(dest, src, f_p, f_q, &mut columns[k]);
            }
        }
    }
}

/// The tile's columns from the stage before a fault, displaced by it, written straight in
/// their stored form: what [`displaced`] and [`TileData::of`] give, bit for bit. A tile the
/// fault leaves as it was keeps the stage's buffers.
fn displaced_data(
    grid: &Grid,
    fault: &PreparedFault,
    pre: &[TileData],
    tile: TileId,
    note: bool,
) -> TileData {
    let here = &pre[tile.0 as usize];
    if left_alone(grid, fault, pre, tile) {
        return here.clone();
    }
    let cols = grid.tile_columns(tile);
    let before = here.0.intervals.len();
    let mut data = Buffers::with_capacity(cols.count(), before + before / 4);
    data.offsets.push(0);
    let mut noted = Noted::default();
    for j in cols.j0..cols.j1 {
        for i in cols.i0..cols.i1 {
            let (dest, src, f_p, f_q) = displace_inputs(grid, fault, pre, i, j);
            let start = data.intervals.len();
            crate::fault::displace_stored(dest, src, f_p, f_q, &mut data.intervals);
            let repeats = note
                && data.intervals[start..]
                    .windows(2)
                    .any(|w| w[0].layer_key() == w[1].layer_key());
            data.end_column(&mut noted, repeats);
        }
    }
    if note {
        data.set_noted(noted);
    }
    TileData(Arc::new(data))
}

/// True when the fault leaves every column of the tile as it was: its surface at or above
/// the column's top, and above the top of the column its hanging wall would come from, and
/// no column with two intervals in a row of one layer (displacing merges them). Only each
/// column's top is read.
fn left_alone(grid: &Grid, fault: &PreparedFault, pre: &[TileData], tile: TileId) -> bool {
    if pre[tile.0 as usize].repeats() {
        return false;
    }
    surely_above(grid, fault, pre, tile) || each_above(grid, fault, pre, tile)
}

/// True when the fault's surface lies at or above the top of each column of the tile and of
/// the column its hanging wall would come from (each column's top is read).
fn each_above(grid: &Grid, fault: &PreparedFault, pre: &[TileData], tile: TileId) -> bool {
    let top = |c: &[Interval]| c.last().map_or(0.0, |iv| f64::from(iv.top));
    let cols = grid.tile_columns(tile);
    (cols.j0..cols.j1).all(|j| {
        (cols.i0..cols.i1).all(|i| {
            let (dest, src, f_p, f_q) = displace_inputs(grid, fault, pre, i, j);
            f_p >= top(dest) && (src.is_empty() || f_q >= top(src))
        })
    })
}

/// [`each_above`] told from the tiles' highest tops alone, where it surely holds (see
/// [`crate::fault::FaultField::surely_above`]); `false` says nothing.
fn surely_above(grid: &Grid, fault: &PreparedFault, pre: &[TileData], tile: TileId) -> bool {
    let sure = fault.field.surely_above(grid, &fault.surface, tile, |t| {
        pre[t.0 as usize].highest_top()
    });
    debug_assert!(!sure || each_above(grid, fault, pre, tile));
    sure
}

/// What the faulted column `(i, j)` is built from (see [`crate::fault::displace_inputs`]).
fn displace_inputs<'a>(
    grid: &Grid,
    fault: &PreparedFault,
    pre: &'a [TileData],
    i: u32,
    j: u32,
) -> (&'a [Interval], &'a [Interval], f64, f64) {
    crate::fault::displace_inputs(grid, &fault.surface, &fault.field, i, j, |a, b| {
        stored(grid, pre, a, b)
    })
}

/// Compacts the columns in `ranges` (see [`Column::compact`]): whether they are as with the
/// burials recorded. Out of the loop that applies the events, which it would crowd.
#[inline(never)]
fn compact_columns(
    columns: &mut [Column],
    ranges: impl Iterator<Item = std::ops::Range<usize>>,
    (setting, layers): &(Compaction, LayerLaws),
    burials: Burials,
    memo: &mut SlabMemo,
) -> bool {
    let athy = |id: LayerId| layers.get(&id).copied();
    let mut held = true;
    for range in ranges {
        for c in &mut columns[range] {
            held &= c.compact(&athy, setting, burials, memo);
        }
    }
    held
}

/// Before an erosion, in the irreversible mode of compaction: the column's burials bounded or
/// recorded. Out of the loop that applies the events, which it would crowd.
#[inline(never)]
fn deepen_burials(
    c: &mut Column,
    athy: &dyn Fn(LayerId) -> Option<crate::compaction::Athy>,
    setting: &Compaction,
    burials: Burials,
    memo: &mut SlabMemo,
) {
    match burials {
        Burials::Bounded => c.bound_burial(),
        Burials::Recorded => c.record_burial(athy, setting, memo),
    }
}

/// Where the tail of a tile's evaluation is: the columns just before the stage's event
/// `split` are captured (`capture`), or the evaluation starts from such captured columns and
/// applies only the events from `split` on (`from`).
#[derive(Clone, Copy)]
struct TailAt<'a> {
    split: usize,
    capture: bool,
    from: Option<&'a FullColumns>,
}

/// Evaluates one tile over a run of events, imprint by imprint in time order: the imprint's
/// relative values over the tile (Paper B's relative layer, restricted to the tile), then
/// applied to each column; compacted at the end when asked. With a [`TailAt`], the columns
/// before one event are captured, or the evaluation resumes from them; each column sees the
/// same operations in the same order either way, so the result is the same. With `note`, the
/// tile is of a stage before a fault, and what the fault asks of it is noted as it is written.
fn evaluate_tile(
    grid: &Grid,
    prepared: &[Arc<Prepared>],
    start: Start<'_>,
    compaction: Option<&(Compaction, LayerLaws)>,
    tail: Option<TailAt<'_>>,
    note: bool,
    w: &mut Scratch,
) -> (TileData, Option<FullColumns>) {
    let tile = start.tile;
    let cols = grid.tile_columns(tile);
    let tile_rect = grid.tile_rect(tile);
    let n = cols.count();
    w.values.resize(n, 0.0);
    // Irreversible compaction records each column's burial before every erosion.
    let track = compaction.filter(|(c, _)| c.mode == CompactionMode::Irreversible);
    let resume = tail.and_then(|t| t.from);
    let first_event = if resume.is_some() {
        tail.map_or(0, |t| t.split)
    } else {
        0
    };
    // What each imprint that reaches the tile needs there, once; then block by block, every
    // imprint in time order, so that the columns being built stay in the nearest cache.
    w.tables.clear();
    let active: Vec<(usize, &Imprint, TileImprint)> = prepared
        .iter()
        .enumerate()
        .skip(first_event)
        .flat_map(|(k, event)| event.imprints.iter().map(move |i| (k, i)))
        .filter(|(_, imprint)| imprint.tiles.contains(tile))
        .filter_map(|(k, imprint)| {
            let t = imprint.prepare_tile(grid, cols, &tile_rect, &mut w.tables)?;
            Some((k, imprint, t))
        })
        .collect();
    // A stage that only displaces (the fault last, or the next fault right after it) and
    // does not compact goes straight to the stored form.
    if let (None, None, true, None, Some((fault, pre))) =
        (tail, compaction, active.is_empty(), resume, start.before)
    {
        return (displaced_data(grid, fault, pre, tile, note), None);
    }
    // Out of the scratch while the rest of it is used beside them.
    let mut all_columns = std::mem::take(&mut w.columns);
    if all_columns.len() < n {
        all_columns.resize_with(n, Column::new);
    }
    let columns = &mut all_columns[..n];
    // Two passes when the columns before the tail are captured: every column sees its
    // imprints in time order all the same.
    let cut = match tail {
        Some(t) if t.capture => active.partition_point(|(k, _, _)| *k < t.split),
        _ => active.len(),
    };
    // Without a tail every event is in the one run: each block is compacted as soon as its
    // events are applied, while its columns are still in the nearest cache.
    let compact_blocks = compaction.filter(|_| tail.is_none() && !active.is_empty());
    // Burials are first only bounded (see `Burials::Bounded`), which costs no solve; a block
    // where a bound is deeper than its slab lies at the end is evaluated again, recording
    // them. (Never with a tail, which does not go with compaction.)
    let burials = if tail.is_none() {
        Burials::Bounded
    } else {
        Burials::Recorded
    };
    // What the memos hold is only good for this scene's laws and setting.
    w.burial_memo.clear();
    w.compact_memo.clear();
    match (resume, start.before) {
        (Some(full), _) => full.restore(columns),
        (None, Some((fault, pre))) => displaced(grid, fault, pre, tile, cols, columns),
        (None, None) => {
            for c in columns.iter_mut() {
                c.clear();
            }
        }
    }
    let mut captured = None;
    for (pass, run) in [&active[..cut], &active[cut..]].into_iter().enumerate() {
        if pass == 1 && tail.is_some_and(|t| t.capture) {
            captured = Some(FullColumns::capture(columns));
        }
        if run.is_empty() {
            continue;
        }
        for (b, rect) in blocks(grid, cols) {
            let block = Block {
                grid,
                cols,
                b,
                rect: &rect,
                run,
                track,
            };
            block.apply(columns, w, burials);
            if let Some(compaction) = compact_blocks
                && !compact_columns(
                    columns,
                    block.rows(),
                    compaction,
                    burials,
                    &mut w.compact_memo,
                )
            {
                block.again(start, columns, w, compaction);
            }
        }
    }
    if let (Some(compaction), None) = (compaction, compact_blocks) {
        // With a tail the burials are recorded; with no event on the tile, there is no
        // erosion and nothing to record.
        let all = std::iter::once(0..columns.len());
        let held = compact_columns(
            columns,
            all,
            compaction,
            Burials::Recorded,
            &mut w.compact_memo,
        );
        debug_assert!(held);
    }
    let data = TileData::of(columns, note);
    w.columns = all_columns;
    (data, captured)
}

/// A block of a tile's columns, and the events to apply to it (see [`evaluate_tile`]).
struct Block<'a> {
    grid: &'a Grid,
    /// The tile's columns.
    cols: TileColumns,
    b: TileColumns,
    /// The rectangle spanned by the block's column centres.
    rect: &'a Rect,
    run: &'a [(usize, &'a Imprint, TileImprint)],
    /// The compaction setting and laws in its irreversible mode.
    track: Option<&'a (Compaction, LayerLaws)>,
}

impl Block<'_> {
    /// The ranges of the tile's columns (row by row) that are the block's rows.
    fn rows(&self) -> impl Iterator<Item = std::ops::Range<usize>> + use<> {
        let (cols, b) = (self.cols, self.b);
        let (width, bw) = (cols.width() as usize, b.width() as usize);
        (b.j0..b.j1).map(move |j| {
            let first = (j - cols.j0) as usize * width + (b.i0 - cols.i0) as usize;
            first..first + bw
        })
    }

    /// Applies the events to the block's columns, in time order; in the irreversible mode of
    /// compaction the burials are bounded or recorded before each erosion.
    #[inline(always)]
    fn apply(&self, columns: &mut [Column], w: &mut Scratch, burials: Burials) {
        let (cols, b, track) = (self.cols, self.b, self.track);
        let athy = |id: LayerId| track.and_then(|(_, layers)| layers.get(&id).copied());
        let bw = b.width() as usize;
        let values = &mut w.values[..b.count()];
        w.block.set_block(self.grid, b);
        for (_, imprint, t) in self.run {
            if !imprint.block_values(cols, b, self.rect, t, &w.tables, &mut w.block, values) {
                continue;
            }
            for (row, row_values) in self.rows().zip(values.chunks_exact(bw)) {
                for (c, &v) in columns[row].iter_mut().zip(row_values) {
                    imprint.apply_to(v, c, |c| {
                        if let Some((setting, _)) = track {
                            deepen_burials(c, &athy, setting, burials, &mut w.burial_memo);
                        }
                    });
                }
            }
        }
    }

    /// Where bounded burials did not settle the block's compaction: the block is evaluated
    /// again from the start (not from a tail: empty, or displaced from the stage before a
    /// fault), recording them. What the memos hold is only good for one way of keeping
    /// burials, before and after.
    #[inline(never)]
    fn again(
        &self,
        start: Start<'_>,
        columns: &mut [Column],
        w: &mut Scratch,
        compaction: &(Compaction, LayerLaws),
    ) {
        w.burial_memo.clear();
        w.compact_memo.clear();
        match start.before {
            Some((fault, pre)) => displaced(self.grid, fault, pre, start.tile, self.b, columns),
            None => {
                for row in self.rows() {
                    for c in &mut columns[row] {
                        c.clear();
                    }
                }
            }
        }
        self.apply(columns, w, Burials::Recorded);
        let held = compact_columns(
            columns,
            self.rows(),
            compaction,
            Burials::Recorded,
            &mut w.compact_memo,
        );
        debug_assert!(held, "recorded burials always settle compaction");
        w.burial_memo.clear();
        w.compact_memo.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::event::{EventKind, Fault, Layer};
    use crate::stroke::Stroke;
    use crate::{Grid, MaterialId};

    /// What is noted while a stage's columns are written is what reading them gives: the
    /// highest top, and two intervals in a row of one layer where a slab between them is too
    /// thin for `f32`, or none.
    #[test]
    fn what_is_noted_is_what_is_read() {
        use crate::column::ColumnLayer;
        let layer = |event: u32| ColumnLayer {
            id: LayerId {
                event: EventUid(event),
                step: 0,
            },
            water: false,
        };
        let column = |deposits: &[(f64, u32)]| {
            let mut c = Column::new();
            for &(t, event) in deposits {
                c.deposit(t, layer(event));
            }
            c
        };
        let distinct = [
            column(&[(3.0, 1), (2.0, 2)]),
            column(&[(7.5, 2)]),
            Column::new(),
        ];
        let rounded = [
            column(&[(1000.0, 1), (1e-9, 2), (4.0, 1)]),
            column(&[(1.0, 3)]),
        ];
        for columns in [&distinct[..], &rounded[..], &[Column::new()][..]] {
            let (noted, read) = (TileData::of(columns, true), TileData::of(columns, false));
            assert_eq!(noted, read);
            assert_eq!(noted.0.repeats.get(), Some(&read.repeats()));
            assert_eq!(noted.0.highest.get(), Some(&read.highest_top()));
        }
        assert!(!TileData::of(&distinct, true).repeats());
        assert_eq!(TileData::of(&distinct, true).highest_top(), 7.5);
        assert!(TileData::of(&rounded, true).repeats());
    }

    /// Tiles the fault leaves alone keep the stage's buffers: all but the row of tiles its
    /// surface crosses (and where its hanging wall lies, south of it) here.
    #[test]
    fn tiles_beneath_the_fault_surface_are_shared() {
        let grid = Grid {
            columns: [128, 128],
            size_m: [1000.0, 1000.0, 400.0],
        };
        let mut scene = Scene::new(grid, crate::material::palette_of(&["sandstone", "shale"]));
        for k in 0..6 {
            scene.push(
                None,
                EventKind::Layer(Layer {
                    thickness_m: 20.0,
                    material: MaterialId(k % 2),
                }),
            );
        }
        let k = 60f64.to_radians().tan();
        scene.push(
            None,
            EventKind::Fault(Fault {
                trace: Stroke::from_xy(&[[0.0, 170.0], [1000.0, 170.0]]),
                profile: vec![[-2000.0, 60.0 + 2000.0 * k], [2000.0, 60.0 - 2000.0 * k]],
                slip_m: [0.0, -30.0],
                taper: false,
            }),
        );
        let model = Model::new(scene).unwrap();
        let shared: Vec<bool> = model
            .tiles
            .iter()
            .zip(&model.stages[0].tiles)
            .map(|(a, b)| Arc::ptr_eq(&a.0, &b.0))
            .collect();
        // Tiles are 250 m a side: the trace runs through the southern row, and 80 m north of
        // it the surface is 140 m above the 120 m of layers.
        assert_eq!(
            shared,
            [[false; 4], [true; 4], [true; 4], [true; 4]].concat()
        );
        // Told from the tiles' highest tops alone where every source lies inside the grid:
        // not along the northern edge, whose hanging wall would come from beyond it.
        let fault = model.plan.fault(6).unwrap();
        let pre = &model.stages[0].tiles;
        let sure: Vec<bool> = (0..16)
            .map(|t| surely_above(&grid, fault, pre, TileId(t)))
            .collect();
        assert_eq!(
            sure,
            [[false; 4], [true; 4], [true; 4], [false; 4]].concat()
        );
        // The lowest over whole tiles is no higher than the surface at any column they hold,
        // and over the southern row (the trace's), the lowest there.
        let field = &fault.field;
        let exact = |i: std::ops::Range<u32>, j: std::ops::Range<u32>| {
            j.flat_map(|j| {
                i.clone()
                    .map(move |i| field.elevation[(j * 128 + i) as usize])
            })
            .fold(f32::INFINITY, f32::min)
        };
        for (i, j) in [(0..128, 0..128), (40..41, 70..90), (3..60, 100..128)] {
            let low = field.lowest_over(&grid, i.clone(), j.clone());
            assert!(low <= exact(i.clone(), j.clone()), "{i:?} {j:?}");
        }
        assert_eq!(
            field.lowest_over(&grid, 0..128, 0..32),
            exact(0..128, 0..32)
        );
        assert_eq!(field.lowest_over(&grid, 5..5, 0..10), f32::INFINITY);
    }

    /// A surface a few decimetres beneath the top everywhere still moves what lies above it:
    /// no tile is left alone, and every column is the literal evaluator's.
    #[test]
    fn a_surface_just_beneath_the_top_moves_what_lies_above_it() {
        let grid = Grid {
            columns: [64, 64],
            size_m: [640.0, 640.0, 100.0],
        };
        let mut scene = Scene::new(grid, crate::material::palette_of(&["sandstone", "shale"]));
        for k in 0..3 {
            scene.push(
                None,
                EventKind::Layer(Layer {
                    thickness_m: 10.0,
                    material: MaterialId(k % 2),
                }),
            );
        }
        // Between 29.14 and 29.86 m over the box, under a top at 30 m; a slip of 100 m along
        // its dip lifts or lowers the hanging wall by about 0.11 m.
        scene.push(
            None,
            EventKind::Fault(Fault {
                trace: Stroke::from_xy(&[[0.0, 320.0], [640.0, 320.0]]),
                profile: vec![[-400.0, 29.05], [400.0, 29.95]],
                slip_m: [0.0, 100.0],
                taper: false,
            }),
        );
        let model = Model::new(scene.clone()).unwrap();
        let literal = crate::baseline::evaluate(&scene).unwrap();
        let mut moved = 0;
        for j in 0..64 {
            for i in 0..64 {
                let column = model.column(i, j);
                assert_eq!(column, literal[(j * 64 + i) as usize], "column ({i}, {j})");
                moved += usize::from(column.last().is_some_and(|iv| (iv.top - 30.0).abs() > 0.05));
            }
        }
        assert!(moved > 64 * 32, "{moved} columns moved");
    }
}
