//! The pointer router: which pointer draws and which navigates, palm rejection, and the
//! finger gestures (orbit, pan, pinch, twist, two- and three-finger taps).
//!
//! The pen draws and never navigates. The mouse draws with its button (or orbits, with the
//! navigate tool). Fingers navigate; before any pen has been seen (and when the user says so)
//! a single finger draws instead. Palms: once a pen has been seen, touches that start while
//! the pen is down or just after are ignored, and a finger gesture that began just before the
//! pen came down is cancelled.

use crate::sample::{Phase, PointerKind, Sample};
use crate::stroke::{PenPoint, PenStroke, StrokeBuilder, StrokeSettings, Surface};

/// What fingers do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TouchPolicy {
    /// A single finger draws until a pen has been seen, then fingers only navigate.
    Auto,
    /// A single finger always draws (no pen on this device).
    Draw,
    /// Fingers only navigate.
    Navigate,
}

/// Router thresholds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RouterSettings {
    /// What fingers do.
    pub touch: TouchPolicy,
    /// When true, the mouse button orbits instead of drawing (the navigate tool).
    pub mouse_navigates: bool,
    /// Movement before a finger drag counts as one, points.
    pub drag_slop_pt: f64,
    /// A multi-finger tap: all fingers down and up within this time, milliseconds.
    pub multi_tap_ms: f64,
    /// Largest movement of the fingers of a multi-finger tap, points.
    pub multi_tap_slop_pt: f64,
    /// Touches starting within this time after the pen lifts are palms, milliseconds.
    pub palm_after_pen_ms: f64,
    /// A finger gesture that began within this time before the pen came down was a palm and
    /// is cancelled, milliseconds.
    pub palm_before_pen_ms: f64,
}

impl Default for RouterSettings {
    fn default() -> Self {
        Self {
            touch: TouchPolicy::Auto,
            mouse_navigates: false,
            drag_slop_pt: 6.0,
            multi_tap_ms: 300.0,
            multi_tap_slop_pt: 10.0,
            palm_after_pen_ms: 400.0,
            palm_before_pen_ms: 250.0,
        }
    }
}

/// What the router makes of the samples.
#[derive(Clone, Debug, PartialEq)]
pub enum RouterEvent {
    /// A stroke began (ink can start; the live preview too).
    StrokeStarted {
        /// Its pointer.
        pointer: u64,
    },
    /// A stroke got a new point ([`Router::live_points`] has them all).
    StrokeMoved {
        /// Its pointer.
        pointer: u64,
    },
    /// A stroke ended.
    StrokeFinished(PenStroke),
    /// A stroke was cancelled (by the system, or because it turned out to be a palm).
    StrokeCancelled {
        /// Its pointer.
        pointer: u64,
    },
    /// Orbit the camera by a drag on the screen, points.
    Orbit {
        /// The drag.
        delta_pt: [f64; 2],
    },
    /// Pan the camera by a drag on the screen, points.
    Pan {
        /// The drag.
        delta_pt: [f64; 2],
    },
    /// Zoom about a point on the screen.
    Zoom {
        /// Ratio of the new finger spread to the old (above 1: zoom in).
        factor: f64,
        /// The point zoomed about, points.
        center_pt: [f64; 2],
    },
    /// Twist the view about a point on the screen.
    Rotate {
        /// Angle, radians (counter-clockwise on the screen).
        angle_rad: f64,
        /// The point rotated about, points.
        center_pt: [f64; 2],
    },
    /// Undo the navigation of the gesture that just ended (it was a palm): put the camera back
    /// where it was when the gesture began.
    NavigationCancelled,
    /// Two-finger tap.
    Undo,
    /// Three-finger tap.
    Redo,
    /// A hovering pen or mouse.
    Hover {
        /// Where, points.
        pos_pt: [f64; 2],
        /// What hovers.
        kind: PointerKind,
    },
}

#[derive(Clone, Copy, Debug)]
struct Finger {
    id: u64,
    down_pos: [f64; 2],
    pos: [f64; 2],
}

