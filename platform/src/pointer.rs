//! What winit's pointer events tell about pens, beyond what a UI toolkit passes on.
//!
//! winit 0.30 reports pens as touches (Windows, iOS, Android) or as the mouse, never saying
//! which. The tells (see `geosketch_input::classify`): an altitude angle (iOS: only the Apple
//! Pencil), movement before touching down (Windows: a hovering pen), pressure, raw axis motion
//! (X11 tablets). [`PointerHints`] collects them per touch id from the raw window events.
//!
//! What carries a pen's pressure, per platform (winit 0.30):
//! - Windows, iOS, Android: the touch's force, which egui passes on with the touch.
//! - X11: the pen moves the mouse, and its pressure and tilt come after each `CursorMoved` as
//!   raw `AxisMotion` of the tablet's valuators: 2 the pressure, 3 and 4 the tilt. winit gives
//!   no ranges; the tablet drivers (wacom, libinput) scale pressure to 0..65535 and tilt to
//!   degrees (-64..63), and a pressure above that widens the range to the highest seen.
//!   [`TabletAxes`] reads them, and pairs each `CursorMoved` with the axes that came with it.
//!   A mouse sends only valuators 0 and 1 (its motion): its moves carry no pressure.
//! - Wayland and macOS: no pressure (winit binds no tablet protocol); the browser: pen pointer
//!   events, read by the page.

use std::collections::HashMap;

use geosketch_input::{KindOverride, Platform, PointerKind, RawPointer, classify};
use winit::event::{Force, TouchPhase, WindowEvent};

/// The X11 valuator of a tablet's pressure.
const PRESSURE_AXIS: u32 = 2;
/// The X11 valuators of a tablet's tilt, x then y.
const TILT_AXES: [u32; 2] = [3, 4];
/// The pressure X11's tablet drivers give at full force.
const PRESSURE_FULL_SCALE: f64 = 65535.0;

/// What a tablet's pen says beside a mouse event: pressure in `0..=1` and tilt `[x, y]` in
/// radians, where it says them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PenAxes {
    /// Pressure, `0..=1`.
    pub pressure: Option<f32>,
    /// Tilt `[x, y]`, radians.
    pub tilt: Option<[f32; 2]>,
}

/// The pen axes of an X11 tablet (raw `AxisMotion` after each `CursorMoved`).
#[derive(Clone, Debug)]
pub struct TabletAxes {
    /// Raw pressure at full force: the drivers' scale, or the highest seen above it.
    pressure_range: f64,
    /// The axes of the latest move, or of the pen at rest.
    now: PenAxes,
    /// Each move since the last [`TabletAxes::take_moves`]: where (physical pixels), and the
    /// axes that came with it.
    moves: Vec<([f64; 2], PenAxes)>,
}

impl Default for TabletAxes {
    fn default() -> Self {
        Self {
            pressure_range: PRESSURE_FULL_SCALE,
            now: PenAxes::default(),
            moves: Vec::new(),
        }
    }
}

impl TabletAxes {
    /// Learns from a raw window event.
    pub fn observe(&mut self, event: &WindowEvent) {
        match event {
            WindowEvent::CursorMoved { position, .. } => {
                // The axes that follow belong to this move; a mouse's carry none.
                self.now = PenAxes::default();
                self.moves.push(([position.x, position.y], self.now));
            }
            WindowEvent::AxisMotion { axis, value, .. } if value.is_finite() => {
                if *axis == PRESSURE_AXIS {
                    self.pressure_range = self.pressure_range.max(*value);
                    self.now.pressure = Some((value / self.pressure_range).clamp(0.0, 1.0) as f32);
                } else if let Some(k) = TILT_AXES.iter().position(|a| a == axis) {
                    let tilt = self.now.tilt.get_or_insert([0.0; 2]);
                    tilt[k] = value.clamp(-90.0, 90.0).to_radians() as f32;
                } else {
                    return;
                }
                // A pressure change without a move belongs to where the pen rests.
                if let Some((_, last)) = self.moves.last_mut() {
                    *last = self.now;
                }
            }
            _ => {}
        }
    }

    /// The axes of the pen now (for a press or a release, which come without axes).
    pub fn now(&self) -> PenAxes {
        self.now
    }

    /// The moves since the last call, oldest first: where each was (physical pixels) and its
    /// axes.
    pub fn take_moves(&mut self) -> Vec<([f64; 2], PenAxes)> {
        std::mem::take(&mut self.moves)
    }
}

/// Per touch id, what the raw events revealed.
#[derive(Clone, Debug, Default)]
pub struct PointerHints {
    touches: HashMap<u64, RawPointer>,
    down: Vec<u64>,
    axis_motion: bool,
    /// The pen axes of an X11 tablet.
    pub tablet: TabletAxes,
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
            // A tablet's pressure or tilt (a mouse's motion comes as valuators 0 and 1 too).
            WindowEvent::AxisMotion { axis, .. } if *axis >= PRESSURE_AXIS => {
                self.axis_motion = true;
            }
            _ => {}
        }
        self.tablet.observe(event);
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

