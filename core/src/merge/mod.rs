//! Scenes that merge. Every copy of a scene is a state of one replicated document: two states
//! merge into one that keeps every edit either side made that the other did not overwrite,
//! whatever the order, however often (the merge is commutative, associative and idempotent).
//!
//! - Each part of the scene is an item: the settings, each material (named by its name), each
//!   event and each annotation (named by an [`ItemId`], the replica that made it and a counter).
//! - An item is a set of last-writer-wins registers, one per field, stamped with a Lamport
//!   clock and the writing replica ([`Stamp`]). An event's fields are its name, the kind of
//!   event, each field of that kind (the fields of `params` one by one), its pattern guide and
//!   its place in time, a fractional position key ([`key_between`]) that sorts it among the
//!   others, ties broken by the item id.
//! - A deletion records the stamps it saw; the item stays deleted unless a field carries a
//!   stamp the deletion did not see.
//! - The scene is built from the registers ([`Mergeable::scene`]) and checked like a scene from
//!   a file: an event whose fields from two devices do not fit together (a horizon made to
//!   erode on one and given a material on the other, say) is left out and named in
//!   [`Mergeable::hidden`] until an edit makes it whole again.
//!
//! Photos behind sections are not merged but joined: a merge keeps every photo of either side.
//! See `docs/design.md`, "Merging and sync".

use std::collections::{BTreeMap, BTreeSet, HashMap};

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::annotation::Annotation;
use crate::backdrop::Backdrop;
use crate::error::Error;
use crate::event::{Event, EventKind, EventUid};
use crate::guide::PatternGuide;
use crate::material::{Material, MaterialId};
use crate::scene::{MAX_ANNOTATIONS, Scene};

/// Who made an edit: one run of the app or the command line. A fresh id per run, so that a
/// copied file never writes under another copy's name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct ReplicaId(pub u64);

impl ReplicaId {
    /// The replica a scene without stamps (scene JSON, an older `.gsk`) is taken to come
    /// from: a hash of its content, so that two devices opening the same file agree on it.
    pub fn of_content(scene: &Scene) -> ReplicaId {
        let bytes = postcard::to_stdvec(scene).unwrap_or_default();
        // FNV-1a, 64 bits.
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in bytes {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
        ReplicaId(h)
    }
}

/// When and by whom a register was written: a Lamport clock, then the replica. Stamps are
/// totally ordered; the greater wins.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Stamp {
    /// The Lamport clock: greater than every stamp the writer had seen.
    pub clock: u64,
    /// The writer.
    pub replica: ReplicaId,
}

/// The identity of an event or annotation across all copies of a scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct ItemId {
    /// The replica that made it.
    pub replica: ReplicaId,
    /// Its number among that replica's items.
    pub counter: u64,
}

/// A position key strictly between `lo` and `hi` (`None`: no bound). Keys are byte strings
/// compared lexicographically that never end in a zero byte, so there is always room between
/// two different keys. `lo` must sort before `hi`.
pub fn key_between(lo: Option<&[u8]>, hi: Option<&[u8]>) -> Vec<u8> {
    let lo = lo.unwrap_or(&[]);
    let mut hi = hi;
    let mut out = Vec::new();
    for i in 0.. {
        let a = u16::from(lo.get(i).copied().unwrap_or(0));
        // Within the common prefix `hi` has a digit here: were it shorter, it would be a
        // prefix of `lo`, and sort before it.
        let b = hi.map_or(256, |h| u16::from(h.get(i).copied().unwrap_or(0)));
        if b > a + 1 {
            out.push(((a + b) / 2) as u8);
            return out;
        }
        out.push(a as u8);
        if b == a + 1 {
            // From here on anything sorts before `hi`.
            hi = None;
        }
    }
    unreachable!("the loop returns once `lo` runs out, where a < b - 1")
}

/// One register: a value and the stamp of its write.
#[derive(Clone, Debug, PartialEq)]
struct Reg {
    stamp: Stamp,
    value: Value,
}

/// A deletion: its stamp and the stamps it saw, per field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Tomb {
    stamp: Stamp,
    seen: BTreeMap<String, Stamp>,
}

/// An item: its registers and, if it was deleted, the deletion.
#[derive(Clone, Debug, Default, PartialEq)]
struct Item {
    regs: BTreeMap<String, Reg>,
    tomb: Option<Tomb>,
    /// The event its registers make, kept until one of them changes.
    cache: Cache,
}

/// What an event's registers make: its place, name, uid, guide and kind (`None`: the kind's
/// fields make none).
#[derive(Clone, Debug)]
struct Composed {
    key: Vec<u8>,
    name: Option<String>,
    uid: u32,
    guide: Option<PatternGuide>,
    variant: String,
    kind: Option<EventKind>,
}

/// A cache that takes no part in comparisons.
#[derive(Clone, Debug, Default)]
struct Cache(Option<std::sync::Arc<Composed>>);

impl PartialEq for Cache {
    fn eq(&self, _: &Cache) -> bool {
        true
    }
}

impl Item {
    /// Whether the item exists: never deleted, or written since in a way the deletion did not
    /// see.
    fn live(&self) -> bool {
        match &self.tomb {
            None => true,
            Some(t) => self
                .regs
                .iter()
                .any(|(k, r)| t.seen.get(k).is_none_or(|s| r.stamp > *s)),
        }
    }

    fn get(&self, key: &str) -> Option<&Value> {
        self.regs.get(key).map(|r| &r.value)
    }

    /// The value of a field, if it has one of type `T`.
    fn read<T: serde::de::DeserializeOwned>(&self, key: &str) -> Option<T> {
        self.get(key)
            .and_then(|v| serde_json::from_value(v.clone()).ok())
    }

    fn set(&mut self, key: &str, stamp: Stamp, value: Value) {
        self.regs.insert(key.to_string(), Reg { stamp, value });
        self.cache = Cache::default();
    }

    /// The event the registers make (kept for the next call).
    fn composed(&mut self) -> std::sync::Arc<Composed> {
        if let Some(c) = &self.cache.0 {
            return c.clone();
        }
        let variant = self
            .get(KIND)
            .and_then(Value::as_str)
            .unwrap_or_default()
            .to_string();
        let c = std::sync::Arc::new(Composed {
            key: self.read(POS).unwrap_or_default(),
            name: self.read(NAME).unwrap_or(None),
            uid: self.get(UID).and_then(Value::as_u64).unwrap_or(0) as u32,
            guide: self.read(GUIDE).unwrap_or(None),
            kind: kind_from(self, &variant),
            variant,
        });
        self.cache = Cache(Some(c.clone()));
        c
    }

