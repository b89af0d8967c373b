//! The packed f32 input of the per-frame path: a 2D quadratic or cubic, polynomial or rational,
//! in one fixed-size value (no allocation per curve), convertible from kurbo and `lyon_geom`
//! types.

use crate::cpu::curve::{BezierCurve, Dim, RationalBezier};
use crate::cpu::segment::Segment;
use crate::error::{Error, Result};
use crate::tolerance::{plan_polynomial, PieceContext, PieceSpec, PlanInput, Planning};
use glam::{DVec2, DVec3};

/// A 2D quadratic or cubic Bézier curve over t ∈ [0, 1], polynomial (all weights 1) or rational
/// with positive weights, in f32: what a renderer animates every frame. Pass a slice of them to
/// [`crate::gpu::UniformEngine::prepare`] or [`crate::gpu::AdaptiveEngine::prepare`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PackedCurve {
    /// Control points p0..pₙ (p3 unused for quadratics).
    pub points: [[f32; 2]; 4],
    /// Weights w0..wₙ, all 1 for a polynomial curve.
    pub weights: [f32; 4],
    /// 2 or 3.
    pub degree: u8,
}

impl PackedCurve {
    /// The quadratic with control points p0, p1, p2.
    pub fn quadratic(p0: [f32; 2], p1: [f32; 2], p2: [f32; 2]) -> Self {
        Self::rational_quadratic([p0, p1, p2], [1.0; 3])
    }

    /// The cubic with control points p0..p3.
    pub fn cubic(p0: [f32; 2], p1: [f32; 2], p2: [f32; 2], p3: [f32; 2]) -> Self {
        Self::rational_cubic([p0, p1, p2, p3], [1.0; 4])
    }

    /// The rational quadratic (a conic arc: textbook §2.11) with weights w0..w2 > 0.
    pub fn rational_quadratic(points: [[f32; 2]; 3], weights: [f32; 3]) -> Self {
        Self {
            points: [points[0], points[1], points[2], points[2]],
            weights: [weights[0], weights[1], weights[2], 1.0],
            degree: 2,
        }
    }

    /// The rational cubic with weights w0..w3 > 0.
    pub fn rational_cubic(points: [[f32; 2]; 4], weights: [f32; 4]) -> Self {
        Self {
            points,
            weights,
            degree: 3,
        }
    }

    /// Number of control points (3 or 4).
    pub(crate) fn len(&self) -> usize {
        usize::from(self.degree) + 1
    }

    /// Whether some weight differs from 1.
    pub fn is_rational(&self) -> bool {
        self.weights[..self.len()].iter().any(|&w| w != 1.0)
    }

    /// Check the curve: degree 2 or 3, finite coordinates, finite positive weights.
    pub fn validate(&self) -> Result<()> {
        if !(2..=3).contains(&self.degree) {
            return Err(Error::InvalidArgument {
                name: "degree",
                reason: format!(
                    "a packed curve is quadratic or cubic, got degree {}",
                    self.degree
                ),
            });
        }
        for (index, p) in self.points[..self.len()].iter().enumerate() {
            if let Some(&value) = p.iter().find(|v| !v.is_finite()) {
                return Err(Error::NonFiniteCoordinate {
                    index,
                    value: value.into(),
                });
            }
        }
        for (index, &w) in self.weights[..self.len()].iter().enumerate() {
            if !(w.is_finite() && w > 0.0) {
                return Err(Error::InvalidArgument {
                    name: "weights",
                    reason: format!("weight {index} is {w}: packed curves need finite weights > 0"),
                });
            }
        }
        Ok(())
    }

    /// Homogeneous control points (wᵢPᵢ, 0, wᵢ) in f32.
    pub(crate) fn homogeneous(&self) -> impl Iterator<Item = [f32; 4]> + '_ {
        self.points[..self.len()]
            .iter()
            .zip(&self.weights)
            .map(|(p, &w)| [p[0] * w, p[1] * w, 0.0, w])
    }
}

impl TryFrom<&PackedCurve> for Segment {
    type Error = Error;
    fn try_from(c: &PackedCurve) -> Result<Segment> {
        c.validate()?;
        let points: Vec<DVec2> = c.points[..c.len()]
            .iter()
            .map(|p| DVec2::new(p[0].into(), p[1].into()))
            .collect();
        if c.is_rational() {
            let w: Vec<f64> = c.weights[..c.len()].iter().map(|&w| w.into()).collect();
            Ok(RationalBezier::new_2d(&points, &w)?.into())
        } else {
            Ok(BezierCurve::new_2d(&points)?.into())
        }
    }
}

