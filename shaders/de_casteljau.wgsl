// de Casteljau evaluation (textbook §2.3, eq. 2.4), through `jet` in shared.wgsl.
// CPU twin: casteljau::gpu::twin::de_casteljau.
//
// Each invocation writes VERTICES_PER_INVOCATION consecutive vertices. The default build writes
// one; the cubic block build (src/gpu/shaders.rs) writes 4 with the segment record and control
// points loaded once, and is used only when every segment has the same vertex count, a multiple
// of 4, so a block never straddles two segments.

const VERTICES_PER_INVOCATION: u32 = 1u;

@compute @workgroup_size(64)
fn de_casteljau(@builtin(global_invocation_id) gid: vec3<u32>) {
    let first = vertex_index(gid) * VERTICES_PER_INVOCATION;
    if (first >= params.vertex_count) {
        return;
    }
    let seg = segments[find_segment(first)];
    if (VERTICES_PER_INVOCATION == 1u) {
        let u = vertex_u(first, first - seg.out_offset, seg.out_count);
        let jt = jet(seg.first_point, seg.degree, u);
        write_vertex(first, seg, u, jt.h, jt.h1, jt.h2);
        return;
    }
    let cp = small_points(seg.first_point, seg.degree);
    for (var k = 0u; k < VERTICES_PER_INVOCATION; k++) {
        let v = first + k;
        let u = vertex_u(v, v - seg.out_offset, seg.out_count);
        let jt = jet_of(cp, seg.degree, u);
        write_vertex(v, seg, u, jt.h, jt.h1, jt.h2);
    }
}
