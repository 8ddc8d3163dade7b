//! Interchange with the tools geoscientists already use: grids of the evaluated model for
//! GIS ([`esri_ascii`]).

pub mod esri_ascii;

use crate::EventUid;
use crate::Model;
use crate::column::with_bottoms;
use esri_ascii::AsciiGrid;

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

/// A grid of the model, one cell per column, over the box's map extent (lower-left corner at
/// the origin), metres.
pub fn model_grid(model: &Model, of: GridOf) -> AsciiGrid {
    let grid = model.grid();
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
            values.push(v);
        }
    }
    AsciiGrid {
        ncols: nx as usize,
        nrows: ny as usize,
        corner: [0.0, 0.0],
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