    fn delete(&mut self, stamp: Stamp) {
        let seen = self
            .regs
            .iter()
            .map(|(k, r)| (k.clone(), r.stamp))
            .collect();
        self.tomb = Some(Tomb { stamp, seen });
    }

    /// Joins `other` into `self` (registers by their stamps, deletions field by field);
    /// returns whether anything changed.
    fn join(&mut self, other: &Item) -> bool {
        let mut changed = false;
        for (k, r) in &other.regs {
            match self.regs.get(k) {
                Some(mine) if mine.stamp >= r.stamp => {}
                _ => {
                    self.regs.insert(k.clone(), r.clone());
                    self.cache = Cache::default();
                    changed = true;
                }
            }
        }
        if let Some(t) = &other.tomb {
            let mine = self.tomb.get_or_insert_with(|| {
                changed = true;
                Tomb {
                    stamp: t.stamp,
                    seen: BTreeMap::new(),
                }
            });
            if t.stamp > mine.stamp {
                mine.stamp = t.stamp;
                changed = true;
            }
            for (k, s) in &t.seen {
                match mine.seen.get(k) {
                    Some(m) if m >= s => {}
                    _ => {
                        mine.seen.insert(k.clone(), *s);
                        changed = true;
                    }
                }
            }
        }
        changed
    }

    /// Whether another replica than the one of `after` wrote a field since.
    fn written_since_by_others(&self, after: Stamp) -> bool {
        self.regs
            .values()
            .any(|r| r.stamp > after && r.stamp.replica != after.replica)
    }
}

/// Which item a write went to.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
enum Target {
    Settings,
    Material(String),
    Event(ItemId),
    Annotation(ItemId),
}

/// One write of a change, with what undoing it needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
enum Write {
    /// A field set to `after`; `before` is its former value (`None`: it had none), both as
    /// JSON text.
    Set {
        at: Target,
        key: String,
        stamp: Stamp,
        before: Option<String>,
        after: String,
    },
    /// An item made (or brought back).
    Create { at: Target, stamp: Stamp },
    /// An item deleted.
    Delete { at: Target, stamp: Stamp },
}

/// The writes one edit made: what [`Mergeable::revert`] undoes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Change {
    writes: Vec<Write>,
    /// The photos before the change, if it changed them (photos are joined, not merged; an
    /// undo history kept on disk leaves them out).
    #[serde(skip)]
    backdrops: Option<Vec<Backdrop>>,
    /// The alternative it was made in, which alone it may undo.
    #[serde(skip)]
    alternative: Option<ItemId>,
}

impl Change {
    /// Whether the edit wrote nothing.
    pub fn is_empty(&self) -> bool {
        self.writes.is_empty() && self.backdrops.is_none()
    }

    /// This change followed by `later`, as one (a slider dragged through many values).
    pub fn then(&mut self, later: Change) {
        if self.backdrops.is_none() {
            self.backdrops = later.backdrops;
        }
        self.writes.extend(later.writes);
    }
}

/// The registers of one alternative of a scene: its settings, materials, events and
/// annotations.
#[derive(Clone, Debug, Default, PartialEq)]
struct Part {
    settings: Item,
    materials: BTreeMap<String, Item>,
    events: BTreeMap<ItemId, Item>,
    annotations: BTreeMap<ItemId, Item>,
}

/// The alternative every scene starts with (its main line), until forked.
pub const MAIN: ItemId = ItemId {
    replica: ReplicaId(0),
    counter: 0,
};

/// A scene with the registers that let it merge with any other copy of itself.
#[derive(Clone, Debug)]
pub struct Mergeable {
    /// Who writes this copy's edits.
    replica: ReplicaId,
    /// The Lamport clock: the greatest clock seen.
    clock: u64,
    /// Items this replica made so far.
    counter: u64,
    /// The registers of the open alternative, whose scene this copy shows.
    part: Part,
    /// Which alternative is open.
    open: ItemId,
    /// The registers of the other alternatives.
    others: BTreeMap<ItemId, Part>,
    /// Each alternative's name and place in the list, and its deletion ([`MAIN`] needs
    /// none until renamed).
    alternatives: BTreeMap<ItemId, Item>,
    /// A number no other state of the alternatives not shown had, and their stored form once
    /// made ([`Mergeable::alternatives_section`]): a save after an edit of the open one
    /// need not encode the others again.
    others_rev: u64,
    others_stored: delta::StoredOthers,
    backdrops: Vec<Backdrop>,
    photo_ids: delta::PhotoIds,
    /// The material numbering inside the event registers (this copy's own, append only).
    names: Vec<String>,
    // The scene the registers make, and the items behind its events and annotations.
    scene: Scene,
    event_ids: Vec<ItemId>,
    annotation_ids: Vec<ItemId>,
    hidden: Vec<String>,
}

/// The optional `.gsk` section that holds the alternatives a scene file does not show
/// ([`Mergeable::alternatives_section`]).
pub const ALTERNATIVES_SECTION: [u8; 4] = *b"altn";

/// One alternative interpretation of a scene, as [`Mergeable::alternatives`] lists it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Alternative {
    /// Its identity across all copies.
    pub id: ItemId,
    /// Its name.
    pub name: String,
    /// Whether it is the one this copy shows.
    pub open: bool,
}

/// The name [`MAIN`] has until renamed.
pub const MAIN_NAME: &str = "Main";

/// The longest name of an alternative, in characters.
pub const MAX_ALTERNATIVE_NAME: usize = 80;

/// The optional `.gsk` section that holds the registers.
pub const SECTION: [u8; 4] = *b"mrge";

/// The layout version of [`SECTION`].
const SECTION_VERSION: u32 = 1;

const NAME: &str = "name";
const KIND: &str = "kind";
const UID: &str = "uid";
const POS: &str = "pos";
const GUIDE: &str = "guide";
const REVIVE: &str = "revive";
const VALUE: &str = "value";
const GRID: &str = "grid";
const COMPACTION: &str = "compaction";
/// The scene's stories, one register for all of them: the last device to edit them wins.
const STORIES: &str = "stories";
/// Where an alternative goes in the list: the clock of its fork.
const MADE: &str = "made";

fn json<T: Serialize>(value: &T) -> Value {
    serde_json::to_value(value).unwrap_or(Value::Null)
}

