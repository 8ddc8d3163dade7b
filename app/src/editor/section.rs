//! Sketching on a section (Paper A): the layer boundaries the section shows, and what the
//! section view's operators make of a stroke — a horizon, a fold that gives a boundary the
//! stroke's shape, a fault from its curve and force arrow, a selection, an over-sketched
//! horizon. Headless like the rest of the editor, so that `geosketch replay` does the same.

use geosketch_core::event::{Fold, Horizon};
use geosketch_core::section::{Section, SectionCurve};
use geosketch_core::stroke::StrokePoint;
use geosketch_core::{EventKind, EventUid, Model, Scene};

use crate::editor::tools::{Outcome, Sketcher};
use crate::section::SectionView;
use geosketch_input::{PenStroke, SectionFrame};

/// Samples along a section for its boundaries.
const BOUNDARY_SAMPLES: usize = 256;

/// How far a fold's displacement takes to fade to zero beyond each end of its stroke, as a
/// fraction of the stroke's length (at most [`FOLD_FADE_MAX_M`]).
const FOLD_FADE: f64 = 0.15;
const FOLD_FADE_MAX_M: f64 = 80.0;

/// The top of one layer along a section: a boundary the user sees and may select or fold.
#[derive(Clone, Debug, PartialEq)]
pub struct Boundary {
    /// The event whose layer it tops.
    pub uid: EventUid,
    /// `[s, z]` points, `s` increasing (one unbroken run: a layer that pinches out and comes
    /// back makes two boundaries).
    pub points: Vec<[f64; 2]>,
}

impl Boundary {
    /// The boundary's elevation at `s`, if it exists there.
    pub fn z_at(&self, s: f64) -> Option<f64> {
        let p = &self.points;
        let (first, last) = (p.first()?, p.last()?);
        if s < first[0] || s > last[0] {
            return None;
        }
        let k = p.partition_point(|q| q[0] < s).clamp(1, p.len().max(2) - 1);
        if p.len() == 1 {
            return Some(first[1]);
        }
        let (a, b) = (p[k - 1], p[k]);
        let t = if b[0] > a[0] {
            (s - a[0]) / (b[0] - a[0])
        } else {
            0.0
        };
        Some(a[1] + (b[1] - a[1]) * t)
    }
}

/// The boundaries a section shows of an evaluated model: the top of every interval along the
/// section, sampled at `BOUNDARY_SAMPLES` points, water left out.
pub fn boundaries(model: &Model, section: &Section) -> Vec<Boundary> {
    let [lx, ly, _] = model.grid().size_m;
    let len = section.length_m();
    let mut open: Vec<(u32, u16, Boundary, usize)> = Vec::new();
    let mut done = Vec::new();
    for k in 0..=BOUNDARY_SAMPLES {
        let s = len * k as f64 / BOUNDARY_SAMPLES as f64;
        let p = section.point(s);
        let column = model
            .column_at(
                p[0].clamp(0.0, lx * (1.0 - 1e-9)),
                p[1].clamp(0.0, ly * (1.0 - 1e-9)),
            )
            .unwrap_or(&[]);
        let mut seen = Vec::new();
        for iv in column.iter().filter(|iv| !iv.is_water()) {
            let key = (iv.event, iv.step);
            seen.push(key);
            let z = f64::from(iv.top);
            match open.iter_mut().find(|o| (o.0, o.1) == key && o.3 + 1 == k) {
                Some(o) => {
                    o.2.points.push([s, z]);
                    o.3 = k;
                }
                None => open.push((
                    iv.event,
                    iv.step,
                    Boundary {
                        uid: EventUid(iv.event),
                        points: vec![[s, z]],
                    },
                    k,
                )),
            }
        }
        // Runs that stopped here are finished.
        let (keep, stop): (Vec<_>, Vec<_>) = open
            .into_iter()
            .partition(|o| seen.contains(&(o.0, o.1)) && o.3 == k);
        done.extend(stop.into_iter().map(|o| o.2));
        open = keep;
    }
    done.extend(open.into_iter().map(|o| o.2));
    done.retain(|b| b.points.len() >= 2);
    done
}

