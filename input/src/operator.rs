//! From a stroke to the geological operator it most likely means, with the runners-up, the
//! way the thesis's sketching interface deduces "what shape to create from the sketch":
//! a tap makes a layer, an open curve a river, a closed curve an area, a curve on a side face
//! followed by a curve on top a fault. Strokes on a section have their own rules
//! ([`crate::section`]).
//!
//! Pressure becomes scale in one documented way: an operator carries pressures in `0..=1`
//! (per vertex along a river; the robust mean of the stroke for an area or a tap), and the
//! scene applies `0.25 + 1.5 p` to the nominal depth, height or thickness (so 0.5, also
//! assumed where a device gives no pressure, is nominal). See [`PressureSettings`] for the
//! adjustable curve before that.
//!
//! [`PressureSettings`]: crate::filter::PressureSettings

use geosketch_core::event::HorizonRule;
use geosketch_core::geometry::{Face, chaikin};
use geosketch_core::section::Section;
use geosketch_core::stroke::StrokePoint;
use serde::{Deserialize, Serialize};

use crate::recognize::{Gesture, Recognition, RecognizerSettings, recognize};
use crate::sample::{Hit, PointerKind};
use crate::stroke::{PenPoint, PenStroke, simplify};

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
    /// In the section view, every curve is a fold.
    Fold,
    /// Strokes only move the camera.
    Navigate,
}

impl Tool {
    /// Every tool, in the order of the tool rail.
    pub const ALL: [Tool; 8] = [
        Tool::Auto,
        Tool::Layer,
        Tool::River,
        Tool::Area,
        Tool::Sequence,
        Tool::Fault,
        Tool::Fold,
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
    /// A fault curve drawn on a section (`[s, z]` as drawn), waiting for its force arrow.
    pub section_fault: Option<Vec<[f64; 2]>>,
}

impl Default for Context {
    fn default() -> Self {
        Self {
            tool: Tool::Auto,
            area_mode: AreaMode::Deposit,
            fault_profile: None,
            section_fault: None,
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
        /// The point on the map, or `[s, z]` on the section in the section view.
        at: [f64; 2],
    },
    /// A layer boundary drawn on a section.
    Horizon {
        /// The section.
        section: Section,
        /// `[s, z]` points, `s` increasing.
        curve: Vec<[f64; 2]>,
        /// What the surface does to the columns.
        rule: HorizonRule,
    },
    /// A fold drawn on a section: the shape a boundary takes.
    Fold {
        /// The section.
        section: Section,
        /// `[s, z]` points, `s` increasing.
        curve: Vec<[f64; 2]>,
    },
    /// A fault curve drawn on a section (its force arrow comes next).
    SectionFaultCurve {
        /// The section.
        section: Section,
        /// `[s, z]` points as drawn.
        curve: Vec<[f64; 2]>,
    },
    /// A fault drawn on a section: its curve and the force arrow, start then end, `[s, z]`.
    SectionFault {
        /// The section.
        section: Section,
        /// The fault curve.
        curve: Vec<[f64; 2]>,
        /// The arrow: towards the fault pushes (reverse), away pulls (normal).
        arrow: [[f64; 2]; 2],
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
            Operator::Horizon {
                rule: HorizonRule::Deposit,
                ..
            } => "horizon",
            Operator::Horizon {
                rule: HorizonRule::Erode,
                ..
            } => "erosion surface",
            Operator::Horizon {
                rule: HorizonRule::Both,
                ..
            } => "fill and cut to surface",
            Operator::Fold { .. } => "fold",
            Operator::SectionFaultCurve { .. } => "fault curve",
            Operator::SectionFault { .. } => "fault",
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
    let reading = Reading::new(stroke, settings);
    let mut candidates = Candidates::default();
    if stroke.kind == PointerKind::Eraser {
        if reading.on_top {
            candidates.add(reading.delete(), 1.0);
        }
    } else {
        match context.tool {
            Tool::Navigate => {}
            // Folds are drawn on sections ([`crate::infer_on_section`]).
            Tool::Fold => {}
            Tool::Layer | Tool::River | Tool::Area | Tool::Sequence => {
                reading.with_tool(context, &mut candidates);
            }
            Tool::Fault | Tool::Auto => {
                let fault_tool = context.tool == Tool::Fault;
                if let Some(face) = reading.on_side {
                    reading.on_side_face(face, &mut candidates);
                } else if reading.on_top {
                    reading.on_top_face(context, fault_tool, &mut candidates);
                }
            }
        }
    }
    Inference {
        recognition: reading.recognition,
        candidates: candidates.ranked(),
    }
}

/// The candidates found so far.
#[derive(Default)]
struct Candidates(Vec<Candidate>);

impl Candidates {
    fn add(&mut self, operator: Operator, confidence: f32) {
        self.0.push(Candidate {
            operator,
            confidence: confidence.clamp(0.0, 1.0),
        });
    }

    /// Those with some confidence, best first.
    fn ranked(mut self) -> Vec<Candidate> {
        self.0.retain(|c| c.confidence > 0.0);
        self.0.sort_by(|a, b| b.confidence.total_cmp(&a.confidence));
        self.0
    }
}

/// What a finished stroke shows: its recognised gesture, where it lies on the block, its
/// pressure, and its map curves (each made once, however many candidates use it).
struct Reading<'a> {
    stroke: &'a PenStroke,
    recognition: Recognition,
    /// At least half of the stroke lies on the top.
    on_top: bool,
    /// Most of the stroke (80 %) lies on this side face.
    on_side: Option<Face>,
    first_hit: Option<Hit>,
    pressure: Option<f32>,
    /// How much the stroke is not a tap or a long press.
    moving: f32,
    open: std::cell::OnceCell<Vec<StrokePoint>>,
    closed: std::cell::OnceCell<Vec<StrokePoint>>,
}

impl<'a> Reading<'a> {
    fn new(stroke: &'a PenStroke, settings: &RecognizerSettings) -> Self {
        let recognition = recognize(stroke, settings);
        let face = recognition.features.face;
        let mut reading = Reading {
            stroke,
            on_top: matches!(face, Some((Face::Top, share)) if share >= 0.5),
            on_side: match face {
                Some((f, share)) if f.is_side() && share >= 0.8 => Some(f),
                _ => None,
            },
            first_hit: stroke.points.iter().find_map(|p| p.hit),
            pressure: robust_pressure(stroke),
            moving: 0.0,
            open: std::cell::OnceCell::new(),
            closed: std::cell::OnceCell::new(),
            recognition,
        };
        reading.moving = 1.0 - reading.score(Gesture::Tap) - reading.score(Gesture::LongPress);
        reading
    }