/// A gesture of fingers in progress.
#[derive(Clone, Debug, Default)]
struct FingerGesture {
    fingers: Vec<Finger>,
    /// Most fingers down at once.
    most: usize,
    started_ms: f64,
    /// Moved beyond the slop: navigating, no longer a tap.
    navigating: bool,
    /// A palm: ignore its fingers until they lift.
    ignored: bool,
}

/// Routes samples of all pointers to strokes and navigation.
#[derive(Debug)]
pub struct Router {
    settings: RouterSettings,
    builder: StrokeBuilder,
    /// The pointer drawing the stroke in `builder`, if any.
    drawing: Option<(u64, PointerKind)>,
    pen_seen: bool,
    pen_down: bool,
    pen_up_ms: f64,
    gesture: FingerGesture,
    /// A mouse orbiting (navigate tool): its last position.
    mouse_orbit: Option<[f64; 2]>,
}

impl Router {
    /// A router with these settings.
    pub fn new(settings: RouterSettings, stroke: StrokeSettings) -> Self {
        Self {
            settings,
            builder: StrokeBuilder::new(stroke),
            drawing: None,
            pen_seen: false,
            pen_down: false,
            pen_up_ms: f64::NEG_INFINITY,
            gesture: FingerGesture::default(),
            mouse_orbit: None,
        }
    }

    /// The settings.
    pub fn settings(&self) -> &RouterSettings {
        &self.settings
    }

    /// Changes the settings (a stroke in progress carries on).
    pub fn set_settings(&mut self, settings: RouterSettings) {
        self.settings = settings;
    }

    /// How samples become stroke points (the jitter filter, the pressure pipeline).
    pub fn stroke_settings(&self) -> &StrokeSettings {
        self.builder.settings()
    }

    /// Changes how samples become stroke points, from the next stroke on.
    pub fn set_stroke_settings(&mut self, settings: StrokeSettings) {
        self.builder.set_settings(settings);
    }

    /// True once a pen has been seen.
    pub fn pen_seen(&self) -> bool {
        self.pen_seen
    }

    /// The points of the stroke being drawn (for ink and the live preview).
    pub fn live_points(&self) -> &[PenPoint] {
        if self.drawing.is_some() {
            self.builder.points()
        } else {
            &[]
        }
    }

    fn fingers_draw(&self) -> bool {
        match self.settings.touch {
            TouchPolicy::Draw => true,
            TouchPolicy::Navigate => false,
            TouchPolicy::Auto => !self.pen_seen,
        }
    }

    /// Handles one sample, appending what it means to `out`.
    pub fn handle(
        &mut self,
        sample: &Sample,
        surface: Option<&dyn Surface>,
        out: &mut Vec<RouterEvent>,
    ) {
        match sample.kind {
            PointerKind::Pen | PointerKind::Eraser => {
                self.pen_seen = true;
                self.draw(sample, surface, out);
            }
            PointerKind::Mouse => {
                if self.settings.mouse_navigates {
                    self.mouse_orbit(sample, out);
                } else {
                    self.draw(sample, surface, out);
                }
            }
            PointerKind::Touch => self.touch(sample, surface, out),
        }
    }

    fn draw(&mut self, s: &Sample, surface: Option<&dyn Surface>, out: &mut Vec<RouterEvent>) {
        let is_pen = matches!(s.kind, PointerKind::Pen | PointerKind::Eraser);
        match s.phase {
            Phase::Hover => out.push(RouterEvent::Hover {
                pos_pt: s.pos,
                kind: s.kind,
            }),
            Phase::Down => {
                if is_pen {
                    self.pen_down = true;
                    // A finger gesture that began just before the pen came down was a palm.
                    if !self.gesture.fingers.is_empty() && !self.gesture.ignored {
                        if s.t_ms - self.gesture.started_ms <= self.settings.palm_before_pen_ms
                            && self.gesture.navigating
                        {
                            out.push(RouterEvent::NavigationCancelled);
                        }
                        self.gesture.ignored = true;
                    }
                    // A finger drawing is a palm now that the pen is here.
                    if let Some((id, PointerKind::Touch)) = self.drawing {
                        self.drawing = None;
                        out.push(RouterEvent::StrokeCancelled { pointer: id });
                    }
                }
                if self.drawing.is_none() {
                    self.builder.begin(s, surface);
                    self.drawing = Some((s.pointer, s.kind));
                    out.push(RouterEvent::StrokeStarted { pointer: s.pointer });
                }
            }
            Phase::Move => {
                if self.drawing == Some((s.pointer, s.kind)) && self.builder.push(s, surface) {
                    out.push(RouterEvent::StrokeMoved { pointer: s.pointer });
                }
            }
            Phase::Up => {
                if is_pen {
                    self.pen_down = false;
                    self.pen_up_ms = s.t_ms;
                }
                if self.drawing == Some((s.pointer, s.kind)) {
                    self.drawing = None;
                    out.push(RouterEvent::StrokeFinished(self.builder.finish(s, surface)));
                }
            }
            Phase::Cancel => {
                if is_pen {
                    self.pen_down = false;
                    self.pen_up_ms = s.t_ms;
                }
                if self.drawing == Some((s.pointer, s.kind)) {
                    self.drawing = None;
                    out.push(RouterEvent::StrokeCancelled { pointer: s.pointer });
                }
            }
        }
    }

