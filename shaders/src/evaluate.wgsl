// evaluate.wgsl: the GPU engine. Evaluates the columns of the dirty tiles over one stage of
// the events (faults split the event list into stages): the column starts empty, or from the
// columns before the stage's fault, displaced by it (geosketch_core::fault::displace); then
// relative values from the imprints (distances to the segments the CPU culled for each tile)
// and the column semantics of geosketch_core::column::Column, in f32, writing the intervals
// in place; in the last stage, compaction (Column::record_burial and Column::compact).
//
// One invocation per column; workgroups of 8 x 8 columns; dispatch (16, tile jobs, 1): x is
// the 8 x 8 block inside a 32 x 32 tile, y the tile job.
//
// Entry highest_top (dispatch (ceil(columns / 64), 1, 1)) writes the highest column top of
// the buffers bound at 7-9 to binding 16, for the CPU's choice of the tiles a slip moves.
// Entry displaced_counts (dispatched like evaluate_tiles) writes to binding 17, per tile job,
// the most intervals the fault gives a column of the tile (before the stage's events), so
// that the CPU can size the stage's buffers.
//
// Bind group 0:
//   0 uniform  EvalParams
//   1 storage  imprints: array<GpuImprint>        (read)
//   2 storage  segments: array<GpuSegment>        (read) river centreline segments
//   3 storage  edges: array<vec4f>                (read) area contour edges (a.xy, b.xy)
//   4 storage  tile_jobs: array<TileJob>          (read) one per dispatched tile
//   5 storage  jobs: array<GpuJob>                (read) the imprints reaching each tile
//   6 storage  candidates: array<u32>             (read) per job: culled segment / edge
//                                                 indices, or a surface's values at the
//                                                 tile's 32 x 32 columns (f32 bits)
//   7 storage  starts: array<u32>                 (read) first interval slot of each column
//   8 storage  counts: array<u32>                 (read_write) intervals of each column
//   9 storage  intervals: array<Interval>         (read_write)
//  10 storage  pre_starts: array<u32>             (read) the columns before the fault
//  11 storage  pre_counts: array<u32>             (read)
//  12 storage  pre_intervals: array<Interval>     (read)
//  13 storage  sources: array<GpuSource>          (read) 32 x 32 per tile job
//  14 storage  athy: array<GpuAthy>               (read) sorted by key
//  15 storage  burial: array<f32>                 (read_write) parallel to intervals
//  16 storage  highest: atomic<u32>               (read_write) highest_top only
//  17 storage  job_counts: array<atomic<u32>>     (read_write) displaced_counts only

struct EvalParams {
    columns: vec2u,     // nx, ny
    tiles_x: u32,
    flags: u32,         // EVAL_*
    cell: vec2f,        // dx, dy
    strength: f32,      // compaction strength
    athy_count: u32,
}

const EVAL_DISPLACED: u32 = 1u;
const EVAL_BURIAL: u32 = 2u;
const EVAL_COMPACT: u32 = 4u;
const EVAL_ELASTIC: u32 = 8u;
// geosketch_core::column::MIN_EFFECT_M: smaller relative values do nothing.
const MIN_EFFECT_M: f32 = 1e-4;

struct GpuSource {
    source: u32,        // column slot before the fault
    f_p: f32,           // the surface here
    f_q: f32,           // the surface at the source point
    _pad: u32,
}

struct GpuAthy {
    key: u32,
    phi0: f32,
    c: f32,             // per metre
    _pad: u32,
}

struct GpuImprint {
    kind: u32,          // IMPRINT_*
    key: u32,           // layer key, or NO_LAYER
    value: f32,         // constant thickness, or area alpha
    radius: f32,        // river half width, or area d_max
    first: u32,         // first segment (river) or edge (area)
    count: u32,         // segments or edges
    rule: u32,          // a surface's RULE_*
    _pad: u32,
}

// geosketch_core::gpu::layout::IMPRINT_*: what an imprint is.
const IMPRINT_CONSTANT: u32 = 0u;
const IMPRINT_RIVER: u32 = 1u;
const IMPRINT_AREA: u32 = 2u;
const IMPRINT_SURFACE: u32 = 3u;
const IMPRINT_SHIFT: u32 = 4u;
// geosketch_core::event::HorizonRule, as geosketch_core::gpu::layout::RULE_*.
const RULE_DEPOSIT: u32 = 0u;
const RULE_ERODE: u32 = 1u;

struct GpuSegment {
    a: vec2f,
    b: vec2f,
    depth: vec2f,       // depth at a, at b
    path: u32,
    _pad: u32,
}

