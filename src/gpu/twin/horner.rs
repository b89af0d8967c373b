//! Twin of `shaders/horner.wgsl`.

use super::*;

pub(super) fn difference(b: &Bindings, first: u32, i: u32, order: u32) -> Vec4 {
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

pub(super) fn nested_sum(b: &Bindings, first: u32, m: u32, order: u32, u: f32) -> Vec4 {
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
