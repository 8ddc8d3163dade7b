//! Files in the browser: a scene or a photo opened from the device, a scene saved (`.gsk` or
//! JSON, the bytes the desktop app writes), a section downloaded as an SVG figure, a view
//! downloaded as PNG.
//!
//! Where the browser has the File System Access API (Chrome and Edge on a computer), scenes
//! are opened and saved through its pickers, and the file a scene came from or went to is
//! written again by the next save without asking, as on the desktop. Elsewhere (Safari,
//! Firefox, browsers on tablets) a file input opens and a download saves.

use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use geosketch_core::file::SceneFormat;
use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::JsFuture;

use super::{Mark, mark};
use crate::document::Document;
use crate::shell::App;

/// What a file is picked for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Purpose {
    /// A scene to open.
    Scene,
    /// A photo of the outcrop to put behind the open section.
    Photo,
    /// A digital elevation model to make the ground.
    Terrain,
}

/// A file picked on the device and read.
struct Picked {
    purpose: Purpose,
    name: String,
    /// The bytes, or why the file could not be read.
    bytes: Result<Vec<u8>, String>,
    /// The file's handle where the File System Access API gave one.
    handle: Option<JsValue>,
}

/// A save through the File System Access API that ended.
struct Saved {
    /// The file's name as the device has it.
    name: String,
    handle: JsValue,
    /// The document when its bytes were taken.
    mark: Mark,
    /// `Err` with the reason; `Ok(false)` when the picker was closed without a file.
    result: Result<bool, String>,
}

/// What the page's files did since the last frame, and the file the sketch is in.
#[derive(Default)]
pub(super) struct Files {
    picked: Vec<Picked>,
    saved: Vec<Saved>,
    /// The file the document was last opened from or saved to through the File System Access
    /// API: its name and handle.
    file: Option<(PathBuf, JsValue)>,
    /// A save is under way (another waits for it).
    saving: bool,
}

/// [`Files`] as the frame and the browser's callbacks share it.
pub(super) type Shared = Rc<RefCell<Files>>;

fn window() -> Result<web_sys::Window, JsValue> {
    web_sys::window().ok_or_else(|| JsValue::from_str("no window"))
}

/// True where the browser has the File System Access API's pickers.
fn file_system_access() -> bool {
    let Some(window) = web_sys::window() else {
        return false;
    };
    ["showOpenFilePicker", "showSaveFilePicker"]
        .iter()
        .all(|name| {
            js_sys::Reflect::get(&window, &JsValue::from_str(name)).is_ok_and(|f| f.is_function())
        })
}

/// Calls `target.name(...args)` and waits for what its promise gives.
async fn call(target: &JsValue, name: &str, args: &[JsValue]) -> Result<JsValue, JsValue> {
    let function: js_sys::Function = js_sys::Reflect::get(target, &JsValue::from_str(name))?
        .dyn_into()
        .map_err(|_| JsValue::from_str(&format!("the browser has no {name}")))?;
    let args: js_sys::Array = args.iter().collect();
    let value = function.apply(target, &args)?;
    JsFuture::from(js_sys::Promise::resolve(&value)).await
}

/// A JavaScript value for a JSON text made here (the pickers' options).
fn json(value: &serde_json::Value) -> Result<JsValue, JsValue> {
    js_sys::JSON::parse(&value.to_string())
}

/// The `name` of an error the browser gave (`AbortError` when a picker was closed).
fn error_name(e: &JsValue) -> String {
    js_sys::Reflect::get(e, &JsValue::from_str("name"))
        .ok()
        .and_then(|n| n.as_string())
        .unwrap_or_default()
}

/// An error the browser gave, in words.
fn error_text(e: &JsValue) -> String {
    js_sys::Reflect::get(e, &JsValue::from_str("message"))
        .ok()
        .and_then(|m| m.as_string())
        .filter(|m| !m.is_empty())
        .unwrap_or_else(|| format!("{e:?}"))
}

/// The file types a scene picker offers.
fn scene_types(formats: &[SceneFormat]) -> serde_json::Value {
    let extensions: Vec<&str> = formats
        .iter()
        .map(|f| match f {
            SceneFormat::Gsk => ".gsk",
            SceneFormat::Json => ".json",
        })
        .collect();
    serde_json::json!([{
        "description": "geosketch scene",
        "accept": { "application/octet-stream": extensions },
    }])
}

