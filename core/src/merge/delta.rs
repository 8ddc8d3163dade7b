//! What one copy has beyond another ([`Versions`], [`Mergeable::delta_since`],
//! [`Mergeable::apply_delta`]): the catch-up of the live sync.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::stored::{
    StoredItem, StoredReg, StoredValue, damaged, event_field_map, loaded_regs, omitted_check,
};
use super::*;
use crate::backdrop::BackdropWire;

/// How far a copy has seen each replica's edits (the greatest clock of its writes seen), and
/// which photos it has.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Versions {
    /// Per replica, the greatest clock of its writes seen.
    pub clocks: BTreeMap<ReplicaId, u64>,
    /// The photos it has that travel with edits ([`MAX_PHOTO_TRAVEL`]), each by a hash of
    /// it (photos are joined, not merged: a set).
    pub photos: BTreeSet<u64>,
}

impl Versions {
    fn saw(&mut self, stamp: Stamp) {
        let c = self.clocks.entry(stamp.replica).or_insert(0);
        *c = (*c).max(stamp.clock);
    }

    /// Takes in the stamps of an item's writes and of its deletion.
    fn saw_item(&mut self, item: &Item) {
        for r in item.regs.values() {
            self.saw(r.stamp);
        }
        if let Some(t) = &item.tomb {
            self.saw(t.stamp);
        }
    }

    /// Whether a write with `stamp` is news to a copy that has seen this far.
    fn is_new(&self, stamp: Stamp) -> bool {
        self.clocks
            .get(&stamp.replica)
            .is_none_or(|&c| stamp.clock > c)
    }

    /// Whether a copy that has seen this far has edits (or photos) that one which saw
    /// `seen` lacks.
    pub fn is_ahead_of(&self, seen: &Versions) -> bool {
        self.clocks
            .iter()
            .any(|(&replica, &clock)| seen.is_new(Stamp { clock, replica }))
            || !self.photos.is_subset(&seen.photos)
    }

    /// Takes in what `other` has seen too.
    pub fn join(&mut self, other: &Versions) {
        for (&replica, &clock) in &other.clocks {
            self.saw(Stamp { clock, replica });
        }
        self.photos.extend(&other.photos);
    }

    /// The greatest clock seen.
    pub fn newest(&self) -> u64 {
        self.clocks.values().copied().max().unwrap_or(0)
    }
}

/// The largest photo that travels with edits: a larger one stays on the devices that have
/// it (and travels with whole files, `geosketch merge`, *Import and merge*).
pub const MAX_PHOTO_TRAVEL: usize = 6 << 20;

/// The most photo bytes one delta carries; the others follow in the next.
const PHOTO_BUDGET: usize = MAX_PHOTO_TRAVEL;

/// The stored form of the alternatives a copy does not show, with the state it was made of
/// (a clone keeps it, then goes its own way).
#[derive(Debug, Default)]
pub(super) struct StoredOthers(std::sync::Mutex<Option<(OthersKey, Vec<u8>)>>);

/// What the stored others were made of: [`Mergeable::others_rev`] and how many material
/// names the copy knew.
type OthersKey = (u64, usize);

impl Clone for StoredOthers {
    fn clone(&self) -> StoredOthers {
        let kept = self.0.lock().unwrap_or_else(|p| p.into_inner()).clone();
        StoredOthers(std::sync::Mutex::new(kept))
    }
}

/// The hashes of the photos' bytes, kept so that [`Mergeable::versions`] does not hash
/// megabytes each time (shared by clones; an entry goes once nothing else holds its bytes).
#[derive(Clone, Debug, Default)]
pub(super) struct PhotoIds(std::sync::Arc<std::sync::Mutex<Vec<Hashed>>>);

/// A photo's bytes and their hash.
type Hashed = (std::sync::Arc<[u8]>, u64);

