//! Dashes at exact arc length: the dash pattern cut along each segment by its measured length
//! (Gauss–Legendre, inverted by Newton's method), zero-length dashes as dots.

use super::*;

/// Arc length along one segment: cumulative lengths at 32 equal parameter steps (16-point
/// Gauss–Legendre per step), inverted by Newton's method on s′(t) = |P′(t)|.
pub(super) struct Measured<'a> {
    pub(super) seg: &'a Segment,
    pub(super) knots: Vec<f64>,
    pub(super) cum: Vec<f64>,
    pub(super) rule: &'a [(f64, f64)],
}

impl<'a> Measured<'a> {
    const STEPS: usize = 32;

    pub(super) fn new(seg: &'a Segment, rule: &'a [(f64, f64)]) -> Self {
        let (t0, t1) = seg.interval();
        let knots: Vec<f64> = (0..=Self::STEPS)
            .map(|i| t0 + (t1 - t0) * i as f64 / Self::STEPS as f64)
            .collect();
        let mut cum = vec![0.0];
        for w in knots.windows(2) {
            let last = cum[cum.len() - 1];
            cum.push(last + Self::gl(seg, rule, w[0], w[1]));
        }
        Measured {
            seg,
            knots,
            cum,
            rule,
        }
    }

    pub(super) fn gl(seg: &Segment, rule: &[(f64, f64)], a: f64, b: f64) -> f64 {
        let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
        rule.iter()
            .map(|(x, w)| w * seg.deriv_at(c + h * x, 1).truncate().length())
            .sum::<f64>()
            * h
    }

    pub(super) fn length(&self) -> f64 {
        self.cum[self.cum.len() - 1]
    }

    /// The parameter at arc length `s` from the start (clamped to the segment).
    pub(super) fn param(&self, s: f64) -> f64 {
        let s = s.clamp(0.0, self.length());
        let i = self.cum.partition_point(|&c| c <= s).clamp(1, Self::STEPS) - 1;
        let (ta, tb) = (self.knots[i], self.knots[i + 1]);
        let (ca, cb) = (self.cum[i], self.cum[i + 1]);
        if cb <= ca {
            return ta;
        }
        let (mut lo, mut hi) = (ta, tb);
        let mut t = ta + (tb - ta) * (s - ca) / (cb - ca);
        for _ in 0..8 {
            let f = ca + Self::gl(self.seg, self.rule, ta, t) - s;
            if f > 0.0 {
                hi = t;
            } else {
                lo = t;
            }
            if f == 0.0 {
                break;
            }
            let speed = self.seg.deriv_at(t, 1).truncate().length();
            let next = t - f / speed;
            // Newton inside the bracket, else bisection.
            t = if speed > 0.0 && next >= lo && next <= hi {
                next
            } else {
                0.5 * (lo + hi)
            };
        }
        t
    }

    /// The segment between arc lengths `a` < `b`, or `None` when it is empty.
    pub(super) fn piece(&self, a: f64, b: f64) -> Option<Segment> {
        let (t0, t1) = self.seg.interval();
        let (ta, tb) = (
            if a <= 0.0 { t0 } else { self.param(a) },
            if b >= self.length() {
                t1
            } else {
                self.param(b)
            },
        );
        if tb.partial_cmp(&ta) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        if (ta, tb) == (t0, t1) {
            return Some(self.seg.clone());
        }
        match self.seg {
            Segment::Polynomial(c) => c.subsegment(ta, tb).ok().map(Segment::Polynomial),
            Segment::Rational(c) => c.subsegment(ta, tb).ok().map(Segment::Rational),
        }
    }

    /// The point and unit tangent at arc length `s`.
    pub(super) fn frame(&self, s: f64) -> (DVec2, DVec2) {
        let t = self.param(s);
        let d = self.seg.deriv_at(t, 1).truncate().normalize_or_zero();
        let d = if d == DVec2::ZERO || !d.is_finite() {
            end_tangents(self.seg).map_or(DVec2::X, |e| e.0)
        } else {
            d
        };
        (self.seg.eval(t).truncate(), d)
    }
}

/// Most dashes one call cuts (before anything is allocated for them).
pub(crate) const MAX_DASHES: usize = MAX_STROKE_POINTS / 16;

/// About how many dash entries `pattern` runs through over `length` (NaN for a bad length).
pub(super) fn dash_count(pattern: &[f64], length: f64) -> f64 {
    let period: f64 = pattern.iter().sum();
    (length / period + 1.0) * pattern.len() as f64
}

/// The segments of a subpath that have a direction (the others stroke to nothing).
pub(super) fn directed_segments(sub: &Subpath) -> Vec<Segment> {
    sub.segments
        .iter()
        .filter(|s| end_tangents(s).is_some())
        .cloned()
        .collect()
}

/// Append the closing line of a closed subpath whose ends differ to its directed segments.
pub(super) fn close_dash_line(sub: &Subpath, segs: &mut Vec<Segment>) -> Result<()> {
    if sub.closed && !segs.is_empty() {
        let (a, b) = (&segs[0], &segs[segs.len() - 1]);
        let (start, end) = (
            a.eval(a.interval().0).truncate(),
            b.eval(b.interval().1).truncate(),
        );
        if start != end {
            segs.push(Segment::Polynomial(crate::BezierCurve::new_2d(&[
                end, start,
            ])?));
        }
    }
    Ok(())
}

