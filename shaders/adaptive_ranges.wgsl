// After the scan of the counts, in the hull builds' batches of more than four control points:
// the total vertex count (after the scanned counts) and the indirect dispatch of adaptive_eval,
// one invocation per vertex.
// (The walk wrote each piece's draw arguments.) One invocation per piece; the last one writes.
// CPU twin: casteljau::gpu::twin::adaptive_ranges.

#include "adaptive_shared.wgsl"

@compute @workgroup_size(64)
fn adaptive_ranges(@builtin(global_invocation_id) gid: vec3<u32>) {
    let p = vertex_index(gid);
    if (p + 1u != ap.piece_count) {
        return;
    }
    let total = offsets[p] + counts[p];
    // After the scanned counts, their total: adaptive_eval's bound and each piece's count
    // (offsets[p + 1] − offsets[p]) without binding the counts or the dispatch.
    offsets[p + 1u] = total;
    let groups = max(1u, (total + 63u) / 64u);
    let x = min(groups, 65535u);
    dispatch[0] = total;
    dispatch[1] = x;
    dispatch[2] = (groups + x - 1u) / x;
    dispatch[3] = 1u;
}
