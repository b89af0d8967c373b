// Horner evaluation in the nested Bernstein form, one invocation per output vertex:
// for u ≤ ½, (1 − u)ᵐ Σ C(m,i) cᵢ sⁱ with s = u/(1 − u); otherwise uᵐ Σ C(m,i) cᵢ sᵐ⁻ⁱ with
// s = (1 − u)/u, so |s| ≤ 1. The derivatives use the same sum over the differences of the points.
// CPU twin: casteljau::gpu::twin::horner.

// The order-th forward difference of the control points at index i (order ≤ 2).
fn difference(first: u32, i: u32, order: u32) -> vec4<f32> {
    let p0 = points[first + i];
    if (order == 0u) {
        return p0;
    }
    let p1 = points[first + i + 1u];
    if (order == 1u) {
        return p1 - p0;
    }
    return points[first + i + 2u] - 2.0 * p1 + p0;
}

// Σ Bᵢᵐ(u) Δ^order Pᵢ with m = n − order, in the nested form.
fn nested_sum(first: u32, m: u32, order: u32, u: f32) -> vec4<f32> {
    let mf = f32(m);
    if (u <= 0.5) {
        let s = u / (1.0 - u);
        var acc = difference(first, m, order);
        var binom = 1.0;
        for (var k = 0u; k < m; k++) {
            let i = m - 1u - k;
            // C(m, i) = C(m, i + 1)·(i + 1)/(m − i)
            binom = binom * f32(i + 1u) / f32(m - i);
            acc = acc * s + binom * difference(first, i, order);
        }
        return acc * pow(1.0 - u, mf);
    }
    let s = (1.0 - u) / u;
    var acc = difference(first, 0u, order);
    var binom = 1.0;
    for (var i = 1u; i <= m; i++) {
        // C(m, i) = C(m, i − 1)·(m − i + 1)/i
        binom = binom * f32(m - i + 1u) / f32(i);
        acc = acc * s + binom * difference(first, i, order);
    }
    return acc * pow(u, mf);
}

@compute @workgroup_size(64)
fn horner(@builtin(global_invocation_id) gid: vec3<u32>) {
    let v = vertex_index(gid);
    if (v >= params.vertex_count) {
        return;
    }
    let seg = segments[find_segment(v)];
    let u = vertex_u(v, v - seg.out_offset, seg.out_count);
    let n = seg.degree;
    let nf = f32(n);
    let h = nested_sum(seg.first_point, n, 0u, u);
    var h1 = vec4<f32>(0.0);
    var h2 = vec4<f32>(0.0);
    if (params.attributes != 0u) {
        h1 = nf * nested_sum(seg.first_point, n - 1u, 1u, u);
        if (n >= 2u) {
            h2 = nf * (nf - 1.0) * nested_sum(seg.first_point, n - 2u, 2u, u);
        }
    }
    write_vertex(v, seg, u, h, h1, h2);
}
