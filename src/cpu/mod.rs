//! The f64 CPU reference: curve math with no GPU dependency.

pub mod arc;
pub mod arclen;
pub mod bernstein;
pub mod continuity;
pub mod curve;
pub mod distance;
pub mod explicit;
pub mod gamma;
pub mod hull;
pub mod segment;