/// Acts on a stroke drawn in the section view `view` of a viewport `viewport` points wide and
/// high: the tools get the section and the boundaries `model` shows on it, then the stroke
/// is inferred and applied to `scene` (the app's path and `geosketch replay`'s).
pub fn finish_stroke(
    sketcher: &mut Sketcher,
    view: &SectionView,
    viewport: [f64; 2],
    model: &Model,
    stroke: &PenStroke,
    scene: &mut Scene,
) -> Outcome {
    sketcher.section = Some(view.section);
    sketcher.boundaries = boundaries(model, &view.section);
    let height = scene.grid.size_m[2];
    let to_section = |p: [f64; 2]| view.to_section(p, viewport, height);
    let lines: Vec<Vec<[f64; 2]>> = sketcher
        .boundaries
        .iter()
        .map(|b| b.points.clone())
        .collect();
    let frame = SectionFrame {
        section: view.section,
        height_m: height,
        exaggeration: view.exaggeration,
        to_section: &to_section,
        boundaries: &lines,
    };
    sketcher.finish_on_section(stroke, &frame, scene)
}

/// The section view a recording's header names (`"view": "section"`), if it names one.
pub fn recorded_view(header: &geosketch_input::Header) -> Option<SectionView> {
    (header.view == "section")
        .then_some(header.section)
        .flatten()
        .map(|section| SectionView {
            section,
            exaggeration: header.exaggeration.unwrap_or(1.0),
        })
}

/// The event whose layer holds the section point `[s, z]`: the lowest boundary at or above
/// it there tops that layer.
pub fn event_under(boundaries: &[Boundary], at: [f64; 2]) -> Option<EventUid> {
    boundaries
        .iter()
        .filter_map(|b| Some((b.z_at(at[0])?, b.uid)))
        .filter(|(z, _)| *z >= at[1])
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, uid)| uid)
}

/// A horizon event from a curve drawn on a section.
pub fn horizon(
    section: Section,
    curve: &[[f64; 2]],
    rule: geosketch_core::event::HorizonRule,
    material: Option<geosketch_core::MaterialId>,
) -> EventKind {
    use geosketch_core::event::HorizonRule;
    EventKind::Horizon(Horizon {
        sections: vec![SectionCurve {
            section,
            curve: curve.to_vec(),
        }],
        rule,
        material: match rule {
            HorizonRule::Erode => None,
            _ => material,
        },
    })
}

/// The fold that gives `boundary` the shape of `curve` inside the curve's length: the
/// displacement is the curve minus the boundary there, fading linearly to zero over a short
/// distance beyond each end so that nothing tears. `None` when the boundary does not reach
/// under the curve.
pub fn fold_onto(section: Section, curve: &[[f64; 2]], boundary: &Boundary) -> Option<EventKind> {
    let (first, last) = (curve.first()?, curve.last()?);
    let len = section.length_m();
    let fade = ((last[0] - first[0]) * FOLD_FADE).min(FOLD_FADE_MAX_M);
    let mut dz: Vec<[f64; 2]> = curve
        .iter()
        .filter_map(|p| Some([p[0], p[1] - boundary.z_at(p[0])?]))
        .collect();
    if dz.len() < 2 {
        return None;
    }
    if first[0] - fade > 0.0 {
        dz.insert(0, [first[0] - fade, 0.0]);
    }
    if last[0] + fade < len {
        dz.push([last[0] + fade, 0.0]);
    }
    Some(EventKind::Fold(Fold {
        sections: vec![SectionCurve { section, curve: dz }],
    }))
}

/// The boundary a fold stroke is drawn over: the selected event's (the nearest of its runs),
/// else the one nearest to the stroke's first point.
pub fn fold_reference<'a>(
    boundaries: &'a [Boundary],
    curve: &[[f64; 2]],
    selected: Option<EventUid>,
) -> Option<&'a Boundary> {
    let start = *curve.first()?;
    let distance = |b: &Boundary| {
        b.z_at(start[0])
            .map_or(f64::INFINITY, |z| (z - start[1]).abs())
    };
    let nearest = |it: &mut dyn Iterator<Item = &'a Boundary>| {
        it.filter(|b| distance(b).is_finite())
            .min_by(|a, b| distance(a).total_cmp(&distance(b)))
    };
    selected
        .and_then(|uid| nearest(&mut boundaries.iter().filter(|b| b.uid == uid)))
        .or_else(|| nearest(&mut boundaries.iter()))
}

/// The top of the sediment along a section: the highest boundary at `s`.
pub fn surface_at(boundaries: &[Boundary], s: f64) -> Option<f64> {
    boundaries
        .iter()
        .filter_map(|b| b.z_at(s))
        .max_by(f64::total_cmp)
}

