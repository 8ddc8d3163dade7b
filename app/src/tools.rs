//! The sketching tools: pen samples in, scene edits out. One state machine serves the app's
//! window and `geosketch replay`, so a recording replays exactly what a user did.
//!
//! Samples go through the input crate's [`Router`]; each finished stroke's inferred
//! [`Operator`] becomes an event of the scene, with the tool's parameters (width, depth,
//! height, steps, materials) and the stroke's pressure applied by the scene's rule
//! `0.25 + 1.5 p`.

use geosketch_core::event::{
    Area, AreaParams, EventKind, Layer, River, RiverParams, Sea, Sequence, SequenceTemplate,
};
use geosketch_core::stroke::{Stroke as CoreStroke, StrokePoint};
use geosketch_core::{EventUid, Lithology, MaterialId, Scene};
use geosketch_input::{
    AreaMode, Context, Inference, MapPoint, Operator, RecognizerSettings, Router, RouterEvent,
    RouterSettings, Sample, StrokeSettings, Surface, Tool, infer,
};

/// The parameters new events get (the app's parameter strip).
#[derive(Clone, Debug, PartialEq)]
pub struct ToolParams {
    /// A constant layer's thickness at neutral pressure, metres.
    pub layer_thickness_m: f64,
    /// A river's full width, metres.
    pub river_width_m: f64,
    /// A river's depth at neutral pressure, metres.
    pub river_depth_m: f64,
    /// An area's height (deposit) or depth (erode) at neutral pressure, metres.
    pub area_height_m: f64,
    /// Steps between consecutive keys of a sequence.
    pub sequence_steps: u32,
    /// What deposits are made of; `None` cycles through the scene's sediments so that
    /// consecutive layers differ.
    pub material: Option<MaterialId>,
    /// What fills a river or an eroded area, if anything.
    pub fill: Option<MaterialId>,
}

impl Default for ToolParams {
    fn default() -> Self {
        Self {
            layer_thickness_m: 30.0,
            river_width_m: 60.0,
            river_depth_m: 15.0,
            area_height_m: 40.0,
            sequence_steps: 3,
            material: None,
            fill: None,
        }
    }
}

/// What a finished stroke did.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// What the stroke was taken for, with the runners-up.
    pub inference: Inference,
    /// The operator applied (the best candidate), if any.
    pub applied: Option<Operator>,
    /// The event it added, if any.
    pub added: Option<EventUid>,
    /// The event it deleted, if any.
    pub deleted: Option<EventUid>,
}

/// Everything the tools report to the app.
#[derive(Clone, Debug, PartialEq)]
pub enum ToolEvent {
    /// A stroke ended and was acted on.
    Stroke(Box<Outcome>),
    /// Navigation for the camera (and the undo gestures): passed through from the router.
    Navigation(RouterEvent),
}

/// The sketching state machine.
#[derive(Debug)]
pub struct Sketcher {
    router: Router,
    /// Tool, area mode and a waiting fault profile.
    pub context: Context,
    /// Recogniser thresholds.
    pub recognizer: RecognizerSettings,
    /// Parameters of new events.
    pub params: ToolParams,
    keys: Vec<(CoreStroke, bool)>,
    events: Vec<RouterEvent>,
}

fn pressure_point(p: &MapPoint) -> StrokePoint {
    StrokePoint {
        x: p.x,
        y: p.y,
        pressure: p.pressure.map(f64::from),
    }
}

fn core_stroke(points: &[MapPoint]) -> CoreStroke {
    CoreStroke::new(points.iter().map(pressure_point).collect())
}

impl Sketcher {
    /// A sketcher with the auto tool.
    pub fn new() -> Self {
        Self {
            router: Router::new(RouterSettings::default(), StrokeSettings::default()),
            context: Context::default(),
            recognizer: RecognizerSettings::default(),
            params: ToolParams::default(),
            keys: Vec::new(),
            events: Vec::new(),
        }
    }

