//! Compaction (Paper C; `docs/design.md`, "Compaction"): sediment loses porosity as it is buried, by Athy's law
//! `phi(z) = phi0 exp(-c z)` with `z` the depth below the sediment surface. Each interval keeps
//! its solid (grain) thickness; its thickness follows from its burial.
//!
//! The events build the columns as sketched (each deposit the thickness it has at the
//! surface); compaction then runs once per column, top down. In the irreversible mode (the
//! default) an interval is compacted for the deepest burial it has reached, so erosion does
//! not re-inflate it; in the elastic mode for its current burial, which decompacts rock under
//! a canyon (Paper C, Figure C.9).
//!
//! The deepest burial is recorded during evaluation, before each erosion, in sketched metres;
//! it is converted to compacted metres with the compaction ratio of what lies above the
//! interval now (exact while nothing was eroded). A fault's hanging wall starts its record
//! afresh at the fault.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use serde::{Deserialize, Serialize};

use crate::column::LayerId;
use crate::material::Lithology;

/// Each compacting layer's law, looked up for every slab of every column: keyed by a hash
/// that is two multiplications for a layer's two numbers rather than SipHash's rounds (the
/// keys are the scene's own, so no one chooses them to collide).
pub(crate) type LayerLaws = HashMap<LayerId, Athy, BuildHasherDefault<LayerHasher>>;

/// The hasher of [`LayerLaws`]: multiply-rotate over the words written.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct LayerHasher(u64);

impl LayerHasher {
    fn mix(&mut self, word: u64) {
        self.0 = (self.0.rotate_left(5) ^ word).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
}

impl Hasher for LayerHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.mix(u64::from(b));
        }
    }

    fn write_u16(&mut self, v: u16) {
        self.mix(u64::from(v));
    }

    fn write_u32(&mut self, v: u32) {
        self.mix(u64::from(v));
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

/// The scene's compaction setting.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Compaction {
    /// 0 off, 1 physical, above 1 exaggerated (for teaching): the thickness change is scaled.
    pub strength: f64,
    /// Which burial sets the porosity.
    pub mode: CompactionMode,
}

/// Which burial sets an interval's porosity.
// wire: append only, do not reorder.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum CompactionMode {
    /// The deepest burial ever reached (compaction is permanent).
    Irreversible,
    /// The current burial.
    Elastic,
}

impl CompactionMode {
    /// The name in scene files.
    pub fn name(self) -> &'static str {
        match self {
            CompactionMode::Irreversible => "irreversible",
            CompactionMode::Elastic => "elastic",
        }
    }

    /// The mode with this name.
    pub fn from_name(name: &str) -> Option<CompactionMode> {
        match name {
            "irreversible" => Some(CompactionMode::Irreversible),
            "elastic" => Some(CompactionMode::Elastic),
            _ => None,
        }
    }
}

/// Athy's parameters of a material: surface porosity and the coefficient per kilometre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Athy {
    /// Porosity at the surface, `0..1`.
    pub phi0: f64,
    /// Coefficient `c`, per metre.
    pub c_per_m: f64,
}

/// The default Athy parameters `[phi0, c per km]` of a lithology (Sclater and Christie 1980
/// for sandstone, shale, siltstone and chalk; limestone and dolomite as in pyBacktrack;
/// conglomerate from pyBacktrack's extended table), or `None` for what does not compact:
/// salt, crystalline rock, water, coal (its compaction does not follow Athy) and the rest.
pub fn default_athy(lithology: Lithology) -> Option<[f64; 2]> {
    match lithology {
        Lithology::Sandstone => Some([0.49, 0.27]),
        Lithology::Shale => Some([0.63, 0.51]),
        Lithology::Siltstone => Some([0.56, 0.39]),
        Lithology::Limestone => Some([0.51, 0.22]),
        Lithology::Dolomite => Some([0.38, 0.50]),
        Lithology::Chalk => Some([0.70, 0.71]),
        Lithology::Conglomerate => Some([0.48, 0.37]),
        _ => None,
    }
}

impl Athy {
    /// From `[phi0, c per km]`; `None` when it does not compact.
    pub fn from_pair(pair: [f64; 2]) -> Option<Athy> {
        let [phi0, c_km] = pair;
        (phi0 > 0.0 && c_km > 0.0).then_some(Athy {
            phi0,
            c_per_m: c_km / 1000.0,
        })
    }

    /// Solid thickness of `thickness` metres of this sediment with its top at the surface.
    pub fn solid(&self, thickness: f64) -> f64 {
        let k = self.phi0 / self.c_per_m;
        thickness - k * (1.0 - (-self.c_per_m * thickness).exp())
    }

    /// Thickness of `solid` metres of grains with the top at depth `z_top` (Newton on
    /// `t - phi0/c e^(-c z) (1 - e^(-c t)) = solid`, which is increasing in `t`).
    pub fn thickness(&self, solid: f64, z_top: f64) -> f64 {
        if solid <= 0.0 {
            return 0.0;
        }
        let (phi0, c) = (self.phi0, self.c_per_m);
        let at_top = (-c * z_top.max(0.0)).exp();
        let k = phi0 / c * at_top;
        let mut t = solid / (1.0 - phi0 * at_top);
        for _ in 0..8 {
            let f = t - k * (1.0 - (-c * t).exp()) - solid;
            let fp = 1.0 - phi0 * at_top * (-c * t).exp();
            let step = f / fp;
            t -= step;
            if step.abs() < 1e-9 * t.max(1.0) {
                break;
            }
        }
        t.max(solid)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn athy(l: Lithology) -> Athy {
        default_athy(l).and_then(Athy::from_pair).unwrap()
    }

    #[test]
    fn athy_matches_the_worked_numbers() {
        // 100 m deposited at the surface, then buried with its top at 2 km.
        let shale = athy(Lithology::Shale);
        let t = shale.thickness(shale.solid(100.0), 2000.0);
        assert!((t - 49.7).abs() < 0.05, "{t}");
        let sand = athy(Lithology::Sandstone);
        let t = sand.thickness(sand.solid(100.0), 2000.0);
        assert!((t - 72.0).abs() < 0.05, "{t}");
        // At the surface it is as deposited; deeper is never thicker.
        assert!((shale.thickness(shale.solid(100.0), 0.0) - 100.0).abs() < 1e-6);
        let mut last = f64::INFINITY;
        for z in (0..50).map(|k| f64::from(k) * 100.0) {
            let t = shale.thickness(shale.solid(100.0), z);
            assert!(t <= last + 1e-9);
            last = t;
        }
    }

    #[test]
    fn what_does_not_compact() {
        for l in [Lithology::Salt, Lithology::Crystalline, Lithology::Water] {
            assert_eq!(default_athy(l), None);
        }
        assert_eq!(Athy::from_pair([0.0, 0.5]), None);
    }
}
