//! The model's meshes (glTF, OBJ, TSurf): closed solids on the evaluated surfaces, simplified
//! only where flat, and files that readers written here from the formats' descriptions accept;
//! with the grid and cell exports of every example scene.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use std::collections::HashMap;

use geosketch_core::Model;
use geosketch_core::interchange::mesh::{
    FLAT_M, LayerMesh, MeshOptions, ModelMesh, enclosed_volume, model_mesh,
};
use geosketch_core::interchange::{gltf, obj, tsurf};
use geosketch_tests::{arb_scene_with_sections, example_scenes};
use proptest::prelude::*;
use serde_json::Value;

/// Every directed edge of the solid is matched by one running the other way: the surface is
/// closed and its triangles face one side. And no triangle repeats a vertex.
fn closed(mesh: &LayerMesh) -> Result<(), String> {
    let mut balance: HashMap<(u32, u32), i32> = HashMap::new();
    for t in &mesh.triangles {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            return Err(format!("{}: a triangle repeats a vertex: {t:?}", mesh.name));
        }
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *balance.entry((a, b)).or_default() += 1;
            *balance.entry((b, a)).or_default() -= 1;
        }
    }
    match balance.iter().find(|(_, n)| **n != 0) {
        Some(((a, b), n)) => Err(format!(
            "{}: edge {a} -> {b} unmatched ({n}) at {:?} {:?}",
            mesh.name, mesh.positions[*a as usize], mesh.positions[*b as usize]
        )),
        None => Ok(()),
    }
}

/// The node coordinates along one side: the box's edges and the column centres.
fn axis(n: u32, len: f64) -> Vec<f64> {
    let cell = len / f64::from(n);
    std::iter::once(0.0)
        .chain((0..n).map(|k| (f64::from(k) + 0.5) * cell))
        .chain(std::iter::once(len))
        .collect()
}

/// The heights a column's boundaries are at: its floor and every interval's top.
fn boundaries(model: &Model, x: f64, y: f64) -> Vec<f64> {
    let g = model.grid();
    let [dx, dy] = g.cell_size_m();
    let i = ((x / dx).floor() as u32).min(g.columns[0] - 1);
    let j = ((y / dy).floor() as u32).min(g.columns[1] - 1);
    std::iter::once(0.0)
        .chain(model.column(i, j).iter().map(|iv| f64::from(iv.top)))
        .collect()
}

