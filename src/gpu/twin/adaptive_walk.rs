//! Twin of `shaders/adaptive_walk.wgsl`.

use super::*;

pub(super) struct WalkCurve {
    pub(super) c: [Vec4; 4],
    pub(super) conic: bool,
}

/// `WalkPoint` in `shaders/adaptive_walk.wgsl`.
#[derive(Clone, Copy)]
pub(super) struct WalkPoint {
    pub(super) u: f32,
    pub(super) h: Vec4,
    pub(super) d: Vec4,
}

pub(super) fn walk_curve(b: Points, first: u32, n: u32) -> WalkCurve {
    let p = |i: u32| b.pt(first + i.min(n));
    let (p0, p1, p2, p3) = (p(0), p(1), p(2), p(3));
    let z = Vec4::ZERO;
    if p0.w == p1.w && p0.w == p2.w && p0.w == p3.w {
        let x = |q: Vec4| (q.xyz() / q.w).extend(1.0);
        let (x0, x1, x2, x3) = (x(p0), x(p1), x(p2), x(p3));
        let c = match n {
            1 => [x0, x1 - x0, z, z],
            2 => [x0, 2.0 * (x1 - x0), x0 - 2.0 * x1 + x2, z],
            _ => [
                x0,
                3.0 * (x1 - x0),
                3.0 * (x0 - 2.0 * x1 + x2),
                x3 - 3.0 * x2 + 3.0 * x1 - x0,
            ],
        };
        return WalkCurve { c, conic: false };
    }
    let c = if n == 1 {
        [p0, p1 - p0, z, z]
    } else {
        [p0, 2.0 * (p1 - p0), p0 - 2.0 * p1 + p2, z]
    };
    WalkCurve { c, conic: true }
}

pub(super) fn walk_at(c: &WalkCurve, u: f32) -> WalkPoint {
    let [c0, c1, c2, c3] = c.c;
    if c.conic {
        return WalkPoint {
            u,
            h: (c2 * u + c1) * u + c0,
            d: c2 * (2.0 * u) + c1,
        };
    }
    let x = ((c3 * u + c2) * u + c1) * u + c0;
    let d = (c3 * (3.0 * u) + 2.0 * c2) * u + c1;
    WalkPoint {
        u,
        h: x.xyz().extend(1.0),
        d: d.xyz().extend(0.0),
    }
}

pub(super) fn cubic_peak_over(a: f32, b: f32, c: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    let q = (a2 + 3.0 * b2).sqrt();
    let s = q + a;
    let k = a2 + b2 + a * q;
    let den = 2.0 * s * s * s * c;
    if den > 0.0 {
        k * k / den
    } else {
        0.0
    }
}

pub(super) fn walk_bound(c: &WalkCurve, a: &WalkPoint, b: &WalkPoint) -> f32 {
    let dt = b.u - a.u;
    if c.conic {
        let k1 = a.h + a.d * (0.5 * dt);
        let bad = !(a.h.w > 0.0 && k1.w > 0.0 && b.h.w > 0.0);
        let c0 = a.h.xyz() / a.h.w;
        let c1 = k1.xyz() / k1.w;
        let c2 = b.h.xyz() / b.h.w;
        let e = c2 - c0;
        let f = c1 - c0;
        let e2 = e.dot(e);
        let omega = k1.w / (a.h.w * b.h.w).sqrt();
        let line = omega / (1.0 + omega) * f.cross(e).length();
        let p1 = f.dot(e);
        let beyond = 2.0 * omega * (p1 - e2);
        let before = -2.0 * omega * p1;
        let over = if p1 >= 0.0 && p1 <= e2 {
            0.0
        } else {
            conic_overhang(beyond, -(beyond + e2), omega).max(conic_overhang(
                before,
                -before - e2,
                omega,
            ))
        };
        let (l, o) = (line / e2.sqrt(), over / e2.sqrt());
        let bound = (l * l + o * o).sqrt();
        return if bad {
            3.0e38
        } else if e2 > 0.0 {
            bound
        } else {
            segment_distance(c0, c2, c1)
        };
    }
    let da = a.d.xyz() * dt;
    let db = b.d.xyz() * dt;
    let e = b.h.xyz() - a.h.xyz();
    let d = (db - da) * 0.5;
    let t = c.c[3].xyz() * (dt * dt * dt);
    let e2 = e.dot(e);
    let monotone = da.dot(e) >= 0.0
        && db.dot(e) >= 0.0
        && (e - (da + db) * (1.0 / 3.0)).dot(e) >= 0.0
        && e2 > 0.0;
    let sq = e2.sqrt();
    let line = cubic_peak_over(d.cross(e).length(), 0.5 * t.cross(e).length(), sq);
    let full = cubic_peak_over(d.length(), 0.5 * t.length(), 1.0);
    if monotone {
        line
    } else if e2 > 0.0 {
        let p1 = da.dot(e) * (1.0 / 3.0);
        let p2 = e2 - db.dot(e) * (1.0 / 3.0);
        // The control points' overhang beyond the chord's ends (the convex hull).
        let over = 0.0f32.max((p1.max(p2) - e2).max(-p1.min(p2)));
        let (l, o) = (line, over / sq);
        full.min((l * l + o * o).sqrt())
    } else {
        full
    }
}

