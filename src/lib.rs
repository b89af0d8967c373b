//! casteljau: GPU compute tessellation of polynomial and rational Bézier curves, with an f64 CPU
//! reference that every GPU result is checked against.
//!
//! The CPU reference implements the curve math of the textbook chapter on Bézier curves and of
//! Isacoff & Bailey's shape-parameter cubic: evaluation (de Casteljau, Horner, forward
//! differencing), subdivision, degree elevation, derivatives, curvature, bounding boxes, convex
//! hulls, curve distances, continuity, exact circles, reparametrization, explicit curves,
//! integration and arc length.
//!
//! ```
//! use casteljau::{RationalBezier, Curve};
//! use glam::DVec2;
//!
//! // The textbook's worked example (§2.9.3): κ(0) = 2/25.
//! let c = RationalBezier::new_2d(
//!     &[DVec2::new(0.0, 0.0), DVec2::new(4.0, 3.0), DVec2::new(0.0, 5.0)],
//!     &[1.0, 2.0, 4.0],
//! )?;
//! assert!((c.start_curvature() - 2.0 / 25.0).abs() < 1e-15);
//! assert!((c.curvature(0.0) - 2.0 / 25.0).abs() < 1e-13);
//! // A quarter circle through (1, 0) and (0, 1) stays on the unit circle.
//! let arc = casteljau::arc::arc_quadratic(DVec2::ZERO, 1.0, 0.0, std::f64::consts::FRAC_PI_2)?;
//! assert!((arc.eval(0.3).length() - 1.0).abs() < 1e-15);
//! # Ok::<(), casteljau::Error>(())
//! ```

mod cpu;
mod error;

pub use cpu::curve::{
    points_from_coords, project, BezierCurve, Curve, Dim, RationalBezier, MAX_DEGREE,
};
pub use cpu::gamma::GammaCubic;
pub use cpu::{arc, arclen, bernstein, continuity, distance, explicit, hull};
pub use error::{Error, Result};
pub mod eval;
pub mod gpu;
pub use cpu::segment::{Method, Segment};
pub use eval::{evaluate_cpu, AttributeSet, Request, Sampling, SegmentSamples, Tessellation};
pub mod bench;
pub mod demo;
pub mod io;
pub mod outline;
pub mod plot;
pub mod random;
pub mod raster;
pub mod tolerance;
pub mod validate;
