// The vertex positions as vec2 (x, y): `positions.wgsl` for 2D frames that ask for half the
// bytes (src/gpu/shaders.rs, `ShaderBuild::vec2_positions`). Every value stored has z = 0 and
// w = 1 in such a frame, so nothing is lost.
@group(0) @binding(3) var<storage, read_write> positions: array<vec2<f32>>;

// Vertex i's position.
fn store_position(i: u32, v: vec4<f32>) {
    positions[i] = v.xy;
}
