//! CPU twins of the WGSL kernels, in f32, written to be read line by line beside
//! `shaders/*.wgsl`. Each public function has the name of its kernel's entry point and computes
//! what one invocation writes; [`run`] applies a kernel to a whole batch.

// The twins keep the kernels' index loops and argument lists so that they read line by line
// against the WGSL; clippy's iterator and argument-count advice would break that.
#![allow(
    clippy::needless_range_loop,
    clippy::too_many_arguments,
    clippy::manual_div_ceil
)]

use super::batch::Batch;
use super::layout::*;
use super::uniform::ChunkData;
use super::Kernel;
use crate::cpu::bernstein::stirling_table;
use glam::{Vec3, Vec4, Vec4Swizzles};

/// Buffers of one dispatch, as the kernels see them.
pub struct Bindings<'a> {
    /// `params`.
    pub params: Params,
    /// `segments`.
    pub segments: &'a [SegmentRecord],
    /// `points`.
    pub points: &'a [[f32; 4]],
    /// `explicit_u`.
    pub explicit_u: &'a [f32],
    /// `stirling`, row-major 32 × 32.
    pub stirling: &'a [f32],
}

/// `positions` and `attributes`, written by the twins.
pub struct Outputs<'a> {
    /// `positions`.
    pub positions: &'a mut [[f32; 4]],
    /// `attributes` (may be empty when none are requested).
    pub attributes: &'a mut [VertexAttributes],
}

fn mix(a: Vec4, b: Vec4, u: f32) -> Vec4 {
    a * (1.0 - u) + b * u
}

