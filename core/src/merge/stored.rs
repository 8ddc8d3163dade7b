//! The registers as a `.gsk` section holds them ([`super::SECTION`]): the values the scene
//! shows are left out, with a checksum per item that notices a scene changed since.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::*;

/// A register as stored: its value as JSON text, or `None` where the value is the one the
/// item's stored value has for that field.
#[derive(Serialize, Deserialize)]
pub(super) struct StoredReg {
    pub(super) key: String,
    pub(super) stamp: Stamp,
    pub(super) value: Option<String>,
}

/// Where a stored item's value is.
#[derive(Serialize, Deserialize)]
pub(super) enum StoredValue<T> {
    /// The next one of the scene's (its events, materials or annotations, in order).
    Scene,
    /// Here (an item the scene does not show).
    Own(T),
    /// Nowhere: every register holds its own value.
    None,
}

#[derive(Serialize, Deserialize)]
pub(super) struct StoredItem<K, T> {
    pub(super) id: K,
    pub(super) regs: Vec<StoredReg>,
    /// A CRC-32 of the values left out, so that a scene changed since is noticed.
    pub(super) same: u32,
    pub(super) tomb: Option<Tomb>,
    pub(super) value: StoredValue<T>,
}

/// `item` as stored beside `value`, whose fields are `fields`.
pub(super) fn stored_item<K, T>(
    id: K,
    item: &Item,
    fields: &HashMap<String, Value>,
    value: StoredValue<T>,
) -> StoredItem<K, T> {
    let regs = stored_regs(item, fields);
    StoredItem {
        id,
        same: omitted_check(&regs, fields),
        regs,
        tomb: item.tomb.clone(),
        value,
    }
}

/// A CRC-32 of the values `regs` leave out, as `fields` has them.
pub(super) fn omitted_check(regs: &[StoredReg], fields: &HashMap<String, Value>) -> u32 {
    let mut h = crc32fast::Hasher::new();
    for r in regs.iter().filter(|r| r.value.is_none()) {
        h.update(r.key.as_bytes());
        h.update(&[0]);
        if let Some(v) = fields.get(&r.key) {
            h.update(v.to_string().as_bytes());
        }
        h.update(&[0]);
    }
    h.finalize()
}

/// The registers as the `.gsk` section [`SECTION`] holds them (deflated postcard). Materials
/// are numbered by their place in `materials` here, the scene's first.
#[derive(Serialize, Deserialize)]
pub(super) struct Stored {
    version: u32,
    clock: u64,
    settings: Vec<StoredReg>,
    materials: Vec<StoredItem<String, Material>>,
    events: Vec<StoredItem<ItemId, (Event, Option<PatternGuide>)>>,
    annotations: Vec<StoredItem<ItemId, Annotation>>,
}

/// The registers of an item with the value of each field that `fields` gives, as stored.
pub(super) fn stored_regs(item: &Item, fields: &HashMap<String, Value>) -> Vec<StoredReg> {
    item.regs
        .iter()
        .map(|(k, r)| StoredReg {
            key: k.clone(),
            stamp: r.stamp,
            value: (fields.get(k) != Some(&r.value)).then(|| r.value.to_string()),
        })
        .collect()
}

/// The registers of a stored item, the values left out taken from `fields`.
pub(super) fn loaded_regs(
    regs: Vec<StoredReg>,
    tomb: Option<Tomb>,
    fields: &HashMap<String, Value>,
) -> Result<Item, Error> {
    let mut item = Item {
        regs: BTreeMap::new(),
        tomb,
        cache: Cache::default(),
    };
    for r in regs {
        let value = match r.value {
            Some(text) => serde_json::from_str(&text)
                .map_err(|e| damaged(format!("the field {:?} does not read ({e})", r.key)))?,
            None => fields
                .get(&r.key)
                .cloned()
                .ok_or_else(|| damaged(format!("the field {:?} has no value", r.key)))?,
        };
        item.regs.insert(
            r.key,
            Reg {
                stamp: r.stamp,
                value,
            },
        );
    }
    Ok(item)
}