    fn mouse_orbit(&mut self, s: &Sample, out: &mut Vec<RouterEvent>) {
        match s.phase {
            Phase::Down => self.mouse_orbit = Some(s.pos),
            Phase::Move => {
                if let Some(last) = self.mouse_orbit {
                    out.push(RouterEvent::Orbit {
                        delta_pt: [s.pos[0] - last[0], s.pos[1] - last[1]],
                    });
                    self.mouse_orbit = Some(s.pos);
                }
            }
            Phase::Up | Phase::Cancel => self.mouse_orbit = None,
            Phase::Hover => out.push(RouterEvent::Hover {
                pos_pt: s.pos,
                kind: s.kind,
            }),
        }
    }

    fn touch(&mut self, s: &Sample, surface: Option<&dyn Surface>, out: &mut Vec<RouterEvent>) {
        match s.phase {
            Phase::Hover => {}
            Phase::Down => self.finger_down(s, surface, out),
            Phase::Move => self.finger_moved(s, surface, out),
            Phase::Up | Phase::Cancel => self.finger_up(s, surface, out),
        }
    }

    /// A finger touches: it joins the gesture (a palm while the pen is near is ignored), and
    /// a lone finger may draw.
    fn finger_down(
        &mut self,
        s: &Sample,
        surface: Option<&dyn Surface>,
        out: &mut Vec<RouterEvent>,
    ) {
        let palm_time = self.pen_down || s.t_ms - self.pen_up_ms <= self.settings.palm_after_pen_ms;
        if self.gesture.fingers.is_empty() {
            self.gesture = FingerGesture {
                started_ms: s.t_ms,
                ignored: self.pen_seen && palm_time,
                ..FingerGesture::default()
            };
        } else if self.pen_seen && palm_time {
            self.gesture.ignored = true;
        }
        self.gesture.fingers.push(Finger {
            id: s.pointer,
            down_pos: s.pos,
            pos: s.pos,
        });
        self.gesture.most = self.gesture.most.max(self.gesture.fingers.len());
        // A second finger turns a finger drawing into navigation.
        if self.gesture.fingers.len() > 1
            && let Some((id, PointerKind::Touch)) = self.drawing
        {
            self.drawing = None;
            out.push(RouterEvent::StrokeCancelled { pointer: id });
        }
        if self.gesture.fingers.len() == 1
            && !self.gesture.ignored
            && self.fingers_draw()
            && self.drawing.is_none()
        {
            self.builder.begin(s, surface);
            self.drawing = Some((s.pointer, s.kind));
            out.push(RouterEvent::StrokeStarted { pointer: s.pointer });
        }
    }

