//! Interchange with the tools geoscientists already use: grids of the evaluated model for
//! GIS ([`esri_ascii`]), the model's cells for ParaView ([`vtk`]), its layers as closed
//! meshes ([`mesh`]) for Blender and web viewers ([`gltf`]), older tools ([`obj`]) and
//! structural modellers ([`tsurf`]), and digital elevation models in ([`esri_ascii`],
//! [`geotiff`], [`dem`]).

pub mod dem;
pub mod esri_ascii;
pub mod geotiff;
pub mod gltf;
pub mod mesh;
pub mod obj;
mod raster;
pub mod tsurf;
pub mod vtk;

pub use raster::Raster;

use crate::EventUid;
use crate::Model;
use crate::column::with_bottoms;

/// Where exports put the box: the lower-left corner of its map extent and the elevation of
/// its floor. On a terrain (the scene's first) where its elevation model lies and its datum,
/// so that exports overlay the model; otherwise the origin and 0.
fn placement(scene: &crate::Scene) -> ([f64; 2], f64) {
    scene
        .events
        .iter()
        .find_map(|e| match &e.kind {
            crate::EventKind::Terrain(t) => Some((t.elevations.corner, t.datum_m)),
            _ => None,
        })
        .unwrap_or(([0.0, 0.0], 0.0))
}

/// Which grid of the model to take.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GridOf {
    /// The height of the top surface (sediment and water) above the box's floor.
    Top,
    /// The height of the top of what an event laid down (every step of a sequence) above the
    /// floor where it is; no data elsewhere.
    LayerTop(EventUid),
    /// The thickness of what an event laid down in each column (0 where there is none).
    Thickness(EventUid),
}

