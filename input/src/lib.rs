//! # geosketch-input
//!
//! From what a pen, a finger or a mouse does to the geological operator the user meant, with
//! no windowing, GPU or UI types: the platform crate turns window events into [`Sample`]s.
//!
//! - [`Router`]: routes every pointer's samples: the pen draws (never navigates), fingers
//!   navigate (orbit, pan, pinch, twist, two- and three-finger taps for undo and redo), palms
//!   are rejected. Strokes are built as samples arrive ([`StrokeBuilder`]: dedupe, One Euro
//!   jitter filter, pressure clamp, dead zone, curve and smoothing, or pressure simulated from
//!   speed).
//! - [`recognize`]: the gesture of a finished stroke (tap, long press, straight, open,
//!   closed, scribble), scored.
//! - [`infer`]: the operator the stroke means in its [`Context`] (tool, area mode, a waiting
//!   fault profile), with the runners-up and their confidence.
//! - [`Recording`]: samples as JSON lines, for replay and tests; [`MapSurface`]: the map view's
//!   screen-to-map mapping.
//!
//! ```
//! use geosketch_input::*;
//!
//! let view = MapSurface { viewport_pt: [800.0, 800.0], box_m: [1000.0, 1000.0] };
//! let mut router = Router::new(RouterSettings::default(), StrokeSettings::default());
//! let mut events = Vec::new();
//! // A pen drawn across the map from west to east.
//! for k in 0..=50 {
//!     let phase = match k { 0 => Phase::Down, 50 => Phase::Up, _ => Phase::Move };
//!     let sample = Sample {
//!         pos: [100.0 + 12.0 * k as f64, 400.0 + 30.0 * (k as f64 / 8.0).sin()],
//!         hit: None, pressure: Some(0.6), tilt: None,
//!         t_ms: 8.0 * k as f64, pointer: 1, kind: PointerKind::Pen, phase,
//!     };
//!     router.handle(&sample, Some(&view), &mut events);
//! }
//! let Some(RouterEvent::StrokeFinished(stroke)) = events.last() else { panic!() };
//! let inference = infer(stroke, &Context::default(), &RecognizerSettings::default());
//! assert!(matches!(inference.best(), Some(Operator::River { .. })));
//! ```

mod classify;
mod error;
mod filter;
mod map_surface;
mod operator;
mod recognize;
mod recording;
mod router;
mod sample;
pub mod section;
mod stroke;

pub use classify::{KindOverride, Platform, RawPointer, classify};
pub use error::InputError;
pub use filter::{NEUTRAL_PRESSURE, OneEuro, PressureCurve, PressureFilter, PressureSettings};
pub use map_surface::MapSurface;
pub use operator::{
    AreaMode, Candidate, Context, Inference, Operator, Tool, infer, map_curve, robust_pressure,
};
pub use recognize::{Features, Gesture, Recognition, RecognizerSettings, features, recognize};
pub use recording::{Header, RECORDING_VERSION, Recording};
pub use router::{Router, RouterEvent, RouterSettings, TouchPolicy};
pub use sample::{Face, Hit, Phase, PointerKind, Sample};
pub use section::{SectionFrame, infer_on_section};
pub use stroke::{PenPoint, PenStroke, StrokeBuilder, StrokeSettings, Surface, simplify};
