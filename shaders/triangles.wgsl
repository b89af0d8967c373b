// The stroke passes' triangle vertices as vec4 (x, y, 0, 1): the default. `triangles_vec2.wgsl`
// is the same binding as vec2 (x, y) for stroke frames that ask for it (src/gpu/shaders.rs,
// `ShaderBuild::vec2_positions`): half the bytes stored. Included by stroke_shared.wgsl; each
// build takes one of the two files.
@group(0) @binding(6) var<storage, read_write> triangles: array<vec4<f32>>;

// Triangle vertex i at p.
fn store_triangle_vertex(i: u32, p: vec2<f32>) {
    triangles[i] = vec4<f32>(p, 0.0, 1.0);
}
