//! How a path is painted: a solid colour or a linear or radial gradient (SVG 1.1 §13.2, with
//! SVG 2's focal radius). The CPU rasterizer evaluates [`Gradient::color_at`] at each pixel's
//! centre; the GPU fill evaluates its WGSL twin `gradient_color` in `shaders/fill_paths.wgsl` at
//! each (sub-)pixel's centre, from the same stops.

use glam::{DAffine2, DVec2};

/// What fills a path's inside.
#[derive(Clone, Debug, PartialEq)]
pub enum Paint {
    /// Straight (not premultiplied) RGBA in [0, 1], opacity included.
    Solid([f64; 4]),
    /// A gradient (boxed: most paths are solid).
    Gradient(Box<Gradient>),
}

impl Paint {
    /// The paint with its alpha multiplied by `opacity`.
    pub fn with_opacity(mut self, opacity: f64) -> Paint {
        match &mut self {
            Paint::Solid(c) => c[3] *= opacity,
            Paint::Gradient(g) => g.stops.iter_mut().for_each(|s| s.color[3] *= opacity),
        }
        self
    }

    /// Whether nothing it paints can be visible (fully transparent everywhere).
    pub fn is_invisible(&self) -> bool {
        match self {
            Paint::Solid(c) => c[3] <= 0.0,
            Paint::Gradient(g) => g.stops.iter().all(|s| s.color[3] <= 0.0),
        }
    }

    /// The paint mapped with its path by `m` (drawing → new drawing coordinates).
    pub(crate) fn transformed(&self, m: DAffine2) -> Paint {
        match self {
            Paint::Solid(c) => Paint::Solid(*c),
            Paint::Gradient(g) => Paint::Gradient(Box::new(Gradient {
                transform: m * g.transform,
                ..(**g).clone()
            })),
        }
    }
}

/// The geometry of a gradient, in its own coordinates (see [`Gradient::transform`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GradientKind {
    /// Colour by the projection onto the line from `start` (offset 0) to `end` (offset 1).
    Linear {
        /// Where offset 0 is.
        start: DVec2,
        /// Where offset 1 is.
        end: DVec2,
    },
    /// Two-point conical: the circles from (`focus`, `focal_radius`) at offset 0 to (`center`,
    /// `radius`) at offset 1; a point takes the largest offset whose circle passes through it.
    Radial {
        /// The end circle's centre (SVG `cx`, `cy`).
        center: DVec2,
        /// The end circle's radius (SVG `r`).
        radius: f64,
        /// The start circle's centre (SVG `fx`, `fy`).
        focus: DVec2,
        /// The start circle's radius (SVG 2 `fr`).
        focal_radius: f64,
    },
}

/// What happens beyond offsets 0 and 1 (SVG `spreadMethod`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spread {
    /// The end colours continue.
    Pad,
    /// The gradient mirrors back and forth.
    Reflect,
    /// The gradient starts over.
    Repeat,
}

/// One colour stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GradientStop {
    /// Offset in [0, 1], not below the previous stop's.
    pub offset: f64,
    /// Straight RGBA in [0, 1], stop opacity and paint opacity included.
    pub color: [f64; 4],
}

/// A linear or radial gradient.
#[derive(Clone, Debug, PartialEq)]
pub struct Gradient {
    /// The geometry.
    pub kind: GradientKind,
    /// Gradient coordinates → drawing coordinates (SVG's `gradientTransform` after the path's
    /// user space, the bounding box mapping included for `objectBoundingBox` units).
    pub transform: DAffine2,
    /// Beyond offsets 0 and 1.
    pub spread: Spread,
    /// At least one stop, offsets non-decreasing in [0, 1].
    pub stops: Vec<GradientStop>,
}

impl Gradient {
    /// The offset at gradient-space point `q` before spreading, or `None` where a radial gradient
    /// paints nothing (outside both circles' cone).
    pub fn offset_at(&self, q: DVec2) -> Option<f64> {
        match self.kind {
            GradientKind::Linear { start, end } => {
                let d = end - start;
                let len2 = d.length_squared();
                Some(if len2 > 0.0 {
                    (q - start).dot(d) / len2
                } else {
                    0.0
                })
            }
            GradientKind::Radial {
                center,
                radius,
                focus,
                focal_radius,
            } => radial_offset(
                q - focus,
                center - focus,
                focal_radius,
                radius - focal_radius,
            ),
        }
    }

    /// The straight RGBA colour at drawing point `p` (transparent where nothing is painted).
    pub fn color_at(&self, p: DVec2) -> [f64; 4] {
        match self.inverse() {
            Some(inv) => self.color_at_gradient_point(inv.transform_point2(p)),
            None => [0.0; 4],
        }
    }

    /// Drawing → gradient coordinates, or `None` for a degenerate transform (nothing painted).
    pub(crate) fn inverse(&self) -> Option<DAffine2> {
        let det = self.transform.matrix2.determinant();
        (det.is_finite() && det != 0.0).then(|| self.transform.inverse())
    }

    /// The straight RGBA colour at gradient-space point `q`.
    pub(crate) fn color_at_gradient_point(&self, q: DVec2) -> [f64; 4] {
        match self.offset_at(q) {
            Some(t) => self.color_of_offset(spread(t, self.spread)),
            None => [0.0; 4],
        }
    }

