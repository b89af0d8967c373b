// Write pass of the GPU stroke: each piece's triangles at its scanned offset, one triangle per
// loop step with unconditional stores (see adaptive_walk.wgsl on loops and stores), its draw
// arguments, and those of the whole batch from its last piece. Writes stay within `capacity` (the host's
// proved bound on the batch's vertices). CPU twin: casteljau::gpu::twin::stroke_write.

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
    let a0 = positions[strip.first_vertex].xy;
    let b0 = positions[strip.first_vertex + 1u].xy;
    let d0 = first_direction(piece, a0, b0);
    var k = 0u;
    var i = 0u;
    var u = make_unit(piece, strip.first_vertex, n, 0u, a0, b0, d0, vec2<f32>(-d0.y, d0.x) * r, step);
    for (var j = 0u; j < total; j++) {
        if (i >= u.len && k + 2u < n) {
            k += 1u;
            i = 0u;
            u = make_unit(piece, strip.first_vertex, n, k, u.b, u.c, u.next_d, u.next_m, step);
        }
        let t = unit_triangle(u, i, r);
        let at = min(base + 3u * j, max(sp.capacity, 3u) - 3u);
        triangles[at] = vec4<f32>(t.a, 0.0, 1.0);
        triangles[at + 1u] = vec4<f32>(t.b, 0.0, 1.0);
        triangles[at + 2u] = vec4<f32>(t.c, 0.0, 1.0);
        i += 1u;
    }
}