/// An event kind's fields: `Variant.field`, and `Variant.params.field` for the parameters.
fn kind_fields(kind: &EventKind) -> (String, Vec<(String, Value)>) {
    let mut out = Vec::new();
    let mut variant = String::new();
    if let Value::Object(top) = json(kind) {
        for (v, body) in top {
            let together = TOGETHER
                .iter()
                .find(|(k, _)| *k == v)
                .map_or(&[][..], |t| t.1);
            let mut group = serde_json::Map::new();
            if let Value::Object(fields) = body {
                for (k, value) in fields {
                    match value {
                        Value::Object(params)
                            if k == "params" && PARAMS_APART.contains(&v.as_str()) =>
                        {
                            for (p, value) in params {
                                out.push((format!("{v}.params.{p}"), value));
                            }
                        }
                        value if together.contains(&k.as_str()) => {
                            group.insert(k, value);
                        }
                        value => out.push((format!("{v}.{k}"), value)),
                    }
                }
            }
            if !group.is_empty() {
                out.push((format!("{v}.{}", together.join("+")), Value::Object(group)));
            }
            variant = v;
        }
    }
    (variant, out)
}

/// Kinds whose parameters merge one by one, being independent (a river's width, depth and
/// fill). Other kinds' parameters merge whole: an area's height, material and fill only make
/// sense together (a deposit takes a material, an erosion a fill).
const PARAMS_APART: &[&str] = &["River"];

/// Fields of a kind that only make sense together, merged as one: a horizon's rule and
/// material (an erosion surface takes none).
const TOGETHER: &[(&str, &[&str])] = &[("Horizon", &["rule", "material"])];

/// The event kind the fields of `variant` in `item` make, if they make one.
fn kind_from(item: &Item, variant: &str) -> Option<EventKind> {
    let prefix = format!("{variant}.");
    let mut body = serde_json::Map::new();
    let mut params = serde_json::Map::new();
    for (k, r) in item.regs.range(prefix.clone()..) {
        let Some(field) = k.strip_prefix(&prefix) else {
            break;
        };
        match (field.strip_prefix("params."), &r.value) {
            (Some(p), _) => {
                params.insert(p.to_string(), r.value.clone());
            }
            (None, Value::Object(group)) if field.contains('+') => {
                body.extend(group.clone());
            }
            (None, _) => {
                body.insert(field.to_string(), r.value.clone());
            }
        }
    }
    if !params.is_empty() {
        body.insert("params".into(), Value::Object(params));
    }
    let mut top = serde_json::Map::new();
    top.insert(variant.to_string(), Value::Object(body));
    serde_json::from_value(Value::Object(top)).ok()
}

/// `e` with its drawn points as a `.gsk` stores them (to a millimetre and a 1024th of
/// pressure), unless rounding them would make it invalid: the registers hold what every copy,
/// in memory or read from a file, has alike.
fn stored_points(e: &Event, scene: &Scene) -> Event {
    let mut one = [e.clone()];
    let rounded = crate::compact::take_points(&mut one)
        .and_then(|bytes| crate::compact::restore_points(&mut one, &bytes));
    match rounded {
        Ok(()) if scene.validate_event(&one[0]).is_ok() => {
            let [e] = one;
            e
        }
        _ => e.clone(),
    }
}

/// A material's fields: all but its name, which names the item.
fn material_fields(m: &Material) -> Vec<(String, Value)> {
    match json(m) {
        Value::Object(fields) => fields.into_iter().filter(|(k, _)| k != NAME).collect(),
        _ => Vec::new(),
    }
}

fn material_from(name: &str, item: &Item) -> Option<Material> {
    let mut fields = serde_json::Map::new();
    fields.insert(NAME.into(), Value::String(name.to_string()));
    for (k, r) in &item.regs {
        if k != POS && k != REVIVE {
            fields.insert(k.clone(), r.value.clone());
        }
    }
    serde_json::from_value(Value::Object(fields)).ok()
}

/// The keys a list of items in a new order needs: `Some` for the items whose key must change
/// (new items, and moved ones outside the longest run that kept its order), in order.
fn reposition(keys: &[Option<Vec<u8>>]) -> Vec<Option<Vec<u8>>> {
    // The longest run of existing keys that strictly increase (patience sorting).
    let n = keys.len();
    let mut tails: Vec<usize> = Vec::new();
    let mut before = vec![usize::MAX; n];
    for (i, k) in keys.iter().enumerate() {
        let Some(k) = k else { continue };
        let at = tails.partition_point(|&t| keys[t].as_ref().is_some_and(|kt| kt < k));
        if at > 0 {
            before[i] = tails[at - 1];
        }
        if at == tails.len() {
            tails.push(i);
        } else {
            tails[at] = i;
        }
    }
    let mut kept = vec![false; n];
    let mut i = tails.last().copied().unwrap_or(usize::MAX);
    while i != usize::MAX {
        kept[i] = true;
        i = before[i];
    }
    let mut out = vec![None; n];
    let mut lo: Option<Vec<u8>> = None;
    for i in 0..n {
        if kept[i] {
            lo = keys[i].clone();
            continue;
        }
        let hi = (i + 1..n).find(|&j| kept[j]).and_then(|j| keys[j].clone());
        let key = key_between(lo.as_deref(), hi.as_deref());
        lo = Some(key.clone());
        out[i] = Some(key);
    }
    out
}

/// Pairs the items of `new` with those of `old` they are (equal ones, in order; then, between
/// two such, unequal ones one for one: edits). Returns, for each new item, the old one.
fn match_lists<T: PartialEq>(old: &[T], new: &[T]) -> Vec<Option<usize>> {
    let (n, m) = (old.len(), new.len());
    // Longest common subsequence by dynamic programming (lists of annotations are short).
    let mut len = vec![vec![0u32; m + 1]; n + 1];
    for i in (0..n).rev() {
        for j in (0..m).rev() {
            len[i][j] = if old[i] == new[j] {
                len[i + 1][j + 1] + 1
            } else {
                len[i + 1][j].max(len[i][j + 1])
            };
        }
    }
    let mut out = vec![None; m];
    let (mut i, mut j) = (0, 0);
    let (mut gap_old, mut gap_new) = (0, 0);
    let pair_gap =
        |out: &mut Vec<Option<usize>>, o: std::ops::Range<usize>, w: std::ops::Range<usize>| {
            for (a, b) in o.zip(w) {
                out[b] = Some(a);
            }
        };
    while i < n && j < m {
        if old[i] == new[j] {
            pair_gap(&mut out, gap_old..i, gap_new..j);
            out[j] = Some(i);
            i += 1;
            j += 1;
            gap_old = i;
            gap_new = j;
        } else if len[i + 1][j] >= len[i][j + 1] {
            i += 1;
        } else {
            j += 1;
        }
    }
    pair_gap(&mut out, gap_old..n, gap_new..m);
    out
}

