//! One column of the model: an ascending list of intervals, and the column semantics that
//! build it event by event (`docs/design.md`, "Column semantics (normative)").

use crate::compaction::{Athy, Compaction, CompactionMode};
use crate::event::EventUid;

/// Which layer an interval belongs to: the event that made it and the step of a sequence.
/// A column may hold the same layer more than once (a reverse fault repeats the section).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct LayerId {
    /// The event.
    pub event: EventUid,
    /// The step of a sequence (0 for other events).
    pub step: u16,
}

/// Interval flag: the interval is water (deposits sink beneath it; drawn translucent).
pub const FLAG_WATER: u16 = 1;

/// One evaluated interval of a column: the layer from the top of the interval below (or the
/// floor) up to `top`. Stored compactly in `f32`; the evaluation itself runs in `f64`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Interval {
    /// Height of the top of the interval above the floor, metres.
    pub top: f32,
    /// The uid of the event that made the layer.
    pub event: u32,
    /// The step of a sequence.
    pub step: u16,
    /// Flags such as [`FLAG_WATER`].
    pub flags: u16,
}

impl Interval {
    /// The layer of the interval.
    pub fn layer(&self) -> LayerId {
        LayerId {
            event: EventUid(self.event),
            step: self.step,
        }
    }

    /// True for water.
    pub fn is_water(&self) -> bool {
        self.flags & FLAG_WATER != 0
    }

    /// Its layer and whether it is water, as one key: two intervals in a row with the same
    /// key are one slab to a column built from them (a fault's displacement merges them).
    pub(crate) fn layer_key(&self) -> (u32, u16, u16) {
        (self.event, self.step, self.flags & FLAG_WATER)
    }

    /// The same interval with its bits, for exact comparisons (`top` compared by bits).
    pub fn bits(&self) -> (u32, u32, u16, u16) {
        (self.top.to_bits(), self.event, self.step, self.flags)
    }
}

/// The intervals of a stored column paired with their bottoms, bottom to top.
pub fn with_bottoms(intervals: &[Interval]) -> impl Iterator<Item = (f32, &Interval)> {
    let mut bottom = 0.0f32;
    intervals.iter().map(move |iv| {
        let b = bottom;
        bottom = iv.top;
        (b, iv)
    })
}

/// The smallest relative value that deposits or erodes (0.1 mm): the feather edges of areas
/// and rivers, thinner than this, leave no sliver. Where the floor is bare such a sliver would
/// matter: under a fault raising the hanging wall from below the floor, the lowest layer
/// continues downwards. The GPU engine's `f32` agrees with the CPU's `f64` far above this,
/// and not near zero.
pub const MIN_EFFECT_M: f64 = 1e-4;

/// The layer an event step deposits or fills a column with, and whether it is water.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ColumnLayer {
    /// The layer.
    pub id: LayerId,
    /// Whether its material is water.
    pub water: bool,
}

/// A slab's layer in one word, laid out as an [`Interval`]'s fields after its top: the event
/// in the low 32 bits, then the step, then the flags ([`FLAG_WATER`]). Comparing two is one
/// comparison, and a slab is 16 bytes: the columns of a tile being evaluated stream through
/// the caches, and their size is what evaluation waits for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Key(u64);

impl Key {
    #[inline]
    fn of(layer: ColumnLayer) -> Key {
        let flags = if layer.water { FLAG_WATER } else { 0 };
        Key(u64::from(layer.id.event.0) | u64::from(layer.id.step) << 32 | u64::from(flags) << 48)
    }

    /// The layer of a stored interval (of its flags, only whether it is water).
    #[inline]
    fn of_interval(iv: &Interval) -> Key {
        Key(u64::from(iv.event) | u64::from(iv.step) << 32 | u64::from(iv.flags & FLAG_WATER) << 48)
    }

    #[inline]
    fn water(self) -> bool {
        (self.0 >> 48) as u16 & FLAG_WATER != 0
    }

    #[inline]
    fn id(self) -> LayerId {
        LayerId {
            event: EventUid(self.0 as u32),
            step: (self.0 >> 32) as u16,
        }
    }

