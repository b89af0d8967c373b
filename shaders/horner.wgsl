// Horner evaluation in the nested Bernstein form, one invocation per output vertex:
// for u ≤ ½, (1 − u)ᵐ Σ C(m,i) cᵢ sⁱ with s = u/(1 − u); otherwise uᵐ Σ C(m,i) cᵢ sᵐ⁻ⁱ with
// s = (1 − u)/u, so |s| ≤ 1. The derivatives use the same sum over the differences of the points.
// CPU twin: casteljau::gpu::twin::horner.
//
// The small-degree builds (src/gpu/shaders.rs, degree ≤ 3, and the 8-point build for degree ≤ 7)
// run the same sums as straight-line code from control points loaded once,
// VERTICES_PER_INVOCATION consecutive vertices each (more than one only when every segment has
// the same vertex count, a multiple of it).

#include "shared.wgsl"

override VERTICES_PER_INVOCATION: u32 = 1u;
override SMALL_DEGREE: bool = false;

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

// Point i ≤ 7 of eight registers, by selects (no private array).
fn eight_at(e: EightPoints, i: u32) -> vec4<f32> {
    var x = e.p0;
    x = select(x, e.p1, i == 1u);
    x = select(x, e.p2, i == 2u);
    x = select(x, e.p3, i == 3u);
    x = select(x, e.p4, i == 4u);
    x = select(x, e.p5, i == 5u);
    x = select(x, e.p6, i == 6u);
    x = select(x, e.p7, i == 7u);
    return x;
}

// The points m, m − 1, …, 0 of e (then e.p0 again): the polygon the half u ≤ ½ runs.
fn eight_reversed(e: EightPoints, m: u32) -> EightPoints {
    return EightPoints(
        eight_at(e, m),
        eight_at(e, m - 1u),
        eight_at(e, m - 2u),
        eight_at(e, m - 3u),
        eight_at(e, m - 4u),
        eight_at(e, m - 5u),
        eight_at(e, m - 6u),
        eight_at(e, m - 7u),
    );
}

// First differences Pᵢ₊₁ − Pᵢ of eight points (as `difference` forms them; zero past the last).
fn eight_first(e: EightPoints) -> EightPoints {
    return EightPoints(e.p1 - e.p0, e.p2 - e.p1, e.p3 - e.p2, e.p4 - e.p3, e.p5 - e.p4, e.p6 - e.p5, e.p7 - e.p6, vec4<f32>(0.0));
}

// Second differences Pᵢ₊₂ − 2Pᵢ₊₁ + Pᵢ (as `difference` forms them).
fn eight_second(e: EightPoints) -> EightPoints {
    let z = vec4<f32>(0.0);
    return EightPoints(
        e.p2 - 2.0 * e.p1 + e.p0,
        e.p3 - 2.0 * e.p2 + e.p1,
        e.p4 - 2.0 * e.p3 + e.p2,
        e.p5 - 2.0 * e.p4 + e.p3,
        e.p6 - 2.0 * e.p5 + e.p4,
        e.p7 - 2.0 * e.p6 + e.p5,
        z,
        z,
    );
}

// nested_sum for m ≤ 7 in straight-line code from eight registers: d the points, r the same
// reversed from m (eight_reversed). The half u > ½ sums d from its first point, the half u ≤ ½
// sums r from its first (point m of d), with the same ratio s, binomials (C(m, i) from
// C(m, i − 1), as nested_sum forms them) and factor as nested_sum, so both halves run one sum.
// The loop has a constant trip count: it unrolls, and eight_at folds to one register.
fn nested_eight(d: EightPoints, r: EightPoints, m: u32, u: f32) -> vec4<f32> {
    let low = u <= 0.5;
    let v = 1.0 - u;
    let s = select(v, u, low) / select(u, v, low);
    var acc = select(d.p0, r.p0, low);
    var binom = 1.0;
    for (var i = 1u; i < 8u; i++) {
        // Past m the binomial means nothing and the step is not taken.
        binom = binom * f32(m + 1u - i) / f32(i);
        let c = select(eight_at(d, i), eight_at(r, i), low);
        acc = select(acc, acc * s + binom * c, i <= m);
    }
    return acc * pow(select(u, v, low), f32(m));
}

// The 8-point build (degree ≤ 7, src/gpu/shaders.rs): VERTICES_PER_INVOCATION vertices of one
// segment from its points (and, for attributes, their differences) loaded once, by nested_eight.
fn horner_eight(first: u32) {
    let seg = segments[find_segment(first)];
    let n = seg.degree;
    let nf = f32(n);
    let e = eight_points(seg.first_point, n);
    let r = eight_reversed(e, n);
    var d1 = e;
    var r1 = e;
    var d2 = e;
    var r2 = e;
    if (wants_attributes()) {
        d1 = eight_first(e);
        r1 = eight_reversed(d1, n - 1u);
        d2 = eight_second(e);
        r2 = eight_reversed(d2, max(n, 2u) - 2u);
    }
    for (var k = 0u; k < VERTICES_PER_INVOCATION; k++) {
        let v = first + k;
        let u = vertex_u(v, v - seg.out_offset, seg.out_count);
        let h = nested_eight(e, r, n, u);
        var h1 = vec4<f32>(0.0);
        var h2 = vec4<f32>(0.0);
        if (wants_attributes()) {
            h1 = nf * nested_eight(d1, r1, n - 1u, u);
            if (n >= 2u) {
                h2 = nf * (nf - 1.0) * nested_eight(d2, r2, n - 2u, u);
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
    // The 8-point build; the general build keeps its loops.
    if (MAX_POINTS <= 8u) {
        horner_eight(v);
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
