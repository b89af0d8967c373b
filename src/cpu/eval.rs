//! Evaluation requests and results, shared by the CPU backend (here, f64) and the GPU engine.

use crate::cpu::curve::{Curve, Dim, MAX_DEGREE};
use crate::cpu::segment::{Method, Segment};
use crate::error::{Error, Result};
use glam::DVec3;

/// The chunk of [`Request::chunk`] that means *automatic*: each segment gets [`auto_chunk`].
pub const AUTO_CHUNK: u32 = 0;

/// The relative error (÷ [`error_scale`]) that automatic forward-differencing chunks keep to:
/// that of the de Casteljau kernel.
pub const FORWARD_TARGET: f64 = 1e-5;

/// The longest automatic chunk.
pub const MAX_AUTO_CHUNK: u32 = 64;

/// Where to evaluate each segment.
#[derive(Clone, Debug, PartialEq)]
pub enum Sampling {
    /// N parameters evenly spaced over each segment's own interval, both ends included (N ≥ 2).
    Uniform(u32),
    /// A count per segment (each ≥ 2).
    PerSegment(Vec<u32>),
    /// The same parameter values t for every segment; each must lie in every segment's interval.
    Params(Vec<f64>),
}

/// Which per-vertex attributes to produce besides the position.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AttributeSet {
    /// The parameter t.
    pub t: bool,
    /// The tangent dP/dt.
    pub tangent: bool,
    /// The unit normal (left normal in 2D, principal normal in 3D).
    pub normal: bool,
    /// The curvature (signed in 2D, unsigned in 3D).
    pub curvature: bool,
}

impl AttributeSet {
    /// No attributes.
    pub const NONE: AttributeSet = AttributeSet {
        t: false,
        tangent: false,
        normal: false,
        curvature: false,
    };
    /// Every attribute.
    pub const ALL: AttributeSet = AttributeSet {
        t: true,
        tangent: true,
        normal: true,
        curvature: true,
    };

    /// Parse a comma-separated list of `t`, `tangent`, `normal`, `curvature`.
    pub fn parse(list: &str) -> Result<Self> {
        let mut a = AttributeSet::NONE;
        for name in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            match name {
                "t" => a.t = true,
                "tangent" => a.tangent = true,
                "normal" => a.normal = true,
                "curvature" => a.curvature = true,
                other => {
                    return Err(Error::InvalidArgument {
                        name: "attributes",
                        reason: format!(
                            "unknown attribute {other:?}; expected t, tangent, normal, curvature"
                        ),
                    })
                }
            }
        }
        Ok(a)
    }

    /// Whether any attribute is requested.
    pub fn any(self) -> bool {
        self.t || self.tangent || self.normal || self.curvature
    }

    /// Whether anything other than t is requested.
    pub fn needs_derivatives(self) -> bool {
        self.tangent || self.normal || self.curvature
    }
}

/// What to compute for a batch of segments.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct Request {
    /// Where to evaluate.
    pub sampling: Sampling,
    /// Which algorithm.
    pub method: Method,
    /// Which attributes.
    pub attributes: AttributeSet,
    /// Forward differencing: re-anchor every `chunk` steps (chunked variant only); [`AUTO_CHUNK`]
    /// (the default) chooses per segment from the error bound ([`auto_chunk`]).
    pub chunk: u32,
}

impl Request {
    /// `n` uniform samples per segment with de Casteljau, no attributes.
    pub fn uniform(n: u32) -> Self {
        Request {
            sampling: Sampling::Uniform(n),
            method: Method::DeCasteljau,
            attributes: AttributeSet::NONE,
            chunk: AUTO_CHUNK,
        }
    }

    /// Explicit parameters for every segment, de Casteljau, no attributes.
    pub fn params(t: Vec<f64>) -> Self {
        Request {
            sampling: Sampling::Params(t),
            ..Request::uniform(2)
        }
    }

    /// Set the sampling.
    pub fn sampling(mut self, sampling: Sampling) -> Self {
        self.sampling = sampling;
        self
    }

    /// Set the method.
    pub fn method(mut self, method: Method) -> Self {
        self.method = method;
        self
    }

    /// Set the attributes.
    pub fn attributes(mut self, attributes: AttributeSet) -> Self {
        self.attributes = attributes;
        self
    }

    /// Set the forward-differencing chunk.
    pub fn chunk(mut self, chunk: u32) -> Self {
        self.chunk = chunk;
        self
    }

