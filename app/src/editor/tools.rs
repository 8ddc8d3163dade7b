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
use geosketch_core::section::Section;
use geosketch_core::stroke::{Stroke as CoreStroke, StrokePoint};
use geosketch_core::{EventUid, Lithology, MaterialId, Scene};
use geosketch_input::{
    AreaMode, Context, Inference, Operator, PenStroke, RecognizerSettings, Router, RouterEvent,
    RouterSettings, Sample, SectionFrame, StrokeSettings, Surface, Tool, infer, infer_on_section,
};

use super::section::{self, Boundary};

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
    /// Whether a new river without a chosen fill is left an open channel; otherwise it is
    /// filled with the channel's sand ([`Sketcher::channel_fill`]), so that a first river
    /// reads as a river at a glance.
    pub river_open: bool,
    /// A new fault's slip, metres: positive down the dip (normal), negative up it (reverse).
    pub fault_slip_m: f64,
    /// Whether a new fault's slip dies out at the ends of its trace.
    pub fault_taper: bool,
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
            river_open: false,
            fault_slip_m: 40.0,
            fault_taper: false,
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
    /// The event it selected (a tap on its stroke), if any.
    pub selected: Option<EventUid>,
    /// The event whose curve it redrew in part (over-sketching the selection), if any.
    pub edited: Option<EventUid>,
    /// The river it gave another branch, if any.
    pub branched: Option<EventUid>,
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
    /// The selected event: strokes that start and end on its curve redraw that part.
    pub selected: Option<EventUid>,
    /// How near a tap or an over-sketch must come to a stroke, metres (the app sets it from
    /// the camera, to a finger's width on the screen).
    pub pick_margin_m: f64,
    /// The section strokes are drawn on, in the section view (the editor sets it).
    pub section: Option<Section>,
    /// The layer boundaries the section view shows (the editor sets them before each stroke
    /// there): what a fold is drawn over and a tap selects.
    pub boundaries: Vec<Boundary>,
    keys: Vec<(CoreStroke, bool)>,
    events: Vec<RouterEvent>,
}

fn core_stroke(points: &[StrokePoint]) -> CoreStroke {
    CoreStroke::new(points.to_vec())
}

