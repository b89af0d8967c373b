// Count pass of adaptive tessellation for lines, quadratics and cubics (polynomial) and conics
// (rational quadratics), one invocation per piece: the walk of src/tolerance/walk.rs places every
// chord with its closed-form bound (exact parabola and cubic chord deviations, the conic's
// shoulder point) and writes each vertex's parameter to `tables` at chord_offsets[p] + k (in a
// walk batch `tables` holds min(uniform_chords + 1, cap) slots per piece). No verification rounds
// follow. A walk that needs more chords than the Wang-type uniform count, or than the cap, or whose
// chords shrink below WALK_MIN_STEP, takes the guaranteed uniform steps instead.
// Written as one loop with one unconditional store per step (the value is unchanged unless a chord
// was accepted): naga's SPIR-V for loops around loops and for conditional stores in loops was
// seen to misbehave on lavapipe.
// CPU twin: casteljau::gpu::twin::adaptive_walk; f64 reference: casteljau::tolerance::walk.

const WALK_TRIES: u32 = 6u;
const WALK_TARGET: f32 = 0.98;
const WALK_LOW: f32 = 0.95;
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

fn walk_curve(first: u32, n: u32) -> WalkCurve {
    let cp = small_points(first, n);
    let polynomial = cp.p0.w == cp.p1.w && cp.p0.w == cp.p2.w && cp.p0.w == cp.p3.w;
    if (polynomial) {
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
    if (c.conic) {
        return WalkPoint(u, (c.c2 * u + c.c1) * u + c.c0, c.c2 * (2.0 * u) + c.c1);
    }
    let x = ((c.c3 * u + c.c2) * u + c.c1) * u + c.c0;
    let d = (c.c3 * (3.0 * u) + 2.0 * c.c2) * u + c.c1;
    return WalkPoint(u, vec4<f32>(x.xyz, 1.0), vec4<f32>(d.xyz, 0.0));
}

// max over r ∈ [0, 1] of (1 − r²)(A + B·r)/4.
fn cubic_peak(a: f32, b: f32) -> f32 {
    let r = select(0.0, clamp((sqrt(a * a + 3.0 * b * b) - a) / (3.0 * b), 0.0, 1.0), b > 0.0);
    return (1.0 - r * r) * (a + b * r) * 0.25;
}

// Bound on the deviation of the chord from a to b (src/tolerance/walk.rs, module docs).
fn walk_bound(c: WalkCurve, a: WalkPoint, b: WalkPoint) -> f32 {
    let dt = b.u - a.u;
    if (c.conic) {
        let k1 = a.h + a.d * (0.5 * dt);
        let bad = !(a.h.w > 0.0 && k1.w > 0.0 && b.h.w > 0.0);
        let c0 = a.h.xyz / a.h.w;
        let c1 = k1.xyz / k1.w;
        let c2 = b.h.xyz / b.h.w;
        let e = c2 - c0;
        let f = c1 - c0;
        let e2 = dot(e, e);
        let monotone = dot(f, e) >= 0.0 && dot(c2 - c1, e) >= 0.0 && e2 > 0.0;
        let omega = k1.w / sqrt(a.h.w * b.h.w);
        let line = omega / (1.0 + omega) * length(cross(f, e)) / sqrt(e2);
        let hull = segment_distance(c0, c2, c1);
        return select(select(hull, line, monotone), 3.0e38, bad);
    }
    let da = a.d.xyz * dt;
    let db = b.d.xyz * dt;
    let e = b.h.xyz - a.h.xyz;
    let d = (db - da) * 0.5;
    let t = c.c3.xyz * (dt * dt * dt);
    let e2 = dot(e, e);
    let monotone = dot(da, e) >= 0.0 && dot(db, e) >= 0.0 && dot(e - (da + db) * (1.0 / 3.0), e) >= 0.0 && e2 > 0.0;
    let inv = 1.0 / sqrt(e2);
    let across = cubic_peak(length(cross(d, e)) * inv, 0.5 * length(cross(t, e)) * inv);
    let full = cubic_peak(length(d), 0.5 * length(t));
    return select(full, across, monotone);
}

// The chord length the curvature at u asks for (a first guess only).
fn curvature_step(c: WalkCurve, u: f32, limit: f32) -> f32 {
    if (c.conic) {
        return 1.0;
    }
    let d1 = ((c.c3 * (3.0 * u) + 2.0 * c.c2) * u + c.c1).xyz;
    let d2 = (c.c3 * (6.0 * u) + 2.0 * c.c2).xyz;
    let k = length(cross(d2, d1)) / length(d1);
    return select(1.0, sqrt(8.0 * WALK_TARGET * limit / k), k > 0.0);
}

fn walk_root(x: f32, p: f32) -> f32 {
    return select(pow(x, 1.0 / p), sqrt(x), p == 2.0);
}

@compute @workgroup_size(64)
fn adaptive_walk(@builtin(global_invocation_id) gid: vec3<u32>) {
    let p = vertex_index(gid);
    if (p >= ap.piece_count) {
        return;
    }
    let piece = pieces[p];
    let c = walk_curve(piece.first_point, piece.degree);
    let limit = piece.limit * (1.0 - 1.0 / 1024.0) - 64.0 * WALK_EPS;
    let base = chord_offsets[p];
    let slots = min(piece.uniform_chords + 1u, ap.cap);
    var a = walk_at(c, 0.0);
    var best = a;
    var best_ratio = 0.0;
    var have_best = false;
    var last_h = 0.0;
    var last_r = -1.0;
    var tries = 0u;
    var density = -1.0;
    var chords = 0u;
    var ok = limit > 0.0;
    var done = !ok;
    let g0 = curvature_step(c, 0.0, limit);
    var step = min(1.0, curvature_step(c, 0.5 * min(g0, 1.0), limit));
    let steps = (min(piece.uniform_chords, ap.cap) + 1u) * (WALK_TRIES + 2u);
    // Vertex 0 (the loop writes its slot only when the first try is not accepted; buffers are
    // reused from frame to frame).
    tables[base] = 0.0;
    for (var it = 0u; it < steps && !done; it++) {
        let ub = min(a.u + step, 1.0);
        let b = walk_at(c, ub);
        let ratio = min(walk_bound(c, a, b) / limit, 1.0e30);
        let h = ub - a.u;
        let measured = last_r > 0.0 && ratio > 0.0 && last_h != h;
        let e = select(2.0, clamp(log(ratio / last_r) / log(h / last_h), 1.5, 4.0), measured);
        last_h = h;
        last_r = ratio;
        let passed = ratio <= 1.0;
        let f = walk_root(WALK_TARGET / max(ratio, 1.0e-30), e);
        if (passed) {
            best = b;
            best_ratio = ratio;
        }
        have_best = have_best || passed;
        let accept = select(have_best, ub >= 1.0 || ratio >= WALK_LOW || tries >= WALK_TRIES, passed);
        step = select(h * select(1.0 / 16.0, min(f, 0.9), f >= 1.0 / 16.0), h * min(f, 4.0), passed);
        ok = ok && (have_best || step >= WALK_MIN_STEP);
        tries += 1u;
        // The slot of the last accepted vertex holds a.u: rewriting it changes nothing.
        let slot = base + min(chords + select(0u, 1u, accept), slots - 1u);
        tables[slot] = select(a.u, best.u, accept);
        if (accept) {
            chords += 1u;
            ok = ok && chords <= piece.uniform_chords && chords < slots;
            let hb = best.u - a.u;
            let g = sqrt(best_ratio) / hb;
            let predicted = clamp(2.0 * g - density, 0.5 * g, 2.0 * g);
            let extrapolated = select(hb, sqrt(WALK_TARGET) / max(predicted, 1.0e-30), density >= 0.0);
            density = g;
            a = best;
            have_best = false;
            tries = 0u;
            last_r = -1.0;
            let g1 = curvature_step(c, a.u, limit);
            step = min(extrapolated, curvature_step(c, a.u + 0.5 * min(g1, 1.0), limit));
        }
        done = !ok || a.u >= 1.0;
    }
    ok = ok && a.u >= 1.0;
    let uniform_count = piece.uniform_chords + 1u;
    let over = uniform_count > ap.cap;
    let fallback = select(STATUS_UNIFORM, STATUS_UNIFORM | STATUS_OVER_CAP, over);
    status[p] = select(fallback, STATUS_WALK, ok);
    counts[p] = select(select(uniform_count, ap.cap, over), chords + 1u, ok);
    atomicStore(&bounds[p], 0u);
}