impl Bindings<'_> {
    fn point(&self, i: u32) -> Vec4 {
        Vec4::from_array(self.points[i as usize])
    }

    fn find_segment(&self, v: u32) -> u32 {
        if let Some(s) = v.checked_div(self.params.equal_count) {
            return s.min(self.params.segment_count - 1);
        }
        let mut lo = 0u32;
        let mut hi = self.params.segment_count;
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.segments[mid as usize].out_offset <= v {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    fn vertex_u(&self, v: u32, k: u32, count: u32) -> f32 {
        if self.params.flags & FLAG_EXPLICIT_U != 0 {
            return self.explicit_u[v as usize];
        }
        if k + 1 >= count {
            return 1.0;
        }
        k as f32 / (count - 1) as f32
    }
}

fn write_vertex(
    b: &Bindings,
    out: &mut Outputs,
    v: u32,
    seg: &SegmentRecord,
    u: f32,
    h: Vec4,
    h1: Vec4,
    h2: Vec4,
) {
    let x = h.xyz() / h.w;
    out.positions[v as usize] = x.extend(1.0).to_array();
    if b.params.attributes == 0 {
        return;
    }
    let s = 1.0 / (seg.t1 - seg.t0);
    let d1u = (h1.xyz() - x * h1.w) / h.w;
    let d2u = (h2.xyz() - 2.0 * d1u * h1.w - x * h2.w) / h.w;
    let d1 = d1u * s;
    let d2 = d2u * (s * s);
    let t = seg.t0 * (1.0 - u) + seg.t1 * u;
    let speed = d1.length();
    let mut normal = Vec3::ZERO;
    let mut curvature = 0.0;
    if speed > 0.0 {
        let tangent = d1 / speed;
        if seg.flags & FLAG_3D == 0 {
            normal = Vec3::new(-tangent.y, tangent.x, 0.0);
            curvature = (d1.x * d2.y - d1.y * d2.x) / (speed * speed * speed);
        } else {
            curvature = d1.cross(d2).length() / (speed * speed * speed);
            let perp = d2 - d2.dot(tangent) * tangent;
            if perp.length() > 0.0 {
                normal = perp.normalize();
            }
        }
    }
    out.attributes[v as usize] = VertexAttributes {
        tangent_t: d1.extend(t).to_array(),
        normal_curvature: normal.extend(curvature).to_array(),
    };
}

/// Twin of `jet` in `shaders/shared.wgsl`: the homogeneous point and its first two
/// u-derivatives by de Casteljau.
pub fn jet(points: &[[f32; 4]], first: u32, n: u32, u: f32) -> (Vec4, Vec4, Vec4) {
    if n <= 3 {
        return jet_small(points, first, n, u);
    }
    jet_general(points, first, n, u)
}

/// Twin of `jet_small` in `shaders/shared.wgsl` (degrees 1–3 in straight-line code).
pub fn jet_small(points: &[[f32; 4]], first: u32, n: u32, u: f32) -> (Vec4, Vec4, Vec4) {
    let nf = n as f32;
    let p = |i: u32| Vec4::from_array(points[(first + i) as usize]);
    let (p0, p1) = (p(0), p(1));
    if n == 1 {
        return (mix(p0, p1, u), nf * (p1 - p0), Vec4::ZERO);
    }
    let p2 = p(2);
    if n == 2 {
        let a = mix(p0, p1, u);
        let b = mix(p1, p2, u);
        return (
            mix(a, b, u),
            nf * (b - a),
            nf * (nf - 1.0) * (p0 - 2.0 * p1 + p2),
        );
    }
    let p3 = p(3);
    let a = mix(p0, p1, u);
    let b = mix(p1, p2, u);
    let c = mix(p2, p3, u);
    let d = mix(a, b, u);
    let e = mix(b, c, u);
    (
        mix(d, e, u),
        nf * (e - d),
        nf * (nf - 1.0) * (a - 2.0 * b + c),
    )
}

/// Twin of `jet_general` in `shaders/shared.wgsl`.
pub fn jet_general(points: &[[f32; 4]], first: u32, n: u32, u: f32) -> (Vec4, Vec4, Vec4) {
    let mut w = [Vec4::ZERO; MAX_POINTS as usize];
    for i in 0..=n {
        w[i as usize] = Vec4::from_array(points[(first + i) as usize]);
    }
    let nf = n as f32;
    let mut h1 = Vec4::ZERO;
    let mut h2 = Vec4::ZERO;
    for j in 0..=n {
        let m = n - j;
        if m == 2 {
            h2 = nf * (nf - 1.0) * (w[0] - 2.0 * w[1] + w[2]);
        }
        if m == 1 {
            h1 = nf * (w[1] - w[0]);
        }
        if m == 0 {
            break;
        }
        for i in 0..m as usize {
            w[i] = mix(w[i], w[i + 1], u);
        }
    }
    (w[0], h1, h2)
}

/// Twin of `de_casteljau` in `shaders/de_casteljau.wgsl`.
pub fn de_casteljau(b: &Bindings, out: &mut Outputs, v: u32) {
    if v >= b.params.vertex_count {
        return;
    }
    let seg = b.segments[b.find_segment(v) as usize];
    let u = b.vertex_u(v, v - seg.out_offset, seg.out_count);
    let (h, h1, h2) = jet(b.points, seg.first_point, seg.degree, u);
    write_vertex(b, out, v, &seg, u, h, h1, h2);
}

fn difference(b: &Bindings, first: u32, i: u32, order: u32) -> Vec4 {
    let p0 = b.point(first + i);
    if order == 0 {
        return p0;
    }
    let p1 = b.point(first + i + 1);
    if order == 1 {
        return p1 - p0;
    }
    b.point(first + i + 2) - 2.0 * p1 + p0
}

fn nested_sum(b: &Bindings, first: u32, m: u32, order: u32, u: f32) -> Vec4 {
    let mf = m as f32;
    if u <= 0.5 {
        let s = u / (1.0 - u);
        let mut acc = difference(b, first, m, order);
        let mut binom = 1.0f32;
        for k in 0..m {
            let i = m - 1 - k;
            binom = binom * (i + 1) as f32 / (m - i) as f32;
            acc = acc * s + binom * difference(b, first, i, order);
        }
        return acc * (1.0 - u).powf(mf);
    }
    let s = (1.0 - u) / u;
    let mut acc = difference(b, first, 0, order);
    let mut binom = 1.0f32;
    for i in 1..=m {
        binom = binom * (m - i + 1) as f32 / i as f32;
        acc = acc * s + binom * difference(b, first, i, order);
    }
    acc * u.powf(mf)
}

/// Twin of `horner` in `shaders/horner.wgsl`.
pub fn horner(b: &Bindings, out: &mut Outputs, v: u32) {
    if v >= b.params.vertex_count {
        return;
    }
    let seg = b.segments[b.find_segment(v) as usize];
    let u = b.vertex_u(v, v - seg.out_offset, seg.out_count);
    let n = seg.degree;
    let nf = n as f32;
    let h = nested_sum(b, seg.first_point, n, 0, u);
    let mut h1 = Vec4::ZERO;
    let mut h2 = Vec4::ZERO;
    if b.params.attributes != 0 {
        h1 = nf * nested_sum(b, seg.first_point, n - 1, 1, u);
        if n >= 2 {
            h2 = nf * (nf - 1.0) * nested_sum(b, seg.first_point, n - 2, 2, u);
        }
    }
    write_vertex(b, out, v, &seg, u, h, h1, h2);
}

/// The point at u of the curve moved by −c, by de Casteljau.
fn direct(b: &Bindings, first: u32, n: u32, u: f32, c: Vec3) -> Vec4 {
    let mut w = [Vec4::ZERO; MAX_POINTS as usize];
    for i in 0..=n {
        w[i as usize] = translated(b.point(first + i), c);
    }
    for j in 1..=n {
        for i in 0..=(n - j) as usize {
            w[i] = mix(w[i], w[i + 1], u);
        }
    }
    w[0]
}

/// Homogeneous point p moved by −c: (p.xyz − p.w·c, p.w).
fn translated(p: Vec4, c: Vec3) -> Vec4 {
    (p.xyz() - p.w * c).extend(p.w)
}

/// The Cartesian point of h (the curve moved by −c), moved back by c; w = 1 for a segment whose
/// weights are all 1.
fn moved_back(seg: &SegmentRecord, h: Vec4, c: Vec3) -> Vec3 {
    let x = if seg.flags & FLAG_UNIT_WEIGHTS != 0 {
        h.xyz()
    } else {
        h.xyz() / h.w
    };
    x + c
}

/// Vertex v at x.
fn write_position(b: &Bindings, out: &mut Outputs, v: u32, seg: &SegmentRecord, u: f32, x: Vec3) {
    out.positions[v as usize] = x.extend(1.0).to_array();
    if b.params.attributes & ATTR_T != 0 {
        out.attributes[v as usize] = VertexAttributes {
            tangent_t: [0.0, 0.0, 0.0, seg.t0 * (1.0 - u) + seg.t1 * u],
            normal_curvature: [0.0; 4],
        };
    }
}

/// Twin of `grid_u` in `shaders/forward_differencing.wgsl`: k/steps rounded once, 1 at the end.
fn grid_u(k: u32, steps: u32) -> f32 {
    if k >= steps {
        1.0
    } else {
        k as f32 / steps as f32
    }
}

/// Twin of `forward_differencing` in `shaders/forward_differencing.wgsl`.
pub fn forward_differencing(b: &Bindings, out: &mut Outputs, v: u32) {
    if v >= b.params.vertex_count {
        return;
    }
    let seg = b.segments[b.find_segment(v) as usize];
    let k = v - seg.out_offset;
    let n = seg.degree;
    let steps = seg.out_count.max(2) - 1;
    let h = 1.0 / steps as f32;
    // The walk runs on the curve moved by its first control point c.
    let first = b.point(seg.first_point);
    let c = first.xyz() / first.w;
    if steps < n {
        let u = grid_u(k, steps);
        let p = direct(b, seg.first_point, n, u, c);
        write_position(b, out, v, &seg, u, moved_back(&seg, p, c));
        return;
    }
    let chunk = if seg.chunk != 0 {
        seg.chunk
    } else {
        b.params.chunk
    };
    if k % chunk != 0 {
        return;
    }
    let walk = (chunk - 1).min(steps - k);
    let u0 = grid_u(k, steps);
    let nu = n as usize;
    let mut w = [Vec4::ZERO; MAX_POINTS as usize];
    let mut e = [Vec4::ZERO; MAX_POINTS as usize];
    for i in 0..=nu {
        w[i] = translated(b.point(seg.first_point + i as u32), c);
    }
    let use_right = u0 < 0.5;
    for j in 0..=nu {
        if use_right {
            e[nu - j] = w[nu - j];
        } else {
            e[j] = w[0];
        }
        for i in 0..nu - j {
            w[i] = mix(w[i], w[i + 1], u0);
        }
    }
    if !use_right {
        for i in 0..(nu + 1) / 2 {
            e.swap(i, nu - i);
        }
    }
    let sigma = if use_right { h / (1.0 - u0) } else { -h / u0 };
    let mut binom = 1.0f32;
    let mut sigma_m = 1.0f32;
    for m in 0..=nu {
        w[m] = binom * sigma_m * e[0];
        for i in 0..nu - m {
            e[i] = e[i + 1] - e[i];
        }
        binom = binom * (nu - m) as f32 / (m + 1) as f32;
        sigma_m *= sigma;
    }
    let kmax = n.min(walk) as usize;
    let mut d = [Vec4::ZERO; MAX_POINTS as usize];
    for q in 0..=kmax {
        let mut acc = Vec4::ZERO;
        for (m, wm) in w.iter().enumerate().take(nu + 1).skip(q) {
            acc += *wm * b.stirling[m * MAX_POINTS as usize + q];
        }
        d[q] = acc;
    }
    let last = translated(b.point(seg.first_point + n), c);
    for s in 0..=walk {
        let u = grid_u(k + s, steps);
        let x = if k + s >= steps { last } else { d[0] };
        write_position(b, out, v + s, &seg, u, moved_back(&seg, x, c));
        for q in 0..kmax {
            d[q] += d[q + 1];
        }
    }
}

/// Twin of `fill` in `shaders/fill.wgsl`.
pub fn fill(b: &Bindings, out: &mut Outputs, v: u32) {
    if v >= b.params.vertex_count {
        return;
    }
    out.positions[v as usize] = [v as f32, 0.0, 0.0, 1.0];
}

/// The `stirling` binding's contents.
pub fn stirling_f32() -> Vec<f32> {
    let t = stirling_table();
    (0..MAX_POINTS as usize)
        .flat_map(|m| (0..MAX_POINTS as usize).map(move |k| t[m][k] as f32))
        .collect()
}

/// Run a kernel's twin over every invocation of a batch.
///
/// # Panics
/// For the adaptive and scan kernels, which take other buffers: see [`flatten`].
pub fn run(kernel: Kernel, batch: &Batch) -> ChunkData {
    let table = stirling_f32();
    let b = Bindings {
        params: batch.params,
        segments: &batch.records,
        points: &batch.points,
        explicit_u: &batch.explicit_u,
        stirling: &table,
    };
    let n = batch.params.vertex_count as usize;
    let mut positions = vec![[0.0f32; 4]; n];
    let mut attributes =
        vec![VertexAttributes::default(); if batch.params.attributes != 0 { n } else { 0 }];
    let mut out = Outputs {
        positions: &mut positions,
        attributes: &mut attributes,
    };
    let f = match kernel {
        Kernel::DeCasteljau => de_casteljau,
        Kernel::Horner => horner,
        Kernel::ForwardDifferencing => forward_differencing,
        Kernel::Fill => fill,
        other => panic!(
            "{} is not a uniform-sampling kernel; see twin::flatten",
            other.entry_point()
        ),
    };
    for v in 0..n as u32 {
        f(&b, &mut out, v);
    }
    ChunkData {
        positions,
        attributes,
    }
}

/// Buffers of the adaptive kernels (group 1 of `shaders/adaptive_shared.wgsl`).
pub struct AdaptiveBuffers {
    /// `ap`.
    pub params: AdaptiveParams,
    /// `pieces`.
    pub pieces: Vec<Piece>,
    /// `points` (group 0).
    pub points: Vec<[f32; 4]>,
    /// `counts`.
    pub counts: Vec<u32>,
    /// `offsets`.
    pub offsets: Vec<u32>,
    /// `tables`.
    pub tables: Vec<f32>,
    /// `status`.
    pub status: Vec<u32>,
    /// `draws`.
    pub draws: Vec<DrawArgs>,
    /// `chord_offsets`.
    pub chord_offsets: Vec<u32>,
    /// `dispatch`.
    pub dispatch: [u32; 4],
    /// `positions` (group 0).
    pub positions: Vec<[f32; 4]>,
}

impl AdaptiveBuffers {
    fn jet(&self, first: u32, n: u32, u: f32) -> (Vec4, Vec4, Vec4) {
        jet(&self.points, first, n, u)
    }
}

/// The `points` binding, for the helpers of `shaders/adaptive_shared.wgsl`.
#[derive(Clone, Copy)]
struct Points<'a>(&'a [[f32; 4]]);