#[cfg(test)]
mod tests {
    use winit::dpi::PhysicalPosition;
    use winit::event::{DeviceId, Touch};

    use super::*;

    fn device() -> DeviceId {
        DeviceId::dummy()
    }

    fn moved(x: f64, y: f64) -> WindowEvent {
        WindowEvent::CursorMoved {
            device_id: device(),
            position: PhysicalPosition::new(x, y),
        }
    }

    fn axis(axis: u32, value: f64) -> WindowEvent {
        WindowEvent::AxisMotion {
            device_id: device(),
            axis,
            value,
        }
    }

    #[test]
    fn an_x11_pen_brings_its_pressure_and_tilt_with_each_move_and_a_mouse_none() {
        let mut hints = PointerHints::default();
        // A mouse: its motion valuators only.
        for e in [moved(10.0, 10.0), axis(0, 3.0), axis(1, -2.0)] {
            hints.observe(&e);
        }
        assert!(!hints.axis_motion, "a mouse is not a tablet");
        assert_eq!(
            hints.tablet.take_moves(),
            [([10.0, 10.0], PenAxes::default())]
        );
        // A pen: each move, then its valuators (position, pressure, tilt).
        for (k, p) in [16384.0, 32768.0, 65535.0].into_iter().enumerate() {
            let x = 20.0 + k as f64;
            for e in [
                moved(x, 5.0),
                axis(0, x),
                axis(1, 5.0),
                axis(2, p),
                axis(3, 30.0),
                axis(4, -15.0),
            ] {
                hints.observe(&e);
            }
        }
        assert!(hints.axis_motion);
        let moves = hints.tablet.take_moves();
        let pressures: Vec<f32> = moves.iter().filter_map(|(_, a)| a.pressure).collect();
        assert_eq!(pressures.len(), 3);
        assert!((pressures[0] - 0.25).abs() < 1e-3 && (pressures[2] - 1.0).abs() < 1e-6);
        let tilt = moves[0].1.tilt.unwrap();
        assert!((tilt[0] - 30f32.to_radians()).abs() < 1e-6);
        assert!((tilt[1] + 15f32.to_radians()).abs() < 1e-6);
        assert!(hints.tablet.take_moves().is_empty(), "taken once");
        // Pressing harder without moving: the pen now, for the release.
        hints.observe(&axis(2, 8192.0));
        assert!((hints.tablet.now().pressure.unwrap() - 0.125).abs() < 1e-3);
        // A driver with a wider range: learnt from the highest seen; garbage is ignored.
        for e in [moved(1.0, 1.0), axis(2, 131070.0), axis(2, f64::NAN)] {
            hints.observe(&e);
        }
        hints.observe(&axis(2, 65535.0));
        assert!((hints.tablet.now().pressure.unwrap() - 0.5).abs() < 1e-6);
        // The mouse again: no pressure left over from the pen.
        for e in [moved(2.0, 2.0), axis(0, 1.0), axis(1, 1.0)] {
            hints.observe(&e);
        }
        assert_eq!(hints.tablet.now(), PenAxes::default());
    }

    #[test]
    fn touches_tell_a_pen_by_its_force_and_hover() {
        let touch = |id: u64, phase: TouchPhase, force: Option<Force>| {
            WindowEvent::Touch(Touch {
                device_id: device(),
                phase,
                location: PhysicalPosition::new(1.0, 1.0),
                force,
                id,
            })
        };
        let mut hints = PointerHints::default();
        // A Windows pen hovers before it touches; a finger touches down first.
        hints.observe(&touch(1, TouchPhase::Moved, None));
        hints.observe(&touch(1, TouchPhase::Started, Some(Force::Normalized(0.4))));
        hints.observe(&touch(2, TouchPhase::Started, None));
        let pen = hints.touches[&1];
        assert!(pen.hovered_before_down && pen.force);
        let finger = hints.touches[&2];
        assert!(!finger.hovered_before_down && !finger.force);
        // An Apple Pencil: a calibrated force with an altitude.
        hints.observe(&touch(
            3,
            TouchPhase::Started,
            Some(Force::Calibrated {
                force: 1.0,
                max_possible_force: 4.0,
                altitude_angle: Some(1.2),
            }),
        ));
        assert!(hints.touches[&3].altitude);
        // A finger's id is forgotten when it ends; a pen keeps its tells.
        hints.observe(&touch(2, TouchPhase::Ended, None));
        hints.ended(2);
        hints.ended(1);
        assert!(!hints.touches.contains_key(&2) && hints.touches.contains_key(&1));
    }
}
