//! The evaluated model as a VTK unstructured grid (`.vtu`, VTK's XML format), for ParaView and
//! the tools built on VTK: every interval of every column is a hexahedron over the column's
//! cell, from the interval's bottom to its top, with the layer, its event and its material as
//! cell data. The cells are the model exactly (no resampling): their volumes add up to
//! [`Model::layer_volumes_m3`].
//!
//! Points and cells are written as raw little-endian binary in the file's appended section
//! (`header_type="UInt64"`), which VTK reads directly; an XML comment lists the layers and
//! materials the numbers stand for.

use std::fmt::Write as _;

use crate::Model;
use crate::column::with_bottoms;

/// VTK's cell type number of a hexahedron.
const VTK_HEXAHEDRON: u8 = 12;

/// The model as `.vtu` bytes. Coordinates are those of [`super::model_grid`]: map metres and
/// heights above the floor, or, on a terrain, where its elevation model lies and elevations.
pub fn model_vtu(model: &Model) -> Vec<u8> {
    let scene = model.scene();
    let grid = model.grid();
    let (corner, datum) = super::placement(scene);
    let [nx, ny] = grid.columns;
    let [dx, dy] = grid.cell_size_m();
    let layers = scene.layers();
    let layer_index = |id: crate::LayerId| layers.iter().position(|l| l.id == id);

    let mut points: Vec<f64> = Vec::new();
    let mut connectivity: Vec<i64> = Vec::new();
    let mut layer: Vec<i32> = Vec::new();
    let mut event: Vec<i32> = Vec::new();
    let mut material: Vec<i32> = Vec::new();
    let mut thickness: Vec<f32> = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let column = model.column(i, j);
            if column.is_empty() {
                continue;
            }
            let x0 = corner[0] + f64::from(i) * dx;
            let y0 = corner[1] + f64::from(j) * dy;
            // Four corners at each level: the floor, then every interval's top.
            let first = (points.len() / 3) as i64;
            let level = |z: f64, points: &mut Vec<f64>| {
                for [x, y] in [[x0, y0], [x0 + dx, y0], [x0 + dx, y0 + dy], [x0, y0 + dy]] {
                    points.extend([x, y, z + datum]);
                }
            };
            level(0.0, &mut points);
            for (k, (bottom, iv)) in with_bottoms(column).enumerate() {
                level(f64::from(iv.top), &mut points);
                let below = first + 4 * k as i64;
                connectivity.extend((0..4).map(|c| below + c));
                connectivity.extend((0..4).map(|c| below + 4 + c));
                let index = layer_index(iv.layer());
                layer.push(index.map_or(-1, |k| k as i32));
                event.push(index.map_or(-1, |k| layers[k].event as i32));
                material.push(index.map_or(-1, |k| layers[k].material.0 as i32));
                thickness.push(iv.top - bottom);
            }
        }
    }
    let cells = layer.len();
    let offsets: Vec<i64> = (1..=cells as i64).map(|k| 8 * k).collect();
    let types = vec![VTK_HEXAHEDRON; cells];
    // Smaller types where they hold every value: 32-bit indices below 2^31 points and cells
    // (a model of more would not be opened anyway), 32-bit coordinates where they keep a
    // centimetre (within 100 km of the origin; a terrain's projected coordinates are not).
    let wide_indices = 8 * cells as u64 > i32::MAX as u64;
    let wide_points = points.iter().any(|v| v.abs() > 1e5);
    let indices = |v: &[i64]| -> Vec<u8> {
        if wide_indices {
            v.iter().flat_map(|x| x.to_le_bytes()).collect()
        } else {
            v.iter().flat_map(|&x| (x as i32).to_le_bytes()).collect()
        }
    };
    let index_type = if wide_indices { "Int64" } else { "Int32" };
    let point_type = if wide_points { "Float64" } else { "Float32" };

    // The appended arrays, each a UInt64 byte count and its bytes, in the order declared.
    let mut data: Vec<u8> = Vec::new();
    let mut offset_of = Vec::new();
    let mut append = |bytes: Vec<u8>| {
        offset_of.push(data.len());
        data.extend((bytes.len() as u64).to_le_bytes());
        data.extend(bytes);
    };
    append(if wide_points {
        points.iter().flat_map(|v| v.to_le_bytes()).collect()
    } else {
        points
            .iter()
            .flat_map(|&v| (v as f32).to_le_bytes())
            .collect()
    });
    append(indices(&connectivity));
    append(indices(&offsets));
    append(types);
    append(layer.iter().flat_map(|v| v.to_le_bytes()).collect());
    append(event.iter().flat_map(|v| v.to_le_bytes()).collect());
    append(material.iter().flat_map(|v| v.to_le_bytes()).collect());
    append(thickness.iter().flat_map(|v| v.to_le_bytes()).collect());

    let mut xml = String::new();
    let _ = writeln!(xml, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        xml,
        "<!-- geosketch model: each interval of each column a hexahedron."
    );
    let _ = writeln!(xml, "     layer (in time order): event, material");
    for (k, l) in layers.iter().enumerate() {
        let name = scene.events[l.event].name.as_deref().unwrap_or("");
        let _ = writeln!(
            xml,
            "     {k}: event {} {}{}, step {}, {}",
            l.event,
            scene.events[l.event].kind.name(),
            if name.is_empty() {
                String::new()
            } else {
                format!(" {:?}", comment_safe(name))
            },
            l.step,
            l.role.name()
        );
    }
    let _ = writeln!(xml, "     material:");
    for (k, m) in scene.materials.iter().enumerate() {
        let _ = writeln!(xml, "     {k}: {} ({})", comment_safe(&m.name), m.color);
    }
    let _ = writeln!(xml, "-->");
    let _ = writeln!(
        xml,
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
    );
    let _ = writeln!(xml, "<UnstructuredGrid>");
    let _ = writeln!(
        xml,
        "<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{cells}\">",
        points.len() / 3
    );
    let array = |ty: &str, name: &str, components: usize, k: usize| {
        format!(
            "<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{components}\" format=\"appended\" offset=\"{}\"/>\n",
            offset_of[k]
        )
    };
    xml.push_str("<Points>\n");
    xml.push_str(&array(point_type, "Points", 3, 0));
    xml.push_str("</Points>\n<Cells>\n");
    xml.push_str(&array(index_type, "connectivity", 1, 1));
    xml.push_str(&array(index_type, "offsets", 1, 2));
    xml.push_str(&array("UInt8", "types", 1, 3));
    xml.push_str("</Cells>\n<CellData Scalars=\"layer\">\n");
    xml.push_str(&array("Int32", "layer", 1, 4));
    xml.push_str(&array("Int32", "event", 1, 5));
    xml.push_str(&array("Int32", "material", 1, 6));
    xml.push_str(&array("Float32", "thickness_m", 1, 7));
    xml.push_str("</CellData>\n</Piece>\n</UnstructuredGrid>\n<AppendedData encoding=\"raw\">\n_");
    let mut out = xml.into_bytes();
    out.extend(data);
    out.extend(b"\n</AppendedData>\n</VTKFile>\n");
    out
}

