// Group layers (casteljau::raster::Group), with a full-screen triangle per step:
// `composite` paints a finished layer over the one below with the group's opacity (premultiplied
// "over"); `apply_mask` multiplies a layer by a mask's value (the blend state does the
// multiplication: destination × source alpha). Both read their texture texel for texel: every
// layer has the render target's size. CPU counterpart: the layer stack of
// casteljau::raster::raster_cpu.

// Rust twin: casteljau::raster::fill::CompositeUniform.
struct CompositeUniform {
    // The group's opacity (`composite`).
    opacity: f32,
    // MASK_ALPHA or MASK_LUMINANCE (`apply_mask`).
    kind: u32,
    _pad0: u32,
    _pad1: u32,
}

const MASK_ALPHA: u32 = 0u;
const MASK_LUMINANCE: u32 = 1u;

@group(0) @binding(0) var layer: texture_2d<f32>;
@group(0) @binding(1) var<uniform> params: CompositeUniform;

@vertex
fn full_screen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let p = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(p * 2.0 - 1.0, 0.0, 1.0);
}

@fragment
fn composite(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    return textureLoad(layer, vec2<i32>(position.xy), 0) * params.opacity;
}

// The mask's value, in every channel: its alpha, or luminance × alpha with the sRGB coefficients
// (on premultiplied channels). CPU twin: casteljau::raster::cpu::mask_value.
@fragment
fn apply_mask(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    let m = textureLoad(layer, vec2<i32>(position.xy), 0);
    var v = m.a;
    if (params.kind == MASK_LUMINANCE) {
        v = dot(m.rgb, vec3<f32>(0.2125, 0.7154, 0.0721));
    }
    return vec4<f32>(clamp(v, 0.0, 1.0));
}
