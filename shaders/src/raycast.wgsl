// raycast.wgsl: the illustrative renderer. One ray per pixel through the layer stacks.
//
// The geometry: layer k of a column spans from the top of the interval below it to its own
// top; between column centres both are interpolated bilinearly from the four neighbouring
// columns (merged in stacking order), so boundaries are smooth surfaces, not voxel steps.
// A layer may be raised (exploded view), cut back to x <= stair_x (staircase view), hidden
// (time slider), or translucent (water, the sea).
//
// Traversal: the hierarchical max-mip walk of Tevs et al. 2008 over the quads between column
// centres; at a leaf quad, the exact first contact with each candidate layer (quadratic in t).
// The entry point `march` is the baseline: the same exact leaf test, found by fixed steps of
// half a cell instead of the pyramid.
//
// Bind group 0: scene.wgsl's bindings 0-5, then
//   6 storage  column_bound: array<f32>      (read) row-major nx * ny, see bounds.wgsl
//   7 storage  mips: array<f32>              (read)
//   8 texture  output: texture_storage_2d<rgba16float, write>  linear colour
//   9 storage  stats: array<atomic<u32>, 4>  steps summed, most steps, rays

@group(0) @binding(6) var<storage, read> column_bound: array<f32>;
@group(0) @binding(7) var<storage, read> mips: array<f32>;
@group(0) @binding(8) var output: texture_storage_2d<rgba16float, write>;
@group(0) @binding(9) var<storage, read_write> stats: array<atomic<u32>, 4>;

const BIG: f32 = 3.0e38;
// Stacking orders of one round of a column lie below this (a scene has fewer layers).
const ROUND_STRIDE: u32 = 65536u;
const KIND_START: u32 = 0u;     // the ray starts inside the layer (a box side or cut face)
const KIND_TOP: u32 = 1u;       // through the layer's top surface
const KIND_BOTTOM: u32 = 2u;    // through its bottom surface (looking up at a raised layer)
const KIND_STAIR: u32 = 3u;     // through the staircase face at x = stair_x

struct Ray {
    o: vec3f,
    d: vec3f,
}

struct Hit {
    t: f32,
    style: u32,
    kind: u32,
    found: bool,
    top: vec4f,         // corner values of the layer's top, with its offset
    bottom: vec4f,      // and of its bottom
    squeeze: vec4f,     // corner values of its compaction squeeze (0 where it is absent)
}

struct Segment {
    t0: f32,
    t1: f32,
    normal: vec3f,      // of the face the segment starts on
    face: u32,          // 1 when the segment starts on a face of the block (a side or a cut)
}

fn no_hit() -> Hit {
    return Hit(BIG, NO_LAYER, 0u, false, vec4f(0.0), vec4f(0.0), vec4f(0.0));
}

fn make_ray(px: vec2f) -> Ray {
    let ndc = vec2f(px.x * view.image.z * 2.0 - 1.0, 1.0 - px.y * view.image.w * 2.0);
    let a = view.clip_to_world * vec4f(ndc, 0.0, 1.0);
    let b = view.clip_to_world * vec4f(ndc, 1.0, 1.0);
    let near = a.xyz / a.w;
    let far = b.xyz / b.w;
    return Ray(near, normalize(far - near));
}

// The top of the highest thing in the scene: the box height or the pyramid's single cell.
fn scene_height() -> f32 {
    let top = view.mips[view.mip_levels - 1u];
    return max(view.box_size.z, mips[top.x]) * 1.0001 + 1e-3;
}

// Entry and exit of the ray through the box, and the normal of the entry face.
fn box_segment(r: Ray) -> Segment {
    let hi = vec3f(view.box_size.xy, scene_height());
    let inv = 1.0 / r.d;
    let ta = (vec3f(0.0) - r.o) * inv;
    let tb = (hi - r.o) * inv;
    let lo3 = min(ta, tb);
    let hi3 = max(ta, tb);
    let t0 = max(max(lo3.x, lo3.y), max(lo3.z, 0.0));
    let t1 = min(hi3.x, min(hi3.y, hi3.z));
    var n = vec3f(0.0, 0.0, 1.0);
    if (lo3.x >= lo3.y && lo3.x >= lo3.z) {
        n = vec3f(-sign(r.d.x), 0.0, 0.0);
    } else if (lo3.y >= lo3.z) {
        n = vec3f(0.0, -sign(r.d.y), 0.0);
    } else {
        n = vec3f(0.0, 0.0, -sign(r.d.z));
    }
    return Segment(t0, t1, n, 1u);
}