    /// Chooses the tool.
    pub fn set_tool(&mut self, tool: Tool) {
        self.context.tool = tool;
        let mut settings = *self.router.settings();
        settings.mouse_navigates = tool == Tool::Navigate;
        self.router.set_settings(settings);
        if tool != Tool::Sequence {
            self.keys.clear();
        }
    }

    /// Chooses whether areas deposit or erode.
    pub fn set_area_mode(&mut self, mode: AreaMode) {
        self.context.area_mode = mode;
    }

    /// The router (for the live stroke and its settings).
    pub fn router(&self) -> &Router {
        &self.router
    }

    /// Key curves of the sequence being drawn.
    pub fn sequence_keys(&self) -> usize {
        self.keys.len()
    }

    /// Handles one sample: strokes become events of `scene`.
    pub fn handle(
        &mut self,
        sample: &Sample,
        surface: Option<&dyn Surface>,
        scene: &mut Scene,
    ) -> Vec<ToolEvent> {
        let mut events = std::mem::take(&mut self.events);
        events.clear();
        self.router.handle(sample, surface, &mut events);
        let mut out = Vec::new();
        for event in events.drain(..) {
            match event {
                RouterEvent::StrokeFinished(stroke) => {
                    let inference = infer(&stroke, &self.context, &self.recognizer);
                    let outcome = self.apply(inference, scene);
                    out.push(ToolEvent::Stroke(Box::new(outcome)));
                }
                RouterEvent::StrokeStarted { .. }
                | RouterEvent::StrokeMoved { .. }
                | RouterEvent::StrokeCancelled { .. } => {}
                other => out.push(ToolEvent::Navigation(other)),
            }
        }
        self.events = events;
        out
    }

    /// Applies an inference's best operator to the scene.
    pub fn apply(&mut self, inference: Inference, scene: &mut Scene) -> Outcome {
        let mut outcome = Outcome {
            applied: inference.best().cloned(),
            inference,
            added: None,
            deleted: None,
        };
        let Some(operator) = outcome.applied.clone() else {
            return outcome;
        };
        match self.operate(&operator, scene) {
            Applied::Added(uid) => outcome.added = Some(uid),
            Applied::Deleted(uid) => outcome.deleted = Some(uid),
            Applied::Nothing => {}
        }
        outcome
    }

    /// Applies an operator (a runner-up the user picked, say) to the scene.
    pub fn operate(&mut self, operator: &Operator, scene: &mut Scene) -> Applied {
        let p = &self.params;
        let scale =
            |pressure: Option<f32>| geosketch_core::event::pressure_scale(pressure.map(f64::from));
        let kind = match operator {
            Operator::Layer { pressure } => Some(EventKind::Layer(Layer {
                thickness_m: p.layer_thickness_m * scale(*pressure),
                material: self.deposit_material(scene),
            })),
            Operator::River { path } => Some(EventKind::River(River {
                paths: vec![core_stroke(path)],
                params: RiverParams {
                    width_m: p.river_width_m,
                    depth_m: p.river_depth_m,
                    fill: p.fill,
                },
            })),
            Operator::Area {
                contour,
                mode,
                pressure,
            } => Some(EventKind::Area(Area {
                contour: core_stroke(contour),
                params: self.area_params(*mode, scale(*pressure), scene),
            })),
            Operator::SequenceKey { curve, closed } => {
                self.keys.push((core_stroke(curve), *closed));
                None
            }
            Operator::FinishSequence => {
                let keys = std::mem::take(&mut self.keys);
                if keys.len() < 2 {
                    None
                } else {
                    let closed = keys[0].1;
                    let template = if closed {
                        SequenceTemplate::Area(self.area_params(self.context.area_mode, 1.0, scene))
                    } else {
                        SequenceTemplate::River(RiverParams {
                            width_m: p.river_width_m,
                            depth_m: p.river_depth_m,
                            fill: p.fill.or(Some(self.deposit_material(scene))),
                        })
                    };
                    Some(EventKind::Sequence(Sequence {
                        keys: keys.into_iter().map(|(k, _)| k).collect(),
                        steps: p.sequence_steps,
                        template,
                        ramp: Vec::new(),
                    }))
                }
            }
            Operator::FaultProfile { face, profile } => {
                self.context.fault_profile = Some((*face, profile.clone()));
                None
            }
            Operator::Fault { .. } => {
                // The fault event arrives with faults; the profile is used up.
                self.context.fault_profile = None;
                None
            }
            Operator::Sea { level_m } => Some(EventKind::Sea(Sea { level_m: *level_m })),
            Operator::Delete { outline } => {
                return match target(scene, outline) {
                    Some(index) => {
                        let uid = scene.events[index].uid;
                        scene.events.remove(index);
                        Applied::Deleted(uid)
                    }
                    None => Applied::Nothing,
                };
            }
            Operator::Select { .. } => None,
        };
        match kind {
            Some(kind) => {
                let mut candidate = scene.clone();
                let uid = candidate.push(None, kind);
                // A degenerate stroke (everything on one spot) makes an invalid event: keep
                // the scene as it was.
                if candidate.validate().is_ok() {
                    *scene = candidate;
                    Applied::Added(uid)
                } else {
                    Applied::Nothing
                }
            }
            None => Applied::Nothing,
        }
    }