impl PhotoIds {
    /// A hash of the photo: where it stands, its name, placement and bytes.
    fn of(&self, b: &Backdrop) -> u64 {
        let bytes = {
            let mut cache = self.0.lock().unwrap_or_else(|p| p.into_inner());
            cache.retain(|(a, _)| std::sync::Arc::strong_count(a) > 1);
            match cache
                .iter()
                .find(|(a, _)| std::sync::Arc::ptr_eq(a, &b.bytes))
            {
                Some((_, h)) => *h,
                None => {
                    let h = fnv(FNV_START, &b.bytes);
                    cache.push((b.bytes.clone(), h));
                    h
                }
            }
        };
        let mut h = fnv(
            FNV_START,
            &postcard::to_stdvec(&b.section).unwrap_or_default(),
        );
        h = fnv(h, b.name.as_bytes());
        for x in b.rect.iter().chain([&b.opacity]) {
            h = fnv(h, &x.to_bits().to_le_bytes());
        }
        fnv(h, &bytes.to_le_bytes())
    }
}

const FNV_START: u64 = 0xcbf2_9ce4_8422_2325;

/// FNV-1a, 64 bits, going on from `h`.
fn fnv(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The edits a copy has beyond some versions ([`Mergeable::delta_since`]), every value
/// spelled out; also the stored form of the alternatives a copy does not show
/// ([`super::ALTERNATIVES_SECTION`]).
#[derive(Serialize, Deserialize)]
pub(super) struct Delta {
    version: u32,
    clock: u64,
    /// The sender's numbering of materials, which the event values use.
    names: Vec<String>,
    /// The alternative the sender shows.
    open: ItemId,
    /// The news of each alternative that has some.
    parts: Vec<DeltaPart>,
    /// The news of the alternatives' names and deletions.
    alternatives: Vec<StoredItem<ItemId, ()>>,
    /// Photos the other copy lacks, as many as [`PHOTO_BUDGET`] allows.
    photos: Vec<BackdropWire>,
}

/// The news of one alternative.
#[derive(Serialize, Deserialize)]
struct DeltaPart {
    alternative: ItemId,
    settings: Vec<StoredReg>,
    materials: Vec<StoredItem<String, ()>>,
    /// Events whose drawn curves changed carry the event, its points in `points`.
    events: Vec<StoredItem<ItemId, (Event, Option<PatternGuide>)>>,
    annotations: Vec<StoredItem<ItemId, ()>>,
    /// The drawn points of the events carried, compact as in a `.gsk` (`PNTS`).
    points: Vec<u8>,
}

/// The layout version of a [`Delta`] (1 had no alternatives).
const DELTA_VERSION: u32 = 2;

/// A delta of layout 1, from a build without alternatives (as a journal it left may hold):
/// the edits of the main line.
#[derive(Deserialize)]
struct DeltaV1 {
    clock: u64,
    names: Vec<String>,
    settings: Vec<StoredReg>,
    materials: Vec<StoredItem<String, ()>>,
    events: Vec<StoredItem<ItemId, (Event, Option<PatternGuide>)>>,
    annotations: Vec<StoredItem<ItemId, ()>>,
    points: Vec<u8>,
}

/// The delta `raw` holds, in this build's layout.
fn read_delta(raw: &[u8]) -> Result<Delta, Error> {
    let undecoded = |e: postcard::Error| damaged(format!("the edits do not decode ({e})"));
    let (version, rest) = postcard::take_from_bytes::<u32>(raw).map_err(undecoded)?;
    match version {
        DELTA_VERSION => postcard::from_bytes(raw).map_err(undecoded),
        1 => {
            let old: DeltaV1 = postcard::from_bytes(rest).map_err(undecoded)?;
            Ok(Delta {
                version,
                clock: old.clock,
                names: old.names,
                open: MAIN,
                parts: vec![DeltaPart {
                    alternative: MAIN,
                    settings: old.settings,
                    materials: old.materials,
                    events: old.events,
                    annotations: old.annotations,
                    points: old.points,
                }],
                alternatives: Vec::new(),
                photos: Vec::new(),
            })
        }
        v => Err(damaged(format!(
            "the edits have layout {v}, this build reads {DELTA_VERSION} and 1"
        ))),
    }
}

/// The news of an event item beyond `seen`; where fields of its kind changed, the event goes
/// along whole and its fields leave their values to it (its points travel compact).
pub(super) fn event_news(
    id: &ItemId,
    item: &Item,
    seen: &Versions,
) -> Option<StoredItem<ItemId, (Event, Option<PatternGuide>)>> {
    let fresh: Vec<(&String, &Reg)> = item
        .regs
        .iter()
        .filter(|(_, r)| seen.is_new(r.stamp))
        .collect();
    if fresh.is_empty() && item.tomb.is_none() {
        return None;
    }
    // Registers as stored, spelled out as JSON text unless `implied` by the event carried
    // (text only made where it goes: drawn curves are long).
    let spelled = |implied: &dyn Fn(&str, &Value) -> bool| -> Vec<StoredReg> {
        fresh
            .iter()
            .map(|(k, r)| StoredReg {
                key: (*k).clone(),
                stamp: r.stamp,
                value: (!implied(k, &r.value)).then(|| r.value.to_string()),
            })
            .collect()
    };
    // Where drawn curves changed, the event goes whole.
    let kind_size: usize = fresh
        .iter()
        .filter(|(k, _)| k.contains('.'))
        .map(|(_, r)| json_size(&r.value))
        .sum();
    let variant = item.get(KIND).and_then(Value::as_str).unwrap_or_default();
    let event = (kind_size > 256)
        .then(|| kind_from(item, variant))
        .flatten()
        .map(|kind| Event {
            uid: EventUid(0),
            name: item.read(NAME).unwrap_or(None),
            kind,
        });
    // Only an event whose points a `.gsk` keeps exactly (as the registers hold them).
    let exact = event.filter(|e| {
        let mut one = [e.clone()];
        crate::compact::take_points(&mut one)
            .and_then(|b| crate::compact::restore_points(&mut one, &b))
            .is_ok_and(|()| one[0] == *e)
    });
    let Some(e) = exact else {
        return Some(StoredItem {
            id: *id,
            same: 0,
            regs: spelled(&|_, _| false),
            tomb: item.tomb.clone(),
            value: StoredValue::None,
        });
    };
    let guide: Option<PatternGuide> = item.read(GUIDE).unwrap_or(None);
    let fields = event_field_map(&e, guide.as_ref());
    let regs = spelled(&|k, v| fields.get(k) == Some(v));
    Some(StoredItem {
        id: *id,
        same: omitted_check(&regs, &fields),
        regs,
        tomb: item.tomb.clone(),
        value: StoredValue::Own((e, guide)),
    })
}

/// About how long `value` is as JSON text, without writing it.
fn json_size(value: &Value) -> usize {
    match value {
        Value::Null => 4,
        Value::Bool(_) => 5,
        Value::Number(_) => 8,
        Value::String(s) => s.len() + 2,
        Value::Array(a) => 2 + a.iter().map(|v| json_size(v) + 1).sum::<usize>(),
        Value::Object(o) => {
            2 + o
                .iter()
                .map(|(k, v)| k.len() + 4 + json_size(v))
                .sum::<usize>()
        }
    }
}

/// The part of `item` that is news beyond `seen`, if any.
pub(super) fn news<K: Clone>(id: &K, item: &Item, seen: &Versions) -> Option<StoredItem<K, ()>> {
    let regs: Vec<StoredReg> = item
        .regs
        .iter()
        .filter(|(_, r)| seen.is_new(r.stamp))
        .map(|(k, r)| StoredReg {
            key: k.clone(),
            stamp: r.stamp,
            value: Some(r.value.to_string()),
        })
        .collect();
    // Every deletion goes along: a deletion joined from two copies keeps only the newer
    // stamp, so the stamp alone cannot tell whether the other copy has seen all it holds.
    let tomb = item.tomb.clone();
    (!regs.is_empty() || tomb.is_some()).then(|| StoredItem {
        id: id.clone(),
        same: 0,
        regs,
        tomb,
        value: StoredValue::None,
    })
}

impl Part {
    fn items(&self) -> impl Iterator<Item = &Item> {
        std::iter::once(&self.settings)
            .chain(self.materials.values())
            .chain(self.events.values())
            .chain(self.annotations.values())
    }

    /// What this alternative has beyond `seen`, if anything.
    fn news_since(&self, alternative: ItemId, seen: &Versions) -> Option<DeltaPart> {
        let mut part = DeltaPart {
            alternative,
            settings: news(&(), &self.settings, seen)
                .map(|i| i.regs)
                .unwrap_or_default(),
            materials: self
                .materials
                .iter()
                .filter_map(|(k, i)| news(k, i, seen))
                .collect(),
            events: self
                .events
                .iter()
                .filter_map(|(k, i)| event_news(k, i, seen))
                .collect(),
            annotations: self
                .annotations
                .iter()
                .filter_map(|(k, i)| news(k, i, seen))
                .collect(),
            points: Vec::new(),
        };
        if part.settings.is_empty()
            && part.materials.is_empty()
            && part.events.is_empty()
            && part.annotations.is_empty()
        {
            return None;
        }
        // The events carried go without their points, which follow compact.
        let mut carried: Vec<Event> = part
            .events
            .iter()
            .filter_map(|i| match &i.value {
                StoredValue::Own((e, _)) => Some(e.clone()),
                _ => None,
            })
            .collect();
        part.points = crate::compact::take_points(&mut carried).unwrap_or_default();
        let mut carried = carried.into_iter();
        for i in &mut part.events {
            if let StoredValue::Own((e, _)) = &mut i.value
                && let Some(c) = carried.next()
            {
                *e = c;
            }
        }
        Some(part)
    }

    /// The registers a [`DeltaPart`] carries.
    fn from_news(news: DeltaPart) -> Result<Part, Error> {
        let DeltaPart {
            settings,
            materials,
            events,
            annotations,
            points,
            ..
        } = news;
        let none = HashMap::new();
        let mut part = Part {
            settings: loaded_regs(settings, None, &none)?,
            ..Part::default()
        };
        for i in materials {
            part.materials
                .insert(i.id, loaded_regs(i.regs, i.tomb, &none)?);
        }
        // The events carried, with their points put back.
        let mut carried: Vec<Event> = events
            .iter()
            .filter_map(|i| match &i.value {
                StoredValue::Own((e, _)) => Some(e.clone()),
                _ => None,
            })
            .collect();
        crate::compact::restore_points(&mut carried, &points)?;
        let mut carried = carried.into_iter();
        for i in events {
            let fields = match &i.value {
                StoredValue::Own((_, guide)) => carried
                    .next()
                    .map_or_else(HashMap::new, |e| event_field_map(&e, guide.as_ref())),
                _ => HashMap::new(),
            };
            if omitted_check(&i.regs, &fields) != i.same {
                return Err(damaged("an event's values do not match the event".into()));
            }
            part.events
                .insert(i.id, loaded_regs(i.regs, i.tomb, &fields)?);
        }
        for i in annotations {
            part.annotations
                .insert(i.id, loaded_regs(i.regs, i.tomb, &none)?);
        }
        Ok(part)
    }
}

impl Mergeable {
    /// How far this copy has seen each replica's edits.
    pub fn versions(&self) -> Versions {
        let mut v = Versions::default();
        let items = self
            .parts()
            .flat_map(|(_, p)| p.items())
            .chain(self.alternatives.values());
        for item in items {
            v.saw_item(item);
        }
        v.photos = self
            .backdrops
            .iter()
            .filter(|b| b.bytes.len() <= MAX_PHOTO_TRAVEL)
            .map(|b| self.photo_ids.of(b))
            .collect();
        v
    }

    /// How far this copy has seen the edits of one alternative (empty for one it lacks): a
    /// cheap way to tell that its scene changed.
    pub fn alternative_versions(&self, alternative: ItemId) -> Versions {
        let mut v = Versions::default();
        if let Some((_, part)) = self.parts().find(|(id, _)| *id == alternative) {
            for item in part.items() {
                v.saw_item(item);
            }
        }
        v
    }

    /// The edits this copy has that a copy which has seen `seen` lacks, as bytes for
    /// [`Mergeable::apply_delta`]: after it, that copy is as if it had merged this one, but
    /// for photos past one delta's share ([`Mergeable::delta_covering`] says which went) and
    /// those too large to travel ([`MAX_PHOTO_TRAVEL`]). Every alternative's edits go along,
    /// each named. Empty edits make a short message all the same.
    pub fn delta_since(&self, seen: &Versions) -> Vec<u8> {
        self.delta_covering(seen).0
    }

    /// [`Mergeable::delta_since`], and how far a copy that had seen `seen` has seen once it
    /// took the delta in: photos past one delta's share (6 MiB) wait for the
    /// next.
    pub fn delta_covering(&self, seen: &Versions) -> (Vec<u8>, Versions) {
        let mut covered = self.versions();
        let mut budget = PHOTO_BUDGET;
        let mut photos = Vec::new();
        for b in &self.backdrops {
            let id = self.photo_ids.of(b);
            if !covered.photos.contains(&id) || seen.photos.contains(&id) {
                continue;
            }
            if b.bytes.len() > budget {
                covered.photos.remove(&id);
                continue;
            }
            budget -= b.bytes.len();
            photos.push(BackdropWire::from_backdrop(b));
        }
        covered.photos.extend(&seen.photos);
        let bytes = self.encode_delta(self.parts(), seen, self.clock, photos);
        (bytes, covered)
    }

    fn encode_delta<'a>(
        &'a self,
        parts: impl Iterator<Item = (ItemId, &'a Part)>,
        seen: &Versions,
        clock: u64,
        photos: Vec<BackdropWire>,
    ) -> Vec<u8> {
        let delta = Delta {
            photos,
            version: DELTA_VERSION,
            clock,
            names: self.names.clone(),
            open: self.open,
            parts: parts.filter_map(|(id, p)| p.news_since(id, seen)).collect(),
            alternatives: self
                .alternatives
                .iter()
                .filter_map(|(k, i)| news(k, i, seen))
                .collect(),
        };
        crate::compact::pack(&postcard::to_stdvec(&delta).unwrap_or_default())
    }

    /// The copy whose edits `bytes` carry ([`Mergeable::delta_since`]), showing the
    /// alternative the sender shows.
    fn decode_delta(&self, bytes: &[u8]) -> Result<Mergeable, Error> {
        let raw = crate::compact::unpack(bytes)?;
        let delta = read_delta(&raw)?;
        let none = HashMap::new();
        let mut other = Mergeable {
            clock: delta.clock,
            names: delta.names,
            open: delta.open,
            ..Mergeable::empty(self.replica, self.scene.grid)
        };
        for news in delta.parts {
            let id = news.alternative;
            let part = Part::from_news(news)?;
            let slot = if id == other.open {
                &mut other.part
            } else {
                other.others.entry(id).or_default()
            };
            if *slot != Part::default() {
                return Err(damaged(format!("the alternative {id:?} is there twice")));
            }
            *slot = part;
        }
        for i in delta.alternatives {
            if other
                .alternatives
                .insert(i.id, loaded_regs(i.regs, i.tomb, &none)?)
                .is_some()
            {
                return Err(damaged(format!(
                    "the alternative {:?} is there twice",
                    i.id
                )));
            }
        }
        other.backdrops = delta
            .photos
            .into_iter()
            .map(BackdropWire::into_backdrop)
            .collect();
        let newest = other.versions().newest();
        other.clock = other.clock.max(newest);
        Ok(other)
    }

    /// Merges the edits `bytes` carry ([`Mergeable::delta_since`]); returns whether anything
    /// changed. Bytes that do not decode are an error and change nothing.
    pub fn apply_delta(&mut self, bytes: &[u8]) -> Result<bool, Error> {
        let other = self.decode_delta(bytes)?;
        Ok(self.merge(&other))
    }

    /// The alternatives this copy does not show, as the payload of the `.gsk` section
    /// [`super::ALTERNATIVES_SECTION`]; `None` for a scene never forked. The materials are
    /// numbered by name, so that copies holding the same registers write the same bytes.
    pub fn alternatives_section(&self) -> Option<Vec<u8>> {
        if self.others.is_empty() && self.alternatives.is_empty() {
            return None;
        }
        let key = (self.others_rev, self.names.len());
        let mut stored = self
            .others_stored
            .0
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        if let Some((k, bytes)) = &*stored
            && *k == key
        {
            return Some(bytes.clone());
        }
        let bytes = self.encode_others();
        *stored = Some((key, bytes.clone()));
        Some(bytes)
    }

    pub(super) fn encode_others(&self) -> Vec<u8> {
        let mut sorted = self.names.clone();
        sorted.sort();
        sorted.dedup();
        // The others alone, their materials numbered by name.
        let others = Mergeable {
            others: self.others.clone(),
            alternatives: self.alternatives.clone(),
            names: self.names.clone(),
            open: self.open,
            ..Mergeable::empty(self.replica, self.scene.grid)
        };
        let filed = if sorted == self.names {
            others
        } else {
            others.renamed(sorted)
        };
        // The clock of what it holds, so that an edit of the open one leaves it as it is.
        let mut newest = Versions::default();
        let items = self
            .others
            .values()
            .flat_map(Part::items)
            .chain(self.alternatives.values());
        for item in items {
            newest.saw_item(item);
        }
        filed.encode_delta(
            filed.others.iter().map(|(k, p)| (*k, p)),
            &Versions::default(),
            newest.newest(),
            Vec::new(),
        )
    }

    /// Takes in the alternatives a `.gsk` section holds
    /// ([`Mergeable::alternatives_section`]): this copy shows the one the section names.
    pub fn load_alternatives(&mut self, section: &[u8]) -> Result<(), Error> {
        let stored = self.decode_delta(section)?;
        if stored.part != Part::default() {
            return Err(damaged("the shown alternative is stored twice".into()));
        }
        self.open = stored.open;
        self.others.remove(&self.open);
        self.merge(&stored);
        self.others_changed();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Photos travel with edits, as many a delta as its share allows, the others in the
    /// next; one too large for a message stays where it is.
    #[test]
    fn photos_travel_in_shares_and_large_ones_stay() {
        let photo = |name: &str, mb: usize| {
            let mut bytes = crate::backdrop::tests::PNG_1X1.to_vec();
            bytes.resize(mb << 20, 7);
            Backdrop {
                name: name.into(),
                bytes: bytes.into(),
                ..crate::backdrop::tests::backdrop()
            }
        };
        let mut scene = Scene::blank();
        scene.backdrops = vec![
            photo("a.png", 4),
            photo("b.png", 4),
            crate::backdrop::tests::backdrop(),
            photo("huge.png", 7),
        ];
        let host = Mergeable::from_scene(&scene, ReplicaId(1), ReplicaId(2));
        assert_eq!(
            host.versions().photos.len(),
            3,
            "the huge one does not travel"
        );
        let mut joined = Mergeable::blank(ReplicaId(3));
        let mut seen = joined.versions();
        let mut rounds = 0;
        while host.versions().is_ahead_of(&seen) {
            let (delta, covered) = host.delta_covering(&seen);
            assert!(delta.len() < 9 << 20, "{} bytes", delta.len());
            joined.apply_delta(&delta).unwrap();
            seen = covered;
            rounds += 1;
            assert!(rounds < 5, "no progress");
        }
        assert_eq!(rounds, 2);
        assert_eq!(joined.versions(), seen);
        let mut names: Vec<&str> = joined
            .scene()
            .backdrops
            .iter()
            .map(|b| b.name.as_str())
            .collect();
        names.sort_unstable();
        assert_eq!(names, ["a.png", "b.png", "outcrop.png"]);
        // Nothing is news any more, and a copy that has them all is sent none again.
        let (again, _) = host.delta_covering(&joined.versions());
        assert!(again.len() < 200, "{} bytes", again.len());
    }

    /// A journal left by a build without alternatives holds deltas of layout 1: they still
    /// apply, to the main line.
    #[test]
    fn a_delta_of_layout_1_applies_to_the_main_line() {
        let scene = Scene::blank();
        let before = Mergeable::from_scene(&scene, ReplicaId(1), ReplicaId(2));
        let mut edited = before.clone();
        let mut s = edited.scene().clone();
        s.grid.size_m[2] += 10.0;
        edited.commit(&s);
        let delta = edited.delta_since(&before.versions());
        let raw = crate::compact::unpack(&delta).unwrap();
        let now = read_delta(&raw).unwrap();
        let [part] = &now.parts[..] else {
            panic!("one alternative")
        };
        let old = postcard::to_stdvec(&(
            1u32,
            now.clock,
            &now.names,
            &part.settings,
            &part.materials,
            &part.events,
            &part.annotations,
            &part.points,
        ))
        .unwrap();
        let mut forked = before.clone();
        forked.fork("other").unwrap();
        assert!(forked.apply_delta(&crate::compact::pack(&old)).unwrap());
        assert_eq!(forked.scene(), before.scene(), "the open fork is untouched");
        assert_eq!(
            forked.alternative_scene(MAIN).as_ref(),
            Some(edited.scene())
        );
        let bad = postcard::to_stdvec(&(3u32, 0u64)).unwrap();
        let e = forked.apply_delta(&crate::compact::pack(&bad)).unwrap_err();
        assert!(e.to_string().contains("layout 3"), "{e}");
    }
}
