// Evaluation pass of the hull builds' batches (pieces of more than four control points), one
// invocation per output vertex, dispatched indirectly from the totals adaptive_ranges wrote
// (after the scan of the counts, which this pass's search needs): vertex k of a piece, written
// at its slot chord_offsets[p] + k, at the parameter the walk wrote to `tables` (uniform steps for a piece that
// fell back to them), evaluated by de Casteljau and moved back by the piece's origin. One vertex
// per invocation, not a loop over a piece's vertices as in adaptive_walk_eval: lavapipe ends
// every loop of an invocation once all its loops together have run 65 535 iterations, which a
// piece of high degree reaches within a few hundred vertices.
// CPU twin: casteljau::gpu::twin::adaptive_eval.

#include "adaptive_shared.wgsl"

// The piece whose output range holds vertex v: binary search on the scanned offsets.
fn find_piece(v: u32) -> u32 {
    var lo = 0u;
    var hi = ap.piece_count;
    while (hi - lo > 1u) {
        let mid = (lo + hi) / 2u;
        if (offsets[mid] <= v) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

@compute @workgroup_size(64)
fn adaptive_eval(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    // The rows of the indirect dispatch adaptive_ranges wrote, and the total it wrote after the
    // scanned counts: the pass binds neither the counts nor the dispatch (8 storage buffers).
    let v = gid.x + gid.y * groups.x * 64u;
    if (v >= offsets[ap.piece_count]) {
        return;
    }
    let p = find_piece(v);
    let piece = pieces[p];
    let count = offsets[p + 1u] - offsets[p];
    let chords = count - 1u;
    let k = v - offsets[p];
    // The piece's vertices start at its slots (chord_offsets), as the walk's draw arguments say.
    let out = chord_offsets[p] + k;
    let walked = (status[p] & STATUS_WALK) != 0u;
    let uniform_u = select(f32(k) / f32(max(chords, 1u)), 1.0, k >= chords);
    let u = select(uniform_u, tables[chord_offsets[p] + min(k, chords)], walked);
    let jt = jet(piece.first_point, piece.degree, u);
    // write_vertex (shared.wgsl) writes the attributes in the piece's units: scale them back
    // (the scale is a power of two, so the product is exact); tangents scale alike, curvature
    // inversely, normals not at all. The point is scaled and moved back by the origin.
    let seg = Segment(piece.first_point, piece.degree, chord_offsets[p], count, piece.t0, piece.t1, piece.flags, 0u);
    let scale = piece.origin.w;
    // One store of the position; write_vertex only for the attributes, whose position it
    // writes is overwritten below.
    if (wants_attributes()) {
        write_vertex(out, seg, u, jt.h, jt.h1, jt.h2);
        let a = attributes[out];
        attributes[out] = Attributes(
            vec4<f32>(a.tangent_t.xyz * scale, a.tangent_t.w),
            vec4<f32>(a.normal_curvature.xyz, a.normal_curvature.w / scale),
        );
    }
    store_position(out, piece_vertex(piece, jt.h));
}
