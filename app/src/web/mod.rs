//! The app in a browser tab. The same shell and screens as on the desktop run inside eframe's
//! web runner, which owns the canvas, the browser's pointer, touch and key events and the
//! on-screen keyboard; the view is drawn through the browser's WebGPU, and the scene is
//! evaluated by the CPU engine on the page's thread (see [`crate::worker::inline`]).
//!
//! The page (`web/index.html`) calls [`start`] with the id of its canvas. Where the browser
//! has no WebGPU, `start` fails with a sentence the page shows.

mod files;
pub(crate) mod store;

pub(crate) use files::offer;
pub(crate) use store::{has_aside, keep_aside, take_aside};

use std::cell::RefCell;
use std::collections::HashSet;
use std::rc::Rc;
use std::sync::Arc;

use geosketch_input::PointerKind;
use geosketch_platform::Gpu;
use wasm_bindgen::prelude::*;

use crate::document::Document;
use crate::shell::{App, BrowserFiles, example_scene};

/// The app as eframe runs it.
struct WebApp {
    app: App,
    canvas: web_sys::HtmlCanvasElement,
    pointers: Rc<RefCell<Pointers>>,
    /// Contacts that ended in the last frame, forgotten in the next.
    ended: Vec<u64>,
    /// Files picked and saved on the device.
    files: files::Shared,
    /// The frame on screen, how many have been shown, and whether one at the whole
    /// resolution has.
    shown_id: Option<u64>,
    frames_shown: u32,
    whole_shown: bool,
    /// Pen samples with pressure taken.
    pen_samples: u64,
    /// The most a pen sample was tilted, degrees.
    pen_tilt_deg: f32,
    /// What was last kept in the browser's storage (see [`mark`]), and when, seconds.
    kept: (Mark, f64),
    /// Keeping fails (the message has been shown).
    keep_failed: bool,
    /// The page was opened with an invitation to join: join at the first frame.
    join: bool,
    /// How often the file picker was asked for.
    pickers: u32,
}

impl WebApp {
    /// Keeps the sketch in the browser's storage when it changed: at once when nothing is
    /// held down (a tab closed right after an edit loses nothing), and at most every
    /// [`store::INTERVAL_S`] while a pen, finger or mouse is down (a slider being dragged).
    fn keep(&mut self, ctx: &egui::Context) {
        let now = self.app.now();
        let revision = mark(self.app.editor.doc());
        let dragging = ctx.input(|i| i.pointer.any_down() || i.any_touches());
        if revision == self.kept.0 || (dragging && now - self.kept.1 < store::INTERVAL_S) {
            return;
        }
        self.kept = (revision, now);
        match store::write(self.app.editor.doc()) {
            Ok(()) if self.keep_failed => {
                self.keep_failed = false;
                self.app.info("The sketch is kept in this browser again.");
            }
            Ok(()) => {}
            Err(e) if !self.keep_failed => {
                self.keep_failed = true;
                self.app
                    .error(format!("The sketch cannot be kept in this browser: {e}"));
            }
            Err(_) => {}
        }
    }
}

