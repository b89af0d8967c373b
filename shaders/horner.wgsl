// Horner evaluation in the nested Bernstein form, one invocation per output vertex:
// for u ≤ ½, (1 − u)ᵐ Σ C(m,i) cᵢ sⁱ with s = u/(1 − u); otherwise uᵐ Σ C(m,i) cᵢ sᵐ⁻ⁱ with
// s = (1 − u)/u, so |s| ≤ 1. The derivatives use the same sum over the differences of the points.
// CPU twin: casteljau::gpu::twin::horner.
//
// The small-degree builds (src/gpu/shaders.rs, degree ≤ 3) run the same sums as straight-line
// code from control points loaded once, VERTICES_PER_INVOCATION consecutive vertices each (more
// than one only when every segment has the same vertex count, a multiple of it).

const VERTICES_PER_INVOCATION: u32 = 1u;
const SMALL_DEGREE: bool = false;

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

// nested_sum for m ≤ 3 in straight-line code: Σ C(m,i) dᵢ Bᵢᵐ(u) for the m + 1 points of d
// (the same operations as nested_sum, with (1 − u)ᵐ and uᵐ as products). The half of [0, 1]
// that u lies in picks the ratio s, the factor and the order of the points by selects, not
// branches: lanes on both halves run one sum instead of both.
fn nested_small(d: SmallPoints, m: u32, u: f32) -> vec4<f32> {
    if (m == 0u) {
        return d.p0;
    }
    let low = u <= 0.5;
    let v = 1.0 - u;
    let s = select(v, u, low) / select(u, v, low);
    let e = select(u, v, low);
    if (m == 1u) {
        return (select(d.p0, d.p1, low) * s + select(d.p1, d.p0, low)) * e;
    }
    if (m == 2u) {
        return ((select(d.p0, d.p2, low) * s + 2.0 * d.p1) * s + select(d.p2, d.p0, low)) * (e * e);
    }
    let first = select(d.p0, d.p3, low);
    let second = select(d.p1, d.p2, low);
    let third = select(d.p2, d.p1, low);
    let last = select(d.p3, d.p0, low);
    return (((first * s + 3.0 * second) * s + 3.0 * third) * s + last) * (e * e * e);
}

// The small-degree builds: VERTICES_PER_INVOCATION vertices of one segment of degree ≤ 3.
fn horner_small(first: u32) {
    let seg = segments[find_segment(first)];
    let n = seg.degree;
    let nf = f32(n);
    let cp = small_points(seg.first_point, n);
    let z = vec4<f32>(0.0);
    // First and second differences of the control points.
    let d1 = SmallPoints(cp.p1 - cp.p0, cp.p2 - cp.p1, cp.p3 - cp.p2, z);
    let d2 = SmallPoints(cp.p2 - 2.0 * cp.p1 + cp.p0, cp.p3 - 2.0 * cp.p2 + cp.p1, z, z);
    for (var k = 0u; k < VERTICES_PER_INVOCATION; k++) {
        let v = first + k;
        let u = vertex_u(v, v - seg.out_offset, seg.out_count);
        let h = nested_small(cp, n, u);
        var h1 = z;
        var h2 = z;
        if (wants_attributes()) {
            h1 = nf * nested_small(d1, n - 1u, u);
            if (n >= 2u) {
                h2 = nf * (nf - 1.0) * nested_small(d2, n - 2u, u);
            }
        }
        write_vertex(v, seg, u, h, h1, h2);
    }
}

@compute @workgroup_size(64)
fn horner(@builtin(global_invocation_id) gid: vec3<u32>) {
    let v = vertex_index(gid) * VERTICES_PER_INVOCATION;
    if (v >= params.vertex_count) {
        return;
    }
    if (SMALL_DEGREE) {
        horner_small(v);
        return;
    }
    let seg = segments[find_segment(v)];
    let u = vertex_u(v, v - seg.out_offset, seg.out_count);
    let n = seg.degree;
    let nf = f32(n);
    let h = nested_sum(seg.first_point, n, 0u, u);
    var h1 = vec4<f32>(0.0);
    var h2 = vec4<f32>(0.0);
    if (wants_attributes()) {
        h1 = nf * nested_sum(seg.first_point, n - 1u, 1u, u);
        if (n >= 2u) {
            h2 = nf * (nf - 1.0) * nested_sum(seg.first_point, n - 2u, 2u, u);
        }
    }
    write_vertex(v, seg, u, h, h1, h2);
}