// The t-range of the ray inside the half of the block the section view removes (the
// viewer's side of the section), and the normal of the section face.
fn section_removed(r: Ray) -> Segment {
    let n = vec3f(view.section.xy, 0.0);
    let f0 = dot(view.section.xy, r.o.xy) - view.section.z;
    let fd = dot(view.section.xy, r.d.xy);
    if (fd == 0.0) {
        if (f0 > 0.0) {
            return Segment(-BIG, BIG, n, 1u);
        }
        return Segment(BIG, -BIG, n, 1u);
    }
    let t = -f0 / fd;
    if (fd < 0.0) {
        return Segment(-BIG, t, n, 1u);
    }
    return Segment(t, BIG, vec3f(0.0), 1u);
}

// The t-range of the ray inside the removed corner (x > cut x, and y < cut y when both cuts
// are on), and the normal of the cut face the ray leaves it through; in the section view,
// the viewer's side of the section instead.
fn removed_range(r: Ray) -> Segment {
    if (view.section.w > 0.5) {
        return section_removed(r);
    }
    var lo = -BIG;
    var hi = BIG;
    var n = vec3f(0.0);
    if (view.cut.z < 0.5 && view.cut.w < 0.5) {
        return Segment(BIG, -BIG, n, 1u);
    }
    if (view.cut.z > 0.5) {
        // x > X
        let t = (view.cut.x - r.o.x) / r.d.x;
        if (r.d.x > 0.0) {
            lo = max(lo, t);
        } else if (r.d.x < 0.0) {
            if (t < hi) {
                hi = t;
                n = vec3f(1.0, 0.0, 0.0);
            }
        } else if (r.o.x <= view.cut.x) {
            return Segment(BIG, -BIG, n, 1u);
        }
    }
    if (view.cut.w > 0.5) {
        // y < Y
        let t = (view.cut.y - r.o.y) / r.d.y;
        if (r.d.y < 0.0) {
            lo = max(lo, t);
        } else if (r.d.y > 0.0) {
            if (t < hi) {
                hi = t;
                n = vec3f(0.0, -1.0, 0.0);
            }
        } else if (r.o.y >= view.cut.y) {
            return Segment(BIG, -BIG, n, 1u);
        }
    }
    return Segment(lo, hi, n, 1u);
}

// Column indices of the four corners of quad (qi, qj): 00, 10, 01, 11.
fn quad_corners(qi: u32, qj: u32) -> vec4u {
    let s = quad_span(qi, qj);
    return vec4u(
        column_index(s.x, s.y), column_index(s.z, s.y), column_index(s.x, s.w), column_index(s.z, s.w),
    );
}

// Map position to quad space: quad qi spans s in [qi, qi + 1).
fn quad_space(p: vec2f) -> vec2f {
    return p * view.cell.zw + 0.5;
}

fn bilinear(h: vec4f, f: vec2f) -> f32 {
    return mix(mix(h.x, h.y, f.x), mix(h.z, h.w, f.x), f.y);
}

// H(tau) = c.x + c.y tau + c.z tau^2 along a ray whose local quad coordinates are f0 + fd tau.
fn along(h: vec4f, f0: vec2f, fd: vec2f) -> vec3f {
    let a = h.x;
    let b = h.y - h.x;
    let c = h.z - h.x;
    let e = h.x - h.y - h.z + h.w;
    return vec3f(
        a + b * f0.x + c * f0.y + e * f0.x * f0.y,
        b * fd.x + c * fd.y + e * (f0.x * fd.y + f0.y * fd.x),
        e * fd.x * fd.y,
    );
}

// Roots of q.x + q.y t + q.z t^2 = 0, smallest first (BIG where there is none).
fn roots(q: vec3f) -> vec2f {
    let a = q.z;
    let b = q.y;
    let c = q.x;
    if (abs(a) < 1e-12 * (abs(b) + abs(c) + 1e-30)) {
        if (b == 0.0) {
            return vec2f(BIG, BIG);
        }
        return vec2f(-c / b, BIG);
    }
    let disc = b * b - 4.0 * a * c;
    if (disc < 0.0) {
        return vec2f(BIG, BIG);
    }
    let s = sqrt(disc);
    // Numerically stable form.
    let qq = -0.5 * (b + select(-s, s, b >= 0.0));
    var r0 = qq / a;
    var r1 = BIG;
    if (qq != 0.0) {
        r1 = c / qq;
    }
    return vec2f(min(r0, r1), max(r0, r1));
}

