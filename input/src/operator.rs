//! From a stroke to the geological operator it most likely means, with the runners-up, the
//! way the thesis's sketching interface deduces "what shape to create from the sketch":
//! a tap makes a layer, an open curve a river, a closed curve an area, a curve on a side face
//! followed by a curve on top a fault.
//!
//! Pressure becomes scale in one documented way: an operator carries pressures in `0..=1`
//! (per vertex along a river; the robust mean of the stroke for an area or a tap), and the
//! scene applies `0.25 + 1.5 p` to the nominal depth, height or thickness (so 0.5, also
//! assumed where a device gives no pressure, is nominal). See [`PressureSettings`] for the
//! adjustable curve before that.
//!
//! [`PressureSettings`]: crate::filter::PressureSettings

use geosketch_core::geometry::{Face, chaikin};
use geosketch_core::stroke::StrokePoint;
use serde::{Deserialize, Serialize};

use crate::recognize::{Gesture, Recognition, RecognizerSettings, recognize};
use crate::sample::PointerKind;
use crate::stroke::{PenStroke, simplify};

/// The tool the user chose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Tool {
    /// Infer the operator from the stroke.
    Auto,
    /// Every stroke makes a constant layer.
    Layer,
    /// Every stroke on top makes a river.
    River,
    /// Every stroke on top makes an area.
    Area,
    /// Strokes are the key curves of a sequence; a tap finishes it.
    Sequence,
    /// A profile on a side face, then a trace on top.
    Fault,
    /// Strokes only move the camera.
    Navigate,
}

impl Tool {
    /// Every tool, in the order of the tool rail.
    pub const ALL: [Tool; 7] = [
        Tool::Auto,
        Tool::Layer,
        Tool::River,
        Tool::Area,
        Tool::Sequence,
        Tool::Fault,
        Tool::Navigate,
    ];
}

/// Whether an area deposits or erodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AreaMode {
    /// A delta, a mountain.
    Deposit,
    /// A lake, a basin, a valley.
    Erode,
}

impl AreaMode {
    /// The other mode.
    pub fn other(self) -> AreaMode {
        match self {
            AreaMode::Deposit => AreaMode::Erode,
            AreaMode::Erode => AreaMode::Deposit,
        }
    }
}

/// What the inference knows besides the stroke.
#[derive(Clone, Debug, PartialEq)]
pub struct Context {
    /// The active tool.
    pub tool: Tool,
    /// The area mode.
    pub area_mode: AreaMode,
    /// A fault profile drawn on a side face, waiting for its trace on top.
    pub fault_profile: Option<(Face, Vec<[f64; 2]>)>,
}

impl Default for Context {
    fn default() -> Self {
        Self {
            tool: Tool::Auto,
            area_mode: AreaMode::Deposit,
            fault_profile: None,
        }
    }
}

/// A geological operator.
#[derive(Clone, Debug, PartialEq)]
pub enum Operator {
    /// A constant layer; its thickness scales with the pressure.
    Layer {
        /// Robust mean pressure of the stroke.
        pressure: Option<f32>,
    },
    /// A river along the path; depth scales with each vertex's pressure.
    River {
        /// The centreline.
        path: Vec<StrokePoint>,
    },
    /// An area inside the contour; height scales with the pressure.
    Area {
        /// The contour (closed implicitly).
        contour: Vec<StrokePoint>,
        /// Deposit or erode.
        mode: AreaMode,
        /// Robust mean pressure of the stroke.
        pressure: Option<f32>,
    },
    /// One key curve of a sequence being drawn.
    SequenceKey {
        /// The curve.
        curve: Vec<StrokePoint>,
        /// True for a closed curve (a sequence of areas).
        closed: bool,
    },
    /// The end of a sequence: make it from the keys so far.
    FinishSequence,
    /// A fault profile on a side face (its trace on top comes next).
    FaultProfile {
        /// The face.
        face: Face,
        /// `[distance along the face, height]` points, metres.
        profile: Vec<[f64; 2]>,
    },
    /// A fault: the waiting profile and a trace on top.
    Fault {
        /// The face the profile was drawn on.
        face: Face,
        /// The profile.
        profile: Vec<[f64; 2]>,
        /// The trace.
        trace: Vec<StrokePoint>,
    },
    /// The sea level, set by a tap on a side face.
    Sea {
        /// Height of the tap.
        level_m: f64,
    },
    /// Delete what the scribble (or eraser stroke) covers.
    Delete {
        /// The scribble on the map.
        outline: Vec<[f64; 2]>,
    },
    /// Select what is at a point (a long press).
    Select {
        /// The point on the map.
        at: [f64; 2],
    },
}

