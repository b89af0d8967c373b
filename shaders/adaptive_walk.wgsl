// Count pass of adaptive tessellation, one invocation per piece: the walk of
// src/tolerance/walk.rs places every chord with a bound on its own deviation and writes each
// vertex's parameter to `tables` at chord_offsets[p] + k (`tables` holds min(uniform_chords + 1,
// cap) slots per piece), its draw arguments, and in the closed forms' builds the vertex itself
// to `positions` at the same slot: there is no scan, and the evaluation pass only takes the
// pieces that fell back to uniform steps (or all pieces, where attributes are asked for). The closed forms' build takes lines, quadratics and cubics (polynomial)
// and conics (rational quadratics): exact parabola and cubic chord deviations, the conic's
// shoulder point. The hull builds (WALK_HULL, src/gpu/shaders.rs) take every other piece, degree
// ≥ 4 or rational of degree ≥ 3: the largest distance from the control points of the piece over
// the chord's range to the chord (hull_chord), and no curvature guess. No verification
// rounds follow. A walk that needs more chords than the Wang-type uniform count, or than the cap, or whose
// chords shrink below WALK_MIN_STEP, takes the guaranteed uniform steps instead.
// Written as one loop: naga's SPIR-V for loops around loops was seen to misbehave on lavapipe.
// Each vertex (and its parameter) is stored once, in the branch that places its chord: an
// earlier build stored the last placed vertex on every try, as conditional stores in loops were
// seen to misbehave too; this form matches the twin (tests in src/gpu/adaptive.rs) and saves
// the tries that place nothing their lane-by-lane scatter on lavapipe.
// CPU twin: casteljau::gpu::twin::adaptive_walk; f64 reference: casteljau::tolerance::walk.

#include "adaptive_shared.wgsl"

// Set by the hull builds (src/gpu/shaders.rs).
override WALK_HULL: bool = false;
// Set by the polynomial build of the closed forms (src/gpu/shaders.rs), which takes only pieces
// with equal weights: the conics' code is compiled out, not skipped behind a branch on the piece
// (software rasterizers run both sides of such a branch on every try). Its plane build (PLANE and
// POLYNOMIAL in shared.wgsl, src/gpu/adaptive.rs) takes batches whose points all have z = 0 and
// w = 1, and computes neither.
override WALK_POLYNOMIAL: bool = false;
// Cleared for frames made for drawing only (AdaptiveFrame::for_drawing, src/gpu/shaders.rs):
// the closed forms' walk writes no parameter u to `tables` (the hull builds always do, for
// adaptive_eval). A constant, not a branch on a uniform: software rasterizers run a store's
// lane-by-lane scatter behind either.
override WALK_PARAMETERS: bool = true;
const WALK_TRIES: u32 = 6u;
const WALK_TARGET: f32 = 0.985;
const WALK_LOW: f32 = 0.8;
const WALK_LOW_CONIC: f32 = 0.97;
// The next chord's first try: the curvature's step, capped at this many times the density's
// extrapolated step (the hull form, which makes no curvature guess, takes the density's own).
const WALK_DENSITY_CAP: f32 = 2.0;
const WALK_MIN_STEP: f32 = 2.384185791015625e-7;
const WALK_EPS: f32 = 5.9604645e-8;

// Power form about the piece's origin: x(u) = c0 + c1·u + c2·u² + c3·u³ (w = 1) for polynomials,
// H(u) = c0 + c1·u + c2·u² (homogeneous) for conics.
struct WalkCurve {
    c0: vec4<f32>,
    c1: vec4<f32>,
    c2: vec4<f32>,
    c3: vec4<f32>,
    conic: bool,
}

struct WalkPoint {
    u: f32,
    h: vec4<f32>,
    d: vec4<f32>,
}