/// Opens the browser's file picker for `purpose`; what is picked lands in `files`, and `wake`
/// asks for the frame that opens it.
pub(super) fn pick(
    files: &Shared,
    purpose: Purpose,
    wake: impl Fn() + 'static,
) -> Result<(), JsValue> {
    if purpose == Purpose::Scene && file_system_access() {
        let options = json(&serde_json::json!({
            "id": "geosketch-scenes",
            "types": scene_types(&[SceneFormat::Gsk, SceneFormat::Json]),
        }))?;
        let files = Rc::clone(files);
        wasm_bindgen_futures::spawn_local(async move {
            let window: JsValue = match window() {
                Ok(w) => w.into(),
                Err(_) => return,
            };
            let picked = async {
                let chosen = call(&window, "showOpenFilePicker", &[options]).await?;
                let handle = js_sys::Reflect::get_u32(&chosen, 0)?;
                let file = call(&handle, "getFile", &[]).await?;
                let name = js_sys::Reflect::get(&file, &JsValue::from_str("name"))?
                    .as_string()
                    .unwrap_or_else(|| "scene.gsk".into());
                let buffer = call(&file, "arrayBuffer", &[]).await?;
                Ok::<_, JsValue>((name, js_sys::Uint8Array::new(&buffer).to_vec(), handle))
            }
            .await;
            let picked = match picked {
                Ok((name, bytes, handle)) => Picked {
                    purpose,
                    name,
                    bytes: Ok(bytes),
                    handle: Some(handle),
                },
                Err(e) if error_name(&e) == "AbortError" => return,
                Err(e) => Picked {
                    purpose,
                    name: "the file".into(),
                    bytes: Err(format!(
                        "the browser could not read it ({})",
                        error_text(&e)
                    )),
                    handle: None,
                },
            };
            files.borrow_mut().picked.push(picked);
            wake();
        });
        return Ok(());
    }
    let document = window()?
        .document()
        .ok_or_else(|| JsValue::from_str("no document"))?;
    let input: web_sys::HtmlInputElement = document.create_element("input")?.dyn_into()?;
    input.set_type("file");
    input.set_accept(match purpose {
        Purpose::Scene => ".gsk,.json",
        // A tablet offers its camera too.
        Purpose::Photo => ".jpg,.jpeg,.png,image/jpeg,image/png",
        Purpose::Terrain => ".asc,.tif,.tiff",
    });
    // In the page (hidden) while it waits: some browsers open no picker for an input outside.
    input.style().set_property("display", "none")?;
    document
        .body()
        .ok_or_else(|| JsValue::from_str("no body"))?
        .append_child(&input)?;
    let files = Rc::clone(files);
    let chosen = input.clone();
    let wake = Rc::new(wake);
    let on_change = Closure::<dyn FnMut()>::new(move || {
        chosen.remove();
        let Some(file) = chosen.files().and_then(|f| f.get(0)) else {
            return;
        };
        let name = file.name();
        let (files, wake) = (Rc::clone(&files), Rc::clone(&wake));
        let read = file.array_buffer();
        wasm_bindgen_futures::spawn_local(async move {
            let bytes = JsFuture::from(read)
                .await
                .map(|buffer| js_sys::Uint8Array::new(&buffer).to_vec())
                .map_err(|e| format!("the browser could not read it ({})", error_text(&e)));
            files.borrow_mut().picked.push(Picked {
                purpose,
                name,
                bytes,
                handle: None,
            });
            wake();
        });
    });
    input.set_onchange(Some(on_change.as_ref().unchecked_ref()));
    // The input lives as long as its listener: both go with the page, one per pick.
    on_change.forget();
    input.click();
    Ok(())
}

/// Opens the files picked since the last frame, and says how the saves that ended went.
pub(super) fn take(app: &mut App, files: &Shared) {
    let (picked, saved) = {
        let mut f = files.borrow_mut();
        (std::mem::take(&mut f.picked), std::mem::take(&mut f.saved))
    };
    for Picked {
        purpose,
        name,
        bytes,
        handle,
    } in picked
    {
        let path = Path::new(&name);
        match purpose {
            Purpose::Scene => match bytes
                .map_err(anyhow::Error::msg)
                .and_then(|b| Document::from_file_bytes(path, &b))
            {
                Ok(doc) => {
                    app.open_read(path, doc);
                    files.borrow_mut().file = handle.map(|h| (path.to_path_buf(), h));
                }
                Err(e) => app.error(format!("{name} could not be opened: {e:#}")),
            },
            Purpose::Photo | Purpose::Terrain => {
                let imported = bytes.map_err(anyhow::Error::msg).and_then(|b| {
                    if purpose == Purpose::Photo {
                        app.editor.import_photo_bytes(&name, &b)
                    } else {
                        app.editor.import_terrain_bytes(&name, &b)
                    }
                });
                if let Err(e) = imported {
                    app.error(format!("{name} could not be imported: {e:#}"));
                }
            }
        }
    }
    for s in saved {
        match s.result {
            Ok(true) => {
                let path = PathBuf::from(&s.name);
                let changed = mark(app.editor.doc()) != s.mark;
                app.editor.written_to(&path, changed);
                let format = SceneFormat::of_path(&path).ok();
                app.info(format!("Saved {}.{}", s.name, format_note(app, format)));
                files.borrow_mut().file = Some((path, s.handle));
            }
            Ok(false) => {}
            Err(e) => {
                // The next save asks for a file again.
                files.borrow_mut().file = None;
                app.error(format!("{} could not be saved: {e}", s.name));
            }
        }
    }
}