/// The items of one collection as stored, the values they leave out taken from the scene's
/// list (`check` says whether a stored item is the scene's next one) or their own value.
pub(super) fn load_items<K: Ord + Clone + std::fmt::Debug, T, S>(
    stored: Vec<StoredItem<K, T>>,
    rewrite: Stamp,
    scene: &[S],
    check: impl Fn(&K, &S) -> Result<(), String>,
    scene_fields: impl Fn(&S) -> HashMap<String, Value>,
    own_fields: impl Fn(&T) -> HashMap<String, Value>,
    what: &str,
) -> Result<BTreeMap<K, Item>, Error> {
    let mut from_scene = scene.iter();
    let mut out = BTreeMap::new();
    for item in stored {
        let fields = match &item.value {
            StoredValue::Scene => {
                let s = from_scene
                    .next()
                    .ok_or_else(|| damaged(format!("more {what} than the scene has")))?;
                check(&item.id, s).map_err(damaged)?;
                scene_fields(s)
            }
            StoredValue::Own(own) => own_fields(own),
            StoredValue::None => HashMap::new(),
        };
        // Values left out that the scene no longer has as written (a program changed the
        // scene and kept the registers) are the scene's now, as a new write.
        let changed = omitted_check(&item.regs, &fields) != item.same;
        let omitted: Vec<String> = item
            .regs
            .iter()
            .filter(|r| r.value.is_none())
            .map(|r| r.key.clone())
            .collect();
        let mut loaded = loaded_regs(item.regs, item.tomb, &fields)?;
        if changed {
            for k in omitted {
                if let Some(r) = loaded.regs.get_mut(&k) {
                    r.stamp = rewrite;
                }
            }
        }
        if out.insert(item.id.clone(), loaded).is_some() {
            return Err(damaged(format!("{what}: {:?} is there twice", item.id)));
        }
    }
    // Should the scene have more, the copy takes them as a new edit (`from_section`).
    Ok(out)
}

pub(super) fn damaged(problem: String) -> Error {
    Error::Damaged(format!("the merge registers: {problem}"))
}

/// The fields of an event (its kind's materials in the numbering the registers use).
pub(super) fn event_field_map(e: &Event, guide: Option<&PatternGuide>) -> HashMap<String, Value> {
    let (variant, fields) = kind_fields(&e.kind);
    let guide = guide.map(|g| PatternGuide {
        event: EventUid(0),
        ..g.clone()
    });
    let mut map: HashMap<String, Value> = fields.into_iter().collect();
    map.insert(NAME.into(), json(&e.name));
    map.insert(KIND.into(), Value::String(variant));
    map.insert(GUIDE.into(), json(&guide));
    map
}