    /// The colour at offset `t` in [0, 1]: the stops interpolated in straight RGBA (end colours
    /// beyond the first and last stop; where two stops share an offset, the later one from it).
    pub fn color_of_offset(&self, t: f64) -> [f64; 4] {
        let Some(first) = self.stops.first() else {
            return [0.0; 4];
        };
        if t.is_nan() || t < first.offset {
            return first.color;
        }
        // The first stop beyond t (binary search: a gradient may have many thousands of stops).
        let next = self.stops.partition_point(|s| s.offset <= t);
        if next < self.stops.len() {
            let (a, b) = (self.stops[next - 1], self.stops[next]);
            let span = b.offset - a.offset;
            let u = if span > 0.0 {
                ((t - a.offset) / span).clamp(0.0, 1.0)
            } else {
                1.0
            };
            return std::array::from_fn(|i| a.color[i] + (b.color[i] - a.color[i]) * u);
        }
        self.stops[self.stops.len() - 1].color
    }
}

/// `t` mapped into [0, 1] by the spread method.
pub(crate) fn spread(t: f64, spread: Spread) -> f64 {
    match spread {
        Spread::Pad => t.clamp(0.0, 1.0),
        Spread::Repeat => t - t.floor(),
        Spread::Reflect => {
            let m = t.rem_euclid(2.0);
            if m > 1.0 {
                2.0 - m
            } else {
                m
            }
        }
    }
}

/// The largest t with r(t) = r₀ + t·dr ≥ 0 and |p − t·c| = r(t), for p and c relative to the
/// focus: (c·c − dr²)·t² − 2(p·c + r₀·dr)·t + (p·p − r₀²) = 0.
fn radial_offset(p: DVec2, c: DVec2, r0: f64, dr: f64) -> Option<f64> {
    let a = c.length_squared() - dr * dr;
    let b = p.dot(c) + r0 * dr;
    let k = p.length_squared() - r0 * r0;
    let ok = |t: f64| t.is_finite() && r0 + t * dr >= 0.0;
    if a.abs() <= 1e-12 * (c.length_squared() + dr * dr) {
        // Linear: the focus circle touches the end circle from inside.
        let t = k / (2.0 * b);
        return ok(t).then_some(t);
    }
    let disc = b * b - a * k;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    let (t1, t2) = ((b + s) / a, (b - s) / a);
    let (hi, lo) = (t1.max(t2), t1.min(t2));
    if ok(hi) {
        Some(hi)
    } else if ok(lo) {
        Some(lo)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grad(kind: GradientKind, spread: Spread) -> Gradient {
        Gradient {
            kind,
            transform: DAffine2::IDENTITY,
            spread,
            stops: vec![
                GradientStop {
                    offset: 0.0,
                    color: [1.0, 0.0, 0.0, 1.0],
                },
                GradientStop {
                    offset: 1.0,
                    color: [0.0, 0.0, 1.0, 1.0],
                },
            ],
        }
    }

    #[test]
    fn linear_offsets_and_spreads() {
        let kind = GradientKind::Linear {
            start: DVec2::new(10.0, 0.0),
            end: DVec2::new(20.0, 0.0),
        };
        let g = grad(kind, Spread::Pad);
        assert_eq!(g.offset_at(DVec2::new(15.0, 7.0)), Some(0.5));
        assert_eq!(g.color_at(DVec2::new(15.0, 7.0)), [0.5, 0.0, 0.5, 1.0]);
        assert_eq!(g.color_at(DVec2::new(0.0, 0.0)), [1.0, 0.0, 0.0, 1.0]);
        assert_eq!(spread(1.25, Spread::Repeat), 0.25);
        assert_eq!(spread(1.25, Spread::Reflect), 0.75);
        assert_eq!(spread(-0.25, Spread::Reflect), 0.25);
    }

    #[test]
    fn radial_offset_is_the_circle_through_the_point() {
        // Concentric: t = |p − c| / r.
        let g = grad(
            GradientKind::Radial {
                center: DVec2::new(50.0, 50.0),
                radius: 40.0,
                focus: DVec2::new(50.0, 50.0),
                focal_radius: 0.0,
            },
            Spread::Pad,
        );
        let t = g.offset_at(DVec2::new(80.0, 50.0)).unwrap();
        assert!((t - 0.75).abs() < 1e-12, "{t}");
        // Off-centre focus: the point lies on the interpolated circle of its offset.
        let (c, r, f, fr) = (DVec2::new(50.0, 50.0), 40.0, DVec2::new(60.0, 45.0), 5.0);
        let g = grad(
            GradientKind::Radial {
                center: c,
                radius: r,
                focus: f,
                focal_radius: fr,
            },
            Spread::Pad,
        );
        for p in [
            DVec2::new(20.0, 50.0),
            DVec2::new(61.0, 46.0),
            DVec2::new(50.0, 89.0),
        ] {
            let t = g.offset_at(p).unwrap();
            let centre = f + (c - f) * t;
            let radius = fr + (r - fr) * t;
            assert!(((p - centre).length() - radius).abs() < 1e-9, "{p} {t}");
        }
    }
}
