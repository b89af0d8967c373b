// The stroke passes' triangle vertices as vec2 (x, y): `triangles.wgsl` for stroke frames that
// ask for half the bytes (src/gpu/shaders.rs, `ShaderBuild::vec2_positions`).
@group(0) @binding(6) var<storage, read_write> triangles: array<vec2<f32>>;

// Triangle vertex i at p.
fn store_triangle_vertex(i: u32, p: vec2<f32>) {
    triangles[i] = p;
}