impl Points<'_> {
    fn pt(&self, i: u32) -> Vec4 {
        Vec4::from_array(self.0[i as usize])
    }

    /// Twin of `point_at` in `shaders/adaptive_shared.wgsl`.
    fn point_at(&self, first: u32, n: u32, u: f32) -> Vec3 {
        let (h, _, _) = jet(self.0, first, n, u);
        h.xyz() / h.w
    }

    /// The control points over [sa, sb] of a piece of degree ≤ 3 as blossom values
    /// (`hull_chord_small` in `shaders/adaptive_shared.wgsl`).
    fn part_points_small(&self, first: u32, n: u32, sa: f32, sb: f32) -> [Vec4; 4] {
        let p = |i: u32| self.pt(first + i.min(n));
        let (p0, p1, p2, p3) = (p(0), p(1), p(2), p(3));
        match n {
            1 => {
                let (q0, q3) = (mix(p0, p1, sa), mix(p0, p1, sb));
                [q0, q0, q3, q3]
            }
            2 => {
                let (a0, a1) = (mix(p0, p1, sa), mix(p1, p2, sa));
                let (b0, b1) = (mix(p0, p1, sb), mix(p1, p2, sb));
                let q1 = mix(a0, a1, sb);
                [mix(a0, a1, sa), q1, q1, mix(b0, b1, sb)]
            }
            _ => {
                let (a0, a1, a2) = (mix(p0, p1, sa), mix(p1, p2, sa), mix(p2, p3, sa));
                let (b0, b1, b2) = (mix(p0, p1, sb), mix(p1, p2, sb), mix(p2, p3, sb));
                let (aa0, aa1) = (mix(a0, a1, sa), mix(a1, a2, sa));
                let (bb0, bb1) = (mix(b0, b1, sb), mix(b1, b2, sb));
                [
                    mix(aa0, aa1, sa),
                    mix(aa0, aa1, sb),
                    mix(bb0, bb1, sa),
                    mix(bb0, bb1, sb),
                ]
            }
        }
    }

    /// Twin of `hull_chord` in `shaders/adaptive_shared.wgsl`: for the chord from `a` (the point
    /// at sa) to the point at sb, that point and the largest distance from the control points of
    /// the piece over [sa, sb] to the chord, or 3e38 where one of them has a weight ≤ 0.
    fn hull_chord(&self, first: u32, n: u32, a: Vec3, sa: f32, sb: f32) -> (Vec3, f32) {
        let mut w = [Vec4::ZERO; MAX_POINTS as usize];
        let points = if n <= 3 {
            w[..4].copy_from_slice(&self.part_points_small(first, n, sa, sb));
            3
        } else {
            for i in 0..=n {
                w[i as usize] = self.pt(first + i);
            }
            for j in 0..n {
                let m = n - j;
                for i in 0..m as usize {
                    w[i] = mix(w[i], w[i + 1], sa);
                }
            }
            let tau = if sa < 1.0 {
                (sb - sa) / (1.0 - sa)
            } else {
                1.0
            };
            for j in 1..=n as usize {
                for i in (j..=n as usize).rev() {
                    w[i] = mix(w[i - 1], w[i], tau);
                }
            }
            n as usize
        };
        let b = w[points].xyz() / w[points].w;
        let e = b - a;
        let e2 = e.dot(e);
        let inv_e2 = if e2 > 0.0 { 1.0 / e2 } else { 0.0 };
        let mut t = HullTerms::default();
        for (i, &h) in w[..=points].iter().enumerate() {
            let f = if i == 0 || i == points {
                0.0
            } else if n <= 3 {
                // `hull_chord_small`: a cubic's inner points; lower degrees count as ends.
                if n == 3 {
                    3.0
                } else {
                    0.0
                }
            } else {
                (n * (n - 1)) as f32 / (i as u32 * (n - i as u32)).max(1) as f32
            };
            t.add(h, f, a, e, e2, inv_e2);
        }
        (b, t.bound(e2, inv_e2))
    }
}