/// Planned without making a segment of it (no allocation per curve): a polynomial curve goes
/// straight to the planner of small polynomials, with the pieces a segment of the same points
/// would get; a rational one through its segment.
impl PlanInput for PackedCurve {
    fn plan(&self, i: usize, how: Planning, pieces: &mut Vec<PieceSpec>) -> Result<()> {
        self.validate().map_err(|e| e.in_segment(i))?;
        if self.is_rational() {
            let segment = Segment::try_from(self).map_err(|e| e.in_segment(i))?;
            return segment.plan(i, how, pieces);
        }
        let mut points = [DVec3::ZERO; 4];
        for (q, p) in points.iter_mut().zip(&self.points[..self.len()]) {
            *q = DVec3::new(p[0].into(), p[1].into(), 0.0);
        }
        let c = PieceContext::new(i, Dim::Two, how.options, how.eps, how.round_f32);
        plan_polynomial(
            &c,
            &points[..self.len()],
            (0.0, 1.0),
            how.options.cap,
            pieces,
        )
    }
}

impl TryFrom<&Segment> for PackedCurve {
    type Error = Error;
    /// A 2D quadratic or cubic over [0, 1] with positive weights; anything else is an error
    /// saying why it does not pack.
    fn try_from(s: &Segment) -> Result<PackedCurve> {
        use crate::cpu::curve::{Curve, Dim};
        let bad = |reason: String| {
            Err(Error::InvalidArgument {
                name: "segment",
                reason,
            })
        };
        if s.dim() != Dim::Two || !(2..=3).contains(&s.degree()) || s.interval() != (0.0, 1.0) {
            return bad(format!(
                "only 2D quadratics and cubics over [0, 1] pack, got degree {} ({:?}) over {:?}",
                s.degree(),
                s.dim(),
                s.interval()
            ));
        }
        let mut out = PackedCurve {
            points: [[0.0; 2]; 4],
            weights: [1.0; 4],
            degree: s.degree() as u8,
        };
        let mut i = 0;
        s.for_each_homogeneous(|h| {
            out.points[i] = [(h.x / h.w) as f32, (h.y / h.w) as f32];
            out.weights[i] = h.w as f32;
            i += 1;
        });
        if out.degree == 2 {
            out.points[3] = out.points[2];
        }
        out.validate()?;
        Ok(out)
    }
}

#[cfg(feature = "kurbo")]
mod kurbo_conversions {
    use super::PackedCurve;
    fn pt(p: kurbo::Point) -> [f32; 2] {
        [p.x as f32, p.y as f32]
    }
    impl From<kurbo::CubicBez> for PackedCurve {
        fn from(c: kurbo::CubicBez) -> Self {
            PackedCurve::cubic(pt(c.p0), pt(c.p1), pt(c.p2), pt(c.p3))
        }
    }
    impl From<kurbo::QuadBez> for PackedCurve {
        fn from(c: kurbo::QuadBez) -> Self {
            PackedCurve::quadratic(pt(c.p0), pt(c.p1), pt(c.p2))
        }
    }
    impl From<kurbo::Line> for PackedCurve {
        fn from(l: kurbo::Line) -> Self {
            let m = l.p0.midpoint(l.p1);
            PackedCurve::quadratic(pt(l.p0), pt(m), pt(l.p1))
        }
    }
}