    #[inline]
    fn layer(self) -> ColumnLayer {
        ColumnLayer {
            id: self.id(),
            water: self.water(),
        }
    }

    /// The interval of this layer up to `top`.
    #[inline]
    fn interval(self, top: f32) -> Interval {
        Interval {
            top,
            event: self.0 as u32,
            step: (self.0 >> 32) as u16,
            flags: (self.0 >> 48) as u16,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Slab {
    top: f64,
    key: Key,
}

const _: () = assert!(size_of::<Slab>() == 16);

impl Slab {
    #[inline]
    fn new(top: f64, layer: ColumnLayer) -> Slab {
        Slab {
            top,
            key: Key::of(layer),
        }
    }
}

/// A column being evaluated, in `f64`. Every interval has positive thickness.
#[derive(Clone, Debug, Default)]
pub struct Column {
    slabs: Vec<Slab>,
    /// Per slab from the floor, the deepest its top has lain below the sediment surface
    /// (compacted metres), recorded before erosions when compaction is irreversible. Slabs
    /// past its end have never been buried (0): without compaction it stays empty.
    burial: Vec<f64>,
}

impl PartialEq for Column {
    fn eq(&self, other: &Column) -> bool {
        self.slabs == other.slabs
            && (0..self.slabs.len()).all(|k| self.burial_of(k) == other.burial_of(k))
    }
}

/// A tile's columns kept in full precision (their burial is not kept: the model keeps these
/// only while nothing compacts, when burial is never recorded): what the model keeps of every
/// column just before the last event, so that redrawing that event evaluates only it
/// ([`crate::Model::keep_tail`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct FullColumns {
    offsets: Vec<u32>,
    tops: Vec<f64>,
    layers: Vec<Key>,
}

impl FullColumns {
    /// The columns as they are.
    pub(crate) fn capture(columns: &[Column]) -> FullColumns {
        let count = columns.iter().map(Column::len).sum();
        let mut out = FullColumns {
            offsets: Vec::with_capacity(columns.len() + 1),
            tops: Vec::with_capacity(count),
            layers: Vec::with_capacity(count),
        };
        out.offsets.push(0);
        for c in columns {
            debug_assert!(c.burial.iter().all(|&b| b == 0.0), "burial is not kept");
            out.tops.extend(c.slabs.iter().map(|s| s.top));
            out.layers.extend(c.slabs.iter().map(|s| s.key));
            out.offsets.push(out.tops.len() as u32);
        }
        out
    }

    /// Puts the columns back, exactly as captured.
    pub(crate) fn restore(&self, columns: &mut [Column]) {
        for (k, c) in columns.iter_mut().enumerate() {
            let range = self.offsets[k] as usize..self.offsets[k + 1] as usize;
            c.clear();
            c.slabs.extend(
                self.tops[range.clone()]
                    .iter()
                    .zip(&self.layers[range])
                    .map(|(&top, &key)| Slab { top, key }),
            );
        }
    }

    /// Bytes held.
    pub(crate) fn heap_bytes(&self) -> usize {
        self.offsets.capacity() * size_of::<u32>()
            + self.tops.capacity() * size_of::<f64>()
            + self.layers.capacity() * size_of::<Key>()
    }
}

/// The thickness `t0` metres of sediment (as deposited at the surface) has with its top at
/// `depth`, with the change scaled by `strength` (never below a hundredth of `t0`).
fn compacted(t0: f64, athy: Option<Athy>, depth: f64, strength: f64) -> f64 {
    match athy {
        None => t0,
        Some(a) => {
            let t = a.compacted_thickness(t0, depth);
            (t0 + strength * (t - t0)).max(0.01 * t0)
        }
    }
}

/// What a column's `burial` holds, in the irreversible mode of compaction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Burials {
    /// Each slab's deepest burial, recorded before each erosion ([`Column::record_burial`]).
    Recorded,
    /// A bound on it, cheap to keep: the deepest burial in sketched metres
    /// ([`Column::bound_burial`]). A slab is never thicker than it was deposited, so its
    /// recorded burial would be no deeper than the bound. Where every slab's bound is no
    /// deeper than the slab lies at the end, no record would have made it compact for more
    /// than its depth then, and the column compacts as with the records, bit for bit;
    /// elsewhere the records are needed.
    Bounded,
}

/// True when a slab with its burial bounded by `bound` (sketched metres) and its top at
/// `depth` (compacted metres) now compacts for `depth`, whatever its record would have been:
/// the record is at most the bound, and the bound, with a margin far wider than the rounding
/// of the sums, is no deeper than `depth`.
fn bound_holds(bound: f64, depth: f64) -> bool {
    bound == 0.0 || bound * (1.0 + 1e-9) + 1e-9 <= depth
}

/// What compacting the last column worked out, slab by slab from its top: a column that
/// begins like it, the same layers of the same thicknesses at the same depths down to some
/// slab, takes those slabs' thicknesses instead of solving for them again. Neighbouring
/// columns away from a stroke's reach are alike from the top down, and their compaction is
/// the same arithmetic on the same numbers, so the result is bit for bit that of solving.
///
/// Only valid for one compaction setting and one set of layer laws: clear it whenever they
/// may differ (a new tile or a new scene).
#[derive(Clone, Debug, Default)]
pub(crate) struct SlabMemo {
    /// The last column's sediment slabs from the top: thickness and depth as bits, layer,
    /// and the thickness worked out.
    slabs: Vec<(u64, u64, LayerId, f64)>,
    /// Scratch for [`Column::compact`].
    thickness: Vec<f64>,
    /// The last column [`Column::compact`] was given, as it was given, and its tops after:
    /// a column the same to the bit takes them whole.
    column: Vec<Slab>,
    burial: Vec<f64>,
    compacted: Vec<f64>,
    /// Whether that column's bounded burials were all no deeper than its slabs at the end
    /// (what [`Column::compact`] answered for it).
    held: bool,
}

/// One column's walk down a [`SlabMemo`].
pub(crate) struct MemoWalk<'a> {
    memo: &'a mut SlabMemo,
    at: usize,
    alike: bool,
}

