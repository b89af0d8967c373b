// Evaluation pass of a walk batch (after adaptive_walk), one invocation per piece: its vertices in
// a loop from positions[chord_offsets[p]], at the parameters the walk wrote to `tables` (uniform
// steps for a piece that fell back to them), for the pieces whose vertices the walk did not
// write (STATUS_PLACED), or for every piece in the attribute builds. No search for the piece of
// each vertex.
// Evaluated by de Casteljau in straight-line code (jet_of: this pass is built for degree ≤ 3
// only) from control points loaded once per piece, and moved back by the piece's origin, as
// adaptive_eval does. (Loaded for every vertex, as `jet` does, the points would stay in the
// loop: the stores to `positions` keep the loads there.)
// CPU twin: casteljau::gpu::twin::adaptive_walk_eval.

#include "adaptive_shared.wgsl"

@compute @workgroup_size(64)
fn adaptive_walk_eval(@builtin(global_invocation_id) gid: vec3<u32>) {
    let p = vertex_index(gid);
    if (p >= ap.piece_count) {
        return;
    }
    // The walk wrote the vertices of a placed piece; the attribute builds write them again with
    // their attributes, by de Casteljau (for a polynomial, the walk's power-form points up to
    // rounding; the margin covers both). Nothing else is loaded for a skipped piece.
    let placed = (status[p] & STATUS_PLACED) != 0u;
    if (placed && !wants_attributes()) {
        return;
    }
    let piece = pieces[p];
    let count = counts[p];
    let chords = count - 1u;
    let base = chord_offsets[p];
    let walked = (status[p] & STATUS_WALK) != 0u;
    let scale = piece.origin.w;
    let seg = Segment(piece.first_point, piece.degree, base, count, piece.t0, piece.t1, piece.flags, 0u);
    let cp = small_points(piece.first_point, piece.degree);
    for (var k = 0u; k < count; k++) {
        let uniform_u = select(f32(k) / f32(max(chords, 1u)), 1.0, k >= chords);
        let u = select(uniform_u, tables[base + min(k, chords)], walked);
        let jt = jet_of(cp, piece.degree, u);
        let v = base + k;
        // One store of the position (stores bound this pass); write_vertex only
        // for the attributes, whose position it writes is overwritten below.
        if (wants_attributes()) {
            write_vertex(v, seg, u, jt.h, jt.h1, jt.h2);
            let a = attributes[v];
            attributes[v] = Attributes(
                vec4<f32>(a.tangent_t.xyz * scale, a.tangent_t.w),
                vec4<f32>(a.normal_curvature.xyz, a.normal_curvature.w / scale),
            );
        }
        store_position(v, piece_vertex(piece, jt.h));
    }
}