    /// The recogniser's score for a gesture.
    fn score(&self, g: Gesture) -> f32 {
        self.recognition
            .ranked
            .iter()
            .find(|(x, _)| *x == g)
            .map_or(0.0, |(_, s)| *s)
    }

    fn curve_open(&self) -> Vec<StrokePoint> {
        self.open
            .get_or_init(|| map_curve(self.stroke, false))
            .clone()
    }

    fn curve_closed(&self) -> Vec<StrokePoint> {
        self.closed
            .get_or_init(|| map_curve(self.stroke, true))
            .clone()
    }

    /// Deleting what the stroke crosses.
    fn delete(&self) -> Operator {
        Operator::Delete {
            outline: self.curve_open().iter().map(|p| [p.x, p.y]).collect(),
        }
    }

    /// The stroke's points on its side face, simplified on the screen (0.75 points).
    fn side_profile(&self) -> Vec<[f64; 2]> {
        let on_face = |p: &&PenPoint| p.hit.is_some_and(|h| Some(h.face) == self.on_side);
        let points: Vec<&PenPoint> = self.stroke.points.iter().filter(on_face).collect();
        let screen: Vec<[f64; 2]> = points.iter().map(|p| p.pos).collect();
        simplify(&screen, 0.75)
            .into_iter()
            .filter_map(|k| points[k].hit.map(|h| h.pos))
            .collect()
    }

