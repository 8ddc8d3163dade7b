//! What winit's pointer events tell about pens, beyond what a UI toolkit passes on.
//!
//! winit 0.30 reports pens as touches (Windows, iOS, Android) or as the mouse, never saying
//! which. The tells (see `geosketch_input::classify`): an altitude angle (iOS: only the Apple
//! Pencil), movement before touching down (Windows: a hovering pen), pressure, raw axis motion
//! (X11 tablets). [`PointerHints`] collects them per touch id from the raw window events.

use std::collections::HashMap;

use geosketch_input::{KindOverride, Platform, PointerKind, RawPointer, classify};
use winit::event::{Force, TouchPhase, WindowEvent};

/// Per touch id, what the raw events revealed.
#[derive(Clone, Debug, Default)]
pub struct PointerHints {
    touches: HashMap<u64, RawPointer>,
    down: Vec<u64>,
    axis_motion: bool,
}

/// The platform this build runs on.
pub fn platform() -> Platform {
    if cfg!(target_os = "windows") {
        Platform::Windows
    } else if cfg!(target_os = "macos") {
        Platform::MacOs
    } else if cfg!(target_os = "ios") {
        Platform::Ios
    } else if cfg!(target_os = "android") {
        Platform::Android
    } else if cfg!(target_arch = "wasm32") {
        Platform::Web
    } else if std::env::var_os("WAYLAND_DISPLAY").is_some() {
        Platform::Wayland
    } else {
        Platform::X11
    }
}

impl PointerHints {
    /// Learns from a raw window event.
    pub fn observe(&mut self, event: &WindowEvent) {
        match event {
            WindowEvent::Touch(touch) => {
                let down = self.down.contains(&touch.id);
                let raw = self.touches.entry(touch.id).or_insert(RawPointer {
                    touch: true,
                    ..RawPointer::default()
                });
                if let Some(force) = touch.force {
                    raw.force = true;
                    if let Force::Calibrated {
                        altitude_angle: Some(_),
                        ..
                    } = force
                    {
                        raw.altitude = true;
                    }
                }
                match touch.phase {
                    // Moving before it ever touched down: hovering (a Windows pen).
                    TouchPhase::Moved if !down => raw.hovered_before_down = true,
                    TouchPhase::Started => {
                        self.down.push(touch.id);
                    }
                    TouchPhase::Ended | TouchPhase::Cancelled => {
                        self.down.retain(|id| *id != touch.id);
                    }
                    TouchPhase::Moved => {}
                }
            }
            WindowEvent::AxisMotion { .. } => self.axis_motion = true,
            _ => {}
        }
    }

    /// Forgets a touch that ended (ids are reused; a pen keeps its id and its tells).
    pub fn ended(&mut self, id: u64) {
        if self
            .touches
            .get(&id)
            .is_some_and(|t| !t.hovered_before_down && !t.altitude)
        {
            self.touches.remove(&id);
        }
    }

    /// The kind of a touch id, given the user's override.
    pub fn touch_kind(&self, id: u64, choice: KindOverride) -> PointerKind {
        let raw = self.touches.get(&id).copied().unwrap_or(RawPointer {
            touch: true,
            ..RawPointer::default()
        });
        classify(&raw, platform(), choice)
    }

    /// The kind of the mouse pointer: a pen on an X11 tablet, else the mouse.
    pub fn mouse_kind(&self) -> PointerKind {
        classify(
            &RawPointer {
                axis_motion: self.axis_motion,
                ..RawPointer::default()
            },
            platform(),
            KindOverride::Auto,
        )
    }
}
