//! The editor: the scene being edited and everything that edits it, with no widget and no
//! window in it. It owns the document (scene, undo history, layer view), the sketching tools,
//! the selection, the camera and the view options, the operator alternatives of the last
//! stroke, picking, and the playback of recordings. The UI reads it and sends it intents
//! (a pointer sample, a tool, an edit of an event, a view option); it answers with the notes
//! it leaves in its outbox ([`Editor::take_notes`]) instead of calling the shell.
//!
//! - [`tools`]: the sketching state machine, pen samples in, scene edits out.
//! - [`pick`]: where a point of the screen lands on the block.
//! - [`navigate`](mod@navigate): camera moves from finger gestures.
//! - [`replay`]: recordings through the same tools, headless (`geosketch replay`).
//! - [`section`]: sketching on a section: its boundaries, horizons, folds, faults.

pub mod annotate;
pub mod guide;
pub mod map;
pub mod navigate;
pub mod pick;
pub mod replay;
pub mod section;
pub mod story;
pub mod tools;

use std::sync::Arc;

use geosketch_core::{EventKind, EventUid, Model, Scene};
use geosketch_input::{
    Candidate, Operator, PenPoint, Recording, RouterEvent, Sample, SectionFrame, Surface, Tool,
};

use crate::camera::{Camera, Preset, Projection};
use crate::document::{Document, LayerDisplay};
use crate::section::SectionView;
use navigate::navigate;
use pick::CameraSurface;
use tools::{Applied, Outcome, Sketcher};

/// How far a finger may miss a stroke and still pick it, points.
pub const PICK_MARGIN_PT: f64 = 16.0;

/// Seconds after the last navigation or stroke sample during which frames are drawn at half
/// resolution (they come twice as fast).
const INTERACTIVE_S: f64 = 0.35;

/// Seconds per event when the time slider plays.
pub const PLAY_STEP_S: f64 = 0.8;

/// What the time slider shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeMode {
    /// The layers of the first events as they are at the end (the later events hidden).
    Final,
    /// The model as it was right after an event (the later events not yet happened).
    State,
}

/// The view's options besides the camera.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewOptions {
    /// A vertical cut at this x (the block east of it removed).
    pub cut_x: Option<f64>,
    /// A vertical cut at this y (the block south of it removed).
    pub cut_y: Option<f64>,
    /// Exploded view gap, metres (0: off).
    pub exploded_gap_m: f64,
    /// Staircase view.
    pub staircase: bool,
    /// The time slider: show up to this many events (`None`: all).
    pub time: Option<usize>,
    /// What the time slider shows.
    pub time_mode: TimeMode,
    /// The time slider is playing: it last stepped at this time, seconds.
    pub playing: Option<f64>,
    /// Photos behind sections are drawn in the 3D view too (they always are in the section
    /// view).
    pub photos_in_3d: bool,
    /// Rock patterns over the layers' colours.
    pub patterns: bool,
    /// The patterns on the top surface too.
    pub patterns_on_top: bool,
    /// The patterns' joints turned square to dipping beds (else vertical).
    pub patterns_turn: bool,
    /// The top surface coloured by its height.
    pub height_colours: bool,
    /// The map inset: the model from above with the strokes over it, tappable to select.
    pub map_inset: bool,
}

impl Default for ViewOptions {
    fn default() -> Self {
        Self {
            cut_x: None,
            cut_y: None,
            exploded_gap_m: 0.0,
            staircase: false,
            time: None,
            time_mode: TimeMode::Final,
            playing: None,
            photos_in_3d: false,
            patterns: true,
            patterns_on_top: false,
            patterns_turn: true,
            height_colours: false,
            map_inset: true,
        }
    }
}

/// The inferred operator of the last stroke and its runners-up, offered as one-tap choices.
#[derive(Clone, Debug)]
pub struct Alternatives {
    /// The candidates, best first.
    pub candidates: Vec<Candidate>,
    /// The one in effect.
    pub chosen: usize,
    /// Whether the one in effect changed the scene (one undo step).
    changed: bool,
    /// When they were offered, seconds.
    pub since: f64,
}

/// What the editor tells the user.
#[derive(Clone, Debug, PartialEq)]
pub enum Note {
    /// Something done or not needed ("Nothing to undo.").
    Info(String),
    /// A change that was refused, and why.
    Error(String),
}

/// Picking on the CPU: the committed scene's surface as the camera sees it.
#[derive(Debug)]
struct Picking {
    model: Model,
    revision: u64,
    surface: Option<CameraSurface>,
}

/// A recording played into the editor (for demonstrations and the end-to-end test).
#[derive(Debug)]
struct Player {
    recording: Recording,
    next: usize,
    started: f64,
}

/// The ink of the last stroke, kept until a frame with its result is on screen.
#[derive(Debug)]
struct Ink {
    points: Vec<PenPoint>,
    /// The frame request that shows the result (`None` until one is made).
    request: Option<u64>,
}

/// The editor.
#[derive(Debug)]
pub struct Editor {
    /// The document (scene, undo history, layer view, file): read it here, change it through
    /// the editor.
    doc: Document,
    /// When the oldest pen sample not yet asked to be shown came, and the time spent handling
    /// the samples since (see [`Editor::take_pen_timing`]).
    pen_timing: Option<(web_time::Instant, std::time::Duration)>,
    /// The sketching tools.
    pub sketcher: Sketcher,
    /// What other devices sharing the scene are drawing now: shown like this device's own
    /// stroke in progress.
    pub remote_drawings: Vec<EventKind>,
    /// The camera.
    pub camera: Camera,
    /// The box the camera was framed for: a change to another (a terrain imported into an
    /// empty scene, and its undo) frames the new one.
    framed_box: [f64; 3],
    /// Cuts, exploded, staircase, time.
    pub view: ViewOptions,
    /// The section view, when open: strokes are drawn on the section, the camera waits.
    pub section: Option<SectionView>,
    /// The next stroke on the map is a line to open a section along.
    section_line: bool,
    /// The last stroke's operator and its alternatives.
    pub alternatives: Option<Alternatives>,
    /// The interpretation (alternative of the scene) shown beside the open one, if any.
    pub beside: Option<geosketch_core::merge::ItemId>,
    /// The view's size, points.
    pub viewport_pt: [f64; 2],
    /// The time, seconds (from the UI's clock).
    pub now: f64,
    /// Whether a pointer (mouse, pen, finger) is held down this frame: merged changes made
    /// meanwhile are a drag (a slider, a pad), not a click or a typed value.
    pub pointer_down: bool,
    notes: Vec<Note>,
    ink: Option<Ink>,
    picking: Option<Picking>,
    gesture_camera: Camera,
    interacting_until: f64,
    /// Until when a drag's frames may be previewed ([`Editor::previewing`]).
    previewing_until: f64,
    player: Option<Player>,
    /// The annotation tool, when it is on (strokes draw on the model instead of making events).
    annotating: Option<annotate::Annotating>,
    selected_annotation: Option<usize>,
    /// A label was just placed and waits for its text.
    wants_text: bool,
    /// The annotations' places in the view, with what they were computed for.
    placed: Option<(PlacedKey, Vec<annotate::Placed>)>,
    /// The section view's Guide tool, when it is on (strokes guide layers' patterns).
    guiding: Option<guide::Guiding>,
    /// The story the view shows, if any ([`story`]).
    pub story: Option<story::StoryView>,
}

