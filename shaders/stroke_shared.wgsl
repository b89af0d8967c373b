// Shared layout and geometry of the GPU stroke kernels (stroke_count.wgsl, stroke_write.wgsl):
// one invocation per piece of a stroke's centreline, already flattened by the adaptive kernels
// (its line strip in `positions`, its range in `strips`). A piece becomes triangles: per chord a
// rectangle of half-width r, and fans of the joins, exact-tangent wedges and caps of
// casteljau::stroke (the f64 reference, whose module docs prove the construction), in "units"
// (see `Unit` below: the start cap and wedge, each chord with the turn at its end, the join to
// the next piece and the end cap). Every triangle is counter-clockwise (y up); their union is
// the stroke.
// CPU twins: casteljau::gpu::twin::{stroke_count, stroke_write}.

const STROKE_START_CAP: u32 = 1u;
const STROKE_END_CAP: u32 = 2u;
const STROKE_JOIN_NEXT: u32 = 4u;
const STROKE_STYLED: u32 = 8u;
const STROKE_CAP_SHIFT: u32 = 4u;
const STROKE_JOIN_SHIFT: u32 = 6u;

const CAP_BUTT: u32 = 0u;
const CAP_ROUND: u32 = 1u;
const CAP_SQUARE: u32 = 2u;
const JOIN_MITER: u32 = 0u;
const JOIN_ROUND: u32 = 1u;
const JOIN_BEVEL: u32 = 2u;

const FAN_NONE: u32 = 0u;
const FAN_ARC: u32 = 1u;
const FAN_TIP: u32 = 2u;
const FAN_BEVEL: u32 = 3u;
const FAN_SQUARE: u32 = 4u;

const STROKE_PI: f32 = 3.14159265358979;

// Rust twin: casteljau::gpu::StrokeParams.
struct StrokeParams {
    piece_count: u32,
    row_stride: u32,
    arc_tolerance: f32,
    sliver: f32,
    capacity: u32,
    // Index in `strips` of the batch's first piece (a batch is part of an adaptive chunk).
    first_piece: u32,
    _pad1: u32,
    _pad2: u32,
}

