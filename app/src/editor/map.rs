//! The map inset (the thesis's figure B.1): the model seen from straight above, hill-shaded
//! in the colours of the layers at its surface, with the strokes of its events laid over it,
//! so that what was drawn where can be seen at a glance and tapped to be selected.

use std::collections::HashMap;

use geosketch_core::column::LayerId;
use geosketch_core::event::{EventKind, SequenceTemplate};
use geosketch_core::{EventUid, Model, Scene};

/// The model from above: `size` pixels, RGBA, the first row the north edge.
#[derive(Clone, Debug, PartialEq)]
pub struct MapImage {
    /// Width and height, pixels.
    pub size: [usize; 2],
    /// Four bytes a pixel, row by row from the north-west corner.
    pub rgba: Vec<u8>,
}

/// How an event's stroke is drawn on the map.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CurveKind {
    /// A river's path or branch.
    River,
    /// An area's outline or a sequence of areas' key.
    Outline,
    /// A sequence of rivers' key.
    Key,
    /// A fault's trace.
    Fault,
}

/// One stroke of an event, map metres.
#[derive(Clone, Debug, PartialEq)]
pub struct MapCurve {
    /// The event.
    pub uid: EventUid,
    /// What kind of stroke it is.
    pub kind: CurveKind,
    /// The points; an outline closes back to its first.
    pub points: Vec<[f64; 2]>,
    /// The colour of what the event lays down (a fault's is its own).
    pub color: [u8; 3],
}

/// The sea as the map shows it.
const SEA: [f32; 3] = [0x4a as f32, 0x86 as f32, 0xc8 as f32];
/// The colour of faults on the map.
const FAULT: [u8; 3] = [0xc0, 0x20, 0x20];

/// The model from above, `longest` pixels along the box's longer side: each pixel the colour
/// of the layer at the surface of the column under it, shaded by the slope (light from the
/// north-west, as on a topographic map) and tinted blue under the sea.
pub fn map_image(model: &Model, longest: usize) -> MapImage {
    let scene = model.scene();
    let grid = *model.grid();
    let [lx, ly, lz] = grid.size_m;
    let longest = longest.max(2);
    let scale = longest as f64 / lx.max(ly);
    let size = [
        ((lx * scale).round() as usize).clamp(2, longest),
        ((ly * scale).round() as usize).clamp(2, longest),
    ];
    let colours: HashMap<LayerId, [u8; 3]> = scene
        .layers()
        .into_iter()
        .map(|l| (l.id, l.color.0))
        .collect();
    let heights = model.surface_heights();
    let [nx, ny] = grid.columns;
    let cell = grid.cell_size_m();
    // Heights are drawn steeper than they are, so that gentle relief still reads.
    let relief = 4.0 * lx.max(ly) / lz.max(1.0);
    let height = |i: i64, j: i64| -> f64 {
        let i = i.clamp(0, i64::from(nx) - 1) as usize;
        let j = j.clamp(0, i64::from(ny) - 1) as usize;
        f64::from(heights[j * nx as usize + i])
    };
    let light = {
        let l = [-1.0f64, 1.0, 1.5];
        let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        [l[0] / n, l[1] / n, l[2] / n]
    };
    let mut rgba = Vec::with_capacity(size[0] * size[1] * 4);
    for py in 0..size[1] {
        let y = ly * (1.0 - (py as f64 + 0.5) / size[1] as f64);
        for px in 0..size[0] {
            let x = lx * (px as f64 + 0.5) / size[0] as f64;
            let (i, j) = grid.column_containing(x, y).unwrap_or((0, 0));
            let top = model.column(i, j).last();
            let base = top
                .and_then(|iv| colours.get(&iv.layer()).copied())
                .unwrap_or([0xd8, 0xd8, 0xd8]);
            let (i, j) = (i64::from(i), i64::from(j));
            let dzdx = (height(i + 1, j) - height(i - 1, j)) / (2.0 * cell[0]) * relief / 4.0;
            let dzdy = (height(i, j + 1) - height(i, j - 1)) / (2.0 * cell[1]) * relief / 4.0;
            let n = [-dzdx, -dzdy, 1.0];
            let len = (n[0] * n[0] + n[1] * n[1] + 1.0).sqrt();
            let lit = (n[0] * light[0] + n[1] * light[1] + n[2] * light[2]) / len;
            // Flat ground keeps its colour; slopes towards the light brighten, away darken.
            let shade = (0.35 + 0.65 * lit / light[2]).clamp(0.35, 1.25) as f32;
            let mut c = base.map(|v| f32::from(v) * shade);
            if model.sea_over(i as u32, j as u32).is_some() {
                for (v, s) in c.iter_mut().zip(SEA) {
                    *v = 0.35 * *v + 0.65 * s;
                }
            }
            rgba.extend(c.map(|v| v.round().clamp(0.0, 255.0) as u8));
            rgba.push(255);
        }
    }
    MapImage { size, rgba }
}

