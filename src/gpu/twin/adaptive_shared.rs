//! Twin of `shaders/adaptive_shared.wgsl`.

use super::*;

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
    /// `offsets`: the scanned counts, then their total (one more than the pieces).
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
    pub(super) fn jet(&self, first: u32, n: u32, u: f32) -> (Vec4, Vec4, Vec4) {
        jet(&self.points, first, n, u)
    }
}

/// The `points` binding, for the helpers of `shaders/adaptive_shared.wgsl`.
#[derive(Clone, Copy)]
pub(super) struct Points<'a>(pub(super) &'a [[f32; 4]]);

impl Points<'_> {
    pub(super) fn pt(&self, i: u32) -> Vec4 {
        Vec4::from_array(self.0[i as usize])
    }

    /// Twin of `point_at` in `shaders/adaptive_shared.wgsl`.
    pub(super) fn point_at(&self, first: u32, n: u32, u: f32) -> Vec3 {
        let (h, _, _) = jet(self.0, first, n, u);
        h.xyz() / h.w
    }

    /// The control points over [sa, sb] of a piece of degree ≤ 3 as blossom values
    /// (`hull_chord_small` in `shaders/adaptive_shared.wgsl`).
    pub(super) fn part_points_small(&self, first: u32, n: u32, sa: f32, sb: f32) -> [Vec4; 4] {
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
    pub(super) fn hull_chord(&self, first: u32, n: u32, a: Vec3, sa: f32, sb: f32) -> (Vec3, f32) {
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
pub(super) struct HullTerms {
    pub(super) segment2: f32,
    pub(super) line2: f32,
    pub(super) ends: f32,
    pub(super) beyond: f32,
    pub(super) w_min: f32,
    pub(super) bad: bool,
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
    pub(super) fn add(&mut self, h: Vec4, f: f32, a: Vec3, e: Vec3, e2: f32, inv_e2: f32) {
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

    pub(super) fn bound(&self, e2: f32, inv_e2: f32) -> f32 {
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

pub(super) fn segment_distance(a: Vec3, b: Vec3, q: Vec3) -> f32 {
    let e = b - a;
    let l2 = e.dot(e);
    let s = if l2 > 0.0 {
        ((q - a).dot(e) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + e * s - q).length()
}
