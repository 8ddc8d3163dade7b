//! # geosketch-platform
//!
//! What differs between machines, and nothing about geology: finding a GPU adapter and
//! opening a device on it (headless or for a window's surface), where the app keeps its files,
//! and (with the `window` feature) what winit's pointer events tell about pens.
//!
//! - [`Gpu`]: an adapter with its device and queue. [`Gpu::headless`] opens one without a
//!   window (tests, the render command); it accepts software adapters such as Mesa's llvmpipe,
//!   and honours wgpu's `WGPU_BACKEND` and `WGPU_ADAPTER_NAME` variables.
//!
//! ```no_run
//! let gpu = geosketch_platform::Gpu::headless()?;
//! println!("rendering on {}", gpu.describe());
//! # Ok::<(), geosketch_platform::PlatformError>(())
//! ```

use std::time::Duration;

mod dirs;
#[cfg(feature = "window")]
mod pointer;

pub use dirs::{data_dir, process_alive};
#[cfg(feature = "window")]
pub use pointer::{PenAxes, PointerHints, TabletAxes, platform};

/// How long a wait for the GPU may take before it counts as hung. Software rasterisers are
/// slow, so this is generous; a hung device still fails instead of blocking forever.
pub const GPU_TIMEOUT: Duration = Duration::from_secs(120);

/// The one error type of the platform crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlatformError {
    /// No adapter could be found.
    #[error(
        "no GPU adapter found ({0}); on Linux without a GPU, install Mesa's software Vulkan: \
         apt-get install mesa-vulkan-drivers libvulkan1"
    )]
    NoAdapter(String),
    /// The adapter refused to open a device.
    #[error("the GPU adapter {adapter} could not open a device: {reason}")]
    Device {
        /// The adapter.
        adapter: String,
        /// What it said.
        reason: String,
    },
}

/// A GPU adapter with an open device.
#[derive(Debug)]
pub struct Gpu {
    /// The wgpu instance.
    pub instance: wgpu::Instance,
    /// The adapter.
    pub adapter: wgpu::Adapter,
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
}

impl Gpu {
    /// Opens a device without a window, on the adapter wgpu picks (a real GPU where there is
    /// one, else a software one). `WGPU_ADAPTER_NAME=llvmpipe` forces the software adapter.
    pub fn headless() -> Result<Gpu, PlatformError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(wgpu::util::initialize_adapter_from_env_or_default(
            &instance, None,
        ))
        .map_err(|e| PlatformError::NoAdapter(e.to_string()))?;
        Self::open(instance, adapter)
    }

    /// Opens a device for drawing into `surface` (of a window).
    pub fn for_surface(
        instance: wgpu::Instance,
        surface: &wgpu::Surface<'_>,
    ) -> Result<Gpu, PlatformError> {
        let adapter = pollster::block_on(wgpu::util::initialize_adapter_from_env_or_default(
            &instance,
            Some(surface),
        ))
        .map_err(|e| PlatformError::NoAdapter(e.to_string()))?;
        Self::open(instance, adapter)
    }

    /// Opens a device on `adapter` with the largest limits it offers (big grids need big
    /// storage buffers).
    pub fn open(instance: wgpu::Instance, adapter: wgpu::Adapter) -> Result<Gpu, PlatformError> {
        let info = adapter.get_info();
        let descriptor = wgpu::DeviceDescriptor {
            label: Some("geosketch"),
            required_limits: adapter.limits(),
            ..Default::default()
        };
        let (device, queue) =
            pollster::block_on(adapter.request_device(&descriptor)).map_err(|e| {
                PlatformError::Device {
                    adapter: info.name.clone(),
                    reason: e.to_string(),
                }
            })?;
        Ok(Gpu {
            instance,
            adapter,
            device,
            queue,
        })
    }

    /// The adapter in words, e.g. `llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu)`.
    pub fn describe(&self) -> String {
        let info = self.adapter.get_info();
        format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type)
    }

    /// True for a software adapter (a CPU pretending to be a GPU).
    pub fn is_software(&self) -> bool {
        self.adapter.get_info().device_type == wgpu::DeviceType::Cpu
    }

    /// Waits until the GPU has finished everything submitted so far.
    pub fn wait(&self) -> Result<(), wgpu::PollError> {
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: None,
                timeout: Some(GPU_TIMEOUT),
            })
            .map(|_| ())
    }
}
