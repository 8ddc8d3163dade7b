//! The evaluation plan: a validated scene with its events prepared, what an edit changes
//! (the dirty tiles, the faults whose slip alone moved), and the stages faults split the events
//! into (`docs/design.md`, "Faults", "Stages", and "Incremental evaluation"). The CPU
//! [`Model`](crate::Model) and the GPU engine both evaluate by it, stage by stage.

use std::collections::HashMap;
use std::ops::Range;
use std::sync::Arc;

use rayon::prelude::*;

use crate::compaction::{Compaction, LayerLaws};
use crate::error::Error;
use crate::event::EventUid;
use crate::geometry::Rect;
use crate::grid::{Grid, TileId, TileSet};
use crate::imprint::{Prepared, PreparedFault};
use crate::scene::Scene;

/// One stage of the evaluation: the events between two faults, started from the columns
/// just before the first of them, displaced by it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Stage {
    /// 0 for the events before the first fault; `k` for those after the `k`-th fault.
    pub(crate) index: usize,
    /// The stage's events, indices into the scene's events (the fault itself excluded).
    pub(crate) events: Range<usize>,
    /// The index of the fault that starts the stage (none for stage 0).
    pub(crate) after_fault: Option<usize>,
    /// The last stage: its columns are the model's, compacted at its end when asked.
    pub(crate) last: bool,
}

impl Stage {
    /// The stage before this one, whose stored columns the fault displaces.
    pub(crate) fn before(&self) -> Option<usize> {
        self.index.checked_sub(1)
    }

    /// Grows `dirty` (the tiles whose input changed) by what the fault that starts the stage
    /// carries: the tiles its hanging wall slides to, and, when only its slip moved (from
    /// `moved_faults`), the tiles whose columns the slip moves, found with `highest`, the
    /// highest column top before the fault (asked only then).
    pub(crate) fn grow_dirty<E>(
        grid: &Grid,
        fault: &PreparedFault,
        uid: EventUid,
        dirty: &mut TileSet,
        moved_faults: &[(EventUid, [f64; 2])],
        highest: impl FnOnce() -> Result<f32, E>,
    ) -> Result<(), E> {
        let reached = reads_from(grid, fault, dirty);
        dirty.union_with(&reached);
        if let Some((_, old)) = moved_faults.iter().find(|(u, _)| *u == uid) {
            dirty.union_with(&hanging_tiles(grid, fault, *old, highest()?));
        }
        Ok(())
    }
}

/// A validated scene with its events prepared for evaluation, and the knowledge of which
/// tiles an edit can change. Shared by the CPU [`Model`] and the GPU engine.
#[derive(Clone, Debug)]
pub(crate) struct Plan {
    pub(crate) scene: Scene,
    pub(crate) prepared: Vec<Arc<Prepared>>,
    /// The compaction setting (when on) and how each layer compacts.
    pub(crate) compaction: Option<(Compaction, LayerLaws)>,
}

/// The compaction setting when it does something, with each layer's parameters.
fn compaction_plan(scene: &Scene) -> Option<(Compaction, LayerLaws)> {
    let setting = scene.compaction.filter(|c| c.strength > 0.0)?;
    let layers = scene
        .layers()
        .into_iter()
        .filter_map(|l| scene.material(l.material).compaction().map(|a| (l.id, a)))
        .collect();
    Some((setting, layers))
}

/// The events of a new scene compared with the plan's.
struct Compared {
    prepared: Vec<Arc<Prepared>>,
    /// The reach of the events added or edited.
    dirty: TileSet,
    moved_faults: Vec<(EventUid, [f64; 2])>,
    /// Old and new index of each event in both scenes, in the new order.
    survivors: Vec<(usize, usize)>,
}

/// What a new scene changes.
pub(crate) struct Change {
    /// Tiles to evaluate again.
    pub(crate) dirty: TileSet,
    /// The grid changed: every tile is new.
    pub(crate) regrid: bool,
    /// Faults whose slip alone changed, with their slip before: the tiles they change are
    /// found from the columns they displace (see [`hanging_tiles`]), not from the plan.
    pub(crate) moved_faults: Vec<(EventUid, [f64; 2])>,
}