impl SlabMemo {
    /// Forgets everything.
    pub(crate) fn clear(&mut self) {
        self.slabs.clear();
        self.column.clear();
        self.burial.clear();
        self.compacted.clear();
    }

    fn walk(&mut self) -> MemoWalk<'_> {
        MemoWalk {
            memo: self,
            at: 0,
            alike: true,
        }
    }
}

impl MemoWalk<'_> {
    /// The thickness of the next sediment slab down: the last column's while this column has
    /// been like it from the top, else `solve`'s.
    fn next(&mut self, t0: f64, depth: f64, id: LayerId, solve: impl FnOnce() -> f64) -> f64 {
        let key = (t0.to_bits(), depth.to_bits(), id);
        let slabs = &mut self.memo.slabs;
        if self.alike
            && let Some(&(a, b, c, t)) = slabs.get(self.at)
            && (a, b, c) == key
        {
            self.at += 1;
            return t;
        }
        self.alike = false;
        let t = solve();
        slabs.truncate(self.at);
        slabs.push((key.0, key.1, key.2, t));
        self.at += 1;
        t
    }

    /// The column is done: the memo now describes it.
    fn end(self) {
        self.memo.slabs.truncate(self.at);
    }
}

impl Column {
    /// An empty column.
    pub fn new() -> Self {
        Self::default()
    }

    /// Removes every interval, keeping the allocation.
    pub fn clear(&mut self) {
        self.slabs.clear();
        self.burial.clear();
    }

    /// The recorded burial of slab `k`.
    #[inline]
    fn burial_of(&self, k: usize) -> f64 {
        self.burial.get(k).copied().unwrap_or(0.0)
    }

    /// Height of the top of the column (0 when empty).
    pub fn top(&self) -> f64 {
        self.slabs.last().map_or(0.0, |s| s.top)
    }