/// `quadratic_roots` of `shaders/adaptive_walk.wgsl`: 2 for each missing root.
pub(super) fn quadratic_roots(a: f32, b: f32, c: f32) -> [f32; 2] {
    let disc = b * b - 4.0 * a * c;
    let root = disc.max(0.0).sqrt();
    let q = -0.5 * (b + if b >= 0.0 { root } else { -root });
    if a == 0.0 {
        [if b != 0.0 { -c / b } else { 2.0 }, 2.0]
    } else if disc < 0.0 {
        [2.0; 2]
    } else {
        [q / a, if q != 0.0 { c / q } else { 2.0 }]
    }
}

pub(super) fn conic_overhang(n1: f32, n2: f32, omega: f32) -> f32 {
    let (w1, w2) = (2.0 * omega - 2.0, 2.0 - 2.0 * omega);
    let excess = |t: f32| {
        if (0.0..=1.0).contains(&t) {
            (n1 * t + n2 * t * t) / (1.0 + w1 * t + w2 * t * t)
        } else {
            0.0
        }
    };
    let [x, y] = quadratic_roots(n2 * w1 - n1 * w2, 2.0 * n2, n1);
    0.0f32.max(n1 + n2).max(excess(x).max(excess(y)))
}

pub(super) fn curvature_step(c: &WalkCurve, u: f32, limit: f32) -> f32 {
    let [c0, c1, c2, c3] = c.c;
    let (d1, d2) = if c.conic {
        let h = (c2 * u + c1) * u + c0;
        let d = c2 * (2.0 * u) + c1;
        let dd = c2 * 2.0;
        let inv = 1.0 / h.w;
        let x = h.xyz() * inv;
        let d1 = (d.xyz() - x * d.w) * inv;
        (d1, (dd.xyz() - d1 * (2.0 * d.w) - x * dd.w) * inv)
    } else {
        (
            ((c3 * (3.0 * u) + 2.0 * c2) * u + c1).xyz(),
            (c3 * (6.0 * u) + 2.0 * c2).xyz(),
        )
    };
    let k = d2.cross(d1).length();
    if k > 0.0 {
        (8.0 * WALK_TARGET * limit * d1.length() / k).sqrt()
    } else {
        1.0
    }
}

/// `try_at`, `try_chord` and `try_step` of `shaders/adaptive_walk.wgsl`: the closed forms, or
/// with `hull` (the hull builds' `WALK_HULL`) the control points of the piece.
pub(super) struct Tries<'a> {
    pub(super) b: Points<'a>,
    pub(super) c: WalkCurve,
    pub(super) piece: Piece,
    pub(super) hull: bool,
}

