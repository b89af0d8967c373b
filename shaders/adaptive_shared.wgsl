// Shared layout of the adaptive (tolerance) kernels: adaptive_walk, adaptive_ranges and
// adaptive_walk_eval. Prepended after shared.wgsl, whose group 0 holds the points and outputs
// (the `segments`, `explicit_u` and `stirling` bindings are unused here). Rust twins in
// src/gpu/layout.rs: Piece, AdaptiveParams, DrawArgs.

#include "shared.wgsl"

// Per-piece status bits.
const STATUS_OVER_CAP: u32 = 1u;
const STATUS_UNIFORM: u32 = 2u;
// Placed by the walk (adaptive_walk): parameters in tables[chord_offsets[p] + k].
const STATUS_WALK: u32 = 8u;
// The walk also wrote the vertices (the closed forms' builds): an evaluation pass that writes no
// attributes skips the piece.
const STATUS_PLACED: u32 = 16u;

// Rust twin: casteljau::gpu::Piece (48 bytes). Control points are translated by -origin and
// divided by origin.w (a power of two that brings the piece to an extent of about 1); `limit` is
// the tolerance left after the rounding margin, in those units.
struct Piece {
    first_point: u32,
    degree: u32,
    uniform_chords: u32,
    flags: u32,
    t0: f32,
    t1: f32,
    limit: f32,
    _pad: u32,
    origin: vec4<f32>,
}

// Rust twin: casteljau::gpu::AdaptiveParams (32 bytes).
struct AdaptiveParams {
    piece_count: u32,
    cap: u32,
    attributes: u32,
    _pad0: u32,
    tolerance: f32,
    _pad1: u32,
    _pad2: u32,
    _pad3: u32,
}

// Rust twin: casteljau::gpu::DrawArgs (wgpu::util::DrawIndirectArgs layout).
struct DrawArgs {
    vertex_count: u32,
    instance_count: u32,
    first_vertex: u32,
    first_instance: u32,
}

@group(1) @binding(0) var<uniform> ap: AdaptiveParams;
@group(1) @binding(1) var<storage, read> pieces: array<Piece>;
// Vertices per piece (chords + 1), then (after the scan) their exclusive prefix sums.
@group(1) @binding(2) var<storage, read_write> counts: array<u32>;
@group(1) @binding(3) var<storage, read_write> offsets: array<u32>;
// Per piece from chord_offsets[p]: the parameters of its vertices, as the walk placed them.
@group(1) @binding(4) var<storage, read_write> tables: array<f32>;
@group(1) @binding(5) var<storage, read_write> status: array<u32>;
// Per piece draw arguments: its line strip, at positions[chord_offsets[p]].
@group(1) @binding(6) var<storage, read_write> draws: array<DrawArgs>;
// [total vertices, dispatch x, dispatch y, dispatch z] for adaptive_eval.
@group(1) @binding(7) var<storage, read_write> dispatch: array<u32>;
// Per piece: its first slot in `tables` and in `positions` (exclusive prefix of
// min(uniform_chords + 1, cap), from the host). A piece's vertices start there; the slots past
// its count are left as they were.
@group(1) @binding(8) var<storage, read> chord_offsets: array<u32>;

// The output vertex of a piece from its homogeneous value h (in the piece's units): scaled and
// moved back by the piece's origin. Every pass that writes adaptive vertices writes this.
fn piece_vertex(piece: Piece, h: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(cartesian(h) * piece.origin.w + piece.origin.xyz, 1.0);
}

// Cartesian point at u (relative to the piece's origin).
fn point_at(first: u32, n: u32, u: f32) -> vec3<f32> {
    let h = jet(first, n, u).h;
    return h.xyz / h.w;
}

fn segment_distance(a: vec3<f32>, b: vec3<f32>, q: vec3<f32>) -> f32 {
    let e = b - a;
    let l2 = dot(e, e);
    let s = select(0.0, clamp(dot(q - a, e) / l2, 0.0, 1.0), l2 > 0.0);
    return length(a + e * s - q);
}

// The walk's hull form (adaptive_walk.wgsl, WALK_HULL): for the chord from a (the point at sa)
// to the point b at sb, b and the chord's bound from the control points of the curve over
// [sa, sb] (src/tolerance/walk.rs, "Any degree": the smaller of their largest distance to the
// segment and the line bound with the hull's overhang), or 3e38 when one of them has a weight
// ≤ 0 (no hull property). b is the last of those control points: one set of triangles gives both.
struct HullChord {
    b: vec3<f32>,
    bound: f32,
}