/// Every vertex lies on one of its column's boundaries; every node a top triangle covers is
/// within [`FLAT_M`] of one (the simplification left out only flat detail).
fn on_the_surfaces(model: &Model, mesh: &ModelMesh) -> Result<(), String> {
    let g = model.grid();
    let (xs, ys) = (
        axis(g.columns[0], g.size_m[0]),
        axis(g.columns[1], g.size_m[1]),
    );
    for layer in &mesh.layers {
        for p in &layer.positions {
            if !boundaries(model, p[0], p[1]).contains(&p[2]) {
                return Err(format!("{}: vertex {p:?} off its column", layer.name));
            }
        }
        for t in &layer.triangles[..layer.top_triangles] {
            let [a, b, c] = t.map(|k| layer.positions[k as usize]);
            let range = |axis: &[f64], k: usize| {
                let lo = a[k].min(b[k]).min(c[k]);
                let hi = a[k].max(b[k]).max(c[k]);
                axis.partition_point(|&v| v < lo)..axis.partition_point(|&v| v <= hi)
            };
            let area = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
            if area <= 0.0 {
                return Err(format!("{}: a top triangle faces down", layer.name));
            }
            for &y in &ys[range(&ys, 1)] {
                for &x in &xs[range(&xs, 0)] {
                    let wb = ((x - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (y - a[1])) / area;
                    let wc = ((b[0] - a[0]) * (y - a[1]) - (x - a[0]) * (b[1] - a[1])) / area;
                    let wa = 1.0 - wb - wc;
                    if wa < -1e-9 || wb < -1e-9 || wc < -1e-9 {
                        continue;
                    }
                    let z = wa * a[2] + wb * b[2] + wc * c[2];
                    let near = boundaries(model, x, y)
                        .iter()
                        .map(|h| (h - z).abs())
                        .fold(f64::INFINITY, f64::min);
                    if near > FLAT_M + 1e-6 * g.size_m[2] {
                        return Err(format!(
                            "{}: the top at ({x}, {y}) is {z}, {near} m from the column",
                            layer.name
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// On random scenes (faults, sections, terrains, compaction): every layer a closed solid
    /// on the evaluated surfaces, facing out; with a cut and an exploded view too.
    #[test]
    fn meshes_are_closed_solids_on_the_model(
        scene in arb_scene_with_sections(),
        cut in (0.05f64..0.95, 0.05f64..0.95, 0usize..4),
    ) {
        let model = Model::new(scene).unwrap();
        let mesh = model_mesh(&model, &MeshOptions::default()).unwrap();
        for layer in &mesh.layers {
            prop_assert!(closed(layer).is_ok(), "{}", closed(layer).unwrap_err());
            let v = enclosed_volume(&layer.positions, &layer.triangles);
            prop_assert!(v > -1e-6 * mesh.size_m.iter().product::<f64>(), "{}: {v}", layer.name);
        }
        prop_assert!(on_the_surfaces(&model, &mesh).is_ok(), "{}", on_the_surfaces(&model, &mesh).unwrap_err());

        let [lx, ly, _] = mesh.size_m;
        let (cx, cy, which) = cut;
        let options = MeshOptions {
            cut_x: (which & 1 == 1).then_some(cx * lx),
            cut_y: (which & 2 == 2).then_some(cy * ly),
            exploded_gap_m: 7.5,
            ..MeshOptions::default()
        };
        let shown = model_mesh(&model, &options).unwrap();
        for layer in &shown.layers {
            prop_assert!(closed(layer).is_ok(), "{}", closed(layer).unwrap_err());
            for p in &layer.positions {
                let removed = match (options.cut_x, options.cut_y) {
                    (Some(x), Some(y)) => p[0] > x + 1e-9 && p[1] < y - 1e-9,
                    (Some(x), None) => p[0] > x + 1e-9,
                    (None, Some(y)) => p[1] < y - 1e-9,
                    (None, None) => false,
                };
                prop_assert!(!removed, "{}: {p:?} is in the cut", layer.name);
            }
        }
    }
}

/// A layer cake of flat layers is, per layer, two triangles on top, two below and two on each
/// side, enclosing its volume exactly.
#[test]
fn a_flat_layer_is_twelve_triangles() {
    let mut scene = geosketch_core::Scene::new(
        geosketch_core::Grid {
            columns: [24, 16],
            size_m: [1200.0, 800.0, 300.0],
        },
        geosketch_tests::materials(),
    );
    for (m, t) in [(0, 40.0), (1, 25.0), (0, 10.0)] {
        scene.push(
            None,
            geosketch_core::EventKind::Layer(geosketch_core::event::Layer {
                thickness_m: t,
                material: geosketch_core::MaterialId(m),
            }),
        );
    }
    let model = Model::new(scene).unwrap();
    let mesh = model_mesh(&model, &MeshOptions::default()).unwrap();
    assert_eq!(mesh.layers.len(), 3);
    for (layer, t) in mesh.layers.iter().zip([40.0, 25.0, 10.0]) {
        assert_eq!(layer.triangles.len(), 12, "{}", layer.name);
        assert_eq!(layer.top_triangles, 2);
        closed(layer).unwrap();
        let v = enclosed_volume(&layer.positions, &layer.triangles);
        assert!((v - t * 1200.0 * 800.0).abs() < 1e-6 * v, "{v}");
    }
    // The same cake cut: still few triangles, the cut's walls added.
    let cut = model_mesh(
        &model,
        &MeshOptions {
            cut_x: Some(600.0),
            cut_y: Some(400.0),
            ..MeshOptions::default()
        },
    )
    .unwrap();
    for layer in &cut.layers {
        closed(layer).unwrap();
        assert!(layer.triangles.len() <= 40, "{}", layer.triangles.len());
        let v = enclosed_volume(&layer.positions, &layer.triangles);
        let whole = enclosed_volume(&mesh.layers[0].positions, &mesh.layers[0].triangles);
        assert!(v > 0.0 && v < whole);
    }
}

/// A glTF binary checked against the specification's rules for what it holds: the header and
/// chunks, buffer views within the buffer, accessors within their views with their bounds,
/// indices within the vertices, and every reference to something there.
fn check_glb(bytes: &[u8]) -> Result<(Value, Vec<Vec<f64>>), String> {
    let word = |at: usize| -> Result<u32, String> {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes(b.try_into().unwrap()))
            .ok_or_else(|| format!("cut short at {at}"))
    };
    if bytes.get(..4) != Some(b"glTF") || word(4)? != 2 || word(8)? as usize != bytes.len() {
        return Err("not a glTF 2 binary of its stated length".into());
    }
    let json_len = word(12)? as usize;
    if word(16)? != 0x4E4F_534A || !json_len.is_multiple_of(4) {
        return Err("the first chunk is not JSON, 4-byte aligned".into());
    }
    let doc: Value =
        serde_json::from_slice(&bytes[20..20 + json_len]).map_err(|e| e.to_string())?;
    let at = 20 + json_len;
    if doc.get("buffers").is_none() {
        return Ok((doc, Vec::new()));
    }
    let bin_len = word(at)? as usize;
    if word(at + 4)? != 0x004E_4942 || !bin_len.is_multiple_of(4) || at + 8 + bin_len != bytes.len()
    {
        return Err("the second chunk is not BIN, 4-byte aligned, to the end".into());
    }
    let bin = &bytes[at + 8..];
    let n = |v: &Value| {
        v.as_u64()
            .map(|x| x as usize)
            .ok_or("not a number".to_string())
    };
    let buffer_len = n(&doc["buffers"][0]["byteLength"])?;
    if buffer_len > bin_len || bin_len - buffer_len >= 4 {
        return Err(format!(
            "buffer of {buffer_len} bytes in a chunk of {bin_len}"
        ));
    }
    let views = doc["bufferViews"].as_array().ok_or("no buffer views")?;
    for v in views {
        let (o, l) = (n(&v["byteOffset"])?, n(&v["byteLength"])?);
        if o + l > buffer_len || l == 0 || o % 4 != 0 {
            return Err(format!("view {v} outside the buffer"));
        }
    }
    let accessors = doc["accessors"].as_array().ok_or("no accessors")?;
    // Vertex attributes sharing a view need its byteStride; these views have none.
    let mut used = std::collections::HashSet::new();
    if !accessors
        .iter()
        .all(|a| used.insert(a["bufferView"].to_string()))
    {
        return Err("two accessors share a buffer view without a byteStride".into());
    }
    let mut data: Vec<Vec<f64>> = Vec::new();
    for a in accessors {
        let view = &views[n(&a["bufferView"])?];
        let offset = a.get("byteOffset").map_or(Ok(0), n)?;
        let count = n(&a["count"])?;
        let components = match a["type"].as_str() {
            Some("VEC3") => 3,
            Some("VEC2") => 2,
            Some("SCALAR") => 1,
            t => return Err(format!("accessor type {t:?}")),
        };
        if count == 0
            || offset % 4 != 0
            || offset + 4 * components * count > n(&view["byteLength"])?
        {
            return Err(format!("accessor {a} outside its view"));
        }
        let start = n(&view["byteOffset"])? + offset;
        let raw = &bin[start..start + 4 * components * count];
        let values: Vec<f64> = raw
            .chunks(4)
            .map(|c| {
                let b: [u8; 4] = c.try_into().unwrap();
                if n(&a["componentType"]).unwrap() == 5126 {
                    f64::from(f32::from_le_bytes(b))
                } else {
                    f64::from(u32::from_le_bytes(b))
                }
            })
            .collect();
        for k in 0..components {
            let column = values.iter().skip(k).step_by(components);
            let lo = column.clone().copied().fold(f64::INFINITY, f64::min);
            let hi = column.copied().fold(f64::NEG_INFINITY, f64::max);
            if a["min"][k].as_f64() != Some(lo) || a["max"][k].as_f64() != Some(hi) {
                return Err(format!("accessor {a}: bounds are {lo} {hi}"));
            }
        }
        data.push(values);
    }
    let materials = doc["materials"].as_array().map_or(0, Vec::len);
    for m in doc["meshes"].as_array().ok_or("no meshes")? {
        for p in m["primitives"].as_array().ok_or("no primitives")? {
            let position = n(&p["attributes"]["POSITION"])?;
            let indices = n(&p["indices"])?;
            let vertices = n(&accessors[position]["count"])?;
            if let Some(uv) = p["attributes"].get("TEXCOORD_0")
                && n(&accessors[n(uv)?]["count"])? != vertices
            {
                return Err(format!(
                    "primitive {p}: texture coordinates for other vertices"
                ));
            }
            if data[indices].iter().any(|&i| i as usize >= vertices)
                || n(&accessors[indices]["count"])? % 3 != 0
                || n(&p["material"])? >= materials
            {
                return Err(format!("primitive {p} refers outside"));
            }
        }
    }
    let images = doc["images"].as_array().cloned().unwrap_or_default();
    for image in &images {
        let view = &views[n(&image["bufferView"])?];
        let start = n(&view["byteOffset"])?;
        if image["mimeType"] != "image/png"
            || bin.get(start..start + 8) != Some(b"\x89PNG\r\n\x1a\n")
        {
            return Err(format!("image {image} is not a PNG"));
        }
    }
    let textures = doc["textures"].as_array().cloned().unwrap_or_default();
    if textures
        .iter()
        .any(|t| n(&t["source"]).unwrap() >= images.len())
    {
        return Err("a texture names no image".into());
    }
    for m in doc["materials"].as_array().ok_or("no materials")? {
        if let Some(t) = m["pbrMetallicRoughness"].get("baseColorTexture")
            && n(&t["index"])? >= textures.len()
        {
            return Err(format!("material {m} names no texture"));
        }
    }
    let meshes = doc["meshes"].as_array().map_or(0, Vec::len);
    let nodes = doc["nodes"].as_array().ok_or("no nodes")?;
    for node in nodes {
        if node.get("mesh").is_some_and(|m| n(m).unwrap() >= meshes) {
            return Err(format!("node {node} names no mesh"));
        }
    }
    Ok((doc, data))
}

/// Every example scene exports as glTF, OBJ and TSurf that readers written from the formats'
/// descriptions accept, with one object for each layer that shows.
#[test]
fn every_example_exports_as_meshes_other_tools_read() {
    let scenes = example_scenes();
    assert!(scenes.len() >= 5);
    for path in scenes {
        let mut scene = geosketch_core::file::load_scene(&path).unwrap();
        // On a coarser grid, to keep the test quick: the events are in metres.
        scene.grid.columns = scene.grid.columns.map(|n| n.min(64));
        let model = Model::new(scene).unwrap();
        let mesh = model_mesh(&model, &MeshOptions::default()).unwrap();
        let name = path.display();
        assert!(!mesh.layers.is_empty(), "{name}");
        for layer in &mesh.layers {
            closed(layer).unwrap_or_else(|e| panic!("{name}: {e}"));
        }

        for patterns in [false, true] {
            let (doc, data) = check_glb(&gltf::model_glb(&mesh, patterns))
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(doc["meshes"].as_array().unwrap().len(), mesh.layers.len());
            // The file's vertices are the mesh's, in order and in glTF's axes (y up, z south,
            // from the middle of the floor), to f32's precision; walls' copies follow them.
            let [lx, ly, lz] = mesh.size_m;
            for (m, layer) in doc["meshes"].as_array().unwrap().iter().zip(&mesh.layers) {
                let at = m["primitives"][0]["attributes"]["POSITION"]
                    .as_u64()
                    .unwrap();
                let written = &data[at as usize];
                assert!(written.len() >= 3 * layer.positions.len());
                for (p, q) in layer.positions.iter().zip(written.chunks(3)) {
                    let want = [p[0] - 0.5 * lx, p[2], 0.5 * ly - p[1]];
                    let near = q
                        .iter()
                        .zip(want)
                        .all(|(a, b)| (a - b).abs() <= 1e-6 * (lx + ly + lz));
                    assert!(near, "{name}: {p:?} is written as {q:?}");
                }
            }
            // With patterns, every patterned layer's material has its texture, a PNG.
            let textured = mesh.layers.iter().filter(|l| l.pattern.is_some()).count();
            let images = doc["images"].as_array().map_or(0, Vec::len);
            assert_eq!(images > 0, patterns && textured > 0, "{name}");
        }

        let (text, mtl) = obj::model_obj(&mesh, "model.mtl");
        let mut vertices = 0;
        let (mut faces, mut objects) = (0, 0);
        for line in text.lines() {
            let mut words = line.split_whitespace();
            match words.next() {
                Some("v") => {
                    let xyz: Vec<f64> = words.map(|w| w.parse().unwrap()).collect();
                    assert_eq!(xyz.len(), 3, "{name}: {line}");
                    vertices += 1;
                }
                Some("f") => {
                    let refs: Vec<usize> = words.map(|w| w.parse().unwrap()).collect();
                    assert!(refs.len() == 3 && refs.iter().all(|&r| r >= 1 && r <= vertices));
                    faces += 1;
                }
                Some("o") => objects += 1,
                Some("usemtl") => {
                    let m = words.next().unwrap();
                    assert!(
                        mtl.lines().any(|l| l == format!("newmtl {m}")),
                        "{name}: {m}"
                    );
                }
                _ => {}
            }
        }
        assert_eq!(objects, mesh.layers.len());
        assert_eq!(
            faces,
            mesh.layers.iter().map(|l| l.triangles.len()).sum::<usize>()
        );

        let ts = tsurf::model_tsurf(&mesh);
        let mut surfaces = 0;
        let mut ids = std::collections::HashSet::new();
        for line in ts.lines() {
            let words: Vec<&str> = line.split_whitespace().collect();
            match words.first().copied() {
                Some("GOCAD") => {
                    assert_eq!(words[1..], ["TSurf", "1"]);
                    surfaces += 1;
                    ids.clear();
                }
                Some("VRTX") => {
                    assert_eq!(words.len(), 5, "{name}: {line}");
                    assert!(words[2..].iter().all(|w| w.parse::<f64>().is_ok()));
                    assert!(ids.insert(words[1].to_string()), "{name}: {line}");
                }
                Some("TRGL") => assert!(words[1..].iter().all(|w| ids.contains(*w)), "{line}"),
                _ => {}
            }
        }
        assert_eq!(
            ts.matches("\nEND\n").count() + usize::from(ts.starts_with("END")),
            surfaces
        );
        assert!(surfaces >= 1 && surfaces <= mesh.layers.len(), "{name}");

        check_grid(&model, &name.to_string());
        check_vtu(&model, &name.to_string());
    }
}

/// The top surface as an ESRI ASCII grid, read as the format describes it: the header's keys,
/// then a row of numbers for each row of columns, north first.
fn check_grid(model: &Model, name: &str) {
    use geosketch_core::interchange::{GridOf, model_grid};
    let text = model_grid(model, GridOf::Top).to_text();
    let mut lines = text.lines().peekable();
    let mut header = HashMap::new();
    // Keys (`cellsize`, or `dx` and `dy` where the columns are not square), then the rows.
    while let Some(line) = lines.next_if(|l| l.starts_with(|c: char| c.is_ascii_alphabetic())) {
        let mut words = line.split_whitespace();
        let key = words.next().unwrap().to_ascii_lowercase();
        header.insert(key, words.next().unwrap().parse::<f64>().unwrap());
    }
    assert!(header.len() == 6 || header.len() == 7, "{name}: {header:?}");
    let [nx, ny] = model.grid().columns;
    assert_eq!(header["ncols"], f64::from(nx), "{name}");
    assert_eq!(header["nrows"], f64::from(ny), "{name}");
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split_whitespace().map(|w| w.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), ny as usize, "{name}");
    assert!(rows.iter().all(|r| r.len() == nx as usize), "{name}");
}

/// The model's cells as `.vtu`, read with an XML parser up to the appended data: as many
/// cells as the columns have intervals, eight corners each, and every array as long as its
/// declaration says.
fn check_vtu(model: &Model, name: &str) {
    let bytes = geosketch_core::interchange::vtk::model_vtu(model);
    let marker = b"<AppendedData encoding=\"raw\">\n_";
    let at = bytes
        .windows(marker.len())
        .position(|w| w == marker)
        .unwrap();
    let data = &bytes[at + marker.len()..];
    let xml = format!(
        "{}</VTKFile>",
        String::from_utf8(bytes[..at].to_vec()).unwrap()
    );
    let doc = roxmltree::Document::parse(&xml).unwrap();
    let piece = doc.descendants().find(|n| n.has_tag_name("Piece")).unwrap();
    let count = |a: &str| piece.attribute(a).unwrap().parse::<usize>().unwrap();
    let (points, cells) = (count("NumberOfPoints"), count("NumberOfCells"));
    let [nx, ny] = model.grid().columns;
    let intervals: usize = (0..ny)
        .flat_map(|j| (0..nx).map(move |i| (i, j)))
        .map(|(i, j)| model.column(i, j).len())
        .sum();
    assert_eq!(cells, intervals, "{name}");
    for array in doc.descendants().filter(|n| n.has_tag_name("DataArray")) {
        let offset: usize = array.attribute("offset").unwrap().parse().unwrap();
        let size = match array.attribute("type").unwrap() {
            "Float64" | "Int64" => 8,
            "Float32" | "Int32" => 4,
            "UInt8" => 1,
            t => panic!("{name}: type {t}"),
        };
        let components: usize = array
            .attribute("NumberOfComponents")
            .unwrap()
            .parse()
            .unwrap();
        let values = match array.attribute("Name").unwrap() {
            "Points" => points,
            "connectivity" => 8 * cells,
            _ => cells,
        };
        let length = u64::from_le_bytes(data[offset..offset + 8].try_into().unwrap()) as usize;
        assert_eq!(
            length,
            size * components * values,
            "{name}: {:?}",
            array.attribute("Name")
        );
        assert!(offset + 8 + length <= data.len(), "{name}");
    }
}
