//! The copy a syncing device keeps: the scene file, the copy in memory that every connection
//! merges into, and the journal that makes each edit taken in survive a crash before the
//! file is next written.
//!
//! - An edit from another device is merged, then journalled, then acknowledged.
//! - The file is written (atomically) a moment after the copy changes, and the journal then
//!   cleared. On the next start the journal's edits are merged into the file's copy again
//!   (merging an edit twice changes nothing).
//! - The file is watched: an edit another program saves into it (the app, a `geosketch
//!   replay`) is merged in and sent on.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, SystemTime};

use web_time::Instant;

use anyhow::Context as _;
use geosketch_core::file::{SceneFormat, load_mergeable, save_mergeable};
use geosketch_core::journal::Journal;
use geosketch_core::merge::{Mergeable, ReplicaId, Versions};

use super::protocol::Preview;

/// The file as this copy last wrote or read it.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
struct Seen {
    modified: Option<SystemTime>,
    len: u64,
    crc: u32,
}

/// The state behind the lock.
pub struct State {
    /// The copy every connection merges into.
    pub copy: Mergeable,
    /// Whether the copy holds a scene yet (a device joining with no file has none until the
    /// first edits arrive).
    pub has_scene: bool,
    /// Counts the copy's changes.
    pub generation: u64,
    /// The devices sharing the scene, as the host last said (this device's host first).
    pub devices: Vec<String>,
    /// Counts changes of `devices`.
    pub devices_generation: u64,
    /// What each device is drawing now, and the connection it came over (`None`: this
    /// device).
    pub drawings: BTreeMap<String, (Preview, Option<u64>)>,
    /// Counts changes of `drawings`.
    pub drawings_generation: u64,
    /// The file the copy is kept in (`None`: a page's copy, kept in memory only).
    path: Option<PathBuf>,
    changed_since: Option<Instant>,
    seen: Option<Seen>,
}

/// A copy that connections share.
pub struct SharedCopy {
    state: Mutex<State>,
    /// Apart from the state, so that connections go on forwarding while a record is flushed.
    /// Taken after the state's lock or alone, never the other way round.
    journal: Mutex<Option<Journal>>,
    /// How long after a change the file is written.
    pub save_delay: Duration,
    /// What this device prints: one line per thing worth saying.
    pub say: Box<dyn Fn(&str) + Send + Sync>,
    /// Called on another thread whenever the copy, the devices or the drawings change.
    pub notify: Box<dyn Fn() + Send + Sync>,
}

/// Where the journal of `scene` is: beside it, `NAME.journal`.
pub fn journal_path(scene: &Path) -> PathBuf {
    let mut name = scene.file_name().unwrap_or_default().to_os_string();
    name.push(".journal");
    scene.with_file_name(name)
}

fn seen(path: &Path) -> Option<Seen> {
    let meta = std::fs::metadata(path).ok()?;
    let bytes = std::fs::read(path).ok()?;
    Some(Seen {
        modified: meta.modified().ok(),
        len: meta.len(),
        crc: crc32fast::hash(&bytes),
    })
}

