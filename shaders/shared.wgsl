// Shared layout of every casteljau kernel, included by each kernel file (src/gpu/shaders.rs);
// src/layout_tests.rs checks these structs and constants against their Rust twins.
// MAX_POINTS, the control points of the private arrays, is the one constant each build writes
// (4, 8 or 32: array sizes must be constant expressions); the switches below are `override`
// constants that the engines set per pipeline.

// Whether this build writes vertex attributes (the position-only builds set it false). Software rasterizers run both sides of a branch on a uniform value, so a build that
// never writes attributes must not compute them behind one.
override ATTRIBUTES: bool = true;
// Whether this build reads explicit parameters (`explicit_u`); false in the uniform engine's
// builds for evenly spaced vertices, for the same reason.
override EXPLICIT_U: bool = true;
// Whether every control point of the dispatch has weight 1 (POLYNOMIAL) or z = 0 (PLANE), set
// true by the uniform engine's builds for such batches and by the adaptive engine's plane builds
// (src/gpu/shaders.rs, src/gpu/adaptive.rs): the weight and z of every value are then known, so
// their arithmetic, their loads and the homogeneous division are compiled out (`known_point`,
// `known_derivative`).
override POLYNOMIAL: bool = false;
override PLANE: bool = false;

const ATTR_T: u32 = 1u;
const ATTR_TANGENT: u32 = 2u;
const ATTR_NORMAL: u32 = 4u;
const ATTR_CURVATURE: u32 = 8u;

const FLAG_3D: u32 = 1u;
// Every weight of the segment is 1: forward differencing takes w = 1, not the walked w.
const FLAG_UNIT_WEIGHTS: u32 = 2u;
const FLAG_EXPLICIT_U: u32 = 1u;

// Rust twin: casteljau::gpu::SegmentRecord (32 bytes).
struct Segment {
    first_point: u32,
    degree: u32,
    out_offset: u32,
    out_count: u32,
    t0: f32,
    t1: f32,
    flags: u32,
    // Chunked forward differencing: this segment's re-anchoring distance (0: params.chunk).
    chunk: u32,
}

// Rust twin: casteljau::gpu::Params (32 bytes).
struct Params {
    segment_count: u32,
    vertex_count: u32,
    attributes: u32,
    chunk: u32,
    row_stride: u32,
    flags: u32,
    equal_count: u32,
    _pad1: u32,
}

