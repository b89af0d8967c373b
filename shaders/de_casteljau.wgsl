// de Casteljau evaluation, one invocation per output vertex (textbook §2.3, eq. 2.4).
// CPU twin: casteljau::gpu::twin::de_casteljau.

@compute @workgroup_size(64)
fn de_casteljau(@builtin(global_invocation_id) gid: vec3<u32>) {
    let v = vertex_index(gid);
    if (v >= params.vertex_count) {
        return;
    }
    let seg = segments[find_segment(v)];
    let u = vertex_u(v, v - seg.out_offset, seg.out_count);
    let n = seg.degree;
    var w: array<vec4<f32>, MAX_POINTS>;
    for (var i = 0u; i <= n; i++) {
        w[i] = points[seg.first_point + i];
    }
    let nf = f32(n);
    var h1 = vec4<f32>(0.0);
    var h2 = vec4<f32>(0.0);
    for (var j = 0u; j <= n; j++) {
        let m = n - j;
        // The second-to-last levels give the derivatives: H″ = n(n−1)Δ²P₀ⁿ⁻², H′ = nΔP₀ⁿ⁻¹.
        if (m == 2u) {
            h2 = nf * (nf - 1.0) * (w[0] - 2.0 * w[1] + w[2]);
        }
        if (m == 1u) {
            h1 = nf * (w[1] - w[0]);
        }
        if (m == 0u) {
            break;
        }
        for (var i = 0u; i < m; i++) {
            w[i] = mix(w[i], w[i + 1u], u);
        }
    }
    write_vertex(v, seg, u, w[0], h1, h2);
}