impl Plan {
    /// Validates and prepares a scene.
    pub(crate) fn new(scene: Scene) -> Result<Plan, Error> {
        scene.validate()?;
        let prepared = scene
            .events
            .par_iter()
            .map(|e| Arc::new(Prepared::new(e, &scene.materials, &scene.grid)))
            .collect();
        let compaction = compaction_plan(&scene);
        Ok(Plan {
            scene,
            prepared,
            compaction,
        })
    }

    /// Takes an edited scene and returns the tiles the difference can change: the old and new
    /// influence of every event that was added, deleted or edited, and of every event that
    /// moved in time order. On error the plan is unchanged.
    pub(crate) fn update(&mut self, scene: Scene) -> Result<Change, Error> {
        scene.validate()?;
        if self.must_rebuild(&scene) {
            let regrid = scene.grid != self.scene.grid;
            *self = Plan::new(scene)?;
            return Ok(Change {
                dirty: TileSet::all(&self.scene.grid),
                regrid,
                moved_faults: Vec::new(),
            });
        }
        let compared = self.compare_events(&scene);
        let mut dirty = compared.dirty;
        dirty.union_with(&self.deleted_reach(&scene));
        dirty.union_with(&self.reordered_reach(&compared.prepared, &compared.survivors));
        // A change of how the scene compacts (its setting, or a layer's law while it is on)
        // changes every column, but none of the events as prepared.
        if self.compaction_changed(&scene) {
            dirty = TileSet::all(&scene.grid);
        }
        self.compaction = compaction_plan(&scene);
        self.scene = scene;
        self.prepared = compared.prepared;
        Ok(Change {
            dirty,
            regrid: false,
            moved_faults: compared.moved_faults,
        })
    }

    /// True when an edit changes what every prepared event depends on: the grid, or which
    /// materials are water (the prepared events carry water flags). Then everything is
    /// prepared and evaluated anew.
    fn must_rebuild(&self, scene: &Scene) -> bool {
        let pairs = || self.scene.materials.iter().zip(&scene.materials);
        let water_changed = pairs().any(|(a, b)| a.is_water() != b.is_water());
        scene.grid != self.scene.grid || water_changed
    }

    /// True when an edit changes how the columns compact: the setting, or how a layer
    /// compacts while it is on.
    fn compaction_changed(&self, scene: &Scene) -> bool {
        scene.compaction != self.scene.compaction
            || (scene.compaction.is_some()
                && self
                    .scene
                    .materials
                    .iter()
                    .zip(&scene.materials)
                    .any(|(a, b)| a.compaction() != b.compaction()))
    }

    /// The new scene's events prepared (reusing what did not change), the reach of those
    /// added or edited, the faults whose slip alone changed, and the surviving events' old and
    /// new positions.
    fn compare_events(&self, scene: &Scene) -> Compared {
        let grid = scene.grid;
        let old: HashMap<EventUid, (usize, &Arc<Prepared>)> = self
            .scene
            .events
            .iter()
            .zip(&self.prepared)
            .enumerate()
            .map(|(i, (e, p))| (e.uid, (i, p)))
            .collect();
        let mut out = Compared {
            prepared: Vec::with_capacity(scene.events.len()),
            dirty: TileSet::empty(&grid),
            moved_faults: Vec::new(),
            survivors: Vec::new(),
        };
        for (new_index, event) in scene.events.iter().enumerate() {
            let old_event = old
                .get(&event.uid)
                .map(|&(i, p)| (i, &self.scene.events[i], p));
            let p = match old_event {
                Some((_, e, p)) if e == event => Arc::clone(p),
                Some((_, _, p)) => {
                    let fresh =
                        Arc::new(Prepared::reusing(event, &scene.materials, &grid, Some(p)));
                    match (&p.fault, &fresh.fault) {
                        // The same surface with another slip: the model finds the tiles.
                        (Some(old), Some(new))
                            if Arc::ptr_eq(&old.field, &new.field)
                                && old.surface.same_surface(&new.surface) =>
                        {
                            out.moved_faults.push((event.uid, old.surface.slip()));
                        }
                        _ => out
                            .dirty
                            .union_with(&Prepared::changed_tiles(&grid, p, &fresh)),
                    }
                    fresh
                }
                None => {
                    let fresh = Arc::new(Prepared::new(event, &scene.materials, &grid));
                    out.dirty.union_with(&fresh.influence(&grid));
                    fresh
                }
            };
            if let Some((old_index, _, _)) = old_event {
                out.survivors.push((old_index, new_index));
            }
            out.prepared.push(p);
        }
        out
    }