struct Merge {
    base: vec4u,
    count: vec4u,
    at: vec4u,
    slot: vec4u,        // stacking order of each corner's current interval (NO_LAYER when done):
                        // its round times ROUND_STRIDE plus its layer's stacking rank
    raw: vec4u,         // the stacking rank alone
    round: vec4u,       // how many times the column started the stacking order again below it
                        // (a reverse fault repeats layers: the hanging wall's copy is a round
                        // of its own, merged with the same round of the neighbours)
    style: vec4u,
    prev: vec4f,        // corner values of the boundary below the current layer
    squeeze: vec4f,     // the compaction squeeze of the layer merge_next returned, 0 where absent
}

// How much compaction squeezed interval slot i (1 without squeezes; see squeeze.wgsl): kept
// in the mips buffer from view.mips[0].w on.
fn squeeze_of(i: u32) -> f32 {
    let offset = view.mips[0].w;
    if (offset == 0u) {
        return 1.0;
    }
    return mips[offset + i];
}

fn merge_read(m: ptr<function, Merge>, k: u32) {
    if ((*m).at[k] < (*m).count[k]) {
        let s = style_of(intervals[(*m).base[k] + (*m).at[k]].key);
        (*m).style[k] = s;
        if (s == NO_LAYER) {
            (*m).slot[k] = NO_LAYER - 1u;
        } else {
            let rank = styles[s].slot;
            if ((*m).at[k] > 0u && rank <= (*m).raw[k]) {
                (*m).round[k] += 1u;
            }
            (*m).raw[k] = rank;
            (*m).slot[k] = (*m).round[k] * ROUND_STRIDE + rank;
        }
    } else {
        (*m).slot[k] = NO_LAYER;
        (*m).style[k] = NO_LAYER;
    }
}

fn merge_start(c: vec4u) -> Merge {
    var m: Merge;
    for (var k = 0u; k < 4u; k += 1u) {
        m.base[k] = starts[c[k]];
        m.count[k] = counts[c[k]];
        m.at[k] = 0u;
        m.raw[k] = 0u;
        m.round[k] = 0u;
        merge_read(&m, k);
    }
    m.prev = vec4f(0.0);
    return m;
}

// The next layer in stacking order present at any corner: its style (NO_LAYER when all are
// done), with the corner values of its top in `top`; advances the merge.
fn merge_next(m: ptr<function, Merge>, top: ptr<function, vec4f>) -> u32 {
    let lowest = min(min((*m).slot.x, (*m).slot.y), min((*m).slot.z, (*m).slot.w));
    if (lowest == NO_LAYER) {
        return NO_LAYER;
    }
    var style = NO_LAYER;
    var t = (*m).prev;
    (*m).squeeze = vec4f(0.0);
    for (var k = 0u; k < 4u; k += 1u) {
        if ((*m).slot[k] == lowest) {
            style = (*m).style[k];
            t[k] = intervals[(*m).base[k] + (*m).at[k]].top;
            (*m).squeeze[k] = squeeze_of((*m).base[k] + (*m).at[k]);
            (*m).at[k] += 1u;
            merge_read(m, k);
        }
    }
    *top = t;
    return style;
}

// The earliest contact of the ray with one layer in [lo, hi] (local tau), or BIG. Through its
// top or bottom surface the layer counts only where it is thicker than `thinnest`.
fn slab_contact(
    z0: f32, dz: f32, f0: vec2f, fd: vec2f, top: vec4f, bottom: vec4f,
    lo: f32, hi: f32, lo_kind: u32, eps: f32, thinnest: f32, kind: ptr<function, u32>,
) -> f32 {
    let ct = along(top, f0, fd);
    let cb = along(bottom, f0, fd);
    // g(tau) = z(tau) - H(tau).
    let gt = vec3f(z0 - ct.x, dz - ct.y, -ct.z);
    let gb = vec3f(z0 - cb.x, dz - cb.y, -cb.z);
    let rt = roots(gt);
    let rb = roots(gb);
    var cands = array<f32, 5>(lo, rt.x, rt.y, rb.x, rb.y);
    var kinds = array<u32, 5>(lo_kind, KIND_TOP, KIND_TOP, KIND_BOTTOM, KIND_BOTTOM);
    var best = BIG;
    for (var k = 0u; k < 5u; k += 1u) {
        let tau = cands[k];
        if (tau < lo || tau > hi || tau >= best) {
            continue;
        }
        let z = z0 + dz * tau;
        let zt = ct.x + (ct.y + ct.z * tau) * tau;
        let zb = cb.x + (cb.y + cb.z * tau) * tau;
        // Faces of the block (sides, cuts, the staircase) show every layer, however thin.
        var least = eps * 0.01;
        if (k > 0u || lo_kind == KIND_TOP) {
            least = max(least, thinnest);
        }
        if (z <= zt + eps && z >= zb - eps && zt - zb > least) {
            best = tau;
            *kind = kinds[k];
        }
    }
    return best;
}

