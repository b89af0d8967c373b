//! Twin of `shaders/stroke_shared.wgsl`.

use super::*;

/// The stroke kernels' fans (`Fan` in `shaders/stroke_shared.wgsl`).
#[derive(Clone, Copy, Debug)]
pub(super) struct Fan {
    pub(super) v: glam::Vec2,
    pub(super) oa: glam::Vec2,
    pub(super) ob: glam::Vec2,
    pub(super) phi: f32,
    pub(super) m: u32,
    pub(super) kind: u32,
}

/// `STROKE_PI` in `shaders/stroke_shared.wgsl`.
pub(super) const STROKE_PI: f32 = std::f32::consts::PI;

pub(super) fn no_fan() -> Fan {
    Fan {
        v: glam::Vec2::ZERO,
        oa: glam::Vec2::X,
        ob: glam::Vec2::X,
        phi: 0.0,
        m: 0,
        kind: FAN_NONE,
    }
}

pub(super) fn arc_step(sp: &StrokeParams, r: f32) -> f32 {
    if sp.arc_tolerance >= r {
        STROKE_PI
    } else {
        (2.0 * (1.0 - sp.arc_tolerance / r).acos()).max(1.0e-6)
    }
}

pub(super) fn turn_fan(
    sp: &StrokeParams,
    v: glam::Vec2,
    a: glam::Vec2,
    b: glam::Vec2,
    r: f32,
    join: u32,
    limit: f32,
    step: f32,
) -> Fan {
    use glam::Vec2;
    let cr = a.x * b.y - a.y * b.x;
    let dt = a.dot(b);
    let straight = dt > 0.0 && r * cr.abs() <= sp.sliver;
    let left = cr > 0.0 || (cr == 0.0 && dt < 0.0);
    let theta = cr.atan2(dt).abs();
    let (oa, ob) = if left {
        (Vec2::new(a.y, -a.x), Vec2::new(b.y, -b.x))
    } else {
        (Vec2::new(-a.y, a.x), Vec2::new(-b.y, b.x))
    };
    let phi = if left { theta } else { -theta };
    let ch = (0.5 * theta).cos();
    let miter = ch > 0.0 && 1.0 / ch <= limit;
    let mut kind = FAN_ARC;
    if join == JOIN_MITER {
        kind = if miter { FAN_TIP } else { FAN_BEVEL };
    }
    if join == JOIN_BEVEL {
        kind = FAN_BEVEL;
    }
    let arcs = ((theta / step).ceil() as u32).max(1);
    let m = match kind {
        FAN_ARC => arcs,
        FAN_TIP => 2,
        _ => 1,
    };
    Fan {
        v,
        oa,
        ob,
        phi,
        m: if straight { 0 } else { m },
        kind: if straight { FAN_NONE } else { kind },
    }
}

pub(super) fn cap_fan(v: glam::Vec2, u: glam::Vec2, cap: u32, arcs: u32) -> Fan {
    let oa = glam::Vec2::new(u.y, -u.x);
    let (m, kind) = match cap {
        CAP_ROUND => (arcs, FAN_ARC),
        CAP_SQUARE => (3, FAN_SQUARE),
        _ => (0, FAN_NONE),
    };
    Fan {
        v,
        oa,
        ob: -oa,
        phi: STROKE_PI,
        m,
        kind,
    }
}

pub(super) fn cap_arcs(step: f32) -> u32 {
    ((STROKE_PI / step).ceil() as u32).max(2)
}

pub(super) fn rotate2(v: glam::Vec2, angle: f32) -> glam::Vec2 {
    let (s, c) = (angle.sin(), angle.cos());
    glam::Vec2::new(v.x * c - v.y * s, v.x * s + v.y * c)
}

pub(super) fn fan_point(f: &Fan, j: u32, r: f32) -> glam::Vec2 {
    if j == f.m {
        return f.v + f.ob * r;
    }
    if j == 0 {
        return f.v + f.oa * r;
    }
    let ext = glam::Vec2::new(-f.oa.y, f.oa.x);
    match f.kind {
        FAN_TIP if j == 1 => f.v + (f.oa + f.ob) * (r / (1.0 + f.oa.dot(f.ob))),
        FAN_SQUARE if j == 1 || j == 2 => f.v + (if j == 1 { f.oa } else { f.ob } + ext) * r,
        _ => f.v + rotate2(f.oa, f.phi * j as f32 / f.m.max(1) as f32) * r,
    }
}

pub(super) fn fan_triangle(f: &Fan, i: u32, r: f32) -> [glam::Vec2; 3] {
    let (p, q) = (fan_point(f, i, r), fan_point(f, i + 1, r));
    if f.phi >= 0.0 {
        [f.v, p, q]
    } else {
        [f.v, q, p]
    }
}

/// `smooth_turn` of `shaders/stroke_shared.wgsl`.
pub(super) fn smooth_turn(
    sp: &StrokeParams,
    a: glam::Vec2,
    b: glam::Vec2,
    la: f32,
    lb: f32,
    r: f32,
) -> bool {
    let cr = (a.x * b.y - a.y * b.x).abs();
    let dt = a.dot(b);
    let shortest = la.min(lb);
    let ch = (0.5 * (1.0 + dt)).max(0.0).sqrt();
    dt > 0.0
        && r * cr / (1.0 + dt) <= shortest
        && r * cr <= shortest
        && r * (1.0 / ch - 1.0) <= sp.arc_tolerance
}