    fn area_params(&self, mode: AreaMode, scale: f64, scene: &Scene) -> AreaParams {
        let h = self.params.area_height_m * scale;
        match mode {
            AreaMode::Deposit => AreaParams {
                height_m: h,
                material: Some(self.deposit_material(scene)),
                fill: None,
            },
            AreaMode::Erode => AreaParams {
                height_m: -h,
                material: None,
                fill: self.params.fill,
            },
        }
    }

    /// The material of a new deposit: the chosen one, or the next sediment after the one the
    /// youngest deposit used, so that consecutive layers differ.
    fn deposit_material(&self, scene: &Scene) -> MaterialId {
        if let Some(m) = self.params.material {
            return m;
        }
        let sediments: Vec<MaterialId> = scene
            .materials
            .iter()
            .enumerate()
            .filter(|(_, m)| m.lithology != Lithology::Water)
            .map(|(i, _)| MaterialId(i as u32))
            .collect();
        let last = scene.events.iter().rev().find_map(|e| match &e.kind {
            EventKind::Layer(l) => Some(l.material),
            EventKind::Area(a) => a.params.material,
            _ => None,
        });
        match (last, sediments.is_empty()) {
            (_, true) => MaterialId(0),
            (None, false) => sediments[0],
            (Some(m), false) => {
                let k = sediments.iter().position(|&s| s == m).map_or(0, |k| k + 1);
                sediments[k % sediments.len()]
            }
        }
    }
}

impl Default for Sketcher {
    fn default() -> Self {
        Self::new()
    }
}

/// What applying an operator did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Applied {
    /// Added the event.
    Added(EventUid),
    /// Deleted the event.
    Deleted(EventUid),
    /// Changed nothing in the scene.
    Nothing,
}