/// Whether dashing `subpaths` with `style` would cut more than the dash limit
/// ([`dash_subpaths`] refuses such a pattern): the rasterizer leaves such a stroke out with a
/// warning, as resvg does, instead of failing the whole file.
#[cfg(feature = "raster")]
pub(crate) fn too_many_dashes(subpaths: &[Subpath], style: &StrokeStyle) -> bool {
    let Some(pattern) = style.pattern() else {
        return false;
    };
    let rule = crate::cpu::arclen::gauss_legendre(16);
    let mut budget = 0.0f64;
    for sub in subpaths {
        let mut segs = directed_segments(sub);
        if close_dash_line(sub, &mut segs).is_err() {
            return false;
        }
        let length: f64 = segs.iter().map(|s| Measured::new(s, &rule).length()).sum();
        budget += dash_count(&pattern, length);
    }
    budget.is_nan() || budget > MAX_DASHES as f64
}

/// Where a subpath starts in `pattern` (even count, positive sum) at `offset`: the entry, and
/// the length left of it.
pub(super) fn dash_start(pattern: &[f64], offset: f64) -> (usize, f64) {
    let period: f64 = pattern.iter().sum();
    let mut phase = offset.rem_euclid(period);
    let mut i = 0;
    while phase >= pattern[i] && phase > 0.0 {
        phase -= pattern[i];
        i = (i + 1) % pattern.len();
    }
    (i, pattern[i] - phase)
}

/// A line `epsilon` long from `p` along `u`: a dot that round and square caps draw.
pub(super) fn dot_line(p: DVec2, u: DVec2, epsilon: f64) -> Result<Subpath> {
    let line = crate::BezierCurve::new_2d(&[p, p + u * epsilon])?;
    Ok(Subpath::open(vec![Segment::Polynomial(line)]))
}

/// `subpaths` drawn with `style` as solid subpaths, for strokers that take no dashes (the GPU
/// stroke): each dash becomes an open subpath of sub-curves, cut at exact arc length (16-point
/// Gauss–Legendre, inverted by Newton's method, not the flattened polyline's length that
/// [`stroke_cpu`] uses, so cuts may differ by the flattening's length error). Zero-length dashes
/// and subpaths become lines `epsilon` long along the path (subpaths: along x, as SVG says), so
/// that round and square caps draw their dots (nothing with butt caps). A closed subpath whose
/// pattern is on at its start and end joins its last dash to its first.
pub fn dash_subpaths(
    subpaths: &[Subpath],
    style: &StrokeStyle,
    epsilon: f64,
) -> Result<Vec<Subpath>> {
    style.validate()?;
    let rule = crate::cpu::arclen::gauss_legendre(16);
    let pattern = style.pattern();
    let dots = style.cap != Cap::Butt;
    let mut out = Vec::new();
    let mut budget = 0.0f64;
    for sub in subpaths {
        let mut segs = directed_segments(sub);
        if segs.is_empty() {
            if dots {
                out.push(dot_line(sub.start, DVec2::X, epsilon)?);
            }
            continue;
        }
        let Some(pattern) = &pattern else {
            out.push(Subpath {
                segments: segs,
                ..sub.clone()
            });
            continue;
        };
        close_dash_line(sub, &mut segs)?;
        let measured: Vec<Measured> = segs.iter().map(|s| Measured::new(s, &rule)).collect();
        let length: f64 = measured.iter().map(Measured::length).sum();
        budget += dash_count(pattern, length);
        if budget.is_nan() || budget > MAX_DASHES as f64 {
            return Err(Error::InvalidArgument {
                name: "dash",
                reason: format!("the pattern makes more than {MAX_DASHES} dashes on these paths"),
            });
        }
        let (mut i, mut left) = dash_start(pattern, style.dash_offset);
        let mut on = i % 2 == 0;
        let starts_on = on;
        let mut dashes: Vec<Subpath> = Vec::new();
        let mut cur: Vec<Segment> = Vec::new();
        for m in &measured {
            let len = m.length();
            let mut pos = 0.0;
            while len - pos > left {
                let cut = pos + left;
                if on {
                    cur.extend(m.piece(pos, cut));
                    if cur.is_empty() {
                        if dots {
                            let (p, u) = m.frame(cut);
                            dashes.push(dot_line(p, u, epsilon)?);
                        }
                    } else {
                        dashes.push(Subpath::open(std::mem::take(&mut cur)));
                    }
                }
                pos = cut;
                on = !on;
                i = (i + 1) % pattern.len();
                left = pattern[i];
            }
            left -= len - pos;
            if on {
                cur.extend(m.piece(pos, len));
            }
        }
        let ends_on = on && !cur.is_empty();
        if ends_on {
            dashes.push(Subpath::open(cur));
        }
        if sub.closed && starts_on && ends_on {
            if dashes.len() == 1 {
                out.push(Subpath {
                    start: sub.start,
                    segments: segs,
                    closed: true,
                });
                continue;
            }
            let first = dashes.remove(0);
            if let Some(last) = dashes.last_mut() {
                last.segments.extend(first.segments);
            }
        }
        out.extend(dashes);
    }
    Ok(out)
}
