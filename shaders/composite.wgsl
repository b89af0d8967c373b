// Group layers (casteljau::raster::Group), with a full-screen triangle per step:
// `composite` paints a finished layer over the one below with the group's opacity (premultiplied
// "over"); `composite_blend` does so with a blend mode, reading a copy of the level below;
// `apply_mask` multiplies a layer by a mask's value (the blend state does the
// multiplication: destination × source alpha). All read their textures texel for texel: every
// layer has the render target's size. CPU counterpart: the layer stack of
// casteljau::raster::raster_cpu.

// Rust twin: casteljau::raster::fill::CompositeUniform.
struct CompositeUniform {
    // The group's opacity (`composite`).
    opacity: f32,
    // MASK_ALPHA or MASK_LUMINANCE (`apply_mask`); BLEND_* (`composite_blend`).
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

// The layer (times the group's opacity) over the backdrop `backdrop` (a copy of the level below)
// with the group's blend mode in `params.kind` (BLEND_*), written over the level (no blend
// state): co = cs·(1 − αb) + cb·(1 − αs) + αs·αb·B(Cb, Cs), αo = αs + αb·(1 − αs), B on
// unpremultiplied colours (W3C Compositing and Blending Level 1). CPU twin:
// casteljau::raster::blend::composite_blend.
@group(0) @binding(2) var backdrop: texture_2d<f32>;

const BLEND_NORMAL: u32 = 0u;
const BLEND_MULTIPLY: u32 = 1u;
const BLEND_SCREEN: u32 = 2u;
const BLEND_OVERLAY: u32 = 3u;
const BLEND_DARKEN: u32 = 4u;
const BLEND_LIGHTEN: u32 = 5u;
const BLEND_COLOR_DODGE: u32 = 6u;
const BLEND_COLOR_BURN: u32 = 7u;
const BLEND_HARD_LIGHT: u32 = 8u;
const BLEND_SOFT_LIGHT: u32 = 9u;
const BLEND_DIFFERENCE: u32 = 10u;
const BLEND_EXCLUSION: u32 = 11u;
const BLEND_HUE: u32 = 12u;
const BLEND_SATURATION: u32 = 13u;
const BLEND_COLOR: u32 = 14u;
const BLEND_LUMINOSITY: u32 = 15u;
const BLEND_PLUS_LIGHTER: u32 = 16u;

fn blend_hard_light(cb: vec3<f32>, cs: vec3<f32>) -> vec3<f32> {
    let m = cb * (2.0 * cs);
    let t = 2.0 * cs - 1.0;
    let s = cb + t - cb * t;
    return select(s, m, cs <= vec3<f32>(0.5));
}

fn blend_dodge(cb: f32, cs: f32) -> f32 {
    if (cb == 0.0) {
        return 0.0;
    }
    if (cs >= 1.0) {
        return 1.0;
    }
    return min(cb / (1.0 - cs), 1.0);
}

fn blend_burn(cb: f32, cs: f32) -> f32 {
    if (cb >= 1.0) {
        return 1.0;
    }
    if (cs <= 0.0) {
        return 0.0;
    }
    return 1.0 - min((1.0 - cb) / cs, 1.0);
}

fn blend_soft(cb: f32, cs: f32) -> f32 {
    if (cs <= 0.5) {
        return cb - (1.0 - 2.0 * cs) * cb * (1.0 - cb);
    }
    var d = sqrt(cb);
    if (cb <= 0.25) {
        d = ((16.0 * cb - 12.0) * cb + 4.0) * cb;
    }
    return cb + (2.0 * cs - 1.0) * (d - cb);
}

fn blend_lum(c: vec3<f32>) -> f32 {
    return 0.3 * c.r + 0.59 * c.g + 0.11 * c.b;
}

fn blend_clip_color(c0: vec3<f32>) -> vec3<f32> {
    var c = c0;
    let l = blend_lum(c);
    let n = min(min(c.r, c.g), c.b);
    let x = max(max(c.r, c.g), c.b);
    if (n < 0.0) {
        c = l + (c - l) * l / (l - n);
    }
    if (x > 1.0) {
        c = l + (c - l) * (1.0 - l) / (x - l);
    }
    return c;
}

fn blend_set_lum(c: vec3<f32>, l: f32) -> vec3<f32> {
    return blend_clip_color(c + (l - blend_lum(c)));
}

fn blend_sat(c: vec3<f32>) -> f32 {
    return max(max(c.r, c.g), c.b) - min(min(c.r, c.g), c.b);
}

fn blend_set_sat(c: vec3<f32>, s: f32) -> vec3<f32> {
    let n = min(min(c.r, c.g), c.b);
    let x = max(max(c.r, c.g), c.b);
    if (x > n) {
        return (c - n) * s / (x - n);
    }
    return vec3<f32>(0.0);
}

fn blend_mix(mode: u32, cb: vec3<f32>, cs: vec3<f32>) -> vec3<f32> {
    switch mode {
        case BLEND_MULTIPLY: { return cb * cs; }
        case BLEND_SCREEN: { return cb + cs - cb * cs; }
        case BLEND_OVERLAY: { return blend_hard_light(cs, cb); }
        case BLEND_DARKEN: { return min(cb, cs); }
        case BLEND_LIGHTEN: { return max(cb, cs); }
        case BLEND_COLOR_DODGE: { return vec3<f32>(blend_dodge(cb.r, cs.r), blend_dodge(cb.g, cs.g), blend_dodge(cb.b, cs.b)); }
        case BLEND_COLOR_BURN: { return vec3<f32>(blend_burn(cb.r, cs.r), blend_burn(cb.g, cs.g), blend_burn(cb.b, cs.b)); }
        case BLEND_HARD_LIGHT: { return blend_hard_light(cb, cs); }
        case BLEND_SOFT_LIGHT: { return vec3<f32>(blend_soft(cb.r, cs.r), blend_soft(cb.g, cs.g), blend_soft(cb.b, cs.b)); }
        case BLEND_DIFFERENCE: { return abs(cb - cs); }
        case BLEND_EXCLUSION: { return cb + cs - 2.0 * cb * cs; }
        case BLEND_HUE: { return blend_set_lum(blend_set_sat(cs, blend_sat(cb)), blend_lum(cb)); }
        case BLEND_SATURATION: { return blend_set_lum(blend_set_sat(cb, blend_sat(cs)), blend_lum(cb)); }
        case BLEND_COLOR: { return blend_set_lum(cs, blend_lum(cb)); }
        case BLEND_LUMINOSITY: { return blend_set_lum(cb, blend_lum(cs)); }
        default: { return cs; }
    }
}

fn unpremultiply(p: vec4<f32>) -> vec3<f32> {
    if (p.a > 0.0) {
        return clamp(p.rgb / p.a, vec3<f32>(0.0), vec3<f32>(1.0));
    }
    return vec3<f32>(0.0);
}

@fragment
fn composite_blend(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    let at = vec2<i32>(position.xy);
    let s = textureLoad(layer, at, 0) * params.opacity;
    let b = textureLoad(backdrop, at, 0);
    if (params.kind == BLEND_PLUS_LIGHTER) {
        return min(s + b, vec4<f32>(1.0));
    }
    let mixed = blend_mix(params.kind, unpremultiply(b), unpremultiply(s));
    let rgb = s.rgb * (1.0 - b.a) + b.rgb * (1.0 - s.a) + s.a * b.a * mixed;
    return vec4<f32>(rgb, s.a + b.a * (1.0 - s.a));
}
