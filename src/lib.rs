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

//!
//! # Features and layers
//!
//! Each layer depends only on the ones above it:
//!
//! | layer | module | feature |
//! |---|---|---|
//! | CPU curve math (f64 reference) | crate root, [`eval`], [`bernstein`], [`arc`], … | always |
//! | tolerance policy and its f64 reference | [`tolerance`] | always |
//! | GPU engines (wgpu) | `gpu` | `gpu` plus a backend: `vulkan`, `metal`, `dx12`, `gles`, `webgpu` |
//! | outlines and raster | `raster` | `raster` |
//! | GPU-vs-CPU reports and benchmarks | `validate` | `validate` |
//! | the `casteljau` command | `src/bin/casteljau/` | `cli` |
//!
//! The default features are everything (`cli` and every backend). An embedder writes
//! `casteljau = { version = "0.1", default-features = false, features = ["gpu"] }` and turns
//! on the backends it wants (here or on its own `wgpu`). The engines take the caller's
//! `wgpu::Device`; it must come from the same wgpu, version 30, re-exported as `casteljau::wgpu`.
#![warn(unreachable_pub)]

mod cpu;
mod error;

pub use cpu::curve::{
    points_from_coords, project, BezierCurve, Curve, Dim, RationalBezier, MAX_DEGREE,
};
pub use cpu::eval;
pub use cpu::gamma::GammaCubic;
pub use cpu::segment::{Method, Segment};
pub use cpu::{arc, arclen, bernstein, continuity, distance, explicit, hull};
pub use error::{Error, Result};
pub use eval::{evaluate_cpu, AttributeSet, Request, Sampling, SegmentSamples, Tessellation};
pub mod stroke;
pub mod tolerance;

#[cfg(feature = "gpu")]
pub mod gpu;
/// The wgpu this crate is built against (version 30): create devices with it.
#[cfg(feature = "gpu")]
pub use wgpu;

#[cfg(feature = "raster")]
pub mod raster;
#[cfg(feature = "validate")]
pub mod validate;

#[cfg(all(test, feature = "gpu"))]
mod layout_tests;