impl SharedCopy {
    /// Opens the copy of the scene at `path`, written by `replica`, with the edits its journal
    /// kept (a crash before they were saved). A missing file is an error unless `may_be_new`,
    /// when the copy starts blank and takes the scene from the first device it joins.
    pub fn open(
        path: &Path,
        replica: ReplicaId,
        may_be_new: bool,
        save_delay: Duration,
        say: Box<dyn Fn(&str) + Send + Sync>,
    ) -> anyhow::Result<SharedCopy> {
        SceneFormat::of_path(path)?;
        let exists = path.exists();
        let copy = if exists || !may_be_new {
            load_mergeable(path, replica)?
        } else {
            Mergeable::blank(replica)
        };
        let journal = journal_path(path);
        let (journal, records) = Journal::open(&journal)?;
        let mut state = State {
            copy,
            has_scene: exists,
            generation: 0,
            devices: Vec::new(),
            devices_generation: 0,
            drawings: BTreeMap::new(),
            drawings_generation: 0,
            path: Some(path.to_path_buf()),
            changed_since: None,
            seen: seen(path),
        };
        let mut recovered = 0;
        for (i, r) in records.iter().enumerate() {
            match state.copy.apply_delta(r) {
                Ok(_) => recovered += 1,
                Err(e) => say(&format!(
                    "the journal's record {} could not be merged and is left out: {e}",
                    i + 1
                )),
            }
        }
        if recovered > 0 {
            state.has_scene = true;
        }
        let shared = SharedCopy {
            state: Mutex::new(state),
            journal: Mutex::new(Some(journal)),
            save_delay,
            say,
            notify: Box::new(|| {}),
        };
        if recovered > 0 {
            (shared.say)(&format!(
                "recovered {recovered} journalled edit(s) not yet saved in {}",
                path.display()
            ));
            shared.save_now()?;
        }
        Ok(shared)
    }

    /// A copy kept in memory only, with no file or journal: a page's, whose document the
    /// page keeps in the browser's storage. Edits it takes in are acknowledged once merged;
    /// should the page be closed before it keeps them, the host still has them and sends
    /// them again on the next connection.
    pub fn in_memory(
        copy: Mergeable,
        has_scene: bool,
        say: Box<dyn Fn(&str) + Send + Sync>,
    ) -> SharedCopy {
        SharedCopy {
            state: Mutex::new(State {
                copy,
                has_scene,
                generation: 0,
                devices: Vec::new(),
                devices_generation: 0,
                drawings: BTreeMap::new(),
                drawings_generation: 0,
                path: None,
                changed_since: None,
                seen: None,
            }),
            journal: Mutex::new(None),
            save_delay: Duration::ZERO,
            say,
            notify: Box::new(|| {}),
        }
    }

    /// The state, locked.
    pub fn lock(&self) -> MutexGuard<'_, State> {
        // A connection that panicked holding the lock left a copy that is still whole (every
        // change to it is one merge); go on with it.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// How far the copy has seen, and its generation.
    pub fn versions(&self) -> (Versions, u64) {
        let s = self.lock();
        (s.copy.versions(), s.generation)
    }

    /// Merges edits another device sent, then journals them: once this returns `Ok`, they
    /// survive this process being killed. Returns whether the copy changed.
    pub fn take_in(&self, delta: &[u8]) -> anyhow::Result<bool> {
        let mut s = self.lock();
        let changed = s.copy.apply_delta(delta)?;
        if changed {
            s.has_scene = true;
            s.changed();
            drop(s);
            (self.notify)();
            // A save between the merge and this append wrote the edits already; one after
            // it clears them with the rest (it holds the state's lock while it clears).
            if let Some(journal) = &mut *self.journal.lock().unwrap_or_else(|p| p.into_inner()) {
                journal.append(delta)?;
            }
        }
        Ok(changed)
    }

    /// Merges the edits of `other` (this device's own, made in the app) that the copy lacks,
    /// journalled like edits from elsewhere. Returns whether the copy changed.
    pub fn merge_in(&self, other: &Mergeable) -> anyhow::Result<bool> {
        let (mut seen, _) = self.versions();
        let theirs = other.versions();
        let mut changed = false;
        // Photos past one delta's share follow in the next.
        loop {
            let (delta, covered) = other.delta_covering(&seen);
            changed |= self.take_in(&delta)?;
            if !theirs.is_ahead_of(&covered) {
                return Ok(changed);
            }
            seen = covered;
        }
    }

    /// The edits a copy that has seen `seen` lacks, and how far it has seen once it took
    /// them in ([`Mergeable::delta_covering`]).
    pub fn delta_since(&self, seen: &Versions) -> (Vec<u8>, Versions) {
        self.lock().copy.delta_covering(seen)
    }

