//! Headless wgpu device acquisition shared by the GPU backends and their tests.

use std::fmt;

/// Errors from acquiring or using the GPU.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter matched (no driver, no Vulkan ICD, headless machine without lavapipe, ...).
    #[error("no GPU adapter: {0}")]
    NoAdapter(String),
    /// The adapter refused to open a device.
    #[error("requesting a device from adapter `{adapter}` failed: {reason}")]
    RequestDevice { adapter: String, reason: String },
    /// A request exceeds what the device supports.
    #[error("{what}: {requested} exceeds the device limit {limit}")]
    Limit {
        what: &'static str,
        requested: u64,
        limit: u64,
    },
    /// Waiting for submitted work failed.
    #[error("waiting for the GPU failed: {0}")]
    Poll(String),
    /// Mapping a read-back buffer failed.
    #[error("mapping the read-back buffer `{buffer}` failed: {reason}")]
    Map {
        buffer: &'static str,
        reason: String,
    },
    /// wgpu reported a validation or out-of-memory error for an operation.
    #[error("wgpu error during {during}: {reason}")]
    Wgpu {
        during: &'static str,
        reason: String,
    },
}

/// A device and queue on one adapter.
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter_info: wgpu::AdapterInfo,
}

impl fmt::Debug for GpuContext {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("GpuContext")
            .field("adapter", &self.adapter_summary())
            .finish_non_exhaustive()
    }
}

impl GpuContext {
    /// Opens the highest-performance adapter without a surface (honours `WGPU_BACKEND`,
    /// `WGPU_ADAPTER_NAME` etc. through wgpu's environment handling).
    pub async fn new() -> Result<Self, GpuError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle().with_env());
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter: false,
                compatible_surface: None,
                ..Default::default()
            })
            .await
            .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let adapter_info = adapter.get_info();
        // Ask for everything the adapter offers: large batches need big storage buffers.
        let limits = adapter.limits();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("choreo shadow-raster"),
                required_features: wgpu::Features::empty(),
                required_limits: limits,
                ..Default::default()
            })
            .await
            .map_err(|e| GpuError::RequestDevice {
                adapter: adapter_info.name.clone(),
                reason: e.to_string(),
            })?;
        Ok(Self {
            device,
            queue,
            adapter_info,
        })
    }

    /// Blocking form of [`GpuContext::new`].
    pub fn new_blocking() -> Result<Self, GpuError> {
        pollster::block_on(Self::new())
    }

    /// "name (backend, device type)" for logs.
    pub fn adapter_summary(&self) -> String {
        format!(
            "{} ({:?}, {:?})",
            self.adapter_info.name, self.adapter_info.backend, self.adapter_info.device_type
        )
    }

    /// Blocks until all submitted work has finished.
    pub fn wait_idle(&self) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| GpuError::Poll(e.to_string()))
    }
}

/// True when the environment demands a GPU (`CHOREO_REQUIRE_GPU=1`, set by CI).
pub fn gpu_required() -> bool {
    std::env::var("CHOREO_REQUIRE_GPU").is_ok_and(|v| v.trim() == "1")
}

/// Test helper: a context, or `None` (with a printed reason) when no adapter is available.
///
/// # Panics
/// When no adapter is available and `CHOREO_REQUIRE_GPU=1`: CI must not skip GPU tests silently.
pub fn test_context(test_name: &str) -> Option<GpuContext> {
    match GpuContext::new_blocking() {
        Ok(ctx) => {
            println!("{test_name}: using GPU adapter {}", ctx.adapter_summary());
            Some(ctx)
        }
        Err(err) => {
            if gpu_required() {
                panic!(
                    "{test_name}: CHOREO_REQUIRE_GPU=1 but no usable GPU adapter: {err} \
                     (install mesa-vulkan-drivers for lavapipe)"
                );
            }
            println!("skipping {test_name}: no GPU adapter ({err})");
            None
        }
    }
}