// Rust twin: casteljau::gpu::VertexAttributes (32 bytes): tangent dP/dt in xyz and t in w;
// unit normal in xyz and curvature in w (signed in 2D, unsigned in 3D).
struct Attributes {
    tangent_t: vec4<f32>,
    normal_curvature: vec4<f32>,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> segments: array<Segment>;
// Homogeneous control points (x·w, y·w, z·w, w).
@group(0) @binding(2) var<storage, read> points: array<vec4<f32>>;
#include "positions.wgsl"
@group(0) @binding(4) var<storage, read_write> attributes: array<Attributes>;
// Per-vertex unit parameters, read when params.flags has FLAG_EXPLICIT_U.
@group(0) @binding(5) var<storage, read> explicit_u: array<f32>;
// k!·S(m, k) (Stirling numbers of the second kind), row m, column k: forward differencing.
@group(0) @binding(6) var<storage, read> stirling: array<f32>;

// Whether this dispatch writes attributes: never in a position-only build.
fn wants_attributes() -> bool {
    return ATTRIBUTES && params.attributes != 0u;
}

fn vertex_index(gid: vec3<u32>) -> u32 {
    return gid.x + gid.y * params.row_stride;
}

// The segment whose output range holds vertex v: a division when every segment has the same
// count, else a binary search on out_offset.
fn find_segment(v: u32) -> u32 {
    if (params.equal_count != 0u) {
        return min(v / params.equal_count, params.segment_count - 1u);
    }
    var lo = 0u;
    var hi = params.segment_count;
    while (hi - lo > 1u) {
        let mid = (lo + hi) / 2u;
        if (segments[mid].out_offset <= v) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

// Unit parameter of vertex k of a segment: k/(count − 1), or the explicit value.
fn vertex_u(v: u32, k: u32, count: u32) -> f32 {
    if (EXPLICIT_U && (params.flags & FLAG_EXPLICIT_U) != 0u) {
        return explicit_u[v];
    }
    if (k + 1u >= count) {
        return 1.0;
    }
    return f32(k) / f32(count - 1u);
}

// Homogeneous point and its first two u-derivatives at u, by de Casteljau (textbook §2.3,
// eq. 2.4): H″ = n(n−1)Δ²P₀ⁿ⁻² and H′ = nΔP₀ⁿ⁻¹ come from the second-to-last levels.
struct Jet {
    h: vec4<f32>,
    h1: vec4<f32>,
    h2: vec4<f32>,
}

// Degrees 1–3 in straight-line code: the same operations as the general loop, without its
// private array (which software rasterizers keep in memory and zero-fill on every call).
fn jet_small(first: u32, n: u32, u: f32) -> Jet {
    return jet_of(small_points(first, n), n, u);
}

// The control points of a segment of degree ≤ 3 (unused ones repeat the last).
struct SmallPoints {
    p0: vec4<f32>,
    p1: vec4<f32>,
    p2: vec4<f32>,
    p3: vec4<f32>,
}

fn small_points(first: u32, n: u32) -> SmallPoints {
    let p0 = points[first];
    let p1 = points[first + 1u];
    let p2 = points[first + min(2u, n)];
    let p3 = points[first + min(3u, n)];
    return SmallPoints(p0, p1, p2, p3);
}

fn jet_of(cp: SmallPoints, n: u32, u: f32) -> Jet {
    let nf = f32(n);
    let p0 = cp.p0;
    let p1 = cp.p1;
    if (n == 1u) {
        return Jet(mix(p0, p1, u), nf * (p1 - p0), vec4<f32>(0.0));
    }
    let p2 = cp.p2;
    if (n == 2u) {
        let a = mix(p0, p1, u);
        let b = mix(p1, p2, u);
        return Jet(mix(a, b, u), nf * (b - a), nf * (nf - 1.0) * (p0 - 2.0 * p1 + p2));
    }
    let p3 = cp.p3;
    let a = mix(p0, p1, u);
    let b = mix(p1, p2, u);
    let c = mix(p2, p3, u);
    let d = mix(a, b, u);
    let e = mix(b, c, u);
    return Jet(mix(d, e, u), nf * (e - d), nf * (nf - 1.0) * (a - 2.0 * b + c));
}

fn jet(first: u32, n: u32, u: f32) -> Jet {
    // A 4-point build (src/gpu/shaders.rs) folds this to jet_small alone, an 8-point build to
    // jet_eight alone: no private array.
    if (MAX_POINTS <= 4u) {
        return jet_small(first, n, u);
    }
    if (MAX_POINTS <= 8u) {
        return jet_eight(first, n, u);
    }
    if (n <= 3u) {
        return jet_small(first, n, u);
    }
    return jet_general(first, n, u);
}

// The general loop's value and derivatives at the level boundary before level j (see
// jet_general): taken where the degree n calls for them, kept otherwise.
fn jet_capture(jt: Jet, j: u32, n: u32, p0: vec4<f32>, p1: vec4<f32>, p2: vec4<f32>) -> Jet {
    let nf = f32(n);
    return Jet(
        select(jt.h, p0, n == j),
        select(jt.h1, nf * (p1 - p0), n == j + 1u),
        select(jt.h2, nf * (nf - 1.0) * (p0 - 2.0 * p1 + p2), n == j + 2u),
    );
}

// Degrees ≤ 7 in straight-line code (the 8-point builds): the general loop's operations in its
// order, every level over all eight points (those past n repeat the last), and the value and
// derivatives taken at the levels the degree calls for. A level's combinations past the degree
// only change points that no later combination of the degree's own reads, so the result is the
// general loop's, without its private array (which software rasterizers keep in memory and
// zero-fill on every call; BENCHMARKS.md, "Measured design choices").
fn jet_eight(first: u32, n: u32, u: f32) -> Jet {
    return jet_eight_of(eight_points(first, n), n, u);
}

// The control points of a segment of degree ≤ 7 (those past its degree repeat the last).
fn eight_points(first: u32, n: u32) -> EightPoints {
    // What the build knows (`known_point`) set at the load, so that its lanes of every level
    // are constants: a POLYNOMIAL PLANE build combines x and y only.
    return EightPoints(
        known_point(points[first]),
        known_point(points[first + min(1u, n)]),
        known_point(points[first + min(2u, n)]),
        known_point(points[first + min(3u, n)]),
        known_point(points[first + min(4u, n)]),
        known_point(points[first + min(5u, n)]),
        known_point(points[first + min(6u, n)]),
        known_point(points[first + min(7u, n)]),
    );
}

fn jet_eight_of(points8: EightPoints, n: u32, u: f32) -> Jet {
    var e = points8;
    let z = vec4<f32>(0.0);
    var jt = Jet(z, z, z);
    // A constant trip count: unrolled, and the combinations no later level reads are dropped
    // (the triangle's 28 remain), as fast as the same levels written out.
    for (var j = 0u; j <= 7u; j++) {
        jt = jet_capture(jt, j, n, e.p0, e.p1, e.p2);
        e = eight_level(e, u);
    }
    return jt;
}

// Eight control points (of a degree ≤ 7 segment, the last repeated past its degree).
struct EightPoints {
    p0: vec4<f32>,
    p1: vec4<f32>,
    p2: vec4<f32>,
    p3: vec4<f32>,
    p4: vec4<f32>,
    p5: vec4<f32>,
    p6: vec4<f32>,
    p7: vec4<f32>,
}

// One de Casteljau level over all eight points (the last kept).
fn eight_level(e: EightPoints, u: f32) -> EightPoints {
    return EightPoints(
        known_mix(e.p0, e.p1, u),
        known_mix(e.p1, e.p2, u),
        known_mix(e.p2, e.p3, u),
        known_mix(e.p3, e.p4, u),
        known_mix(e.p4, e.p5, u),
        known_mix(e.p5, e.p6, u),
        known_mix(e.p6, e.p7, u),
        e.p7,
    );
}

// mix(a, b, u) of two points with what the build knows set (`known_point`): in a POLYNOMIAL PLANE
// build only x and y are combined (z = 0 and w = 1 in both, and so in the result; the compiler
// cannot drop u·(0 − 0) by itself).
fn known_mix(a: vec4<f32>, b: vec4<f32>, u: f32) -> vec4<f32> {
    if (PLANE && POLYNOMIAL) {
        return vec4<f32>(mix(a.xy, b.xy, u), 0.0, 1.0);
    }
    return mix(a, b, u);
}

// s·v for v with constant z and w (a point or a difference of points in a POLYNOMIAL PLANE
// build: x and y scaled, z and w kept, as s·0 = 0 and the only w = 1 is scaled by s = 1).
fn known_scale(s: f32, v: vec4<f32>) -> vec4<f32> {
    if (PLANE && POLYNOMIAL) {
        return vec4<f32>(s * v.xy, v.z, v.w);
    }
    return s * v;
}

fn jet_general(first: u32, n: u32, u: f32) -> Jet {
    var w: array<vec4<f32>, MAX_POINTS>;
    for (var i = 0u; i <= n; i++) {
        w[i] = points[first + i];
    }
    let nf = f32(n);
    var h1 = vec4<f32>(0.0);
    var h2 = vec4<f32>(0.0);
    for (var j = 0u; j <= n; j++) {
        let m = n - j;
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
    return Jet(w[0], h1, h2);
}

// A homogeneous value with what the build knows of it set exactly: w = 1 in a POLYNOMIAL build,
// z = 0 in a PLANE build (the computed ones can differ from those by rounding, in w).
fn known_point(h: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(h.x, h.y, select(h.z, 0.0, PLANE), select(h.w, 1.0, POLYNOMIAL));
}

// The same for a u-derivative of one: w′ = 0 in a POLYNOMIAL build, z′ = 0 in a PLANE build.
fn known_derivative(d: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(d.x, d.y, select(d.z, 0.0, PLANE), select(d.w, 0.0, POLYNOMIAL));
}

// The Cartesian point of homogeneous value h: no division in a POLYNOMIAL build.
fn cartesian(h: vec4<f32>) -> vec3<f32> {
    let k = known_point(h);
    if (POLYNOMIAL) {
        return k.xyz;
    }
    return k.xyz / k.w;
}

// Write vertex v from the homogeneous value h and its u-derivatives h1, h2.
fn write_vertex(v: u32, seg: Segment, u: f32, hv: vec4<f32>, h1v: vec4<f32>, h2v: vec4<f32>) {
    let h = known_point(hv);
    let h1 = known_derivative(h1v);
    let h2 = known_derivative(h2v);
    let x = cartesian(h);
    store_position(v, vec4<f32>(x, 1.0));
    if (!wants_attributes()) {
        return;
    }
    // Quotient rule: x′ = (H′ − x w′)/w, x″ = (H″ − 2x′w′ − x w″)/w; then d/dt = d/du / (t1 − t0).
    let s = 1.0 / (seg.t1 - seg.t0);
    let d1u = (h1.xyz - x * h1.w) / h.w;
    let d2u = (h2.xyz - 2.0 * d1u * h1.w - x * h2.w) / h.w;
    let d1 = d1u * s;
    let d2 = d2u * (s * s);
    let t = mix(seg.t0, seg.t1, u);
    let speed = length(d1);
    var normal = vec3<f32>(0.0);
    var curvature = 0.0;
    if (speed > 0.0) {
        let tangent = d1 / speed;
        if ((seg.flags & FLAG_3D) == 0u) {
            normal = vec3<f32>(-tangent.y, tangent.x, 0.0);
            curvature = (d1.x * d2.y - d1.y * d2.x) / (speed * speed * speed);
        } else {
            let c = cross(d1, d2);
            curvature = length(c) / (speed * speed * speed);
            let perp = d2 - dot(d2, tangent) * tangent;
            if (length(perp) > 0.0) {
                normal = normalize(perp);
            }
        }
    }
    attributes[v] = Attributes(vec4<f32>(d1, t), vec4<f32>(normal, curvature));
}
