//! Shared helpers for the workspace-level tests: random scenes and random edits for property
//! tests, and the paths of the example scenes.
//!
//! Scenes are generated in unit coordinates and scaled to a random box, so every strategy
//! works for any grid. Points reach a little outside the box, as real strokes do.

use std::path::PathBuf;
use std::sync::Arc;

use geosketch_core::compaction::{Compaction, CompactionMode};
use geosketch_core::event::{
    Area, AreaParams, EventKind, Fault, Fold, Horizon, HorizonRule, Layer, River, RiverParams, Sea,
    Sequence, SequenceTemplate, Terrain,
};
use geosketch_core::interchange::Raster;
use geosketch_core::section::{Section, SectionCurve, SectionSurface};
use geosketch_core::stroke::{Stroke, StrokePoint};
use geosketch_core::{Grid, Lithology, Material, MaterialId, Rgb, Scene};
use proptest::prelude::*;

/// The files a scene's JSON names beside it, made from the scene: each terrain's elevation
/// model, as a save writes it.
pub fn files_beside(scene: &Scene) -> impl FnMut(&str) -> Result<Vec<u8>, String> + '_ {
    move |name| {
        scene
            .events
            .iter()
            .find_map(|e| match &e.kind {
                EventKind::Terrain(t) if t.dem == name => Some(
                    geosketch_core::interchange::dem::dem_bytes(name, &t.elevations),
                ),
                _ => None,
            })
            .unwrap_or_else(|| Err(format!("no file {name:?} beside the scene")))
    }
}

/// Whether the scene has a terrain (whose elevation model scene JSON names beside it).
pub fn has_terrain(scene: &Scene) -> bool {
    scene
        .events
        .iter()
        .any(|e| matches!(e.kind, EventKind::Terrain(_)))
}

/// The repository's root folder.
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(PathBuf::from)
        .unwrap_or_default()
}

/// Whether `back` is `original` as `.gsk` stores it: the same in everything but the drawn
/// points, which are rounded to the millimetre and to a 1024th of pressure
/// ([`geosketch_core::compact`]); `Err` says what differs.
pub fn stored_as(original: &Scene, back: &Scene) -> Result<(), String> {
    use geosketch_core::compact::{POSITION_QUANTUM_M, PRESSURE_STEPS, PointList, point_lists};
    let (mut a, mut b) = (original.clone(), back.clone());
    let flat = |events: &mut [geosketch_core::Event]| -> Vec<[f64; 3]> {
        let mut out = Vec::new();
        for list in point_lists(events) {
            match list {
                PointList::Stroke(p) => {
                    out.extend(p.iter().map(|p| [p.x, p.y, p.pressure.unwrap_or(-1.0)]));
                    p.clear();
                }
                PointList::Curve(p) => {
                    out.extend(p.iter().map(|p| [p[0], p[1], -1.0]));
                    p.clear();
                }
            }
        }
        out
    };
    let (pa, pb) = (flat(&mut a.events), flat(&mut b.events));
    if a != b {
        return Err(format!("not only the points differ:\n{a:?}\n{b:?}"));
    }
    if pa.len() != pb.len() {
        return Err(format!("{} points, read back {}", pa.len(), pb.len()));
    }
    for (p, q) in pa.iter().zip(&pb) {
        let position = 0.5 * POSITION_QUANTUM_M + 1e-9;
        let pressure_ok = if p[2] < 0.0 {
            q[2] < 0.0
        } else {
            (p[2] - q[2]).abs() <= 0.5 / PRESSURE_STEPS + 1e-12
        };
        if (p[0] - q[0]).abs() > position || (p[1] - q[1]).abs() > position || !pressure_ok {
            return Err(format!("{p:?} read back as {q:?}"));
        }
    }
    Ok(())
}

/// Every example scene in `assets/scenes`, sorted by name.
pub fn example_scenes() -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(repo_root().join("assets/scenes"))
        .map(|dir| {
            dir.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "json"))
                .collect()
        })
        .unwrap_or_default();
    out.sort();
    out
}

/// The materials of generated scenes: three sediments and water (index 2), from the app's
/// palette.
pub fn materials() -> Vec<Material> {
    geosketch_core::material::palette_of(&["sandstone", "shale", "water", "conglomerate"])
}

