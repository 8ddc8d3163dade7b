//! *Share* and *Join*: the shell's side of live sync ([`crate::sync::live`]).

#[cfg(not(target_arch = "wasm32"))]
use std::path::PathBuf;
use std::sync::Arc;

use super::App;
use crate::document::Document;
#[cfg(not(target_arch = "wasm32"))]
use crate::sync::live::PORT;
use crate::sync::live::{Invitation, Live, PUSH_INTERVAL, Role, device_name};
use crate::sync::protocol::Preview;

/// The *Share* window's state.
#[derive(Default)]
pub struct ShareWindow {
    /// Whether it is shown.
    pub open: bool,
    /// The address typed to join.
    pub address: String,
    /// The pairing code typed to join.
    pub code: String,
    /// Why the last try failed.
    pub error: Option<String>,
    /// A joined device still waits for the shared scene.
    pub waiting: bool,
    /// Where to listen when sharing (default: every interface, port [`PORT`]).
    pub listen: Option<String>,
    /// The QR code shown, and the text it holds.
    pub qr: Option<(String, egui::TextureHandle)>,
}

impl std::fmt::Debug for ShareWindow {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ShareWindow")
            .field("open", &self.open)
            .field("address", &self.address)
            .field("error", &self.error)
            .field("waiting", &self.waiting)
            .finish_non_exhaustive()
    }
}

impl App {
    #[cfg(not(target_arch = "wasm32"))]
    fn sync_dir(&self) -> PathBuf {
        // Without a session folder (a test), one of this process's own.
        self.session.as_ref().map_or_else(
            || std::env::temp_dir().join(format!("geosketch-{}", std::process::id())),
            |s| s.dir().to_path_buf(),
        )
    }

    /// Shares the open scene with devices on the local network (a page cannot listen).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn start_sharing(&mut self, ctx: &egui::Context) {
        self.stop_live();
        let wake = waker(ctx);
        let listen = self
            .share
            .listen
            .clone()
            .unwrap_or_else(|| format!("0.0.0.0:{PORT}"));
        let started = Live::share(
            self.editor.doc().copy(),
            &self.sync_dir(),
            &listen,
            &device_name(),
            wake.clone(),
        )
        .or_else(|_| {
            // The port is taken (another sharing on this device): any free one.
            Live::share(
                self.editor.doc().copy(),
                &self.sync_dir(),
                "0.0.0.0:0",
                &device_name(),
                wake,
            )
        });
        match started {
            Ok(live) => {
                self.share.error = None;
                self.live = Some(live);
            }
            Err(e) => self.share.error = Some(format!("Could not share: {e:#}")),
        }
    }

    /// Joins the scene shared at the typed address with the typed code. The open sketch, if
    /// it has unsaved changes, is kept in the data folder first.
    pub fn join_shared(&mut self, ctx: &egui::Context) {
        let invitation = match Invitation::parse(&self.share.address, &self.share.code) {
            Ok(i) => i,
            Err(e) => {
                self.share.error = Some(e);
                return;
            }
        };
        self.stop_live();
        #[cfg(not(target_arch = "wasm32"))]
        let joined = Live::join(&invitation, &self.sync_dir(), &device_name(), waker(ctx));
        #[cfg(target_arch = "wasm32")]
        let joined = Live::join(&invitation, &device_name(), waker(ctx));
        match joined {
            Ok(live) => {
                self.share.error = None;
                self.share.waiting = true;
                self.live = Some(live);
            }
            Err(e) => self.share.error = Some(format!("Could not join: {e:#}")),
        }
    }

    /// Stops sharing, or leaves the shared scene (the open scene stays as it is).
    pub fn stop_live(&mut self) {
        if let Some(live) = self.live.take() {
            let was_host = matches!(live.role, Role::Host { .. });
            live.stop();
            self.editor.remote_drawings.clear();
            self.share.waiting = false;
            self.info(if was_host {
                "Stopped sharing."
            } else {
                "Left the shared scene; it stays open here."
            });
        }
    }

    /// Once per frame: the document's edits out, the other devices' edits in. Returns how
    /// soon to run again when edits wait to go out.
    pub(super) fn live_update(&mut self) -> Option<f64> {
        let Some(live) = &mut self.live else {
            return None;
        };
        live.poll();
        if let Some(why) = live.failed() {
            self.live = None;
            self.editor.remote_drawings.clear();
            self.share.waiting = false;
            self.share.error = Some(format!("Could not join: {why}"));
            self.share.open = true;
            return None;
        }
        if self.share.waiting {
            // A joining device shows nothing of its own until the shared scene arrives.
            let mut shared = live.take_scene()?;
            self.share.waiting = false;
            if shared.shares_history(self.editor.doc().copy()) {
                // The same scene joined again (a page reloaded, a device back from the
                // field): its edits made meanwhile are kept, and go out with the next sync.
                shared.merge(self.editor.doc().copy());
            } else {
                self.keep_unsaved_before_joining();
            }
            self.replace_document(Document::joined(shared));
            self.info("Joined the shared scene: edits on any device now reach every other.");
            return None;
        }
        let doc = self.editor.doc();
        if let Some(delta) = live.sync(doc.copy(), doc.revision())
            && let Err(e) = self.editor.merge_delta(&delta)
        {
            self.error(format!("Could not take in the other devices' edits: {e:#}"));
        }
        let Some(live) = &mut self.live else {
            return None;
        };
        // Strokes in progress, both ways.
        let scene = self.editor.scene();
        live.set_drawing(
            self.editor
                .preview_event()
                .map(|kind| Preview::of(&kind, scene)),
        );
        if let Some(drawings) = live.other_drawings() {
            let kinds = drawings.iter().filter_map(|p| p.kind_in(scene)).collect();
            self.editor.remote_drawings = kinds;
        }
        let behind = live.behind(self.editor.doc().revision());
        behind.then_some(PUSH_INTERVAL.as_secs_f64())
    }

    /// Writes the open sketch to the data folder if it has changes not saved to a file.
    #[cfg(not(target_arch = "wasm32"))]
    fn keep_unsaved_before_joining(&mut self) {
        if !self.editor.doc().is_unsaved() || self.editor.scene().events.is_empty() {
            return;
        }
        let path = self.sync_dir().join("sync").join("before-joining.gsk");
        match geosketch_core::file::save_mergeable(&path, self.editor.doc().copy()) {
            Ok(()) => self.info(format!(
                "Your sketch before joining is kept in {}",
                path.display()
            )),
            Err(e) => self.error(format!("Could not keep the sketch before joining: {e}")),
        }
    }
}

impl App {
    /// Keeps the open sketch aside in the browser's storage before a joined scene replaces
    /// it: every change of a page's sketch is kept, so it is unsaved only in name.
    #[cfg(target_arch = "wasm32")]
    fn keep_unsaved_before_joining(&mut self) {
        if self.editor.scene().events.is_empty() {
            return;
        }
        match crate::web::keep_aside(self.editor.doc()) {
            Ok(()) => self.info(
                "Your sketch before joining is kept aside in this browser: Leave, then Open it from the Share window.",
            ),
            Err(e) => self.error(format!("Could not keep the sketch before joining: {e}")),
        }
    }
}

fn waker(ctx: &egui::Context) -> Arc<dyn Fn() + Send + Sync> {
    let ctx = ctx.clone();
    Arc::new(move || ctx.request_repaint())
}