impl Mergeable {
    /// The registers as the payload of the `.gsk` section [`SECTION`], beside the scene
    /// (which holds the values of everything it shows).
    pub fn to_section(&self) -> Vec<u8> {
        // Materials: the scene's first, then the others by name.
        let mut order: Vec<&str> = self
            .scene
            .materials
            .iter()
            .map(|m| m.name.as_str())
            .collect();
        order.extend(
            self.part
                .materials
                .keys()
                .map(String::as_str)
                .filter(|n| self.scene.material_named(n).is_none()),
        );
        // The registers go in the file's numbering, so that copies holding the same edits
        // write the same bytes however each numbered its materials.
        if !self
            .names
            .starts_with(&order.iter().map(|n| n.to_string()).collect::<Vec<_>>())
        {
            // The open alternative alone (the others are stored apart).
            let mut filed = Mergeable {
                names: order.iter().map(|n| n.to_string()).collect(),
                part: Part {
                    settings: self.part.settings.clone(),
                    materials: self.part.materials.clone(),
                    events: BTreeMap::new(),
                    annotations: self.part.annotations.clone(),
                },
                scene: self.scene.clone(),
                event_ids: self.event_ids.clone(),
                annotation_ids: self.annotation_ids.clone(),
                ..Mergeable::empty(self.replica, self.scene.grid)
            };
            for (id, item) in &self.part.events {
                let item = filed.renumbered(self, item);
                filed.part.events.insert(*id, item);
            }
            return filed.to_section();
        }
        let number: HashMap<&str, u32> = order
            .iter()
            .enumerate()
            .map(|(i, n)| (*n, i as u32))
            .collect();
        let to_file = |kind: &mut EventKind| -> bool {
            let mut whole = true;
            for m in kind.materials_mut() {
                match self
                    .names
                    .get(m.0 as usize)
                    .and_then(|n| number.get(n.as_str()))
                {
                    Some(&i) => *m = MaterialId(i),
                    None => whole = false,
                }
            }
            whole
        };
        let materials = order
            .iter()
            .map(|name| {
                let item = &self.part.materials[*name];
                let (value, fields) = match self.scene.material_named(name) {
                    Some(i) => (StoredValue::Scene, material_fields(self.scene.material(i))),
                    None => match material_from(name, item) {
                        Some(m) => {
                            let f = material_fields(&m);
                            (StoredValue::Own(m), f)
                        }
                        None => (StoredValue::None, Vec::new()),
                    },
                };
                stored_item(name.to_string(), item, &fields.into_iter().collect(), value)
            })
            .collect();
        // Events: the scene's in its order, then the others by id.
        let mut events = Vec::new();
        for (e, id) in self.scene.events.iter().zip(&self.event_ids) {
            let item = &self.part.events[id];
            let mut interned = e.clone();
            for m in interned.kind.materials_mut() {
                let name = &self.scene.materials[m.0 as usize].name;
                *m = MaterialId(self.names.iter().position(|n| n == name).unwrap_or(0) as u32);
            }
            let fields = event_field_map(&interned, self.scene.guide_of(e.uid));
            events.push(stored_item(*id, item, &fields, StoredValue::Scene));
        }
        let shown: BTreeSet<&ItemId> = self.event_ids.iter().collect();
        for (id, item) in self
            .part
            .events
            .iter()
            .filter(|(id, _)| !shown.contains(id))
        {
            let variant = item.get(KIND).and_then(Value::as_str).unwrap_or_default();
            let composed = kind_from(item, variant).map(|kind| {
                let name = item
                    .get(NAME)
                    .and_then(|v| serde_json::from_value(v.clone()).ok())
                    .unwrap_or(None);
                let guide: Option<PatternGuide> = item
                    .get(GUIDE)
                    .and_then(|v| serde_json::from_value(v.clone()).ok())
                    .unwrap_or(None);
                (
                    Event {
                        uid: EventUid(0),
                        name,
                        kind,
                    },
                    guide,
                )
            });
            let (value, fields) = match composed {
                Some((e, guide)) => {
                    let fields = event_field_map(&e, guide.as_ref());
                    let mut own = e.clone();
                    if to_file(&mut own.kind) {
                        (StoredValue::Own((own, guide)), fields)
                    } else {
                        (StoredValue::None, HashMap::new())
                    }
                }
                None => (StoredValue::None, HashMap::new()),
            };
            events.push(stored_item(*id, item, &fields, value));
        }
        let mut annotations = Vec::new();
        for (a, id) in self.scene.annotations.iter().zip(&self.annotation_ids) {
            let item = &self.part.annotations[id];
            let fields = HashMap::from([(VALUE.to_string(), json(a))]);
            annotations.push(stored_item(*id, item, &fields, StoredValue::Scene));
        }
        let shown: BTreeSet<&ItemId> = self.annotation_ids.iter().collect();
        for (id, item) in self
            .part
            .annotations
            .iter()
            .filter(|(id, _)| !shown.contains(id))
        {
            annotations.push(stored_item(*id, item, &HashMap::new(), StoredValue::None));
        }
        let stored = Stored {
            version: SECTION_VERSION,
            // The newest stamp, not this copy's clock (which a load or a merge may have moved
            // past it): copies holding the same registers then write the same bytes, and a
            // write after loading still stamps past everything stored.
            // Of the open alternative alone: an edit of another leaves these bytes alone.
            clock: self.alternative_versions(self.open).newest(),
            settings: stored_regs(&self.part.settings, &HashMap::new()),
            materials,
            events,
            annotations,
        };
        crate::compact::pack(&postcard::to_stdvec(&stored).unwrap_or_default())
    }