struct TileJob {
    tile: u32,
    first_job: u32,
    job_count: u32,
    capacity: u32,
}

struct GpuJob {
    imprint: u32,
    first: u32,         // into candidates: the job's data
    count: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: EvalParams;
@group(0) @binding(1) var<storage, read> imprints: array<GpuImprint>;
@group(0) @binding(2) var<storage, read> segments: array<GpuSegment>;
@group(0) @binding(3) var<storage, read> edges: array<vec4f>;
@group(0) @binding(4) var<storage, read> tile_jobs: array<TileJob>;
@group(0) @binding(5) var<storage, read> jobs: array<GpuJob>;
@group(0) @binding(6) var<storage, read> candidates: array<u32>;
@group(0) @binding(7) var<storage, read> starts: array<u32>;
@group(0) @binding(8) var<storage, read_write> counts: array<u32>;
@group(0) @binding(9) var<storage, read_write> intervals: array<Interval>;
@group(0) @binding(10) var<storage, read> pre_starts: array<u32>;
@group(0) @binding(11) var<storage, read> pre_counts: array<u32>;
@group(0) @binding(12) var<storage, read> pre_intervals: array<Interval>;
@group(0) @binding(13) var<storage, read> sources: array<GpuSource>;
@group(0) @binding(14) var<storage, read> athy: array<GpuAthy>;
@group(0) @binding(15) var<storage, read_write> burial: array<f32>;
@group(0) @binding(16) var<storage, read_write> highest: atomic<u32>;
@group(0) @binding(17) var<storage, read_write> job_counts: array<atomic<u32>>;

// Whether the burial buffer is bound (compaction in this stage).
fn tracks_burial() -> bool {
    return (params.flags & (EVAL_BURIAL | EVAL_COMPACT)) != 0u;
}

// A new interval at slot s: never buried yet.
fn fresh(s: u32) {
    if (tracks_burial()) {
        burial[s] = 0.0;
    }
}

fn is_water(key: u32) -> bool {
    return key != NO_LAYER && (key & WATER_BIT) != 0u;
}

fn column_top(base: u32, n: u32) -> f32 {
    if (n == 0u) {
        return 0.0;
    }
    return intervals[base + n - 1u].top;
}

// Column::sediment_top: the top of the highest interval that is not water.
fn sediment_top(base: u32, n: u32) -> f32 {
    var k = n;
    while (k > 0u && is_water(intervals[base + k - 1u].key)) {
        k -= 1u;
    }
    return column_top(base, k);
}

// HorizonRule::relative_value: what a surface at height h does to the column.
fn surface_value(rule: u32, h: f32, base: u32, n: u32) -> f32 {
    let fill = max(h - sediment_top(base, n), 0.0);
    let cut = max(column_top(base, n) - h, 0.0);
    if (rule == RULE_DEPOSIT) {
        return fill;
    }
    if (rule == RULE_ERODE || !(fill > 0.0)) {
        return -cut;
    }
    return fill;
}

// Column::shift: every interval moves up by dz; those that end at or below the floor are gone
// (their burial with them).
fn shift(base: u32, n: u32, dz: f32) -> u32 {
    var gone = 0u;
    for (var k = 0u; k < n; k += 1u) {
        intervals[base + k].top += dz;
        if (intervals[base + k].top <= 0.0) {
            gone = k + 1u;
        }
    }
    if (gone == 0u) {
        return n;
    }
    for (var k = gone; k < n; k += 1u) {
        intervals[base + k - gone] = intervals[base + k];
        if (tracks_burial()) {
            burial[base + k - gone] = burial[base + k];
        }
    }
    return n - gone;
}

// Column::deposit: on top, or beneath the water at the top when the deposit is not water.
fn deposit(base: u32, n: u32, thickness: f32, key: u32, capacity: u32) -> u32 {
    if (!(thickness > 0.0) || n >= capacity) {
        return n;
    }
    if (n == 0u) {
        intervals[base] = Interval(thickness, key);
        fresh(base);
        return 1u;
    }
    if (is_water(key) || !is_water(intervals[base + n - 1u].key)) {
        intervals[base + n] = Interval(intervals[base + n - 1u].top + thickness, key);
        fresh(base + n);
        return n + 1u;
    }
    // Sink beneath the run of water at the top.
    var k = n;
    while (k > 0u && is_water(intervals[base + k - 1u].key)) {
        k -= 1u;
    }
    var floor_z = 0.0;
    if (k > 0u) {
        floor_z = intervals[base + k - 1u].top;
    }
    let top = floor_z + thickness;
    // Shift the water up one slot, then keep the water's surface: each water interval now
    // starts at the deposit's top at the lowest, and those displaced entirely are gone.
    var m = n;
    while (m > k) {
        intervals[base + m] = intervals[base + m - 1u];
        m -= 1u;
    }
    intervals[base + k] = Interval(top, key);
    fresh(base + k);
    var kept = k + 1u;
    var below = top;
    for (var r = k + 1u; r <= n; r += 1u) {
        let iv = intervals[base + r];
        if (iv.top > below) {
            intervals[base + kept] = iv;
            kept += 1u;
            below = iv.top;
        }
    }
    return kept;
}

// Column::erode: from the top down, never below the floor. Returns (new count, removed).
fn erode(base: u32, n_in: u32, depth: f32) -> vec2f {
    var n = n_in;
    let top = column_top(base, n);
    let target_z = max(top - depth, 0.0);
    loop {
        if (n == 0u) {
            break;
        }
        var bottom = 0.0;
        if (n > 1u) {
            bottom = intervals[base + n - 2u].top;
        }
        if (bottom >= target_z) {
            n -= 1u;
        } else {
            intervals[base + n - 1u].top = min(target_z, intervals[base + n - 1u].top);
            break;
        }
    }
    return vec2f(f32(n), top - target_z);
}

fn river_value(im: GpuImprint, job: GpuJob, p: vec2f) -> f32 {
    let r = im.radius;
    var v = 0.0;
    var path = 0xffffffffu;
    var best_d2 = 3.4e38;
    var best_k = 0u;
    var best_t = 0.0;
    for (var c = 0u; c < job.count; c += 1u) {
        let k = candidates[job.first + c];
        let s = segments[im.first + k];
        if (s.path != path) {
            if (path != 0xffffffffu) {
                v = min(v, river_path_value(im, best_d2, best_k, best_t, r));
            }
            path = s.path;
            best_d2 = 3.4e38;
        }
        let dt = point_segment_sq(p, s.a, s.b);
        if (dt.x < best_d2) {
            best_d2 = dt.x;
            best_k = k;
            best_t = dt.y;
        }
    }
    if (path != 0xffffffffu) {
        v = min(v, river_path_value(im, best_d2, best_k, best_t, r));
    }
    return v;
}

fn river_path_value(im: GpuImprint, d2: f32, k: u32, t: f32, r: f32) -> f32 {
    let d = sqrt(d2);
    if (d < r) {
        let s = segments[im.first + k];
        let depth = s.depth.x + (s.depth.y - s.depth.x) * t;
        return river_profile(depth, d, r);
    }
    return 0.0;
}

fn area_value(im: GpuImprint, job: GpuJob, p: vec2f) -> f32 {
    // Even-odd inside test over the whole contour.
    var inside = false;
    for (var e = 0u; e < im.count; e += 1u) {
        let ab = edges[im.first + e];
        let a = ab.xy;
        let b = ab.zw;
        if ((a.y > p.y) != (b.y > p.y)) {
            let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if (p.x < x) {
                inside = !inside;
            }
        }
    }
    if (!inside) {
        return 0.0;
    }
    var d2 = 3.4e38;
    for (var c = 0u; c < job.count; c += 1u) {
        let ab = edges[im.first + candidates[job.first + c]];
        d2 = min(d2, point_segment_sq(p, ab.xy, ab.zw).x);
    }
    return area_profile(im.value, sqrt(d2), im.radius);
}

// The column (i, j) of a tile job's invocation, and its index in the job's 32 x 32 block.
fn job_column(wg: vec3u, lid: vec3u) -> vec3u {
    let tile = tile_jobs[wg.y].tile;
    let li = (wg.x % 4u) * 8u + lid.x;
    let lj = (wg.x / 4u) * 8u + lid.y;
    return vec3u((tile % params.tiles_x) * 32u + li, (tile / params.tiles_x) * 32u + lj, lj * 32u + li);
}

@compute @workgroup_size(8, 8, 1)
fn evaluate_tiles(
    @builtin(workgroup_id) wg: vec3u,
    @builtin(local_invocation_id) lid: vec3u,
) {
    let tj = tile_jobs[wg.y];
    let c = job_column(wg, lid);
    let i = c.x;
    let j = c.y;
    if (i >= params.columns.x || j >= params.columns.y) {
        return;
    }
    let column = column_slot(i, j, params.columns);
    let base = starts[column];
    let p = (vec2f(f32(i), f32(j)) + 0.5) * params.cell;
    var n = 0u;
    if ((params.flags & EVAL_DISPLACED) != 0u) {
        n = displace(base, tj.capacity, column, sources[wg.y * 1024u + c.z]);
    }
    let record = (params.flags & EVAL_BURIAL) != 0u;
    for (var q = 0u; q < tj.job_count; q += 1u) {
        let job = jobs[tj.first_job + q];
        let im = imprints[job.imprint];
        var r = 0.0;
        var fill = im.key;
        if (im.kind == IMPRINT_CONSTANT) {
            r = im.value;
        } else if (im.kind == IMPRINT_RIVER) {
            r = river_value(im, job, p);
        } else if (im.kind == IMPRINT_AREA) {
            r = area_value(im, job, p);
        } else {
            let v = bitcast<f32>(candidates[job.first + c.z]);
            if (im.kind == IMPRINT_SHIFT) {
                if (abs(v) >= MIN_EFFECT_M) {
                    n = shift(base, n, v);
                }
                continue;
            }
            // A surface's erosion has no fill.
            r = surface_value(im.rule, v, base, n);
            if (r < 0.0) {
                fill = NO_LAYER;
            }
        }
        if (abs(r) < MIN_EFFECT_M) {
            continue;
        }
        if (r > 0.0) {
            if (fill != NO_LAYER) {
                n = deposit(base, n, r, fill, tj.capacity);
            }
        } else if (r < 0.0) {
            if (record && im.kind != IMPRINT_CONSTANT) {
                record_burial(base, n);
            }
            let er = erode(base, n, -r);
            n = u32(er.x);
            if (fill != NO_LAYER && er.y > 0.0) {
                n = deposit(base, n, er.y, fill, tj.capacity);
            }
        }
    }
    if ((params.flags & EVAL_COMPACT) != 0u) {
        compact(base, n);
    }
    counts[column] = n;
}

// Column::push_top: `key` on top up to `top`, nothing unless above the top; the top interval
// grows when it is the same layer.
fn push_top(base: u32, n: u32, capacity: u32, top: f32, key: u32) -> u32 {
    if (!(top > column_top(base, n))) {
        return n;
    }
    if (n > 0u && intervals[base + n - 1u].key == key) {
        intervals[base + n - 1u].top = top;
        return n;
    }
    if (n >= capacity) {
        return n;
    }
    intervals[base + n] = Interval(top, key);
    fresh(base + n);
    return n + 1u;
}

// Where the foot wall of a column before the fault ends: the fault surface, or the column's
// top where the surface lies above it (ahead of a thrust the hanging wall rests on that top).
fn foot_wall_top(column: u32, s: GpuSource) -> f32 {
    let dn = pre_counts[column];
    var top = 0.0;
    if (dn > 0u) {
        top = pre_intervals[pre_starts[column] + dn - 1u].top;
    }
    return min(s.f_p, top);
}

// geosketch_core::fault::displace: the foot wall of the column itself below the surface,
// then the hanging wall of the source column above the surface, moved along it.
fn displace(base: u32, capacity: u32, column: u32, s: GpuSource) -> u32 {
    let d0 = pre_starts[column];
    let dn = pre_counts[column];
    let f_p = foot_wall_top(column, s);
    var n = 0u;
    for (var k = 0u; k < dn; k += 1u) {
        let iv = pre_intervals[d0 + k];
        n = push_top(base, n, capacity, min(iv.top, f_p), iv.key);
        if (iv.top >= f_p) {
            break;
        }
    }
    let dz = f_p - s.f_q;
    let s0 = pre_starts[s.source];
    let sn = pre_counts[s.source];
    if (sn > 0u && s.f_q < 0.0) {
        n = push_top(base, n, capacity, dz, pre_intervals[s0].key);
    }
    for (var k = 0u; k < sn; k += 1u) {
        let iv = pre_intervals[s0 + k];
        if (iv.top > s.f_q) {
            n = push_top(base, n, capacity, iv.top + dz, iv.key);
        }
    }
    return n;
}

// The Athy parameters (phi0, c per metre) of a layer; c = 0 when it does not compact.
fn athy_of(key: u32) -> vec2f {
    let k = key & KEY_MASK;
    var lo = 0u;
    var hi = params.athy_count;
    while (lo < hi) {
        let mid = (lo + hi) / 2u;
        let a = athy[mid];
        if (a.key == k) {
            return vec2f(a.phi0, a.c);
        }
        if (a.key < k) {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    return vec2f(0.0);
}

// 1 - e^(-x) for x >= 0, without the cancellation of small x.
fn one_minus_exp(x: f32) -> f32 {
    if (x < 0.01) {
        return x * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x / 24.0)));
    }
    return 1.0 - exp(-x);
}