/// The event a scribble deletes: the youngest whose strokes pass through the scribble's
/// bounding box (a river's channel counts its half width; an area also counts when the
/// scribble lies inside it; constant layers and the sea have no stroke to hit).
fn target(scene: &Scene, outline: &[[f64; 2]]) -> Option<usize> {
    use geosketch_core::stroke::{Rect, rect_segment_min_distance};
    let rect = outline.iter().fold(Rect::EMPTY, |r, p| r.including(*p));
    if rect.is_empty() {
        return None;
    }
    let near = |s: &CoreStroke, closed: bool, margin: f64| {
        s.segments(closed)
            .any(|(a, b)| rect_segment_min_distance(&rect, a.pos(), b.pos()) <= margin)
    };
    let centre = [
        (rect.min[0] + rect.max[0]) / 2.0,
        (rect.min[1] + rect.max[1]) / 2.0,
    ];
    scene.events.iter().rposition(|e| match &e.kind {
        EventKind::River(r) => r
            .paths
            .iter()
            .any(|p| near(p, false, r.params.width_m / 2.0)),
        EventKind::Area(a) => near(&a.contour, true, 0.0) || a.contour.contains(centre),
        EventKind::Sequence(s) => s.keys.iter().any(|k| near(k, false, 0.0)),
        _ => false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use geosketch_input::{MapView, Phase, PointerKind};

    fn scene() -> Scene {
        crate::replay::default_scene()
    }

    fn pen(points: &[[f64; 2]], t0: f64) -> Vec<Sample> {
        let n = points.len();
        points
            .iter()
            .enumerate()
            .map(|(k, &pos)| Sample {
                pos,
                hit: None,
                pressure: Some(0.5),
                tilt: None,
                t_ms: t0 + k as f64 * 8.0,
                pointer: 1,
                kind: PointerKind::Pen,
                phase: if k == 0 {
                    Phase::Down
                } else if k + 1 == n {
                    Phase::Up
                } else {
                    Phase::Move
                },
            })
            .collect()
    }

    fn run(sketcher: &mut Sketcher, scene: &mut Scene, samples: &[Sample]) -> Vec<ToolEvent> {
        let view = MapView {
            viewport_pt: [1000.0, 1000.0],
            box_m: [1000.0, 1000.0],
        };
        samples
            .iter()
            .flat_map(|s| sketcher.handle(s, Some(&view), scene))
            .collect()
    }

    #[test]
    fn taps_add_layers_of_alternating_materials() {
        let mut s = scene();
        let mut k = Sketcher::new();
        run(&mut k, &mut s, &pen(&[[500.0, 500.0], [501.0, 500.0]], 0.0));
        run(
            &mut k,
            &mut s,
            &pen(&[[500.0, 500.0], [501.0, 500.0]], 1000.0),
        );
        let materials: Vec<MaterialId> = s
            .events
            .iter()
            .map(|e| match &e.kind {
                EventKind::Layer(l) => l.material,
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(materials.len(), 2);
        assert_ne!(materials[0], materials[1]);
    }

    #[test]
    fn a_river_then_a_scribble_deletes_it() {
        let mut s = scene();
        let mut k = Sketcher::new();
        let river: Vec<[f64; 2]> = (0..80)
            .map(|i| {
                [
                    100.0 + f64::from(i) * 10.0,
                    500.0 + 40.0 * (f64::from(i) / 10.0).sin(),
                ]
            })
            .collect();
        run(&mut k, &mut s, &pen(&river, 0.0));
        assert!(matches!(s.events[0].kind, EventKind::River(_)));
        let scribble: Vec<[f64; 2]> = (0..14)
            .map(|i| [420.0 + 80.0 * f64::from(i % 2), 480.0 + f64::from(i) * 3.0])
            .collect();
        let out = run(&mut k, &mut s, &pen(&scribble, 5000.0));
        assert!(s.events.is_empty(), "{out:?}");
    }

    #[test]
    fn a_sequence_needs_two_keys_and_a_tap() {
        let mut s = scene();
        let mut k = Sketcher::new();
        k.set_tool(Tool::Sequence);
        let key = |y: f64| -> Vec<[f64; 2]> {
            (0..60)
                .map(|i| {
                    [
                        100.0 + f64::from(i) * 13.0,
                        y + 20.0 * (f64::from(i) / 8.0).sin(),
                    ]
                })
                .collect()
        };
        run(&mut k, &mut s, &pen(&key(300.0), 0.0));
        run(&mut k, &mut s, &pen(&key(600.0), 2000.0));
        assert_eq!(k.sequence_keys(), 2);
        assert!(s.events.is_empty());
        run(&mut k, &mut s, &pen(&[[50.0, 50.0], [50.5, 50.0]], 4000.0));
        assert!(
            matches!(&s.events[0].kind, EventKind::Sequence(q) if q.keys.len() == 2 && q.step_count() == 5)
        );
    }
}
