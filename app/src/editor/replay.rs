//! `geosketch replay`: a recording's samples through the same tools the app uses.

use anyhow::{Context as _, bail};
use geosketch_core::{Model, Scene};
use geosketch_input::{MapSurface, Recording, RouterEvent, Surface};

use crate::camera::{Camera, FOV_Y_DEG, Preset, Projection};
use crate::editor::navigate::navigate;
use crate::editor::pick::CameraSurface;
use crate::editor::tools::{Outcome, Sketcher, ToolEvent};

/// What a replay did, stroke by stroke.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReplayLog {
    /// One entry per finished stroke.
    pub outcomes: Vec<Outcome>,
    /// Navigation gestures seen (orbit, pan, zoom, twist).
    pub navigation: usize,
    /// Undo and redo gestures seen.
    pub history: usize,
}

/// The camera a recording's view names: a preset or `AZIMUTH_DEG,ELEVATION_DEG,DISTANCE`.
pub fn view_camera(view: &str, scene: &Scene, viewport_pt: [f64; 2]) -> anyhow::Result<Camera> {
    let [lx, ly, lz] = scene.grid.size_m;
    let aspect = viewport_pt[0] / viewport_pt[1];
    if let Some(preset) = Preset::from_name(view) {
        return Ok(Camera::preset(preset, scene.grid.size_m, aspect));
    }
    let numbers: Option<Vec<f64>> = view.split(',').map(|p| p.trim().parse().ok()).collect();
    match numbers.as_deref() {
        Some([az, el, dist]) if (-90.0..=90.0).contains(el) && *dist > 0.0 => Ok(Camera {
            azimuth_deg: *az,
            elevation_deg: *el,
            distance_m: *dist,
            target: [lx / 2.0, ly / 2.0, lz * 0.4],
            projection: Projection::Perspective {
                fov_y_deg: FOV_Y_DEG,
            },
            exaggeration: 1.0,
        }),
        _ => bail!(
            "the view {view:?} is not map, oblique, south, east or AZIMUTH_DEG,ELEVATION_DEG,DISTANCE"
        ),
    }
}

/// Replays a recording drawn in the section view: every stroke on the section, the boundaries
/// it shows evaluated after each change.
fn replay_on_section(
    recording: &Recording,
    view: &crate::section::SectionView,
    mut scene: Scene,
    mut sketcher: Sketcher,
) -> anyhow::Result<(Scene, ReplayLog)> {
    let viewport = recording.header.viewport;
    let mut log = ReplayLog::default();
    let mut model = Model::new(scene.clone()).context("evaluating the scene")?;
    let r = view.rect(viewport, scene.grid.size_m[2]);
    sketcher.pick_margin_m = view.section.length_m() / r.w.max(1.0) * crate::editor::PICK_MARGIN_PT;
    for sample in &recording.samples {
        for event in sketcher.route(sample, None) {
            match event {
                RouterEvent::StrokeFinished(stroke) => {
                    let before = scene.clone();
                    let outcome = crate::editor::section::finish_stroke(
                        &mut sketcher,
                        view,
                        viewport,
                        &model,
                        &stroke,
                        &mut scene,
                    );
                    log.outcomes.push(outcome);
                    if scene != before {
                        model
                            .update(scene.clone())
                            .context("evaluating the scene")?;
                    }
                }
                RouterEvent::Undo | RouterEvent::Redo => log.history += 1,
                RouterEvent::Hover { .. } => {}
                _ => log.navigation += 1,
            }
        }
    }
    Ok((scene, log))
}

/// Replays a recording onto `scene` with the tool its header names.
pub fn replay(recording: &Recording, mut scene: Scene) -> anyhow::Result<(Scene, ReplayLog)> {
    let header = &recording.header;
    let viewport = header.viewport;
    let mut sketcher = Sketcher::new();
    sketcher.set_tool(header.tool.unwrap_or(geosketch_input::Tool::Auto));
    if let Some(mode) = header.mode {
        sketcher.set_area_mode(mode);
    }
    let mut log = ReplayLog::default();
    if let Some(view) = crate::editor::section::recorded_view(header) {
        return replay_on_section(recording, &view, scene, sketcher);
    }
    let map = (header.view == "map").then_some(MapSurface {
        viewport_pt: viewport,
        box_m: [scene.grid.size_m[0], scene.grid.size_m[1]],
    });
    let mut model = Model::new(scene.clone()).context("evaluating the scene")?;
    let mut camera = match &map {
        Some(_) => None,
        None => Some(view_camera(&header.view, &scene, viewport)?),
    };
    let frame = camera.map_or(1.0, |c| c.distance_m);
    let mut picker = camera.map(|c| CameraSurface::new(c, viewport, &model));
    for sample in &recording.samples {
        let surface: Option<&dyn Surface> = match (&map, &picker) {
            (Some(m), _) => Some(m),
            (None, Some(p)) => Some(p),
            _ => None,
        };
        let before = scene.events.len();
        let events = sketcher.handle(sample, surface, &mut scene);
        let mut moved = false;
        for event in events {
            match event {
                ToolEvent::Stroke(outcome) => log.outcomes.push(*outcome),
                ToolEvent::Navigation(RouterEvent::Undo | RouterEvent::Redo) => log.history += 1,
                ToolEvent::Navigation(nav) => {
                    if let Some(c) = camera.as_mut()
                        && navigate(c, &nav, viewport, frame)
                    {
                        log.navigation += 1;
                        moved = true;
                    } else if map.is_some() && !matches!(nav, RouterEvent::Hover { .. }) {
                        log.navigation += 1;
                    }
                }
            }
        }
        // Picking follows the scene and the camera.
        if scene.events.len() != before || moved {
            if scene.events.len() != before {
                model
                    .update(scene.clone())
                    .context("evaluating the scene")?;
            }
            if let Some(c) = camera {
                picker = Some(CameraSurface::new(c, viewport, &model));
            }
        }
    }
    Ok((scene, log))
}