/// A point in unit coordinates with optional pressure.
pub type UnitPoint = (f64, f64, Option<f64>);

/// An event in unit coordinates, turned into a real one by [`EventSpec::build`].
#[derive(Clone, Debug)]
pub enum EventSpec {
    /// A constant layer: thickness as a fraction of the box height, material.
    Layer(f64, u32),
    /// A river: paths, width and depth as fractions, fill.
    River(Vec<Vec<UnitPoint>>, f64, f64, Option<u32>),
    /// An area: contour, height fraction (signed), material index.
    Area(Vec<UnitPoint>, f64, u32, bool),
    /// A sequence of rivers or areas.
    Sequence(Vec<Vec<UnitPoint>>, u32, bool, f64, u32, bool),
    /// Sea level as a fraction of the box height.
    Sea(f64),
    /// A fault: trace, profile `(distance, z)` as fractions of the box width and height,
    /// slip as fractions of the box, taper.
    Fault(Vec<UnitPoint>, Vec<(f64, f64)>, (f64, f64), bool),
    /// A horizon: sections (ends in unit map coordinates, curve points as fractions of the
    /// section's length and the box height), the rule (0 deposit, 1 erode, 2 both), material.
    Horizon(Vec<UnitSection>, u8, u32),
    /// A fold: displacement curves on sections (their `z` a fraction of the box height, from
    /// -0.3 to 0.3).
    Fold(Vec<UnitSection>),
    /// A terrain: its columns, its elevations as fractions of the box height (row by row from
    /// the north), how much of the box's width and depth it spans, its datum (a fraction of
    /// the box height) and material.
    Terrain(usize, Vec<f64>, f64, f64, u32),
}

/// A random terrain of up to 6 x 6 cells, spanning half the box to more than all of it.
pub fn arb_terrain() -> impl Strategy<Value = EventSpec> {
    (
        1usize..=6,
        prop::collection::vec(0.0f64..0.6, 1..=36),
        0.5f64..1.5,
        -0.1f64..0.2,
        0u32..4,
    )
        .prop_map(|(ncols, values, span, datum, m)| {
            EventSpec::Terrain(ncols, values, span, datum, m)
        })
}

/// A section in unit coordinates: its ends and its curve's `(s, z)` points as fractions.
pub type UnitSection = ((f64, f64), (f64, f64), Vec<(f64, f64)>);

/// A random horizon on one to three sections.
pub fn arb_horizon() -> impl Strategy<Value = EventSpec> {
    (
        prop::collection::vec(arb_unit_section(0.0..0.6), 1..=3),
        0u8..3,
        0u32..4,
    )
        .prop_map(|(sections, rule, m)| EventSpec::Horizon(sections, rule, m))
}

/// A random fold on one to three sections.
pub fn arb_fold() -> impl Strategy<Value = EventSpec> {
    prop::collection::vec(arb_unit_section(-0.3..0.3), 1..=3).prop_map(EventSpec::Fold)
}

/// A section across (or near) the box with a curve of `z` in `z` (fractions).
fn arb_unit_section(z: std::ops::Range<f64>) -> impl Strategy<Value = UnitSection> {
    (
        (-0.1f64..1.1, -0.1f64..1.1),
        (-0.1f64..1.1, -0.1f64..1.1),
        prop::collection::vec((0.05f64..0.5, z), 1..=5),
    )
        .prop_map(|(a, b, steps)| {
            let mut s = -0.2;
            let curve = steps
                .into_iter()
                .map(|(ds, z)| {
                    s += ds;
                    (s, z)
                })
                .collect();
            (a, b, curve)
        })
}

fn arb_point() -> impl Strategy<Value = UnitPoint> {
    (
        -0.1f64..1.1,
        -0.1f64..1.1,
        prop_oneof![Just(None), (0.0f64..=1.0).prop_map(Some)],
    )
}

fn arb_path(min: usize, max: usize) -> impl Strategy<Value = Vec<UnitPoint>> {
    prop::collection::vec(arb_point(), min..=max)
}

