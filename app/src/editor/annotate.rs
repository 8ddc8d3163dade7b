//! The *Annotate* tool: arrows, curves and labels drawn with the pen on the model's surfaces
//! (the top, the side faces, the cuts, an open section). Each pen sample is picked to the
//! point of the model under it, so a drawing sticks to the model; a tap near a drawing selects
//! it, elsewhere a tap places a label; a stroke that starts on the selected drawing moves it
//! across the model. Every change is one undo step.

use geosketch_core::Rgb;
use geosketch_core::annotation::{Annotation, AnnotationKind, on_section, simplify};
use geosketch_core::geometry::segment_distance;
use geosketch_input::PenStroke;

use super::{Editor, PICK_MARGIN_PT, committed_model, picking_surface};

/// A stroke shorter than this on the screen is a tap, points.
const TAP_PT: f64 = 8.0;

/// The cuts of the view: the solid the camera sees is the box minus what they remove.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Cuts {
    /// The block east of this x is removed (south-east of it with `y`).
    pub x: Option<f64>,
    /// The block south of this y is removed (south-east of it with `x`).
    pub y: Option<f64>,
}

impl Cuts {
    /// Whether the cuts remove the point `[x, y]` of the map.
    pub fn removes(&self, p: [f64; 2]) -> bool {
        match (self.x, self.y) {
            (Some(cx), Some(cy)) => p[0] > cx && p[1] < cy,
            (Some(cx), None) => p[0] > cx,
            (None, Some(cy)) => p[1] < cy,
            (None, None) => false,
        }
    }
}

/// The annotation tool's state.
#[derive(Clone, Debug, PartialEq)]
pub struct Annotating {
    /// What a stroke draws.
    pub kind: AnnotationKind,
    /// The colour of new drawings.
    pub color: Rgb,
}

/// Where an annotation's points are on the screen (points from the view's top left), `None`
/// for a point the model hides or that is not in the view.
pub type Placed = Vec<Option<[f64; 2]>>;

impl Editor {
    /// Starts the annotation tool drawing `kind` (the pen draws, fingers navigate).
    pub fn annotate(&mut self, kind: AnnotationKind) {
        let color = self
            .annotating
            .as_ref()
            .map_or(geosketch_core::annotation::DEFAULT_COLOR, |a| a.color);
        if self.annotating.is_none() {
            self.set_tool(geosketch_input::Tool::Auto);
        }
        self.annotating = Some(Annotating { kind, color });
        self.alternatives = None;
    }

    /// The annotation tool, when it is on.
    pub fn annotating(&self) -> Option<&Annotating> {
        self.annotating.as_ref()
    }

    /// Sets the colour of new drawings and of the selected one (one undo step).
    pub fn set_annotation_color(&mut self, color: Rgb) {
        if let Some(a) = &mut self.annotating {
            a.color = color;
        }
        if let Some(k) = self.selected_annotation {
            self.edit_annotation(k, "annotation colour", |a| a.color = color);
        }
    }

    /// The selected annotation's index, if one is selected.
    pub fn selected_annotation(&self) -> Option<usize> {
        self.selected_annotation
            .filter(|k| *k < self.doc.scene().annotations.len())
    }

    /// Selects an annotation (or none).
    pub fn select_annotation(&mut self, k: Option<usize>) {
        self.selected_annotation = k;
        self.doc.end_merge();
    }

    /// Changes the selected annotation's text; typing one text is one undo step.
    pub fn set_annotation_text(&mut self, k: usize, text: &str) {
        let text: String = text
            .chars()
            .take(geosketch_core::annotation::MAX_TEXT_CHARS)
            .collect();
        let mut scene = self.doc.scene().clone();
        if let Some(a) = scene.annotations.get_mut(k) {
            a.text = text;
            self.change_merged("annotation text", scene);
        }
    }

    /// Deletes an annotation (one undo step).
    pub fn delete_annotation(&mut self, k: usize) {
        let mut scene = self.doc.scene().clone();
        if k < scene.annotations.len() {
            let removed = scene.annotations.remove(k);
            self.selected_annotation = None;
            self.change(&format!("delete {}", removed.kind.name()), scene);
        }
    }

    fn edit_annotation(&mut self, k: usize, label: &str, f: impl FnOnce(&mut Annotation)) {
        let mut scene = self.doc.scene().clone();
        if let Some(a) = scene.annotations.get_mut(k) {
            f(a);
            self.change(label, scene);
        }
    }

