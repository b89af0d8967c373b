// After the scan of the counts: per-piece draw arguments (a line strip per piece), the
// arguments of one draw over all vertices, the total and the indirect dispatch of adaptive_eval.
// One invocation per piece. CPU twin: casteljau::gpu::twin::adaptive_ranges.

@compute @workgroup_size(64)
fn adaptive_ranges(@builtin(global_invocation_id) gid: vec3<u32>) {
    let p = vertex_index(gid);
    if (p >= ap.piece_count) {
        return;
    }
    draws[p] = DrawArgs(counts[p], 1u, offsets[p], 0u);
    if (p + 1u == ap.piece_count) {
        let total = offsets[p] + counts[p];
        draws[ap.piece_count] = DrawArgs(total, 1u, 0u, 0u);
        let groups = max(1u, (total + 63u) / 64u);
        let x = min(groups, 65535u);
        dispatch[0] = total;
        dispatch[1] = x;
        dispatch[2] = (groups + x - 1u) / x;
        dispatch[3] = 1u;
    }
}