/// A random fault: a trace across the box, a monotone-distance profile that may dip either
/// way or bend (listric), a slip of up to a fifth of the box, tapered or not.
pub fn arb_fault() -> impl Strategy<Value = EventSpec> {
    (
        arb_path(2, 5),
        prop::collection::vec((0.02f64..0.4, -0.5f64..1.2), 2..=5),
        (-0.2f64..0.2, -0.2f64..0.2),
        any::<bool>(),
    )
        .prop_map(|(trace, steps, slip, taper)| {
            // Distances from -0.5 of the box upwards in random steps.
            let mut d = -0.5;
            let profile = steps
                .into_iter()
                .map(|(step, z)| {
                    d += step;
                    (d, z)
                })
                .collect();
            EventSpec::Fault(trace, profile, slip, taper)
        })
}

/// A random event, faults included.
pub fn arb_event_with_faults() -> impl Strategy<Value = EventSpec> {
    prop_oneof![4 => arb_event(), 1 => arb_fault()]
}

/// A random event, faults, horizons and folds drawn on sections and terrains included.
pub fn arb_event_with_sections() -> impl Strategy<Value = EventSpec> {
    prop_oneof![
        4 => arb_event(),
        1 => arb_fault(),
        1 => arb_horizon(),
        1 => arb_fold(),
        1 => arb_terrain()
    ]
}

/// A random event.
pub fn arb_event() -> impl Strategy<Value = EventSpec> {
    prop_oneof![
        (0.01f64..0.2, 0u32..4).prop_map(|(t, m)| EventSpec::Layer(t, m)),
        (
            prop::collection::vec(arb_path(2, 6), 1..=3),
            0.01f64..0.3,
            0.0f64..0.2,
            prop_oneof![Just(None), (0u32..4).prop_map(Some)],
        )
            .prop_map(|(p, w, d, f)| EventSpec::River(p, w, d, f)),
        (arb_path(3, 8), -0.3f64..0.3, 0u32..4, any::<bool>())
            .prop_map(|(p, h, m, fill)| EventSpec::Area(p, h, m, fill)),
        (
            prop::collection::vec(arb_path(3, 6), 2..=3),
            0u32..3,
            any::<bool>(),
            -0.2f64..0.2,
            0u32..4,
            any::<bool>(),
        )
            .prop_map(|(k, s, river, h, m, ramp)| EventSpec::Sequence(k, s, river, h, m, ramp)),
        (0.0f64..1.2).prop_map(EventSpec::Sea),
    ]
}

/// A random grid: from a single tile to several, with partial tiles at the edges.
pub fn arb_grid() -> impl Strategy<Value = Grid> {
    (
        8u32..=100,
        8u32..=100,
        100.0f64..2000.0,
        100.0f64..2000.0,
        50.0f64..500.0,
    )
        .prop_map(|(nx, ny, lx, ly, lz)| Grid {
            columns: [nx, ny],
            size_m: [lx, ly, lz],
        })
}

/// A random valid scene with faults among its events and, half the time, compaction.
pub fn arb_scene_with_faults() -> impl Strategy<Value = Scene> {
    arb_scene_of(arb_event_with_faults().boxed())
}

/// Like [`arb_scene_with_faults`], with horizons drawn on sections among the events.
pub fn arb_scene_with_sections() -> impl Strategy<Value = Scene> {
    arb_scene_of(arb_event_with_sections().boxed())
}

fn arb_scene_of(events: BoxedStrategy<EventSpec>) -> impl Strategy<Value = Scene> {
    (
        arb_grid(),
        prop::collection::vec(events, 0..8),
        prop_oneof![
            Just(None),
            (0.5f64..3.0, any::<bool>()).prop_map(|(strength, elastic)| Some(Compaction {
                strength,
                mode: if elastic {
                    CompactionMode::Elastic
                } else {
                    CompactionMode::Irreversible
                },
            })),
        ],
    )
        .prop_map(|(grid, specs, compaction)| {
            let mut scene = Scene::new(grid, materials());
            scene.compaction = compaction;
            for spec in specs {
                if let Some(kind) = spec.build(&grid) {
                    scene.push(None, kind);
                }
            }
            scene
        })
}

/// A random valid scene.
pub fn arb_scene() -> impl Strategy<Value = Scene> {
    (arb_grid(), prop::collection::vec(arb_event(), 0..8)).prop_map(|(grid, specs)| {
        let mut scene = Scene::new(grid, materials());
        for spec in specs {
            if let Some(kind) = spec.build(&grid) {
                scene.push(None, kind);
            }
        }
        scene
    })
}

