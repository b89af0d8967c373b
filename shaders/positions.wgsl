// The vertex positions every kernel writes, as vec4 (x, y, z, 1): the default, and what 3D
// curves need. `positions_vec2.wgsl` is the same binding as vec2 (x, y) for 2D frames that ask
// for it (src/gpu/shaders.rs, `ShaderBuild::vec2_positions`): half the bytes stored. Included
// by shared.wgsl; each build takes one of the two files.
@group(0) @binding(3) var<storage, read_write> positions: array<vec4<f32>>;

// Vertex i's position.
fn store_position(i: u32, v: vec4<f32>) {
    positions[i] = v;
}
