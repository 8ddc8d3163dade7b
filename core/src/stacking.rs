//! The order every column stacks its layers in, which the drawings that join neighbouring
//! columns (the renderer between column centres, the SVG section, the meshes) merge by: the
//! sediments in time order, then the water (deposits sink beneath water). A reverse fault
//! repeats the layers of its hanging wall over those of its foot wall; each repetition is a
//! pass of its own, so a column's places increase from bottom to top.

use crate::column::Interval;
use crate::scene::LayerInfo;
use crate::{LayerId, Scene};

/// One layer's place in a column: how many times the column's stacking order started again
/// below it, and its stacking rank.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) struct Place {
    pub(crate) pass: u32,
    pub(crate) rank: u32,
}

/// The stacking rank of each layer, and the layer of each rank.
pub(crate) struct Ranks {
    /// By event uid, then step: the layer's rank, or `u32::MAX` for none.
    of: Vec<Vec<u32>>,
    pub(crate) layer: Vec<LayerId>,
}

impl Ranks {
    /// The ranks of `layers` (the scene's) in `scene`.
    pub(crate) fn new(scene: &Scene, layers: &[LayerInfo]) -> Ranks {
        let water = |l: &&LayerInfo| scene.material(l.material).is_water();
        let layer: Vec<LayerId> = layers
            .iter()
            .filter(|l| !water(l))
            .chain(layers.iter().filter(water))
            .map(|l| l.id)
            .collect();
        let mut of: Vec<Vec<u32>> = Vec::new();
        for (k, id) in layer.iter().enumerate() {
            let (uid, step) = (id.event.0 as usize, usize::from(id.step));
            if of.len() <= uid {
                of.resize(uid + 1, Vec::new());
            }
            if of[uid].len() <= step {
                of[uid].resize(step + 1, u32::MAX);
            }
            of[uid][step] = k as u32;
        }
        Ranks { of, layer }
    }

    /// A layer's rank, if the scene has the layer.
    fn rank(&self, id: LayerId) -> Option<u32> {
        self.of
            .get(id.event.0 as usize)
            .and_then(|steps| steps.get(usize::from(id.step)))
            .copied()
            .filter(|&r| r != u32::MAX)
    }

    /// A column's intervals of known layers with their places, bottom to top: (index in the
    /// column, place, bottom, top).
    pub(crate) fn places<'a>(
        &'a self,
        column: &'a [Interval],
    ) -> impl Iterator<Item = (usize, Place, f32, f32)> + 'a {
        let mut pass = 0;
        let mut last: Option<u32> = None;
        crate::column::with_bottoms(column)
            .enumerate()
            .filter_map(move |(k, (bottom, iv))| {
                let rank = self.rank(iv.layer())?;
                if last.is_some_and(|l| l >= rank) {
                    pass += 1;
                }
                last = Some(rank);
                Some((k, Place { pass, rank }, bottom, iv.top))
            })
    }
}