/// Twin of `HullTerms`, `hull_add` and `hull_bound` in `shaders/adaptive_shared.wgsl`.
struct HullTerms {
    segment2: f32,
    line2: f32,
    ends: f32,
    beyond: f32,
    w_min: f32,
    bad: bool,
}

impl Default for HullTerms {
    fn default() -> Self {
        HullTerms {
            segment2: 0.0,
            line2: 0.0,
            ends: 0.0,
            beyond: 0.0,
            w_min: 3.0e38,
            bad: false,
        }
    }
}

impl HullTerms {
    fn add(&mut self, h: Vec4, f: f32, a: Vec3, e: Vec3, e2: f32, inv_e2: f32) {
        let q = h.xyz() / h.w - a;
        let along = q.dot(e);
        let r = q - e * (along * inv_e2);
        let r2 = r.dot(r);
        let past = (along - e2).max(-along).max(0.0);
        let g = f * h.w;
        self.segment2 = self.segment2.max(r2 + past * past * inv_e2);
        self.beyond = self.beyond.max(past);
        self.ends += if f == 0.0 { r2.sqrt() } else { 0.0 };
        self.line2 = self.line2.max(g * g * r2);
        self.w_min = self.w_min.min(h.w);
        self.bad = self.bad || h.w <= 0.0;
    }