impl eframe::App for WebApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        if std::mem::take(&mut self.join) {
            self.app.join_shared(ui.ctx());
            self.app.share.open = true;
        }
        files::take(&mut self.app, &self.files);
        crate::ui::app_ui(ui, &mut self.app);
        let ctx = ui.ctx().clone();
        let wake = move || ctx.request_repaint();
        let purpose = match self.app.browser_files.take() {
            Some(BrowserFiles::Open) => Some(files::Purpose::Scene),
            Some(BrowserFiles::Photo) => Some(files::Purpose::Photo),
            Some(BrowserFiles::Terrain) => Some(files::Purpose::Terrain),
            Some(BrowserFiles::Save(format)) => {
                files::save(&mut self.app, &self.files, format, wake.clone());
                None
            }
            Some(BrowserFiles::Figure) => {
                files::download_figure(&mut self.app);
                None
            }
            Some(BrowserFiles::Model) => {
                files::download_model(&mut self.app);
                None
            }
            None => None,
        };
        if let Some(purpose) = purpose {
            // For the page and its tests: how often the picker was asked for, and whether
            // the browser still counted the press as the user's (it opens no picker else).
            self.pickers += 1;
            page_note("pickersAsked", f64::from(self.pickers));
            page_note("pickerActivation", user_activation());
            if let Err(e) = files::pick(&self.files, purpose, wake) {
                self.app
                    .error(format!("The browser's file picker did not open: {e:?}"));
            }
        }
        self.keep(ui.ctx());
        if mark(self.app.editor.doc()) != self.kept.0 {
            // A change waits for its interval: come back for it.
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_secs_f64(store::INTERVAL_S));
        }
        // For the page and its tests: when the view first showed the model, how many frames
        // it has shown since, whether the one shown is the latest asked for, and how many
        // events the scene has.
        if let Some(shown) = self.app.frames.shown()
            && self.shown_id != Some(shown.id)
        {
            self.shown_id = Some(shown.id);
            self.frames_shown += 1;
            if self.frames_shown == 1 {
                // Drawn at a quarter of the resolution (see `frames::FIRST_FRAME_SCALE`).
                page_note("firstFrameAt", now_ms());
            }
            if self.frames_shown > 1 && !self.whole_shown && self.app.frames.up_to_date() {
                // The first frame at the screen's whole resolution.
                self.whole_shown = true;
                page_note("wholeFrameAt", now_ms());
            }
            page_note("framesShown", f64::from(self.frames_shown));
        }
        page_note("events", self.app.editor.doc().scene().events.len() as f64);
        page_note("photos", self.app.editor.scene().backdrops.len() as f64);
        page_note(
            "sectionOpen",
            f64::from(u8::from(self.app.editor.section.is_some())),
        );
        // Whether the page is joined to a shared scene and has it.
        page_note(
            "joined",
            f64::from(u8::from(self.app.live.is_some() && !self.app.share.waiting)),
        );
        page_note(
            "upToDate",
            f64::from(u8::from(self.app.frames.up_to_date())),
        );
    }

    /// Pens and fingers come from the browser's Pointer Events (which say which is which, and
    /// the pen's pressure, with every sample of a fast stroke), not from eframe's touch events.
    fn raw_input_hook(&mut self, ctx: &egui::Context, raw: &mut egui::RawInput) {
        for id in self.ended.drain(..) {
            self.app.touch_kinds.remove(&id);
        }
        // What the last frame did not take is stale.
        self.app.pen_tilts.clear();
        raw.events
            .retain(|e| !matches!(e, egui::Event::Touch { .. }));
        let rect = self.canvas.get_bounding_client_rect();
        let zoom = ctx.zoom_factor();
        for c in self.pointers.borrow_mut().contacts.drain(..) {
            if c.pressure.is_some() {
                self.pen_samples += 1;
                // For the page and its tests: pen samples with pressure taken so far.
                page_note("penSamples", self.pen_samples as f64);
            }
            if let Some(tilt) = c.tilt {
                // For the page and its tests: the most a pen was tilted, degrees.
                self.pen_tilt_deg = tilt
                    .iter()
                    .fold(self.pen_tilt_deg, |m, t| m.max(t.abs().to_degrees()));
                page_note("penTiltDeg", f64::from(self.pen_tilt_deg));
            }
            let kind = if c.pen {
                PointerKind::Pen
            } else {
                PointerKind::Touch
            };
            self.app.touch_kinds.insert(c.id, kind);
            if let Some(tilt) = c.tilt {
                self.app.pen_tilts.entry(c.id).or_default().push_back(tilt);
            }
            if matches!(c.phase, egui::TouchPhase::End | egui::TouchPhase::Cancel) {
                self.ended.push(c.id);
            }
            raw.events.push(egui::Event::Touch {
                device_id: egui::TouchDeviceId(0),
                id: egui::TouchId(c.id),
                phase: c.phase,
                pos: egui::pos2(
                    (c.client[0] - rect.left() as f32) / zoom,
                    (c.client[1] - rect.top() as f32) / zoom,
                ),
                force: c.pressure,
            });
        }
    }
}

/// What tells one state of the sketch from another: the document's revision, and its scene
/// (another document, opened or new, may be at the same revision).
type Mark = (u64, usize);

fn mark(doc: &Document) -> Mark {
    (doc.revision(), Arc::as_ptr(&doc.shared_scene()) as usize)
}

/// One sample of a pen or a finger on the canvas.
struct Contact {
    id: u64,
    phase: egui::TouchPhase,
    /// Where, in CSS pixels of the page (fractional where the browser gives it).
    client: [f32; 2],
    /// The pen's pressure (0 to 1); fingers have none.
    pressure: Option<f32>,
    /// The pen's tilt `[x, y]` in radians (from the event's `tiltX` and `tiltY`, degrees
    /// from upright towards the right and towards the user); fingers have none.
    tilt: Option<[f32; 2]>,
    pen: bool,
}

/// What the canvas's pointer listeners saw since the last frame.
#[derive(Default)]
struct Pointers {
    /// Pens and fingers down on the canvas (a hovering pen is not).
    down: HashSet<i32>,
    contacts: Vec<Contact>,
}

/// A number property of the event (`clientX` as a double, not rounded as web-sys rounds it).
fn number(event: &JsValue, name: &str) -> f64 {
    js_sys::Reflect::get(event, &JsValue::from_str(name))
        .ok()
        .and_then(|v| v.as_f64())
        .unwrap_or(0.0)
}

