//! The crate's one error type.

use thiserror::Error;

/// Every user-facing failure of casteljau.
///
/// Variants that concern one input item name it (segment index, point index, field), so a caller
/// can point at the bad data.
#[derive(Debug, Error, Clone)]
#[non_exhaustive]
pub enum Error {
    /// A curve needs at least two control points (degree n ≥ 1).
    #[error("a Bézier curve needs at least 2 control points, got {got}")]
    TooFewPoints {
        /// How many points were given.
        got: usize,
    },
    /// Degree above what the GPU kernels support.
    #[error("degree {degree} exceeds the maximum supported degree {max}")]
    DegreeTooHigh {
        /// Requested degree.
        degree: usize,
        /// Largest supported degree.
        max: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("control point {index} has a non-finite coordinate ({value})")]
    NonFiniteCoordinate {
        /// Index of the control point.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// Points with different numbers of coordinates, or a dimension other than 2 or 3.
    #[error(
        "control point {index} has {got} coordinate{}, expected {expected} (points are [x, y] or [x, y, z], one dimension per segment)",
        if *got == 1 { "" } else { "s" }
    )]
    DimensionMismatch {
        /// Index of the control point.
        index: usize,
        /// Coordinates found.
        got: usize,
        /// Coordinates expected (2 or 3).
        expected: usize,
    },
    /// A weight is NaN or infinite.
    #[error("weight {index} is not finite ({value})")]
    NonFiniteWeight {
        /// Index of the weight.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// Number of weights differs from number of points.
    #[error("{weights} weights given for {points} control points")]
    WeightCount {
        /// Number of weights.
        weights: usize,
        /// Number of control points.
        points: usize,
    },
    /// The rational denominator vanishes (or changes sign) on the parameter interval.
    #[error("the rational denominator w(t) vanishes at t ≈ {t} inside the interval [{t0}, {t1}]")]
    DenominatorRoot {
        /// Parameter where w(t) = 0.
        t: f64,
        /// Interval start.
        t0: f64,
        /// Interval end.
        t1: f64,
    },
    /// Every weight is zero (or subnormal): the denominator vanishes on the whole interval.
    #[error("every weight is 0: the rational denominator w(t) vanishes everywhere")]
    ZeroDenominator,
    /// A value that f64 holds but the GPU's f32 arithmetic cannot.
    #[error("{what} {value:e} is outside what the GPU's f32 arithmetic holds (|x| ≤ 3.4e38, non-zero |w| ≥ 1.2e-38)")]
    OutsideF32 {
        /// Which value ("coordinate of control point 2", "weight 1").
        what: String,
        /// The value.
        value: f64,
    },
    /// The GPU computed a non-finite vertex: f32 overflowed inside the evaluation (the inputs fit).
    #[error("the GPU result at vertex {vertex} is not finite ({value}): f32 overflowed while evaluating")]
    NonFiniteResult {
        /// Index of the vertex within the segment.
        vertex: usize,
        /// The coordinate found.
        value: f64,
    },
    /// The parameter interval is not finite or not increasing.
    #[error("invalid parameter interval [{t0}, {t1}]: need finite t0 < t1")]
    BadInterval {
        /// Interval start.
        t0: f64,
        /// Interval end.
        t1: f64,
    },
    /// A parameter or option outside its documented domain.
    #[error("invalid {name}: {reason}")]
    InvalidArgument {
        /// Which parameter.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// An error in one segment of a batch, wrapped with its index.
    #[error("segment {index}: {source}")]
    Segment {
        /// Index of the segment in the input.
        index: usize,
        /// What is wrong with it.
        #[source]
        source: Box<Error>,
    },
    /// No GPU adapter (not even a software one) could be found.
    #[error("no GPU adapter found{detail}")]
    NoAdapter {
        /// What was asked for (backends, adapter name), or empty.
        detail: String,
    },
    /// Requesting a device from the adapter failed.
    #[cfg(feature = "gpu")]
    #[error("could not create a GPU device")]
    Device(#[source] std::sync::Arc<wgpu::RequestDeviceError>),
    /// The GPU reported an error (validation, out of memory, device lost).
    #[cfg(feature = "gpu")]
    #[error("GPU error")]
    Wgpu(#[source] std::sync::Arc<wgpu::Error>),
    /// Waiting for the GPU failed.
    #[cfg(feature = "gpu")]
    #[error("waiting for the GPU failed")]
    Poll(#[source] std::sync::Arc<wgpu::PollError>),
    /// Mapping a read-back buffer failed.
    #[cfg(feature = "gpu")]
    #[error("reading a GPU buffer back failed")]
    Map(#[source] wgpu::BufferAsyncError),
    /// A GPU result that breaks an invariant (a bug or a faulty driver), or a read-back that could
    /// not be completed.
    #[error("GPU error: {0}")]
    Gpu(String),
    /// Reading or writing a file failed.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        reason: String,
    },
    /// An input document (SVG, font) is invalid or unsupported.
    #[error("{path}: {reason}")]
    Input {
        /// The file.
        path: String,
        /// What is wrong, with the line where known.
        reason: String,
    },
    /// An input file could not be parsed.
    #[error("{path}:{line}:{column}: {reason}")]
    Parse {
        /// The file.
        path: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong.
        reason: String,
    },
}

impl Error {
    /// This error and its sources, joined by ": " (what a command line prints).
    pub fn report(&self) -> String {
        let mut text = self.to_string();
        let mut source = std::error::Error::source(self);
        while let Some(e) = source {
            let part = e.to_string();
            if !text.ends_with(&part) {
                text.push_str(": ");
                text.push_str(&part);
            }
            source = e.source();
        }
        text
    }

    /// Wrap this error with the index of the segment it concerns.
    pub fn in_segment(self, index: usize) -> Error {
        Error::Segment {
            index,
            source: Box::new(self),
        }
    }
}

#[cfg(feature = "gpu")]
impl From<wgpu::Error> for Error {
    fn from(e: wgpu::Error) -> Self {
        Error::Wgpu(std::sync::Arc::new(e))
    }
}

#[cfg(feature = "gpu")]
impl From<wgpu::RequestDeviceError> for Error {
    fn from(e: wgpu::RequestDeviceError) -> Self {
        Error::Device(std::sync::Arc::new(e))
    }
}

#[cfg(feature = "gpu")]
impl From<wgpu::PollError> for Error {
    fn from(e: wgpu::PollError) -> Self {
        Error::Poll(std::sync::Arc::new(e))
    }
}

#[cfg(feature = "gpu")]
impl From<wgpu::BufferAsyncError> for Error {
    fn from(e: wgpu::BufferAsyncError) -> Self {
        Error::Map(e)
    }
}

#[cfg(feature = "gpu")]
impl From<wgpu::MapRangeError> for Error {
    fn from(e: wgpu::MapRangeError) -> Self {
        Error::Gpu(e.to_string())
    }
}

/// Result alias with [`enum@Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A number as error messages show it: as Rust prints it where that is short, in exponent form
/// (`1e-310`, not 310 zeros; `1e300`, not 301 digits) where it is not.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Num(pub(crate) f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || !a.is_finite() || (1e-4..1e7).contains(&a) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Num;

    #[test]
    fn numbers_in_messages_are_short() {
        assert_eq!(Num(0.25).to_string(), "0.25");
        assert_eq!(Num(-3.0).to_string(), "-3");
        assert_eq!(Num(0.0).to_string(), "0");
        assert_eq!(Num(f64::NAN).to_string(), "NaN");
        assert_eq!(Num(f64::INFINITY).to_string(), "inf");
        assert_eq!(Num(1e-310).to_string(), "1e-310");
        assert_eq!(Num(1e-30).to_string(), "1e-30");
        assert_eq!(Num(-2.5e300).to_string(), "-2.5e300");
    }
}
