//! Pointer samples: what a pen, a finger or a mouse reports, platform-free.

use serde::{Deserialize, Serialize};

/// What kind of pointer a sample comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PointerKind {
    /// A pen tip.
    Pen,
    /// A pen's eraser end.
    Eraser,
    /// A finger.
    Touch,
    /// A mouse or trackpad.
    Mouse,
}

/// Where in its life a pointer is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    /// Near the screen but not touching it (or a mouse moving with no button held).
    Hover,
    /// Touching down (or a mouse button pressed).
    Down,
    /// Moving while down.
    Move,
    /// Lifted.
    Up,
    /// Taken away by the system (a palm, a gesture of the OS): whatever it began is undone.
    Cancel,
}

pub use geosketch_core::geometry::Face;

/// Where a sample lands on the block, found by the caller (ray casting in the app).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hit {
    /// The face hit.
    pub face: Face,
    /// On the top face, map coordinates `[x, y]` in metres. On a side face, `[distance along
    /// the face from its left end as seen from outside, height above the floor]` in metres.
    pub pos: [f64; 2],
}

/// One pointer sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Position on the screen, in points (logical pixels), from the top left.
    pub pos: [f64; 2],
    /// Where the sample lands on the block, if it does.
    pub hit: Option<Hit>,
    /// Pressure in `0..=1` where the device reports it.
    pub pressure: Option<f32>,
    /// Tilt `[x, y]` in radians where the device reports it.
    pub tilt: Option<[f32; 2]>,
    /// Time in milliseconds (any origin, increasing).
    pub t_ms: f64,
    /// Which pointer (a finger, the pen, the mouse); ids may be reused after `Up`.
    pub pointer: u64,
    /// What kind of pointer.
    pub kind: PointerKind,
    /// What the pointer does.
    pub phase: Phase,
}