fn walk_curve(raw: SmallPoints, n: u32) -> WalkCurve {
    // What the build knows of the points (z = 0, w = 1 in the plane build) set exactly.
    let cp = SmallPoints(known_point(raw.p0), known_point(raw.p1), known_point(raw.p2), known_point(raw.p3));
    let polynomial = cp.p0.w == cp.p1.w && cp.p0.w == cp.p2.w && cp.p0.w == cp.p3.w;
    if (WALK_POLYNOMIAL || polynomial) {
        let x0 = vec4<f32>(cp.p0.xyz / cp.p0.w, 1.0);
        let x1 = vec4<f32>(cp.p1.xyz / cp.p1.w, 1.0);
        let x2 = vec4<f32>(cp.p2.xyz / cp.p2.w, 1.0);
        let x3 = vec4<f32>(cp.p3.xyz / cp.p3.w, 1.0);
        let z = vec4<f32>(0.0);
        if (n == 1u) {
            return WalkCurve(x0, x1 - x0, z, z, false);
        }
        if (n == 2u) {
            return WalkCurve(x0, 2.0 * (x1 - x0), x0 - 2.0 * x1 + x2, z, false);
        }
        return WalkCurve(x0, 3.0 * (x1 - x0), 3.0 * (x0 - 2.0 * x1 + x2), x3 - 3.0 * x2 + 3.0 * x1 - x0, false);
    }
    if (n == 1u) {
        return WalkCurve(cp.p0, cp.p1 - cp.p0, vec4<f32>(0.0), vec4<f32>(0.0), true);
    }
    return WalkCurve(cp.p0, 2.0 * (cp.p1 - cp.p0), cp.p0 - 2.0 * cp.p1 + cp.p2, vec4<f32>(0.0), true);
}

fn walk_at(c: WalkCurve, u: f32) -> WalkPoint {
    // The plane build: z is known to be 0, and its arithmetic would not fold away (0·u is not 0
    // for an infinite u); likewise in walk_bound and curvature_step.
    if (PLANE && WALK_POLYNOMIAL) {
        let x = ((c.c3.xy * u + c.c2.xy) * u + c.c1.xy) * u + c.c0.xy;
        let d = (c.c3.xy * (3.0 * u) + 2.0 * c.c2.xy) * u + c.c1.xy;
        return WalkPoint(u, vec4<f32>(x, 0.0, 1.0), vec4<f32>(d, 0.0, 0.0));
    }
    if (!WALK_POLYNOMIAL && c.conic) {
        return WalkPoint(u, (c.c2 * u + c.c1) * u + c.c0, c.c2 * (2.0 * u) + c.c1);
    }
    let x = ((c.c3 * u + c.c2) * u + c.c1) * u + c.c0;
    let d = (c.c3 * (3.0 * u) + 2.0 * c.c2) * u + c.c1;
    return WalkPoint(u, vec4<f32>(x.xyz, 1.0), vec4<f32>(d.xyz, 0.0));
}

// max over r ∈ [0, 1] of (1 − r²)(A + B·r)/4, divided by c > 0, with one division: K²/(2S³c)
// with S = √(A² + 3B²) + A and K = A² + B² + A·√(A² + 3B²) (src/tolerance/walk.rs,
// cubic_peak_over); 0 where A = B = 0.
fn cubic_peak_over(a: f32, b: f32, c: f32) -> f32 {
    let a2 = a * a;
    let b2 = b * b;
    let q = sqrt(a2 + 3.0 * b2);
    let s = q + a;
    let k = a2 + b2 + a * q;
    let den = 2.0 * s * s * s * c;
    return select(0.0, k * k / den, den > 0.0);
}

// The real roots of a·x² + b·x + c without cancellation; 2 (outside [0, 1]) for each missing one.
fn quadratic_roots(a: f32, b: f32, c: f32) -> vec2<f32> {
    let disc = b * b - 4.0 * a * c;
    let root = sqrt(max(disc, 0.0));
    let q = -0.5 * (b + select(-root, root, b >= 0.0));
    let two = vec2<f32>(q / a, select(2.0, c / q, q != 0.0));
    let linear = vec2<f32>(select(2.0, -c / b, b != 0.0), 2.0);
    return select(select(two, vec2<f32>(2.0), disc < 0.0), linear, a == 0.0);
}

// max(0, max over t in [0, 1] of (n1·t + n2·t²)/(1 + w1·t + w2·t²)), w1 = 2ω − 2, w2 = 2 − 2ω.
fn conic_excess(t: f32, n1: f32, n2: f32, w1: f32, w2: f32) -> f32 {
    let g = (n1 * t + n2 * t * t) / (1.0 + w1 * t + w2 * t * t);
    return select(0.0, g, t >= 0.0 && t <= 1.0);
}

fn conic_overhang(n1: f32, n2: f32, omega: f32) -> f32 {
    let w1 = 2.0 * omega - 2.0;
    let w2 = 2.0 - 2.0 * omega;
    let r = quadratic_roots(n2 * w1 - n1 * w2, 2.0 * n2, n1);
    let ends = max(0.0, n1 + n2);
    return max(ends, max(conic_excess(r.x, n1, n2, w1, w2), conic_excess(r.y, n1, n2, w1, w2)));
}