    /// Height of the top of the column's sediment: its top, less the water lying on it.
    pub fn sediment_top(&self) -> f64 {
        self.slabs
            .iter()
            .rposition(|s| !s.key.water())
            .map_or(0.0, |k| self.slabs[k].top)
    }

    /// Number of intervals.
    pub fn len(&self) -> usize {
        self.slabs.len()
    }

    /// True when the column holds nothing.
    pub fn is_empty(&self) -> bool {
        self.slabs.is_empty()
    }

    /// The intervals bottom to top as `(bottom, top, layer)`.
    pub fn intervals(&self) -> impl Iterator<Item = (f64, f64, ColumnLayer)> + '_ {
        let mut bottom = 0.0;
        self.slabs.iter().map(move |s| {
            let b = bottom;
            bottom = s.top;
            (b, s.top, s.key.layer())
        })
    }

    /// Applies an event's relative value `r` (items 2-5 of the column semantics): `r > 0`
    /// deposits `layer`; `r < 0` erodes `|r|` from the top down and then fills what was
    /// actually removed with `layer`, if the event has a fill. Returns the thickness eroded.
    /// A value within [`MIN_EFFECT_M`] of zero does nothing.
    #[inline]
    pub fn apply(&mut self, r: f64, layer: Option<ColumnLayer>) -> f64 {
        debug_assert!(!r.is_nan());
        if r.abs() < MIN_EFFECT_M {
            0.0
        } else if r > 0.0 {
            if let Some(layer) = layer {
                self.deposit(r, layer);
            }
            0.0
        } else if r < 0.0 {
            self.erode_and_fill(-r, layer)
        } else {
            0.0
        }
    }

    /// Erodes `depth` and fills what was removed with `layer`, if any; returns what was removed.
    fn erode_and_fill(&mut self, depth: f64, layer: Option<ColumnLayer>) -> f64 {
        let removed = self.erode(depth);
        if let Some(layer) = layer
            && removed > 0.0
        {
            self.deposit(removed, layer);
        }
        removed
    }

    /// Deposits `thickness` of `layer`. A deposit that is not water sinks beneath the water at
    /// the top of the column: it goes below the water, which keeps its surface and shrinks by
    /// the deposited thickness, never below zero (item 5; Paper B, lakes and islands).
    #[inline]
    pub fn deposit(&mut self, thickness: f64, layer: ColumnLayer) {
        if thickness.is_nan() || thickness <= 0.0 {
            return;
        }
        // The common case: nothing to sink beneath.
        match self.slabs.last() {
            None => self.slabs.push(Slab::new(thickness, layer)),
            Some(last) if layer.water || !last.key.water() => {
                let top = last.top + thickness;
                self.slabs.push(Slab::new(top, layer));
            }
            Some(_) => self.sink(thickness, layer),
        }
    }

    /// Deposits beneath the water at the top of the column.
    #[cold]
    fn sink(&mut self, thickness: f64, layer: ColumnLayer) {
        let mut k = self.slabs.len();
        if !layer.water {
            while k > 0 && self.slabs[k - 1].key.water() {
                k -= 1;
            }
        }
        let floor = if k == 0 { 0.0 } else { self.slabs[k - 1].top };
        let top = floor + thickness;
        if k == self.slabs.len() {
            self.slabs.push(Slab::new(top, layer));
            return;
        }
        self.slabs.insert(k, Slab::new(top, layer));
        // The deposit and the water above it have never been buried.
        self.burial.truncate(k);
        // The water above keeps its surface: each water interval now starts at the deposit's
        // top at the lowest, and those the deposit displaced entirely are gone.
        let mut kept = k + 1;
        let mut below = top;
        for r in k + 1..self.slabs.len() {
            let s = self.slabs[r];
            if s.top > below {
                self.slabs[kept] = s;
                kept += 1;
                below = s.top;
            }
        }
        self.slabs.truncate(kept);
        debug_assert!(self.is_valid());
    }

    /// Erodes `depth` from the top down (item 3): the top interval thins, and when it is used
    /// up the next one below, and so on; nothing goes below the floor. Returns the thickness
    /// actually removed.
    pub fn erode(&mut self, depth: f64) -> f64 {
        if depth.is_nan() || depth <= 0.0 {
            return 0.0;
        }
        let top = self.top();
        let target = (top - depth).max(0.0);
        while let Some(last) = self.slabs.len().checked_sub(1) {
            let bottom = if last == 0 {
                0.0
            } else {
                self.slabs[last - 1].top
            };
            if bottom >= target {
                self.slabs.pop();
            } else {
                self.slabs[last].top = target.min(self.slabs[last].top);
                break;
            }
        }
        self.burial.truncate(self.slabs.len());
        debug_assert!(self.is_valid());
        top - target
    }

    /// Moves every interval up by `dz_m` (a fold; down where negative). The lowest layer goes
    /// on below the floor, so lifting the column thickens it from below; what moves below the
    /// floor is gone. The burial of each interval below the surface does not change.
    pub fn shift(&mut self, dz_m: f64) {
        if dz_m.is_nan() || dz_m == 0.0 {
            return;
        }
        for s in &mut self.slabs {
            s.top += dz_m;
        }
        let gone = self.slabs.iter().take_while(|s| s.top <= 0.0).count();
        self.slabs.drain(..gone);
        self.burial.drain(..gone.min(self.burial.len()));
        debug_assert!(self.is_valid());
    }

    /// Builds the column from its stored form, as putting each interval on top in turn with
    /// [`Column::push_top`] does (intervals in a row of one layer become one slab): what a
    /// fault that leaves the column alone makes of it.
    pub(crate) fn restore_stored(&mut self, intervals: &[Interval]) {
        self.clear();
        debug_assert!(intervals.first().is_none_or(|iv| iv.top > 0.0));
        debug_assert!(intervals.windows(2).all(|w| w[0].top < w[1].top));
        // Converted whole, then intervals in a row of one layer merged into the last of
        // them: a pass of comparisons where there are none, as there almost never are.
        self.slabs.extend(intervals.iter().map(|iv| Slab {
            top: f64::from(iv.top),
            key: Key::of_interval(iv),
        }));
        self.slabs.dedup_by(|later, kept| {
            let same = later.key == kept.key;
            if same {
                kept.top = later.top;
            }
            same
        });
    }

    /// Puts `layer` on top up to height `top` (fault displacement): nothing when `top` is not
    /// above the column's top; the top interval grows when it is the same layer.
    pub(crate) fn push_top(&mut self, top: f64, layer: ColumnLayer) {
        if top.is_nan() || top <= self.top() {
            return;
        }
        match self.slabs.last_mut() {
            Some(last) if last.key == Key::of(layer) => last.top = top,
            _ => self.slabs.push(Slab::new(top, layer)),
        }
    }

    /// Bounds, for irreversible compaction, how deep each slab's top lies now below the
    /// sediment surface by its depth in sketched metres, if deeper than before (called before
    /// erosions instead of [`Column::record_burial`]; see [`Burials::Bounded`]).
    pub(crate) fn bound_burial(&mut self) {
        self.deepen_burials(|t0, _, _| t0);
    }

    /// Records, for irreversible compaction, how deep each slab's top lies now below the
    /// sediment surface, in compacted metres, if deeper than before (called before erosions
    /// and at the end). `memo` holds what the column before worked out (see [`SlabMemo`]).
    pub(crate) fn record_burial(
        &mut self,
        athy: &dyn Fn(LayerId) -> Option<Athy>,
        setting: &Compaction,
        memo: &mut SlabMemo,
    ) {
        let mut walk = memo.walk();
        self.deepen_burials(|t0, burial, id| {
            walk.next(t0, burial, id, || {
                compacted(t0, athy(id), burial, setting.strength)
            })
        });
        walk.end();
    }

    /// Top down, each sediment slab's burial becomes the deeper of it and the depth of the
    /// slab's top now, the sum of what `thickness` gives the slabs above for their thickness
    /// as sketched, burial and layer.
    fn deepen_burials(&mut self, mut thickness: impl FnMut(f64, f64, LayerId) -> f64) {
        let mut z = 0.0;
        self.burial.resize(self.slabs.len(), 0.0);
        for k in (0..self.slabs.len()).rev() {
            let bottom = if k == 0 { 0.0 } else { self.slabs[k - 1].top };
            let s = &self.slabs[k];
            if s.key.water() {
                continue;
            }
            let burial = self.burial[k].max(z);
            self.burial[k] = burial;
            z += thickness(s.top - bottom, burial, s.key.id());
        }
    }

    /// Compacts the column (see [`crate::compaction`]): top down, each slab takes the
    /// thickness its solid thickness has at its burial (the deepest recorded in the
    /// irreversible mode, the current one in the elastic mode); the column is rebuilt from the
    /// floor. `memo` holds what the column before worked out (see [`SlabMemo`]).
    ///
    /// With the burials [`Burials::Bounded`], each slab compacts for its depth now, and the
    /// answer is whether every bound was no deeper than that depth: only then is the column
    /// what it would be with the burials recorded (otherwise it is to be evaluated again,
    /// recording them). Recorded burials always give `true`.
    pub(crate) fn compact(
        &mut self,
        athy: &dyn Fn(LayerId) -> Option<Athy>,
        setting: &Compaction,
        burials: Burials,
        memo: &mut SlabMemo,
    ) -> bool {
        // A column like the last one, to the bit, compacts as it did: the same arithmetic on
        // the same numbers (columns of a layer cake are all alike).
        let same = |a: &Slab, b: &Slab| a.top.to_bits() == b.top.to_bits() && a.key == b.key;
        let n = self.slabs.len();
        if memo.column.len() == n
            && n > 0
            && memo.burial.len() == self.burial.len()
            && memo
                .column
                .iter()
                .rev()
                .zip(self.slabs.iter().rev())
                .all(|(a, b)| same(a, b))
            && memo
                .burial
                .iter()
                .zip(&self.burial)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        {
            for (s, &top) in self.slabs.iter_mut().zip(&memo.compacted) {
                s.top = top;
            }
            return memo.held;
        }
        memo.column.clone_from(&self.slabs);
        memo.burial.clone_from(&self.burial);
        let mut held = true;
        // One pass does for the irreversible mode what recording the burial first and then
        // compacting would: each slab's depth is the deeper of its record and now.
        let mut thickness = std::mem::take(&mut memo.thickness);
        thickness.clear();
        thickness.resize(n, 0.0);
        let mut z = 0.0;
        let mut walk = memo.walk();
        for k in (0..n).rev() {
            let bottom = if k == 0 { 0.0 } else { self.slabs[k - 1].top };
            let s = self.slabs[k];
            let t0 = s.top - bottom;
            if s.key.water() {
                thickness[k] = t0;
                continue;
            }
            let depth = match (setting.mode, burials) {
                (CompactionMode::Elastic, _) => z,
                (CompactionMode::Irreversible, Burials::Recorded) => self.burial_of(k).max(z),
                (CompactionMode::Irreversible, Burials::Bounded) => {
                    held &= bound_holds(self.burial_of(k), z);
                    z
                }
            };
            let id = s.key.id();
            let t = walk.next(t0, depth, id, || {
                compacted(t0, athy(id), depth, setting.strength)
            });
            thickness[k] = t;
            z += t;
        }
        walk.end();
        let mut top = 0.0;
        for (s, t) in self.slabs.iter_mut().zip(thickness.iter()) {
            top += t;
            s.top = top;
        }
        memo.thickness = thickness;
        memo.compacted.clear();
        memo.compacted.extend(self.slabs.iter().map(|s| s.top));
        memo.held = held;
        held
    }

    /// Writes the column in storage form, bottom to top, dropping intervals whose thickness
    /// rounds to zero in `f32`.
    pub fn write_to(&self, out: &mut Vec<Interval>) {
        self.write::<false>(out);
    }

    /// [`Column::write_to`], telling whether two intervals in a row of those written are of
    /// one layer (where a slab between them rounded away, or a fault put them together).
    pub(crate) fn write_noting_repeats(&self, out: &mut Vec<Interval>) -> bool {
        self.write::<true>(out)
    }

    #[inline]
    fn write<const NOTE: bool>(&self, out: &mut Vec<Interval>) -> bool {
        let mut previous = 0.0f32;
        // No layer has this key: its flags are all set.
        let mut below = Key(u64::MAX);
        let mut repeats = false;
        for s in &self.slabs {
            let top = s.top as f32;
            if top > previous {
                out.push(s.key.interval(top));
                previous = top;
                if NOTE {
                    repeats |= below == s.key;
                    below = s.key;
                }
            }
        }
        repeats
    }

    fn is_valid(&self) -> bool {
        let mut bottom = 0.0;
        self.burial.len() <= self.slabs.len()
            && self.slabs.iter().all(|s| {
                let ok = s.top > bottom && s.top.is_finite();
                bottom = s.top;
                ok
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layer(event: u32, water: bool) -> ColumnLayer {
        ColumnLayer {
            id: LayerId {
                event: EventUid(event),
                step: 0,
            },
            water,
        }
    }

    fn tops(c: &Column) -> Vec<(f64, u32)> {
        c.intervals().map(|(_, t, l)| (t, l.id.event.0)).collect()
    }

    /// Columns alike but for how deep their slabs were once buried: the memo gives each the
    /// thicknesses solving gives it.
    #[test]
    fn the_memo_tells_columns_apart_by_burial_and_thickness() {
        let law = Athy {
            phi0: 0.6,
            c_per_m: 0.0005,
        };
        let athy = |_: LayerId| Some(law);
        let setting = Compaction {
            strength: 1.0,
            mode: CompactionMode::Irreversible,
        };
        let column = |buried: f64, top_t: f64| {
            let mut c = Column::new();
            for k in 0..4 {
                c.deposit(if k == 3 { top_t } else { 50.0 }, layer(k, false));
            }
            c.burial = vec![buried; 3];
            c
        };
        let solved = |mut c: Column| {
            c.compact(&athy, &setting, Burials::Recorded, &mut SlabMemo::default());
            tops(&c)
        };
        let mut memo = SlabMemo::default();
        let cases = [
            (0.0, 50.0),
            (0.0, 50.0),
            (400.0, 50.0),
            (400.0, 40.0),
            (0.0, 50.0),
        ];
        for (buried, top_t) in cases {
            let mut c = column(buried, top_t);
            c.compact(&athy, &setting, Burials::Recorded, &mut memo);
            assert_eq!(tops(&c), solved(column(buried, top_t)), "{buried} {top_t}");
        }
        assert_ne!(solved(column(0.0, 50.0)), solved(column(400.0, 50.0)));
    }

    /// Each slab keeps its own recorded burial through whatever moves the slabs about: a
    /// deposit sinking beneath water, water it displaces, an erosion, a shift that drops the
    /// lowest slab below the floor, and deposits after the record.
    #[test]
    fn burial_stays_with_its_slab() {
        let law = Athy {
            phi0: 0.5,
            c_per_m: 0.001,
        };
        let setting = Compaction {
            strength: 1.0,
            mode: CompactionMode::Irreversible,
        };
        let athy = |id: LayerId| (id.event.0 != 9).then_some(law);
        let burials = |c: &Column| -> Vec<(u32, f64)> {
            (0..c.len())
                .map(|k| (c.slabs[k].key.id().event.0, c.burial_of(k)))
                .collect()
        };
        let mut c = Column::new();
        for (k, t) in [(0, 100.0), (1, 50.0), (2, 20.0)] {
            c.deposit(t, layer(k, false));
        }
        c.deposit(30.0, layer(9, true));
        c.deposit(5.0, layer(8, true));
        c.record_burial(&athy, &setting, &mut SlabMemo::default());
        let recorded = burials(&c);
        assert_eq!(recorded[3..], [(9, 0.0), (8, 0.0)], "water is never buried");
        assert!(recorded[0].1 > recorded[1].1 && recorded[1].1 > recorded[2].1);
        assert_eq!(recorded[2].1, 0.0, "the top sediment lies at the surface");
        // A deposit thicker than the water sinks beneath it and displaces it entirely.
        c.deposit(40.0, layer(4, false));
        assert_eq!(
            burials(&c),
            [recorded[0], recorded[1], recorded[2], (4, 0.0)]
        );
        // One thinner sinks beneath the water and leaves it on top.
        c.deposit(20.0, layer(9, true));
        c.deposit(10.0, layer(3, false));
        assert_eq!(
            burials(&c),
            [
                recorded[0],
                recorded[1],
                recorded[2],
                (4, 0.0),
                (3, 0.0),
                (9, 0.0)
            ]
        );
        // Erosion into slab 2, then a shift that drops slab 0 below the floor.
        c.erode(65.0);
        assert_eq!(burials(&c), [recorded[0], recorded[1], recorded[2]]);
        c.shift(-120.0);
        assert_eq!(burials(&c), [recorded[1], recorded[2]]);
        c.deposit(5.0, layer(5, false));
        assert_eq!(burials(&c), [recorded[1], recorded[2], (5, 0.0)]);
        // Equal columns compare equal whether or not a burial of zero is written down.
        let mut a = Column::new();
        a.deposit(1.0, layer(0, false));
        let mut b = a.clone();
        b.burial.push(0.0);
        assert_eq!(a, b);
        b.burial[0] = 1.0;
        assert_ne!(a, b);
    }

    #[test]
    fn erosion_goes_top_down_and_stops_at_the_floor() {
        let mut c = Column::new();
        c.apply(10.0, Some(layer(0, false)));
        c.apply(5.0, Some(layer(1, false)));
        c.apply(5.0, Some(layer(2, false)));
        // Erode 7: layer 2 gone, layer 1 thinned by 2.
        assert_eq!(c.apply(-7.0, None), 7.0);
        assert_eq!(tops(&c), vec![(10.0, 0), (13.0, 1)]);
        // Erode 100: only 13 can go.
        assert_eq!(c.apply(-100.0, None), 13.0);
        assert!(c.is_empty());
    }

    #[test]
    fn fill_takes_what_was_removed() {
        let mut c = Column::new();
        c.apply(4.0, Some(layer(0, false)));
        let removed = c.apply(-10.0, Some(layer(1, true)));
        assert_eq!(removed, 4.0);
        assert_eq!(tops(&c), vec![(4.0, 1)]);
    }

    #[test]
    fn deposits_sink_beneath_water() {
        let mut c = Column::new();
        c.apply(10.0, Some(layer(0, false)));
        c.apply(-6.0, Some(layer(1, true))); // a lake 6 deep, surface at 10
        c.apply(2.0, Some(layer(2, false))); // sinks: sand 4..6, water 6..10
        assert_eq!(tops(&c), vec![(4.0, 0), (6.0, 2), (10.0, 1)]);
        c.apply(5.0, Some(layer(3, false))); // more than the water: an island to 11
        assert_eq!(tops(&c), vec![(4.0, 0), (6.0, 2), (11.0, 3)]);
    }

    #[test]
    fn water_goes_on_top_of_water() {
        let mut c = Column::new();
        c.apply(2.0, Some(layer(0, true)));
        c.apply(3.0, Some(layer(1, true)));
        assert_eq!(tops(&c), vec![(2.0, 0), (5.0, 1)]);
        c.apply(1.0, Some(layer(2, false)));
        assert_eq!(tops(&c), vec![(1.0, 2), (2.0, 0), (5.0, 1)]);
    }

    #[test]
    fn storage_drops_zero_thickness() {
        let mut c = Column::new();
        c.apply(1.0, Some(layer(0, false)));
        c.apply(1e-12, Some(layer(1, false)));
        let mut out = Vec::new();
        c.write_to(&mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].top, 1.0);
    }
}
