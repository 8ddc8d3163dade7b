//! Recordings: pointer samples as JSON lines, for bug reports, tests and replay.
//!
//! The first line is a header, then one sample per line:
//!
//! ```text
//! {"geosketch_recording": 1, "viewport": [1200, 800], "view": "map"}
//! {"t_ms": 0.0, "id": 1, "kind": "pen", "phase": "down", "x": 120.5, "y": 300.0, "pressure": 0.42}
//! ```
//!
//! `pressure` may be null or absent, `tilt` (`[x, y]` radians) is optional. The header may
//! also name the `tool` (default `auto`), the area `mode` (`deposit` or `erode`) and a `label`
//! (what the recording is meant to show, for the test corpus). In `map` view the box's top
//! face fills the largest centred rectangle of the viewport with the box's aspect ratio,
//! north up, orthographic (see [`crate::MapSurface`]). In `section` view the header also names
//! the `section` (`{"from": [x0, y0], "to": [x1, y1]}`, map metres) and may give an
//! `exaggeration` (default 1): the section, seen face-on with `s` left to right and `z` up,
//! fills the largest centred rectangle of the viewport with its aspect ratio (length by box
//! height times the exaggeration). Other views name a camera as the render command does.

use serde::{Deserialize, Serialize};

use crate::error::InputError;
use crate::operator::{AreaMode, Tool};
use crate::sample::{Phase, PointerKind, Sample};

/// The recording format version this build reads and writes.
pub const RECORDING_VERSION: u32 = 1;

/// The first line of a recording.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Header {
    /// Format version.
    pub geosketch_recording: u32,
    /// Viewport size in points.
    pub viewport: [f64; 2],
    /// `map`, `section`, or a camera as the render command names it (`oblique`, `south`,
    /// `east`, or `AZIMUTH_DEG,ELEVATION_DEG,DISTANCE`).
    pub view: String,
    /// The section of the `section` view.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub section: Option<geosketch_core::section::Section>,
    /// The section view's vertical exaggeration (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exaggeration: Option<f64>,
    /// The active tool (default `auto`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tool: Option<Tool>,
    /// The area mode (default `deposit`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<AreaMode>,
    /// What the recording is meant to show (the test corpus's label).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Line {
    t_ms: f64,
    id: u64,
    kind: PointerKind,
    phase: Phase,
    x: f64,
    y: f64,
    #[serde(default)]
    pressure: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    tilt: Option<[f32; 2]>,
}

/// A recording: its header and samples.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    /// The header.
    pub header: Header,
    /// The samples, in order.
    pub samples: Vec<Sample>,
}

fn error(line: usize, message: impl Into<String>) -> InputError {
    InputError::Recording {
        line,
        message: message.into(),
    }
}

fn json_message(e: &serde_json::Error) -> String {
    let text = e.to_string();
    match text.rfind(" at line ") {
        Some(k) => text[..k].to_string(),
        None => text,
    }
}

impl Recording {
    /// Reads a recording; errors name the line.
    pub fn parse(text: &str) -> Result<Recording, InputError> {
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(k, l)| (k + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty());
        let Some((n, first)) = lines.next() else {
            return Err(error(1, "the recording is empty"));
        };
        let header: Header = serde_json::from_str(first).map_err(|e| error(n, json_message(&e)))?;
        if header.geosketch_recording > RECORDING_VERSION {
            return Err(error(
                n,
                format!(
                    "made by a newer geosketch (recording version {}; this build reads {RECORDING_VERSION})",
                    header.geosketch_recording
                ),
            ));
        }
        if !(header.viewport[0] > 0.0
            && header.viewport[1] > 0.0
            && header.viewport.iter().all(|v| v.is_finite()))
        {
            return Err(error(
                n,
                "the viewport must be two positive sizes in points",
            ));
        }
        match (&header.view[..], &header.section) {
            ("section", None) => {
                return Err(error(
                    n,
                    "a section view needs its \"section\": {\"from\": [x0, y0], \"to\": [x1, y1]}",
                ));
            }
            ("section", Some(section)) => {
                section.check().map_err(|e| error(n, e))?;
                if header
                    .exaggeration
                    .is_some_and(|e| !(e > 0.0 && e.is_finite()))
                {
                    return Err(error(n, "the exaggeration must be a positive number"));
                }
            }
            (_, Some(_)) => return Err(error(n, "only the section view names a section")),
            _ => {}
        }
        let mut samples = Vec::new();
        let mut last_t = f64::NEG_INFINITY;
        for (n, line) in lines {
            let l: Line = serde_json::from_str(line).map_err(|e| error(n, json_message(&e)))?;
            if !(l.x.is_finite() && l.y.is_finite() && l.t_ms.is_finite()) {
                return Err(error(
                    n,
                    "a sample's position and time must be finite numbers",
                ));
            }
            if l.t_ms < last_t {
                return Err(error(
                    n,
                    format!("time goes backwards ({} ms after {last_t} ms)", l.t_ms),
                ));
            }
            last_t = l.t_ms;
            samples.push(Sample {
                pos: [l.x, l.y],
                hit: None,
                pressure: l.pressure,
                tilt: l.tilt,
                t_ms: l.t_ms,
                pointer: l.id,
                kind: l.kind,
                phase: l.phase,
            });
        }
        Ok(Recording { header, samples })
    }

    /// Writes the recording as JSON lines.
    pub fn to_jsonl(&self) -> String {
        let mut out = serde_json::to_string(&self.header).unwrap_or_default();
        out.push('\n');
        for s in &self.samples {
            let line = Line {
                t_ms: s.t_ms,
                id: s.pointer,
                kind: s.kind,
                phase: s.phase,
                x: s.pos[0],
                y: s.pos[1],
                pressure: s.pressure,
                tilt: s.tilt,
            };
            out.push_str(&serde_json::to_string(&line).unwrap_or_default());
            out.push('\n');
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = r#"{"geosketch_recording": 1, "viewport": [1200, 800], "view": "map"}
{"t_ms": 0.0, "id": 1, "kind": "pen", "phase": "down", "x": 120.5, "y": 300.0, "pressure": 0.42}
{"t_ms": 4.0, "id": 1, "kind": "pen", "phase": "move", "x": 121.5, "y": 301.0, "pressure": null}
{"t_ms": 8.0, "id": 1, "kind": "pen", "phase": "up", "x": 122.5, "y": 302.0}
"#;

    #[test]
    fn reads_and_writes() {
        let r = Recording::parse(EXAMPLE).unwrap();
        assert_eq!(r.samples.len(), 3);
        assert_eq!(r.samples[0].pressure, Some(0.42));
        assert_eq!(r.samples[1].pressure, None);
        assert_eq!(r.header.viewport, [1200.0, 800.0]);
        assert_eq!(Recording::parse(&r.to_jsonl()).unwrap(), r);
    }

    #[test]
    fn errors_name_the_line() {
        let e = Recording::parse(&EXAMPLE.replace("\"move\"", "\"wiggle\""))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("line 3:"), "{e}");
        let e = Recording::parse(&EXAMPLE.replace("\"t_ms\": 8.0", "\"t_ms\": 1.0"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 4") && e.contains("backwards"), "{e}");
        let e = Recording::parse("").unwrap_err().to_string();
        assert!(e.contains("empty"), "{e}");
        let e = Recording::parse(
            &EXAMPLE.replace("\"geosketch_recording\": 1", "\"geosketch_recording\": 9"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("newer"), "{e}");
        let e = Recording::parse(&EXAMPLE.replace("\"x\": 120.5", "\"x\": 1e999"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("line 2"), "{e}");
    }
}