    /// A tool that makes one kind of event: the stroke makes it, or nothing.
    fn with_tool(&self, context: &Context, out: &mut Candidates) {
        match context.tool {
            Tool::Layer => {
                if self.first_hit.is_some() {
                    out.add(
                        Operator::Layer {
                            pressure: self.pressure,
                        },
                        1.0,
                    );
                }
            }
            Tool::River => {
                let path = self.curve_open();
                if self.on_top && path.len() >= 2 && spread(&path) > 0.0 {
                    out.add(Operator::River { path }, 1.0);
                }
            }
            Tool::Area => {
                let contour = self.curve_closed();
                if self.on_top && contour.len() >= 3 {
                    out.add(
                        Operator::Area {
                            contour,
                            mode: context.area_mode,
                            pressure: self.pressure,
                        },
                        1.0,
                    );
                }
            }
            Tool::Sequence => {
                if matches!(self.recognition.gesture, Gesture::Tap | Gesture::LongPress) {
                    out.add(Operator::FinishSequence, 1.0);
                } else if self.on_top {
                    let closed = self.score(Gesture::Closed) > 0.5;
                    let curve = if closed {
                        self.curve_closed()
                    } else {
                        self.curve_open()
                    };
                    if curve.len() >= 2 {
                        out.add(Operator::SequenceKey { curve, closed }, 1.0);
                    }
                }
            }
            Tool::Navigate | Tool::Fault | Tool::Fold | Tool::Auto => {}
        }
    }

    /// On a side face: a curve is a fault's profile; a tap sets the sea level there.
    fn on_side_face(&self, face: Face, out: &mut Candidates) {
        if self.moving > 0.5 {
            let profile = self.side_profile();
            if profile.len() >= 2 {
                out.add(Operator::FaultProfile { face, profile }, 0.9 * self.moving);
            }
        } else if let Some(h) = self.first_hit.filter(|h| h.face.is_side()) {
            out.add(
                Operator::Sea { level_m: h.pos[1] },
                0.9 * self.score(Gesture::Tap).max(self.score(Gesture::LongPress)),
            );
            out.add(
                Operator::Layer {
                    pressure: self.pressure,
                },
                0.3,
            );
        }
    }

    /// On the top: a tap lays a layer, a long press selects, a curve is a fault's trace, a
    /// river, an area or (scribbled) a deletion.
    fn on_top_face(&self, context: &Context, fault_tool: bool, out: &mut Candidates) {
        let tap = self.score(Gesture::Tap);
        let long = self.score(Gesture::LongPress);
        let layer = Operator::Layer {
            pressure: self.pressure,
        };
        if tap > 0.0 && !fault_tool {
            out.add(layer.clone(), tap);
        }
        if long > 0.0
            && let Some(h) = self.first_hit
        {
            out.add(Operator::Select { at: h.pos }, long);
            if !fault_tool {
                out.add(layer, 0.5 * long);
            }
        }
        if self.moving > 0.0 {
            self.curve_on_top(context, fault_tool, out);
        }
    }

    fn curve_on_top(&self, context: &Context, fault_tool: bool, out: &mut Candidates) {
        let moving = self.moving;
        let open = self.score(Gesture::Open).max(self.score(Gesture::Straight));
        let closed = self.score(Gesture::Closed);
        let scribble = self.score(Gesture::Scribble);
        // A curve on top right after a profile on a side face is the fault's trace; a river
        // stays the runner-up.
        let mut river_weight = 1.0;
        if let Some((face, profile)) = &context.fault_profile {
            let trace = self.curve_open();
            if trace.len() >= 2 {
                out.add(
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
        if fault_tool {
            return;
        }
        let path = self.curve_open();
        if path.len() >= 2 && spread(&path) > 0.0 {
            out.add(
                Operator::River { path },
                river_weight * open.max(0.2 * closed) * moving,
            );
        }
        let contour = self.curve_closed();
        if contour.len() >= 3 && spread(&contour) > 0.0 {
            out.add(
                Operator::Area {
                    contour: contour.clone(),
                    mode: context.area_mode,
                    pressure: self.pressure,
                },
                closed.max(0.15 * open) * moving,
            );
            out.add(
                Operator::Area {
                    contour,
                    mode: context.area_mode.other(),
                    pressure: self.pressure,
                },
                0.6 * closed * moving,
            );
        }
        if scribble > 0.0 {
            out.add(self.delete(), scribble);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stroke whose screen points are also its map points (a map view at one metre per point).
    fn stroke_on(face: Face, points: &[[f64; 2]], pressure: Option<f32>) -> PenStroke {
        PenStroke::drawn(points, 8.0, Some(face), pressure)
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
