// After each verification round, one invocation per piece: a piece whose largest chord bound is
// within tol′ is done; otherwise its count grows by 60 % of the way to N·√(bound/tol′) (deviation
// falls like 1/N²; the damping avoids overshooting where the density estimate is off), at least
// by one. Reaching uniform_chords, or the final call (ap.finalize) while still
// searching, switches it to the guaranteed uniform steps. The final call also applies the vertex
// cap. CPU twin: casteljau::gpu::twin::adaptive_update.

@compute @workgroup_size(64)
fn adaptive_update(@builtin(global_invocation_id) gid: vec3<u32>) {
    let p = vertex_index(gid);
    if (p >= ap.piece_count) {
        return;
    }
    let piece = pieces[p];
    let chords = counts[p] - 1u;
    let searching = (status[p] & STATUS_SEARCHING) != 0u;
    let ratio = bitcast<f32>(atomicLoad(&bounds[p])) / piece.limit;
    atomicStore(&bounds[p], 0u);
    let found = searching && ratio <= 1.0;
    let grown = max(chords + 1u, u32(clamp(ceil(f32(chords) * (1.0 + 0.6 * (sqrt(min(ratio, 1.0e6)) - 1.0))), 0.0, 2.0e9)));
    let give_up = searching && !found && (grown >= piece.uniform_chords || ap.finalize != 0u);
    let keep_searching = searching && !found && !give_up;
    var next = select(chords, grown, keep_searching);
    next = select(next, piece.uniform_chords, give_up);
    var st = select(status[p], 0u, found);
    st = select(st, STATUS_UNIFORM, give_up);
    let over = ap.finalize != 0u && next + 1u > ap.cap;
    status[p] = st | select(0u, STATUS_OVER_CAP, over);
    counts[p] = select(next, ap.cap - 1u, over) + 1u;
}