// Rust twin: casteljau::gpu::StrokePiece (48 bytes).
struct StrokePiece {
    // Exact unit tangents at the piece's first and last vertex, and at the next piece's first.
    t_start: vec2<f32>,
    t_end: vec2<f32>,
    t_next: vec2<f32>,
    radius: f32,
    miter_limit: f32,
    flags: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// Rust twin: casteljau::gpu::DrawArgs.
struct DrawArgs {
    vertex_count: u32,
    instance_count: u32,
    first_vertex: u32,
    first_instance: u32,
}

@group(0) @binding(0) var<uniform> sp: StrokeParams;
@group(0) @binding(1) var<storage, read> strips: array<DrawArgs>;
// The centrelines' vertices: the stroke engine flattens them in vec2 frames (2D, half the bytes).
@group(0) @binding(2) var<storage, read> positions: array<vec2<f32>>;
@group(0) @binding(3) var<storage, read> stroke_pieces: array<StrokePiece>;
// Count pass: vertices per piece; the scan turns `offsets` (a copy) into exclusive offsets.
@group(0) @binding(4) var<storage, read_write> counts: array<u32>;
@group(0) @binding(5) var<storage, read_write> offsets: array<u32>;
#include "triangles.wgsl"
@group(0) @binding(7) var<storage, read_write> draw: array<DrawArgs>;

// A fan of m triangles (v, P_i, P_i+1) around v, from v + r·oa to v + r·ob turning by phi.
struct Fan {
    v: vec2<f32>,
    oa: vec2<f32>,
    ob: vec2<f32>,
    phi: f32,
    m: u32,
    kind: u32,
}

fn no_fan() -> Fan {
    return Fan(vec2<f32>(0.0), vec2<f32>(1.0, 0.0), vec2<f32>(1.0, 0.0), 0.0, 0u, FAN_NONE);
}

// Largest angle of one inscribed edge with sagitta r(1 − cos(φ/2)) ≤ the arc tolerance.
fn arc_step(r: f32) -> f32 {
    return select(max(2.0 * acos(1.0 - sp.arc_tolerance / r), 1.0e-6), STROKE_PI, sp.arc_tolerance >= r);
}

// The outer-side fan of the turn at v from unit direction a to b, as `join`.
fn turn_fan(v: vec2<f32>, a: vec2<f32>, b: vec2<f32>, r: f32, join: u32, limit: f32, step: f32) -> Fan {
    let cr = a.x * b.y - a.y * b.x;
    let dt = dot(a, b);
    let straight = dt > 0.0 && r * abs(cr) <= sp.sliver;
    let left = cr > 0.0 || (cr == 0.0 && dt < 0.0);
    let theta = abs(atan2(cr, dt));
    let oa = select(vec2<f32>(-a.y, a.x), vec2<f32>(a.y, -a.x), left);
    let ob = select(vec2<f32>(-b.y, b.x), vec2<f32>(b.y, -b.x), left);
    let phi = select(-theta, theta, left);
    let ch = cos(0.5 * theta);
    let miter = ch > 0.0 && 1.0 / ch <= limit;
    // Round: inscribed arcs (a small turn takes one edge, its sagitta within the tolerance).
    var kind = FAN_ARC;
    kind = select(kind, select(FAN_BEVEL, FAN_TIP, miter), join == JOIN_MITER);
    kind = select(kind, FAN_BEVEL, join == JOIN_BEVEL);
    let arcs = max(u32(ceil(theta / step)), 1u);
    var m = select(select(1u, 2u, kind == FAN_TIP), arcs, kind == FAN_ARC);
    m = select(m, 0u, straight);
    return Fan(v, oa, ob, phi, m, select(kind, FAN_NONE, straight));
}

// The cap at end point v of direction u: from v − r·n(u) to v + r·n(u) around v + r·u, in `arcs`
// edges where round (cap_arcs: the same for every cap of a piece).
fn cap_fan(v: vec2<f32>, u: vec2<f32>, cap: u32, arcs: u32) -> Fan {
    let oa = vec2<f32>(u.y, -u.x);
    let ob = -oa;
    let m = select(select(0u, 3u, cap == CAP_SQUARE), arcs, cap == CAP_ROUND);
    let kind = select(select(FAN_NONE, FAN_SQUARE, cap == CAP_SQUARE), FAN_ARC, cap == CAP_ROUND);
    return Fan(v, oa, ob, STROKE_PI, m, kind);
}

// Edges of a round cap (a half turn) at arc step `step`.
fn cap_arcs(step: f32) -> u32 {
    return max(u32(ceil(STROKE_PI / step)), 2u);
}

fn rotate(v: vec2<f32>, angle: f32) -> vec2<f32> {
    let s = sin(angle);
    let c = cos(angle);
    return vec2<f32>(v.x * c - v.y * s, v.x * s + v.y * c);
}

// Point j (0 ≤ j ≤ m) of a fan's outer polygon.
fn fan_point(f: Fan, j: u32, r: f32) -> vec2<f32> {
    let arc = f.v + rotate(f.oa, f.phi * f32(j) / f32(max(f.m, 1u))) * r;
    let tip = f.v + (f.oa + f.ob) * (r / (1.0 + dot(f.oa, f.ob)));
    let ext = vec2<f32>(-f.oa.y, f.oa.x);
    let square = f.v + (select(f.ob, f.oa, j == 1u) + ext) * r;
    var p = arc;
    p = select(p, tip, f.kind == FAN_TIP && j == 1u);
    p = select(p, square, f.kind == FAN_SQUARE && (j == 1u || j == 2u));
    p = select(p, f.v + f.oa * r, j == 0u);
    p = select(p, f.v + f.ob * r, j == f.m);
    return p;
}

struct Triangle {
    a: vec2<f32>,
    b: vec2<f32>,
    c: vec2<f32>,
}

// Whether the turn at a vertex from unit direction a to b (chords of lengths la, lb) is drawn
// without a fan: the two chords' quadrilaterals meet on the bisector, at v ± r(n_a + n_b)/(1 +
// n_a·n_b). On the outer side that point lies r(1/cos(θ/2) − 1) ≤ the arc tolerance beyond the
// round join; on the inner side it is the offset lines' intersection, inside both rectangles
// when r·tan(θ/2) and r·sin θ are at most both lengths (casteljau::stroke, module docs).
fn smooth_turn(a: vec2<f32>, b: vec2<f32>, la: f32, lb: f32, r: f32) -> bool {
    let cr = abs(a.x * b.y - a.y * b.x);
    let dt = dot(a, b);
    let shortest = min(la, lb);
    let ch = sqrt(max(0.5 * (1.0 + dt), 0.0));
    return dt > 0.0 && r * cr / (1.0 + dt) <= shortest && r * cr <= shortest
        && r * (1.0 / ch - 1.0) <= sp.arc_tolerance;
}

// A piece's triangles come in units, each with at most one turn and one cap, so that building a
// unit (once per loop step, on SIMD hardware whatever the unit) builds one fan of each:
// - unit 0: the start cap, then the wedge from the exact start tangent to the first chord;
// - unit k, 1 ≤ k ≤ n − 1: chord k − 1's quadrilateral (its rectangle, or cut on the bisector
//   where a turn is smooth), then the turn at its end (to the next chord unless smooth; at the last
//   chord, the wedge to the exact end tangent);
// - unit n: the join to the next piece, then the end cap.
// A unit's triangles are fan x's, the quadrilateral's (`quad` of them), fan y's.
struct Unit {
    a: vec2<f32>,
    b: vec2<f32>,
    // Offsets of the quadrilateral's corners at a and at b.
    ma: vec2<f32>,
    mb: vec2<f32>,
    x: Fan,
    y: Fan,
    quad: u32,
    len: u32,
    // The state the next unit starts from: its chord's ends (after the last chord: the piece's
    // end twice), direction (after zero-length chords, the one before) and offset at its start
    // (mb where the turn is smooth, else its own normal).
    next_a: vec2<f32>,
    next_b: vec2<f32>,
    next_d: vec2<f32>,
    next_m: vec2<f32>,
}

// Unit `ui` of piece `piece` (its strip of n ≥ 2 vertices from `first`) from the state the unit
// before left (a, b, d, ma; unit 0 takes the first chord's): a chord unit loads only the point
// after b, a third of the loads. `step` and `arcs` are the piece's arc step and cap edges.
fn make_unit(piece: StrokePiece, first: u32, n: u32, ui: u32, a: vec2<f32>, b: vec2<f32>, d: vec2<f32>, ma: vec2<f32>, step: f32, arcs: u32) -> Unit {
    let r = piece.radius;
    let cap = (piece.flags >> STROKE_CAP_SHIFT) & 3u;
    let join = (piece.flags >> STROKE_JOIN_SHIFT) & 3u;
    let start = ui == 0u;
    let end = ui >= n;
    let chord = !start && !end;
    // The chord's index, and whether it is the last.
    let k = max(ui, 1u) - 1u;
    let last = k + 2u >= n;
    let c = positions[first + min(k + 2u, n - 1u)].xy;
    let e = c - b;
    let le = length(e);
    let next_d = select(d, e / le, le > 0.0 && !last);
    let nd = vec2<f32>(-d.y, d.x);
    let nn = vec2<f32>(-next_d.y, next_d.x);
    let gentle = chord && !last && smooth_turn(d, next_d, length(b - a), le, r);
    let mb = select(nd * r, (nd + nn) * (r / (1.0 + dot(nd, nn))), gentle);
    let next_m = select(nn * r, mb, gentle);
    // The unit's turn: at a chord's end b, from its direction to the next chord's or to the exact
    // end tangent; at the piece's ends (a, as carried), the start wedge or the styled join.
    var tv = b;
    var ta = d;
    var tb = select(next_d, piece.t_end, last);
    var tj = JOIN_ROUND;
    var turns = !gentle;
    if (start) {
        tv = a;
        ta = piece.t_start;
        tb = d;
        turns = true;
    }
    if (end) {
        tv = a;
        ta = piece.t_end;
        tb = piece.t_next;
        tj = select(JOIN_ROUND, join, (piece.flags & STROKE_STYLED) != 0u);
        turns = (piece.flags & STROKE_JOIN_NEXT) != 0u;
    }
    var turn = no_fan();
    if (turns) {
        turn = turn_fan(tv, ta, tb, r, tj, piece.miter_limit, step);
    }
    var end_cap = no_fan();
    let capped = (start && (piece.flags & STROKE_START_CAP) != 0u) || (end && (piece.flags & STROKE_END_CAP) != 0u);
    if (capped) {
        end_cap = cap_fan(a, select(piece.t_end, -piece.t_start, start), cap, arcs);
    }
    var x = no_fan();
    var y = turn;
    if (start) {
        x = end_cap;
    }
    if (end) {
        x = turn;
        y = end_cap;
    }
    let quad = select(0u, 2u, chord);
    var next = Unit(a, b, ma, mb, x, y, quad, x.m + quad + y.m, b, c, next_d, next_m);
    if (!chord) {
        next.next_a = a;
        next.next_b = b;
        next.next_d = d;
        next.next_m = ma;
    }
    return next;
}

// The unit after u, from the state u left.
fn next_unit(piece: StrokePiece, first: u32, n: u32, ui: u32, u: Unit, step: f32, arcs: u32) -> Unit {
    return make_unit(piece, first, n, ui, u.next_a, u.next_b, u.next_d, u.next_m, step, arcs);
}

// Triangle `local` of fan f, and its last fan point, which the fan's next triangle starts from
// (`prev`: that point of triangle local − 1), so that each triangle computes one fan point.
struct FanTriangle {
    t: Triangle,
    q: vec2<f32>,
}

fn fan_triangle(f: Fan, local: u32, r: f32, prev: vec2<f32>) -> FanTriangle {
    let p = select(prev, f.v + f.oa * r, local == 0u);
    let q = fan_point(f, local + 1u, r);
    let ccw = f.phi >= 0.0;
    return FanTriangle(Triangle(f.v, select(q, p, ccw), select(p, q, ccw)), q);
}

// Triangle i of an end unit (0 or n: fan x's triangles, then fan y's).
fn end_triangle(u: Unit, i: u32, r: f32, prev: vec2<f32>) -> FanTriangle {
    var f = u.x;
    var local = i;
    if (i >= u.x.m) {
        f = u.y;
        local = i - u.x.m;
    }
    return fan_triangle(f, local, r, prev);
}

// Triangle 0 or 1 of a chord unit's quadrilateral.
fn quad_triangle(u: Unit, first: bool) -> Triangle {
    return Triangle(u.a - u.ma, select(u.b + u.mb, u.b - u.mb, first), select(u.a + u.ma, u.b + u.mb, first));
}

// The direction of a piece's first chord (its exact start tangent where that chord is empty).
fn first_direction(piece: StrokePiece, a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    let e = b - a;
    let l = length(e);
    return select(piece.t_start, e / l, l > 0.0);
}