impl Tries<'_> {
    pub(super) fn at(&self, u: f32) -> WalkPoint {
        if self.hull {
            let x = self
                .b
                .point_at(self.piece.first_point, self.piece.degree, u);
            return WalkPoint {
                u,
                h: x.extend(1.0),
                d: Vec4::ZERO,
            };
        }
        walk_at(&self.c, u)
    }

    pub(super) fn chord(&self, a: &WalkPoint, ub: f32) -> (WalkPoint, f32) {
        if self.hull {
            let (first, n) = (self.piece.first_point, self.piece.degree);
            let (b, bound) = self.b.hull_chord(first, n, a.h.xyz(), a.u, ub);
            let b = WalkPoint {
                u: ub,
                h: b.extend(1.0),
                d: Vec4::ZERO,
            };
            return (b, bound);
        }
        let b = walk_at(&self.c, ub);
        let bound = walk_bound(&self.c, a, &b);
        (b, bound)
    }

    pub(super) fn step(&self, u: f32, limit: f32) -> f32 {
        if self.hull {
            return 1.0;
        }
        curvature_step(&self.c, u, limit)
    }
}

/// Twin of `walk_vertex` in `shaders/adaptive_walk.wgsl`: the output vertex at u, as
/// [`adaptive_walk_eval`] writes it.
pub(super) fn walk_vertex(points: Points, piece: &Piece, u: f32) -> [f32; 4] {
    let (h, _, _) = jet(points.0, piece.first_point, piece.degree, u);
    piece_vertex(piece, h)
}

/// Twin of `closed_vertex` in `shaders/adaptive_walk.wgsl`: a polynomial's vertex is the walk's
/// power-form point, a conic's by de Casteljau.
pub(super) fn closed_vertex(points: Points, piece: &Piece, conic: bool, a: &WalkPoint) -> [f32; 4] {
    if conic {
        walk_vertex(points, piece, a.u)
    } else {
        piece_vertex(piece, a.h)
    }
}

/// Twin of `piece_vertex` in `shaders/adaptive_shared.wgsl`: the output vertex of a piece from
/// its homogeneous value h, scaled and moved back by the piece's origin.
pub(super) fn piece_vertex(piece: &Piece, h: Vec4) -> [f32; 4] {
    let origin = Vec4::from_array(piece.origin);
    ((h.xyz() / h.w) * origin.w + origin.xyz())
        .extend(1.0)
        .to_array()
}

// The walk's tuning values, defined once in `crate::tolerance::walk` (the naga test checks
// `shaders/adaptive_walk.wgsl` against them), in f32 as the shader holds them.
pub(super) use crate::tolerance::walk::WALK_TRIES;
pub(super) const WALK_TARGET: f32 = crate::tolerance::walk::WALK_TARGET as f32;
pub(super) const WALK_LOW: f32 = crate::tolerance::walk::WALK_LOW as f32;
pub(super) const WALK_LOW_CONIC: f32 = crate::tolerance::walk::WALK_LOW_CONIC as f32;
pub(super) const WALK_DENSITY_CAP: f32 = crate::tolerance::walk::WALK_DENSITY_CAP as f32;
pub(super) const WALK_MIN_STEP: f32 = crate::tolerance::walk::WALK_MIN_STEP as f32;
/// f32's unit roundoff (`WALK_EPS` in the shader).
pub(super) const WALK_EPS: f32 = crate::tolerance::GPU_EPS as f32;

