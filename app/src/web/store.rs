//! Keeping the sketch in the browser: every change is written to the page's storage, so a
//! tab closed, reloaded or killed gives the sketch back at the next visit.
//!
//! The autosave bytes (the same `.gsk` the desktop app's session keeps) go to the page's
//! IndexedDB, which holds as much as the device's disk allows (photos and all). A write there
//! completes a moment later, and one still under way when the tab is killed is lost; so a
//! sketch that fits is also written to local storage at once (as base64; browsers give it
//! about 5 MB), and a larger one removes its copy there. At the next visit local storage's
//! copy, when there is one, is the latest; else IndexedDB's is.

use std::cell::RefCell;

use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::JsFuture;

use crate::base64::{decode, encode};
use crate::document::Document;

/// The key of the sketch.
const KEY: &str = "geosketch.autosave";

/// The key of the sketch a joined scene replaced (see [`keep_aside`]).
const ASIDE: &str = "geosketch.before-joining";

/// The page's database, and its one store of sketches by key.
const DB: &str = "geosketch";
const STORE: &str = "sketches";

/// The largest base64 text written to local storage beside the database.
const MIRROR_LIMIT: usize = 3 << 20;

/// Seconds between writes while changes keep coming under a held pointer (a slider dragged).
pub(super) const INTERVAL_S: f64 = 0.3;

thread_local! {
    /// The database, once open (`None`: the browser gives none; local storage alone then).
    static DATABASE: RefCell<Option<web_sys::IdbDatabase>> = const { RefCell::new(None) };
    /// Why the last write to the database failed, not yet said.
    static FAILED: RefCell<Option<String>> = const { RefCell::new(None) };
    /// The sketch kept aside, as written.
    static KEPT_ASIDE: RefCell<Option<Vec<u8>>> = const { RefCell::new(None) };
}

fn local_storage() -> Result<web_sys::Storage, String> {
    web_sys::window()
        .and_then(|w| w.local_storage().ok().flatten())
        .ok_or_else(|| "this browser gives the page no storage (a private window?)".to_string())
}

/// A future of what an IndexedDB request gives.
fn finished(request: &web_sys::IdbRequest) -> JsFuture {
    let promise = js_sys::Promise::new(&mut |resolve, reject| {
        let (ok, bad) = (request.clone(), request.clone());
        let on_success = Closure::once_into_js(move || {
            let _ = resolve.call1(&JsValue::NULL, &ok.result().unwrap_or(JsValue::UNDEFINED));
        });
        let on_error = Closure::once_into_js(move || {
            let why = bad
                .error()
                .ok()
                .flatten()
                .map_or_else(|| "refused".to_string(), |e| e.message());
            let _ = reject.call1(&JsValue::NULL, &JsValue::from_str(&why));
        });
        request.set_onsuccess(Some(on_success.unchecked_ref()));
        request.set_onerror(Some(on_error.unchecked_ref()));
    });
    JsFuture::from(promise)
}

async fn open_database() -> Result<web_sys::IdbDatabase, JsValue> {
    let factory = web_sys::window()
        .and_then(|w| w.indexed_db().ok().flatten())
        .ok_or_else(|| JsValue::from_str("no IndexedDB"))?;
    let request = factory.open_with_u32(DB, 1)?;
    // The first visit makes the store.
    let upgrading = request.clone();
    let on_upgrade = Closure::once_into_js(move || {
        if let Ok(db) = upgrading.result()
            && let Ok(db) = db.dyn_into::<web_sys::IdbDatabase>()
        {
            let _ = db.create_object_store(STORE);
        }
    });
    request.set_onupgradeneeded(Some(on_upgrade.unchecked_ref()));
    finished(&request).await?.dyn_into()
}

fn store(
    db: &web_sys::IdbDatabase,
    mode: web_sys::IdbTransactionMode,
) -> Option<web_sys::IdbObjectStore> {
    db.transaction_with_str_and_mode(STORE, mode)
        .and_then(|t| t.object_store(STORE))
        .ok()
}

/// The bytes the database keeps under `key`.
async fn database_read(db: &web_sys::IdbDatabase, key: &str) -> Option<Vec<u8>> {
    let request = store(db, web_sys::IdbTransactionMode::Readonly)?
        .get(&JsValue::from_str(key))
        .ok()?;
    let value = finished(&request).await.ok()?;
    value
        .dyn_into::<js_sys::Uint8Array>()
        .ok()
        .map(|a| a.to_vec())
}