fn stroke(grid: &Grid, points: &[UnitPoint]) -> Stroke {
    let [lx, ly, _] = grid.size_m;
    Stroke::new(
        points
            .iter()
            .map(|&(x, y, p)| StrokePoint {
                x: x * lx,
                y: y * ly,
                pressure: p,
            })
            .collect(),
    )
}

fn valid_open(s: &Stroke) -> bool {
    s.len() >= 2 && s.length_m(false) > 0.0
}

fn valid_closed(s: &Stroke) -> bool {
    s.len() >= 3 && s.signed_area() != 0.0
}

impl EventSpec {
    /// The event on `grid`, or `None` when the random draw made a degenerate stroke.
    pub fn build(&self, grid: &Grid) -> Option<EventKind> {
        let lz = grid.size_m[2];
        let width = grid.size_m[0].min(grid.size_m[1]);
        let area_params = |h: f64, m: u32, fill: bool| {
            let h = if h == 0.0 { 0.01 } else { h } * lz;
            if h > 0.0 {
                AreaParams {
                    height_m: h,
                    material: Some(MaterialId(m)),
                    fill: None,
                }
            } else {
                AreaParams {
                    height_m: h,
                    material: None,
                    fill: fill.then_some(MaterialId(m)),
                }
            }
        };
        Some(match self {
            EventSpec::Layer(t, m) => EventKind::Layer(Layer {
                thickness_m: t * lz,
                material: MaterialId(*m),
            }),
            EventSpec::River(paths, w, d, fill) => {
                let paths: Vec<Stroke> = paths.iter().map(|p| stroke(grid, p)).collect();
                if !paths.iter().all(valid_open) {
                    return None;
                }
                EventKind::River(River {
                    paths,
                    params: RiverParams {
                        width_m: w * width,
                        depth_m: d * lz,
                        fill: fill.map(MaterialId),
                    },
                })
            }
            EventSpec::Area(path, h, m, fill) => {
                let contour = stroke(grid, path);
                if !valid_closed(&contour) {
                    return None;
                }
                EventKind::Area(Area {
                    contour,
                    params: area_params(*h, *m, *fill),
                })
            }
            EventSpec::Sequence(keys, steps, river, h, m, ramp) => {
                let keys: Vec<Stroke> = keys.iter().map(|k| stroke(grid, k)).collect();
                let template = if *river {
                    if !keys.iter().all(valid_open) {
                        return None;
                    }
                    SequenceTemplate::River(RiverParams {
                        width_m: (0.02 + h.abs()) * width,
                        depth_m: h.abs() * lz,
                        fill: Some(MaterialId(*m)),
                    })
                } else {
                    if !keys.iter().all(valid_closed) {
                        return None;
                    }
                    SequenceTemplate::Area(area_params(*h, *m, true))
                };
                EventKind::Sequence(Sequence {
                    keys,
                    steps: *steps,
                    template,
                    ramp: if *ramp {
                        vec![Rgb([120, 80, 40]), Rgb([240, 220, 160])]
                    } else {
                        vec![]
                    },
                })
            }
            EventSpec::Sea(level) => EventKind::Sea(Sea {
                level_m: level * lz,
            }),
            EventSpec::Fault(trace, profile, (sx, sy), taper) => {
                let trace = stroke(grid, trace);
                if !valid_open(&trace) {
                    return None;
                }
                EventKind::Fault(Fault {
                    trace,
                    profile: profile.iter().map(|&(d, z)| [d * width, z * lz]).collect(),
                    slip_m: [sx * grid.size_m[0], sy * grid.size_m[1]],
                    taper: *taper,
                })
            }
            EventSpec::Terrain(ncols, values, span, datum, m) => {
                let ncols = (*ncols).min(values.len());
                let nrows = values.len() / ncols;
                let elevations = Raster {
                    ncols,
                    nrows,
                    corner: [431_000.0, 5_120_000.0],
                    cell: [
                        grid.size_m[0] * span / ncols as f64,
                        grid.size_m[1] * span / nrows as f64,
                    ],
                    // To the millimetre, as an ESRI ASCII grid keeps them exactly.
                    values: values[..ncols * nrows]
                        .iter()
                        .map(|v| (v * lz * 1000.0).round() / 1000.0)
                        .collect(),
                };
                // Named by what it holds, so that two terrains of one scene share a name
                // only when they share their elevations (as they must in scene JSON).
                let fnv = format!("{elevations:?}")
                    .bytes()
                    .fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
                        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
                    });
                EventKind::Terrain(Terrain {
                    dem: format!("terrain-{fnv:016x}.asc"),
                    elevations: Arc::new(elevations),
                    datum_m: datum * lz,
                    material: MaterialId(*m),
                })
            }
            EventSpec::Fold(sections) => EventKind::Fold(Fold {
                sections: section_curves(grid, sections)?,
            }),
            EventSpec::Horizon(sections, rule, m) => {
                let sections = section_curves(grid, sections)?;
                let rule = match rule {
                    0 => HorizonRule::Deposit,
                    1 => HorizonRule::Erode,
                    _ => HorizonRule::Both,
                };
                EventKind::Horizon(Horizon {
                    sections,
                    rule,
                    material: (rule != HorizonRule::Erode).then_some(MaterialId(*m)),
                })
            }
        })
    }
}

