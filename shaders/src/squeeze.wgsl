// squeeze.wgsl: how much compaction squeezed each interval, for the rock patterns (which are
// drawn in the material's own height, so that compaction compresses them with the layer).
//
// The scene is evaluated twice, with compaction and without (the sketched thicknesses);
// compaction keeps every interval in its place, so interval k of a column is the same
// material in both. Its squeeze is its thickness over its sketched thickness (1 where the two
// columns do not match, as a safety net).
//
// Bind group 0:
//   0 uniform  Squeeze { columns, offset, 0, 0 }
//   1 storage  starts: array<u32>               (read) the compacted columns
//   2 storage  counts: array<u32>               (read)
//   3 storage  intervals: array<Interval>       (read)
//   4 storage  sketched_starts: array<u32>      (read) the columns without compaction
//   5 storage  sketched_counts: array<u32>      (read)
//   6 storage  sketched: array<Interval>        (read)
//   7 storage  out: array<f32>                  (read_write) the squeeze of interval slot i at
//                                               out[offset + i] (the renderer's mips buffer)

struct Squeeze {
    columns: u32,
    offset: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> info: Squeeze;
@group(0) @binding(1) var<storage, read> starts: array<u32>;
@group(0) @binding(2) var<storage, read> counts: array<u32>;
@group(0) @binding(3) var<storage, read> intervals: array<Interval>;
@group(0) @binding(4) var<storage, read> sketched_starts: array<u32>;
@group(0) @binding(5) var<storage, read> sketched_counts: array<u32>;
@group(0) @binding(6) var<storage, read> sketched: array<Interval>;
@group(0) @binding(7) var<storage, read_write> out: array<f32>;

@compute @workgroup_size(256, 1, 1)
fn squeeze(@builtin(global_invocation_id) id: vec3u) {
    let c = id.x;
    if (c >= info.columns) {
        return;
    }
    let base = starts[c];
    let n = counts[c];
    let same = sketched_counts[c] == n;
    let sketched_base = sketched_starts[c];
    var below = 0.0;
    var sketched_below = 0.0;
    for (var k = 0u; k < n; k += 1u) {
        let iv = intervals[base + k];
        var r = 1.0;
        if (same) {
            let sk = sketched[sketched_base + k];
            let thick = sk.top - sketched_below;
            if (sk.key == iv.key && thick > 1e-4) {
                r = clamp((iv.top - below) / thick, 0.01, 4.0);
            }
            sketched_below = sk.top;
        }
        out[info.offset + base + k] = r;
        below = iv.top;
    }
}
