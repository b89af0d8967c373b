//! Twin of `shaders/shared.wgsl`.

use super::*;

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

pub(super) fn mix(a: Vec4, b: Vec4, u: f32) -> Vec4 {
    a * (1.0 - u) + b * u
}

impl Bindings<'_> {
    pub(super) fn point(&self, i: u32) -> Vec4 {
        Vec4::from_array(self.points[i as usize])
    }

    pub(super) fn find_segment(&self, v: u32) -> u32 {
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

    pub(super) fn vertex_u(&self, v: u32, k: u32, count: u32) -> f32 {
        if self.params.flags & FLAG_EXPLICIT_U != 0 {
            return self.explicit_u[v as usize];
        }
        if k + 1 >= count {
            return 1.0;
        }
        k as f32 / (count - 1) as f32
    }
}

pub(super) fn write_vertex(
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
