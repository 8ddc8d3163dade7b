// evaluate.wgsl: the GPU engine. Evaluates the columns of the dirty tiles: relative values
// from the imprints (distances to the segments the CPU culled for each tile), then the column
// semantics of geosketch_core::column::Column, in f32, writing the intervals in place.
//
// One invocation per column; workgroups of 8 x 8 columns; dispatch (16, tile jobs, 1): x is
// the 8 x 8 block inside a 32 x 32 tile, y the tile job.
//
// Bind group 0:
//   0 uniform  EvalParams
//   1 storage  imprints: array<GpuImprint>        (read)
//   2 storage  segments: array<GpuSegment>        (read) river centreline segments
//   3 storage  edges: array<vec4f>                (read) area contour edges (a.xy, b.xy)
//   4 storage  tile_jobs: array<TileJob>          (read) one per dispatched tile
//   5 storage  jobs: array<Job>                   (read) the imprints reaching each tile
//   6 storage  candidates: array<u32>             (read) culled segment / edge indices
//   7 storage  starts: array<u32>                 (read) first interval slot of each column
//   8 storage  counts: array<u32>                 (read_write) intervals of each column
//   9 storage  intervals: array<Interval>         (read_write)

struct EvalParams {
    columns: vec2u,     // nx, ny
    tiles_x: u32,
    _pad: u32,
    cell: vec2f,        // dx, dy
    _pad2: vec2f,
}

struct GpuImprint {
    kind: u32,          // 0 constant, 1 river, 2 area
    key: u32,           // layer key, or NO_LAYER
    value: f32,         // constant thickness, or area alpha
    radius: f32,        // river half width, or area d_max
    first: u32,         // first segment (river) or edge (area)
    count: u32,         // segments or edges
    _pad: vec2u,
}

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

struct Job {
    imprint: u32,
    first: u32,         // into candidates
    count: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: EvalParams;
@group(0) @binding(1) var<storage, read> imprints: array<GpuImprint>;
@group(0) @binding(2) var<storage, read> segments: array<GpuSegment>;
@group(0) @binding(3) var<storage, read> edges: array<vec4f>;
@group(0) @binding(4) var<storage, read> tile_jobs: array<TileJob>;
@group(0) @binding(5) var<storage, read> jobs: array<Job>;
@group(0) @binding(6) var<storage, read> candidates: array<u32>;
@group(0) @binding(7) var<storage, read> starts: array<u32>;
@group(0) @binding(8) var<storage, read_write> counts: array<u32>;
@group(0) @binding(9) var<storage, read_write> intervals: array<Interval>;

fn is_water(key: u32) -> bool {
    return key != NO_LAYER && (key & WATER_BIT) != 0u;
}

fn column_top(base: u32, n: u32) -> f32 {
    if (n == 0u) {
        return 0.0;
    }
    return intervals[base + n - 1u].top;
}

// Column::deposit: on top, or beneath the water at the top when the deposit is not water.
fn deposit(base: u32, n: u32, thickness: f32, key: u32, capacity: u32) -> u32 {
    if (!(thickness > 0.0) || n >= capacity) {
        return n;
    }
    if (n == 0u) {
        intervals[base] = Interval(thickness, key);
        return 1u;
    }
    if (is_water(key) || !is_water(intervals[base + n - 1u].key)) {
        intervals[base + n] = Interval(intervals[base + n - 1u].top + thickness, key);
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

fn river_value(im: GpuImprint, job: Job, p: vec2f) -> f32 {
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

fn area_value(im: GpuImprint, job: Job, p: vec2f) -> f32 {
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

@compute @workgroup_size(8, 8, 1)
fn evaluate_tiles(
    @builtin(workgroup_id) wg: vec3u,
    @builtin(local_invocation_id) lid: vec3u,
) {
    let tj = tile_jobs[wg.y];
    let ti = tj.tile % params.tiles_x;
    let tk = tj.tile / params.tiles_x;
    let i = ti * 32u + (wg.x % 4u) * 8u + lid.x;
    let j = tk * 32u + (wg.x / 4u) * 8u + lid.y;
    if (i >= params.columns.x || j >= params.columns.y) {
        return;
    }
    let column = column_slot(i, j, params.columns);
    let base = starts[column];
    let p = (vec2f(f32(i), f32(j)) + 0.5) * params.cell;
    var n = 0u;
    for (var q = 0u; q < tj.job_count; q += 1u) {
        let job = jobs[tj.first_job + q];
        let im = imprints[job.imprint];
        var r = 0.0;
        if (im.kind == 0u) {
            r = im.value;
        } else if (im.kind == 1u) {
            r = river_value(im, job, p);
        } else {
            r = area_value(im, job, p);
        }
        if (r > 0.0) {
            if (im.key != NO_LAYER) {
                n = deposit(base, n, r, im.key, tj.capacity);
            }
        } else if (r < 0.0) {
            let er = erode(base, n, -r);
            n = u32(er.x);
            if (im.key != NO_LAYER && er.y > 0.0) {
                n = deposit(base, n, er.y, im.key, tj.capacity);
            }
        }
    }
    counts[column] = n;
}