/// What the annotations' places in the view depend on: the scene's revision, the camera, the
/// viewport, the section view and the cuts.
type PlacedKey = (u64, Camera, [f64; 2], Option<SectionView>, annotate::Cuts);

fn camera_for(scene: &Scene, viewport_pt: [f64; 2]) -> Camera {
    Camera::preset(
        Preset::Oblique,
        scene.grid.size_m,
        viewport_pt[0] / viewport_pt[1].max(1.0),
    )
}

/// The committed scene evaluated on the CPU: the picking model brought up to the document.
fn committed_model<'a>(picking: &'a mut Option<Picking>, doc: &Document) -> Option<&'a Model> {
    update_picking(picking, doc);
    picking.as_ref().map(|p| &p.model)
}

/// Brings the picking model up to the document and the surface up to the camera.
fn picking_surface<'a>(
    picking: &'a mut Option<Picking>,
    doc: &Document,
    camera: Camera,
    viewport: [f64; 2],
) -> Option<&'a CameraSurface> {
    update_picking(picking, doc);
    let p = picking.as_mut()?;
    let fresh = p
        .surface
        .as_ref()
        .is_some_and(|s| *s.camera() == camera && s.viewport_pt() == viewport);
    if !fresh {
        p.surface = Some(CameraSurface::new(camera, viewport, &p.model));
    }
    p.surface.as_ref()
}

/// Brings the picking model up to the document (its surface goes when the scene changed).
fn update_picking(picking: &mut Option<Picking>, doc: &Document) {
    let revision = doc.revision();
    if picking.as_ref().is_none_or(|p| p.revision != revision) {
        let scene = doc.scene().clone();
        let model = match picking.take() {
            Some(mut p) if p.model.grid() == &scene.grid => {
                p.model.update(scene).ok().map(|_| p.model)
            }
            _ => Model::new(scene).ok(),
        };
        *picking = model.map(|model| Picking {
            model,
            revision,
            surface: None,
        });
    }
}

impl Editor {
    /// An editor on `doc`.
    pub fn new(doc: Document) -> Editor {
        let viewport_pt = [1000.0, 700.0];
        let camera = camera_for(doc.scene(), viewport_pt);
        let framed_box = doc.scene().grid.size_m;
        Editor {
            doc,
            pen_timing: None,
            sketcher: Sketcher::new(),
            camera,
            framed_box,
            view: ViewOptions::default(),
            section: None,
            section_line: false,
            alternatives: None,
            beside: None,
            remote_drawings: Vec::new(),
            viewport_pt,
            now: 0.0,
            pointer_down: false,
            notes: Vec::new(),
            ink: None,
            picking: None,
            gesture_camera: camera,
            interacting_until: f64::NEG_INFINITY,
            previewing_until: f64::NEG_INFINITY,
            player: None,
            annotating: None,
            selected_annotation: None,
            wants_text: false,
            placed: None,
            guiding: None,
            story: None,
        }
    }

    /// The document.
    pub fn doc(&self) -> &Document {
        &self.doc
    }

    /// The scene being edited.
    pub fn scene(&self) -> &Scene {
        self.doc.scene()
    }

    /// The scene being edited, shared (cheap to keep while the editor changes).
    pub fn shared_scene(&self) -> Arc<Scene> {
        self.doc.shared_scene()
    }

    /// The notes left since the last call, oldest first.
    pub fn take_notes(&mut self) -> Vec<Note> {
        std::mem::take(&mut self.notes)
    }

    fn info(&mut self, text: impl Into<String>) {
        self.notes.push(Note::Info(text.into()));
    }

    fn error(&mut self, text: impl Into<String>) {
        self.notes.push(Note::Error(text.into()));
    }

    /// True while the user is drawing or moving the camera.
    pub fn interacting(&self) -> bool {
        self.now < self.interacting_until || !self.sketcher.router().live_points().is_empty()
    }

    /// Seconds until the interaction settles (0 when it has).
    pub fn settles_in(&self) -> f64 {
        (self.interacting_until - self.now).max(0.0)
    }

    /// Metres per point at the camera's target (along the section in the section view).
    pub fn metres_per_point(&self) -> f64 {
        if let Some(view) = &self.section {
            let r = view.rect(self.viewport_pt, self.scene().grid.size_m[2]);
            return view.section.length_m() / r.w.max(1.0);
        }
        match self.camera.projection {
            Projection::Perspective { fov_y_deg } => {
                2.0 * self.camera.distance_m * (fov_y_deg.to_radians() / 2.0).tan()
                    / self.viewport_pt[1].max(1.0)
            }
            Projection::Orthographic { height_m } => height_m / self.viewport_pt[1].max(1.0),
        }
    }

    /// One pointer sample in the view (positions in points from the view's top left).
    pub fn pointer(&mut self, sample: &Sample) {
        let started = web_time::Instant::now();
        self.handle_pointer(sample);
        let (_, input) = self
            .pen_timing
            .get_or_insert((started, std::time::Duration::ZERO));
        *input += started.elapsed();
    }

