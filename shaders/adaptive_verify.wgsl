// Verification of adaptive tessellation, one invocation per chord slot (slots per piece =
// its uniform_chords): the hull bound of chord k of a piece still searching, folded into the
// piece's round maximum. Each chord's range is cut into VERIFY_R parts whose control points
// (convex hull, textbook §2.5) bound the part's distance from the chord, the distance to a segment
// being convex. CPU twin: casteljau::gpu::twin::adaptive_verify.

@compute @workgroup_size(64)
fn adaptive_verify(@builtin(global_invocation_id) gid: vec3<u32>) {
    let v = vertex_index(gid);
    if (v >= ap.verify_total) {
        return;
    }
    var lo = 0u;
    var hi = ap.piece_count;
    while (hi - lo > 1u) {
        let mid = (lo + hi) / 2u;
        lo = select(lo, mid, chord_offsets[mid] <= v);
        hi = select(mid, hi, chord_offsets[mid] <= v);
    }
    let p = lo;
    let chords = counts[p] - 1u;
    let k = v - chord_offsets[p];
    if ((status[p] & STATUS_SEARCHING) == 0u || k >= chords) {
        return;
    }
    let piece = pieces[p];
    let b = chord_bound(piece.first_point, piece.degree, placement(p, chords, k), placement(p, chords, k + 1u));
    atomicMax(&bounds[p], bitcast<u32>(clamp(b, 0.0, 3.0e38)));
}
