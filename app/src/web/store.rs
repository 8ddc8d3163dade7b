//! Keeping the sketch in the browser: every change is written to the page's local storage,
//! so a tab closed, reloaded or killed gives the sketch back at the next visit.
//!
//! Local storage holds text only, so the autosave bytes (the same `.gsk` the desktop app's
//! session keeps) are stored in base64; browsers give a page about 5 MB of it, which holds
//! scenes of a few hundred events. A scene too large for it is said so, and stays open.

use crate::base64::{decode, encode};
use crate::document::Document;

/// The key of the sketch in local storage.
const KEY: &str = "geosketch.autosave";

/// The key of the sketch a joined scene replaced (see [`keep_aside`]).
const ASIDE: &str = "geosketch.before-joining";

/// Seconds between writes while changes keep coming under a held pointer (a slider dragged).
pub(super) const INTERVAL_S: f64 = 0.3;

fn storage() -> Result<web_sys::Storage, String> {
    web_sys::window()
        .and_then(|w| w.local_storage().ok().flatten())
        .ok_or_else(|| "this browser gives the page no storage (a private window?)".to_string())
}

/// Writes `doc`.
pub(super) fn write(doc: &Document) -> Result<(), String> {
    write_at(KEY, doc)
}

/// Keeps `doc` aside, apart from the open sketch: the one a joined scene replaces.
pub(crate) fn keep_aside(doc: &Document) -> Result<(), String> {
    write_at(ASIDE, doc)
}

/// The sketch kept aside, taken out of the storage (it is open again, and kept as the
/// open sketch is).
pub(crate) fn take_aside() -> Option<Result<Document, String>> {
    let doc = read_at(ASIDE)?;
    if doc.is_ok()
        && let Ok(s) = storage()
    {
        let _ = s.remove_item(ASIDE);
    }
    Some(doc)
}

/// Whether a sketch is kept aside.
pub(crate) fn has_aside() -> bool {
    storage().is_ok_and(|s| s.get_item(ASIDE).ok().flatten().is_some())
}

fn write_at(key: &str, doc: &Document) -> Result<(), String> {
    let bytes = doc.to_autosave().map_err(|e| format!("{e:#}"))?;
    storage()?.set_item(key, &encode(&bytes)).map_err(|_| {
        format!(
            "the browser's storage for this page is full ({} KB to keep); \
                 save the sketch with Save to keep it",
            bytes.len().div_ceil(1024)
        )
    })
}

/// The sketch kept at the last visit, if there is one: `Err` says why it cannot be read (the
/// stored text is left as it is, for a newer build to read).
pub(super) fn read() -> Option<Result<Document, String>> {
    read_at(KEY)
}

fn read_at(key: &str) -> Option<Result<Document, String>> {
    let text = storage().ok()?.get_item(key).ok()??;
    Some(
        decode(&text)
            .ok_or_else(|| "the kept sketch is damaged".to_string())
            .and_then(|bytes| Document::from_autosave(&bytes).map_err(|e| format!("{e:#}"))),
    )
}
