// bounds.wgsl: the max-mip pyramid (Tevs et al. 2008) the ray caster skips empty space with.
//
// column_bounds: per column, the highest point any visible layer reaches in this view (its
//   top plus its exploded offset; the sea surface where the sea is shown).
// quad_max: level 0, one value per quad between column centres, (nx + 1) x (ny + 1) quads:
//   the largest of its four corner columns, so that the bilinear surfaces stay below it.
// mip_down: level L from level L - 1, the largest of 2 x 2 cells.
// Each pass covers pass_info.region only (columns for column_bounds, quads for quad_max, cells
// of the level written for mip_down; x0, y0 inclusive, x1, y1 exclusive), so an edit rebuilds
// the pyramid over its dirty tiles alone.
//
// Bind group 0: scene.wgsl's bindings 0-5, then
//   6 storage  column_bound: array<f32>   (read_write) row-major nx * ny
//   7 storage  mips: array<f32>           (read_write) all levels, offsets in view.mips
// Bind group 1:
//   0 uniform  Pass { level, region }

struct Pass {
    level: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
    region: vec4u,
}

@group(0) @binding(6) var<storage, read_write> column_bound: array<f32>;
@group(0) @binding(7) var<storage, read_write> mips: array<f32>;
@group(1) @binding(0) var<uniform> pass_info: Pass;

@compute @workgroup_size(8, 8, 1)
fn column_bounds(@builtin(global_invocation_id) id: vec3u) {
    let i = pass_info.region.x + id.x;
    let j = pass_info.region.y + id.y;
    if (i >= pass_info.region.z || j >= pass_info.region.w) {
        return;
    }
    let c = column_index(i, j);
    let base = starts[c];
    let n = counts[c];
    var bound = 0.0;
    var top = 0.0;
    for (var k = 0u; k < n; k += 1u) {
        let iv = intervals[base + k];
        top = iv.top;
        let s = style_of(iv.key);
        if (s != NO_LAYER && (styles[s].flags & STYLE_VISIBLE) != 0u) {
            bound = max(bound, iv.top + styles[s].offset);
        }
    }
    if (view.sea.y > 0.5 && view.sea.x > top) {
        bound = max(bound, view.sea.x + styles[view.layer_count - 1u].offset);
    }
    column_bound[j * view.columns.x + i] = bound;
}

@compute @workgroup_size(8, 8, 1)
fn quad_max(@builtin(global_invocation_id) id: vec3u) {
    let qi = pass_info.region.x + id.x;
    let qj = pass_info.region.y + id.y;
    if (qi >= pass_info.region.z || qj >= pass_info.region.w) {
        return;
    }
    let c = quad_corners_row_major(qi, qj);
    let m = max(
        max(column_bound[c.x], column_bound[c.y]),
        max(column_bound[c.z], column_bound[c.w]),
    );
    let level = view.mips[0];
    mips[level.x + qj * level.y + qi] = m;
}

@compute @workgroup_size(8, 8, 1)
fn mip_down(@builtin(global_invocation_id) id: vec3u) {
    let l = pass_info.level;
    let dst = view.mips[l];
    let src = view.mips[l - 1u];
    let ci = pass_info.region.x + id.x;
    let cj = pass_info.region.y + id.y;
    if (ci >= min(pass_info.region.z, dst.y) || cj >= min(pass_info.region.w, dst.z)) {
        return;
    }
    var m = 0.0;
    for (var dy = 0u; dy < 2u; dy += 1u) {
        for (var dx = 0u; dx < 2u; dx += 1u) {
            let si = min(ci * 2u + dx, src.y - 1u);
            let sj = min(cj * 2u + dy, src.z - 1u);
            m = max(m, mips[src.x + sj * src.y + si]);
        }
    }
    mips[dst.x + cj * dst.y + ci] = m;
}
