// de Casteljau evaluation (textbook §2.3, eq. 2.4), through `jet` in shared.wgsl.
// CPU twin: casteljau::gpu::twin::de_casteljau.
//
// Each invocation writes VERTICES_PER_INVOCATION consecutive vertices. The default build writes
// one; the block builds for degree ≤ 3 and ≤ 7 (src/gpu/shaders.rs) write 4, 16 or 64 with the
// segment record and control points loaded once, and are used only when every segment has the
// same vertex count, a multiple of the block, so a block never straddles two segments.

#include "shared.wgsl"

override VERTICES_PER_INVOCATION: u32 = 1u;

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
    // The build's points (4 or 8) loaded once; the other set is compiled out with its branch.
    let cp = small_points(seg.first_point, seg.degree);
    let e = eight_points(seg.first_point, seg.degree);
    for (var k = 0u; k < VERTICES_PER_INVOCATION; k++) {
        let v = first + k;
        let u = vertex_u(v, v - seg.out_offset, seg.out_count);
        var jt: Jet;
        if (MAX_POINTS <= 4u) {
            jt = jet_of(cp, seg.degree, u);
        } else {
            jt = jet_eight_of(e, seg.degree, u);
        }
        write_vertex(v, seg, u, jt.h, jt.h1, jt.h2);
    }
}
