// Forward differencing. One invocation per anchor: vertex k of a segment is an anchor when
// k % chunk == 0, chunk being the segment's own (chosen from the error bound on the CPU) or else
// params.chunk (≥ the step count gives the classic single anchor). At an
// anchor u₀ the differences Δᵏ (step h = 1/steps) come from the Taylor coefficients of
// g(v) = f(u₀ + v h), aₘ = C(n,m)·σᵐ·ΔᵐE₀, where E is the control polygon of f over [u₀, 1]
// (σ = h/(1 − u₀)) or, for u₀ ≥ ½, the reversed polygon over [0, u₀] (σ = −h/u₀), both from one
// de Casteljau triangle at u₀; then Δᵏg(0) = Σₘ aₘ·k!·S(m,k). Only Δ⁰ … Δ^w matter for a walk of
// w steps. Each step adds Δᵏ⁺¹ into Δᵏ. With fewer steps than the degree each vertex is
// evaluated directly. Positions (and t) only. The walk runs on the curve moved by its first
// control point c (Hᵢ − wᵢ·(c, 0), `translated`), and c is added back to every vertex: the
// walk's error then grows with the curve's extent, not with its distance from the origin
// (src/cpu/eval.rs, `forward_factor`). Anchors sit at k/steps rounded once, as de Casteljau's
// vertices do, not at k·h: h = 1/steps is rounded, and k·h strays from k/steps by up to k
// roundings of h, which a rational segment whose end weight is small turns into a large error
// (its speed near u = 1 is hundreds of times its extent). A segment's last vertex is its last
// control point, whatever the walk reaches.
// CPU twin: casteljau::gpu::twin::forward_differencing.
//
// The small-degree builds (src/gpu/shaders.rs, degree ≤ 3, and in blocks degree ≤ 7) do the
// same in straight-line code from control points loaded once, VERTICES_PER_INVOCATION
// consecutive vertices per invocation (more than one only when every segment has the same vertex
// count, a multiple of it): an anchor at every ANCHOR_EVERY-th vertex (at most every segment's
// chunk), steps in between.

#include "shared.wgsl"

override VERTICES_PER_INVOCATION: u32 = 1u;
override SMALL_DEGREE: bool = false;
// Anchor spacing of the small-degree builds (src/gpu/shaders.rs).
override ANCHOR_EVERY: u32 = 1u;
// Row length of the `stirling` table in every build (Rust: layout::MAX_POINTS), whatever
// MAX_POINTS this build holds.
const STIRLING_STRIDE: u32 = 32u;

// The parameter of vertex k of a segment of `steps` steps: k/steps rounded once (1 at the end).
fn grid_u(k: u32, steps: u32) -> f32 {
    return select(f32(k) / f32(steps), 1.0, k >= steps);
}

// Forward differences Δ⁰ … Δ³ at u0 with step h for degree n ≤ 3, as the general build computes
// them: the de Casteljau triangle at u0 gives the polygon E over [u0, 1] (or the reversed one over
// [0, u0] for u0 ≥ ½), aₘ = C(n,m) σᵐ ΔᵐE₀, and Δᵏ = Σₘ aₘ k! S(m,k).
fn small_differences(cp: SmallPoints, n: u32, u0: f32, h: f32) -> SmallPoints {
    let right = u0 < 0.5;
    var e = SmallPoints(cp.p0, cp.p1, cp.p2, cp.p3);
    if (n == 1u) {
        let c = mix(cp.p0, cp.p1, u0);
        e = SmallPoints(c, select(cp.p0, cp.p1, right), c, c);
    } else if (n == 2u) {
        let l1 = mix(cp.p0, cp.p1, u0);
        let r1 = mix(cp.p1, cp.p2, u0);
        let c = mix(l1, r1, u0);
        e = SmallPoints(c, select(l1, r1, right), select(cp.p0, cp.p2, right), c);
    } else {
        let l1 = mix(cp.p0, cp.p1, u0);
        let m1 = mix(cp.p1, cp.p2, u0);
        let r1 = mix(cp.p2, cp.p3, u0);
        let l2 = mix(l1, m1, u0);
        let r2 = mix(m1, r1, u0);
        let c = mix(l2, r2, u0);
        e = SmallPoints(c, select(l2, r2, right), select(l1, r1, right), select(cp.p0, cp.p3, right));
    }
    let sigma = select(-h / u0, h / (1.0 - u0), right);
    let nf = f32(n);
    // Successive differences of E, in the general build's order.
    let f0 = e.p1 - e.p0;
    let f1 = e.p2 - e.p1;
    let f2 = e.p3 - e.p2;
    let g0 = f1 - f0;
    let g1 = f2 - f1;
    let k0 = g1 - g0;
    let z = vec4<f32>(0.0);
    let a1 = nf * sigma * f0;
    var a2 = z;
    var a3 = z;
    if (n >= 2u) {
        a2 = (nf * (nf - 1.0) * 0.5) * (sigma * sigma) * g0;
    }
    if (n >= 3u) {
        a3 = (sigma * sigma * sigma) * k0;
    }
    return SmallPoints(e.p0, a1 + a2 + a3, 2.0 * a2 + 6.0 * a3, 6.0 * a3);
}

