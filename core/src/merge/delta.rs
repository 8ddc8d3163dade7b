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
/// spelled out.
#[derive(Serialize, Deserialize)]
pub(super) struct Delta {
    version: u32,
    clock: u64,
    /// The sender's numbering of materials, which the event values use.
    names: Vec<String>,
    settings: Vec<StoredReg>,
    materials: Vec<StoredItem<String, ()>>,
    /// Events whose drawn curves changed carry the event, its points in `points`.
    events: Vec<StoredItem<ItemId, (Event, Option<PatternGuide>)>>,
    annotations: Vec<StoredItem<ItemId, ()>>,
    /// The drawn points of the events carried, compact as in a `.gsk` (`PNTS`).
    points: Vec<u8>,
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

impl Mergeable {
    /// How far this copy has seen each replica's edits.
    pub fn versions(&self) -> Versions {
        let mut v = Versions::default();
        let items = std::iter::once(&self.settings)
            .chain(self.materials.values())
            .chain(self.events.values())
            .chain(self.annotations.values());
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

    /// The edits this copy has that a copy which has seen `seen` lacks, as bytes for
    /// [`Mergeable::apply_delta`]: after it, that copy is as if it had merged this one (photos
    /// excepted: they travel with whole copies). Empty edits make a short message all the
    /// same.
    pub fn delta_since(&self, seen: &Versions) -> Vec<u8> {
        let mut delta = Delta {
            version: SECTION_VERSION,
            clock: self.clock,
            names: self.names.clone(),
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
        // The events carried go without their points, which follow compact.
        let mut carried: Vec<Event> = delta
            .events
            .iter()
            .filter_map(|i| match &i.value {
                StoredValue::Own((e, _)) => Some(e.clone()),
                _ => None,
            })
            .collect();
        delta.points = crate::compact::take_points(&mut carried).unwrap_or_default();
        let mut carried = carried.into_iter();
        for i in &mut delta.events {
            if let StoredValue::Own((e, _)) = &mut i.value
                && let Some(c) = carried.next()
            {
                *e = c;
            }
        }
        crate::compact::pack(&postcard::to_stdvec(&delta).unwrap_or_default())
    }

    /// Merges the edits `bytes` carry ([`Mergeable::delta_since`]); returns whether anything
    /// changed. Bytes that do not decode are an error and change nothing.
    pub fn apply_delta(&mut self, bytes: &[u8]) -> Result<bool, Error> {
        let raw = crate::compact::unpack(bytes)?;
        let delta: Delta = postcard::from_bytes(&raw)
            .map_err(|e| damaged(format!("the edits do not decode ({e})")))?;
        if delta.version != SECTION_VERSION {
            return Err(damaged(format!(
                "the edits have layout {}, this build reads {SECTION_VERSION}",
                delta.version
            )));
        }
        let Delta {
            clock,
            names,
            settings,
            materials,
            events,
            annotations,
            points,
            ..
        } = delta;
        let none = HashMap::new();
        let mut other = Mergeable {
            clock,
            settings: loaded_regs(settings, None, &none)?,
            names,
            ..Mergeable::empty(self.replica, self.scene.grid)
        };
        for i in materials {
            other
                .materials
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
            other
                .events
                .insert(i.id, loaded_regs(i.regs, i.tomb, &fields)?);
        }
        for i in annotations {
            other
                .annotations
                .insert(i.id, loaded_regs(i.regs, i.tomb, &none)?);
        }
        let newest = other.versions().0.values().copied().max().unwrap_or(0);
        other.clock = other.clock.max(newest);
        Ok(self.merge(&other))
    }
}
