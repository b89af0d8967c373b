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
        pollster::block_on(Self::headless_async(None))
    }

    /// [`GpuContext::headless`] with a device made with `limits` instead of the adapter's: a
    /// renderer's device, for example `wgpu::Limits::default()` (WebGPU's baseline), on which
    /// every engine runs.
    pub fn headless_with_limits(limits: wgpu::Limits) -> Result<Self> {
        pollster::block_on(Self::headless_async(Some(limits)))
    }

    async fn headless_async(limits: Option<wgpu::Limits>) -> Result<Self> {
        quiet_device_select();
        // Without a choice, the primary backends (Vulkan, Metal, DX12) first, and GL only when
        // they find no adapter: initialising EGL on a headless Linux machine makes libwayland
        // print "XDG_RUNTIME_DIR is invalid" on standard error, even on runs that succeed.
        let requested = std::env::var(ENV_BACKEND)
            .ok()
            .filter(|s| !s.trim().is_empty());
        let tries = match &requested {
            Some(s) => vec![parse_backends(s)?],
            None => vec![wgpu::Backends::PRIMARY, wgpu::Backends::SECONDARY],
        };
        let mut adapters = Vec::new();
        let mut backends = wgpu::Backends::empty();
        for b in tries {
            let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
            desc.backends = b;
            let instance = wgpu::Instance::new(desc);
            adapters = instance.enumerate_adapters(b).await;
            backends = b;
            if !adapters.is_empty() {
                break;
            }
        }
        let wanted = std::env::var(ENV_ADAPTER)
            .ok()
            .filter(|s| !s.trim().is_empty());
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
                    detail: match &requested {
                        None => String::new(),
                        Some(r) => {
                            format!(" for backends {r:?} ({ENV_BACKEND}, parsed as {backends:?})")
                        }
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
                required_limits: limits.unwrap_or_else(|| adapter.limits()),
                ..Default::default()
            })
            .await?;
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

/// Mesa's implicit Vulkan layer `VK_LAYER_MESA_device_select` asks the Wayland compositor which
/// GPU drives the display, and libwayland prints "error: `XDG_RUNTIME_DIR` is invalid or not set
/// in the environment" on standard error when there is none — on every headless run, successful or
/// not. With no display to ask (neither `WAYLAND_DISPLAY` nor `XDG_RUNTIME_DIR` nor `DISPLAY`) and
/// no device choice made through the layer (`MESA_VK_DEVICE_SELECT`), the layer has nothing to
/// do, so the headless context turns it off with its own switch, `NODEVICE_SELECT=1`, once and
/// before any Vulkan call. Renderers that bring their own device are not affected.
fn quiet_device_select() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let set = |k: &str| std::env::var_os(k).is_some_and(|v| !v.is_empty());
        let display = ["WAYLAND_DISPLAY", "XDG_RUNTIME_DIR", "DISPLAY"]
            .iter()
            .any(|k| set(k));
        if !display && !set("MESA_VK_DEVICE_SELECT") && !set("NODEVICE_SELECT") {
            std::env::set_var("NODEVICE_SELECT", "1");
        }
    });
}

/// Backend names accepted in [`ENV_BACKEND`].
const BACKEND_NAMES: [&str; 6] = ["vulkan", "metal", "dx12", "gl", "gles", "webgpu"];

/// Parse a comma-separated backend list, naming an unknown entry and the valid ones.
fn parse_backends(list: &str) -> Result<wgpu::Backends> {
    let mut out = wgpu::Backends::empty();
    for name in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let lower = name.to_lowercase();
        if !BACKEND_NAMES.contains(&lower.as_str()) {
            return Err(Error::InvalidArgument {
                name: ENV_BACKEND,
                reason: format!(
                    "unknown backend {:?}; valid: {}",
                    name.chars().take(40).collect::<String>(),
                    BACKEND_NAMES.join(", ")
                ),
            });
        }
        out |= wgpu::Backends::from_comma_list(&lower);
    }
    Ok(out)
}

/// A headless context for the crate's GPU unit tests, or `None` after printing "skipped: no
/// adapter" — unless `CASTELJAU_REQUIRE_GPU=1`, when a missing adapter fails the test.
#[cfg(test)]
pub(crate) fn test_gpu(test: &str) -> Option<GpuContext> {
    match GpuContext::headless() {
        Ok(ctx) => {
            eprintln!("{test}: adapter {}", ctx.describe());
            Some(ctx)
        }
        Err(e) => {
            if std::env::var("CASTELJAU_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("{test}: CASTELJAU_REQUIRE_GPU=1 but {e}");
            }
            eprintln!("{test}: skipped: no adapter ({e})");
            None
        }
    }
}
