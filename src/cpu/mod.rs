//! The f64 CPU reference: curve math with no GPU dependency.

pub mod arc;
pub mod arclen;
pub mod bernstein;
pub mod continuity;
pub(crate) mod curve;
pub mod distance;
pub mod eval;
pub mod explicit;
pub(crate) mod gamma;
pub mod hull;
pub(crate) mod segment;