// The small-degree builds: VERTICES_PER_INVOCATION vertices of one segment of degree ≤ 3, an
// anchor at every ANCHOR_EVERY-th vertex (a divisor of VERTICES_PER_INVOCATION, at most the
// segment's chunk: src/gpu/uniform.rs picks the build). Both loops have constant trip counts, so
// they unroll to straight-line code, and every lane anchors at the same steps. A block build's
// segments have at least 4 vertices, so never fewer steps than the degree.
fn forward_small(first: u32) {
    let seg = segments[find_segment(first)];
    let n = seg.degree;
    let steps = max(seg.out_count, 2u) - 1u;
    let h = 1.0 / f32(steps);
    let raw = small_points(seg.first_point, n);
    let c = cartesian(raw.p0);
    let cp = SmallPoints(translated(raw.p0, c), translated(raw.p1, c), translated(raw.p2, c), translated(raw.p3, c));
    let k0 = first - seg.out_offset;
    for (var a = 0u; a < VERTICES_PER_INVOCATION / ANCHOR_EVERY; a++) {
        let j0 = a * ANCHOR_EVERY;
        var d = small_differences(cp, n, grid_u(k0 + j0, steps), h);
        for (var i = 0u; i < ANCHOR_EVERY; i++) {
            let j = j0 + i;
            // cp.p3 is the last control point (small_points repeats it past the degree).
            let x = select(d.p0, cp.p3, k0 + j >= steps);
            write_position(first + j, seg, grid_u(k0 + j, steps), x, c);
            d = SmallPoints(d.p0 + d.p1, d.p1 + d.p2, d.p2 + d.p3, d.p3);
        }
    }
}

// One forward difference of eight points in place: Eᵢ ← Eᵢ₊₁ − Eᵢ (the last kept).
fn eight_step(e: EightPoints) -> EightPoints {
    return EightPoints(e.p1 - e.p0, e.p2 - e.p1, e.p3 - e.p2, e.p4 - e.p3, e.p5 - e.p4, e.p6 - e.p5, e.p7 - e.p6, e.p7);
}