// The running terms of a hull chord's bound, squared where they are lengths: the distance to
// the segment, the line bound's largest term, the end points' distances across e (summed), how
// far a projection goes beyond an end (times |e|), the smallest weight.
struct HullTerms {
    segment2: f32,
    line2: f32,
    ends: f32,
    beyond: f32,
    w_min: f32,
    bad: bool,
}

fn hull_terms() -> HullTerms {
    return HullTerms(0.0, 0.0, 0.0, 0.0, 3.0e38, false);
}

// Control point h of the polygon over the chord from a along e (e2 = |e|², inv_e2 = 1/e2, or 0
// for an empty chord); f = n(n − 1)/(i(n − i)) for point i of the interior, 0 at the ends.
fn hull_add(t: HullTerms, h: vec4<f32>, f: f32, a: vec3<f32>, e: vec3<f32>, e2: f32, inv_e2: f32) -> HullTerms {
    let q = h.xyz / h.w - a;
    let along = dot(q, e);
    let r = q - e * (along * inv_e2);
    let r2 = dot(r, r);
    let past = max(max(along - e2, -along), 0.0);
    let g = f * h.w;
    var out = t;
    out.segment2 = max(t.segment2, r2 + past * past * inv_e2);
    out.beyond = max(t.beyond, past);
    out.ends = t.ends + select(0.0, sqrt(r2), f == 0.0);
    out.line2 = max(t.line2, g * g * r2);
    out.w_min = min(t.w_min, h.w);
    out.bad = t.bad || h.w <= 0.0;
    return out;
}

fn hull_bound(t: HullTerms, e2: f32, inv_e2: f32) -> f32 {
    let segment = sqrt(t.segment2);
    let l = t.ends + 0.25 * sqrt(t.line2) / t.w_min;
    let o = t.beyond * sqrt(inv_e2);
    let tight = sqrt(l * l + o * o);
    return select(select(segment, tight, e2 > 0.0 && tight < segment), 3.0e38, t.bad);
}

fn hull_chord(first: u32, n: u32, a: vec3<f32>, sa: f32, sb: f32) -> HullChord {
    // A 4-point build (src/gpu/shaders.rs) folds this to hull_chord_small alone: no private array.
    if (MAX_POINTS <= 4u || n <= 3u) {
        return hull_chord_small(first, n, a, sa, sb);
    }
    return hull_chord_general(first, n, a, sa, sb);
}

// Degrees 1–3 in straight-line code: the control points of the curve over [sa, sb] are the
// blossom values b(sa, …, sa, sb, …, sb) (i of the n arguments equal to sb for point i), each a
// de Casteljau evaluation with those parameters level by level.
fn hull_chord_small(first: u32, n: u32, a: vec3<f32>, sa: f32, sb: f32) -> HullChord {
    let cp = small_points(first, n);
    var q0: vec4<f32>;
    var q1: vec4<f32>;
    var q2: vec4<f32>;
    var q3: vec4<f32>;
    if (n == 1u) {
        q0 = mix(cp.p0, cp.p1, sa);
        q3 = mix(cp.p0, cp.p1, sb);
        q1 = q0;
        q2 = q3;
    } else if (n == 2u) {
        let a0 = mix(cp.p0, cp.p1, sa);
        let a1 = mix(cp.p1, cp.p2, sa);
        let b0 = mix(cp.p0, cp.p1, sb);
        let b1 = mix(cp.p1, cp.p2, sb);
        q0 = mix(a0, a1, sa);
        q1 = mix(a0, a1, sb);
        q2 = q1;
        q3 = mix(b0, b1, sb);
    } else {
        let a0 = mix(cp.p0, cp.p1, sa);
        let a1 = mix(cp.p1, cp.p2, sa);
        let a2 = mix(cp.p2, cp.p3, sa);
        let b0 = mix(cp.p0, cp.p1, sb);
        let b1 = mix(cp.p1, cp.p2, sb);
        let b2 = mix(cp.p2, cp.p3, sb);
        let aa0 = mix(a0, a1, sa);
        let aa1 = mix(a1, a2, sa);
        let bb0 = mix(b0, b1, sb);
        let bb1 = mix(b1, b2, sb);
        q0 = mix(aa0, aa1, sa);
        q1 = mix(aa0, aa1, sb);
        q2 = mix(bb0, bb1, sa);
        q3 = mix(bb0, bb1, sb);
    }
    let b = q3.xyz / q3.w;
    let e = b - a;
    let e2 = dot(e, e);
    let inv_e2 = select(0.0, 1.0 / e2, e2 > 0.0);
    // The line bound's factors of a cubic's inner points (lower degrees repeat points: every
    // point counts as an end, a looser line bound that still holds).
    let f = select(0.0, 3.0, n == 3u);
    var t = hull_add(hull_terms(), q0, 0.0, a, e, e2, inv_e2);
    t = hull_add(t, q1, f, a, e, e2, inv_e2);
    t = hull_add(t, q2, f, a, e, e2, inv_e2);
    t = hull_add(t, q3, 0.0, a, e, e2, inv_e2);
    return HullChord(b, hull_bound(t, e2, inv_e2));
}