// The first contact of the ray with a visible layer inside quad (qi, qj) for t in [ta, tb].
fn leaf(r: Ray, qi: u32, qj: u32, ta: f32, tb: f32, seg: Segment, skip_water: bool) -> Hit {
    var hit = no_hit();
    let p0 = r.o + r.d * ta;
    let len = tb - ta;
    let f0 = quad_space(p0.xy) - vec2f(f32(qi), f32(qj));
    let fd = r.d.xy * view.cell.zw;
    let z_lo = min(p0.z, p0.z + r.d.z * len);
    let z_hi = max(p0.z, p0.z + r.d.z * len);
    let eps = 1e-5 * view.box_size.z;
    var start_kind = KIND_TOP;
    if (seg.face == 1u && abs(ta - seg.t0) <= 1e-6 * max(1.0, abs(seg.t0))) {
        start_kind = KIND_START;
    }
    var m = merge_start(quad_corners(qi, qj));
    var top = vec4f(0.0);
    loop {
        let style = merge_next(&m, &top);
        if (style == NO_LAYER) {
            break;
        }
        let bottom = m.prev;
        m.prev = top;
        let st = styles[style];
        if ((st.flags & STYLE_VISIBLE) == 0u || (skip_water && (st.flags & STYLE_WATER) != 0u)) {
            continue;
        }
        if (all(top <= bottom)) {
            continue;
        }
        let t4 = top + st.offset;
        let b4 = bottom + st.offset;
        if (z_lo > max(max(t4.x, t4.y), max(t4.z, t4.w)) + eps
            || z_hi < min(min(b4.x, b4.y), min(b4.z, b4.w)) - eps) {
            continue;
        }
        // Staircase: the layer exists where x <= stair_x.
        var lo = 0.0;
        var hi = len;
        var lo_kind = start_kind;
        if (r.d.x > 0.0) {
            hi = min(hi, (st.stair_x - p0.x) / r.d.x);
        } else if (r.d.x < 0.0) {
            let tc = (st.stair_x - p0.x) / r.d.x;
            if (tc > lo) {
                lo = tc;
                lo_kind = KIND_STAIR;
            }
        } else if (p0.x > st.stair_x) {
            continue;
        }
        if (lo > hi) {
            continue;
        }
        // Where the layer ends inside the quad (absent at a corner), it counts only where it
        // is thicker than 0.2 % of the box height: its outcrop follows that contour of its
        // bilinear thickness, a smooth line, rather than the column centres where it is
        // absent (steps of a cell). Where it is present at every corner, however thin, it is
        // shown.
        var thinnest = 0.0;
        if (any(top - bottom <= vec4f(0.0))) {
            thinnest = 200.0 * eps;
        }
        var kind = 0u;
        let tau = slab_contact(
            p0.z, r.d.z, f0, fd, t4, b4, lo, hi, lo_kind, eps, thinnest, &kind,
        );
        if (tau < BIG && ta + tau < hit.t) {
            hit = Hit(ta + tau, style, kind, true, t4, b4, m.squeeze);
        }
    }
    // The sea: from the columns' tops up to the sea level.
    if (view.sea.y > 0.5 && !skip_water) {
        let sea = view.layer_count - 1u;
        let st = styles[sea];
        let bottom = m.prev + st.offset;
        let top4 = max(m.prev, vec4f(view.sea.x)) + st.offset;
        if (!all(top4 <= bottom)) {
            var kind = 0u;
            let tau = slab_contact(
                p0.z, r.d.z, f0, fd, top4, bottom, 0.0, len, start_kind, eps, 0.0, &kind,
            );
            if (tau < BIG && ta + tau < hit.t) {
                hit = Hit(ta + tau, sea, kind, true, top4, bottom, vec4f(1.0));
            }
        }
    }
    return hit;
}

fn mip_at(level: u32, ci: u32, cj: u32) -> f32 {
    let l = view.mips[level];
    return mips[l.x + min(cj, l.z - 1u) * l.y + min(ci, l.y - 1u)];
}

// The t at which the ray leaves the cell [c0, c1) (quad space) in x and y, from t.
fn cell_exit(r: Ray, t: f32, c0: vec2f, c1: vec2f) -> f32 {
    var te = BIG;
    let x0 = (c0 - 0.5) * view.cell.xy;
    let x1 = (c1 - 0.5) * view.cell.xy;
    if (r.d.x > 0.0) { te = min(te, (x1.x - r.o.x) / r.d.x); }
    if (r.d.x < 0.0) { te = min(te, (x0.x - r.o.x) / r.d.x); }
    if (r.d.y > 0.0) { te = min(te, (x1.y - r.o.y) / r.d.y); }
    if (r.d.y < 0.0) { te = min(te, (x0.y - r.o.y) / r.d.y); }
    return max(te, t);
}