// Forward differences Δ⁰ … Δ⁷ at u0 with step h of a degree-n ≤ 7 segment (zero above n), as
// the general build computes them but in straight-line code over eight registers (no private
// arrays): the de Casteljau levels at u0 (`eight_level`), the polygon E over [u0, 1] captured
// point by point (Eᵢ = Pᵢ at level n − i) or, for u0 ≥ ½, the reversed polygon over [0, u0]
// (Eᵢ = P₀ at level n − i); aₘ = C(n,m) σᵐ ΔᵐE₀ for m ≤ n; Δᵏ = Σₘ aₘ k! S(m,k) in the general
// build's order (the terms above n are zeros, which add nothing).
fn eight_differences(cp: EightPoints, n: u32, u0: f32, h: f32) -> EightPoints {
    let right = u0 < 0.5;
    var l = cp;
    var r = cp;
    var f = cp;
    for (var j = 0u; j <= 7u; j++) {
        r.p0 = select(r.p0, l.p0, j + 0u == n);
        f.p0 = select(f.p0, l.p0, j + 0u == n);
        r.p1 = select(r.p1, l.p1, j + 1u == n);
        f.p1 = select(f.p1, l.p0, j + 1u == n);
        r.p2 = select(r.p2, l.p2, j + 2u == n);
        f.p2 = select(f.p2, l.p0, j + 2u == n);
        r.p3 = select(r.p3, l.p3, j + 3u == n);
        f.p3 = select(f.p3, l.p0, j + 3u == n);
        r.p4 = select(r.p4, l.p4, j + 4u == n);
        f.p4 = select(f.p4, l.p0, j + 4u == n);
        r.p5 = select(r.p5, l.p5, j + 5u == n);
        f.p5 = select(f.p5, l.p0, j + 5u == n);
        r.p6 = select(r.p6, l.p6, j + 6u == n);
        f.p6 = select(f.p6, l.p0, j + 6u == n);
        r.p7 = select(r.p7, l.p7, j + 7u == n);
        f.p7 = select(f.p7, l.p0, j + 7u == n);
        l = eight_level(l, u0);
    }
    // E: the right polygon, or the reversed left one.
    var e = EightPoints(select(f.p0, r.p0, right), select(f.p1, r.p1, right), select(f.p2, r.p2, right), select(f.p3, r.p3, right), select(f.p4, r.p4, right), select(f.p5, r.p5, right), select(f.p6, r.p6, right), select(f.p7, r.p7, right));
    var sigma = h / (1.0 - u0);
    if (!right) {
        sigma = -h / u0;
    }
    let z = vec4<f32>(0.0);
    // Taylor coefficients aₘ (zero above the degree), E differenced in place after each.
    var binom = 1.0;
    var sigma_m = 1.0;
    let a0 = select(z, known_scale(binom * sigma_m, e.p0), 0u <= n);
    e = eight_step(e);
    binom = binom * (f32(n) - 0.0) / 1.0;
    sigma_m = sigma_m * sigma;
    let a1 = select(z, known_scale(binom * sigma_m, e.p0), 1u <= n);
    e = eight_step(e);
    binom = binom * (f32(n) - 1.0) / 2.0;
    sigma_m = sigma_m * sigma;
    let a2 = select(z, known_scale(binom * sigma_m, e.p0), 2u <= n);
    e = eight_step(e);
    binom = binom * (f32(n) - 2.0) / 3.0;
    sigma_m = sigma_m * sigma;
    let a3 = select(z, known_scale(binom * sigma_m, e.p0), 3u <= n);
    e = eight_step(e);
    binom = binom * (f32(n) - 3.0) / 4.0;
    sigma_m = sigma_m * sigma;
    let a4 = select(z, known_scale(binom * sigma_m, e.p0), 4u <= n);
    e = eight_step(e);
    binom = binom * (f32(n) - 4.0) / 5.0;
    sigma_m = sigma_m * sigma;
    let a5 = select(z, known_scale(binom * sigma_m, e.p0), 5u <= n);
    e = eight_step(e);
    binom = binom * (f32(n) - 5.0) / 6.0;
    sigma_m = sigma_m * sigma;
    let a6 = select(z, known_scale(binom * sigma_m, e.p0), 6u <= n);
    e = eight_step(e);
    binom = binom * (f32(n) - 6.0) / 7.0;
    sigma_m = sigma_m * sigma;
    let a7 = select(z, known_scale(binom * sigma_m, e.p0), 7u <= n);
    // Δᵏ = Σₘ aₘ k! S(m,k), m from k up (the values of the `stirling` table, as constants; its
    // zeros left out: they add nothing).
    let d0 = a0 * 1.0;
    let d1 = a1 * 1.0 + a2 * 1.0 + a3 * 1.0 + a4 * 1.0 + a5 * 1.0 + a6 * 1.0 + a7 * 1.0;
    let d2 = a2 * 2.0 + a3 * 6.0 + a4 * 14.0 + a5 * 30.0 + a6 * 62.0 + a7 * 126.0;
    let d3 = a3 * 6.0 + a4 * 36.0 + a5 * 150.0 + a6 * 540.0 + a7 * 1806.0;
    let d4 = a4 * 24.0 + a5 * 240.0 + a6 * 1560.0 + a7 * 8400.0;
    let d5 = a5 * 120.0 + a6 * 1800.0 + a7 * 16800.0;
    let d6 = a6 * 720.0 + a7 * 15120.0;
    let d7 = a7 * 5040.0;
    return EightPoints(d0, d1, d2, d3, d4, d5, d6, d7);
}