/// Listens to the canvas's pointer events for pens and fingers (the mouse is eframe's).
/// Registered before eframe's listeners, in the capture phase, so that a frame eframe runs
/// inside its own listener already has the contact.
fn listen_to_pointers(
    canvas: &web_sys::HtmlCanvasElement,
    pointers: &Rc<RefCell<Pointers>>,
) -> Result<(), JsValue> {
    use egui::TouchPhase;
    let options = web_sys::AddEventListenerOptions::new();
    options.set_capture(true);
    for (name, phase) in [
        ("pointerdown", TouchPhase::Start),
        ("pointermove", TouchPhase::Move),
        ("pointerup", TouchPhase::End),
        ("pointercancel", TouchPhase::Cancel),
    ] {
        let pointers = Rc::clone(pointers);
        let listener = Closure::<dyn FnMut(web_sys::PointerEvent)>::new(
            move |event: web_sys::PointerEvent| {
                let kind = event.pointer_type();
                if kind != "pen" && kind != "touch" {
                    return;
                }
                let pen = kind == "pen";
                let id = event.pointer_id();
                let mut p = pointers.borrow_mut();
                match phase {
                    TouchPhase::Start => {
                        p.down.insert(id);
                    }
                    TouchPhase::Move if !p.down.contains(&id) => return,
                    TouchPhase::Move => {}
                    TouchPhase::End | TouchPhase::Cancel => {
                        if !p.down.remove(&id) {
                            return;
                        }
                    }
                }
                // A fast pen gives several samples per event: take them all.
                let mut samples: Vec<JsValue> = Vec::new();
                if phase == TouchPhase::Move {
                    samples.extend(event.get_coalesced_events().iter());
                }
                if samples.is_empty() {
                    samples.push(event.clone().into());
                }
                for s in samples {
                    let pressure = number(&s, "pressure") as f32;
                    p.contacts.push(Contact {
                        id: u64::from(id as u32),
                        phase,
                        client: [number(&s, "clientX") as f32, number(&s, "clientY") as f32],
                        pressure: (pen && pressure.is_finite() && pressure > 0.0)
                            .then_some(pressure.min(1.0)),
                        tilt: pen.then(|| {
                            ["tiltX", "tiltY"].map(|name| {
                                (number(&s, name) as f32).clamp(-90.0, 90.0).to_radians()
                            })
                        }),
                        pen,
                    });
                }
            },
        );
        canvas.add_event_listener_with_callback_and_add_event_listener_options(
            name,
            listener.as_ref().unchecked_ref(),
            &options,
        )?;
        // The listener lives as long as the page.
        listener.forget();
    }
    Ok(())
}

/// 1 when the browser counts what happens now as the user's doing (a press a moment ago),
/// 0 when not, -1 when it does not say (`navigator.userActivation`).
fn user_activation() -> f64 {
    let Some(window) = web_sys::window() else {
        return -1.0;
    };
    js_sys::Reflect::get(&window.navigator(), &JsValue::from_str("userActivation"))
        .ok()
        .filter(|a| a.is_object())
        .and_then(|a| js_sys::Reflect::get(&a, &JsValue::from_str("isActive")).ok())
        .and_then(|v| v.as_bool())
        .map_or(-1.0, |b| f64::from(u8::from(b)))
}

/// Milliseconds since the page opened.
fn now_ms() -> f64 {
    web_sys::window()
        .and_then(|w| w.performance())
        .map_or(0.0, |p| p.now())
}

/// The page's `window.geosketch` object (made by `index.html`), where the app notes how it
/// started for the page and its tests.
fn page_object() -> Option<JsValue> {
    let window = web_sys::window()?;
    js_sys::Reflect::get(&window, &JsValue::from_str("geosketch"))
        .ok()
        .filter(|v| v.is_object())
}

/// Sets `window.geosketch[name]` for the page and its tests.
pub(crate) fn page_note(name: &str, value: f64) {
    if let Some(o) = page_object() {
        let _ = js_sys::Reflect::set(&o, &JsValue::from_str(name), &JsValue::from_f64(value));
    }
}

/// Why the page cannot run the app, in words for the page.
const NO_WEBGPU: &str = "This browser does not offer WebGPU, which geosketch draws with. \
    Use a current Chrome, Edge or Safari (on iPadOS 26 or later), or the desktop app.";

/// Why a page from another device's plain-HTTP address cannot run the app.
const INSECURE: &str = "This page came over plain HTTP from another device, and browsers \
    offer WebGPU, which geosketch draws with, only to pages over HTTPS or from the device \
    itself (localhost). Open the https:// address that geosketch shows in its Share window.";