    /// The chunk the kernels use for all segments: `u32::MAX` for classic forward differencing,
    /// [`AUTO_CHUNK`] when each segment has its own ([`Request::chunk_of`]).
    pub fn effective_chunk(&self) -> u32 {
        match self.method {
            Method::ForwardClassic => u32::MAX,
            _ => self.chunk,
        }
    }

    /// The chunk segment `i` (`seg`) is evaluated with: the request's, or [`auto_chunk`].
    pub fn chunk_of(&self, i: usize, seg: &Segment) -> u32 {
        match self.effective_chunk() {
            AUTO_CHUNK => auto_chunk(seg, self.count(i).min(u32::MAX as usize) as u32),
            c => c,
        }
    }

    /// Number of vertices of segment `i`.
    pub fn count(&self, i: usize) -> usize {
        match &self.sampling {
            Sampling::Uniform(n) => *n as usize,
            Sampling::PerSegment(v) => v.get(i).copied().unwrap_or(0) as usize,
            Sampling::Params(t) => t.len(),
        }
    }

    /// Parameter values of segment `seg` (in f64).
    pub fn params_of(&self, i: usize, seg: &Segment) -> Vec<f64> {
        match &self.sampling {
            Sampling::Params(t) => t.clone(),
            _ => (0..self.count(i)).map(|k| self.param(i, seg, k)).collect(),
        }
    }

    /// Parameter of vertex `k` of segment `i` (`seg`): element k of [`Request::params_of`],
    /// computed alone so that a huge sample count can be produced a block at a time.
    pub fn param(&self, i: usize, seg: &Segment, k: usize) -> f64 {
        let (t0, t1) = seg.interval();
        match &self.sampling {
            Sampling::Params(t) => t[k],
            _ => {
                let n = self.count(i);
                if k + 1 == n {
                    t1
                } else {
                    // Rounding never carries an inner parameter past the end.
                    (t0 + (t1 - t0) * k as f64 / (n - 1) as f64).min(t1)
                }
            }
        }
    }

    /// Check the request against the segments; errors name the segment or option.
    pub fn validate(&self, segments: &[Segment]) -> Result<()> {
        self.validate_items(segments.len(), |i| {
            (segments[i].degree(), segments[i].interval())
        })
    }

    /// [`Request::validate`] for `len` items given by degree and interval.
    pub(crate) fn validate_items(
        &self,
        len: usize,
        item: impl Fn(usize) -> (usize, (f64, f64)),
    ) -> Result<()> {
        if self.method.is_forward() {
            if matches!(self.sampling, Sampling::Params(_)) {
                return Err(Error::InvalidArgument {
                    name: "method",
                    reason: "forward differencing evaluates uniform steps only".into(),
                });
            }
            if self.attributes.needs_derivatives() {
                return Err(Error::InvalidArgument {
                    name: "attributes",
                    reason: "forward differencing produces positions and t only".into(),
                });
            }
        }
        match &self.sampling {
            Sampling::Uniform(n) if *n < 2 => {
                return Err(Error::InvalidArgument {
                    name: "samples",
                    reason: format!("need at least 2 samples per segment (both ends), got {n}"),
                })
            }
            Sampling::PerSegment(v) if v.len() != len => {
                return Err(Error::InvalidArgument {
                    name: "samples",
                    reason: format!("{} counts for {len} segments", v.len()),
                })
            }
            Sampling::Params(t) if t.is_empty() => {
                return Err(Error::InvalidArgument {
                    name: "t",
                    reason: "no parameter values given".into(),
                })
            }
            _ => {}
        }
        let mut total: u64 = 0;
        for i in 0..len {
            let (degree, (t0, t1)) = item(i);
            if degree > MAX_DEGREE {
                return Err(Error::DegreeTooHigh {
                    degree,
                    max: MAX_DEGREE,
                }
                .in_segment(i));
            }
            let n = self.count(i);
            if let Sampling::PerSegment(_) = self.sampling {
                if n < 2 {
                    return Err(Error::InvalidArgument {
                        name: "samples",
                        reason: format!("need at least 2 samples, got {n}"),
                    }
                    .in_segment(i));
                }
            }
            if let Sampling::Params(ts) = &self.sampling {
                if let Some(t) = ts
                    .iter()
                    .find(|t| !(t.is_finite() && **t >= t0 && **t <= t1))
                {
                    return Err(Error::InvalidArgument {
                        name: "t",
                        reason: format!("t = {t} lies outside the segment's interval [{t0}, {t1}]"),
                    }
                    .in_segment(i));
                }
            }
            total += n as u64;
        }
        if total > u32::MAX as u64 {
            return Err(Error::InvalidArgument {
                name: "samples",
                reason: format!("{total} vertices in all exceed the 2³² − 1 the kernels index"),
            });
        }
        Ok(())
    }
}

