//! The legend of a scene: one entry per material its layers use, the youngest first (a legend
//! reads like the column it explains, oldest at the bottom).

use crate::material::{Lithology, MaterialId, Rgb};
use crate::scene::Scene;

/// One row of the legend.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// The material.
    pub material: MaterialId,
    /// Its name.
    pub name: String,
    /// Its lithology.
    pub lithology: Lithology,
    /// Its colour.
    pub color: Rgb,
    /// Its opacity, 0 to 1.
    pub opacity: f64,
    /// Its rock pattern (an FGDC number, 0 for none) and the pattern's scale.
    pub pattern: (u16, f64),
}

/// The materials `scene`'s layers are made of, ordered by the oldest layer of each, youngest
/// first. Materials no layer uses are left out.
pub fn entries(scene: &Scene) -> Vec<Entry> {
    let mut seen: Vec<MaterialId> = Vec::new();
    for layer in scene.layers() {
        if !seen.contains(&layer.material) {
            seen.push(layer.material);
        }
    }
    seen.iter()
        .rev()
        .map(|&id| {
            let m = scene.material(id);
            Entry {
                material: id,
                name: m.name.clone(),
                lithology: m.lithology,
                color: m.color,
                opacity: m.opacity,
                pattern: (m.pattern_code(), m.pattern_scale),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::json::scene_from_json;

    #[test]
    fn the_legend_lists_the_materials_used_youngest_first() {
        let scene = scene_from_json(
            r##"{"geosketch": 1,
              "grid": {"columns": [8, 8], "size": [100.0, 100.0, 50.0]},
              "materials": [
                {"name": "sand", "color": "#e6c35c", "lithology": "sandstone"},
                {"name": "unused", "color": "#000000", "lithology": "coal"},
                {"name": "lime", "color": "#9db8c8", "lithology": "limestone", "pattern": 642},
                {"name": "water", "color": "#3d7fd9", "opacity": 0.5, "lithology": "water"}],
              "events": [
                {"kind": "layer", "thickness": 5.0, "material": "lime"},
                {"kind": "layer", "thickness": 5.0, "material": "sand"},
                {"kind": "layer", "thickness": 5.0, "material": "lime"},
                {"kind": "river", "path": [[0, 50], [100, 50]], "width": 20.0, "depth": 3.0,
                 "fill": "water"}]}"##,
        )
        .unwrap();
        let legend = entries(&scene);
        let names: Vec<&str> = legend.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["water", "sand", "lime"]);
        assert_eq!(legend[2].pattern, (642, 1.0));
        assert_eq!(legend[1].pattern, (607, 1.0));
        assert_eq!(legend[0].pattern.0, 0);
    }
}
