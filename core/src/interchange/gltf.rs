//! The model's meshes as binary glTF 2.0 (`.glb`), for Blender and web viewers: one node and
//! one mesh per layer, named after its material and event, with a material of its colour and
//! opacity, and its rock pattern as a repeating texture.
//!
//! glTF's axes are y up and z towards the viewer; east is x, north is -z. Positions are metres
//! from the middle of the box's floor, so that viewers find the model at their origin; where
//! that middle lies on the Earth (on a terrain) is in the root node's `extras`. Without
//! normals, viewers shade each triangle flat, which suits a block with sharp edges.
//!
//! A pattern lies on the map on tops and bottoms (north up) and upright on the walls, at one
//! pattern pixel for every thousandth of the box's width: the size it has in a view of the
//! block about a thousand pixels wide. Walls take vertices of their own, since their texture
//! coordinates are not the top's.

use serde_json::{Value, json};

use super::mesh::{LayerMesh, ModelMesh};
use crate::pattern;

/// glTF's numbers for a float, an unsigned int, vertex and index buffers, triangles, and the
/// sampler's linear, mipmapped and repeating modes.
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const TRIANGLES: u32 = 4;
const LINEAR: u32 = 9729;
const LINEAR_MIPMAP_LINEAR: u32 = 9987;
const REPEAT: u32 = 10497;

/// Texels for each pattern pixel in a pattern's texture, at least (see [`texture`]).
const TEXELS_PER_PX: f64 = 4.0;

/// The binary chunk being written, and the views into it.
#[derive(Default)]
struct Bin {
    bytes: Vec<u8>,
    views: Vec<Value>,
}

impl Bin {
    /// Appends `bytes` (4-byte aligned) as a view of its own; returns the view's number.
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        let mut view = json!({
            "buffer": 0,
            "byteOffset": self.bytes.len(),
            "byteLength": bytes.len(),
        });
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.bytes.extend_from_slice(bytes);
        self.views.push(view);
        self.views.len() - 1
    }
}

/// A layer's vertices and triangles as written: on a patterned layer, walls with vertices of
/// their own and every vertex's texture coordinates (in tiles).
struct Written {
    positions: Vec<[f32; 3]>,
    uv: Vec<[f32; 2]>,
    indices: Vec<u32>,
}