/// The vertices of one segment.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SegmentSamples {
    /// Parameter values (f64, as requested).
    pub t: Vec<f64>,
    /// Positions (z = 0 for 2D).
    pub points: Vec<DVec3>,
    /// Tangents dP/dt, when requested.
    pub tangent: Option<Vec<DVec3>>,
    /// Unit normals, when requested.
    pub normal: Option<Vec<DVec3>>,
    /// Curvatures, when requested.
    pub curvature: Option<Vec<f64>>,
}

/// The result of a request: one entry per input segment, in input order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tessellation {
    /// Per-segment vertices.
    pub segments: Vec<SegmentSamples>,
}

/// Unit normal and curvature from the first two derivatives: the left normal and signed
/// curvature in 2D, the principal normal and |P′ × P″|/|P′|³ in 3D (zero vectors where P′ = 0).
pub(crate) fn frame(d1: DVec3, d2: DVec3, dim: Dim) -> (DVec3, f64) {
    let speed = d1.length();
    if speed == 0.0 {
        return (DVec3::ZERO, 0.0);
    }
    let tangent = d1 / speed;
    match dim {
        Dim::Two => (
            DVec3::new(-tangent.y, tangent.x, 0.0),
            (d1.x * d2.y - d1.y * d2.x) / speed.powi(3),
        ),
        Dim::Three => {
            let perp = d2 - tangent * d2.dot(tangent);
            let normal = if perp.length() > 0.0 {
                perp.normalize()
            } else {
                DVec3::ZERO
            };
            (normal, d1.cross(d2).length() / speed.powi(3))
        }
    }
}

/// Evaluate a request on the CPU with the f64 reference (the `--backend cpu` path).
pub fn evaluate_cpu(segments: &[Segment], request: &Request) -> Result<Tessellation> {
    request.validate(segments)?;
    let attrs = request.attributes;
    let out = segments
        .iter()
        .enumerate()
        .map(|(i, seg)| {
            // The sample count comes from the user: reserve first, so that too many is an error
            // rather than an abort inside the allocator.
            let n = request.count(i);
            let mut points: Vec<DVec3> = Vec::new();
            let mut t: Vec<f64> = Vec::new();
            points
                .try_reserve_exact(n)
                .and_then(|()| t.try_reserve_exact(n))
                .map_err(|_| {
                    Error::InvalidArgument {
                        name: "samples",
                        reason: format!(
                            "{n} vertices need {} MB, more than can be allocated",
                            n as u64 * 32 / 1_000_000
                        ),
                    }
                    .in_segment(i)
                })?;
            t.extend(request.params_of(i, seg));
            if request.method.is_forward() {
                points = seg.eval_forward(t.len() - 1, request.chunk_of(i, seg) as usize);
            } else {
                points.extend(t.iter().map(|&t| seg.eval_with(t, request.method)));
            }
            let mut s = SegmentSamples {
                points,
                ..SegmentSamples::default()
            };
            if attrs.needs_derivatives() {
                let d: Vec<(DVec3, DVec3)> = t
                    .iter()
                    .map(|&t| (seg.deriv_at(t, 1), seg.deriv_at(t, 2)))
                    .collect();
                let frames: Vec<(DVec3, f64)> =
                    d.iter().map(|(a, b)| frame(*a, *b, seg.dim())).collect();
                s.tangent = attrs.tangent.then(|| d.iter().map(|x| x.0).collect());
                s.normal = attrs.normal.then(|| frames.iter().map(|x| x.0).collect());
                s.curvature = attrs
                    .curvature
                    .then(|| frames.iter().map(|x| x.1).collect());
            }
            s.t = t;
            Ok(s)
        })
        .collect::<Result<_>>()?;
    Ok(Tessellation { segments: out })
}

/// The size that GPU errors are measured against: the larger of the control polygon's extent
/// (bounding-box diagonal) and its largest coordinate magnitude.
pub fn error_scale(seg: &Segment) -> f64 {
    let pts = seg.control_points();
    let (lo, hi) = pts.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let coord = pts
        .iter()
        .map(|p| p.abs().max_element())
        .fold(0.0, f64::max);
    (hi - lo).length().max(coord).max(f64::MIN_POSITIVE)
}