// geosketch_core::compaction::Athy::thickness: the thickness of `solid` metres of grains
// with the top at depth z (Newton; the function is increasing).
fn athy_thickness(a: vec2f, solid: f32, z: f32) -> f32 {
    if (solid <= 0.0) {
        return 0.0;
    }
    let phi0 = a.x;
    let c = a.y;
    let at_top = exp(-c * max(z, 0.0));
    let k = phi0 / c * at_top;
    var t = solid / (1.0 - phi0 * at_top);
    for (var i = 0u; i < 8u; i += 1u) {
        let f = t - k * one_minus_exp(c * t) - solid;
        let fp = 1.0 - phi0 * at_top * exp(-c * t);
        let step = f / fp;
        t -= step;
        if (abs(step) < 1e-6 * max(t, 1.0)) {
            break;
        }
    }
    return max(t, solid);
}

// The thickness t0 metres of sediment deposited at the surface has with its top at depth z,
// the change scaled by the strength, never below a hundredth of t0.
fn compacted(t0: f32, a: vec2f, z: f32) -> f32 {
    if (a.y <= 0.0) {
        return t0;
    }
    let solid = t0 - a.x / a.y * one_minus_exp(a.y * t0);
    let t = athy_thickness(a, solid, z);
    return max(t0 + params.strength * (t - t0), 0.01 * t0);
}