/// Curves on sections from unit coordinates; `None` when they make no surface (a section too
/// short, two on one line).
fn section_curves(grid: &Grid, sections: &[UnitSection]) -> Option<Vec<SectionCurve>> {
    let [lx, ly, lz] = grid.size_m;
    let sections: Vec<SectionCurve> = sections
        .iter()
        .map(|&((ax, ay), (bx, by), ref curve)| {
            let section = Section {
                from: [ax * lx, ay * ly],
                to: [bx * lx, by * ly],
            };
            let length = section.length_m();
            SectionCurve {
                section,
                curve: curve.iter().map(|&(s, z)| [s * length, z * lz]).collect(),
            }
        })
        .collect();
    SectionSurface::new(&sections).ok().map(|_| sections)
}

/// An edit of a scene, with indices taken modulo what the scene has.
#[derive(Clone, Debug)]
pub enum Edit {
    /// Insert a new event at a position.
    Insert(usize, EventSpec),
    /// Delete an event.
    Delete(usize),
    /// Replace an event by a different one (same identity).
    Replace(usize, EventSpec),
    /// Move an event to another place in time order.
    Move(usize, usize),
    /// Extend a river's path by one point (the live preview of a river being drawn).
    Extend(usize, UnitPoint),
    /// Move one vertex of an event's stroke.
    Nudge(usize, usize, f64, f64),
    /// Scale an event's main parameter.
    Scale(usize, f64),
    /// Turn a material into water or water into sandstone.
    ToggleWater(usize),
    /// Set how the scene compacts (strength, elastic), or turn compaction off.
    Compact(Option<(f64, bool)>),
}

/// A random edit that may insert faults too.
pub fn arb_edit_with_faults() -> impl Strategy<Value = Edit> {
    prop_oneof![
        1 => (any::<usize>(), arb_fault()).prop_map(|(i, e)| Edit::Insert(i, e)),
        1 => (any::<usize>(), arb_fault()).prop_map(|(i, e)| Edit::Replace(i, e)),
        6 => arb_edit(),
    ]
}

/// A random edit that may insert or replace faults and horizons.
pub fn arb_edit_with_sections() -> impl Strategy<Value = Edit> {
    prop_oneof![
        1 => (any::<usize>(), arb_horizon()).prop_map(|(i, e)| Edit::Insert(i, e)),
        1 => (any::<usize>(), arb_horizon()).prop_map(|(i, e)| Edit::Replace(i, e)),
        1 => (any::<usize>(), arb_fold()).prop_map(|(i, e)| Edit::Insert(i, e)),
        6 => arb_edit_with_faults(),
    ]
}

