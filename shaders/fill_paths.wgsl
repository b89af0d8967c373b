// Stencil-then-cover fill of tessellated paths, straight from the adaptive vertex buffer (and of
// strokes, from the stroke kernels' triangles).
// Pass 1 (`fan`): one triangle (anchor, vᵢ, vᵢ₊₁) per chord; the stencil counts windings
// (non-zero: +1 front, −1 back; even-odd: invert). Pass 2 (`cover`): the path's bounding box,
// painted where the stencil says inside, and the stencil reset. With MSAA the samples give the
// coverage. CPU counterpart: casteljau::raster::raster_cpu.

// Rust twin: casteljau::raster::View. Pixel → clip space: clip = p · scale + offset.
struct View {
    scale: vec2<f32>,
    offset: vec2<f32>,
    // (sub-pixels per pixel side, unused): gradients are evaluated at output pixel centres.
    sub: vec2<f32>,
}

// Rust twin: casteljau::raster::PathUniform (128 bytes, one per path at a dynamic offset).
struct PathUniform {
    // Straight RGBA of a solid paint; painted premultiplied.
    color: vec4<f32>,
    // Bounding box (min x, min y, max x, max y) in pixels.
    bounds: vec4<f32>,
    // Any point; the fan's common vertex.
    anchor: vec2<f32>,
    // PAINT_SOLID, PAINT_LINEAR or PAINT_RADIAL.
    kind: u32,
    // SPREAD_PAD, SPREAD_REFLECT or SPREAD_REPEAT.
    spread: u32,
    // Render-target pixel → gradient coordinates: q = (dot(to_x.xy, p) + to_x.z,
    // dot(to_y.xy, p) + to_y.z).
    to_x: vec4<f32>,
    to_y: vec4<f32>,
    // Linear: (x1, y1, x2, y2). Radial: (focus x, focus y, centre x − focus x, centre y − focus y).
    geometry: vec4<f32>,
    // Radial: (focal radius, radius − focal radius, unused, unused).
    radii: vec4<f32>,
    // The gradient's stops: stops[first_stop .. first_stop + stop_count].
    first_stop: u32,
    stop_count: u32,
    _pad: vec2<u32>,
}

// Rust twin: casteljau::raster::fill::StopUniform. Straight RGBA at an offset.
struct StopUniform {
    color: vec4<f32>,
    offset: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

const PAINT_SOLID: u32 = 0u;
const PAINT_LINEAR: u32 = 1u;
const PAINT_RADIAL: u32 = 2u;
const SPREAD_PAD: u32 = 0u;
const SPREAD_REFLECT: u32 = 1u;
const SPREAD_REPEAT: u32 = 2u;

@group(0) @binding(0) var<uniform> view: View;
// The fills' flattened vertices, or a stroke's triangle vertices: vec2 (the rasterizer's frames
// store them so, src/raster/fill/mod.rs).
@group(0) @binding(1) var<storage, read> positions: array<vec2<f32>>;
@group(1) @binding(0) var<uniform> path: PathUniform;
@group(1) @binding(1) var<storage, read> stops: array<StopUniform>;

@vertex
fn fan(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let chord = i / 3u;
    let corner = i % 3u;
    var p = path.anchor;
    if (corner != 0u) {
        p = positions[chord + corner - 1u].xy;
    }
    return vec4<f32>(p * view.scale + view.offset, 0.0, 1.0);
}

// A stroke's triangles (casteljau::gpu::StrokeEngine), bound as `positions`: every covering
// triangle increments the stencil, saturating.
@vertex
fn triangles(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    return vec4<f32>(positions[i].xy * view.scale + view.offset, 0.0, 1.0);
}

@vertex
fn cover(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    // Two triangles over the bounds: corners 0 1 2, 2 1 3 of (min, max) × (min, max).
    let corner = array<u32, 6>(0u, 1u, 2u, 2u, 1u, 3u)[i];
    let b = path.bounds;
    let p = vec2<f32>(select(b.x, b.z, (corner & 1u) != 0u), select(b.y, b.w, (corner & 2u) != 0u));
    return vec4<f32>(p * view.scale + view.offset, 0.0, 1.0);
}

@fragment
fn stencil_only() -> @location(0) vec4<f32> {
    return vec4<f32>(0.0);
}

// The offset before spreading at gradient point q, or −1e30 where a radial gradient paints
// nothing. CPU twin: casteljau::raster::Gradient::offset_at.
fn gradient_offset(q: vec2<f32>) -> f32 {
    let g = path.geometry;
    if (path.kind == PAINT_LINEAR) {
        let d = g.zw - g.xy;
        let len2 = dot(d, d);
        if (len2 > 0.0) {
            return dot(q - g.xy, d) / len2;
        }
        return 0.0;
    }
    // Radial: the largest t with r(t) ≥ 0 and |p − t·c| = r(t), p and c relative to the focus.
    let p = q - g.xy;
    let c = g.zw;
    let r0 = path.radii.x;
    let dr = path.radii.y;
    let a = dot(c, c) - dr * dr;
    let b = dot(p, c) + r0 * dr;
    let k = dot(p, p) - r0 * r0;
    if (abs(a) <= 1e-6 * (dot(c, c) + dr * dr)) {
        let t = k / (2.0 * b);
        if (r0 + t * dr >= 0.0 && abs(t) < 1e30) {
            return t;
        }
        return -1e30;
    }
    let disc = b * b - a * k;
    if (disc < 0.0) {
        return -1e30;
    }
    let s = sqrt(disc);
    let t1 = (b + s) / a;
    let t2 = (b - s) / a;
    let hi = max(t1, t2);
    let lo = min(t1, t2);
    if (r0 + hi * dr >= 0.0) {
        return hi;
    }
    if (r0 + lo * dr >= 0.0) {
        return lo;
    }
    return -1e30;
}

// Straight RGBA at offset t in [0, 1]. CPU twin: casteljau::raster::Gradient::color_of_offset.
fn stop_color(t: f32) -> vec4<f32> {
    let first = path.first_stop;
    let n = path.stop_count;
    var color = stops[first + n - 1u].color;
    if (t < stops[first].offset) {
        return stops[first].color;
    }
    for (var i = 1u; i < n; i++) {
        let a = stops[first + i - 1u];
        let b = stops[first + i];
        if (t < b.offset) {
            let span = b.offset - a.offset;
            var u = 1.0;
            if (span > 0.0) {
                u = clamp((t - a.offset) / span, 0.0, 1.0);
            }
            color = mix(a.color, b.color, u);
            break;
        }
    }
    return color;
}

fn spread(t: f32) -> f32 {
    if (path.spread == SPREAD_REPEAT) {
        return t - floor(t);
    }
    if (path.spread == SPREAD_REFLECT) {
        let m = t - 2.0 * floor(t * 0.5);
        return select(m, 2.0 - m, m > 1.0);
    }
    return clamp(t, 0.0, 1.0);
}

@fragment
fn paint(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    var color = path.color;
    if (path.kind != PAINT_SOLID) {
        // The output pixel's centre, as the CPU backend and resvg evaluate paints.
        let p = (floor(position.xy / view.sub.x) + 0.5) * view.sub.x;
        let q = vec2<f32>(dot(path.to_x.xy, p) + path.to_x.z, dot(path.to_y.xy, p) + path.to_y.z);
        let t = gradient_offset(q);
        if (t <= -1e30) {
            color = vec4<f32>(0.0);
        } else {
            color = stop_color(spread(t));
        }
    }
    let a = clamp(color.a, 0.0, 1.0);
    return vec4<f32>(color.rgb * a, a);
}