/// `mesh` as `.glb` bytes, with the layers' rock patterns as textures when `patterns`.
pub fn model_glb(mesh: &ModelMesh, patterns: bool) -> Vec<u8> {
    let [lx, ly, _] = mesh.size_m;
    let px_m = lx.max(ly) / 1000.0;
    let mut bin = Bin::default();
    let (mut accessors, mut meshes, mut materials, mut nodes) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut images, mut textures) = (Vec::new(), Vec::new());
    // One glTF material for each material and colour (the steps of a sequence differ).
    let mut looks = Vec::new();
    for (k, layer) in mesh.layers.iter().enumerate() {
        // The pattern's tile and its texture (encoding into memory does not fail).
        let tile = layer
            .pattern
            .filter(|_| patterns)
            .and_then(|(code, scale)| pattern::tile(code, scale))
            .and_then(|t| texture(&t, layer.color).map(|png| (t, png)));
        let w = written(
            layer,
            [lx, ly],
            tile.as_ref().map(|t| t.0.size.map(|s| s * px_m)),
        );
        let mut attributes = json!({ "POSITION": accessors.len() });
        accessors.push(accessor(&mut bin, &w.positions, ARRAY_BUFFER));
        if tile.is_some() {
            attributes["TEXCOORD_0"] = json!(accessors.len());
            accessors.push(accessor(&mut bin, &w.uv, ARRAY_BUFFER));
        }
        let indices = accessors.len();
        accessors.push(accessor(
            &mut bin,
            &w.indices.iter().map(|&i| [i]).collect::<Vec<_>>(),
            ELEMENT_ARRAY_BUFFER,
        ));
        let key = (layer.material, layer.color);
        let material = match looks.iter().position(|l| *l == key) {
            Some(m) => m,
            None => {
                looks.push(key);
                let same_name = looks.iter().filter(|l| l.0 == layer.material).count();
                let name = if same_name == 1 {
                    layer.material_name.clone()
                } else {
                    format!("{} {same_name}", layer.material_name)
                };
                let opacity = layer.opacity.clamp(0.0, 1.0);
                let mut pbr = json!({ "metallicFactor": 0.0, "roughnessFactor": 0.9 });
                match &tile {
                    Some((_, png)) => {
                        let view = bin.view(png, None);
                        images.push(
                            json!({ "name": name, "bufferView": view, "mimeType": "image/png" }),
                        );
                        textures.push(json!({ "sampler": 0, "source": images.len() - 1 }));
                        pbr["baseColorTexture"] = json!({ "index": textures.len() - 1 });
                        pbr["baseColorFactor"] = json!([1.0, 1.0, 1.0, opacity]);
                    }
                    None => {
                        let [r, g, b] = layer.color.linear();
                        pbr["baseColorFactor"] = json!([r, g, b, opacity]);
                    }
                }
                materials.push(json!({
                    "name": name,
                    "pbrMetallicRoughness": pbr,
                    "alphaMode": if opacity >= 1.0 { "OPAQUE" } else { "BLEND" },
                }));
                looks.len() - 1
            }
        };
        meshes.push(json!({
            "name": layer.name,
            "primitives": [{
                "attributes": attributes,
                "indices": indices,
                "material": material,
                "mode": TRIANGLES,
            }],
        }));
        nodes.push(json!({ "name": layer.name, "mesh": k }));
    }
    let root = nodes.len();
    nodes.push(json!({
        "name": "geosketch model",
        "children": (0..root).collect::<Vec<_>>(),
        "extras": {
            "box_m": mesh.size_m,
            "origin_map_m": [mesh.corner[0] + 0.5 * lx, mesh.corner[1] + 0.5 * ly],
            "origin_elevation_m": mesh.datum_m,
            "axes": "x east, y up, z south; metres",
        },
    }));
    let mut document: Value = json!({
        "asset": { "version": "2.0", "generator": "geosketch" },
        "scene": 0,
        "scenes": [{ "name": "geosketch", "nodes": [root] }],
        "nodes": nodes,
    });
    // glTF allows no empty arrays or buffers: a model with nothing shown has only its node.
    if !meshes.is_empty() {
        document["meshes"] = json!(meshes);
        document["materials"] = json!(materials);
        document["accessors"] = json!(accessors);
        document["bufferViews"] = json!(bin.views);
        document["buffers"] = json!([{ "byteLength": bin.bytes.len() }]);
    }
    if !textures.is_empty() {
        document["images"] = json!(images);
        document["textures"] = json!(textures);
        document["samplers"] = json!([{
            "magFilter": LINEAR,
            "minFilter": LINEAR_MIPMAP_LINEAR,
            "wrapS": REPEAT,
            "wrapT": REPEAT,
        }]);
    }
    glb(
        &serde_json::to_vec(&document).unwrap_or_default(),
        bin.bytes,
    )
}

/// An accessor of float vectors (or, for indices, unsigned ints) in a view of its own, with
/// the bounds glTF asks of vertex positions (given for all).
fn accessor<const N: usize, T>(bin: &mut Bin, values: &[[T; N]], target: u32) -> Value
where
    T: Copy + PartialOrd + Into<f64> + ToLe,
{
    let bytes: Vec<u8> = values.iter().flatten().flat_map(|v| v.to_le()).collect();
    let view = bin.view(&bytes, Some(target));
    let bound = |better: fn(f64, f64) -> bool| -> Vec<f64> {
        (0..N)
            .map(|k| {
                values
                    .iter()
                    .map(|v| v[k].into())
                    .reduce(|a, b| if better(b, a) { b } else { a })
                    .unwrap_or(0.0)
            })
            .collect()
    };
    let (component, kind) = match (target, N) {
        (ELEMENT_ARRAY_BUFFER, _) => (UNSIGNED_INT, "SCALAR"),
        (_, 2) => (FLOAT, "VEC2"),
        _ => (FLOAT, "VEC3"),
    };
    json!({
        "bufferView": view,
        "componentType": component,
        "count": values.len(),
        "type": kind,
        "min": bound(|a, b| a < b),
        "max": bound(|a, b| a > b),
    })
}