impl Mergeable {
    /// A scene as the edits of `origin`, each part written once at clock 1; `replica` writes
    /// the edits to come. Two copies made from the same scene with the same origin share
    /// their history ([`ReplicaId::of_content`] gives one).
    pub fn from_scene(scene: &Scene, origin: ReplicaId, replica: ReplicaId) -> Mergeable {
        let mut m = Mergeable::empty(origin, scene.grid);
        // The settings start empty, so that the first commit writes every part.
        m.commit(scene);
        m.replica = replica;
        m.counter = 0;
        m
    }

    /// A copy with no registers yet, written by `replica`, on `grid` until its settings say.
    fn empty(replica: ReplicaId, grid: crate::grid::Grid) -> Mergeable {
        Mergeable {
            replica,
            clock: 0,
            counter: 0,
            part: Part::default(),
            open: MAIN,
            others: BTreeMap::new(),
            alternatives: BTreeMap::new(),
            others_rev: 0,
            others_stored: delta::StoredOthers::default(),
            backdrops: Vec::new(),
            photo_ids: delta::PhotoIds::default(),
            names: Vec::new(),
            scene: Scene::new(grid, Vec::new()),
            event_ids: Vec::new(),
            annotation_ids: Vec::new(),
            hidden: Vec::new(),
        }
    }

    /// A copy with nothing in it yet, for a device joining a shared scene: the first edits it
    /// takes in (the shared copy's) give it the scene, its box and settings included.
    pub fn blank(replica: ReplicaId) -> Mergeable {
        let grid = crate::grid::Grid {
            columns: [1, 1],
            size_m: [1.0, 1.0, 1.0],
        };
        Mergeable::empty(replica, grid)
    }

    /// Who writes this copy's edits from now on (a fresh id per run of the app).
    pub fn set_replica(&mut self, replica: ReplicaId) {
        self.replica = replica;
        self.counter = 0;
    }

    /// The replica writing this copy's edits.
    pub fn replica(&self) -> ReplicaId {
        self.replica
    }

    /// The scene the registers make.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The items of the scene's events, in the scene's order.
    pub fn event_ids(&self) -> &[ItemId] {
        &self.event_ids
    }

    /// The events left out of the scene because their fields, merged from several copies, do
    /// not make a valid event: what each is and why.
    pub fn hidden(&self) -> &[String] {
        &self.hidden
    }

    /// Whether `other` is a copy of the same scene: they have an event in common.
    pub fn shares_history(&self, other: &Mergeable) -> bool {
        other.parts().any(|(_, theirs)| {
            theirs
                .events
                .keys()
                .any(|id| self.parts().any(|(_, mine)| mine.events.contains_key(id)))
        })
    }

    /// The alternatives of the scene: the main line first, then the others in the order
    /// they were forked. The open one is listed even if another copy deleted it.
    pub fn alternatives(&self) -> Vec<Alternative> {
        let ids: BTreeSet<ItemId> = self
            .parts()
            .map(|(id, _)| id)
            .chain(self.alternatives.keys().copied())
            .collect();
        let mut out: Vec<(u64, Alternative)> = ids
            .into_iter()
            .filter(|id| *id == self.open || self.alternatives.get(id).is_none_or(Item::live))
            .map(|id| {
                let info = self.alternatives.get(&id);
                let name = info
                    .and_then(|i| i.read::<String>(NAME))
                    .unwrap_or_else(|| MAIN_NAME.to_string());
                let made = if id == MAIN {
                    0
                } else {
                    info.and_then(|i| i.read(MADE)).unwrap_or(u64::MAX)
                };
                let open = id == self.open;
                (made, Alternative { id, name, open })
            })
            .collect();
        out.sort_by_key(|(made, a)| (*made, a.id));
        out.into_iter().map(|(_, a)| a).collect()
    }

    /// The alternative this copy shows and edits.
    pub fn open_alternative(&self) -> ItemId {
        self.open
    }

    /// A name fit for an alternative: trimmed, not empty, not too long, not taken.
    fn checked_name(&self, name: &str, except: Option<ItemId>) -> Result<String, Error> {
        let name = name.trim();
        let problem = if name.is_empty() {
            Some("an alternative needs a name".to_string())
        } else if name.chars().count() > MAX_ALTERNATIVE_NAME {
            Some(format!(
                "a name of {MAX_ALTERNATIVE_NAME} characters at most, please"
            ))
        } else if self
            .alternatives()
            .iter()
            .any(|a| a.name == name && Some(a.id) != except)
        {
            Some(format!("there is an alternative named {name:?} already"))
        } else {
            None
        };
        match problem {
            Some(problem) => Err(Error::Invalid {
                at: "alternative".into(),
                problem,
            }),
            None => Ok(name.to_string()),
        }
    }

    /// Keeps the scene as it is now as a new alternative named `name` and opens it: edits
    /// from now on go to it, and the alternative it came from stays as it was. The new one is
    /// written afresh (new items, a new stamp), so that every copy takes it in whole.
    pub fn fork(&mut self, name: &str) -> Result<ItemId, Error> {
        let name = self.checked_name(name, None)?;
        let scene = self.scene.clone();
        let id = self.fresh_id();
        let stamp = self.stamp();
        let info = self.alternatives.entry(id).or_default();
        info.set(NAME, stamp, json(&name));
        info.set(MADE, stamp, json(&stamp.clock));
        let from = std::mem::take(&mut self.part);
        self.others.insert(self.open, from);
        self.open = id;
        self.others_changed();
        self.rebuild();
        self.commit(&scene);
        Ok(id)
    }

    /// Shows and edits `alternative` from now on.
    pub fn switch_to(&mut self, alternative: ItemId) -> Result<(), Error> {
        if alternative == self.open {
            return Ok(());
        }
        let Some(part) = self.others.remove(&alternative) else {
            return Err(unknown_alternative(alternative));
        };
        let left = std::mem::replace(&mut self.part, part);
        self.others.insert(self.open, left);
        self.open = alternative;
        self.others_changed();
        self.rebuild();
        Ok(())
    }