// The block builds for degree ≤ 7 (MAX_POINTS 8): VERTICES_PER_INVOCATION vertices of one
// segment, an anchor at every ANCHOR_EVERY-th vertex (at most the segment's chunk), the walk of
// Δ⁰ … Δ⁷ in registers in between. src/gpu/uniform.rs picks them only for segments with at
// least as many steps as their degree, so no vertex is evaluated directly.
fn forward_eight(first: u32) {
    let seg = segments[find_segment(first)];
    let n = seg.degree;
    let steps = max(seg.out_count, 2u) - 1u;
    let h = 1.0 / f32(steps);
    let raw = eight_points(seg.first_point, n);
    let c = cartesian(raw.p0);
    let cp = EightPoints(translated(raw.p0, c), translated(raw.p1, c), translated(raw.p2, c), translated(raw.p3, c), translated(raw.p4, c), translated(raw.p5, c), translated(raw.p6, c), translated(raw.p7, c));
    // eight_points repeats the last control point past the degree.
    let last = cp.p7;
    let k0 = first - seg.out_offset;
    for (var a = 0u; a < VERTICES_PER_INVOCATION / ANCHOR_EVERY; a++) {
        let j0 = a * ANCHOR_EVERY;
        var d = eight_differences(cp, n, grid_u(k0 + j0, steps), h);
        for (var i = 0u; i < ANCHOR_EVERY; i++) {
            let j = j0 + i;
            let x = select(d.p0, last, k0 + j >= steps);
            write_position(first + j, seg, grid_u(k0 + j, steps), x, c);
            d = EightPoints(d.p0 + d.p1, d.p1 + d.p2, d.p2 + d.p3, d.p3 + d.p4, d.p4 + d.p5, d.p5 + d.p6, d.p6 + d.p7, d.p7);
        }
    }
}

// The point at u of the curve moved by −c, by de Casteljau.
fn direct(first: u32, n: u32, u: f32, c: vec3<f32>) -> vec4<f32> {
    var w: array<vec4<f32>, MAX_POINTS>;
    for (var i = 0u; i <= n; i++) {
        w[i] = translated(points[first + i], c);
    }
    for (var j = 1u; j <= n; j++) {
        for (var i = 0u; i <= n - j; i++) {
            w[i] = mix(w[i], w[i + 1u], u);
        }
    }
    return w[0];
}

// Homogeneous point p moved by −c: (p.xyz − p.w·c, p.w).
fn translated(p: vec4<f32>, c: vec3<f32>) -> vec4<f32> {
    let k = known_point(p);
    return vec4<f32>(k.xyz - k.w * c, k.w);
}

// Write vertex v: the Cartesian point of h (the curve moved by −c), moved back by c; with
// w = 1 for a segment whose weights are all 1 (its walked w errs).
fn write_position(v: u32, seg: Segment, u: f32, h: vec4<f32>, c: vec3<f32>) {
    let x = select(cartesian(h), known_point(h).xyz, (seg.flags & FLAG_UNIT_WEIGHTS) != 0u);
    store_position(v, vec4<f32>(x + c, 1.0));
    if (ATTRIBUTES && (params.attributes & ATTR_T) != 0u) {
        attributes[v] = Attributes(vec4<f32>(0.0, 0.0, 0.0, mix(seg.t0, seg.t1, u)), vec4<f32>(0.0));
    }
}

