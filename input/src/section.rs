//! Inference in the section view (Paper A): what a stroke drawn on a vertical section means.
//!
//! A stroke's screen points become section points `[s, z]` through the view's mapping
//! ([`SectionFrame::to_section`]). Then:
//! - a tap sets the sea level at its height (a layer is the runner-up), as on a side face of
//!   the block; a long press selects the boundary under it;
//! - with the fold tool, a curve is a fold;
//! - a short, nearly straight stroke right after a fault curve is the fault's force arrow;
//! - a steep curve (more than 45 degrees on the screen) that crosses a boundary shown on the
//!   section is a fault curve, waiting for its arrow;
//! - any other curve is a horizon (a layer boundary): the more of the section it spans the
//!   surer, with the erosion surface, the surface both ways and a fold as the runners-up.

use geosketch_core::event::HorizonRule;
use geosketch_core::geometry::chaikin;
use geosketch_core::section::Section;

use crate::operator::{Candidate, Context, Inference, Operator, Tool};
use crate::recognize::{Gesture, RecognizerSettings, recognize};
use crate::stroke::{PenStroke, simplify};

/// A curve steeper than this on the screen (|dz/ds| times the exaggeration) is a fault curve.
const STEEP: f64 = 1.0;
/// A horizon drawn over this fraction of the section's length is taken for one with
/// confidence.
const SPANS: f64 = 0.6;
/// A force arrow is shorter than this fraction of the section's length on the screen.
const ARROW_FRACTION: f64 = 0.3;

/// What the inference knows of the section the stroke is drawn on.
pub struct SectionFrame<'a> {
    /// The section.
    pub section: Section,
    /// The box height, metres.
    pub height_m: f64,
    /// The vertical exaggeration of the view.
    pub exaggeration: f64,
    /// A screen point (points) to `[s, z]`.
    pub to_section: &'a dyn Fn([f64; 2]) -> [f64; 2],
    /// The layer boundaries shown on the section, each `[s, z]` points with increasing `s`.
    pub boundaries: &'a [Vec<[f64; 2]>],
}

impl SectionFrame<'_> {
    fn length_m(&self) -> f64 {
        self.section.length_m()
    }
}

/// A stroke's points on the section: simplified on the screen (0.75 points), mapped to
/// `[s, z]`, in the order drawn.
pub fn section_points(stroke: &PenStroke, frame: &SectionFrame<'_>) -> Vec<[f64; 2]> {
    let screen: Vec<[f64; 2]> = stroke.points.iter().map(|p| p.pos).collect();
    simplify(&screen, 0.75)
        .into_iter()
        .map(|k| (frame.to_section)(screen[k]))
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .collect()
}

/// A curve as a function of `s` over `0..=length`: drawn either way, points that turn back
/// dropped, smoothed by two rounds of Chaikin corner cutting, `s` strictly increasing.
pub fn section_function(points: &[[f64; 2]], length_m: f64) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = points.to_vec();
    if let (Some(a), Some(b)) = (p.first(), p.last())
        && b[0] < a[0]
    {
        p.reverse();
    }
    let mut out: Vec<[f64; 2]> = Vec::with_capacity(p.len());
    for q in chaikin(&p, false, 2) {
        let q = [q[0].clamp(0.0, length_m), q[1]];
        if out.last().is_none_or(|last| q[0] > last[0] + 1e-6) {
            out.push(q);
        }
    }
    out
}

/// How many times the polyline `a` crosses the polyline `b` (both `[s, z]`).
fn crossings(a: &[[f64; 2]], b: &[[f64; 2]]) -> usize {
    let cross = |o: [f64; 2], p: [f64; 2], q: [f64; 2]| {
        (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0])
    };
    let mut n = 0;
    for u in a.windows(2) {
        for v in b.windows(2) {
            let d1 = cross(u[0], u[1], v[0]);
            let d2 = cross(u[0], u[1], v[1]);
            let d3 = cross(v[0], v[1], u[0]);
            let d4 = cross(v[0], v[1], u[1]);
            if (d1 > 0.0) != (d2 > 0.0) && (d3 > 0.0) != (d4 > 0.0) {
                n += 1;
            }
        }
    }
    n
}

/// The steepness of a stroke on the screen: its vertical extent over its horizontal one,
/// exaggerated as the view shows it.
fn steepness(points: &[[f64; 2]], exaggeration: f64) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points {
        lo = [lo[0].min(p[0]), lo[1].min(p[1])];
        hi = [hi[0].max(p[0]), hi[1].max(p[1])];
    }
    (hi[1] - lo[1]) * exaggeration / (hi[0] - lo[0]).max(1e-9)
}

