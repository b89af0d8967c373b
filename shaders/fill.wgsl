// The trivial write kernel: writes one constant vec4 per vertex into the positions buffer.
// It sets the bandwidth bound that `casteljau bench` compares the other kernels with.
// CPU twin: casteljau::gpu::twin::fill.

#include "shared.wgsl"

@compute @workgroup_size(64)
fn fill(@builtin(global_invocation_id) gid: vec3<u32>) {
    let v = vertex_index(gid);
    if (v >= params.vertex_count) {
        return;
    }
    store_position(v, vec4<f32>(f32(v), 0.0, 0.0, 1.0));
}