    /// A finished pen stroke with the annotation tool: a tap selects the drawing under it
    /// (or places a label); a stroke draws an arrow, a curve or a label with a leader.
    pub(super) fn annotate_stroke(&mut self, stroke: &PenStroke) {
        let Some(tool) = self.annotating.clone() else {
            return;
        };
        let screen: Vec<[f64; 2]> = stroke.points.iter().map(|p| p.pos).collect();
        let (Some(first), Some(last)) = (screen.first(), screen.last()) else {
            return;
        };
        let extent = screen
            .iter()
            .map(|p| (p[0] - first[0]).hypot(p[1] - first[1]))
            .fold(0.0, f64::max);
        // A stroke that starts on the selected drawing moves it.
        if extent >= TAP_PT
            && let Some(k) = self.selected_annotation()
            && self.annotation_near(*first) == Some(k)
        {
            self.move_annotation(k, [last[0] - first[0], last[1] - first[1]]);
            return;
        }
        if extent < TAP_PT {
            if let Some(k) = self.annotation_near(*last) {
                self.selected_annotation = Some(k);
                self.doc.end_merge();
                return;
            }
            if tool.kind != AnnotationKind::Label {
                self.selected_annotation = None;
                self.info("Draw the arrow or curve on the model; a tap selects a drawing.");
                return;
            }
        }
        let mut points: Vec<[f64; 3]> = if extent < TAP_PT {
            self.model_point(*last).into_iter().collect()
        } else {
            screen.iter().filter_map(|p| self.model_point(*p)).collect()
        };
        if points.is_empty() {
            self.info("Annotations are drawn on the model: start on the block.");
            return;
        }
        let tolerance = 0.5 * self.metres_per_point();
        points = simplify(&points, tolerance);
        if points.len() < tool.kind.min_points() {
            self.info("That stroke is too short to draw along; a tap selects a drawing.");
            return;
        }
        let mut annotation = Annotation::new(tool.kind, points);
        annotation.color = tool.color;
        let mut scene = self.doc.scene().clone();
        scene.annotations.push(annotation);
        let k = scene.annotations.len() - 1;
        if self.change(&format!("draw {}", tool.kind.name()), scene) {
            self.selected_annotation = Some(k);
            self.wants_text = tool.kind == AnnotationKind::Label;
        }
    }

    /// Moves annotation `k` by `delta` points on the screen: each of its points goes to the
    /// point of the model under where it is seen, moved (one undo step). A move that would
    /// take a point off the model, or a hidden one, changes nothing and says so.
    fn move_annotation(&mut self, k: usize, delta: [f64; 2]) {
        let Some(placed) = self.placed_annotations().get(k).cloned() else {
            return;
        };
        let moved: Option<Vec<[f64; 3]>> = placed
            .iter()
            .map(|p| p.and_then(|[x, y]| self.model_point([x + delta[0], y + delta[1]])))
            .collect();
        match moved {
            Some(points) => self.edit_annotation(k, "move annotation", |a| a.points = points),
            None => self.info("A drawing moves only where all of it stays on the model."),
        }
    }

    /// True once after a label was placed: the UI gives its text field the focus.
    pub fn take_text_request(&mut self) -> bool {
        std::mem::take(&mut self.wants_text)
    }

    /// The point of the model under a point of the view: on the solid the camera sees (the
    /// cuts removing what they remove), or on the open section.
    pub fn model_point(&mut self, screen: [f64; 2]) -> Option<[f64; 3]> {
        let size = self.doc.scene().grid.size_m;
        if let Some(view) = self.section {
            let [s, z] = view.to_section(screen, self.viewport_pt, size[2]);
            let length = view.section.length_m();
            if !(0.0..=length).contains(&s) || !(0.0..=size[2]).contains(&z) {
                return None;
            }
            let [ux, uy] = view.section.direction();
            let [ax, ay] = view.section.from;
            let p = [ax + s * ux, ay + s * uy, z];
            // Only on the section's face, not in the air above the ground.
            let model = committed_model(&mut self.picking, &self.doc)?;
            let ground = model
                .column_at(p[0], p[1])
                .and_then(|c| c.last().map(|i| i.top));
            return (f64::from(ground.unwrap_or(0.0)) >= z).then_some(p);
        }
        let cuts = self.cuts();
        let surface = picking_surface(&mut self.picking, &self.doc, self.camera, self.viewport_pt)?;
        surface.model_point(screen, &cuts)
    }