// Points per inner-loop iteration of hull_chord_general: 4 in the build for any degree
// (src/gpu/shaders.rs), 1 otherwise. lavapipe ends every loop of an invocation once all of them
// together have run 65 535 iterations, and a walk of degree 31 makes about 50 tries of two
// triangles each; four points per iteration keep it within that (a walk cut short gives way to
// the uniform steps, still guaranteed). The build for degree ≤ 7 stays within it with one, and
// runs faster without the guards (BENCHMARKS.md, "Measured design choices").
override HULL_STRIDE: u32 = 1u;

// The in-place triangle at sa leaves w[i] = Pᵢⁿ⁻ⁱ, the polygon over [sa, 1]; the same triangle
// run from the right at τ = (sb − sa)/(1 − sa) leaves the polygon over [sa, sb], HULL_STRIDE
// points per inner iteration in the same order.
fn hull_chord_general(first: u32, n: u32, a: vec3<f32>, sa: f32, sb: f32) -> HullChord {
    var w: array<vec4<f32>, MAX_POINTS>;
    for (var i = 0u; i <= n; i++) {
        w[i] = points[first + i];
    }
    for (var j = 0u; j < n; j++) {
        let m = n - j;
        for (var i = 0u; i < m; i += HULL_STRIDE) {
            w[i] = mix(w[i], w[i + 1u], sa);
            if (HULL_STRIDE > 1u && i + 1u < m) {
                w[i + 1u] = mix(w[i + 1u], w[i + 2u], sa);
            }
            if (HULL_STRIDE > 1u && i + 2u < m) {
                w[i + 2u] = mix(w[i + 2u], w[i + 3u], sa);
            }
            if (HULL_STRIDE > 1u && i + 3u < m) {
                w[i + 3u] = mix(w[i + 3u], w[i + 4u], sa);
            }
        }
    }
    let tau = select(1.0, (sb - sa) / (1.0 - sa), sa < 1.0);
    for (var j = 1u; j <= n; j++) {
        // i = n, n − 1, …, j.
        for (var i = n; i >= j; i -= min(HULL_STRIDE, i)) {
            w[i] = mix(w[i - 1u], w[i], tau);
            if (HULL_STRIDE > 1u && i >= j + 1u) {
                w[i - 1u] = mix(w[i - 2u], w[i - 1u], tau);
            }
            if (HULL_STRIDE > 1u && i >= j + 2u) {
                w[i - 2u] = mix(w[i - 3u], w[i - 2u], tau);
            }
            if (HULL_STRIDE > 1u && i >= j + 3u) {
                w[i - 3u] = mix(w[i - 4u], w[i - 3u], tau);
            }
        }
    }
    let b = w[n].xyz / w[n].w;
    let e = b - a;
    let e2 = dot(e, e);
    let inv_e2 = select(0.0, 1.0 / e2, e2 > 0.0);
    let nn = f32(n * (n - 1u));
    var t = hull_terms();
    for (var i = 0u; i <= n; i++) {
        let f = select(nn / f32(max(i * (n - i), 1u)), 0.0, i == 0u || i == n);
        t = hull_add(t, w[i], f, a, e, e2, inv_e2);
    }
    return HullChord(b, hull_bound(t, e2, inv_e2));
}
