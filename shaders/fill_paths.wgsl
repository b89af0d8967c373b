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
}

// Rust twin: casteljau::raster::PathUniform (48 bytes, one per path at a dynamic offset).
struct PathUniform {
    // Straight RGBA; painted premultiplied.
    color: vec4<f32>,
    // Bounding box (min x, min y, max x, max y) in pixels.
    bounds: vec4<f32>,
    // Any point; the fan's common vertex.
    anchor: vec2<f32>,
    _pad: vec2<f32>,
}

@group(0) @binding(0) var<uniform> view: View;
@group(0) @binding(1) var<storage, read> positions: array<vec4<f32>>;
@group(1) @binding(0) var<uniform> path: PathUniform;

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

@fragment
fn paint() -> @location(0) vec4<f32> {
    return vec4<f32>(path.color.rgb * path.color.a, path.color.a);
}
