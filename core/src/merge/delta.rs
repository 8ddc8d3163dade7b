//! What one copy has beyond another ([`Versions`], [`Mergeable::delta_since`],
//! [`Mergeable::apply_delta`]): the catch-up of the live sync.

use std::collections::{BTreeMap, HashMap};

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::stored::{
    StoredItem, StoredReg, StoredValue, damaged, event_field_map, loaded_regs, omitted_check,
};
use super::*;

/// How far a copy has seen each replica's edits: the greatest clock of its writes seen.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Versions(pub BTreeMap<ReplicaId, u64>);

impl Versions {
    fn saw(&mut self, stamp: Stamp) {
        let c = self.0.entry(stamp.replica).or_insert(0);
        *c = (*c).max(stamp.clock);
    }

    /// Whether a write with `stamp` is news to a copy that has seen this far.
    fn is_new(&self, stamp: Stamp) -> bool {
        self.0.get(&stamp.replica).is_none_or(|&c| stamp.clock > c)
    }

    /// Whether a copy that has seen this far has edits that one which saw `seen` lacks.
    pub fn is_ahead_of(&self, seen: &Versions) -> bool {
        self.0
            .iter()
            .any(|(&replica, &clock)| seen.is_new(Stamp { clock, replica }))
    }

    /// Takes in what `other` has seen too.
    pub fn join(&mut self, other: &Versions) {
        for (&replica, &clock) in &other.0 {
            self.saw(Stamp { clock, replica });
        }
    }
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
    let plain = news(id, item, seen)?;
    // Drawn curves are long as JSON text: where they changed, the event goes whole.
    let kind_text: usize = plain
        .regs
        .iter()
        .filter(|r| r.key.contains('.'))
        .map(|r| r.value.as_ref().map_or(0, String::len))
        .sum();
    let kind_changed = kind_text > 256;
    let variant = item.get(KIND).and_then(Value::as_str).unwrap_or_default();
    let event = kind_from(item, variant)
        .filter(|_| kind_changed)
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
            id: plain.id,
            same: plain.same,
            regs: plain.regs,
            tomb: plain.tomb,
            value: StoredValue::None,
        });
    };
    let guide: Option<PatternGuide> = item.read(GUIDE).unwrap_or(None);
    let fields = event_field_map(&e, guide.as_ref());
    let regs: Vec<StoredReg> = plain
        .regs
        .into_iter()
        .map(|r| StoredReg {
            value: r.value.filter(|_| fields.get(&r.key) != item.get(&r.key)),
            ..r
        })
        .collect();
    Some(StoredItem {
        id: plain.id,
        same: omitted_check(&regs, &fields),
        regs,
        tomb: plain.tomb,
        value: StoredValue::Own((e, guide)),
    })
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
            for r in item.regs.values() {
                v.saw(r.stamp);
            }
            if let Some(t) = &item.tomb {
                v.saw(t.stamp);
            }
        }
        v
    }

    /// How far this copy has seen the edits of one alternative (empty for one it lacks): a
    /// cheap way to tell that its scene changed.
    pub fn alternative_versions(&self, alternative: ItemId) -> Versions {
        let mut v = Versions::default();
        if let Some((_, part)) = self.parts().find(|(id, _)| *id == alternative) {
            for item in part.items() {
                for r in item.regs.values() {
                    v.saw(r.stamp);
                }
                if let Some(t) = &item.tomb {
                    v.saw(t.stamp);
                }
            }
        }
        v
    }

    /// The edits this copy has that a copy which has seen `seen` lacks, as bytes for
    /// [`Mergeable::apply_delta`]: after it, that copy is as if it had merged this one (photos
    /// excepted: they travel with whole copies). Every alternative's edits go along, each
    /// named. Empty edits make a short message all the same.
    pub fn delta_since(&self, seen: &Versions) -> Vec<u8> {
        self.encode_delta(self.parts(), seen, self.clock)
    }

    fn encode_delta<'a>(
        &'a self,
        parts: impl Iterator<Item = (ItemId, &'a Part)>,
        seen: &Versions,
        clock: u64,
    ) -> Vec<u8> {
        let delta = Delta {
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
        let newest = other.versions().0.values().copied().max().unwrap_or(0);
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
        let mut sorted = self.names.clone();
        sorted.sort();
        sorted.dedup();
        let filed = if sorted == self.names {
            std::borrow::Cow::Borrowed(self)
        } else {
            std::borrow::Cow::Owned(self.renamed(sorted))
        };
        let newest = self.versions().0.values().copied().max().unwrap_or(0);
        Some(filed.encode_delta(
            filed.others.iter().map(|(k, p)| (*k, p)),
            &Versions::default(),
            newest,
        ))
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
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