/// A random edit.
pub fn arb_edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), arb_event()).prop_map(|(i, e)| Edit::Insert(i, e)),
        any::<usize>().prop_map(Edit::Delete),
        (any::<usize>(), arb_event()).prop_map(|(i, e)| Edit::Replace(i, e)),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::Move(a, b)),
        (any::<usize>(), arb_point()).prop_map(|(i, p)| Edit::Extend(i, p)),
        (any::<usize>(), any::<usize>(), -0.1f64..0.1, -0.1f64..0.1)
            .prop_map(|(i, v, dx, dy)| Edit::Nudge(i, v, dx, dy)),
        (any::<usize>(), 0.5f64..2.0).prop_map(|(i, f)| Edit::Scale(i, f)),
        any::<usize>().prop_map(Edit::ToggleWater),
        prop::option::of((0.5f64..3.0, any::<bool>())).prop_map(Edit::Compact),
    ]
}

/// Applies an edit; edits that would make the scene invalid are skipped.
pub fn apply_edit(scene: &mut Scene, edit: &Edit) {
    let grid = scene.grid;
    let n = scene.events.len();
    let before = scene.clone();
    match edit {
        Edit::Insert(i, spec) => {
            if let Some(kind) = spec.build(&grid) {
                scene.insert(i % (n + 1), None, kind);
            }
        }
        Edit::Delete(i) if n > 0 => {
            scene.events.remove(i % n);
        }
        Edit::Replace(i, spec) if n > 0 => {
            if let Some(kind) = spec.build(&grid) {
                scene.events[i % n].kind = kind;
            }
        }
        Edit::Move(a, b) if n > 0 => {
            let e = scene.events.remove(a % n);
            scene.events.insert(b % n, e);
        }
        Edit::Extend(i, p) if n > 0 => {
            if let EventKind::River(r) = &mut scene.events[i % n].kind {
                let [lx, ly, _] = grid.size_m;
                r.paths[0].points.push(StrokePoint {
                    x: p.0 * lx,
                    y: p.1 * ly,
                    pressure: p.2,
                });
            }
        }
        Edit::Nudge(i, v, dx, dy) if n > 0 => {
            let [lx, ly, _] = grid.size_m;
            let nudge = |s: &mut Stroke| {
                let k = v % s.points.len();
                s.points[k].x += dx * lx;
                s.points[k].y += dy * ly;
            };
            match &mut scene.events[i % n].kind {
                EventKind::River(r) => {
                    let k = v % r.paths.len();
                    nudge(&mut r.paths[k]);
                }
                EventKind::Area(a) => nudge(&mut a.contour),
                EventKind::Fault(f) => nudge(&mut f.trace),
                EventKind::Sequence(s) => {
                    let k = v % s.keys.len();
                    nudge(&mut s.keys[k]);
                }
                _ => {}
            }
        }
        Edit::Scale(i, f) if n > 0 => match &mut scene.events[i % n].kind {
            EventKind::Layer(l) => l.thickness_m *= f,
            EventKind::River(r) => r.params.depth_m *= f,
            EventKind::Area(a) => a.params.height_m *= f,
            EventKind::Sequence(s) => s.steps = ((f64::from(s.steps) * f) as u32).min(4),
            EventKind::Sea(s) => s.level_m *= f,
            EventKind::Fault(fault) => {
                fault.slip_m = [fault.slip_m[0] * f, fault.slip_m[1] * f];
            }
            EventKind::Terrain(t) => t.datum_m += 10.0 * (f - 1.0),
            EventKind::Horizon(geosketch_core::event::Horizon { sections, .. })
            | EventKind::Fold(Fold { sections }) => {
                for c in sections {
                    for p in &mut c.curve {
                        p[1] *= f;
                    }
                }
            }
        },
        Edit::Compact(setting) => {
            scene.compaction = setting.map(|(strength, elastic)| Compaction {
                strength,
                mode: if elastic {
                    CompactionMode::Elastic
                } else {
                    CompactionMode::Irreversible
                },
            });
        }
        Edit::ToggleWater(m) => {
            let len = scene.materials.len();
            let mat = &mut scene.materials[m % len];
            mat.lithology = if mat.lithology == Lithology::Water {
                Lithology::Sandstone
            } else {
                Lithology::Water
            };
        }
        _ => {}
    }
    if scene.validate().is_err() {
        *scene = before;
    }
}

