//! Convex hull of a planar control polygon (textbook §2.5).

use glam::DVec2;

/// Convex hull by Andrew's monotone chain, counter-clockwise, without collinear points.
/// One or two distinct points give a degenerate hull of that many points.
pub fn convex_hull(points: &[DVec2]) -> Vec<DVec2> {
    let mut p: Vec<DVec2> = points.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<DVec2> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &DVec2>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// Signed distance from `q` to a counter-clockwise convex polygon: ≤ 0 inside, > 0 outside
/// (the largest signed distance to an edge line, exact inside, a lower bound outside).
/// Degenerate hulls (a point or a segment) give the distance to that point or segment.
pub fn hull_signed_distance(hull: &[DVec2], q: DVec2) -> f64 {
    match hull.len() {
        0 => f64::INFINITY,
        1 => (q - hull[0]).length(),
        2 => segment_distance(hull[0], hull[1], q),
        n => (0..n)
            .map(|i| {
                let a = hull[i];
                let b = hull[(i + 1) % n];
                let e = b - a;
                -(e.perp_dot(q - a)) / e.length()
            })
            .fold(f64::NEG_INFINITY, f64::max),
    }
}

/// Distance from `q` to the segment [a, b].
pub fn segment_distance(a: DVec2, b: DVec2, q: DVec2) -> f64 {
    segment_distance_3d(a.extend(0.0), b.extend(0.0), q.extend(0.0))
}

/// Distance from `q` to the segment [a, b] in 3D.
pub fn segment_distance_3d(a: glam::DVec3, b: glam::DVec3, q: glam::DVec3) -> f64 {
    let e = b - a;
    let l2 = e.length_squared();
    let s = if l2 > 0.0 {
        ((q - a).dot(e) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + e * s - q).length()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_with_interior_point() {
        let pts = [
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(0.5, 0.5),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
        ];
        let h = convex_hull(&pts);
        assert_eq!(h.len(), 4, "{h:?}");
        assert!(hull_signed_distance(&h, DVec2::new(0.5, 0.5)) < 0.0);
        assert!((hull_signed_distance(&h, DVec2::new(2.0, 0.5)) - 1.0).abs() < 1e-15);
    }
}