/// Unit roundoff of f32, 2⁻²⁴.
pub(crate) const F32_EPS: f64 = 1.0 / 16_777_216.0;

/// The documented bound on a GPU kernel's error for one segment, relative to [`error_scale`],
/// at `samples` uniform samples (see README, "Measured error bounds"):
/// - de Casteljau: 1e-5 (every level is a convex combination, so rounding stays within about
///   2n·ε·max|Pᵢ|; for positive weights the homogeneous form keeps that after the division by w);
/// - Horner: 16(n + 1)·ε (the nested sums have positive-weighted terms bounded by M/(1 − u)ⁿ that
///   the final (1 − u)ⁿ cancels, plus the rounding of that power);
/// - forward differencing: [`crate::bernstein::forward_error_bound`] in f32 for the walk length,
///   times max|wᵢ(Pᵢ − c, 1)| / (min wᵢ · scale) for the curve moved by its first control point
///   c, which the kernels walk (the cost of the homogeneous division), plus the rounding of that
///   move (both derived at `forward_terms` in this module's source).
pub fn documented_bound(method: Method, seg: &Segment, samples: u32, chunk: u32) -> f64 {
    let n = seg.degree();
    match method {
        Method::DeCasteljau => 1e-5,
        Method::Horner => 16.0 * (n as f64 + 1.0) * F32_EPS,
        Method::ForwardClassic | Method::ForwardChunked => {
            let chunk = match (method, chunk) {
                (Method::ForwardClassic, _) => usize::MAX,
                (_, AUTO_CHUNK) => auto_chunk(seg, samples) as usize,
                (_, c) => c as usize,
            };
            let fb = crate::cpu::bernstein::forward_error_bound(
                n,
                samples.max(2) as usize - 1,
                chunk,
                F32_EPS,
            );
            let (factor, moved) = forward_terms(seg);
            (fb * factor + moved).max(1e-5)
        }
    }
}

/// The two terms of forward differencing's error relative to [`error_scale`]:
///
/// - **The factor** that turns [`crate::bernstein::forward_error_bound`], relative to the
///   largest magnitude of the walked values, into an error relative to the segment's scale. The
///   kernels walk the curve moved by its first control point c, Hᵢ′ = Hᵢ − wᵢ(c, 0), and add c
///   back to every vertex. Each homogeneous coordinate walks on its own, so the walk leaves the
///   moved x·w within the bound times M′ = max|wᵢ(Pᵢ − c)| and w within the bound times
///   W = max|wᵢ|; the division by w ≥ `w_min` turns that into (M′ + E·W)/`w_min`, E = max|Pᵢ − c| (the
///   convex hull bounds |x − c|). With every weight 1 the kernels take w = 1 exactly
///   (`FLAG_UNIT_WEIGHTS`) and the factor is E alone. Either way it grows with the curve's extent,
///   not with its distance from the origin: on the bench's cubics (coordinates 500 ± 100) it is
///   about a third of the unmoved M/`w_min` (M the largest |Hᵢ|), and their automatic chunk at
///   64 samples 15 or more instead of 6. (The hull arguments take positive weights, as `w_min`
///   does throughout.)
/// - **The rounding of that move** in f32. Moving Hᵢ by −wᵢ(c, 0) rounds the product and the
///   difference: each moved point is off by at most ε(|wᵢPᵢ| + 2|wᵢ||c|), which moves the curve
///   (Σ Bᵢδᵢ / Σ Bᵢwᵢ) by at most that over `w_min`. Adding c back to a vertex x − c rounds once
///   more, by at most ε|x| ≤ ε·max|Pᵢ| (the convex hull). Twice their sum covers the rounding of c
///   itself and of these bounds.
fn forward_terms(seg: &Segment) -> (f64, f64) {
    let mut c = None;
    let (mut m, mut extent, mut moved, mut hull) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let (mut wmin, mut wmax, mut unit) = (f64::INFINITY, 0.0f64, true);
    seg.for_each_homogeneous(|h| {
        let x = h.truncate() / h.w;
        let c = *c.get_or_insert(x);
        m = m.max((h.truncate() - h.w * c).length());
        extent = extent.max((x - c).length());
        moved = moved.max(h.truncate().length() + 2.0 * h.w.abs() * c.length());
        hull = hull.max(x.length());
        wmin = wmin.min(h.w.abs());
        wmax = wmax.max(h.w.abs());
        unit &= h.w == 1.0;
    });
    let scale = error_scale(seg);
    // With every weight 1 the kernels take w = 1 (FLAG_UNIT_WEIGHTS), so only the walk of x − c
    // errs; otherwise the walked w errs too, by the bound times max|wᵢ|, and the division turns
    // that into |x − c|·δw/w.
    let factor = if unit { extent } else { m + extent * wmax };
    (
        factor / (wmin * scale),
        2.0 * F32_EPS * (moved / wmin + hull) / scale,
    )
}

