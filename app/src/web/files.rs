//! Files in the browser: a scene opened from the device with the browser's file picker, a
//! scene saved as a download (`.gsk` or JSON, the bytes the desktop app writes), a section
//! downloaded as an SVG figure.

use std::cell::RefCell;
use std::path::Path;
use std::rc::Rc;

use geosketch_core::file::SceneFormat;
use wasm_bindgen::prelude::*;

use crate::document::Document;
use crate::shell::App;

/// Files picked on the device and read, waiting for the next frame: name and bytes, or why
/// the file could not be read.
pub(super) type Picked = Rc<RefCell<Vec<(String, Result<Vec<u8>, String>)>>>;

/// Opens the browser's file picker for scene files; what is picked lands in `picked`, and
/// `wake` asks for the frame that opens it.
pub(super) fn pick(picked: &Picked, wake: impl Fn() + 'static) -> Result<(), JsValue> {
    let document = web_sys::window()
        .and_then(|w| w.document())
        .ok_or_else(|| JsValue::from_str("no document"))?;
    let input: web_sys::HtmlInputElement = document.create_element("input")?.dyn_into()?;
    input.set_type("file");
    input.set_accept(".gsk,.json");
    // In the page (hidden) while it waits: some browsers open no picker for an input outside.
    input.style().set_property("display", "none")?;
    document
        .body()
        .ok_or_else(|| JsValue::from_str("no body"))?
        .append_child(&input)?;
    let picked = Rc::clone(picked);
    let chosen = input.clone();
    let wake = Rc::new(wake);
    let on_change = Closure::<dyn FnMut()>::new(move || {
        chosen.remove();
        let Some(file) = chosen.files().and_then(|f| f.get(0)) else {
            return;
        };
        let name = file.name();
        let (picked, wake) = (Rc::clone(&picked), Rc::clone(&wake));
        let read = file.array_buffer();
        wasm_bindgen_futures::spawn_local(async move {
            let bytes = wasm_bindgen_futures::JsFuture::from(read)
                .await
                .map(|buffer| js_sys::Uint8Array::new(&buffer).to_vec())
                .map_err(|e| format!("the browser could not read it ({e:?})"));
            picked.borrow_mut().push((name, bytes));
            wake();
        });
    });
    input.set_onchange(Some(on_change.as_ref().unchecked_ref()));
    // The input lives as long as its listener: both go with the page, one per pick.
    on_change.forget();
    input.click();
    Ok(())
}

/// Opens the files picked since the last frame.
pub(super) fn open_picked(app: &mut App, picked: &Picked) {
    let files: Vec<_> = picked.borrow_mut().drain(..).collect();
    for (name, bytes) in files {
        let path = Path::new(&name);
        match bytes
            .map_err(anyhow::Error::msg)
            .and_then(|b| Document::from_file_bytes(path, &b))
        {
            Ok(doc) => app.open_read(path, doc),
            Err(e) => app.error(format!("{name} could not be opened: {e:#}")),
        }
    }
}

/// The name of the scene's file without its extension, or `sketch`.
fn stem(app: &App) -> String {
    app.editor
        .doc()
        .path()
        .and_then(|p| p.file_stem())
        .map_or("sketch".to_string(), |s| s.to_string_lossy().into_owned())
}

/// Downloads the open section, or the block's south face, as an SVG figure (the desktop's
/// *Export SVG*, with the face it offers first).
pub(super) fn download_figure(app: &mut App) {
    let name = format!("{}-section.svg", stem(app));
    let result = app
        .editor
        .svg_figure(geosketch_core::geometry::Face::South)
        .map_err(|e| format!("{e:#}"))
        .and_then(|svg| {
            offer(&name, svg.as_bytes(), "image/svg+xml").map_err(|e| format!("{e:?}"))
        });
    match result {
        Ok(()) => app.info(format!("Saved {name} to the browser's downloads.")),
        Err(e) => app.error(format!("{name} could not be made: {e}")),
    }
}

/// Saves the scene as a download in `format`, named after its file (or `sketch`).
pub(super) fn download(app: &mut App, format: SceneFormat) {
    let stem = stem(app);
    let doc = app.editor.doc();
    let name = match format {
        SceneFormat::Gsk => format!("{stem}.gsk"),
        SceneFormat::Json => format!("{stem}.json"),
    };
    let result = doc
        .to_file_bytes(format)
        .map_err(|e| format!("{e:#}"))
        .and_then(|bytes| {
            offer(&name, &bytes, "application/octet-stream").map_err(|e| format!("{e:?}"))
        });
    match result {
        Ok(()) => {
            let mut text = format!("Saved {name} to the browser's downloads.");
            if format == SceneFormat::Json {
                if app.editor.doc().alternatives().len() > 1 {
                    text.push_str(" JSON keeps the open interpretation only; .gsk keeps them all.");
                }
                if !app.editor.scene().backdrops.is_empty() {
                    text.push_str(" Its photos are named, not held: .gsk holds them.");
                }
            }
            app.info(text);
        }
        Err(e) => app.error(format!("{name} could not be saved: {e}")),
    }
}

/// Hands `bytes` to the browser as a download named `name`, of the MIME type `kind`.
fn offer(name: &str, bytes: &[u8], kind: &str) -> Result<(), JsValue> {
    let window = web_sys::window().ok_or_else(|| JsValue::from_str("no window"))?;
    let document = window
        .document()
        .ok_or_else(|| JsValue::from_str("no document"))?;
    let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes));
    let options = web_sys::BlobPropertyBag::new();
    options.set_type(kind);
    let blob = web_sys::Blob::new_with_u8_array_sequence_and_options(&parts, &options)?;
    let url = web_sys::Url::create_object_url_with_blob(&blob)?;
    let link: web_sys::HtmlAnchorElement = document.create_element("a")?.dyn_into()?;
    link.set_href(&url);
    link.set_download(name);
    link.click();
    // The address is given back once the browser has taken the file.
    let revoke = Closure::once_into_js(move || {
        let _ = web_sys::Url::revoke_object_url(&url);
    });
    window.set_timeout_with_callback_and_timeout_and_arguments_0(revoke.unchecked_ref(), 60_000)?;
    Ok(())
}
