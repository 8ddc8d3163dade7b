// scene.wgsl: what the renderer's pipelines share: the view, the columns and the layer styles.
// Prepended (after common.wgsl) to bounds.wgsl and raycast.wgsl.

// Per-frame (and per-view-setting) uniform.
struct View {
    clip_to_world: mat4x4f,
    box_size: vec4f,            // Lx, Ly, Lz, vertical exaggeration (heights drawn this many times taller)
    columns: vec2u,             // nx, ny
    layer_count: u32,           // layers in the style table (the sea is the last one)
    mip_levels: u32,
    cell: vec4f,                // dx, dy, 1/dx, 1/dy
    cut: vec4f,                 // x, y, has_x, has_y
    section: vec4f,             // nx, ny, k, on: the section view removes nx x + ny y > k
    sea: vec4f,                 // level, visible (0/1), 0, 0
    image: vec4f,               // width, height, 1/width, 1/height (of the target)
    background: vec4f,          // linear rgb
    light: vec4f,               // unit vector towards the light
    shading: vec4f,             // ambient, diffuse, separator line brightness, patterns turn with the bedding (0/1)
    pixel: vec4f,               // footprint: angle per pixel (perspective) or size (ortho); is_ortho; line width in px; max steps
    look: vec4f,                // metres per pattern pixel, pattern ink strength, patterns on the top (0/1), top coloured by height (0/1)
    mips: array<vec4u, 16>,     // per level: offset, width, height, 0
}

// How a layer looks in this view.
struct LayerStyle {
    color: vec4f,               // linear rgb, opacity
    slot: u32,                  // stacking rank
    group: u32,                 // layers of one group (non-zero) draw no line between them
    flags: u32,                 // 1 water, 2 visible
    stair_x: f32,               // staircase: the layer exists where x <= stair_x
    offset: f32,                // exploded view: raised by this much
    pattern: u32,               // FGDC rock pattern number (patterns.wgsl), 0 for none
    pattern_scale: f32,         // times the pattern's nominal size
    guide: u32,                 // where its event's pattern guide is in the mips buffer, 0 for none
}

const STYLE_WATER: u32 = 1u;
const STYLE_VISIBLE: u32 = 2u;

@group(0) @binding(0) var<uniform> view: View;
@group(0) @binding(1) var<storage, read> starts: array<u32>;
@group(0) @binding(2) var<storage, read> counts: array<u32>;
@group(0) @binding(3) var<storage, read> intervals: array<Interval>;
@group(0) @binding(4) var<storage, read> uid_first: array<u32>;
@group(0) @binding(5) var<storage, read> styles: array<LayerStyle>;

// The style index of a layer key, or NO_LAYER.
fn style_of(key: u32) -> u32 {
    let k = key & KEY_MASK;
    let uid = k / 4096u;
    if (uid >= arrayLength(&uid_first)) {
        return NO_LAYER;
    }
    let first = uid_first[uid];
    if (first == NO_LAYER) {
        return NO_LAYER;
    }
    return first + k % 4096u;
}

fn column_index(i: u32, j: u32) -> u32 {
    return column_slot(i, j, view.columns);
}

// The columns at the corners of quad (qi, qj) as (i0, j0, i1, j1): the quad lies between
// columns i0 and i1 and rows j0 and j1 (a quad on the border repeats its edge columns).
fn quad_span(qi: u32, qj: u32) -> vec4u {
    let nx = view.columns.x;
    let ny = view.columns.y;
    let i0 = u32(clamp(i32(qi) - 1, 0, i32(nx) - 1));
    let j0 = u32(clamp(i32(qj) - 1, 0, i32(ny) - 1));
    return vec4u(i0, j0, min(qi, nx - 1u), min(qj, ny - 1u));
}

// Row-major indices (for per-column arrays such as the bounds) of the corners of quad
// (qi, qj): 00, 10, 01, 11.
fn quad_corners_row_major(qi: u32, qj: u32) -> vec4u {
    let s = quad_span(qi, qj);
    let nx = view.columns.x;
    return vec4u(s.y * nx + s.x, s.y * nx + s.z, s.w * nx + s.x, s.w * nx + s.z);
}