// Column::record_burial: each interval's depth below the sediment surface, in compacted
// metres, if deeper than recorded.
fn record_burial(base: u32, n: u32) {
    var z = 0.0;
    for (var k = i32(n) - 1; k >= 0; k -= 1) {
        let s = base + u32(k);
        let iv = intervals[s];
        if (is_water(iv.key)) {
            continue;
        }
        var bottom = 0.0;
        if (k > 0) {
            bottom = intervals[s - 1u].top;
        }
        burial[s] = max(burial[s], z);
        z += compacted(iv.top - bottom, athy_of(iv.key), burial[s]);
    }
}

// Column::compact: top down, each interval takes the thickness its grains have at its burial
// (kept in the burial slot), then the column is rebuilt from the floor.
fn compact(base: u32, n: u32) {
    let elastic = (params.flags & EVAL_ELASTIC) != 0u;
    var z = 0.0;
    for (var k = i32(n) - 1; k >= 0; k -= 1) {
        let s = base + u32(k);
        let iv = intervals[s];
        var bottom = 0.0;
        if (k > 0) {
            bottom = intervals[s - 1u].top;
        }
        let t0 = iv.top - bottom;
        if (is_water(iv.key)) {
            burial[s] = t0;
            continue;
        }
        var depth = z;
        if (!elastic) {
            depth = max(burial[s], z);
        }
        let t = compacted(t0, athy_of(iv.key), depth);
        burial[s] = t;
        z += t;
    }
    var top = 0.0;
    for (var k = 0u; k < n; k += 1u) {
        top += burial[base + k];
        intervals[base + k].top = top;
    }
}