    fn bound(&self, e2: f32, inv_e2: f32) -> f32 {
        let segment = self.segment2.sqrt();
        let l = self.ends + 0.25 * self.line2.sqrt() / self.w_min;
        let o = self.beyond * inv_e2.sqrt();
        let tight = (l * l + o * o).sqrt();
        if self.bad {
            3.0e38
        } else if e2 > 0.0 && tight < segment {
            tight
        } else {
            segment
        }
    }
}

fn segment_distance(a: Vec3, b: Vec3, q: Vec3) -> f32 {
    let e = b - a;
    let l2 = e.dot(e);
    let s = if l2 > 0.0 {
        ((q - a).dot(e) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + e * s - q).length()
}

struct WalkCurve {
    c: [Vec4; 4],
    conic: bool,
}

/// `WalkPoint` in `shaders/adaptive_walk.wgsl`.
#[derive(Clone, Copy)]
struct WalkPoint {
    u: f32,
    h: Vec4,
    d: Vec4,
}

fn walk_curve(b: Points, first: u32, n: u32) -> WalkCurve {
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

fn walk_at(c: &WalkCurve, u: f32) -> WalkPoint {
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

fn cubic_peak_over(a: f32, b: f32, c: f32) -> f32 {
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

fn walk_bound(c: &WalkCurve, a: &WalkPoint, b: &WalkPoint) -> f32 {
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
fn quadratic_roots(a: f32, b: f32, c: f32) -> [f32; 2] {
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

fn conic_overhang(n1: f32, n2: f32, omega: f32) -> f32 {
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

fn curvature_step(c: &WalkCurve, u: f32, limit: f32) -> f32 {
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
struct Tries<'a> {
    b: Points<'a>,
    c: WalkCurve,
    piece: Piece,
    hull: bool,
}

impl Tries<'_> {
    fn at(&self, u: f32) -> WalkPoint {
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

    fn chord(&self, a: &WalkPoint, ub: f32) -> (WalkPoint, f32) {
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

    fn step(&self, u: f32, limit: f32) -> f32 {
        if self.hull {
            return 1.0;
        }
        curvature_step(&self.c, u, limit)
    }
}

/// Twin of `walk_vertex` in `shaders/adaptive_walk.wgsl`: the output vertex at u, as
/// [`adaptive_walk_eval`] writes it.
fn walk_vertex(points: Points, piece: &Piece, u: f32) -> [f32; 4] {
    let (h, _, _) = jet(points.0, piece.first_point, piece.degree, u);
    piece_vertex(piece, h)
}

/// Twin of `closed_vertex` in `shaders/adaptive_walk.wgsl`: a polynomial's vertex is the walk's
/// power-form point, a conic's by de Casteljau.
fn closed_vertex(points: Points, piece: &Piece, conic: bool, a: &WalkPoint) -> [f32; 4] {
    if conic {
        walk_vertex(points, piece, a.u)
    } else {
        piece_vertex(piece, a.h)
    }
}

/// Twin of `piece_vertex` in `shaders/adaptive_shared.wgsl`: the output vertex of a piece from
/// its homogeneous value h, scaled and moved back by the piece's origin.
fn piece_vertex(piece: &Piece, h: Vec4) -> [f32; 4] {
    let origin = Vec4::from_array(piece.origin);
    ((h.xyz() / h.w) * origin.w + origin.xyz())
        .extend(1.0)
        .to_array()
}

// The walk's tuning values, defined once in `crate::tolerance::walk` (the naga test checks
// `shaders/adaptive_walk.wgsl` against them), in f32 as the shader holds them.
use crate::tolerance::walk::WALK_TRIES;
const WALK_TARGET: f32 = crate::tolerance::walk::WALK_TARGET as f32;
const WALK_LOW: f32 = crate::tolerance::walk::WALK_LOW as f32;
const WALK_LOW_CONIC: f32 = crate::tolerance::walk::WALK_LOW_CONIC as f32;
const WALK_DENSITY_CAP: f32 = crate::tolerance::walk::WALK_DENSITY_CAP as f32;
const WALK_MIN_STEP: f32 = crate::tolerance::walk::WALK_MIN_STEP as f32;
/// f32's unit roundoff (`WALK_EPS` in the shader).
const WALK_EPS: f32 = crate::tolerance::GPU_EPS as f32;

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

/// Twin of `scan_block` and `scan_add` together: the exclusive prefix sum of `data`.
pub fn scan(data: &mut [u32]) {
    let mut acc = 0u32;
    for x in data.iter_mut() {
        let v = *x;
        *x = acc;
        acc = acc.wrapping_add(v);
    }
}

/// Twin of `adaptive_ranges` in `shaders/adaptive_ranges.wgsl`.
pub fn adaptive_ranges(b: &mut AdaptiveBuffers, p: u32) {
    if p + 1 != b.params.piece_count {
        return;
    }
    let i = p as usize;
    let total = b.offsets[i] + b.counts[i];
    let groups = 1u32.max(total.div_ceil(64));
    let x = groups.min(65535);
    b.dispatch = [total, x, groups.div_ceil(x), 1];
}

/// Twin of `adaptive_eval` in `shaders/adaptive_eval.wgsl` (positions only).
pub fn adaptive_eval(b: &mut AdaptiveBuffers, v: u32) {
    if v >= b.dispatch[0] {
        return;
    }
    let (mut lo, mut hi) = (0u32, b.params.piece_count);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if b.offsets[mid as usize] <= v {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let p = lo as usize;
    let piece = b.pieces[p];
    let chords = b.counts[p] - 1;
    let k = v - b.offsets[p];
    let out = (b.chord_offsets[p] + k) as usize;
    let walked = b.status[p] & STATUS_WALK != 0;
    let u = if walked {
        b.tables[(b.chord_offsets[p] + k.min(chords)) as usize]
    } else if k >= chords {
        1.0
    } else {
        k as f32 / chords.max(1) as f32
    };
    let (h, _, _) = b.jet(piece.first_point, piece.degree, u);
    b.positions[out] = piece_vertex(&piece, h);
}

/// Fresh buffers of one batch, with `tables` of `table_len` floats.
fn batch_buffers(
    params: AdaptiveParams,
    pieces: Vec<Piece>,
    points: Vec<[f32; 4]>,
    chord_offsets: Vec<u32>,
    table_len: usize,
) -> AdaptiveBuffers {
    let n = pieces.len();
    AdaptiveBuffers {
        params,
        pieces,
        points,
        counts: vec![0; n],
        offsets: vec![0; n],
        tables: vec![0.0; table_len],
        status: vec![0; n],
        draws: vec![DrawArgs::default(); n],
        chord_offsets,
        dispatch: [0; 4],
        positions: vec![[0.0; 4]; table_len],
    }
}

/// Each piece's first slot (exclusive prefix sum of `slots`) and the total, as the engine
/// uploads `chord_offsets`.
fn exclusive_prefix(pieces: &[Piece], slots: impl Fn(&Piece) -> u32) -> (Vec<u32>, u32) {
    let mut acc = 0u32;
    let offsets = pieces
        .iter()
        .map(|p| {
            let first = acc;
            acc = acc.saturating_add(slots(p));
            first
        })
        .collect();
    (offsets, acc)
}

/// After the counts: the scan and the ranges (`adaptive_eval`'s search and dispatch).
fn scan_and_ranges(b: &mut AdaptiveBuffers) {
    b.offsets = b.counts.clone();
    scan(&mut b.offsets);
    for p in 0..b.pieces.len() as u32 {
        adaptive_ranges(b, p);
    }
}

/// Run the adaptive twins over a batch of pieces packed as for the GPU — the sequence the engine
/// records — with the closed forms' walk, or with `hull` the hull builds' (pieces with no closed
/// form). A batch with a piece of more than four control points is then scanned and evaluated
/// vertex by vertex (`adaptive_eval`), the others piece by piece (`adaptive_walk_eval`, which
/// takes only the pieces whose vertices the walk did not write); both give the same vertices,
/// each piece's from its slot `chord_offsets[p]`.
pub fn flatten_walk(
    params: AdaptiveParams,
    pieces: Vec<Piece>,
    points: Vec<[f32; 4]>,
    hull: bool,
) -> AdaptiveBuffers {
    let n = pieces.len();
    let (chord_offsets, acc) =
        exclusive_prefix(&pieces, |p| (p.uniform_chords + 1).min(params.cap));
    let mut b = batch_buffers(params, pieces, points, chord_offsets, acc.max(1) as usize);
    for p in 0..n as u32 {
        adaptive_walk(&mut b, p, hull, true);
    }
    if b.pieces.iter().any(|p| p.degree > 3) {
        scan_and_ranges(&mut b);
        for v in 0..b.dispatch[0] {
            adaptive_eval(&mut b, v);
        }
        return b;
    }
    for p in 0..n as u32 {
        adaptive_walk_eval(&mut b, p);
    }
    b
}

/// Twin of `adaptive_walk_eval` in `shaders/adaptive_walk_eval.wgsl` (positions only).
pub fn adaptive_walk_eval(b: &mut AdaptiveBuffers, p: u32) {
    if p >= b.params.piece_count {
        return;
    }
    let i = p as usize;
    let piece = b.pieces[i];
    let count = b.counts[i];
    let chords = count - 1;
    let base = b.chord_offsets[i];
    let walked = b.status[i] & STATUS_WALK != 0;
    // Positions only: the walk wrote a placed piece's vertices.
    if b.status[i] & STATUS_PLACED != 0 {
        return;
    }
    for k in 0..count {
        let uniform_u = if k >= chords {
            1.0
        } else {
            k as f32 / chords.max(1) as f32
        };
        let u = if walked {
            b.tables[(base + k.min(chords)) as usize]
        } else {
            uniform_u
        };
        let (h, _, _) = b.jet(piece.first_point, piece.degree, u);
        b.positions[(base + k) as usize] = piece_vertex(&piece, h);
    }
}

/// Twin of `fan_args` in `shaders/fan_args.wgsl`: triangle-fan draw arguments per piece.
pub fn fan_args(strips: &[DrawArgs]) -> Vec<DrawArgs> {
    strips
        .iter()
        .map(|s| DrawArgs {
            vertex_count: 3 * s.vertex_count.saturating_sub(1),
            instance_count: s.instance_count,
            first_vertex: 3 * s.first_vertex,
            first_instance: 0,
        })
        .collect()
}

/// The stroke kernels' fans (`Fan` in `shaders/stroke_shared.wgsl`).
#[derive(Clone, Copy, Debug)]
struct Fan {
    v: glam::Vec2,
    oa: glam::Vec2,
    ob: glam::Vec2,
    phi: f32,
    m: u32,
    kind: u32,
}

use super::layout::{
    CAP_ROUND, CAP_SQUARE, FAN_ARC, FAN_BEVEL, FAN_NONE, FAN_SQUARE, FAN_TIP, JOIN_BEVEL,
    JOIN_MITER, JOIN_ROUND,
};
/// `STROKE_PI` in `shaders/stroke_shared.wgsl`.
const STROKE_PI: f32 = std::f32::consts::PI;

fn no_fan() -> Fan {
    Fan {
        v: glam::Vec2::ZERO,
        oa: glam::Vec2::X,
        ob: glam::Vec2::X,
        phi: 0.0,
        m: 0,
        kind: FAN_NONE,
    }
}

fn arc_step(sp: &StrokeParams, r: f32) -> f32 {
    if sp.arc_tolerance >= r {
        STROKE_PI
    } else {
        (2.0 * (1.0 - sp.arc_tolerance / r).acos()).max(1.0e-6)
    }
}

fn turn_fan(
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

fn cap_fan(v: glam::Vec2, u: glam::Vec2, cap: u32, arcs: u32) -> Fan {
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

fn cap_arcs(step: f32) -> u32 {
    ((STROKE_PI / step).ceil() as u32).max(2)
}

fn rotate2(v: glam::Vec2, angle: f32) -> glam::Vec2 {
    let (s, c) = (angle.sin(), angle.cos());
    glam::Vec2::new(v.x * c - v.y * s, v.x * s + v.y * c)
}

fn fan_point(f: &Fan, j: u32, r: f32) -> glam::Vec2 {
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

fn fan_triangle(f: &Fan, i: u32, r: f32) -> [glam::Vec2; 3] {
    let (p, q) = (fan_point(f, i, r), fan_point(f, i + 1, r));
    if f.phi >= 0.0 {
        [f.v, p, q]
    } else {
        [f.v, q, p]
    }
}

/// `smooth_turn` of `shaders/stroke_shared.wgsl`.
fn smooth_turn(sp: &StrokeParams, a: glam::Vec2, b: glam::Vec2, la: f32, lb: f32, r: f32) -> bool {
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
struct Unit {
    a: glam::Vec2,
    b: glam::Vec2,
    ma: glam::Vec2,
    mb: glam::Vec2,
    x: Fan,
    y: Fan,
    quad: u32,
    len: u32,
    /// The state the next unit starts from: its chord's ends, direction and offset at its start.
    next: UnitState,
}

/// The state a unit starts from (see [`Unit`]).
#[derive(Clone, Copy, Debug)]
struct UnitState {
    a: glam::Vec2,
    b: glam::Vec2,
    d: glam::Vec2,
    m: glam::Vec2,
}

/// The stroke kernels' per-piece constants: the strip, the arc step and a cap's edges.
struct PieceStrip<'a> {
    positions: &'a [[f32; 4]],
    piece: &'a StrokePiece,
    first: u32,
    n: u32,
    step: f32,
    arcs: u32,
}

impl<'a> PieceStrip<'a> {
    fn new(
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

    fn at(&self, i: u32) -> glam::Vec2 {
        let p = self.positions[(self.first + i) as usize];
        glam::Vec2::new(p[0], p[1])
    }

    /// Unit 0's state: the first chord, its direction and its offset.
    fn start(&self) -> UnitState {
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

fn make_unit(sp: &StrokeParams, s: &PieceStrip, ui: u32, st: UnitState) -> Unit {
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

fn unit_triangle(u: &Unit, i: u32, r: f32) -> [glam::Vec2; 3] {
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

/// Twin of `stroke_count` in `shaders/stroke_count.wgsl`: the triangle vertices of piece `p`
/// (its line strip `strips[p]` in `positions`).
pub fn stroke_count(
    sp: &StrokeParams,
    strips: &[DrawArgs],
    positions: &[[f32; 4]],
    pieces: &[StrokePiece],
    p: usize,
) -> u32 {
    let (piece, strip) = (&pieces[p], strips[p + sp.first_piece as usize]);
    if strip.vertex_count < 2 {
        return 0;
    }
    let s = PieceStrip::new(sp, positions, piece, strip);
    let mut u = make_unit(sp, &s, 0, s.start());
    let mut total = u.len;
    for ui in 1..=s.n {
        u = make_unit(sp, &s, ui, u.next);
        total += u.len;
    }
    3 * total
}

/// Twin of `stroke_write` in `shaders/stroke_write.wgsl`: piece `p`'s `count` triangle vertices
/// (from [`stroke_count`]), as `vec4` positions (z = 0, w = 1).
pub fn stroke_write(
    sp: &StrokeParams,
    strips: &[DrawArgs],
    positions: &[[f32; 4]],
    pieces: &[StrokePiece],
    p: usize,
    count: u32,
) -> Vec<[f32; 4]> {
    let (piece, strip) = (&pieces[p], strips[p + sp.first_piece as usize]);
    let total = count / 3;
    let mut out = Vec::with_capacity(count as usize);
    if strip.vertex_count < 2 || total == 0 {
        return out;
    }
    let s = PieceStrip::new(sp, positions, piece, strip);
    let r = piece.radius;
    let mut push = |t: [glam::Vec2; 3]| {
        for q in t {
            out.push([q.x, q.y, 0.0, 1.0]);
        }
    };
    // Unit by unit, as the kernel's three loops (unit 0, the chord units, unit n).
    let mut u = make_unit(sp, &s, 0, s.start());
    for ui in 0..=s.n {
        if ui > 0 {
            u = make_unit(sp, &s, ui, u.next);
        }
        for i in 0..u.len {
            push(unit_triangle(&u, i, r));
        }
    }
    out.truncate(count as usize);
    out
}