    /// A finger moves: it draws, or once past the slop the fingers navigate.
    fn finger_moved(
        &mut self,
        s: &Sample,
        surface: Option<&dyn Surface>,
        out: &mut Vec<RouterEvent>,
    ) {
        if self.drawing == Some((s.pointer, PointerKind::Touch)) {
            if self.builder.push(s, surface) {
                out.push(RouterEvent::StrokeMoved { pointer: s.pointer });
            }
            return;
        }
        let Some(k) = self.gesture.fingers.iter().position(|f| f.id == s.pointer) else {
            return;
        };
        let before: Vec<[f64; 2]> = self.gesture.fingers.iter().map(|f| f.pos).collect();
        self.gesture.fingers[k].pos = s.pos;
        if self.gesture.ignored {
            return;
        }
        let finger = self.gesture.fingers[k];
        let moved = (finger.pos[0] - finger.down_pos[0]).hypot(finger.pos[1] - finger.down_pos[1]);
        if !self.gesture.navigating {
            // Several fingers get the (larger) tap slop, so a tap is not taken for a pan.
            let slop = if self.gesture.most > 1 {
                self.settings
                    .drag_slop_pt
                    .max(self.settings.multi_tap_slop_pt)
            } else {
                self.settings.drag_slop_pt
            };
            if moved <= slop {
                return;
            }
            self.gesture.navigating = true;
        }
        let after: Vec<[f64; 2]> = self.gesture.fingers.iter().map(|f| f.pos).collect();
        navigation(&before, &after, out);
    }

    /// A finger lifts (or is cancelled): its stroke ends, and when the last finger lifts a
    /// quick tap of two or three fingers undoes or redoes.
    fn finger_up(&mut self, s: &Sample, surface: Option<&dyn Surface>, out: &mut Vec<RouterEvent>) {
        if self.drawing == Some((s.pointer, PointerKind::Touch)) {
            self.drawing = None;
            if s.phase == Phase::Up {
                out.push(RouterEvent::StrokeFinished(self.builder.finish(s, surface)));
            } else {
                out.push(RouterEvent::StrokeCancelled { pointer: s.pointer });
            }
        }
        let Some(k) = self.gesture.fingers.iter().position(|f| f.id == s.pointer) else {
            return;
        };
        let finger = self.gesture.fingers.remove(k);
        if s.phase == Phase::Cancel && self.gesture.navigating && !self.gesture.ignored {
            out.push(RouterEvent::NavigationCancelled);
            self.gesture.ignored = true;
        }
        if !self.gesture.fingers.is_empty() {
            return;
        }
        let tap = !self.gesture.navigating
            && !self.gesture.ignored
            && s.phase == Phase::Up
            && s.t_ms - self.gesture.started_ms <= self.settings.multi_tap_ms
            && (s.pos[0] - finger.down_pos[0]).hypot(s.pos[1] - finger.down_pos[1])
                <= self.settings.multi_tap_slop_pt;
        if tap {
            match self.gesture.most {
                2 => out.push(RouterEvent::Undo),
                3 => out.push(RouterEvent::Redo),
                _ => {}
            }
        }
        self.gesture = FingerGesture::default();
    }
}

