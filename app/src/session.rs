//! The session: every change of the document is written to the application-data folder as it
//! happens, so that a crash, a `kill -9` or a flat battery loses nothing.
//!
//! Each running app writes `session-PID.gsk` (the scene, with its history and file name in an
//! optional section). A clean exit renames it to `last-session.gsk`, which the next start
//! resumes, history included; a `session-PID.gsk` whose process is gone was left by a crash,
//! and the next start offers it for recovery.

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use anyhow::Context as _;
use geosketch_core::file::write_atomic;

use crate::document::Document;

/// The file a clean exit leaves.
const LAST: &str = "last-session.gsk";

/// A session file left behind.
#[derive(Debug)]
pub struct Left {
    /// The file.
    pub path: PathBuf,
    /// When it was last written.
    pub modified: Option<SystemTime>,
    /// What it holds.
    pub document: Document,
}

/// This app's session file.
#[derive(Debug)]
pub struct Session {
    dir: PathBuf,
    own: PathBuf,
    written: Option<u64>,
}

fn session_pid(path: &Path) -> Option<u32> {
    let name = path.file_name()?.to_str()?;
    name.strip_prefix("session-")?
        .strip_suffix(".gsk")?
        .parse()
        .ok()
}

fn read(path: &Path) -> anyhow::Result<Left> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let document =
        Document::from_autosave(&bytes).with_context(|| format!("reading {}", path.display()))?;
    Ok(Left {
        path: path.to_path_buf(),
        modified: std::fs::metadata(path).and_then(|m| m.modified()).ok(),
        document,
    })
}

impl Session {
    /// The session of this process in `dir` (created if missing).
    pub fn open(dir: &Path) -> anyhow::Result<Session> {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating the folder {}", dir.display()))?;
        Ok(Session {
            dir: dir.to_path_buf(),
            own: dir.join(format!("session-{}.gsk", std::process::id())),
            written: None,
        })
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// This process's session file.
    pub fn path(&self) -> &Path {
        &self.own
    }

    /// Sessions of processes that ended without closing them (crashes), newest first. Files
    /// that cannot be read are reported with the reason and left where they are.
    pub fn crashed(&self) -> (Vec<Left>, Vec<String>) {
        let mut found = Vec::new();
        let mut problems = Vec::new();
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return (found, problems);
        };
        for entry in entries.flatten() {
            let path = entry.path();
            let Some(pid) = session_pid(&path) else {
                continue;
            };
            if pid == std::process::id() || geosketch_platform::process_alive(pid) {
                continue;
            }
            match read(&path) {
                Ok(left) => found.push(left),
                Err(e) => problems.push(format!("{e:#}")),
            }
        }
        found.sort_by_key(|l| std::cmp::Reverse(l.modified));
        (found, problems)
    }

    /// The session the last clean exit left, if any.
    pub fn last(&self) -> Option<anyhow::Result<Left>> {
        let path = self.dir.join(LAST);
        path.exists().then(|| read(&path))
    }

    /// Writes the document if it changed since the last write.
    pub fn write(&mut self, document: &Document) -> anyhow::Result<()> {
        if self.written == Some(document.revision()) {
            return Ok(());
        }
        let bytes = document.to_autosave()?;
        write_atomic(&self.own, &bytes)
            .with_context(|| format!("autosaving to {}", self.own.display()))?;
        self.written = Some(document.revision());
        Ok(())
    }

    /// Forgets what was written (a different document is open: write it next time).
    pub fn invalidate(&mut self) {
        self.written = None;
    }

    /// True when the document has changes not yet written.
    pub fn behind(&self, document: &Document) -> bool {
        self.written != Some(document.revision())
    }

    /// Ends the session cleanly: the document (with its history) is kept for the next start,
    /// or, with `keep` false, nothing is.
    pub fn close(mut self, document: &Document, keep: bool) -> anyhow::Result<()> {
        let last = self.dir.join(LAST);
        if keep {
            self.write(document)?;
            std::fs::rename(&self.own, &last)
                .with_context(|| format!("keeping the session in {}", last.display()))?;
        } else {
            remove(&self.own)?;
            remove(&last)?;
        }
        Ok(())
    }
}

/// Removes a session file that was recovered or discarded (a missing file is fine).
pub fn remove(path: &Path) -> anyhow::Result<()> {
    match std::fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e).with_context(|| format!("removing {}", path.display())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geosketch_core::MaterialId;
    use geosketch_core::event::{EventKind, Layer};

    fn temp(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("geosketch-session-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn a_session_left_by_a_dead_process_is_offered_and_a_clean_one_resumed() {
        let dir = temp("left");
        let mut session = Session::open(&dir).unwrap();
        let mut doc = Document::new(geosketch_core::Scene::blank(), None);
        doc.edit("layer", |s| {
            s.push(
                None,
                EventKind::Layer(Layer {
                    thickness_m: 12.0,
                    material: MaterialId(1),
                }),
            );
        })
        .unwrap();
        session.write(&doc).unwrap();
        assert!(!session.behind(&doc));
        // A session of a process that does not exist (pid 4294967295 never does).
        let dead = dir.join("session-4294967295.gsk");
        std::fs::copy(session.path(), &dead).unwrap();
        std::fs::write(dir.join("session-4294967294.gsk"), b"not a scene").unwrap();
        let (found, problems) = session.crashed();
        assert_eq!(found.len(), 1);
        assert_eq!(found[0].path, dead);
        assert_eq!(found[0].document.scene(), doc.scene());
        assert_eq!(found[0].document.undo_depth(), 1);
        assert_eq!(problems.len(), 1, "{problems:?}");
        // Our own session is not a crash.
        assert!(found.iter().all(|l| l.path != session.path()));
        session.close(&doc, true).unwrap();
        let last = Session::open(&dir).unwrap().last().unwrap().unwrap();
        assert_eq!(last.document.scene(), doc.scene());
        assert_eq!(last.document.undo_depth(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