    /// Renames `alternative`.
    pub fn rename_alternative(&mut self, alternative: ItemId, name: &str) -> Result<(), Error> {
        if !self.alternatives().iter().any(|a| a.id == alternative) {
            return Err(unknown_alternative(alternative));
        }
        let name = self.checked_name(name, Some(alternative))?;
        let stamp = self.stamp();
        self.alternatives
            .entry(alternative)
            .or_default()
            .set(NAME, stamp, json(&name));
        self.others_changed();
        Ok(())
    }

    /// Deletes `alternative`, which must not be the open one. Every copy drops it, unless
    /// one renames it without having seen the deletion.
    pub fn delete_alternative(&mut self, alternative: ItemId) -> Result<(), Error> {
        if alternative == self.open {
            return Err(Error::Invalid {
                at: "alternative".into(),
                problem: "the open alternative cannot be deleted; open another first".into(),
            });
        }
        if !self.alternatives().iter().any(|a| a.id == alternative) {
            return Err(unknown_alternative(alternative));
        }
        let stamp = self.stamp();
        let info = self.alternatives.entry(alternative).or_default();
        if info.regs.is_empty() {
            // The main line has no registers until renamed; the deletion needs one to see.
            info.set(NAME, stamp, json(&MAIN_NAME));
        }
        info.delete(stamp);
        self.others_changed();
        Ok(())
    }

    /// Notes that the alternatives not shown (or their names, or which one is shown)
    /// changed.
    fn others_changed(&mut self) {
        static REV: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        self.others_rev = REV.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }

    /// The scene `alternative` makes (the open one's is [`Mergeable::scene`]).
    pub fn alternative_scene(&self, alternative: ItemId) -> Option<Scene> {
        if alternative == self.open {
            return Some(self.scene.clone());
        }
        let part = self.others.get(&alternative)?;
        let mut view = Mergeable {
            part: part.clone(),
            names: self.names.clone(),
            backdrops: self.backdrops.clone(),
            ..Mergeable::empty(self.replica, self.scene.grid)
        };
        view.rebuild();
        Some(view.scene)
    }

    fn stamp(&mut self) -> Stamp {
        self.clock += 1;
        Stamp {
            clock: self.clock,
            replica: self.replica,
        }
    }

    fn fresh_id(&mut self) -> ItemId {
        // A replica id is fresh per run, but guard against an id already used.
        loop {
            self.counter += 1;
            let id = ItemId {
                replica: self.replica,
                counter: self.counter,
            };
            let used = self
                .parts()
                .any(|(_, p)| p.events.contains_key(&id) || p.annotations.contains_key(&id));
            if !used && !self.alternatives.contains_key(&id) && id != MAIN {
                return id;
            }
        }
    }

    fn intern(&mut self, name: &str) -> u32 {
        match self.names.iter().position(|n| n == name) {
            Some(i) => i as u32,
            None => {
                self.names.push(name.to_string());
                (self.names.len() - 1) as u32
            }
        }
    }

    /// `kind` with its materials renumbered from `scene`'s list to this copy's numbering.
    fn interned(&mut self, kind: &EventKind, materials: &[Material]) -> EventKind {
        let mut kind = kind.clone();
        for m in kind.materials_mut() {
            let name = materials
                .get(m.0 as usize)
                .map(|x| x.name.clone())
                .unwrap_or_default();
            *m = MaterialId(self.intern(&name));
        }
        kind
    }

    fn item_mut(&mut self, at: &Target) -> &mut Item {
        match at {
            Target::Settings => &mut self.part.settings,
            Target::Material(name) => self.part.materials.entry(name.clone()).or_default(),
            Target::Event(id) => self.part.events.entry(*id).or_default(),
            Target::Annotation(id) => self.part.annotations.entry(*id).or_default(),
        }
    }

    /// Writes `value` to the field `key` of `at` if it differs from what is there.
    fn write(&mut self, change: &mut Change, stamp: Stamp, at: &Target, key: &str, value: Value) {
        let item = self.item_mut(at);
        if item.get(key) == Some(&value) {
            return;
        }
        let before = item.get(key).map(|v| v.to_string());
        let after = value.to_string();
        item.set(key, stamp, value);
        change.writes.push(Write::Set {
            at: at.clone(),
            key: key.to_string(),
            stamp,
            before,
            after,
        });
    }

    fn delete(&mut self, change: &mut Change, stamp: Stamp, at: Target) {
        self.item_mut(&at).delete(stamp);
        change.writes.push(Write::Delete { at, stamp });
    }

    fn revive(&mut self, change: &mut Change, stamp: Stamp, at: Target) {
        self.item_mut(&at).set(REVIVE, stamp, Value::Null);
        change.writes.push(Write::Create { at, stamp });
    }

    /// Records `scene` as this replica's edit of the current one: every field that differs is
    /// written with one new stamp. Returns the writes, for [`Mergeable::revert`]. The scene
    /// is expected to be valid; the merged scene is rebuilt from the registers.
    pub fn commit(&mut self, scene: &Scene) -> Change {
        let mut change = Change {
            alternative: Some(self.open),
            ..Change::default()
        };
        let stamp = self.stamp();
        let s = Target::Settings;
        if self.scene.grid != scene.grid || self.part.settings.get(GRID).is_none() {
            self.write(&mut change, stamp, &s, GRID, json(&scene.grid));
        }
        if self.scene.compaction != scene.compaction || self.part.settings.get(COMPACTION).is_none()
        {
            self.write(&mut change, stamp, &s, COMPACTION, json(&scene.compaction));
        }
        if self.scene.stories != scene.stories {
            self.write(&mut change, stamp, &s, STORIES, json(&scene.stories));
        }
        self.commit_materials(scene, stamp, &mut change);
        self.commit_events(scene, stamp, &mut change);
        self.commit_annotations(scene, stamp, &mut change);
        if self.backdrops != scene.backdrops {
            change.backdrops = Some(std::mem::replace(
                &mut self.backdrops,
                scene.backdrops.clone(),
            ));
        }
        if change.is_empty() {
            // Nothing written: give the clock back, so that an empty commit leaves no trace.
            self.clock -= 1;
        } else {
            self.rebuild();
        }
        change
    }

