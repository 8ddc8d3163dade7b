// patterns.wgsl: rock patterns after the FGDC Digital Cartographic Standard for Geologic Map
// Symbolization (FGDC-STD-013-2006, section 37), drawn procedurally and antialiased. Prepended
// to raycast.wgsl after scene.wgsl.
//
// A pattern is evaluated at a point (u, v) of a face in pattern pixels: u along the face, v up
// from the layer's base, so that its bedding runs parallel to the base through folds and dips,
// an erosion that removes the top cuts it, and a fault that moves the layer moves it. It
// returns the share of the point covered by ink, 0 to 1; the renderer darkens the layer's
// colour by it. The numbers are geosketch_core::material::PATTERNS.

// A hash of a cell to 0..1.
fn pattern_hash(c: vec2f) -> f32 {
    let h = dot(c, vec2f(127.1, 311.7));
    return fract(sin(h) * 43758.5453);
}

// Ink of a mark at distance d (pixels) from its centre line, `w` pixels wide, antialiased
// over one pixel.
fn ink(d: f32, w: f32) -> f32 {
    return clamp(0.5 * w + 0.5 - d, 0.0, 1.0);
}

// Distance from p to the segment a-b.
fn seg_dist(p: vec2f, a: vec2f, b: vec2f) -> f32 {
    let ab = b - a;
    let t = clamp(dot(p - a, ab) / max(dot(ab, ab), 1e-6), 0.0, 1.0);
    return length(p - a - ab * t);
}

// Rows of height h, every other row shifted by half a cell of width w: the cell (column, row)
// and the position inside it (0..w, 0..h).
fn staggered(uv: vec2f, w: f32, h: f32) -> vec4f {
    let row = floor(uv.y / h);
    let shift = select(0.0, 0.5 * w, (i32(row) & 1) == 1);
    let x = uv.x + shift;
    let col = floor(x / w);
    return vec4f(col, row, x - col * w, uv.y - row * h);
}

// Dots (massive sandstone 607): a staggered grid, a little jittered.
fn dots(uv: vec2f, s: f32) -> f32 {
    let c = staggered(uv, 9.0 * s, 7.0 * s);
    let j = vec2f(pattern_hash(c.xy), pattern_hash(c.yx + 17.0)) - 0.5;
    let centre = vec2f(4.5 * s, 3.5 * s) + j * 2.0 * s;
    return ink(length(c.zw - centre), 1.8 * s);
}

// Bedding lines every `h` pixels.
fn bedding(uv: vec2f, h: f32, w: f32) -> f32 {
    let y = uv.y - floor(uv.y / h + 0.5) * h;
    return ink(abs(y), w);
}

// Short horizontal dashes in staggered rows (shale 620).
fn dashes(uv: vec2f, s: f32, length_frac: f32) -> f32 {
    let w = 14.0 * s;
    let c = staggered(uv, w, 5.0 * s);
    let half = 0.5 * length_frac * w;
    let a = vec2f(0.5 * w - half, 2.5 * s);
    let b = vec2f(0.5 * w + half, 2.5 * s);
    return ink(seg_dist(c.zw, a, b), 1.0 * s);
}

// Bricks (limestone 627): courses and staggered joints; `slant` leans the joints (dolomite).
fn bricks(uv: vec2f, s: f32, slant: f32) -> f32 {
    let h = 8.0 * s;
    let w = 18.0 * s;
    let course = bedding(uv, h, 1.0 * s);
    let row = floor(uv.y / h);
    let y = uv.y - row * h;
    let shift = select(0.0, 0.5 * w, (i32(row) & 1) == 1);
    let x = uv.x + shift + slant * (y - 0.5 * h);
    let joint = x - floor(x / w + 0.5) * w;
    return max(course, ink(abs(joint), 1.0 * s));
}

// Rings with a dot inside (conglomerate 601): pebbles of varied size.
fn pebbles(uv: vec2f, s: f32) -> f32 {
    let c = staggered(uv, 14.0 * s, 11.0 * s);
    let r = (2.5 + 2.0 * pattern_hash(c.xy)) * s;
    let centre = vec2f(7.0 * s, 5.5 * s);
    let d = length(c.zw - centre);
    return ink(abs(d - r), 1.0 * s);
}

// Crosses at random angles (granite 718).
fn crosses(uv: vec2f, s: f32) -> f32 {
    let c = staggered(uv, 12.0 * s, 10.0 * s);
    let a = pattern_hash(c.xy) * 1.57;
    let centre = vec2f(6.0 * s, 5.0 * s) + (vec2f(pattern_hash(c.yx), pattern_hash(c.xy + 5.0)) - 0.5) * 3.0 * s;
    let arm = 2.6 * s;
    let d1 = vec2f(cos(a), sin(a)) * arm;
    let d2 = vec2f(-sin(a), cos(a)) * arm;
    let p = c.zw;
    let d = min(seg_dist(p, centre - d1, centre + d1), seg_dist(p, centre - d2, centre + d2));
    return ink(d, 1.1 * s);
}

// Wavy lines (schist 705).
fn waves(uv: vec2f, s: f32) -> f32 {
    let h = 6.0 * s;
    let y = uv.y + 1.5 * s * sin(uv.x / (4.0 * s));
    let d = abs(y - floor(y / h + 0.5) * h);
    return ink(d, 1.0 * s);
}

// Cubes (salt 668): small squares in staggered rows.
fn squares(uv: vec2f, s: f32) -> f32 {
    let c = staggered(uv, 12.0 * s, 10.0 * s);
    let q = abs(c.zw - vec2f(6.0 * s, 5.0 * s));
    let d = abs(max(q.x, q.y) - 2.8 * s);
    return ink(d, 1.0 * s);
}

// The ink of pattern `code` at (u, v) pattern pixels, `scale` times its nominal size.
fn pattern_ink(code: u32, uv_px: vec2f, scale: f32) -> f32 {
    let s = max(scale, 0.1);
    let uv = uv_px;
    var a = 0.0;
    switch code {
        case 601u: { a = max(pebbles(uv, s), 0.6 * dots(uv + vec2f(3.0 * s, 0.0), s)); }
        case 607u: { a = dots(uv, s); }
        case 608u: { a = max(dots(uv, s), bedding(uv, 21.0 * s, 1.0 * s)); }
        case 616u: { a = max(dashes(uv, s, 0.35), 0.8 * dots(uv + vec2f(7.0 * s, 0.0), s)); }
        case 620u: { a = dashes(uv, s, 0.6); }
        case 626u: { a = max(bricks(uv, s, 0.0), 0.7 * dots(uv + vec2f(0.0, 1.0 * s), s)); }
        case 627u: { a = bricks(uv, s, 0.0); }
        case 642u: { a = bricks(uv, s, 0.6); }
        case 658u: { a = max(0.75, bedding(uv, 4.0 * s, 1.0 * s)); }
        case 668u: { a = squares(uv, s); }
        case 705u: { a = waves(uv, s); }
        case 718u: { a = crosses(uv, s); }
        default: {}
    }
    return a;
}
