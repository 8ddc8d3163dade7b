//! The document: the scene being sketched, its undo history, its file, and how it is kept
//! across a crash (the autosave holds all of it).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::Context as _;
use geosketch_core::file::{
    SceneFormat, load_mergeable, mergeable_from_bytes, mergeable_to_bytes, save_mergeable,
};
use geosketch_core::gsk::{scene_from_gsk_with, scene_to_gsk_with};
use geosketch_core::merge::{self, Alternative, Change, ItemId, Mergeable, ReplicaId};
use geosketch_core::{EventUid, Scene};
use serde::{Deserialize, Serialize};

/// Undo steps kept (the oldest are dropped beyond this).
pub const HISTORY_LIMIT: usize = 200;

/// The optional `.gsk` section the autosave keeps the rest of the document in.
const DOCUMENT_SECTION: [u8; 4] = *b"docu";

/// One step of the history: the scene before (or after) a change, and what the change was.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Step {
    label: String,
    /// What the change wrote; undo writes back what it can ([`Mergeable::revert`]).
    change: Change,
}

/// How the user sees each event's layers (not part of the scene file).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LayerDisplay {
    /// Events whose layers are hidden.
    pub hidden: Vec<EventUid>,
    /// Opacity set per event, instead of its material's.
    pub opacity: Vec<(EventUid, f64)>,
}

impl LayerDisplay {
    /// True when the event's layers are shown.
    pub fn visible(&self, uid: EventUid) -> bool {
        !self.hidden.contains(&uid)
    }

    /// Shows or hides an event's layers.
    pub fn set_visible(&mut self, uid: EventUid, visible: bool) {
        self.hidden.retain(|u| *u != uid);
        if !visible {
            self.hidden.push(uid);
        }
    }

    /// The opacity set for an event, if any.
    pub fn opacity(&self, uid: EventUid) -> Option<f64> {
        self.opacity
            .iter()
            .find(|(u, _)| *u == uid)
            .map(|(_, o)| *o)
    }

    /// Sets an event's opacity.
    pub fn set_opacity(&mut self, uid: EventUid, opacity: f64) {
        self.opacity.retain(|(u, _)| *u != uid);
        self.opacity.push((uid, opacity.clamp(0.0, 1.0)));
    }
}

/// What the autosave keeps beside the scene.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Saved {
    path: Option<String>,
    unsaved: bool,
    undo: Vec<Step>,
    redo: Vec<Step>,
    view: LayerDisplay,
}

/// A replica id no other run is likely to have: 64 random bits from the system (the
/// browser's crypto in a page), or where it has none the standard library's random hasher
/// keys, the time and the process.
pub fn fresh_replica() -> ReplicaId {
    use std::hash::{BuildHasher as _, Hasher as _};
    if let Ok(bits) = getrandom::u64() {
        return ReplicaId(bits);
    }
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    h.write_u128(now);
    h.write_u32(std::process::id());
    ReplicaId(h.finish())
}

/// The scene being sketched, with its history.
#[derive(Clone, Debug)]
pub struct Document {
    scene: Arc<Scene>,
    /// The scene with the registers that let it merge with other copies of it.
    copy: Mergeable,
    path: Option<PathBuf>,
    undo: Vec<Step>,
    redo: Vec<Step>,
    unsaved: bool,
    /// How each event's layers are shown.
    view: LayerDisplay,
    /// Changes since the document was opened (every change counts, undo too).
    revision: u64,
    /// The label of the last change while it may still take merged changes.
    merging: Option<String>,
    /// The undo and redo history of each alternative not open, kept for when it opens again
    /// (in memory only: an autosave keeps the open one's).
    stashed: HashMap<ItemId, (Vec<Step>, Vec<Step>)>,
}