/// Little-endian bytes of a value glTF stores.
trait ToLe {
    fn to_le(self) -> [u8; 4];
}

impl ToLe for f32 {
    fn to_le(self) -> [u8; 4] {
        self.to_le_bytes()
    }
}

impl ToLe for u32 {
    fn to_le(self) -> [u8; 4] {
        self.to_le_bytes()
    }
}

/// A layer's vertices in glTF's axes, and, with a tile of `tile_m` metres, texture coordinates
/// in tiles: on the map for tops and bottoms, upright for walls.
fn written(layer: &LayerMesh, [lx, ly]: [f64; 2], tile_m: Option<[f64; 2]>) -> Written {
    let axes = |p: [f64; 3]| {
        [
            (p[0] - 0.5 * lx) as f32,
            p[2] as f32,
            (0.5 * ly - p[1]) as f32,
        ]
    };
    let mut w = Written {
        positions: layer.positions.iter().map(|&p| axes(p)).collect(),
        uv: Vec::new(),
        indices: Vec::new(),
    };
    let Some([tw, th]) = tile_m else {
        w.indices = layer.triangles.iter().flatten().copied().collect();
        return w;
    };
    // North up on the map (image rows run down).
    w.uv = layer
        .positions
        .iter()
        .map(|p| [(p[0] / tw) as f32, (-p[1] / th) as f32])
        .collect();
    let walls = 2 * layer.top_triangles;
    w.indices = layer.triangles[..walls].iter().flatten().copied().collect();
    for t in &layer.triangles[walls..] {
        let p = t.map(|k| layer.positions[k as usize]);
        // A wall runs along x or along y; the pattern lies along it, upright.
        let spread = |a: usize| {
            let v = p.map(|q| q[a]);
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                - v.iter().copied().fold(f64::INFINITY, f64::min)
        };
        let along = usize::from(spread(1) > spread(0));
        for q in p {
            w.indices.push(w.positions.len() as u32);
            w.positions.push(axes(q));
            w.uv.push([(q[along] / tw) as f32, (-q[2] / th) as f32]);
        }
    }
    w
}

/// A pattern's tile over a layer's colour as PNG bytes (sRGB, as glTF's colour textures are).
fn texture(tile: &pattern::Tile, color: crate::material::Rgb) -> Option<Vec<u8>> {
    // Sides of a power of two, which every viewer can repeat and mipmap; the tile is stretched
    // to fit (the coordinates count tiles, not texels).
    let size = tile
        .size
        .map(|s| ((s * TEXELS_PER_PX).round().max(4.0) as u32).next_power_of_two());
    let pixel = (tile.size[0] / f64::from(size[0])).min(tile.size[1] / f64::from(size[1]));
    let mut rgba = Vec::with_capacity((size[0] * size[1] * 4) as usize);
    for y in 0..size[1] {
        for x in 0..size[0] {
            let p = [
                (f64::from(x) + 0.5) / f64::from(size[0]) * tile.size[0],
                (f64::from(y) + 0.5) / f64::from(size[1]) * tile.size[1],
            ];
            let keep = 1.0 - pattern::INK * tile.ink(p, pixel);
            rgba.extend(color.0.map(|c| (f64::from(c) * keep).round() as u8));
            rgba.push(255);
        }
    }
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, size[0], size[1]);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().ok()?;
    writer.write_image_data(&rgba).ok()?;
    writer.finish().ok()?;
    Some(out)
}

/// The binary container: a 12-byte header, the JSON chunk (padded with spaces) and, unless
/// empty, the binary chunk (padded with zeros), each 4-byte aligned.
fn glb(json: &[u8], mut bin: Vec<u8>) -> Vec<u8> {
    let mut json = json.to_vec();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let mut out = Vec::with_capacity(total);
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(json);
    if !bin.is_empty() {
        out.extend((bin.len() as u32).to_le_bytes());
        out.extend(b"BIN\0");
        out.extend(bin);
    }
    out
}
