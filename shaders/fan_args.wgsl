// Triangle-fan draw arguments from line-strip ones, per piece: a strip of n vertices starting at
// f becomes 3(n − 1) fan vertices starting at 3f (one triangle per chord, with the path's anchor;
// see shaders/fill_paths.wgsl). Stands alone. CPU twin: casteljau::gpu::twin::fan_args.

// Rust twin: casteljau::gpu::ScanParams (len = pieces).
struct ScanParams {
    len: u32,
    row_stride: u32,
    _pad0: u32,
    _pad1: u32,
}

// Rust twin: casteljau::gpu::DrawArgs.
struct DrawArgs {
    vertex_count: u32,
    instance_count: u32,
    first_vertex: u32,
    first_instance: u32,
}

@group(0) @binding(0) var<uniform> params: ScanParams;
@group(0) @binding(1) var<storage, read> strips: array<DrawArgs>;
@group(0) @binding(2) var<storage, read_write> fans: array<DrawArgs>;

@compute @workgroup_size(64)
fn fan_args(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x + gid.y * params.row_stride;
    if (i >= params.len) {
        return;
    }
    let s = strips[i];
    let chords = select(0u, s.vertex_count - 1u, s.vertex_count >= 2u);
    fans[i] = DrawArgs(3u * chords, s.instance_count, 3u * s.first_vertex, 0u);
}