    /// The `.gsk` sections that keep this copy beside its scene: the registers
    /// ([`SECTION`]) and, once forked, the alternatives it does not show
    /// ([`ALTERNATIVES_SECTION`]).
    pub fn sections(&self) -> Vec<crate::gsk::Section> {
        let mut out = vec![(SECTION, self.to_section())];
        if let Some(a) = self.alternatives_section() {
            out.push((ALTERNATIVES_SECTION, a));
        }
        out
    }

    /// The copy of `scene` that `sections` of its `.gsk` keep ([`Mergeable::sections`]);
    /// without registers, the scene as the edits of the replica its content names
    /// ([`ReplicaId::of_content`]). `replica` writes the edits to come.
    pub fn from_sections(
        scene: &Scene,
        sections: &[([u8; 4], Vec<u8>)],
        replica: ReplicaId,
    ) -> Result<Mergeable, Error> {
        let find = |tag: [u8; 4]| sections.iter().find(|(t, _)| *t == tag).map(|(_, p)| p);
        let mut m = match find(SECTION) {
            Some(r) => Mergeable::from_section(scene, r, replica)?,
            None => Mergeable::from_scene(scene, ReplicaId::of_content(scene), replica),
        };
        if let Some(a) = find(ALTERNATIVES_SECTION) {
            m.load_alternatives(a)?;
        }
        Ok(m)
    }

    /// The copy of `scene` whose registers `section` holds (as [`Mergeable::to_section`]
    /// wrote them); `replica` writes the edits to come. Damaged registers are an error that
    /// says so. Should the registers make another scene than `scene` (a file edited by a
    /// program that kept the section but changed the scene), `scene` is taken as an edit by
    /// `replica`, so that what the file shows is what opens.
    pub fn from_section(
        scene: &Scene,
        section: &[u8],
        replica: ReplicaId,
    ) -> Result<Mergeable, Error> {
        let raw = crate::compact::unpack(section)?;
        let stored: Stored =
            postcard::from_bytes(&raw).map_err(|e| damaged(format!("they do not decode ({e})")))?;
        if stored.version != SECTION_VERSION {
            return Err(Error::Damaged(format!(
                "the merge registers have layout {}, this build reads {SECTION_VERSION}",
                stored.version
            )));
        }
        let mut m = Mergeable {
            clock: stored.clock,
            part: Part {
                settings: loaded_regs(stored.settings, None, &HashMap::new())?,
                ..Part::default()
            },
            backdrops: scene.backdrops.clone(),
            names: stored.materials.iter().map(|m| m.id.clone()).collect(),
            ..Mergeable::empty(replica, scene.grid)
        };
        let rewrite = Stamp {
            clock: stored.clock + 1,
            replica,
        };
        let named = |name: &String, m: &Material| {
            (m.name == *name)
                .then_some(())
                .ok_or_else(|| format!("material {name:?} is not the scene's {:?}", m.name))
        };
        let material = |m: &Material| material_fields(m).into_iter().collect();
        m.part.materials = load_items(
            stored.materials,
            rewrite,
            &scene.materials,
            named,
            material,
            material,
            "materials",
        )?;
        m.part.events = load_items(
            stored.events,
            rewrite,
            &scene.events,
            |_, _| Ok(()),
            |e| event_field_map(e, scene.guide_of(e.uid)),
            |(e, g)| event_field_map(e, g.as_ref()),
            "events",
        )?;
        let annotation = |a: &Annotation| HashMap::from([(VALUE.to_string(), json(a))]);
        m.part.annotations = load_items(
            stored.annotations,
            rewrite,
            &scene.annotations,
            |_, _| Ok(()),
            annotation,
            annotation,
            "annotations",
        )?;
        let newest = m.versions().newest();
        m.clock = m.clock.max(newest);
        m.rebuild();
        if m.scene != *scene {
            m.commit(scene);
        }
        Ok(m)
    }
}