    /// The reach of the events the new scene no longer has.
    fn deleted_reach(&self, scene: &Scene) -> TileSet {
        let grid = scene.grid;
        let new_uids: std::collections::HashSet<EventUid> =
            scene.events.iter().map(|e| e.uid).collect();
        let mut dirty = TileSet::empty(&grid);
        for (e, p) in self.scene.events.iter().zip(&self.prepared) {
            if !new_uids.contains(&e.uid) {
                dirty.union_with(&p.influence(&grid));
            }
        }
        dirty
    }

    /// The old and new reach of the events that moved in time order: those outside a longest
    /// run that kept its relative order (any two events that swapped places include at least
    /// one of them).
    fn reordered_reach(&self, prepared: &[Arc<Prepared>], survivors: &[(usize, usize)]) -> TileSet {
        let grid = self.scene.grid;
        let order: Vec<usize> = survivors.iter().map(|&(o, _)| o).collect();
        let kept = longest_increasing(&order);
        let mut dirty = TileSet::empty(&grid);
        for (k, &(old_index, new_index)) in survivors.iter().enumerate() {
            if !kept[k] {
                dirty.union_with(&self.prepared[old_index].influence(&grid));
                dirty.union_with(&prepared[new_index].influence(&grid));
            }
        }
        dirty
    }

    /// The uids of the scene's faults, in time order: one stored stage of columns each.
    pub(crate) fn fault_uids(&self) -> Vec<EventUid> {
        self.fault_indices()
            .into_iter()
            .map(|k| self.scene.events[k].uid)
            .collect()
    }

    fn fault_indices(&self) -> Vec<usize> {
        self.prepared
            .iter()
            .enumerate()
            .filter(|(_, p)| p.fault.is_some())
            .map(|(k, _)| k)
            .collect()
    }

    /// The stages the faults split the events into, in order; one more than there are
    /// faults.
    pub(crate) fn stages(&self) -> Vec<Stage> {
        let faults = self.fault_indices();
        (0..=faults.len())
            .map(|index| {
                let after_fault = index.checked_sub(1).map(|s| faults[s]);
                let first = after_fault.map_or(0, |k| k + 1);
                let end = faults.get(index).copied().unwrap_or(self.prepared.len());
                Stage {
                    index,
                    events: first..end,
                    after_fault,
                    last: index == faults.len(),
                }
            })
            .collect()
    }

    /// The prepared fault at event `index`.
    pub(crate) fn fault(&self, index: usize) -> Option<&PreparedFault> {
        self.prepared.get(index).and_then(|p| p.fault.as_ref())
    }
}

/// The tiles a fault's output changes when its input changes in `dirty`: each dirty tile
/// and the tiles its content slides to (anywhere between no slip and the full slip).
pub(crate) fn reads_from(grid: &Grid, fault: &PreparedFault, dirty: &TileSet) -> TileSet {
    let mut out = TileSet::empty(grid);
    if fault.surface.is_inactive() {
        return out;
    }
    let [vx, vy] = fault.surface.slip();
    let [dx, dy] = grid.cell_size_m();
    for tile in dirty.iter() {
        let r = grid.tile_rect(tile);
        let moved = Rect::new(
            [r.min[0] + vx, r.min[1] + vy],
            [r.max[0] + vx, r.max[1] + vy],
        );
        out.union_with(&grid.tiles_touching(&r.union(&moved).grown(dx.max(dy))));
    }
    out
}