    /// Merges what another program saved into the file since this copy last saw it, and
    /// writes the file when a change is due. Call it every so often.
    pub fn keep(&self) -> anyhow::Result<()> {
        let due = {
            let mut s = self.lock();
            s.merge_file(&*self.say)?;
            s.changed_since
                .is_some_and(|t| t.elapsed() >= self.save_delay)
        };
        if due { self.save_now() } else { Ok(()) }
    }

    /// Writes the file now (if the copy holds a scene) and clears the journal.
    pub fn save_now(&self) -> anyhow::Result<()> {
        let mut s = self.lock();
        let Some(path) = s.path.clone() else {
            s.changed_since = None;
            return Ok(());
        };
        if !s.has_scene {
            return Ok(());
        }
        s.merge_file(&*self.say)?;
        save_mergeable(&path, &s.copy)?;
        s.seen = seen(&path);
        s.changed_since = None;
        if let Some(journal) = &mut *self.journal.lock().unwrap_or_else(|p| p.into_inner()) {
            journal.clear()?;
        }
        Ok(())
    }
}

impl SharedCopy {
    /// Saves and removes the (then empty) journal: for a clean exit.
    pub fn finish(&self) -> anyhow::Result<()> {
        self.save_now()?;
        let s = self.lock();
        if let Some(path) = &s.path
            && (s.has_scene || !path.exists())
        {
            let _ = std::fs::remove_file(journal_path(path));
        }
        Ok(())
    }
}

impl State {
    fn changed(&mut self) {
        self.generation += 1;
        self.changed_since.get_or_insert_with(Instant::now);
    }

    /// Sets who is connected.
    pub fn set_devices(&mut self, devices: Vec<String>) {
        if devices != self.devices {
            self.devices = devices;
            self.devices_generation += 1;
        }
    }

    /// Sets what `device` is drawing (`None`: nothing), as heard over connection `from`
    /// (`None`: drawn here). Returns whether that changed anything.
    pub fn set_drawing(
        &mut self,
        device: &str,
        preview: Option<Preview>,
        from: Option<u64>,
    ) -> bool {
        let changed = match preview {
            Some(p) => {
                let new = (p, from);
                let changed = self.drawings.get(device) != Some(&new);
                self.drawings.insert(device.to_string(), new);
                changed
            }
            None => self.drawings.remove(device).is_some(),
        };
        if changed {
            self.drawings_generation += 1;
        }
        changed
    }

    /// Forgets what came over connection `from` (it closed).
    pub fn forget_drawings_from(&mut self, from: u64) {
        let before = self.drawings.len();
        self.drawings.retain(|_, (_, f)| *f != Some(from));
        if self.drawings.len() != before {
            self.drawings_generation += 1;
        }
    }

    /// Merges the file's edits if another program changed it.
    fn merge_file(&mut self, say: &dyn Fn(&str)) -> anyhow::Result<()> {
        let Some(path) = self.path.clone() else {
            return Ok(());
        };
        let Ok(meta) = std::fs::metadata(&path) else {
            return Ok(());
        };
        if let Some(seen) = self.seen
            && seen.modified == meta.modified().ok()
            && seen.len == meta.len()
        {
            return Ok(());
        }
        let now = seen(&path);
        if now.map(|n| n.crc) == self.seen.map(|s| s.crc) {
            self.seen = now;
            return Ok(());
        }
        let theirs = load_mergeable(&path, self.copy.replica())
            .with_context(|| "the file changed, and its edits could not be read")?;
        let changed = if !self.has_scene || self.copy.shares_history(&theirs) {
            self.copy.merge(&theirs)
        } else {
            // Saved by a program that keeps no history (scene JSON): its scene is an edit of
            // this device's.
            !self.copy.commit(theirs.scene()).is_empty()
        };
        self.seen = now;
        self.has_scene = true;
        if changed {
            say(&format!("merged the edits saved in {}", path.display()));
            self.changed();
        }
        Ok(())
    }
}