fn nudge(t: f32) -> f32 {
    return t + 1e-5 * max(1.0, abs(t));
}

// Max-mip traversal of one segment; counts steps in `steps`.
fn trace(r: Ray, seg: Segment, skip_water: bool, steps: ptr<function, u32>) -> Hit {
    let top_level = view.mip_levels - 1u;
    var level = top_level;
    var t = seg.t0;
    let max_steps = u32(view.pixel.w);
    loop {
        if (t >= seg.t1 || *steps >= max_steps) {
            break;
        }
        *steps += 1u;
        let p = r.o + r.d * t;
        let q = quad_space(p.xy);
        let size = f32(1u << level);
        let l = view.mips[level];
        let ci = min(u32(max(floor(q.x / size), 0.0)), l.y - 1u);
        let cj = min(u32(max(floor(q.y / size), 0.0)), l.z - 1u);
        let c0 = vec2f(f32(ci), f32(cj)) * size;
        let te = min(cell_exit(r, t, c0, c0 + size), seg.t1);
        let h = mip_at(level, ci, cj);
        let z0 = p.z;
        let z1 = r.o.z + r.d.z * te;
        var descend = min(z0, z1) <= h;
        if (descend) {
            if (z0 > h && r.d.z < 0.0) {
                // Nothing below the cell's maximum is met before the ray comes down to it.
                t = max(t, (h - r.o.z) / r.d.z);
            }
            if (level > 0u) {
                level -= 1u;
                continue;
            }
            let hit = leaf(r, ci, cj, t, te, seg, skip_water);
            if (hit.found) {
                return hit;
            }
        }
        // On to the next cell; one level up when it lies in another parent (going up only
        // when leaving the parent keeps the walk from bouncing between levels).
        let tn = nudge(te);
        if (level < top_level) {
            let qn = quad_space((r.o + r.d * tn).xy);
            let big = size * 2.0;
            let parent = vec2f(floor(q.x / big), floor(q.y / big));
            let parent_n = vec2f(floor(qn.x / big), floor(qn.y / big));
            if (any(parent != parent_n)) {
                level += 1u;
            }
        }
        t = tn;
    }
    return no_hit();
}

fn bound_at(p: vec2f) -> f32 {
    let q = quad_space(p);
    let qi = u32(clamp(floor(q.x), 0.0, f32(view.columns.x)));
    let qj = u32(clamp(floor(q.y), 0.0, f32(view.columns.y)));
    let c = quad_corners_row_major(qi, qj);
    let h = vec4f(
        column_bound[c.x], column_bound[c.y], column_bound[c.z], column_bound[c.w],
    );
    return bilinear(h, clamp(q - vec2f(f32(qi), f32(qj)), vec2f(0.0), vec2f(1.0)));
}

// The baseline: fixed steps of half a cell; where a step ends below the bound surface, the
// quads it crossed get the exact leaf test.
fn march_segment(r: Ray, seg: Segment, skip_water: bool, steps: ptr<function, u32>) -> Hit {
    let step = 0.5 * min(view.cell.x, view.cell.y);
    var t = seg.t0;
    let max_steps = u32(view.pixel.w) * 64u;
    loop {
        if (t > seg.t1 || *steps >= max_steps) {
            break;
        }
        *steps += 1u;
        let tn = min(t + step, seg.t1);
        let p = r.o + r.d * tn;
        let pa = r.o + r.d * t;
        if (min(pa.z, p.z) <= max(bound_at(pa.xy), bound_at(p.xy))) {
            // Walk the quads between t and tn.
            var ts = t;
            loop {
                if (ts >= tn) {
                    break;
                }
                let q = quad_space((r.o + r.d * ts).xy);
                let ci = min(u32(max(floor(q.x), 0.0)), view.columns.x);
                let cj = min(u32(max(floor(q.y), 0.0)), view.columns.y);
                let c0 = vec2f(f32(ci), f32(cj));
                let te = min(cell_exit(r, ts, c0, c0 + 1.0), tn);
                let hit = leaf(r, ci, cj, ts, te, seg, skip_water);
                if (hit.found) {
                    return hit;
                }
                ts = nudge(te);
            }
        }
        if (tn >= seg.t1) {
            break;
        }
        t = tn;
    }
    return no_hit();
}