/// 100 m of shale under 1000 m of sand on `grid` (at least 1100 m high), then, with `erode`,
/// 700 m taken off by a basin far wider than the box (nearly uniform inside it); compacting
/// in `mode` at strength 1.
pub fn buried_then_eroded(grid: Grid, erode: bool, mode: CompactionMode) -> Scene {
    let mut scene = Scene::new(grid, materials());
    for (thickness_m, m) in [(100.0, 1), (1000.0, 0)] {
        scene.push(
            None,
            EventKind::Layer(Layer {
                thickness_m,
                material: MaterialId(m),
            }),
        );
    }
    if erode {
        scene.push(None, basin_west_of(50_000.0, 700.0));
    }
    scene.compaction = Some(Compaction {
        strength: 1.0,
        mode,
    });
    scene
}

/// A basin reaching from far west, south and north of the box (50 km) to `x_m` in the east,
/// eroding `depth_m` at its innermost point: nearly uniform across the box's width where `x_m`
/// is far beyond it.
pub fn basin_west_of(x_m: f64, depth_m: f64) -> EventKind {
    EventKind::Area(Area {
        contour: Stroke::from_xy(&[
            [-50_000.0, -50_000.0],
            [x_m, -50_000.0],
            [x_m, 50_000.0],
            [-50_000.0, 50_000.0],
        ]),
        params: AreaParams {
            height_m: -depth_m,
            material: None,
            fill: None,
        },
    })
}

/// The GPU for tests: the adapter wgpu picks (Mesa's llvmpipe where there is no GPU). Without
/// any adapter the tests fail and say how to install one.
pub fn gpu() -> &'static geosketch_platform::Gpu {
    static GPU: std::sync::OnceLock<geosketch_platform::Gpu> = std::sync::OnceLock::new();
    GPU.get_or_init(|| {
        geosketch_platform::Gpu::headless()
            .unwrap_or_else(|e| panic!("GPU tests need an adapter: {e}"))
    })
}

/// Compares a CPU column with a GPU column within `tol` metres: the same top, and at every
/// height more than `tol` from a boundary, the same layer. Intervals thinner than `tol` are
/// ignored on both sides (they may exist on one side only, from rounding).
pub fn columns_match(
    cpu: &[geosketch_core::Interval],
    gpu: &[geosketch_core::gpu::layout::GpuInterval],
    tol: f32,
) -> Result<(), String> {
    use geosketch_core::gpu::layout::layer_key;
    let normalise = |list: Vec<(f32, u32)>| {
        let mut out: Vec<(f32, f32, u32)> = Vec::new();
        let mut bottom = 0.0f32;
        for (top, key) in list {
            if top - bottom >= tol {
                match out.last_mut() {
                    Some(last) if last.2 == key && (bottom - last.1).abs() < tol => last.1 = top,
                    _ => out.push((bottom, top, key)),
                }
            }
            bottom = top;
        }
        out
    };
    let a = normalise(
        cpu.iter()
            .map(|iv| (iv.top, layer_key(iv.layer(), iv.is_water()).unwrap_or(0)))
            .collect(),
    );
    let b = normalise(gpu.iter().map(|iv| (iv.top, iv.key)).collect());
    let top = |l: &[(f32, f32, u32)]| l.last().map_or(0.0, |x| x.1);
    let ta = cpu.last().map_or(0.0, |iv| iv.top);
    let tb = gpu.last().map_or(0.0, |iv| iv.top);
    if (ta - tb).abs() > tol {
        return Err(format!(
            "tops differ: cpu {ta} gpu {tb}\ncpu {a:?}\ngpu {b:?}"
        ));
    }
    let layer_at =
        |l: &[(f32, f32, u32)], z: f32| l.iter().find(|x| x.0 <= z && z < x.1).map(|x| x.2);
    for (x, y, name) in [(&a, &b, "cpu"), (&b, &a, "gpu")] {
        for iv in x.iter() {
            if iv.1 - iv.0 > 2.0 * tol {
                let z = (iv.0 + iv.1) / 2.0;
                if layer_at(y, z) != Some(iv.2) {
                    return Err(format!(
                        "at z = {z} the {name} column has layer {:#x}, the other {:?} (top {})\ncpu {a:?}\ngpu {b:?}",
                        iv.2,
                        layer_at(y, z),
                        top(y)
                    ));
                }
            }
        }
    }
    Ok(())
}