    /// When the oldest pen sample since the last call came and how long handling the samples
    /// since took: what a frame asked for now shows, for timing the pen to the screen.
    pub fn take_pen_timing(&mut self) -> Option<(web_time::Instant, std::time::Duration)> {
        self.pen_timing.take()
    }

    fn handle_pointer(&mut self, sample: &Sample) {
        if sample.phase == geosketch_input::Phase::Down {
            // A touch on the view while a story shows takes the view back: what is drawn
            // lands on the scene where the picture shows it.
            self.leave_story_for_the_pen();
            self.gesture_camera = self.camera;
        }
        self.sketcher.pick_margin_m = self.metres_per_point() * PICK_MARGIN_PT;
        let ink = if matches!(sample.phase, geosketch_input::Phase::Up) {
            self.sketcher.router().live_points().to_vec()
        } else {
            Vec::new()
        };
        let surface = match self.section {
            Some(_) => None,
            None => picking_surface(&mut self.picking, &self.doc, self.camera, self.viewport_pt),
        };
        let events = self
            .sketcher
            .route(sample, surface.map(|s| s as &dyn Surface));
        if !self.sketcher.router().live_points().is_empty() {
            self.interacting_until = self.now + INTERACTIVE_S;
        }
        let mut ink = Some(ink);
        for event in events {
            match event {
                RouterEvent::StrokeFinished(stroke) if self.section_line => {
                    self.section_line = false;
                    self.open_section_along(&stroke);
                }
                RouterEvent::StrokeFinished(stroke) if self.guiding.is_some() => {
                    // The guides are drawn over the section at once: no ink waits.
                    self.guide_stroke(&stroke);
                    self.ink = None;
                }
                RouterEvent::StrokeFinished(stroke) if self.annotating.is_some() => {
                    // The overlay draws the result at once: no ink waits for a frame.
                    self.annotate_stroke(&stroke);
                    self.ink = None;
                }
                RouterEvent::StrokeFinished(stroke) => {
                    // The scene is copied only when a stroke may change it.
                    let mut scene = self.doc.scene().clone();
                    let outcome = match self.section {
                        Some(view) => match committed_model(&mut self.picking, &self.doc) {
                            Some(model) => section::finish_stroke(
                                &mut self.sketcher,
                                &view,
                                self.viewport_pt,
                                model,
                                &stroke,
                                &mut scene,
                            ),
                            None => self.sketcher.finish(&stroke, &mut scene),
                        },
                        None => self.sketcher.finish(&stroke, &mut scene),
                    };
                    let ink = ink.take().unwrap_or_default();
                    self.stroke_done(outcome, scene, ink);
                }
                RouterEvent::Undo => self.undo(),
                RouterEvent::Redo => self.redo(),
                RouterEvent::NavigationCancelled => self.camera = self.gesture_camera,
                // The section view is face-on: the camera does not move.
                _ if self.section.is_some() => {}
                nav => self.navigate(&nav),
            }
        }
    }

    /// Opens the section view on `view` (the camera of the block is kept for the way back).
    pub fn open_section(&mut self, mut view: SectionView) {
        // A section at true scale opened from an exaggerated block keeps the block's
        // exaggeration.
        if view.exaggeration == 1.0 {
            view.exaggeration = self.camera.exaggeration();
        }
        self.section = Some(view);
        self.section_line = false;
        self.alternatives = None;
        self.sketcher.section = Some(view.section);
        if !matches!(self.sketcher.context.tool, Tool::Auto | Tool::Fold) {
            self.set_tool(Tool::Auto);
        }
        self.prepare_section_tools();
    }

    /// Back from the section view to the block in 3D, as the camera left it.
    pub fn back_to_block(&mut self) {
        self.section = None;
        self.alternatives = None;
        self.guiding = None;
        self.sketcher.section = None;
        self.sketcher.boundaries.clear();
        self.sketcher.context.section_fault = None;
        if self.sketcher.context.tool == Tool::Fold {
            self.set_tool(Tool::Auto);
        }
    }

    /// Takes the next stroke on the map for a line to open a section along (again: not).
    pub fn draw_section_line(&mut self) {
        self.section_line = !self.section_line;
    }

    /// True while the next stroke opens a section.
    pub fn drawing_section_line(&self) -> bool {
        self.section_line
    }

    /// Opens the section along a stroke drawn on the map, across the whole box.
    fn open_section_along(&mut self, stroke: &geosketch_input::PenStroke) {
        let on_top: Vec<[f64; 2]> = stroke
            .points
            .iter()
            .filter_map(|p| p.hit.filter(|h| h.face == geosketch_input::Face::Top))
            .map(|h| h.pos)
            .collect();
        let size = self.doc.scene().grid.size_m;
        match (on_top.first(), on_top.last()) {
            (Some(&a), Some(&b)) => match SectionView::across(a, b, size) {
                Some(view) => self.open_section(view),
                None => self.info("That line is too short to open a section along."),
            },
            _ => self.info("Draw the section's line on the top of the block."),
        }
    }

    /// Gives the tools the boundaries the section shows now, from the committed scene.
    fn prepare_section_tools(&mut self) {
        let Some(view) = self.section else {
            return;
        };
        if let Some(model) = committed_model(&mut self.picking, &self.doc) {
            self.sketcher.boundaries = section::boundaries(model, &view.section);
        }
    }

    /// Writes the open section, or (in the block view) the side face `face`, as an SVG figure
    /// ([`Editor::svg_figure`]). An existing file is replaced atomically.
    pub fn export_svg(
        &mut self,
        path: &std::path::Path,
        face: geosketch_core::geometry::Face,
    ) -> anyhow::Result<()> {
        use anyhow::Context as _;
        if path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
            != Some("svg")
        {
            anyhow::bail!("a vector figure is an SVG: give the name the .svg extension");
        }
        let svg = self.svg_figure(face)?;
        geosketch_core::file::write_atomic(path, svg.as_bytes())
            .with_context(|| format!("writing {}", path.display()))
    }

