// resolve.wgsl: averages factor x factor supersamples in linear light (anti-aliasing) and
// encodes sRGB for the 8-bit output.
//
// Bind group 0:
//   0 uniform  Resolve { factor, 0, 0, 0 }
//   1 texture  source: texture_2d<f32>   linear colour, factor times the output size
//   2 texture  target: texture_storage_2d<rgba8unorm, write>

struct Resolve {
    factor: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> resolve_info: Resolve;
@group(0) @binding(1) var source: texture_2d<f32>;
@group(0) @binding(2) var target_image: texture_storage_2d<rgba8unorm, write>;

fn srgb_encode(c: vec3f) -> vec3f {
    let lo = c * 12.92;
    let hi = 1.055 * pow(max(c, vec3f(0.0)), vec3f(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3f(0.0031308));
}

@compute @workgroup_size(8, 8, 1)
fn resolve(@builtin(global_invocation_id) id: vec3u) {
    let size = textureDimensions(target_image);
    if (id.x >= size.x || id.y >= size.y) {
        return;
    }
    let f = resolve_info.factor;
    var sum = vec3f(0.0);
    for (var dy = 0u; dy < f; dy += 1u) {
        for (var dx = 0u; dx < f; dx += 1u) {
            sum += textureLoad(source, id.xy * f + vec2u(dx, dy), 0).rgb;
        }
    }
    let linear = clamp(sum / f32(f * f), vec3f(0.0), vec3f(1.0));
    textureStore(target_image, id.xy, vec4f(srgb_encode(linear), 1.0));
}