// Groups of the layers directly below and above the point at local quad coordinates f of
// quad (qi, qj) in the layer of `style` (NO_LAYER - 1 where there is none: floor or air).
fn neighbour_groups(qi: u32, qj: u32, f: vec2f, style: u32) -> vec2u {
    var m = merge_start(quad_corners(qi, qj));
    var top = vec4f(0.0);
    var below = NO_LAYER - 1u;
    var above = NO_LAYER - 1u;
    var seen = false;
    loop {
        let s = merge_next(&m, &top);
        if (s == NO_LAYER) {
            break;
        }
        let thick = bilinear(top, f) - bilinear(m.prev, f);
        m.prev = top;
        if (s == style) {
            seen = true;
            continue;
        }
        if (thick <= 0.0 || (styles[s].flags & STYLE_VISIBLE) == 0u || styles[s].offset != styles[style].offset) {
            continue;
        }
        if (!seen) {
            below = styles[s].group;
        } else {
            above = styles[s].group;
            break;
        }
    }
    return vec2u(below, above);
}

// Hypsometric tints (linear RGB) from low (0) to high (1): green lowland, yellow, brown
// upland, grey-white summits.
fn height_tint(k: f32) -> vec3f {
    let stops = array<vec3f, 5>(
        vec3f(0.05, 0.25, 0.08),
        vec3f(0.35, 0.50, 0.10),
        vec3f(0.70, 0.55, 0.18),
        vec3f(0.40, 0.22, 0.08),
        vec3f(0.85, 0.85, 0.85),
    );
    let x = k * 4.0;
    let i = u32(min(floor(x), 3.0));
    return mix(stops[i], stops[i + 1u], x - f32(i));
}

// The vertical exaggeration the view draws heights with (1 when not set).
fn exaggeration() -> f32 {
    return select(view.box_size.w, 1.0, view.box_size.w <= 0.0);
}

// Lighting, lines and patterns are as the exaggerated world is seen: a surface's slope is
// steeper by the exaggeration, and a line or a pattern pixel covers fewer metres of height.
// The squeeze at local quad coordinates f: the bilinear mean over the corners where the layer
// is present.
fn squeeze_at(s: vec4f, f: vec2f) -> f32 {
    let w = vec4f((1.0 - f.x) * (1.0 - f.y), f.x * (1.0 - f.y), (1.0 - f.x) * f.y, f.x * f.y);
    let present = select(vec4f(0.0), vec4f(1.0), s > vec4f(0.0));
    let weight = dot(w, present);
    if (weight <= 1e-6) {
        let n = dot(present, vec4f(1.0));
        return select(1.0, dot(s, vec4f(1.0)) / n, n > 0.0);
    }
    return dot(w * present, s) / weight;
}

// The smallest share of its size two pattern guides squeeze a pattern to
// (geosketch_core::guide::MIN_SQUEEZE).
const GUIDE_MIN_SQUEEZE: f32 = 0.05;

// A pattern guide's curve of n [s, z] points from mips[at] at distance s along its section:
// its height and slope, linear between its points and along its chord beyond its ends
// (geosketch_core::guide::curve_at).
fn guide_curve(at: u32, n: u32, s: f32) -> vec2f {
    let first = vec2f(mips[at], mips[at + 1u]);
    let last = vec2f(mips[at + 2u * (n - 1u)], mips[at + 2u * (n - 1u) + 1u]);
    let chord = select(0.0, (last.y - first.y) / (last.x - first.x), last.x > first.x);
    if (s <= first.x) {
        return vec2f(first.y + chord * (s - first.x), chord);
    }
    if (s >= last.x) {
        return vec2f(last.y + chord * (s - last.x), chord);
    }
    var a = first;
    for (var k = 1u; k < n; k += 1u) {
        let b = vec2f(mips[at + 2u * k], mips[at + 2u * k + 1u]);
        if (s <= b.x) {
            let m = (b.y - a.y) / max(b.x - a.x, 1e-6);
            return vec2f(a.y + m * (s - a.x), m);
        }
        a = b;
    }
    return vec2f(last.y, chord);
}

// Where a pattern guide puts a point's pattern: the height it is measured from, the squeeze
// (0 where the guide leaves compaction's), and the map gradient of the bedding through it.
struct GuideAt {
    base: f32,
    squeeze: f32,
    gradient: vec2f,
}