/// A grid of the model, one cell per column, over the box's map extent, metres. On a terrain
/// (the scene's first), the grid lies where its elevation model lies on the Earth and holds
/// elevations (heights plus the datum), so that it overlays the model in a GIS; otherwise its
/// lower-left corner is the origin and it holds heights above the box's floor. Thicknesses
/// are thicknesses either way.
pub fn model_grid(model: &Model, of: GridOf) -> Raster {
    let grid = model.grid();
    let (corner, datum) = placement(model.scene());
    let offset = match of {
        GridOf::Top | GridOf::LayerTop(_) => datum,
        GridOf::Thickness(_) => 0.0,
    };
    let [nx, ny] = grid.columns;
    let mut values = Vec::with_capacity(nx as usize * ny as usize);
    // Rows from the north.
    for j in (0..ny).rev() {
        for i in 0..nx {
            let column = model.column(i, j);
            let v = match of {
                GridOf::Top => column.last().map_or(0.0, |iv| f64::from(iv.top)),
                GridOf::LayerTop(id) => column
                    .iter()
                    .filter(|iv| iv.layer().event == id)
                    .map(|iv| f64::from(iv.top))
                    .fold(f64::NAN, f64::max),
                GridOf::Thickness(id) => with_bottoms(column)
                    .filter(|(_, iv)| iv.layer().event == id)
                    .map(|(bottom, iv)| f64::from(iv.top - bottom))
                    .sum(),
            };
            values.push(v + offset);
        }
    }
    Raster {
        ncols: nx as usize,
        nrows: ny as usize,
        corner,
        cell: grid.cell_size_m(),
        values,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::event::{EventKind, Layer, River, RiverParams};
    use crate::stroke::Stroke;
    use crate::{Grid, MaterialId, Scene};

    fn model() -> Model {
        let mut s = Scene::new(
            Grid {
                columns: [20, 10],
                size_m: [1000.0, 500.0, 200.0],
            },
            crate::material::palette(),
        );
        for m in [0, 1] {
            s.push(
                None,
                EventKind::Layer(Layer {
                    thickness_m: 30.0,
                    material: MaterialId(m),
                }),
            );
        }
        s.push(
            None,
            EventKind::River(River {
                paths: vec![Stroke::from_xy(&[[0.0, 375.0], [1000.0, 375.0]])],
                params: RiverParams {
                    width_m: 100.0,
                    depth_m: 20.0,
                    fill: None,
                },
            }),
        );
        Model::new(s).unwrap()
    }

    /// An elevation model made a terrain and exported as the top surface is the model again,
    /// where it was, within the sampling error: exactly at cell centres when the columns are
    /// the model's cells, and within the bilinear error at four columns a cell.
    #[test]
    fn a_terrain_exported_is_its_elevation_model_again() {
        let dem = Raster::from_fn([16, 10], [431_000.0, 5_120_000.0], [30.0, 30.0], |i, r| {
            640.0 + 3.0 * i as f64 + 25.0 * (0.6 * r as f64).sin()
        });
        for per_cell in [1u32, 4] {
            let columns = 16 * per_cell;
            let scene = dem::terrain_scene("v.asc", dem.clone(), columns, "bedrock", None).unwrap();
            let m = Model::new(scene).unwrap();
            let top = model_grid(&m, GridOf::Top);
            assert_eq!(top.corner, dem.corner);
            assert_eq!(top.extent_m(), dem.extent_m());
            let worst = (0..top.nrows)
                .flat_map(|r| (0..top.ncols).map(move |i| (i, r)))
                .map(|(i, r)| {
                    let x = (i as f64 + 0.5) * top.cell[0];
                    let y = top.extent_m()[1] - (r as f64 + 0.5) * top.cell[1];
                    let want = if per_cell == 1 {
                        dem.at(i, r)
                    } else {
                        dem.sample([x, y])
                    };
                    (top.at(i, r) - want).abs()
                })
                .fold(0.0, f64::max);
            // The model keeps heights in f32: a millimetre at these heights.
            assert!(worst < 1e-3, "{per_cell} columns a cell: off by {worst} m");
            // And against the cells the columns fall in, the model is within its relief
            // over a cell (the sampling error).
            let cell_error = (0..top.nrows)
                .flat_map(|r| (0..top.ncols).map(move |i| (i, r)))
                .map(|(i, r)| {
                    let (ci, cr) = (i / per_cell as usize, r / per_cell as usize);
                    (top.at(i, r) - dem.at(ci, cr)).abs()
                })
                .fold(0.0, f64::max);
            assert!(cell_error < 16.0, "{cell_error}");
        }
    }

    #[test]
    fn grids_are_the_columns_north_row_first() {
        let m = model();
        let top = model_grid(&m, GridOf::Top);
        assert_eq!((top.ncols, top.nrows), (20, 10));
        assert_eq!(top.cell, [50.0, 50.0]);
        let heights = m.surface_heights();
        for r in 0..10 {
            for i in 0..20 {
                let j = 9 - r;
                assert_eq!(top.at(i, r), f64::from(heights[j * 20 + i]));
            }
        }
        // The river runs along the second row from the north (y = 375 m): cut down there.
        assert!(
            top.at(5, 2) < 60.0 - 10.0 && top.at(5, 8) == 60.0,
            "{} {}",
            top.at(5, 2),
            top.at(5, 8)
        );
        // The upper layer is thinner under the river; its top there is the river's floor.
        let upper = m.scene().events[1].uid;
        let thick = model_grid(&m, GridOf::Thickness(upper));
        let top_of = model_grid(&m, GridOf::LayerTop(upper));
        assert_eq!(thick.at(5, 8), 30.0);
        assert!(thick.at(5, 2) < 30.0);
        assert_eq!(top_of.at(5, 2), top.at(5, 2));
        // Volumes add up to the model's.
        let volume: f64 = thick.values.iter().sum::<f64>() * 50.0 * 50.0;
        let expected = m.layer_volumes_m3()[&m.scene().layers()[1].id];
        assert!(
            (volume - expected).abs() < 1e-6 * expected,
            "{volume} {expected}"
        );
    }
}