/// Writes `bytes` under `key` in the database; a failure is said at the next write.
fn database_write(key: &str, bytes: &[u8]) {
    DATABASE.with_borrow(|db| {
        let Some(db) = db else { return };
        let put = store(db, web_sys::IdbTransactionMode::Readwrite).and_then(|s| {
            s.put_with_key(&js_sys::Uint8Array::from(bytes), &JsValue::from_str(key))
                .ok()
        });
        let Some(request) = put else {
            FAILED.set(Some("the browser's database refused the sketch".into()));
            return;
        };
        let on_error = Closure::once_into_js(move || {
            FAILED.set(Some(
                "the browser's database for this page is full, or refused the sketch".into(),
            ));
        });
        request.set_onerror(Some(on_error.unchecked_ref()));
    });
}

/// Opens the page's storage and reads the sketch kept at the last visit, if there is one:
/// `Err` says why it cannot be read (it is left as it is, for a newer build to read).
pub(super) async fn open_and_read() -> Option<Result<Document, String>> {
    let db = open_database().await.ok();
    let mirrored = local_storage()
        .ok()
        .and_then(|s| s.get_item(KEY).ok().flatten())
        .map(|text| decode(&text).ok_or_else(|| "the kept sketch is damaged".to_string()));
    let kept = match (mirrored, &db) {
        (Some(bytes), _) => Some(bytes),
        (None, Some(db)) => database_read(db, KEY).await.map(Ok),
        (None, None) => None,
    };
    if let Some(db) = &db {
        KEPT_ASIDE.set(database_read(db, ASIDE).await);
    }
    DATABASE.set(db);
    kept.map(|bytes| bytes.and_then(|b| Document::from_autosave(&b).map_err(|e| format!("{e:#}"))))
}

/// Writes `doc`: to the database, and to local storage at once when it fits there.
pub(super) fn write(doc: &Document) -> Result<(), String> {
    let bytes = doc.to_autosave().map_err(|e| format!("{e:#}"))?;
    let failed = FAILED.take();
    let has_database = DATABASE.with_borrow(Option::is_some);
    database_write(KEY, &bytes);
    let storage = local_storage();
    let text = encode(&bytes);
    let mirrored = text.len() <= MIRROR_LIMIT
        && storage
            .as_ref()
            .is_ok_and(|s| s.set_item(KEY, &text).is_ok());
    if !mirrored && let Ok(s) = &storage {
        // An older copy there would be read before the database's newer one.
        let _ = s.remove_item(KEY);
    }
    match (has_database, mirrored, failed) {
        (_, _, Some(why)) => Err(why),
        (true, _, None) | (false, true, None) => Ok(()),
        (false, false, None) => Err(format!(
            "the browser's storage for this page is full ({} KB to keep); \
             save the sketch with Save to keep it",
            bytes.len().div_ceil(1024)
        )),
    }
}

/// Keeps `doc` aside, apart from the open sketch: the one a joined scene replaces.
pub(crate) fn keep_aside(doc: &Document) -> Result<(), String> {
    let bytes = doc.to_autosave().map_err(|e| format!("{e:#}"))?;
    if !DATABASE.with_borrow(Option::is_some) {
        return Err("this browser gives the page no database to keep it in".into());
    }
    database_write(ASIDE, &bytes);
    KEPT_ASIDE.set(Some(bytes));
    Ok(())
}

/// The sketch kept aside, taken out of the storage (it is open again, and kept as the open
/// sketch is).
pub(crate) fn take_aside() -> Option<Result<Document, String>> {
    let bytes = KEPT_ASIDE.take()?;
    let doc = Document::from_autosave(&bytes).map_err(|e| format!("{e:#}"));
    if doc.is_ok() {
        DATABASE.with_borrow(|db| {
            if let Some(s) = db
                .as_ref()
                .and_then(|db| store(db, web_sys::IdbTransactionMode::Readwrite))
            {
                let _ = s.delete(&JsValue::from_str(ASIDE));
            }
        });
    } else {
        KEPT_ASIDE.set(Some(bytes));
    }
    Some(doc)
}

/// Whether a sketch is kept aside.
pub(crate) fn has_aside() -> bool {
    KEPT_ASIDE.with_borrow(Option::is_some)
}

/// Keeps a setting of this device (`name`, as text) in the page's local storage.
pub(crate) fn keep_setting(name: &str, value: &str) -> Result<(), String> {
    local_storage()?
        .set_item(&format!("geosketch-setting-{name}"), value)
        .map_err(|e| format!("the browser refused to keep it: {e:?}"))
}

/// A setting of this device kept earlier, if any.
pub(crate) fn setting(name: &str) -> Option<String> {
    local_storage()
        .ok()?
        .get_item(&format!("geosketch-setting-{name}"))
        .ok()
        .flatten()
}