// The guide whose record starts at mips[g] (render/style.rs, guide_record) at map point xy and
// height z (geosketch_core::guide::PatternGuide::frame_at and bedding_slope).
fn guide_at(g: u32, xy: vec2f, z: f32) -> GuideAt {
    let origin = vec2f(mips[g], mips[g + 1u]);
    let d = vec2f(mips[g + 2u], mips[g + 3u]);
    let n_top = u32(mips[g + 4u]);
    let n_bottom = u32(mips[g + 5u]);
    let gap = mips[g + 6u];
    let s = dot(xy - origin, d);
    let top = guide_curve(g + 8u, n_top, s);
    if (n_bottom == 0u || gap <= 0.0) {
        return GuideAt(top.x, 0.0, d * top.y);
    }
    let b = g + 8u + 2u * n_top;
    let bottom = guide_curve(b, n_bottom, s);
    // Where both were drawn; beyond, the squeeze holds and the bedding runs with the bottom.
    let lo = max(mips[g + 8u], mips[b]);
    let hi = min(mips[g + 8u + 2u * (n_top - 1u)], mips[b + 2u * (n_bottom - 1u)]);
    let at = clamp(s, min(lo, hi), max(lo, hi));
    let squeeze = max((guide_curve(g + 8u, n_top, at).x - guide_curve(b, n_bottom, at).x) / gap, GUIDE_MIN_SQUEEZE);
    if (s != at) {
        return GuideAt(bottom.x, squeeze, d * bottom.y);
    }
    let f = clamp((z - bottom.x) / (squeeze * gap), 0.0, 1.0);
    return GuideAt(bottom.x, squeeze, d * mix(bottom.y, top.y, f));
}

fn shade(r: Ray, hit: Hit, seg: Segment) -> vec3f {
    let p = r.o + r.d * hit.t;
    let ex = exaggeration();
    let q = quad_space(p.xy);
    let qi = u32(clamp(floor(q.x), 0.0, f32(view.columns.x)));
    let qj = u32(clamp(floor(q.y), 0.0, f32(view.columns.y)));
    let f = clamp(q - vec2f(f32(qi), f32(qj)), vec2f(0.0), vec2f(1.0));
    let st = styles[hit.style];
    var n = seg.normal;
    if (hit.kind == KIND_STAIR) {
        n = vec3f(1.0, 0.0, 0.0);
    } else if (hit.kind == KIND_TOP || hit.kind == KIND_BOTTOM) {
        var h = hit.top;
        if (hit.kind == KIND_BOTTOM) {
            h = hit.bottom;
        }
        // Central differences of the bilinear surface.
        let b = h.y - h.x;
        let c = h.z - h.x;
        let e = h.x - h.y - h.z + h.w;
        let gx = (b + e * f.y) * view.cell.z * ex;
        let gy = (c + e * f.x) * view.cell.w * ex;
        n = normalize(vec3f(-gx, -gy, 1.0));
        if (hit.kind == KIND_BOTTOM) {
            n = -n;
        }
    }
    let diffuse = max(dot(n, view.light.xyz), 0.0);
    var color = st.color.rgb * (view.shading.x + view.shading.y * diffuse);
    // The top coloured by its height when asked (hypsometric tints, 0 to the box's height),
    // shaded as the layer would be.
    if (hit.kind == KIND_TOP && view.look.w > 0.5 && (st.flags & STYLE_WATER) == 0u) {
        let k = clamp(p.z / max(view.box_size.z, 1e-3), 0.0, 1.0);
        color = height_tint(k) * (view.shading.x + view.shading.y * diffuse);
    }
    // The rock pattern on the top surface when asked, in map coordinates (a plan view of it).
    if (hit.kind == KIND_TOP && st.pattern != 0u && view.look.z > 0.5) {
        let ink = pattern_ink(st.pattern, p.xy / view.look.x, st.pattern_scale);
        color = color * (1.0 - view.look.y * ink);
    }
    // Separator lines on cut faces and box sides.
    if (hit.kind == KIND_START || hit.kind == KIND_STAIR) {
        var footprint = view.pixel.x;
        if (view.pixel.y < 0.5) {
            footprint = view.pixel.x * hit.t;
        }
        let width = view.pixel.z * footprint / ex;
        let zt = bilinear(hit.top, f);
        let zb = bilinear(hit.bottom, f);
        let groups = neighbour_groups(qi, qj, f, hit.style);
        let mine = st.group;
        // The rock pattern: along the face, and up from the layer's base (down from its top
        // for the lowest layer, whose base is the floor of the box).
        if (st.pattern != 0u && abs(n.z) < 0.5) {
            let along = normalize(vec2f(-n.y, n.x));
            let on_floor = max(max(hit.bottom.x, hit.bottom.y), max(hit.bottom.z, hit.bottom.w)) <= 1e-3;
            var base = select(zb, zt, on_floor);
            // Heights in the material's own (sketched) thickness: compaction compresses the
            // pattern with the layer.
            var squeeze = squeeze_at(hit.squeeze, f);
            // The map gradient of the bedding: the base's (bilinear over the quad).
            var hb = hit.bottom;
            if (on_floor) {
                hb = hit.top;
            }
            let gb = hb.y - hb.x;
            let gc = hb.z - hb.x;
            let ge = hb.x - hb.y - hb.z + hb.w;
            var g = vec2f((gb + ge * f.y) * view.cell.z, (gc + ge * f.x) * view.cell.w);
            // Or the event's pattern guide's, in the layer's own place (an exploded view
            // raises it by its offset).
            if (st.guide != 0u) {
                let guide = guide_at(st.guide, p.xy, p.z - st.offset);
                base = guide.base + st.offset;
                g = guide.gradient;
                if (guide.squeeze > 0.0) {
                    squeeze = guide.squeeze;
                }
            }
            let h = (p.z - base) * ex / view.look.x;
            var uv = vec2f(dot(p.xy, along) / view.look.x, h / squeeze);
            if (view.shading.w > 0.5) {
                // Turned with the bedding: the bedding rises m pixels per pixel along the
                // face; u + h m / (1 + m^2), h the height on the screen above the base, is
                // constant on lines square to the bedding, so a brick's joints stand square
                // to its courses (the courses stay where they were).
                let m = dot(g, along) * ex;
                uv.x = uv.x + h * m / (1.0 + m * m);
            }
            color = color * (1.0 - view.look.y * pattern_ink(st.pattern, uv, st.pattern_scale));
        }
        let line_below = p.z - zb < width && (mine == 0u || groups.x != mine);
        let line_above = zt - p.z < width && (mine == 0u || groups.y != mine);
        if (line_below || line_above) {
            color = color * view.shading.z;
        }
    }
    return color;
}