impl Operator {
    /// A short name for the operator, as the UI shows it.
    pub fn name(&self) -> &'static str {
        match self {
            Operator::Layer { .. } => "layer",
            Operator::River { .. } => "river",
            Operator::Area {
                mode: AreaMode::Deposit,
                ..
            } => "deposit",
            Operator::Area {
                mode: AreaMode::Erode,
                ..
            } => "erode",
            Operator::SequenceKey { .. } => "sequence key",
            Operator::FinishSequence => "finish sequence",
            Operator::FaultProfile { .. } => "fault profile",
            Operator::Fault { .. } => "fault",
            Operator::Sea { .. } => "sea level",
            Operator::Delete { .. } => "delete",
            Operator::Select { .. } => "select",
        }
    }
}

/// An operator with how sure the inference is of it.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// The operator.
    pub operator: Operator,
    /// Confidence in `0..=1`.
    pub confidence: f32,
}

/// The answer of the inference.
#[derive(Clone, Debug, PartialEq)]
pub struct Inference {
    /// What the stroke's shape is.
    pub recognition: Recognition,
    /// The operators it may mean, best first (empty: nothing to do).
    pub candidates: Vec<Candidate>,
}

impl Inference {
    /// The best operator, if any.
    pub fn best(&self) -> Option<&Operator> {
        self.candidates.first().map(|c| &c.operator)
    }
}

/// The robust mean pressure of a stroke: the median over its middle 80 % (the ends of a
/// stroke are where pressure ramps up and down).
pub fn robust_pressure(stroke: &PenStroke) -> Option<f32> {
    let n = stroke.points.len();
    let (a, b) = (n / 10, n - n / 10);
    let mut p: Vec<f32> = stroke.points[a..b.max(a)]
        .iter()
        .filter_map(|p| p.pressure)
        .collect();
    if p.is_empty() {
        p = stroke.points.iter().filter_map(|p| p.pressure).collect();
    }
    if p.is_empty() {
        return None;
    }
    p.sort_by(f32::total_cmp);
    Some(p[p.len() / 2])
}

/// The stroke on the map: the points that hit the top, simplified for storage (0.75 points on
/// the screen) and smoothed by two rounds of Chaikin corner cutting.
pub fn map_curve(stroke: &PenStroke, closed: bool) -> Vec<StrokePoint> {
    let on_top: Vec<_> = stroke
        .points
        .iter()
        .filter_map(|p| match p.hit {
            Some(h) if h.face == Face::Top => Some((p.pos, h.pos, p.pressure)),
            _ => None,
        })
        .collect();
    let screen: Vec<[f64; 2]> = on_top.iter().map(|p| p.0).collect();
    let mut curve: Vec<StrokePoint> = simplify(&screen, 0.75)
        .into_iter()
        .map(|k| StrokePoint {
            x: on_top[k].1[0],
            y: on_top[k].1[1],
            pressure: on_top[k].2.map(f64::from),
        })
        .collect();
    curve.dedup_by(|a, b| a.x == b.x && a.y == b.y);
    chaikin(&curve, closed, 2)
}

fn spread(curve: &[StrokePoint]) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in curve {
        lo = [lo[0].min(p.x), lo[1].min(p.y)];
        hi = [hi[0].max(p.x), hi[1].max(p.y)];
    }
    if curve.is_empty() {
        0.0
    } else {
        (hi[0] - lo[0]).hypot(hi[1] - lo[1])
    }
}