// Bound on the deviation of the chord from a to b (src/tolerance/walk.rs, module docs).
fn walk_bound(c: WalkCurve, a: WalkPoint, b: WalkPoint) -> f32 {
    let dt = b.u - a.u;
    if (!WALK_POLYNOMIAL && c.conic) {
        let k1 = a.h + a.d * (0.5 * dt);
        let bad = !(a.h.w > 0.0 && k1.w > 0.0 && b.h.w > 0.0);
        let c0 = a.h.xyz / a.h.w;
        let c1 = k1.xyz / k1.w;
        let c2 = b.h.xyz / b.h.w;
        let e = c2 - c0;
        let f = c1 - c0;
        let e2 = dot(e, e);
        let omega = k1.w / sqrt(a.h.w * b.h.w);
        let line = omega / (1.0 + omega) * length(cross(f, e));
        let p1 = dot(f, e);
        let beyond = 2.0 * omega * (p1 - e2);
        let before = -2.0 * omega * p1;
        let outside = max(conic_overhang(beyond, -(beyond + e2), omega), conic_overhang(before, -before - e2, omega));
        let over = select(outside, 0.0, p1 >= 0.0 && p1 <= e2);
        // Lengths before squaring: no underflow where the chord is short and the arc is not.
        let l = line / sqrt(e2);
        let o = over / sqrt(e2);
        let bound = sqrt(l * l + o * o);
        let hull = segment_distance(c0, c2, c1);
        return select(select(hull, bound, e2 > 0.0), 3.0e38, bad);
    }
    if (PLANE && WALK_POLYNOMIAL) {
        let da = a.d.xy * dt;
        let db = b.d.xy * dt;
        let e = b.h.xy - a.h.xy;
        let d = (db - da) * 0.5;
        let t = c.c3.xy * (dt * dt * dt);
        let m = e - (da + db) * (1.0 / 3.0);
        return cubic_bound(dot(e, e), vec3<f32>(dot(da, e), dot(db, e), dot(m, e)), abs(d.x * e.y - d.y * e.x), abs(t.x * e.y - t.y * e.x), dot(d, d), dot(t, t));
    }
    let da = a.d.xyz * dt;
    let db = b.d.xyz * dt;
    let e = b.h.xyz - a.h.xyz;
    let d = (db - da) * 0.5;
    let t = c.c3.xyz * (dt * dt * dt);
    let m = e - (da + db) * (1.0 / 3.0);
    return cubic_bound(dot(e, e), vec3<f32>(dot(da, e), dot(db, e), dot(m, e)), length(cross(d, e)), length(cross(t, e)), dot(d, d), dot(t, t));
}

// The cubic's chord bound from its chord e, the projections on e of da, db and e − (da + db)/3
// (the control polygon's legs: all ≥ 0 when the arc does not overhang), |d × e|, |t × e|, |d|²
// and |t|² (d = (db − da)/2, t the cubic term over the chord; src/tolerance/walk.rs).
fn cubic_bound(e2: f32, legs: vec3<f32>, dxe: f32, txe: f32, dd: f32, tt: f32) -> f32 {
    let monotone = legs.x >= 0.0 && legs.y >= 0.0 && legs.z >= 0.0 && e2 > 0.0;
    let sq = sqrt(e2);
    var bound = cubic_peak_over(dxe, 0.5 * txe, sq);
    // The arc overhangs: the line distance and the overhang beyond the ends, or |x − L|. The
    // overhang is the control points' (the convex hull's), not the arc's own from the roots of
    // its projection's derivative: software rasterizers run both sides of every branch on every
    // try, and those roots cost more than the few tries that need them gain (BENCHMARKS.md,
    // "Measured design choices"; src/tolerance/walk.rs keeps the exact overhang).
    if (!monotone) {
        let full = cubic_peak_over(sqrt(dd), 0.5 * sqrt(tt), 1.0);
        // Bernstein coefficients 0, p1, p2, e2 of the arc's projection on e.
        let p1 = legs.x * (1.0 / 3.0);
        let p2 = e2 - legs.y * (1.0 / 3.0);
        let o = max(0.0, max(max(p1, p2) - e2, -min(p1, p2))) / sq;
        let overhang = min(full, sqrt(bound * bound + o * o));
        bound = select(full, overhang, e2 > 0.0);
    }
    return bound;
}