/// Starts the app on the canvas with id `canvas_id`. Resolves once it runs; rejects with a
/// sentence to show on the page when it cannot.
#[wasm_bindgen]
pub async fn start(canvas_id: String) -> Result<(), JsValue> {
    let canvas = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.get_element_by_id(&canvas_id))
        .and_then(|e| e.dyn_into::<web_sys::HtmlCanvasElement>().ok())
        .ok_or_else(|| JsValue::from_str(&format!("the page has no canvas `{canvas_id}`")))?;
    let has_webgpu = web_sys::window()
        .map(|w| js_sys::Reflect::has(&w.navigator(), &JsValue::from_str("gpu")).unwrap_or(false))
        .unwrap_or(false);
    let secure = web_sys::window().is_some_and(|w| w.is_secure_context());
    if !has_webgpu && !secure {
        return Err(JsValue::from_str(INSECURE));
    }
    if !has_webgpu {
        return Err(JsValue::from_str(NO_WEBGPU));
    }
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    setup.instance_descriptor.backends = wgpu::Backends::BROWSER_WEBGPU;
    // The ray caster and the columns need the adapter's largest buffers, as on the desktop.
    setup.device_descriptor = Arc::new(|adapter| wgpu::DeviceDescriptor {
        label: Some("geosketch"),
        required_limits: adapter.limits(),
        ..Default::default()
    });
    let options = eframe::WebOptions {
        wgpu_options: egui_wgpu::WgpuConfiguration {
            wgpu_setup: egui_wgpu::WgpuSetup::CreateNew(setup),
            ..Default::default()
        },
        ..Default::default()
    };
    let pointers = Rc::new(RefCell::new(Pointers::default()));
    listen_to_pointers(&canvas, &pointers)?;
    let app_canvas = canvas.clone();
    let kept = store::open_and_read().await;
    eframe::WebRunner::new()
        .start(
            canvas,
            options,
            Box::new(move |cc| {
                crate::ui::setup(&cc.egui_ctx);
                let (doc, note) = match kept {
                    Some(Ok(doc)) => (doc, Ok("Your sketch from the last visit is open again.")),
                    Some(Err(e)) => (Document::new(example_scene(), None), Err(e)),
                    None => (Document::new(example_scene(), None), Ok("")),
                };
                let kept = mark(&doc);
                let mut app = App::new(doc);
                if let Some(pen) = store::setting("pen") {
                    match crate::shell::pen::PenSettings::from_json(&pen) {
                        Ok(p) => app.use_pen(p),
                        Err(e) => app.error(format!("{e:#}; the defaults are used.")),
                    }
                }
                // An address made by a sharing device's Share window
                // (`http://HOST:PORT/#join?url=...&code=...`) joins its scene.
                let href = web_sys::window()
                    .and_then(|w| w.location().href().ok())
                    .unwrap_or_default();
                let join = href.contains("#join?");
                if join {
                    app.share.address = href;
                }
                match note {
                    Ok("") => {}
                    Ok(text) => app.info(text),
                    Err(e) => app.error(format!(
                        "The sketch kept in this browser could not be read ({e}); the example is open instead, and the kept one is left as it was until you change this one."
                    )),
                }
                let state = cc
                    .wgpu_render_state
                    .as_ref()
                    .ok_or_else(|| NO_WEBGPU.to_string())?;
                // What the device refuses is said in the console (and the view stays as
                // it was) rather than ending the page.
                state.device.on_uncaptured_error(Arc::new(|e| {
                    web_sys::console::error_1(&JsValue::from_str(&format!("geosketch: GPU: {e}")));
                }));
                state.device.set_device_lost_callback(|reason, message| {
                    web_sys::console::error_1(&JsValue::from_str(&format!(
                        "geosketch: the GPU device was lost ({reason:?}): {message}"
                    )));
                });
                let gpu = Gpu {
                    instance: state.instance.clone(),
                    adapter: state.adapter.clone(),
                    device: state.device.clone(),
                    queue: state.queue.clone(),
                };
                let ctx = cc.egui_ctx.clone();
                app.start_renderer(Arc::new(gpu), Box::new(move || ctx.request_repaint()));
                Ok(Box::new(WebApp {
                    app,
                    canvas: app_canvas,
                    pointers,
                    ended: Vec::new(),
                    files: Rc::default(),
                    shown_id: None,
                    frames_shown: 0,
                    whole_shown: false,
                    pen_samples: 0,
                    pen_tilt_deg: 0.0,
                    kept: (kept, f64::NEG_INFINITY),
                    keep_failed: false,
                    join,
                    pickers: 0,
                }))
            }),
        )
        .await
}