    fn commit_materials(&mut self, scene: &Scene, stamp: Stamp, change: &mut Change) {
        let keys: Vec<Option<Vec<u8>>> = scene
            .materials
            .iter()
            .map(|m| {
                let item = self.part.materials.get(&m.name).filter(|i| i.live())?;
                item.read(POS)
            })
            .collect();
        let moved = reposition(&keys);
        for (m, key) in scene.materials.iter().zip(moved) {
            let at = Target::Material(m.name.clone());
            self.intern(&m.name);
            let item = self.part.materials.get(&m.name);
            let existed = item.is_some();
            if item.is_some_and(|i| !i.live()) {
                self.revive(change, stamp, at.clone());
            } else if !existed {
                change.writes.push(Write::Create {
                    at: at.clone(),
                    stamp,
                });
            }
            if let Some(key) = key {
                self.write(change, stamp, &at, POS, json(&key));
            }
            if self
                .scene
                .material_named(&m.name)
                .map(|i| self.scene.material(i))
                != Some(m)
            {
                for (k, v) in material_fields(m) {
                    self.write(change, stamp, &at, &k, v);
                }
            }
        }
        let gone: Vec<String> = self
            .scene
            .materials
            .iter()
            .filter(|m| scene.material_named(&m.name).is_none())
            .map(|m| m.name.clone())
            .collect();
        for name in gone {
            self.delete(change, stamp, Target::Material(name));
        }
    }

    fn commit_events(&mut self, scene: &Scene, stamp: Stamp, change: &mut Change) {
        let by_uid: HashMap<EventUid, usize> = self
            .scene
            .events
            .iter()
            .enumerate()
            .map(|(i, e)| (e.uid, i))
            .collect();
        let ids: Vec<Option<ItemId>> = scene
            .events
            .iter()
            .map(|e| by_uid.get(&e.uid).map(|&i| self.event_ids[i]))
            .collect();
        let keys: Vec<Option<Vec<u8>>> = ids
            .iter()
            .map(|id| {
                let item = self.part.events.get(id.as_ref()?)?;
                item.read(POS)
            })
            .collect();
        let moved = reposition(&keys);
        // An event equal to the one before is unchanged, if its materials are the same.
        let same_materials = scene.materials.len() == self.scene.materials.len()
            && scene
                .materials
                .iter()
                .zip(&self.scene.materials)
                .all(|(a, b)| a.name == b.name);
        for ((e, id), key) in scene.events.iter().zip(&ids).zip(moved) {
            let guide = scene.guide_of(e.uid).map(|g| PatternGuide {
                event: EventUid(0),
                ..g.clone()
            });
            let old = id.and(by_uid.get(&e.uid).copied());
            let same = same_materials
                && old.is_some_and(|i| {
                    let o = &self.scene.events[i];
                    o.name == e.name
                        && o.kind == e.kind
                        && self.scene.guide_of(o.uid).map(|g| (&g.section, &g.curves))
                            == guide.as_ref().map(|g| (&g.section, &g.curves))
                });
            let id = match id {
                Some(id) => *id,
                None => {
                    let id = self.fresh_id();
                    change.writes.push(Write::Create {
                        at: Target::Event(id),
                        stamp,
                    });
                    self.part
                        .events
                        .entry(id)
                        .or_default()
                        .set(UID, stamp, json(&e.uid.0));
                    id
                }
            };
            let at = Target::Event(id);
            if let Some(key) = key {
                self.write(change, stamp, &at, POS, json(&key));
            }
            if same {
                continue;
            }
            self.write(change, stamp, &at, NAME, json(&e.name));
            self.write(change, stamp, &at, GUIDE, json(&guide));
            let kind = self.interned(&stored_points(e, scene).kind, &scene.materials);
            let (variant, fields) = kind_fields(&kind);
            let item = &self.part.events[&id];
            let old_variant = item.get(KIND).and_then(Value::as_str).map(str::to_string);
            if old_variant.as_deref() != Some(variant.as_str()) {
                // A new kind of event: the old kind's fields are cleared, so that undoing
                // this brings them back with a stamp of their own.
                if let Some(old) = old_variant {
                    let stale: Vec<String> = item
                        .regs
                        .keys()
                        .filter(|k| k.starts_with(&format!("{old}.")))
                        .cloned()
                        .collect();
                    for k in stale {
                        self.write(change, stamp, &at, &k, Value::Null);
                    }
                }
                self.write(change, stamp, &at, KIND, Value::String(variant));
                for (k, v) in fields {
                    // Every field of the new kind is written, so they all carry its stamp.
                    let item = self.item_mut(&at);
                    let before = item.get(&k).map(|v| v.to_string());
                    let after = v.to_string();
                    item.set(&k, stamp, v);
                    change.writes.push(Write::Set {
                        at: at.clone(),
                        key: k,
                        stamp,
                        before,
                        after,
                    });
                }
            } else {
                for (k, v) in fields {
                    self.write(change, stamp, &at, &k, v);
                }
            }
        }
        let kept: BTreeSet<ItemId> = ids.iter().flatten().copied().collect();
        let gone: Vec<ItemId> = self
            .event_ids
            .iter()
            .filter(|id| !kept.contains(id))
            .copied()
            .collect();
        for id in gone {
            self.delete(change, stamp, Target::Event(id));
        }
    }

    fn commit_annotations(&mut self, scene: &Scene, stamp: Stamp, change: &mut Change) {
        let pairs = match_lists(&self.scene.annotations, &scene.annotations);
        let ids: Vec<Option<ItemId>> = pairs
            .iter()
            .map(|p| p.map(|i| self.annotation_ids[i]))
            .collect();
        let keys: Vec<Option<Vec<u8>>> = ids
            .iter()
            .map(|id| {
                let item = self.part.annotations.get(id.as_ref()?)?;
                item.read(POS)
            })
            .collect();
        let moved = reposition(&keys);
        for ((a, id), key) in scene.annotations.iter().zip(&ids).zip(moved) {
            let id = match id {
                Some(id) => *id,
                None => {
                    let id = self.fresh_id();
                    change.writes.push(Write::Create {
                        at: Target::Annotation(id),
                        stamp,
                    });
                    id
                }
            };
            let at = Target::Annotation(id);
            if let Some(key) = key {
                self.write(change, stamp, &at, POS, json(&key));
            }
            self.write(change, stamp, &at, VALUE, json(a));
        }
        let kept: BTreeSet<ItemId> = ids.iter().flatten().copied().collect();
        let gone: Vec<ItemId> = self
            .annotation_ids
            .iter()
            .filter(|id| !kept.contains(id))
            .copied()
            .collect();
        for id in gone {
            self.delete(change, stamp, Target::Annotation(id));
        }
    }

