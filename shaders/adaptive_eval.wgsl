// Evaluation pass of adaptive tessellation, one invocation per output vertex, dispatched
// indirectly from the totals adaptive_ranges wrote. Vertex k of a piece sits at the parameter
// `placement` gives; evaluated by de Casteljau and moved back by the piece's origin.
// CPU twin: casteljau::gpu::twin::adaptive_eval.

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
fn adaptive_eval(@builtin(global_invocation_id) gid: vec3<u32>) {
    let v = gid.x + gid.y * dispatch[1] * 64u;
    if (v >= dispatch[0]) {
        return;
    }
    let p = find_piece(v);
    let piece = pieces[p];
    let k = v - offsets[p];
    let u = placement(p, counts[p] - 1u, k);
    let jt = jet(piece.first_point, piece.degree, u);
    // write_vertex (shared.wgsl) writes the point in the piece's units: scale it and move it back
    // (the scale is a power of two, so the product is exact); tangents scale alike, curvature
    // inversely, normals not at all.
    let seg = Segment(piece.first_point, piece.degree, offsets[p], counts[p], piece.t0, piece.t1, piece.flags, 0u);
    write_vertex(v, seg, u, jt.h, jt.h1, jt.h2);
    let scale = piece.origin.w;
    positions[v] = vec4<f32>(positions[v].xyz * scale + piece.origin.xyz, 1.0);
    if (params.attributes != 0u) {
        let a = attributes[v];
        attributes[v] = Attributes(
            vec4<f32>(a.tangent_t.xyz * scale, a.tangent_t.w),
            vec4<f32>(a.normal_curvature.xyz, a.normal_curvature.w / scale),
        );
    }
}