// The chord length the curvature at u asks for (a first guess only): √(8·T·tol′·|x′|/|x″ × x′|),
// for conics of the projected curve x = X/w, x′ = (X′ − x·w′)/w, x″ = (X″ − 2x′·w′ − x·w″)/w.
fn curvature_step(c: WalkCurve, u: f32, limit: f32) -> f32 {
    if (PLANE && WALK_POLYNOMIAL) {
        let d1 = (c.c3.xy * (3.0 * u) + 2.0 * c.c2.xy) * u + c.c1.xy;
        let d2 = c.c3.xy * (6.0 * u) + 2.0 * c.c2.xy;
        return step_of_curvature(length(d1), abs(d2.x * d1.y - d2.y * d1.x), limit);
    }
    var d1 = ((c.c3 * (3.0 * u) + 2.0 * c.c2) * u + c.c1).xyz;
    var d2 = (c.c3 * (6.0 * u) + 2.0 * c.c2).xyz;
    if (!WALK_POLYNOMIAL && c.conic) {
        let h = (c.c2 * u + c.c1) * u + c.c0;
        let d = c.c2 * (2.0 * u) + c.c1;
        let dd = c.c2 * 2.0;
        let inv = 1.0 / h.w;
        let x = h.xyz * inv;
        d1 = (d.xyz - x * d.w) * inv;
        d2 = (dd.xyz - d1 * (2.0 * d.w) - x * dd.w) * inv;
    }
    return step_of_curvature(length(d1), length(cross(d2, d1)), limit);
}

// √(8·T·tol′·|x′|/k) for k = |x″ × x′| (1 where k vanishes).
fn step_of_curvature(speed: f32, k: f32, limit: f32) -> f32 {
    return select(1.0, sqrt(8.0 * WALK_TARGET * limit * speed / k), k > 0.0);
}

// The hull form: the first point by de Casteljau, each chord's end and bound from the control
// points over its range (hull_chord), no curvature guess.
fn try_at(c: WalkCurve, piece: Piece, u: f32) -> WalkPoint {
    if (WALK_HULL) {
        return WalkPoint(u, vec4<f32>(point_at(piece.first_point, piece.degree, u), 1.0), vec4<f32>(0.0));
    }
    return walk_at(c, u);
}

// The chord from a to the point at ub: that point and the chord's bound.
struct Tried {
    b: WalkPoint,
    bound: f32,
}

fn try_chord(c: WalkCurve, piece: Piece, a: WalkPoint, ub: f32) -> Tried {
    if (WALK_HULL) {
        let h = hull_chord(piece.first_point, piece.degree, a.h.xyz, a.u, ub);
        return Tried(WalkPoint(ub, vec4<f32>(h.b, 1.0), vec4<f32>(0.0)), h.bound);
    }
    let b = walk_at(c, ub);
    return Tried(b, walk_bound(c, a, b));
}

fn try_step(c: WalkCurve, piece: Piece, u: f32, limit: f32) -> f32 {
    // The hull form makes no guess: the rest of the piece, rescaled from the bound.
    if (WALK_HULL) {
        return 1.0;
    }
    return curvature_step(c, u, limit);
}

// The output vertex at u of a conic: by de Casteljau from its control points, as
// adaptive_walk_eval writes it (the rounding margin of src/tolerance/mod.rs holds for it).
fn walk_vertex(cp: SmallPoints, piece: Piece, u: f32) -> vec4<f32> {
    return piece_vertex(piece, jet_of(cp, piece.degree, u).h);
}

// The output vertex of a closed form's piece at the walk's point a: a polynomial's power-form
// point itself (the margin's V of src/tolerance/mod.rs, `vertex_factor`, covers its rounding),
// a conic's by de Casteljau. The polynomial builds evaluate nothing more.
fn closed_vertex(cp: SmallPoints, piece: Piece, c: WalkCurve, a: WalkPoint) -> vec4<f32> {
    let power = piece_vertex(piece, a.h);
    if (WALK_POLYNOMIAL) {
        return power;
    }
    return select(power, walk_vertex(cp, piece, a.u), c.conic);
}