/// `Unit` of `shaders/stroke_shared.wgsl`: unit 0 (start cap, start wedge), chord `ui − 1`'s
/// quadrilateral and turn, or unit n (join to the next piece, end cap).
pub(super) struct Unit {
    pub(super) a: glam::Vec2,
    pub(super) b: glam::Vec2,
    pub(super) ma: glam::Vec2,
    pub(super) mb: glam::Vec2,
    pub(super) x: Fan,
    pub(super) y: Fan,
    pub(super) quad: u32,
    pub(super) len: u32,
    /// The state the next unit starts from: its chord's ends, direction and offset at its start.
    pub(super) next: UnitState,
}

/// The state a unit starts from (see [`Unit`]).
#[derive(Clone, Copy, Debug)]
pub(super) struct UnitState {
    pub(super) a: glam::Vec2,
    pub(super) b: glam::Vec2,
    pub(super) d: glam::Vec2,
    pub(super) m: glam::Vec2,
}

/// The stroke kernels' per-piece constants: the strip, the arc step and a cap's edges.
pub(super) struct PieceStrip<'a> {
    pub(super) positions: &'a [[f32; 4]],
    pub(super) piece: &'a StrokePiece,
    pub(super) first: u32,
    pub(super) n: u32,
    pub(super) step: f32,
    pub(super) arcs: u32,
}

impl<'a> PieceStrip<'a> {
    pub(super) fn new(
        sp: &StrokeParams,
        positions: &'a [[f32; 4]],
        piece: &'a StrokePiece,
        strip: DrawArgs,
    ) -> Self {
        let step = arc_step(sp, piece.radius);
        PieceStrip {
            positions,
            piece,
            first: strip.first_vertex,
            n: strip.vertex_count,
            step,
            arcs: cap_arcs(step),
        }
    }

    pub(super) fn at(&self, i: u32) -> glam::Vec2 {
        let p = self.positions[(self.first + i) as usize];
        glam::Vec2::new(p[0], p[1])
    }

    /// Unit 0's state: the first chord, its direction and its offset.
    pub(super) fn start(&self) -> UnitState {
        let (a, b) = (self.at(0), self.at(1));
        let e = b - a;
        let l = e.length();
        let d = if l > 0.0 {
            e / l
        } else {
            glam::Vec2::from(self.piece.t_start)
        };
        UnitState {
            a,
            b,
            d,
            m: glam::Vec2::new(-d.y, d.x) * self.piece.radius,
        }
    }
}

pub(super) fn make_unit(sp: &StrokeParams, s: &PieceStrip, ui: u32, st: UnitState) -> Unit {
    use glam::Vec2;
    let (piece, n) = (s.piece, s.n);
    let r = piece.radius;
    let cap = (piece.flags >> STROKE_CAP_SHIFT) & 3;
    let join = (piece.flags >> STROKE_JOIN_SHIFT) & 3;
    let (t_start, t_end, t_next) = (
        Vec2::from(piece.t_start),
        Vec2::from(piece.t_end),
        Vec2::from(piece.t_next),
    );
    let UnitState { a, b, d, m: ma } = st;
    let (start, end) = (ui == 0, ui >= n);
    let chord = !start && !end;
    let k = ui.max(1) - 1;
    let last = k + 2 >= n;
    let c = s.at((k + 2).min(n - 1));
    let e = c - b;
    let le = e.length();
    let next_d = if le > 0.0 && !last { e / le } else { d };
    let nd = Vec2::new(-d.y, d.x);
    let nn = Vec2::new(-next_d.y, next_d.x);
    let gentle = chord && !last && smooth_turn(sp, d, next_d, (b - a).length(), le, r);
    let mb = if gentle {
        (nd + nn) * (r / (1.0 + nd.dot(nn)))
    } else {
        nd * r
    };
    let next_m = if gentle { mb } else { nn * r };
    let turn = |v, from, to, j| turn_fan(sp, v, from, to, r, j, piece.miter_limit, s.step);
    let styled = piece.flags & STROKE_STYLED != 0;
    let (x, y) = if start {
        let cap_fan = if piece.flags & STROKE_START_CAP != 0 {
            cap_fan(a, -t_start, cap, s.arcs)
        } else {
            no_fan()
        };
        (cap_fan, turn(a, t_start, d, JOIN_ROUND))
    } else if end {
        let join_fan = if piece.flags & STROKE_JOIN_NEXT != 0 {
            turn(a, t_end, t_next, if styled { join } else { JOIN_ROUND })
        } else {
            no_fan()
        };
        let cap_fan = if piece.flags & STROKE_END_CAP != 0 {
            cap_fan(a, t_end, cap, s.arcs)
        } else {
            no_fan()
        };
        (join_fan, cap_fan)
    } else if gentle {
        (no_fan(), no_fan())
    } else {
        let to = if last { t_end } else { next_d };
        (no_fan(), turn(b, d, to, JOIN_ROUND))
    };
    let quad = if chord { 2 } else { 0 };
    let next = if chord {
        UnitState {
            a: b,
            b: c,
            d: next_d,
            m: next_m,
        }
    } else {
        st
    };
    Unit {
        a,
        b,
        ma,
        mb,
        x,
        y,
        quad,
        len: x.m + quad + y.m,
        next,
    }
}

pub(super) fn unit_triangle(u: &Unit, i: u32, r: f32) -> [glam::Vec2; 3] {
    let (qa, qb) = (u.x.m, u.x.m + u.quad);
    if i < qa {
        fan_triangle(&u.x, i, r)
    } else if i == qa && u.quad > 0 {
        [u.a - u.ma, u.b - u.mb, u.b + u.mb]
    } else if i < qb {
        [u.a - u.ma, u.b + u.mb, u.a + u.ma]
    } else {
        fan_triangle(&u.y, i - qb, r)
    }
}