/// Infers what a finished stroke drawn on a section means, best first.
pub fn infer_on_section(
    stroke: &PenStroke,
    frame: &SectionFrame<'_>,
    context: &Context,
    settings: &RecognizerSettings,
) -> Inference {
    let recognition = recognize(stroke, settings);
    let score = |g: Gesture| {
        recognition
            .ranked
            .iter()
            .find(|(x, _)| *x == g)
            .map_or(0.0, |(_, s)| *s)
    };
    let tap = score(Gesture::Tap);
    let long = score(Gesture::LongPress);
    let moving = 1.0 - tap - long;
    let mut out: Vec<Candidate> = Vec::new();
    let mut add = |operator: Operator, confidence: f32| {
        if confidence > 0.0 {
            out.push(Candidate {
                operator,
                confidence: confidence.clamp(0.0, 1.0),
            });
        }
    };
    let points = section_points(stroke, frame);
    let section = frame.section;
    if context.tool == Tool::Navigate || points.is_empty() {
        return Inference {
            recognition,
            candidates: Vec::new(),
        };
    }
    if moving <= 0.5 {
        let at = points[0];
        add(Operator::Select { at }, long);
        if context.tool != Tool::Fold {
            add(Operator::Sea { level_m: at[1] }, 0.9 * tap.max(0.5 * long));
            add(Operator::Layer { pressure: None }, 0.3 * tap);
        }
    } else {
        let length = frame.length_m();
        let curve = section_function(&points, length);
        let spread = |p: &[[f64; 2]]| {
            let (a, b) = (p.first().copied(), p.last().copied());
            a.zip(b).map_or(0.0, |(a, b)| (b[0] - a[0]).abs())
        };
        let span = spread(&curve) / length.max(1e-9);
        let (first, last) = (points[0], points[points.len() - 1]);
        let chord = ((last[0] - first[0]).powi(2)
            + ((last[1] - first[1]) * frame.exaggeration).powi(2))
        .sqrt();
        let straight = score(Gesture::Straight).max(0.5 * score(Gesture::Open));
        let steep = steepness(&points, frame.exaggeration) > STEEP;
        let crosses = frame.boundaries.iter().any(|b| crossings(&points, b) > 0);
        match (&context.section_fault, context.tool) {
            (_, Tool::Fold) => {
                if curve.len() >= 2 {
                    add(Operator::Fold { section, curve }, 1.0);
                }
            }
            (Some(fault), _) if chord < ARROW_FRACTION * length => {
                add(
                    Operator::SectionFault {
                        section,
                        curve: fault.clone(),
                        arrow: [first, last],
                    },
                    0.95 * straight.max(0.5) * moving,
                );
            }
            _ if steep => {
                // A fault curve keeps the order it was drawn in (it may turn back under the
                // surface); it waits for its arrow.
                add(
                    Operator::SectionFaultCurve {
                        section,
                        curve: points.clone(),
                    },
                    if crosses { 0.9 } else { 0.6 } * moving,
                );
                if curve.len() >= 2 {
                    add(
                        Operator::Horizon {
                            section,
                            curve,
                            rule: HorizonRule::Deposit,
                        },
                        0.3 * moving,
                    );
                }
            }
            _ => {
                if curve.len() >= 2 {
                    let sure = if span >= SPANS {
                        0.9
                    } else {
                        0.5 + 0.4 * span as f32
                    };
                    for (rule, weight) in [
                        (HorizonRule::Deposit, 1.0),
                        (HorizonRule::Erode, 0.55),
                        (HorizonRule::Both, 0.45),
                    ] {
                        add(
                            Operator::Horizon {
                                section,
                                curve: curve.clone(),
                                rule,
                            },
                            sure * weight * moving,
                        );
                    }
                    add(Operator::Fold { section, curve }, 0.4 * moving);
                }
            }
        }
    }
    out.sort_by(|a, b| b.confidence.total_cmp(&a.confidence));
    Inference {
        recognition,
        candidates: out,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sample::PointerKind;
    use crate::stroke::PenPoint;

    const SECTION: Section = Section {
        from: [0.0, 0.0],
        to: [1000.0, 0.0],
    };

    /// A 1000 x 300 m section shown 1000 x 300 points, z up.
    fn to_section(p: [f64; 2]) -> [f64; 2] {
        [p[0], 300.0 - p[1]]
    }

    fn stroke(screen: &[[f64; 2]], ms_per_point: f64) -> PenStroke {
        PenStroke {
            pointer: 1,
            kind: PointerKind::Pen,
            points: screen
                .iter()
                .enumerate()
                .map(|(k, &pos)| PenPoint {
                    pos,
                    hit: None,
                    pressure: Some(0.5),
                    t_ms: k as f64 * ms_per_point,
                })
                .collect(),
            measured_pressure: true,
            lifted_at: None,
        }
    }

    fn infer(screen: &[[f64; 2]], context: &Context, boundaries: &[Vec<[f64; 2]>]) -> Inference {
        let frame = SectionFrame {
            section: SECTION,
            height_m: 300.0,
            exaggeration: 1.0,
            to_section: &to_section,
            boundaries,
        };
        infer_on_section(
            &stroke(screen, 8.0),
            &frame,
            context,
            &RecognizerSettings::default(),
        )
    }

    fn wavy(from: f64, to: f64, y: f64) -> Vec<[f64; 2]> {
        (0..=60)
            .map(|k| {
                let x = from + (to - from) * f64::from(k) / 60.0;
                [x, y + 15.0 * (x / 120.0).sin()]
            })
            .collect()
    }

    #[test]
    fn a_curve_across_the_section_is_a_horizon_drawn_either_way() {
        for screen in [wavy(20.0, 980.0, 200.0), wavy(980.0, 20.0, 200.0)] {
            let inference = infer(&screen, &Context::default(), &[]);
            let Some(Operator::Horizon { curve, rule, .. }) = inference.best() else {
                panic!("{:?}", inference.candidates);
            };
            assert_eq!(*rule, HorizonRule::Deposit);
            assert!(curve.windows(2).all(|w| w[1][0] > w[0][0]));
            assert!(curve[0][0] < 60.0 && curve[curve.len() - 1][0] > 940.0);
            // z is up: the screen's y = 200 is 100 m above the floor.
            assert!(
                curve.iter().all(|p| (p[1] - 100.0).abs() < 20.0),
                "{curve:?}"
            );
            // The erosion surface and a fold are one tap away.
            let names: Vec<&str> = inference
                .candidates
                .iter()
                .map(|c| c.operator.name())
                .collect();
            assert!(
                names.contains(&"erosion surface") && names.contains(&"fold"),
                "{names:?}"
            );
        }
    }

    #[test]
    fn a_steep_curve_over_boundaries_then_an_arrow_is_a_fault() {
        let boundary: Vec<[f64; 2]> = vec![[0.0, 100.0], [1000.0, 100.0]];
        let steep: Vec<[f64; 2]> = (0..=40)
            .map(|k| [500.0 + f64::from(k), 40.0 + f64::from(k) * 6.0])
            .collect();
        let inference = infer(&steep, &Context::default(), &[boundary]);
        let Some(Operator::SectionFaultCurve { curve, .. }) = inference.best().cloned() else {
            panic!("{:?}", inference.candidates);
        };
        let context = Context {
            section_fault: Some(curve.clone()),
            ..Context::default()
        };
        let arrow: Vec<[f64; 2]> = (0..=20)
            .map(|k| [600.0 - f64::from(k) * 3.0, 150.0])
            .collect();
        let inference = infer(&arrow, &context, &[]);
        assert!(
            matches!(inference.best(), Some(Operator::SectionFault { curve: c, arrow: [a, b], .. })
                if *c == curve && a[0] > b[0]),
            "{:?}",
            inference.candidates
        );
    }

    #[test]
    fn the_fold_tool_makes_folds_and_a_tap_sets_the_sea() {
        let fold = Context {
            tool: Tool::Fold,
            ..Context::default()
        };
        assert!(matches!(
            infer(&wavy(100.0, 400.0, 150.0), &fold, &[]).best(),
            Some(Operator::Fold { .. })
        ));
        let tap = infer(&[[300.0, 180.0]], &Context::default(), &[]);
        assert_eq!(tap.best(), Some(&Operator::Sea { level_m: 120.0 }));
    }

    #[test]
    fn garbage_strokes_give_no_panic() {
        let nan = infer(
            &[[f64::NAN, 1.0], [2.0, f64::INFINITY]],
            &Context::default(),
            &[],
        );
        assert!(nan.candidates.iter().all(|c| c.confidence.is_finite()));
        assert!(infer(&[], &Context::default(), &[]).candidates.is_empty());
    }
}