    /// The open section, or (in the block view) the side face `face`, as an SVG figure of the
    /// committed scene: the section's vertical exaggeration, the view's patterns, a legend.
    pub fn svg_figure(&mut self, face: geosketch_core::geometry::Face) -> anyhow::Result<String> {
        use anyhow::Context as _;
        use geosketch_core::svg::{SvgOptions, section_svg};
        let size = self.doc.scene().grid.size_m;
        let view = match self.section {
            Some(view) => view,
            None => SectionView::face(face, size).context("only a side face has a section")?,
        };
        let options = SvgOptions {
            exaggeration: view.exaggeration,
            patterns: self.view.patterns,
            ..SvgOptions::default()
        };
        let model = committed_model(&mut self.picking, &self.doc)
            .context("the scene cannot be evaluated")?;
        section_svg(model, &view.section, &options).map_err(anyhow::Error::msg)
    }

    /// The committed model as meshes: as the view shows it (its cuts, exploded gap, hidden
    /// layers and time slider) or whole.
    pub fn model_mesh(
        &mut self,
        as_shown: bool,
    ) -> anyhow::Result<geosketch_core::interchange::mesh::ModelMesh> {
        use anyhow::Context as _;
        use geosketch_core::interchange::mesh::{MeshOptions, model_mesh};
        let view = &self.view;
        let options = if as_shown {
            MeshOptions {
                cut_x: view.cut_x,
                cut_y: view.cut_y,
                exploded_gap_m: view.exploded_gap_m,
                hidden_events: self.doc.layer_view().hidden.clone(),
                visible_events: view.time.filter(|_| view.time_mode == TimeMode::Final),
            }
        } else {
            MeshOptions::default()
        };
        // The time slider's state of the model is a model of its own.
        let earlier = match view.time {
            Some(t) if as_shown && view.time_mode == TimeMode::State => Some(
                Model::new(self.doc.scene().truncated(t))
                    .context("the scene cannot be evaluated")?,
            ),
            _ => None,
        };
        let model = match &earlier {
            Some(m) => m,
            None => committed_model(&mut self.picking, &self.doc)
                .context("the scene cannot be evaluated")?,
        };
        let mesh = model_mesh(model, &options).map_err(anyhow::Error::msg)?;
        if mesh.layers.is_empty() {
            anyhow::bail!("nothing is shown to export");
        }
        Ok(mesh)
    }

    /// Writes the model to `path`, by its extension: a mesh (.glb, .obj with its .mtl beside
    /// it, or .ts, each layer's top) or the model's cells (.vtu, always whole). Returns the
    /// files written.
    pub fn export_model(
        &mut self,
        path: &std::path::Path,
        as_shown: bool,
    ) -> anyhow::Result<Vec<std::path::PathBuf>> {
        use anyhow::Context as _;
        use geosketch_core::interchange::{gltf, obj, tsurf, vtk};
        let extension = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let files: Vec<(std::path::PathBuf, Vec<u8>)> = match extension.as_deref() {
            Some("glb") => {
                let mesh = self.model_mesh(as_shown)?;
                vec![(path.into(), gltf::model_glb(&mesh, self.view.patterns))]
            }
            Some("ts") => vec![(
                path.into(),
                tsurf::model_tsurf(&self.model_mesh(as_shown)?).into_bytes(),
            )],
            Some("obj") => {
                let mtl = path.with_extension("mtl");
                let name = mtl.file_name().map(|n| n.to_string_lossy().into_owned());
                let (text, materials) =
                    obj::model_obj(&self.model_mesh(as_shown)?, &name.unwrap_or_default());
                vec![
                    (mtl, materials.into_bytes()),
                    (path.into(), text.into_bytes()),
                ]
            }
            Some("vtu") => {
                let model = committed_model(&mut self.picking, &self.doc)
                    .context("the scene cannot be evaluated")?;
                vec![(path.into(), vtk::model_vtu(model))]
            }
            _ => anyhow::bail!(
                "a model is .glb (glTF, for Blender and web viewers), .obj, .ts (GOCAD horizons) or .vtu (VTK cells): give the name one of those extensions"
            ),
        };
        for (p, bytes) in &files {
            geosketch_core::file::write_atomic(p, bytes)
                .with_context(|| format!("writing {}", p.display()))?;
        }
        Ok(files.into_iter().map(|f| f.0).collect())
    }

    /// Imports a photo behind the open section, as wide as the section at the photo's aspect
    /// (one undo step). A damaged or unsupported image is an error and changes nothing.
    pub fn import_photo(&mut self, path: &std::path::Path) -> anyhow::Result<()> {
        let view = self.photo_section()?;
        self.place_photo(&view, crate::backdrop::import(path)?)
    }

    /// Imports the bytes of a photo file named `name` (a browser's upload) behind the open
    /// section, as [`Editor::import_photo`] does.
    pub fn import_photo_bytes(&mut self, name: &str, bytes: &[u8]) -> anyhow::Result<()> {
        let view = self.photo_section()?;
        self.place_photo(&view, crate::backdrop::import_bytes(name, bytes)?)
    }

