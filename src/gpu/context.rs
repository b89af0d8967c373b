//! A headless wgpu device, for offline users and tests. Renderers pass their own device.

use crate::error::{Error, Result};

/// A device and queue with the adapter they came from.
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter's description (name, backend, driver).
    pub info: wgpu::AdapterInfo,
    /// Whether the device has timestamp queries enabled.
    pub timestamps: bool,
}

/// Environment variable that picks backends (`vulkan`, `gl`, `metal`, `dx12`, comma-separated).
pub const ENV_BACKEND: &str = "CASTELJAU_BACKEND";
/// Environment variable that picks an adapter whose name contains this text (case-insensitive).
pub const ENV_ADAPTER: &str = "CASTELJAU_ADAPTER";

impl GpuContext {
    /// Pick an adapter (honouring [`ENV_BACKEND`] and [`ENV_ADAPTER`]; otherwise the first
    /// high-performance one, software adapters included) and create a device with the adapter's
    /// limits. Errors with an install hint when there is no adapter.
    pub fn headless() -> Result<Self> {
        pollster::block_on(Self::headless_async())
    }

    async fn headless_async() -> Result<Self> {
        let backends = match std::env::var(ENV_BACKEND) {
            Ok(s) if !s.trim().is_empty() => wgpu::Backends::from_comma_list(&s),
            _ => wgpu::Backends::all(),
        };
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = backends;
        let instance = wgpu::Instance::new(desc);
        let wanted = std::env::var(ENV_ADAPTER)
            .ok()
            .filter(|s| !s.trim().is_empty());
        let adapters = instance.enumerate_adapters(backends).await;
        let adapter = match &wanted {
            Some(name) => {
                let needle = name.to_lowercase();
                adapters
                    .into_iter()
                    .find(|a| a.get_info().name.to_lowercase().contains(&needle))
                    .ok_or_else(|| Error::NoAdapter {
                        detail: format!(" whose name contains {name:?} ({ENV_ADAPTER})"),
                    })?
            }
            None => {
                // Prefer real GPUs, then anything (lavapipe is a CPU adapter).
                let mut sorted = adapters;
                sorted.sort_by_key(|a| match a.get_info().device_type {
                    wgpu::DeviceType::DiscreteGpu => 0,
                    wgpu::DeviceType::IntegratedGpu => 1,
                    wgpu::DeviceType::VirtualGpu => 2,
                    wgpu::DeviceType::Cpu => 3,
                    wgpu::DeviceType::Other => 4,
                });
                sorted.into_iter().next().ok_or_else(|| Error::NoAdapter {
                    detail: if backends == wgpu::Backends::all() {
                        String::new()
                    } else {
                        format!(" for backends {backends:?} ({ENV_BACKEND})")
                    },
                })?
            }
        };
        let info = adapter.get_info();
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let features = if timestamps {
            wgpu::Features::TIMESTAMP_QUERY
        } else {
            wgpu::Features::empty()
        };
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("casteljau"),
                required_features: features,
                required_limits: adapter.limits(),
                ..Default::default()
            })
            .await
            .map_err(|e| Error::Device(e.to_string()))?;
        Ok(Self {
            device,
            queue,
            info,
            timestamps,
        })
    }

    /// "name (backend, driver)" of the adapter.
    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {} {})",
            self.info.name, self.info.backend, self.info.driver, self.info.driver_info
        )
    }
}