/// Where a curve drawn on a section meets the surface (`surface(s)`, the top of the model):
/// the distance along the section of its first crossing, or of its highest point when it
/// crosses nowhere.
fn meets_surface(curve: &[[f64; 2]], surface: &dyn Fn(f64) -> Option<f64>) -> Option<f64> {
    let above = |p: &[f64; 2]| surface(p[0]).map(|z| p[1] - z);
    for w in curve.windows(2) {
        if let (Some(a), Some(b)) = (above(&w[0]), above(&w[1]))
            && (a >= 0.0) != (b >= 0.0)
        {
            let t = a / (a - b);
            return Some(w[0][0] + (w[1][0] - w[0][0]) * t);
        }
    }
    curve
        .iter()
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .max_by(|a, b| a[1].total_cmp(&b[1]))
        .map(|p| p[0])
}

/// The fault a curve drawn on a section and a force arrow make: its trace perpendicular to the
/// section where the curve meets the surface (`surface(s)`), across the box; its profile from
/// the curve; an arrow towards the fault pushes (a reverse fault), away from it pulls (a normal
/// fault), its length the slip. `None` when the sketch gives no fault.
pub fn section_fault(
    section: Section,
    curve: &[[f64; 2]],
    arrow: [[f64; 2]; 2],
    size_m: [f64; 3],
    taper: bool,
    surface: &dyn Fn(f64) -> Option<f64>,
) -> Option<geosketch_core::event::Fault> {
    let at = section.point(meets_surface(curve, surface)?);
    let n = SectionView::new(section).viewer_side();
    let across = SectionView::across(at, [at[0] + n[0], at[1] + n[1]], size_m)?.section;
    let trace = [
        StrokePoint::new(across.from[0], across.from[1]),
        StrokePoint::new(across.to[0], across.to[1]),
    ];
    // Where the fault is at the arrow's height: the curve point nearest to the arrow's start.
    let [a, b] = arrow;
    let fault_s = curve.iter().min_by(|p, q| {
        let d = |r: &&[f64; 2]| (r[0] - a[0]).hypot(r[1] - a[1]);
        d(p).total_cmp(&d(q))
    })?[0];
    let towards = (b[0] - fault_s).abs() < (a[0] - fault_s).abs();
    let slip = (b[0] - a[0]).hypot(b[1] - a[1]);
    if slip.is_nan() || slip <= 0.0 {
        return None;
    }
    let profile: Vec<([f64; 2], f64)> = curve.iter().map(|p| (section.point(p[0]), p[1])).collect();
    super::tools::fault_from_profile(&profile, &trace, if towards { -slip } else { slip }, taper)
}

/// Over-sketching on a section: a stroke whose ends lie on the selected horizon's curve on
/// this section replaces the part between them; over the selected fold, a stroke from a
/// boundary back to it changes the fold's displacement between its ends by how far the stroke
/// departs from the boundary (the boundary takes the stroke's shape there). Returns the
/// edited scene.
pub fn oversketch(
    scene: &Scene,
    selected: EventUid,
    section: &Section,
    new: &[[f64; 2]],
    boundaries: &[Boundary],
    margin_m: f64,
) -> Option<Scene> {
    let index = scene.events.iter().position(|e| e.uid == selected)?;
    let mut edited = scene.clone();
    let same = |s: &Section| {
        let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]) < 1e-3;
        close(s.from, section.from) && close(s.to, section.to)
    };
    let (curve, replacement) = match &mut edited.events[index].kind {
        EventKind::Horizon(h) => (
            h.sections.iter_mut().find(|c| same(&c.section))?,
            new.to_vec(),
        ),
        EventKind::Fold(f) => {
            let curve = f.sections.iter_mut().find(|c| same(&c.section))?;
            let reference = fold_reference(boundaries, new, None)?;
            let dz: Vec<[f64; 2]> = new
                .iter()
                .filter_map(|p| Some([p[0], curve.z_at(p[0]) + p[1] - reference.z_at(p[0])?]))
                .collect();
            (curve, dz)
        }
        _ => return None,
    };
    let mut line = geosketch_core::stroke::Stroke::from_xy(&curve.curve);
    let stroke: Vec<StrokePoint> = replacement
        .iter()
        .map(|p| StrokePoint::new(p[0], p[1]))
        .collect();
    if !super::tools::redraw(&mut line, &stroke, false, margin_m) {
        return None;
    }
    let mut points: Vec<[f64; 2]> = Vec::with_capacity(line.points.len());
    for p in &line.points {
        if points.last().is_none_or(|q: &[f64; 2]| p.x > q[0] + 1e-6) {
            points.push([p.x, p.y]);
        }
    }
    curve.curve = points;
    edited.validate().is_ok().then_some(edited)
}

#[cfg(test)]
mod tests {
    use super::*;
    use geosketch_core::json::scene_from_json;