@compute @workgroup_size(64)
fn adaptive_walk(@builtin(global_invocation_id) gid: vec3<u32>) {
    let p = vertex_index(gid);
    if (p >= ap.piece_count) {
        return;
    }
    let piece = pieces[p];
    let cp = small_points(piece.first_point, piece.degree);
    let c = walk_curve(cp, piece.degree);
    let limit = piece.limit * (1.0 - 1.0 / 1024.0) - 64.0 * WALK_EPS;
    let inv_limit = 1.0 / limit;
    let base = chord_offsets[p];
    let slots = min(piece.uniform_chords + 1u, ap.cap);
    var a = try_at(c, piece, 0.0);
    var best = a;
    // √ratio of the longest passing try of the chord, and of the last try (−1: none yet).
    var best_s = 0.0;
    var have_best = false;
    var last_h = 0.0;
    var last_s = -1.0;
    var tries = 0u;
    var density = -1.0;
    var chords = 0u;
    var ok = limit > 0.0;
    var done = !ok;
    let g0 = try_step(c, piece, 0.0, limit);
    var step = min(1.0, try_step(c, piece, 0.5 * min(g0, 1.0), limit));
    let steps = (min(piece.uniform_chords, ap.cap) + 1u) * (WALK_TRIES + 2u);
    // Vertex 0; the loop writes each vertex as its chord is placed. The closed forms' builds
    // write the vertices too, so that a walked piece needs no evaluation pass; the hull builds
    // leave them to adaptive_eval.
    if (WALK_HULL || WALK_PARAMETERS) {
        tables[base] = 0.0;
    }
    if (!WALK_HULL) {
        store_position(base, closed_vertex(cp, piece, c, a));
    }
    for (var it = 0u; it < steps && !done; it++) {
        let ub = min(a.u + step, 1.0);
        let tried = try_chord(c, piece, a, ub);
        let b = tried.b;
        let ratio = min(tried.bound * inv_limit, 1.0e30);
        let s = sqrt(max(ratio, 1.0e-30));
        let h = ub - a.u;
        let measured = last_s > 0.0 && ratio > 0.0 && last_h != h;
        let passed = ratio <= 1.0;
        if (passed) {
            best = b;
            best_s = s;
        }
        have_best = have_best || passed;
        let low = select(WALK_LOW, WALK_LOW_CONIC, c.conic && !WALK_HULL && !WALK_POLYNOMIAL);
        let accept = select(have_best, ub >= 1.0 || ratio >= low || tries >= WALK_TRIES, passed);
        // The rescaling factor: (T/ratio)^(1/2) for a chord's first rescaling; after another
        // try of the same chord, the secant through the two tries' √ratio against the length
        // (exact where the bound grows like Δ², and no logarithms or powers, which a software
        // rasterizer would run on every try: a branch's both sides run there). Only a try that
        // places no chord uses it.
        var f = 1.0;
        if (!accept) {
            f = sqrt(WALK_TARGET) / s;
            if (measured) {
                let g = 1.0 + (sqrt(WALK_TARGET) - s) * (1.0 - last_h / h) / (s - last_s);
                f = select(f, g, g > 0.0 && s != last_s);
            }
        }
        last_h = h;
        last_s = s;
        step = select(h * select(1.0 / 16.0, min(f, 0.9), f >= 1.0 / 16.0), h * min(f, 4.0), passed);
        ok = ok && (have_best || step >= WALK_MIN_STEP);
        tries += 1u;
        if (accept) {
            chords += 1u;
            ok = ok && chords <= piece.uniform_chords && chords < slots;
            let hb = best.u - a.u;
            let g = best_s / hb;
            let predicted = clamp(2.0 * g - density, 0.5 * g, 2.0 * g);
            let extrapolated = select(hb, sqrt(WALK_TARGET) / max(predicted, 1.0e-30), density >= 0.0);
            density = g;
            a = best;
            have_best = false;
            tries = 0u;
            last_s = -1.0;
            // The curvature half a chord ahead: the chord just placed's length, so that this
            // guess does not wait on another.
            let cap = select(WALK_DENSITY_CAP, 1.0, WALK_HULL);
            step = min(extrapolated * cap, try_step(c, piece, a.u + 0.5 * hb, limit));
            let slot = base + min(chords, slots - 1u);
            if (WALK_HULL || WALK_PARAMETERS) {
                tables[slot] = a.u;
            }
            if (!WALK_HULL) {
                store_position(slot, closed_vertex(cp, piece, c, a));
            }
        }
        done = !ok || a.u >= 1.0;
    }
    ok = ok && a.u >= 1.0;
    let uniform_count = piece.uniform_chords + 1u;
    let over = uniform_count > ap.cap;
    let fallback = select(STATUS_UNIFORM, STATUS_UNIFORM | STATUS_OVER_CAP, over);
    let walked = select(STATUS_WALK | STATUS_PLACED, STATUS_WALK, WALK_HULL);
    status[p] = select(fallback, walked, ok);
    let count = select(select(uniform_count, ap.cap, over), chords + 1u, ok);
    counts[p] = count;
    draws[p] = DrawArgs(count, 1u, base, 0u);
}
