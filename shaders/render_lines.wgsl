// Draws tessellated vertices (the positions buffer of a compute kernel, used as a vertex buffer)
// as line strips into an offscreen target: the embedding example and `casteljau demo`.
// Rust side: casteljau::gpu::render (LineUniforms is its twin).

struct LineUniforms {
    scale: vec2<f32>,
    offset: vec2<f32>,
    color: vec4<f32>,
}

@group(0) @binding(0) var<uniform> u: LineUniforms;

@vertex
fn vs_main(@location(0) position: vec4<f32>) -> @builtin(position) vec4<f32> {
    return vec4<f32>(position.xy * u.scale + u.offset, 0.0, 1.0);
}

@fragment
fn fs_main() -> @location(0) vec4<f32> {
    return u.color;
}