/// Twin of `adaptive_walk` in `shaders/adaptive_walk.wgsl`; `hull` for its hull builds,
/// `parameters` false for the closed forms' builds of frames for drawing (`WALK_PARAMETERS`
/// false: no parameter u stored).
pub fn adaptive_walk(b: &mut AdaptiveBuffers, p: u32, hull: bool, parameters: bool) {
    if p >= b.params.piece_count {
        return;
    }
    let i = p as usize;
    let piece = b.pieces[i];
    // The points apart from the outputs, as the kernel's bindings are.
    let points = std::mem::take(&mut b.points);
    let c = walk_curve(Points(&points), piece.first_point, piece.degree);
    let conic = c.conic && !hull;
    let t = Tries {
        b: Points(&points),
        c,
        piece,
        hull,
    };
    let limit = piece.limit * (1.0 - 1.0 / 1024.0) - 64.0 * WALK_EPS;
    let inv_limit = 1.0 / limit;
    let base = b.chord_offsets[i];
    let slots = (piece.uniform_chords + 1).min(b.params.cap);
    let mut a = t.at(0.0);
    let mut best = a;
    let mut best_s = 0.0f32;
    let mut have_best = false;
    let mut last_h = 0.0f32;
    let mut last_s = -1.0f32;
    let mut tries = 0u32;
    let mut density = -1.0f32;
    let mut chords = 0u32;
    let mut ok = limit > 0.0;
    let mut done = !ok;
    let g0 = t.step(0.0, limit);
    let mut step = 1.0f32.min(t.step(0.5 * g0.min(1.0), limit));
    let steps = (piece.uniform_chords.min(b.params.cap) + 1) * (WALK_TRIES + 2);
    if hull || parameters {
        b.tables[base as usize] = 0.0;
    }
    // The closed forms' builds write the vertices too (`closed_vertex`), each as its chord is
    // placed.
    let vertex_at = |a: &WalkPoint| closed_vertex(Points(&points), &piece, conic, a);
    if !hull {
        b.positions[base as usize] = vertex_at(&a);
    }
    let mut it = 0;
    while it < steps && !done {
        let ub = (a.u + step).min(1.0);
        let (bp, bound) = t.chord(&a, ub);
        let ratio = (bound * inv_limit).min(1.0e30);
        let s = ratio.max(1.0e-30).sqrt();
        let h = ub - a.u;
        let measured = last_s > 0.0 && ratio > 0.0 && last_h != h;
        // (T/ratio)^(1/2), or after another try of the chord the secant through both tries'
        // √ratio against the length.
        let mut f = WALK_TARGET.sqrt() / s;
        if measured {
            let g = 1.0 + (WALK_TARGET.sqrt() - s) * (1.0 - last_h / h) / (s - last_s);
            if g > 0.0 && s != last_s {
                f = g;
            }
        }
        last_h = h;
        last_s = s;
        let passed = ratio <= 1.0;
        if passed {
            best = bp;
            best_s = s;
        }
        have_best = have_best || passed;
        let accept = if passed {
            let low = if conic { WALK_LOW_CONIC } else { WALK_LOW };
            ub >= 1.0 || ratio >= low || tries >= WALK_TRIES
        } else {
            have_best
        };
        step = if passed {
            h * f.min(4.0)
        } else {
            h * if f >= 1.0 / 16.0 {
                f.min(0.9)
            } else {
                1.0 / 16.0
            }
        };
        ok = ok && (have_best || step >= WALK_MIN_STEP);
        tries += 1;
        if accept {
            chords += 1;
            ok = ok && chords <= piece.uniform_chords && chords < slots;
            let hb = best.u - a.u;
            let g = best_s / hb;
            let predicted = (2.0 * g - density).clamp(0.5 * g, 2.0 * g);
            let extrapolated = if density >= 0.0 {
                WALK_TARGET.sqrt() / predicted.max(1.0e-30)
            } else {
                hb
            };
            density = g;
            a = best;
            have_best = false;
            tries = 0;
            last_s = -1.0;
            let cap = if t.hull { 1.0 } else { WALK_DENSITY_CAP };
            step = (extrapolated * cap).min(t.step(a.u + 0.5 * hb, limit));
            let slot = (base + chords.min(slots - 1)) as usize;
            if hull || parameters {
                b.tables[slot] = a.u;
            }
            if !hull {
                b.positions[slot] = vertex_at(&a);
            }
        }
        done = !ok || a.u >= 1.0;
        it += 1;
    }
    ok = ok && a.u >= 1.0;
    let uniform_count = piece.uniform_chords + 1;
    let over = uniform_count > b.params.cap;
    let fallback = if over {
        STATUS_UNIFORM | STATUS_OVER_CAP
    } else {
        STATUS_UNIFORM
    };
    let walked = if hull {
        STATUS_WALK
    } else {
        STATUS_WALK | STATUS_PLACED
    };
    b.status[i] = if ok { walked } else { fallback };
    let count = if ok {
        chords + 1
    } else if over {
        b.params.cap
    } else {
        uniform_count
    };
    b.counts[i] = count;
    b.draws[i] = DrawArgs {
        vertex_count: count,
        instance_count: 1,
        first_vertex: base,
        first_instance: 0,
    };
    b.points = points;
}