/// The tiles whose columns a fault moves with its slip now or with `old_slip`: all but those
/// where the surface lies above `highest` (the highest column top of the stage before it),
/// over the tile and everywhere its hanging wall could come from (there it displaces
/// nothing).
pub(crate) fn hanging_tiles(
    grid: &Grid,
    fault: &PreparedFault,
    old_slip: [f64; 2],
    highest: f32,
) -> TileSet {
    let [nx, ny] = grid.columns;
    let [dx, dy] = grid.cell_size_m();
    let span = Rect::new(grid.column_center(0, 0), grid.column_center(nx - 1, ny - 1));
    let new = fault.surface.slip();
    // Tile by tile, in parallel.
    let moved = (0..grid.tile_count()).into_par_iter().filter(|&k| {
        let tile = TileId(k as u32);
        let r = grid.tile_rect(tile);
        let shifted = |v: [f64; 2]| {
            Rect::new(
                [r.min[0] - v[0], r.min[1] - v[1]],
                [r.max[0] - v[0], r.max[1] - v[1]],
            )
        };
        let footprint = r
            .union(&shifted(new))
            .union(&shifted(old_slip))
            .grown(dx.max(dy));
        let range = |lo: f64, hi: f64, d: f64, n: u32| {
            let a = ((lo / d - 0.5).ceil().max(0.0) as u32).min(n);
            let b = (((hi / d - 0.5).floor() + 1.0).max(0.0) as u32).min(n);
            a..b
        };
        let (ii, jj) = (
            range(footprint.min[0], footprint.max[0], dx, nx),
            range(footprint.min[1], footprint.max[1], dy, ny),
        );
        // Beyond the column centres the hanging wall's source is taken from the surface
        // itself: it is sampled there, a cell apart, with the steepest slope as margin.
        let outside = footprint.min[0] < span.min[0]
            || footprint.min[1] < span.min[1]
            || footprint.max[0] > span.max[0]
            || footprint.max[1] > span.max[1];
        let mut margin = 0.01;
        if outside {
            margin += fault.surface.max_slope() * dx.hypot(dy);
        }
        let limit = f64::from(highest) + margin;
        // Where the surface's lowest over the tiles under the footprint lies above the limit,
        // so does the surface at every centre in it.
        if !outside && f64::from(fault.field.lowest_over(grid, ii.clone(), jj.clone())) > limit {
            return false;
        }
        // The surface at every column centre in the footprint, until one lies at the limit
        // or below.
        for j in jj {
            for i in ii.clone() {
                if f64::from(fault.field.elevation[(j * nx + i) as usize]) <= limit {
                    return true;
                }
            }
        }
        if outside {
            let steps = |lo: f64, hi: f64, d: f64| ((hi - lo) / d).ceil().max(1.0) as u32;
            let (sx, sy) = (
                steps(footprint.min[0], footprint.max[0], dx),
                steps(footprint.min[1], footprint.max[1], dy),
            );
            for b in 0..=sy {
                for a in 0..=sx {
                    let p = [
                        footprint.min[0]
                            + (footprint.max[0] - footprint.min[0]) * f64::from(a) / f64::from(sx),
                        footprint.min[1]
                            + (footprint.max[1] - footprint.min[1]) * f64::from(b) / f64::from(sy),
                    ];
                    let within = (span.min[0]..=span.max[0]).contains(&p[0])
                        && (span.min[1]..=span.max[1]).contains(&p[1]);
                    if !within && fault.surface.elevation(p) <= limit {
                        return true;
                    }
                }
            }
        }
        false
    });
    let mut out = TileSet::empty(grid);
    for k in moved.collect::<Vec<_>>() {
        out.insert(TileId(k as u32));
    }
    out
}

/// Marks a longest strictly increasing subsequence of `values` (patience sorting).
fn longest_increasing(values: &[usize]) -> Vec<bool> {
    let mut tails: Vec<usize> = Vec::new(); // index into values of the smallest tail per length
    let mut parent: Vec<Option<usize>> = vec![None; values.len()];
    for (k, &v) in values.iter().enumerate() {
        let pos = tails.partition_point(|&t| values[t] < v);
        parent[k] = pos.checked_sub(1).map(|p| tails[p]);
        if pos == tails.len() {
            tails.push(k);
        } else {
            tails[pos] = k;
        }
    }
    let mut keep = vec![false; values.len()];
    let mut cursor = tails.last().copied();
    while let Some(k) = cursor {
        keep[k] = true;
        cursor = parent[k];
    }
    keep
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn longest_increasing_run() {
        let keep = longest_increasing(&[0, 3, 1, 2, 4]);
        assert_eq!(keep, vec![true, false, true, true, true]);
        assert_eq!(longest_increasing(&[]), Vec::<bool>::new());
        assert_eq!(
            longest_increasing(&[2, 1, 0])
                .iter()
                .filter(|&&k| k)
                .count(),
            1
        );
    }
}
