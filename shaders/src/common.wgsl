// common.wgsl: shared by every geosketch pipeline. Prepended to each module.
//
// Layer keys: an interval names its layer by a stable key, uid * 4096 + step, with bit 31 set
// for water (the same packing as geosketch_core::gpu::layer_key).

const NO_LAYER: u32 = 0xffffffffu;
const WATER_BIT: u32 = 0x80000000u;
const KEY_MASK: u32 = 0x7fffffffu;
const PI: f32 = 3.14159265358979;

// One stored interval: the top of the interval (f32 bits) and its layer key.
struct Interval {
    top: f32,
    key: u32,
}

// Squared distance from p to the segment a-b, and the parameter of the nearest point
// (geosketch_core::stroke::point_segment_sq in f32).
fn point_segment_sq(p: vec2f, a: vec2f, b: vec2f) -> vec2f {
    let ab = b - a;
    let ap = p - a;
    let len2 = dot(ab, ab);
    var t = 0.0;
    if (len2 > 0.0) {
        t = clamp(dot(ap, ab) / len2, 0.0, 1.0);
    }
    let d = ap - ab * t;
    return vec2f(dot(d, d), t);
}

// Paper B's river profile: -depth (1 + cos(pi d / r)) / 2 for d < r.
fn river_profile(depth: f32, d: f32, half_width: f32) -> f32 {
    return -depth * (1.0 + cos(PI * d / half_width)) * 0.5;
}

// Paper B's area profile: alpha (1 - cos(pi z)) / 2 with z = min(d / d_max, 1).
fn area_profile(alpha: f32, d: f32, d_max: f32) -> f32 {
    let z = min(d / d_max, 1.0);
    return alpha * (1.0 - cos(PI * z)) * 0.5;
}

// The tile-major index of column (i, j) in a grid of n columns: the columns of a 32 x 32 tile
// are contiguous, tiles in row-major order (geosketch_core::gpu::layout::column_slot).
fn column_slot(i: u32, j: u32, n: vec2u) -> u32 {
    let ti = i / 32u;
    let tj = j / 32u;
    let h = min(32u, n.y - tj * 32u);
    let w = min(32u, n.x - ti * 32u);
    return tj * 32u * n.x + ti * 32u * h + (j - tj * 32u) * w + (i - ti * 32u);
}
