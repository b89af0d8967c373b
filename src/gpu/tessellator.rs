//! Both engines behind one blocking call, for offline users: the GPU twin of
//! [`crate::tolerance::tessellate_cpu`].

use super::{AdaptiveEngine, EngineOptions, UniformEngine};
use crate::cpu::segment::Segment;
use crate::error::Result;
use crate::eval::{AttributeSet, Request, Tessellation};
use crate::tolerance::{FlattenOptions, Spacing};

/// The uniform and the adaptive engine of one device, built once.
pub struct Tessellator {
    /// Uniform sampling.
    pub uniform: UniformEngine,
    /// Adaptive tessellation to a tolerance.
    pub adaptive: AdaptiveEngine,
}

impl Tessellator {
    /// Build both engines' pipelines on `device`.
    pub fn new(device: &wgpu::Device) -> Result<Self> {
        Self::with_options(device, EngineOptions::default())
    }

    /// Build both engines with `options`.
    pub fn with_options(device: &wgpu::Device, options: EngineOptions) -> Result<Self> {
        Ok(Self {
            uniform: UniformEngine::with_options(device, options)?,
            adaptive: AdaptiveEngine::with_options(device, options)?,
        })
    }

    /// Tessellate uniformly or to a tolerance (de Casteljau) and read back (blocking). Renderers
    /// that keep the output on the GPU use the engines' `prepare` and `record`.
    pub fn tessellate(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        segments: &[Segment],
        spacing: Spacing,
        attributes: AttributeSet,
    ) -> Result<Tessellation> {
        match spacing {
            Spacing::Samples(n) => self.uniform.evaluate(
                device,
                queue,
                segments,
                &Request::uniform(n).attributes(attributes),
            ),
            Spacing::Tolerance(tol) => Ok(self
                .adaptive
                .flatten(
                    device,
                    queue,
                    segments,
                    &FlattenOptions::tolerance(tol).attributes(attributes),
                )?
                .tessellation),
        }
    }
}