/// Navigation from the fingers' positions before and after a move: one finger orbits; two
/// or more pan by their centroid, zoom by their spread and twist by their angle.
fn navigation(before: &[[f64; 2]], after: &[[f64; 2]], out: &mut Vec<RouterEvent>) {
    let n = before.len().min(after.len());
    if n == 0 {
        return;
    }
    let centroid = |p: &[[f64; 2]]| {
        let (sx, sy) = p.iter().fold((0.0, 0.0), |(x, y), q| (x + q[0], y + q[1]));
        [sx / n as f64, sy / n as f64]
    };
    let (c0, c1) = (centroid(&before[..n]), centroid(&after[..n]));
    if n == 1 {
        out.push(RouterEvent::Orbit {
            delta_pt: [c1[0] - c0[0], c1[1] - c0[1]],
        });
        return;
    }
    out.push(RouterEvent::Pan {
        delta_pt: [c1[0] - c0[0], c1[1] - c0[1]],
    });
    let spread = |p: &[[f64; 2]], c: [f64; 2]| {
        p.iter()
            .map(|q| (q[0] - c[0]).hypot(q[1] - c[1]))
            .sum::<f64>()
            / n as f64
    };
    let (s0, s1) = (spread(&before[..n], c0), spread(&after[..n], c1));
    if s0 > 1.0 && s1 > 1.0 && (s1 / s0 - 1.0).abs() > 1e-9 {
        out.push(RouterEvent::Zoom {
            factor: s1 / s0,
            center_pt: c1,
        });
    }
    let angle = |a: [f64; 2], b: [f64; 2]| (b[1] - a[1]).atan2(b[0] - a[0]);
    let mut turn = angle(after[0], after[1]) - angle(before[0], before[1]);
    if turn > std::f64::consts::PI {
        turn -= std::f64::consts::TAU;
    } else if turn < -std::f64::consts::PI {
        turn += std::f64::consts::TAU;
    }
    if turn.abs() > 1e-9 {
        // Screen y points down: a counter-clockwise twist on the screen is a negative angle.
        out.push(RouterEvent::Rotate {
            angle_rad: -turn,
            center_pt: c1,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(id: u64, kind: PointerKind, phase: Phase, x: f64, y: f64, t: f64) -> Sample {
        Sample {
            pos: [x, y],
            hit: None,
            pressure: if kind == PointerKind::Pen {
                Some(0.5)
            } else {
                None
            },
            tilt: None,
            t_ms: t,
            pointer: id,
            kind,
            phase,
        }
    }

    fn run(router: &mut Router, samples: &[Sample]) -> Vec<RouterEvent> {
        let mut out = Vec::new();
        for sample in samples {
            router.handle(sample, None, &mut out);
        }
        out
    }

    fn router() -> Router {
        Router::new(RouterSettings::default(), StrokeSettings::default())
    }

    #[test]
    fn the_pen_draws_and_never_navigates() {
        let mut r = router();
        let mut samples = vec![s(1, PointerKind::Pen, Phase::Down, 0.0, 0.0, 0.0)];
        samples.extend((1..20).map(|k| {
            s(
                1,
                PointerKind::Pen,
                Phase::Move,
                f64::from(k) * 10.0,
                0.0,
                f64::from(k) * 4.0,
            )
        }));
        samples.push(s(1, PointerKind::Pen, Phase::Up, 200.0, 0.0, 80.0));
        let out = run(&mut r, &samples);
        assert!(
            matches!(out.last(), Some(RouterEvent::StrokeFinished(st)) if st.points.len() == 21)
        );
        assert!(
            !out.iter()
                .any(|e| matches!(e, RouterEvent::Orbit { .. } | RouterEvent::Pan { .. }))
        );
    }

    #[test]
    fn once_a_pen_is_seen_fingers_navigate() {
        let mut r = router();
        // Before any pen: a finger draws.
        let out = run(
            &mut r,
            &[
                s(5, PointerKind::Touch, Phase::Down, 0.0, 0.0, 0.0),
                s(5, PointerKind::Touch, Phase::Move, 50.0, 0.0, 10.0),
                s(5, PointerKind::Touch, Phase::Up, 50.0, 0.0, 20.0),
            ],
        );
        assert!(matches!(out.last(), Some(RouterEvent::StrokeFinished(_))));
        run(
            &mut r,
            &[
                s(1, PointerKind::Pen, Phase::Down, 0.0, 0.0, 100.0),
                s(1, PointerKind::Pen, Phase::Up, 0.0, 0.0, 120.0),
            ],
        );
        // Long after the pen: a finger orbits.
        let out = run(
            &mut r,
            &[
                s(6, PointerKind::Touch, Phase::Down, 0.0, 0.0, 2000.0),
                s(6, PointerKind::Touch, Phase::Move, 50.0, 0.0, 2010.0),
                s(6, PointerKind::Touch, Phase::Up, 50.0, 0.0, 2020.0),
            ],
        );
        assert!(out.iter().any(|e| matches!(e, RouterEvent::Orbit { .. })));
        assert!(
            !out.iter()
                .any(|e| matches!(e, RouterEvent::StrokeStarted { .. }))
        );
    }

    #[test]
    fn palms_while_and_just_after_the_pen_are_ignored() {
        let mut r = router();
        let mut out = run(
            &mut r,
            &[s(1, PointerKind::Pen, Phase::Down, 0.0, 0.0, 0.0)],
        );
        out.extend(run(
            &mut r,
            &[
                s(7, PointerKind::Touch, Phase::Down, 300.0, 300.0, 10.0),
                s(7, PointerKind::Touch, Phase::Move, 380.0, 300.0, 20.0),
            ],
        ));
        out.extend(run(
            &mut r,
            &[
                s(1, PointerKind::Pen, Phase::Up, 0.0, 0.0, 30.0),
                s(7, PointerKind::Touch, Phase::Up, 380.0, 300.0, 40.0),
            ],
        ));
        out.extend(run(
            &mut r,
            &[
                s(8, PointerKind::Touch, Phase::Down, 300.0, 300.0, 200.0),
                s(8, PointerKind::Touch, Phase::Move, 380.0, 300.0, 210.0),
                s(8, PointerKind::Touch, Phase::Up, 380.0, 300.0, 220.0),
            ],
        ));
        assert!(
            !out.iter().any(|e| matches!(e, RouterEvent::Orbit { .. })),
            "{out:?}"
        );
    }

    #[test]
    fn a_finger_gesture_just_before_the_pen_is_cancelled() {
        let mut r = router();
        run(
            &mut r,
            &[
                s(1, PointerKind::Pen, Phase::Down, 0.0, 0.0, 0.0),
                s(1, PointerKind::Pen, Phase::Up, 0.0, 0.0, 10.0),
            ],
        );
        let out = run(
            &mut r,
            &[
                s(7, PointerKind::Touch, Phase::Down, 300.0, 300.0, 1000.0),
                s(7, PointerKind::Touch, Phase::Move, 380.0, 300.0, 1050.0),
                s(1, PointerKind::Pen, Phase::Down, 0.0, 0.0, 1100.0),
            ],
        );
        assert!(out.iter().any(|e| matches!(e, RouterEvent::Orbit { .. })));
        assert!(out.contains(&RouterEvent::NavigationCancelled));
    }

    #[test]
    fn two_and_three_finger_taps() {
        let mut r = Router::new(
            RouterSettings {
                touch: TouchPolicy::Navigate,
                ..RouterSettings::default()
            },
            StrokeSettings::default(),
        );
        let tap = |r: &mut Router, n: u64, t: f64| {
            let mut samples: Vec<Sample> = (0..n)
                .map(|k| {
                    s(
                        10 + k,
                        PointerKind::Touch,
                        Phase::Down,
                        100.0 * k as f64,
                        0.0,
                        t,
                    )
                })
                .collect();
            samples.extend((0..n).map(|k| {
                s(
                    10 + k,
                    PointerKind::Touch,
                    Phase::Up,
                    100.0 * k as f64 + 2.0,
                    0.0,
                    t + 120.0,
                )
            }));
            run(r, &samples)
        };
        assert_eq!(tap(&mut r, 2, 0.0), vec![RouterEvent::Undo]);
        assert_eq!(tap(&mut r, 3, 1000.0), vec![RouterEvent::Redo]);
    }

    #[test]
    fn two_fingers_pan_zoom_and_twist() {
        let mut r = Router::new(
            RouterSettings {
                touch: TouchPolicy::Navigate,
                ..RouterSettings::default()
            },
            StrokeSettings::default(),
        );
        let out = run(
            &mut r,
            &[
                s(1, PointerKind::Touch, Phase::Down, 100.0, 100.0, 0.0),
                s(2, PointerKind::Touch, Phase::Down, 200.0, 100.0, 5.0),
                s(2, PointerKind::Touch, Phase::Move, 300.0, 100.0, 20.0),
            ],
        );
        let zoom = out.iter().find_map(|e| match e {
            RouterEvent::Zoom { factor, .. } => Some(*factor),
            _ => None,
        });
        assert!((zoom.unwrap() - 2.0).abs() < 1e-9, "{out:?}");
        let out = run(
            &mut r,
            &[s(2, PointerKind::Touch, Phase::Move, 100.0, 300.0, 40.0)],
        );
        let angle = out.iter().find_map(|e| match e {
            RouterEvent::Rotate { angle_rad, .. } => Some(*angle_rad),
            _ => None,
        });
        // From pointing right to pointing down the screen: a clockwise quarter turn.
        assert!(
            (angle.unwrap() + std::f64::consts::FRAC_PI_2).abs() < 1e-9,
            "{out:?}"
        );
    }
}