/// The strokes of the scene's events, oldest first: rivers' paths, areas' outlines,
/// sequences' keys and faults' traces, each in the colour of what it lays down.
pub fn map_curves(scene: &Scene) -> Vec<MapCurve> {
    let mut out = Vec::new();
    for e in &scene.events {
        let color = e
            .kind
            .material_shown()
            .map_or([0x60, 0x60, 0x60], |m| scene.material(m).color.0);
        let mut add = |kind, stroke: &geosketch_core::stroke::Stroke| {
            let mut points: Vec<[f64; 2]> = stroke.points.iter().map(|p| p.pos()).collect();
            if kind == CurveKind::Outline
                && let Some(&first) = points.first()
            {
                points.push(first);
            }
            out.push(MapCurve {
                uid: e.uid,
                kind,
                points,
                color,
            });
        };
        match &e.kind {
            EventKind::River(r) => r.paths.iter().for_each(|p| add(CurveKind::River, p)),
            EventKind::Area(a) => add(CurveKind::Outline, &a.contour),
            EventKind::Sequence(s) => {
                let kind = match s.template {
                    SequenceTemplate::Area(_) => CurveKind::Outline,
                    SequenceTemplate::River(_) => CurveKind::Key,
                };
                s.keys.iter().for_each(|k| add(kind, k));
            }
            EventKind::Fault(f) => {
                add(CurveKind::Fault, &f.trace);
                if let Some(last) = out.last_mut() {
                    last.color = FAULT;
                }
            }
            _ => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use geosketch_core::event::{Layer, River, RiverParams};
    use geosketch_core::stroke::{Stroke, StrokePoint};
    use geosketch_core::{Grid, MaterialId};

    fn scene(fill: Option<MaterialId>) -> Scene {
        let mut s = Scene::new(
            Grid {
                columns: [32, 16],
                size_m: [1000.0, 500.0, 200.0],
            },
            geosketch_core::material::palette(),
        );
        s.push(
            None,
            EventKind::Layer(Layer {
                thickness_m: 50.0,
                material: MaterialId(0),
            }),
        );
        s.push(
            None,
            EventKind::River(River {
                paths: vec![Stroke::new(
                    (0..=10)
                        .map(|k| StrokePoint::new(100.0 * f64::from(k), 250.0))
                        .collect(),
                )],
                params: RiverParams {
                    width_m: 100.0,
                    depth_m: 20.0,
                    fill,
                },
            }),
        );
        s
    }

    #[test]
    fn the_map_keeps_the_box_shape_north_up_in_the_surface_colours() {
        let s = scene(Some(MaterialId(2)));
        let model = Model::new(s.clone()).unwrap();
        let map = map_image(&model, 64);
        assert_eq!(map.size, [64, 32]);
        assert_eq!(map.rgba.len(), 64 * 32 * 4);
        let at = |map: &MapImage, x: usize, y: usize| {
            let k = (y * map.size[0] + x) * 4;
            [map.rgba[k], map.rgba[k + 1], map.rgba[k + 2]]
        };
        // Along the river's middle the channel's sand shows; far from it, the layer, flat
        // and so unshaded.
        let layer = s.material(MaterialId(0)).color.0;
        assert_eq!(at(&map, 32, 16), s.material(MaterialId(2)).color.0);
        assert_eq!(at(&map, 32, 1), layer);
        assert_eq!(at(&map, 32, 30), layer);
        // An open channel shows its banks: the north bank slopes down to the south, away
        // from the light, and is darker than the south bank, which faces it.
        let open = scene(None);
        let map = map_image(&Model::new(open).unwrap(), 64);
        let luma = |c: [u8; 3]| c.iter().map(|&v| u32::from(v)).sum::<u32>();
        let (north_bank, south_bank) = (at(&map, 32, 14), at(&map, 32, 18));
        assert!(luma(north_bank) < luma(layer), "{north_bank:?} {layer:?}");
        assert!(luma(south_bank) > luma(layer), "{south_bank:?} {layer:?}");
    }

    #[test]
    fn the_curves_are_the_events_strokes_in_their_colours() {
        let s = scene(Some(MaterialId(2)));
        let curves = map_curves(&s);
        assert_eq!(curves.len(), 1);
        assert_eq!(curves[0].uid, s.events[1].uid);
        assert_eq!(curves[0].kind, CurveKind::River);
        assert_eq!(curves[0].points.len(), 11);
        assert_eq!(curves[0].color, s.material(MaterialId(2)).color.0);
    }
}