/// Infers the operators a finished stroke may mean, best first.
pub fn infer(stroke: &PenStroke, context: &Context, settings: &RecognizerSettings) -> Inference {
    let recognition = recognize(stroke, settings);
    let mut candidates: Vec<Candidate> = Vec::new();
    let score = |g: Gesture| {
        recognition
            .ranked
            .iter()
            .find(|(x, _)| *x == g)
            .map_or(0.0, |(_, s)| *s)
    };
    let face = recognition.features.face;
    let on_top = matches!(face, Some((Face::Top, share)) if share >= 0.5);
    let on_side = match face {
        Some((f, share)) if f.is_side() && share >= 0.8 => Some(f),
        _ => None,
    };
    let gesture = recognition.gesture;
    let pressure = robust_pressure(stroke);
    let mut add = |operator: Operator, confidence: f32| {
        candidates.push(Candidate {
            operator,
            confidence: confidence.clamp(0.0, 1.0),
        });
    };
    let first_hit = stroke.points.iter().find_map(|p| p.hit);
    // Each map curve is made once, however many candidates use it.
    let open_cell = std::cell::OnceCell::new();
    let closed_cell = std::cell::OnceCell::new();
    let curve_open = || open_cell.get_or_init(|| map_curve(stroke, false)).clone();
    let curve_closed = || closed_cell.get_or_init(|| map_curve(stroke, true)).clone();
    let side_profile = || -> Vec<[f64; 2]> {
        let pts: Vec<[f64; 2]> = stroke
            .points
            .iter()
            .filter_map(|p| p.hit.filter(|h| Some(h.face) == on_side).map(|h| h.pos))
            .collect();
        let screen: Vec<[f64; 2]> = stroke
            .points
            .iter()
            .filter(|p| p.hit.is_some_and(|h| Some(h.face) == on_side))
            .map(|p| p.pos)
            .collect();
        simplify(&screen, 0.75)
            .into_iter()
            .map(|k| pts[k])
            .collect()
    };
    let moving = 1.0 - score(Gesture::Tap) - score(Gesture::LongPress);

    if stroke.kind == PointerKind::Eraser {
        if on_top {
            add(
                Operator::Delete {
                    outline: curve_open().iter().map(|p| [p.x, p.y]).collect(),
                },
                1.0,
            );
        }
        candidates.sort_by(|a, b| b.confidence.total_cmp(&a.confidence));
        return Inference {
            recognition,
            candidates,
        };
    }

    match context.tool {
        Tool::Navigate => {}
        Tool::Layer => {
            if first_hit.is_some() {
                add(Operator::Layer { pressure }, 1.0);
            }
        }
        Tool::River => {
            let path = curve_open();
            if on_top && path.len() >= 2 && spread(&path) > 0.0 {
                add(Operator::River { path }, 1.0);
            }
        }
        Tool::Area => {
            let contour = curve_closed();
            if on_top && contour.len() >= 3 {
                add(
                    Operator::Area {
                        contour,
                        mode: context.area_mode,
                        pressure,
                    },
                    1.0,
                );
            }
        }
        Tool::Sequence => {
            if matches!(gesture, Gesture::Tap | Gesture::LongPress) {
                add(Operator::FinishSequence, 1.0);
            } else if on_top {
                let closed = score(Gesture::Closed) > 0.5;
                let curve = if closed { curve_closed() } else { curve_open() };
                if curve.len() >= 2 {
                    add(Operator::SequenceKey { curve, closed }, 1.0);
                }
            }
        }
        Tool::Fault | Tool::Auto => {
            let fault_tool = context.tool == Tool::Fault;
            if let Some(face) = on_side {
                if moving > 0.5 {
                    let profile = side_profile();
                    if profile.len() >= 2 {
                        add(Operator::FaultProfile { face, profile }, 0.9 * moving);
                    }
                } else if let Some(h) = first_hit.filter(|h| h.face.is_side()) {
                    add(
                        Operator::Sea { level_m: h.pos[1] },
                        0.9 * score(Gesture::Tap).max(score(Gesture::LongPress)),
                    );
                    add(Operator::Layer { pressure }, 0.3);
                }
            } else if on_top {
                let tap = score(Gesture::Tap);
                let long = score(Gesture::LongPress);
                if tap > 0.0 && !fault_tool {
                    add(Operator::Layer { pressure }, tap);
                }
                if long > 0.0
                    && let Some(h) = first_hit
                {
                    add(Operator::Select { at: h.pos }, long);
                    if !fault_tool {
                        add(Operator::Layer { pressure }, 0.5 * long);
                    }
                }
                if moving > 0.0 {
                    let open = score(Gesture::Open).max(score(Gesture::Straight));
                    let closed = score(Gesture::Closed);
                    let scribble = score(Gesture::Scribble);
                    // A curve on top right after a profile on a side face is the fault's trace;
                    // a river stays the runner-up.
                    let mut river_weight = 1.0;
                    if let Some((face, profile)) = &context.fault_profile {
                        let trace = curve_open();
                        if trace.len() >= 2 {
                            add(
                                Operator::Fault {
                                    face: *face,
                                    profile: profile.clone(),
                                    trace,
                                },
                                open.max(0.5 * closed) * moving,
                            );
                            river_weight = 0.5;
                        }
                    }
                    if !fault_tool {
                        let path = curve_open();
                        if path.len() >= 2 && spread(&path) > 0.0 {
                            add(
                                Operator::River { path },
                                river_weight * open.max(0.2 * closed) * moving,
                            );
                        }
                        let contour = curve_closed();
                        if contour.len() >= 3 && spread(&contour) > 0.0 {
                            add(
                                Operator::Area {
                                    contour: contour.clone(),
                                    mode: context.area_mode,
                                    pressure,
                                },
                                closed.max(0.15 * open) * moving,
                            );
                            add(
                                Operator::Area {
                                    contour,
                                    mode: context.area_mode.other(),
                                    pressure,
                                },
                                0.6 * closed * moving,
                            );
                        }
                        if scribble > 0.0 {
                            add(
                                Operator::Delete {
                                    outline: curve_open().iter().map(|p| [p.x, p.y]).collect(),
                                },
                                scribble,
                            );
                        }
                    }
                }
            }
        }
    }
    candidates.retain(|c| c.confidence > 0.0);
    candidates.sort_by(|a, b| b.confidence.total_cmp(&a.confidence));
    Inference {
        recognition,
        candidates,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sample::Hit;
    use crate::stroke::PenPoint;

    /// A stroke whose screen points are also its map points (a map view at one metre per point).
    fn stroke_on(face: Face, points: &[[f64; 2]], pressure: Option<f32>) -> PenStroke {
        PenStroke {
            pointer: 1,
            kind: PointerKind::Pen,
            points: points
                .iter()
                .enumerate()
                .map(|(k, &pos)| PenPoint {
                    pos,
                    hit: Some(Hit { face, pos }),
                    pressure,
                    t_ms: k as f64 * 8.0,
                })
                .collect(),
            measured_pressure: pressure.is_some(),
        }
    }

    fn circle() -> Vec<[f64; 2]> {
        (0..=60)
            .map(|k| {
                let t = std::f64::consts::TAU * f64::from(k) / 60.0;
                [300.0 + 100.0 * t.cos(), 300.0 + 100.0 * t.sin()]
            })
            .collect()
    }

    fn best(stroke: &PenStroke, context: &Context) -> Option<Operator> {
        infer(stroke, context, &RecognizerSettings::default())
            .best()
            .cloned()
    }

    #[test]
    fn auto_infers_the_thesis_operators() {
        let ctx = Context::default();
        let tap = stroke_on(Face::Top, &[[100.0, 100.0], [101.0, 100.0]], Some(0.8));
        assert_eq!(
            best(&tap, &ctx),
            Some(Operator::Layer {
                pressure: Some(0.8)
            })
        );
        let line: Vec<[f64; 2]> = (0..60)
            .map(|k| {
                [
                    f64::from(k) * 10.0,
                    200.0 + 30.0 * (f64::from(k) / 9.0).sin(),
                ]
            })
            .collect();
        assert!(matches!(
            best(&stroke_on(Face::Top, &line, None), &ctx),
            Some(Operator::River { .. })
        ));
        assert!(matches!(
            best(&stroke_on(Face::Top, &circle(), None), &ctx),
            Some(Operator::Area {
                mode: AreaMode::Deposit,
                ..
            })
        ));
        let erode = Context {
            area_mode: AreaMode::Erode,
            ..Context::default()
        };
        assert!(matches!(
            best(&stroke_on(Face::Top, &circle(), None), &erode),
            Some(Operator::Area {
                mode: AreaMode::Erode,
                ..
            })
        ));
        let profile: Vec<[f64; 2]> = (0..30)
            .map(|k| [400.0 + f64::from(k) * 2.0, 200.0 - f64::from(k) * 6.0])
            .collect();
        assert!(matches!(
            best(&stroke_on(Face::South, &profile, None), &ctx),
            Some(Operator::FaultProfile {
                face: Face::South,
                ..
            })
        ));
        let sea = stroke_on(Face::East, &[[300.0, 120.0]], None);
        assert_eq!(best(&sea, &ctx), Some(Operator::Sea { level_m: 120.0 }));
    }

    #[test]
    fn a_trace_after_a_profile_is_a_fault_with_the_river_as_runner_up() {
        let ctx = Context {
            fault_profile: Some((Face::South, vec![[0.0, 100.0], [10.0, 0.0]])),
            ..Context::default()
        };
        let trace: Vec<[f64; 2]> = (0..40)
            .map(|k| [500.0 + f64::from(k), f64::from(k) * 25.0])
            .collect();
        let inference = infer(
            &stroke_on(Face::Top, &trace, None),
            &ctx,
            &RecognizerSettings::default(),
        );
        assert!(matches!(
            inference.candidates[0].operator,
            Operator::Fault { .. }
        ));
        assert!(matches!(
            inference.candidates[1].operator,
            Operator::River { .. }
        ));
    }

    #[test]
    fn navigation_and_forced_tools() {
        let nav = Context {
            tool: Tool::Navigate,
            ..Context::default()
        };
        assert_eq!(best(&stroke_on(Face::Top, &circle(), None), &nav), None);
        let river = Context {
            tool: Tool::River,
            ..Context::default()
        };
        assert!(matches!(
            best(&stroke_on(Face::Top, &circle(), None), &river),
            Some(Operator::River { .. })
        ));
    }

    #[test]
    fn pressure_is_robust_to_the_ends() {
        let mut s = stroke_on(Face::Top, &circle(), Some(0.6));
        s.points[0].pressure = Some(0.0);
        s.points[60].pressure = Some(1.0);
        assert_eq!(robust_pressure(&s), Some(0.6));
    }

    #[test]
    fn river_paths_keep_their_ends_and_pressure() {
        let line: Vec<[f64; 2]> = (0..100)
            .map(|k| {
                [
                    f64::from(k) * 5.0,
                    100.0 + (f64::from(k) / 7.0).sin() * 40.0,
                ]
            })
            .collect();
        let s = stroke_on(Face::Top, &line, Some(0.7));
        let path = map_curve(&s, false);
        assert_eq!([path[0].x, path[0].y], line[0]);
        assert_eq!([path.last().unwrap().x, path.last().unwrap().y], line[99]);
        // Simplified and smoothed, it stays on the drawn line.
        for p in &path {
            let d = line
                .windows(2)
                .map(|w| geosketch_core::geometry::segment_distance([p.x, p.y], w[0], w[1]))
                .fold(f64::INFINITY, f64::min);
            assert!(d < 1.5, "{p:?} is {d} from the stroke");
        }
        assert!(
            path.iter()
                .all(|p| p.pressure.is_some_and(|q| (q - 0.7).abs() < 1e-5))
        );
    }
}
