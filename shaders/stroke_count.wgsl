// Count pass of the GPU stroke: the triangle vertices of each piece (see stroke_shared.wgsl), into
// `counts` and `offsets` (which the scan then turns into each piece's first output vertex).
// CPU twin: casteljau::gpu::twin::stroke_count.

#include "stroke_shared.wgsl"

@compute @workgroup_size(64)
fn stroke_count(@builtin(global_invocation_id) gid: vec3<u32>) {
    let p = gid.x + gid.y * sp.row_stride;
    if (p >= sp.piece_count) {
        return;
    }
    let piece = stroke_pieces[p];
    let strip = strips[p + sp.first_piece];
    let n = strip.vertex_count;
    var total = 0u;
    if (n >= 2u) {
        let step = arc_step(piece.radius);
        let arcs = cap_arcs(step);
        let a = positions[strip.first_vertex].xy;
        let b = positions[strip.first_vertex + 1u].xy;
        let d = first_direction(piece, a, b);
        var u = make_unit(piece, strip.first_vertex, n, 0u, a, b, d, vec2<f32>(-d.y, d.x) * piece.radius, step, arcs);
        total = u.len;
        for (var ui = 1u; ui <= n; ui++) {
            u = next_unit(piece, strip.first_vertex, n, ui, u, step, arcs);
            total += u.len;
        }
    }
    counts[p] = 3u * total;
    offsets[p] = 3u * total;
}