/// The re-anchoring distance of chunked forward differencing for `seg` at `samples` uniform
/// samples: the longest chunk c ≤ [`MAX_AUTO_CHUNK`] whose f32 error bound
/// ([`crate::bernstein::forward_error_bound`] times the factor of the moved curve, relative to
/// [`error_scale`]) plus the rounding of the move ([`documented_bound`]) is within [`FORWARD_TARGET`]; 1 (every vertex an
/// exact anchor) when none is. The bound grows with c, so
/// this is the fastest chunk that keeps the de Casteljau kernel's accuracy. Bounds are cached per
/// degree and step count.
pub fn auto_chunk(seg: &Segment, samples: u32) -> u32 {
    use std::cell::RefCell;
    use std::collections::HashMap;
    thread_local! {
        static BOUNDS: RefCell<HashMap<(usize, usize), Vec<f64>>> = RefCell::new(HashMap::new());
    }
    let steps = samples.max(2) as usize - 1;
    let n = seg.degree();
    // What the move's rounding leaves of the target (nothing: every vertex an anchor).
    let (factor, moved) = forward_terms(seg);
    let limit = (FORWARD_TARGET - moved) / factor;
    BOUNDS.with(|cache| {
        let mut cache = cache.borrow_mut();
        let bounds = cache.entry((n, steps)).or_insert_with(|| {
            let longest = (steps + 1).min(MAX_AUTO_CHUNK as usize);
            (1..=longest)
                .map(|c| crate::cpu::bernstein::forward_error_bound(n, steps, c, F32_EPS))
                .collect()
        });
        // bounds[c − 1] grows with c: the number of chunks within the limit is the longest.
        bounds.partition_point(|b| *b <= limit).max(1) as u32
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BezierCurve, RationalBezier};
    use glam::{DVec2, DVec3};

    #[test]
    fn automatic_chunks_follow_the_error_bound() {
        let cubic = Segment::Polynomial(
            BezierCurve::new_2d(&[
                DVec2::new(0.0, 0.0),
                DVec2::new(1.0, 2.0),
                DVec2::new(3.0, 2.0),
                DVec2::new(4.0, 0.0),
            ])
            .unwrap(),
        );
        let points: Vec<DVec3> = (0..31)
            .map(|i| DVec3::new(i as f64, ((i * 7) % 5) as f64, 0.0))
            .collect();
        let weights: Vec<f64> = (0..31).map(|i| 1.0 + (i % 3) as f64).collect();
        let high = Segment::Rational(RationalBezier::new(points, weights, Dim::Two).unwrap());
        // Low degree, many samples: long chunks; degree 30 at 33 samples: every vertex anchored.
        let c = auto_chunk(&cubic, 1025);
        assert!((2..=MAX_AUTO_CHUNK).contains(&c), "cubic chunk {c}");
        assert_eq!(auto_chunk(&high, 33), 1);
        // Fewer steps than the degree: direct evaluation, the chunk is moot but stays in range.
        assert!(auto_chunk(&high, 9) >= 1);
        for (seg, samples) in [(&cubic, 9), (&cubic, 33), (&cubic, 1025), (&high, 129)] {
            let c = auto_chunk(seg, samples);
            let (factor, moved) = forward_terms(seg);
            let fb = |c: u32| {
                crate::cpu::bernstein::forward_error_bound(
                    seg.degree(),
                    samples as usize - 1,
                    c as usize,
                    F32_EPS,
                ) * factor
                    + moved
            };
            // The chosen chunk meets the target (unless nothing does), the next one would not.
            assert!(c == 1 || fb(c) <= FORWARD_TARGET, "{samples}: chunk {c}");
            if c < MAX_AUTO_CHUNK && (c as usize) < samples as usize {
                assert!(
                    fb(c + 1) > FORWARD_TARGET,
                    "{samples}: chunk {c} is not the longest"
                );
            }
            let request = Request::uniform(samples).method(Method::ForwardChunked);
            assert_eq!(request.chunk_of(0, seg), c);
            assert_eq!(
                request.chunk(8).chunk_of(0, seg),
                8,
                "an explicit chunk overrides"
            );
        }
    }
}
