//! Each layer's top as a GOCAD TSurf (`.ts`), for structural modellers (the GOCAD family,
//! SKUA, and the tools that read its ASCII objects): one `GOCAD TSurf 1` object after another
//! in one file, each a horizon named after its layer. Coordinates are the grid exports': map
//! metres and elevations (on a terrain, where its elevation model lies), z up.

use std::fmt::Write as _;

use super::mesh::ModelMesh;

/// The top of every layer of `mesh` as TSurf text.
pub fn model_tsurf(mesh: &ModelMesh) -> String {
    let mut out = String::new();
    for layer in &mesh.layers {
        let top = &layer.triangles[..layer.top_triangles];
        if top.is_empty() {
            continue;
        }
        // The top's own vertices, numbered from 1.
        let mut number = vec![0u32; layer.positions.len()];
        let mut vertices = Vec::new();
        for &v in top.iter().flatten() {
            if number[v as usize] == 0 {
                vertices.push(v);
                number[v as usize] = vertices.len() as u32;
            }
        }
        let [r, g, b] = layer.color.0.map(|c| f64::from(c) / 255.0);
        let _ = writeln!(
            out,
            "GOCAD TSurf 1\nHEADER {{\nname:{}\n*solid*color:{r:.4} {g:.4} {b:.4} 1\n}}",
            name(&layer.name)
        );
        out.push_str(
            "GOCAD_ORIGINAL_COORDINATE_SYSTEM\nNAME Default\nAXIS_NAME \"X\" \"Y\" \"Z\"\n\
             AXIS_UNIT \"m\" \"m\" \"m\"\nZPOSITIVE Elevation\nEND_ORIGINAL_COORDINATE_SYSTEM\n\
             TFACE\n",
        );
        for (k, &v) in vertices.iter().enumerate() {
            let [x, y, z] = layer.positions[v as usize];
            let _ = writeln!(
                out,
                "VRTX {} {:.3} {:.3} {:.3}",
                k + 1,
                x + mesh.corner[0],
                y + mesh.corner[1],
                z + mesh.datum_m
            );
        }
        for t in top {
            let [a, b, c] = t.map(|v| number[v as usize]);
            let _ = writeln!(out, "TRGL {a} {b} {c}");
        }
        out.push_str("END\n");
    }
    out
}

/// A name as a TSurf header holds it: one word, without braces.
fn name(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_whitespace() || c == '{' || c == '}' {
                '_'
            } else {
                c
            }
        })
        .collect()
}
