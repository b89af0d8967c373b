//! One input segment of a batch: a polynomial or a rational curve.

use super::bernstein as bz;
use super::curve::{BezierCurve, Curve, Dim, RationalBezier};
use glam::{DVec3, DVec4};

/// A segment as the engines take it: polynomial or rational, 2D or 3D, any interval.
#[derive(Clone, Debug, PartialEq)]
pub enum Segment {
    /// A polynomial Bézier curve.
    Polynomial(BezierCurve),
    /// A rational Bézier curve.
    Rational(RationalBezier),
}

impl From<BezierCurve> for Segment {
    fn from(c: BezierCurve) -> Self {
        Segment::Polynomial(c)
    }
}

impl From<RationalBezier> for Segment {
    fn from(c: RationalBezier) -> Self {
        Segment::Rational(c)
    }
}

/// The evaluation algorithms (each a GPU kernel with a CPU twin).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// de Casteljau's algorithm (textbook §2.3).
    DeCasteljau,
    /// The nested Horner form for the Bernstein basis.
    Horner,
    /// Forward differencing with one anchor per segment.
    ForwardClassic,
    /// Forward differencing re-anchored exactly every `chunk` steps.
    ForwardChunked,
}

impl Method {
    /// All methods, in a fixed order.
    pub const ALL: [Method; 4] = [
        Method::DeCasteljau,
        Method::Horner,
        Method::ForwardClassic,
        Method::ForwardChunked,
    ];

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Method::DeCasteljau => "decasteljau",
            Method::Horner => "horner",
            Method::ForwardClassic => "forward-classic",
            Method::ForwardChunked => "forward",
        }
    }

    /// Forward differencing in either variant.
    pub fn is_forward(self) -> bool {
        matches!(self, Method::ForwardClassic | Method::ForwardChunked)
    }
}

impl Segment {
    /// Homogeneous control points (wP, w); w = 1 for polynomial curves.
    pub fn homogeneous(&self) -> Vec<DVec4> {
        match self {
            Segment::Polynomial(c) => c.points().iter().map(|p| p.extend(1.0)).collect(),
            Segment::Rational(c) => c.homogeneous().to_vec(),
        }
    }

    /// Call `f` with each homogeneous control point (wᵢPᵢ, wᵢ), with no allocation.
    pub fn for_each_homogeneous(&self, mut f: impl FnMut(DVec4)) {
        match self {
            Segment::Polynomial(c) => c.points().iter().for_each(|p| f(p.extend(1.0))),
            Segment::Rational(c) => c.homogeneous().iter().copied().for_each(f),
        }
    }

    /// Whether the segment has weights.
    pub fn is_rational(&self) -> bool {
        matches!(self, Segment::Rational(_))
    }

    /// Point at t with the given method's f64 algorithm. Forward differencing evaluates single
    /// parameters by de Casteljau; use [`Segment::eval_forward`] for its uniform steps.
    pub fn eval_with(&self, t: f64, method: Method) -> DVec3 {
        match (self, method) {
            (Segment::Polynomial(c), Method::Horner) => c.eval_horner(t),
            (Segment::Rational(c), Method::Horner) => c.eval_horner(t),
            _ => self.eval(t),
        }
    }

    /// Points at `steps + 1` uniform parameters by f64 forward differencing, re-anchored every
    /// `chunk` steps.
    pub fn eval_forward(&self, steps: usize, chunk: usize) -> Vec<DVec3> {
        bz::forward_differences_chunked(&self.homogeneous(), steps, chunk)
            .into_iter()
            .map(super::curve::project)
            .collect()
    }
}

macro_rules! delegate {
    ($self:ident, $c:ident => $e:expr) => {
        match $self {
            Segment::Polynomial($c) => $e,
            Segment::Rational($c) => $e,
        }
    };
}

impl Curve for Segment {
    fn dim(&self) -> Dim {
        delegate!(self, c => c.dim())
    }
    fn degree(&self) -> usize {
        delegate!(self, c => c.degree())
    }
    fn interval(&self) -> (f64, f64) {
        delegate!(self, c => c.interval())
    }
    fn eval(&self, t: f64) -> DVec3 {
        delegate!(self, c => c.eval(t))
    }
    fn deriv_at(&self, t: f64, k: usize) -> DVec3 {
        delegate!(self, c => c.deriv_at(t, k))
    }
    fn control_points(&self) -> Vec<DVec3> {
        delegate!(self, c => c.control_points())
    }
    fn hull_of_piece(&self, a: f64, b: f64) -> Option<Vec<DVec3>> {
        delegate!(self, c => c.hull_of_piece(a, b))
    }
}
