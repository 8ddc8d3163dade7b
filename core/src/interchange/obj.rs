//! The model's meshes as Wavefront OBJ with its MTL materials, for tools that read nothing
//! newer: one object per layer, named after its material and event. The axes are glTF's
//! (y up, metres from the middle of the box's floor; see [`super::gltf`]), as most of those
//! tools expect; a comment at the top says where that origin lies.

use std::fmt::Write as _;

use super::mesh::ModelMesh;

/// `mesh` as OBJ text, referring to its materials in `mtl_name` (the `.mtl` file's name,
/// beside it), and that `.mtl` text.
pub fn model_obj(mesh: &ModelMesh, mtl_name: &str) -> (String, String) {
    let [lx, ly, lz] = mesh.size_m;
    let mut obj = String::new();
    let mut mtl = String::from("# geosketch model: one material for each layer\n");
    let _ = writeln!(
        obj,
        "# geosketch model: {lx} x {ly} x {lz} m, one closed solid for each layer.\n\
         # Axes: x east, y up, z south, metres from the middle of the box's floor, which lies\n\
         # at map coordinates {:.3} {:.3} and elevation {:.3} m.",
        mesh.corner[0] + 0.5 * lx,
        mesh.corner[1] + 0.5 * ly,
        mesh.datum_m
    );
    let _ = writeln!(obj, "mtllib {}", one_line(mtl_name));
    let mut first = 1usize;
    for (k, layer) in mesh.layers.iter().enumerate() {
        let [r, g, b] = layer.color.0.map(|c| f64::from(c) / 255.0);
        let _ = writeln!(
            mtl,
            "newmtl layer{k}\n# {}\nKd {r:.4} {g:.4} {b:.4}\nKa 0 0 0\nKs 0 0 0\nd {:.3}\nillum 1",
            one_line(&layer.name),
            layer.opacity.clamp(0.0, 1.0)
        );
        let _ = writeln!(obj, "o {}\nusemtl layer{k}", one_line(&layer.name));
        for p in &layer.positions {
            let _ = writeln!(
                obj,
                "v {} {} {}",
                number(p[0] - 0.5 * lx),
                number(p[2]),
                number(0.5 * ly - p[1])
            );
        }
        for t in &layer.triangles {
            let [a, b, c] = t.map(|v| v as usize + first);
            let _ = writeln!(obj, "f {a} {b} {c}");
        }
        first += layer.positions.len();
    }
    (obj, mtl)
}

/// A name on one line, as OBJ's statements need it.
fn one_line(name: &str) -> String {
    name.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// A coordinate to the millimetre, without trailing zeros.
fn number(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}
