//! Twin of `shaders/forward_differencing.wgsl`.

use super::*;

/// The point at u of the curve moved by −c, by de Casteljau.
pub(super) fn direct(b: &Bindings, first: u32, n: u32, u: f32, c: Vec3) -> Vec4 {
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
pub(super) fn translated(p: Vec4, c: Vec3) -> Vec4 {
    (p.xyz() - p.w * c).extend(p.w)
}

/// The Cartesian point of h (the curve moved by −c), moved back by c; w = 1 for a segment whose
/// weights are all 1.
pub(super) fn moved_back(seg: &SegmentRecord, h: Vec4, c: Vec3) -> Vec3 {
    let x = if seg.flags & FLAG_UNIT_WEIGHTS != 0 {
        h.xyz()
    } else {
        h.xyz() / h.w
    };
    x + c
}

/// Vertex v at x.
pub(super) fn write_position(
    b: &Bindings,
    out: &mut Outputs,
    v: u32,
    seg: &SegmentRecord,
    u: f32,
    x: Vec3,
) {
    out.positions[v as usize] = x.extend(1.0).to_array();
    if b.params.attributes & ATTR_T != 0 {
        out.attributes[v as usize] = VertexAttributes {
            tangent_t: [0.0, 0.0, 0.0, seg.t0 * (1.0 - u) + seg.t1 * u],
            normal_curvature: [0.0; 4],
        };
    }
}

/// Twin of `grid_u` in `shaders/forward_differencing.wgsl`: k/steps rounded once, 1 at the end.
pub(super) fn grid_u(k: u32, steps: u32) -> f32 {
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

/// The `stirling` binding's contents.
pub fn stirling_f32() -> Vec<f32> {
    let t = stirling_table();
    (0..MAX_POINTS as usize)
        .flat_map(|m| (0..MAX_POINTS as usize).map(move |k| t[m][k] as f32))
        .collect()
}