impl Sketcher {
    /// A sketcher with the auto tool.
    pub fn new() -> Self {
        Self {
            router: Router::new(RouterSettings::default(), StrokeSettings::default()),
            context: Context::default(),
            recognizer: RecognizerSettings::default(),
            params: ToolParams::default(),
            selected: None,
            pick_margin_m: 20.0,
            section: None,
            boundaries: Vec::new(),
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

    /// Sets the pressure pipeline, from the next stroke on.
    pub fn set_pressure(&mut self, pressure: geosketch_input::PressureSettings) {
        let mut settings = *self.router.stroke_settings();
        settings.pressure = pressure;
        self.router.set_stroke_settings(settings);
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
        self.route(sample, surface)
            .into_iter()
            .map(|event| match event {
                RouterEvent::StrokeFinished(stroke) => {
                    ToolEvent::Stroke(Box::new(self.finish(&stroke, scene)))
                }
                other => ToolEvent::Navigation(other),
            })
            .collect()
    }

    /// Routes one sample: finished strokes (for [`Sketcher::finish`]) and navigation, with
    /// the stroke's own progress left out.
    pub fn route(&mut self, sample: &Sample, surface: Option<&dyn Surface>) -> Vec<RouterEvent> {
        let mut events = std::mem::take(&mut self.events);
        events.clear();
        self.router.handle(sample, surface, &mut events);
        let out = events
            .drain(..)
            .filter(|e| {
                !matches!(
                    e,
                    RouterEvent::StrokeStarted { .. }
                        | RouterEvent::StrokeMoved { .. }
                        | RouterEvent::StrokeCancelled { .. }
                )
            })
            .collect();
        self.events = events;
        out
    }

    /// Acts on a finished stroke: redraws part of the selected event's curve, or applies the
    /// inferred operator to `scene`.
    pub fn finish(&mut self, stroke: &PenStroke, scene: &mut Scene) -> Outcome {
        let mut inference = infer(stroke, &self.context, &self.recognizer);
        match self.oversketch(stroke, &inference, scene) {
            Some(uid) => Outcome {
                inference,
                applied: None,
                added: None,
                deleted: None,
                selected: None,
                edited: Some(uid),
                branched: None,
            },
            None => {
                self.prefer_selection(stroke, &mut inference, scene);
                self.apply(inference, scene)
            }
        }
    }

    /// Acts on a stroke finished in the section view: over-sketches the selected horizon's
    /// curve on this section, or applies the inferred operator.
    pub fn finish_on_section(
        &mut self,
        stroke: &PenStroke,
        frame: &SectionFrame<'_>,
        scene: &mut Scene,
    ) -> Outcome {
        let inference = infer_on_section(stroke, frame, &self.context, &self.recognizer);
        let redrawn = match (self.selected, inference.best()) {
            (Some(uid), Some(Operator::Horizon { curve, .. } | Operator::Fold { curve, .. }))
                if self.context.tool != Tool::Fold =>
            {
                section::oversketch(
                    scene,
                    uid,
                    &frame.section,
                    curve,
                    &self.boundaries,
                    self.pick_margin_m,
                )
            }
            _ => None,
        };
        match redrawn {
            Some(edited) => {
                *scene = edited;
                Outcome {
                    inference,
                    applied: None,
                    added: None,
                    deleted: None,
                    selected: None,
                    edited: self.selected,
                    branched: None,
                }
            }
            None => {
                let mut inference = inference;
                self.prefer_fold_over_selection(&mut inference);
                self.apply(inference, scene)
            }
        }
    }

    /// In the auto tool, a curve drawn on a section from the selected event's boundary back to
    /// it is a fold that gives the boundary its shape (the horizon stays one tap away).
    fn prefer_fold_over_selection(&self, inference: &mut Inference) {
        let (Tool::Auto, Some(uid)) = (self.context.tool, self.selected) else {
            return;
        };
        let Some(Operator::Horizon { section, curve, .. }) = inference.best() else {
            return;
        };
        let (Some(first), Some(last)) = (curve.first(), curve.last()) else {
            return;
        };
        let on = |p: &[f64; 2]| {
            self.boundaries.iter().filter(|b| b.uid == uid).any(|b| {
                b.z_at(p[0])
                    .is_some_and(|z| (z - p[1]).abs() <= self.pick_margin_m)
            })
        };
        if on(first) && on(last) {
            let fold = geosketch_input::Candidate {
                operator: Operator::Fold {
                    section: *section,
                    curve: curve.clone(),
                },
                confidence: inference.candidates[0].confidence,
            };
            inference
                .candidates
                .retain(|c| !matches!(c.operator, Operator::Fold { .. }));
            inference.candidates.insert(0, fold);
        }
    }

    /// The stroke being drawn, as if it ended now (`None` before it has three points).
    fn live_stroke(&self) -> Option<PenStroke> {
        let points = self.router.live_points();
        (points.len() >= 3).then(|| PenStroke {
            pointer: 0,
            kind: geosketch_input::PointerKind::Pen,
            points: points.to_vec(),
            measured_pressure: points.iter().any(|p| p.pressure.is_some()),
            lifted_at: None,
        })
    }

    /// The scene as it would be if the stroke being drawn on the section ended now: a
    /// horizon or a fold previews; `None` when there is nothing to show.
    pub fn preview_on_section(&self, scene: &Scene, frame: &SectionFrame<'_>) -> Option<Scene> {
        let stroke = self.live_stroke()?;
        let inference = infer_on_section(&stroke, frame, &self.context, &self.recognizer);
        let kind = self.section_event(inference.best()?, scene)?;
        let mut preview = scene.clone();
        preview.push(None, kind);
        preview.validate().is_ok().then_some(preview)
    }

    /// The event a horizon or a fold operator makes (a fold over the boundary it is drawn
    /// on).
    fn section_event(&self, operator: &Operator, scene: &Scene) -> Option<EventKind> {
        match operator {
            Operator::Horizon {
                section,
                curve,
                rule,
            } => Some(section::horizon(
                *section,
                curve,
                *rule,
                Some(self.deposit_material(scene)),
            )),
            Operator::Fold { section, curve } => {
                let reference = section::fold_reference(&self.boundaries, curve, self.selected)?;
                section::fold_onto(*section, curve, reference)
            }
            _ => None,
        }
    }

    /// Applies an inference's best operator to the scene.
    pub fn apply(&mut self, inference: Inference, scene: &mut Scene) -> Outcome {
        let mut outcome = Outcome {
            applied: inference.best().cloned(),
            inference,
            added: None,
            deleted: None,
            selected: None,
            edited: None,
            branched: None,
        };
        let Some(operator) = outcome.applied.clone() else {
            return outcome;
        };
        match self.operate(&operator, scene) {
            Applied::Added(uid) => outcome.added = Some(uid),
            Applied::Deleted(uid) => outcome.deleted = Some(uid),
            Applied::Selected(uid) => outcome.selected = uid,
            Applied::Branched(uid) => outcome.branched = Some(uid),
            Applied::Nothing => {}
        }
        outcome
    }

    /// The event an operator makes on its own (a layer, a river, an area, the sea), with
    /// the tool's parameters; `None` for the operators that need more (sequences, faults) or
    /// make no event.
    pub fn event_kind(&self, operator: &Operator, scene: &Scene) -> Option<EventKind> {
        let p = &self.params;
        let scale =
            |pressure: Option<f32>| geosketch_core::event::pressure_scale(pressure.map(f64::from));
        match operator {
            Operator::Layer { pressure } => Some(EventKind::Layer(Layer {
                thickness_m: p.layer_thickness_m * scale(*pressure),
                material: self.deposit_material(scene),
            })),
            Operator::River { path } => Some(EventKind::River(River {
                paths: vec![core_stroke(path)],
                params: RiverParams {
                    width_m: p.river_width_m,
                    depth_m: p.river_depth_m,
                    fill: p
                        .fill
                        .or_else(|| (!p.river_open).then(|| self.channel_fill(scene))),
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
            Operator::Sea { level_m } => Some(EventKind::Sea(Sea { level_m: *level_m })),
            _ => None,
        }
    }

    /// The scene as it would be if the stroke being drawn ended now (for the live preview):
    /// only rivers and areas preview; `None` when there is nothing to show.
    pub fn preview(&self, scene: &Scene) -> Option<Scene> {
        let stroke = self.live_stroke()?;
        let inference = infer(&stroke, &self.context, &self.recognizer);
        let operator = inference.best()?;
        if !matches!(operator, Operator::River { .. } | Operator::Area { .. }) {
            return None;
        }
        if let Operator::River { path } = operator
            && let Some((preview, _)) = self.with_branch(path, scene)
        {
            return preview.validate().is_ok().then_some(preview);
        }
        let mut preview = scene.clone();
        preview.push(None, self.event_kind(operator, scene)?);
        preview.validate().is_ok().then_some(preview)
    }

    /// Applies an operator (a runner-up the user picked, say) to the scene.
    pub fn operate(&mut self, operator: &Operator, scene: &mut Scene) -> Applied {
        let p = &self.params;
        if let Operator::River { path } = operator
            && let Some((candidate, uid)) = self.with_branch(path, scene)
            && candidate.validate().is_ok()
        {
            *scene = candidate;
            return Applied::Branched(uid);
        }
        let kind = match operator {
            Operator::Layer { .. }
            | Operator::River { .. }
            | Operator::Area { .. }
            | Operator::Sea { .. } => self.event_kind(operator, scene),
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
            Operator::Fault {
                face,
                profile,
                trace,
            } => {
                // The profile is used up either way.
                self.context.fault_profile = None;
                fault_event(
                    *face,
                    profile,
                    trace,
                    scene.grid.size_m,
                    p.fault_slip_m,
                    p.fault_taper,
                )
                .map(EventKind::Fault)
            }
            Operator::Horizon { .. } | Operator::Fold { .. } => self.section_event(operator, scene),
            Operator::SectionFaultCurve { curve, .. } => {
                self.context.section_fault = Some(curve.clone());
                None
            }
            Operator::SectionFault {
                section,
                curve,
                arrow,
            } => {
                self.context.section_fault = None;
                let surface = |s: f64| section::surface_at(&self.boundaries, s);
                section::section_fault(
                    *section,
                    curve,
                    *arrow,
                    scene.grid.size_m,
                    p.fault_taper,
                    &surface,
                )
                .map(EventKind::Fault)
            }
            Operator::Delete { outline } => {
                return match target(scene, outline) {
                    Some(index) => Applied::Deleted(scene.remove_event(index).uid),
                    None => Applied::Nothing,
                };
            }
            Operator::Select { at } => {
                let uid = match self.section {
                    Some(_) => section::event_under(&self.boundaries, *at),
                    None => event_at(scene, *at, self.pick_margin_m).map(|i| scene.events[i].uid),
                };
                self.selected = uid;
                return Applied::Selected(uid);
            }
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

    /// In the auto tool, a tap on an event's stroke selects the event rather than adding a
    /// layer (the layer stays one tap away among the alternatives).
    fn prefer_selection(
        &self,
        stroke: &geosketch_input::PenStroke,
        inference: &mut Inference,
        scene: &Scene,
    ) {
        if self.context.tool != Tool::Auto
            || !matches!(inference.best(), Some(Operator::Layer { .. }))
        {
            return;
        }
        let Some(at) = stroke
            .points
            .iter()
            .find_map(|p| p.hit.filter(|h| h.face == geosketch_input::Face::Top))
            .map(|h| h.pos)
        else {
            return;
        };
        if event_at(scene, at, self.pick_margin_m).is_some() {
            inference.candidates.insert(
                0,
                geosketch_input::Candidate {
                    operator: Operator::Select { at },
                    confidence: inference.candidates[0].confidence,
                },
            );
        }
    }

    /// Over-sketching: an open stroke that starts and ends on the selected event's curve
    /// replaces the part of the curve between its ends. For a fault, a stroke on top redraws
    /// its trace and one on a side face redraws its profile where the stroke spans it.
    /// Returns the edited event.
    fn oversketch(
        &self,
        stroke: &geosketch_input::PenStroke,
        inference: &Inference,
        scene: &mut Scene,
    ) -> Option<EventUid> {
        use geosketch_input::Gesture;
        let uid = self.selected?;
        if !matches!(
            inference.recognition.gesture,
            Gesture::Open | Gesture::Straight
        ) {
            return None;
        }
        let index = scene.events.iter().position(|e| e.uid == uid)?;
        let margin = self.pick_margin_m;
        let size_m = scene.grid.size_m;
        let mut edited = scene.clone();
        let new: Vec<StrokePoint> = geosketch_input::map_curve(stroke, false);
        let done = match (&mut edited.events[index].kind, inference.best()) {
            (EventKind::Fault(f), Some(Operator::FaultProfile { face, profile })) => {
                let profile: Vec<([f64; 2], f64)> = profile
                    .iter()
                    .map(|p| (face.map_point(p[0], size_m), p[1]))
                    .collect();
                redraw_profile(f, &profile, margin)
            }
            _ if new.len() < 2 => false,
            (EventKind::River(r), _) => r
                .paths
                .iter_mut()
                .any(|path| redraw(path, &new, false, margin)),
            (EventKind::Area(a), _) => redraw(&mut a.contour, &new, true, margin),
            (EventKind::Sequence(q), _) => {
                let closed = matches!(q.template, SequenceTemplate::Area(_));
                q.keys.iter_mut().any(|k| redraw(k, &new, closed, margin))
            }
            (EventKind::Fault(f), _) => redraw_trace(f, &new, margin),
            _ => false,
        };
        if done && edited.validate().is_ok() {
            *scene = edited;
            Some(uid)
        } else {
            None
        }
    }

    /// The scene with `path` joined to the river it starts on as a branch, and that river's
    /// uid (see [`Sketcher::branch_of`]).
    fn with_branch(&self, path: &[StrokePoint], scene: &Scene) -> Option<(Scene, EventUid)> {
        let (index, branch) = self.branch_of(path, scene)?;
        let mut joined = scene.clone();
        let event = &mut joined.events[index];
        let EventKind::River(r) = &mut event.kind else {
            return None;
        };
        r.paths.push(branch);
        let uid = event.uid;
        Some((joined, uid))
    }

    /// A river stroke that starts on an existing river's channel joins that river as a
    /// branch (Paper B's tributaries and distributaries are paths of one event): the youngest
    /// river whose centreline passes within half its width (or the pick margin) of the
    /// stroke's start. Returns the river's index and the branch, which begins on the
    /// centreline, and ends on it too when the stroke comes back to the channel.
    fn branch_of(&self, path: &[StrokePoint], scene: &Scene) -> Option<(usize, CoreStroke)> {
        if !matches!(self.context.tool, Tool::Auto | Tool::River) || path.len() < 2 {
            return None;
        }
        let (first, last) = (path[0], path[path.len() - 1]);
        let on = |r: &River, p: StrokePoint| -> Option<StrokePoint> {
            let reach = (r.params.width_m / 2.0).max(self.pick_margin_m);
            r.paths
                .iter()
                .filter_map(|c| Some((c, c.nearest(p.pos(), false)?)))
                .filter(|(_, n)| n.distance_m <= reach)
                .min_by(|a, b| a.1.distance_m.total_cmp(&b.1.distance_m))
                .map(|(c, n)| {
                    let a = c.points[n.segment];
                    let b = c.points[(n.segment + 1).min(c.points.len() - 1)];
                    StrokePoint {
                        x: a.x + (b.x - a.x) * n.t,
                        y: a.y + (b.y - a.y) * n.t,
                        pressure: p.pressure,
                    }
                })
        };
        let (index, start) = scene.events.iter().enumerate().rev().find_map(|(i, e)| {
            let EventKind::River(r) = &e.kind else {
                return None;
            };
            on(r, first).map(|s| (i, s))
        })?;
        let EventKind::River(river) = &scene.events[index].kind else {
            return None;
        };
        let mut points = Vec::with_capacity(path.len() + 2);
        let apart = |a: StrokePoint, b: StrokePoint| (a.x - b.x).hypot(a.y - b.y) > 1e-6;
        if apart(start, first) {
            points.push(start);
        }
        points.extend_from_slice(path);
        if let Some(end) = on(river, last).filter(|&e| apart(e, last)) {
            points.push(end);
        }
        Some((index, CoreStroke::new(points)))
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

    /// What fills a new river when no fill is chosen: the chosen material, else the scene's
    /// first sand or gravel (what a channel fills with), else the next deposit's material.
    pub fn channel_fill(&self, scene: &Scene) -> MaterialId {
        if let Some(m) = self.params.material {
            return m;
        }
        scene
            .materials
            .iter()
            .position(|m| matches!(m.lithology, Lithology::Sandstone | Lithology::Conglomerate))
            .map_or_else(|| self.deposit_material(scene), |k| MaterialId(k as u32))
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
        // The youngest sediment of any event (a river's or a sequence's fill counts).
        let water = |m: &MaterialId| {
            scene
                .materials
                .get(m.0 as usize)
                .is_some_and(|mat| mat.lithology == Lithology::Water)
        };
        let last = scene
            .events
            .iter()
            .rev()
            .find_map(|e| e.kind.material_shown().filter(|m| !water(m)));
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

/// The fault a profile on a side face and a trace on top make: the profile's points become
/// `(distance from the trace, elevation)` (sorted, at least 2 m apart), and the slip is
/// `slip_m` down the dip (negative: up it). `None` when the sketch gives no function.
pub fn fault_event(
    face: geosketch_input::Face,
    profile: &[[f64; 2]],
    trace: &[StrokePoint],
    size_m: [f64; 3],
    slip_m: f64,
    taper: bool,
) -> Option<geosketch_core::event::Fault> {
    let profile: Vec<([f64; 2], f64)> = profile
        .iter()
        .map(|p| (face.map_point(p[0], size_m), p[1]))
        .collect();
    fault_from_profile(&profile, trace, slip_m, taper)
}

/// The fault a profile (map points with their elevations, drawn on a side face or a section)
/// and a trace make: see [`fault_event`].
pub fn fault_from_profile(
    profile: &[([f64; 2], f64)],
    trace: &[StrokePoint],
    slip_m: f64,
    taper: bool,
) -> Option<geosketch_core::event::Fault> {
    use geosketch_core::fault::FaultSurface;
    let trace = core_stroke(trace);
    let mut fault = geosketch_core::event::Fault {
        trace,
        profile: vec![[0.0, 0.0], [1.0, 0.0]],
        slip_m: [0.0, 0.0],
        taper,
    };
    let surface = FaultSurface::new(&fault);
    fault.profile = spaced_profile(profile_points(&surface, profile))?;
    let dip = FaultSurface::new(&fault).dip_direction();
    fault.slip_m = [dip[0] * slip_m, dip[1] * slip_m];
    Some(fault)
}

/// What applying an operator did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Applied {
    /// Added the event.
    Added(EventUid),
    /// Deleted the event.
    Deleted(EventUid),
    /// Selected the event (or cleared the selection).
    Selected(Option<EventUid>),
    /// Gave the river another branch.
    Branched(EventUid),
    /// Changed nothing in the scene.
    Nothing,
}

/// The youngest event whose stroke passes within `margin_m` of a map point.
pub fn event_at(scene: &Scene, at: [f64; 2], margin_m: f64) -> Option<usize> {
    let m = margin_m.max(0.0);
    target(scene, &[[at[0] - m, at[1] - m], [at[0] + m, at[1] + m]])
}

/// Replaces the part of `curve` between the points nearest to `new`'s ends by `new`, when
/// both ends lie within `margin_m` of the curve; returns whether it did. On a closed curve
/// the shorter of the two arcs between the ends is replaced.
pub fn redraw(curve: &mut CoreStroke, new: &[StrokePoint], closed: bool, margin_m: f64) -> bool {
    let (Some(first), Some(last)) = (new.first(), new.last()) else {
        return false;
    };
    let points = &curve.points;
    let n = points.len();
    if n < 2 {
        return false;
    }
    // Where each end of the new stroke meets the curve, as segment + fraction along it.
    let position = |p: &StrokePoint| -> Option<f64> {
        let near = curve.nearest(p.pos(), closed)?;
        (near.distance_m <= margin_m).then_some(near.segment as f64 + near.t)
    };
    let (Some(a), Some(b)) = (position(first), position(last)) else {
        return false;
    };
    if (a - b).abs() < 1e-9 {
        return false;
    }
    let mut out: Vec<StrokePoint> = Vec::with_capacity(n + new.len());
    if closed {
        let len = n as f64;
        let ahead = |from: f64, v: usize| (v as f64 - from).rem_euclid(len);
        // Which arc is shorter is decided in metres along the curve.
        let lengths: Vec<f64> = (0..n)
            .map(|k| {
                let (p, q) = (points[k], points[(k + 1) % n]);
                (q.x - p.x).hypot(q.y - p.y)
            })
            .collect();
        let metres_from = |from: f64, to: f64| {
            let mut total = 0.0;
            let mut s = from;
            let end = from + (to - from).rem_euclid(len);
            while s < end - 1e-12 {
                let k = s.floor();
                let step = (k + 1.0).min(end) - s;
                total += lengths[(k as usize) % n] * step;
                s += step;
            }
            total
        };
        let forward_m = metres_from(a, b);
        let backward_m = metres_from(b, a);
        let arc = (b - a).rem_euclid(len);
        // The vertices strictly inside the forward arc from `from`, `span` long, in order.
        let inside = |from: f64, span: f64| {
            let mut v: Vec<usize> = (0..n)
                .filter(|&v| ahead(from, v) > 1e-9 && ahead(from, v) < span - 1e-9)
                .collect();
            v.sort_by(|x, y| ahead(from, *x).total_cmp(&ahead(from, *y)));
            v
        };
        if forward_m <= backward_m {
            // Replace the forward arc from a to b: the stroke, then the rest from b round to a.
            out.extend_from_slice(new);
            out.extend(inside(b, len - arc).into_iter().map(|v| points[v]));
        } else {
            // Replace the arc from b forward to a: the curve from a to b, then the stroke back.
            out.extend(inside(a, arc).into_iter().map(|v| points[v]));
            out.extend(new.iter().rev().copied());
        }
    } else {
        let (a, b, stroke): (f64, f64, Vec<StrokePoint>) = if a < b {
            (a, b, new.to_vec())
        } else {
            (b, a, new.iter().rev().copied().collect())
        };
        out.extend((0..n).filter(|&v| (v as f64) < a - 1e-9).map(|v| points[v]));
        out.extend(stroke);
        out.extend((0..n).filter(|&v| (v as f64) > b + 1e-9).map(|v| points[v]));
    }
    if out.len() < 2 {
        return false;
    }
    *curve = CoreStroke::new(out);
    true
}

/// Redraws part of a fault's trace (see [`redraw`]); the slip keeps its direction relative
/// to the fault (its components along the strike and down the dip), so that a turned trace
/// turns its slip with it.
fn redraw_trace(
    fault: &mut geosketch_core::event::Fault,
    new: &[StrokePoint],
    margin_m: f64,
) -> bool {
    use geosketch_core::fault::FaultSurface;
    let frame = |f: &geosketch_core::event::Fault| {
        let dip = FaultSurface::new(f).dip_direction();
        // Along the strike: the dip direction turned a quarter anticlockwise.
        ([-dip[1], dip[0]], dip)
    };
    let (strike, dip) = frame(fault);
    let s = fault.slip_m;
    let along = s[0] * strike[0] + s[1] * strike[1];
    let down = s[0] * dip[0] + s[1] * dip[1];
    if !redraw(&mut fault.trace, new, false, margin_m) {
        return false;
    }
    let (strike, dip) = frame(fault);
    fault.slip_m = [
        along * strike[0] + down * dip[0],
        along * strike[1] + down * dip[1],
    ];
    true
}

/// Redraws part of a fault's profile from a curve drawn across the fault on a side face or a
/// section (map points with their elevations), when both of its ends lie within `margin_m`
/// of the fault surface: the profile's points between the curve's least and greatest
/// distance from the trace are replaced by the curve's. Returns whether it did.
fn redraw_profile(
    fault: &mut geosketch_core::event::Fault,
    curve: &[([f64; 2], f64)],
    margin_m: f64,
) -> bool {
    use geosketch_core::fault::FaultSurface;
    let surface = FaultSurface::new(fault);
    let points = profile_points(&surface, curve);
    let (Some(first), Some(last)) = (points.first(), points.last()) else {
        return false;
    };
    let on = |q: &[f64; 2]| (q[1] - surface.profile_at(q[0])).abs() <= margin_m;
    if !on(first) || !on(last) {
        return false;
    }
    let lo = points.iter().map(|q| q[0]).fold(f64::INFINITY, f64::min);
    let hi = points
        .iter()
        .map(|q| q[0])
        .fold(f64::NEG_INFINITY, f64::max);
    if hi - lo < 2.0 {
        return false;
    }
    // Outside the curve the profile stays as it was: its own points, and its elevations just
    // beyond the curve's ends, so that a long straight segment keeps its line there.
    let edges = [lo - 2.0, hi + 2.0].map(|d| [d, surface.profile_at(d)]);
    let all: Vec<[f64; 2]> = fault
        .profile
        .iter()
        .copied()
        .filter(|q| q[0] < lo - 2.0 || q[0] > hi + 2.0)
        .chain(edges)
        .chain(points)
        .collect();
    match spaced_profile(all) {
        Some(profile) => {
            fault.profile = profile;
            true
        }
        None => false,
    }
}

/// Map points with their elevations as `[distance from the trace, elevation]` profile
/// points of `surface` (points that are not finite left out).
fn profile_points(
    surface: &geosketch_core::fault::FaultSurface,
    curve: &[([f64; 2], f64)],
) -> Vec<[f64; 2]> {
    curve
        .iter()
        .filter(|(p, z)| p[0].is_finite() && p[1].is_finite() && z.is_finite())
        .map(|(p, z)| [surface.coordinates(*p).0, *z])
        .collect()
}

/// Profile points sorted by distance and at least 2 m apart; `None` with fewer than two.
fn spaced_profile(mut points: Vec<[f64; 2]>) -> Option<Vec<[f64; 2]>> {
    points.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let mut kept: Vec<[f64; 2]> = Vec::with_capacity(points.len());
    for q in points {
        if kept.last().is_none_or(|k| q[0] - k[0] >= 2.0) {
            kept.push(q);
        }
    }
    (kept.len() >= 2).then_some(kept)
}

/// The event a scribble deletes: the youngest whose strokes pass through the scribble's
/// bounding box (a river's channel counts its half width; an area also counts when the
/// scribble lies inside it; a fault counts its trace; constant layers and the sea have no
/// stroke to hit).
fn target(scene: &Scene, outline: &[[f64; 2]]) -> Option<usize> {
    use geosketch_core::geometry::{Rect, rect_segment_min_distance};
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
        EventKind::Fault(f) => near(&f.trace, false, 0.0),
        _ => false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use geosketch_input::{MapSurface, Phase, PointerKind};

    fn scene() -> Scene {
        Scene::blank()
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
        let view = MapSurface {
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
    fn a_first_river_is_filled_with_the_channels_sand_unless_left_open() {
        let river: Vec<[f64; 2]> = (0..80)
            .map(|i| {
                [
                    100.0 + f64::from(i) * 10.0,
                    500.0 + 40.0 * (f64::from(i) / 10.0).sin(),
                ]
            })
            .collect();
        let fill_of = |k: &mut Sketcher| {
            let mut s = scene();
            run(k, &mut s, &pen(&river, 0.0));
            match &s.events[0].kind {
                EventKind::River(r) => (r.params.fill, s),
                other => panic!("{other:?}"),
            }
        };
        let mut k = Sketcher::new();
        let (fill, s) = fill_of(&mut k);
        let sand = fill.expect("a river is filled by default");
        assert_eq!(s.material(sand).lithology, Lithology::Sandstone);
        assert_eq!(sand, k.channel_fill(&s));
        k.params.river_open = true;
        assert_eq!(fill_of(&mut k).0, None, "an open channel when asked");
        k.params.fill = Some(MaterialId(0));
        assert_eq!(fill_of(&mut k).0, Some(MaterialId(0)), "the fill chosen");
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

    fn line(points: &[[f64; 2]]) -> CoreStroke {
        CoreStroke::from_xy(points)
    }

    #[test]
    fn redraw_replaces_the_part_between_the_ends() {
        let straight: Vec<[f64; 2]> = (0..=10).map(|i| [f64::from(i) * 10.0, 0.0]).collect();
        let bump: Vec<StrokePoint> = (0..=8)
            .map(|i| {
                let x = 30.0 + f64::from(i) * 5.0;
                StrokePoint::new(x, 20.0 * (std::f64::consts::PI * f64::from(i) / 8.0).sin())
            })
            .collect();
        let mut curve = line(&straight);
        assert!(redraw(&mut curve, &bump, false, 5.0));
        let xs: Vec<f64> = curve.points.iter().map(|p| p.x).collect();
        assert_eq!(curve.points.first().map(|p| p.pos()), Some([0.0, 0.0]));
        assert_eq!(curve.points.last().map(|p| p.pos()), Some([100.0, 0.0]));
        assert!(xs.windows(2).all(|w| w[0] <= w[1]), "{xs:?}");
        assert!(curve.points.iter().any(|p| p.y > 15.0));
        // Drawn the other way, the curve keeps its direction.
        let mut again = line(&straight);
        let reversed: Vec<StrokePoint> = bump.iter().rev().copied().collect();
        assert!(redraw(&mut again, &reversed, false, 5.0));
        assert_eq!(again, curve);
        // A stroke that does not start and end on the curve changes nothing.
        let mut untouched = line(&straight);
        let far: Vec<StrokePoint> = bump
            .iter()
            .map(|p| StrokePoint::new(p.x, p.y + 50.0))
            .collect();
        assert!(!redraw(&mut untouched, &far, false, 5.0));
        assert_eq!(untouched, line(&straight));
    }

    #[test]
    fn redraw_on_a_closed_curve_replaces_the_shorter_arc() {
        // A square of 40 points, 10 a side.
        let mut square = Vec::new();
        for i in 0..10 {
            square.push([f64::from(i) * 10.0, 0.0]);
        }
        for i in 0..10 {
            square.push([100.0, f64::from(i) * 10.0]);
        }
        for i in 0..10 {
            square.push([100.0 - f64::from(i) * 10.0, 100.0]);
        }
        for i in 0..10 {
            square.push([0.0, 100.0 - f64::from(i) * 10.0]);
        }
        // Push the south side outwards between x = 20 and x = 80.
        let dent: Vec<StrokePoint> = (0..=6)
            .map(|i| {
                StrokePoint::new(
                    20.0 + f64::from(i) * 10.0,
                    if i == 0 || i == 6 { 0.0 } else { -30.0 },
                )
            })
            .collect();
        let mut curve = line(&square);
        assert!(redraw(&mut curve, &dent, true, 5.0));
        assert!(curve.points.iter().any(|p| p.y < -20.0));
        // The north side is kept.
        assert!(curve.points.iter().filter(|p| p.y == 100.0).count() >= 9);
        assert!(curve.points.len() < 40 + 7);
    }

    #[test]
    fn a_tap_on_a_stroke_selects_and_over_sketching_redraws_it() {
        let mut s = scene();
        let mut k = Sketcher::new();
        let river: Vec<[f64; 2]> = (0..80)
            .map(|i| [100.0 + f64::from(i) * 10.0, 500.0])
            .collect();
        run(&mut k, &mut s, &pen(&river, 0.0));
        assert_eq!(s.events.len(), 1);
        // A tap on the river selects it instead of laying a layer.
        let out = run(
            &mut k,
            &mut s,
            &pen(&[[400.0, 505.0], [400.5, 505.0]], 3000.0),
        );
        assert_eq!(s.events.len(), 1, "{out:?}");
        assert_eq!(k.selected, Some(s.events[0].uid));
        // A tap away from it still lays a layer.
        let mut t = s.clone();
        let mut k2 = Sketcher::new();
        run(
            &mut k2,
            &mut t,
            &pen(&[[400.0, 900.0], [400.5, 900.0]], 3000.0),
        );
        assert!(matches!(
            t.events.last().map(|e| &e.kind),
            Some(EventKind::Layer(_))
        ));
        // Over-sketching the middle of the selected river bends it there.
        let bend: Vec<[f64; 2]> = (0..40)
            .map(|i| {
                let x = 300.0 + f64::from(i) * 10.0;
                [
                    x,
                    500.0 + 80.0 * (std::f64::consts::PI * f64::from(i) / 39.0).sin(),
                ]
            })
            .collect();
        let out = run(&mut k, &mut s, &pen(&bend, 6000.0));
        assert_eq!(s.events.len(), 1, "{out:?}");
        let EventKind::River(r) = &s.events[0].kind else {
            panic!("{:?}", s.events[0].kind);
        };
        let path = &r.paths[0].points;
        assert!(
            path.iter().any(|p| (p.y - 500.0).abs() > 60.0),
            "the bend is in the path"
        );
        let (first, last) = (path[0].pos(), path[path.len() - 1].pos());
        assert!(first[0] < 150.0 && last[0] > 850.0, "{first:?} {last:?}");
        assert!(matches!(&out[..], [ToolEvent::Stroke(o)] if o.edited == Some(s.events[0].uid)));
    }

    fn river_along(y: f64) -> Vec<[f64; 2]> {
        (0..80).map(|i| [100.0 + f64::from(i) * 10.0, y]).collect()
    }

    #[test]
    fn a_river_begun_on_a_river_is_its_branch() {
        let mut s = scene();
        let mut k = Sketcher::new();
        run(&mut k, &mut s, &pen(&river_along(500.0), 0.0));
        let uid = s.events[0].uid;
        // From just beside the channel, out to the north-east with a bend.
        let branch: Vec<[f64; 2]> = (0..50)
            .map(|i| {
                let t = f64::from(i) / 49.0;
                [
                    400.0 + 300.0 * t + 30.0 * (3.0 * t).sin(),
                    506.0 + 350.0 * t,
                ]
            })
            .collect();
        let out = run(&mut k, &mut s, &pen(&branch, 3000.0));
        assert_eq!(s.events.len(), 1, "{out:?}");
        assert!(matches!(&out[..], [ToolEvent::Stroke(o)] if o.branched == Some(uid)));
        let EventKind::River(r) = &s.events[0].kind else {
            panic!("{:?}", s.events[0].kind);
        };
        assert_eq!(r.paths.len(), 2);
        // The branch begins on the river's centreline, then follows the stroke.
        let start = r.paths[1].points[0];
        assert!(
            (start.y - 500.0).abs() < 1e-9 && (start.x - 400.0).abs() < 1e-6,
            "{start:?}"
        );
        let next = r.paths[1].points[1];
        assert!((1.0..20.0).contains(&(next.y - 500.0).abs()), "{next:?}");
        // A river begun away from every channel is a river of its own.
        let away: Vec<[f64; 2]> = river_along(100.0);
        run(&mut k, &mut s, &pen(&away, 6000.0));
        assert_eq!(s.events.len(), 2);
        // With the layer tool, a stroke from the channel is not a branch.
        let mut t = scene();
        let mut k2 = Sketcher::new();
        run(&mut k2, &mut t, &pen(&river_along(500.0), 0.0));
        k2.set_tool(Tool::Area);
        run(&mut k2, &mut t, &pen(&branch, 3000.0));
        let EventKind::River(r) = &t.events[0].kind else {
            panic!("{:?}", t.events[0].kind);
        };
        assert_eq!(r.paths.len(), 1);
    }

    /// A fault striking north across the blank scene at x = 500, dipping east.
    fn fault_scene() -> (Scene, EventUid) {
        let mut s = scene();
        let trace: Vec<StrokePoint> = (0..=20)
            .map(|i| StrokePoint::new(500.0, 50.0 * f64::from(i)))
            .collect();
        let fault = geosketch_core::event::Fault {
            trace: CoreStroke::new(trace),
            profile: vec![[-200.0, 300.0], [200.0, 100.0]],
            slip_m: [30.0, 10.0],
            taper: false,
        };
        let uid = s.push(None, EventKind::Fault(fault));
        s.validate().unwrap();
        (s, uid)
    }

    fn fault_of(s: &Scene) -> &geosketch_core::event::Fault {
        match &s.events[0].kind {
            EventKind::Fault(f) => f,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_tap_selects_a_fault_and_over_sketching_its_trace_turns_it_with_its_slip() {
        use geosketch_core::fault::FaultSurface;
        let (mut s, uid) = fault_scene();
        let mut k = Sketcher::new();
        run(&mut k, &mut s, &pen(&[[505.0, 500.0], [505.5, 500.0]], 0.0));
        assert_eq!(k.selected, Some(uid));
        assert_eq!(s.events.len(), 1);
        let frame = |f: &geosketch_core::event::Fault| {
            let dip = FaultSurface::new(f).dip_direction();
            let strike = [-dip[1], dip[0]];
            let s = f.slip_m;
            (
                s[0] * strike[0] + s[1] * strike[1],
                s[0] * dip[0] + s[1] * dip[1],
            )
        };
        let before = frame(fault_of(&s));
        // From (500, 300) out east and back to (500, 700): the middle of the trace leans.
        let bend: Vec<[f64; 2]> = (0..40)
            .map(|i| {
                let t = f64::from(i) / 39.0;
                [
                    500.0 + 150.0 * (std::f64::consts::PI * t).sin(),
                    300.0 + 400.0 * t,
                ]
            })
            .collect();
        let out = run(&mut k, &mut s, &pen(&bend, 3000.0));
        assert!(
            matches!(&out[..], [ToolEvent::Stroke(o)] if o.edited == Some(uid)),
            "{out:?}"
        );
        let f = fault_of(&s);
        assert!(f.trace.points.iter().any(|p| p.x > 600.0));
        assert_eq!(f.trace.points[0].pos(), [500.0, 0.0]);
        let after = frame(f);
        assert!((after.0 - before.0).abs() < 1e-9 && (after.1 - before.1).abs() < 1e-9);
        assert!((f.slip_m[0].hypot(f.slip_m[1]) - 30f64.hypot(10.0)).abs() < 1e-9);
        assert_ne!(f.slip_m, [30.0, 10.0], "the slip turned with the trace");
    }

    /// Every screen point is on the south face, at `[x, height]`.
    struct SouthFace;

    impl Surface for SouthFace {
        fn hit(&self, pos: [f64; 2]) -> Option<geosketch_input::Hit> {
            Some(geosketch_input::Hit {
                face: geosketch_input::Face::South,
                pos,
            })
        }
    }

    #[test]
    fn over_sketching_a_faults_profile_on_a_side_face_reshapes_it_there() {
        let (mut s, uid) = fault_scene();
        let mut k = Sketcher::new();
        k.selected = Some(uid);
        let surface = |d: f64| 200.0 - d / 2.0;
        // Across the fault on the south face, from d = -100 to d = 100, bowed 60 m down.
        let curve: Vec<[f64; 2]> = (0..=40)
            .map(|i| {
                let d = -100.0 + 5.0 * f64::from(i);
                let bow = 60.0 * (std::f64::consts::PI * (d + 100.0) / 200.0).sin();
                [500.0 + d, surface(d) - bow]
            })
            .collect();
        let drawn = |k: &mut Sketcher, s: &mut Scene, curve: &[[f64; 2]], t0: f64| {
            pen(curve, t0)
                .iter()
                .flat_map(|p| k.handle(p, Some(&SouthFace), s))
                .collect::<Vec<_>>()
        };
        let out = drawn(&mut k, &mut s, &curve, 0.0);
        assert!(
            matches!(&out[..], [ToolEvent::Stroke(o)] if o.edited == Some(uid)),
            "{out:?}"
        );
        let shape = geosketch_core::fault::FaultSurface::new(fault_of(&s));
        assert!((shape.profile_at(0.0) - (surface(0.0) - 60.0)).abs() < 1.0);
        for d in [-200.0, -150.0, 150.0, 200.0] {
            assert!((shape.profile_at(d) - surface(d)).abs() < 1e-9, "{d}");
        }
        // A curve whose ends are off the fault is a new profile, not a redraw.
        let before = fault_of(&s).profile.clone();
        let off: Vec<[f64; 2]> = curve.iter().map(|p| [p[0], p[1] - 100.0]).collect();
        let out = drawn(&mut k, &mut s, &off, 3000.0);
        assert!(
            matches!(&out[..], [ToolEvent::Stroke(o)] if o.edited.is_none()),
            "{out:?}"
        );
        assert_eq!(fault_of(&s).profile, before);
        assert!(k.context.fault_profile.is_some(), "it waits for its trace");
    }
}
