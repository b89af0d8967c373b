// Count pass of adaptive tessellation, one invocation per piece: builds the density table
// C(u) = ∫ √(|x′ × x″| / |x′|) du (so that chords ∝ ∫ √(κ / 8·tol) ds) and the first chord count
// ⌈C(1)/√(8·tol′)⌉. Rounds of adaptive_verify (every chord's hull bound) and adaptive_update
// (accept, or grow towards N·√(bound/tol′)) follow; pieces still searching after the last round,
// or whose count reaches uniform_chords, use uniform steps with that many chords, which the
// Wang-type bound guarantees (README, "Adaptive tessellation").
// CPU twin: casteljau::gpu::twin::adaptive_count.

@compute @workgroup_size(64)
fn adaptive_count(@builtin(global_invocation_id) gid: vec3<u32>) {
    let p = vertex_index(gid);
    if (p >= ap.piece_count) {
        return;
    }
    let piece = pieces[p];
    let n = piece.degree;
    let first = piece.first_point;
    let limit = piece.limit;
    // Density table (trapezoid rule), plus 2 % uniform density so it increases strictly.
    let base = p * TABLE_STRIDE;
    var g_prev = 0.0;
    var total = 0.0;
    tables[base] = 0.0;
    for (var j = 0u; j <= TABLE_K; j++) {
        let jt = jet(first, n, f32(j) / f32(TABLE_K));
        let x = jt.h.xyz / jt.h.w;
        let d1 = (jt.h1.xyz - x * jt.h1.w) / jt.h.w;
        let d2 = (jt.h2.xyz - 2.0 * d1 * jt.h1.w - x * jt.h2.w) / jt.h.w;
        let speed = length(d1);
        let g = select(0.0, sqrt(length(cross(d1, d2)) / speed), speed > 0.0);
        total += select(0.0, 0.5 * (g_prev + g) / f32(TABLE_K), j > 0u);
        tables[base + j] = total;
        g_prev = g;
    }
    let uniform_part = 0.02 * total + 1e-30;
    let norm = total + uniform_part;
    for (var j = 0u; j <= TABLE_K; j++) {
        tables[base + j] = (tables[base + j] + uniform_part * f32(j) / f32(TABLE_K)) / norm;
    }
    tables[base + TABLE_K] = 1.0;
    // Keep the float → integer conversion in range (out-of-range conversions are undefined).
    let first_guess = max(1u, u32(clamp(ceil(total / sqrt(8.0 * limit)), 0.0, 2.0e9)));
    let uniform = first_guess >= piece.uniform_chords;
    status[p] = select(STATUS_SEARCHING, STATUS_UNIFORM, uniform);
    counts[p] = select(first_guess, piece.uniform_chords, uniform) + 1u;
    atomicStore(&bounds[p], 0u);
}