impl Document {
    /// A document for `scene`, unsaved, with no history.
    pub fn new(scene: Scene, path: Option<PathBuf>) -> Self {
        let origin = ReplicaId::of_content(&scene);
        Self::of_copy(Mergeable::from_scene(&scene, origin, fresh_replica()), path)
    }

    /// Opens a scene file (with its merge history, if it has one).
    pub fn open(path: &Path) -> anyhow::Result<Self> {
        let copy = load_mergeable(path, fresh_replica())?;
        Ok(Self::of_copy(copy, Some(path.to_path_buf())))
    }

    /// A document from the bytes of a scene file named `name`, which came without its folder
    /// (a browser's upload): as [`Document::open`], under that name.
    pub fn from_file_bytes(name: &Path, bytes: &[u8]) -> anyhow::Result<Self> {
        let copy = mergeable_from_bytes(name, bytes, fresh_replica())?;
        Ok(Self::of_copy(copy, Some(name.to_path_buf())))
    }

    /// The bytes of the scene file in `format` that [`Document::save_as`] would write, for a
    /// file written elsewhere (a browser's download).
    pub fn to_file_bytes(&self, format: SceneFormat) -> anyhow::Result<Vec<u8>> {
        Ok(mergeable_to_bytes(&self.copy, format)?)
    }

    /// A document on a copy shared by another device (*Join*): not saved to a file yet, with
    /// no history of its own, written by a fresh replica.
    pub fn joined(mut copy: Mergeable) -> Self {
        copy.set_replica(fresh_replica());
        let mut doc = Self::of_copy(copy, None);
        doc.unsaved = true;
        doc
    }