/// A name as an XML comment may hold it (no `--`).
fn comment_safe(name: &str) -> String {
    name.replace("--", "- -")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    /// A reader of what [`model_vtu`] writes, written from VTK's description of the format:
    /// the XML up to the appended data, then each array at its offset.
    struct Vtu {
        points: Vec<f64>,
        connectivity: Vec<i64>,
        offsets: Vec<i64>,
        types: Vec<u8>,
        layer: Vec<i32>,
    }

    fn read_vtu(bytes: &[u8]) -> Vtu {
        let marker = b"<AppendedData encoding=\"raw\">\n_";
        let at = bytes
            .windows(marker.len())
            .position(|w| w == marker)
            .expect("appended data");
        let data = &bytes[at + marker.len()..];
        let mut xml = String::from_utf8(bytes[..at].to_vec()).unwrap();
        xml.push_str("</VTKFile>");
        let doc = roxmltree::Document::parse(&xml).unwrap();
        let piece = doc.descendants().find(|n| n.has_tag_name("Piece")).unwrap();
        let count = |a: &str| piece.attribute(a).unwrap().parse::<usize>().unwrap();
        let (n_points, n_cells) = (count("NumberOfPoints"), count("NumberOfCells"));
        // An array's declared type and its bytes.
        let raw = |name: &str| -> (&str, &[u8]) {
            let node = doc
                .descendants()
                .find(|n| n.has_tag_name("DataArray") && n.attribute("Name") == Some(name))
                .unwrap();
            let offset: usize = node.attribute("offset").unwrap().parse().unwrap();
            let len = u64::from_le_bytes(data[offset..offset + 8].try_into().unwrap()) as usize;
            (
                node.attribute("type").unwrap(),
                &data[offset + 8..offset + 8 + len],
            )
        };
        let f64s = |(ty, b): (&str, &[u8])| -> Vec<f64> {
            match ty {
                "Float64" => b
                    .chunks(8)
                    .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
                    .collect(),
                "Float32" => b
                    .chunks(4)
                    .map(|c| f64::from(f32::from_le_bytes(c.try_into().unwrap())))
                    .collect(),
                other => panic!("points of type {other}"),
            }
        };
        let i64s = |(ty, b): (&str, &[u8])| -> Vec<i64> {
            match ty {
                "Int64" => b
                    .chunks(8)
                    .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
                    .collect(),
                "Int32" => b
                    .chunks(4)
                    .map(|c| i64::from(i32::from_le_bytes(c.try_into().unwrap())))
                    .collect(),
                other => panic!("indices of type {other}"),
            }
        };
        let v = Vtu {
            points: f64s(raw("Points")),
            connectivity: i64s(raw("connectivity")),
            offsets: i64s(raw("offsets")),
            types: raw("types").1.to_vec(),
            layer: raw("layer")
                .1
                .chunks(4)
                .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
                .collect(),
        };
        assert_eq!(v.points.len(), 3 * n_points);
        assert_eq!(
            (v.offsets.len(), v.types.len(), v.layer.len()),
            (n_cells, n_cells, n_cells)
        );
        v
    }

    /// The cells' volumes, summed by layer, are the model's layer volumes; every cell is a
    /// hexahedron with its points in the file, its bottom face below its top face.
    #[test]
    fn cell_volumes_are_the_layer_volumes() {
        let mut scene = crate::Scene::new(
            crate::Grid {
                columns: [12, 9],
                size_m: [600.0, 450.0, 200.0],
            },
            crate::material::palette(),
        );
        for (t, m) in [(20.0, 0), (35.0, 1)] {
            scene.push(
                None,
                crate::EventKind::Layer(crate::event::Layer {
                    thickness_m: t,
                    material: crate::MaterialId(m),
                }),
            );
        }
        scene.push(
            None,
            crate::EventKind::River(crate::event::River {
                paths: vec![crate::stroke::Stroke::from_xy(&[
                    [0.0, 200.0],
                    [600.0, 260.0],
                ])],
                params: crate::event::RiverParams {
                    width_m: 150.0,
                    depth_m: 40.0,
                    fill: Some(crate::MaterialId(2)),
                },
            }),
        );
        // On a terrain too: projected coordinates, written as 64-bit floats.
        let hill = super::super::Raster::from_fn(
            [6, 5],
            [431_000.0, 5_120_000.0],
            [100.0, 90.0],
            |i, r| 300.0 + 10.0 * i as f64 - 4.0 * r as f64,
        );
        let on_terrain =
            super::super::dem::with_terrain(&scene, "hill.asc", hill, "bedrock", Some(250.0))
                .unwrap();
        for scene in [scene, on_terrain] {
            volumes_match(&Model::new(scene).unwrap());
        }
    }

    fn volumes_match(model: &Model) {
        let bytes = model_vtu(model);
        let text = String::from_utf8_lossy(&bytes[..2000.min(bytes.len())]).into_owned();
        let terrain = model
            .scene()
            .events
            .iter()
            .any(|e| matches!(e.kind, crate::EventKind::Terrain(_)));
        assert_eq!(text.contains("type=\"Float64\" Name=\"Points\""), terrain);
        let v = read_vtu(&bytes);
        let layers = model.scene().layers();
        let mut volumes: BTreeMap<crate::LayerId, f64> = BTreeMap::new();
        let point = |k: i64| {
            let k = 3 * k as usize;
            [v.points[k], v.points[k + 1], v.points[k + 2]]
        };
        for (c, &end) in v.offsets.iter().enumerate() {
            assert_eq!(v.types[c], VTK_HEXAHEDRON);
            let ids = &v.connectivity[(end - 8) as usize..end as usize];
            let p: Vec<[f64; 3]> = ids.iter().map(|&k| point(k)).collect();
            let (bottom, top) = (p[0][2], p[4][2]);
            assert!(top > bottom);
            for k in 0..4 {
                assert_eq!(
                    (p[k][0], p[k][1], p[k][2]),
                    (p[k + 4][0], p[k + 4][1], bottom)
                );
                assert_eq!(p[k + 4][2], top);
            }
            let area = (p[2][0] - p[0][0]) * (p[2][1] - p[0][1]);
            assert!(area > 0.0, "counter-clockwise from above");
            *volumes.entry(layers[v.layer[c] as usize].id).or_default() += area * (top - bottom);
        }
        let want = model.layer_volumes_m3();
        assert_eq!(volumes.len(), want.len());
        for (id, w) in &want {
            assert!(
                (volumes[id] - w).abs() <= 1e-9 * w,
                "{id:?}: {} {w}",
                volumes[id]
            );
        }
    }
}