    fn cuts(&self) -> Cuts {
        Cuts {
            x: self.view.cut_x,
            y: self.view.cut_y,
        }
    }

    /// Where each annotation's points are in the view, hidden ones `None`. In the block view a
    /// point is hidden behind the model or removed by a cut; in the section view only the
    /// points on the section show. The answer is kept until the view or the scene changes.
    pub fn placed_annotations(&mut self) -> Vec<Placed> {
        let key = (
            self.doc.revision(),
            self.camera,
            self.viewport_pt,
            self.section,
            self.cuts(),
        );
        if let Some((k, placed)) = &self.placed
            && *k == key
        {
            return placed.clone();
        }
        let annotations = self.doc.scene().annotations.clone();
        let grid = self.doc.scene().grid;
        let placed: Vec<Placed> = match self.section {
            Some(view) => {
                let viewport = self.viewport_pt;
                annotations
                    .iter()
                    .map(|a| {
                        a.points
                            .iter()
                            .map(|p| {
                                on_section(&view.section, &grid, *p)
                                    .map(|sz| view.to_screen(sz, viewport, grid.size_m[2]))
                            })
                            .collect()
                    })
                    .collect()
            }
            None => {
                let cuts = self.cuts();
                match picking_surface(&mut self.picking, &self.doc, self.camera, self.viewport_pt) {
                    Some(surface) => annotations
                        .iter()
                        .map(|a| a.points.iter().map(|p| surface.place(*p, &cuts)).collect())
                        .collect(),
                    None => Vec::new(),
                }
            }
        };
        self.placed = Some((key, placed.clone()));
        placed
    }

    /// Whether each point of each annotation is seen in an image drawn with `settings` (an
    /// export: the view's camera at another size and shape), against the committed model.
    pub fn annotation_visibility(
        &mut self,
        settings: &crate::render::RenderSettings,
    ) -> Vec<Vec<bool>> {
        let scene = self.doc.shared_scene();
        match committed_model(&mut self.picking, &self.doc) {
            Some(model) => visibility(&scene, model, settings),
            None => Vec::new(),
        }
    }

    /// The annotation drawn nearest a point of the view, within a finger's width.
    fn annotation_near(&mut self, screen: [f64; 2]) -> Option<usize> {
        let placed = self.placed_annotations();
        let mut best: Option<(usize, f64)> = None;
        for (k, points) in placed.iter().enumerate() {
            let seen: Vec<[f64; 2]> = points.iter().flatten().copied().collect();
            let d = match seen.as_slice() {
                [] => continue,
                [only] => (only[0] - screen[0]).hypot(only[1] - screen[1]),
                _ => seen
                    .windows(2)
                    .map(|w| segment_distance(screen, w[0], w[1]))
                    .fold(f64::INFINITY, f64::min),
            };
            if d <= PICK_MARGIN_PT && best.is_none_or(|(_, b)| d < b) {
                best = Some((k, d));
            }
        }
        best.map(|(k, _)| k)
    }
}

/// Which points of `scene`'s annotations an image drawn with `settings` shows (the command
/// line's renders, which have no view to ask): on a section view those on the section, else
/// those the camera sees past the model (`model`, the scene evaluated) and its cuts.
pub fn visibility(
    scene: &geosketch_core::Scene,
    model: &geosketch_core::Model,
    settings: &crate::render::RenderSettings,
) -> Vec<Vec<bool>> {
    let each = |seen: &dyn Fn([f64; 3]) -> bool| -> Vec<Vec<bool>> {
        scene
            .annotations
            .iter()
            .map(|a| a.points.iter().map(|p| seen(*p)).collect())
            .collect()
    };
    match &settings.section {
        Some(view) => each(&|p| on_section(&view.section, &scene.grid, p).is_some()),
        None => {
            let viewport = [f64::from(settings.width), f64::from(settings.height)];
            let surface = super::pick::CameraSurface::new(settings.camera, viewport, model);
            let cuts = Cuts {
                x: settings.cut_x,
                y: settings.cut_y,
            };
            each(&|p| surface.place(p, &cuts).is_some())
        }
    }
}
