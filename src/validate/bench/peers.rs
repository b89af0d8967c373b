//! The flattening peers (kurbo, `lyon_geom`) on the bench's segments, and the deviation of a
//! polyline from its curve by dense sampling, for peers that return no parameters.

use super::*;

/// Largest distance from 512 samples of the curve to the polyline (nearest of its segments):
/// for peers that return no parameters.
pub fn polyline_deviation(seg: &Segment, poly: &[DVec3]) -> f64 {
    let (t0, t1) = seg.interval();
    (0..=512)
        .map(|i| {
            let p = seg.eval(t0 + (t1 - t0) * i as f64 / 512.0);
            poly.windows(2)
                .map(|w| crate::hull::segment_distance_3d(w[0], w[1], p))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

/// Whether the peers can flatten this segment: 2D polynomial quadratics and cubics.
pub fn peer_supported(seg: &Segment) -> bool {
    matches!(seg, Segment::Polynomial(_)) && seg.dim() == Dim::Two && matches!(seg.degree(), 2 | 3)
}

/// The control points of a segment the peers take, borrowed (a peer's row pays for no copy of
/// its input): 2D polynomial quadratics and cubics, on [0, 1] where `whole`.
pub(super) fn peer_points(seg: &Segment, whole: bool) -> Option<&[DVec3]> {
    match seg {
        Segment::Polynomial(c)
            if peer_supported(seg) && (!whole || seg.interval() == (0.0, 1.0)) =>
        {
            Some(c.points())
        }
        _ => None,
    }
}

/// `kurbo::flatten` of a 2D polynomial quadratic or cubic (`None` otherwise).
pub fn kurbo_flatten(seg: &Segment, tol: f64) -> Option<Vec<DVec3>> {
    let p = peer_points(seg, true)?;
    let k = |q: DVec3| kurbo::Point::new(q.x, q.y);
    let mut path = kurbo::BezPath::new();
    path.move_to(k(p[0]));
    if p.len() == 4 {
        path.curve_to(k(p[1]), k(p[2]), k(p[3]));
    } else {
        path.quad_to(k(p[1]), k(p[2]));
    }
    let mut out = Vec::new();
    kurbo::flatten(path, tol, |el| match el {
        kurbo::PathEl::MoveTo(q) | kurbo::PathEl::LineTo(q) => out.push(DVec3::new(q.x, q.y, 0.0)),
        _ => {}
    });
    Some(out)
}

/// `lyon_geom`'s flattening of a 2D polynomial quadratic or cubic (`None` otherwise).
pub fn lyon_flatten(seg: &Segment, tol: f64) -> Option<Vec<DVec3>> {
    let mut out = Vec::new();
    lyon_each(seg, tol, |q| out.push(q)).then_some(out)
}

/// `lyon_geom`'s flattening of every segment into one buffer, as a renderer or rasterizer
/// keeps it: `points` and `ranges` cleared first, then segment `i`'s vertices at
/// `points[ranges[i].clone()]` (empty for a segment it does not take).
pub fn lyon_flatten_into(
    segments: &[Segment],
    tol: f64,
    points: &mut Vec<DVec3>,
    ranges: &mut Vec<std::ops::Range<usize>>,
) {
    points.clear();
    ranges.clear();
    for seg in segments {
        let start = points.len();
        if !lyon_each(seg, tol, |q| points.push(q)) {
            points.truncate(start);
        }
        ranges.push(start..points.len());
    }
}

/// `lyon_geom`'s vertices of a 2D polynomial quadratic or cubic on [0, 1], the first point
/// included, each to `push`; false (nothing pushed) for any other segment.
fn lyon_each(seg: &Segment, tol: f64, mut push: impl FnMut(DVec3)) -> bool {
    let Some(p) = peer_points(seg, true) else {
        return false;
    };
    let l = |q: DVec3| lyon_geom::point(q.x, q.y);
    push(p[0]);
    let mut to = |s: &lyon_geom::LineSegment<f64>| push(DVec3::new(s.to.x, s.to.y, 0.0));
    if p.len() == 4 {
        lyon_geom::CubicBezierSegment {
            from: l(p[0]),
            ctrl1: l(p[1]),
            ctrl2: l(p[2]),
            to: l(p[3]),
        }
        .for_each_flattened(tol, &mut to);
    } else {
        lyon_geom::QuadraticBezierSegment {
            from: l(p[0]),
            ctrl: l(p[1]),
            to: l(p[2]),
        }
        .for_each_flattened(tol, &mut to);
    }
    true
}

/// Progress callback: (row being measured, done, total).
pub type Progress<'a> = &'a dyn Fn(&str, u64, u64);