/// What a file in `format` leaves out of the open scene, said (an empty string or a
/// sentence after a space).
fn format_note(app: &App, format: Option<SceneFormat>) -> String {
    let mut text = String::new();
    if format == Some(SceneFormat::Json) {
        if app.editor.doc().alternatives().len() > 1 {
            text.push_str(" JSON keeps the open interpretation only; .gsk keeps them all.");
        }
        if !app.editor.scene().backdrops.is_empty() {
            text.push_str(" Its photos are named, not held: .gsk holds them.");
        }
    }
    text
}

/// The name of the scene's file without its extension, or `sketch`.
pub(super) fn stem(app: &App) -> String {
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

/// Offers the model, as the view shows it, as a glTF binary download.
pub(super) fn download_model(app: &mut App) {
    let name = format!("{}.glb", stem(app));
    let result = app
        .editor
        .model_mesh(true)
        .map_err(|e| format!("{e:#}"))
        .and_then(|mesh| {
            let bytes =
                geosketch_core::interchange::gltf::model_glb(&mesh, app.editor.view.patterns);
            offer(&name, &bytes, "model/gltf-binary").map_err(|e| format!("{e:?}"))
        });
    match result {
        Ok(()) => app.info(format!("Saved {name} to the browser's downloads.")),
        Err(e) => app.error(format!("{name} could not be made: {e}")),
    }
}

/// Saves the scene in `format`: to the file it was opened from or last saved to when that is
/// known and of that format, else to a file the browser's save picker asks for, else (no File
/// System Access API) as a download. `wake` asks for the frame that says how it went.
pub(super) fn save(app: &mut App, files: &Shared, format: SceneFormat, wake: impl Fn() + 'static) {
    let doc = app.editor.doc();
    let name = match format {
        SceneFormat::Gsk => format!("{}.gsk", stem(app)),
        SceneFormat::Json => format!("{}.json", stem(app)),
    };
    let bytes = match doc.to_file_bytes(format) {
        Ok(b) => b,
        Err(e) => {
            app.error(format!("{name} could not be saved: {e:#}"));
            return;
        }
    };
    if !file_system_access() {
        match offer(&name, &bytes, "application/octet-stream") {
            Ok(()) => {
                let note = format_note(app, Some(format));
                app.info(format!("Saved {name} to the browser's downloads.{note}"));
            }
            Err(e) => app.error(format!("{name} could not be saved: {e:?}")),
        }
        return;
    }
    let mut shared = files.borrow_mut();
    if shared.saving {
        app.info("The last save is still being written; save again once it is done.");
        return;
    }
    // The document's own file, written again without asking.
    let known = shared
        .file
        .as_ref()
        .filter(|(path, _)| {
            doc.path() == Some(path.as_path()) && SceneFormat::of_path(path).ok() == Some(format)
        })
        .map(|(_, handle)| handle.clone());
    shared.saving = true;
    drop(shared);
    let options = json(&serde_json::json!({
        "id": "geosketch-scenes",
        "suggestedName": name,
        "types": scene_types(&[format]),
    }));
    let mark = mark(doc);
    let files = Rc::clone(files);
    wasm_bindgen_futures::spawn_local(async move {
        let written = async {
            let handle = match known {
                Some(h) => h,
                None => {
                    let window: JsValue = window()?.into();
                    call(&window, "showSaveFilePicker", &[options?]).await?
                }
            };
            // The browser writes to a copy beside the file and puts it in place on close:
            // a save that fails leaves the file as it was.
            let stream = call(&handle, "createWritable", &[]).await?;
            call(
                &stream,
                "write",
                &[js_sys::Uint8Array::from(&bytes[..]).into()],
            )
            .await?;
            call(&stream, "close", &[]).await?;
            let name = js_sys::Reflect::get(&handle, &JsValue::from_str("name"))?
                .as_string()
                .unwrap_or_default();
            Ok::<_, JsValue>((name, handle))
        }
        .await;
        let saved = match written {
            Ok((written_name, handle)) => Saved {
                name: if written_name.is_empty() {
                    name
                } else {
                    written_name
                },
                handle,
                mark,
                result: Ok(true),
            },
            Err(e) => Saved {
                name,
                handle: JsValue::NULL,
                mark,
                result: if error_name(&e) == "AbortError" {
                    Ok(false)
                } else {
                    Err(error_text(&e))
                },
            },
        };
        let mut shared = files.borrow_mut();
        shared.saving = false;
        shared.saved.push(saved);
        drop(shared);
        wake();
    });
}

/// Hands `bytes` to the browser as a download named `name`, of the MIME type `kind`.
pub(crate) fn offer(name: &str, bytes: &[u8], kind: &str) -> Result<(), JsValue> {
    let window = window()?;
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