@compute @workgroup_size(64)
fn forward_differencing(@builtin(global_invocation_id) gid: vec3<u32>) {
    let v = vertex_index(gid) * VERTICES_PER_INVOCATION;
    if (v >= params.vertex_count) {
        return;
    }
    // In functions of their own, so that the general build's private arrays are not set up for
    // the small one.
    if (SMALL_DEGREE) {
        forward_small(v);
    } else if (MAX_POINTS == 8u && VERTICES_PER_INVOCATION > 1u) {
        forward_eight(v);
    } else {
        forward_general(v);
    }
}

// The general build: vertex v, an anchor when its index is a multiple of the chunk.
fn forward_general(v: u32) {
    let seg = segments[find_segment(v)];
    let k = v - seg.out_offset;
    let n = seg.degree;
    let steps = max(seg.out_count, 2u) - 1u;
    let h = 1.0 / f32(steps);
    let c = cartesian(points[seg.first_point]);
    if (steps < n) {
        let u = grid_u(k, steps);
        write_position(v, seg, u, direct(seg.first_point, n, u, c), c);
        return;
    }
    let chunk = select(params.chunk, seg.chunk, seg.chunk != 0u);
    if (k % chunk != 0u) {
        return;
    }
    let walk = min(chunk - 1u, steps - k);
    let u0 = grid_u(k, steps);
    // de Casteljau triangle at u0: right polygon E (over [u0, 1]) or reversed left polygon.
    var w: array<vec4<f32>, MAX_POINTS>;
    var e: array<vec4<f32>, MAX_POINTS>;
    for (var i = 0u; i <= n; i++) {
        w[i] = translated(points[seg.first_point + i], c);
    }
    let use_right = u0 < 0.5;
    for (var j = 0u; j <= n; j++) {
        // After j levels: w[0] = P₀ʲ (left polygon point j), w[n − j] = Pₙ₋ⱼʲ (right point n − j).
        if (use_right) {
            e[n - j] = w[n - j];
        } else {
            e[j] = w[0];
        }
        for (var i = 0u; i < n - j; i++) {
            w[i] = mix(w[i], w[i + 1u], u0);
        }
    }
    if (!use_right) {
        // Reverse the left polygon so that e[0] is the point at u0.
        for (var i = 0u; i < (n + 1u) / 2u; i++) {
            let tmp = e[i];
            e[i] = e[n - i];
            e[n - i] = tmp;
        }
    }
    var sigma = h / (1.0 - u0);
    if (!use_right) {
        sigma = -h / u0;
    }
    // Taylor coefficients aₘ = C(n,m) σᵐ ΔᵐE₀, stored back into w.
    var binom = 1.0;
    var sigma_m = 1.0;
    for (var m = 0u; m <= n; m++) {
        w[m] = binom * sigma_m * e[0];
        for (var i = 0u; i < n - m; i++) {
            e[i] = e[i + 1u] - e[i];
        }
        binom = binom * f32(n - m) / f32(m + 1u);
        sigma_m = sigma_m * sigma;
    }
    // Differences Δᵏ = Σₘ aₘ k! S(m,k), k ≤ min(n, walk).
    let kmax = min(n, walk);
    var d: array<vec4<f32>, MAX_POINTS>;
    for (var q = 0u; q <= kmax; q++) {
        var acc = vec4<f32>(0.0);
        for (var m = q; m <= n; m++) {
            acc += w[m] * stirling[m * STIRLING_STRIDE + q];
        }
        d[q] = acc;
    }
    let last = translated(points[seg.first_point + n], c);
    for (var s = 0u; s <= walk; s++) {
        write_position(v + s, seg, grid_u(k + s, steps), select(d[0], last, k + s >= steps), c);
        for (var q = 0u; q < kmax; q++) {
            d[q] += d[q + 1u];
        }
    }
}