#[cfg(feature = "lyon")]
mod lyon_conversions {
    use super::PackedCurve;
    use lyon_geom::{CubicBezierSegment, Point, QuadraticBezierSegment};
    fn pt(p: Point<f32>) -> [f32; 2] {
        [p.x, p.y]
    }
    impl From<CubicBezierSegment<f32>> for PackedCurve {
        fn from(c: CubicBezierSegment<f32>) -> Self {
            PackedCurve::cubic(pt(c.from), pt(c.ctrl1), pt(c.ctrl2), pt(c.to))
        }
    }
    impl From<QuadraticBezierSegment<f32>> for PackedCurve {
        fn from(c: QuadraticBezierSegment<f32>) -> Self {
            PackedCurve::quadratic(pt(c.from), pt(c.ctrl), pt(c.to))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tolerance::{plan_pieces_parallel, FlattenOptions, GPU_EPS};
    use crate::validate::random::Rng;

    /// Packed curves are planned as the segments made of them, piece for piece, and fail on
    /// the same curve with the same error (polynomial and rational, at pixel and at huge
    /// scales, with bad curves late in the input).
    #[test]
    fn packed_curves_plan_as_their_segments() {
        let mut rng = Rng::new(17);
        let mut curves: Vec<PackedCurve> = (0..20_000)
            .map(|i| {
                let scale = if i % 97 == 0 { 3e4 } else { 100.0 };
                let mut c = || (500.0 + rng.range(-1.0, 1.0) * scale) as f32;
                let mut p = || [c(), c()];
                let pts = [p(), p(), p(), p()];
                match i % 4 {
                    0 => PackedCurve::quadratic(pts[0], pts[1], pts[2]),
                    1 => PackedCurve::rational_quadratic([pts[0], pts[1], pts[2]], [1.0, 0.5, 1.0]),
                    _ => PackedCurve::cubic(pts[0], pts[1], pts[2], pts[3]),
                }
            })
            .collect();
        let options = FlattenOptions::tolerance(0.25);
        let plan_of = |curves: &[PackedCurve]| {
            let segments: Result<Vec<Segment>> = curves
                .iter()
                .enumerate()
                .map(|(i, c)| Segment::try_from(c).map_err(|e| e.in_segment(i)))
                .collect();
            let via_segments = segments.and_then(|s| {
                plan_pieces_parallel(
                    &s,
                    &options,
                    GPU_EPS,
                    true,
                    Default::default(),
                    &mut Vec::new(),
                )
            });
            let direct = plan_pieces_parallel(
                curves,
                &options,
                GPU_EPS,
                true,
                Default::default(),
                &mut Vec::new(),
            );
            (direct, via_segments)
        };
        let (direct, via_segments) = plan_of(&curves);
        assert_eq!(direct.unwrap(), via_segments.unwrap());
        // A non-finite point, a weight ≤ 0, a degree that does not pack: each the first error.
        for (bad, what) in [
            (
                PackedCurve::cubic([0.0; 2], [f32::NAN, 0.0], [1.0; 2], [2.0; 2]),
                "coordinate",
            ),
            (
                PackedCurve::rational_quadratic([[0.0; 2]; 3], [1.0, 0.0, 1.0]),
                "weight",
            ),
            (
                PackedCurve {
                    degree: 4,
                    ..PackedCurve::quadratic([0.0; 2], [1.0; 2], [2.0; 2])
                },
                "degree",
            ),
        ] {
            let mut input = curves.clone();
            input[15_001] = bad;
            let (direct, via_segments) = plan_of(&input);
            let (a, b) = (
                direct.unwrap_err().to_string(),
                via_segments.unwrap_err().to_string(),
            );
            assert_eq!(a, b);
            assert!(a.contains("segment 15001") && a.contains(what), "{a}");
        }
        curves.truncate(3);
        let (direct, via_segments) = plan_of(&curves);
        assert_eq!(direct.unwrap(), via_segments.unwrap());
    }
}

/// The curves an engine's `prepare` takes: [`Segment`](crate::Segment)s (any degree, 2D or 3D,
/// rational, any interval) or [`PackedCurve`]s (2D lines, quadratics and cubics in f32, planned
/// with no allocation per curve). Sealed: the engines know each form.
pub trait CurveInput: sealed::Sealed {}

impl CurveInput for crate::Segment {}
impl CurveInput for PackedCurve {}

pub(crate) mod sealed {
    use super::PackedCurve;
    use crate::Segment;

    /// A slice of curves in one of the forms the engines take.
    pub enum Input<'a> {
        /// General segments.
        Segments(&'a [Segment]),
        /// Packed 2D curves.
        Packed(&'a [PackedCurve]),
    }

    /// What makes [`super::CurveInput`] sealed: the form of a slice.
    pub trait Sealed: Sized {
        /// The slice as the form it is.
        fn input(items: &[Self]) -> Input<'_>;
    }

    impl Sealed for Segment {
        fn input(items: &[Self]) -> Input<'_> {
            Input::Segments(items)
        }
    }

    impl Sealed for PackedCurve {
        fn input(items: &[Self]) -> Input<'_> {
            Input::Packed(items)
        }
    }
}