    /// Makes a digital elevation model (an ESRI ASCII grid or a GeoTIFF) the ground: the
    /// scene's first event, everything drawn later deposits on it and erodes it. An empty
    /// scene takes the model's extent for its box; a scene with events keeps its box, the
    /// model's lower-left corner at its south-west corner. One undo step.
    pub fn import_terrain(&mut self, path: &std::path::Path) -> anyhow::Result<()> {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| anyhow::anyhow!("{} names no file", path.display()))?;
        let bytes = std::fs::read(path)
            .map_err(|e| anyhow::anyhow!("{} cannot be read: {e}", path.display()))?;
        self.import_terrain_bytes(&name, &bytes)
    }

    /// Imports the bytes of an elevation model named `name` (a browser's upload), as
    /// [`Editor::import_terrain`] does.
    pub fn import_terrain_bytes(&mut self, name: &str, bytes: &[u8]) -> anyhow::Result<()> {
        use geosketch_core::interchange::dem;
        let read = dem::read_dem(name, bytes).map_err(anyhow::Error::msg)?;
        let report = read.report();
        let mut scene = self.doc.scene().clone();
        if scene.events.is_empty() {
            let [nx, ny] = scene.grid.columns;
            scene.grid = dem::terrain_grid(&read.elevations, nx.max(ny), None)
                .map_err(anyhow::Error::msg)?;
        }
        let scene = dem::with_terrain(&scene, name, read.elevations, "bedrock", None)
            .map_err(anyhow::Error::msg)?;
        if self.change("terrain", scene) {
            self.info(if report.is_empty() {
                format!("{name} is the ground; draw on it.")
            } else {
                format!("{name} is the ground ({report}); draw on it.")
            });
        }
        Ok(())
    }

    /// The open section, which a photo stands behind.
    fn photo_section(&self) -> anyhow::Result<crate::section::SectionView> {
        self.section
            .ok_or_else(|| anyhow::anyhow!("open a section first: photos stand behind a section"))
    }

    fn place_photo(
        &mut self,
        view: &crate::section::SectionView,
        photo: crate::backdrop::Imported,
    ) -> anyhow::Result<()> {
        let backdrop = crate::backdrop::placed(photo, view, self.scene().grid.size_m[2]);
        let name = backdrop.name.clone();
        let mut scene = self.doc.scene().clone();
        scene.backdrops.push(backdrop);
        if self.change("photo", scene) {
            self.info(format!(
                "{name} is behind the section; drag its corners to place it."
            ));
        }
        Ok(())
    }

    /// Changes the backdrop at `index` (its placement, its opacity), merged while a slider or
    /// a corner is dragged.
    pub fn edit_backdrop(
        &mut self,
        index: usize,
        label: &str,
        f: impl FnOnce(&mut geosketch_core::backdrop::Backdrop),
    ) {
        let mut scene = self.doc.scene().clone();
        if let Some(b) = scene.backdrops.get_mut(index) {
            f(b);
            self.change_merged(label, scene);
        }
    }

    /// Removes the backdrop at `index`.
    pub fn remove_backdrop(&mut self, index: usize) {
        let mut scene = self.doc.scene().clone();
        if index < scene.backdrops.len() {
            scene.backdrops.remove(index);
            self.change("remove photo", scene);
        }
    }

    /// The boundaries the section view shows (empty in the block view).
    pub fn section_boundaries(&self) -> &[section::Boundary] {
        &self.sketcher.boundaries
    }

    /// Moves the camera by a navigation gesture.
    pub fn navigate(&mut self, event: &RouterEvent) {
        let frame = camera_for(self.doc.scene(), self.viewport_pt).distance_m;
        if navigate(&mut self.camera, event, self.viewport_pt, frame) {
            self.interacting_until = self.now + INTERACTIVE_S;
        }
    }

    fn stroke_done(&mut self, outcome: Outcome, scene: Scene, ink: Vec<PenPoint>) {
        let label = match (&outcome.applied, outcome.edited) {
            (_, Some(_)) => "redraw",
            _ if outcome.branched.is_some() => "river branch",
            (Some(o), None) => o.name(),
            (None, None) => "stroke",
        };
        let changed = self.change(label, scene);
        if matches!(outcome.applied, Some(Operator::Select { .. })) {
            self.select(outcome.selected);
        } else if outcome.deleted.is_some() {
            self.select(None);
        }
        self.alternatives = (outcome.edited.is_none() && outcome.inference.candidates.len() > 1)
            .then(|| Alternatives {
                candidates: outcome.inference.candidates.clone(),
                chosen: 0,
                changed,
                since: self.now,
            });
        self.ink = Some(Ink {
            points: ink,
            request: None,
        });
    }

    /// The ink to draw: the stroke being drawn, or the last one until its result is on screen.
    pub fn ink_points(&self) -> &[PenPoint] {
        let live = self.sketcher.router().live_points();
        if !live.is_empty() {
            return live;
        }
        match &self.ink {
            Some(ink) => &ink.points,
            None => &[],
        }
    }

    /// A frame was requested as `id`: the first one after a stroke shows its result.
    pub fn frame_requested(&mut self, id: u64) {
        if let Some(ink) = &mut self.ink
            && ink.request.is_none()
            && self.sketcher.router().live_points().is_empty()
        {
            ink.request = Some(id);
        }
    }

    /// The frame answering request `id` is on screen: the ink it replaces goes.
    pub fn frame_shown(&mut self, id: u64) {
        if self
            .ink
            .as_ref()
            .is_some_and(|ink| ink.request.is_some_and(|r| r <= id))
        {
            self.ink = None;
        }
    }

    /// Applies a changed scene as one undoable step; notes a refusal.
    pub fn change(&mut self, label: &str, scene: Scene) -> bool {
        let result = self.doc.change(label, scene);
        self.changed(result)
    }

    /// Like [`Editor::change`], merged with the previous change of the same label (a slider
    /// being dragged makes one undo step).
    pub fn change_merged(&mut self, label: &str, scene: Scene) -> bool {
        let evaluated = !self.doc.scene().evaluates_like(&scene);
        let result = self.doc.change_merged(label, scene);
        let changed = self.changed(result);
        if changed && self.pointer_down {
            // A drag goes on: drawn fast until it stops, and previewed on fewer columns
            // where it changes what is evaluated (a photo or a story dragged does not).
            self.interacting_until = self.now + INTERACTIVE_S;
            if evaluated {
                self.previewing_until = self.interacting_until;
            }
        }
        changed
    }

    /// Ends the merging of changes (a slider was let go).
    pub fn end_merge(&mut self) {
        self.doc.end_merge();
        self.previewing_until = f64::NEG_INFINITY;
    }

    /// True while a drag changes the scene (a slider or a pad moved in the last moments, not
    /// let go): its frames may be evaluated on a coarser grid, and the first frame after it
    /// is evaluated on the scene's own (see [`crate::worker::FrameRequest::preview`]).
    pub fn previewing(&self) -> bool {
        self.now < self.previewing_until
    }

    /// Changes how the layers are shown (visibility, opacity): the one door to the layer
    /// view, so that the change is saved and autosaved.
    pub fn edit_layer_view(&mut self, f: impl FnOnce(&mut LayerDisplay)) {
        self.doc.edit_layer_view(f);
    }

    /// What the document said of a change: follow it up, or note why it was refused.
    fn changed(&mut self, result: anyhow::Result<bool>) -> bool {
        match result {
            Ok(changed) => {
                if changed {
                    self.after_change();
                }
                changed
            }
            Err(e) => {
                self.notes
                    .push(Note::Error(format!("That change was not made: {e:#}")));
                false
            }
        }
    }

    fn after_change(&mut self) {
        let size = self.doc.scene().grid.size_m;
        if size != self.framed_box {
            self.framed_box = size;
            self.set_preset(Preset::Oblique);
        }
        self.prepare_section_tools();
        // The selection and the time slider follow the scene.
        if let Some(uid) = self.sketcher.selected
            && !self.doc.scene().events.iter().any(|e| e.uid == uid)
        {
            self.sketcher.selected = None;
        }
        let n = self.doc.scene().events.len();
        if let Some(t) = self.view.time
            && t > n
        {
            self.view.time = Some(n);
        }
    }

    /// Keeps the scene as it is as a new interpretation named `name` and goes on in it.
    pub fn fork(&mut self, name: &str) {
        match self.doc.fork(name) {
            Ok(()) => {
                self.info(format!(
                    "Forked \"{}\": edits go to it from now on; the one it came from stays as it was.",
                    name.trim()
                ));
                self.merged(true);
            }
            Err(e) => self.error(format!("Cannot fork: {e:#}")),
        }
    }

    /// Shows `beside` (an interpretation other than the open one) beside the view, or none.
    /// The view's width halves or doubles: the camera steps back or in to keep the block as
    /// well framed as it was.
    pub fn set_beside(&mut self, beside: Option<geosketch_core::merge::ItemId>) {
        if beside.is_some() != self.beside.is_some() {
            let aspect = self.viewport_pt[0] / self.viewport_pt[1].max(1.0);
            let to = if beside.is_some() {
                aspect * 0.5
            } else {
                aspect * 2.0
            };
            let size = self.scene().grid.size_m;
            let (before, after) = (
                self.camera.fit_distance(size, aspect),
                self.camera.fit_distance(size, to),
            );
            if before > 0.0 && after.is_finite() {
                self.camera.distance_m *= after / before;
            }
        }
        self.beside = beside;
    }

    /// Opens another interpretation.
    pub fn switch_alternative(&mut self, id: geosketch_core::merge::ItemId) {
        let was = self.doc.copy().open_alternative();
        match self.doc.switch_to(id) {
            Ok(()) => {
                if self.beside == Some(id) {
                    // The two swap sides.
                    self.beside = Some(was);
                }
                self.merged(true);
            }
            Err(e) => self.error(format!("Cannot open that interpretation: {e:#}")),
        }
    }

    /// Renames an interpretation.
    pub fn rename_alternative(&mut self, id: geosketch_core::merge::ItemId, name: &str) {
        if let Err(e) = self.doc.rename_alternative(id, name) {
            self.error(format!("Cannot rename: {e:#}"));
        }
    }

    /// Deletes an interpretation other than the open one.
    pub fn delete_alternative(&mut self, id: geosketch_core::merge::ItemId) {
        match self.doc.delete_alternative(id) {
            Ok(()) => {
                if self.beside == Some(id) {
                    self.set_beside(None);
                }
            }
            Err(e) => self.error(format!("Cannot delete: {e:#}")),
        }
    }

    /// Merges another copy of the scene into the one being edited
    /// ([`Document::merge`]); returns whether the scene changed.
    pub fn merge_copy(&mut self, other: &geosketch_core::merge::Mergeable) -> bool {
        let changed = self.doc.merge(other);
        self.merged(changed)
    }

    /// Merges another copy's edits that this one lacks ([`Document::merge_delta`]); returns
    /// whether the scene changed.
    pub fn merge_delta(&mut self, delta: &[u8]) -> anyhow::Result<bool> {
        let changed = self.doc.merge_delta(delta)?;
        Ok(self.merged(changed))
    }

    fn merged(&mut self, changed: bool) -> bool {
        if changed {
            self.alternatives = None;
            self.after_change();
        }
        changed
    }

    /// Undoes the last change.
    pub fn undo(&mut self) {
        let before = self.doc.shared_scene();
        if self.doc.undo() {
            if *self.doc.scene() == *before {
                self.info("Nothing of that change is left to undo: another copy changed it since.");
            }
            self.alternatives = None;
            self.after_change();
        } else {
            self.info("Nothing to undo.");
        }
    }

    /// Redoes the last undone change.
    pub fn redo(&mut self) {
        if self.doc.redo() {
            self.alternatives = None;
            self.after_change();
        } else {
            self.info("Nothing to redo.");
        }
    }

    /// Takes the `k`-th alternative instead of the operator the stroke was taken for.
    pub fn choose_alternative(&mut self, k: usize) {
        let Some(mut alt) = self.alternatives.take() else {
            return;
        };
        if k >= alt.candidates.len() || k == alt.chosen {
            self.alternatives = Some(alt);
            return;
        }
        if alt.changed {
            self.doc.undo();
        }
        let operator = alt.candidates[k].operator.clone();
        let mut scene = self.doc.scene().clone();
        let applied = self.sketcher.operate(&operator, &mut scene);
        alt.changed = self.change(operator.name(), scene);
        alt.chosen = k;
        match applied {
            Applied::Added(uid) | Applied::Branched(uid) => self.select(Some(uid)),
            Applied::Selected(uid) => self.select(uid),
            _ => self.select(None),
        }
        self.after_change();
        self.alternatives = Some(alt);
    }

    /// The selected event.
    pub fn selected(&self) -> Option<EventUid> {
        self.sketcher.selected
    }

    /// The selected event's curves on the block's top, world metres: its river's paths, its
    /// area's outline (closed), its sequence's keys or its fault's trace, each point at the
    /// height of the surface there, for the view to draw while it is selected so that
    /// over-sketching has a target. None in the section view or without a selection.
    pub fn selected_curves(&mut self) -> Vec<Vec<[f64; 3]>> {
        if self.section.is_some() {
            return Vec::new();
        }
        let Some(uid) = self.selected() else {
            return Vec::new();
        };
        let Some(event) = self.doc.scene().events.iter().find(|e| e.uid == uid) else {
            return Vec::new();
        };
        let on_map = |s: &geosketch_core::stroke::Stroke, closed: bool| {
            let mut c: Vec<[f64; 2]> = s.points.iter().map(|p| [p.x, p.y]).collect();
            if closed && let Some(&first) = c.first() {
                c.push(first);
            }
            c
        };
        let curves: Vec<Vec<[f64; 2]>> = match &event.kind {
            EventKind::River(r) => r.paths.iter().map(|p| on_map(p, false)).collect(),
            EventKind::Area(a) => vec![on_map(&a.contour, true)],
            EventKind::Sequence(s) => s.keys.iter().map(|k| on_map(k, false)).collect(),
            EventKind::Fault(f) => vec![on_map(&f.trace, false)],
            _ => Vec::new(),
        };
        if curves.is_empty() {
            return Vec::new();
        }
        let Some(surface) =
            picking_surface(&mut self.picking, &self.doc, self.camera, self.viewport_pt)
        else {
            return Vec::new();
        };
        curves
            .into_iter()
            .map(|c| {
                c.into_iter()
                    .map(|[x, y]| [x, y, surface.height_at(x, y)])
                    .collect()
            })
            .collect()
    }

    /// The map inset's picture of the scene as it now stands (see [`map::map_image`]);
    /// `None` while the scene cannot be evaluated.
    pub fn map_image(&mut self, longest: usize) -> Option<map::MapImage> {
        committed_model(&mut self.picking, &self.doc).map(|m| map::map_image(m, longest))
    }

    /// Selects an event (or nothing).
    pub fn select(&mut self, uid: Option<EventUid>) {
        self.sketcher.selected = uid;
    }

    /// Chooses a tool.
    pub fn set_tool(&mut self, tool: Tool) {
        self.sketcher.set_tool(tool);
        self.alternatives = None;
        self.annotating = None;
        self.selected_annotation = None;
        self.guiding = None;
    }

    /// Moves the event at `from` (index in time order) to `to`: a change of geological
    /// time order.
    pub fn reorder(&mut self, from: usize, to: usize) {
        let n = self.doc.scene().events.len();
        if from >= n || to >= n || from == to {
            return;
        }
        let mut scene = self.doc.scene().clone();
        let e = scene.events.remove(from);
        scene.events.insert(to, e);
        let label = if to > from {
            "move later"
        } else {
            "move earlier"
        };
        self.change(label, scene);
    }

    /// Deletes an event.
    pub fn delete(&mut self, uid: EventUid) {
        let mut scene = self.doc.scene().clone();
        let Some(index) = scene.index_of(uid) else {
            return;
        };
        scene.remove_event(index);
        if self.change("delete", scene) && self.selected() == Some(uid) {
            self.select(None);
        }
    }

    /// Renames an event (an empty name clears it).
    pub fn rename(&mut self, uid: EventUid, name: &str) {
        let mut scene = self.doc.scene().clone();
        if let Some(e) = scene.events.iter_mut().find(|e| e.uid == uid) {
            let name = name.trim();
            e.name = (!name.is_empty()).then(|| name.to_string());
        }
        self.change("rename", scene);
    }

    /// Edits an event's parameters (merged while a slider is dragged).
    pub fn edit_event(&mut self, uid: EventUid, label: &str, f: impl FnOnce(&mut EventKind)) {
        let mut scene = self.doc.scene().clone();
        if let Some(e) = scene.events.iter_mut().find(|e| e.uid == uid) {
            f(&mut e.kind);
        }
        self.change_merged(label, scene);
    }

    /// Edits the scene outside its events (a material's group, say) as one undo step.
    pub fn edit_scene(&mut self, label: &str, f: impl FnOnce(&mut Scene)) {
        let mut scene = self.doc.scene().clone();
        f(&mut scene);
        self.change(label, scene);
    }

    /// Puts the camera at a preset (leaving the section view).
    pub fn set_preset(&mut self, preset: Preset) {
        if self.section.is_some() {
            self.back_to_block();
        }
        self.camera = Camera::preset_exaggerated(
            preset,
            self.doc.scene().grid.size_m,
            self.viewport_pt[0] / self.viewport_pt[1].max(1.0),
            self.camera.exaggeration,
        );
    }

    /// Plays a recording into the view, as fast as it was recorded.
    pub fn play(&mut self, recording: Recording) {
        if let Some(tool) = recording.header.tool {
            self.set_tool(tool);
        }
        if let Some(mode) = recording.header.mode {
            self.sketcher.set_area_mode(mode);
        }
        if let Some(view) = section::recorded_view(&recording.header) {
            self.open_section(view);
        } else if recording.header.view != "map"
            && let Ok(c) =
                replay::view_camera(&recording.header.view, self.doc.scene(), self.viewport_pt)
        {
            self.back_to_block();
            self.camera = c;
        } else {
            self.set_preset(Preset::Map);
        }
        self.player = Some(Player {
            recording,
            next: 0,
            started: self.now,
        });
    }

    /// True while a recording plays.
    pub fn playing_recording(&self) -> bool {
        self.player.is_some()
    }

    /// Feeds the recording's samples that are due by now.
    fn play_samples(&mut self) {
        let Some(mut player) = self.player.take() else {
            return;
        };
        let t0 = player.recording.samples.first().map_or(0.0, |s| s.t_ms);
        let elapsed_ms = (self.now - player.started) * 1000.0;
        let rec_view = player.recording.header.viewport;
        while let Some(s) = player.recording.samples.get(player.next) {
            if s.t_ms - t0 > elapsed_ms {
                break;
            }
            let mut sample = *s;
            sample.pos = [
                s.pos[0] / rec_view[0] * self.viewport_pt[0],
                s.pos[1] / rec_view[1] * self.viewport_pt[1],
            ];
            sample.t_ms = self.now * 1000.0;
            sample.hit = None;
            self.pointer(&sample);
            player.next += 1;
        }
        if player.next < player.recording.samples.len() {
            self.player = Some(player);
        }
    }

    /// Steps the time slider while it plays.
    fn play_time(&mut self) {
        let Some(last) = self.view.playing else {
            return;
        };
        if self.now - last < PLAY_STEP_S {
            return;
        }
        let n = self.doc.scene().events.len();
        let t = self.view.time.unwrap_or(n);
        if t >= n {
            self.view.playing = None;
            self.view.time = None;
        } else {
            self.view.time = Some(t + 1);
            self.view.playing = Some(self.now);
        }
    }

    /// Once per UI frame at time `now`: plays the recording and the time slider. Returns how
    /// soon (seconds) the editor wants to run again without input, if at all.
    pub fn tick(&mut self, now: f64) -> Option<f64> {
        self.now = now;
        self.play_samples();
        self.play_time();
        // A playing story asks for frames as fast as they come.
        let story = self.play_story_on().then_some(0.0);
        let recording = self.player.is_some().then_some(0.008);
        let slider = self
            .view
            .playing
            .map(|last| PLAY_STEP_S - (self.now - last).min(PLAY_STEP_S));
        [story, recording, slider]
            .into_iter()
            .flatten()
            .reduce(f64::min)
    }

    /// The scene the view shows: the document's, with the stroke being drawn previewed, cut
    /// to the time slider's moment in the true-state mode.
    pub fn shown_scene(&self) -> Arc<Scene> {
        if let Some(at) = self.story_frame() {
            return Arc::new(at.scene);
        }
        let mut preview = self.own_preview();
        if !self.remote_drawings.is_empty() {
            let mut scene = preview.unwrap_or_else(|| self.doc.scene().clone());
            for kind in &self.remote_drawings {
                scene.push(None, kind.clone());
                if scene.validate().is_err() {
                    scene.events.pop();
                }
            }
            preview = Some(scene);
        }
        let truncate = match (self.view.time_mode, self.view.time) {
            (TimeMode::State, Some(t)) => Some(t),
            _ => None,
        };
        match (preview, truncate) {
            (None, None) => self.doc.shared_scene(),
            (Some(mut scene), t) => {
                if let Some(t) = t {
                    scene.events.truncate(t);
                }
                Arc::new(scene)
            }
            (None, Some(t)) => Arc::new(self.doc.scene().truncated(t)),
        }
    }

    /// The event the stroke being drawn would make were the pen lifted now, if it previews
    /// one (for the other devices sharing the scene).
    pub fn preview_event(&self) -> Option<EventKind> {
        let preview = self.own_preview()?;
        (preview.events.len() > self.doc.scene().events.len())
            .then(|| preview.events.last().map(|e| e.kind.clone()))
            .flatten()
    }

    /// The scene with this device's stroke in progress previewed, if it previews anything.
    fn own_preview(&self) -> Option<Scene> {
        match &self.section {
            _ if self.annotating.is_some() || self.guiding.is_some() => None,
            None => self.sketcher.preview(self.doc.scene()),
            Some(view) => {
                let (height, viewport) = (self.doc.scene().grid.size_m[2], self.viewport_pt);
                let to_section = |p: [f64; 2]| view.to_section(p, viewport, height);
                let boundaries: Vec<Vec<[f64; 2]>> = Vec::new();
                let frame = SectionFrame {
                    section: view.section,
                    height_m: height,
                    exaggeration: view.exaggeration,
                    to_section: &to_section,
                    boundaries: &boundaries,
                };
                self.sketcher.preview_on_section(self.doc.scene(), &frame)
            }
        }
    }

    /// Replaces the document (a file opened, a new sketch, a recovered session): the
    /// selection, the alternatives and the view start afresh; the camera too for another box.
    pub fn replace_document(&mut self, doc: Document) {
        let same_box = doc.scene().grid == self.doc.scene().grid;
        self.doc = doc;
        self.picking = None;
        self.alternatives = None;
        self.select(None);
        self.view = ViewOptions::default();
        self.story = None;
        self.back_to_block();
        if !same_box {
            self.set_preset(Preset::Oblique);
        }
        self.framed_box = self.doc.scene().grid.size_m;
    }

    /// Saves to the document's file; `Ok(false)` when it has none yet.
    pub fn save(&mut self) -> anyhow::Result<bool> {
        self.doc.save()
    }

    /// The scene was written elsewhere as the file `name` ([`Document::written_to`]).
    pub fn written_to(&mut self, name: &std::path::Path, changed: bool) {
        self.doc.written_to(name, changed);
    }

    /// Saves as `path` (.gsk or .json), which becomes the document's file.
    pub fn save_as(&mut self, path: &std::path::Path) -> anyhow::Result<()> {
        self.doc.save_as(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geosketch_core::geometry::Face;

    /// The figure's title: where its section runs.
    fn title(svg: &str) -> &str {
        let start = svg.find("<title>").expect("a title") + "<title>".len();
        &svg[start..start + svg[start..].find("</title>").expect("its end")]
    }

    #[test]
    fn the_figure_is_the_open_section_else_the_face_asked_for() {
        let mut editor = Editor::new(Document::new(crate::shell::example_scene(), None));
        let [lx, ly, _] = editor.scene().grid.size_m;
        let south = editor.svg_figure(Face::South).unwrap();
        let east = editor.svg_figure(Face::East).unwrap();
        assert!(south.starts_with("<?xml") && south.trim_end().ends_with("</svg>"));
        assert!(
            title(&south).contains(&format!("(0, 0) to ({lx}, 0)")),
            "{}",
            title(&south)
        );
        assert!(
            title(&east).contains(&format!("({lx}, 0) to ({lx}, {ly})")),
            "{}",
            title(&east)
        );
        assert!(
            editor.svg_figure(Face::Top).is_err(),
            "the top is no section"
        );
        // An open section is drawn whatever face is asked for.
        editor.section = SectionView::face(Face::North, editor.scene().grid.size_m);
        let open = editor.svg_figure(Face::South).unwrap();
        assert!(
            title(&open).contains(&format!("({lx}, {ly}) to (0, {ly})")),
            "{}",
            title(&open)
        );
        // The file holds the figure; a name that is not an SVG's is refused and writes nothing.
        let dir = std::env::temp_dir().join(format!("geosketch-figure-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        editor.export_svg(&dir.join("a.svg"), Face::South).unwrap();
        assert_eq!(std::fs::read_to_string(dir.join("a.svg")).unwrap(), open);
        assert!(editor.export_svg(&dir.join("a.png"), Face::South).is_err());
        assert!(!dir.join("a.png").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