    fn scene() -> Scene {
        scene_from_json(
            r##"{"geosketch": 1, "grid": {"columns": [50, 40], "size": [1000.0, 800.0, 300.0]},
            "materials": [{"name": "sand", "color": "#e6c35c"}, {"name": "shale", "color": "#6b7a80"}],
            "events": [{"kind": "layer", "thickness": 60.0, "material": "sand"},
                       {"kind": "horizon", "sections": [{"from": [0, 400], "to": [1000, 400],
                        "curve": [[0, 100], [1000, 200]]}], "rule": "deposit", "material": "shale"}]}"##,
        )
        .unwrap()
    }

    const SOUTH: Section = Section {
        from: [0.0, 0.0],
        to: [1000.0, 0.0],
    };

    #[test]
    fn the_section_shows_each_layers_top() {
        let scene = scene();
        let model = Model::new(scene.clone()).unwrap();
        let b = boundaries(&model, &SOUTH);
        assert_eq!(b.len(), 2, "{b:?}");
        let shale = b.iter().find(|b| b.uid == scene.events[1].uid).unwrap();
        let z = shale.z_at(500.0).unwrap();
        assert!((z - 150.0).abs() < 3.0, "{z}");
        assert_eq!(event_under(&b, [500.0, 30.0]), Some(scene.events[0].uid));
        assert_eq!(event_under(&b, [500.0, 120.0]), Some(scene.events[1].uid));
        assert_eq!(event_under(&b, [500.0, 250.0]), None);
    }

    /// A fold drawn over a boundary gives it the stroke's shape inside the stroke, and leaves
    /// it where it was beyond the fade.
    #[test]
    fn a_fold_gives_the_boundary_the_strokes_shape() {
        let mut scene = scene();
        let model = Model::new(scene.clone()).unwrap();
        let b = boundaries(&model, &SOUTH);
        let stroke: Vec<[f64; 2]> = (0..=20)
            .map(|k| {
                let s = 300.0 + 20.0 * f64::from(k);
                [
                    s,
                    100.0 + s / 10.0 + 40.0 * (std::f64::consts::PI * f64::from(k) / 20.0).sin(),
                ]
            })
            .collect();
        let reference = fold_reference(&b, &stroke, None).unwrap();
        assert_eq!(reference.uid, scene.events[1].uid);
        let fold = fold_onto(SOUTH, &stroke, reference).unwrap();
        scene.push(None, fold);
        let folded = Model::new(scene.clone()).unwrap();
        let after = boundaries(&folded, &SOUTH);
        let top = after.iter().find(|x| x.uid == scene.events[1].uid).unwrap();
        let want = 100.0 + 50.0 + 40.0;
        assert!(
            (top.z_at(500.0).unwrap() - want).abs() < 4.0,
            "{:?}",
            top.z_at(500.0)
        );
        assert!((top.z_at(100.0).unwrap() - 110.0).abs() < 3.0);
        assert!((top.z_at(900.0).unwrap() - 190.0).abs() < 3.0);
    }

    /// With a fold selected, a stroke over the folded boundary reshapes the fold there: the
    /// boundary then follows the new stroke.
    #[test]
    fn over_sketching_a_fold_reshapes_it() {
        let mut scene = scene();
        let model = Model::new(scene.clone()).unwrap();
        let up = |lift: f64| -> Vec<[f64; 2]> {
            (0..=20)
                .map(|k| {
                    let t = f64::from(k) / 20.0;
                    let s = 300.0 + 400.0 * t;
                    [
                        s,
                        100.0 + s / 10.0 + lift * (std::f64::consts::PI * t).sin(),
                    ]
                })
                .collect()
        };
        let b = boundaries(&model, &SOUTH);
        let fold = fold_onto(
            SOUTH,
            &up(30.0),
            fold_reference(&b, &up(30.0), None).unwrap(),
        );
        let uid = scene.push(None, fold.unwrap());
        let folded = Model::new(scene.clone()).unwrap();
        let b = boundaries(&folded, &SOUTH);
        let edited = oversketch(&scene, uid, &SOUTH, &up(60.0), &b, 10.0).unwrap();
        let after = Model::new(edited.clone()).unwrap();
        let top = boundaries(&after, &SOUTH)
            .into_iter()
            .find(|x| x.uid == scene.events[1].uid)
            .unwrap();
        let z = top.z_at(500.0).unwrap();
        assert!((z - (150.0 + 60.0)).abs() < 4.0, "{z}");
    }

    /// A pen stroke through section points, on the south face shown 1000 x 300 points.
    fn pen_on_section(points: &[[f64; 2]]) -> PenStroke {
        PenStroke {
            pointer: 1,
            kind: geosketch_input::PointerKind::Pen,
            points: points
                .iter()
                .enumerate()
                .map(|(k, p)| geosketch_input::PenPoint {
                    pos: [p[0], 300.0 - p[1]],
                    hit: None,
                    pressure: Some(0.5),
                    t_ms: 8.0 * k as f64,
                })
                .collect(),
            measured_pressure: true,
            lifted_at: None,
        }
    }

    /// With a layer selected, a curve from its boundary back to it in the auto tool is a
    /// fold; the same curve with nothing selected is a horizon.
    #[test]
    fn a_curve_over_the_selected_boundary_folds_it() {
        let scene = scene();
        let model = Model::new(scene.clone()).unwrap();
        let view = SectionView::new(SOUTH);
        let stroke: Vec<[f64; 2]> = (0..=30)
            .map(|k| {
                let t = f64::from(k) / 30.0;
                let s = 200.0 + 600.0 * t;
                [
                    s,
                    100.0 + s / 10.0 + 50.0 * (std::f64::consts::PI * t).sin(),
                ]
            })
            .collect();
        for (selected, expected) in [(None, "horizon"), (Some(scene.events[1].uid), "fold")] {
            let mut sketcher = Sketcher::new();
            sketcher.selected = selected;
            sketcher.pick_margin_m = 16.0;
            let mut edited = scene.clone();
            let outcome = finish_stroke(
                &mut sketcher,
                &view,
                [1000.0, 300.0],
                &model,
                &pen_on_section(&stroke),
                &mut edited,
            );
            assert_eq!(outcome.applied.as_ref().map(|o| o.name()), Some(expected));
            assert_eq!(edited.events.len(), 3);
        }
    }

    #[test]
    fn an_arrow_towards_the_fault_makes_it_reverse_and_its_trace_is_at_the_surface() {
        let curve = [[520.0, 20.0], [500.0, 150.0], [480.0, 280.0]];
        let size = [1000.0, 800.0, 300.0];
        let flat = |_: f64| Some(215.0);
        let fault = |arrow: [[f64; 2]; 2], surface: &dyn Fn(f64) -> Option<f64>| {
            section_fault(SOUTH, &curve, arrow, size, false, surface).unwrap()
        };
        let push = fault([[700.0, 150.0], [600.0, 150.0]], &flat);
        let pull = fault([[600.0, 150.0], [700.0, 150.0]], &flat);
        // The trace runs across the box, perpendicular to the section where the curve meets
        // the surface (215 m: half way between its second and third points).
        assert!(
            push.trace.points.iter().all(|p| (p.x - 490.0).abs() < 1e-6),
            "{:?}",
            push.trace
        );
        // Where it meets nothing, at the curve's highest point.
        let none = fault([[700.0, 150.0], [600.0, 150.0]], &|_| None);
        assert!(none.trace.points.iter().all(|p| (p.x - 480.0).abs() < 1e-6));
        let slip = |f: &geosketch_core::event::Fault| f.slip_m[0].hypot(f.slip_m[1]);
        assert!((slip(&push) - 100.0).abs() < 1e-6 && (slip(&pull) - 100.0).abs() < 1e-6);
        let dip = geosketch_core::fault::FaultSurface::new(&pull).dip_direction();
        let along = |f: &geosketch_core::event::Fault| f.slip_m[0] * dip[0] + f.slip_m[1] * dip[1];
        assert!(
            along(&pull) > 0.0 && along(&push) < 0.0,
            "normal down the dip, reverse up it"
        );
    }

    #[test]
    fn over_sketching_a_horizon_redraws_its_curve() {
        let scene = scene();
        let uid = scene.events[1].uid;
        let section = Section {
            from: [0.0, 400.0],
            to: [1000.0, 400.0],
        };
        let bump: Vec<[f64; 2]> = (0..=10)
            .map(|k| {
                let s = 400.0 + 20.0 * f64::from(k);
                [
                    s,
                    100.0 + s / 10.0 + if k == 0 || k == 10 { 0.0 } else { 50.0 },
                ]
            })
            .collect();
        let edited = oversketch(&scene, uid, &section, &bump, &[], 10.0).unwrap();
        let EventKind::Horizon(h) = &edited.events[1].kind else {
            panic!()
        };
        let c = &h.sections[0].curve;
        assert!(c.iter().any(|p| p[1] > 180.0) && c[0] == [0.0, 100.0]);
        assert!(
            oversketch(&scene, uid, &SOUTH, &bump, &[], 10.0).is_none(),
            "another section"
        );
    }
}