    /// Undoes `change` with new writes: each field it set goes back to its former value where
    /// nobody wrote it since, items it made are deleted unless another replica edited them
    /// since, and items it deleted come back unless deleted again. A colleague's later edit is
    /// never reverted. Returns the writes, which undo this undo (redo).
    pub fn revert(&mut self, change: &Change) -> Change {
        if change.alternative.is_some_and(|a| a != self.open) {
            // Made in another alternative: its items are not this one's.
            return Change::default();
        }
        let mut out = Change {
            alternative: Some(self.open),
            ..Change::default()
        };
        let stamp = self.stamp();
        let created: BTreeSet<&Target> = change
            .writes
            .iter()
            .filter_map(|w| match w {
                Write::Create { at, .. } => Some(at),
                _ => None,
            })
            .collect();
        for w in change.writes.iter().rev() {
            match w {
                Write::Set {
                    at,
                    key,
                    stamp: s,
                    before,
                    after,
                } => {
                    if created.contains(at) {
                        continue;
                    }
                    // Nobody wrote the field since: it holds what this change wrote (as it
                    // does again once the changes after it were undone).
                    let item = self.item_mut(at);
                    let untouched = item.regs.get(key).is_some_and(|r| {
                        r.stamp == *s
                            || serde_json::from_str::<Value>(after).is_ok_and(|a| a == r.value)
                    });
                    if !untouched {
                        continue;
                    }
                    let value = before
                        .as_deref()
                        .and_then(|t| serde_json::from_str(t).ok())
                        .unwrap_or(Value::Null);
                    self.write(&mut out, stamp, at, key, value);
                }
                Write::Create { at, stamp: s } => {
                    let item = self.item_mut(at);
                    if item.live() && !item.written_since_by_others(*s) {
                        self.delete(&mut out, stamp, at.clone());
                    }
                }
                Write::Delete { at, stamp: s } => {
                    let item = self.item_mut(at);
                    if !item.live() && item.tomb.as_ref().map(|t| t.stamp) == Some(*s) {
                        self.revive(&mut out, stamp, at.clone());
                    }
                }
            }
        }
        if let Some(b) = &change.backdrops {
            out.backdrops = Some(std::mem::replace(&mut self.backdrops, b.clone()));
        }
        if out.is_empty() {
            self.clock -= 1;
        } else {
            self.rebuild();
        }
        out
    }