    fn of_copy(copy: Mergeable, path: Option<PathBuf>) -> Self {
        Self {
            scene: Arc::new(copy.scene().clone()),
            copy,
            path,
            undo: Vec::new(),
            redo: Vec::new(),
            unsaved: false,
            view: LayerDisplay::default(),
            revision: 0,
            merging: None,
            stashed: HashMap::new(),
        }
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The scene, shared: cheap to keep (a frame request, a panel reading it while the
    /// document changes).
    pub fn shared_scene(&self) -> Arc<Scene> {
        Arc::clone(&self.scene)
    }

    /// How each event's layers are shown.
    pub fn layer_view(&self) -> &LayerDisplay {
        &self.view
    }

    /// Changes how the layers are shown; a change is saved and autosaved like any other.
    pub fn edit_layer_view(&mut self, f: impl FnOnce(&mut LayerDisplay)) {
        let before = self.view.clone();
        f(&mut self.view);
        if self.view != before {
            self.touched();
        }
    }

    /// The file the document was opened from or saved to.
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    /// True when there are changes not saved to the file.
    pub fn is_unsaved(&self) -> bool {
        self.unsaved
    }

    /// Increases with every change (for autosave and redraw decisions).
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// The scene with its merge registers.
    pub fn copy(&self) -> &Mergeable {
        &self.copy
    }

    /// Joins another copy of the scene into this one: afterwards the document has the edits
    /// of both. Not an undo step: undo goes on undoing this device's own changes (and never
    /// the other copy's). Returns whether anything changed.
    pub fn merge(&mut self, other: &Mergeable) -> bool {
        self.merging = None;
        if !self.copy.merge(other) {
            return false;
        }
        self.scene = Arc::new(self.copy.scene().clone());
        self.touched();
        true
    }

    /// Merges the edits another copy had beyond this one's versions
    /// ([`Mergeable::delta_since`]), as [`Document::merge`] does with the whole copy. Bytes
    /// that do not decode are an error and change nothing.
    pub fn merge_delta(&mut self, delta: &[u8]) -> anyhow::Result<bool> {
        self.merging = None;
        if !self.copy.apply_delta(delta)? {
            return Ok(false);
        }
        self.scene = Arc::new(self.copy.scene().clone());
        self.touched();
        Ok(true)
    }

    /// The scene's alternatives (interpretations), the open one marked.
    pub fn alternatives(&self) -> Vec<Alternative> {
        self.copy.alternatives()
    }

    /// The scene of another alternative, for showing it beside the open one.
    pub fn alternative_scene(&self, id: ItemId) -> Option<Scene> {
        self.copy.alternative_scene(id)
    }

    /// Keeps the scene as it is as a new alternative named `name`, and goes on in it (the
    /// one it came from stays as it was). Not an undo step; the new one starts with no
    /// history.
    pub fn fork(&mut self, name: &str) -> anyhow::Result<()> {
        let from = self.copy.open_alternative();
        self.copy.fork(name)?;
        self.stash(from);
        self.scene = Arc::new(self.copy.scene().clone());
        self.touched();
        Ok(())
    }

    /// Opens another alternative, with the undo history it had when last open.
    pub fn switch_to(&mut self, id: ItemId) -> anyhow::Result<()> {
        let from = self.copy.open_alternative();
        if id == from {
            return Ok(());
        }
        self.copy.switch_to(id)?;
        self.stash(from);
        if let Some((undo, redo)) = self.stashed.remove(&id) {
            (self.undo, self.redo) = (undo, redo);
        }
        self.scene = Arc::new(self.copy.scene().clone());
        self.touched();
        Ok(())
    }

    /// Renames an alternative.
    pub fn rename_alternative(&mut self, id: ItemId, name: &str) -> anyhow::Result<()> {
        self.copy.rename_alternative(id, name)?;
        self.touched();
        Ok(())
    }

    /// Deletes an alternative other than the open one.
    pub fn delete_alternative(&mut self, id: ItemId) -> anyhow::Result<()> {
        self.copy.delete_alternative(id)?;
        self.stashed.remove(&id);
        self.touched();
        Ok(())
    }

    /// Puts the history aside for `alternative`, which is no longer open.
    fn stash(&mut self, alternative: ItemId) {
        self.merging = None;
        let undo = std::mem::take(&mut self.undo);
        let redo = std::mem::take(&mut self.redo);
        self.stashed.insert(alternative, (undo, redo));
    }

    /// Records `scene` in the copy and shows what the copy makes of it.
    fn commit(&mut self, scene: &Scene) -> Change {
        let change = self.copy.commit(scene);
        self.scene = Arc::new(self.copy.scene().clone());
        change
    }

    /// Replaces the scene by an edited one as one undoable step. An invalid scene is refused
    /// (and nothing changes); returns whether the scene changed.
    pub fn change(&mut self, label: impl Into<String>, scene: Scene) -> anyhow::Result<bool> {
        self.merging = None;
        if scene == *self.scene {
            return Ok(false);
        }
        scene.validate()?;
        let change = self.commit(&scene);
        self.undo.push(Step {
            label: label.into(),
            change,
        });
        if self.undo.len() > HISTORY_LIMIT {
            self.undo.remove(0);
        }
        self.redo.clear();
        self.touched();
        Ok(true)
    }

    /// Like [`Document::change`], but a change with the same label as the previous merged
    /// change joins its undo step (a slider dragged through many values is one step), until
    /// [`Document::end_merge`] or any other change.
    pub fn change_merged(
        &mut self,
        label: impl Into<String>,
        scene: Scene,
    ) -> anyhow::Result<bool> {
        let label = label.into();
        if self.merging.as_deref() == Some(label.as_str()) && !self.undo.is_empty() {
            if scene == *self.scene {
                return Ok(false);
            }
            scene.validate()?;
            let change = self.commit(&scene);
            if let Some(step) = self.undo.last_mut() {
                step.change.then(change);
            }
            self.redo.clear();
            self.touched();
            return Ok(true);
        }
        let changed = self.change(label.clone(), scene)?;
        if changed {
            self.merging = Some(label);
        }
        Ok(changed)
    }

    /// Ends merging: the next change is a step of its own.
    pub fn end_merge(&mut self) {
        self.merging = None;
    }

    /// Edits the scene with `f` as one undoable step.
    pub fn edit(
        &mut self,
        label: impl Into<String>,
        f: impl FnOnce(&mut Scene),
    ) -> anyhow::Result<bool> {
        let mut scene = Scene::clone(&self.scene);
        f(&mut scene);
        self.change(label, scene)
    }

    fn touched(&mut self) {
        self.unsaved = true;
        self.revision += 1;
    }

    /// What undo would undo.
    pub fn undo_label(&self) -> Option<&str> {
        self.undo.last().map(|s| s.label.as_str())
    }

    /// What redo would redo.
    pub fn redo_label(&self) -> Option<&str> {
        self.redo.last().map(|s| s.label.as_str())
    }

    /// Undoes the last change; returns false when there is none.
    pub fn undo(&mut self) -> bool {
        self.merging = None;
        let Some(step) = self.undo.pop() else {
            return false;
        };
        let change = self.copy.revert(&step.change);
        self.scene = Arc::new(self.copy.scene().clone());
        self.redo.push(Step {
            label: step.label,
            change,
        });
        self.touched();
        true
    }

    /// Redoes the last undone change; returns false when there is none.
    pub fn redo(&mut self) -> bool {
        self.merging = None;
        let Some(step) = self.redo.pop() else {
            return false;
        };
        let change = self.copy.revert(&step.change);
        self.scene = Arc::new(self.copy.scene().clone());
        self.undo.push(Step {
            label: step.label,
            change,
        });
        self.touched();
        true
    }

    /// Undo steps available.
    pub fn undo_depth(&self) -> usize {
        self.undo.len()
    }

    /// Saves the scene to `path` (format by extension), atomically, and makes it the
    /// document's file.
    pub fn save_as(&mut self, path: &Path) -> anyhow::Result<()> {
        SceneFormat::of_path(path)?;
        save_mergeable(path, &self.copy)?;
        self.path = Some(path.to_path_buf());
        self.unsaved = false;
        self.revision += 1;
        Ok(())
    }

    /// The scene was written elsewhere as the file `name` (a browser's file on the device):
    /// that is the document's file now, and the document is saved unless it `changed` since
    /// its bytes were taken.
    pub fn written_to(&mut self, name: &Path, changed: bool) {
        self.path = Some(name.to_path_buf());
        if !changed {
            self.unsaved = false;
        }
        self.revision += 1;
    }

    /// Saves to the document's file, if it has one.
    pub fn save(&mut self) -> anyhow::Result<bool> {
        match self.path.clone() {
            Some(path) => self.save_as(&path).map(|()| true),
            None => Ok(false),
        }
    }

    /// Everything the document is, as `.gsk` bytes: the scene, and in an optional section the
    /// file name, the unsaved flag, the undo and redo history and the layer view.
    pub fn to_autosave(&self) -> anyhow::Result<Vec<u8>> {
        let saved = Saved {
            path: self.path.as_ref().map(|p| p.display().to_string()),
            unsaved: self.unsaved,
            undo: self.undo.clone(),
            redo: self.redo.clone(),
            view: self.view.clone(),
        };
        let extra = postcard::to_stdvec(&saved).context("encoding the history")?;
        let copy = self.copy.sections();
        let mut sections: Vec<([u8; 4], &[u8])> = vec![(DOCUMENT_SECTION, &extra)];
        sections.extend(copy.iter().map(|(t, p)| (*t, p.as_slice())));
        Ok(scene_to_gsk_with(&self.scene, &sections)?)
    }

    /// A document from autosave bytes. A history that does not decode (a newer build's, say)
    /// is dropped; the scene is kept. The edits to come are written by a fresh replica.
    pub fn from_autosave(bytes: &[u8]) -> anyhow::Result<Document> {
        let (gsk, sections) = scene_from_gsk_with(bytes)?;
        let saved = sections
            .iter()
            .find(|(tag, _)| *tag == DOCUMENT_SECTION)
            .and_then(|(_, payload)| postcard::from_bytes::<Saved>(payload).ok())
            .unwrap_or_default();
        let copy = sections
            .iter()
            .any(|(tag, _)| *tag == merge::SECTION)
            .then(|| Mergeable::from_sections(&gsk.scene, &sections, fresh_replica()).ok())
            .flatten();
        // Without its registers the history means nothing: the scene starts afresh.
        let (copy, saved) = match copy {
            Some(copy) => (copy, saved),
            None => {
                let origin = ReplicaId::of_content(&gsk.scene);
                let copy = Mergeable::from_scene(&gsk.scene, origin, fresh_replica());
                let saved = Saved {
                    undo: Vec::new(),
                    redo: Vec::new(),
                    ..saved
                };
                (copy, saved)
            }
        };
        let mut doc = Document::of_copy(copy, saved.path.map(PathBuf::from));
        doc.undo = saved.undo;
        doc.redo = saved.redo;
        doc.unsaved = saved.unsaved;
        doc.view = saved.view;
        Ok(doc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geosketch_core::MaterialId;
    use geosketch_core::event::{EventKind, Layer};

    fn layer(t: f64) -> EventKind {
        EventKind::Layer(Layer {
            thickness_m: t,
            material: MaterialId(0),
        })
    }

    #[test]
    fn a_file_written_elsewhere_is_the_documents_file() {
        let mut d = Document::new(Scene::blank(), None);
        d.edit("layer", |s| {
            s.push(None, layer(1.0));
        })
        .unwrap();
        assert!(d.is_unsaved());
        d.written_to(Path::new("on-the-tablet.gsk"), true);
        assert_eq!(d.path(), Some(Path::new("on-the-tablet.gsk")));
        assert!(d.is_unsaved(), "it changed while it was written");
        let revision = d.revision();
        d.written_to(Path::new("on-the-tablet.gsk"), false);
        assert!(!d.is_unsaved());
        assert!(d.revision() > revision, "the autosave keeps the new name");
        assert_eq!(d.undo_label(), Some("layer"), "the history stays");
    }

    #[test]
    fn undo_and_redo_walk_the_history() {
        let mut d = Document::new(Scene::blank(), None);
        for k in 1..=3 {
            d.edit(format!("layer {k}"), |s| {
                s.push(None, layer(f64::from(k)));
            })
            .unwrap();
        }
        assert_eq!(d.scene().events.len(), 3);
        assert!(d.undo() && d.undo());
        assert_eq!(d.scene().events.len(), 1);
        assert_eq!(d.redo_label(), Some("layer 2"));
        assert!(d.redo());
        assert_eq!(d.scene().events.len(), 2);
        // A new change drops what could have been redone.
        d.edit("layer 4", |s| {
            s.push(None, layer(4.0));
        })
        .unwrap();
        assert!(!d.redo());
        assert_eq!(d.undo_depth(), 3);
    }

    #[test]
    fn merged_changes_make_one_step() {
        let mut d = Document::new(Scene::blank(), None);
        d.edit("layer", |s| {
            s.push(None, layer(1.0));
        })
        .unwrap();
        for t in 2..10 {
            let mut s = d.scene().clone();
            if let EventKind::Layer(l) = &mut s.events[0].kind {
                l.thickness_m = f64::from(t);
            }
            d.change_merged("thickness", s).unwrap();
        }
        d.end_merge();
        let mut s = d.scene().clone();
        if let EventKind::Layer(l) = &mut s.events[0].kind {
            l.thickness_m = 20.0;
        }
        d.change_merged("thickness", s).unwrap();
        assert_eq!(d.undo_depth(), 3);
        d.undo();
        assert!(matches!(&d.scene().events[0].kind, EventKind::Layer(l) if l.thickness_m == 9.0));
        d.undo();
        assert!(matches!(&d.scene().events[0].kind, EventKind::Layer(l) if l.thickness_m == 1.0));
    }

    #[test]
    fn invalid_edits_change_nothing() {
        let mut d = Document::new(Scene::blank(), None);
        assert!(
            d.edit("bad", |s| {
                s.push(None, layer(f64::NAN));
            })
            .is_err()
        );
        assert!(d.scene().events.is_empty());
        assert_eq!(d.undo_depth(), 0);
        assert!(!d.is_unsaved());
    }

    #[test]
    fn the_history_is_kept_across_restarts_and_deep() {
        let mut d = Document::new(Scene::blank(), Some("/tmp/x.json".into()));
        for k in 0..150 {
            d.edit("layer", |s| {
                s.push(None, layer(1.0 + f64::from(k)));
            })
            .unwrap();
        }
        d.undo();
        d.edit_layer_view(|v| v.set_visible(EventUid(3), false));
        let bytes = d.to_autosave().unwrap();
        let mut back = Document::from_autosave(&bytes).unwrap();
        assert_eq!(back.scene(), d.scene());
        assert_eq!(back.undo_depth(), 149);
        assert_eq!(back.path(), Some(Path::new("/tmp/x.json")));
        assert!(back.is_unsaved());
        assert!(!back.view.visible(EventUid(3)));
        for _ in 0..149 {
            assert!(back.undo());
        }
        assert!(back.scene().events.is_empty());
        assert!(back.redo());
        // The restored document is the same copy: it merges with the one saved.
        assert!(back.copy().shares_history(d.copy()));
    }

    fn thickness(d: &Document, k: usize) -> f64 {
        match &d.scene().events[k].kind {
            EventKind::Layer(l) => l.thickness_m,
            _ => f64::NAN,
        }
    }

    #[test]
    fn undo_after_a_merge_never_reverts_a_colleagues_edit() {
        let mut tablet = Document::new(Scene::blank(), None);
        tablet
            .edit("layer", |s| {
                s.push(None, layer(10.0));
            })
            .unwrap();
        // The laptop gets the tablet's layer, then the tablet thickens it and names it...
        let mut laptop = Document::of_copy(tablet.copy().clone(), None);
        laptop.copy.set_replica(fresh_replica());
        tablet
            .edit("thicker", |s| {
                if let EventKind::Layer(l) = &mut s.events[0].kind {
                    l.thickness_m = 20.0;
                }
                s.events[0].name = Some("sand".into());
            })
            .unwrap();
        // ... while the laptop, having seen that, makes it thicker still and adds a layer.
        assert!(laptop.merge(tablet.copy()));
        laptop
            .edit("thickest", |s| {
                if let EventKind::Layer(l) = &mut s.events[0].kind {
                    l.thickness_m = 30.0;
                }
                s.push(None, layer(5.0));
            })
            .unwrap();
        assert!(tablet.merge(laptop.copy()));
        assert_eq!(tablet.scene(), laptop.scene());
        // Undo on the tablet takes back its own name, not the laptop's thickness.
        assert!(tablet.undo());
        assert_eq!(thickness(&tablet, 0), 30.0);
        assert_eq!(tablet.scene().events[0].name, None);
        assert_eq!(tablet.scene().events.len(), 2);
        // Undoing the first layer deletes nothing the laptop edited since.
        assert!(tablet.undo());
        assert_eq!(tablet.scene().events.len(), 2);
        // The laptop's undo takes back its own edit: the tablet's 20 m come back.
        assert!(laptop.merge(tablet.copy()));
        assert!(laptop.undo());
        assert_eq!(thickness(&laptop, 0), 20.0);
        assert_eq!(laptop.scene().events.len(), 1);
        // Merging again brings nothing new.
        let same = laptop.copy().clone();
        assert!(!laptop.merge(&same));
    }
}
