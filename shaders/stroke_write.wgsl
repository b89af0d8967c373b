// Write pass of the GPU stroke: each piece's triangles at its scanned offset, unit by unit (see
// stroke_shared.wgsl), its draw arguments, and those of the whole batch from its last piece.
// Writes stay within `capacity` (the host's proved bound on the batch's vertices). A loop over
// the chord units holds a loop over each turn's triangles: the two triangles of every chord's
// quadrilateral take no fan point, and a unit is built once, not once per triangle (BENCHMARKS.md,
// "Measured design choices"). CPU twin: casteljau::gpu::twin::stroke_write.

#include "stroke_shared.wgsl"

@compute @workgroup_size(64)
fn stroke_write(@builtin(global_invocation_id) gid: vec3<u32>) {
    let p = gid.x + gid.y * sp.row_stride;
    if (p >= sp.piece_count) {
        return;
    }
    let piece = stroke_pieces[p];
    let strip = strips[p + sp.first_piece];
    let n = strip.vertex_count;
    let base = offsets[p];
    let total = counts[p] / 3u;
    draw[p] = DrawArgs(counts[p], 1u, base, 0u);
    if (p + 1u == sp.piece_count) {
        draw[sp.piece_count] = DrawArgs(min(base + counts[p], sp.capacity), 1u, 0u, 0u);
    }
    if (n < 2u || total == 0u) {
        return;
    }
    let r = piece.radius;
    let step = arc_step(r);
    let arcs = cap_arcs(step);
    let a0 = positions[strip.first_vertex].xy;
    let b0 = positions[strip.first_vertex + 1u].xy;
    let d0 = first_direction(piece, a0, b0);
    var u = make_unit(piece, strip.first_vertex, n, 0u, a0, b0, d0, vec2<f32>(-d0.y, d0.x) * r, step, arcs);
    var j = base;
    // The last triangle's first vertex this piece may write: its own range (the count pass's
    // total, which the units here repeat) within the capacity.
    let last = min(base + 3u * total, max(sp.capacity, 3u)) - 3u;
    var prev = vec2<f32>(0.0);
    for (var i = 0u; i < u.len; i++) {
        let ft = end_triangle(u, i, r, prev);
        prev = ft.q;
        store_triangle(j, last, ft.t);
        j += 3u;
    }
    // The chord units: the quadrilateral's two triangles, then the turn's (none where gentle),
    // so that only turns compute fan points.
    for (var ui = 1u; ui < n; ui++) {
        u = next_unit(piece, strip.first_vertex, n, ui, u, step, arcs);
        store_triangle(j, last, quad_triangle(u, true));
        store_triangle(j + 3u, last, quad_triangle(u, false));
        j += 6u;
        for (var i = 0u; i < u.y.m; i++) {
            let ft = fan_triangle(u.y, i, r, prev);
            prev = ft.q;
            store_triangle(j, last, ft.t);
            j += 3u;
        }
    }
    u = next_unit(piece, strip.first_vertex, n, n, u, step, arcs);
    for (var i = 0u; i < u.len; i++) {
        let ft = end_triangle(u, i, r, prev);
        prev = ft.q;
        store_triangle(j, last, ft.t);
        j += 3u;
    }
}

// Triangle t at vertex j, at most `last`: within the piece's counted range, so that no
// difference between the two passes' arithmetic can write over the next piece, and within the
// capacity (the host's proved bound on the batch's vertices).
fn store_triangle(j: u32, last: u32, t: Triangle) {
    let at = min(j, last);
    store_triangle_vertex(at, t.a);
    store_triangle_vertex(at + 1u, t.b);
    store_triangle_vertex(at + 2u, t.c);
}