    /// Joins `other` into this copy: afterwards it holds every edit of both, each
    /// alternative's with that alternative's. Returns whether anything changed.
    pub fn merge(&mut self, other: &Mergeable) -> bool {
        self.clock = self.clock.max(other.clock);
        if self.part == Part::default() && self.others.is_empty() && self.alternatives.is_empty() {
            // A blank copy (a device joining) shows what the copy it takes in shows.
            self.open = other.open;
        }
        let mut others_changed = false;
        let mut changed = false;
        for name in other.parts().flat_map(|(_, p)| p.materials.keys()) {
            self.intern(name);
        }
        // Materials numbered alike on both sides need no renumbering (the common case: copies
        // of one file).
        let alike = other
            .names
            .iter()
            .enumerate()
            .all(|(i, n)| self.names.get(i) == Some(n));
        for (alternative, theirs) in other.parts() {
            let events: Vec<(ItemId, std::borrow::Cow<'_, Item>)> = theirs
                .events
                .iter()
                .map(|(id, item)| {
                    let item = if alike {
                        std::borrow::Cow::Borrowed(item)
                    } else {
                        std::borrow::Cow::Owned(self.renumbered(other, item))
                    };
                    (*id, item)
                })
                .collect();
            let open = alternative == self.open;
            let mine = self.part_mut(alternative);
            let mut here = mine.settings.join(&theirs.settings);
            for (name, item) in &theirs.materials {
                here |= mine.materials.entry(name.clone()).or_default().join(item);
            }
            for (id, item) in &events {
                here |= mine.events.entry(*id).or_default().join(item);
            }
            for (id, item) in &theirs.annotations {
                here |= mine.annotations.entry(*id).or_default().join(item);
            }
            changed |= here;
            others_changed |= here && !open;
        }
        for (id, item) in &other.alternatives {
            others_changed |= self.alternatives.entry(*id).or_default().join(item);
        }
        changed |= others_changed;
        if others_changed {
            self.others_changed();
        }
        for b in &other.backdrops {
            if !self.backdrops.contains(b) {
                self.backdrops.push(b.clone());
                changed = true;
            }
        }
        if changed {
            self.rebuild();
        }
        changed
    }

    /// Every alternative's registers, the open one's first.
    fn parts(&self) -> impl Iterator<Item = (ItemId, &Part)> {
        std::iter::once((self.open, &self.part)).chain(self.others.iter().map(|(k, p)| (*k, p)))
    }

    /// The registers of `alternative` (made empty if this copy has none yet).
    fn part_mut(&mut self, alternative: ItemId) -> &mut Part {
        if alternative == self.open {
            &mut self.part
        } else {
            self.others.entry(alternative).or_default()
        }
    }

    /// This copy with its materials numbered as `names` (which holds every name of its own).
    fn renamed(&self, names: Vec<String>) -> Mergeable {
        let mut out = Mergeable {
            names,
            ..self.clone()
        };
        let open = self.open;
        for (alternative, part) in self.parts() {
            for (id, item) in &part.events {
                let item = out.renumbered(self, item);
                out.part_mut(alternative).events.insert(*id, item);
            }
        }
        out.open = open;
        out
    }

    /// `item` of `other`'s events with its materials in this copy's numbering.
    fn renumbered(&mut self, other: &Mergeable, item: &Item) -> Item {
        let mut item = item.clone();
        let variants: Vec<String> = item
            .regs
            .keys()
            .filter_map(|k| k.split_once('.').map(|(v, _)| v.to_string()))
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect();
        for variant in variants {
            let Some(mut kind) = kind_from(&item, &variant) else {
                continue;
            };
            for m in kind.materials_mut() {
                let name = other.names.get(m.0 as usize).cloned().unwrap_or_default();
                *m = MaterialId(self.intern(&name));
            }
            for (k, v) in kind_fields(&kind).1 {
                if let Some(r) = item.regs.get_mut(&k) {
                    r.value = v;
                }
            }
        }
        item
    }

    /// Rebuilds the scene from the registers.
    fn rebuild(&mut self) {
        let mut hidden = Vec::new();
        let grid = self.part.settings.read(GRID).unwrap_or(self.scene.grid);
        let compaction = self.part.settings.read(COMPACTION).unwrap_or(None);
        let stories: Vec<crate::story::Story> =
            self.part.settings.read(STORIES).unwrap_or_default();
        // Events: the live ones in the order of their keys, then their ids.
        let mut events: Vec<(ItemId, std::sync::Arc<Composed>, EventKind)> = Vec::new();
        for (id, item) in &mut self.part.events {
            if !item.live() {
                continue;
            }
            let c = item.composed();
            match &c.kind {
                Some(kind) => events.push((*id, c.clone(), kind.clone())),
                None => hidden.push(format!(
                    "{} ({}): its fields do not make an event",
                    c.name.as_deref().unwrap_or("an event"),
                    c.variant
                )),
            }
        }
        events.sort_by(|a, b| (&a.1.key, a.0).cmp(&(&b.1.key, b.0)));
        // Materials: the live ones and those a live event still uses.
        let mut used = BTreeSet::new();
        for e in &mut events {
            used.extend(e.2.materials_mut().into_iter().map(|m| m.0));
        }
        let used: BTreeSet<&str> = used
            .iter()
            .filter_map(|&i| self.names.get(i as usize).map(String::as_str))
            .collect();
        let mut materials: Vec<(Vec<u8>, &str, Material)> = Vec::new();
        for (name, item) in &self.part.materials {
            if !(item.live() || used.contains(name.as_str())) {
                continue;
            }
            let key = item.read(POS).unwrap_or_default();
            match material_from(name, item) {
                Some(m) => materials.push((key, name, m)),
                None => hidden.push(format!(
                    "material {name:?}: its fields do not make a material"
                )),
            }
        }
        materials.sort_by(|a, b| (&a.0, a.1).cmp(&(&b.0, b.1)));
        let index: HashMap<&str, u32> = materials
            .iter()
            .enumerate()
            .map(|(i, m)| (m.1, i as u32))
            .collect();
        let mut scene = Scene::new(grid, materials.iter().map(|m| m.2.clone()).collect());
        scene.compaction = compaction;
        scene.stories = stories;
        let uids = resolve_uids(&events);
        let mut event_ids = Vec::new();
        for ((id, c, mut kind), uid) in events.into_iter().zip(uids) {
            let name = c.name.clone();
            let mut whole = true;
            for m in kind.materials_mut() {
                let name = self.names.get(m.0 as usize).map(String::as_str);
                match name.and_then(|n| index.get(n)) {
                    Some(&j) => *m = MaterialId(j),
                    None => whole = false,
                }
            }
            let event = Event { uid, name, kind };
            let problem = if whole {
                scene.validate_event(&event).err()
            } else {
                Some("it uses a material no copy has".into())
            };
            if let Some(problem) = problem {
                hidden.push(format!(
                    "{} ({}): {problem}",
                    event.name.as_deref().unwrap_or("an event"),
                    event.kind.description()
                ));
                continue;
            }
            if let Some(g) = c.guide.as_ref().filter(|g| g.check().is_ok()) {
                scene.guides.push(PatternGuide {
                    event: uid,
                    ..g.clone()
                });
            }
            scene.events.push(event);
            event_ids.push(id);
        }
        scene.annotations = self.rebuilt_annotations(&grid, &mut hidden);
        scene.backdrops = self.sorted_backdrops();
        self.scene = scene;
        self.event_ids = event_ids;
        self.hidden = hidden;
    }

    /// The live annotations in the order of their keys (a scene holds a bounded number; the
    /// others wait, named in `hidden`).
    fn rebuilt_annotations(
        &mut self,
        grid: &crate::grid::Grid,
        hidden: &mut Vec<String>,
    ) -> Vec<Annotation> {
        let mut annotations: Vec<(Vec<u8>, ItemId, Annotation)> = Vec::new();
        for (id, item) in &self.part.annotations {
            if !item.live() {
                continue;
            }
            let key = item.read(POS).unwrap_or_default();
            let a: Option<Annotation> = item.read(VALUE);
            if let Some(a) = a.filter(|a| a.check(grid).is_ok()) {
                annotations.push((key, *id, a));
            }
        }
        annotations.sort_by(|a, b| (&a.0, a.1).cmp(&(&b.0, b.1)));
        if annotations.len() > MAX_ANNOTATIONS {
            hidden.push(format!(
                "{} annotations past the {MAX_ANNOTATIONS} a scene holds",
                annotations.len() - MAX_ANNOTATIONS
            ));
            annotations.truncate(MAX_ANNOTATIONS);
        }
        self.annotation_ids = annotations.iter().map(|a| a.1).collect();
        annotations.into_iter().map(|a| a.2).collect()
    }

    /// The photos, in one order whatever the order they arrived in.
    fn sorted_backdrops(&mut self) -> Vec<Backdrop> {
        let order = |b: &Backdrop| {
            (
                b.name.clone(),
                b.bytes.clone(),
                b.rect.map(f64::to_bits),
                b.opacity.to_bits(),
            )
        };
        self.backdrops.sort_by_key(order);
        self.backdrops.dedup();
        self.backdrops
            .iter()
            .filter(|b| b.check().is_ok())
            .cloned()
            .collect()
    }
}

fn unknown_alternative(id: ItemId) -> Error {
    Error::Invalid {
        at: "alternative".into(),
        problem: format!("the scene has no alternative {id:?}"),
    }
}

/// The uids of `events`: each keeps the one it was made with unless an event with a smaller
/// id has it; the others get fresh ones, in time order.
fn resolve_uids(events: &[(ItemId, std::sync::Arc<Composed>, EventKind)]) -> Vec<EventUid> {
    let mut order: Vec<usize> = (0..events.len()).collect();
    order.sort_by_key(|&i| events[i].0);
    let mut taken = BTreeSet::new();
    let mut uids = vec![None; events.len()];
    for &i in &order {
        if taken.insert(events[i].1.uid) {
            uids[i] = Some(events[i].1.uid);
        }
    }
    let mut next = taken.last().map_or(0, |m| m + 1);
    uids.into_iter()
        .map(|u| {
            EventUid(u.unwrap_or_else(|| {
                next += 1;
                next - 1
            }))
        })
        .collect()
}

mod delta;
mod stored;

pub use delta::{MAX_PHOTO_TRAVEL, Versions};

#[cfg(test)]
mod tests;