// An upper bound of what displace gives the column: the foot wall's intervals, then the
// hanging wall's with the lowest layer extended from below the floor.
@compute @workgroup_size(8, 8, 1)
fn displaced_counts(
    @builtin(workgroup_id) wg: vec3u,
    @builtin(local_invocation_id) lid: vec3u,
) {
    let c = job_column(wg, lid);
    if (c.x >= params.columns.x || c.y >= params.columns.y) {
        return;
    }
    let column = column_slot(c.x, c.y, params.columns);
    let s = sources[wg.y * 1024u + c.z];
    let d0 = pre_starts[column];
    let dn = pre_counts[column];
    let f_p = foot_wall_top(column, s);
    var n = 0u;
    for (var k = 0u; k < dn; k += 1u) {
        n += 1u;
        if (pre_intervals[d0 + k].top >= f_p) {
            break;
        }
    }
    let s0 = pre_starts[s.source];
    let sn = pre_counts[s.source];
    if (sn > 0u && s.f_q < 0.0) {
        n += 1u;
    }
    for (var k = 0u; k < sn; k += 1u) {
        if (pre_intervals[s0 + k].top > s.f_q) {
            n += 1u;
        }
    }
    atomicMax(&job_counts[wg.y], n);
}

@compute @workgroup_size(64, 1, 1)
fn highest_top(@builtin(global_invocation_id) id: vec3u) {
    let column = id.x;
    if (column >= params.columns.x * params.columns.y) {
        return;
    }
    let n = counts[column];
    if (n > 0u) {
        // Non-negative floats order as their bits.
        atomicMax(&highest, bitcast<u32>(max(intervals[starts[column] + n - 1u].top, 0.0)));
    }
}