fn render_pixel(px: vec2f, use_march: bool, steps: ptr<function, u32>) -> vec3f {
    let r = make_ray(px);
    let box = box_segment(r);
    var color = view.background.rgb;
    if (box.t0 >= box.t1) {
        return color;
    }
    let cut = removed_range(r);
    var segs = array<Segment, 2>(box, Segment(BIG, -BIG, vec3f(0.0), 0u));
    var nseg = 1u;
    if (cut.t0 < cut.t1 && cut.t1 > box.t0 && cut.t0 < box.t1) {
        segs[0] = Segment(box.t0, min(box.t1, cut.t0), box.normal, 1u);
        if (cut.t1 > box.t0) {
            segs[1] = Segment(max(box.t0, cut.t1), box.t1, cut.normal, 1u);
        } else {
            segs[1] = Segment(box.t0, box.t1, box.normal, 1u);
        }
        nseg = 2u;
        if (cut.t0 <= box.t0) {
            // The ray enters the box inside the removed corner: only the second segment.
            segs[0] = segs[1];
            nseg = 1u;
        }
    }
    // Water in front tints what lies behind it, once.
    var tint = vec3f(0.0);
    var keep = 1.0;
    var skip_water = false;
    for (var s = 0u; s < nseg; s += 1u) {
        var seg = segs[s];
        loop {
            if (seg.t0 >= seg.t1) {
                break;
            }
            var hit: Hit;
            if (use_march) {
                hit = march_segment(r, seg, skip_water, steps);
            } else {
                hit = trace(r, seg, skip_water, steps);
            }
            if (!hit.found) {
                break;
            }
            let shaded = shade(r, hit, seg);
            let st = styles[hit.style];
            if ((st.flags & STYLE_WATER) != 0u && !skip_water) {
                tint = shaded * st.color.a;
                keep = 1.0 - st.color.a;
                skip_water = true;
                // Continue through the water; what lies right at a face the water was met on
                // is still on that face.
                var face = 0u;
                if (hit.kind == KIND_START) {
                    face = seg.face;
                }
                seg = Segment(hit.t, seg.t1, seg.normal, face);
                continue;
            }
            return tint + keep * shaded;
        }
    }
    return tint + keep * color;
}

fn record(steps: u32) {
    atomicAdd(&stats[0], steps);
    atomicMax(&stats[1], steps);
    atomicAdd(&stats[2], 1u);
}

// One sample of the image: through the pyramid, or in fixed steps (the baseline).
fn cast_sample(id: vec3u, fixed_step: bool) {
    if (f32(id.x) >= view.image.x || f32(id.y) >= view.image.y) {
        return;
    }
    var steps = 0u;
    let color = render_pixel(vec2f(id.xy) + 0.5, fixed_step, &steps);
    record(steps);
    textureStore(output, id.xy, vec4f(color, 1.0));
}

@compute @workgroup_size(8, 8, 1)
fn raycast(@builtin(global_invocation_id) id: vec3u) {
    cast_sample(id, false);
}

@compute @workgroup_size(8, 8, 1)
fn march(@builtin(global_invocation_id) id: vec3u) {
    cast_sample(id, true);
}
