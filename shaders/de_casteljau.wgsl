// de Casteljau evaluation, one invocation per output vertex (textbook §2.3, eq. 2.4), through
// `jet` in shared.wgsl. CPU twin: casteljau::gpu::twin::de_casteljau.

@compute @workgroup_size(64)
fn de_casteljau(@builtin(global_invocation_id) gid: vec3<u32>) {
    let v = vertex_index(gid);
    if (v >= params.vertex_count) {
        return;
    }
    let seg = segments[find_segment(v)];
    let u = vertex_u(v, v - seg.out_offset, seg.out_count);
    let jt = jet(seg.first_point, seg.degree, u);
    write_vertex(v, seg, u, jt.h, jt.h1, jt.h2);
}
